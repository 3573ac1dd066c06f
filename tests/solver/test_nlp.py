"""emodel.solver.nlp: the scaled NLP IPOPT sees, checked against Pyomo's own evaluation.

For one small model with every kind of row (equalities and inequalities with
the constant on either side, two-sided ones, ranged rows with Param bounds),
scaling factors on variables, rows and the objective, a maximised objective,
a mutable Param, a fixed Var and an eliminated derivative, the translated
callbacks are compared at an arbitrary point with

* values: Pyomo's ``value()`` of the same rows, with the documented scaling
  (x_s = s_x x, g_s = s_g g, F = sense s_f f, sense = -1 for a maximum);
* derivatives: central finite differences of those callbacks (step 1e-6).
"""
import math

import numpy as np
import pyomo.environ as pyo
import pytest
from pyomo.dae import ContinuousSet, DerivativeVar

import emodel  # noqa: F401
from emodel.solver import ModelError, PyomoNLP, forget, translated

SX = {1: 2.0, 2: 0.5, 3: 1.0}          # variable scaling factors
POINT = {1: 1.3, 2: 2.2, 3: -0.7}      # where the callbacks are compared (unscaled)


def _model():
    m = pyo.ConcreteModel()
    m.x = pyo.Var([1, 2, 3], bounds={1: (0, 4), 2: (-1, 3), 3: (None, 2)}, initialize={1: 5.0, 2: 1.0, 3: None})
    m.p = pyo.Param(initialize=1.5, mutable=True)
    m.z = pyo.Var(initialize=0.25)
    m.z.fix()
    m.eq_const_right = pyo.Constraint(expr=m.x[1] * m.x[2] == 2.0)
    m.eq_const_left = pyo.Constraint(expr=3.0 == m.x[1] + m.x[3] ** 2)
    m.eq_both = pyo.Constraint(expr=pyo.exp(m.x[3]) == m.x[2] * m.z)
    m.le_const_right = pyo.Constraint(expr=m.x[1] ** 2 + m.x[2] <= 10.0)
    m.ge_const_left = pyo.Constraint(expr=1.0 <= m.x[2] + m.p * m.x[3])
    m.le_both = pyo.Constraint(expr=m.x[1] <= m.x[2] + 1.0)
    m.ranged = pyo.Constraint(expr=pyo.inequality(m.p - 3.0, m.x[1] - m.x[3], 2 * m.p))
    m.param_rhs = pyo.Constraint(expr=m.x[1] + m.x[2] + m.x[3] == m.p)
    m.obj = pyo.Objective(expr=m.x[1] ** 2 * m.x[2] - pyo.sin(m.x[3]) + m.p, sense=pyo.maximize)
    m.scaling_factor = pyo.Suffix(direction=pyo.Suffix.EXPORT)
    for i, s in SX.items():
        if s != 1.0:
            m.scaling_factor[m.x[i]] = s
    m.scaling_factor[m.eq_const_left] = 4.0
    m.scaling_factor[m.ranged] = 0.1
    m.scaling_factor[m.obj] = 0.5
    return m


ROWS = ["eq_const_right", "eq_const_left", "eq_both", "le_const_right", "ge_const_left", "le_both", "ranged",
        "param_rhs"]
G_SCALE = {"eq_const_left": 4.0, "ranged": 0.1}


def _x_scaled(nlp):
    return np.array([POINT[v.index()] * SX[v.index()] for v in nlp.x_vars])


def _fd(fun, x, h=1e-6):
    columns = []
    for k in range(len(x)):
        step = np.zeros_like(x)
        step[k] = h
        columns.append((np.asarray(fun(x + step)) - np.asarray(fun(x - step))) / (2 * h))
    return np.array(columns).T


def test_decision_vector_parameters_and_bounds():
    m = _model()
    nlp = translated(m)
    assert [v.name for v in nlp.x_vars] == ["x[1]", "x[2]", "x[3]"]
    assert list(nlp.x_scale) == [2.0, 0.5, 1.0]
    assert sorted(o.name for o in nlp.p_objs) == ["p", "z"]
    assert [r.con.name for r in nlp.rows] == ROWS
    assert (nlp.sense, nlp.obj_scale) == (-1.0, 0.5)
    lbx, ubx = nlp.variable_bounds()
    assert list(lbx) == [0.0, -0.5, -math.inf] and list(ubx) == [8.0, 1.5, 2.0]
    lbg, ubg = nlp.constraint_bounds()
    #  constant side moved right: x1 x2 == 2; 4 * (x1 + x3^2 == 3); exp(x3) - x2 z == 0;
    #  x1^2 + x2 <= 10; 1 <= x2 + p x3; x1 - x2 - 1 <= 0; 0.1 * (p - 3 <= x1 - x3 <= 2p); sum == p
    assert list(lbg) == pytest.approx([2.0, 12.0, 0.0, -math.inf, 1.0, -math.inf, -0.15, 1.5])
    assert list(ubg) == pytest.approx([2.0, 12.0, 0.0, 10.0, math.inf, 0.0, 0.3, 1.5])
    # start: the Vars' values, scaled and clipped into the bounds, 0 for a Var without one
    assert list(nlp.initial_point(lbx, ubx)) == [8.0, 0.5, 0.0]
    sizes = nlp.sizes()
    # Jacobian: two variables in each row, three in param_rhs; Hessian's lower triangle: (1, 1) from
    # x1^2, (2, 1) from x1 x2, (3, 3) from sin, exp and x3^2 (z and p are parameters)
    assert {k: sizes[k] for k in ("variables", "eliminated", "parameters", "jacobian_nonzeros",
                                  "hessian_nonzeros")} == {"variables": 3, "eliminated": 0, "parameters": 2,
                                                           "jacobian_nonzeros": 17, "hessian_nonzeros": 3}
    assert sizes["equalities"] + sizes["inequalities"] == 8


def test_an_equality_with_a_param_side_is_an_equality():
    sizes = translated(_model()).sizes()
    assert (sizes["equalities"], sizes["inequalities"]) == (4, 4)


def test_a_new_param_value_moves_the_bounds_and_the_graph_without_retranslation():
    m = _model()
    nlp = translated(m)
    m.p.set_value(2.0)
    assert translated(m) is nlp
    lbg, ubg = nlp.constraint_bounds()
    assert (lbg[6], ubg[6], lbg[7]) == pytest.approx((-0.1, 0.4, 2.0))
    assert list(nlp.parameter_values())[[o.name for o in nlp.p_objs].index("p")] == 2.0


def test_callbacks_are_the_scaled_model_and_its_derivatives():
    m = _model()
    nlp = translated(m)
    fn = nlp.functions()
    p = nlp.parameter_values()
    x = _x_scaled(nlp)
    f, g = fn.eval_fg(x, p)
    for i, value in POINT.items():
        m.x[i].set_value(value)
    assert f == pytest.approx(-0.5 * pyo.value(m.obj), rel=1e-14)      # minimised: -s_f f
    bodies = {"eq_const_right": m.x[1] * m.x[2], "eq_const_left": m.x[1] + m.x[3] ** 2,
              "eq_both": pyo.exp(m.x[3]) - m.x[2] * m.z, "le_const_right": m.x[1] ** 2 + m.x[2],
              "ge_const_left": m.x[2] + m.p * m.x[3], "le_both": m.x[1] - (m.x[2] + 1.0),
              "ranged": m.x[1] - m.x[3], "param_rhs": m.x[1] + m.x[2] + m.x[3]}
    expected = [G_SCALE.get(name, 1.0) * pyo.value(bodies[name]) for name in ROWS]
    assert list(g) == pytest.approx(expected, rel=1e-14)
    # derivatives against finite differences of the callbacks themselves
    grad = fn.eval_grad(x, p)
    assert grad == pytest.approx(_fd(lambda y: fn.eval_fg(y, p)[0], x), rel=1e-7)
    (rows, cols), (hrows, hcols) = fn.structures()
    jac = np.zeros((len(ROWS), 3))
    jac[rows, cols] = fn.eval_jac(x, p)
    assert jac == pytest.approx(_fd(lambda y: fn.eval_fg(y, p)[1], x), rel=1e-7, abs=1e-9)
    lam, sigma = np.linspace(-1.0, 2.0, len(ROWS)), 0.7
    hess = np.zeros((3, 3))
    hess[hrows, hcols] = fn.eval_hess(x, lam, sigma)
    assert np.all(hrows >= hcols)                                      # the lower triangle

    def lagrangian_gradient(y):
        J = np.zeros((len(ROWS), 3))
        J[rows, cols] = fn.eval_jac(y, p)
        return sigma * fn.eval_grad(y, p) + J.T @ lam
    full = _fd(lagrangian_gradient, x)
    assert np.tril(hess) == pytest.approx(np.tril(full), rel=1e-6, abs=1e-8)


def test_solution_multipliers_are_unscaled_in_pyomos_convention():
    """dual = d objective / d rhs and zL = d objective / d lb, here for a maximum with scaled rows:
    checked against finite differences of the re-solved optimum."""
    def build(rhs=4.0, lb=0.5):
        m = pyo.ConcreteModel()
        m.x = pyo.Var([1, 2], bounds=(lb, 10), initialize=1.0)
        m.c = pyo.Constraint(expr=m.x[1] + 2 * m.x[2] <= rhs)
        m.obj = pyo.Objective(expr=pyo.log(m.x[1]) + 0.1 * m.x[2], sense=pyo.maximize)
        m.scaling_factor = pyo.Suffix(direction=pyo.Suffix.EXPORT)
        m.scaling_factor[m.c] = 3.0
        m.scaling_factor[m.obj] = 7.0
        m.scaling_factor[m.x[1]] = 0.25
        m.dual = pyo.Suffix(direction=pyo.Suffix.IMPORT)
        m.ipopt_zL_out = pyo.Suffix(direction=pyo.Suffix.IMPORT)
        m.ipopt_zU_out = pyo.Suffix(direction=pyo.Suffix.IMPORT)
        return m
    solver = pyo.SolverFactory("emodel_ipopt")

    def optimum(**kw):
        m = build(**kw)
        solver.solve(m, options={"tol": 1e-12})
        return m
    m = optimum()
    # max log x1 + 0.1 x2 s.t. x1 + 2 x2 <= 4, x >= 0.5: x2 at its bound, x1 = 3 (by hand: 1/x1 > 0.05)
    assert (pyo.value(m.x[1]), pyo.value(m.x[2])) == pytest.approx((3.0, 0.5), abs=1e-7)
    h = 1e-5
    d_rhs = (pyo.value(optimum(rhs=4 + h).obj) - pyo.value(optimum(rhs=4 - h).obj)) / (2 * h)
    d_lb = (pyo.value(optimum(lb=0.5 + h).obj) - pyo.value(optimum(lb=0.5 - h).obj)) / (2 * h)
    assert m.dual[m.c] == pytest.approx(d_rhs, rel=1e-5)              # = 1/3
    assert m.ipopt_zL_out[m.x[2]] == pytest.approx(d_lb, rel=1e-4)     # 0.1 - 2/3 < 0: the bound costs
    assert abs(m.ipopt_zU_out[m.x[1]]) < 1e-7


def test_warm_multipliers_invert_the_reported_ones():
    m = _model()
    m.dual = pyo.Suffix(direction=pyo.Suffix.IMPORT_EXPORT)
    m.ipopt_zL_in = pyo.Suffix(direction=pyo.Suffix.EXPORT)
    m.ipopt_zU_in = pyo.Suffix(direction=pyo.Suffix.EXPORT)
    nlp = translated(m)
    lam_s = np.linspace(0.5, -1.0, len(ROWS))
    zl_s, zu_s = np.array([0.1, 0.2, 0.3]), np.array([0.4, 0.5, 0.6])
    duals = dict(nlp.constraint_duals(_x_scaled(nlp), nlp.parameter_values(), lam_s))
    for c, value in duals.items():
        m.dual[c] = value
    zl, zu = nlp.bound_multipliers(zl_s, zu_s)
    for v, lo, up in zip(nlp.x_vars, zl, zu):
        m.ipopt_zL_in[v], m.ipopt_zU_in[v] = lo, up
    lam, zl_back, zu_back = nlp.warm_multipliers()
    assert lam == pytest.approx(lam_s, rel=1e-14)
    assert zl_back == pytest.approx(zl_s, rel=1e-14) and zu_back == pytest.approx(zu_s, rel=1e-14)
    # the convention itself: dual = -sense * lam * s_g / s_f  (sense = -1, s_f = 0.5)
    assert [duals[m.component(n)] for n in ROWS] == pytest.approx(
        [lam_s[k] * G_SCALE.get(n, 1.0) / 0.5 for k, n in enumerate(ROWS)], rel=1e-14)
    assert list(zl) == pytest.approx([-v * s / 0.5 for v, s in zip(zl_s, (2.0, 0.5, 1.0))], rel=1e-14)
    assert list(zu) == pytest.approx([v * s / 0.5 for v, s in zip(zu_s, (2.0, 0.5, 1.0))], rel=1e-14)


def test_without_suffixes_there_is_no_warm_start():
    nlp = translated(_model())
    assert nlp.warm_multipliers() == (None, None, None)


def _ode_model():
    m = pyo.ConcreteModel()
    m.t = ContinuousSet(bounds=(0, 1))
    m.x = pyo.Var(m.t, initialize=1.0)
    m.u = pyo.Var(m.t, initialize=0.5, bounds=(-2, 2))
    m.dx = DerivativeVar(m.x, wrt=m.t)
    m.ode = pyo.Constraint(m.t, rule=lambda m, t: m.dx[t] == -m.x[t] + m.u[t] ** 2)
    pyo.TransformationFactory("emodel.trapezoidal").apply_to(m, wrt=m.t, nfe=4)
    m.x[0].fix(1.0)
    m.obj = pyo.Objective(expr=sum(m.u[t] ** 2 for t in m.t) + (m.x[1] - 0.5) ** 2)
    return m


def test_derivatives_are_substituted_and_recovered():
    m = _ode_model()
    nlp = translated(m)
    assert len(nlp.e_vars) == 5 and all(v.parent_component() is m.dx for v in nlp.e_vars)
    assert nlp.def_cons == [m.ode[t] for t in m.t]
    assert nlp.sizes()["eliminated"] == 5
    x = np.array([0.3 + 0.1 * k for k in range(len(nlp.x_vars))])
    p = nlp.parameter_values()
    values = pyo.ComponentMap(nlp.primal_values(x, p))
    for t in m.t:           # dx = -x + u^2 at the point x
        state = 1.0 if t == 0 else values[m.x[t]]
        assert values[m.dx[t]] == pytest.approx(-state + values[m.u[t]] ** 2, rel=1e-14)
    full = PyomoNLP(m, eliminate=False)
    assert len(full.x_vars) == len(nlp.x_vars) + 5 and not full.e_vars
    assert len(full.rows) == len(nlp.rows) + 5


def test_a_bounded_derivative_is_not_eliminated():
    m = _ode_model()
    for t in m.t:
        m.dx[t].setlb(-10)
    assert not translated(m).e_vars


def test_structure_changes_are_seen():
    m = _model()
    nlp = translated(m)
    assert nlp.is_current(m) and not nlp.is_current(_model())
    changes = [
        lambda m: m.x[3].fix(0.1),                        # a decision variable fixed
        lambda m: m.z.unfix(),                            # a parameter freed
        lambda m: m.le_both.deactivate(),                 # a row fewer
        lambda m: m.add_component("extra", pyo.Constraint(expr=m.x[1] >= 0.1)),   # a row more
        lambda m: m.eq_both.set_value(pyo.exp(m.x[3]) == m.x[2]),                 # a row replaced
        lambda m: setattr(m.obj, "sense", pyo.minimize),  # the sense
        lambda m: m.obj.set_value(m.x[1]),                # the objective's expression
        lambda m: (m.obj.deactivate(), m.add_component("o2", pyo.Objective(expr=m.x[2]))),
        lambda m: m.scaling_factor.__setitem__(m.x[3], 3.0),                      # a new factor
    ]
    for change in changes:
        m = _model()
        nlp = translated(m)
        change(m)
        assert not nlp.is_current(m)
        assert translated(m) is not nlp
    m = _model()
    nlp = translated(m)
    forget(m)
    assert translated(m) is not nlp
    assert translated(m, eliminate=False).eliminate is False


def _hs071():
    m = pyo.ConcreteModel()
    m.x = pyo.Var([1, 2, 3, 4], bounds=(1, 5), initialize={1: 1, 2: 5, 3: 5, 4: 1})
    m.prod = pyo.Constraint(expr=m.x[1] * m.x[2] * m.x[3] * m.x[4] >= 25)
    m.sq = pyo.Constraint(expr=sum(m.x[i] ** 2 for i in m.x) == 40)
    m.obj = pyo.Objective(expr=m.x[1] * m.x[4] * (m.x[1] + m.x[2] + m.x[3]) + m.x[3])
    m.dual = pyo.Suffix(direction=pyo.Suffix.IMPORT)
    m.ipopt_zL_out = pyo.Suffix(direction=pyo.Suffix.IMPORT)
    m.ipopt_zU_out = pyo.Suffix(direction=pyo.Suffix.IMPORT)
    return m


def test_a_pinned_var_fixed_is_held_by_its_bounds_in_the_same_translation():
    """HS071 (Hock and Schittkowski problem 71: f* = 17.014017 at x1 = 1, its lower bound) is
    unchanged by fixing x1 at 1.  With x1 pinned, fixing and freeing it reuse one translation, and
    the fixed solve is the parameter route's: the same iterations, objective and multipliers, the
    fixed value kept exactly, no bound multipliers for it."""
    from emodel.solver import pin

    solver = pyo.SolverFactory("emodel_ipopt")
    models = []
    for pinned in (False, True):
        m = _hs071()
        m.scaling_factor = pyo.Suffix(direction=pyo.Suffix.EXPORT)
        m.scaling_factor[m.x[1]] = 3.0   # (0.1 * 3) / 3 is 0.10000000000000002 in floating point
        if pinned:
            pin(m, [m.x[1]])
            nlp = translated(m)   # with x1 free
        m.x[1].fix(1.0)
        models.append((m, solver.solve(m)))
    (plain, ref), (m, res) = models
    assert translated(m) is nlp and sorted(v.name for v in nlp.x_vars) == ["x[1]", "x[2]", "x[3]", "x[4]"]
    assert res.solver.iterations == ref.solver.iterations
    assert pyo.value(m.obj) == pytest.approx(pyo.value(plain.obj), rel=1e-12)
    assert pyo.value(m.obj) == pytest.approx(17.014017, abs=1e-6)
    assert m.dual[m.sq] == pytest.approx(plain.dual[plain.sq], rel=1e-9)
    assert res.problem.number_of_variables == ref.problem.number_of_variables == 3   # IPOPT's count
    assert m.x[1] not in m.ipopt_zL_out and m.x[1] not in m.ipopt_zU_out
    m.x[1].unfix()
    free = solver.solve(m)
    assert translated(m) is nlp and free.problem.number_of_variables == 4
    assert pyo.value(m.obj) == pytest.approx(17.014017, abs=1e-6)
    m.x[1].fix(0.1)   # outside HS071's box: only the value kept matters here
    solver.solve(m)
    assert translated(m) is nlp and m.x[1].value == 0.1
    m.x[2].fix(4.0)   # a Var that is not pinned, fixed: a new structure
    assert translated(m) is not nlp


def test_model_errors_name_the_component():
    m = _model()
    m.x[2].setlb(5)
    with pytest.raises(ModelError, match=r"^variable 'x\[2\]' has lower bound 5\.0 > upper bound 3\.0$"):
        translated(m).variable_bounds()
    m = _model()
    m.p.set_value(-4.0)     # ranged: p - 3 = -7 <= x1 - x3 <= 2p = -8
    with pytest.raises(ModelError, match=r"^constraint 'ranged' has lower bound -7\.0 > upper bound -8\.0$"):
        translated(m).constraint_bounds()
    for bad in (-1.0, math.inf, 0.0):
        m = _model()
        m.scaling_factor[m.x[3]] = bad
        with pytest.raises(ModelError, match=r"^scaling_factor of 'x\[3\]' must be positive and finite, got "):
            translated(m)
    m = _model()
    m.bad = pyo.Constraint(expr=pyo.inequality(m.x[1], m.x[2], 3.0))
    with pytest.raises(ModelError, match=r"^constraint 'bad': the bounds of a ranged constraint must not "
                                         r"contain variables$"):
        translated(m)


def test_a_non_finite_eliminated_definition_names_the_rows_it_reaches():
    """dx[0.5] = log(u) with u = -1 is substituted into both trapezoid rows next to it."""
    m = _ode_model()
    m.ode[0.5].set_value(m.dx[0.5] == pyo.log(m.u[0.5]))
    m.u[0.5].set_value(-1.0)
    with pytest.raises(ModelError, match=r"^constraint 'dx_disc_eq\[0\.5\]' evaluates to nan at the starting "
                                         r"point: .* \(1 more constraints too\)$"):
        pyo.SolverFactory("emodel_ipopt").solve(m)


def test_a_definition_through_another_definition_is_substituted_to_the_end():
    """dy = 2 dx + x with dx = -x + u^2: both derivatives are eliminated, dy's definition refers to
    dx's, and the recovered dy is 2 (-x + u^2) + x."""
    m = pyo.ConcreteModel()
    m.t = ContinuousSet(bounds=(0, 1))
    m.x = pyo.Var(m.t, initialize=1.0)
    m.y = pyo.Var(m.t, initialize=0.0)
    m.u = pyo.Var(m.t, initialize=0.5, bounds=(-2, 2))
    m.dx = DerivativeVar(m.x, wrt=m.t)
    m.dy = DerivativeVar(m.y, wrt=m.t)
    m.ode = pyo.Constraint(m.t, rule=lambda m, t: m.dx[t] == -m.x[t] + m.u[t] ** 2)
    m.ode_y = pyo.Constraint(m.t, rule=lambda m, t: m.dy[t] == 2 * m.dx[t] + m.x[t])
    pyo.TransformationFactory("emodel.trapezoidal").apply_to(m, wrt=m.t, nfe=4)
    m.x[0].fix(1.0)
    m.y[0].fix(0.0)
    m.obj = pyo.Objective(expr=sum(m.u[t] ** 2 for t in m.t) + (m.y[1] - 0.5) ** 2)
    nlp = translated(m)
    assert len(nlp.e_vars) == 10
    x = np.array([0.3 + 0.05 * k for k in range(len(nlp.x_vars))])
    values = pyo.ComponentMap(nlp.primal_values(x, nlp.parameter_values()))
    for t in m.t:
        state = 1.0 if t == 0 else values[m.x[t]]
        dx = -state + values[m.u[t]] ** 2
        assert values[m.dy[t]] == pytest.approx(2 * dx + state, rel=1e-14)
