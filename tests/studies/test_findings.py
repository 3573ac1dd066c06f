"""The paper's qualitative findings (MODEL.md s.11) on sweep data, default ("current") ESC model.

Reduced grid NS 2..16 step 2 x NP 1..16 step 3 at nfe = 30, each sweep run once per module.
The measures (elasticity, voltage boundary, optimum per NP) are emodel.studies.findings',
which scripts/reproduce_paper.py reports on the full grid; the boundary is computed independently of
any trajectory solve, from emodel.steady_state.
"""
import numpy as np
import pytest

import emodel
from emodel.studies import findings as paper
from emodel.studies.mission_sweep import mission_sweep


NS_GRID, NP_GRID, NFE = range(2, 17, 2), range(1, 17, 3), 30
AC = emodel.load_aircraft("bwb6").without_rate_limits()   # the paper's formulation (MODEL.md s.6)
TASK = AC.missions["max_range"]
H0, Q0 = TASK["h0"], TASK["initial_consumed"]


def _sweep(mission):
    df = mission_sweep(mission, AC, ns=NS_GRID, np_=NP_GRID, nfe=NFE, jobs=2, progress=False)
    return df.sort_values(["NS", "NP"]).reset_index(drop=True)


@pytest.fixture(scope="module")
def task1():
    return _sweep("max_range")


@pytest.fixture(scope="module")
def task2():
    df = _sweep("min_capacity")
    return df.assign(used=df["Q_B_f [Ah]"] - Q0)


@pytest.fixture(scope="module")
def steady():
    """Fig. 10: steady cruise range on every NS (the boundary needs unit NS steps)."""
    return paper.steady_range_surface(AC.with_esc_model("current"), ns=range(2, 17), np_=NP_GRID)


@pytest.fixture(scope="module")
def boundary():
    """{NP: smallest NS with a feasible steady level flight at h0, Q_B0} over NS = 2..16."""
    return {NP: paper.voltage_boundary(AC, NP, h=H0, Q_B=Q0) for NP in NP_GRID}


def test_infeasible_at_low_NS_is_the_motor_voltage(task1, boundary):
    for NP in NP_GRID[1:]:
        # NP >= 4 carries the current; the steady chain then needs 5-6 cells for the motor
        # voltage (its back-EMF at the level-flight fan speed, KV = 0.0145 V s/rad).
        assert boundary[NP] in (5, 6), NP
        below = task1[(task1.NP == NP) & (task1.NS < boundary[NP])]
        assert len(below) >= 2
        assert below.status.str.startswith("screened").all()
        assert below.status.str.contains("motor voltage short").all()
        assert (task1[(task1.NP == NP) & (task1.NS >= boundary[NP])].status == "optimal").all()


def test_infeasible_at_low_NS_NP_is_the_cell_current(task1, boundary):
    """Packs of few cells fail on the cell current.  With the paper's ESC (pack current =
    sum of the motor currents) the cell carries n I_M / NP whatever NS is, so the current
    boundary is the line NP = 1 of this grid (NP = 2-3 on the full grid), not a hyperbola
    NS NP = const: the infeasible low-NS-NP corner is the union of the two boundaries."""
    assert boundary[1] is None  # NP = 1 never flies level, at any NS
    single = task1[task1.NP == 1]
    assert single.status.str.contains("cell current").all()
    flying = paper.feasible(task1)
    assert (flying.NS * flying.NP).min() == 24          # (6, 4): the smallest pack that flies
    assert ((task1.NS * task1.NP < 24) & (task1.status == "optimal")).sum() == 0
    # Doubling NS at the same flight point: with the 'current' ESC the cell current grows by
    # the mass alone (+13 % mass -> +9 % current), with the 'power' ESC it nearly halves.
    def ratio(esc):
        I_B = [emodel.steady_state(AC, NS=NS, NP=8, h=H0, V=20.0, Q_B=Q0, esc_model=esc).I_B for NS in (8, 16)]
        return I_B[1] / I_B[0]

    assert 1.0 < ratio("current") < 1.15
    assert 0.5 < ratio("power") < 0.6


def test_range_and_capacity_use_more_sensitive_to_NP_than_to_NS(task1, task2, steady):
    """Elasticity = mean |d ln z / d ln NS| (or NP) over neighbouring feasible points.
    Measured on this grid: task 1 range 0.15 (NS) vs 1.02 (NP); task 2 capacity used 0.15 vs
    1.02; steady range 0.10 vs 0.92.  Range ~ NP (the budget is per cell, the current per
    cell ~ 1/NP); NS only adds mass, or climb power (task 1)."""
    for df, column in ((task1, "x_f [m]"), (task2, "used"), (steady, "objective")):
        e_NS, e_NP = paper.elasticity(df, column, "NS"), paper.elasticity(df, column, "NP")
        assert 0.7 < e_NP < 1.3, column
        assert e_NP > 3.0 * e_NS, column


def test_steady_range_optimal_NS_on_the_voltage_boundary(steady, boundary):
    """Fig. 10: for each NP the steady range-optimal NS is the boundary or one above it, and
    every further series cell only costs range (mass).  One above where the boundary pack
    flies level only slower than the range-optimal speed (NS = 5, NP = 7-13: the motor
    voltage caps the speed), so the optimum is the first NS that does not limit the speed."""
    optimum = paper.argbest_per_np(steady, "objective", "max")
    for NP in NP_GRID[1:]:
        assert optimum[NP] - boundary[NP] in (0, 1), NP
        line = steady[steady.NP == NP].set_index("NS").objective
        above = line[line.index >= optimum[NP]].to_numpy(float)
        assert np.all(np.diff(above) < 0), NP


def test_trajectory_range_optimal_NS_leaves_the_boundary_as_NP_grows(task1, boundary):
    """Not the paper's finding, and measured so: task 1's optimal trajectory climbs at full
    throttle and glides back (the 'current' ESC wastes the voltage it does not pass on at
    part throttle, MODEL.md s.9), and more series cells give more climb power, which pays
    once NP carries the current.  NS*(NP) on this grid: 6, 8, 10, 10, 12 for NP = 4..16."""
    optimum = paper.argbest_per_np(task1, "x_f [m]", "max")
    ns_star = [optimum[NP] for NP in NP_GRID[1:]]
    assert ns_star[0] == boundary[NP_GRID[1]]          # NP = 4: on the boundary
    assert all(b >= a for a, b in zip(ns_star, ns_star[1:]))
    assert ns_star[-1] >= boundary[NP_GRID[-1]] + 4    # NP = 16: far above it
