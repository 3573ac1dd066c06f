"""Airframe block (MODEL.md s.1, Eq. 1-4)."""

import math

import pyomo.environ as pyo
import pytest
from pyomo.dae import ContinuousSet
from pyomo.util.check_units import assert_units_consistent

from emodel.components import Airframe


def test_bounds_from_the_file_in_radians(ac):
    m = pyo.ConcreteModel()
    m.af = Airframe(params=ac.airframe, env=ac.environment)
    assert m.af.alpha.bounds == pytest.approx((math.radians(-5.0), math.radians(12.0)))
    assert m.af.gamma.bounds == pytest.approx((math.radians(-15.0), math.radians(15.0)))
    assert m.af.V.bounds == (12.0, 35.0) and m.af.h.lb == 0.0


def test_steady_glide_angle_is_the_lift_to_drag_ratio(ac, solve):
    # unpowered steady glide: tan(-gamma) = D/L (closed form from Eq. 1-2 with T = 0)
    m = pyo.ConcreteModel()
    m.af = Airframe(params=ac.airframe, env=ac.environment, mass=22.91 * pyo.units.kg)
    assert_units_consistent(m)
    m.af.V.fix(20.0)
    m.af.h.fix(100.0)
    solve(m)
    assert math.tan(-pyo.value(m.af.gamma)) == pytest.approx(pyo.value(m.af.D / m.af.L), rel=1e-10)
    assert pyo.value(m.af.L) == pytest.approx(22.91 * 9.80665 * math.cos(pyo.value(m.af.gamma)), rel=1e-10)


def test_dynamic_level_flight_at_trim_stays_level(ac, solve):
    # with thrust equal to the level-flight trim thrust (numpy steady state, MODEL.md s.9),
    # the point-mass ODEs keep V, gamma, h constant and x = V t
    from emodel import steady_state
    s = steady_state(ac, NS=10, NP=6, h=100.0, V=20.0)
    m = pyo.ConcreteModel()
    m.t = ContinuousSet(bounds=(0.0, 1.0))
    m.af = Airframe(params=ac.airframe, env=ac.environment, time=m.t, time_scale=60.0,
                    mass=s.mass * pyo.units.kg, thrust=s.thrust)
    assert_units_consistent(m)
    assert len(m.af.horizontal_motion) == len(m.t)
    pyo.TransformationFactory("dae.finite_difference").apply_to(m, nfe=20, wrt=m.t, scheme="BACKWARD")
    for ode in ("axial_motion", "normal_motion", "horizontal_motion", "vertical_motion"):
        getattr(m.af, ode)[0].deactivate()
    for state, value in (("V", 20.0), ("gamma", 0.0), ("x", 0.0), ("h", 100.0)):
        getattr(m.af, state)[0].fix(value)
        getattr(m.af, f"d{state}_dt")[0].fix(0.0)
    m.af.alpha.fix(s.alpha)
    solve(m)
    end = m.t.last()
    assert pyo.value(m.af.V[end]) == pytest.approx(20.0, rel=1e-9)
    assert pyo.value(m.af.h[end]) == pytest.approx(100.0, rel=1e-9)
    assert pyo.value(m.af.x[end]) == pytest.approx(20.0 * 60.0, rel=1e-9)
