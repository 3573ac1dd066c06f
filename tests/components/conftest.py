import pyomo.environ as pyo
import pytest

import emodel  # noqa: F401  registers SolverFactory('emodel_ipopt')
from emodel import load_aircraft


@pytest.fixture(scope="session")
def ac():
    return load_aircraft("bwb6")


@pytest.fixture(scope="session")
def solve():
    solver = pyo.SolverFactory("emodel_ipopt")

    def run(model):
        if not list(model.component_objects(pyo.Objective)):
            model.feasibility = pyo.Objective(expr=0.0)
        result = solver.solve(model, options={"tol": 1e-12})
        assert pyo.check_optimal_termination(result), result.solver.termination_condition
        return result
    return run
