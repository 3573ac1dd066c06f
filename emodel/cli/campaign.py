"""``pareto`` and ``campaign``: one pack for several missions (issue 11).

    python -m emodel pareto --missions max_range,climb [--cells ...] [--json] [--plot front.png]
    python -m emodel campaign range_with_climb_and_reserve [--cells all] [--json]   (or a campaign .py file)
"""
from __future__ import annotations

import json
import sys

from emodel.cli.options import emit, study_notes, write_output
from emodel.cli.options import (
    FIGURE_SUFFIXES, UsageError, add_cell_choice, add_common, add_mesh, add_scheduler, aircraft, cell_list, check_limits,
    cluster, output_path, pack_limits, solver_settings, transcription,
)


def add_pareto(sub):
    p = sub.add_parser("pareto", help="Pareto front of two missions over integer (cell,) NS, NP")
    add_common(p, mission=False)
    p.add_argument("--missions", required=True, metavar="A,B",
                   help="the two missions (ready names or mission .py files), e.g. max_range,climb")
    add_cell_choice(p)
    p.add_argument("--plot", metavar="PNG", help="write the front in objective space")
    p.add_argument("--no-prune", action="store_true",
                   help="with --cells: compute every cell's front (no pruning by ideal points)")
    add_mesh(p)
    add_scheduler(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=cmd_pareto)


def add_campaign(sub):
    p = sub.add_parser("campaign", help="one pack for several missions: a campaign file's integer design")
    add_common(p, mission=False)
    p.add_argument("file", metavar="CAMPAIGN",
                   help="a ready campaign (range_with_climb_and_reserve, range_and_climb_weighted) or a path to a "
                        "campaign .py file")
    add_cell_choice(p)
    p.add_argument("--plot", metavar="PNG", help="with --cells: each cell's best; otherwise the trajectories")
    p.add_argument("--no-prune", action="store_true", help="with --cells: branch and bound for every cell")
    add_mesh(p)
    add_scheduler(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=cmd_campaign)


def _refuse_mission(args, command):
    if args.mission is not None:
        raise UsageError(f"`{command}` does not take --mission; "
                         + ("name the two missions with --missions A,B" if command == "pareto"
                            else "the campaign file names its missions"))


def cmd_pareto(args):
    from emodel.mission.library import build_mission
    from emodel.studies.pareto import pareto_front

    _refuse_mission(args, "pareto")
    output_path(args.plot, "--plot", FIGURE_SUFFIXES)
    missions = [m.strip() for m in args.missions.split(",") if m.strip()]
    if len(missions) != 2 or missions[0] == missions[1]:
        raise UsageError(f"--missions takes two different missions, e.g. max_range,climb; got {args.missions!r}")
    mesh = transcription(args)
    ac = aircraft(args)
    cells, limits = cell_list(args, ac), pack_limits(args)
    check_limits(limits, ac, cells)
    for mission in missions:
        build_mission(mission, ac)   # a bad name or file fails here, unsolved
    with cluster(args) as workers:
        out = pareto_front(ac, missions, cells=cells if args.cells else None, solver=solver_settings(args),
                           limits=limits, prune=not args.no_prune,
                           progress=not args.no_progress, jobs=workers or 1, **mesh)
    interrupted = bool(out["json"]["interrupted"])
    study_notes(out, args, ac, compared="the front's designs", refined=out["json"]["mesh"]["front_refined"])
    emit(json.dumps(out["json"]) if args.json else out["report"])
    if args.plot and out["json"]["front"] and not interrupted:
        from emodel.studies.choice_plots import plot_front

        write_output("--plot", args.plot, lambda: plot_front(out["json"], args.plot))
    elif args.plot and interrupted:
        print("note: no figure written: the run was interrupted, the front is not complete", file=sys.stderr)
    if interrupted:
        return 130   # as an interrupted command: the answer covers only what was searched
    return 0 if out["json"]["front"] else 1


def cmd_campaign(args):
    from emodel.mission.campaign_files import build_campaign
    from emodel.studies.campaign_design import campaign_design, limited

    _refuse_mission(args, "campaign")
    output_path(args.plot, "--plot", FIGURE_SUFFIXES)
    ac = aircraft(args)
    cells, limits = cell_list(args, ac), pack_limits(args)
    check_limits(limits, ac, cells)
    mesh = transcription(args)
    del mesh["mesh"], mesh["mesh_tol"]   # the starting meshes; refinement is campaign_design's

    def build(aircraft):
        return build_campaign(args.file, aircraft, **mesh)

    probe = build(ac)   # a bad file fails here, before any solve
    if args.cells:
        return _campaign_cells(args, build, ac, cells, limits, title=probe.model.name)
    with cluster(args) as workers:
        out = campaign_design(limited(build, ac, limits), solver=solver_settings(args), limits=limits,
                              progress=not args.no_progress, keep_on_interrupt=True, jobs=workers or 1,
                              mesh=args.mesh, mesh_tol=args.mesh_tol,
                              rebuild=lambda aircraft: limited(build, aircraft, limits))
    result = out["result"]
    study_notes(out, args, ac, compared="the designs", refined=out["json"]["mesh"]["mode"] == "auto")
    emit(json.dumps(out["json"]) if args.json else out["report"])
    if args.plot and out["json"]["interrupted"]:
        print("note: no figure written: the run was interrupted", file=sys.stderr)
    elif args.plot and result is not None and result.ok:
        from emodel.mission.plots import plot_trajectories

        write_output("--plot", args.plot, lambda: plot_trajectories(
            list(result.missions.values()), path=args.plot, labels=list(result.missions),
            title=f"{probe.model.name}: NS = {out['json']['integer']['NS']}, NP = {out['json']['integer']['NP']} "
                  f"({ac.cell.name})"))
    if out["json"]["interrupted"]:
        return 130   # as an interrupted command: the answer is the best found so far
    return 0 if out["json"]["integer"] is not None else 1


def _campaign_cells(args, build, ac, cells, limits, title):
    from emodel.studies.cells import design_campaign_cells

    with cluster(args) as workers:
        out = design_campaign_cells(build, ac, cells, limits=limits, solver=solver_settings(args),
                                    prune=not args.no_prune, progress=not args.no_progress, jobs=workers or 1,
                                    mesh=args.mesh, mesh_tol=args.mesh_tol)
    refined = (out["json"].get("mesh") or {}).get("mode") == "auto"   # its report says how, or why not
    study_notes(out, args, ac, compared="the cells' designs", refined=refined)
    emit(json.dumps(out["json"]) if args.json else out["report"])
    if args.plot and out["result"] is not None:
        from emodel.studies.choice_plots import plot_cells

        write_output("--plot", args.plot,
                     lambda: plot_cells(out["json"], args.plot, title=f"{title}: best design of each cell ({ac.name})"))
    if out["json"]["interrupted"] or out["json"].get("interrupted_in"):
        return 130   # as an interrupted command: the answer covers only what was searched
    return 0 if out["result"] is not None else 1
