"""``design``: the relaxed and the integer-optimal topology of a mission; with ``--cells`` or pack
limits, the cell as a choice too."""
from __future__ import annotations

import json
import sys

from emodel.cli.options import emit, study_notes, write_output
from emodel.cli.options import (
    add_mesh,
    FIGURE_SUFFIXES, add_cell_choice, add_common, add_scheduler, aircraft, cell_list, check_limits, cluster,
    output_path, pack_limits, positive_int, solver_settings, transcription,
)


def add_design(sub):
    p = sub.add_parser("design", help="relaxed and integer-optimal topology (NS, NP) for a mission: the main job")
    add_common(p)
    add_mesh(p)
    p.add_argument("--plot", metavar="PNG", help="write the trajectories of the relaxed and the integer optimum")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="point solves side by side (default: every core; 1: one after another; the results "
                        "are the same)")
    add_scheduler(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_cell_choice(p)
    p.add_argument("--no-prune", action="store_true",
                   help="with --cells: branch and bound for every cell (no heuristic pruning by relaxed estimates)")
    p.set_defaults(run=cmd_design)


def cmd_design(args):
    output_path(args.plot, "--plot", FIGURE_SUFFIXES)
    if args.cells or pack_limits(args).stated:   # the cell as a choice, or a pack within limits
        return cmd_design_cells(args)
    from emodel.studies.design import design

    with cluster(args) as workers:
        out = design(args.mission, aircraft(args), solver=solver_settings(args), progress=not args.no_progress,
                     jobs=workers or args.jobs, **transcription(args))
    emit(json.dumps(out["json"]) if args.json else out["report"])
    if args.plot and out["json"]["interrupted"]:
        print("note: no figure written: the run was interrupted", file=sys.stderr)
    elif args.plot:
        write_output("--plot", args.plot, lambda: _plot_design(out, args.plot, args.mission))
    if out["json"]["interrupted"]:
        return 130   # as an interrupted command: the answer is the best found so far
    return 0 if out["json"]["integer"]["NS"] is not None else 1


def cmd_design_cells(args):
    from emodel.mission.library import build_mission
    from emodel.parallel.forked import resolve_jobs
    from emodel.studies.cells import design_cells

    ac = aircraft(args)
    cells, limits = cell_list(args, ac), pack_limits(args)
    check_limits(limits, ac, cells)
    mesh = transcription(args)
    build_mission(args.mission, ac, **mesh)   # a bad file fails here, unsolved

    def build(aircraft):
        return build_mission(args.mission, aircraft, **mesh)

    with cluster(args) as workers:
        out = design_cells(build, ac, cells, limits=limits, solver=solver_settings(args), prune=not args.no_prune,
                           progress=not args.no_progress, jobs=workers or resolve_jobs(args.jobs))
    study_notes(out, args, ac, compared="the cells' designs", refined=bool((out["json"].get("mesh") or {}).get("final")))
    emit(json.dumps(out["json"]) if args.json else out["report"])
    if args.plot and out["json"]["chosen"] is not None:
        from emodel.studies.choice_plots import plot_cells

        write_output("--plot", args.plot, lambda: plot_cells(out["json"], args.plot, title=f"{args.mission}: best "
                                                             f"design of each cell ({ac.name})"))
    if out["json"]["interrupted"]:
        return 130   # as an interrupted command: the answer covers only the cells searched
    return 0 if out["json"]["chosen"] is not None else 1


def _plot_design(out, path, mission):
    """The trajectories of the relaxed and the integer optimum of ``design``'s answer ``out``."""
    from emodel.mission.plots import plot_trajectories

    j = out["json"]
    shown, labels = [], []
    if out["relaxed"] is not None:
        shown.append(out["relaxed"])
        labels.append(f"relaxed NS={j['relaxed']['NS']:.2f}, NP={j['relaxed']['NP']:.2f}")
    if out["integer"] is not None:
        shown.append(out["integer"])
        labels.append(f"integer NS={j['integer']['NS']}, NP={j['integer']['NP']}")
    plot_trajectories(shown, path=path, labels=labels,
                      title=f"{mission}: relaxed and integer optima ({j['objective']['name']})")
