"""Every answer of the command line stays what it was: the JSON of solve, design, design --cells,
pareto, campaign, sweep and describe on the ready missions, and the text reports of some of them,
compared to the golden files written by ``make_golden.py`` to the last printed digit (wall times
and the machine's core count aside).

One case of each command runs in the default suite; the others are marked slow
(``python -m pytest -m "slow or not slow" tests/golden`` runs all, about a minute and a half).  After a change
that is meant to move an answer, write the files again (``python tests/golden/make_golden.py NAME``)
and say why in the commit.
"""
import json

import pytest

import emodel
from tests.golden.make_golden import CASES, answer, path, steady_fields

# (pareto_max_range_climb and campaign_cells_range_and_climb_weighted, 120-150 s under load, are slow: the
# default suite runs pareto and campaign through tests/studies/test_campaign.py)
DEFAULT = {"solve_climb_cruise_descent", "design_max_range", "design_cells_max_range",
           "campaign_range_with_climb_and_reserve", "sweep_max_range",
           "describe_climb_cruise_descent", "design_max_range_report", "solve_climb_refined",
           # the other ESC model, each command once (a few seconds each)
           "solve_max_range_power", "design_max_range_power", "design_cells_max_range_power",
           "campaign_range_with_climb_and_reserve_power", "sweep_max_range_power", "describe_max_range_power",
           "design_max_range_power_report"}


@pytest.mark.parametrize("name", [name if name in DEFAULT else pytest.param(name, marks=pytest.mark.slow)
                                  for name in CASES])
def test_the_answer_is_the_golden_one(name):
    golden = json.loads(path(name).read_text())
    assert answer(name) == golden


# The ESC model travels inside the aircraft: a mission or a design for ``ac.with_esc_model("power")``, from
# Python, gives what `emodel solve|design ... --esc-model power` printed when the ESC model was a keyword
# threaded through the missions, studies and components (the golden files, recorded then).
def test_a_solve_for_the_aircraft_with_the_power_esc_model_is_the_command_lines():
    golden = json.loads(path("solve_max_range_power").read_text())
    ac = emodel.load_aircraft("bwb6").with_esc_model("power")
    result = emodel.build_mission("max_range", ac, NS=10, NP=6, nfe=20, mesh="fixed").solve(checks_ahead=True)
    assert steady_fields(json.loads(result.to_json())) == golden["output"]


def test_a_design_for_the_aircraft_with_the_power_esc_model_is_the_command_lines():
    golden = json.loads(path("design_max_range_power").read_text())
    ac = emodel.load_aircraft("bwb6").with_esc_model("power")
    out = emodel.design("max_range", ac, nfe=20, mesh="fixed", progress=False)
    assert steady_fields(json.loads(json.dumps(out["json"]))) == golden["output"]
