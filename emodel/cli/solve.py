"""``solve``, ``describe`` and ``demo``: one mission at one topology, its formulation, the demo NLP."""
from __future__ import annotations

import argparse
import sys

from emodel.cli.options import (
    BACKENDS, FIGURE_SUFFIXES, add_common, add_mesh, aircraft, check_topology, emit, output_path, solver_settings,
    transcription, write_output,
)


def cell_count(text):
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


def add_solve(sub):
    p = sub.add_parser("solve", help="solve one mission for one topology")
    add_common(p)
    add_mesh(p)
    p.add_argument("--ns", type=cell_count, required=True, help="cells in series (an integer)")
    p.add_argument("--np", type=cell_count, required=True, help="cells in parallel (an integer)")
    p.add_argument("--dynamic", action="store_true",
                   help="filtered-current, rotor-inertia and speed-controller states on (use --scheme radau: "
                        "the trapezoid rings on the stiff rotor mode)")
    p.add_argument("--check-mesh", action="store_true",
                   help="after the solve, solve once more with every element of the final mesh halved and say how "
                        "far the objective moves (for this local optimum)")
    p.add_argument("--plot", metavar="PNG", help="write the time histories (Fig. 12 analogue)")
    p.add_argument("--csv", metavar="CSV", help="write the trajectory table")
    p.set_defaults(run=cmd_solve)


def add_describe(sub):
    p = sub.add_parser("describe", help="print the formulation of a mission (teaching)")
    add_common(p)
    p.add_argument("--ns", type=cell_count, default=10)
    p.add_argument("--np", type=cell_count, default=6)
    p.add_argument("--format", choices=("text", "markdown", "json"), default=None,
                   help="text (default), Markdown with LaTeX math, or JSON (--json means json)")
    p.add_argument("--nodes", action="store_true", help="also list every node equation (use a small --nfe)")
    p.add_argument("--spy", metavar="PNG", help="draw the Jacobian and Hessian sparsity patterns")
    p.set_defaults(run=cmd_describe)


def add_demo(sub):
    p = sub.add_parser("demo", help="solve the bundled demo NLP (HS071) through emodel_ipopt")
    p.add_argument("--backend", choices=BACKENDS, default=None)
    p.set_defaults(run=cmd_demo)


def _mission(args, ac, dynamic=False):
    """The mission named on the command line, for the topology given there (checked first)."""
    from emodel.mission.library import build_mission

    check_topology(ac, args.ns, args.np)
    return build_mission(args.mission, ac, NS=args.ns, NP=args.np, dynamic=dynamic,
                         solver=solver_settings(args), **transcription(args))


def cmd_solve(args):
    output_path(args.plot, "--plot", FIGURE_SUFFIXES)
    output_path(args.csv, "--csv")
    ac = aircraft(args)
    ms = _mission(args, ac, dynamic=args.dynamic)
    if args.dynamic and any(p.scheme == "trapezoidal" for p in ms.phases):
        print("note: --dynamic with the trapezoid: the stiff rotor mode (time constant ~0.04 s) rings from node "
              "to node; --scheme radau (L-stable) damps it (README, Dynamic mode)", file=sys.stderr)
    result = ms.solve(check_mesh=args.check_mesh, checks_ahead=True)
    emit(result.to_json() if args.json else result.report())
    if result.ok:
        if args.plot:
            write_output("--plot", args.plot,
                         lambda: result.plot(args.plot, title=f"{args.mission}: NS={args.ns}, NP={args.np}"))
        if args.csv:
            write_output("--csv", args.csv, lambda: result.to_csv(args.csv))
    elif args.plot or args.csv:
        print(f"note: no {'figure' if args.plot else 'table'} written: the point is {result.status}",
              file=sys.stderr)
    return 0 if result.ok else 1


def cmd_describe(args):
    output_path(args.spy, "--spy", FIGURE_SUFFIXES)
    ac = aircraft(args)
    ms = _mission(args, ac)
    fmt = "json" if args.json else (args.format or "text")
    emit(ms.describe(format=fmt, nodes=args.nodes))
    if args.spy:
        from emodel.mission.describe import spy

        write_output("--spy", args.spy, lambda: spy(ms, path=args.spy))
    return 0


def cmd_demo(args):
    import pyomo.environ as pyo

    import emodel.solver  # noqa: F401  (registers emodel_ipopt)

    m = pyo.ConcreteModel(name="hs071")
    m.x = pyo.Var([1, 2, 3, 4], bounds=(1, 5), initialize={1: 1, 2: 5, 3: 5, 4: 1})
    m.prod = pyo.Constraint(expr=m.x[1] * m.x[2] * m.x[3] * m.x[4] >= 25)
    m.sq = pyo.Constraint(expr=sum(m.x[i] ** 2 for i in m.x) == 40)
    m.obj = pyo.Objective(expr=m.x[1] * m.x[4] * (m.x[1] + m.x[2] + m.x[3]) + m.x[3])
    res = pyo.SolverFactory("emodel_ipopt").solve(m, backend=args.backend)
    print(f"HS071 via {res.solver.name}: {res.solver.termination_condition}, "
          f"f* = {pyo.value(m.obj):.6f} (reference 17.014017), {res.solver.iterations} iterations")
    return 0
