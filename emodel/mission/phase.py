"""A flight phase: normalised time, duration, airframe + propulsion, trapezoidal mesh.

Time is normalised, t = tau t_f with tau in [0, 1] (MODEL.md section 7), so
every ODE right-hand side is multiplied by the phase duration ``tf`` (the
components' ``time_scale``).  The phase discretises itself when it is built
(``nfe`` trapezoidal intervals, MODEL.md section 8), so boundary conditions
and quadratures refer to the actual mesh nodes.
"""
from __future__ import annotations

import numpy as np
import pyomo.environ as pyo
from pyomo.dae import ContinuousSet

from emodel.components import Airframe, Propulsion
from emodel.components.base import units

# Where each named quantity lives in a phase (the public handles of a phase).
_QUANTITIES = {
    "V": ("airframe", "V"), "gamma": ("airframe", "gamma"), "x": ("airframe", "x"),
    "h": ("airframe", "h"), "alpha": ("airframe", "alpha"), "CL": ("airframe", "CL"),
    "L": ("airframe", "L"), "D": ("airframe", "D"), "rho": ("airframe", "rho"),
    "Q_B": ("propulsion.cell", "Q_B"), "I_B": ("propulsion.cell", "I_B"), "U_B": ("propulsion.cell", "U_B"),
    "I_F": ("propulsion.cell", "I_F"), "soc": ("propulsion.cell", "soc"), "dod": ("propulsion.cell", "dod"),
    "U_BP": ("propulsion.pack", "U_BP"), "I_BP": ("propulsion.pack", "I_BP"),
    "nu": ("propulsion.esc_motor", "nu"), "U_M": ("propulsion.esc_motor", "U_M"),
    "I_M": ("propulsion.esc_motor", "I_M"), "omega": ("propulsion.esc_motor", "omega"),
    "omega_C": ("propulsion.esc_motor", "omega_C"),
    "speed_error_integral": ("propulsion.esc_motor", "speed_error_integral"),
    "J": ("propulsion.fan", "J"), "thrust": ("propulsion", "thrust"), "eta_P": ("propulsion.fan", "eta_P"),
    "power_battery": ("propulsion", "power_battery"),
}

# Trajectory columns and their units (SI, Q_B in Ah per cell).
COLUMNS = {
    "V": "m/s", "gamma": "rad", "alpha": "rad", "x": "m", "h": "m", "CL": "-", "thrust": "N",
    "L": "N", "D": "N", "Q_B": "Ah", "soc": "-", "I_B": "A", "U_B": "V", "U_BP": "V", "I_BP": "A",
    "U_M": "V", "I_M": "A", "nu": "-", "omega": "rad/s", "J": "-", "eta_P": "-", "power_battery": "W",
    "I_F": "A", "omega_C": "rad/s",
}


class Phase:
    """One phase of a mission (see module docstring).

    Build it through :meth:`emodel.mission.Mission.add_phase`; its Pyomo
    block is ``phase.block`` (``mission.model.<name>``).  Handles:
    ``phase.start('h')``, ``phase.end('Q_B')``, ``phase.tf`` (s),
    ``phase.energy_Wh`` (pack energy drawn, Wh), ``phase.quantity('I_B')``.
    """

    def __init__(self, mission, name, *, nfe=60, duration=None, tf_bounds=(1.0, 36000.0)):
        if nfe < 2:
            raise ValueError(f"phase {name!r}: nfe must be at least 2, got {nfe}")
        self.mission, self.name, self.nfe = mission, name, int(nfe)
        ac = mission.aircraft
        blk = pyo.Block(concrete=True)
        mission.model.add_component(name, blk)
        self.block = blk
        blk.tau = ContinuousSet(bounds=(0.0, 1.0), doc="normalised time t / t_f")
        blk.tf = pyo.Var(units=units.s, bounds=tf_bounds, initialize=100.0, doc="phase duration")
        if duration is not None:
            blk.tf.fix(float(duration))
        m = mission.model
        mass = (ac.airframe.mass + m.NS * m.NP * ac.cell.mass) * units.kg  # MODEL.md s.1, Eq. 26
        blk.airframe = Airframe(params=ac.airframe, env=ac.environment, time=blk.tau,
                                time_scale=blk.tf, mass=mass)
        blk.propulsion = Propulsion(aircraft=ac, time=blk.tau, time_scale=blk.tf,
                                    dynamic=mission.dynamic, esc_model=mission.esc_model,
                                    NS=m.NS, NP=m.NP, V=blk.airframe.V, rho=blk.airframe.rho)
        blk.airframe.connect("thrust", blk.propulsion.thrust)
        pyo.TransformationFactory("emodel.trapezoidal").apply_to(blk, wrt=blk.tau, nfe=self.nfe)
        taus = np.array(list(blk.tau))
        w = np.zeros(len(taus))          # trapezoid quadrature weights on [0, 1]
        dt = np.diff(taus)
        w[:-1] += dt / 2
        w[1:] += dt / 2
        self.weights = w
        P = blk.propulsion.power_battery
        blk.energy_Wh = pyo.Expression(
            expr=blk.tf * sum(float(wk) * P[t] for wk, t in zip(w, blk.tau)) / (3600.0 * units.s / units.hr),
            doc="pack energy drawn in the phase, integral of U_BP I_BP dt (trapezoid rule)")
        blk.scaling_factor = pyo.Suffix(direction=pyo.Suffix.EXPORT)
        blk.scaling_factor[blk.tf] = 1.0 / 300.0

    # -- handles ------------------------------------------------------------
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
    def airframe(self):
        return self.block.airframe

    @property
    def propulsion(self):
        return self.block.propulsion

    def quantity(self, name):
        """The indexed Pyomo component of quantity ``name`` (e.g. 'V', 'Q_B', 'nu')."""
        try:
            path, attr = _QUANTITIES[name]
        except KeyError:
            raise KeyError(f"unknown quantity {name!r}; known: {', '.join(_QUANTITIES)}") from None
        obj = self.block
        for part in path.split("."):
            obj = getattr(obj, part)
        comp = getattr(obj, attr, None)
        if comp is None:
            raise KeyError(f"quantity {name!r} does not exist in phase {self.name!r} (dynamic mode only?)")
        return comp

    def start(self, name):
        return self.quantity(name)[self.tau.first()]

    def end(self, name):
        return self.quantity(name)[self.tau.last()]

    def derivative(self, name, where):
        """dX/dtau of a state at 'start' or 'end' (``airframe.dV_dt`` etc.)."""
        comp = self.quantity(name)
        block = comp.parent_block()
        d = getattr(block, f"d{comp.local_name}_dt")
        return d[self.tau.first() if where == "start" else self.tau.last()]

    def states(self) -> list[str]:
        names = ["x", "h", "V", "gamma", "Q_B"]
        if self.mission.dynamic:
            names += ["I_F", "omega", "speed_error_integral"]
        return names
