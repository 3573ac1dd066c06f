"""The cell as a design variable: the best (cell, NS, NP) of a mission or a campaign (issue 11 s.2).

The cell is a categorical choice; for each cell the design box follows the
cell through the pack limits (``emodel.studies.pack_limits``) and NS, NP
are integers.  The answer is the best over the cells of each cell's own
integer optimum (branch and bound and the integer polish, as ``design``).

Relaxed values and pruning.  Each cell's relaxed optimum (NS, NP continuous in
its box) is first *estimated* from a few starts
(``campaign_design.relaxed_estimate``).  The trajectory NLP is nonconvex, so
each start ends in a local optimum and the estimate bounds nothing: it has
been measured below its own cell's integer optimum on a maximisation.  Cells
are taken best estimate first; a cell whose estimate is worse than the best
integer objective found so far by more than a margin (5 % by default) is
ruled out without a branch and bound.  That pruning is **heuristic**, and the
report and the JSON say so (``pruning.heuristic``); ``prune=False``
(``design --cells ... --no-prune``) pays the branch and bound for every cell
instead, and the slow suite checks that it chooses the same design.
Once a cell's integer optimum is known, its relaxed value is the best of the
estimate, the integer optimum's own trajectory with NS, NP freed
(``design.freed_relaxations``, as ``design`` does) and the integer optimum
itself: what ``design`` reports for that cell, never worse than its integer
optimum.
"""
from __future__ import annotations

import dataclasses

from emodel.mission.mission import Mission
from emodel.search.bnb import NodeResult
from emodel.studies.campaign_design import (
    ReferencesInterrupted, TargetProblem, built_with, limited, mesh_at_design, relaxed_estimate, set_references,
)
from emodel.studies.design import (
    CERTIFICATE, FREED, freed_relaxations, integer_design, node_result, on_final_mesh, solve_fixed,
)
from emodel.studies.pack_limits import PackLimits
from emodel.studies.reports import campaign_mesh_line, cells_report
from emodel.studies.thermal import study_without, temperature, thermal_design

# A relaxed estimate of this NLP can fall short of its own cell's integer optimum: range over NS is
# bumpy (climb-and-glide), and the relaxation settles in the nearest hump.  The largest shortfall
# measured (docs/cells_and_campaigns.md; issue 22: 0.6-4.6 % on max_range) sets the default margin.
PRUNE_MARGIN = 0.05
PRUNING = ("heuristic: a cell is ruled out when its relaxed estimate (the best of a few local optima of a nonconvex "
           "NLP, not a bound: it can fall short of the cell's own integer optimum) is worse than the best integer "
           "design found by more than the margin; --no-prune solves every cell")
NOT_SEARCHED = "not searched: the run was interrupted (Ctrl-C)"
ITSELF = "the integer optimum itself (every relaxed solve ended at a worse local optimum)"


def catalogue_names(text) -> list[str]:
    """'all' or a comma list of catalogue cells -> their names (unknown ones raise ParameterError)."""
    from emodel.params import cell_catalogue, load_cell

    if text.strip() == "all":
        return list(cell_catalogue())
    names = [n.strip() for n in text.split(",") if n.strip()]
    for name in names:
        load_cell(name)
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"cell {', '.join(repeated)} given twice")
    if not names:
        raise ValueError("no cell named; give 'all' or a comma list of catalogue cells")
    return names


@dataclasses.dataclass
class CellEntry:
    """One cell's part of the search."""

    cell: object                 # emodel.params.Cell
    aircraft: object = None      # the aircraft with this cell and its box
    problem: TargetProblem | None = None
    estimate: object = None      # NodeResult of the relaxed estimate, which ordered and pruned the cells
    starts: int = 0              # the estimate's starts
    relaxed: object = None       # NodeResult of the best relaxed value known (after a search: see relaxed_from)
    relaxed_from: str = ""       # where ``relaxed`` came from
    bnb: object = None           # BnBResult, None if pruned
    status: str = "pending"      # chosen | solved | pruned | infeasible | no design | interrupted
    message: str = ""

    @property
    def objective(self):
        return self.bnb.objective if self.bnb is not None and self.bnb.point else None


def relaxed_after_search(problem, estimate, point, objective):
    """A target's relaxed value once its integer optimum ``point`` (objective ``objective``) is known, as
    ``design`` reports it: the best of the ``estimate`` (a NodeResult), the integer optimum's own
    trajectory with NS, NP freed (``design.freed_relaxations``) and the integer optimum itself, so
    never worse than it.  Returns (NodeResult, where it came from: FREED, ITSELF or None for the
    estimate)."""
    better = problem.ms.objective_info.better
    integer = problem.result_at(point)
    integer.restore()   # its trajectory into the model (a Result or a CampaignResult)
    best, where = estimate, None
    for result, runs in freed_relaxations(problem.ms, problem.ms.values(), objective):
        problem.ipopt_runs += runs
        problem.evaluations += 1
        node = node_result(result, problem)
        if node.ok and (best is None or not best.ok or better(node.objective, best.objective)):
            best, where = node, FREED
    return at_least_integer(best, where, point, objective, better)


def at_least_integer(relaxed, where, point, objective, better):
    """(relaxed, where), or the integer point itself when ``relaxed`` is worse than its ``objective`` (or
    missing): a point of the relaxation too, so the best relaxed value known is never below it."""
    if relaxed is None or not relaxed.ok or better(objective, relaxed.objective):
        return NodeResult("optimal", objective, {k: float(v) for k, v in point.items()}, None, ""), ITSELF
    return relaxed, where


def design_cells(build, aircraft, cells, *, limits=None, solver=None, prune=True, prune_margin=PRUNE_MARGIN,
                 progress=False, jobs=1):
    """The best (cell, NS, NP): ``build(aircraft)`` gives the Mission or Campaign to design for an
    aircraft (its mesh chosen), ``cells`` are catalogue names or Cells.  A cell is pruned when its
    relaxed estimate is worse than the best integer objective so far by more than ``prune_margin``
    (relative): a heuristic (module docstring).  Returns a dict with 'json', 'report' and 'entries' (one CellEntry per cell, best
    first).  ``jobs``: point solves side by side (see emodel.parallel.forked; the same results).

    An ``aircraft`` that models the cells' temperature: the same search runs again without it, and
    ``json['thermal']`` says whether the limit binds at the chosen design and what the search chose
    without it (emodel.studies.thermal).  ``solver``: the backend and IPOPT options of every solve
    (emodel.solver.SolverSettings or a backend name; None: as ``build`` makes its problems)."""
    build = built_with(build, solver)

    def search(aircraft):
        return _search_cells(build, aircraft, cells, limits=limits, prune=prune, prune_margin=prune_margin,
                             progress=progress, jobs=jobs)

    out = search(aircraft)
    chosen = next((e for e in out["entries"] if e.status == "chosen"), None)
    if aircraft.thermal_enabled and _complete(out["json"]):
        without = study_without(search, aircraft)
        _add_thermal(out, chosen.problem.result_at(chosen.bnb.point), without)
    if chosen is not None and _complete(out["json"]):
        _refine_chosen(out, chosen, build, limits or PackLimits(), jobs)
    out["report"] = cells_report(out["json"])
    return out


def _refine_chosen(out, chosen, build, limits, jobs):
    """The chosen design refined and compared with its integer neighbours (in its cell's box, within the
    limits) on its final mesh, as ``design`` does (emodel.studies.design.on_final_mesh), on the mission
    built again for the chosen cell: ``json['mesh']``.  The cells were compared on the starting mesh.
    Nothing for a campaign (design_campaign_cells) or a mission whose mesh is fixed."""
    ms = build(chosen.aircraft)
    if not isinstance(ms, Mission) or not ms.mesh.adaptive:
        return
    problem = TargetProblem(ms, limits, jobs)
    point = {k: int(v) for k, v in chosen.bnb.point.items()}
    try:
        final = on_final_mesh(problem, point, float(chosen.bnb.objective), ms.mesh)
    except KeyboardInterrupt:
        out["json"]["mesh"] = {"mode": ms.mesh.mode, "final": None, "interrupted": True}
        return
    entry = None
    if final.result is not None and final.result.ok:
        entry = {**final.answer(problem.variables, sum(p.nfe for p in ms.phases)), "cell": chosen.cell.name}
    out["json"]["mesh"] = {"mode": ms.mesh.mode, "tol": ms.mesh.tol, "final": entry,
                           "status": "optimal" if entry else (final.result.status if final.result else "failed")}


def _each_cell_temperature(out):
    """Each cell's integer optimum's hottest cell (``json['cells'][i]['thermal']``: T_cell_max, on_limit),
    read off the solves the search made."""
    rows = {r["cell"]: r for r in out["json"]["cells"]}
    for e in out["entries"]:
        if e.objective is not None:
            t = temperature(e.problem.result_at(e.bnb.point))
            rows[e.cell.name]["thermal"] = {"T_cell_max": t["T_cell_max"], "on_limit": t["on_limit"]}


def _complete(j) -> bool:
    """A search over cells that chose a design and was not interrupted."""
    return j["chosen"] is not None and not j["interrupted"] and not j.get("interrupted_in")


def _add_thermal(out, result, without):
    """``out['json']['thermal']``: the chosen design's ``result`` against ``without``, the same study's
    answer on the aircraft without the temperature (or None: interrupted)."""
    def entry(j):
        if j["chosen"] is None:
            return {"cell": None, "NS": None, "NP": None, "objective": {"value": None},
                    "status": "no cell has a feasible integer design"}
        c = j["chosen"]
        design = {"cell": c["cell"], "NS": c["NS"], "NP": c["NP"], "objective": c["objective"], "status": "chosen"}
        if "campaign" in c:   # a campaign's: each mission's own objective, and its references
            design["missions"] = c["campaign"]["missions"]
        if j.get("references"):
            design["references"] = {n: r["value"] for n, r in j["references"].items() if n != "cell"}
        return design

    j = out["json"]
    j["thermal"] = thermal_design(result, entry(j), without and entry(without["json"]),
                                  ipopt_runs=without and without["json"]["effort"]["ipopt_runs"])
    _each_cell_temperature(out)


def _search_cells(build, aircraft, cells, *, limits, prune, prune_margin, progress, jobs):
    """design_cells' search on ``aircraft`` as it is (with or without the temperature)."""
    from emodel.params import load_cell

    limits = limits or PackLimits()
    entries, interrupted, in_part, stage = [], [], [], None
    cells = [load_cell(cell) if isinstance(cell, str) else cell for cell in cells]
    for position, cell in enumerate(cells):
        entry = CellEntry(cell)
        ac = aircraft.with_cell(cell)
        try:
            limits.box(ac)
        except ValueError as exc:
            entry.status, entry.message = "no design", str(exc)
            entries.append(entry)
            continue
        target = limited(build, ac, limits)
        entry.aircraft = target.aircraft
        entry.problem = TargetProblem(target, limits, jobs)
        try:
            entry.estimate, entry.starts = relaxed_estimate(entry.problem)
            entry.relaxed = entry.estimate
        except KeyboardInterrupt:   # Ctrl-C before any branch and bound: no cell is searched
            stage = "the relaxed estimates"
            entries += [entry, *map(CellEntry, cells[position + 1:])]
            interrupted = [e for e in entries if e.status == "pending"]
            for e in interrupted:
                e.status, e.message = "interrupted", NOT_SEARCHED
            break
        entries.append(entry)

    info = next((e.problem.ms.objective_info for e in entries if e.problem is not None), None)
    sense = info.sense if info is not None else "max"
    sign = -1.0 if sense == "max" else 1.0
    # best estimate first; cells whose relaxation failed estimate nothing and are searched last
    order = [] if stage else sorted([e for e in entries if e.problem is not None],
                                    key=lambda e: (not e.estimate.ok,
                                                   sign * e.estimate.objective if e.estimate.ok else 0.0))
    best = None
    for position, entry in enumerate(order):
        if prune and best is not None and entry.estimate.ok and info.better(best.objective, entry.estimate.objective,
                                                                            rtol=prune_margin):
            entry.status = "pruned"
            entry.message = (f"heuristic: its relaxed estimate {entry.estimate.objective:.6g} is more than "
                             f"{100 * prune_margin:g} % worse than {best.objective:.6g} ({best.cell.name}); "
                             "an estimate, not a bound")
            continue
        try:
            entry.bnb = integer_design(entry.problem.ms, progress=progress, problem=entry.problem,
                                       keep_on_interrupt=True)
        except KeyboardInterrupt:   # Ctrl-C outside the search itself: nothing of this cell is kept
            entry.bnb = None
        if entry.bnb is None or entry.bnb.status == "interrupted":
            # Ctrl-C: keep the cells searched and this one's best design so far; the rest are not searched
            stage, interrupted = "the branch and bound", order[position:]
            for e in interrupted:
                e.status, e.message = "interrupted", NOT_SEARCHED
            if entry.bnb is not None:
                in_part = [entry]
                entry.message = ("searched in part: its branch and bound was interrupted (Ctrl-C); "
                                 + ("its best design so far is kept" if entry.bnb.point else "no design found yet"))
                if entry.bnb.point:
                    entry.relaxed, entry.relaxed_from = at_least_integer(entry.estimate, None, entry.bnb.point,
                                                                         entry.bnb.objective, info.better)
                    if best is None or info.better(entry.bnb.objective, best.objective):
                        best = entry
            break
        if entry.bnb.point is None:
            entry.status, entry.message = "infeasible", f"no feasible integer design ({entry.bnb.status})"
            continue
        entry.status = "solved"
        if best is None or info.better(entry.bnb.objective, best.objective):
            best = entry
        try:
            entry.relaxed, entry.relaxed_from = relaxed_after_search(entry.problem, entry.estimate, entry.bnb.point,
                                                                     entry.bnb.objective)
        except KeyboardInterrupt:   # in the relaxed solve after the search: this cell's search is complete
            entry.relaxed, entry.relaxed_from = at_least_integer(entry.estimate, None, entry.bnb.point,
                                                                 entry.bnb.objective, info.better)
            stage, interrupted = "the branch and bound", order[position + 1:]
            for e in interrupted:
                e.status, e.message = "interrupted", NOT_SEARCHED
            break
    warnings = []
    if best is not None:
        best.status = "chosen"
        try:   # the incumbent was evaluated, so this solves nothing
            warnings = best.problem.result_at(best.bnb.point).warnings()   # its checks, as design reports them
        except KeyboardInterrupt:
            stage = stage or "the checks of the chosen design"
    def rank(e):   # integer optima first, then the estimates of pruned cells, then the rest
        if e.objective is not None:
            return (0, sign * e.objective)
        if e.relaxed is not None and e.relaxed.ok:
            return (1, sign * e.relaxed.objective)
        return (2, 0.0)

    ranked = sorted(entries, key=rank)
    out = _json(ranked, best, sense, limits, prune, prune_margin)
    if out["chosen"] is not None:
        out["chosen"]["warnings"] = warnings
    out["interrupted"] = [e.cell.name for e in interrupted]
    if stage:
        out["searched_in_part"], out["interrupted_in"] = [e.cell.name for e in in_part], stage
    return {"json": out, "report": cells_report(out), "entries": ranked}


def design_campaign_cells(build, aircraft, cells, *, limits=None, solver=None, prune=True, progress=False, jobs=1,
                          mesh=None, mesh_tol=None):
    """The best (cell, NS, NP) of a campaign (``build(aircraft)`` gives it for an aircraft, its mesh chosen):
    :func:`design_cells`, and the campaign solved at the chosen design.  A weighted campaign's references
    are the aircraft's own cell's optima, one set for every cell, so that the normalised losses compare
    across cells.  Returns design_cells' dict, its 'json' with the chosen design's campaign solution
    (``json['chosen']['campaign']``) and the references, its 'report' with that solution's, and 'result':
    the chosen design's CampaignResult (None when no cell has a design).  Ctrl-C in the references:
    those found, no cell searched; in the solve at the chosen design: the design, no solution there
    (``json['interrupted_in']`` says which).  An ``aircraft`` that models the cells' temperature: as
    :func:`design_cells`, the whole study (references included) again without it (on the starting
    meshes, where the two compare).  ``solver``: as for :func:`design_cells`.

    ``mesh`` ('auto', the default: the missions' own, or 'fixed'), ``mesh_tol``: the cells are compared on the
    missions' starting meshes; with 'auto' each mission is then solved again at the chosen design with its
    mesh refined (campaign_design.mesh_at_design, as ``campaign_design`` does): ``json['mesh']``."""
    build = built_with(build, solver)

    def study(aircraft, mesh=mesh):
        return _campaign_cells(build, aircraft, cells, limits=limits, prune=prune, progress=progress, jobs=jobs,
                               mesh=mesh, mesh_tol=mesh_tol)

    out = study(aircraft)
    if aircraft.thermal_enabled and out["result"] is not None and _complete(out["json"]):
        _add_thermal(out, out["result"], study_without(lambda ac: study(ac, mesh="fixed"), aircraft))
    out["report"] = cells_report(out["json"]) + "".join(f"\n\n{part}" for part in out.pop("solution_report"))
    return out


def _campaign_cells(build, aircraft, cells, *, limits, prune, progress, jobs, mesh=None, mesh_tol=None):
    """design_campaign_cells' study on ``aircraft`` as it is; the report's parts after the search's
    (the solution's or the interruption's) in 'solution_report'."""
    limits = limits or PackLimits()
    own = limited(build, aircraft, limits)
    try:
        references, _ = set_references(own, limits=limits, progress=progress, jobs=jobs)
    except ReferencesInterrupted as stop:
        info = own.objective_info
        j = {"target": _name(own), "aircraft": aircraft.name, "esc_model": own.aircraft.esc_model,
             "objective": {"name": info.label, "sense": info.sense, "units": info.units},
             "interrupted": [getattr(c, "name", c) for c in cells], "interrupted_in": "the references",
             "references": {"cell": aircraft.cell.name, **stop.references}, "references_pending": stop.pending,
             "cells": [], "chosen": None}
        return {"json": j, "entries": [], "result": None, "solution_report": []}

    def build_referenced(aircraft):
        campaign = build(aircraft)
        for name, r in references.items():
            campaign.set_reference(name, r["value"])
        return campaign

    out = _search_cells(build_referenced, aircraft, cells, limits=limits, prune=prune,
                        prune_margin=PRUNE_MARGIN, progress=progress, jobs=jobs)
    if references:
        out["json"]["references"] = {"cell": aircraft.cell.name, **references}
    chosen = next((e for e in out["entries"] if e.status == "chosen"), None)
    out["result"], out["solution_report"] = None, []
    if chosen is not None:
        try:
            result, _ = solve_fixed(chosen.problem.ms, chosen.bnb.point["NS"], chosen.bnb.point["NP"])
        except KeyboardInterrupt:
            out["json"]["interrupted_in"] = "the solve at the chosen design"
            out["solution_report"].append("INTERRUPTED (Ctrl-C) while the campaign was solved at the chosen design: "
                                          "the design is the search's; no solution there (trajectories, checks)")
            return out
        out["json"]["chosen"]["campaign"] = result.as_dict()
        out["solution_report"].append(result.report())
        out["result"] = result
        if result.ok:
            _refine_chosen_campaign(out, chosen, mesh, mesh_tol)
    return out


def _refine_chosen_campaign(out, chosen, mesh, mesh_tol):
    """The chosen design's campaign solved again mission by mission with each mesh refined
    (campaign_design.mesh_at_design): ``json['mesh']`` and a line of the solution report, the refined
    missions' warnings after it."""
    from emodel.mission.refinement import MeshSettings

    campaign, point = chosen.problem.ms, {k: int(v) for k, v in chosen.bnb.point.items()}
    settings = MeshSettings.of(mesh if mesh is not None else next(iter(campaign.missions.values())).mesh,
                               tol=mesh_tol)
    try:
        entry = mesh_at_design(campaign, point["NS"], point["NP"], settings)
    except KeyboardInterrupt:
        out["json"]["interrupted_in"] = "the refinement at the chosen design"
        out["json"]["mesh"] = {"mode": settings.mode, "tol": settings.tol, "refined": False, "reason": "interrupted"}
        out["solution_report"].append("INTERRUPTED (Ctrl-C) while the missions were refined at the chosen design: "
                                      "its answer is on the starting meshes")
        return
    out["json"]["mesh"] = {**entry, "cell": chosen.cell.name}
    line = campaign_mesh_line(entry, point, searched="the cells searched")
    if line:
        out["solution_report"].append("\n".join([line] + [
            f"warning (mission {n}, refined mesh) {w}" for n, m in entry.get("missions", {}).items()
            for w in m["warnings"]]))
    if entry["refined"]:
        out["json"]["effort"]["refined_solves"] = 1 if entry.get("joint") else len(entry["missions"])   # joint: one NLP


def _design_json(entry, NS, NP, objective, info):
    cell = entry.cell
    return {"NS": NS, "NP": NP, "objective": info.as_dict(objective),
            "pack": {"cells": NS * NP, "mass_kg": NS * NP * cell.mass, "voltage_full_V": NS * cell.U_full,
                     "capacity_Ah": NP * cell.Q_rated, "energy_Wh_nominal": NS * NP * cell.Q_rated * cell.U_nom}}


def _json(ranked, best, sense, limits, prune, prune_margin):
    first = next((e for e in ranked if e.problem is not None), None)
    info = first.problem.ms.objective_info if first else None
    target = first.problem.ms if first else None
    rows = []
    for e in ranked:
        d = e.aircraft.design if e.aircraft is not None else None
        row = {"cell": e.cell.name, "form_factor": e.cell.form_factor, "cell_mass_kg": e.cell.mass,
               "Q_rated_Ah": e.cell.Q_rated, "I_max_A": e.cell.I_max, "status": e.status, "message": e.message,
               "box": {"NS": [d.NS_min, d.NS_max], "NP": [d.NP_min, d.NP_max]} if d else None,
               "relaxed": None, "integer": None, "effort": None}
        if e.relaxed is not None:
            # kind 'estimate': only the estimate's starts (a pruned or unsearched cell); 'best known': after the
            # cell's search, at least its integer optimum.  Neither is a bound (``certificate``).
            row["relaxed"] = {"status": e.relaxed.status,
                              "NS": _inside(e.relaxed, "NS", d.NS_min, d.NS_max),
                              "NP": _inside(e.relaxed, "NP", d.NP_min, d.NP_max),
                              "objective": info.as_dict(e.relaxed.objective if e.relaxed.ok else None),
                              "kind": "best known" if e.objective is not None else "estimate",
                              "from": e.relaxed_from or f"the relaxed estimate's {e.starts} starts",
                              "estimate_starts": e.starts,
                              "before_branch_and_bound": e.estimate.objective if e.estimate.ok else None}
        if e.objective is not None:
            row["integer"] = _design_json(e, int(e.bnb.point["NS"]), int(e.bnb.point["NP"]), e.objective, info)
        if e.problem is not None:
            row["effort"] = {"nlp_solves": e.problem.evaluations, "ipopt_runs": e.problem.ipopt_runs,
                             "branch_and_bound_solves": e.bnb.nlp_solves if e.bnb is not None else 0}
        rows.append(row)
    out = {"target": _name(target), "aircraft": target.aircraft.name if target else None,
           "esc_model": target.aircraft.esc_model if target else None,
           "objective": {"name": info.label, "sense": info.sense, "units": info.units} if info else None,
           "limits": limits.as_dict(), "cells": rows, "chosen": None, "runner_up": None,
           "pruning": {"enabled": prune, "heuristic": True, "margin": prune_margin, "rule": PRUNING,
                       "pruned": [r["cell"] for r in rows if r["status"] == "pruned"]},
           "certificate": CERTIFICATE,
           "effort": {"nlp_solves": sum(r["effort"]["nlp_solves"] for r in rows if r["effort"]),
                      "ipopt_runs": sum(r["effort"]["ipopt_runs"] for r in rows if r["effort"])}}
    if best is not None:
        NS, NP = int(best.bnb.point["NS"]), int(best.bnb.point["NP"])
        chosen = {"cell": best.cell.name, **_design_json(best, NS, NP, best.objective, info)}
        relaxed = best.relaxed.values if best.relaxed is not None and best.relaxed.ok else None
        chosen["limits"] = _binding(limits, best.aircraft, NS, NP, relaxed)
        out["chosen"] = chosen
        # the runner-up: the best other cell's integer optimum, or, when every other cell was pruned, the
        # best other relaxed estimate (which bounds nothing: the pruned cell's integer optimum may be better)
        runner = next((r for r in rows if r["cell"] != best.cell.name and
                       (r["integer"] is not None or (r["relaxed"] and r["relaxed"]["NS"] is not None))), None)
        if runner is not None:
            known = runner["integer"] is not None
            design = runner["integer"] if known else runner["relaxed"]
            value, top = design["objective"]["value"], best.objective
            out["runner_up"] = {"cell": runner["cell"], "NS": design["NS"], "NP": design["NP"],
                                "objective": design["objective"], "kind": "integer optimum" if known else
                                "relaxed estimate (cell pruned; not a bound)",
                                "behind_percent": 100 * abs(top - value) / max(abs(top), 1e-12)}
    return out


def _inside(node, name, lo, hi):
    """A relaxed design variable inside its box (IPOPT relaxes bounds by bound_relax_factor, 1e-8, as
    ``design`` reports it), or None if the relaxation failed."""
    return float(min(max(node.values[name], lo), hi)) if node.ok else None


def _name(target):
    if target is None:
        return None
    return str(target.source) if getattr(target, "source", None) else target.model.name


def _binding(limits, aircraft, NS, NP, relaxed):
    """Each limit at the chosen design; it ``binds`` when the relaxed optimum of the chosen cell lies on it
    (the continuous design presses against it) and the integer design cannot take one more cell under it."""
    at_integer = limits.usage(aircraft, NS, NP)
    at_relaxed = limits.usage(aircraft, relaxed["NS"], relaxed["NP"], relaxed=True) if relaxed else [None] * len(at_integer)
    rows = []
    for row, rel in zip(at_integer, at_relaxed):
        rows.append({**row, "relaxed_at_limit": bool(rel and rel["at_limit"]),
                     "binds": bool(row["at_limit"] and rel and rel["at_limit"])})
    return rows
