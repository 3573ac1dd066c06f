"""Benchmark topology optimisation on bwb6 (NS 2..16 x NP 1..16 = 240 points, nfe = 60).

Part 1, sweeps: task 1 (max_range) and task 3 (climb), jobs = 1 and 2, with and
without warm start from a solved neighbour, per backend; wall time, the
jobs = 2 speed-up, and the status counts (a point screened out by the
steady-flight check at t0 is marked 'screened' and not solved).

Part 2, integer design: branch and bound (+ integer polish) against full
enumeration of the box with the same deterministic point evaluation, on
tasks 1-3: optimum, NLP solves, wall time, and the ratio of NLP solves.

All numbers are measured in this one run; nothing is timed in the tests.
Usage: python scripts/bench_topology.py [--part sweeps|design|all] [--backend cyipopt casadi]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time

import emodel
from emodel.mission.library import build_mission
from emodel.studies.design import integer_design
from emodel.studies.mission_sweep import mission_sweep

NS = range(2, 17)
NP = range(1, 17)


def counts(df):
    status = df["status"].astype(str)
    return (int((status == "optimal").sum()), int(status.str.startswith("screened").sum()),
            int((status == "infeasible").sum()), int(status.str.startswith("failed").sum()))


def sweeps(backends):
    print("| task | backend | jobs | warm start | wall s | speed-up (jobs 2 / jobs 1) | optimal | screened | infeasible (solved) | failed |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for mission in ("max_range", "climb"):
        for backend in backends:
            for warm in (True, False):
                walls = {}
                for jobs in (1, 2):
                    with tempfile.TemporaryDirectory() as tmp:
                        t0 = time.perf_counter()
                        df = mission_sweep(mission, "bwb6", ns=NS, np_=NP, solver=backend, jobs=jobs,
                                           out=os.path.join(tmp, "s.csv"), warm_start=warm, progress=False)
                        walls[jobs] = time.perf_counter() - t0
                    c = counts(df)
                    speed = f"{walls[1] / walls[2]:.2f}" if jobs == 2 else "-"
                    print(f"| {mission} | {backend} | {jobs} | {'yes' if warm else 'no'} | {walls[jobs]:.1f} | {speed} | "
                          f"{c[0]} | {c[1]} | {c[2]} | {c[3]} |", flush=True)


def designs(backends):
    ac = emodel.load_aircraft("bwb6")
    print("| task | backend | method | optimum (NS, NP) | objective | NLP solves | wall s | solves / enumeration |")
    print("|---|---|---|---|---|---|---|---|")
    for mission in ("max_range", "min_capacity", "climb"):
        for backend in backends:
            rows = {}
            for method in ("enumeration", "branch and bound"):
                ms = build_mission(mission, ac, solver=backend)
                t0 = time.perf_counter()
                r = integer_design(ms, progress=False, enumerate_all=method == "enumeration")
                rows[method] = (r, time.perf_counter() - t0)
            n_enum = rows["enumeration"][0].nlp_solves
            for method, (r, wall) in rows.items():
                pt = (r.point["NS"], r.point["NP"]) if r.point else None
                print(f"| {mission} | {backend} | {method} | {pt} | {r.objective:.8g} | {r.nlp_solves} | {wall:.1f} | "
                      f"{r.nlp_solves / n_enum:.1%} |", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--part", choices=("sweeps", "design", "all"), default="all")
    ap.add_argument("--backend", nargs="+", default=["cyipopt", "casadi"])
    args = ap.parse_args(argv)
    if args.part in ("sweeps", "all"):
        sweeps(args.backend)
        print()
    if args.part in ("design", "all"):
        designs(args.backend)


if __name__ == "__main__":
    main()
