"""Answers that check themselves (issue 9 s.4): each check fires where it must and not where
it must not.  Cases: the power-ESC max_range (steady cruise: smooth, mesh-converged,
Hamiltonian constant) and the loiter with the paper's current ESC (pulse-and-glide chatter)."""
import json

import numpy as np
import pytest

import emodel
from emodel.mission.library import build_mission

AC = emodel.load_aircraft("bwb6")


@pytest.fixture(scope="module")
def steady_cruise():
    ms = build_mission("max_range", AC, NS=10, NP=6, esc_model="power", nfe=60)
    return ms, ms.solve(mesh="auto", check_mesh=True)   # adaptive refinement, then a confirmation


def test_a_smooth_answer_passes_every_check(steady_cruise):
    _, result = steady_cruise
    checks = result.checks
    assert not checks["chattering"]["detected"]
    assert checks["resimulation"]["ok"] and checks["resimulation"]["max_error"] < 1e-2
    # free final time, autonomous, Mayer objective: H is constant (and 0: H(t_f) = -dPhi/dt_f = 0)
    phase = checks["hamiltonian"]["phases"][0]
    assert phase["free_final_time"] and phase["constant"] and phase["relative_spread"] < 1e-2
    mesh = checks["mesh"]
    assert mesh["mode"] == "auto" and mesh["converged"] and mesh["passes"][-1]["max_error"] <= mesh["tol"]
    assert mesh["passes"][-1]["change"] <= mesh["objective_tol"]
    # halving every element of the final mesh moves the range by less than the objective tolerance
    assert mesh["confirmation"]["settled"] and mesh["confirmation"]["change"] < mesh["objective_tol"]
    assert result.warnings() == []
    assert json.loads(result.to_json())["checks"]["mesh"]["converged"] is True
    assert "check       mesh: refined in" in result.report()


def test_costates_of_the_range_and_the_energy(steady_cruise):
    """Closed forms of the costate convention (lambda = dJ/dx(t), J = -range when maximising):
    the distance x enters no other equation, so a jump of x by e moves x(t_f) by e and
    lambda_x = -1 at every point; the energy state E enters nothing at all, lambda_E = 0."""
    _, result = steady_cruise
    costates = result.costates()
    assert np.allclose(costates["lambda_x"], -1.0, atol=1e-8)
    assert np.allclose(costates["lambda_E"], 0.0, atol=1e-6)
    assert len(costates) == result.mission.phases[0].nfe   # the trapezoid's interval midpoints


@pytest.mark.parametrize("scheme, nfe", [("radau", 10), ("backward_euler", 30)])
def test_costates_follow_each_scheme(scheme, nfe):
    """The same closed forms through the differential-form rows (lambda = -nu dc/dx' / w);
    pyomo.dae rounds the collocation points to 6 decimals, hence 1e-4 for Radau."""
    result = build_mission("max_range", AC, NS=10, NP=6, esc_model="power", nfe=nfe, scheme=scheme).solve(mesh="fixed")
    costates = result.costates()
    assert np.allclose(costates["lambda_x"], -1.0, atol=1e-4)


def test_energy_costate_of_a_minimum_energy_mission():
    """climb_cruise_descent minimises E(t_f) - E(0): a jump of E by e anywhere raises J by e."""
    result = build_mission("climb_cruise_descent", AC, NS=10, NP=8, esc_model="power", nfe=10).solve(mesh="fixed")
    costates = result.costates()
    assert set(costates["phase"]) == {"climb", "cruise", "descent"}
    assert np.allclose(costates["lambda_E"], 1.0, atol=1e-8)


def test_the_loiter_chatters_and_the_remedy_removes_it():
    """Current ESC: pulse-and-glide beats steady flight (MODEL.md s.9), so the throttle and
    the cell current pulse from node to node.  A weak smoothing (1 Wh s) only slows the
    pulsing to one cycle per element, which is still pulsing; Radau with 10 Wh s removes it
    (measured: 250.2 Wh against 241.5 Wh chattering)."""
    chattering = build_mission("loiter", AC.without_rate_limits(), NS=10, NP=6).solve(mesh="fixed")
    c = chattering.checks["chattering"]
    assert c["detected"]
    pulsing = {q["quantity"] for q in c["quantities"] if q["phase"] == "loiter"}
    assert {"nu", "I_B"} <= pulsing
    assert "pulse-and-glide" in c["cause"] and any("smooth" in r for r in c["remedies"])
    assert any(w.startswith("chattering:") for w in chattering.warnings())
    assert "warning     chattering" in chattering.report()
    weak = build_mission("loiter", AC.without_rate_limits(), NS=10, NP=6, scheme="radau", nfe=10, smoothing=1.0).solve(mesh="fixed")
    pulses = [q for q in weak.checks["chattering"]["quantities"] if q["quantity"] == "nu" and q["phase"] == "loiter"]
    assert pulses and pulses[0]["pattern"] == "pulsing" and pulses[0]["swings"] >= 6
    smooth = build_mission("loiter", AC.without_rate_limits(), NS=10, NP=6, scheme="radau", nfe=10, smoothing=10.0).solve(mesh="fixed")
    assert smooth.ok and not smooth.checks["chattering"]["detected"]
    # the smoothing costs energy: steady flight is worse than pulse-and-glide here
    assert smooth.summary["objective"] > chattering.summary["objective"]
    assert smooth.summary["smoothing_penalty"] > 0


def test_resimulation_finds_an_unresolved_corner():
    """The current-ESC max_range climbs and glides; at nfe 10 (24 s intervals) the corner
    between climb and glide is not resolved: the re-simulated flight-path angle leaves the
    collocated one (measured 20 % of its scale in one element)."""
    coarse = build_mission("max_range", AC, NS=10, NP=6, nfe=10).solve(mesh="fixed")
    r = coarse.checks["resimulation"]
    assert not r["ok"] and r["max_error"] > 1e-2
    assert any(w.startswith("the mesh does not resolve the dynamics") for w in coarse.warnings())


def test_a_refinement_stopped_short_says_so():
    """max_range at (12, 16) (the integer optimum) from 30 intervals: one refinement pass cannot resolve
    the climb-and-glide corner (the first pass leaves errors of a few per cent of gamma's range), so the
    history says 'NOT converged' with the reason, and the warning says refinement stopped before it
    resolved the dynamics instead of asking to refine."""
    from emodel.mission.refinement import MeshSettings

    result = build_mission("max_range", AC, NS=12, NP=16, nfe=30).solve(mesh=MeshSettings(mode="auto", max_passes=1))
    mesh = result.checks["mesh"]
    assert not mesh["converged"] and len(mesh["passes"]) == 2 and "max_passes" in mesh["reason"]
    assert mesh["passes"][-1]["max_error"] > mesh["tol"]
    warnings = result.warnings()
    assert any(w.startswith("not mesh-converged") and "max_passes" in w for w in warnings)


def test_the_mesh_confirmation_of_a_coarse_fixed_mesh_is_not_settled():
    """On a fixed 30-interval mesh the climb-and-glide range still moves when every element is halved
    (60 -> 14481.6 m, 120 -> 14507.4 m on uniform meshes): the confirmation says so, for this local
    optimum, and the warnings say the answer is not mesh-converged."""
    result = build_mission("max_range", AC, NS=12, NP=16, nfe=30).solve(mesh="fixed", check_mesh=True)
    confirmation = result.checks["mesh"]["confirmation"]
    assert confirmation["settled"] is False and confirmation["change"] > 1e-3
    assert any(w.startswith("not mesh-converged: halving every element") for w in result.warnings())
    assert "for this local optimum" in result.report()


def test_an_earlier_result_reads_its_own_design_after_another_solve():
    """A Result read after the mission was solved at another design (as branch and bound and sweeps
    do) shows its own NS, NP: the pack voltage of its trajectory is its own NS times the cell voltage
    (U_BP = NS U_B, MODEL.md s.6), its checks equal those of a fresh solve of its design, and reading
    it leaves the mission's held design as it was."""
    ms = build_mission("max_range", AC, nfe=10)
    ms.fix_topology(NS=10, NP=6)
    first = ms.solve(mesh="fixed")
    ms.fix_topology(NS=12, NP=16)
    second = ms.solve(mesh="fixed")
    assert first.ok and second.ok
    t = first.trajectory                       # first read after the second solve
    np.testing.assert_allclose(t["U_BP"], 10 * t["U_B"], rtol=1e-12)
    assert (ms.NS.value, ms.NP.value) == (12, 16) and ms.NS.fixed
    fresh = build_mission("max_range", AC, nfe=10)
    fresh.fix_topology(NS=10, NP=6)
    assert first.warnings() == fresh.solve(mesh="fixed").warnings()
    np.testing.assert_allclose(second.trajectory["U_BP"], 12 * second.trajectory["U_B"], rtol=1e-12)


@pytest.mark.parametrize("NS, NP", [(10, 6), (8, 12)])
def test_checks_computed_ahead_are_the_checks_of_the_kept_optimum(monkeypatch, NS, NP):
    """solve(checks_ahead=True) computes the first start's checks in a forked copy while the second
    start runs.  At 10 x 6 the first start's optimum is kept, at 8 x 12 the second's (nfe 60, as the
    solve without a restart shows; the paper's formulation, without bwb6's rate limits, under which
    the first start is kept at 8 x 12 too): either way the Result's checks are those computed here,
    from its own optimum, afterwards; only the first case needs no computation here."""
    from emodel.mission import checks
    from emodel.parallel.processes import can_fork

    paper = AC.without_rate_limits()
    first_only = build_mission("max_range", paper, NS=NS, NP=NP).solve(mesh="fixed", restarts=())
    ms = build_mission("max_range", paper, NS=NS, NP=NP)
    real, calls = checks.run_all, []
    resimulate = checks.CHECKS["resimulation"]
    monkeypatch.setitem(checks.CHECKS, "resimulation", lambda result: calls.append(1) or resimulate(result))
    result = ms.solve(mesh="fixed", checks_ahead=True)
    kept_first = result.summary["objective"] == first_only.summary["objective"]
    assert kept_first == ((NS, NP) == (10, 6))
    ahead = result.checks
    assert len(calls) == (0 if kept_first and can_fork() else 1)
    assert json.dumps(ahead, sort_keys=True) == json.dumps(real(result), sort_keys=True)


def test_the_unresolved_mesh_warning_names_the_remedy_that_applies():
    """The re-simulation's remedy: adaptive refinement where the solve did not refine (a fixed mesh);
    where refinement ran and stopped short, why it stopped and what to change, not 'refine'."""
    from emodel.mission.checks import warnings

    resim = {"ok": False, "max_error": 0.16, "state": "gamma", "phase": "cruise", "t": 150.0, "failed_elements": 0}
    fixed = warnings({"resimulation": resim})
    stopped = warnings({"resimulation": resim, "mesh": {"mode": "auto", "converged": False, "tol": 1e-3,
                                                         "objective_tol": 2e-4, "passes": [],
                                                         "reason": "10 passes (max_passes) did not ..."}})
    assert len(fixed) == 1 and "solve(mesh='auto')" in fixed[0] and "--mesh auto" in fixed[0]
    assert any("adaptive refinement stopped before it resolved it (10 passes (max_passes)" in w for w in stopped)
    assert any(w.startswith("not mesh-converged: 10 passes") for w in stopped)

def test_the_elements_integrated_in_one_call_end_where_each_alone_does():
    """The re-simulation integrates every element in one call of the mapped integrator; the expected end
    states are the same integrator called on each element alone (an independent computation, equal to
    the last bit), and an element IDAS cannot start (a NaN parameter) is None while the others keep
    their values.  The DAE: x' = -k x, 0 = z - x^2 (x(1) = x0 exp(-k))."""
    import casadi as ca

    from emodel.mission.checks import _integrate_elements

    x, z, k = ca.SX.sym("x"), ca.SX.sym("z"), ca.SX.sym("k")
    integrator = ca.integrator("element", "idas", {"x": x, "z": z, "p": k, "ode": -k * x, "alg": z - x ** 2},
                               0.0, 1.0, {"abstol": 1e-10, "reltol": 1e-10, "calc_ic": True})
    X0, Z0, P = np.array([[1.0, 2.0, 0.5]]), np.array([[1.0, 4.0, 0.25]]), np.array([[0.3, 1.0, 2.0]])
    alone = [np.asarray(integrator(x0=X0[:, e], z0=Z0[:, e], p=P[:, e])["xf"]).ravel() for e in range(3)]
    ends = _integrate_elements(integrator, X0, Z0, P)
    assert all(np.array_equal(a, b) for a, b in zip(ends, alone))
    np.testing.assert_allclose(np.concatenate(ends), X0[0] * np.exp(-P[0]), rtol=1e-8)   # the closed form
    P[0, 1] = np.nan
    ends = _integrate_elements(integrator, X0, Z0, P)
    assert ends[1] is None and np.array_equal(ends[0], alone[0]) and np.array_equal(ends[2], alone[2])
