"""Topology optimisation of a mission: relaxed design, integer pass, sweeps (MODEL.md s.10-11).

This is where the generic machinery of emodel.topology meets the missions:
a mission (a ready one by name, or a user's file) is built once per process
and re-solved with NS and NP fixed (sweeps, enumeration), bounded (branch
and bound nodes) or free (the relaxed design).  NS and NP are fixed Vars,
i.e. parameters of the translated CasADi graph, so a new point costs no new
translation.
"""
from __future__ import annotations

import functools
import importlib
import importlib.util
import math
from pathlib import Path

import numpy as np
import pyomo.environ as pyo

from emodel.mission import diagnose
from emodel.topology.bnb import NodeResult, _relative_gap, branch_and_bound, enumerate_box
from emodel.topology.sweep import sweep


class MissionError(ValueError):
    """An unknown mission name or a mission file that does not define build()."""


def _mission_module(name_or_path):
    text = str(name_or_path)
    if text.endswith(".py") or "/" in text or Path(text).exists():
        path = Path(text)
        if not path.is_file():
            raise MissionError(f"mission file not found: {text}")
        spec = importlib.util.spec_from_file_location(f"emodel_user_mission_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    else:
        import missions

        if text not in missions.READY:
            raise MissionError(f"unknown mission {text!r}; ready missions: {', '.join(missions.READY)} "
                               "(or give a path to a mission .py file)")
        module = importlib.import_module(f"missions.{text}")
    if not callable(getattr(module, "build", None)):
        raise MissionError(f"mission {text!r} defines no build(aircraft, *, NS, NP, nfe, esc_model, dynamic)")
    return module


def build_mission(name_or_path, aircraft, *, NS=None, NP=None, nfe=None, esc_model=None, dynamic=False):
    """Build a ready mission (by name) or a user's mission file for ``aircraft``."""
    module = _mission_module(name_or_path)
    kw = {"NS": NS, "NP": NP, "esc_model": esc_model, "dynamic": dynamic}
    if nfe is not None:
        kw["nfe"] = nfe
    return module.build(aircraft, **kw)


def _load(aircraft):
    import emodel

    return aircraft if not isinstance(aircraft, (str, Path)) else emodel.load_aircraft(aircraft)


def _aircraft_key(aircraft) -> str:
    """A key that is the same in every process: the name/path, or the parameter set's repr."""
    return str(aircraft) if isinstance(aircraft, (str, Path)) else repr(aircraft)


# -- one design point, in whatever process runs it --------------------------------
_MISSIONS: dict = {}


def _cached_mission(mission, aircraft, nfe, esc_model):
    key = (str(mission), _aircraft_key(aircraft), nfe, esc_model)
    ms = _MISSIONS.get(key)
    if ms is None:
        ac = _load(aircraft)
        d = ac.design
        ms = _MISSIONS[key] = build_mission(mission, ac, NS=d.NS_min, NP=d.NP_min, nfe=nfe, esc_model=esc_model)
    return ms


def _summary_row(result) -> dict:
    s = result.summary
    row = {k: s.get(k) for k in ("objective", "t_f", "x_f", "Q_B_f", "soc_f", "E_Wh", "CL_mean", "iterations",
                                 "solve_seconds")}
    # optimal | infeasible (binding limits in 'diagnosis') | failed (<IPOPT outcome>)
    row["status"] = result.status if result.status in ("optimal", "infeasible") else f"failed ({result.status})"
    row["diagnosis"] = s.get("diagnosis", "")
    return row


def _warm_then_cold(ms, warm, backend, after_load=None):
    """Solve from ``warm`` (values of a solved neighbour; ``after_load`` may adjust them),
    falling back to the steady-state start (and its second start) if that fails."""
    if warm is not None:
        ms.load_values(warm)
        if after_load is not None:
            after_load()
        result = ms.solve(backend=backend, initialize=False, restarts=(), screen=False)
        if result.ok:
            return result
    return ms.solve(backend=backend, screen=False)


def solve_fixed(ms, NS, NP, warm=None, *, backend="cyipopt"):
    """Solve ``ms`` at the integer point (NS, NP); warm: values from a solved neighbour."""
    ms.fix_topology(NS=NS, NP=NP)
    return _warm_then_cold(ms, warm, backend)


def solve_point(point, warm, *, mission, aircraft, nfe=None, esc_model=None, backend="cyipopt"):
    """Sweep worker: one grid point -> a table row (module level, so it pickles)."""
    ms = _cached_mission(mission, aircraft, nfe, esc_model)
    result = solve_fixed(ms, point["NS"], point["NP"], warm, backend=backend)
    row = _summary_row(result)
    row["warm"] = ms.values() if result.ok else None
    return row


def screen_point(point, *, aircraft, h, Q_B, esc_model=None):
    """The steady-flight screen of a grid point (None: may be feasible)."""
    return diagnose.screen_point(_load(aircraft), point["NS"], point["NP"], h, Q_B, esc_model)


def mission_sweep(mission, aircraft, *, ns, np_, nfe=None, backend="cyipopt", esc_model=None, jobs=1,
                  executor=None, out=None, warm_start=True, progress=True, plot=None, screen=True):
    """Response surface over NS x NP: a DataFrame with one row per grid point
    (``df.attrs['sense']``: 'min' or 'max', the mission objective's sense).

    ``aircraft``: a bundled name, a TOML path or an ``Aircraft`` (e.g. a
    ``dataclasses.replace`` of one, for parameter studies).
    """
    ac = _load(aircraft)
    # a name or path is loaded by each worker; an Aircraft object (a frozen dataclass) is pickled to it
    shipped = str(aircraft) if isinstance(aircraft, (str, Path)) else ac
    fn = functools.partial(solve_point, mission=str(mission), aircraft=shipped, nfe=nfe,
                           esc_model=esc_model, backend=backend)
    ms = _cached_mission(mission, aircraft, nfe, esc_model)  # this process's copy: start state, sense
    screen_fn = None
    if screen:
        h0, Q0 = ms._start
        # the loaded parameter set travels with the screen: no TOML read per point
        screen_fn = functools.partial(screen_point, aircraft=ac, h=h0, Q_B=Q0, esc_model=esc_model)
    sense = ms.sense
    df = sweep(fn, {"NS": list(ns), "NP": list(np_)}, jobs=jobs, executor=executor, out=out, progress=progress,
               warm_start=warm_start, screen=screen_fn, sense=sense)
    if plot:
        from emodel.topology.plots import plot_surface

        label = getattr(_mission_module(mission), "OBJECTIVE_LABEL", "objective")
        plot_surface(df, optimum=sense, title=f"{mission}: {label} over NS x NP ({ac.name})",
                     zlabel=label, path=plot)
    df.attrs["sense"] = sense
    return df


# -- relaxed and integer design -----------------------------------------------------
def _node(result, problem) -> NodeResult:
    if result.ok:
        return NodeResult("optimal", float(result.summary["objective"]),
                          {name: pyo.value(v) for name, v in problem.variables.items()}, problem.ms.values(),
                          result.message)
    status = "infeasible" if result.status == "infeasible" else "failed"
    return NodeResult(status, math.nan, {}, None, result.message)


def relaxed_design(ms, *, start=None, backend="cyipopt"):
    """NS and NP free and continuous in the design box, solved with the trajectory."""
    ms.free_topology()
    if start is not None:
        ms.NS.set_value(start[0])
        ms.NP.set_value(start[1])
    return ms.solve(backend=backend, screen=False)


def integer_variables(ms) -> dict:
    """NS, NP and every other free Var of the mission whose domain is Integers/Binary, by name."""
    out = {"NS": ms.NS, "NP": ms.NP}
    for v in ms.model.component_data_objects(pyo.Var, descend_into=True):
        if v.is_integer() and not v.fixed and v is not ms.NS and v is not ms.NP:
            if v.lb is None or v.ub is None:
                raise ValueError(f"integer variable {v.name!r} needs finite bounds for the integer pass")
            out[v.name] = v
    return out


class _Problem:
    """The relaxation and the fixed-integer solve of one mission, for branch and bound.

    The integer variables are NS, NP and any Var of the mission a user declared
    over the Integers (``integer_variables``); the NLP solves treat them as
    continuous inside the node's box.
    """

    def __init__(self, ms, backend):
        self.ms, self.backend = ms, backend
        self.h0, self.Q0 = ms._start
        self.variables = integer_variables(ms)
        self.box = {name: (int(math.ceil(v.lb - 1e-9)), int(math.floor(v.ub + 1e-9)))
                    for name, v in self.variables.items()}
        self.evaluated: dict = {}
        self.solves = 0  # evaluate() calls that ran IPOPT (cache misses)

    def polish(self, point, objective, sense):
        """1-opt integer local search around the incumbent.

        Node bounds from a nonconvex NLP are only local, so branch and bound can
        stop at an incumbent that an integer neighbour beats; move to the best
        neighbour (one variable +- 1) while one improves.  Returns (point, objective).
        """
        better = (lambda a, b: a > b) if sense == "max" else (lambda a, b: a < b)
        while True:
            best = None
            for name in point:
                for step in (1, -1):
                    cand = dict(point)
                    cand[name] += step
                    lo, hi = self.box[name]
                    if not lo <= cand[name] <= hi or self.screen(cand) is not None:
                        continue
                    node = self.evaluate(cand)
                    if node.ok and better(node.objective, objective) and (best is None or better(node.objective, best[1])):
                        best = (cand, node.objective)
            if best is None:
                return point, objective
            point, objective = best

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
            if warm is None:
                for name, v in self.variables.items():
                    v.set_value(0.5 * sum(bounds[name]))
            # after loading warm values, clip them into this node's box
            result = _warm_then_cold(self.ms, warm, self.backend, after_load=lambda: self._set_box(bounds))
            return _node(result, self)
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
        key = tuple(int(point[name]) for name in self.variables)
        cached = self.evaluated.get(key)
        if cached is not None:
            return cached
        self.solves += 1
        for name, v in self.variables.items():
            if name not in ("NS", "NP"):
                v.fix(int(point[name]))
        result = solve_fixed(self.ms, key[0], key[1], None, backend=self.backend)
        node = self.evaluated[key] = _node(result, self)
        return node

    def screen(self, point):
        return diagnose.screen_point(self.ms.aircraft, point["NS"], point["NP"], self.h0, self.Q0, self.ms.esc_model)


def integer_design(ms, *, backend="cyipopt", progress=True, enumerate_all=False):
    """Branch and bound (or enumeration) for integer NS, NP (and any user integer Var) over their box."""
    problem = _Problem(ms, backend)
    bounds = dict(problem.box)
    sense = ms.sense
    if enumerate_all:
        return enumerate_box(problem.evaluate, bounds, sense, screen=problem.screen, progress=progress)
    result = branch_and_bound(problem.relax, bounds, sense, evaluate=problem.evaluate, screen=problem.screen,
                              progress=progress)
    result.polish_solves = 0
    result.bound_certified = True
    if result.point:
        before = problem.solves
        point, objective = problem.polish({k: int(v) for k, v in result.point.items()}, result.objective, sense)
        result.polish_solves = problem.solves - before
        if point != result.point:
            result.point, result.objective = point, objective
            result.best = problem.evaluated[tuple(point[name] for name in problem.variables)]
            beats_bound = objective > result.bound if sense == "max" else objective < result.bound
            # a point better than the best node bound shows the local NLP bounds were not
            # bounds (nonconvex NLP): then no gap is certified
            result.gap = math.nan if beats_bound else _relative_gap(objective, result.bound)
            result.bound_certified = not beats_bound
        result.nlp_solves += result.polish_solves
    return result


def design(mission, aircraft="bwb6", *, nfe=None, backend="cyipopt", esc_model=None, progress=True, plot=None):
    """The main job: relaxed optimum, integer optimum (gap, NLP solves) and a comparison table."""
    from emodel.steady import design_topology

    ac = _load(aircraft)
    ms = build_mission(mission, ac, nfe=nfe, esc_model=esc_model)
    try:
        guess = design_topology(ac, mission=str(mission), esc_model=esc_model)
        start = (float(guess["NS"]), float(guess["NP"]))
    except (KeyError, ValueError):
        start = None
    relaxed = relaxed_design(ms, start=start, backend=backend)
    d = ac.design
    # IPOPT relaxes bounds by bound_relax_factor (1e-8); report the design inside its box
    relaxed_row = {"NS": min(max(pyo.value(ms.NS), d.NS_min), d.NS_max),
                   "NP": min(max(pyo.value(ms.NP), d.NP_min), d.NP_max),
                   "objective": relaxed.summary["objective"] if relaxed.ok else None, "status": relaxed.status}
    bnb = integer_design(ms, backend=backend, progress=progress)
    sense = ms.sense
    integer_row = {"NS": None, "NP": None, "objective": None, "gap": None, "nlp_solves": bnb.nlp_solves,
                   "bound": None, "status": bnb.status}
    integer_result = None
    if bnb.point:
        integer_row.update(NS=int(bnb.point["NS"]), NP=int(bnb.point["NP"]), objective=float(bnb.objective),
                           gap=None if not np.isfinite(bnb.gap) else float(bnb.gap),
                           bound=None if not np.isfinite(bnb.bound) else float(bnb.bound))
        integer_result = solve_fixed(ms, integer_row["NS"], integer_row["NP"], bnb.best.warm if bnb.best else None,
                                     backend=backend)
    lines = [f"mission {mission} on {ac.name} ({ms.esc_model} ESC model)", "",
             "|            | NS      | NP      | objective    | status |",
             "|------------|---------|---------|--------------|--------|",
             f"| relaxed    | {relaxed_row['NS']:7.3f} | {relaxed_row['NP']:7.3f} | "
             f"{_fmt(relaxed_row['objective'])} | {relaxed.status} |"]
    if integer_row["NS"] is not None:
        d = ac.design
        n_box = (d.NS_max - d.NS_min + 1) * (d.NP_max - d.NP_min + 1)
        lines.append(f"| integer    | {integer_row['NS']:7d} | {integer_row['NP']:7d} | {_fmt(integer_row['objective'])} | {bnb.status} |")
        gap = integer_row["gap"]
        gap_text = (f"{100 * gap:.3g} % (w.r.t. local NLP node bounds)" if gap is not None else
                    "not certified (the integer polish beat the best node bound: the NLP bounds are local)")
        lines += ["", f"gap to the best node bound: {gap_text}; "
                  f"{bnb.nlp_solves} NLP solves ({bnb.polish_solves} of them in the integer polish) "
                  f"against {n_box} points in the box"]
        if relaxed_row["objective"] is not None and (
                (integer_row["objective"] > relaxed_row["objective"]) == (sense == "max")
                and integer_row["objective"] != relaxed_row["objective"]):
            lines.append("note: the integer optimum beats the relaxed one: the trajectory NLP is nonconvex and the "
                         "relaxed solve found a local optimum (node bounds are local too; see README, Limits)")
    else:
        lines.append("| integer    | -       | -       | -            | no feasible integer point |")
    if plot and integer_result is not None:
        integer_result.plot(plot, title=f"{mission}: integer optimum NS={integer_row['NS']}, NP={integer_row['NP']}")
    return {"json": {"relaxed": relaxed_row, "integer": integer_row}, "report": "\n".join(lines),
            "bnb": bnb, "relaxed": relaxed, "integer": integer_result}


def _fmt(v):
    return f"{v:12.6g}" if v is not None else "           -"


def bonmin_design(ms, *, options=None, seeds=(1, 2, 3)):
    """Independent MINLP cross-check: CasADi's bundled Bonmin on the same translated graph.

    NS and NP are free with ``discrete`` flags; every other variable is
    continuous.  Returns (NS, NP, objective, return status) of the best run.
    Bonmin's B-BB is NLP-based, so on a nonconvex problem it is a local method
    too: it re-solves the root from 5 and every node from 2 random points
    (``num_resolve_at_root``/``num_resolve_at_node``; without them it stops at
    the relaxation's local optimum, 10 x 16 on task 1), and it runs once per
    random seed in ``seeds`` (deterministic per seed; measured on task 2:
    seeds 1 and 3 reach 12 x 16, seed 2 stops at 10 x 16), keeping the best.
    """
    import casadi as ca

    from emodel.solver import translated

    relaxed = relaxed_design(ms)          # start Bonmin from the relaxed optimum
    if not relaxed.ok:
        raise RuntimeError(f"the relaxed design did not solve ({relaxed.status}); no start for Bonmin")
    # Bonmin's integrality applies to the solver's variable, so NS and NP must be unscaled.
    ms.model.scaling_factor[ms.NS] = 1.0
    ms.model.scaling_factor[ms.NP] = 1.0
    nlp = translated(ms.model)
    flags = [v is ms.NS or v is ms.NP for v in nlp.x_vars]
    if sum(flags) != 2:
        raise RuntimeError("NS and NP must both be free decision variables for the Bonmin cross-check")
    lbx, ubx = nlp.variable_bounds()
    lbg, ubg = nlp.constraint_bounds()
    p = nlp.parameter_values()
    x0 = nlp.initial_point(lbx, ubx)
    best = None
    for seed in seeds:
        opts = {"discrete": flags, "print_time": False,
                "bonmin": {"bb_log_level": 0, "nlp_log_level": 0, "algorithm": "B-BB",
                           "nlp_failure_behavior": "fathom", "num_resolve_at_root": 5, "num_resolve_at_node": 2,
                           "random_generator_seed": seed, **(options or {})}}
        solver = ca.nlpsol("emodel_bonmin", "bonmin", {"x": nlp.x_sym, "p": nlp.p_sym, "f": nlp.f_min, "g": nlp.g},
                           opts)
        sol = solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        status = solver.stats().get("return_status", "unknown")
        f_min = float(sol["f"])  # the solver's minimised, scaled objective: smaller is better
        if status == "SUCCESS" and (best is None or f_min < best[0]):
            best = (f_min, np.asarray(sol["x"]).ravel(), status)
    if best is None:
        return None, None, math.nan, status
    f_min, x, status = best
    nlp.load(x, p)
    objective = f_min / (nlp.sense * nlp.obj_scale)
    return round(pyo.value(ms.NS)), round(pyo.value(ms.NP)), objective, status
