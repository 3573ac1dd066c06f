"""``sweep``: a mission's response surface over an NS x NP grid."""
from __future__ import annotations

import argparse
import contextlib
import json
import time

from emodel.cli.options import OutputError, add_mesh, emit, intervals_text, write_output
from emodel.studies.reports import final_mesh_text
from emodel.cli.options import (
    FIGURE_SUFFIXES, add_common, add_scheduler, aircraft, check_topology, cluster, output_path, positive_int,
    solver_settings, transcription,
)


def integers(text):
    """'2:16' -> [2, ..., 16] (inclusive); '2:16:2' with a step; '10' -> [10]; '2,4,8' -> [2, 4, 8]."""
    try:
        if ":" in text:
            parts = [int(p) for p in text.split(":")]
            if len(parts) == 2:
                lo, hi = parts
                step = 1
            elif len(parts) == 3:
                lo, hi, step = parts
            else:
                raise ValueError
            if hi < lo or step < 1:
                raise ValueError
            return list(range(lo, hi + 1, step))
        values = [int(p) for p in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a range like 2:16 (inclusive, rising), 2:16:2 or a list "
                                         f"like 2,4,8, got {text!r}") from None
    repeated = sorted({v for v in values if values.count(v) > 1})
    if repeated:
        raise argparse.ArgumentTypeError(f"{', '.join(map(str, repeated))} given twice in {text!r}")
    return values


def add_sweep(sub):
    p = sub.add_parser("sweep", help="response surface over an NS x NP grid")
    add_common(p)
    p.add_argument("--ns", type=integers, default=None,
                   help="NS values, inclusive range 2:16, 2:16:2 or list 2,4,8 (default: the design box)")
    p.add_argument("--np", type=integers, default=None,
                   help="NP values, as --ns (default: the design box)")
    p.add_argument("--jobs", type=positive_int, default=1, help="worker processes (default 1)")
    add_scheduler(p)
    p.add_argument("--out", metavar="CSV", help="append each point to this file; rerun to resume")
    p.add_argument("--plot", metavar="PNG", help="contour + surface figure")
    p.add_argument("--warm-start", action="store_true",
                   help="start each point from its neighbour's solution along NP (faster; a point can then settle in "
                        "another local optimum than solve's there, which starts from the steady state)")
    p.add_argument("--no-warm-start", action="store_true", help=argparse.SUPPRESS)   # the default; old scripts
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_mesh(p)
    p.set_defaults(run=cmd_sweep)


def cmd_sweep(args):
    output_path(args.plot, "--plot", FIGURE_SUFFIXES)
    output_path(args.out, "--out", (".csv", ".parquet", ".pq"))
    from emodel.studies.mission_sweep import mission_sweep, plot_sweep

    ac = aircraft(args)
    d = ac.design
    ns = args.ns or list(range(d.NS_min, d.NS_max + 1))
    np_ = args.np or list(range(d.NP_min, d.NP_max + 1))
    check_topology(ac, min(ns), min(np_))
    check_topology(ac, max(ns), max(np_))
    t0 = time.perf_counter()
    grid = transcription(args)
    mesh = {"mesh": grid.pop("mesh"), "mesh_tol": grid.pop("mesh_tol")}
    with cluster(args) as workers, _out_written():
        # --cell, --thermal and --esc-model travel in the aircraft
        source = ac if args.cell or args.thermal or args.esc_model else args.aircraft
        df = mission_sweep(args.mission, source, ns=ns, np_=np_, solver=solver_settings(args),
                           jobs=args.jobs, executor=workers and workers.executor(),
                           out=args.out, warm_start=args.warm_start, progress=not args.no_progress, **grid)
    objective = df.attrs["objective"]
    refined = _refined_best(df, objective, args, ac, ns, np_, grid, mesh)
    wall = time.perf_counter() - t0
    starts = STARTS[args.warm_start]
    emit(json.dumps({"objective": objective, "starts": starts, "formulation": ac.formulation,
                     "refined": refined and refined["json"], "points": json.loads(df.to_json(orient="records"))})
         if args.json else _summary(df, objective, wall, args, ac, refined))
    if args.plot:
        write_output("--plot", args.plot, lambda: plot_sweep(df, args.plot, mission=args.mission, aircraft=ac))
    if refined is not None and refined["json"]["status"] == "interrupted":
        return 130   # as an interrupted command: the table is complete, the best point's refinement is not
    return 0


@contextlib.contextmanager
def _out_written():
    """The sweep file failing to take a row during the work (a full disk): one line, exit 1, as an output."""
    from emodel.search import SweepWriteError

    try:
        yield
    except SweepWriteError as exc:
        raise OutputError(f"--out: {exc}") from None


# how each point was started (the JSON's 'starts'; the report says it when it is not solve's way)
STARTS = {False: "as solve: the steady-state start and the mission's second start",
          True: "a warm-start chain along NP: a point can settle in another local optimum than solve's there"}


def _best(df, objective):
    """The best optimal row of the sweep's table, or None."""
    ok = df["status"].astype(str) == "optimal"
    if not ok.any():
        return None
    return df[ok].sort_values("objective", ascending=objective["sense"] == "min").iloc[0]


def _refined_best(df, objective, args, ac, ns, np_, grid, mesh):
    """The sweep's best point refined and compared with its grid neighbours on its final mesh
    (emodel.studies.design.refine_choice), or None (--mesh fixed, or no optimal point)."""
    from emodel.studies.design import refine_choice

    best = _best(df, objective)
    if best is None:
        return None
    try:
        return refine_choice(args.mission, ac, {"NS": int(best["NS"]), "NP": int(best["NP"])}, float(best["objective"]),
                             box={"NS": (min(ns), max(ns)), "NP": (min(np_), max(np_))}, solver=solver_settings(args),
                             jobs=args.jobs, transcription={**grid, **mesh})
    except KeyboardInterrupt:   # Ctrl-C in the refinement: the sweep's table is complete
        return {"json": {"status": "interrupted"}, "result": None}


def _summary(df, objective, wall, args, ac, refined=None):
    """The report of a sweep: its counts, its best point (refined), its table."""
    d = ac.design
    status = df["status"].astype(str)
    ok = status == "optimal"
    infeasible = status.str.startswith("infeasible") | status.str.startswith("screened")
    lines = [f"{len(df)} points in {wall:.1f} s: {int(ok.sum())} optimal, {int(infeasible.sum())} infeasible, "
             f"{int(status.str.startswith('failed').sum())} failed"]
    best = _best(df, objective)
    full = set(df["NS"]) == set(range(d.NS_min, d.NS_max + 1)) and set(df["NP"]) == set(range(d.NP_min, d.NP_max + 1))
    what = "integer optimum over the design box" if full else "best grid point"
    r = refined and refined["json"]
    if best is not None:
        on = " on the starting mesh" if r is not None else ""
        lines.append(f"{what}{on}: NS = {int(best['NS'])}, NP = {int(best['NP'])}, {objective['sense']} "
                     f"{objective['name']} = {best['objective']:.6g} {objective['units']}"
                     + (f" (each point started from {STARTS[True]})" if args.warm_start else ""))
    if r is not None and r.get("objective") is not None:
        lines.append(f"{what} on its final mesh: NS = {r['NS']}, NP = {r['NP']}, {objective['sense']} {objective['name']} "
                     f"= {r['objective']:.6g} {objective['units']}")
    lines.append(f"formulation: {ac.formulation}")
    if r is not None and r.get("objective") is not None:
        warned = r["warnings"]
        lines.append(final_mesh_text(r, r["search_intervals"], searched="the sweep solved every point",
                                     what=f"the {what}", box="the grid",
                                     checks=f"{len(warned)} warning(s) below" if warned else "its checks pass"))
        if r["status"] == "interrupted":
            lines[-1] += "; interrupted (Ctrl-C) before every neighbour was compared"
        lines += [f"warning (refined {what}): {w}" for w in warned]
    else:
        why = "no optimal point to refine" if best is None else "the best point not refined (mesh fixed)" \
            if r is None else "the best point's refinement interrupted (Ctrl-C)" if r["status"] == "interrupted" \
            else f"the best point's refinement did not end optimal ({r['status']})"
        lines.append(f"mesh: every point on the starting mesh ({intervals_text(args)}), {why}; their checks say how "
                     "resolved each is")
    if args.out:
        lines.append(f"table: {args.out}")
    return "\n".join(lines)

