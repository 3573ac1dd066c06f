"""Command line: ``python -m emodel {design,solve,sweep,describe,demo} ...``.

All commands run on the bundled bwb6 test bed unless ``--aircraft`` names
another TOML file.  Every error in the user's input (an argument, a file, a
mission) is reported as one line on stderr with exit code 2, before any
solve; an infeasible design point exits with code 1.  Output paths are
checked before the work starts, so a bad path never throws a solve away.

Imports are made where a command needs them: solving needs neither pandas
nor matplotlib until a table or a figure is asked for.
"""
from __future__ import annotations

import argparse
import atexit
import gc
import json
import os
import signal
import sys
import time
from pathlib import Path

SCHEMES = ("trapezoidal", "radau", "legendre", "backward_euler")
BACKENDS = ("ipopt", "cyipopt", "casadi")   # emodel.solver.backends.BACKENDS (a test keeps them equal)
FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: the message and where to look, not the usage block."""

    def error(self, message):
        raise UsageError(f"{message} (see `{self.prog} --help`)")


def _integers(text):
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


def _cells(text):
    """NS or NP: a positive integer (the relaxed, continuous topology is what `design` reports)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a whole number of cells, got {text!r} (the continuous relaxation is what `design` "
            "reports)") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected at least 1 cell, got {value}")
    return value


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _nfe(text):
    from emodel.mission.phase import MAX_NFE

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number of intervals, got {text!r}") from None
    if not 2 <= value <= MAX_NFE:
        raise argparse.ArgumentTypeError(f"must be in [2, {MAX_NFE}] intervals per phase, got {value} "
                                         "(nfe 1920 already takes about half a minute per solve)")
    return value


def _common(p):
    p.add_argument("--mission", default="max_range",
                   help="a ready mission (max_range, min_capacity, climb, climb_cruise_descent, loiter) or a "
                        "path to a mission .py file")
    p.add_argument("--aircraft", default="bwb6", help="bundled test bed name or path to a TOML parameter file "
                                                       "(default bwb6)")
    p.add_argument("--cell", default=None, help="replace the aircraft's cell by a catalogue cell "
                                                 "(e.g. INR21700-P42A; see emodel/data/cells.toml)")
    p.add_argument("--nfe", type=_nfe, default=None, help="intervals (elements) per phase (default: the mission's)")
    p.add_argument("--scheme", choices=SCHEMES, default=None,
                   help="transcription of every phase (default: the mission's, trapezoidal)")
    p.add_argument("--ncp", type=_positive_int, default=None,
                   help="collocation points per element for radau / legendre (default 3)")
    p.add_argument("--backend", choices=BACKENDS, default=None,
                   help="IPOPT front end: ipopt (default: emodel's callbacks on CasADi's Ipopt), cyipopt, "
                        "casadi (nlpsol)")
    p.add_argument("--esc-model", choices=("current", "power"), default=None,
                   help="ESC model (default: the aircraft file's)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a report")


def build_parser():
    ap = _Parser(prog="python -m emodel",
                 description="Battery-pack topology and trajectory optimisation (emodel).")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("design", help="relaxed and integer-optimal topology (NS, NP) for a mission: the main job")
    _common(p)
    p.add_argument("--plot", metavar="PNG", help="write the trajectories of the relaxed and the integer optimum")
    p.add_argument("--jobs", type=_positive_int, default=None,
                   help="point solves side by side (default: every core; 1: one after another; the results "
                        "are the same)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("solve", help="solve one mission for one topology")
    _common(p)
    p.add_argument("--ns", type=_cells, required=True, help="cells in series (an integer)")
    p.add_argument("--np", type=_cells, required=True, help="cells in parallel (an integer)")
    p.add_argument("--dynamic", action="store_true",
                   help="filtered-current, rotor-inertia and speed-controller states on (use --scheme radau: "
                        "the trapezoid rings on the stiff rotor mode)")
    p.add_argument("--check-mesh", action="store_true",
                   help="solve again on meshes 2, 4, 8 times finer until the objective moves by < 0.1 %%")
    p.add_argument("--plot", metavar="PNG", help="write the time histories (Fig. 12 analogue)")
    p.add_argument("--csv", metavar="CSV", help="write the trajectory table")

    p = sub.add_parser("sweep", help="response surface over an NS x NP grid")
    _common(p)
    p.add_argument("--ns", type=_integers, default=None,
                   help="NS values, inclusive range 2:16, 2:16:2 or list 2,4,8 (default: the design box)")
    p.add_argument("--np", type=_integers, default=None,
                   help="NP values, as --ns (default: the design box)")
    p.add_argument("--jobs", type=_positive_int, default=1, help="worker processes (default 1)")
    p.add_argument("--out", metavar="CSV", help="append each point to this file; rerun to resume")
    p.add_argument("--plot", metavar="PNG", help="contour + surface figure")
    p.add_argument("--no-warm-start", action="store_true", help="solve each point from the steady-state guess")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("describe", help="print the formulation of a mission (teaching)")
    _common(p)
    p.add_argument("--ns", type=_cells, default=10)
    p.add_argument("--np", type=_cells, default=6)
    p.add_argument("--format", choices=("text", "markdown", "json"), default=None,
                   help="text (default), Markdown with LaTeX math, or JSON (--json means json)")
    p.add_argument("--nodes", action="store_true", help="also list every node equation (use a small --nfe)")
    p.add_argument("--spy", metavar="PNG", help="draw the Jacobian and Hessian sparsity patterns")

    p = sub.add_parser("demo", help="solve the bundled demo NLP (HS071) through emodel_ipopt")
    p.add_argument("--backend", choices=BACKENDS, default=None)

    from emodel import cli_campaign

    cli_campaign.add_parsers(sub, common=_common, design=sub.choices["design"])
    return ap


# -- input checks, all before any solve ------------------------------------------------
def _output_path(path, what, suffixes=None):
    """Refuse an output path that cannot be written, before the work that fills it."""
    if path is None:
        return None
    target = Path(path)
    if target.is_dir():
        raise UsageError(f"{what} {path}: is a folder; give a file name")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"{what} {path}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK) or (target.exists() and not os.access(target, os.W_OK)):
        raise UsageError(f"{what} {path}: not writable")
    if suffixes and target.suffix.lower() not in suffixes:
        raise UsageError(f"{what} {path}: give a file ending in {', '.join(suffixes)}")
    return path


def _aircraft(args):
    from emodel.params import ParameterError, load_aircraft

    try:
        ac = load_aircraft(args.aircraft)
    except ParameterError as exc:   # the message names the file and the key
        raise UsageError(str(exc)) from None
    if getattr(args, "cell", None):
        try:
            ac = ac.with_cell(args.cell)
        except ParameterError as exc:
            raise UsageError(f"--cell {args.cell}: {exc}") from None
    return ac


def _check_topology(ac, NS, NP):
    d = ac.design
    for label, value, lo, hi in (("NS", NS, d.NS_min, d.NS_max), ("NP", NP, d.NP_min, d.NP_max)):
        if value is not None and not (lo <= value <= hi):
            raise UsageError(f"{label} = {value:g} is outside the design box [{lo}, {hi}] of aircraft {ac.name!r} "
                             f"(a pack needs at least {d.NS_min} cells in series and {d.NP_min} in parallel)")


def _transcription(args):
    if args.ncp is not None and args.scheme not in ("radau", "legendre"):
        raise UsageError("--ncp is for --scheme radau or legendre")
    return {"nfe": args.nfe, "scheme": args.scheme, "ncp": args.ncp}


def _mission(args, ac, dynamic=False):
    """The mission named on the command line, for the topology given there (checked first)."""
    from emodel.mission.library import build_mission

    _check_topology(ac, args.ns, args.np)
    return build_mission(args.mission, ac, NS=args.ns, NP=args.np, esc_model=args.esc_model, dynamic=dynamic,
                         **_transcription(args))


# -- the commands -------------------------------------------------------------------------
def cmd_solve(args):
    _output_path(args.plot, "--plot", FIGURE_SUFFIXES)
    _output_path(args.csv, "--csv")
    ac = _aircraft(args)
    ms = _mission(args, ac, dynamic=args.dynamic)
    if args.dynamic and any(p.scheme == "trapezoidal" for p in ms.phases):
        print("note: --dynamic with the trapezoid: the stiff rotor mode (time constant ~0.04 s) rings from node "
              "to node; --scheme radau (L-stable) damps it (README, Dynamic mode)", file=sys.stderr)
    result = ms.solve(backend=args.backend, check_mesh=args.check_mesh, checks_ahead=True)
    if result.ok:
        if args.plot:
            result.plot(args.plot, title=f"{args.mission}: NS={args.ns}, NP={args.np}")
        if args.csv:
            result.to_csv(args.csv)
    elif args.plot or args.csv:
        print(f"note: no {'figure' if args.plot else 'table'} written: the point is {result.status}",
              file=sys.stderr)
    print(result.to_json() if args.json else result.report())
    return 0 if result.ok else 1


def cmd_describe(args):
    _output_path(args.spy, "--spy", FIGURE_SUFFIXES)
    ac = _aircraft(args)
    ms = _mission(args, ac)
    fmt = "json" if args.json else (args.format or "text")
    print(ms.describe(format=fmt, nodes=args.nodes))
    if args.spy:
        from emodel.mission.describe import spy

        spy(ms, path=args.spy)
    return 0


def cmd_sweep(args):
    _output_path(args.plot, "--plot", FIGURE_SUFFIXES)
    _output_path(args.out, "--out", (".csv", ".parquet", ".pq"))
    from emodel.topology.mission_sweep import mission_sweep

    ac = _aircraft(args)
    d = ac.design
    ns = args.ns or list(range(d.NS_min, d.NS_max + 1))
    np_ = args.np or list(range(d.NP_min, d.NP_max + 1))
    _check_topology(ac, min(ns), min(np_))
    _check_topology(ac, max(ns), max(np_))
    aircraft = ac if args.cell else args.aircraft
    t0 = time.perf_counter()
    df = mission_sweep(args.mission, aircraft, ns=ns, np_=np_, backend=args.backend, esc_model=args.esc_model,
                       jobs=args.jobs, out=args.out, warm_start=not args.no_warm_start,
                       progress=not args.no_progress, plot=args.plot, **_transcription(args))
    wall = time.perf_counter() - t0
    objective = df.attrs["objective"]
    if args.json:
        print(json.dumps({"objective": objective, "points": json.loads(df.to_json(orient="records"))}))
        return 0
    status = df["status"].astype(str)
    ok = status == "optimal"
    infeasible = status.str.startswith("infeasible") | status.str.startswith("screened")
    print(f"{len(df)} points in {wall:.1f} s: {int(ok.sum())} optimal, {int(infeasible.sum())} infeasible, "
          f"{int(status.str.startswith('failed').sum())} failed")
    if ok.any():
        best = df[ok].sort_values("objective", ascending=objective["sense"] == "min").iloc[0]
        full = set(ns) == set(range(d.NS_min, d.NS_max + 1)) and set(np_) == set(range(d.NP_min, d.NP_max + 1))
        what = "integer optimum over the design box" if full else "best grid point"
        print(f"{what}: NS = {int(best['NS'])}, NP = {int(best['NP'])}, {objective['sense']} "
              f"{objective['name']} = {best['objective']:.6g} {objective['units']}")
    if args.out:
        print(f"table: {args.out}")
    return 0


def cmd_design(args):
    _output_path(args.plot, "--plot", FIGURE_SUFFIXES)
    from emodel import cli_campaign

    if cli_campaign.wants_cells(args):
        return cli_campaign.cmd_design_cells(args)
    from emodel.topology.design import design

    ac = _aircraft(args)
    out = design(args.mission, ac, backend=args.backend, esc_model=args.esc_model, progress=not args.no_progress,
                 plot=args.plot, jobs=args.jobs, **_transcription(args))
    if args.plot and out["json"]["interrupted"]:
        print("note: no figure written: the run was interrupted", file=sys.stderr)
    print(json.dumps(out["json"]) if args.json else out["report"])
    if out["json"]["interrupted"]:
        return 130   # as an interrupted command: the answer is the best found so far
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
    print(f"HS071 via {res.solver.name}: {res.solver.termination_condition}, "
          f"f* = {pyo.value(m.obj):.6f} (reference 17.014017), {res.solver.iterations} iterations")
    return 0


COMMANDS = {"solve": cmd_solve, "sweep": cmd_sweep, "design": cmd_design, "describe": cmd_describe, "demo": cmd_demo}


def _command(name):
    from emodel import cli_campaign

    return {**COMMANDS, **cli_campaign.COMMANDS}[name]


def _user_errors():
    """The exception types that mean bad input (one line, exit 2)."""
    from emodel.mission.phase import MissionError
    from emodel.params import ParameterError
    from emodel.topology.sweep import SweepFileError

    return (UsageError, MissionError, ParameterError, SweepFileError)


def _note_local_file(mission):
    """A ready mission's name wins over a file of the same name in the working folder's missions/:
    say so when that file differs, so that nobody reads the ready mission's answer as their own."""
    from emodel.mission.library import ready_missions

    ready = ready_missions().get(str(mission))
    local = Path("missions") / f"{mission}.py"
    if ready is not None and local.is_file() and local.resolve() != ready.resolve() \
            and local.read_bytes() != ready.read_bytes():
        print(f"note: --mission {mission} is the ready mission ({ready}), not ./{local}, which differs; "
              f"give --mission {local} to use that file", file=sys.stderr)


def main(argv=None):
    try:
        args = build_parser().parse_args(argv)
        if getattr(args, "mission", None):
            _note_local_file(args.mission)
        return _command(args.command)(args)
    except KeyboardInterrupt:
        try:
            print("interrupted", file=sys.stderr)
        except BaseException:  # noqa: BLE001  (a second Ctrl-C, or stderr gone: end quietly all the same)
            pass
        return 130
    except BrokenPipeError:
        # the reader went away (`describe | head`): end quietly, as a Unix tool does
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except Exception as exc:
        if isinstance(exc, UsageError) or isinstance(exc, _user_errors()):
            print(f"error: {exc}", file=sys.stderr)
            return 2
        raise


GC_THRESHOLD = (50_000, 10, 10)   # objects allocated between young collections, then Python's ratios


def run(argv=None):
    """The command line's entry point (``emodel`` and ``python -m emodel``): :func:`main`, then an
    exit that skips the interpreter's teardown.

    Freeing a solved mission's Pyomo model and CasADi functions object by object took 0.5 s of the
    main job's 5.6 s (measured: the end of ``main`` to the end of the process, 0.50 and 0.59 s;
    0.03 s this way).  The output is flushed and the ``atexit`` handlers run (temporary folders,
    logging, process pools), as at a normal exit; only the freeing of objects is skipped, as
    mypy's command line does.  An exception that escapes :func:`main` (a bug) ends the normal
    way, with its traceback; so does a run under a profiler or a tracer (``python -m cProfile``).

    The cycle collector: a command builds one large model and then mostly solves.  With Python's
    default thresholds (700, 10, 10) it ran some 100-140 times after the imports of ``design``,
    0.12-0.15 s (measured with ``gc.callbacks``: ``scripts/bench_speed.py --part main``); here the
    objects that exist at the start (the imported modules) are frozen out of its scans and it runs
    every :data:`GC_THRESHOLD` allocations (once, 0.03 s).
    """
    gc.freeze()
    gc.set_threshold(*GC_THRESHOLD)
    code = main(argv)
    if sys.getprofile() is not None or sys.gettrace() is not None:
        sys.exit(code)   # under a profiler or debugger, which write their reports at the normal exit
    try:   # the work is done and its output written: a late Ctrl-C has nothing left to interrupt
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:   # not the main thread
        pass
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (BrokenPipeError, OSError, ValueError):   # the reader went away, or the stream is closed
            pass
    atexit._run_exitfuncs()
    os._exit(0 if code is None else code if isinstance(code, int) else 1)   # as sys.exit(code) would


if __name__ == "__main__":
    run()
