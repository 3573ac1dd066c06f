"""What the integer pass designs: one mission or a campaign, inside pack limits.

``emodel.studies.design.integer_design`` works on any *target* that holds NS
and NP the way a Mission does; a :class:`~emodel.mission.campaign.Campaign`
does.  This module adds what differs between them: the screen of an integer
point (the pack limits; for a campaign, every mission's steady-flight check),
the relaxed estimate of a target (best of three starts), a standalone copy of a
campaign's mission, and the integer design of a campaign.
"""
from __future__ import annotations

import math

from emodel.mission.campaign import Campaign, CampaignError
from emodel.mission.mission import Mission
from emodel.mission.transcription import copy_phases, phases
from emodel.search.bnb import NodeResult
from emodel.studies.design import DesignProblem, integer_design, node_result, relaxed_design, solve_fixed
from emodel.studies.pack_limits import PackLimits
from emodel.studies.reports import campaign_design_report
from emodel.studies.thermal import study_without, thermal_design


INTEGRAL_TOL = 1e-6    # branch and bound's integrality tolerance (bnb.branch_and_bound's default)


class ReferencesInterrupted(KeyboardInterrupt):
    """Ctrl-C while :func:`set_references` computed the references: ``references`` and ``effort`` hold
    what it had done, ``pending`` the missions still without one.  A KeyboardInterrupt: uncaught, it
    ends a run as Ctrl-C does."""

    def __init__(self, references, effort, pending):
        super().__init__()
        self.references, self.effort, self.pending = references, effort, pending


class TargetProblem(DesignProblem):
    """A DesignProblem whose screen also applies the pack limits and, for a campaign, checks that
    every mission can fly steadily at its start (``Campaign.screen_point``)."""

    def __init__(self, target, limits=None, jobs=1):
        super().__init__(target, jobs)
        self.limits = limits or PackLimits()

    def relax(self, bounds, warm):
        """The relaxation of a box; one that comes back integral (which branch and bound would take as
        an integer design with the relaxed solve's objective) is scored as every integer design is
        instead, so that every integer objective of the search is an evaluation (``evaluate``).  For a
        campaign the two differ by more than a start: the relaxation is the joint NLP, the evaluation
        each mission's own solve."""
        node = super().relax(bounds, warm)
        if not node.ok:
            return node
        # as branch and bound reads it: clipped into the box, then within its integrality tolerance
        values = {name: min(max(v, bounds[name][0]), bounds[name][1]) for name, v in node.values.items()}
        if all(abs(v - round(v)) <= INTEGRAL_TOL for v in values.values()):
            point = {name: int(round(v)) for name, v in values.items()}
            reason = self.screen(point)
            return NodeResult("infeasible", math.nan, point, None, reason) if reason else self.evaluate(point)
        return node

    def screen(self, point):
        NS, NP = point["NS"], point["NP"]
        reason = self.limits.violation(self.ms.aircraft.cell, NS, NP)
        if reason:
            return reason
        if isinstance(self.ms, Campaign):
            return self.ms.screen_point(NS, NP)
        return super().screen(point)


def built_with(build, solver):
    """``build`` (aircraft -> a Mission or Campaign) whose problems solve with ``solver``
    (emodel.solver.SolverSettings or a backend name; None: ``build`` itself)."""
    if solver is None:
        return build

    def build_solving(aircraft):
        return build(aircraft).use_solver(solver)
    return build_solving


def limited(build, aircraft, limits):
    """``build(aircraft)`` (a Mission or a Campaign) for ``aircraft`` with the box of its cell under
    ``limits``, with the product limits added (``within``)."""
    return within(build(limits.aircraft(aircraft)), limits)


def within(target, limits):
    """``target`` with the product limits NS NP <= N as a requirement on its shared design.

    A Mission becomes a one-mission Campaign first.  The limit must shape the relaxations (NS, NP
    free) and nothing else: held at an integer design, NS NP <= N is a constant row, which IPOPT
    still carries (with a slack and its barrier term), and that alone can steer a solve to another
    local optimum (measured: max_range at 7 x 36, 25800 m with the row and 25755 m without).  On a
    campaign the limit is a requirement on the shared design, which a fixed-design solve checks by
    value and leaves out of each mission's own solve, so a design scores as it would without it.
    """
    if limits.cell_count(target.aircraft.cell) is None:
        return target
    if isinstance(target, Mission):
        target = Campaign.of_mission(target)
    limits.constrain(target)
    return target


def relaxed_estimate(problem) -> tuple[NodeResult, int]:
    """The best relaxed optimum of the problem's target over its box (NS, NP continuous) from a few
    starts, and how many were solved.

    Starts: the centre of the box (branch and bound's root) and the paper's design method's
    steady-state guess (MODEL.md s.10), each with the mission's second start; then the trajectory of
    the integer point nearest the better of the two (evaluated as every integer point is, and cached
    for the branch and bound) with NS, NP freed, which can only improve on that point.  Each is a
    local optimum of a nonconvex NLP, so the best is an estimate, not a bound: it can fall short of
    the target's own integer optimum (emodel.studies.cells).
    """
    from emodel.steady import design_point

    target, box = problem.ms, problem.box
    (ns_lo, ns_hi), (np_lo, np_hi) = box["NS"], box["NP"]
    starts = [(0.5 * (ns_lo + ns_hi), 0.5 * (np_lo + np_hi))]
    source = _first_source(target)
    ac = target.aircraft
    try:
        guess = design_point(ac, mission=source if source in ac.missions else "max_range")
        starts.append((min(max(float(guess["NS"]), ns_lo), ns_hi), min(max(float(guess["NP"]), np_lo), np_hi)))
    except (KeyError, ValueError):
        pass
    info = target.objective_info

    def better(node, than):
        return than is None or (node.ok and (not than.ok or info.better(node.objective, than.objective)))

    best, solved = None, 0
    for start in starts:
        solved += 1
        result, runs = relaxed_design(target, start=start)
        problem.ipopt_runs += runs
        problem.evaluations += 1
        node = node_result(result, problem)
        best = node if better(node, best) else best
    if best.ok:
        point = {name: min(max(int(round(best.values[name])), box[name][0]), box[name][1]) for name in ("NS", "NP")}
        fixed = problem.evaluate(point) if problem.screen(point) is None else None
        if fixed is not None and fixed.ok:
            solved += 1
            result, runs = relaxed_design(target, warm=fixed.warm)
            problem.ipopt_runs += runs
            problem.evaluations += 1
            node = node_result(result, problem)
            best = node if better(node, best) else best
    return best, solved


def _first_source(target):
    if isinstance(target, Campaign):
        return next(iter(target.missions.values())).source if target.missions else None
    return target.source


def standalone(campaign, name):
    """Mission ``name`` of ``campaign`` built again on its own (same source, aircraft, ESC model and
    mesh), to be solved alone."""
    from emodel.mission.library import build_mission

    recipe = campaign.recipes.get(name)
    if recipe is None:
        raise CampaignError(f"mission {name!r} was added to the campaign as a Mission object, so it cannot be "
                            "built again on its own; add it by name or file, or give its reference value")
    source, options = recipe
    ms = campaign.missions[name]
    alone = build_mission(source, campaign.aircraft, solver=campaign.solver, **options)
    copy_phases(alone, phases(ms))
    return alone


def refine_missions(campaign, NS, NP, settings) -> dict:
    """The campaign's missions at the integer design (NS, NP), each built alone with the requirements
    on its own quantities (``standalone``, ``Campaign.requirements_on``) and solved with its mesh
    refined until its own checks pass (``Mission.solve(mesh=settings)``): at a fixed design the blocks
    share nothing, so this is the campaign's answer there on converged meshes.  Returns {'refined':
    True, 'missions': {name: {'objective', 'status', 'intervals', 'converged', 'warnings'}}}, or
    {'refined': False, 'reason'} for a campaign whose requirements couple its missions (one NLP)."""
    from emodel.mission.mission import transplant

    if not campaign.decomposes:
        return refine_joint(campaign, NS, NP, settings)
    out = {}
    for name, ms in campaign.missions.items():
        requirements = campaign.requirements_on(name)
        if name in campaign.recipes:   # built again alone, the requirements on it restated there
            alone = standalone(campaign, name)
            for req, relation in requirements:
                alone.constrain(req, transplant(relation, alone.model, relative_to=ms.model))
            alone.fix_topology(NS=NS, NP=NP)
            r = alone.solve(screen=False, mesh=settings)
        elif not requirements:   # a Mission object (e.g. a mission under pack limits): refined from its block
            ms.fix_topology(NS=NS, NP=NP)
            try:
                with campaign.own_objective(name):
                    r = ms.solve(screen=False, mesh=settings)
            finally:
                ms.free_topology()   # back in the box, tied to the shared design
        else:
            raise CampaignError(f"mission {name!r} was added as a Mission object with requirements on it, so it "
                                "cannot be built again alone with them; add it by name or file")
        out[name] = refined_entry(r)
    return {"refined": True, "missions": out}


def refine_joint(campaign, NS, NP, settings) -> dict:
    """:func:`refine_missions` for a campaign whose requirements couple its missions: its answer at (NS,
    NP) is one NLP of every mission, solved there (from the campaign's values) and refined as one
    (emodel.mission.refinement.refine_campaign).  Returns {'refined': True, 'joint': True, 'objective',
    'converged', 'reason', 'passes', 'missions': {name: {'objective' (its own objective at the joint
    answer), 'status', 'intervals', 'converged', 'warnings'}}, 'solves': the joint solve and each pass's},
    or {'refined': False, 'reason'} when the joint solve at the design does not end optimal."""
    from emodel.mission import refinement

    campaign.fix_topology(NS=NS, NP=NP)
    joint = campaign.solve(decompose=False, initialize=False, restarts=(), screen=False)
    if not joint.ok:   # from the campaign's own start, as its search scored the design
        joint = campaign.solve(decompose=False, screen=False)
    if not joint.ok:
        return {"refined": False, "reason": f"the joint solve of its coupled missions at the design ended "
                                            f"'{joint.status}'"}
    final = refinement.refine_campaign(joint, settings)
    history = final.mesh_history
    reason, last = history["reason"], history["passes"][-1]
    if not history["converged"] and last.get("where") and (last.get("change") or 1.0) <= settings.objective_tol:
        # what is left: often a mission the objective does not read, whose trajectory the joint NLP leaves
        # free (any that meets its constraints), so each pass moves it
        where = last["where"]
        free = campaign.primary is not None and where["mission"] != campaign.primary and not campaign.weighting
        reason = (f"the objective settled (last change {last['change']:.1e}), but in {len(history['passes']) - 1} "
                  f"passes the error estimate did not come under the tolerance: {100 * last['max_error']:.2g} % of "
                  f"{where['state']}'s range is left in mission {where['mission']}"
                  + (", whose trajectory the objective does not read (the joint NLP leaves it free, so each pass "
                     "moves it)" if free else ""))
    return {"refined": True, "joint": True, "objective": final.summary["objective"],
            "converged": history["converged"], "reason": reason, "passes": len(history["passes"]) - 1,
            "solves": len(history["passes"]),
            "missions": {name: {"objective": r.summary["objective"] if r.ok else None, "status": r.status,
                                "intervals": sum(ph.nfe for ph in r.mission.phases),
                                "converged": history["converged"], "warnings": r.warnings()}
                         for name, r in final.missions.items()}}


def mesh_at_design(campaign, NS, NP, settings) -> dict:
    """A study's ``mesh`` entry for ``campaign``'s answer at the integer design (NS, NP): with
    ``settings`` adaptive, each mission refined there (:func:`refine_missions`: {'mode', 'tol',
    'refined': True, 'missions'}); otherwise, or for a campaign whose missions cannot be built alone or
    whose requirements couple them, {'mode', 'tol', 'refined': False, 'reason'}.  Ctrl-C goes up."""
    entry = {"mode": settings.mode, "tol": settings.tol}
    if not settings.adaptive:
        return {**entry, "refined": False, "reason": "mesh fixed"}
    try:
        return {**entry, **refine_missions(campaign, NS, NP, settings)}
    except CampaignError as exc:   # a mission added as a Mission object cannot be built alone
        return {**entry, "refined": False, "reason": str(exc)}


def refined_entry(result) -> dict:
    """What a study reports of a design's answer on its refined mesh: the objective (None if not
    optimal), the status, the intervals, whether the refinement converged, the warnings of its checks."""
    return {"objective": result.summary["objective"] if result.ok else None, "status": result.status,
            "intervals": sum(ph.nfe for ph in result.mission.phases),
            "converged": (result.mesh_history or {}).get("converged"), "warnings": result.warnings(),
            "ipopt_runs": result.ipopt_runs}


def integer_target(target, *, limits=None, progress=False, enumerate_all=False, keep_on_interrupt=False, jobs=1):
    """The integer optimum of a target (branch and bound and the integer polish, or enumeration),
    with the pack limits' screen.  Returns the BnBResult (``result.problem`` its TargetProblem).
    ``keep_on_interrupt``: as for ``integer_design``; ``jobs``: as for ``TargetProblem``."""
    problem = TargetProblem(target, limits, jobs)
    return integer_design(target, progress=progress, enumerate_all=enumerate_all, problem=problem,
                          keep_on_interrupt=keep_on_interrupt)


def set_references(campaign, *, limits=None, progress=False, jobs=1):
    """The references r_i a weighted campaign lacks: each such mission's own integer optimum over the
    box (built alone, within the same limits).  Returns ({name: {NS, NP, value}}, effort dict)."""
    limits = limits or PackLimits()
    references, effort = {}, {"ipopt_runs": 0, "solves": 0}
    for name in campaign.weighting or {}:
        if campaign.model.reference[name].value is not None:
            continue
        try:
            own = integer_target(within(standalone(campaign, name), limits), limits=limits, progress=progress,
                                 jobs=jobs)
        except KeyboardInterrupt:
            pending = [n for n in campaign.weighting if campaign.model.reference[n].value is None]
            raise ReferencesInterrupted(references, effort, pending) from None
        effort["ipopt_runs"] += own.problem.ipopt_runs
        effort["solves"] += own.problem.evaluations
        if own.point is None:
            raise CampaignError(f"mission {name!r} has no feasible integer design in the box, so it has no "
                                "reference for the weighted objective")
        campaign.set_reference(name, own.objective)
        references[name] = {"NS": own.point["NS"], "NP": own.point["NP"], "value": own.objective}
    return references, effort


def campaign_design(campaign, *, solver=None, limits=None, progress=False, enumerate_all=False,
                    keep_on_interrupt=False, jobs=1, rebuild=None, mesh=None, mesh_tol=None):
    """The integer design of a campaign: for a weighted objective without references, first each
    mission's own integer optimum (its reference r_i, ``set_references``); then the campaign's integer
    optimum and its solution there.  Returns a dict: 'json', 'report', 'bnb', 'result'
    (CampaignResult or None), 'references' ({name: {NS, NP, value}} of the computed references).
    ``keep_on_interrupt``: Ctrl-C during the campaign's integer pass reports the best integer design
    found so far, marked interrupted (``json['interrupted']``), without solving anything more; during
    the references, the references found (nothing of the campaign searched); during the solve at the
    design found, that design without its trajectory (``json['interrupted_in']`` says which).
    ``jobs``: where the point solves run (a number, or an ``emodel.studies.cluster`` Cluster, which
    takes the missions' own solves; a campaign's point solves run here).  ``mesh`` ('auto', the
    default, or 'fixed'), ``mesh_tol``: the search is on the missions' starting meshes; with 'auto' each
    mission is then solved again at the design found with its mesh refined (:func:`refine_missions`),
    and the JSON (``mesh``) and the report give those answers beside the search's.

    A campaign whose aircraft models the cells' temperature: ``rebuild(aircraft)``, the same campaign
    built for another aircraft (as ``campaign`` was built for its own), is designed on the aircraft
    without the temperature (references included; on the starting meshes, where the two searches
    compare), and ``json['thermal']`` says whether the limit binds at the design and what the campaign
    chose without it (emodel.studies.thermal; without ``rebuild`` it says it compared nothing).

    ``solver``: the backend and IPOPT options of every solve (emodel.solver.SolverSettings or a
    backend name; None: the campaign's own, ``campaign.solver``)."""
    from emodel.mission.refinement import MeshSettings

    if solver is not None:
        campaign.use_solver(solver)
    settings = MeshSettings.of(mesh if mesh is not None else next(iter(campaign.missions.values())).mesh,
                               tol=mesh_tol)
    limits = limits or PackLimits()
    try:
        references, effort = set_references(campaign, limits=limits, progress=progress, jobs=jobs)
    except ReferencesInterrupted as stop:
        if not keep_on_interrupt:
            raise
        out = _outline(campaign, limits, "interrupted", stop.references, {**stop.effort, "branch_and_bound_solves": 0},
                       True, "the references")
        out["references_pending"] = stop.pending
        return {"json": out, "report": campaign_design_report(out), "bnb": None, "result": None,
                "references": stop.references}
    bnb = integer_target(campaign, limits=limits, progress=progress, enumerate_all=enumerate_all,
                         keep_on_interrupt=keep_on_interrupt, jobs=jobs)
    problem = bnb.problem
    result = None
    interrupted = bnb.status == "interrupted"
    stage = "the search" if interrupted else None
    if bnb.point and not interrupted:   # after Ctrl-C nothing more is solved: the search's own numbers
        try:
            result, runs = solve_fixed(campaign, bnb.point["NS"], bnb.point["NP"])
            problem.ipopt_runs += runs
        except KeyboardInterrupt:
            if not keep_on_interrupt:
                raise
            interrupted, stage = True, "the solve at the design found"
    effort["ipopt_runs"] += problem.ipopt_runs
    effort["solves"] += problem.evaluations
    effort["branch_and_bound_solves"] = bnb.nlp_solves
    info = campaign.objective_info
    out = _outline(campaign, limits, bnb.status, references, effort, interrupted, stage)
    if result is not None and result.ok:
        out["integer"] = {**result.as_dict(), "NS": int(bnb.point["NS"]), "NP": int(bnb.point["NP"])}
    elif interrupted and bnb.point:   # the search's incumbent, or its optimum when the solve after it was cut
        out["integer"] = {"NS": int(bnb.point["NS"]), "NP": int(bnb.point["NP"]),
                          "objective": info.as_dict(bnb.objective), "status": "interrupted" if stage == "the search"
                          else bnb.status}
    out["mesh"] = {"mode": settings.mode, "tol": settings.tol, "refined": False, "reason": "mesh fixed"}
    if result is not None and result.ok and settings.adaptive and not interrupted:
        try:
            out["mesh"] = mesh_at_design(campaign, bnb.point["NS"], bnb.point["NP"], settings)
        except KeyboardInterrupt:
            if not keep_on_interrupt:
                raise
            interrupted, out["interrupted"], out["interrupted_in"] = True, True, "the refinement at the design found"
            out["mesh"]["reason"] = "interrupted"
        if out["mesh"]["refined"]:
            effort["refined_solves"] = 1 if out["mesh"].get("joint") else len(out["mesh"]["missions"])   # joint: one NLP
    # each mission's own checks (resimulation, chattering, Hamiltonian), as design reports them
    warnings = result.warnings() if result is not None else []
    if result is not None and out["integer"] is not None:
        out["integer"]["warnings"] = warnings
    if campaign.aircraft.thermal_enabled and result is not None and result.ok and not interrupted:
        out["thermal"] = _thermal(out, result, rebuild, solver=campaign.solver, limits=limits, enumerate_all=enumerate_all,
                                  keep_on_interrupt=keep_on_interrupt, jobs=jobs, mesh="fixed")
    if out["mesh"]["refined"]:   # the search's answers (starting meshes) and the refined ones, each named
        warnings = [f"(starting mesh, refined on the line 'mesh:' above) {w}" for w in warnings] + [
            f"(mission {n}, refined mesh) {w}" for n, m in out["mesh"]["missions"].items() for w in m["warnings"]]
    report = campaign_design_report(out, result.report() if result is not None else None, warnings)
    return {"json": out, "report": report, "bnb": bnb, "result": result, "references": references}


def _thermal(out, result, rebuild, **options):
    """campaign_design's ``thermal`` entry: the design's ``result`` against the same campaign designed
    on the aircraft without the temperature (``rebuild``; emodel.studies.thermal)."""
    def entry(j):
        i = j["integer"] or {"NS": None, "NP": None, "objective": {"value": None}}
        return {**{k: i.get(k) for k in ("NS", "NP", "objective", "missions")}, "status": j["status"],
                "references": {n: r["value"] for n, r in j["references"].items()}}

    if rebuild is None:
        return thermal_design(result, entry(out), None, missing="campaign_design was not given rebuild=, so the "
                              "campaign could not be built again without the temperature")
    without = study_without(lambda aircraft: campaign_design(rebuild(aircraft), **options), result.campaign.aircraft)
    return thermal_design(result, entry(out), without and entry(without["json"]),
                          ipopt_runs=without and without["json"]["effort"]["ipopt_runs"])


def _outline(campaign, limits, status, references, effort, interrupted, stage):
    """campaign_design's JSON before its design: what was asked, how far it got (``interrupted_in``: the
    stage Ctrl-C stopped, None if it did not)."""
    info = campaign.objective_info
    out = {"campaign": campaign.model.name, "aircraft": campaign.aircraft.name, "cell": campaign.aircraft.cell.name,
           "esc_model": campaign.aircraft.esc_model, "missions": list(campaign.missions),
           "objective": {"name": info.label, "sense": info.sense, "units": info.units},
           "limits": limits.as_dict(), "status": status,
           "integer": None, "references": references, "effort": effort, "interrupted": interrupted}
    if stage:
        out["interrupted_in"] = stage
    return out
