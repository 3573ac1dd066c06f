"""The whole aircraft: the airframe flown by the propulsion chain (MODEL.md s.1-5).

One place wires the two: the propulsion reads the airframe's airspeed and air
density, the airframe's thrust is the propulsion's and its mass is m_A plus the
cells' (Eq. 26).  A mission phase builds one over its time set; the
steady-flight screen and ``path_limits`` build one at a steady point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from pyomo.common.config import Bool, ConfigValue
from pyomo.core.expr.calculus.derivatives import Modes, differentiate
from pyomo.core.expr.numvalue import native_numeric_types
from pyomo.core.expr.visitor import replace_expressions

from emodel import params, pyo
from emodel.components.airframe import Airframe
from emodel.components.base import ComponentData, component_block, instance_of, time_config, units
from emodel.components.propulsion import Propulsion
from emodel.components.thermal import Thermal

__all__ = ["Vehicle", "UserQuantities", "PhaseInput", "PHASE_INPUTS", "path_limits"]


@dataclass(frozen=True)
class PhaseInput:
    """An input a mission phase may set for itself (``Phase.set_input``), declared once: its units,
    what it is, the Vehicle option that writes its terms into the equations (None: none; such an
    input is given when the phase is added, ``add_phase(..., inputs=...)``), how the vehicle applies
    a value (``apply(vehicle, value)`` -> the text describe() shows) and reads it back at the time
    points (``values(vehicle, points)``, its default where the phase does not set it).  A component
    offers one more by an entry in :data:`PHASE_INPUTS`."""

    name: str
    units: str
    doc: str
    option: str | None
    apply: Callable
    values: Callable


@component_block("Vehicle")
class VehicleData(ComponentData):
    """Sub-blocks ``airframe`` and ``propulsion``, wired without extra variables.

    Options: ``aircraft`` (emodel.params.Aircraft), ``time``, ``time_scale``,
    ``dynamic``, ``NS``/``NP`` (shared scalar Vars; None: the pack's own),
    ``integer``, ``wind`` (the airframe's wind terms, for the phase input
    ``wind``).  The ESC model is the aircraft's (``aircraft.esc_model``).

    Phase inputs (:data:`PHASE_INPUTS`, :meth:`set_input`): ``m_A`` and ``wind``.
    Quantities a user declares for one phase (``Phase.add_state``) live in the
    sub-block ``user`` (:meth:`user_block`), so that every table derived from the
    declarations (results, describe, checks, limits) has them.
    """

    CONFIG = time_config(dynamic=True)
    REQUIRED = ("aircraft",)
    CONFIG.declare("aircraft", ConfigValue(domain=instance_of(params.Aircraft), doc="parameter set"))
    CONFIG.declare("NS", ConfigValue(default=None, doc="shared NS Var"))
    CONFIG.declare("NP", ConfigValue(default=None, doc="shared NP Var"))
    CONFIG.declare("integer", ConfigValue(default=False, doc="own NS, NP over the Integers"))
    CONFIG.declare("thermal", ConfigValue(default=None, doc=(
        "the cells' temperature, sub-block thermal (docs/MODEL.md s.12), over a time set; None: the "
        "aircraft's (Aircraft.with_thermal)")))
    CONFIG.declare("wind", ConfigValue(default=False, domain=Bool, doc="the airframe's wind terms"))

    def build(self):
        super().build()
        ac = self.config.aircraft
        time, time_scale = self.time, self.config.time_scale
        self.airframe = Airframe(params=ac.airframe, env=ac.environment, time=time, time_scale=time_scale,
                                 wind=self.config.wind)
        self.propulsion = Propulsion(aircraft=ac, time=time, time_scale=time_scale, dynamic=self.config.dynamic,
                                     NS=self.config.NS, NP=self.config.NP,
                                     integer=self.config.integer, V=self.airframe.V, rho=self.airframe.rho,
                                     thermal=self.thermal_on)
        self.airframe.connect("thrust", self.propulsion.thrust)
        self.airframe.connect("mass", ac.airframe.mass * units.kg + self.propulsion.cell_mass)  # Eq. 26
        if self.thermal_on:
            self._add_thermal(ac)
        self._phase_inputs = {}   # name -> (value as given, text): what set_input set

    @property
    def thermal_on(self) -> bool:
        """True when this vehicle models the cells' temperature (option thermal, over a time set)."""
        on = self.config.aircraft.thermal_enabled if self.config.thermal is None else self.config.thermal
        return bool(on) and self.time is not None

    def _add_thermal(self, ac):
        """The cells' temperature (docs/MODEL.md s.12): heated by the cell's loss, cooled by the bay's
        air at the airframe's speed and altitude; its R(T) is the cell's internal resistance."""
        cell = self.propulsion.cell
        self.thermal = Thermal(bay=ac.thermal, cell=ac.cell, cell_thermal=ac.cell_thermal(), env=ac.environment,
                               time=self.time, time_scale=self.config.time_scale, I_B=cell.I_B, U_B=cell.U_B,
                               U_oc=cell.U_oc, V=self.airframe.V, h=self.airframe.h)
        cell.connect("R_B", self.thermal.R_T)

    # -- phase inputs ------------------------------------------------------------------
    def set_input(self, name, value):
        """Set phase input ``name`` (:data:`PHASE_INPUTS`) to ``value``: ``m_A`` a mass in kg; ``wind`` a
        speed in m/s or a function ``wind(h)`` of the altitude in m giving m/s, written with Pyomo's
        functions (``emodel.pyo.exp``) where it needs one.  Returns the text describe() shows."""
        spec = PHASE_INPUTS.get(name)
        if spec is None:
            raise KeyError(f"{self.name}: no phase input {name!r}; phase inputs: {', '.join(PHASE_INPUTS)}")
        if spec.option is not None and not self.config[spec.option]:
            raise ValueError(f"this phase was built without the terms of {name} in its equations: give it when "
                             f"the phase is added, add_phase(..., inputs={{'{name}': ...}})")
        text = spec.apply(self, value)
        self._phase_inputs[name] = (value, text)
        return text

    @property
    def phase_inputs(self) -> dict:
        """The phase inputs set on this vehicle: name -> the text describe() shows."""
        return {name: text for name, (_, text) in self._phase_inputs.items()}

    def input_values(self, name, points) -> list:
        """Phase input ``name``'s value at each of ``points`` (its default where it is not set)."""
        if name not in PHASE_INPUTS:
            raise KeyError(f"no phase input {name!r}; phase inputs: {', '.join(PHASE_INPUTS)}")
        return PHASE_INPUTS[name].values(self, points)

    def user_block(self):
        """The sub-block ``user`` that holds the quantities a user declares for this phase, made on
        first use."""
        if self.component("user") is None:
            self.user = UserQuantities(time=self.time, time_scale=self.config.time_scale)
        return self.user


@component_block("UserQuantities")
class UserQuantitiesData(ComponentData):
    """The quantities (states with their ODEs, their limits) a user declares for one phase, through
    ``Phase.add_state``; empty when built."""

    CONFIG = time_config(dynamic=False)


class WindProfile:
    """A steady wind W(h) given as a function of the altitude in m (a number in m/s): its value and
    its slope dW/dh at a Pyomo altitude, the slope by Pyomo's symbolic differentiation."""

    SAMPLES_M = (0.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0, params.Environment.ALTITUDE_MAX)

    def __init__(self, function):
        self.placeholder = pyo.Var(initialize=100.0, name="h")
        self.placeholder.construct()
        try:
            value = function(self.placeholder)
        except Exception as exc:
            reason = (str(exc).splitlines() or [""])[0]
            raise ValueError(f"wind(h) could not be evaluated on a Pyomo altitude ({type(exc).__name__}: {reason}); "
                             "write it with numbers and emodel.pyo's functions (pyo.exp, pyo.log)") from None
        if value.__class__ not in native_numeric_types and not hasattr(value, "is_expression_type"):
            raise ValueError(f"wind(h) must give a number or a Pyomo expression of h, got {type(value).__name__}")
        if hasattr(value, "is_expression_type") and str(pyo.units.get_units(value)) != "dimensionless":
            raise ValueError(f"wind(h) must be a plain number of m/s for h a plain number of m, got one in "
                             f"{pyo.units.get_units(value)}")
        self.value = value
        self.slope = (0.0 if value.__class__ in native_numeric_types else
                      differentiate(value, wrt=self.placeholder, mode=Modes.reverse_symbolic))
        for h in self.SAMPLES_M:
            self.placeholder.set_value(h)
            for what, expr in (("wind(h)", self.value), ("dwind/dh", self.slope)):
                try:
                    number = float(pyo.value(expr, exception=False))
                except (ArithmeticError, TypeError, ValueError):   # a division by zero, a log of 0
                    number = math.nan
                if not math.isfinite(number):
                    raise ValueError(f"{what} is not a finite number at h = {h:g} m, an altitude the phase may "
                                     f"fly (0 to {params.Environment.ALTITUDE_MAX:g} m)")
        self.text = f"{value:g}" if value.__class__ in native_numeric_types else str(value)

    def _at(self, expr, h):
        if expr.__class__ in native_numeric_types:
            return expr
        return replace_expressions(expr, {id(self.placeholder): h / units.m}, remove_named_expressions=False)

    def at(self, h):
        """W at the Pyomo altitude ``h`` (in m), a plain number of m/s."""
        return self._at(self.value, h)

    def slope_at(self, h):
        """dW/dh at ``h``, a plain number of (m/s)/m."""
        return self._at(self.slope, h)


def _number(value, what) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
        raise ValueError(f"{what} must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{what} must be finite, got {value!r}")
    return number


def _apply_mass(vehicle, value) -> str:
    mass = _number(value, "m_A")
    if not 0.0 < mass <= 5000.0:   # params.Airframe.mass's range
        raise ValueError(f"m_A must be in (0, 5000] kg, got {mass:g}")
    vehicle.airframe.connect("mass", mass * units.kg + vehicle.propulsion.cell_mass)   # Eq. 26
    return f"{mass:g} kg"


def _mass_values(vehicle, points) -> list:
    given = vehicle._phase_inputs.get("m_A")
    return [float(given[0]) if given else vehicle.config.aircraft.airframe.mass] * len(points)


def _apply_wind(vehicle, value) -> str:
    airframe = vehicle.airframe
    if not callable(value):
        speed = _number(value, "wind")
        airframe.connect("wind", speed)
        airframe.connect("wind_rate", 0.0)
        return f"{speed:g} m/s"
    profile = WindProfile(value)
    # wind(h(t)) and, along the path, dW/dt = dW/dh dh/dt = dW/dh V sin(gamma) (the wind is steady)
    airframe.connect("wind", lambda b, t: profile.at(b.h[t]) * (units.m / units.s))
    airframe.connect("wind_rate", lambda b, t: profile.slope_at(b.h[t]) / units.s * b.V[t] * pyo.sin(b.gamma[t]))
    return f"{profile.text} m/s (h in m)"


def _wind_values(vehicle, points) -> list:
    if vehicle.airframe.component("wind") is None:
        return [0.0] * len(points)
    return [pyo.value(vehicle.airframe.wind[t]) for t in points]


# What a phase may set for itself (Phase.set_input, add_phase(inputs=...)).
PHASE_INPUTS = {spec.name: spec for spec in (
    PhaseInput("m_A", "kg", "mass without the cells (airframe, payload), Eq. 26: the aircraft file's airframe.mass "
                            "unless the phase sets it (a payload dropped between phases)", None,
               _apply_mass, _mass_values),
    PhaseInput("wind", "m/s", "horizontal wind W_x, positive along x (a tailwind): a number, or a function of the "
                              "altitude h in m giving m/s (a wind gradient)", "wind", _apply_wind, _wind_values),
)}


_LIMITS: dict[int, tuple] = {}


def path_limits(aircraft) -> list:
    """The physical path limits of ``aircraft`` (MODEL.md s.6) as the components
    declare them (:class:`emodel.components.base.PathLimit`), read off a steady
    point Vehicle built once per parameter set."""
    cached = _LIMITS.get(id(aircraft))
    if cached is None or cached[0] is not aircraft:
        if len(_LIMITS) > 32:
            _LIMITS.clear()
        m = pyo.ConcreteModel()
        m.vehicle = Vehicle(aircraft=aircraft)
        cached = _LIMITS[id(aircraft)] = (aircraft, m.vehicle.path_limits())
    return list(cached[1])
