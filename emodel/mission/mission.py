"""Missions: phases linked by state continuity, shared topology, an objective.

A mission script reads like the problem statement (MODEL.md section 7)::

    ac = emodel.load_aircraft("bwb6")
    mission = Mission(ac, NS=10, NP=6)
    cruise = mission.add_phase("cruise", nfe=60)        # scheme="radau", ncp=3 is another choice
    mission.start_steady_level(h=100.0, Q_B=0.335)      # t0: level, unaccelerated
    mission.end_steady_level(h=100.0)                   # tf: level, unaccelerated, V(tf) = V(0)
    mission.constrain("budget", cruise.end("Q_B") - cruise.start("Q_B") == 0.3015)
    mission.maximize(cruise.end("x"), label="range x(t_f)")
    result = mission.solve()

The model is built continuous and discretised by :meth:`Mission.discretize`
(``solve`` and ``describe`` call it), each phase with its own scheme, so the
transcription is a choice made after the mission is written
(:meth:`set_transcription`) and a refined mesh (:meth:`refine`) is the same
mission again.  Everything is plain Pyomo underneath (``mission.model``): a
Constraint of your own indexed by ``phase.tau`` with a rule, added before the
mission is discretised, is expanded onto the mesh as pyomo.dae does; for one
written node by node after discretisation, ``refine`` cannot know how to carry
it to a finer mesh and says so.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from pyomo.core.base.expression import ExpressionData, ScalarExpression
from pyomo.core.base.param import ParamData, ScalarParam
from pyomo.core.base.var import ScalarVar, VarData
from pyomo.core.expr.numvalue import native_numeric_types
from pyomo.core.expr.relational_expr import EqualityExpression, InequalityExpression, RangedExpression
from pyomo.core.expr.visitor import replace_expressions

from emodel import pyo
from emodel.components.base import STATE, unit_text
from emodel.components.cell import Cell
from emodel.components.pack import declare_topology
from emodel.dae import mesh
from emodel.mission import diagnose
from emodel.mission.phase import MissionError, Phase, _identifier, finite, is_finite
from emodel.mission.problem import WHOLE_CELLS_TOL, Problem, Start, ended_optimal  # noqa: F401  (WHOLE_CELLS_TOL: re-exported)
from emodel.mission.result import Result
from emodel.steady import cruise_point, steady_point

# Second starts for the "current" ESC model (MODEL.md s.9): climb-and-glide
# altitude excursions of these amplitudes (m) seed the solve away from steady
# flight; the best local optimum is kept.
EXCURSIONS_M = (300.0,)

# IPOPT options of every mission solve (user options are laid over them).
# expect_infeasible_problem: design points that cannot fly are common in sweeps;
# measured on 12 feasible bwb6 points it changed no iterate, and it cut the
# iterations to declare an infeasible climb from 732 to 82 (10 x 4), 1000+ to 54 (6 x 5).
IPOPT_OPTIONS = {"tol": 1e-8, "max_iter": 1000, "mu_strategy": "adaptive", "expect_infeasible_problem": "yes"}



@dataclass(frozen=True)
class Objective:
    """What the mission optimises, as a report names it."""

    label: str        # e.g. "range x(t_f)"
    sense: str        # "min" or "max"
    units: str        # e.g. "m"

    def as_dict(self, value=None) -> dict:
        return {"name": self.label, "sense": self.sense, "units": self.units, "value": value}

    def better(self, a, b, *, rtol=0.0) -> bool:
        """True when objective value ``a`` is better than ``b`` in this sense (with ``rtol``: by more
        than rtol |b|); the one comparison of objective values (starts, designs, cells)."""
        margin = rtol * abs(b) if rtol else 0.0
        return a > b + margin if self.sense == "max" else a < b - margin


# the name of the rate limit of a control that the aircraft file's [rate_limits] puts in every phase
AIRCRAFT_RATE_LIMIT = "aircraft_rate_limit_"


class Mission(Problem):
    """A trajectory-optimisation problem over one or more phases.

    ``esc_model`` and ``thermal`` (None: as the aircraft has them) are settings of the aircraft
    (``Aircraft.with_esc_model``, ``Aircraft.with_thermal``): :attr:`aircraft` carries them to every
    phase, steady state and study."""

    def __init__(self, aircraft, *, name="mission", NS=None, NP=None, esc_model=None, dynamic=False,
                 integer=False, scheme="trapezoidal", ncp=None, mesh=None, thermal=None, solver=None):
        from emodel.params import Aircraft

        if not isinstance(aircraft, Aircraft):
            raise TypeError(f"aircraft must be an emodel.params.Aircraft (emodel.load_aircraft), "
                            f"got {type(aircraft).__name__}")
        aircraft = aircraft.with_esc_model(esc_model)   # None: the aircraft's; it travels inside the aircraft
        if thermal is not None:   # the cells' temperature (docs/MODEL.md s.12); None: the aircraft's
            aircraft = aircraft.with_thermal(bool(thermal))
        self.aircraft = aircraft
        self.use_solver(solver)   # the backend and IPOPT options of its solves (emodel.solver.SolverSettings)
        self.dynamic = bool(dynamic)
        self.scheme, self.ncp = scheme, ncp
        from emodel.mission.refinement import MeshSettings

        try:
            self.mesh = MeshSettings.of(mesh)   # how solve() chooses the mesh: adaptive refinement by default
        except ValueError as exc:
            raise MissionError(str(exc)) from None
        self.phases: list[Phase] = []
        self.constraint_names: list[str] = []   # mission.constrain's, in order
        self.model = m = pyo.ConcreteModel(name=name)
        declare_topology(m, aircraft.design, integer=integer)
        m.links = pyo.ConstraintList(doc="state continuity between phases")
        m.boundary = pyo.ConstraintList(doc="boundary conditions (MODEL.md s.7)")
        m.smoothing_total = pyo.Expression(expr=0.0, doc="sum of the phases' control-rate penalties")
        m.dual = pyo.Suffix(direction=pyo.Suffix.IMPORT)   # constraint multipliers: costates
        self.objective_info: Objective | None = None
        self.discretized = False
        self._continuous = None       # the model before discretisation (refine() clones it)
        self._replay: list = []       # mission calls made after discretisation, for refine()
        self._known_names: set = set()
        self._known_inactive: set = set()   # rows inactive right after discretisation (emodel's own)
        self.source = None            # the ready mission's name or the file it came from
        self._start = None            # (h0, Q_B0)
        self._end_h = None
        if NS is not None or NP is not None:
            self.fix_topology(NS=NS, NP=NP)

    # -- composition --------------------------------------------------------
    def add_phase(self, name, *, nfe=60, scheme=None, ncp=None, duration=None,
                  tf_bounds=(1.0, 36000.0), inputs=None) -> Phase:
        """A new phase after the last one; the states of the two are continuous.

        ``scheme``: 'trapezoidal' (default), 'radau', 'legendre' or
        'backward_euler'; ``ncp``: collocation points per element (radau,
        legendre; default 3).  ``duration`` (s) fixes the phase's t_f.
        ``inputs``: the phase's own inputs, ``{"m_A": 18.5, "wind": -3.0}`` (Phase.set_input).
        """
        if self.discretized:
            raise MissionError("the mission is already discretised; add every phase before solving "
                               "(or describing) it")
        if self.model.component(name) is not None:
            raise MissionError(f"mission already has a component named {name!r}")
        scheme = scheme or self.scheme
        if ncp is None and scheme == self.scheme:
            ncp = self.ncp
        phase = Phase(self, name, nfe=nfe, scheme=scheme, ncp=ncp, duration=duration, tf_bounds=tf_bounds,
                      inputs=inputs)
        if self.aircraft.rate_limits is not None:   # the aircraft's [rate_limits], in every phase
            for control, rate in self.aircraft.rate_limits.per_second().items():
                phase.rate_limit(control, per_second=rate, name=f"{AIRCRAFT_RATE_LIMIT}{control}")
        if self.phases:
            prev = self.phases[-1]
            for q in phase.state_names():
                self.model.links.add(phase.start(q) == prev.end(q))
            if self.aircraft.rate_limits is not None:   # no time passes at the boundary: the limited
                for control in self.aircraft.rate_limits.per_second():   # controls do not jump there
                    self.model.links.add(phase.start(control) == prev.end(control))
        else:
            phase.start("E").fix(0.0)   # energy is counted from the start of the mission
        self.phases.append(phase)
        return phase

    def set_transcription(self, *, nfe=None, scheme=None, ncp=None, mesh=None, mesh_tol=None):
        """Every phase's starting mesh and scheme (before discretisation), e.g. from the command line;
        ``mesh`` ('auto', 'fixed' or MeshSettings) and ``mesh_tol``: how solve() refines it."""
        from emodel.mission.refinement import MeshSettings

        if nfe is not None or scheme is not None or ncp is not None:
            for phase in self._need_phases():
                phase.set_transcription(nfe=nfe, scheme=scheme, ncp=ncp)
        if scheme is not None:
            self.scheme, self.ncp = scheme, ncp
        if mesh is not None or mesh_tol is not None:
            try:
                self.mesh = MeshSettings.of(mesh if mesh is not None else self.mesh, tol=mesh_tol)
            except ValueError as exc:
                raise MissionError(str(exc)) from None

    @property
    def first(self) -> Phase:
        return self._need_phases()[0]

    @property
    def last(self) -> Phase:
        return self._need_phases()[-1]

    def _need_phases(self):
        if not self.phases:
            raise MissionError("the mission has no phase yet: call mission.add_phase(...) first")
        return self.phases

    def _fix(self, var, value, what):
        value = finite(value, what)
        lo, hi = var.bounds
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise MissionError(f"{what} = {value:g} is outside [{lo:g}, {hi:g}] ({var.parent_component().doc or var.name})")
        var.fix(value)
        return value

    def start_steady_level(self, *, h, Q_B):
        """t0: x = 0, h = h0, gamma = 0, steady rates (dV/dt = dgamma/dt = 0, and in
        dynamic mode the filter, rotor and integrator), Q_B = Q_B0 (MODEL.md s.7)."""
        ph = self.first
        Q_rated = self.aircraft.cell.Q_rated
        Q_B = finite(Q_B, "start_steady_level: Q_B")
        if not 0 <= Q_B < Q_rated:
            raise MissionError(f"start_steady_level: initial consumed capacity Q_B = {Q_B:g} Ah is outside "
                               f"[0, Q_rated = {Q_rated:g}) Ah")
        ph.start("x").fix(0.0)
        h = self._fix(ph.start("h"), h, "start_steady_level: h")
        ph.start("gamma").fix(0.0)
        ph.start("Q_B").fix(Q_B)
        if self.thermal:   # the cells start at the air's temperature at h0 plus the bay's soak (MODEL.md s.12)
            bay, T_max = self.aircraft.thermal, self.aircraft.cell_thermal().T_max
            T_start = bay.air_temperature(self.aircraft.environment, h) + bay.T_start_above_air
            if not T_start < T_max:
                raise MissionError(f"start_steady_level: the cells start at {T_start:.5g} K (the air at h = {h:g} m "
                                   f"plus thermal.T_start_above_air), not below their highest discharge "
                                   f"temperature T_max = {T_max:.5g} K")
            ph.start("T_cell").fix(T_start)
        for q in ph.trim_states():
            self.model.boundary.add(ph.derivative(q, "start") == 0)
        self._start = (h, Q_B)
        self._after_discretisation("start_steady_level", h=h, Q_B=Q_B)

    def end_steady_level(self, *, h):
        """tf: h = h_f, gamma = 0, steady rates and V(tf) = V(0) (MODEL.md s.7).  In dynamic mode
        the rotor and integrator are steady too, and the cell's filtered current need not have
        settled, only the settled cell be able to hold the flight (Propulsion.settled_rows; holding
        dI_F/dt = 0 at tf cost 8.9 % more energy than the static mode on climb_cruise_descent:
        docs/guide/transcriptions.md, "The dynamic mode against the static one")."""
        ph = self.last
        h = self._fix(ph.end("h"), h, "end_steady_level: h")
        ph.end("gamma").fix(0.0)
        propulsion = ph.vehicle.propulsion
        settling = [q for q in ph.trim_states() if q in propulsion.SETTLING_STATES]
        for q in ph.trim_states():
            if q not in settling:
                self.model.boundary.add(ph.derivative(q, "end") == 0)
        if settling:
            self.model.settled_cell = Cell(params=self.aircraft.cell, doc="the cell at tf once I_F has settled")
            self.model.settled_end = pyo.ConstraintList(doc="the settled cell holds the flight at tf")
            for relation in propulsion.settled_rows(ph.tau.last(), self.model.settled_cell):
                self.model.settled_end.add(relation)
        self.model.boundary.add(ph.end("V") == self.first.start("V"))
        self._end_h = h
        self._after_discretisation("end_steady_level", h=h)

    @property
    def thermal(self) -> bool:
        """True when the mission models the cells' temperature (docs/MODEL.md s.12)."""
        return self.aircraft.thermal_enabled

    @property
    def steady_start(self):
        """(h0, Q_B0) as :meth:`start_steady_level` stated them, or None for a mission whose start is
        stated otherwise (then nothing screens its design points by steady flight at t0)."""
        return self._start

    @property
    def default_restarts(self) -> tuple:
        """The altitude excursions (m) :meth:`solve` starts again from unless told otherwise: the
        climb-and-glide second start for the 'current' ESC model on a mission that ends at the
        altitude it starts at (MODEL.md s.9), none otherwise."""
        level = self._start is not None and self._end_h == self._start[0]
        return EXCURSIONS_M if (self.aircraft.esc_model == "current" and level) else ()

    def constrain(self, name, relation):
        """Add a named constraint: a Pyomo relation (``==``, ``<=``, ``>=``) or an
        iterable of them (a ConstraintList).  Numbers in it must be finite."""
        _identifier(name, "constraint name")
        if self.model.component(name) is not None:
            raise MissionError(f"mission already has a component named {name!r}")
        relations = list(relation) if not _is_relation(relation) and _iterable(relation) else [relation]
        if not relations:
            raise MissionError(f"constrain({name!r}): no relation given")
        for r in relations:
            if not _is_relation(r):
                raise MissionError(f"constrain({name!r}): expected a relation such as "
                                   f"`phase.end('h') <= 250.0`, got {type(r).__name__} {r!s:.80}")
            _check_finite(r, f"constrain({name!r})")
        if name not in self.constraint_names:   # (refine replays it on a twin that has it already)
            self.constraint_names.append(name)
        if len(relations) == 1 and _is_relation(relation):
            self.model.add_component(name, pyo.Constraint(expr=relation))
        else:
            self.model.add_component(name, pyo.ConstraintList())
            for r in relations:
                self.model.component(name).add(r)
        self._after_discretisation("constrain", name=name, relation=relation)
        return self.model.component(name)

    def minimize(self, expr, *, name="objective", label=None):
        """Minimise ``expr``; ``label`` names it in reports (default: the expression)."""
        return self._objective(expr, "min", name, label)

    def maximize(self, expr, *, name="objective", label=None):
        """Maximise ``expr``; ``label`` names it in reports (default: the expression)."""
        return self._objective(expr, "max", name, label)

    def _objective(self, expr, sense, name, label):
        from emodel.mission.describe import readable

        _identifier(name, "objective name")
        if _is_relation(expr) or not hasattr(expr, "is_potentially_variable") and \
                expr.__class__ not in native_numeric_types:
            raise MissionError(f"the objective must be a numeric expression, got {expr!s:.80}")
        _check_finite(expr, "the objective")
        try:
            unit = unit_text(expr)
        except Exception:  # pint: the terms have different dimensions
            raise MissionError(f"the objective {expr!s:.100} adds terms of different units; give each "
                               "weight its units (e.g. W2 / pyomo.environ.units.s)") from None
        m = self.model
        for obj in list(m.component_objects(pyo.Objective, descend_into=False)):
            m.del_component(obj)
        for component in ("objective_value", name):
            if m.component(component) is not None:
                m.del_component(component)
        m.objective_value = pyo.Expression(expr=expr, doc="the objective without smoothing penalties")
        sign = 1.0 if sense == "min" else -1.0
        m.add_component(name, pyo.Objective(expr=m.objective_value + sign * m.smoothing_total,
                                            sense=pyo.minimize if sense == "min" else pyo.maximize))
        self.objective_info = Objective(label or readable(expr), sense, unit)
        self._after_discretisation("objective", expr=expr, sense=sense, name=name, label=label)
        return m.component(name)

    @property
    def objective(self):
        objs = [o for o in self.model.component_objects(pyo.Objective, active=True)]
        if len(objs) != 1 or self.objective_info is None:
            raise MissionError("the mission needs exactly one objective (mission.minimize/maximize)")
        return objs[0]

    @property
    def objective_value(self):
        """The objective's expression without the smoothing penalties (what reports show)."""
        self.objective  # noqa: B018  (raises if there is none)
        return self.model.objective_value

    @property
    def sense(self) -> str:
        """'min' or 'max': the sense of the mission's objective."""
        self.objective  # noqa: B018
        return self.objective_info.sense

    # -- discretisation ---------------------------------------------------------
    def discretize(self):
        """Apply every phase's scheme (once); then the path constraints go on the mesh."""
        if self.discretized:
            return self
        self._need_phases()
        from emodel.mission import budget   # one budget of intervals for the whole problem (issue 22, item 8)

        intervals, points = budget.size(self.phases)
        budget.check(intervals, "the starting mesh", points=points)
        self._continuous = self.model.clone()
        for phase in self.phases:
            phase.discretize()
        self._update_smoothing()
        self.discretized = True
        self._known_names = _component_names(self.model)
        self._known_inactive = _inactive_rows(self.model)
        return self

    def _after_discretisation(self, call, **arguments):
        """Remember a mission call made after discretisation, for refine() to replay."""
        if self.discretized:
            self._replay.append((call, arguments))
            self._structure_changed()

    def _update_smoothing(self):
        self.model.smoothing_total.set_value(sum(ph.block.smoothing_penalty for ph in self.phases))

    def _structure_changed(self):
        from emodel.solver import forget

        self._update_smoothing()
        self._known_names = _component_names(self.model)
        forget(self.model)

    def refine(self, factor=2) -> "Mission":
        """The same mission on a mesh ``factor`` times finer in every phase (each element split
        in ``factor`` equal parts), started from this mission's current values (interpolated in tau)."""
        if isinstance(factor, bool) or not isinstance(factor, int) or factor < 2:
            raise MissionError(f"refine: factor must be an integer >= 2, got {factor!r}")
        self.discretize()
        return self.remesh({ph.name: mesh.split(ph.mesh_points(), np.full(ph.nfe, factor)) for ph in self.phases})

    def remesh(self, points) -> "Mission":
        """The same mission on other meshes, started from this mission's current values
        (interpolated in tau): ``points`` maps a phase name to its new element boundaries in tau
        (increasing from 0 to 1; ``emodel.dae.mesh``); a phase not named keeps its mesh.  The
        mission is built again from its continuous model, so every path constraint, smoothing term,
        boundary condition, constraint and objective stated through the mission API is on the new
        mesh too (a component added to the model by hand after discretisation cannot be, and is
        refused here by name)."""
        return self._remesh(points)

    def _remesh(self, points, leave=()):
        """:meth:`remesh`, the blocks named in ``leave`` left out (a campaign's block of requirements on
        this mission, which Campaign.remesh states again on the twin)."""
        self.discretize()
        unknown = set(points) - {ph.name for ph in self.phases}
        if unknown:
            raise MissionError(f"remesh: no phase named {', '.join(sorted(unknown))}; phases: "
                               f"{', '.join(ph.name for ph in self.phases)}")
        added = sorted(n for n in _component_names(self.model) - self._known_names if n.split(".")[0] not in leave)
        if added:
            raise MissionError(
                f"refine: the model has components added after it was discretised ({', '.join(added[:5])}); "
                "refine cannot carry them to a finer mesh. State them with phase.path/hold/rate_limit or "
                "mission.constrain, or add them before the mission is discretised")
        twin = object.__new__(Mission)
        twin.__dict__.update(self.__dict__)
        twin.constraint_names = list(self.constraint_names)
        twin.model = self._continuous.clone()
        twin._continuous = None
        twin.discretized = False
        twin._replay = []
        twin.phases = [ph.copy_to(twin, points=points.get(ph.name, ph.mesh_points())) for ph in self.phases]
        twin._take_design(self)
        twin.discretize()
        for call, arguments in self._replay:
            if call == "constrain":
                twin.constrain(arguments["name"], transplant(arguments["relation"], twin.model))
            elif call == "objective":
                expr = transplant(arguments["expr"], twin.model)
                twin._objective(expr, arguments["sense"], arguments["name"], arguments["label"])
            else:
                getattr(twin, call)(**arguments)
        self._carry_deactivated(twin)
        twin._interpolate_from(self)
        return twin

    def _carry_deactivated(self, twin):
        """Rows the user deactivated on the discretised model stay deactivated on ``twin`` (refinement builds
        it from the continuous model, where they are active): by name, or refused in one line when the new
        mesh has no row of that name (a row at a node of the old mesh)."""
        for name in sorted(_inactive_rows(self.model) - self._known_inactive):
            row = twin.model.find_component(name)
            if row is None:
                raise MissionError(f"refine: the row {name} was deactivated after discretisation, at a node the new "
                                   "mesh does not have; state the condition through the mission API (phase.path, "
                                   "mission.constrain) or deactivate it before the mission is discretised")
            row.deactivate()

    def _interpolate_from(self, other):
        """Set every free variable from ``other`` (same mission, another mesh): values
        over a phase's tau are interpolated linearly, scalars copied."""
        phase_sets = {ph.name: (np.array(list(ph.tau)), np.array(list(other.phases[k].tau)))
                      for k, ph in enumerate(self.phases)}
        for var in self.model.component_objects(pyo.Var, descend_into=True):
            source = other.model.find_component(var.name)
            if source is None:
                continue
            if var.is_reference():
                continue   # an alias (the pack's NS, NP): its target is copied itself
            phase = var.name.split(".")[0]
            block = self.model.component(phase)
            if var.is_indexed() and phase in phase_sets and var.index_set() is block.tau:
                new_tau, old_tau = phase_sets[phase]
                old = np.array([np.nan if source[t].value is None else source[t].value for t in old_tau])
                keep = np.isfinite(old)
                if keep.sum() < 2:
                    continue
                values = np.interp(new_tau, old_tau[keep], old[keep])
                for t, value in zip(new_tau, values):
                    data = var[t]
                    if not data.fixed:
                        data.set_value(_clip(float(value), data.lb, data.ub), skip_validation=True)
            elif not var.is_indexed():
                if not var.fixed and source.value is not None:
                    var.set_value(source.value, skip_validation=True)

    # -- initialisation -------------------------------------------------------
    def initialize(self, *, V=None, excursion=0.0):
        """Initial guess from the steady state (MODEL.md s.9): no variable starts at zero.

        Each phase is given steady level flight at the cruise-optimum speed
        (every component sets its own Vars from the steady state), h along a
        straight line between the boundary values (``excursion`` m adds a
        climb-and-glide hump h0 + A sin(pi t/t_f) to seed a solve away from
        steady flight) with gamma to match, and every other state integrated
        from its start value with its ODE's rate at those values.
        """
        self.discretize()
        ac = self.aircraft
        h0, Q0 = self._start if self._start else (100.0, 0.1 * ac.cell.Q_rated)
        h_end = self._end_h if self._end_h is not None else h0
        NS, NP = pyo.value(self.model.NS), pyo.value(self.model.NP)
        if V is None:
            V = self._cruise_speed(NS, NP, h0, Q0)
        s = steady_point(ac, NS=NS, NP=NP, h=h0, V=V, Q_B=Q0)
        n = len(self.phases)
        carried = {}
        for k, ph in enumerate(self.phases):
            hs = h0 + (h_end - h0) * k / n
            he = h0 + (h_end - h0) * (k + 1) / n
            if not ph.tf.fixed:
                ph.tf.set_value(self._tf_guess(ph, V, hs, he))
            tf = pyo.value(ph.tf)
            ph.vehicle.initialize_from(s)
            gamma = math.atan2(he - hs, V * tf)
            for tau in ph.tau:
                _set(ph.quantity("h")[tau], hs + (he - hs) * tau + excursion * math.sin(math.pi * tau))
                slope = math.atan(excursion * math.pi / (V * tf) * math.cos(math.pi * tau)) if excursion else 0.0
                _set(ph.quantity("gamma")[tau], gamma + slope)
            carried = _integrate_states(ph, carried, skip={"h", *ph.trim_states()})

    def _cruise_speed(self, NS, NP, h, Q_B):
        key = (NS, NP, h, Q_B)   # a second start asks again for the same point
        cached = getattr(self, "_speed_cache", None)
        if cached is not None and cached[0] == key:
            return cached[1]
        V = self._cruise_speed_of(NS, NP, h, Q_B)
        self._speed_cache = (key, V)
        return V

    def _cruise_speed_of(self, NS, NP, h, Q_B):
        ac = self.aircraft
        # the best of 48 speeds is guess enough (the zoom to 1e-9 V_max is for the steady answer itself)
        c = cruise_point(ac, NS=NS, NP=NP, h=h, Q_B=Q_B, capacity=0.1 * (ac.cell.Q_max - Q_B), refine=False)
        V = float(c["V"])
        if not np.isfinite(V):
            V = 0.5 * (ac.airframe.V_min + ac.airframe.V_max)
        return V

    @staticmethod
    def _tf_guess(ph, V, hs, he):
        lo, hi = ph.tf.bounds
        if he > hs:   # climb at about 4 degrees
            tf = (he - hs) / (V * math.sin(math.radians(4.0)))
        else:
            tf = 300.0
        return min(max(tf, lo), hi)

    # -- solving --------------------------------------------------------------
    def solve(self, *, backend=None, options=None, tee=False, initialize=True, screen=True,
              restarts=None, mesh=None, mesh_tol=None, check_mesh=False, checks_ahead=False,
              near_start=False) -> Result:
        """Initialise (steady state), solve, refine the mesh, and return a :class:`Result`.

        ``backend``, ``options``: for this solve, laid over the mission's solver settings
        (:attr:`solver`, ``use_solver``), which every refinement pass uses too.  ``near_start``: the
        model holds an answer on a nearby mesh, and IPOPT starts near it
        (``emodel.mission.refinement.NEAR_START``, under the settings' options).

        ``screen``: first check the necessary condition that steady level
        flight at t0 exists for some speed (MODEL.md s.7); if it does not,
        return status 'infeasible' with the binding limits, without a solve.
        ``restarts``: altitude excursions (m) for second starts; default: one
        for the "current" ESC model with a free-altitude cruise (dh = 0),
        none otherwise.  ``mesh``: 'auto' (the mission's default, ``Mission(mesh=...)``:
        adaptive refinement, ``emodel.mission.refinement``: each start's optimum is refined until
        its error estimate is under ``mesh_tol`` in every element and its objective settled, and
        the best is kept; the result is on the final mesh, ``result.mission`` a new Mission on it,
        this one keeps the starting mesh) or 'fixed' (the starting mesh only), or MeshSettings.
        ``check_mesh``: after the solve, one more solve on the final mesh with every element halved,
        started from the answer: ``result.checks['mesh']['confirmation']`` says how far the
        objective moved (for this local optimum: another start may find another one).
        ``checks_ahead``: for a caller that will read ``result.checks`` (a report) of a solve on a
        fixed mesh: the first start's checks are computed in a forked copy of this process while
        the second start runs here (emodel.parallel.processes), ready when the first start's optimum
        is the one kept, as it usually is; the same checks as computed afterwards.
        """
        from emodel.mission import refinement

        settings = refinement.MeshSettings.of(self.mesh if mesh is None else mesh, tol=mesh_tol)
        self.objective  # noqa: B018  (raises if there is none)
        self.discretize()
        with self._solving_with(backend, options):
            return self._solve(settings, tee, initialize, screen, restarts, check_mesh, checks_ahead, near_start)

    def _solve(self, settings, tee, initialize, screen, restarts, check_mesh, checks_ahead, near_start) -> Result:
        t0 = time.perf_counter()
        if screen and self._start is not None and self.topology_fixed:
            reason = diagnose.screen(self, *self._start)
            if reason is not None:
                return Result.screened(self, reason, time.perf_counter() - t0)
        if settings.adaptive and initialize:
            resolving = self._resolving_start_mesh()
            if resolving is not None:   # the starts are solved on a mesh that resolves the guess's modes
                twin, note = resolving
                result = twin.solve(tee=tee, screen=False, restarts=restarts, mesh=settings, check_mesh=check_mesh)
                result.note_start_mesh(note)
                return result
        outcome = self._solve_starts(tee, initialize, restarts, t0, checks_ahead and not settings.adaptive,
                                     keep_all=settings.adaptive, near_start=near_start)
        if not settings.adaptive:
            result = self.result_of(outcome)
        else:
            result = self._refined(outcome, settings)
        if result.ok and (check_mesh or (settings.adaptive and _hamiltonian_needs_halving(result))):
            result.confirm_mesh(settings)
        return result

    def _resolving_start_mesh(self):
        """(twin Mission, note) on a starting mesh whose elements resolve the lightly damped modes of
        the initial guess (emodel.mission.refinement: without it the first optimum pumps a phugoid
        the mesh cannot see, and refinement inherits that local optimum), or None if this mesh
        does: only the phases whose scheme is not L-stable are checked."""
        from emodel.mission import checks
        from emodel.dae import schemes

        phases = [ph for ph in self.phases if not schemes.scheme(ph.scheme).l_stable]
        if not phases:
            return None
        self.initialize()
        points = {}
        for ph in phases:
            try:
                resolution = checks.modes(ph)["resolution"]
            except ValueError:   # the declarations do not close the DAE: nothing to linearise
                continue
            need = np.maximum(np.ceil(resolution / schemes.scheme(ph.scheme).resolution(ph.ncp)), 1).astype(int)
            if need.max() > 1:
                points[ph.name] = mesh.split(ph.mesh_points(), need)
        if not points:
            return None
        twin = self.remesh(points)
        note = {"requested": {ph.name: ph.nfe for ph in self.phases}, "used": {ph.name: ph.nfe for ph in twin.phases},
                "reason": "the starting mesh is raised so that every element resolves the lightly damped modes "
                          "of the initial guess (h |lambda| within the scheme's resolution)"}
        return twin, note

    def _refined(self, outcome, settings) -> Result:
        """Each start's optimum refined (emodel.mission.refinement), the best kept; every IPOPT run of
        the starts and the passes counted in the result."""
        from emodel.mission import refinement

        starts = [s for k, s in enumerate(outcome.starts or [outcome]) if k == 0 or _ok(s.res)]
        # a start that ended at the optimum an earlier one reached (every variable within SAME_POINT)
        # is that optimum: refining it again would repeat the same passes (on bwb6's max_range and
        # min_capacity the climb-and-glide start ends within 1e-8 of the level one)
        distinct = [s for k, s in enumerate(starts) if not any(_same_point(s.values, t.values) for t in starts[:k])]
        merged, starts = len(starts) - len(distinct), distinct
        # the second start's refinement in a forked copy while the first one's runs here (two cores:
        # half the wall time); a copy that fails hands back None and the work is done here
        aside = self._refine_aside(starts[1], settings) if len(starts) == 2 else None
        finals = []
        try:
            for k, start in enumerate(starts):
                if k == 1 and aside is not None:
                    finals.append(self._adopt(aside.result(), start, settings))
                    continue
                first = self.result_of(start)
                finals.append(refinement.refine(first, settings) if first.ok else first)
        finally:
            if aside is not None:
                aside.stop()
        best = finals[0]
        for r in finals[1:]:
            if r.ok and (not best.ok or self.objective_info.better(r.summary["objective"], best.summary["objective"])):
                best = r
        passes = sum(len(r.checks.get("mesh", {}).get("passes", [None])) - 1 for r in finals if r.ok)
        best.count_effort(iterations=outcome.iterations + sum(
            sum(p.get("iterations") or 0 for p in r.checks.get("mesh", {}).get("passes", [])[1:])
            for r in finals if r.ok), runs=outcome.runs + passes,
            seconds=time.perf_counter() - outcome.started)
        if len(finals) > 1 or merged:
            best.note_starts([r.summary["objective"] for r in finals], merged=merged, same_point=SAME_POINT)
        return best

    def solve_outcome(self, *, backend=None, options=None, tee=False, initialize=True, restarts=None) -> SolveOutcome:
        """:meth:`solve` without the screen and the mesh check, up to the kept optimum, not yet loaded
        into the model (``result_of`` reads its Result): what a forked process hands back."""
        self.objective  # noqa: B018  (raises if there is none)
        self.discretize()
        with self._solving_with(backend, options):
            return self._solve_starts(tee, initialize, restarts, time.perf_counter())

    def _refine_aside(self, start, settings):
        """A forked copy refining ``start``'s optimum (emodel.parallel.processes); it hands back its final
        mesh, values, multipliers (by constraint position), solver results, checks and history."""
        from emodel.mission import refinement
        from emodel.parallel.processes import in_child

        def work():
            result = refinement.refine(self.result_of(start), settings)
            ms = result.mission
            position = {id(c): k for k, c in enumerate(ms.model.component_data_objects(pyo.Constraint,
                                                                                        descend_into=True))}
            outcome = SolveOutcome(result.solver_results, result.warm_start,
                                   {position[id(c)]: v for c, v in (result._duals or {}).items()},
                                   result.iterations, result.ipopt_runs, result.solve_seconds,
                                   checks=dict(result._checks or {}))
            return {"points": {ph.name: ph.mesh_points() for ph in ms.phases}, "outcome": outcome,
                    "mesh": result.mesh_history}
        return in_child(work)

    def _adopt(self, aside, start, settings) -> Result:
        """The Result a forked refinement handed back, rebuilt here on its final mesh (or, if the copy
        failed, the refinement done here)."""
        from emodel.mission import refinement

        if aside is None:
            return refinement.refine(self.result_of(start), settings)
        self.load_values(start.values)
        twin = self.remesh(aside["points"])
        outcome = aside["outcome"]
        constraints = list(twin.model.component_data_objects(pyo.Constraint, descend_into=True))
        outcome.duals = {constraints[k]: v for k, v in outcome.duals.items()}
        result = twin.result_of(outcome)
        result.set_mesh_check(aside["mesh"])
        return result

    def _solve_starts(self, tee, initialize, restarts, t0, checks_ahead=False, keep_all=False,
                      near_start=False) -> SolveOutcome:
        """The IPOPT runs of :meth:`solve` (its start, then each restart: Problem.best_of_starts); the
        best kept, not yet loaded (``keep_all``: every start's optimum too, in ``starts``)."""
        if initialize:
            self.initialize()
        from emodel.mission.refinement import NEAR_START

        opts = self.solver.ipopt_options(IPOPT_OPTIONS, NEAR_START if near_start else None)
        solver, backend = pyo.SolverFactory("emodel_ipopt"), self.solver.backend

        def run_once():   # the kept optimum's values and its multipliers travel together
            res = solver.solve(self.model, backend=backend, options=opts, tee=tee)
            return Start(res, self.values(), pyo.value(self.objective), dict(self.model.dual.items()))

        starts = self.best_of_starts(run_once, self.default_restarts if restarts is None else restarts,
                                     ahead=self._checks_ahead if checks_ahead else None)
        best = starts.best
        seconds = time.perf_counter() - t0
        kept = [SolveOutcome(s.res, s.values, s.extra, s.res.solver.iterations, 1, seconds) for s in starts.kept] \
            if keep_all else None
        return SolveOutcome(best.res, best.values, best.extra, starts.iterations, starts.runs, seconds, starts.ahead,
                            starts=kept, started=t0)

    def _checks_ahead(self, first):
        """A forked copy computing the checks of the first start's optimum (which the model holds
        now), or None where forking is not safe."""
        from emodel.parallel.processes import in_child

        outcome = SolveOutcome(first.res, first.values, first.extra, first.res.solver.iterations, 1, 0.0)
        return in_child(lambda: self.result_of(outcome).checks)

    def result_of(self, outcome: SolveOutcome) -> Result:
        """Load the kept optimum's values and multipliers and read its :class:`Result`."""
        self.load_values(outcome.values)
        self.model.dual.clear()
        self.model.dual.update(outcome.duals)
        result = Result.from_solve(self, outcome.res, outcome.iterations, outcome.seconds, ipopt_runs=outcome.runs)
        if outcome.checks is not None:
            result.set_checks(outcome.checks)
        return result

    # -- teaching ---------------------------------------------------------------
    def describe(self, file=None, *, format="text", nodes=False) -> str:
        """The formulation: the continuous OCP, its transcription and the NLP
        (``format``: 'text', 'markdown' or 'json'; ``nodes``: every node equation)."""
        from emodel.mission.describe import describe

        text = describe(self, format=format, nodes=nodes)
        if file is not None:
            print(text, file=file)
        return text


@dataclass
class SolveOutcome:
    """What :meth:`Mission.solve` keeps of its IPOPT runs before it reads a Result: the best run's
    SolverResults, every variable's value and the constraint multipliers (by constraint), the
    iterations and runs of all starts, and the seconds they took; the kept optimum's checks if
    they were computed ahead (``solve(checks_ahead=True)``)."""

    res: object
    values: np.ndarray
    duals: dict
    iterations: int
    runs: int
    seconds: float
    checks: dict | None = None
    starts: list | None = None      # every start's optimum (solve with adaptive refinement)
    started: float = 0.0            # time.perf_counter() when the solve began


def _integrate_states(ph, start_values, skip):
    """Integrate the phase's states (but ``skip``) from their start values with the
    trapezoid on their ODE's rate at the current node values; returns the end values."""
    taus = list(ph.tau)
    end_values = {}
    for name, q in ph.quantities().items():
        if q.kind != STATE or name in skip:
            continue
        var = q.component
        ode = q.block.component(q.declared.rate)
        rates = [pyo.value(ode[t].expr.args[1]) for t in taus]   # dX/dtau = t_f * rhs
        first = var[taus[0]]
        if not first.fixed:
            _set(first, start_values.get(name, first.value if first.value is not None else 0.0))
        value = first.value
        for k in range(1, len(taus)):
            value += 0.5 * (taus[k] - taus[k - 1]) * (rates[k] + rates[k - 1])
            _set(var[taus[k]], value)
        end_values[name] = value
    return end_values


def _set(var, value):
    if var.fixed:
        return
    var.set_value(_clip(value, *var.bounds), skip_validation=True)


def _clip(value, lo, hi):
    if lo is not None:
        value = max(value, lo)
    if hi is not None:
        value = min(value, hi)
    return value


SAME_POINT = 1e-6   # two optima are one point when every variable agrees to this, relative to max(1, |value|)


def _same_point(a, b) -> bool:
    """True when the variable vectors ``a`` and ``b`` (Mission.values) are one point, to SAME_POINT."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    both = np.isfinite(a) & np.isfinite(b)
    return bool(np.array_equal(np.isfinite(a), np.isfinite(b))
                and np.all(np.abs(a[both] - b[both]) <= SAME_POINT * np.maximum(1.0, np.abs(a[both]))))


_ok = ended_optimal


def _hamiltonian_needs_halving(result) -> bool:
    """True when a refined answer's Hamiltonian check fails only on the first-order bound of its variation:
    a solve on every element halved measures what moving the nodes can gain (checks.hamiltonian), so the
    check speaks on that measurement (the loiter's pulse-and-glide at the rate limits: H jumps at every
    switch of a limit, and the bound overstates)."""
    from emodel.mission import checks

    return checks.variation_only(result.check("hamiltonian"))


def _is_relation(expr) -> bool:
    return isinstance(expr, (EqualityExpression, InequalityExpression, RangedExpression))


def _iterable(value) -> bool:
    try:
        iter(value)
    except TypeError:
        return False
    return not isinstance(value, (str, bytes))


def _leaves(expr):
    """Every leaf of an expression tree (numbers, Vars, Params), named Expressions
    descended into."""
    stack = [expr]
    while stack:
        node = stack.pop()
        if node.__class__ in native_numeric_types:
            yield node
        elif isinstance(node, (ExpressionData, ScalarExpression)):
            stack.append(node.expr)
        elif node.is_expression_type():
            stack.extend(node.args)
        else:
            yield node


def _check_finite(expr, what):
    """Refuse NaN or inf written into a constraint or objective (a silent wrong answer otherwise)."""
    for leaf in _leaves(expr):
        if leaf.__class__ in native_numeric_types:
            value = leaf
        elif isinstance(leaf, (ParamData, ScalarParam)) or (getattr(leaf, "is_constant", lambda: False)()):
            value = pyo.value(leaf)
        else:
            continue
        if value is not None and not is_finite(value):
            raise MissionError(f"{what}: the number {value!s:.40} is not finite ({expr!s:.100})")


def _name(component, model) -> str:
    """``component``'s name relative to the mission's ``model`` (the same whether the model stands alone
    or is a campaign's block)."""
    return component.getname(fully_qualified=True, relative_to=model)


def _component_names(model) -> set:
    return {_name(c, model) for c in model.component_objects(descend_into=True)}


def _inactive_rows(model) -> set:
    """The names of the model's deactivated constraint rows (and of whole deactivated constraints)."""
    return {_name(c, model) for c in model.component_data_objects(pyo.Constraint, descend_into=True) if not c.active} | \
        {_name(c, model) for c in model.component_objects(pyo.Constraint, descend_into=True) if not c.active}


def transplant(expr, model, *, relative_to=None):
    """``expr`` rewritten on the components of the same name in ``model`` (names relative to the block
    ``relative_to`` if given: a mission's block inside a campaign, for the mission built alone)."""
    mapping = {}
    for node in _nodes(expr):
        if isinstance(node, (VarData, ScalarVar, ParamData, ScalarParam, ExpressionData, ScalarExpression)):
            twin = model.find_component(node.name if relative_to is None else
                                        node.getname(fully_qualified=True, relative_to=relative_to))
            if twin is None:
                raise MissionError(f"refine: {node.name} does not exist on the finer mesh (a node of the "
                                   "coarse mesh); state the constraint with phase.start/end or phase.path")
            mapping[id(node)] = twin
    return replace_expressions(expr, mapping, descend_into_named_expressions=False,
                               remove_named_expressions=False)


def _nodes(expr):
    stack = [expr]
    while stack:
        node = stack.pop()
        if node.__class__ in native_numeric_types:
            continue
        yield node
        if not isinstance(node, (ExpressionData, ScalarExpression)) and node.is_expression_type():
            stack.extend(node.args)
