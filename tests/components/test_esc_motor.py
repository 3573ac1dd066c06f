"""ESC + motor block (MODEL.md s.4, Eq. 14-24)."""

import pyomo.environ as pyo
import pytest
from pyomo.dae import ContinuousSet
from pyomo.util.check_units import assert_units_consistent

from emodel.components import EscMotor


def test_no_load_steady_speed(ac, solve):
    # MODEL.md s.4: omega = U_M K_T/(K_T K_V + R_M K_D) at zero load torque
    m = pyo.ConcreteModel()
    m.I_BP = pyo.Var(initialize=5.0, units=pyo.units.A, bounds=(0, 200))
    m.em = EscMotor(esc=ac.esc, motor=ac.motor, U_BP=40.0, I_BP=m.I_BP)
    assert_units_consistent(m)
    m.em.nu.fix(0.5)
    solve(m)
    mo = ac.motor
    assert pyo.value(m.em.U_M) == pytest.approx(20.0, rel=1e-12)  # nu U_BP
    assert pyo.value(m.em.omega) == pytest.approx(20.0 * mo.KT / (mo.KT * mo.KV + mo.R * mo.damping), rel=1e-10)
    assert pyo.value(m.em.I_BP) == pytest.approx(6 * pyo.value(m.em.I_M), rel=1e-12)


def test_power_model_balance_closes(ac, solve):
    # MODEL.md s.4 "power": eta U_BP I_BP = n U_M I_M, here with a 0.05 N m load per motor
    m = pyo.ConcreteModel()
    m.I_BP = pyo.Var(initialize=5.0, units=pyo.units.A, bounds=(0, 200))
    m.em = EscMotor(esc=ac.with_esc_model("power").esc, motor=ac.motor, U_BP=40.0, I_BP=m.I_BP, load_torque=0.05)
    assert_units_consistent(m)
    m.em.nu.fix(0.6)
    solve(m)
    power_in = 0.95 * 40.0 * pyo.value(m.I_BP)
    assert power_in == pytest.approx(6 * pyo.value(m.em.U_M * m.em.I_M), rel=1e-10)
    # the torque balance: K_T I_M - K_D omega = 0.05 N m
    mo = ac.motor
    assert mo.KT * pyo.value(m.em.I_M) - mo.damping * pyo.value(m.em.omega) == pytest.approx(0.05, rel=1e-10)


def test_dynamic_pi_controller_reaches_the_commanded_speed(ac, solve):
    # integral action: at the end of a 5 s step (slowest closed-loop pole about -3.4 1/s), omega = omega_C (no steady error), and the
    # rotor ODE, Eq. 20-21, is at rest there: Q_M = load
    m = pyo.ConcreteModel()
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.I_BP = pyo.Var(m.t, initialize=5.0, units=pyo.units.A, bounds=(0, 200))
    m.em = EscMotor(esc=ac.esc, motor=ac.motor, time=m.t, dynamic=True, time_scale=5.0,
                    U_BP=40.0, I_BP=m.I_BP, load_torque=0.02, load_inertia=ac.ducted_fan.inertia)
    assert_units_consistent(m)
    assert len(m.em.rotor_dynamics) == len(m.t)  # the ODE at every point, t0 included
    pyo.TransformationFactory("dae.finite_difference").apply_to(m, nfe=200, wrt=m.t, scheme="BACKWARD")
    for ode, derivative in ((m.em.rotor_dynamics, m.em.domega_dt),
                            (m.em.speed_error_integration, m.em.dspeed_error_integral_dt)):
        ode[0].deactivate()
        derivative[0].fix(0.0)
    m.em.omega[0].fix(1000.0)
    m.em.speed_error_integral[0].fix(1000.0 * ac.motor.KV / ac.esc.Ki)
    m.em.omega_C.fix(1500.0)
    solve(m)
    end = m.t.last()
    assert pyo.value(m.em.omega[end]) == pytest.approx(1500.0, rel=1e-4)
    assert pyo.value(m.em.Q_M[end]) == pytest.approx(0.02, rel=1e-3)
