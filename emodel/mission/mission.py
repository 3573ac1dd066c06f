"""Missions: phases linked by state continuity, shared topology, an objective.

A mission script reads like the problem statement (MODEL.md section 7)::

    ac = emodel.load_aircraft("bwb6")
    mission = Mission(ac, NS=10, NP=6)
    cruise = mission.add_phase("cruise", nfe=60)
    mission.start_steady_level(h=100.0, Q_B=0.335)      # t0: level, unaccelerated
    mission.end_steady_level(h=100.0)                   # tf: level, unaccelerated, V(tf) = V(0)
    mission.constrain("budget", cruise.end("Q_B") - cruise.start("Q_B") == 0.3015)
    mission.maximize(cruise.end("x"))
    result = mission.solve()

Everything is plain Pyomo underneath (``mission.model``): add constraints or
objectives of your own there.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pyomo.environ as pyo

from emodel.mission import diagnose
from emodel.mission.phase import Phase
from emodel.mission.result import Result
from emodel.steady import cruise_optimum, steady_state

# Second starts for the "current" ESC model (MODEL.md s.9): climb-and-glide
# altitude excursions of these amplitudes (m) seed the solve away from steady
# flight; the best local optimum is kept.
EXCURSIONS_M = (300.0,)

# IPOPT options of every mission solve (user options are laid over them).
# expect_infeasible_problem: design points that cannot fly are common in sweeps;
# measured on 12 feasible bwb6 points it changed no iterate, and it cut the
# iterations to declare an infeasible climb from 732 to 82 (10 x 4), 1000+ to 54 (6 x 5).
IPOPT_OPTIONS = {"tol": 1e-8, "max_iter": 1000, "mu_strategy": "adaptive", "expect_infeasible_problem": "yes"}


class Mission:
    """A trajectory-optimisation problem over one or more phases."""

    def __init__(self, aircraft, *, name="mission", NS=None, NP=None, esc_model=None, dynamic=False,
                 integer=False):
        from emodel.params import Aircraft

        if not isinstance(aircraft, Aircraft):
            raise TypeError(f"aircraft must be an emodel.params.Aircraft (emodel.load_aircraft), got {type(aircraft).__name__}")
        self.aircraft = aircraft
        self.esc_model = esc_model or aircraft.esc.model
        self.dynamic = bool(dynamic)
        self.phases: list[Phase] = []
        self.model = m = pyo.ConcreteModel(name=name)
        d = aircraft.design
        m.NS = pyo.Var(bounds=(d.NS_min, d.NS_max), initialize=0.5 * (d.NS_min + d.NS_max),
                       domain=pyo.Integers if integer else pyo.Reals, doc="cells in series (design variable)")
        m.NP = pyo.Var(bounds=(d.NP_min, d.NP_max), initialize=0.5 * (d.NP_min + d.NP_max),
                       domain=pyo.Integers if integer else pyo.Reals, doc="cells in parallel (design variable)")
        m.scaling_factor = pyo.Suffix(direction=pyo.Suffix.EXPORT)
        m.scaling_factor[m.NS] = 1.0 / d.NS_max
        m.scaling_factor[m.NP] = 1.0 / d.NP_max
        m.links = pyo.ConstraintList(doc="state continuity between phases")
        m.boundary = pyo.ConstraintList(doc="boundary conditions (MODEL.md s.7)")
        m.user = pyo.ConstraintList(doc="mission constraints")
        self._start = None  # (h0, Q_B0)
        self._end_h = None
        if NS is not None or NP is not None:
            self.fix_topology(NS=NS, NP=NP)

    # -- composition --------------------------------------------------------
    def add_phase(self, name, *, nfe=60, duration=None, tf_bounds=(1.0, 36000.0)) -> Phase:
        if self.model.component(name) is not None:
            raise ValueError(f"mission already has a component named {name!r}")
        phase = Phase(self, name, nfe=nfe, duration=duration, tf_bounds=tf_bounds)
        if self.phases:
            prev = self.phases[-1]
            for q in prev.states():
                self.model.links.add(phase.start(q) == prev.end(q))
        self.phases.append(phase)
        return phase

    @property
    def first(self) -> Phase:
        self._need_phases()
        return self.phases[0]

    @property
    def last(self) -> Phase:
        self._need_phases()
        return self.phases[-1]

    def _need_phases(self):
        if not self.phases:
            raise RuntimeError("the mission has no phase yet: call mission.add_phase(...) first")

    def start_steady_level(self, *, h, Q_B):
        """t0: x = 0, h = h0, gamma = 0, dV/dt = dgamma/dt = 0, Q_B = Q_B0 (MODEL.md s.7)."""
        ph = self.first
        if Q_B < 0 or Q_B >= self.aircraft.cell.Q_rated:
            raise ValueError(f"initial consumed capacity Q_B = {Q_B} Ah is outside [0, Q_rated = {self.aircraft.cell.Q_rated})")
        ph.start("x").fix(0.0)
        ph.start("h").fix(float(h))
        ph.start("gamma").fix(0.0)
        ph.start("Q_B").fix(float(Q_B))
        for q in self._steady_states():
            self.model.boundary.add(ph.derivative(q, "start") == 0)
        self._start = (float(h), float(Q_B))

    def end_steady_level(self, *, h):
        """tf: h = h_f, gamma = 0, dV/dt = dgamma/dt = 0 and V(tf) = V(0) (MODEL.md s.7)."""
        ph = self.last
        ph.end("h").fix(float(h))
        ph.end("gamma").fix(0.0)
        for q in self._steady_states():
            self.model.boundary.add(ph.derivative(q, "end") == 0)
        self.model.boundary.add(ph.end("V") == self.first.start("V"))
        self._end_h = float(h)

    def _steady_states(self):
        """States whose rates vanish in steady flight: V, gamma and, in dynamic mode, the
        filtered current, the rotor speed and the PI integrator (no transient at t0, tf)."""
        return ("V", "gamma") + (("I_F", "omega", "speed_error_integral") if self.dynamic else ())

    def constrain(self, name, relation):
        """Add a named constraint (plain Pyomo relational expression)."""
        self.model.add_component(name, pyo.Constraint(expr=relation))
        return self.model.component(name)

    def minimize(self, expr, *, name="objective"):
        return self._objective(expr, pyo.minimize, name)

    def maximize(self, expr, *, name="objective"):
        return self._objective(expr, pyo.maximize, name)

    def _objective(self, expr, sense, name):
        m = self.model
        for obj in list(m.component_objects(pyo.Objective, descend_into=False)):
            obj.deactivate()
        if m.component(name) is not None:
            m.del_component(name)
        m.add_component(name, pyo.Objective(expr=expr, sense=sense))
        return m.component(name)

    @property
    def objective(self):
        objs = [o for o in self.model.component_objects(pyo.Objective, active=True)]
        if len(objs) != 1:
            raise RuntimeError("the mission needs exactly one active objective (mission.minimize/maximize)")
        return objs[0]

    @property
    def sense(self) -> str:
        """'min' or 'max': the sense of the mission's objective."""
        return "max" if self.objective.sense == pyo.maximize else "min"

    # -- topology -------------------------------------------------------------
    @property
    def NS(self):
        return self.model.NS

    @property
    def NP(self):
        return self.model.NP

    def fix_topology(self, *, NS=None, NP=None):
        d = self.aircraft.design
        for var, value, lo, hi, label in ((self.model.NS, NS, d.NS_min, d.NS_max, "NS"),
                                          (self.model.NP, NP, d.NP_min, d.NP_max, "NP")):
            if value is None:
                continue
            if not (lo <= value <= hi):
                raise ValueError(f"{label} = {value} is outside the design box [{lo}, {hi}] of the aircraft file")
            var.fix(float(value))

    def free_topology(self):
        self.model.NS.unfix()
        self.model.NP.unfix()

    # -- initialisation -------------------------------------------------------
    def initialize(self, *, V=None, excursion=0.0):
        """Initial guess from the steady state (MODEL.md s.9): no variable starts at zero.

        Each phase is given steady level flight at the cruise-optimum speed,
        with h and Q_B along straight lines between the boundary values and x
        = V t.  ``excursion`` (m) adds a climb-and-glide hump h0 + A sin(pi
        t/t_f) to seed a solve away from steady flight.
        """
        ac = self.aircraft
        h0, Q0 = self._start if self._start else (100.0, 0.1 * ac.cell.Q_rated)
        h_end = self._end_h if self._end_h is not None else h0
        NS, NP = pyo.value(self.model.NS), pyo.value(self.model.NP)
        if V is None:
            V = self._cruise_speed(NS, NP, h0, Q0)
        s = steady_state(ac, NS=NS, NP=NP, h=h0, V=V, Q_B=Q0, esc_model=self.esc_model)
        I_B = float(s["I_B"]) if np.isfinite(s["I_B"]) else ac.cell.I_max / 2
        n = len(self.phases)
        x0, Q = 0.0, Q0
        for k, ph in enumerate(self.phases):
            hs = h0 + (h_end - h0) * k / n
            he = h0 + (h_end - h0) * (k + 1) / n
            if not ph.tf.fixed:
                ph.tf.set_value(self._tf_guess(ph, V, I_B, hs, he))
            tf = pyo.value(ph.tf)
            for blk in (ph.airframe, ph.propulsion.cell, ph.propulsion.esc_motor, ph.propulsion.fan):
                blk.initialize_from(s.dropna())
            gamma = math.atan2(he - hs, V * tf)
            for tau in ph.tau:
                t = tau * tf
                h = hs + (he - hs) * tau + excursion * math.sin(math.pi * tau)
                _set(ph.quantity("h")[tau], h)
                _set(ph.quantity("x")[tau], x0 + V * t)
                _set(ph.quantity("Q_B")[tau], Q + I_B * t / 3600.0)
                g = gamma + (math.atan(excursion * math.pi / (V * tf) * math.cos(math.pi * tau)) if excursion else 0.0)
                _set(ph.quantity("gamma")[tau], g)
            x0 += V * tf
            Q += I_B * tf / 3600.0

    def _cruise_speed(self, NS, NP, h, Q_B):
        ac = self.aircraft
        c = cruise_optimum(ac, NS=NS, NP=NP, h=h, Q_B=Q_B, capacity=0.1 * (ac.cell.Q_max - Q_B),
                           esc_model=self.esc_model)
        V = float(c["V"])
        if not np.isfinite(V):
            V = 0.5 * (ac.airframe.V_min + ac.airframe.V_max)
        return V

    @staticmethod
    def _tf_guess(ph, V, I_B, hs, he):
        lo, hi = ph.tf.bounds
        if he > hs:   # climb at about 4 degrees
            tf = (he - hs) / (V * math.sin(math.radians(4.0)))
        else:
            tf = 300.0
        return min(max(tf, lo), hi)

    # -- solving --------------------------------------------------------------
    def solve(self, *, backend="cyipopt", options=None, tee=False, initialize=True, screen=True,
              restarts=None) -> Result:
        """Initialise (steady state), solve, and return a :class:`Result`.

        ``screen``: first check the necessary condition that steady level
        flight at t0 exists for some speed (MODEL.md s.7); if it does not,
        return status 'infeasible' with the binding limits, without a solve.
        ``restarts``: altitude excursions (m) for second starts; default: one
        for the "current" ESC model with a free-altitude cruise (dh = 0),
        none otherwise.
        """
        self.objective  # noqa: B018  (raises if there is none)
        t0 = time.perf_counter()
        if screen and self._start is not None and self.model.NS.fixed and self.model.NP.fixed:
            reason = diagnose.screen(self, *self._start)
            if reason is not None:
                return Result.screened(self, reason, time.perf_counter() - t0)
        if initialize:
            self.initialize()
        opts = {**IPOPT_OPTIONS, **(options or {})}
        solver = pyo.SolverFactory("emodel_ipopt")
        res = solver.solve(self.model, backend=backend, options=opts, tee=tee)
        best = (res, self.values(), pyo.value(self.objective))
        iterations = res.solver.iterations
        if restarts is None:
            level = self._start is not None and self._end_h == self._start[0]
            restarts = EXCURSIONS_M if (self.esc_model == "current" and level) else ()
        for amplitude in restarts:
            self.initialize(excursion=amplitude)
            r2 = solver.solve(self.model, backend=backend, options=opts, tee=tee)
            iterations += r2.solver.iterations
            v2 = pyo.value(self.objective)
            if _ok(r2) and (not _ok(best[0]) or _better(v2, best[2], self.sense)):
                best = (r2, self.values(), v2)
        res, values, _ = best
        self.load_values(values)
        return Result.from_solve(self, res, iterations, time.perf_counter() - t0)

    # -- warm starts ------------------------------------------------------------
    def _var_list(self):
        return list(self.model.component_data_objects(pyo.Var, descend_into=True))

    def values(self) -> np.ndarray:
        """Every variable's value (model order): a warm start for a neighbouring design point."""
        return np.array([np.nan if v.value is None else v.value for v in self._var_list()])

    def load_values(self, values):
        """Set every free variable from :meth:`values` of the same mission (fixed ones stay)."""
        vars_ = self._var_list()
        if len(values) != len(vars_):
            raise ValueError(f"warm start has {len(values)} values, the mission has {len(vars_)} variables")
        for v, value in zip(vars_, values):
            if not v.fixed and np.isfinite(value):
                v.set_value(float(value), skip_validation=True)

    # -- teaching ---------------------------------------------------------------
    def describe(self, file=None) -> str:
        from emodel.mission.describe import describe

        text = describe(self)
        if file is not None:
            print(text, file=file)
        return text


def _set(var, value):
    if var.fixed:
        return
    lo, hi = var.bounds
    if lo is not None:
        value = max(value, lo)
    if hi is not None:
        value = min(value, hi)
    var.set_value(value, skip_validation=True)


def _ok(res):
    return res.solver.termination_condition in (pyo.TerminationCondition.optimal,
                                                pyo.TerminationCondition.locallyOptimal)


def _better(a, b, sense):
    return a > b if sense == "max" else a < b
