"""How much of the main job is IPOPT itself (issue 19: why the wall-time targets are out of reach).

``python scripts/ipopt_share.py design [--jobs 1]``: ``emodel.design("max_range", bwb6)``;
``python scripts/ipopt_share.py solve``: ``solve --mission max_range --ns 10 --np 6`` as the command
line runs it (refined, its checks and report).  Every IPOPT run of this process is timed by the
backend itself (``res.solver.timing``: translate, derivatives, ipopt); the sums are printed against
the wall time, measured in the same run.  Runs in forked copies (the second start's refinement, the
point solves with jobs 2) are not counted here: jobs 1 keeps the design's in this process.
"""
from __future__ import annotations

import argparse
import time

import emodel
from emodel.solver.plugin import EmodelIpopt


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("job", choices=("design", "solve"))
    ap.add_argument("--jobs", type=int, default=1, help="design's point solves side by side (default 1)")
    args = ap.parse_args(argv)
    runs = []
    original = EmodelIpopt.solve

    def timed(self, model, *a, **k):
        res = original(self, model, *a, **k)
        runs.append(dict(getattr(res.solver, "timing", None) or {}))
        return res

    EmodelIpopt.solve = timed
    ac = emodel.load_aircraft("bwb6")
    t0 = time.perf_counter()
    if args.job == "design":
        out = emodel.design("max_range", ac, progress=False, jobs=args.jobs)
        what = f"integer {out['json']['integer']['NS']} x {out['json']['integer']['NP']}, " \
               f"{out['json']['integer']['objective']['value']:.6g}"
    else:
        result = emodel.build_mission("max_range", ac, NS=10, NP=6).solve(checks_ahead=True)
        result.report()
        what = f"objective {result.summary['objective']:.6g}"
    wall = time.perf_counter() - t0
    print(f"{args.job}: wall {wall:.2f} s, {len(runs)} IPOPT runs in this process; {what}")
    for key in sorted({k for t in runs for k in t}):
        total = sum(t.get(key, 0.0) for t in runs)
        print(f"  {key:>12}: {total:.2f} s ({100 * total / wall:.0f} % of the wall time)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
