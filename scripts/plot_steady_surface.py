"""Steady-state cruise range over the NS x NP grid with the infeasible region (the paper's
Fig. 10 analogue; MODEL.md s.9): for each topology, the range-optimal constant cruise speed
spending the max-range mission's capacity budget (emodel.cruise_optimum).

    python scripts/plot_steady_surface.py [--aircraft bwb6] [--esc-model current|power] [--out out/]
"""

import argparse
import time
from pathlib import Path

import pandas as pd

from emodel import cruise_optimum, load_aircraft
from emodel.topology.plots import plot_surface


def steady_range_surface(ac, esc_model=None, *, ns=None, np_=None, path=None):
    """The steady cruise range (km) of every (NS, NP) as a sweep-shaped DataFrame
    (NS, NP, status, objective, V, CL, I_B, message); plotted to ``path`` if given."""
    mission = ac.missions["max_range"]
    Q_B = mission["initial_consumed"]
    capacity = mission["capacity_fraction"] * (ac.cell.Q_max - Q_B)
    esc_model = esc_model or ac.esc.model
    ns = ns or range(ac.design.NS_min, ac.design.NS_max + 1)
    np_ = np_ or range(ac.design.NP_min, ac.design.NP_max + 1)
    rows = []
    for NS in ns:
        for NP in np_:
            c = cruise_optimum(ac, NS=NS, NP=NP, h=mission["h0"], Q_B=Q_B, capacity=capacity,
                               esc_model=esc_model)
            rows.append(dict(NS=NS, NP=NP, status="optimal" if c.feasible else "infeasible",
                             objective=c.range / 1000.0, V=c.V, CL=c.CL, I_B=c.I_B,
                             message=c.violations))
    df = pd.DataFrame(rows)
    if path is not None:
        plot_surface(df, z="objective", optimum="max", zlabel="steady cruise range (km)",
                     title=f"{ac.name}: steady-state range, {capacity:.4f} Ah per cell from "
                           f"{Q_B:g} Ah, h = {mission['h0']:g} m, ESC model '{esc_model}'",
                     path=path)
    return df


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aircraft", default="bwb6", help="bundled name or TOML path")
    parser.add_argument("--esc-model", default=None, choices=("current", "power"),
                        help="default: the aircraft file's")
    parser.add_argument("--out", default="out", type=Path, help="directory for the PNG and CSV")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    ac = load_aircraft(args.aircraft)
    esc_model = args.esc_model or ac.esc.model
    stem = f"steady_range_{esc_model}"

    start = time.perf_counter()
    df = steady_range_surface(ac, esc_model, path=args.out / f"{stem}.png")
    elapsed = time.perf_counter() - start
    df.to_csv(args.out / f"{stem}.csv", index=False)
    best = df[df.status == "optimal"].sort_values("objective").iloc[-1]
    print(f"{len(df)} topologies in {elapsed:.2f} s ({1e3 * elapsed / len(df):.1f} ms each, plot included); "
          f"{(df.status == 'optimal').sum()} feasible; best NS = {best.NS}, NP = {best.NP}: "
          f"{best.objective:.3f} km at {best.V:.2f} m/s; wrote {args.out / (stem + '.png')}")


if __name__ == "__main__":
    main()
