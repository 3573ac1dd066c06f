"""Steady-state cruise range over the NS x NP grid with the infeasible region (the paper's
Fig. 10 analogue; MODEL.md s.9): for each topology, the range-optimal constant cruise speed
spending the max-range mission's capacity budget (emodel.cruise_optimum).

    python scripts/plot_steady_surface.py [--aircraft bwb6] [--esc-model current|power] [--out out/]
"""

import argparse
import time
from pathlib import Path

from emodel import load_aircraft
from emodel.studies.findings import steady_range_surface


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aircraft", default="bwb6", help="bundled name or TOML path")
    parser.add_argument("--esc-model", default=None, choices=("current", "power"),
                        help="default: the aircraft file's")
    parser.add_argument("--out", default="out", type=Path, help="directory for the PNG and CSV")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    ac = load_aircraft(args.aircraft).with_esc_model(args.esc_model)
    stem = f"steady_range_{ac.esc_model}"

    start = time.perf_counter()
    df = steady_range_surface(ac, path=args.out / f"{stem}.png")
    elapsed = time.perf_counter() - start
    df.to_csv(args.out / f"{stem}.csv", index=False)
    best = df[df.status == "optimal"].sort_values("objective").iloc[-1]
    print(f"{len(df)} topologies in {elapsed:.2f} s ({1e3 * elapsed / len(df):.1f} ms each, plot included); "
          f"{(df.status == 'optimal').sum()} feasible; best NS = {best.NS}, NP = {best.NP}: "
          f"{best.objective:.3f} km at {best.V:.2f} m/s; wrote {args.out / (stem + '.png')}")


if __name__ == "__main__":
    main()
