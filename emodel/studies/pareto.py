"""The Pareto front of two missions' objectives over integer pack designs (issue 11 s.3).

Epsilon constraint over the integer designs.  The two missions A (first) and
B form one campaign: its blocks share NS and NP, its objective is A's own,
and B's objective carries the bound f_B <= eps (>= for a maximised f_B).
Starting with no bound, each level finds the integer optimum of A under the
bound by branch and bound and the integer polish, exactly as ``design``
does for one mission; the next level tightens the bound just past the B
value of the design found (by ``rtol`` relative), until no integer design
is left.  The designs found, filtered for dominance, are the front; its
first point is A's own integer optimum, its last B's.

What is one model and what is not.  The relaxations (the node bounds) are
solves of the campaign model: NS, NP continuous and shared, both
trajectories, the epsilon bound on B's block.  An integer design is scored
as ``design`` scores it, by each mission's own solve at that design (the
steady-state start and the second start); at a fixed design the blocks
share nothing, so this is the campaign's value there, and it is cached
across the levels, so no design is solved twice.

With several cells, each cell has its front; a cell whose ideal point (the
best relaxed A and the best relaxed B of that cell, each a relaxed estimate
from a few starts, not a bound: see emodel.studies.cells) is dominated by the
front found so far is pruned, a heuristic the report and the JSON name
(``pruning``).  Once a cell's front is searched, each mission's ideal value is
the best relaxed value known, as ``design`` reports it: the estimate, the
trajectory of the best design of that mission scored in the cell with NS, NP
freed, or that design itself (``cells.relaxed_after_search``).
"""
from __future__ import annotations

import math

from emodel.mission.campaign import Campaign
from emodel.mission.transcription import Transcription
from emodel.search.bnb import NodeResult
from emodel.studies.campaign_design import TargetProblem, relaxed_estimate, standalone, within
from emodel.studies.design import CERTIFICATE, integer_design
from emodel.studies.pack_limits import PackLimits
from emodel.studies.reports import pareto_report
from emodel.studies.thermal import COMPARED, INTERRUPTED, study_without, temperature, thermal_design

PARETO_RTOL = 1e-5     # the next level asks B to improve by this much (relative): closer B values are one
MAX_LEVELS = 100       # a guard: a front of more points than this is cut, and the result says so
PRUNING = ("heuristic: a cell is pruned when its ideal point (each mission's relaxed estimate over the box, the best "
           "of a few local optima of a nonconvex NLP, not a bound) is dominated by the front found so far")
METHOD = ("epsilon constraint over integer designs: maximise/minimise the first mission's objective by branch and "
          "bound with the second's bounded, tightening the bound past each design found; relaxations are solves "
          "of one campaign model (shared NS, NP), integer designs are scored by each mission's own solve")


class EpsilonProblem(TargetProblem):
    """The integer problem of one epsilon level: relaxations on the campaign (with B's bound), integer
    points scored by the two standalone missions' evaluations (``scorers``, shared across levels)."""

    def __init__(self, campaign, scorers, first, second, epsilon, *, limits=None, root=None):
        super().__init__(campaign, limits)
        self.scorers, self.first, self.second, self.epsilon = scorers, first, second, epsilon
        self.second_sense = scorers[second].ms.sense
        self.root = root if root is not None else {}   # the last root relaxation's values, across levels
        self.relaxations = 0
        campaign.bound(second, epsilon)

    def relax(self, bounds, warm):
        """As TargetProblem's; the root relaxation starts from the previous level's root (a
        continuation in epsilon: the bound moved a little), falling back to the cold start."""
        root, self.relaxations = self.relaxations == 0, self.relaxations + 1   # branch and bound solves its root first
        if root and warm is None:
            warm = self.root.get("warm")
        node = super().relax(bounds, warm)
        if root and node.ok and node.warm is not None:
            self.root["warm"] = node.warm
        return node

    def within(self, value) -> bool:
        if self.epsilon is None:
            return True
        return value <= self.epsilon if self.second_sense == "min" else value >= self.epsilon

    def evaluate(self, point, warm=None):
        key = (int(point["NS"]), int(point["NP"]))
        cached = self.evaluated.get(key)
        if cached is not None:
            return cached
        # the scorers count their own solves; this problem's counters keep the relaxations
        nodes = {name: scorer.evaluate(point) for name, scorer in self.scorers.items()}
        failed = [(name, n) for name, n in nodes.items() if not n.ok]
        values = {"NS": key[0], "NP": key[1]}
        if failed:
            name, n = failed[0]
            node = NodeResult(n.status, math.nan, values, None, f"mission {name}: {n.message}")
        elif not self.within(nodes[self.second].objective):
            node = NodeResult("infeasible", math.nan, values, None,
                              f"mission {self.second}: objective {nodes[self.second].objective:.8g} beyond the "
                              f"bound {self.epsilon:.8g}")
        else:
            node = NodeResult("optimal", nodes[self.first].objective, values, None, "")
        self.evaluated[key] = node
        return node


def dominates(p, q, senses) -> bool:
    """p dominates q: no worse in every objective, better in one (senses: 'min'/'max' per objective)."""
    sign = [1.0 if s == "min" else -1.0 for s in senses]
    a = [s * v for s, v in zip(sign, p)]
    b = [s * v for s, v in zip(sign, q)]
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def non_dominated(points, senses, key=lambda p: p):
    """The points that no other point dominates (first of equal ones kept)."""
    out = []
    for i, p in enumerate(points):
        if any(dominates(key(q), key(p), senses) for j, q in enumerate(points) if j != i):
            continue
        if any(tuple(key(q)) == tuple(key(p)) for q in out):
            continue
        out.append(p)
    return out


class CellFront:
    """The front of one cell: its campaign, scorers, levels and points."""

    def __init__(self, aircraft, missions, transcription, *, limits, solver=None, jobs=1):
        self.campaign = Campaign(aircraft, name="_and_".join(_label(m) for m in missions), solver=solver)
        keys = []   # the campaign's block names (a mission file's stem), which key everything below
        for name in missions:
            self.campaign.add(name, **transcription.of_phases())
            keys.append(list(self.campaign.missions)[-1])
        limits.constrain(self.campaign)
        self.campaign.optimize(keys[0])
        # each mission alone, within the limits, to score designs and to bound the cell's ideal point
        self.scorers = {key: TargetProblem(within(standalone(self.campaign, key), limits), limits, jobs)
                        for key in keys}
        self.missions, self.limits = tuple(keys), limits
        self.levels: list[dict] = []
        self.points: list[dict] = []
        self.root: dict = {}    # the root relaxation's values, carried from one level to the next
        self.relaxation_solves = self.relaxation_runs = 0
        self.truncated = False
        self.interrupted = False   # Ctrl-C during solve(): the points found before it are kept
        self.cut_level = None      # after Ctrl-C: the level in flight, {"epsilon", "point"} (its best design so far)
        self.why_empty = None      # a front with no design: why (the first level found none)

    def ideal(self) -> dict:
        """Each mission's relaxed estimate over the box alone: the cell's ideal point (not a bound)."""
        return {name: relaxed_estimate(scorer)[0] for name, scorer in self.scorers.items()}

    def ideal_after_search(self, ideal) -> dict:
        """``ideal`` once the front is searched: for each mission, the best relaxed value known from its
        estimate and the best design of that mission its scorer evaluated in this cell
        (``cells.relaxed_after_search``), never worse than that design."""
        from emodel.studies.cells import relaxed_after_search

        out = {}
        for name, scorer in self.scorers.items():
            better = scorer.ms.objective_info.better
            scored = [(key, node) for key, node in scorer.evaluated.items() if node.ok]
            if not scored:
                out[name] = ideal[name]
                continue
            key, node = scored[0]
            for k, n in scored[1:]:
                if better(n.objective, node.objective):
                    key, node = k, n
            point = dict(zip(scorer.variables, key))
            out[name] = relaxed_after_search(scorer, ideal[name], point, node.objective)[0]
        return out

    def solve(self, rtol=PARETO_RTOL, progress=False):
        """The epsilon-constraint levels, each adding the front point it finds.  Ctrl-C stops it with
        the points of the levels completed kept (``interrupted``): they are front points of this
        cell, the front may go on beyond the last; the level in flight keeps the best design its
        branch and bound had found (``cut_level``), a design both missions fly within its bound."""
        first, second = self.missions
        sense_b = self.scorers[second].ms.sense
        epsilon = None
        try:
            for _ in range(MAX_LEVELS):
                problem = EpsilonProblem(self.campaign, self.scorers, first, second, epsilon, limits=self.limits,
                                         root=self.root)
                bnb = integer_design(self.campaign, progress=progress, problem=problem, keep_on_interrupt=True)
                self.relaxation_runs += problem.ipopt_runs
                self.relaxation_solves += problem.evaluations
                level = {"epsilon": epsilon, "status": bnb.status, "relaxations": problem.evaluations, "point": None}
                if bnb.status == "interrupted":
                    self._cut(epsilon, bnb)
                    break
                if bnb.point is None:
                    self.levels.append(level)
                    if not self.points:
                        self.why_empty = self._why_empty(problem)
                    break
                point = {"NS": int(bnb.point["NS"]), "NP": int(bnb.point["NP"])}
                values = {name: self.scorers[name].evaluate(point).objective for name in self.missions}
                level["point"] = point
                self.levels.append(level)
                self.points.append({**point, "values": values, "epsilon": epsilon})
                b = values[second]
                step = rtol * max(abs(b), 1e-12)
                epsilon = b - step if sense_b == "min" else b + step
            else:
                self.truncated = True
        except KeyboardInterrupt:   # outside a level's search (or a second Ctrl-C): the level in flight is lost
            self.interrupted = True
            self.cut_level = self.cut_level or {"epsilon": epsilon, "point": None, "levels_finished": len(self.levels)}
        finally:
            self.campaign.bound(second, None)
        return self.points

    def _why_empty(self, problem):
        """Why the first level found no design both missions fly: each mission that flies none of the
        designs scored, and the joint relaxation's outcome (its binding constraints when infeasible)."""
        reasons = []
        for name, scorer in self.scorers.items():
            scored = list(scorer.evaluated.items())
            if scored and not any(node.ok for _, node in scored):
                (NS, NP), node = scored[0]
                reasons.append(f"mission {name} flies none of the {len(scored)} designs scored ({NS} x {NP}: "
                               f"{node.status}{f', {node.message}' if node.message else ''})")
        root = problem.root_result
        if root is not None and not root.ok:
            diagnosis = "; ".join(root.diagnosis)
            reasons.append(f"the relaxation with NS, NP free in the box is {root.status}"
                           + (f": {diagnosis}" if diagnosis else f" ({root.message})"))
        return "; ".join(reasons) or "no design of the box is feasible for both missions"

    def _cut(self, epsilon, bnb):
        """Ctrl-C in a level's branch and bound: its best design so far joins the points (its scores are
        the scorers' cached evaluations: nothing is solved), marked as from an unfinished level."""
        self.interrupted = True
        self.cut_level = {"epsilon": epsilon, "point": None, "levels_finished": len(self.levels)}
        if bnb.point is not None:
            point = {"NS": int(bnb.point["NS"]), "NP": int(bnb.point["NP"])}
            values = {name: self.scorers[name].evaluate(point).objective for name in self.missions}
            self.cut_level["point"] = point
            self.points.append({**point, "values": values, "epsilon": epsilon, "unfinished_level": True})

    def effort(self) -> dict:
        """Solves and IPOPT runs: the campaign's relaxations, each mission's own solves (its scores of
        integer designs and its ideal point), and their sums."""
        scored = {name: {"solves": s.evaluations, "ipopt_runs": s.ipopt_runs} for name, s in self.scorers.items()}
        return {"levels": len(self.levels),
                "relaxations": {"solves": self.relaxation_solves, "ipopt_runs": self.relaxation_runs},
                "scored": scored,
                "solves": self.relaxation_solves + sum(v["solves"] for v in scored.values()),
                "ipopt_runs": self.relaxation_runs + sum(v["ipopt_runs"] for v in scored.values())}


def pareto_front(aircraft, missions, *, cells=None, nfe=None, scheme=None, ncp=None, esc_model=None,
                 solver=None, limits=None, prune=True, progress=False, rtol=PARETO_RTOL, jobs=1, mesh=None,
                 mesh_tol=None):
    """The front of ``missions`` = (A, B), ready names or mission files, over integer designs of
    ``aircraft`` (and over ``cells``, catalogue names, if given).  Returns a dict with 'json', 'report'
    and 'fronts' ({cell name: CellFront}).  ``jobs``: where the missions' own point solves run (a
    number, or an ``emodel.studies.cluster`` Cluster; the same results).  ``esc_model``: "current" or
    "power" (None: the aircraft's, Aircraft.with_esc_model).  ``solver``: the backend and IPOPT options of
    every solve (emodel.solver.SolverSettings or a backend name).

    The front is searched on the starting mesh (one mesh for every design); with ``mesh`` 'auto' (the
    default) each design on it is then solved again by each mission with its mesh refined
    (:func:`refine_front`), and the JSON and the report give those values beside the search's and say
    whether a design is dominated on them.

    An ``aircraft`` that models the cells' temperature: each front design says where its hottest cell
    is (``front[i]['thermal']``, mission by mission), and the same front search runs again on the
    aircraft without the temperature (on the starting mesh, where the two fronts compare), so that
    ``json['thermal']`` can compare the two fronts: each end (each mission's best design both fly) with
    and without the limit, and the designs only the front without it has.  That second search costs
    about as much as the first (the report says how much)."""
    asked = Transcription(nfe=nfe, scheme=scheme, ncp=ncp, mesh=mesh, mesh_tol=mesh_tol)

    def search(aircraft, transcription=asked):
        return _search(aircraft, missions, cells=cells, transcription=transcription, solver=solver, limits=limits,
                       prune=prune, progress=progress, rtol=rtol, jobs=jobs)

    aircraft = aircraft.with_esc_model(esc_model)   # None: the aircraft's; it travels inside the aircraft
    out = search(aircraft)
    j = out["json"]
    if aircraft.thermal_enabled and j["front"] and not j["interrupted"]:
        fixed = Transcription.of(asked, mesh="fixed")   # the fronts compare on the starting mesh
        _add_thermal(j, out["fronts"], study_without(lambda ac: search(ac, fixed), aircraft))
        out["report"] = pareto_report(j, MAX_LEVELS)
    return out


def _add_thermal(j, fronts, without):
    """``j``'s thermal entries (see pareto_front): each front design's hottest cell, read off the missions'
    solves at it, and the comparison with ``without``, the front search's answer without the temperature
    (None: interrupted)."""
    names = [m["name"] for m in j["missions"]]
    for p in j["front"]:
        scorers = fronts[p["cell"]].scorers
        design = {"NS": p["NS"], "NP": p["NP"]}
        p["thermal"] = temperature({name: scorer.result_at(design) for name, scorer in zip(names, scorers.values())})
    binds = [p for p in j["front"] if p["thermal"]["on_limit"]]
    t = {"limit": j["front"][0]["thermal"]["limit"], "compared": COMPARED,
         "binds_at": [{"cell": p["cell"], "NS": p["NS"], "NP": p["NP"],
                       "missions": [n for n, m in p["thermal"]["missions"].items() if m["on_limit"]]} for p in binds],
         "T_cell_max": max(p["thermal"]["T_cell_max"] for p in j["front"]), "ends": {}, "front_without": None,
         "only_without": None, "ipopt_runs_without": None}
    if without is None:
        t["not_compared"] = INTERRUPTED
    else:
        w = without["json"]
        t["front_without"] = [{k: p[k] for k in ("cell", "NS", "NP", "objectives")} for p in w["front"]]
        t["ipopt_runs_without"] = w["effort"]["ipopt_runs"]
        designs = {(p["cell"], p["NS"], p["NP"]) for p in j["front"]}
        t["only_without"] = [p for p in t["front_without"] if (p["cell"], p["NS"], p["NP"]) not in designs]
    for name, end in j["ends"].items():
        here = {"cell": end["cell"], "NS": end["NS"], "NP": end["NP"], "objective": end["objectives"][name]}
        other = None
        if without is not None:
            e = without["json"]["ends"].get(name)
            other = {"cell": e["cell"], "NS": e["NS"], "NP": e["NP"], "objective": e["objectives"][name]} if e else \
                {"cell": None, "NS": None, "NP": None, "objective": {"value": None}, "status": "no design both fly"}
        scorers = fronts[end["cell"]].scorers
        results = {n: s.result_at({"NS": end["NS"], "NP": end["NP"]}) for n, s in zip(names, scorers.values())}
        t["ends"][name] = thermal_design(results, here, other)
    j["thermal"] = t

def _search(aircraft, missions, *, cells, transcription, solver, limits, prune, progress, rtol, jobs):
    """pareto_front's search on ``aircraft`` as it is (with or without the temperature), its front
    refined with the transcription's ``mesh`` 'auto'."""
    from emodel.mission.refinement import default_mode
    from emodel.params import load_cell

    if len(missions) != 2 or missions[0] == missions[1]:
        raise ValueError(f"a Pareto front takes two different missions, got {', '.join(map(str, missions))}")
    limits = limits or PackLimits()
    cell_list = [load_cell(c) if isinstance(c, str) else c for c in cells] if cells else [aircraft.cell]
    fronts, ideals, skipped = {}, {}, {}
    for cell in cell_list:
        ac = aircraft.with_cell(cell) if cells else aircraft
        try:
            limited = limits.aircraft(ac)
        except ValueError as exc:
            skipped[cell.name] = str(exc)
            continue
        fronts[cell.name] = CellFront(limited, tuple(map(str, missions)), transcription, limits=limits,
                                      solver=solver, jobs=jobs)
    names = [_label(m) for m in missions]
    some = next(iter(fronts.values()), None)
    if some is None:
        raise ValueError("the pack limits leave no design for any cell: " + "; ".join(skipped.values()))
    infos = [some.scorers[n].ms.objective_info for n in some.missions]
    senses = [i.sense for i in infos]
    # cells in the order of their ideal first objective, best first
    estimating = False
    if len(fronts) > 1:
        try:
            for name, front in fronts.items():
                ideals[name] = front.ideal()
        except KeyboardInterrupt:   # Ctrl-C before any front: nothing is searched
            estimating = True
            for front in fronts.values():
                front.interrupted = True
        sign = -1.0 if senses[0] == "max" else 1.0
        first = some.missions[0]
        order = [] if estimating else sorted(
            fronts, key=lambda n: (not ideals[n][first].ok, sign * ideals[n][first].objective if ideals[n][first].ok
                                   else 0.0))
    else:
        order = list(fronts)
    merged, status = [], {}
    for name in order:
        front = fronts[name]
        ideal = ideals.get(name)
        if prune and ideal is not None and merged and all(ideal[m].ok for m in front.missions):
            point = [ideal[m].objective for m in front.missions]
            if any(dominates([q["values"][m] for m in front.missions], point, senses) for q in merged):
                status[name] = "pruned"
                continue
        front.solve(rtol=rtol, progress=progress)
        status[name] = "interrupted" if front.interrupted else "solved" if front.points else "infeasible"
        if ideal is not None and not front.interrupted:
            try:
                ideals[name] = front.ideal_after_search(ideal)
            except KeyboardInterrupt:   # the front is complete; its ideal point stays the estimate
                front.interrupted = True
        merged = non_dominated(merged + [{**p, "cell": name} for p in front.points], senses,
                               key=lambda p: [p["values"][m] for m in front.missions])
        if front.interrupted:   # Ctrl-C: keep what was found, search no further
            break
    interrupted = [name for name in order or fronts if status.get(name) in (None, "interrupted")] \
        if any(f.interrupted for f in fronts.values()) else []
    own = {}
    if not interrupted:
        try:
            own = _own_optima(fronts, merged, list(some.missions), senses, progress)
        except KeyboardInterrupt:   # the front is complete; only the missions' own optima are missing
            interrupted = ["each mission's own optimum"]
        merged = complete_front(merged, own, list(some.missions), senses)
    settings = transcription.mesh_settings(default_mode())
    refined = None
    if not interrupted and settings.adaptive and merged:
        try:
            refined = refine_front(fronts, merged, list(some.missions), senses, settings)
        except KeyboardInterrupt:   # the front is complete; its refined values are missing
            interrupted = ["the front's refinement"]
    out = _json(fronts, ideals, status, skipped, merged, names, infos, limits, aircraft, some, own)
    out["mesh"] = {"mode": settings.mode, "tol": settings.tol, "search_intervals": {
        n: sum(p.nfe for p in some.campaign.missions[k].phases) for n, k in zip(names, some.missions)},
        "front_refined": refined is not None}
    if refined is not None:
        for point, entry in zip(out["front"], refined):
            point["refined"] = {n: {**entry[k], "objective": infos[i].as_dict(entry[k]["objective"])}
                                for i, (n, k) in enumerate(zip(names, some.missions))}
            point["dominated_when_refined"] = entry["dominated"]
        out["effort"]["refined_solves"] = len(refined) * len(some.missions)
    out["pruning"] = {"enabled": prune, "heuristic": True, "rule": PRUNING,
                      "pruned": [name for name, s in status.items() if s == "pruned"]}
    out["interrupted"] = interrupted
    if interrupted:
        out["interrupted_in"] = "the ideal points" if estimating else "the fronts"
    return {"json": out, "report": pareto_report(out, MAX_LEVELS), "fronts": fronts}


def refine_front(fronts, merged, keys, senses, settings):
    """Each front design solved again by each mission (``keys``) with its mesh refined until its own
    checks pass (``Mission.solve(mesh=settings)``), from the steady-state starts as its search score:
    per design {key: campaign_design.refined_entry, 'dominated'}, 'dominated' True when another front
    design is better in both refined values (None when a value is missing)."""
    from emodel.studies.campaign_design import refine_missions, refined_entry

    out = []
    for p in merged:
        entry = {}
        for key in keys:
            target = fronts[p["cell"]].scorers[key].ms   # the mission alone, or in a campaign of its pack limits
            if isinstance(target, Campaign):
                refined = refine_missions(target, p["NS"], p["NP"], settings)["missions"]
                entry[key] = next(iter(refined.values()))
            else:
                target.fix_topology(NS=p["NS"], NP=p["NP"])
                entry[key] = refined_entry(target.solve(screen=False, mesh=settings))
        out.append(entry)
    values = [[e[k]["objective"] for k in keys] for e in out]
    for k, (entry, v) in enumerate(zip(out, values)):
        entry["dominated"] = None if None in v else any(
            None not in w and dominates(w, v, senses) for j, w in enumerate(values) if j != k)
    return out


def complete_front(merged, own, keys, senses):
    """``merged`` with each mission's own integer optimum added where both missions fly it and no front
    design dominates it (marked ``found_by``): the epsilon levels step from design to design by branch
    and bound on a nonconvex NLP, whose node bounds are local, so a level can pass a non-dominated design
    by; a known design that nothing on the front beats belongs on it.  Front designs it dominates drop."""
    for k, key in enumerate(keys):
        o = own.get(key)
        if o is None or o["other"] is None:
            continue
        where = (o["cell"], o["NS"], o["NP"])
        if any((p["cell"], p["NS"], p["NP"]) == where for p in merged):
            continue
        values = {key: o["value"], keys[1 - k]: o["other"]}
        point = {"cell": o["cell"], "NS": o["NS"], "NP": o["NP"], "values": values, "epsilon": None,
                 "found_by": f"{key}'s own integer optimum (the epsilon levels passed it by)"}
        merged = non_dominated(merged + [point], senses, key=lambda p: [p["values"][m] for m in keys])
    return merged


def _own_optima(fronts, merged, keys, senses, progress):
    """Each mission's own integer optimum in the cell of its end of the front, by branch and bound
    on its scorer (the mission alone within the limits, as ``design`` solves it; the scores the front
    made are reused), and whether the other mission flies that design.  A front holds only designs
    both missions fly, so a mission's own optimum can lie off the front."""
    out = {}
    for k, key in enumerate(keys):
        if not merged:
            break
        sign = -1.0 if senses[k] == "max" else 1.0
        end = min(merged, key=lambda p: sign * p["values"][key])
        front = fronts[end["cell"]]
        bnb = integer_design(front.scorers[key].ms, progress=progress, problem=front.scorers[key])
        if bnb.point is None:
            continue
        point = {"NS": int(bnb.point["NS"]), "NP": int(bnb.point["NP"])}
        other = front.scorers[keys[1 - k]].evaluate(point)
        out[key] = {"cell": end["cell"], **point, "value": bnb.objective,
                    "other": other.objective if other.ok else None}
    return out


def _label(mission) -> str:
    from pathlib import Path

    return Path(str(mission)).stem if str(mission).endswith(".py") else str(mission)


def _json(fronts, ideals, status, skipped, merged, names, infos, limits, aircraft, some, own=None):
    keys = list(some.missions)

    def objectives(values):
        return {n: info.as_dict(values[k]) for n, k, info in zip(names, keys, infos)}

    front = [{"cell": p["cell"], "NS": p["NS"], "NP": p["NP"], "objectives": objectives(p["values"]),
              "epsilon": p["epsilon"], **({"unfinished_level": True} if p.get("unfinished_level") else {}),
              **({"found_by": p["found_by"]} if p.get("found_by") else {})}
             for p in merged]
    sign = [-1.0 if i.sense == "max" else 1.0 for i in infos]
    ends = {}
    if front:
        for k, (n, s) in enumerate(zip(names, sign)):
            best = min(front, key=lambda p: (s * p["objectives"][n]["value"],
                                             sign[1 - k] * p["objectives"][names[1 - k]]["value"]))
            ends[n] = best
    # each mission's own integer optimum: on the front when the other mission flies it (and then it
    # is that mission's end), off it otherwise ('other' None: the other mission cannot fly it)
    own_optima = {}
    for k, (n, key) in enumerate(zip(names, keys)):
        o = (own or {}).get(key)
        if o is None:
            continue
        other = names[1 - k]
        on_front = any((p["cell"], p["NS"], p["NP"]) == (o["cell"], o["NS"], o["NP"]) for p in front)
        own_optima[n] = {"cell": o["cell"], "NS": o["NS"], "NP": o["NP"], "on_front": on_front,
                         "objectives": {n: infos[k].as_dict(o["value"]),
                                        other: infos[1 - k].as_dict(o["other"])}}
    per_cell = []
    for name, f in fronts.items():
        ideal = ideals.get(name)
        per_cell.append({"cell": name, "status": status.get(name, "not reached"),
                         "front_points": len(f.points), "truncated": f.truncated,
                         "ideal": {n: ideal[k].objective if ideal[k].ok else None for n, k in zip(names, keys)}
                         if ideal else None,
                         # an estimate (not a bound) before the cell's front is searched, the best known after
                         "ideal_kind": ("best known" if status.get(name) == "solved" else "estimate") if ideal else None,
                         "points": [{"NS": p["NS"], "NP": p["NP"], "objectives": objectives(p["values"])}
                                    for p in f.points],
                         "effort": f.effort(), **({"cut_level": f.cut_level} if f.cut_level else {}),
                         **({"why_empty": f.why_empty} if f.why_empty else {})})
    for name, message in skipped.items():
        per_cell.append({"cell": name, "status": "no design", "message": message})
    total_solves = sum(c["effort"]["solves"] for c in per_cell if "effort" in c)
    total_runs = sum(c["effort"]["ipopt_runs"] for c in per_cell if "effort" in c)
    return {"missions": [{"name": n, "objective": {"name": i.label, "sense": i.sense, "units": i.units}}
                         for n, i in zip(names, infos)],
            "aircraft": aircraft.name, "esc_model": some.campaign.aircraft.esc_model, "limits": limits.as_dict(),
            "front": front, "ends": ends, "own_optima": own_optima, "cells": per_cell, "method": METHOD,
            "certificate": CERTIFICATE,
            "effort": {"nlp_solves": total_solves, "ipopt_runs": total_runs}}
