"""The propulsion chain cell -> pack -> ESC/motor -> ducted fan for n_units units (MODEL.md s.2-5)."""

from __future__ import annotations

from pyomo.common.config import ConfigValue

from emodel import params
from emodel.components.base import ComponentData, component_block, instance_of, time_config, units
from emodel.components.cell import Cell
from emodel.components.ducted_fan import DuctedFan
from emodel.components.esc_motor import EscMotor
from emodel.components.pack import Pack

__all__ = ["Propulsion"]


@component_block("Propulsion")
class PropulsionData(ComponentData):
    """Sub-blocks ``cell``, ``pack``, ``esc_motor``, ``fan``, wired without extra variables.

    Options: ``aircraft`` (emodel.params.Aircraft), ``time``, ``time_scale``,
    ``dynamic`` (cell filter and rotor dynamics with PI speed control),
    ``NS``/``NP`` (shared scalar Vars; None: the pack's own, bounded by the
    design box), ``integer``, and the inputs ``V`` (airspeed, m/s) and ``rho``
    (air density, kg/m^3).  The ESC model is the aircraft's (``aircraft.esc_model``).

    Wiring: the pack reads the cell's U_B, I_B; the motor reads the pack's
    U_BP, I_BP; the fan reads the motor's omega; the motor's load torque is
    connected to the fan's Q_P (and the fan's inertia added to the rotor's).

    Exposed: ``thrust`` (N, all fans), ``cell_mass`` (kg), ``power_battery``
    (U_BP I_BP, W), ``NS``, ``NP``.
    """

    CONFIG = time_config(dynamic=True)
    REQUIRED = ("aircraft",)
    CONFIG.declare("aircraft", ConfigValue(domain=instance_of(params.Aircraft), doc="parameter set"))
    CONFIG.declare("NS", ConfigValue(default=None, doc="shared NS Var"))
    CONFIG.declare("NP", ConfigValue(default=None, doc="shared NP Var"))
    CONFIG.declare("integer", ConfigValue(default=False, doc="own NS, NP over the Integers"))
    CONFIG.declare("V", ConfigValue(default=None, doc="airspeed (m/s)"))
    CONFIG.declare("rho", ConfigValue(default=None, doc="air density (kg/m^3)"))
    CONFIG.declare("thermal", ConfigValue(default=False, doc=(
        "the cell's internal resistance a port R_B and its open-circuit voltage U_oc an output, for the "
        "thermal component (docs/MODEL.md s.12)")))

    def build(self):
        super().build()
        ac = self.config.aircraft
        time, dynamic = self.time, self.config.dynamic
        self.add_input("V", self.config.V, units=units.m / units.s, default=0.5 * (
            ac.airframe.V_min + ac.airframe.V_max), doc="airspeed")
        self.add_input("rho", self.config.rho, units=units.kg / units.m**3,
                       default=ac.environment.rho0, doc="air density")
        time_scale = self.config.time_scale

        self.cell = Cell(params=ac.cell, time=time, dynamic=dynamic, time_scale=time_scale,
                         thermal=self.config.thermal)
        self.pack = Pack(params=ac.cell, design=ac.design, time=time, time_scale=time_scale, NS=self.config.NS,
                         NP=self.config.NP, integer=self.config.integer,
                         U_B=self.cell.U_B, I_B=self.cell.I_B)
        self.esc_motor = EscMotor(esc=ac.esc, motor=ac.motor, time=time, dynamic=dynamic, time_scale=time_scale,
                                  load_inertia=ac.ducted_fan.inertia,
                                  U_BP=self.pack.U_BP, I_BP=self.pack.I_BP)
        self.fan = DuctedFan(params=ac.ducted_fan, n_units=ac.motor.n_units, time=time,
                             omega=self.esc_motor.omega, V=self.V, rho=self.rho)
        self.esc_motor.connect("load_torque", self.fan.Q_P)

        self.add_expression("thrust", lambda b, t: b.fan.T[t], doc="thrust of all fans", units=units.N)
        self.add_expression("power_battery", lambda b, t: b.pack.U_BP[t] * b.pack.I_BP[t],
                            doc="pack power U_BP I_BP", units=units.W)
        # an alias of the pack's (which declares it), for the airframe's mass input
        self.add_expression("cell_mass", lambda b, t: b.pack.cell_mass, doc="mass of the cells",
                            over_time=False, declare=False)

    @property
    def NS(self):
        """Number of cells in series (the pack's Var or its Reference to a shared one)."""
        return self.pack.NS

    @property
    def NP(self):
        """Number of cells in parallel."""
        return self.pack.NP

    # The states whose rate steady flight at t_f need not hold at zero, only be able to (dynamic
    # mode): the cell's filtered current.  The ESC's duty absorbs the voltage that moves while the
    # filter settles, so the flight stays steady; Mission.end_steady_level asks instead, through
    # settled_rows, that the settled cell can hold the flight (issue 19, item 5).
    SETTLING_STATES = ("I_F",)

    def settled_rows(self, t, cell):
        """The relations that the flight at time point ``t`` can be held once the cell's filtered
        current has settled (I_F = I_B): ``cell``, a static Cell block of this pack's cell (no time
        set; its bounds I_B <= I_max, U_B >= U_cutoff), at the charge drawn by ``t``, gives what the
        ESC draws at ``t`` (the pack power for the "power" model, the pack current for "current":
        MODEL.md s.4), and the duty cycle of the motor voltage at ``t`` on that pack, U_M / (NS U_B),
        stays <= 1 (Eq. 14)."""
        model = self.config.aircraft.esc_model
        NS, NP = self.pack.NS[None], self.pack.NP[None]
        held = (NS * NP * cell.U_B * cell.I_B == self.power_battery[t] if model == "power"
                else cell.I_B == self.cell.I_B[t])
        return [cell.Q_B == self.cell.Q_B[t], held, self.esc_motor.U_M[t] <= NS * cell.U_B]
