"""Backend 'ipopt' (emodel's callbacks on CasADi's libipopt, emodel/solver/ipopt_c.py) against CasADi's nlpsol.

Both run the same Ipopt and MUMPS on bitwise the same derivatives, so they
must agree exactly: the same iterations, the objective to 1e-8 relative, the
same multipliers.  A difference means the binding hands IPOPT something else
(the Hessian's triangle or order, bounds, options, warm start).  Nothing is
timed here; scripts/bench_speed.py measures the speed.
"""
import os
import sys

import casadi as ca
import numpy as np
import pyomo.environ as pyo
import pytest

import emodel  # noqa: F401
from emodel.solver import ModelError, backends, ipopt_c, translated
from emodel.solver.nlp import NLPFunctions
from tests.solver.models import double_integrator, hs071

TC = pyo.TerminationCondition
solver = pyo.SolverFactory("emodel_ipopt")


def _with_suffixes(m):
    for name, direction in (("dual", pyo.Suffix.IMPORT_EXPORT),
                            ("ipopt_zL_out", pyo.Suffix.IMPORT), ("ipopt_zU_out", pyo.Suffix.IMPORT),
                            ("ipopt_zL_in", pyo.Suffix.EXPORT), ("ipopt_zU_in", pyo.Suffix.EXPORT)):
        if m.component(name) is None:
            m.add_component(name, pyo.Suffix(direction=direction))
    return m


def _maximised_hs071():
    m = hs071()
    m.obj.deactivate()
    m.obj2 = pyo.Objective(expr=-m.obj.expr, sense=pyo.maximize)
    return m


def _max_range(nfe=30):
    from missions.max_range import build

    ms = build(emodel.load_aircraft("bwb6"), NS=10, NP=6, nfe=nfe)
    ms.initialize()
    return ms.model


MODELS = {
    "hs071": hs071,
    "hs071_maximised": _maximised_hs071,
    "double_integrator": lambda: double_integrator(40),
    "max_range_nfe30": _max_range,
}


def _solve(make, backend, **kw):
    m = _with_suffixes(make())
    res = solver.solve(m, backend=backend, **kw)
    return m, res


@pytest.mark.parametrize("name", MODELS)
def test_same_iterations_objective_and_multipliers_as_nlpsol(name):
    opts = {"tol": 1e-10}
    a, ra = _solve(MODELS[name], "ipopt", options=opts)
    b, rb = _solve(MODELS[name], "casadi", options=opts)
    assert ra.solver.termination_condition == rb.solver.termination_condition == TC.optimal
    assert ra.solver.iterations == rb.solver.iterations
    assert ra.solver.objective == pytest.approx(rb.solver.objective, rel=1e-8)
    cons_a = list(a.component_data_objects(pyo.Constraint, active=True))
    cons_b = list(b.component_data_objects(pyo.Constraint, active=True))
    assert np.allclose([a.dual[c] for c in cons_a], [b.dual[c] for c in cons_b], rtol=1e-6, atol=1e-9)
    # nlpsol merges zL and zU into one lam_x, so on inactive bounds (zL, zU ~ mu / slack
    # ~ 1e-9 at tol 1e-10) it reports 0 where IPOPT has a tiny value: compare at 1e-6 of the largest.
    vars_a, vars_b = translated(a).x_vars, translated(b).x_vars
    for suffix in ("ipopt_zL_out", "ipopt_zU_out"):
        za = np.array([getattr(a, suffix)[v] for v in vars_a])
        zb = np.array([getattr(b, suffix)[v] for v in vars_b])
        assert np.allclose(za, zb, rtol=1e-6, atol=1e-6 * max(1.0, np.abs(zb).max()))


def test_hessian_and_jacobian_reach_ipopt_as_nlpsol_passes_them():
    """The upper triangle in column order, like nlpsol's ``nlp_hess_l``: handing MUMPS
    the lower triangle changes its rounding (max_range at nfe 480: 207 iterations
    against nlpsol's 197, measured)."""
    m = double_integrator(10)
    nlp = translated(m)
    ev = backends._CInterfaceEvaluator(nlp.functions())
    ref = ca.nlpsol("ref", "ipopt", {"x": nlp.x_sym, "p": nlp.p_sym, "f": nlp.f_min, "g": nlp.g},
                    {"ipopt.print_level": 0, "print_time": False})
    hess_rows, hess_cols = ref.get_function("nlp_hess_l").sparsity_out(0).get_triplet()
    jac_rows, jac_cols = ref.get_function("nlp_jac_g").sparsity_out(1).get_triplet()
    assert ev.hess_structure[0].tolist() == hess_rows and ev.hess_structure[1].tolist() == hess_cols
    assert ev.jac_structure[0].tolist() == jac_rows and ev.jac_structure[1].tolist() == jac_cols
    # and the values follow the structure: the evaluator's Hessian equals nlpsol's at a random point
    fn = nlp.functions()
    fn.set_parameters(nlp.parameter_values())
    rng = np.random.default_rng(1)
    x, lam = rng.standard_normal(fn.nx), rng.standard_normal(fn.ng)
    out = np.empty(len(hess_rows))
    ev.hessian(x, True, 0.7, lam, out)
    expected = ref.get_function("nlp_hess_l")(x, nlp.parameter_values(), 0.7, lam)
    assert out.tolist() == np.asarray(expected.nonzeros()).tolist()


def test_the_library_is_casadis_libipopt_and_the_one_nlpsol_uses(capfd):
    path = ipopt_c.library_path()
    assert os.path.dirname(path) == os.path.dirname(ca.__file__)
    version = ipopt_c.version()   # None for casadi 3.6.0, whose libipopt does not export it
    solver.solve(hs071(), backend="ipopt", tee=True)
    banner_ipopt = [line for line in capfd.readouterr().out.splitlines() if line.startswith("This is Ipopt version")]
    solver.solve(hs071(), backend="casadi", tee=True)
    banner_casadi = [line for line in capfd.readouterr().out.splitlines() if line.startswith("This is Ipopt version")]
    assert banner_ipopt == banner_casadi
    assert banner_ipopt[0].startswith("This is Ipopt version ")
    if version is not None:
        assert banner_ipopt[0].startswith("This is Ipopt version {}.{}.{}, running with linear solver".format(*version))
    if sys.platform.startswith("linux"):
        with open("/proc/self/maps") as maps:
            loaded = {line.split()[-1] for line in maps if "libipopt" in line and "casadi" in line}
        assert loaded == {os.path.realpath(path)}   # one copy, shared with CasADi's nlpsol plugin


def test_options_are_honoured_and_bad_ones_named(capfd):
    res = solver.solve(hs071(), backend="ipopt", options={"max_iter": 3})
    assert res.solver.termination_condition == TC.maxIterations
    assert res.solver.iterations > 0
    assert capfd.readouterr().out == ""          # not tee: print_level 0, no banner
    loose = solver.solve(hs071(), backend="ipopt", options={"tol": 1e-2, "mu_strategy": "adaptive"})
    tight = solver.solve(hs071(), backend="ipopt", options={"tol": 1e-12, "mu_strategy": "adaptive"})
    assert loose.solver.iterations < tight.solver.iterations
    with pytest.raises(ValueError, match=r"IPOPT rejected option no_such_option=1"):
        solver.solve(hs071(), backend="ipopt", options={"no_such_option": 1})
    with pytest.raises(ValueError, match=r"IPOPT rejected option max_iter='3'"):
        solver.solve(hs071(), backend="ipopt", options={"max_iter": "3"})
    with pytest.raises(TypeError, match=r"IPOPT option 'tol': value \[1e-08\] must be a str, int or float"):
        solver.solve(hs071(), backend="ipopt", options={"tol": [1e-8]})


def test_return_status_maps_to_pyomos_termination_condition():
    m = pyo.ConcreteModel()
    m.x = pyo.Var(bounds=(0, 1), initialize=0.5)
    m.c = pyo.Constraint(expr=m.x**2 >= 4)  # x <= 1 cannot reach x^2 >= 4
    m.obj = pyo.Objective(expr=m.x)
    res = solver.solve(m, backend="ipopt")
    assert res.solver.termination_condition == TC.infeasible
    assert res.solver.return_code == "Infeasible_Problem_Detected"
    res = solver.solve(double_integrator(200), backend="ipopt", options={"max_wall_time": 1e-6})
    assert res.solver.termination_condition == TC.maxTimeLimit


def test_tee_prints_ipopts_log(capfd):
    solver.solve(hs071(), backend="ipopt", tee=True)
    out = capfd.readouterr().out
    assert "iter    objective    inf_pr" in out
    assert "EXIT: Optimal Solution Found." in out


def test_warm_start_takes_the_iterations_nlpsol_takes():
    warm_opts = {"warm_start_init_point": "yes", "mu_init": 1e-8, "warm_start_bound_push": 1e-9,
                 "warm_start_mult_bound_push": 1e-9, "warm_start_slack_bound_push": 1e-9}
    iterations = {}
    for backend in ("ipopt", "casadi"):
        m = _with_suffixes(double_integrator(40))
        m.x[m.t.last()].setub(0.9)    # a bound that is active at the optimum, so zU matters
        m.end_x.deactivate()
        cold = solver.solve(m, backend=backend).solver.iterations
        m.ipopt_zL_in.update(m.ipopt_zL_out)
        m.ipopt_zU_in.update(m.ipopt_zU_out)
        iterations[backend] = (cold, solver.solve(m, backend=backend, options=warm_opts).solver.iterations)
    assert iterations["ipopt"] == iterations["casadi"]
    cold, warm = iterations["ipopt"]
    assert warm < cold / 2


def test_start_point_errors_name_the_constraint():
    m = pyo.ConcreteModel()
    m.x = pyo.Var(initialize=0.0)          # sqrt is finite at 0, its derivative is not
    m.c = pyo.Constraint(expr=pyo.sqrt(m.x) >= 0.5)
    m.obj = pyo.Objective(expr=m.x)
    with pytest.raises(ModelError, match=r"derivative of constraint 'c' is inf"):
        solver.solve(m, backend="ipopt")
    m.x.set_value(-1.0)
    with pytest.raises(ModelError, match=r"constraint 'c'.*nan.*starting point"):
        solver.solve(m, backend="ipopt")


def test_nan_jacobian_mid_solve_stops_ipopt_instead_of_crashing(monkeypatch):
    """CasADi's libipopt dies of a bus error on a NaN Jacobian entry (reproduced);
    the guard must stop it with a message.  The NaN is injected at the 4th Jacobian
    of HS071 (which takes 8 iterations), after IPOPT has taken steps."""
    calls = []
    real = NLPFunctions.eval_jac

    def poisoned(self, x, p=None):
        calls.append(1)
        values = real(self, x, p)
        if len(calls) == 4:
            values[0] = np.nan
        return values

    monkeypatch.setattr(NLPFunctions, "eval_jac", poisoned)
    res = solver.solve(hs071(), backend="ipopt")
    assert res.solver.termination_condition == TC.error
    assert res.solver.message == "Invalid number: constraint Jacobian is not finite"
    assert res.solver.iterations > 0


class _Quadratic:
    """min (x0 - 2)^2 + (x1 - 1)^2  s.t.  x0 + x1 <= 2: x* = (1.5, 0.5), f* = 0.5, lambda* = 1 (by hand)."""

    def __init__(self, fail_in=None):
        self.fail_in, self.iterations = fail_in, None

    def objective(self, x, new_x):
        return float((x[0] - 2) ** 2 + (x[1] - 1) ** 2)

    def gradient(self, x, new_x, out):
        out[:] = (2 * (x[0] - 2), 2 * (x[1] - 1))

    def constraints(self, x, new_x, out):
        out[0] = x[0] + x[1]

    def jacobian(self, x, new_x, out):
        out[:] = 1.0

    def hessian(self, x, new_x, sigma, lam, out):
        if self.fail_in == "hessian" and self.iterations == 2:
            raise RuntimeError("hessian failed on purpose")
        out[:] = 2 * sigma

    def intermediate(self, alg_mod, iter_count):
        self.iterations = iter_count


def _quadratic_problem(evaluator):
    p = ipopt_c.Problem(2, 1, ([-10.0, -10.0], [10.0, 10.0]), ([-1e20], [2.0]), ([0, 0], [0, 1]),
                        ([0, 1], [0, 1]), evaluator)
    p.add_option("print_level", 0)
    p.add_option("sb", "yes")
    p.add_option("tol", 1e-10)
    return p


def test_binding_solves_a_problem_known_by_hand():
    p = _quadratic_problem(_Quadratic())
    status, x, g, f, lam, zl, zu = p.solve([0.0, 0.0])
    p.close()
    assert status == 0
    # IPOPT relaxes bounds by bound_relax_factor = 1e-8 (relative): x0 + x1 = 2 + 2e-8
    assert x == pytest.approx([1.5, 0.5], abs=1e-7)
    assert g == pytest.approx([2.0], abs=1e-7)
    assert f == pytest.approx(0.5, abs=1e-7)
    assert lam == pytest.approx([1.0], abs=1e-7)
    assert np.all(np.abs(zl) < 1e-7) and np.all(np.abs(zu) < 1e-7)


def test_an_exception_in_a_callback_stops_ipopt_and_is_raised():
    ev = _Quadratic(fail_in="hessian")
    p = _quadratic_problem(ev)
    with pytest.raises(RuntimeError, match="hessian failed on purpose"):
        p.solve([0.0, 0.0])
    assert ev.iterations == 2
    p.close()


def test_ctrl_c_during_ipopt_raises_keyboardinterrupt_and_restores_the_handler():
    """A SIGINT that arrives while IPOPT runs (sent here from inside the first iteration's callback,
    where a user's Ctrl-C lands) stops IPOPT at the next iteration and comes out of solve() as a
    KeyboardInterrupt: never as a failed evaluation of the point (which ctypes would make of an
    exception raised on a callback's entry), and Python's own handler is back afterwards."""
    import os
    import signal

    class Interrupted(_Quadratic):
        handlers = []

        def intermediate(self, alg_mod, iter_count):
            super().intermediate(alg_mod, iter_count)
            if iter_count == 1:
                # while IPOPT runs, SIGINT only records (Python's handler would raise wherever it lands)
                self.handlers.append(signal.getsignal(signal.SIGINT))
                os.kill(os.getpid(), signal.SIGINT)

    # as in a terminal (a background job, e.g. CI under nohup ... &, starts with SIGINT ignored)
    launcher = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        ev = Interrupted()
        p = _quadratic_problem(ev)
        with pytest.raises(KeyboardInterrupt):
            p.solve([0.0, 0.0])
        assert ev.iterations <= 2
        assert ev.handlers and ev.handlers[0] is not signal.default_int_handler
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        p.close()
    finally:
        signal.signal(signal.SIGINT, launcher)


def test_an_ignored_sigint_stays_ignored_during_ipopt():
    """A sweep worker ignores SIGINT (the parent handles Ctrl-C): IPOPT runs leave that as it is."""
    import signal

    class Watch(_Quadratic):
        handlers = []

        def intermediate(self, alg_mod, iter_count):
            super().intermediate(alg_mod, iter_count)
            self.handlers.append(signal.getsignal(signal.SIGINT))

    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        ev = Watch()
        p = _quadratic_problem(ev)
        assert p.solve([0.0, 0.0])[0] == 0
        p.close()
        assert ev.handlers and all(h is signal.SIG_IGN for h in ev.handlers)
    finally:
        signal.signal(signal.SIGINT, before)
