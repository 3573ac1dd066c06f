"""ESC and BLDC motor: n_units identical motors on one pack (MODEL.md section 4, Eq. 14-24)."""

from __future__ import annotations

from pyomo.common.config import ConfigValue, NonNegativeFloat

from emodel import params
from emodel.components.base import ALGEBRAIC, CONTROL, ComponentData, component_block, instance_of, time_config, units

__all__ = ["EscMotor"]


@component_block("EscMotor")
class EscMotorData(ComponentData):
    """One ESC + motor unit, ``n_units`` of them in parallel on the pack.

    Options: ``esc``, ``motor`` (emodel.params.ESC, .Motor; ``esc.model`` says
    which ESC equation, "current" or "power"), ``dynamic``, ``time``,
    ``time_scale``, ``load_inertia`` (kg m^2, the fan's, added to J_M), and the
    inputs ``U_BP``, ``I_BP`` (the pack's; required) and ``load_torque`` (N m, the fan's
    Q_P; default 0: no load).  The motor owns the shaft speed ``omega``; a fan
    built after it reads it, and its torque is connected back with
    ``esc_motor.connect("load_torque", fan.Q_P)``.

    Vars: ``nu`` (duty cycle, [0, 1]), ``U_M`` (V), ``I_M`` (A, [0, I_max]),
    ``omega`` (rad/s, [0, omega_max]); dynamic mode adds the commanded speed
    ``omega_C`` (the control) and the PI integral ``speed_error_integral``.
    Expression ``Q_M`` (N m).  Equations: ``duty_cycle`` (Eq. 14),
    ``back_emf`` (Eq. 15), ``pack_current`` ("current" model) or
    ``power_balance`` ("power"), and ``torque_balance`` (static, Q_M = load)
    or ``rotor_dynamics`` + ``speed_controller`` + ``speed_error_integration``
    (dynamic, Eq. 20-21).
    """

    CONFIG = time_config(dynamic=True)
    REQUIRED = ("esc", "motor", "U_BP", "I_BP")
    CONFIG.declare("esc", ConfigValue(domain=instance_of(params.ESC), doc="ESC parameters"))
    CONFIG.declare("motor", ConfigValue(domain=instance_of(params.Motor), doc="motor parameters"))
    CONFIG.declare("load_inertia", ConfigValue(default=0.0, domain=NonNegativeFloat,
                                               doc="inertia on the shaft besides the rotor, kg m^2"))
    CONFIG.declare("U_BP", ConfigValue(default=None, doc="pack voltage (V)"))
    CONFIG.declare("I_BP", ConfigValue(default=None, doc="pack current (A)"))
    CONFIG.declare("load_torque", ConfigValue(default=None, doc="load torque on the shaft (N m)"))

    def build(self):
        super().build()
        esc, motor = self.config.esc, self.config.motor
        model = esc.model
        n_units = motor.n_units
        KV = motor.KV * units.V * units.s / units.rad
        KT = motor.KT * units.N * units.m / units.A
        R_M = motor.R * units.ohm
        K_D = motor.damping * units.N * units.m * units.s / units.rad
        U_M_max = motor.KV * motor.omega_max + motor.R * motor.I_max  # V at full speed and current
        omega_start = 0.5 * motor.omega_max
        I_M_start = 0.2 * motor.I_max

        self.add_input("U_BP", self.config.U_BP, units=units.V, default=None, doc="pack voltage")
        self.add_input("I_BP", self.config.I_BP, units=units.A, default=None, doc="pack current")
        self.add_input("load_torque", self.config.load_torque, units=units.N * units.m, default=0.0,
                       doc="load torque on the shaft (the fan's Q_P)")

        # static mode: the duty cycle is the throttle (a control); dynamic mode: the PI
        # controller sets U_M and nu follows from it (algebraic), omega_C is the control
        self.add_var("nu", units=units.dimensionless, bounds=(0.0, 1.0), initialize=0.5, scale=1.0,
                     doc="ESC duty cycle", kind=ALGEBRAIC if self.config.dynamic else CONTROL,
                     limits={"upper": "duty cycle (full throttle)"})
        self.add_var("U_M", units=units.V, bounds=(0.0, U_M_max),
                     initialize=motor.KV * omega_start + motor.R * I_M_start,
                     scale=1.0 / U_M_max, doc="motor voltage")
        self.add_var("I_M", units=units.A, bounds=(0.0, motor.I_max), initialize=I_M_start,
                     scale=1.0 / motor.I_max, doc="motor current", limits={"upper": "motor current"})
        omega_options = dict(units=units.rad / units.s, bounds=(0.0, motor.omega_max),
                             initialize=omega_start, scale=1.0 / motor.omega_max)
        self.add_var("omega", **omega_options, doc="shaft speed", limits={"upper": "shaft speed"})
        self.add_expression("Q_M", lambda b, t: KT * b.I_M[t] - K_D * b.omega[t],
                            doc="motor shaft torque, Eq. 16")
        if self.config.dynamic:
            inertia = (motor.inertia + self.config.load_inertia) * units.kg * units.m**2
            self.add_ode(self.omega, "rotor_dynamics",
                         lambda b, t: (b.Q_M[t] - b.load_torque[t]) / inertia, trim=True)
            self.add_var("omega_C", **omega_options, doc="commanded shaft speed", kind=CONTROL)
            Kp = esc.Kp * units.V * units.s / units.rad
            Ki = esc.Ki * units.V / units.rad
            # the integral term alone cannot usefully exceed twice the largest motor voltage
            integral_bound = 2.0 * U_M_max / esc.Ki if esc.Ki > 0 else None
            self.add_state("speed_error_integral", units=units.rad,
                           bounds=(None if integral_bound is None else -integral_bound, integral_bound),
                           initialize=motor.KV * omega_start / esc.Ki if esc.Ki > 0 else 0.0,
                           scale=1.0 / (integral_bound or 1.0), doc="integral of omega_C - omega", trim=True,
                           ode_name="speed_error_integration",
                           rhs=lambda b, t: b.omega_C[t] - b.omega[t])
            self.add_constraint("speed_controller", lambda b, t: b.U_M[t] == (
                Kp * (b.omega_C[t] - b.omega[t]) + Ki * b.speed_error_integral[t]),
                doc="PI speed controller on omega_C - omega")
        else:
            self.add_constraint("torque_balance", lambda b, t: b.Q_M[t] == b.load_torque[t],
                                doc="static mode: motor torque = load torque")

        self.add_constraint("duty_cycle", lambda b, t: b.U_M[t] == b.nu[t] * b.U_BP[t],
                            doc="U_M = nu U_BP, Eq. 14")
        self.add_constraint("back_emf", lambda b, t: b.U_M[t] == KV * b.omega[t] + R_M * b.I_M[t],
                            doc="U_M = K_V omega + R_M I_M, Eq. 15")
        if model == "current":
            self.add_constraint("pack_current", lambda b, t: b.I_BP[t] == n_units * b.I_M[t],
                                doc="pack current = sum of motor currents (MODEL.md s.4)")
        else:
            eta = esc.efficiency
            self.add_constraint("power_balance", lambda b, t: (
                eta * b.U_BP[t] * b.I_BP[t] == n_units * b.U_M[t] * b.I_M[t]),
                doc="ideal converter: eta U_BP I_BP = n U_M I_M (MODEL.md s.4)")
