"""Adaptive mesh refinement (issue 19): meshes, remeshing, convergence, and answers that do not depend
on how a mission is cut into phases.

Expected values: the closed forms of the mesh arithmetic; the refined answer against solves of the same
mission on fine uniform meshes (an independent computation: no refinement logic involved); a phase cut
in two identical halves against the whole phase (the continuous problems are the same)."""
import math

import numpy as np
import pytest

import emodel
from emodel import pyo
from emodel.dae import mesh
from emodel.mission import Mission
from emodel.mission.library import build_mission
from emodel.mission.phase import MissionError
from emodel.mission.refinement import MeshSettings

AC = emodel.load_aircraft("bwb6")


# -- the mesh arithmetic ------------------------------------------------------------------------
def test_split_cuts_each_element_in_equal_parts():
    points = np.array([0.0, 0.5, 1.0])
    np.testing.assert_allclose(mesh.split(points, [1, 4]), [0.0, 0.5, 0.625, 0.75, 0.875, 1.0])
    np.testing.assert_allclose(mesh.split(points, [3, 1]), [0.0, 1 / 6, 1 / 3, 0.5, 1.0])
    # never narrower than MIN_WIDTH (pyomo.dae keeps 6 decimals of a point)
    tiny = np.array([0.0, 3e-5, 1.0])
    assert len(mesh.split(tiny, [8, 1])) == 3
    with pytest.raises(ValueError):
        mesh.split(points, [1])


def test_a_phase_discretised_on_given_points_keeps_them_for_every_scheme():
    points = [0.0, 0.1, 0.15, 0.6, 1.0]
    for scheme in ("trapezoidal", "backward_euler", "radau", "legendre"):
        ms = Mission(AC, NS=10, NP=6, mesh="fixed")
        ph = ms.add_phase("cruise", nfe=10, scheme=scheme)
        ph.set_mesh(points)
        ms.discretize()
        np.testing.assert_allclose(ph.mesh_points(), points)
        assert ph.nfe == 4
        # the trapezoid and backward Euler: the points themselves; Radau adds 3 points in each element (its
        # last one the element's end); Legendre 3 interior points and keeps the boundaries
        assert len(ph.tau) == {"trapezoidal": 5, "backward_euler": 5, "radau": 13, "legendre": 17}[scheme]


def test_refinement_is_the_default_unless_the_environment_says_fixed(monkeypatch):
    """emodel's own tests run with EMODEL_MESH=fixed (tests/conftest.py); a user's solve refines."""
    monkeypatch.delenv("EMODEL_MESH", raising=False)
    assert MeshSettings().mode == "auto" and Mission(AC).mesh.adaptive
    monkeypatch.setenv("EMODEL_MESH", "fixed")
    assert MeshSettings().mode == "fixed" and MeshSettings.of("auto").mode == "auto"
    monkeypatch.setenv("EMODEL_MESH", "sometimes")
    with pytest.raises(ValueError, match="EMODEL_MESH must be one of auto, fixed, got 'sometimes'"):
        MeshSettings()


def test_bad_mesh_points_are_refused_in_one_line():
    ms = Mission(AC, NS=10, NP=6)
    ph = ms.add_phase("cruise", nfe=10)
    for bad in ([0.0, 1.0], [0.0, 0.5, 0.4, 1.0], [0.1, 0.5, 1.0], [0.0, 0.5, float("nan"), 1.0]):
        with pytest.raises(MissionError, match="mesh points must increase from 0 to 1"):
            ph.set_mesh(bad)
    with pytest.raises(MissionError, match="mesh mode must be one of auto, fixed"):
        Mission(AC, mesh="sometimes")
    with pytest.raises(ValueError, match=r"mesh tol must be a number in \(0, 1\)"):
        MeshSettings(tol=0.0)


def test_remesh_carries_every_statement_of_the_mission_to_the_new_mesh():
    """Path constraints, holds, rate limits, smoothing and a constraint stated after discretisation are
    all on the remeshed mission, whose values start interpolated from the old one."""
    ms = build_mission("loiter", AC, NS=10, NP=6, nfe=8, scheme="trapezoidal", mesh="fixed", smoothing=2.0)
    ms.phases[1].path("V", upper=30.0)
    ms.phases[0].rate_limit("alpha", per_second=0.05)
    result = ms.solve()
    ms.constrain("late", ms.last.tf >= 10.0)
    points = {"loiter": mesh.split(ms.phases[1].mesh_points(), np.full(8, 2))}   # nfe=8: every phase's
    twin = ms.remesh(points)
    loiter = twin.phases[1]
    assert loiter.nfe == 16 and twin.phases[0].nfe == 8
    assert len(loiter.block.component("path_V")) == 17 and len(loiter.block.component("hold_h")) == 16
    assert {s.name for s in loiter.smoothing} == {"smooth_nu", "smooth_alpha"}
    assert len(twin.phases[0].block.component("rate_limit_alpha")) == 2 * 8
    assert twin.model.component("late") is not None and "late" in twin.constraint_names
    assert pyo.value(twin.model.smoothing_total) > 0
    # interpolated: the end values of the states are the old ones
    for q in ("x", "h", "E"):
        assert pyo.value(twin.last.end(q)) == pytest.approx(pyo.value(ms.last.end(q)), rel=1e-9)
    assert result.ok


# -- convergence --------------------------------------------------------------------------------
def _cruise(nfe, *, halves, scheme="trapezoidal", mesh_mode=None):
    """Level flight over 10 km at least pack energy (the min_capacity task's distance, MODEL.md s.7), as
    one phase or as two phases of 5 km each: the same continuous problem.  The power ESC model: its
    optimum is the steady cruise (MODEL.md s.9), one local optimum; with the paper's current ESC the
    cruise pulses and glides, and one phase and two find different numbers of cycles (measured: 125.03 Wh
    against 124.75 Wh, both meshes converged), which no mesh can settle."""
    ms = Mission(AC, NS=10, NP=6, mesh=mesh_mode, scheme=scheme, esc_model="power")
    phases = [ms.add_phase(f"leg{k}", nfe=nfe) for k in range(2 if halves else 1)]
    ms.start_steady_level(h=100.0, Q_B=0.335)
    for k, ph in enumerate(phases):
        ms.constrain(f"leg{k}_distance", ph.end("x") - ph.start("x") == 10000.0 / len(phases))
        ph.path("h", lower=50.0, upper=400.0)
    ms.end_steady_level(h=100.0)
    ms.minimize(sum(ph.energy_Wh for ph in phases), label="pack energy")
    return ms


@pytest.mark.parametrize("scheme, nfe", [("trapezoidal", 20),
                                         pytest.param("radau", 6, marks=pytest.mark.slow),
                                         pytest.param("backward_euler", 20, marks=pytest.mark.slow),
                                         pytest.param("legendre", 6, marks=pytest.mark.slow)])
def test_two_identical_halves_cost_what_the_whole_phase_costs(scheme, nfe):
    """Issue 19: two identical 5 km trapezoid phases came out 1.2 % cheaper than one 10 km phase on a
    fixed mesh.  After refinement the two agree within 0.05 % (the refinement's objective tolerance is
    0.02 % per pass)."""
    whole = _cruise(2 * nfe, halves=False, scheme=scheme).solve(mesh="auto")
    halves = _cruise(nfe, halves=True, scheme=scheme).solve(mesh="auto")
    assert whole.ok and halves.ok
    assert whole.checks["mesh"]["converged"] and halves.checks["mesh"]["converged"]
    a, b = whole.summary["objective"], halves.summary["objective"]
    assert abs(a - b) / a < 5e-4


def test_a_refined_answer_passes_its_own_checks_and_matches_a_fine_uniform_mesh():
    """The power-ESC maximum range (a steady cruise, MODEL.md s.9) refined from 30 intervals: every check
    passes, and the range equals the one on a uniform mesh of 480 intervals (an independent computation,
    no refinement) to 0.05 %."""
    refined = build_mission("max_range", AC, NS=10, NP=6, esc_model="power", nfe=30).solve(mesh="auto")
    checks = refined.checks
    assert checks["mesh"]["converged"] and checks["resimulation"]["ok"]
    assert checks["hamiltonian"]["ok"] and not checks["chattering"]["detected"]
    assert refined.warnings() == []
    uniform = build_mission("max_range", AC, NS=10, NP=6, esc_model="power", nfe=480).solve(mesh="fixed",
                                                                                              restarts=())
    assert refined.summary["objective"] == pytest.approx(uniform.summary["objective"], rel=5e-4)
    assert sum(p.nodes for p in refined.mission.phases) < 481


def test_refinement_respects_the_interval_budget_and_says_so():
    result = build_mission("max_range", AC, NS=12, NP=16, nfe=30).solve(mesh=MeshSettings(mode="auto", max_intervals=100))
    m = result.checks["mesh"]
    assert not m["converged"] and "budget of 100" in m["reason"]
    assert all(sum(p["intervals"].values()) <= 100 for p in m["passes"])


# -- active limits --------------------------------------------------------------------------------
def test_an_active_final_time_bound_and_an_active_constraint_are_listed():
    """The range on a budget of 0.3 Ah per cell at 10 x 6 (nfe 20): unconstrained it takes 240 s; held to at
    most 200 s (the budget at the 6.7 A cell limit lasts 161 s) the duration bound binds and is listed, and
    so is a mission constraint that the end speed (= the start speed, 24.6 m/s then) be at least 27 m/s."""
    ms = Mission(AC, NS=10, NP=6, mesh="fixed")
    cruise = ms.add_phase("cruise", nfe=20, tf_bounds=(1.0, 200.0))
    ms.start_steady_level(h=100.0, Q_B=0.335)
    ms.end_steady_level(h=100.0)
    ms.constrain("budget", cruise.end("Q_B") - cruise.start("Q_B") == 0.3)
    ms.constrain("speed_cap", cruise.end("V") >= 27.0)
    ms.maximize(cruise.end("x"), label="range")
    result = ms.solve(restarts=())
    assert result.ok
    active = result.active
    assert any(a.startswith("phase duration t_f at its upper bound 200 s") for a in active), active
    assert any(a.startswith("constraint 'speed_cap'") for a in active), active
    h = result.checks["hamiltonian"]["phases"][0]
    assert h["expected_basis"].startswith("t_f on its bound")


def test_a_row_deactivated_by_hand_stays_deactivated_on_the_refined_mesh():
    """A user who deactivates a boundary row of the discretised model (here V(t_f) = V(t0)) gets that
    problem refined, not the one with the row back on (it came back, and the answer changed with no
    word: 204.7 s with V 35 -> 16.5 m/s fixed, 216.9 s with V(t_f) = V(t0) refined).  Source: the same
    mission solved on the starting mesh."""
    def climb():
        ms = Mission(AC, NS=10, NP=10)
        phase = ms.add_phase("climb", nfe=12)
        ms.start_steady_level(h=100.0, Q_B=0.335)
        ms.end_steady_level(h=600.0)
        ms.minimize(phase.tf, label="climb time")
        ms.discretize()
        last = ms.model.boundary[len(ms.model.boundary)]
        assert "V" in str(last.expr)   # the end speed equal to the start's
        last.deactivate()
        return ms

    fixed = climb().solve(mesh="fixed", restarts=())
    refined = climb().solve(mesh="auto", restarts=())
    assert fixed.ok and refined.ok
    for result in (fixed, refined):
        t = result.trajectory
        assert abs(t["V"].iloc[-1] - t["V"].iloc[0]) > 1.0   # free end speed, as deactivated
    assert not refined.mission.model.boundary[len(refined.mission.model.boundary)].active


# -- starts and warm results ------------------------------------------------------------------------
def test_one_point_to_a_millionth_is_one_point():
    """Closed forms of the rule: a relative difference of 5e-7 is one point, 2e-6 is another; an
    absolute difference of 5e-7 near zero is one point (the scale is max(1, |value|)); a value known
    in one vector only is another point."""
    from emodel.mission.mission import _same_point

    a = np.array([1000.0, 0.0, -2.0])
    assert _same_point(a, a * (1 + 5e-7))
    assert not _same_point(a, a * (1 + 2e-6))
    assert _same_point(a, a + np.array([0.0, 5e-7, 0.0]))
    assert not _same_point(a, np.array([1000.0, np.nan, -2.0]))


def test_starts_that_end_at_one_optimum_are_refined_once_with_the_same_answer():
    """max_range at 10 x 6 takes a second (climb-and-glide) start, which ends at the level start's
    optimum; refining both would repeat the same passes.  Source: the same mission refined from its
    first start alone (restarts=()), an independent run: the same objective to the last digit and the
    same final mesh; the report says the start was merged."""
    both = build_mission("max_range", AC, NS=10, NP=6, nfe=30).solve(mesh="auto")
    alone = build_mission("max_range", AC, NS=10, NP=6, nfe=30).solve(mesh="auto", restarts=())
    m = both.checks["mesh"]
    assert m["merged_starts"] == 1 and m["same_point"] == 1e-6
    assert both.summary["objective"] == alone.summary["objective"]
    assert [p.nfe for p in both.mission.phases] == [p.nfe for p in alone.mission.phases]
    assert any("refined once" in line for line in both.report().splitlines())


def test_refining_a_result_whose_model_was_solved_since_starts_from_that_result():
    """refine(result) after the same mission was solved at another design must start from the result's
    own values, not from the model's latest ones.  Source: the same result refined right after its own
    solve (a fresh mission): the same objective."""
    from emodel.mission.refinement import refine

    settings = MeshSettings.of("auto")
    fresh = build_mission("max_range", AC, NS=10, NP=6, esc_model="power", nfe=30)
    expected = refine(fresh.solve(mesh="fixed", restarts=()), settings).summary["objective"]
    ms = build_mission("max_range", AC, NS=10, NP=6, esc_model="power", nfe=30)
    first = ms.solve(mesh="fixed", restarts=())
    ms.fix_topology(NS=11, NP=7)
    ms.solve(mesh="fixed", restarts=())   # the model now holds another design's trajectory
    assert refine(first, settings).summary["objective"] == pytest.approx(expected, rel=1e-9)


def test_the_hamiltonian_check_speaks_on_the_halved_mesh_when_its_first_order_bound_is_all_it_has():
    """max_range on 10 intervals: its Hamiltonian fails on the first-order bound of its variation alone
    (its mean is the expected 0).  With a solve on every element halved on record, the verdict is that
    measurement against the tolerance (the rule of checks.hamiltonian, fed both sides of it), and the
    report and the warning say which number spoke."""
    from emodel.mission import checks

    r = build_mission("max_range", AC, NS=12, NP=16, nfe=10).solve(mesh="fixed", restarts=())
    h = r.check("hamiltonian")
    assert checks.variation_only(h)
    for change, verdict in ((2e-5, True), (0.05, False)):
        r.set_mesh_check({"mode": "fixed", "tol": 1e-3, "objective_tol": 2e-4, "passes": [],
                          "confirmation": {"intervals": 20, "objective": 1.0, "change": change, "settled": None,
                                           "status": "optimal"}})
        r._checks.pop("hamiltonian")
        h = r.check("hamiltonian")
        phase = h["phases"][0]
        assert phase["settled_by_halving"] == {"change": change, "intervals": 20} and phase["constant"] is verdict
        assert h["ok"] is verdict and not checks.variation_only(h)
        text = r.report()
        assert f"every element halved (20 intervals) moved it by {100 * change:.2g} %" in text
        said = " ".join(checks.warnings({**r.checks, "chattering": {"detected": False}}))   # (this mesh chatters too)
        assert ("halving every element moved the objective by 5 %" in said) is (not verdict)
