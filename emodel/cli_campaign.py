"""Command line of the cell choice and the campaigns (issue 11): ``design --cells``,
``pareto`` and ``campaign``.  Hooked into ``emodel.cli``; kept apart so that
the single-mission commands stay small.

    python -m emodel design --mission max_range --cells all --max-pack-mass 12 [--plot cells.png]
    python -m emodel pareto --missions max_range,climb [--cells ...] [--json] [--plot front.png]
    python -m emodel campaign range_with_climb_and_reserve [--cells all] [--json]   (or a campaign .py file)
"""
from __future__ import annotations

import argparse
import json
import sys


def _positive_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def _cell_names(text):
    if not text.strip():
        raise argparse.ArgumentTypeError("give 'all' or a comma list of catalogue cells, got an empty string")
    return text


def _cell_choice(p):
    from emodel.cli import _positive_int

    p.add_argument("--cells", type=_cell_names, default=None, metavar="all|NAME,NAME",
                   help="choose the cell as well: 'all' catalogue cells or a comma list (emodel/data/cells.toml)")
    p.add_argument("--max-pack-mass", type=_positive_float, default=None, metavar="KG",
                   help="pack limit: mass of the cells, NS NP m_C (replaces the box's NP_max; sets NS NP <= N)")
    p.add_argument("--max-pack-voltage", type=_positive_float, default=None, metavar="V",
                   help="pack limit: voltage at full charge, NS U_full (replaces the box's NS_max)")
    p.add_argument("--max-cells", type=_positive_int, default=None, metavar="N",
                   help="pack limit: number of cells NS NP (replaces the box's NP_max; sets NS NP <= N)")


def _without_mission(p):
    """``_common`` gives every command --mission; these commands name their missions otherwise."""
    for action in p._actions:
        if "--mission" in action.option_strings:
            action.help = argparse.SUPPRESS
            action.default = None


def add_parsers(sub, *, common, design):
    """Add this module's subcommands to ``sub`` and its options to the ``design`` parser."""
    _cell_choice(design)
    design.add_argument("--no-prune", action="store_true",
                        help="with --cells: branch and bound for every cell (no pruning by relaxed bounds)")

    p = sub.add_parser("pareto", help="Pareto front of two missions over integer (cell,) NS, NP")
    common(p)
    _without_mission(p)
    p.add_argument("--missions", required=True, metavar="A,B",
                   help="the two missions (ready names or mission .py files), e.g. max_range,climb")
    _cell_choice(p)
    p.add_argument("--plot", metavar="PNG", help="write the front in objective space")
    p.add_argument("--no-prune", action="store_true",
                   help="with --cells: compute every cell's front (no pruning by ideal points)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("campaign", help="one pack for several missions: a campaign file's integer design")
    common(p)
    _without_mission(p)
    p.add_argument("file", metavar="CAMPAIGN",
                   help="a ready campaign (range_with_climb_and_reserve, range_and_climb_weighted) or a path to a "
                        "campaign .py file")
    _cell_choice(p)
    p.add_argument("--plot", metavar="PNG", help="with --cells: each cell's best; otherwise the trajectories")
    p.add_argument("--no-prune", action="store_true", help="with --cells: branch and bound for every cell")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _limits(args):
    from emodel.cli import UsageError
    from emodel.topology.pack_limits import PackLimits

    try:
        return PackLimits(max_mass=args.max_pack_mass, max_voltage=args.max_pack_voltage, max_cells=args.max_cells)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _cells(args, ac):
    """The catalogue cells of --cells, or the aircraft's own cell."""
    from emodel.cli import UsageError
    from emodel.params import ParameterError
    from emodel.topology.cells import catalogue_names

    if not args.cells:
        return [ac.cell]
    if args.cell:
        raise UsageError("give --cell NAME (one cell) or --cells LIST (choose among cells), not both")
    try:
        return catalogue_names(args.cells)
    except (ParameterError, ValueError) as exc:
        raise UsageError(f"--cells {args.cells}: {exc}") from None


def _refuse_mission(args, command):
    from emodel.cli import UsageError

    if args.mission is not None:
        raise UsageError(f"`{command}` does not take --mission; "
                         + ("name the two missions with --missions A,B" if command == "pareto"
                            else "the campaign file names its missions"))


def wants_cells(args) -> bool:
    """True when ``design`` was asked to choose the cell as well, or to respect pack limits."""
    return bool(args.cells) or _limits(args).stated


def _checked_limits(limits, ac, cells):
    from emodel.cli import UsageError

    usable = []
    for cell in cells:
        try:
            limits.box(ac.with_cell(cell))
            usable.append(cell)
        except ValueError as exc:
            if len(cells) == 1:
                raise UsageError(str(exc)) from None
    if not usable:
        raise UsageError(f"the pack limits ({limits.describe(ac.cell)}) leave no design for any cell; raise them")


def cmd_design_cells(args):
    from emodel.cli import FIGURE_SUFFIXES, _aircraft, _output_path, _transcription
    from emodel.mission.library import build_mission
    from emodel.topology.cells import design_cells

    _output_path(args.plot, "--plot", FIGURE_SUFFIXES)
    ac = _aircraft(args)
    cells, limits = _cells(args, ac), _limits(args)
    _checked_limits(limits, ac, cells)
    transcription = _transcription(args)
    build_mission(args.mission, ac, esc_model=args.esc_model, **transcription)   # a bad file fails here, unsolved

    def build(aircraft):
        return build_mission(args.mission, aircraft, esc_model=args.esc_model, **transcription)

    from emodel.topology.forked import resolve_jobs

    out = design_cells(build, ac, cells, limits=limits, backend=args.backend, prune=not args.no_prune,
                       progress=not args.no_progress, jobs=resolve_jobs(args.jobs))
    if args.plot and out["json"]["chosen"] is not None:
        from emodel.topology.choice_plots import plot_cells

        plot_cells(out["json"], args.plot, title=f"{args.mission}: best design of each cell ({ac.name})")
    print(json.dumps(out["json"]) if args.json else out["report"])
    if out["json"]["interrupted"]:
        return 130   # as an interrupted command: the answer covers only the cells searched
    return 0 if out["json"]["chosen"] is not None else 1


def cmd_pareto(args):
    from emodel.cli import FIGURE_SUFFIXES, UsageError, _aircraft, _output_path
    from emodel.mission.library import build_mission
    from emodel.topology.pareto import pareto_front

    _refuse_mission(args, "pareto")
    _output_path(args.plot, "--plot", FIGURE_SUFFIXES)
    missions = [m.strip() for m in args.missions.split(",") if m.strip()]
    if len(missions) != 2 or missions[0] == missions[1]:
        raise UsageError(f"--missions takes two different missions, e.g. max_range,climb; got {args.missions!r}")
    if args.ncp is not None and args.scheme not in ("radau", "legendre"):
        raise UsageError("--ncp is for --scheme radau or legendre")
    ac = _aircraft(args)
    cells, limits = _cells(args, ac), _limits(args)
    _checked_limits(limits, ac, cells)
    for mission in missions:
        build_mission(mission, ac, esc_model=args.esc_model)   # a bad name or file fails here, unsolved
    out = pareto_front(ac, missions, cells=cells if args.cells else None, nfe=args.nfe, scheme=args.scheme,
                       ncp=args.ncp, esc_model=args.esc_model, backend=args.backend, limits=limits,
                       prune=not args.no_prune, progress=not args.no_progress)
    interrupted = bool(out["json"]["interrupted"])
    if args.plot and out["json"]["front"] and not interrupted:
        from emodel.topology.choice_plots import plot_front

        plot_front(out["json"], args.plot)
    elif args.plot and interrupted:
        print("note: no figure written: the run was interrupted, the front is not complete", file=sys.stderr)
    print(json.dumps(out["json"]) if args.json else out["report"])
    if interrupted:
        return 130   # as an interrupted command: the answer covers only what was searched
    return 0 if out["json"]["front"] else 1


def cmd_campaign(args):
    from emodel.cli import FIGURE_SUFFIXES, _aircraft, _output_path, _transcription
    from emodel.topology.campaign_files import build_campaign
    from emodel.topology.cells import design_cells
    from emodel.topology.design import solve_fixed
    from emodel.topology.targets import campaign_design, limited, set_references

    _refuse_mission(args, "campaign")
    _output_path(args.plot, "--plot", FIGURE_SUFFIXES)
    ac = _aircraft(args)
    cells, limits = _cells(args, ac), _limits(args)
    _checked_limits(limits, ac, cells)
    transcription = _transcription(args)

    def build(aircraft):
        return build_campaign(args.file, aircraft, esc_model=args.esc_model, **transcription)

    probe = build(ac)   # a bad file fails here, before any solve
    if not args.cells:
        out = campaign_design(limited(build, ac, limits), backend=args.backend, limits=limits,
                              progress=not args.no_progress, keep_on_interrupt=True)
        result = out["result"]
        if args.plot and out["json"]["interrupted"]:
            print("note: no figure written: the run was interrupted", file=sys.stderr)
        elif args.plot and result is not None and result.ok:
            from emodel.mission.plots import plot_trajectories

            plot_trajectories(list(result.missions.values()), path=args.plot, labels=list(result.missions),
                              title=f"{probe.model.name}: NS = {out['json']['integer']['NS']}, "
                                    f"NP = {out['json']['integer']['NP']} ({ac.cell.name})")
        print(json.dumps(out["json"]) if args.json else out["report"])
        if out["json"]["interrupted"]:
            return 130   # as an interrupted command: the answer is the best found so far
        return 0 if out["json"]["integer"] is not None else 1

    # the cell as a choice: a weighted campaign's references are the aircraft's own cell's optima, one set
    # for every cell, so that the normalised losses compare across cells
    references, _ = set_references(limited(build, ac, limits), backend=args.backend, limits=limits,
                                   progress=not args.no_progress) if probe.weighting else ({}, None)

    def build_referenced(aircraft):
        campaign = build(aircraft)
        for name, r in references.items():
            campaign.set_reference(name, r["value"])
        return campaign

    out = design_cells(build_referenced, ac, cells, limits=limits, backend=args.backend, prune=not args.no_prune,
                       progress=not args.no_progress)
    j = out["json"]
    if references:
        j["references"] = {"cell": ac.cell.name, **references}
    report = out["report"]
    chosen = next((e for e in out["entries"] if e.status == "chosen"), None)
    if chosen is not None:
        result, _ = solve_fixed(chosen.problem.ms, chosen.bnb.point["NS"], chosen.bnb.point["NP"],
                                backend=args.backend)
        j["chosen"]["campaign"] = result.as_dict()
        report += "\n\n" + result.report()
        if args.plot:
            from emodel.topology.choice_plots import plot_cells

            plot_cells(j, args.plot, title=f"{probe.model.name}: best design of each cell ({ac.name})")
    print(json.dumps(j) if args.json else report)
    return 0 if chosen is not None else 1


COMMANDS: dict = {"pareto": cmd_pareto, "campaign": cmd_campaign}

