"""Every equation of the composed Vehicle, evaluated at an arbitrary point, against MODEL.md.

The blocks are built for the ``asym`` parameter set (K_T != K_V, phi = 3 deg,
n_units = 4, ...: conftest.py), every Var is set to a value inside its bounds
that no other Var shares, and each equation's residual (left side minus right
side, as written) is compared with the same equation typed from MODEL.md
sections 1-5 in numpy (the cell voltage from ``params.Cell.voltage``, the fan
coefficients from ``params.DuctedFan``'s fit, the density from the ISA formula
with the exponent g/(R L) - 1 worked out here).  A residual checked this way
catches a swapped constant, a flipped sign or a wrong wire anywhere in a block.
"""
import math

import pyomo.environ as pyo
import pytest
from pyomo.dae import ContinuousSet, DerivativeVar

from emodel.components import Vehicle

units = pyo.units
TIME_SCALE = 45.0   # s per unit of the normalised time set
NS, NP = 11.0, 7.0

POINT = {  # one value per Var, inside its bounds, all different
    "V": 23.0, "gamma": 0.05, "x": 1234.0, "h": 420.0, "alpha": 0.07,
    "I_B": 3.1, "U_B": 3.7, "Q_B": 0.9, "I_F": 2.3, "E": 12.0,
    "nu": 0.62, "U_M": 27.0, "I_M": 5.5, "omega": 1650.0, "omega_C": 1710.0, "speed_error_integral": 310.0,
    "J": 0.83,
}


def _residual(constraint):
    lhs, rhs = constraint.expr.args
    return pyo.value(lhs) - pyo.value(rhs)


def _vehicle(aircraft, dynamic, esc_model=None):
    m = pyo.ConcreteModel()
    m.NS = pyo.Var(initialize=NS)
    m.NP = pyo.Var(initialize=NP)
    if dynamic:
        m.t = ContinuousSet(bounds=(0.0, 1.0))
        m.tf = pyo.Var(initialize=TIME_SCALE, units=units.s)
        m.vehicle = Vehicle(aircraft=aircraft.with_esc_model(esc_model), time=m.t, time_scale=m.tf, dynamic=True,
                            NS=m.NS, NP=m.NP)
    else:
        m.vehicle = Vehicle(aircraft=aircraft.with_esc_model(esc_model), NS=m.NS, NP=m.NP)
    for var in m.vehicle.component_objects(pyo.Var, descend_into=True):
        if var.is_reference():
            continue                    # NS, NP: the model's own, set above
        for data in var.values():
            data.set_value(POINT[var.local_name])
    for derivative in m.vehicle.component_objects(DerivativeVar, descend_into=True):
        for data in derivative.values():
            data.set_value(0.0)         # then an ODE's residual is -time_scale * rhs
    return m


def _chain(ac):
    """The MODEL.md quantities at POINT, in numpy."""
    af, env, cell, motor, fan = ac.airframe, ac.environment, ac.cell, ac.motor, ac.ducted_fan
    p = dict(POINT)
    exponent = env.g / (env.R_air * env.lapse_rate) - 1.0
    p["rho"] = env.rho0 * (1 - env.lapse_rate * p["h"] / env.T0) ** exponent
    p["mass"] = af.mass + NS * NP * cell.mass                                   # Eq. 26
    p["CL"] = af.CL0 + af.CLalpha * p["alpha"]                                  # Eq. 43
    p["CD"] = af.CD0 + af.k * p["CL"] ** 2
    q = 0.5 * p["rho"] * p["V"] ** 2 * af.S
    p["L"], p["D"] = q * p["CL"], q * p["CD"]                                   # Eq. 42
    p["n"] = p["omega"] / (2 * math.pi)
    p["CT"], p["CQ"] = float(fan.thrust_coefficient(p["J"])), float(fan.torque_coefficient(p["J"]))
    p["T_P"] = p["CT"] * p["rho"] * p["n"] ** 2 * fan.diameter ** 4             # Eq. 18
    p["Q_P"] = p["CQ"] * p["rho"] * p["n"] ** 2 * fan.diameter ** 5
    p["thrust"] = motor.n_units * p["T_P"]
    p["Q_M"] = motor.KT * p["I_M"] - motor.damping * p["omega"]                 # Eq. 16
    p["U_BP"], p["I_BP"] = NS * p["U_B"], NP * p["I_B"]                         # Eq. 12-13
    return p


def test_static_equations(asym):
    ac, p = asym, _chain(asym)
    m = _vehicle(ac, dynamic=False)
    af, pr = m.vehicle.airframe, m.vehicle.propulsion
    phi, g = math.radians(3.0), ac.environment.g
    W = p["mass"] * g
    T = p["thrust"]
    expected = {
        af.axial_motion: T * math.cos(p["alpha"] + phi) - p["D"] - W * math.sin(p["gamma"]),        # Eq. 1
        af.normal_motion: T * math.sin(p["alpha"] + phi) + p["L"] - W * math.cos(p["gamma"]),       # Eq. 2
        pr.cell.terminal_voltage: p["U_B"] - float(ac.cell.voltage(p["Q_B"], p["I_B"])),           # I_F = I_B
        pr.esc_motor.torque_balance: p["Q_M"] - p["Q_P"],
        pr.esc_motor.duty_cycle: p["U_M"] - p["nu"] * p["U_BP"],                                  # Eq. 14
        pr.esc_motor.back_emf: p["U_M"] - (ac.motor.KV * p["omega"] + ac.motor.R * p["I_M"]),     # Eq. 15
        pr.esc_motor.pack_current: p["I_BP"] - ac.motor.n_units * p["I_M"],
        pr.fan.advance_ratio: p["J"] * p["n"] * ac.ducted_fan.diameter - p["V"],                 # Eq. 17
    }
    for constraint, value in expected.items():
        assert _residual(constraint) == pytest.approx(value, rel=1e-12, abs=1e-12), constraint.name
        assert abs(value) > 1e-3, constraint.name      # the point is not a solution: residuals say something
    outputs = [
        (af.CL, p["CL"]),
        (af.CD, p["CD"]),
        (af.L, p["L"]),
        (af.D, p["D"]),
        (af.rho, p["rho"]),
        (af.mass, p["mass"]),
        (af.thrust, T),
        (pr.fan.T_P, p["T_P"]),
        (pr.fan.Q_P, p["Q_P"]),
        (pr.fan.eta_P, p["J"] * p["CT"] / (2 * math.pi * p["CQ"])),
        (pr.fan.n, p["n"]),
        (pr.esc_motor.Q_M, p["Q_M"]),
        (pr.pack.U_BP, p["U_BP"]),
        (pr.pack.I_BP, p["I_BP"]),
        (pr.power_battery, p["U_BP"] * p["I_BP"]),
        (pr.cell_mass, NS * NP * ac.cell.mass),
        (pr.cell.soc, 1 - p["Q_B"] / ac.cell.Q_rated),
        (pr.cell.dod, p["Q_B"] / ac.cell.Q_rated),
        (pr.esc_motor.load_torque, p["Q_P"]),
        (pr.fan.V, p["V"]),
        (pr.fan.rho, p["rho"]),
    ]
    for component, value in outputs:
        assert pyo.value(component) == pytest.approx(value, rel=1e-12), component.name


def test_power_esc_model_equation(asym):
    p = _chain(asym)
    m = _vehicle(asym, dynamic=False, esc_model="power")
    em = m.vehicle.propulsion.esc_motor
    assert not hasattr(em, "pack_current")
    value = 0.9 * p["U_BP"] * p["I_BP"] - asym.motor.n_units * p["U_M"] * p["I_M"]
    assert _residual(em.power_balance) == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("t", [0.0, 1.0])
def test_dynamic_equations(asym, t):
    ac, p = asym, _chain(asym)
    m = _vehicle(ac, dynamic=True)
    af, pr = m.vehicle.airframe, m.vehicle.propulsion
    phi, g, mass = math.radians(3.0), ac.environment.g, p["mass"]
    T = p["thrust"]
    inertia = ac.motor.inertia + ac.ducted_fan.inertia
    rates = {  # ODE -> right side in the state's units per second (MODEL.md s.1, 2, 4, 7)
        af.axial_motion: (T * math.cos(p["alpha"] + phi) - p["D"] - mass * g * math.sin(p["gamma"])) / mass,
        af.normal_motion: (T * math.sin(p["alpha"] + phi) + p["L"] - mass * g * math.cos(p["gamma"])) / (mass * p["V"]),
        af.horizontal_motion: p["V"] * math.cos(p["gamma"]),
        af.vertical_motion: p["V"] * math.sin(p["gamma"]),
        pr.cell.capacity_consumption: p["I_B"] / 3600.0,                                      # Eq. 9
        pr.cell.current_filter: (p["I_B"] - p["I_F"]) / 20.0,                                 # tau_F = 20 s
        pr.pack.energy_drawn: p["U_BP"] * p["I_BP"] / 3600.0,                                 # Wh
        pr.esc_motor.rotor_dynamics: (p["Q_M"] - p["Q_P"]) / inertia,                          # Eq. 20-21
        pr.esc_motor.speed_error_integration: p["omega_C"] - p["omega"],
    }
    for ode, rate in rates.items():
        assert _residual(ode[t]) == pytest.approx(-TIME_SCALE * rate, rel=1e-12), ode.name
        assert abs(rate) > 1e-6, ode.name
    algebraic = {
        pr.cell.terminal_voltage: p["U_B"] - float(ac.cell.voltage(p["Q_B"], p["I_B"], p["I_F"])),  # filtered I_F
        pr.esc_motor.speed_controller: p["U_M"] - (0.003 * (p["omega_C"] - p["omega"]) + 0.08 * p["speed_error_integral"]),
        pr.esc_motor.duty_cycle: p["U_M"] - p["nu"] * p["U_BP"],
        pr.esc_motor.back_emf: p["U_M"] - (ac.motor.KV * p["omega"] + ac.motor.R * p["I_M"]),
        pr.esc_motor.pack_current: p["I_BP"] - 4 * p["I_M"],
        pr.fan.advance_ratio: p["J"] * p["n"] * ac.ducted_fan.diameter - p["V"],
    }
    for constraint, value in algebraic.items():
        assert _residual(constraint[t]) == pytest.approx(value, rel=1e-12, abs=1e-12), constraint.name
    # the filtered and the instantaneous current differ here, so the voltage tells them apart
    assert float(ac.cell.voltage(p["Q_B"], p["I_B"], p["I_F"])) - float(ac.cell.voltage(p["Q_B"], p["I_B"])) > 1e-3
    assert not hasattr(pr.esc_motor, "torque_balance")


def test_vehicle_passes_its_options_to_the_propulsion(asym):
    m = pyo.ConcreteModel()
    m.NS = pyo.Var(initialize=9.0, domain=pyo.Integers)
    m.NP = pyo.Var(initialize=5.0)
    m.v = Vehicle(aircraft=asym.with_esc_model("power"), NS=m.NS, NP=m.NP)   # the ESC model inside the aircraft
    p = m.v.propulsion
    assert p.NS[None] is m.NS and p.NP[None] is m.NP
    assert hasattr(p.esc_motor, "power_balance")
    m.w = Vehicle(aircraft=asym, integer=True)
    assert m.w.propulsion.NS.domain is pyo.Integers and m.w.propulsion.NP.domain is pyo.Integers
    # the propulsion reads the airframe's airspeed and density
    m.v.airframe.V.set_value(31.0)
    m.v.airframe.h.set_value(2000.0)
    assert pyo.value(p.V) == 31.0
    assert pyo.value(p.rho) == pytest.approx(float(asym.environment.density(2000.0)), rel=1e-14)


def test_airframe_with_a_given_density_has_no_atmosphere(asym):
    from emodel.components import Airframe
    m = pyo.ConcreteModel()
    m.af = Airframe(params=asym.airframe, env=asym.environment, rho=0.9)
    assert not hasattr(m.af, "atmosphere")
    m.af.V.set_value(20.0)
    m.af.alpha.set_value(0.05)
    CL = asym.airframe.CL0 + asym.airframe.CLalpha * 0.05
    assert pyo.value(m.af.L) == pytest.approx(0.5 * 0.9 * 400.0 * asym.airframe.S * CL, rel=1e-14)
