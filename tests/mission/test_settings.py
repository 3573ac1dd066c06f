"""The two value objects a problem carries (issue 20): its solver settings (emodel.solver.SolverSettings:
the backend and the IPOPT options) and the transcription a study asks of its missions
(emodel.mission.Transcription: the starting mesh, the scheme, the refinement).  Each is validated
where it is made, travels whole (to a remeshed twin, a campaign's missions, a sweep's workers) and
says what it is."""
from __future__ import annotations

import pickle

import pytest

import emodel
from emodel.mission.phase import MissionError
from emodel.mission.transcription import Transcription, copy_phases, phases
from emodel.solver.backends import BACKENDS, DEFAULT_BACKEND
from emodel.solver.settings import SolverSettings

AC = emodel.load_aircraft("bwb6")


# -- SolverSettings ---------------------------------------------------------------------------------------
def test_an_unknown_backend_is_refused_naming_the_known_ones():
    with pytest.raises(ValueError, match="backend must be one of casadi, cyipopt, ipopt, got 'ipot'"):
        SolverSettings("ipot")
    assert set(BACKENDS) == {"casadi", "cyipopt", "ipopt"}   # the message above lists exactly these


@pytest.mark.parametrize("options, message", [
    ({"tol": float("nan")}, "IPOPT option 'tol' must be finite"),
    ({"print_level": True}, "IPOPT option 'print_level' must be a string or a number"),
    ({3: 1}, "IPOPT option names are strings"),
    (["tol"], "IPOPT options must be a mapping"),
])
def test_bad_ipopt_options_are_refused_where_the_settings_are_made(options, message):
    with pytest.raises(ValueError, match=message):
        SolverSettings(options=options)


def test_options_are_laid_over_in_order_and_the_settings_stay_unchanged():
    base = SolverSettings.of("cyipopt", options={"tol": 1e-6, "max_iter": 50})
    over = base.over(options={"max_iter": 80})
    assert over.backend == "cyipopt" and dict(over.options) == {"tol": 1e-6, "max_iter": 80}
    assert dict(base.options) == {"tol": 1e-6, "max_iter": 50}      # a value: over() makes a new one
    assert base.over() is base
    # the layers of one run, from below: the problem's defaults, what the solve needs, the settings' own
    assert over.ipopt_options({"tol": 1e-8, "mu_strategy": "adaptive"}, {"mu_init": 1e-4}) == {
        "tol": 1e-6, "mu_strategy": "adaptive", "mu_init": 1e-4, "max_iter": 80}
    with pytest.raises(TypeError):
        over.options["tol"] = 1.0   # read-only: a shared setting cannot be changed behind a problem's back
    assert SolverSettings().backend_name == DEFAULT_BACKEND
    assert SolverSettings().as_dict() == {"backend": DEFAULT_BACKEND, "options": {}}


def test_settings_pickle_and_hash_as_values():
    s = SolverSettings("casadi", {"max_iter": 30})
    assert pickle.loads(pickle.dumps(s)) == s                 # a sweep's workers get them
    assert hash(SolverSettings("casadi", {"max_iter": 30})) == hash(s)
    assert len({s, SolverSettings("casadi", {"max_iter": 30}), SolverSettings("casadi")}) == 2


def test_a_mission_carries_its_settings_to_its_remeshed_twin_and_a_solves_own_choice_does_not_stay():
    ms = emodel.build_mission("climb", AC, NS=10, NP=6, nfe=6, mesh="fixed", solver="casadi")
    ms.use_solver(options={"max_iter": 400})
    assert ms.solver == SolverSettings("casadi", {"max_iter": 400})
    twin = ms.refine(2)
    assert twin.solver == ms.solver
    seen = []
    with ms._solving_with("cyipopt", {"tol": 1e-7}):
        seen.append(ms.solver)
        seen.append(ms.refine(2).solver)   # what a solve remeshes solves as the solve does
    assert seen == [SolverSettings("cyipopt", {"max_iter": 400, "tol": 1e-7})] * 2
    assert ms.solver == SolverSettings("casadi", {"max_iter": 400})   # restored after the solve


def test_a_campaigns_missions_solve_as_the_campaign_does():
    campaign = emodel.Campaign(AC, solver="casadi")
    campaign.add("max_range", nfe=6)
    campaign.add("climb", nfe=6)
    assert {ms.solver for ms in campaign.missions.values()} == {SolverSettings("casadi")}
    campaign.use_solver(options={"max_iter": 77})
    assert {ms.solver for ms in campaign.missions.values()} == {SolverSettings("casadi", {"max_iter": 77})}


def test_a_campaign_file_built_with_settings_gives_them_to_its_missions():
    campaign = emodel.build_campaign("range_with_climb_and_reserve", AC, nfe=6, solver="cyipopt")
    assert campaign.solver == SolverSettings("cyipopt")
    assert {ms.solver for ms in campaign.missions.values()} == {SolverSettings("cyipopt")}


def test_a_bad_solver_value_is_a_type_error_that_says_what_it_takes():
    with pytest.raises(TypeError, match="an emodel.solver.SolverSettings, a backend name or None, got int"):
        emodel.build_mission("climb", AC, solver=3)


# -- Transcription ------------------------------------------------------------------------------------------
def test_a_transcription_asks_every_phase_and_the_keywords_are_laid_over_it():
    asked = Transcription(nfe=8, scheme="radau", ncp=2, mesh="fixed")
    ms = emodel.build_mission("climb_cruise_descent", AC, transcription=asked, nfe=5)
    assert [(p["scheme"], p["nfe"], p["ncp"]) for p in phases(ms)] == [("radau", 5, 2)] * 3
    assert ms.mesh.mode == "fixed"
    assert Transcription.of(asked, nfe=5).given() == {"nfe": 5, "scheme": "radau", "ncp": 2, "mesh": "fixed"}
    assert Transcription.of(asked).of_phases() == {"nfe": 8, "scheme": "radau", "ncp": 2}
    assert Transcription.of({"nfe": 4, "mesh": None}) == Transcription(nfe=4)


@pytest.mark.parametrize("fields, message", [
    ({"scheme": "trapezoidal", "ncp": 3}, "ncp is for the collocation schemes"),
    ({"mesh": "adaptive"}, "mesh mode must be one of auto, fixed, got 'adaptive'"),
    ({"mesh_tol": 2.0}, r"mesh tol must be a number in \(0, 1\), got 2.0"),
])
def test_a_bad_transcription_is_refused_where_it_is_made(fields, message):
    with pytest.raises(MissionError, match=message):
        Transcription(**fields)


def test_a_transcription_that_asks_nothing_leaves_the_missions_own():
    own = emodel.build_mission("climb_cruise_descent", AC)
    asked = emodel.build_mission("climb_cruise_descent", AC, transcription=Transcription())
    assert phases(asked) == phases(own)
    assert asked.mesh == own.mesh


def test_the_phases_of_a_mission_are_carried_to_the_same_mission_built_again():
    ms = emodel.build_mission("climb_cruise_descent", AC, nfe=7, scheme="legendre", ncp=2)
    ms.phases[1].set_transcription(nfe=11)
    again = emodel.build_mission("climb_cruise_descent", AC)
    copy_phases(again, phases(ms))
    assert phases(again) == phases(ms)
    assert [p["nfe"] for p in phases(again)] == [7, 11, 7]


def test_the_mesh_settings_of_a_solve_take_the_asked_mode_and_tolerance_over_the_default():
    assert Transcription(mesh_tol=2e-3).mesh_settings("auto").tol == 2e-3
    assert Transcription(mesh_tol=2e-3).mesh_settings("auto").mode == "auto"
    assert Transcription(mesh="fixed").mesh_settings("auto").mode == "fixed"
    assert not Transcription().mesh_settings("fixed").adaptive
