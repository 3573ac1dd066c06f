"""Steady state, cruise optimum and design method in numpy (MODEL.md s.9-10, issue 3 s.3-4)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from emodel import cruise_optimum, design_topology, load_aircraft, steady_state


@pytest.fixture(scope="module")
def ac():
    return load_aircraft("bwb6")


@pytest.mark.parametrize("V", [14.0, 20.0, 30.0])
def test_level_flight_balances_forces(ac, V):
    # MODEL.md s.1 with dV/dt = dgamma/dt = 0, gamma = 0: T cos(a+phi) = D, T sin(a+phi) + L = W
    ac = replace(ac, airframe=replace(ac.airframe, mount_angle_deg=2.0))  # phi != 0 exercises both
    s = steady_state(ac, NS=10, NP=6, h=100.0, V=V)
    phi = math.radians(2.0)
    assert s.thrust * math.cos(s.alpha + phi) == pytest.approx(s.D, rel=1e-8)
    assert s.thrust * math.sin(s.alpha + phi) + s.L == pytest.approx(s.weight, rel=1e-8)
    assert s.weight == pytest.approx((20.0 + 60 * 0.0485) * 9.80665, rel=1e-14)  # m_A + NS NP m_C


def test_static_chain_equations_hold(ac):
    # each equation of MODEL.md s.4-5 evaluated on the returned numbers
    s = steady_state(ac, NS=10, NP=6, h=100.0, V=20.0, Q_B=0.335)
    fan, motor, cell = ac.ducted_fan, ac.motor, ac.cell
    D = fan.diameter
    assert s.J == pytest.approx(s.V / (s.n * D), rel=1e-12)
    assert s.thrust == pytest.approx(6 * s.CT * s.rho * s.n**2 * D**4, rel=1e-10)
    assert motor.KT * s.I_M - motor.damping * s.omega == pytest.approx(s.CQ * s.rho * s.n**2 * D**5, rel=1e-12)
    assert s.U_M == pytest.approx(motor.KV * s.omega + motor.R * s.I_M, rel=1e-14)
    assert s.I_BP == pytest.approx(6 * s.I_M, rel=1e-14)                # "current" ESC model
    assert s.U_B == pytest.approx(float(cell.voltage(0.335, s.I_B)), rel=1e-14)
    assert s.nu == pytest.approx(s.U_M / (10 * s.U_B), rel=1e-14)
    assert s.eta_P == pytest.approx(s.J * s.CT / (2 * math.pi * s.CQ), rel=1e-14)
    assert s.feasible and s.violations == ""


def test_power_esc_model_power_balance_closes(ac):
    # MODEL.md s.4, "power": eta U_BP I_BP = n U_M I_M
    s = steady_state(ac, NS=10, NP=6, h=100.0, V=20.0, Q_B=0.335, esc_model="power")
    assert ac.esc.efficiency * s.U_BP * s.I_BP == pytest.approx(6 * s.U_M * s.I_M, rel=1e-12)
    assert s.U_B == pytest.approx(float(ac.cell.voltage(0.335, s.I_B)), rel=1e-14)
    assert s.I_B < steady_state(ac, NS=10, NP=6, h=100.0, V=20.0, Q_B=0.335).I_B


def test_infeasible_points_say_which_limit(ac):
    s = steady_state(ac, NS=4, NP=2, h=100.0, V=30.0)
    assert not s.feasible
    # independent numbers: nu = U_M/(NS U_B), I_B = n I_M / NP from the same Series
    assert f"duty cycle would need {s.U_M / (4 * s.U_B):.2f} (> 1)" in s.violations
    assert f"cell current (maximum continuous discharge): {6 * s.I_M / 2:.2f} A exceeds the limit 6.7 A" in s.violations
    fast = steady_state(ac, NS=10, NP=6, h=100.0, V=40.0)
    assert "airspeed: 40 m/s exceeds the limit 35 m/s" in fast.violations


def test_ideal_cruise_optimum_is_the_closed_form(ac):
    # MODEL.md s.9: constant U_B and efficiencies -> CL* = sqrt(CD0/k) = sqrt(0.022/0.045)
    ideal_cell = replace(ac, cell=replace(ac.cell, R_internal=0.0))
    c = cruise_optimum(ideal_cell, NS=10, NP=6, h=100.0, Q_B=0.335, capacity=0.3015, ideal=True)
    assert c.feasible
    assert c.CL == pytest.approx(math.sqrt(0.022 / 0.045), rel=1e-6)
    assert c.CL_ideal == pytest.approx(math.sqrt(0.022 / 0.045), rel=1e-15)
    assert c.V == pytest.approx(c.V_ideal, rel=1e-6)


def test_cruise_optimum_range_matches_an_independent_quadrature(ac):
    c = cruise_optimum(ac, NS=10, NP=6, h=100.0, Q_B=0.335, capacity=0.3015)
    assert c.feasible

    def trapezoid_range(V, points=801):
        # independent computation: trapezoid rule over steady_state() points
        Q = np.linspace(0.335, 0.335 + 0.3015, points)
        inverse = np.array([1.0 / steady_state(ac, NS=10, NP=6, h=100.0, V=V, Q_B=q).I_B for q in Q])
        return 3600.0 * V * np.sum(0.5 * (inverse[1:] + inverse[:-1]) * np.diff(Q))

    assert c.range == pytest.approx(trapezoid_range(c.V), rel=1e-6)
    for V in (c.V - 0.5, c.V + 0.5):  # the optimum: neighbours fly less far
        assert trapezoid_range(V, 41) < c.range
    assert c.I_B == pytest.approx(0.3015 * 3600.0 / c.endurance, rel=1e-12)
    assert c.range == pytest.approx(c.V * c.endurance, rel=1e-12)


def test_cruise_optimum_reports_an_infeasible_pack(ac):
    c = cruise_optimum(ac, NS=3, NP=2, h=100.0, Q_B=0.335, capacity=0.3015)
    assert not c.feasible and math.isnan(c.range)
    assert "duty cycle would need" in c.violations


def test_design_topology_sizes_current_and_voltage_with_margin(ac):
    d = design_topology(ac, "max_range", margin=0.1)
    assert d.converged
    # the sizing rules of MODEL.md s.10 re-evaluated at the returned speed (independent numbers:
    # steady_state at the continuous design, end of the capacity budget)
    s = steady_state(ac, NS=d.NS, NP=d.NP, h=100.0, V=d.V, Q_B=d.Q_B + d.capacity)
    assert d.NP == pytest.approx(6 * s.I_M / (0.9 * 6.7), rel=1e-7)
    assert d.NS == pytest.approx(1.1 * s.U_M / float(ac.cell.voltage(d.Q_B + d.capacity, 0.9 * 6.7)), rel=1e-7)
    assert (d.NS_int, d.NP_int) == (math.ceil(d.NS), math.ceil(d.NP))
    assert d.steady_feasible
    # its speed is the steady range optimum of the continuous design
    c = cruise_optimum(ac, NS=d.NS, NP=d.NP, h=100.0, Q_B=d.Q_B, capacity=d.capacity)
    assert d.V == pytest.approx(c.V, rel=1e-6)


# -- closed forms of the idealised chain, the limits of the envelope, the design iteration ---------


def _integral_of_open_circuit_voltage(cell, Q_B, capacity, points=20001):
    """The integral of a(Q) dQ over [Q_B, Q_B + capacity], a the cell's open-circuit voltage
    (params.Cell.voltage_affine), by the trapezoid rule on a fine grid (independent quadrature)."""
    Q = np.linspace(Q_B, Q_B + capacity, points)
    a, _ = cell.voltage_affine(Q)
    return float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(Q)))


def test_ideal_cruise_range_is_the_closed_form(ac):
    """Idealised chain (MODEL.md s.9): I_B = D V/(NS NP a(Q)), so the range is
    3600 NS NP (integral of a dQ) / D, largest at the least drag D* = 2 W sqrt(CD0 k), at CL*."""
    NS, NP, Q_B, capacity = 10, 6, 0.335, 0.6
    c = cruise_optimum(ac, NS=NS, NP=NP, h=100.0, Q_B=Q_B, capacity=capacity, ideal=True)
    weight = (20.0 + NS * NP * 0.0485) * 9.80665
    drag = 2 * weight * math.sqrt(0.022 * 0.045)
    integral = _integral_of_open_circuit_voltage(ac.cell, Q_B, capacity)
    assert c.range == pytest.approx(3600 * NS * NP * integral / drag, rel=1e-7)
    assert c.endurance == pytest.approx(c.range / c.V, rel=1e-12)
    assert c.I_B == pytest.approx(capacity * 3600 / c.endurance, rel=1e-12)
    assert c.alpha == pytest.approx((math.sqrt(0.022 / 0.045) - 0.05) / 4.3, rel=1e-6)
    assert (c.NS, c.NP, c.h, c.Q_B, c.capacity) == (10.0, 6.0, 100.0, 0.335, 0.6)
    assert c.feasible and c.violations == ""


@pytest.mark.parametrize("bound, CL", [
    # the angle-of-attack limit binds: the optimum moves to the speed where alpha sits on it
    ({"alpha_max_deg": 8.0}, 0.05 + 4.3 * math.radians(8.0)),      # CL* = 0.699 needs 8.6 deg
    ({"alpha_min_deg": 10.0}, 0.05 + 4.3 * math.radians(10.0)),    # at least 0.80 > CL*
])
def test_ideal_cruise_on_the_angle_of_attack_limit(ac, bound, CL):
    """Range ~ 1/D(V) in the idealised chain; with CL* outside the allowed alpha the best speed is
    the one whose lift coefficient is on the limit, V = sqrt(2 W / (rho S CL))."""
    limited = replace(ac, airframe=replace(ac.airframe, **bound))
    c = cruise_optimum(limited, NS=10, NP=6, h=100.0, Q_B=0.335, capacity=0.3, ideal=True)
    weight = (20.0 + 60 * 0.0485) * 9.80665
    rho = float(ac.environment.density(100.0))
    assert c.feasible
    assert c.CL == pytest.approx(CL, rel=1e-6)
    assert c.V == pytest.approx(math.sqrt(2 * weight / (rho * 1.6 * CL)), rel=1e-6)


def test_ideal_cruise_with_no_speed_in_the_envelope(ac):
    """alpha <= 1 deg gives CL <= 0.125, below the 0.19 that level flight needs at V_max = 35 m/s."""
    limited = replace(ac, airframe=replace(ac.airframe, alpha_max_deg=1.0))
    c = cruise_optimum(limited, NS=10, NP=6, h=100.0, Q_B=0.335, capacity=0.3, ideal=True)
    assert not c.feasible and math.isnan(c.V) and math.isnan(c.range)
    assert c.violations == ("no feasible cruise speed; e.g. at 12.0 m/s: "
                            "no speed in the envelope keeps alpha within its bounds")


def test_power_cruise_optimum_matches_an_independent_quadrature(ac):
    c = cruise_optimum(ac, NS=10, NP=6, h=100.0, Q_B=0.335, capacity=0.3015, esc_model="power")
    current = cruise_optimum(ac, NS=10, NP=6, h=100.0, Q_B=0.335, capacity=0.3015)
    Q = np.linspace(0.335, 0.335 + 0.3015, 401)
    inverse = np.array([1 / steady_state(ac, NS=10, NP=6, h=100.0, V=c.V, Q_B=q, esc_model="power").I_B for q in Q])
    assert c.range == pytest.approx(3600 * c.V * np.sum(0.5 * (inverse[1:] + inverse[:-1]) * np.diff(Q)), rel=1e-6)
    assert c.range > current.range    # the ideal converter passes the voltage on: less current


def test_steady_messages_for_a_chain_that_cannot_close(ac):
    starved = replace(ac, cell=replace(ac.cell, R_internal=0.9))
    p = steady_state(starved, NS=3, NP=1, h=100.0, V=30.0, esc_model="power")
    assert not p.feasible and math.isnan(p.I_B)
    assert f"the pack cannot deliver {p.power_motor:.1f} W to the motors (power ESC model: no cell current " \
           f"solves eta U_BP I_BP = n U_M I_M)" in p.violations
    with pytest.raises(ValueError, match=r"^esc\.model: unknown ESC model 'ideal'; the ESC models are current, power$"):
        steady_state(ac, NS=10, NP=6, h=100.0, V=20.0, esc_model="ideal")


def test_design_topology_reports_its_inputs_and_the_steady_state_of_its_design(ac):
    d = design_topology(ac)
    assert d.mission == "max_range"
    assert (d.h, d.Q_B, d.margin) == (100.0, 0.335, 0.1)
    assert d.capacity == pytest.approx(0.1 * (3.35 - 0.335), rel=1e-15)
    assert 1 < d.iterations < 50 and d.converged
    s = steady_state(ac, NS=d.NS_int, NP=d.NP_int, h=100.0, V=d.V, Q_B=0.335 + d.capacity)
    for key in ("U_B", "I_B", "nu", "alpha", "power_battery"):
        assert d[f"steady_{key}"] == pytest.approx(s[key], rel=1e-12), key
    assert design_topology(ac, margin=0.1).NS == d.NS      # the default margin is 0.1


def test_design_topology_in_the_power_model(ac):
    d = design_topology(ac, esc_model="power")
    c = cruise_optimum(ac, NS=d.NS, NP=d.NP, h=100.0, Q_B=d.Q_B, capacity=d.capacity, esc_model="power")
    assert d.V == pytest.approx(c.V, rel=1e-6)
    s = steady_state(ac, NS=d.NS_int, NP=d.NP_int, h=100.0, V=d.V, Q_B=d.Q_B + d.capacity, esc_model="power")
    assert d.steady_esc_model == "power" and d.steady_I_B == pytest.approx(s.I_B, rel=1e-12)


def test_one_design_iteration_by_hand(ac):
    """From the box's smallest pack (2 x 1: infeasible, so the speed of CL*): NP = n I_M/(0.9 I_max),
    NS = 1.1 U_M/U_B(Q_end, 0.9 I_max), with I_M, U_M of the steady chain there (MODEL.md s.10)."""
    d = design_topology(ac, max_iterations=1)
    assert d.iterations == 1 and not d.converged
    V = cruise_optimum(ac, NS=2, NP=1, h=100.0, Q_B=0.335, capacity=d.capacity).V_ideal
    s = steady_state(ac, NS=2, NP=1, h=100.0, V=V, Q_B=0.335 + d.capacity)
    assert d.V == pytest.approx(V, rel=1e-12)
    assert d.NP == pytest.approx(6 * s.I_M / (0.9 * 6.7), rel=1e-12)
    assert d.NS == pytest.approx(1.1 * s.U_M / float(ac.cell.voltage(0.335 + d.capacity, 0.9 * 6.7)), rel=1e-12)


@pytest.mark.parametrize("box, NS_int, NP_int", [
    ({"NP_min": 12}, None, 12),          # the cells would carry the current with fewer: held at the box
    ({"NS_min": 15}, 15, None),
    ({"NP_max": 3}, None, 3),
    ({"NS_max": 5}, 5, None),
])
def test_design_topology_stays_in_the_design_box(ac, box, NS_int, NP_int):
    boxed = replace(ac, design=replace(ac.design, **box))
    d = design_topology(boxed, max_iterations=4)     # held there from the first iteration on
    if NS_int is not None:
        assert (d.NS, d.NS_int) == (float(NS_int), NS_int)
    if NP_int is not None:
        assert (d.NP, d.NP_int) == (float(NP_int), NP_int)


def test_design_topology_defaults_of_a_bare_mission_table(ac):
    """A table with no keys: start at h = 0 with a full cell and spend 10 % of Q_max."""
    bare = replace(ac, missions={"plain": {}})
    d = design_topology(bare, "plain", max_iterations=1)
    assert (d.h, d.Q_B) == (0.0, 0.0) and d.capacity == pytest.approx(0.335, rel=1e-15)
    with pytest.raises(KeyError, match=r"mission 'climb' not in the aircraft file; it has: plain"):
        design_topology(bare, "climb")
    with pytest.raises(KeyError, match=r"it has: none"):
        design_topology(replace(ac, missions={}), "max_range")
