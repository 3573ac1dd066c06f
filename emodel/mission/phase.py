"""A flight phase: normalised time, duration, the vehicle, a transcription, path constraints.

Time is normalised, t = tau t_f with tau in [0, 1] (MODEL.md section 7), so
every ODE right-hand side is multiplied by the phase duration ``tf`` (the
components' ``time_scale``).  A phase is built continuous (its ContinuousSet
holds only tau = 0 and 1, so boundary conditions can be stated on
``start(q)``/``end(q)`` at once) and discretised with its scheme when the
mission is (``Mission.discretize()``, done by ``solve``).

Everything a phase knows about its quantities comes from the components'
declarations (:meth:`emodel.components.base.ComponentData.quantities`): the
names ``quantity()`` accepts, the states linked between phases, the rates that
steady flight holds at zero, the result columns and their units.

Path constraints are stated in one line each and built on the mesh when the
phase is discretised (so that a refined mesh gets them too)::

    cruise.path("h", upper=250.0)                       # every node: h <= 250 m
    cruise.path(lambda q: q.U_BP * q.I_BP, upper=1500.0, name="pack_power")   # W
    loiter.hold("h")                                    # h constant over the phase
    climb.rate_limit("alpha", per_second=0.02)          # |d alpha/dt| <= 0.02 rad/s
    loiter.smooth("nu", weight=50.0)                    # + 50 * integral (d nu/dt)^2 dt

A phase takes inputs of its own (``emodel.components.vehicle.PHASE_INPUTS``) and states a
user declares for it, each visible wherever the components' quantities are (describe, the
trajectory and its CSV, costates, the re-simulation, the active limits, the JSON, refinement)::

    back = mission.add_phase("back", inputs={"m_A": 18.5, "wind": lambda h: -4.0 - 0.01 * h})
    back.set_input("m_A", 18.0)                          # kg: after a payload drop
    back.add_state("T_cell", rate=lambda q: (R * q.I_B**2 - hA * (q.T_cell - T_air)) / C,
                   units=units.K, bounds=(250.0, 333.15), start=298.15,
                   limits={"upper": "cell temperature"})

Components added to a phase block with plain Pyomo are solved with the rest, but only some
checks see them; :meth:`Phase.undeclared` (and the result's report) says which.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from pyomo.core.expr.numvalue import native_numeric_types
from pyomo.dae import ContinuousSet, DerivativeVar

from emodel import pyo
from emodel.components import Vehicle
from emodel.components.base import CONTROL, STATE, units
from emodel.components.vehicle import PHASE_INPUTS
from emodel.dae import mesh, schemes
from emodel.solver import declare_pointwise
from emodel.solver.pointwise import POINTWISE
from emodel.mission.budget import MAX_INTERVALS as MAX_NFE   # a phase: at most the whole problem's budget
from emodel.mission.errors import MissionError, UnknownQuantity  # noqa: F401  (imported from here by many)


def finite(value, what) -> float:
    """``value`` as a finite float, or a MissionError naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise MissionError(f"{what} must be a number, got {value!r}")
    if not is_finite(value):
        shown = f"an integer of {len(str(abs(int(value))))} digits" if isinstance(value, int) else repr(value)
        raise MissionError(f"{what} must be finite, got {shown}")
    return float(value)


def is_finite(number) -> bool:
    """True when ``number`` is a finite float (an integer too large for a float is not)."""
    try:
        return math.isfinite(float(number))
    except OverflowError:
        return False


def _identifier(name, what) -> str:
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise MissionError(f"{what} must be a Python identifier (letters, digits, _), got {name!r}")
    return name


@dataclass
class PathConstraint:
    """One path constraint of a phase, as stated (built on the mesh at discretisation)."""

    name: str                  # component name on the phase block
    kind: str                  # "bound", "hold" or "rate_limit"
    text: str                  # what it says, for describe() and reports
    units: str
    lower: float | None = None
    upper: float | None = None
    expression: Callable | None = field(default=None, repr=False)   # node -> Pyomo expression
    quantity: str | None = None   # the declared quantity it holds, when it holds one by name (rate limits)


@dataclass
class Smoothing:
    """A control-rate penalty weight * integral (dq/dt)^2 dt added to the objective."""

    name: str
    quantity: str
    weight: float
    units: str


class _Node:
    """The quantities of a phase at one time point, as attributes (``q.U_BP``), plus
    ``q.tf`` (s), ``q.NS`` and ``q.NP``: what a path-constraint expression or a user state's
    rate reads.  It reads the phase *block* it is given (a clone's rules read the clone)."""

    def __init__(self, block, t, quantities, phase_name):
        self._block, self._t, self._quantities, self._phase_name = block, t, quantities, phase_name

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        if name == "tf":
            return self._block.tf
        if name in ("NS", "NP"):
            return self._block.model().component(name)
        q = self._quantities.get(name)
        if q is None:
            raise UnknownQuantity(f"phase {self._phase_name!r} has no quantity {name!r}; "
                                  f"known: {', '.join(self._quantities)}")
        return q.component[self._t]


def _rule_node(rate):
    """``rhs(b, t)`` for a state of the user block ``b``: ``rate`` of the node of b's phase at t."""
    cache = {}

    def rhs(b, t):
        vehicle = b.parent_block()
        key = (id(vehicle), len(b._declared))
        if key not in cache or cache[key][0] is not vehicle:
            cache.clear()
            cache[key] = (vehicle, vehicle.quantities())
        block = vehicle.parent_block()
        return rate(_Node(block, t, cache[key][1], block.local_name))
    return rhs


@dataclass(frozen=True)
class _Probe:
    component: dict


@dataclass
class UserState:
    """A state declared for one phase (:meth:`Phase.add_state`), as stated."""

    name: str
    units: str
    doc: str
    start: float | None
    linked: list            # the neighbouring phases whose same-named state it continues or hands on to


class Phase:
    """One phase of a mission (see module docstring).

    Build it through :meth:`emodel.mission.Mission.add_phase`; its Pyomo
    block is ``phase.block`` (``mission.model.<name>``).  Handles:
    ``phase.start('h')``, ``phase.end('Q_B')``, ``phase.tf`` (s),
    ``phase.energy_Wh`` (pack energy drawn, Wh), ``phase.quantity('I_B')``.
    """

    def __init__(self, mission, name, *, nfe=60, scheme="trapezoidal", ncp=None, duration=None,
                 tf_bounds=(1.0, 36000.0), inputs=None):
        self.mission = mission
        self.name = _identifier(name, "phase name")
        self.nfe, self.scheme, self.ncp = self._transcription(nfe, scheme, ncp)
        self.points = None        # element boundaries of a non-uniform mesh (set_mesh), else uniform
        lo, hi = (finite(b, f"phase {name!r}: tf_bounds") for b in tf_bounds)
        if not 0 < lo <= hi:
            raise MissionError(f"phase {name!r}: tf_bounds must satisfy 0 < lower <= upper, got {tf_bounds}")
        self.path_constraints: list[PathConstraint] = []
        self.smoothing: list[Smoothing] = []
        self.user_states: list[UserState] = []
        inputs = dict(inputs or {})
        unknown = sorted(set(inputs) - set(PHASE_INPUTS))
        if unknown:
            raise MissionError(f"phase {name!r}: unknown input {', '.join(map(repr, unknown))}; phase inputs: "
                               + "; ".join(f"{i.name} [{i.units}] ({i.doc})" for i in PHASE_INPUTS.values()))
        ac = mission.aircraft
        blk = pyo.Block(concrete=True)
        mission.model.add_component(name, blk)
        blk.tau = ContinuousSet(bounds=(0.0, 1.0), doc="normalised time t / t_f")
        blk.tf = pyo.Var(units=units.s, bounds=(lo, hi), initialize=min(max(100.0, lo), hi), doc="phase duration")
        if duration is not None:
            duration = finite(duration, f"phase {name!r}: duration")
            if not lo <= duration <= hi:
                raise MissionError(f"phase {name!r}: duration {duration:g} s is outside tf_bounds {tf_bounds}")
            blk.tf.fix(duration)
        m = mission.model
        blk.vehicle = Vehicle(aircraft=ac, time=blk.tau, time_scale=blk.tf, dynamic=mission.dynamic,
                              NS=m.NS, NP=m.NP,
                              **{PHASE_INPUTS[i].option: True for i in inputs if PHASE_INPUTS[i].option})
        # the components' equations are the same at every point of tau: the solver translates and
        # differentiates each once (emodel.solver.declare_pointwise); the clones refine() and remesh()
        # make carry the declaration
        declare_pointwise([eq for eq, _ in blk.vehicle.model_equations().values()], blk.tau, on=blk)
        blk.energy_Wh = pyo.Expression(expr=self.end("E") - self.start("E"),
                                       doc="pack energy drawn in the phase, Wh (the state E, integrated "
                                           "by the phase's scheme)")
        blk.scaling_factor = pyo.Suffix(direction=pyo.Suffix.EXPORT)
        blk.scaling_factor[blk.tf] = 1.0 / 300.0
        for input_name, value in inputs.items():
            self.set_input(input_name, value)

    def _transcription(self, nfe, scheme, ncp):
        if isinstance(nfe, bool) or not isinstance(nfe, (int, np.integer)) or not 2 <= nfe <= MAX_NFE:
            raise MissionError(f"phase {self.name!r}: nfe must be an integer in [2, {MAX_NFE}], got {nfe!r}")
        spec = schemes.scheme(scheme)
        if spec.collocation:
            ncp = spec.default_ncp if ncp is None else ncp
            if isinstance(ncp, bool) or not isinstance(ncp, (int, np.integer)) or not 1 <= ncp <= 10:
                raise MissionError(f"phase {self.name!r}: ncp must be an integer in [1, 10], got {ncp!r}")
            ncp = int(ncp)
        elif ncp is not None:
            raise MissionError(f"phase {self.name!r}: ncp is for the collocation schemes (radau, legendre), "
                               f"not {scheme!r}")
        return int(nfe), spec.name, ncp

    def set_transcription(self, *, nfe=None, scheme=None, ncp=None):
        """Change this phase's mesh or scheme (before the mission is discretised)."""
        if self.mission.discretized:
            raise MissionError(f"phase {self.name!r} is already discretised; build a new mission "
                               "(or use mission.refine()) to change its mesh")
        new_scheme = scheme or self.scheme
        keep_ncp = ncp if ncp is not None else (self.ncp if new_scheme == self.scheme else None)
        self.nfe, self.scheme, self.ncp = self._transcription(nfe or self.nfe, new_scheme, keep_ncp)
        if nfe is not None:
            self.points = None

    # -- handles ------------------------------------------------------------
    @property
    def block(self):
        return self.mission.model.component(self.name)

    @property
    def tau(self):
        return self.block.tau

    @property
    def tf(self):
        return self.block.tf

    @property
    def energy_Wh(self):
        return self.block.energy_Wh

    @property
    def vehicle(self):
        return self.block.vehicle

    @property
    def airframe(self):
        return self.block.vehicle.airframe

    @property
    def propulsion(self):
        return self.block.vehicle.propulsion

    @property
    def nodes(self) -> int:
        return len(self.tau)

    @property
    def description(self) -> str:
        spec = schemes.SCHEMES[self.scheme]
        text = f"{self.nfe} elements x {self.ncp} points" if spec.collocation else f"{self.nfe} intervals"
        if self.points is not None:
            h = mesh.widths(self.points) * (pyo.value(self.tf) if self.tf.value is not None else 1.0)
            unit = " s" if self.tf.value is not None else " (tau)"
            text += f" (non-uniform, {h.min():.3g} to {h.max():.3g}{unit} wide)"
        return f"{self.scheme}, {text}"

    def quantities(self):
        """Public name -> declared Quantity (emodel.components.base.Quantity)."""
        cached = getattr(self, "_quantities", None)
        if cached is None or cached[0] is not self.block:
            cached = self._quantities = (self.block, self.vehicle.quantities())
        return cached[1]

    def quantity(self, name):
        """The indexed Pyomo component of quantity ``name`` (e.g. 'V', 'Q_B', 'nu')."""
        q = self.quantities().get(name)
        if q is None:
            raise UnknownQuantity(f"phase {self.name!r} has no quantity {name!r} "
                           f"({'dynamic' if self.mission.dynamic else 'static'} components); "
                           f"known: {', '.join(self.quantities())}")
        return q.component

    def state_names(self) -> list[str]:
        return [n for n, q in self.quantities().items() if q.kind == STATE]

    def trim_states(self) -> list[str]:
        """States whose rates steady level flight holds at zero (declared ``trim=True``)."""
        return [n for n, q in self.quantities().items() if q.kind == STATE and q.declared.trim]

    def control_names(self) -> list[str]:
        return [n for n, q in self.quantities().items() if q.kind == CONTROL]

    def start(self, name):
        return self.quantity(name)[self.tau.first()]

    def end(self, name):
        return self.quantity(name)[self.tau.last()]

    def derivative(self, name, where):
        """dX/dtau of a state at 'start' or 'end' (``airframe.dV_dt`` etc.)."""
        q = self.quantities().get(name)
        if q is None or q.kind != STATE:
            raise UnknownQuantity(f"{name!r} is not a state of phase {self.name!r}; "
                                  f"states: {', '.join(self.state_names())}")
        d = q.block.component(f"d{name}_dt")
        return d[self.tau.first() if where == "start" else self.tau.last()]

    def weights(self) -> np.ndarray:
        """The scheme's quadrature weights on the mesh points (integral over tau in [0, 1])."""
        return schemes.quadrature_weights(self.tau)

    # -- what a user adds ---------------------------------------------------------
    def _before_discretisation(self, what):
        if self.mission.discretized:
            raise MissionError(f"phase {self.name!r}: {what} before the mission is solved or described "
                               "(it is discretised then; refinement rebuilds it from what was stated before)")

    def set_input(self, name, value):
        """Set this phase's input ``name`` (``emodel.components.vehicle.PHASE_INPUTS``): ``m_A`` (kg,
        the mass without the cells: a payload dropped before this phase) or ``wind`` (m/s along x, a
        tailwind positive: a number, or a function of the altitude in m; give it to
        ``add_phase(..., inputs=...)`` first, for its terms in the equations of motion)."""
        self._before_discretisation("set its inputs")
        if name not in PHASE_INPUTS:
            raise MissionError(f"phase {self.name!r}: unknown input {name!r}; phase inputs: "
                               + ", ".join(PHASE_INPUTS))
        try:
            return self.vehicle.set_input(name, value)
        except ValueError as exc:
            raise MissionError(f"phase {self.name!r}: input {name}: {exc}") from None

    @property
    def inputs(self) -> dict:
        """The inputs this phase sets: name -> what it is set to (text, with units)."""
        return self.vehicle.phase_inputs

    def input_values(self, name) -> np.ndarray:
        """Phase input ``name`` at every node (its default where this phase does not set it)."""
        return np.array(self.vehicle.input_values(name, list(self.tau)), dtype=float)

    def add_state(self, name, *, rate, units, bounds=(None, None), start=None, initial=None, scale=None,
                  doc=None, limits=None, link=True):
        """A state of this phase with its ODE ``d name/dt = rate(q)``, declared like the components'
        states, so that describe, the trajectory, costates, the re-simulation, the active limits,
        the JSON and refinement have it.

        ``rate``: a function of the node ``q`` (``q.I_B``, ``q.T_cell``, ``q.tf``) giving the rate in
        ``units`` per second (a Pyomo expression with units, or a number of them); ``units``: a
        Pyomo unit (``emodel.pyo.units.K``); ``bounds``: (lower, upper), None for none; ``limits``:
        which bounds are physical limits, reported when they bind (``{"upper": "cell temperature"}``);
        ``start``: its value at the phase's start (None: free, or continued from the phase before);
        ``initial``: the initial guess (default ``start``, else the middle of the bounds); ``scale``:
        its typical size (default from the bounds and start).  ``link``: continuous with a
        neighbouring phase's state of the same name."""
        self._before_discretisation("add states")
        _identifier(name, "state name")
        if name in self.quantities() or name in ("tf", "NS", "NP"):
            raise MissionError(f"phase {self.name!r} already has a quantity named {name!r}")
        if not callable(rate):
            raise MissionError(f"phase {self.name!r}: add_state({name!r}) needs rate= a function of the node, "
                               f"e.g. lambda q: 0.01 * q.I_B, got {rate!r}")
        if not hasattr(units, "is_expression_type") and not isinstance(units, type(pyo.units.K)):
            raise MissionError(f"phase {self.name!r}: add_state({name!r}) units must be a Pyomo unit "
                               f"(emodel.pyo.units.K), got {units!r}")
        try:
            lo, hi = bounds
        except (TypeError, ValueError):
            raise MissionError(f"phase {self.name!r}: add_state({name!r}) bounds must be (lower, upper)") from None
        lo, hi = (None if b is None else finite(b, f"add_state({name!r}) bounds") for b in (lo, hi))
        if lo is not None and hi is not None and lo >= hi:
            raise MissionError(f"phase {self.name!r}: add_state({name!r}) bounds: lower {lo:g} >= upper {hi:g}")
        neighbours = self._neighbours(name) if link else []
        if start is not None:
            start = finite(start, f"add_state({name!r}) start")
            if any(where == "before" for _, where in neighbours):
                raise MissionError(f"phase {self.name!r}: add_state({name!r}) start: the phase before has "
                                   f"{name!r}, whose end is this start (link=False to set it here)")
            if (lo is not None and start < lo) or (hi is not None and start > hi):
                raise MissionError(f"phase {self.name!r}: add_state({name!r}) start {start:g} is outside its bounds")
        guess = start if initial is None else finite(initial, f"add_state({name!r}) initial")
        if guess is None:
            guess = 0.5 * (lo + hi) if lo is not None and hi is not None else (lo if lo is not None else hi) or 0.0
        size = scale if scale is not None else (max(abs(v) for v in (lo, hi, guess) if v is not None) or 1.0)
        size = finite(size, f"add_state({name!r}) scale")
        if size <= 0:
            raise MissionError(f"phase {self.name!r}: add_state({name!r}) scale must be positive, got {size:g}")
        user = self.vehicle.user_block()
        rhs = _rule_node(rate)
        self._check_rate_units(name, units, rate)
        try:
            user.add_state(name, units=units, bounds=(lo, hi), initialize=guess, scale=1.0 / size,
                           doc=doc or f"{name} (declared for phase {self.name})", ode_name=f"{name}_ode",
                           rhs=lambda b, t: _in_units(rhs(b, t), units / pyo.units.s), limits=limits)
        except ValueError as exc:
            raise MissionError(f"phase {self.name!r}: add_state({name!r}): {exc}") from None
        self._quantities = None
        state = self.quantity(name)
        if start is not None:
            state[self.tau.first()].fix(start)
        links = self.mission.model.links
        for other, where in neighbours:
            if where == "before":
                links.add(self.start(name) == other.end(name))
            else:
                links.add(other.start(name) == self.end(name))
        record = UserState(name, _unit_text(state[self.tau.first()]), doc or "", start,
                           [other.name for other, _ in neighbours])
        self.user_states.append(record)
        for other, _ in neighbours:   # a state declared by add_state there: it continues into this phase
            for theirs in other.user_states:
                if theirs.name == name:
                    theirs.linked.append(self.name)
        return state

    def _neighbours(self, name):
        """The phases right before and after this one that have a state ``name``: [(phase, where)]."""
        phases = self.mission.phases
        k = next((i for i, p in enumerate(phases) if p is self), None)
        out = []
        if k is None:
            return out
        if k > 0 and name in phases[k - 1].state_names():
            out.append((phases[k - 1], "before"))
        if k + 1 < len(phases) and name in phases[k + 1].state_names():
            out.append((phases[k + 1], "after"))
        return out

    def _check_rate_units(self, name, unit, rate):
        first = self.tau.first()
        probe = pyo.Var(units=unit, initialize=1.0)   # the new state itself, for a rate that reads it
        probe.construct()
        quantities = {**self.quantities(), name: _Probe({first: probe})}
        try:
            value = rate(_Node(self.block, first, quantities, self.name))
        except UnknownQuantity as exc:
            raise MissionError(f"add_state({name!r}) rate: {exc}") from None
        if value.__class__ in native_numeric_types:
            return
        expected = pyo.units._get_pint_units(unit / pyo.units.s)
        try:
            found = pyo.units._get_pint_units(value)
            factor = (1.0 * found).to(expected).magnitude
        except Exception:   # pint: another dimension, or inconsistent units inside the expression
            factor = None
        if factor is None or abs(factor - 1.0) > 1e-12:
            raise MissionError(f"phase {self.name!r}: add_state({name!r}) rate is in {_unit_text(value)}, "
                               f"expected {expected}; give it with emodel.pyo.units (a number is read in {expected})")

    def user_state_names(self) -> list[str]:
        """The states declared for this phase by :meth:`add_state`."""
        return [s.name for s in self.user_states]

    def undeclared(self) -> list[dict]:
        """What was added to this phase's block with plain Pyomo rather than declared, and the checks
        that cannot see it: [{'name', 'kind' ('state', 'variable' or 'constraint'), 'seen_by',
        'unseen_by'}]."""
        blk = self.block
        made = {"tau", "tf", "vehicle", "energy_Wh", "scaling_factor", "smoothing_penalty", POINTWISE,
                "legendre_control_ties", *(c.name for c in self.path_constraints)}
        derivative_of = {}
        out = []
        for comp in blk.component_objects(descend_into=False):
            if isinstance(comp, DerivativeVar):
                derivative_of[id(comp.get_state_var())] = comp
        for comp in blk.component_objects(descend_into=False):
            name = comp.local_name
            if name in made or name.endswith("_disc_eq") or isinstance(comp, DerivativeVar)                     or comp.ctype not in (pyo.Var, pyo.Constraint):
                continue
            if comp.ctype is pyo.Var and id(comp) in derivative_of:
                out.append({"name": name, "kind": "state", "seen_by": ["costates", "hamiltonian", "refinement"],
                            "unseen_by": ["describe", "trajectory", "csv", "json", "resimulation",
                                          "active limits (its bounds)"]})
            elif comp.ctype is pyo.Var:
                out.append({"name": name, "kind": "variable", "seen_by": ["refinement"],
                            "unseen_by": ["describe", "trajectory", "csv", "json", "resimulation",
                                          "active limits (its bounds)"]})
            else:
                out.append({"name": name, "kind": "constraint",
                            "seen_by": ["active limits", "hamiltonian", "describe (nodes=True)", "refinement"],
                            "unseen_by": ["describe (the formulation)", "resimulation"]})
        return out

    # -- path constraints ---------------------------------------------------------
    def _node(self, t):
        return _Node(self.block, t, self.quantities(), self.name)

    def _units_of(self, expression_fn):
        return _unit_text(expression_fn(self._node(self.tau.first())))

    def _add(self, constraint: PathConstraint):
        taken = {c.name for c in self.path_constraints} | {s.name for s in self.smoothing}
        if constraint.name in taken or self.block.component(constraint.name) is not None:
            raise MissionError(f"phase {self.name!r} already has a component named {constraint.name!r}; "
                               "give name= another one")
        self.path_constraints.append(constraint)
        if self.mission.discretized:
            self.build_path(constraint)
            self.mission._structure_changed()
        return constraint

    def path(self, quantity, *, lower=None, upper=None, name=None):
        """``lower <= q <= upper`` at every node of the phase.

        ``quantity``: a declared quantity's name (``"h"``, ``"I_B"``) or a
        function of a node (``lambda q: q.U_BP * q.I_BP``, with ``name=``).
        ``lower``/``upper`` in the quantity's SI units (the result's column units).
        """
        if lower is None and upper is None:
            raise MissionError(f"phase {self.name!r}: path({quantity!r}) needs lower= or upper=")
        lower = None if lower is None else finite(lower, f"path({quantity!r}) lower")
        upper = None if upper is None else finite(upper, f"path({quantity!r}) upper")
        if lower is not None and upper is not None and lower > upper:
            raise MissionError(f"phase {self.name!r}: path({quantity!r}): lower {lower:g} > upper {upper:g}")
        if isinstance(quantity, str):
            self.quantity(quantity)  # raises, naming the known ones
            fn = _named(quantity)
            label = quantity
            name = name or f"path_{quantity}"
        elif callable(quantity):
            if name is None:
                raise MissionError(f"phase {self.name!r}: a path constraint given as a function needs name=")
            fn, label = quantity, name
        else:
            raise MissionError(f"phase {self.name!r}: path() takes a quantity name or a function of a node, "
                               f"got {quantity!r}")
        _identifier(name, "path constraint name")
        unit = self._units_of(fn)
        bounds = " <= ".join([*([f"{lower:g}"] if lower is not None else []), f"{label}(t)",
                              *([f"{upper:g}"] if upper is not None else [])])
        return self._add(PathConstraint(name, "bound", f"{bounds} [{unit}] at every node", unit,
                                        lower, upper, fn))

    def hold(self, quantity, *, name=None):
        """``q(t) = q(t0)`` at every node: the quantity is constant over the phase."""
        self.quantity(quantity)
        name = _identifier(name or f"hold_{quantity}", "hold name")
        unit = self._units_of(_named(quantity))
        return self._add(PathConstraint(name, "hold", f"{quantity}(t) = {quantity}(t0) at every node", unit,
                                        expression=_named(quantity)))

    def rate_limit(self, quantity, *, per_second, name=None):
        """``|q[k] - q[k-1]| <= per_second * (t_k - t_k-1)`` on every interval of the mesh."""
        self.quantity(quantity)
        rate = finite(per_second, f"rate_limit({quantity!r}) per_second")
        if rate <= 0:
            raise MissionError(f"rate_limit({quantity!r}): per_second must be positive, got {rate:g}")
        name = _identifier(name or f"rate_limit_{quantity}", "rate limit name")
        unit = self._units_of(_named(quantity))
        return self._add(PathConstraint(name, "rate_limit", f"|d{quantity}/dt| <= {rate:g} [{unit}/s] "
                                        "between neighbouring nodes", unit, -rate, rate, _named(quantity),
                                        quantity=quantity))

    def smooth(self, quantity, *, weight, name=None):
        """Add ``weight * integral (d(q/q_s)/dt)^2 dt`` (differences of neighbouring
        nodes; q_s the quantity's declared scale, 1 / its scaling factor: 1 for the
        duty cycle, 0.21 rad for alpha) to the mission objective (subtracted when
        maximising): the standard remedy for a chattering control.  ``weight`` is
        in objective units times seconds, comparable across quantities; the
        reported objective excludes the penalty."""
        self.quantity(quantity)
        weight = finite(weight, f"smooth({quantity!r}) weight")
        if weight <= 0:
            raise MissionError(f"smooth({quantity!r}): weight must be positive, got {weight:g}")
        name = _identifier(name or f"smooth_{quantity}", "smoothing name")
        if name in {c.name for c in self.path_constraints} | {s.name for s in self.smoothing}:
            raise MissionError(f"phase {self.name!r} already has a component named {name!r}")
        unit = self._units_of(_named(quantity))
        self.smoothing.append(Smoothing(name, quantity, weight, unit))
        if self.mission.discretized:
            self.build_smoothing()
            self.mission._structure_changed()

    def build_path(self, c: PathConstraint):
        """Write ``c`` on the mesh (called when the phase is discretised)."""
        blk = self.block
        points = list(blk.tau)
        first = points[0]
        tf = blk.tf
        if c.kind == "bound":
            def rule(b, t):
                body = c.expression(self._node(t))
                return pyo.inequality(c.lower, body, c.upper)
            blk.add_component(c.name, pyo.Constraint(points, rule=rule, doc=c.text))
            declare_pointwise([blk.component(c.name)], blk.tau, on=blk)
        elif c.kind == "hold":
            def rule(b, t):
                if t == first:
                    return pyo.Constraint.Skip
                return c.expression(self._node(t)) == c.expression(self._node(first))
            blk.add_component(c.name, pyo.Constraint(points, rule=rule, doc=c.text))
        else:
            intervals = list(zip(points[:-1], points[1:]))

            def rule(b, k, side):
                a, z = intervals[k]
                change = c.expression(self._node(z)) - c.expression(self._node(a))
                step = (z - a) * tf * c.upper / units.s
                return change <= step if side == "up" else change >= -step
            blk.add_component(c.name, pyo.Constraint(range(len(intervals)), ["up", "down"], rule=rule,
                                                     doc=c.text))

    def build_smoothing(self):
        """The phase's share of the smoothing penalty, ``smoothing_penalty`` (objective units)."""
        blk = self.block
        if blk.component("smoothing_penalty") is not None:
            blk.del_component("smoothing_penalty")
        points = list(blk.tau)
        terms = 0.0
        for s in self.smoothing:
            declared = self.quantities()[s.quantity]
            q = declared.component
            scale = 1.0 / declared.block.scaling_factor[q]
            for a, z in zip(points[:-1], points[1:]):
                # weight * (d(q/scale)/dt)^2 * dt with dt = (z - a) t_f: weight * (dq/scale)^2 / ((z - a) t_f)
                step = (q[z] - q[a]) / (scale * pyo.units.get_units(q[z]) if _has_units(q[z]) else scale)
                terms = terms + s.weight * step ** 2 / ((z - a) * blk.tf / units.s)
        blk.smoothing_penalty = pyo.Expression(expr=terms, doc="control-rate penalties of the phase")

    def discretize(self):
        """Apply this phase's scheme to the model along its tau, then write its path
        constraints and smoothing terms on the mesh."""
        model = self.mission.model
        controls = [self.quantity(n) for n in self.control_names()]
        if self.points is not None:
            mesh.set_points(self.tau, self.points)
        schemes.discretize(model, self.tau, scheme_name=self.scheme, nfe=self.nfe, ncp=self.ncp,
                           controls=controls, owner=self.block)
        for c in self.path_constraints:
            self.build_path(c)
        self.build_smoothing()

    def copy_to(self, mission, *, points=None):
        """This phase's settings bound to ``mission`` (whose model has a block of the same name), on
        the mesh with element boundaries ``points`` (default: this phase's mesh)."""
        twin = object.__new__(Phase)
        twin.__dict__.update({k: v for k, v in self.__dict__.items() if k != "_quantities"})
        twin.mission = mission
        twin.path_constraints = list(self.path_constraints)
        twin.smoothing = list(self.smoothing)
        twin.user_states = list(self.user_states)
        if points is not None:
            twin.set_mesh(points)
        return twin

    def set_mesh(self, points):
        """Element boundaries in tau for the discretisation (before it): increasing from 0 to 1,
        at most MAX_NFE elements; a uniform mesh of ``nfe`` elements otherwise."""
        if self.mission.discretized:
            raise MissionError(f"phase {self.name!r} is already discretised; use mission.remesh() to change "
                               "its mesh")
        points = np.asarray(points, dtype=float)
        if points.ndim != 1 or len(points) < 3 or not np.all(np.isfinite(points)) or \
                points[0] != 0.0 or points[-1] != 1.0 or np.any(np.diff(points) < mesh.MIN_WIDTH):
            raise MissionError(f"phase {self.name!r}: mesh points must increase from 0 to 1 by at least "
                               f"{mesh.MIN_WIDTH:g}, with at least 2 elements")
        self.nfe = self._transcription(len(points) - 1, self.scheme, self.ncp)[0]
        self.points = None if np.allclose(points, mesh.uniform(self.nfe), rtol=0, atol=1e-12) else points

    def mesh_points(self) -> np.ndarray:
        """The element boundaries in tau (the finite elements once discretised)."""
        if self.mission.discretized:
            return np.array(self.tau.get_finite_elements(), dtype=float)
        return self.points if self.points is not None else mesh.uniform(self.nfe)


def _in_units(rate, unit):
    """A user rate as an expression in ``unit`` (a plain number is read in it)."""
    return rate * unit if rate.__class__ in native_numeric_types else rate


def _has_units(component):
    return str(pyo.units.get_units(component)) != "dimensionless"


def _named(quantity):
    return lambda q: getattr(q, quantity)


def _unit_text(expression):
    from emodel.components.base import unit_text

    try:
        return unit_text(expression)
    except Exception:  # inconsistent units: the user's expression mixes them
        raise MissionError(f"the expression {expression} has inconsistent units") from None
