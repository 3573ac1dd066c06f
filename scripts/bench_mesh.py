"""Converged answers (issue 19, item 2): every ready mission at (NS, NP) = (10, 6) and at its integer
optimum, on the starting mesh as it is (the former default, ``mesh="fixed"``) and refined (the default,
``mesh="auto"``), against a uniform mesh of 1920 intervals (the phases' intervals in the proportions of
their starting meshes, the same steady-state starts, no refinement): an independent computation of the
converged value.  One Markdown table, measured in this one run; seconds are wall times on this
(noisy, shared) machine, compare them only within the run.

Columns: the objective and its relative difference to the uniform-1920 value, the nodes of the final
mesh (all phases), the largest re-simulation error (share of a state's range, in any element), the
warnings the answer prints (their first words), the wall time of the solve.

The integer optimum is the one ``design`` chooses with the default (its final mesh).  ``--paper``:
the paper's formulation (the aircraft without its [rate_limits]).

Usage: python scripts/bench_mesh.py [--missions max_range climb ...] [--paper] [--reference 1920]
                                    [--no-optimum | --optimum-only]
"""
from __future__ import annotations

import argparse
import sys
import time

import emodel
from emodel.dae import mesh as meshes
from emodel.mission.library import READY, build_mission
from emodel.studies.design import design


def nodes(result):
    return sum(ph.nodes for ph in result.mission.phases)


def resim_error(result):
    r = result.checks.get("resimulation", {})
    return r.get("max_error")


def warn_text(result):
    return "; ".join(w.split(":")[0] for w in result.warnings()) or "none"


def solve(mission, aircraft, point, *, mesh, reference=None):
    ms = build_mission(mission, aircraft, NS=point[0], NP=point[1])
    if reference is not None:   # a uniform mesh of `reference` intervals, the phases in their proportions
        total = sum(ph.nfe for ph in ms.phases)
        for ph in ms.phases:
            ph.set_mesh(meshes.uniform(max(2, round(reference * ph.nfe / total))))
    t0 = time.perf_counter()
    result = ms.solve(mesh=mesh, screen=False)
    return result, time.perf_counter() - t0


def row(mission, label, result, seconds, ref):
    if not result.ok:
        return f"| {mission} | {label} | {result.status} | | | | | {seconds:.0f} |"
    value = result.summary["objective"]
    diff = f"{100 * (value - ref) / abs(ref):+.3f} %" if ref is not None else "-"
    err = resim_error(result)
    return (f"| {mission} | {label} | {value:.6g} | {diff} | {nodes(result)} | "
            f"{'-' if err is None else f'{100 * err:.2g} %'} | {warn_text(result)} | {seconds:.0f} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", nargs="+", default=list(READY))
    ap.add_argument("--paper", action="store_true", help="the paper's formulation (no rate limits)")
    ap.add_argument("--reference", type=int, default=1920, help="intervals of the uniform reference mesh")
    ap.add_argument("--no-optimum", action="store_true", help="only (10, 6), not the integer optimum")
    ap.add_argument("--optimum-only", action="store_true", help="only the integer optimum, not (10, 6)")
    args = ap.parse_args(argv)
    aircraft = emodel.load_aircraft("bwb6")
    if args.paper:
        aircraft = aircraft.without_rate_limits()
    print(f"formulation: {aircraft.formulation}; reference: uniform {args.reference} intervals\n")
    print("| mission | point, mesh | objective | vs uniform | nodes | re-simulation | warnings | s |")
    print("|---|---|---|---|---|---|---|---|")
    for mission in args.missions:
        points = [(10, 6)]
        if not args.no_optimum:
            t0 = time.perf_counter()
            out = design(mission, aircraft, progress=False)
            chosen = out["json"]["integer"]
            if chosen.get("NS") is not None:
                points.append((chosen["NS"], chosen["NP"]))
            print(f"<!-- {mission}: design {time.perf_counter() - t0:.0f} s, integer optimum {points[1:]} -->",
                  flush=True)
        for point in points[1:] if args.optimum_only else points:
            ref, ref_s = solve(mission, aircraft, point, mesh="fixed", reference=args.reference)
            value = ref.summary["objective"] if ref.ok else None
            where = f"{point[0]} x {point[1]}"
            print(row(mission, f"{where}, uniform {args.reference}", ref, ref_s, None), flush=True)
            for mode, label in (("fixed", "starting mesh"), ("auto", "refined")):
                result, seconds = solve(mission, aircraft, point, mesh=mode)
                print(row(mission, f"{where}, {label}", result, seconds, value), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
