"""What a Mission and a Campaign share (emodel.mission.problem, issue 20): one implementation of the
pack design, the warm start and the solve from several starts.

Expected values: the rule of best_of_starts written out (the best optimal value in the objective's
sense, the first when none is optimal; every start counted), on scripted runs; the same design box
and warm-start round trip on a Mission and a Campaign."""
import numpy as np
import pytest
from pyomo.opt import SolverResults, TerminationCondition

import emodel
from emodel.mission import Campaign, Mission
from emodel.mission.mission import Objective
from emodel.mission.phase import MissionError
from emodel.mission.problem import Problem, Start

AC = emodel.load_aircraft("bwb6")


def run(value, condition=TerminationCondition.optimal, iterations=10):
    res = SolverResults()
    res.solver.termination_condition = condition
    res.solver.iterations = iterations
    return Start(res, np.array([value]), value)


class Scripted(Problem):
    """A Problem whose runs are given: the k-th run returns runs[k]; initialize records the excursions."""

    def __init__(self, runs, sense):
        self.runs, self.excursions = list(runs), []
        self.objective_info = Objective("f", sense, "-")

    def initialize(self, *, excursion=0.0):
        self.excursions.append(excursion)

    def run_once(self):
        return self.runs.pop(0)


@pytest.mark.parametrize("sense, values, best", [("max", [1.0, 3.0, 2.0], 3.0), ("min", [1.0, 3.0, 0.5], 0.5),
                                                 ("min", [2.0, 2.0, 2.0], 2.0)])
def test_the_best_optimal_start_is_kept_in_the_objectives_sense(sense, values, best):
    p = Scripted([run(v, iterations=k + 1) for k, v in enumerate(values)], sense)
    out = p.best_of_starts(p.run_once, (100.0, 300.0))
    assert out.best.value == best and out.best is (out.first if values[0] == best else out.best)
    assert p.excursions == [100.0, 300.0] and out.runs == 3 and out.iterations == 1 + 2 + 3
    assert [s.value for s in out.kept] == values


def test_a_failed_start_is_not_kept_and_a_failed_first_gives_way():
    failed = TerminationCondition.maxIterations
    p = Scripted([run(5.0, failed), run(1.0), run(9.0, failed)], "min")
    out = p.best_of_starts(p.run_once, (1.0, 2.0))
    assert out.best.value == 1.0 and [s.value for s in out.kept] == [5.0, 1.0]   # the first always
    p = Scripted([run(5.0, failed)], "min")
    assert p.best_of_starts(p.run_once, ()).best.value == 5.0   # none optimal: the first


def test_the_handle_started_after_the_first_is_read_only_when_the_first_is_kept():
    class Handle:
        stopped = False

        def result(self):
            return "checks of the first"

        def stop(self):
            self.stopped = True

    for values, expected in (([1.0, 2.0], "checks of the first"), ([2.0, 1.0], None)):
        handle = Handle()
        p = Scripted([run(v) for v in values], "min")
        out = p.best_of_starts(p.run_once, (300.0,), ahead=lambda first: handle)
        assert out.ahead == expected and handle.stopped


def test_a_mission_and_a_campaign_hold_their_design_and_warm_start_alike():
    ms = Mission(AC, name="m")
    ms.add_phase("cruise", nfe=4)
    campaign = Campaign(AC, name="c")
    d = AC.design
    for problem in (ms, campaign):
        assert isinstance(problem, Problem)
        problem.fix_topology(NS=12, NP=16)
        assert problem.topology_fixed and problem.NS.value == 12.0 and problem.NP.value == 16.0
        with pytest.raises(MissionError, match="whole number of cells"):
            problem.fix_topology(NS=12.5)
        with pytest.raises(MissionError, match="outside the design box"):
            problem.fix_topology(NP=d.NP_max + 1)
        problem.free_topology()
        assert not problem.topology_fixed and (problem.NS.lb, problem.NS.ub) == (d.NS_min, d.NS_max)
        values = problem.values()
        free = np.array([not v.fixed for v in problem._var_list()])
        problem.load_values(np.where(np.isfinite(values), values + 1.0, np.nan))
        assert np.allclose(problem.values(), np.where(free, values + 1.0, values), equal_nan=True)   # fixed ones stay


def test_a_mission_and_a_campaign_answer_with_one_contract():
    # one result type (issue 20): a Mission's Result and a Campaign's CampaignResult are both Answers; the
    # campaign's answer at one design is each mission's own solve there (Campaign.solve's decomposition),
    # so its missions' objectives are the missions' own Results' to the last digit
    import json

    from emodel.mission.problem import Answer

    ms = emodel.build_mission("climb", AC, NS=12, NP=16, nfe=8, mesh="fixed")
    alone = ms.solve()
    campaign = Campaign(AC, NS=12, NP=16)
    campaign.add("climb", nfe=8)
    campaign.optimize("climb")
    together = campaign.solve()
    for answer, problem in ((alone, ms), (together, campaign)):
        assert isinstance(answer, Answer) and answer.problem is problem
        assert answer.ok and answer.status == "optimal"
        assert answer.objective["value"] == answer.summary["objective"]
        assert json.loads(answer.to_json()) == json.loads(json.dumps(answer.to_dict()))
        assert isinstance(answer.warnings(), list) and answer.report()
    assert together.objective["value"] == alone.objective["value"]
    assert together.missions["climb"].objective == alone.objective
    # restore: the answer's values back in its problem after another solve moved them
    kept = together.problem.values()
    campaign.fix_topology(NS=11, NP=16)
    campaign.solve()
    together.restore()
    free = np.array([not v.fixed for v in campaign._var_list()])
    assert np.array_equal(campaign.values()[free], kept[free], equal_nan=True)
