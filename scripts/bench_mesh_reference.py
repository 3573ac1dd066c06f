"""A uniform reference beyond the product's interval budget, for bench_mesh's table only: climb_cruise_descent
at its integer optimum (8 x 8) on a uniform mesh of N intervals (the phases in their starting proportions,
the same steady-state starts), which ``emodel.mission.budget`` refuses above 2000 intervals.

Usage: python scripts/bench_mesh_reference.py 3840
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import emodel  # noqa: E402
from bench_mesh import row, solve  # noqa: E402
from emodel.mission import budget  # noqa: E402

budget.MAX_INTERVALS = 4000   # this benchmark's reference only: about 0.5 GB and 48 CPU s a solve at 3840


def main(argv=None):
    n = int((argv or sys.argv[1:] or ["3840"])[0])
    ac = emodel.load_aircraft("bwb6")
    ref, seconds = solve("climb_cruise_descent", ac, (8, 8), mesh="fixed", reference=n)
    print(row("climb_cruise_descent", f"8 x 8, uniform {n}", ref, seconds, None), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
