"""Composed system: Airframe + Propulsion against the numpy steady state (MODEL.md s.9),
units, scaling and initial values on every Var, shared design variables."""

import pyomo.environ as pyo
import pytest
from pyomo.dae import ContinuousSet, DerivativeVar
from pyomo.util.check_units import assert_units_consistent

from emodel import steady_state
from emodel.components import Airframe, Propulsion

units = pyo.units


def _static_point(ac, esc_model):
    m = pyo.ConcreteModel()
    m.airframe = Airframe(params=ac.airframe, env=ac.environment)
    m.propulsion = Propulsion(aircraft=ac.with_esc_model(esc_model), V=m.airframe.V, rho=m.airframe.rho)
    m.airframe.connect("thrust", m.propulsion.thrust)
    m.airframe.connect("mass", ac.airframe.mass * units.kg + m.propulsion.cell_mass)
    return m


@pytest.mark.parametrize("aircraft", ["ac", "asym"])
@pytest.mark.parametrize("esc_model", ["current", "power"])
@pytest.mark.parametrize("NS, NP, V, Q_B", [(10, 6, 20.0, 0.335), (8, 8, 26.0, 1.0), (14, 10, 19.0, 0.0)])
def test_static_blocks_match_the_numpy_steady_state(request, solve, aircraft, esc_model, NS, NP, V, Q_B):
    # independent computation: emodel.steady.steady_state solves the same chain sequentially in numpy;
    # on bwb6 and on the parameter set whose symmetric constants differ (conftest.asym: KT != KV, phi != 0)
    ac = request.getfixturevalue(aircraft)
    m = _static_point(ac, esc_model)
    assert_units_consistent(m)
    m.propulsion.NS.fix(NS)
    m.propulsion.NP.fix(NP)
    m.airframe.V.fix(V)
    m.airframe.h.fix(100.0)
    m.airframe.gamma.fix(0.0)
    m.propulsion.cell.Q_B.fix(Q_B)
    solve(m)
    s = steady_state(ac, NS=NS, NP=NP, h=100.0, V=V, Q_B=Q_B, esc_model=esc_model)
    assert s.feasible, s.violations
    p = m.propulsion
    solved = {"alpha": m.airframe.alpha, "CL": m.airframe.CL, "thrust": p.thrust, "J": p.fan.J,
              "omega": p.esc_motor.omega, "I_M": p.esc_motor.I_M, "U_M": p.esc_motor.U_M,
              "nu": p.esc_motor.nu, "I_B": p.cell.I_B, "U_B": p.cell.U_B, "U_BP": p.pack.U_BP,
              "I_BP": p.pack.I_BP, "power_battery": p.power_battery, "eta_P": p.fan.eta_P}
    for key, component in solved.items():
        assert pyo.value(component) == pytest.approx(s[key], rel=1e-6), key


def test_dynamic_system_units_scaling_and_initial_values(ac):
    m = pyo.ConcreteModel()
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.tf = pyo.Var(initialize=600.0, units=units.s, bounds=(1.0, 1e4))
    m.NS = pyo.Var(initialize=10, bounds=(2, 16), domain=pyo.Integers)
    m.NP = pyo.Var(initialize=6, bounds=(1, 16))
    m.airframe = Airframe(params=ac.airframe, env=ac.environment, time=m.t, time_scale=m.tf,
                          mass=ac.airframe.mass * units.kg + m.NS * m.NP * ac.cell.mass * units.kg)
    m.propulsion = Propulsion(aircraft=ac, time=m.t, dynamic=True, time_scale=m.tf, NS=m.NS, NP=m.NP,
                              V=m.airframe.V, rho=m.airframe.rho)
    m.airframe.connect("thrust", m.propulsion.thrust)
    assert_units_consistent(m)
    for block in (m.airframe, m.propulsion, m.propulsion.cell, m.propulsion.pack,
                  m.propulsion.esc_motor, m.propulsion.fan, m.airframe.atmosphere):
        assert_units_consistent(block)
    # shared design variables: the pack's NS is the model's
    assert m.propulsion.NS[None] is m.NS
    assert pyo.value(m.propulsion.cell_mass) == pytest.approx(60 * 0.0485)
    # every Var: a scaling factor in its block's suffix, bounds, a value; ODEs at every point
    intentional_zero = {"gamma", "x", "dgamma_dt", "E"}  # level start, origin, nothing drawn yet
    unbounded = {"E"}   # emodel/components/pack.py says why (IPOPT's bound push beside E(t0) = 0)
    for var in m.component_objects(pyo.Var, descend_into=True):
        if var.parent_block() is m or var.is_reference():
            continue
        suffix = var.parent_block().scaling_factor
        assert var in suffix, var.name
        for data in var.values():
            assert data.value is not None, data.name
            if not isinstance(var, DerivativeVar):
                assert data.lb is not None or var.local_name in unbounded, data.name
                if var.local_name not in intentional_zero:
                    assert data.value != 0, data.name
    for ode in ("capacity_consumption", "current_filter"):
        assert len(getattr(m.propulsion.cell, ode)) == len(m.t)


def test_pack_topology_can_be_fixed_relaxed_or_integer(ac):
    m = pyo.ConcreteModel()
    m.propulsion = Propulsion(aircraft=ac, integer=True, V=20.0, rho=1.2)
    pack = m.propulsion.pack
    assert pack.NS.domain is pyo.Integers and pack.NS.bounds == (2, 16) and pack.NP.bounds == (1, 16)
    pack.NS.fix(10)
    assert pack.NS.fixed
    m2 = pyo.ConcreteModel()
    m2.propulsion = Propulsion(aircraft=ac, V=20.0, rho=1.2)
    assert m2.propulsion.pack.NP.domain is pyo.Reals


def test_unit_mismatch_names_the_port(ac):
    m = pyo.ConcreteModel()
    m.NS = pyo.Var(initialize=10)
    with pytest.raises(ValueError, match=r"airframe\.mass: the source is in dimensionless, expected kilogram"):
        m.airframe = Airframe(params=ac.airframe, env=ac.environment, mass=20.0 + m.NS)


def test_initialize_from_the_steady_state_starts_at_the_solution(ac):
    # the numpy steady state (MODEL.md s.9) is a solution of the block equations
    m = _static_point(ac, "current")
    s = steady_state(ac, NS=10, NP=6, h=100.0, V=20.0, Q_B=0.335)
    m.airframe.initialize_from(s)
    m.propulsion.initialize_from(s)
    assert pyo.value(m.propulsion.pack.NS) == 10 and pyo.value(m.propulsion.cell.Q_B) == 0.335
    for constraint in m.component_data_objects(pyo.Constraint, active=True):
        assert abs(pyo.value(constraint.body) - pyo.value(constraint.upper)) < 1e-9, constraint.name
