"""Topology design of a mission: the relaxed optimum and the integer optimum (MODEL.md s.10).

The relaxed problem has NS and NP continuous in the design box; the integer
pass (branch and bound, then a 1-opt integer polish) treats them as integers.
The solves share one translation of the mission: NS, NP (and any user integer
Var) are pinned (``emodel.solver.pin``), so at a point they are decision
variables held by equal bounds, which IPOPT takes out of the problem, and in a
relaxation the node's box bounds them.  Ctrl-C during the integer pass keeps the
best integer design found so far, marked 'interrupted' (``design``).

The trajectory NLP is nonconvex, so every relaxation is a local optimum.  The
relaxed optimum is therefore solved from several starts: the paper's design
method (``design_topology``), the centre of the box (branch and bound's root)
and the integer optimum's own trajectory with NS and NP freed (which can only
improve on the integer optimum), and the best is reported.

The bound convention of the report and the JSON: ``bound`` is the best
relaxed objective found, in the objective's sense (at least the integer
objective when maximising, at most when minimising), ``gap`` = |bound -
objective| / |objective|, the price of integrality.  ``certified`` is always
False: a local NLP solve bounds nothing for a nonconvex problem, and the JSON
says so (``certificate``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from emodel import pyo
from emodel.mission import diagnose
from emodel.mission.transcription import Transcription, phases
from emodel.search.bnb import NodeResult, branch_and_bound, enumerate_box
from emodel.solver.nlp import pin
from emodel.studies.reports import design_report

CERTIFICATE = ("none: the trajectory NLP is nonconvex, so the relaxed and node solves are local optima; "
               "`bound` is the best relaxed objective found (from several starts), not a proof")


def node_result(result, problem) -> NodeResult:
    """A solve's Result as branch and bound reads it: status, objective, the integer variables' values
    and every variable's value (the warm start: the Result's own, since points solved side by side
    are read after the last of them is loaded)."""
    if result.ok:
        values = getattr(result, "warm_start", None)
        return NodeResult("optimal", float(result.summary["objective"]),
                          {name: pyo.value(v) for name, v in problem.variables.items()},
                          problem.ms.values() if values is None else values, result.message)
    status = "infeasible" if result.status == "infeasible" else "failed"
    return NodeResult(status, math.nan, {}, None, result.message)


def warm_then_cold(ms, warm, after_load=None):
    """Solve from ``warm`` (values of a solved neighbour; ``after_load`` may adjust them),
    falling back to the steady-state start (and its second start) if that fails.
    Returns (result, IPOPT runs)."""
    runs = 0
    if warm is not None:
        ms.load_values(warm)
        if after_load is not None:
            after_load()
        result = ms.solve(initialize=False, restarts=(), screen=False, mesh="fixed")
        runs += result.ipopt_runs
        if result.ok:
            return result, runs
    result = ms.solve(screen=False, mesh="fixed")
    return result, runs + result.ipopt_runs


def solve_fixed(ms, NS, NP, warm=None):
    """Solve ``ms`` at the integer point (NS, NP) (with its solver settings, ``ms.solver``); warm:
    values from a solved neighbour.  Returns (result, IPOPT runs)."""
    ms.fix_topology(NS=NS, NP=NP)
    return warm_then_cold(ms, warm)


def relaxed_design(ms, *, start=None, warm=None, near_start=False):
    """NS and NP free and continuous in the design box, solved with the trajectory;
    from the steady-state guess at ``start`` = (NS, NP), or from ``warm`` values (``near_start``:
    IPOPT kept near them, Mission.solve).  Returns (result, IPOPT runs)."""
    ms.free_topology()
    if warm is not None:
        ms.load_values(warm)
        ms.free_topology()
        result = ms.solve(initialize=False, restarts=(), screen=False, near_start=near_start, mesh="fixed")
        return result, result.ipopt_runs
    if start is not None:
        ms.NS.set_value(start[0])
        ms.NP.set_value(start[1])
    result = ms.solve(screen=False, mesh="fixed")
    return result, result.ipopt_runs


FREED = "the integer optimum's trajectory with NS, NP freed"


def freed_relaxations(ms, warm, objective):
    """The relaxed optimum started from an integer optimum's trajectory ``warm`` (its objective
    ``objective``) with NS, NP freed, which can only improve on it: kept near the start first
    (emodel.mission.refinement.NEAR_START); with IPOPT's defaults if that still ends worse than the
    integer point.  Yields (result, IPOPT runs) of each solve, ``ms`` holding its values."""
    better = ms.objective_info.better
    for near_start in (True, False):
        freed, runs = relaxed_design(ms, warm=warm, near_start=near_start)
        yield freed, runs
        if freed.ok and not better(objective, freed.summary["objective"]):
            return


def integer_variables(ms) -> dict:
    """NS, NP and every other free Var of the mission whose domain is Integers/Binary, by name."""
    out = {"NS": ms.NS, "NP": ms.NP}
    for v in ms.model.component_data_objects(pyo.Var, descend_into=True):
        if v.is_integer() and not v.fixed and v is not ms.NS and v is not ms.NP:
            if v.lb is None or v.ub is None:
                raise ValueError(f"integer variable {v.name!r} needs finite bounds for the integer pass")
            out[v.name] = v
    return out


class DesignProblem:
    """The relaxation and the fixed-integer solve of one mission, for branch and bound.

    The integer variables are NS, NP (in the aircraft's design box) and any Var
    of the mission a user declared over the Integers; the NLP solves treat them
    as continuous inside the node's box.  ``evaluations`` counts fixed-point
    and node solves, ``ipopt_runs`` the IPOPT runs they took (a solve can take
    up to three: warm start, steady start, climb-and-glide start).
    """

    def __init__(self, ms, jobs=1):
        self.ms, self.jobs = ms, jobs   # ms solves with its own solver settings (ms.solver)
        ms.free_topology()
        self.variables = integer_variables(ms)
        # fixed at a point or free in a node's box, they stay decision variables of one translation
        pin(ms.model, self.variables.values())
        self.box = {name: (int(math.ceil(v.lb - 1e-9)), int(math.floor(v.ub + 1e-9)))
                    for name, v in self.variables.items()}
        self.evaluated: dict = {}
        self.results: dict = {}          # integer point -> its Result (values, checks)
        self.root_start = None           # (NS, NP) to start the relaxation of the whole box from
        self.root_result = None          # the Result of that relaxation
        self.evaluations = 0
        self.ipopt_runs = 0
        # the steady-flight screen of every (NS, NP) of the box, in one vectorised chain; a mission whose
        # start is not steady level flight (no start_steady_level) has no screen, as in its own solve
        (ns_lo, ns_hi), (np_lo, np_hi) = self.box["NS"], self.box["NP"]
        points = [(a, b) for a in range(ns_lo, ns_hi + 1) for b in range(np_lo, np_hi + 1)]
        start = ms.steady_start
        self._screened = (diagnose.screen_points(ms.aircraft, points, *start) if start is not None
                          else dict.fromkeys(points))

    def polish(self, point, objective, info):
        """1-opt integer local search around the incumbent (``info``: the Objective, its sense).

        Node bounds from a nonconvex NLP are only local, so branch and bound can
        stop at an incumbent that an integer neighbour beats; move to the best
        neighbour (one variable +- 1) while one improves.  Returns (point, objective).
        """
        better = info.better
        self.polished = (point, objective)   # the best so far, for a caller interrupted meanwhile
        while True:
            best = None
            neighbours = []
            for name in point:
                for step in (1, -1):
                    cand = dict(point)
                    cand[name] += step
                    lo, hi = self.box[name]
                    if lo <= cand[name] <= hi and self.screen(cand) is None:
                        neighbours.append(cand)
            for cand, node in zip(neighbours, self.evaluate_many(neighbours)):
                if node.ok and better(node.objective, objective) and (best is None or better(node.objective, best[1])):
                    best = (cand, node.objective)
            if best is None:
                return point, objective
            point, objective = best
            self.polished = best

    def _set_box(self, bounds):
        for name, v in self.variables.items():
            v.unfix()
            lo, hi = bounds[name]
            v.setlb(lo)
            v.setub(hi)
            v.set_value(min(max(v.value if v.value is not None else lo, lo), hi))

    def relax(self, bounds, warm):
        saved = {name: v.bounds for name, v in self.variables.items()}
        try:
            self._set_box(bounds)
            root = bounds == self.box
            if warm is None:
                for name, v in self.variables.items():
                    v.set_value(0.5 * sum(bounds[name]))
                if root and self.root_start is not None:
                    self.ms.NS.set_value(self.root_start[0])
                    self.ms.NP.set_value(self.root_start[1])
            # after loading warm values, clip them into this node's box
            result, runs = warm_then_cold(self.ms, warm, after_load=lambda: self._set_box(bounds))
            self.ipopt_runs += runs
            self.evaluations += 1
            if root:
                self.root_result = result
            return node_result(result, self)
        finally:
            for name, v in self.variables.items():
                v.setlb(saved[name][0])
                v.setub(saved[name][1])

    def evaluate(self, point, warm=None):
        """Fixed-integer solve from the steady-state guess (and its second start).

        Deliberately ignores ``warm``: on this nonconvex problem the local optimum
        depends on the start, and a deterministic evaluation makes every method
        (branch and bound, enumeration, sweeps without warm start) score a point alike.
        """
        return self.evaluate_many([point])[0]

    def _key(self, point):
        return tuple(int(point[name]) for name in self.variables)

    def _fix(self, key):
        """The task's preparation: the integer variables fixed at ``key``."""
        def prepare(ms):
            for (name, v), value in zip(self.variables.items(), key):
                if name not in ("NS", "NP"):
                    v.fix(value)
            ms.fix_topology(NS=key[0], NP=key[1])
        return prepare

    def evaluate_many(self, points):
        """:meth:`evaluate` at each point (a list of NodeResults), the points not yet evaluated solved
        side by side, ``jobs`` at once (emodel.parallel.forked: the same results as one by one)."""
        from emodel.parallel.forked import solve_each

        if type(self).evaluate is not DesignProblem.evaluate:   # a subclass scores points its own way
            return [self.evaluate(point) for point in points]
        todo = list(dict.fromkeys(key for key in map(self._key, points) if key not in self.evaluated))
        results = solve_each(self.ms, [(self._fix(key), {}) for key in todo], self.jobs)
        for key, result in zip(todo, results):
            self.ipopt_runs += result.ipopt_runs
            self.evaluations += 1
            self.results[key] = result
            self.evaluated[key] = node_result(result, self)
        return [self.evaluated[key] for key in map(self._key, points)]

    def result_at(self, point):
        """The Result of integer ``point``, evaluating it first if it was never evaluated (a point that
        branch and bound took from a relaxation that came back integral has no Result of its own)."""
        key = self._key(point)
        if key not in self.results:
            self.evaluate(dict(point))
        return self.results[key]

    def screen(self, point):
        return self._screened[(int(point["NS"]), int(point["NP"]))]


def integer_design(ms, *, progress=True, enumerate_all=False, problem=None, keep_on_interrupt=False):
    """Branch and bound (or enumeration) for integer NS, NP (and any user integer Var) over their box,
    then the integer polish.  ``result.problem`` keeps the DesignProblem (its counters).
    ``keep_on_interrupt``: Ctrl-C during branch and bound or the polish returns the best integer
    point found so far with status 'interrupted' (otherwise KeyboardInterrupt goes on up)."""
    problem = problem or DesignProblem(ms)
    bounds = dict(problem.box)
    sense = ms.sense
    if enumerate_all:
        result = enumerate_box(problem.evaluate, bounds, sense, screen=problem.screen, progress=progress)
        result.problem, result.polish_solves = problem, 0
        return result
    result = branch_and_bound(problem.relax, bounds, sense, evaluate=problem.evaluate, screen=problem.screen,
                              progress=progress, evaluate_many=problem.evaluate_many,
                              keep_on_interrupt=keep_on_interrupt)
    result.polish_solves = 0
    result.problem = problem
    if result.point and result.status != "interrupted":   # after Ctrl-C: no polish
        before = problem.evaluations
        try:
            point, objective = problem.polish({k: int(v) for k, v in result.point.items()}, result.objective,
                                              ms.objective_info)
        except KeyboardInterrupt:
            if not keep_on_interrupt:
                raise
            point, objective = problem.polished   # the round in flight is lost
            result.status = "interrupted"
        result.polish_solves = problem.evaluations - before
        if point != result.point:
            result.point, result.objective = point, objective
            result.best = problem.evaluated[tuple(point[name] for name in problem.variables)]
        result.nlp_solves += result.polish_solves
    return result


def _checks_in_child(result):
    """A forked child computing ``result``'s checks (emodel.parallel.processes), or None."""
    from emodel.parallel.processes import in_child

    return in_child(lambda: result.checks) if result.ok else None


@dataclass
class FinalMesh:
    """The integer optimum on its converged mesh (:func:`on_final_mesh`)."""

    result: object                       # the Result at ``point`` on the final mesh
    point: dict
    search_objective: float              # the point's objective on the search's (starting) mesh
    neighbours: list = field(default_factory=list)   # [{'point', 'objective', 'status'}] compared on it
    moved: list = field(default_factory=list)        # points left for a better neighbour
    ipopt_runs: int = 0
    solves: int = 0
    interrupted: bool = False

    def as_dict(self, variables) -> dict:
        r = self.result
        return {"intervals": sum(p.nfe for p in r.mission.phases),
                "transcription": phases(r.mission),
                "converged": (r.mesh_history or {}).get("converged"),
                "search_objective": self.search_objective,
                "neighbours": [{**{k: int(v) for k, v in n["point"].items()}, "objective": n["objective"],
                                "status": n["status"]} for n in self.neighbours],
                "moved_from": [{k: int(v) for k, v in p.items()} for p in self.moved],
                "interrupted": self.interrupted}

    def answer(self, variables, search_intervals) -> dict:
        """:meth:`as_dict` with the answer a study reports of its refined choice: the point, its objective on
        the final mesh, the warnings of its checks, the search's intervals and this refinement's effort."""
        return {**self.as_dict(variables), "status": "interrupted" if self.interrupted else "optimal",
                "NS": int(self.point["NS"]), "NP": int(self.point["NP"]),
                "objective": float(self.result.summary["objective"]), "search_intervals": search_intervals,
                "warnings": self.result.warnings(), "ipopt_runs": self.ipopt_runs, "solves": self.solves}


def _pinned_twin(result, names):
    """``result``'s mission with the integer variables pinned (one translation for every point and the
    relaxation on its mesh) and held at ``result``'s values."""
    ms = result.mission
    variables = {name: (ms.NS if name == "NS" else ms.NP if name == "NP" else ms.model.find_component(name))
                 for name in names}
    pin(ms.model, variables.values())
    return ms, variables


def _pin_at(variables, point, warm=None):
    """A task's preparation (emodel.parallel.forked): the pinned mission at integer ``point``, started
    from ``warm`` (Mission.values) if given."""
    def prepare(ms):
        for name, v in variables.items():
            if name not in ("NS", "NP"):
                v.fix(point[name])
        ms.fix_topology(NS=point["NS"], NP=point["NP"])
        if warm is not None:
            ms.load_values(warm)
    return prepare


def _solve_each_at(ms, variables, points, warm, jobs):
    """Solve ``ms`` (pinned) at each integer point on its mesh from ``warm``, ``jobs`` side by side
    (emodel.parallel.forked.solve_each: the same results as one after another); a point whose solve
    fails is solved again from the steady starts.  Returns [(result, IPOPT runs)] in order."""
    from emodel.parallel.forked import solve_each

    near = {"initialize": False, "restarts": (), "near_start": True}
    results = solve_each(ms, [(_pin_at(variables, p, warm), near) for p in points], jobs)
    out = []
    for point, result in zip(points, results):
        runs = result.ipopt_runs
        if not result.ok:
            _pin_at(variables, point)(ms)
            result = ms.solve(screen=False, mesh="fixed")
            runs += result.ipopt_runs
        out.append((result, runs))
    return out


def on_final_mesh(problem, point, search_objective, settings, *, rounds=3) -> FinalMesh:
    """Refine the integer optimum ``point`` of the search (on the starting mesh) until its answer passes
    its own checks (``Mission.solve(mesh=settings)``: adaptive refinement of each start), then compare
    it with its integer neighbours (one variable +- 1, inside the box and past the steady-flight
    screen) on that final mesh, each started from its trajectory; move to a better neighbour, refine
    there, and compare again (at most ``rounds`` moves).  A neighbour compared on another mesh than
    the point would differ by the meshes' errors, not by its design."""
    from emodel.mission import refinement

    ms = problem.ms
    names = list(problem.variables)
    better = ms.objective_info.better
    for name, v in problem.variables.items():
        if name not in ("NS", "NP"):
            v.fix(point[name])
    ms.fix_topology(NS=point["NS"], NP=point["NP"])
    out = FinalMesh(None, dict(point), search_objective)
    try:
        result = ms.solve(screen=False, mesh=settings)
        out.ipopt_runs += result.ipopt_runs
        out.solves += 1
        out.result = result
        if not result.ok:
            return out
        seen = {problem._key(point)}
        for _ in range(rounds + 1):
            twin, variables = _pinned_twin(out.result, names)
            base = out.result.summary["objective"]
            warm = out.result.warm_start
            best = None
            candidates = []
            for name in names:
                for step in (-1, 1):
                    cand = dict(out.point)
                    cand[name] += step
                    lo, hi = problem.box[name]
                    if not lo <= cand[name] <= hi or problem.screen(cand) is not None or problem._key(cand) in seen:
                        continue
                    seen.add(problem._key(cand))
                    candidates.append(cand)
            for cand, (r, runs) in zip(candidates, _solve_each_at(twin, variables, candidates, warm, problem.jobs)):
                out.ipopt_runs += runs
                out.solves += 1
                value = r.summary["objective"] if r.ok else None
                out.neighbours.append({"point": cand, "objective": value, "status": r.status})
                if value is not None and better(value, base) and (best is None or better(value, best[1])):
                    best = (cand, value, r)
            out.result.restore()
            twin.fix_topology(NS=out.point["NS"], NP=out.point["NP"])
            if best is None or len(out.moved) == rounds:
                break
            out.moved.append(dict(out.point))
            cand, _, r = best
            out.point = cand
            refined = refinement.refine(r, settings)
            out.ipopt_runs += sum(1 for _ in (refined.mesh_history or {}).get("passes", [])[1:])
            out.result = refined
    except KeyboardInterrupt:
        out.interrupted = True
    return out


def refine_choice(mission, aircraft, point, objective, *, box=None, transcription=None, solver=None,
                  jobs=None) -> dict | None:
    """A study's choice on the starting mesh (``point``, e.g. a sweep's best grid point, scored
    ``objective`` there) refined and compared with its integer neighbours inside ``box`` ({'NS': (lo,
    hi), 'NP': (lo, hi)}, default the aircraft's design box) on its final mesh, as ``design`` does with
    branch and bound's optimum (:func:`on_final_mesh`; it moves to a better neighbour).  Returns
    {'json': FinalMesh.as_dict plus 'NS', 'NP', 'objective' (on the final mesh), 'result': the
    Result} or None with the transcription's ``mesh`` 'fixed' (the starting mesh only).  ``transcription``:
    the study's (emodel.mission.Transcription: the starting mesh, the scheme, the refinement);
    ``solver``: SolverSettings or a backend name (emodel.solver.SolverSettings)."""
    from emodel.mission.library import build_mission
    from emodel.parallel.forked import resolve_jobs
    from emodel.params import load_aircraft

    ac = aircraft if not isinstance(aircraft, str) else load_aircraft(aircraft)
    asked = Transcription.of(transcription)
    ms = build_mission(mission, ac, transcription=asked.of_phases(), solver=solver)
    settings = asked.mesh_settings(ms.mesh)
    if not settings.adaptive:
        return None
    problem = DesignProblem(ms, jobs=resolve_jobs(jobs))
    if box is not None:
        problem.box = {**problem.box, **{k: (int(lo), int(hi)) for k, (lo, hi) in box.items()}}
    final = on_final_mesh(problem, {k: int(v) for k, v in point.items()}, float(objective), settings)
    if final.result is None or not final.result.ok:
        return {"json": {"status": final.result.status if final.result is not None else "interrupted",
                         "NS": int(point["NS"]), "NP": int(point["NP"]), "objective": None},
                "result": final.result}
    return {"json": final.answer(problem.variables, sum(p.nfe for p in ms.phases)), "result": final.result}


def design(mission, aircraft="bwb6", *, nfe=None, scheme=None, ncp=None, solver=None, esc_model=None,
           progress=True, plot=None, jobs=None, mesh=None, mesh_tol=None):
    """The main job: the relaxed optimum (best of several starts), the integer optimum,
    their gap, the IPOPT runs spent, and a report.  Returns a dict with 'json' and
    'report' (text), and the Results of both optima.  ``jobs``: point solves side by side
    (default: every core this process may use; 1: one after another, with the same results).
    ``esc_model``: "current" or "power" (None: the aircraft's, Aircraft.with_esc_model).  ``solver``:
    the backend and IPOPT options of every solve (emodel.solver.SolverSettings or a backend name).

    ``mesh`` ('auto', the default, or 'fixed'), ``mesh_tol``: branch and bound searches on the
    starting mesh (``nfe``); with 'auto' its integer optimum is then refined until its answer passes
    its own checks and compared with its integer neighbours on that final mesh
    (:func:`on_final_mesh`), and the relaxed optimum is solved there too, so that the two optima and
    their gap are on one mesh."""
    from emodel.mission.library import build_mission
    from emodel.params import load_aircraft
    from emodel.parallel.forked import in_child, resolve_jobs
    from emodel.steady import design_point

    ac = (aircraft if not isinstance(aircraft, str) else load_aircraft(aircraft)).with_esc_model(esc_model)
    asked = Transcription(nfe=nfe, scheme=scheme, ncp=ncp, mesh=mesh, mesh_tol=mesh_tol)
    ms = build_mission(mission, ac, transcription=asked.of_phases(), solver=solver)
    settings = asked.mesh_settings(ms.mesh)
    info = ms.objective_info
    problem = DesignProblem(ms, jobs=resolve_jobs(jobs))

    # Relaxed optimum, first start: the paper's design method (MODEL.md s.10), as the
    # relaxation of the whole box that branch and bound solves first.
    candidates = []
    source = ms.source if ms.source in ac.missions else "max_range"
    # the design method (steady flight, numpy) in a forked copy while the relaxation is translated here
    guessing = in_child(lambda: design_point(ac, mission=source)) if problem.jobs > 1 else None
    if guessing is not None:
        from emodel.solver.plugin import prepare

        ms.discretize()
        prepare(ms.model, ms.solver.backend)
    try:
        guess = guessing.result() if guessing is not None else None
        if guess is None:   # one after another, or the copy failed (a bad mission table raises here)
            guess = design_point(ac, mission=source)
        problem.root_start = (float(guess["NS"]), float(guess["NP"]))
    except (KeyError, ValueError):
        pass   # the centre of the box
    bnb = integer_design(ms, progress=progress, problem=problem, keep_on_interrupt=True)
    root = problem.root_result
    if root is not None and root.ok:
        where = "the design method's steady-state guess" if problem.root_start else "the centre of the box"
        candidates.append((f"{where} (branch and bound's root)", root, root.warm_start))

    integer_result, checking = None, None
    interrupted = bnb.status == "interrupted"
    if bnb.point and interrupted:   # Ctrl-C: the incumbent as found, no new solve
        integer_result = problem.results.get(problem._key(bnb.point))
    final = None
    if bnb.point and not interrupted and settings.adaptive:
        final = on_final_mesh(problem, {k: int(v) for k, v in bnb.point.items()}, float(bnb.objective), settings)
        problem.ipopt_runs += final.ipopt_runs
        interrupted = final.interrupted
        if final.result is not None and final.result.ok:
            candidates = []   # the root relaxation is on the search's mesh: no comparison across meshes
    if bnb.point and interrupted:   # Ctrl-C: the incumbent as found, no new solve
        integer_result = problem.results.get(problem._key(bnb.point))
        final = None
    elif bnb.point:
        integer_result = final.result if final is not None and final.result.ok else problem.result_at(bnb.point)
        where_ms = integer_result.mission
        # the report's checks of the integer optimum (a re-simulation, ...) in a forked copy, while
        # the relaxed starts below run here: they read only the Result's own values
        checking = _checks_in_child(integer_result) if problem.jobs > 1 else None
        try:
            # Relaxed optimum, last start: the integer optimum with NS, NP freed (kept near the
            # start first; with IPOPT's defaults if that still ends worse than the integer point),
            # on the integer optimum's mesh.
            for freed, runs in freed_relaxations(where_ms, integer_result.warm_start,
                                                 integer_result.summary["objective"]):
                problem.ipopt_runs += runs
                if freed.ok:
                    candidates.append((FREED, freed, where_ms.values()))
        except KeyboardInterrupt:   # Ctrl-C in the relaxed starts: report what was found
            interrupted = True
        except BaseException:
            if checking is not None:
                checking.stop()
            raise

    if integer_result is not None and checking is not None:
        checks = checking.result()
        checking = None
        if checks is not None:
            integer_result.set_checks(checks)

    best = None
    for label, result, values in candidates:
        value = result.summary["objective"]
        if best is None or info.better(value, best[1].summary["objective"]):
            best = (label, result, values, result.summary["NS"], result.summary["NP"])
    if integer_result is not None:
        integer_result.restore()
        if integer_result.ok and (best is None or info.better(integer_result.summary["objective"],
                                                              best[1].summary["objective"])):
            # every relaxed solve ended at a worse local optimum: the integer point itself is
            # the best point of the relaxation known
            best = ("none better than the integer optimum itself (every relaxed solve ended at a worse "
                    "local optimum)", integer_result, integer_result.warm_start, integer_result.summary["NS"],
                    integer_result.summary["NP"])

    d = ac.design
    n_box = (d.NS_max - d.NS_min + 1) * (d.NP_max - d.NP_min + 1)
    relaxed_json = {"NS": None, "NP": None, "objective": info.as_dict(None),
                    "status": root.status if root is not None else "not solved",
                    "start": None, "starts_tried": len(candidates)}
    if best is not None:
        label, result, _, NS, NP = best
        # IPOPT relaxes bounds by bound_relax_factor (1e-8); report the design inside its box
        relaxed_json.update(NS=float(min(max(NS, d.NS_min), d.NS_max)), NP=float(min(max(NP, d.NP_min), d.NP_max)),
                            objective=info.as_dict(result.summary["objective"]), status="optimal", start=label)
    integer_json = {"NS": None, "NP": None, "objective": info.as_dict(None),
                    "status": "interrupted" if interrupted else bnb.status}
    bound_json = {"value": None, "gap": None, "certified": False, "certificate": CERTIFICATE,
                  "convention": "bound = best relaxed objective found; gap = |bound - objective| / |objective|"}
    if bnb.point:
        objective = float(bnb.objective)
        point = bnb.point
        if final is not None and final.result is not None and final.result.ok:
            objective, point = float(final.result.summary["objective"]), final.point
        integer_json.update(NS=int(point["NS"]), NP=int(point["NP"]), objective=info.as_dict(objective))
        if best is not None:
            bound = best[1].summary["objective"]
            bound_json.update(value=float(bound), gap=abs(bound - objective) / max(abs(objective), 1e-12))
    effort = {"ipopt_runs": problem.ipopt_runs, "solves": problem.evaluations + len(candidates),
              "branch_and_bound_solves": bnb.nlp_solves, "polish_solves": bnb.polish_solves, "box_points": n_box,
              "jobs": problem.jobs}
    effort["final_mesh_solves"] = final.solves if final is not None else 0
    out_json = {"mission": str(mission), "aircraft": ac.name, "cell": ac.cell.name, "esc_model": ms.aircraft.esc_model,
                "formulation": ac.formulation,
                "transcription": phases(ms),
                "mesh": {"mode": settings.mode, "tol": settings.tol, "objective_tol": settings.objective_tol,
                         "search_intervals": sum(p.nfe for p in ms.phases),
                         "final": final.as_dict(problem.variables) if final is not None and final.result is not None
                         and final.result.ok else None},
                "objective": {"name": info.label, "sense": info.sense, "units": info.units},
                "relaxed": relaxed_json, "integer": integer_json, "bound": bound_json, "effort": effort,
                "interrupted": interrupted}
    if ms.thermal and not interrupted:   # what the cells' temperature limit did (docs/MODEL.md s.12)
        from emodel.studies.thermal import study_without, thermal_design

        without = study_without(lambda aircraft: design(mission, aircraft, nfe=nfe, scheme=scheme, ncp=ncp,
                                                        solver=solver, progress=False,
                                                        jobs=jobs, mesh=mesh, mesh_tol=mesh_tol), ac)
        out_json["thermal"] = thermal_design(integer_result, integer_json, without and without["json"]["integer"],
                                             ipopt_runs=without and without["json"]["effort"]["ipopt_runs"])
    report = design_report(out_json, integer_result.warnings() if integer_result is not None else [])
    if plot and not interrupted:
        from emodel.mission.plots import plot_trajectories

        shown = [r for r in (best[1] if best else None, integer_result) if r is not None]
        labels = []
        if best is not None:
            labels.append(f"relaxed NS={relaxed_json['NS']:.2f}, NP={relaxed_json['NP']:.2f}")
        if integer_result is not None:
            labels.append(f"integer NS={integer_json['NS']}, NP={integer_json['NP']}")
        plot_trajectories(shown, path=plot, labels=labels,
                          title=f"{mission}: relaxed and integer optima ({info.label})")
    return {"json": out_json, "report": report, "bnb": bnb, "relaxed": best[1] if best else None,
            "integer": integer_result}
