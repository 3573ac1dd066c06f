"""The studies over designs on a converged mesh (issue 19): a sweep's best point and a Pareto front's
designs refined after the search on the starting mesh.

Expected values: each refined value against the same design solved by ``Mission.solve(mesh="auto")``
(an independent path: no study logic, no neighbour comparison); dominance on the refined values by
its definition (emodel.studies.pareto.dominates, tested on closed forms in test_campaign)."""
import dataclasses
import json

import pytest

import emodel
from emodel.cli import main
from emodel.mission.library import build_mission
from emodel.studies.pareto import dominates, pareto_front

AC = emodel.load_aircraft("bwb6")


def boxed(ac, NS, NP):
    return dataclasses.replace(ac, design=dataclasses.replace(ac.design, NS_min=NS[0], NS_max=NS[1],
                                                               NP_min=NP[0], NP_max=NP[1]))


def test_a_sweeps_best_point_is_refined_and_compared_with_its_grid_neighbours(capsys):
    """max_range with the power ESC over 9..10 x 6..7 at 20 intervals: the best grid point is refined,
    scored as Mission.solve refines it there, and compared with each neighbour inside the grid."""
    code = main(["sweep", "--mission", "max_range", "--esc-model", "power", "--nfe", "20", "--ns", "9:10",
                 "--np", "6:7", "--jobs", "1", "--no-progress", "--mesh", "auto", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    r = out["refined"]
    assert r["status"] == "optimal" and r["converged"] and r["warnings"] == [] and r["search_intervals"] == 20
    alone = build_mission("max_range", AC, NS=r["NS"], NP=r["NP"], esc_model="power", nfe=20).solve(mesh="auto")
    assert r["objective"] == pytest.approx(alone.summary["objective"], rel=1e-9)
    assert r["intervals"] == sum(p.nfe for p in alone.mission.phases)
    grid = {(a, b) for a in (9, 10) for b in (6, 7)}
    expected = {(r["NS"] + d, r["NP"]) for d in (-1, 1)} | {(r["NS"], r["NP"] + d) for d in (-1, 1)}
    assert {(n["NS"], n["NP"]) for n in r["neighbours"]} == expected & grid
    assert all(n["objective"] <= r["objective"] for n in r["neighbours"])   # a maximum among its neighbours
    best = max((p for p in out["points"] if p["status"] == "optimal"), key=lambda p: p["objective"])
    assert r["search_objective"] == pytest.approx(best["objective"], rel=1e-12)


def test_sweep_with_a_fixed_mesh_says_its_best_point_is_not_refined(capsys):
    code = main(["sweep", "--mission", "max_range", "--esc-model", "power", "--nfe", "10", "--ns", "10",
                 "--np", "6", "--jobs", "1", "--no-progress", "--mesh", "fixed"])
    text = capsys.readouterr().out
    assert code == 0 and "the best point not refined (mesh fixed)" in text and "final mesh" not in text


@pytest.mark.slow   # about a minute: the search and two refined solves per design
def test_a_pareto_fronts_designs_are_scored_again_on_refined_meshes():
    """30Q cells, box 10..12 x 14..16 within 160 cells (range wants NP, the climb NS: the front runs
    along the cell limit, test_campaign): each front design's refined values are Mission.solve's
    refined answers there, and the dominance flags are dominance on those values."""
    from emodel.studies.pack_limits import PackLimits

    ac = boxed(AC.with_cell("INR18650-30Q"), (10, 12), (14, 16))
    out = pareto_front(ac, ["max_range", "climb"], nfe=20, limits=PackLimits(max_cells=160), mesh="auto")["json"]
    assert out["mesh"]["front_refined"] and out["effort"]["refined_solves"] == 2 * len(out["front"])
    assert len(out["front"]) >= 2   # a trade-off: the dominance flags compare designs
    values = []
    for p in out["front"]:
        pair = []
        for name in ("max_range", "climb"):
            alone = build_mission(name, ac, NS=p["NS"], NP=p["NP"], nfe=20).solve(mesh="auto")
            assert p["refined"][name]["objective"]["value"] == pytest.approx(alone.summary["objective"], rel=1e-9)
            assert p["refined"][name]["intervals"] == sum(ph.nfe for ph in alone.mission.phases)
            pair.append(alone.summary["objective"])
        values.append(pair)
    for k, p in enumerate(out["front"]):
        assert p["dominated_when_refined"] == any(dominates(w, values[k], ("max", "min"))
                                                  for j, w in enumerate(values) if j != k)


def test_a_campaigns_missions_are_refined_at_its_design_with_the_requirements_on_them():
    """At a fixed design a campaign decomposes into its missions' own solves, so its refined answer is
    each mission refined alone with the requirements on its quantities.  Source: the cruise built and
    constrained by hand (Mission.constrain, no campaign code) and refined: the same objective; the
    requirement binds (the cruise flies 654 s without it at 12 x 16), so it was carried."""
    from emodel.mission.refinement import MeshSettings
    from emodel.studies.campaign_design import refine_missions

    limit = 500.0   # s, the cruise's flight time
    campaign = emodel.Campaign(AC, name="two")
    cruise = campaign.add("max_range", nfe=20)
    campaign.add("climb", nfe=20)
    campaign.constrain("short", cruise.last.tf <= limit)
    campaign.optimize("max_range")
    out = refine_missions(campaign, 12, 16, MeshSettings.of("auto"))
    assert out["refined"] and set(out["missions"]) == {"max_range", "climb"}
    assert all(m["converged"] and m["status"] == "optimal" for m in out["missions"].values())
    by_hand = build_mission("max_range", AC, NS=12, NP=16, nfe=20)
    by_hand.constrain("short", by_hand.last.tf <= limit)
    constrained = by_hand.solve(mesh="auto")
    assert constrained.summary["t_f"] == pytest.approx(limit, rel=1e-6)   # it binds
    assert out["missions"]["max_range"]["objective"] == pytest.approx(constrained.summary["objective"], rel=1e-9)
    alone = build_mission("climb", AC, NS=12, NP=16, nfe=20).solve(mesh="auto")
    assert out["missions"]["climb"]["objective"] == pytest.approx(alone.summary["objective"], rel=1e-9)


@pytest.fixture(scope="module")
def climb_alone():
    """The climb at 12 x 16 from 10 intervals, refined alone by Mission.solve: the source of the campaigns'
    refined values below."""
    return build_mission("climb", AC, NS=12, NP=16, nfe=10).solve(mesh="auto")


def two_climbs(coupled, NS=None, NP=None):
    """The climb optimised, with hot_climb (the climb from another start; no temperature here) beside it;
    ``coupled``: a requirement on both, which does not bind (hot_climb, which the objective does not read,
    can take any time it likes)."""
    c = emodel.Campaign(AC, name="two", NS=NS, NP=NP)
    first = c.add("climb", nfe=10)
    second = c.add("hot_climb", nfe=10)
    if coupled:
        c.constrain("together", first.last.tf <= second.last.tf + 60.0)
    c.optimize("climb")
    return c


def test_a_campaign_whose_requirement_couples_its_missions_is_refined_as_one_nlp(climb_alone):
    """A requirement on two missions' quantities makes the design's answer one NLP; it is refined as one
    (Campaign.remesh: every mission's elements split where its estimate asks, the requirements and the
    objective stated again).  Source: the requirement does not bind, so the joint answer is the climb's
    own, refined alone by Mission.solve; two passes bring it within the refinement's objective tolerance."""
    from emodel.mission.refinement import MeshSettings
    from emodel.studies.campaign_design import refine_missions

    settings = MeshSettings.of("auto", max_passes=2)
    out = refine_missions(two_climbs(True), 12, 16, settings)
    assert out["refined"] and out["joint"] and out["passes"] == 2 and out["solves"] == 3
    assert all(m["intervals"] > 10 and m["status"] == "optimal" for m in out["missions"].values())
    assert out["objective"] == pytest.approx(climb_alone.summary["objective"], rel=settings.objective_tol)
    assert out["missions"]["climb"]["objective"] == out["objective"]   # the campaign optimises the climb
    if not out["converged"]:   # what it says when max_passes cuts it
        assert "2 passes" in out["reason"]


def test_a_campaign_solve_refines_when_asked_alone_or_joint(climb_alone):
    """Campaign.solve(mesh="auto"): at a held design that decomposes, each mission refined as it is alone
    (the same objective as Mission.solve(mesh="auto") of the mission built alone); with a requirement that
    couples the missions, the joint answer refined (refine_campaign: its history, every mission on a finer
    mesh than it started on).  The default stays the starting meshes."""
    split = two_climbs(False, 12, 16).solve(mesh="auto")
    assert split.ok and split.missions["climb"].summary["objective"] == pytest.approx(
        climb_alone.summary["objective"], rel=1e-9)
    assert split.missions["climb"].mesh_history["converged"]
    joint = two_climbs(True, 12, 16).solve(mesh=emodel.MeshSettings.of("auto", max_passes=1))
    assert joint.ok and joint.mesh_history["passes"][0]["intervals"] == {"climb": {"climb": 10},
                                                                         "hot_climb": {"climb": 10}}
    assert all(ph.nfe > 10 for ms in joint.campaign.missions.values() for ph in ms.phases)
    assert two_climbs(False, 12, 16).solve().missions["climb"].mesh_history is None   # the default: starting meshes


def test_a_remeshed_campaign_states_its_requirements_bounds_and_objective_again():
    import numpy as np
    from emodel.dae import mesh

    campaign = emodel.Campaign(AC, name="coupled", NS=12, NP=16)
    cruise = campaign.add("max_range", nfe=4)
    climb = campaign.add("climb", nfe=4)
    campaign.constrain("both", climb.last.tf <= cruise.last.tf, label="the climb ends first")
    campaign.constrain("short", cruise.last.tf <= 900.0)
    campaign.weighted({"max_range": 1.0, "climb": 2.0}, reference={"max_range": 14000.0, "climb": 0.2})
    campaign.bound("climb", 0.3)
    twin = campaign.remesh({"max_range": {"cruise": mesh.split(cruise.last.mesh_points(), np.full(4, 2))}})
    assert [ph.nfe for ms in twin.missions.values() for ph in ms.phases] == [8, 4]
    assert twin._requirements.keys() == campaign._requirements.keys()
    assert {n: (label, home) for n, (_, label, home) in twin._requirements.items()} == \
        {n: (label, home) for n, (_, label, home) in campaign._requirements.items()}
    assert twin.objective_info == campaign.objective_info and twin.weighting == campaign.weighting
    assert {n: twin.model.reference[n].value for n in ("max_range", "climb")} == {"max_range": 14000.0, "climb": 0.2}
    assert twin.model.epsilon["climb"].value == 0.3 and twin._bounds["climb"].active
    assert twin.topology_fixed and (twin.NS.value, twin.NP.value) == (12.0, 16.0)
    assert not campaign.decomposes and not twin.decomposes


def test_campaign_cells_refines_each_mission_at_the_chosen_design():
    """campaign --cells: the cells are compared on the starting meshes, then each mission is solved again
    at the chosen design with its mesh refined.  Source: each mission built alone for the chosen cell and
    refined by Mission.solve(mesh="auto") there (no campaign or study code): the same objective."""
    from emodel.studies.cells import design_campaign_cells

    def build(ac):   # two short missions (hot_climb is the climb at another start; no temperature here)
        campaign = emodel.Campaign(ac, name="two")
        campaign.add("climb", nfe=10)
        campaign.add("hot_climb", nfe=10)
        campaign.optimize("climb")
        return campaign

    ac = boxed(AC, (12, 12), (15, 16))   # two designs: the search is short, the refinement what is tested
    out = design_campaign_cells(build, ac, ["NCR18650B"], mesh="auto")
    chosen, mesh = out["json"]["chosen"], out["json"]["mesh"]
    assert mesh["refined"] and mesh["cell"] == chosen["cell"] == "NCR18650B"
    assert out["json"]["effort"]["refined_solves"] == 2
    for name in ("climb", "hot_climb"):
        alone = build_mission(name, ac, NS=chosen["NS"], NP=chosen["NP"], nfe=10).solve(mesh="auto")
        assert mesh["missions"][name]["objective"] == pytest.approx(alone.summary["objective"], rel=1e-9)
        assert mesh["missions"][name]["converged"]
    assert f"at {chosen['NS']} x {chosen['NP']} each mission solved again alone" in out["report"]
    # with the mesh fixed, nothing is solved again and the entry says why
    from emodel.mission.refinement import MeshSettings
    from emodel.studies.campaign_design import mesh_at_design

    assert mesh_at_design(build(ac), chosen["NS"], chosen["NP"], MeshSettings.of("fixed")) == {
        "mode": "fixed", "tol": mesh["tol"], "refined": False, "reason": "mesh fixed"}


def test_design_cells_refines_its_chosen_design_and_compares_its_neighbours_there(capsys):
    """max_range with the power ESC, two cells within 4 kg of cells at 20 intervals: the chosen design is
    refined on the mission built again for its cell, scored as Mission.solve refines it there, and
    compared with its neighbours inside the cell's box and the limit."""
    code = main(["design", "--mission", "max_range", "--esc-model", "power", "--nfe", "20", "--cells",
                 "NCR18650B,INR21700-P42A", "--max-pack-mass", "4", "--mesh", "auto", "--json", "--no-progress"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    final = out["mesh"]["final"]
    assert final["converged"] and final["warnings"] == [] and final["search_intervals"] == 20
    assert final["cell"] == out["chosen"]["cell"]
    ac = AC.with_cell(final["cell"]).with_esc_model("power")
    alone = build_mission("max_range", ac, NS=final["NS"], NP=final["NP"], nfe=20).solve(mesh="auto")
    assert final["objective"] == pytest.approx(alone.summary["objective"], rel=1e-9)
    cell_mass = ac.cell.mass   # kg per cell
    for n in final["neighbours"]:
        assert n["NS"] * n["NP"] * cell_mass <= 4.0 + 1e-9   # inside the limit
        assert n["objective"] is None or n["objective"] <= final["objective"]


def test_a_missions_own_optimum_that_nothing_on_the_front_dominates_joins_the_front():
    """The front's levels can pass a non-dominated design by (branch and bound on a nonconvex NLP); a
    mission's own optimum that both missions fly and no front design dominates belongs on the front,
    and the front designs it dominates drop.  Closed forms: max A, min B over hand-made designs."""
    from emodel.studies.pareto import complete_front

    def design(NS, a, b):
        return {"cell": "c", "NS": NS, "NP": 16, "values": {"A": a, "B": b}, "epsilon": None}

    front = [design(9, 100.0, 1.0), design(10, 110.0, 2.0)]
    senses = ("max", "min")
    own = {"A": {"cell": "c", "NS": 12, "NP": 16, "value": 120.0, "other": 1.5}}   # beats 10 x 16 in both
    out = complete_front(front, own, ["A", "B"], senses)
    assert [(p["NS"], p.get("found_by") is not None) for p in out] == [(9, False), (12, True)]
    dominated = {"A": {"cell": "c", "NS": 11, "NP": 16, "value": 105.0, "other": 2.5}}   # 10 x 16 beats it
    assert complete_front(front, dominated, ["A", "B"], senses) == front
    unflown = {"A": {"cell": "c", "NS": 12, "NP": 16, "value": 120.0, "other": None}}   # B cannot fly it
    assert complete_front(front, unflown, ["A", "B"], senses) == front
    on_it = {"B": {"cell": "c", "NS": 9, "NP": 16, "value": 1.0, "other": 100.0}}
    assert complete_front(front, on_it, ["A", "B"], senses) == front


def test_ctrl_c_in_a_sweeps_refinement_keeps_the_table_and_says_so(capsys, monkeypatch):
    """Ctrl-C while the best point is refined: the table is complete and printed, the report says the
    refinement was interrupted (not that it failed), and the exit code is an interrupted command's."""
    from emodel.mission import refinement
    from tests.search.problems import interrupt_on_call

    interrupt_on_call(monkeypatch, refinement, "refine", 1)
    code = main(["sweep", "--mission", "max_range", "--esc-model", "power", "--nfe", "10", "--ns", "10",
                 "--np", "6:7", "--jobs", "1", "--no-progress", "--mesh", "auto"])
    text = capsys.readouterr().out
    assert code == 130 and "2 points" in text
    assert "refinement interrupted (Ctrl-C)" in text and "refinement failed" not in text

