"""Campaigns (issue 11 s.3): several missions in one model sharing NS, NP; weighted, constrained, Pareto.

Expected values come from independent computations named in each test: each
mission solved alone at the same design, enumeration of every integer design
of a small box, a non-warm-started sweep of both missions over the box
(``mission_sweep(warm_start=False)``, which scores a point as ``design``
does), and each mission's own integer optimum (``integer_target``, the integer pass with the
pack limits' screen).
"""
import dataclasses
import json
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import emodel
from emodel.mission.library import MissionFileError, build_mission
from emodel.mission.campaign import Campaign, CampaignError
from emodel.mission.campaign_files import build_campaign
from emodel.studies.mission_sweep import mission_sweep
from emodel.studies.pack_limits import PackLimits
from emodel.studies.pareto import dominates, pareto_front
from emodel.studies.campaign_design import campaign_design, integer_target, within
from tests.search.problems import interrupt_on_call

AC = emodel.load_aircraft("bwb6")
NFE = 20


def boxed(ac, NS, NP):
    return dataclasses.replace(ac, design=dataclasses.replace(ac.design, NS_min=NS[0], NS_max=NS[1],
                                                               NP_min=NP[0], NP_max=NP[1]))


def test_blocks_at_a_fixed_design_are_each_mission_alone():
    """At a fixed design the blocks share nothing, so a campaign whose objective weighs both missions
    must give each mission its own optimum there (Mission.solve of each alone), and the weighted
    objective must be its closed form in those two values."""
    alone = {name: build_mission(name, AC, NS=12, NP=16, nfe=NFE).solve().summary["objective"]
             for name in ("max_range", "climb")}
    campaign = Campaign(AC, NS=12, NP=16)
    campaign.add("max_range", nfe=NFE)
    campaign.add("climb", nfe=NFE)
    reference = {"max_range": 15000.0, "climb": 0.2}
    campaign.weighted({"max_range": 1.0, "climb": 2.0}, reference=reference)
    result = campaign.solve()
    assert result.ok
    for name, value in alone.items():
        assert result.summary["missions"][name]["value"] == pytest.approx(value, rel=1e-6)  # IPOPT tol 1e-8
    x, J = (result.summary["missions"][n]["value"] for n in ("max_range", "climb"))
    assert result.summary["objective"] == pytest.approx((15000.0 - x) / 15000.0 + 2.0 * (J - 0.2) / 0.2, rel=1e-9)
    # each block keeps its own trajectory: the climb ends at h0 + dh = 100 + 500 m (bwb6.toml), the cruise at h0
    assert result.missions["climb"].trajectory["h"].iloc[-1] == pytest.approx(600.0, abs=1e-6)
    assert result.missions["max_range"].trajectory["h"].iloc[-1] == pytest.approx(100.0, abs=1e-6)


def test_relaxed_campaign_ties_every_block_to_the_shared_design():
    campaign = Campaign(boxed(AC, (10, 13), (13, 16)))
    for name in ("max_range", "climb"):
        campaign.add(name, nfe=NFE)
    campaign.weighted({"max_range": 1.0, "climb": 1.0}, reference={"max_range": 14000.0, "climb": 0.18})
    result = campaign.solve()
    assert result.ok
    NS, NP = campaign.NS.value, campaign.NP.value
    assert 10 <= NS <= 13 and 13 <= NP <= 16 + 1e-6 and not float(NS).is_integer()
    for ms in campaign.missions.values():
        assert ms.NS.value == pytest.approx(NS, abs=1e-8) and ms.NP.value == pytest.approx(NP, abs=1e-8)


def fast_climb_campaign(aircraft):
    """Maximise range subject to climbing 500 m in at most 71 s."""
    campaign = Campaign(aircraft, name="range_with_fast_climb")
    campaign.add("max_range", nfe=NFE)
    climb = campaign.add("climb", nfe=NFE)
    campaign.constrain("climb_time", climb.last.tf <= 71.0)
    campaign.optimize("max_range")
    return campaign


def test_constrained_campaign_beats_every_feasible_design_and_meets_its_requirement():
    """Maximise range subject to climbing 500 m in at most 71 s, VTC6 cells, box 13-14 x 14-16.
    Independent sources: the minimum climb time of each design, solved alone (the requirement holds
    exactly where it is <= 71 s), and enumeration of the campaign over the box.  The paper's formulation
    (no rate limits), where the 71 s requirement splits this box."""
    ac = boxed(AC.without_rate_limits().with_cell("US18650VTC6"), (13, 14), (14, 16))
    build = fast_climb_campaign
    out = campaign_design(build(ac))
    answer = out["json"]["integer"]
    enum = integer_target(build(ac), enumerate_all=True)
    assert (answer["NS"], answer["NP"]) == (enum.point["NS"], enum.point["NP"])
    assert answer["objective"]["value"] == pytest.approx(enum.objective, rel=1e-6)
    feasible = {(int(r.NS), int(r.NP)) for r in enum.nodes.itertuples() if r.status == "optimal"}
    fastest = {}
    for NS in range(13, 15):
        for NP in range(14, 17):
            ms = build_mission("climb", ac, NS=NS, NP=NP, nfe=NFE)
            ms.minimize(ms.last.tf, label="t_f")
            fastest[NS, NP] = ms.solve().summary["t_f"]
    assert feasible == {point for point, tf in fastest.items() if tf <= 71.0}
    requirement, = answer["requirements"]
    assert requirement["met"] and requirement["sides"][0] <= 71.0 + 1e-6
    # the range is the max_range mission's own at that design, and the requirement changed the answer:
    # the largest pack of the box, 13 x 16, flies further but cannot climb in time
    alone = build_mission("max_range", ac, NS=answer["NS"], NP=answer["NP"], nfe=NFE).solve()
    assert answer["missions"]["max_range"]["value"] == pytest.approx(alone.summary["objective"], rel=1e-6)
    largest = build_mission("max_range", ac, NS=13, NP=16, nfe=NFE).solve()
    assert (13, 16) not in feasible and largest.summary["objective"] > answer["objective"]["value"]


def test_bundled_campaign_meets_the_climb_and_the_reserve():
    """range_with_climb_and_reserve: 500 m in <= 120 s, 10 km with SoC >= 20 % (bwb6 [missions.min_capacity])."""
    campaign = build_campaign("range_with_climb_and_reserve", boxed(AC, (12, 12), (16, 16)), nfe=NFE)
    result = campaign_design(campaign)["result"]
    assert result.ok
    assert result.missions["climb"].summary["t_f"] <= 120.0 + 1e-6
    reserve = result.missions["reserve"].summary
    assert reserve["x_f"] == pytest.approx(10000.0, rel=1e-9) and reserve["soc_f"] >= 0.2 - 1e-9
    assert {r["name"]: r["met"] for r in result.summary["requirements"]} == {"climb_time": True}
    assert result.summary["missions"]["max_range"]["role"] == "optimised"


def test_pareto_front_is_the_non_dominated_set_of_a_full_sweep_and_its_ends_are_each_design():
    """30Q cells, box 10-12 x 14-16 with at most 160 cells: range wants NP, the climb NS, so the front
    runs along the cell limit.  Sources: a non-warm-started sweep of both missions over the box and
    each mission's own integer optimum under the same limit."""
    ac = boxed(AC.with_cell("INR18650-30Q"), (10, 12), (14, 16))
    limits = PackLimits(max_cells=160)
    out = pareto_front(ac, ["max_range", "climb"], nfe=NFE, limits=limits)
    front = out["json"]["front"]
    # the designs of the box within 160 cells: 10 x 14..16 and 11 x 14
    sweeps = {name: pd.concat([mission_sweep(name, ac, ns=[NS], np_=nps, nfe=NFE, warm_start=False, progress=False)
                               for NS, nps in ((10, range(14, 17)), (11, [14]))]).set_index(["NS", "NP"])
              for name in ("max_range", "climb")}
    both = [k for k in sweeps["max_range"].index if all(sweeps[n].loc[k, "status"] == "optimal" for n in sweeps)]
    values = {k: (sweeps["max_range"].loc[k, "objective"], sweeps["climb"].loc[k, "objective"]) for k in both}
    senses = ("max", "min")
    on_front = {(p["NS"], p["NP"]) for p in front}
    for p in front:
        point = (p["NS"], p["NP"])
        assert (p["objectives"]["max_range"]["value"], p["objectives"]["climb"]["value"]) == \
            pytest.approx(values[point], rel=1e-6)
        assert not any(dominates(values[k], values[point], senses) for k in both)
    expected = {k for k in both if not any(dominates(values[q], values[k], senses) for q in both)}
    assert on_front == expected and len(on_front) >= 2
    for name in ("max_range", "climb"):
        own = integer_target(within(build_mission(name, limits.aircraft(ac), nfe=NFE), limits), limits=limits)
        end = out["json"]["ends"][name]
        assert (end["NS"], end["NP"]) == (own.point["NS"], own.point["NP"])
        assert end["objectives"][name]["value"] == pytest.approx(own.objective, rel=1e-6)
    assert front[0]["objectives"]["max_range"] == {"name": "range x(t_f)", "sense": "max", "units": "m",
                                                   "value": pytest.approx(values[(front[0]["NS"], front[0]["NP"])][0])}
    # both missions fly every design here, so each own optimum is on the front and is its end
    for name, own in out["json"]["own_optima"].items():
        assert own["on_front"] and (own["NS"], own["NP"]) == (out["json"]["ends"][name]["NS"],
                                                              out["json"]["ends"][name]["NP"])


@pytest.mark.slow   # 25-85 s under load: beyond the default suite's budget
def test_a_mission_optimum_the_other_cannot_fly_is_reported_off_the_front(tmp_path):
    """Within 12.4 kg the range wants 6 cells in series and every remaining gram in parallel, but
    with 6 x 40 and more the climb cannot be flown (its solve fails): the front's range end is the
    best design both fly, and the report names max_range's own optimum and says the climb cannot fly
    it.  Sources: the mission's own integer design under the same limit, and a fixed-design climb
    solve at that design."""
    from emodel.studies.choice_plots import plot_front
    from emodel.studies.design import solve_fixed

    ac = boxed(AC, (6, 7), (35, 42))
    limits = PackLimits(max_mass=12.4)
    out = pareto_front(ac, ["max_range", "climb"], nfe=NFE, limits=limits)
    j = out["json"]
    own = integer_target(within(build_mission("max_range", limits.aircraft(ac), nfe=NFE), limits), limits=limits)
    alone = j["own_optima"]["max_range"]
    assert (alone["NS"], alone["NP"]) == (own.point["NS"], own.point["NP"])
    assert alone["objectives"]["max_range"]["value"] == pytest.approx(own.objective, rel=1e-6)
    climb = build_mission("climb", limits.aircraft(ac), nfe=NFE)
    assert not solve_fixed(climb, alone["NS"], alone["NP"])[0].ok
    assert not alone["on_front"] and alone["objectives"]["climb"]["value"] is None
    end = j["ends"]["max_range"]
    assert end["objectives"]["max_range"]["value"] < alone["objectives"]["max_range"]["value"]
    assert f"best max_range alone: NCR18650B {alone['NS']} x {alone['NP']}" in out["report"]
    assert "which climb cannot fly" in out["report"] and "best max_range of the designs both fly" in out["report"]
    fig = plot_front(j, tmp_path / "front.png")
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert f"best max_range alone, {alone['NS']} x {alone['NP']} (climb cannot fly it)" in labels


def test_campaign_errors_name_the_mission_or_the_argument():
    campaign = Campaign(AC)
    campaign.add("climb", nfe=NFE)
    with pytest.raises(CampaignError, match="already has a component named 'climb'"):
        campaign.add("climb", nfe=NFE)
    with pytest.raises(CampaignError, match="no mission 'cruise'; its missions: climb"):
        campaign.optimize("cruise")
    with pytest.raises(CampaignError, match="no objective"):
        campaign.solve()
    campaign.weighted({"climb": 1.0})
    with pytest.raises(CampaignError, match="no reference for climb"):
        campaign.solve()
    other = build_mission("max_range", AC.with_cell("INR21700-50E"), nfe=NFE)
    with pytest.raises(CampaignError, match="another aircraft or cell"):
        campaign.add(other)
    ideal = build_mission("max_range", AC, esc_model="power", nfe=NFE)   # the aircraft differs in its ESC model
    with pytest.raises(CampaignError, match=r"^mission 'max_range' uses the 'power' ESC model, the campaign the "
                                            r"'current' one; one pack has one ESC model$"):
        campaign.add(ideal)


def test_a_campaign_file_finds_its_mission_files_beside_it_from_any_folder(tmp_path, monkeypatch):
    # a user's campaign composing a user's mission file, run from another working directory
    folder = tmp_path / "project"
    folder.mkdir()
    (folder / "my_climb.py").write_text((Path(emodel.__file__).parents[1] / "missions" / "climb.py").read_text())
    (folder / "camp.py").write_text(
        "from emodel.mission.campaign import Campaign\n"
        "def build(aircraft, *, NS=None, NP=None, esc_model=None, dynamic=False, nfe=None, scheme=None, ncp=None):\n"
        "    c = Campaign(aircraft, esc_model=esc_model)\n"
        "    c.add('max_range', nfe=nfe)\n"
        "    c.add('my_climb.py', name='climb', nfe=nfe)\n"
        "    c.optimize('max_range')\n"
        "    return c\n")
    (folder / "bad.py").write_text(
        "from emodel.mission.campaign import Campaign\n"
        "def build(aircraft, **options):\n"
        "    c = Campaign(aircraft)\n"
        "    c.add('max_range')\n"
        "    c.optimize('climb')\n"
        "    return c\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    campaign = build_campaign(folder / "camp.py", AC, nfe=5)
    assert list(campaign.missions) == ["max_range", "climb"]
    assert campaign.recipes["climb"][0] == str(folder / "my_climb.py")   # absolute: workers rebuild it
    with pytest.raises(MissionFileError, match=r"bad\.py: the campaign has no mission 'climb'"):
        build_campaign(folder / "bad.py", AC)


def small_aircraft_file(tmp_path, NS, NP):
    """bwb6.toml with a smaller [design] box, for the command line."""
    from importlib import resources

    text = (resources.files("emodel") / "data" / "bwb6.toml").read_text()
    for key, value in (("NS_min", NS[0]), ("NS_max", NS[1]), ("NP_min", NP[0]), ("NP_max", NP[1])):
        text = re.sub(rf"^{key} = \d+", f"{key} = {value}", text, flags=re.M)
    path = tmp_path / "small.toml"
    path.write_text(text)
    return path


def test_cli_pareto_and_campaign(tmp_path):
    aircraft = small_aircraft_file(tmp_path, (12, 12), (15, 16))
    front = tmp_path / "front.png"
    proc = subprocess.run([sys.executable, "-m", "emodel", "pareto", "--missions", "max_range,climb", "--nfe", "20",
                           "--aircraft", str(aircraft), "--max-pack-voltage", "52", "--json", "--no-progress",
                           "--plot", str(front)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert [m["objective"] for m in out["missions"]] == [
        {"name": "range x(t_f)", "sense": "max", "units": "m"},
        {"name": "W1 DoD(t_f) + W2 t_f", "sense": "min", "units": "-"}]
    assert out["front"] and front.stat().st_size > 0
    for p in out["front"]:
        assert p["NS"] * 4.2 <= 52     # the pack limit: NCR18650B, U_full = 4.2 V (cells.toml)
        assert set(p["objectives"]) == {"max_range", "climb"}
    proc = subprocess.run([sys.executable, "-m", "emodel", "campaign", "range_with_climb_and_reserve", "--nfe", "20",
                           "--aircraft", str(aircraft), "--json", "--no-progress"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["objective"]["name"] == "range x(t_f) (max_range)" and out["integer"]["requirements"][0]["met"]
    bad = subprocess.run([sys.executable, "-m", "emodel", "campaign", "no_such_campaign"], capture_output=True,
                         text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "ready campaigns:" in bad.stderr
    bad = subprocess.run([sys.executable, "-m", "emodel", "pareto", "--missions", "max_range"], capture_output=True,
                         text=True, timeout=120)
    assert bad.returncode == 2 and "two different missions" in bad.stderr
    bad = subprocess.run([sys.executable, "-m", "emodel", "design", "--mission", "climb", "--cells", ""],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "empty string" in bad.stderr and bad.stderr.count("\n") == 1


@pytest.mark.slow   # 25-85 s under load: beyond the default suite's budget
def test_cli_pareto_of_a_users_mission_file(tmp_path):
    """A user's mission file as one of the two missions: the same front as the ready mission it copies,
    named by the file's stem."""
    aircraft = small_aircraft_file(tmp_path, (12, 12), (15, 16))
    mine = tmp_path / "my_climb.py"
    mine.write_text((Path(emodel.__file__).parents[1] / "missions" / "climb.py").read_text())
    fronts = []
    for second in ("climb", str(mine)):
        proc = subprocess.run([sys.executable, "-m", "emodel", "pareto", "--missions", f"max_range,{second}",
                               "--nfe", "20", "--aircraft", str(aircraft), "--json", "--no-progress"],
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
        fronts.append(json.loads(proc.stdout))
    assert [m["name"] for m in fronts[1]["missions"]] == ["max_range", "my_climb"]
    ready = [(p["NS"], p["NP"], p["objectives"]["climb"]["value"]) for p in fronts[0]["front"]]
    users = [(p["NS"], p["NP"], p["objectives"]["my_climb"]["value"]) for p in fronts[1]["front"]]
    assert users == ready


def test_an_interrupted_pareto_front_keeps_the_levels_it_finished(monkeypatch):
    """Ctrl-C in the second epsilon level (where it would land: in branch and bound, whose solves are
    real): the first level's design is kept as the front so far, marked interrupted, with no own
    optima sought, and the report says so.  Source of the kept point: the first level is the best
    range among the designs both missions fly, here every design of the box (the test above), so it
    is max_range's own integer optimum under the same limit."""
    import emodel.studies.pareto as pareto_module

    ac = boxed(AC.with_cell("INR18650-30Q"), (10, 12), (14, 16))
    limits = PackLimits(max_cells=160)
    interrupt_on_call(monkeypatch, pareto_module, "integer_design", 2)
    out = pareto_front(ac, ["max_range", "climb"], nfe=NFE, limits=limits)
    j = out["json"]
    own = integer_target(within(build_mission("max_range", limits.aircraft(ac), nfe=NFE), limits), limits=limits)
    assert j["interrupted"] == ["INR18650-30Q"] and j["cells"][0]["status"] == "interrupted"
    assert [(p["NS"], p["NP"]) for p in j["front"]] == [(own.point["NS"], own.point["NP"])]
    assert j["front"][0]["objectives"]["max_range"]["value"] == pytest.approx(own.objective, rel=1e-6)
    assert j["own_optima"] == {}
    assert out["report"].splitlines()[2].startswith("INTERRUPTED (Ctrl-C): not finished: INR18650-30Q")
    assert "no trade-off" not in out["report"] and "found before the interruption" in out["report"]


def test_an_interrupted_campaign_reports_the_best_design_found_so_far(monkeypatch):
    """Ctrl-C in the campaign's second relaxation, with keep_on_interrupt: the incumbent of the
    rounding candidates, marked interrupted, nothing solved after it.  Source: a fresh fixed solve of
    the same campaign at that design.  The paper's formulation (no rate limits), where branch and bound
    reaches a second relaxation on this box."""
    from emodel.studies.design import DesignProblem, solve_fixed

    ac = boxed(AC.without_rate_limits().with_cell("US18650VTC6"), (13, 14), (14, 16))
    interrupt_on_call(monkeypatch, DesignProblem, "relax", 2)
    out = campaign_design(fast_climb_campaign(ac), keep_on_interrupt=True)
    j = out["json"]
    assert j["interrupted"] is True and out["result"] is None and j["integer"]["status"] == "interrupted"
    fresh, _ = solve_fixed(fast_climb_campaign(ac), j["integer"]["NS"], j["integer"]["NP"])
    assert j["integer"]["objective"]["value"] == pytest.approx(fresh.as_dict()["objective"]["value"], rel=1e-9)
    assert out["report"].startswith("INTERRUPTED (Ctrl-C)")
