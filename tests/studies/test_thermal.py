"""Design under the cells' temperature limit in the studies over designs (issue 21, item 3; docs/MODEL.md
s.12): ``design --cells``, ``campaign`` (with and without --cells) and ``pareto``.

The box is bwb6's cut to NS 9-11 x NP 16 and the mesh 12 intervals a phase, where the hot climb's
limit holds the NCR18650B pack and moves its design (measured: 9 x 16 with the limit, 11 x 16 without).
Expected values, each from an independent computation:

- the entry 'without': the same study run on the aircraft with ``with_thermal(False)``;
- the hottest cell and each mission's own objective: the mission solved alone at that design (a
  campaign at a fixed design is each mission alone: test_campaign.py), its trajectory's largest T_cell;
- 'on the limit': that largest T_cell against the catalogue cell's T_max (emodel/data/cells.toml).
"""
import json
import subprocess
import sys

import pytest

import emodel
from emodel import params
from emodel.mission.campaign_files import build_campaign
from emodel.mission.library import build_mission
from emodel.studies.campaign_design import campaign_design
from emodel.studies.cells import design_campaign_cells, design_cells
from emodel.studies.pareto import pareto_front
from emodel.studies.thermal import ON_LIMIT_K, study_without, thermal_design, thermal_lines
from tests.studies.test_campaign import boxed, small_aircraft_file

NFE = 12
BOX = ((9, 11), (16, 16))
HOT = boxed(emodel.load_aircraft("bwb6"), *BOX).with_thermal()
# K: IPOPT relaxes every bound by bound_relax_factor (1e-8, relative): 3.3e-6 K of T_max = 333.15 K
BOUND_SLACK_K = 1e-8 * 333.15 + 1e-9
LIMIT_TEXT = "cell temperature (maximum discharge temperature) <= 333.15 K (60 C)"
CAMPAIGN = '''import emodel


def build(aircraft, *, NS=None, NP=None, esc_model=None, dynamic=False, nfe=None, scheme=None, ncp=None):
    campaign = emodel.Campaign(aircraft, name="hot_climb_and_range", NS=NS, NP=NP, esc_model=esc_model)
    campaign.add("hot_climb", nfe=nfe)
    campaign.add("max_range", nfe=nfe)
    campaign.weighted({"hot_climb": 1.0, "max_range": 1.0})
    return campaign
'''


def hot_climb(aircraft):
    return build_mission("hot_climb", aircraft, nfe=NFE)


def alone(mission, aircraft, NS, NP):
    """The mission solved alone at (NS, NP): (objective, largest T_cell or None)."""
    result = build_mission(mission, aircraft, NS=NS, NP=NP, nfe=NFE).solve()
    assert result.ok
    hottest = result.trajectory["T_cell"].max() if aircraft.thermal_enabled else None
    return result.summary["objective"], hottest


def on_limit(T, cell):
    return T >= params.cell_thermal(cell).T_max - ON_LIMIT_K


def test_design_cells_says_where_the_limit_binds_and_which_cell_wins_without_it():
    """HG2 stays below its limit at its optimum; NCR18650B's optimum is held at it; without the
    temperature NCR18650B's larger pack wins: the limit changed the cell."""
    cells = ["NCR18650B", "INR18650-HG2"]
    out = design_cells(hot_climb, HOT, cells, prune=False)
    j, t = out["json"], out["json"]["thermal"]
    chosen = j["chosen"]
    without = design_cells(hot_climb, HOT.with_thermal(False), cells, prune=False)["json"]["chosen"]
    assert t["without"] == {"cell": without["cell"], "NS": without["NS"], "NP": without["NP"],
                            "objective": without["objective"]["value"], "status": "chosen"}
    assert (chosen["cell"], chosen["NS"], chosen["NP"]) == ("INR18650-HG2", 11, 16)
    assert (without["cell"], without["NS"], without["NP"]) == ("NCR18650B", 11, 16) and t["changed"]
    objective, hottest = alone("hot_climb", HOT.with_cell(chosen["cell"]), chosen["NS"], chosen["NP"])
    assert t["T_cell_max"] == pytest.approx(hottest, abs=1e-4)
    assert not t["on_limit"] and not on_limit(hottest, chosen["cell"])
    assert t["T_cell_max"] <= params.cell_thermal(chosen["cell"]).T_max + BOUND_SLACK_K   # kept to the limit
    assert t["objective_change_percent"] == pytest.approx(
        100 * (chosen["objective"]["value"] - without["objective"]["value"]) / without["objective"]["value"])
    rows = {r["cell"]: r for r in j["cells"]}
    ncr = rows["NCR18650B"]["integer"]
    _, ncr_hottest = alone("hot_climb", HOT, ncr["NS"], ncr["NP"])
    assert rows["NCR18650B"]["thermal"]["on_limit"] and on_limit(ncr_hottest, "NCR18650B")
    assert f"thermal limit: {LIMIT_TEXT}, not reached (the hottest cell: {hottest:.2f} K" in out["report"]
    assert "without the thermal limit (temperature not modelled): NCR18650B, NS = 11, NP = 16" in out["report"]
    assert f"NCR18650B {ncr['NS']} x {ncr['NP']} on the limit" in out["report"]


def test_design_cells_of_one_cell_binds_and_moves_the_pack():
    out = design_cells(hot_climb, HOT, ["NCR18650B"])
    t, chosen = out["json"]["thermal"], out["json"]["chosen"]
    without = design_cells(hot_climb, HOT.with_thermal(False), ["NCR18650B"])["json"]["chosen"]
    _, hottest = alone("hot_climb", HOT, chosen["NS"], chosen["NP"])
    assert t["on_limit"] and on_limit(hottest, "NCR18650B") and t["T_cell_max"] == pytest.approx(hottest, abs=1e-4)
    assert (chosen["NS"], t["without"]["NS"]) == (9, without["NS"]) and without["NS"] == 11 and t["changed"]
    assert f"thermal limit binds: {LIMIT_TEXT}, the chosen design's cells reach it" in out["report"]


def test_campaign_names_the_mission_on_the_limit_and_each_missions_change(tmp_path):
    """The weighted hot climb and range: the limit holds the hot climb at 9 x 16 (the range flies a
    standard day, below it); without the temperature the campaign takes 11 x 16."""
    file = tmp_path / "hot_campaign.py"
    file.write_text(CAMPAIGN)

    def rebuild(aircraft):
        return build_campaign(file, aircraft, nfe=NFE)

    out = campaign_design(rebuild(HOT), rebuild=rebuild)
    t, integer = out["json"]["thermal"], out["json"]["integer"]
    without = campaign_design(rebuild(HOT.with_thermal(False)))["json"]["integer"]
    assert (t["without"]["NS"], t["without"]["NP"], t["without"]["objective"]) == \
        (without["NS"], without["NP"], without["objective"]["value"])
    assert (integer["NS"], without["NS"]) == (9, 11) and t["changed"]
    for mission in ("hot_climb", "max_range"):
        value, hottest = alone(mission, HOT, integer["NS"], integer["NP"])
        before, _ = alone(mission, HOT.with_thermal(False), without["NS"], without["NP"])
        change = t["missions_change"][mission]
        assert (change["with"], change["without"]) == (pytest.approx(value, rel=1e-6), pytest.approx(before, rel=1e-6))
        assert t["missions"][mission]["T_cell_max"] == pytest.approx(hottest, abs=1e-4)
        assert t["missions"][mission]["on_limit"] == on_limit(hottest, "NCR18650B") == (mission == "hot_climb")
    assert f"thermal limit binds: {LIMIT_TEXT}, the integer design's cells reach it" in out["report"]
    nodes = t["nodes_on_limit"]
    assert nodes >= 1 and f"at {nodes} node{'s' if nodes != 1 else ''} in hot_climb)" in out["report"]
    assert "without the thermal limit (temperature not modelled): NS = 11, NP = 16" in out["report"]
    assert "each study's own references" in out["report"]
    unbuilt = campaign_design(rebuild(HOT))["json"]["thermal"]   # no rebuild: says so, compares nothing
    assert unbuilt["without"] is None and "rebuild=" in unbuilt["not_compared"]


@pytest.mark.slow   # about 25 s: two campaign searches over cells; campaign and pareto's thermal comparisons run by default
def test_campaign_over_cells_against_itself_without_the_temperature(tmp_path):
    file = tmp_path / "hot_campaign.py"
    file.write_text(CAMPAIGN)
    cells = ["NCR18650B", "INR18650-HG2"]

    def build(aircraft):
        return build_campaign(file, aircraft, nfe=NFE)

    out = design_campaign_cells(build, HOT, cells, prune=False)
    t = out["json"]["thermal"]
    without = design_campaign_cells(build, HOT.with_thermal(False), cells, prune=False)["json"]["chosen"]
    assert (t["without"]["cell"], t["without"]["NS"], t["without"]["NP"], t["without"]["objective"]) == \
        (without["cell"], without["NS"], without["NP"], without["objective"]["value"])
    chosen = out["json"]["chosen"]
    for mission in ("hot_climb", "max_range"):
        _, hottest = alone(mission, HOT.with_cell(chosen["cell"]), chosen["NS"], chosen["NP"])
        assert t["missions"][mission]["T_cell_max"] == pytest.approx(hottest, abs=1e-4)
    assert set(t["missions_change"]) == {"hot_climb", "max_range"}
    assert f"thermal limit{' binds' if t['on_limit'] else ''}: {LIMIT_TEXT}" in out["report"]
    assert f"without the thermal limit (temperature not modelled): {without['cell']}, NS = {without['NS']}" \
        in out["report"] and "campaign hot_climb_and_range" in out["report"]


def test_the_campaign_command_compares_with_the_same_command_without_thermal(tmp_path):
    """`campaign FILE --thermal` (the command line supplies campaign_design's rebuild): its 'without' is
    what `campaign FILE` without --thermal designs."""
    file = tmp_path / "hot_campaign.py"
    file.write_text(CAMPAIGN)
    aircraft = small_aircraft_file(tmp_path, *BOX)

    def campaign(*extra):
        proc = subprocess.run([sys.executable, "-m", "emodel", "campaign", str(file), "--nfe", str(NFE),
                               "--aircraft", str(aircraft), "--json", "--no-progress", *extra],
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout)

    hot, cold = campaign("--thermal"), campaign()
    t = hot["thermal"]
    assert t["on_limit"] and "thermal" not in cold
    assert (t["without"]["NS"], t["without"]["NP"], t["without"]["objective"]) == \
        (cold["integer"]["NS"], cold["integer"]["NP"], cold["integer"]["objective"]["value"])


def test_pareto_says_where_on_the_front_the_limit_binds_and_compares_the_front_without_it():
    """hot_climb against max_range: every front design holds the hot climb at its limit; without the
    temperature the front is one design (11 x 16, best for both)."""
    out = pareto_front(HOT, ["hot_climb", "max_range"], nfe=NFE)
    j, t = out["json"], out["json"]["thermal"]
    without = pareto_front(HOT.with_thermal(False), ["hot_climb", "max_range"], nfe=NFE)["json"]
    assert t["front_without"] == [{k: p[k] for k in ("cell", "NS", "NP", "objectives")} for p in without["front"]]
    assert [(p["NS"], p["NP"]) for p in without["front"]] == [(11, 16)]
    designs = {(p["NS"], p["NP"]) for p in j["front"]}
    assert len(designs) >= 2 and t["only_without"] == []
    for p in j["front"]:
        for mission in ("hot_climb", "max_range"):
            value, hottest = alone(mission, HOT, p["NS"], p["NP"])
            assert p["objectives"][mission]["value"] == pytest.approx(value, rel=1e-6)
            assert p["thermal"]["missions"][mission]["T_cell_max"] == pytest.approx(hottest, abs=1e-4)
            assert p["thermal"]["missions"][mission]["on_limit"] == on_limit(hottest, "NCR18650B")
            assert hottest <= params.cell_thermal("NCR18650B").T_max + BOUND_SLACK_K
    assert [(b["NS"], b["NP"], b["missions"]) for b in t["binds_at"]] == \
        [(p["NS"], p["NP"], ["hot_climb"]) for p in j["front"]]
    best = t["ends"]["hot_climb"]
    assert (best["without"]["NS"], best["without"]["objective"]) == \
        (11, without["ends"]["hot_climb"]["objectives"]["hot_climb"]["value"]) and best["changed"]
    assert t["ends"]["max_range"]["changed"] is False   # 11 x 16 both ways
    assert f"thermal limit {LIMIT_TEXT}: binds at {len(j['front'])} of the {len(j['front'])} front designs" \
        in out["report"]
    assert "best hot_climb (NCR18650B 9 x 16 with the limit) without the thermal limit (temperature not modelled): " \
        "NCR18650B, NS = 11, NP = 16" in out["report"]
    assert "| on the limit (hot_climb) |" in out["report"]


def test_an_interrupted_study_without_the_limit_compares_nothing_and_says_so():
    """Ctrl-C in the second study (raised, or caught by it and flagged in its JSON): no comparison, and
    the report's line says why; the second study is handed the aircraft without the temperature."""
    seen = []

    def stopped(aircraft):
        seen.append(aircraft.thermal_enabled)
        raise KeyboardInterrupt

    def flagged(aircraft):
        return {"json": {"interrupted": ["NCR18650B"]}, "report": ""}

    assert study_without(stopped, HOT) is None and seen == [False]
    assert study_without(flagged, HOT) is None
    t = thermal_design(None, {"NS": 9, "NP": 16, "objective": {"value": 0.22}}, None)
    objective = {"name": "W1 DoD(t_f) + W2 t_f", "sense": "min", "units": "-"}
    assert thermal_lines(t, objective) == [
        "thermal limit: not looked at (the integer optimum has no solved trajectory)",
        "without the thermal limit: not compared (the study without it was interrupted (Ctrl-C))"]
