"""Command line: ``python -m emodel {design,solve,sweep,describe,demo} ...``.

All commands run on the bundled bwb6 test bed unless ``--aircraft`` names
another TOML file.  Errors in the user's input are reported as one line and
exit code 2; an infeasible design point exits with code 1.
"""
from __future__ import annotations

import argparse
import json
import sys
import time


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit code 2."""


def _range(text):
    """'2:16' -> [2, ..., 16] (inclusive); '10' -> [10]; '2,4,8' -> [2, 4, 8]."""
    try:
        if ":" in text:
            parts = [int(p) for p in text.split(":")]
            if len(parts) == 2:
                lo, hi = parts
                step = 1
            else:
                lo, hi, step = parts
            if hi < lo or step < 1:
                raise ValueError
            return list(range(lo, hi + 1, step))
        return [int(p) for p in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a range like 2:16 (inclusive) or a list like 2,4,8, got {text!r}")


def _common(p):
    p.add_argument("--mission", default="max_range",
                   help="a ready mission (max_range, min_capacity, climb, climb_cruise_descent) or a path to a mission .py file")
    p.add_argument("--aircraft", default="bwb6", help="bundled test bed name or path to a TOML parameter file (default bwb6)")
    p.add_argument("--nfe", type=int, default=None, help="trapezoidal intervals per phase (default: the mission's, 60)")
    p.add_argument("--backend", choices=("cyipopt", "casadi"), default="cyipopt", help="IPOPT front end (default cyipopt)")
    p.add_argument("--esc-model", choices=("current", "power"), default=None, help="ESC model (default: the aircraft file's)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a report")


def build_parser():
    ap = argparse.ArgumentParser(prog="python -m emodel", description="Battery-pack topology and trajectory optimisation (emodel).")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("design", help="relaxed and integer-optimal topology (NS, NP) for a mission: the main job")
    _common(p)
    p.add_argument("--plot", metavar="PNG", help="write the trajectories of the relaxed and integer optima")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("solve", help="solve one mission for one topology")
    _common(p)
    p.add_argument("--ns", type=float, required=True, help="cells in series")
    p.add_argument("--np", type=float, required=True, help="cells in parallel")
    p.add_argument("--dynamic", action="store_true", help="filtered-current and rotor-inertia states on")
    p.add_argument("--plot", metavar="PNG", help="write the time histories (Fig. 12 analogue)")
    p.add_argument("--csv", metavar="CSV", help="write the trajectory table")

    p = sub.add_parser("sweep", help="response surface over an NS x NP grid")
    _common(p)
    p.add_argument("--ns", type=_range, default=None, help="NS range, inclusive (e.g. 2:16; default: the design box)")
    p.add_argument("--np", type=_range, default=None, help="NP range, inclusive (e.g. 1:16; default: the design box)")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--out", metavar="CSV", help="append each point to this file; rerun to resume")
    p.add_argument("--plot", metavar="PNG", help="contour + surface figure")
    p.add_argument("--no-warm-start", action="store_true", help="solve each point from the steady-state guess")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("describe", help="print the formulation of a mission (teaching)")
    _common(p)
    p.add_argument("--ns", type=float, default=10)
    p.add_argument("--np", type=float, default=6)

    p = sub.add_parser("demo", help="solve the bundled demo NLP (HS071) through emodel_ipopt")
    p.add_argument("--backend", choices=("cyipopt", "casadi"), default="cyipopt")
    return ap


def _aircraft(name):
    import emodel
    from emodel.params import ParameterError

    try:
        return emodel.load_aircraft(name)
    except FileNotFoundError as exc:
        raise UsageError(f"aircraft file not found: {name} ({exc.strerror or exc})") from None
    except ParameterError as exc:
        raise UsageError(f"bad aircraft file {name}: {exc}") from None


def _check_topology(ac, NS, NP):
    d = ac.design
    for label, value, lo, hi in (("NS", NS, d.NS_min, d.NS_max), ("NP", NP, d.NP_min, d.NP_max)):
        if value is not None and not (lo <= value <= hi):
            raise UsageError(f"{label} = {value:g} is outside the design box [{lo}, {hi}] of aircraft {ac.name!r} "
                             f"(a pack needs at least {d.NS_min} cells in series and {d.NP_min} in parallel)")


def _mission(args, dynamic=False):
    """The mission named on the command line, for the topology given there (checked first)."""
    from emodel.topology.missions import build_mission

    ac = _aircraft(args.aircraft)
    _check_topology(ac, args.ns, args.np)
    return build_mission(args.mission, ac, NS=args.ns, NP=args.np, nfe=args.nfe, esc_model=args.esc_model,
                         dynamic=dynamic)


def cmd_solve(args):
    result = _mission(args, dynamic=args.dynamic).solve(backend=args.backend)
    if args.plot and not result.screened:
        result.plot(args.plot, title=f"{args.mission}: NS={args.ns:g}, NP={args.np:g}")
    if args.csv and not result.screened:
        result.to_csv(args.csv)
    if args.json:
        print(result.to_json())
    else:
        print(result.report())
    return 0 if result.ok else 1


def cmd_describe(args):
    print(_mission(args).describe())
    return 0


def cmd_sweep(args):
    from emodel.topology.missions import mission_sweep

    ac = _aircraft(args.aircraft)
    d = ac.design
    ns = args.ns or list(range(d.NS_min, d.NS_max + 1))
    np_ = args.np or list(range(d.NP_min, d.NP_max + 1))
    _check_topology(ac, min(ns), min(np_))
    _check_topology(ac, max(ns), max(np_))
    t0 = time.perf_counter()
    df = mission_sweep(args.mission, args.aircraft, ns=ns, np_=np_, nfe=args.nfe, backend=args.backend,
                       esc_model=args.esc_model, jobs=args.jobs, out=args.out, warm_start=not args.no_warm_start,
                       progress=not args.no_progress, plot=args.plot)
    wall = time.perf_counter() - t0
    if args.json:
        print(df.to_json(orient="records"))
    else:
        ok = df["status"] == "optimal"
        print(f"{len(df)} points in {wall:.1f} s: {int(ok.sum())} optimal, "
              f"{int(df['status'].str.startswith('infeasible').sum() + df['status'].str.startswith('screened').sum())} infeasible, "
              f"{int(df['status'].str.startswith('failed').sum())} failed")
        if ok.any():
            best = df[ok].sort_values("objective", ascending=df.attrs["sense"] == "min").iloc[0]
            print(f"best grid point: NS = {best['NS']:g}, NP = {best['NP']:g}, objective = {best['objective']:.6g}")
        if args.out:
            print(f"table: {args.out}")
    return 0


def cmd_design(args):
    from emodel.topology.missions import design

    out = design(args.mission, _aircraft(args.aircraft), nfe=args.nfe, backend=args.backend, esc_model=args.esc_model,
                 progress=not args.no_progress, plot=args.plot)
    if args.json:
        print(json.dumps(out["json"]))
    else:
        print(out["report"])
    return 0 if out["json"]["integer"]["NS"] is not None else 1


def cmd_demo(args):
    import pyomo.environ as pyo

    import emodel  # noqa: F401

    m = pyo.ConcreteModel(name="hs071")
    m.x = pyo.Var([1, 2, 3, 4], bounds=(1, 5), initialize={1: 1, 2: 5, 3: 5, 4: 1})
    m.prod = pyo.Constraint(expr=m.x[1] * m.x[2] * m.x[3] * m.x[4] >= 25)
    m.sq = pyo.Constraint(expr=sum(m.x[i] ** 2 for i in m.x) == 40)
    m.obj = pyo.Objective(expr=m.x[1] * m.x[4] * (m.x[1] + m.x[2] + m.x[3]) + m.x[3])
    res = pyo.SolverFactory("emodel_ipopt").solve(m, backend=args.backend)
    print(f"HS071 via emodel_ipopt[{args.backend}]: {res.solver.termination_condition}, "
          f"f* = {pyo.value(m.obj):.6f} (reference 17.014017), {res.solver.iterations} iterations")
    return 0


COMMANDS = {"solve": cmd_solve, "sweep": cmd_sweep, "design": cmd_design, "describe": cmd_describe, "demo": cmd_demo}


def main(argv=None):
    args = build_parser().parse_args(argv)
    if getattr(args, "nfe", None) is not None and args.nfe < 2:
        print("error: --nfe must be at least 2", file=sys.stderr)
        return 2
    from emodel.params import ParameterError
    from emodel.topology.missions import MissionError

    try:
        return COMMANDS[args.command](args)
    except (UsageError, MissionError, ParameterError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
