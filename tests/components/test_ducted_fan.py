"""Ducted fan block (MODEL.md s.5, Eq. 17-19)."""

import math

import pyomo.environ as pyo
import pytest
from pyomo.util.check_units import assert_units_consistent

from emodel.components import Atmosphere, DuctedFan


def test_fan_point_matches_the_coefficient_model(ac, solve):
    m = pyo.ConcreteModel()
    m.air = Atmosphere(params=ac.environment, h=100.0)
    m.fan = DuctedFan(params=ac.ducted_fan, n_units=6, omega=1400.0, V=20.0, rho=m.air.rho)
    assert_units_consistent(m)
    assert m.fan.J.bounds == (0.0, 2.0)  # J_max: last table point
    solve(m)
    f = ac.ducted_fan
    rho = float(ac.environment.density(100.0))
    n = 1400.0 / (2 * math.pi)
    J = 20.0 / (n * f.diameter)  # Eq. 17
    assert pyo.value(m.fan.J) == pytest.approx(J, rel=1e-12)
    assert pyo.value(m.fan.T) == pytest.approx(6 * f.thrust_coefficient(J) * rho * n**2 * f.diameter**4, rel=1e-12)
    assert pyo.value(m.fan.Q_P) == pytest.approx(f.torque_coefficient(J) * rho * n**2 * f.diameter**5, rel=1e-12)
    # eta_P = J CT/(2 pi CQ) equals thrust power over shaft power, T_P V/(Q_P omega)
    assert pyo.value(m.fan.eta_P) == pytest.approx(pyo.value(m.fan.T_P * 20.0 / (m.fan.Q_P * 1400.0)), rel=1e-12)
