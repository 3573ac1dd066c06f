"""A Pyomo model as a CasADi NLP: decision vector, parameters, scaling, eliminations.

``PyomoNLP(model)`` walks the active model once:

* free Vars that appear in an active constraint or the objective become the
  decision vector ``x`` (scaled by the ``scaling_factor`` Suffix: the solver
  works on ``x_s = s_x x``);
* fixed Vars and mutable Params become the parameter vector ``p``; their
  values are read at every solve, so re-solving after a change costs no
  translation;
* a Var listed in an ``emodel_pinned`` Suffix stays in ``x`` when it is fixed,
  with both bounds at its value (IPOPT's ``fixed_variable_treatment =
  make_parameter`` takes it out of the problem it solves): fixing and freeing
  it then need no new translation.  Branch and bound pins its integer
  variables, so its relaxations and its fixed points share one translation;
* an equation ``dxdt[t] == rhs`` whose left side is an unbounded element of
  a (discretised) DerivativeVar *defines* that variable: it is substituted
  into every other expression, so IPOPT sees the smaller NLP a hand-written
  transcription would give.  Its value and multiplier are recovered after
  the solve.

The solver sees  min s_f F(x)  s.t.  lbg <= s_g g(x) <= ubg,  lbx <= x <= ubx,
with F = f (minimise) or -f (maximise).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
from pyomo.core.base.suffix import Suffix
from pyomo.core.expr.numvalue import native_numeric_types
from pyomo.core.expr.relational_expr import (
    EqualityExpression,
    InequalityExpression,
    RangedExpression,
)
from pyomo.dae import DerivativeVar

from emodel import pyo
from emodel.solver.translate import TranslationError, Translator, div, sub

INF = math.inf


class ModelError(ValueError):
    """The model cannot be handed to IPOPT as it stands (message names the component)."""


def _is_constant_side(expr) -> bool:
    return expr.__class__ in native_numeric_types or not expr.is_potentially_variable()


PINNED = "emodel_pinned"   # the Suffix of the Vars kept in x when fixed (module docstring)


def _suffix_items(model, name):
    """(component, value) of every active Suffix called ``name`` in the model's active blocks."""
    for block in model.block_data_objects(active=True, descend_into=True):
        suffix = block.component(name)
        if suffix is not None and isinstance(suffix, Suffix) and suffix.active:
            yield from suffix.items()


def _pinned(model) -> frozenset[int]:
    """id of every VarData an ``emodel_pinned`` Suffix lists (an indexed Var: each of its elements)."""
    ids = set()
    for comp, value in _suffix_items(model, PINNED):
        if value:
            ids.update(id(v) for v in (comp.values() if comp.is_indexed() else (comp,)))
    return frozenset(ids)


def pin(model, variables) -> None:
    """Keep ``variables`` (VarData) in the NLP's decision vector when they are fixed (``emodel_pinned``,
    module docstring): fixing and freeing them reuses one translation."""
    suffix = model.component(PINNED)
    if suffix is None:
        suffix = Suffix(direction=Suffix.LOCAL)
        model.add_component(PINNED, suffix)
    for v in variables:
        suffix[v] = 1


def _scaling_factors(model) -> dict[int, float]:
    """id(component or component data) -> factor, from every active ``scaling_factor`` Suffix."""
    factors: dict[int, float] = {}
    for comp, value in _suffix_items(model, "scaling_factor"):
        if value is None:
            continue
        value = float(value)
        if not (value > 0 and math.isfinite(value)):
            raise ModelError(f"scaling_factor of {comp.name!r} must be positive and finite, got {value}")
        factors[id(comp)] = value
    return factors


def _factor(factors, data) -> float:
    """Factor of a component data: its own entry, else its indexed parent's, else 1."""
    f = factors.get(id(data))
    if f is None and data.parent_component() is not data:
        f = factors.get(id(data.parent_component()))
    return 1.0 if f is None else f


def _active_constraints(model) -> list:
    out = []
    for comp in model.component_objects(pyo.Constraint, active=True, descend_into=True):
        if comp.is_indexed():
            out.extend(c for c in comp.values() if c.active)
        else:
            out.append(comp)
    return out


class _Symbols:
    """Scalar SX symbols made in chunks (one CasADi call per chunk, not per symbol), each chunk
    as large as all before it (64, 64, 128, ...): at most half of them go unused."""

    FIRST = 64

    def __init__(self, prefix):
        self.prefix = prefix
        self.items: list = []
        self._free: list = []

    def new(self):
        if not self._free:
            block = ca.SX.sym(f"{self.prefix}{len(self.items)}_", max(self.FIRST, len(self.items)))
            self._free = ca.vertsplit(block)[::-1]
        s = self._free.pop()
        self.items.append(s)
        return s


@dataclass
class _Row:
    """One constraint: lower <= body <= upper (bounds may be Pyomo expressions of Params)."""

    con: object
    expr: object
    lower: object
    upper: object


class PyomoNLP:
    """The translated NLP of one Pyomo model (see module docstring)."""

    def __init__(self, model, eliminate: bool = True):
        t0 = time.perf_counter()
        self.model = model
        self.eliminate = eliminate
        objectives = list(model.component_data_objects(pyo.Objective, active=True, descend_into=True))
        if not objectives:
            raise ModelError(f"model {model.name!r} has no active Objective; add one (or a constant objective for a feasibility problem)")
        if len(objectives) > 1:
            names = ", ".join(o.name for o in objectives[:5])
            raise ModelError(f"model {model.name!r} has {len(objectives)} active Objectives ({names}); deactivate all but one")
        self.objective = objectives[0]
        self.objective_expr = self.objective.expr
        self.sense = 1.0 if self.objective.sense == pyo.minimize else -1.0

        factors = _scaling_factors(model)
        self._factors_key = tuple(sorted(factors.items()))
        self.obj_scale = _factor(factors, self.objective)

        constraints = _active_constraints(model)
        self._structure = [(c, c.expr) for c in constraints]

        # Defining equations dxdt[t] == rhs (found before translation so that
        # the defined variable keeps an unscaled symbol that can be substituted).
        defining: dict[int, tuple] = {}
        if eliminate:
            for c, e in self._structure:
                if e.__class__ is not EqualityExpression:
                    continue
                lhs, rhs = e.args
                for var, other in ((lhs, rhs), (rhs, lhs)):
                    if (getattr(var, "is_variable_type", None) and var.is_variable_type()
                            and not var.fixed and id(var) not in defining
                            and isinstance(var.parent_component(), DerivativeVar)
                            and var.lb is None and var.ub is None):
                        defining[id(var)] = (c, var, other)
                        break

        self.x_vars: list = []        # decision variables (Pyomo VarData), in NLP order
        self.x_scale: list[float] = []
        self.p_objs: list = []        # fixed VarData and mutable ParamData
        self.e_vars: list = []        # eliminated (defined) variables
        x_syms, e_syms, p_syms = _Symbols("x"), _Symbols("e"), _Symbols("p")
        leaf_of: dict[int, object] = {}

        pinned = self._pinned = _pinned(model)

        def leaf(obj):
            key = id(obj)
            sym = leaf_of.get(key)
            if sym is not None:
                return sym
            if obj.is_parameter_type() or (obj.fixed and key not in pinned):
                s = p_syms.new()
                self.p_objs.append(obj)
            elif key in defining:
                s = e_syms.new()
                self.e_vars.append(obj)
            else:
                s = x_syms.new()
                self.x_vars.append(obj)
                sx = _factor(factors, obj) if factors else 1.0
                self.x_scale.append(sx)
                if sx != 1.0:
                    s = div(s, sx)
            leaf_of[key] = s
            return s

        tr = Translator(leaf)

        tr.where = self.objective
        f = tr(self.objective_expr)

        # Definitions first: a defined variable met before (or inside) its own
        # definition is kept as an ordinary variable and equation.
        defs: dict[int, object] = {}  # id(var) -> translated rhs
        self.def_cons: list = []
        for key, (c, var, other) in defining.items():
            seen = key in leaf_of
            tr.where = c
            rhs = tr(other)
            if not seen and key not in leaf_of:
                leaf(var)
                defs[key] = rhs
                self.def_cons.append(c)
        def_ids = {id(c) for c in self.def_cons}

        rows: list[_Row] = []
        g_list: list = []
        g_scale: list[float] = []
        for c, e in self._structure:
            if id(c) in def_ids:
                continue
            tr.where = c
            row, body = self._row(c, e, tr)
            rows.append(row)
            g_list.append(body)
            g_scale.append(_factor(factors, c) if factors else 1.0)
        self.rows = rows

        # Defined variables whose definition was rejected become decision variables.
        e_keep, e_syms_keep, e_rhs = [], [], []
        for var, sym in zip(self.e_vars, e_syms.items):
            if id(var) in defs:
                e_keep.append(var)
                e_syms_keep.append(sym)
                e_rhs.append(defs[id(var)])
            else:
                x_syms.items.append(sym)
                self.x_vars.append(var)
                self.x_scale.append(1.0)
        self.e_vars = e_keep

        x_all = ca.vertcat(*x_syms.items) if x_syms.items else ca.SX(0, 1)
        p = ca.vertcat(*p_syms.items) if p_syms.items else ca.SX(0, 1)
        g = ca.vertcat(*[ca.SX(v) if isinstance(v, float) else v for v in g_list]) if g_list else ca.SX(0, 1)
        f = ca.SX(f)
        self.f_full, self.g_full = f, g
        if e_syms_keep:
            xe = ca.vertcat(*e_syms_keep)
            d = ca.vertcat(*[ca.SX(v) if isinstance(v, float) else v for v in e_rhs])
            for _ in range(len(e_syms_keep)):
                if not ca.depends_on(d, xe):
                    break
                d = ca.substitute(d, xe, d)
            else:
                raise ModelError("defining equations dxdt == f(...) form a cycle; build with eliminate=False")
            f, g = ca.substitute([f, g], [xe], [d])
            self._xe, self._d = xe, d
        else:
            self._xe = self._d = None
        self.x_sym, self.p_sym = x_all, p
        self.x_scale = np.array(self.x_scale, dtype=float)
        self.g_scale = np.array(g_scale, dtype=float)
        self.f_min = self.sense * self.obj_scale * f                       # scaled, minimised
        self.g = g * ca.DM(self.g_scale) if len(self.g_scale) and np.any(self.g_scale != 1.0) else g
        self._const_lb, self._const_ub, self._param_bounds = self._bound_arrays()
        self.translate_seconds = time.perf_counter() - t0
        self._functions = None

    # -- constraints --------------------------------------------------------
    @staticmethod
    def _row(c, e, tr) -> tuple[_Row, object]:
        cls = e.__class__
        if cls is EqualityExpression:
            a, b = e.args
            if _is_constant_side(b):
                return _Row(c, e, b, b), tr(a)
            if _is_constant_side(a):
                return _Row(c, e, a, a), tr(b)
            return _Row(c, e, 0.0, 0.0), sub(tr(a), tr(b))
        if cls is InequalityExpression:
            a, b = e.args
            if _is_constant_side(a):
                return _Row(c, e, a, None), tr(b)
            if _is_constant_side(b):
                return _Row(c, e, None, b), tr(a)
            return _Row(c, e, None, 0.0), sub(tr(a), tr(b))
        if cls is RangedExpression:
            lo, body, hi = e.args
            if not (_is_constant_side(lo) and _is_constant_side(hi)):
                raise ModelError(f"constraint {c.name!r}: the bounds of a ranged constraint must not contain variables")
            return _Row(c, e, lo, hi), tr(body)
        raise TranslationError(f"constraint {c.name!r}: {cls.__name__} is not a relational expression")

    def _bound_arrays(self):
        n = len(self.rows)
        lb = np.full(n, -INF)
        ub = np.full(n, INF)
        param_bounds = []  # (row index, which, expr)
        for i, r in enumerate(self.rows):
            for which, side, arr in (("lower", r.lower, lb), ("upper", r.upper, ub)):
                if side is None:
                    continue
                if side.__class__ in native_numeric_types:
                    arr[i] = float(side)
                elif side.is_constant():
                    arr[i] = float(pyo.value(side))
                else:
                    param_bounds.append((i, which, side))
        return lb, ub, param_bounds

    # -- per-solve numeric data ----------------------------------------------
    def is_current(self, model) -> bool:
        """True when the model's structure still matches this translation."""
        if model is not self.model:
            return False
        objectives = list(model.component_data_objects(pyo.Objective, active=True, descend_into=True))
        if len(objectives) != 1 or objectives[0] is not self.objective or objectives[0].expr is not self.objective_expr:
            return False
        if objectives[0].sense != (pyo.minimize if self.sense > 0 else pyo.maximize):
            return False
        structure = self._structure
        i = -1
        for i, c in enumerate(_active_constraints(model)):
            if i >= len(structure) or structure[i][0] is not c or structure[i][1] is not c.expr:
                return False
        if i + 1 != len(structure):
            return False
        if _pinned(model) != self._pinned:
            return False
        if any(v.fixed and id(v) not in self._pinned for v in self.x_vars) or any(v.fixed for v in self.e_vars):
            return False
        if any(not o.is_parameter_type() and not o.fixed for o in self.p_objs):
            return False
        return tuple(sorted(_scaling_factors(model).items())) == self._factors_key

    def parameter_values(self) -> np.ndarray:
        values = np.empty(len(self.p_objs))
        for i, o in enumerate(self.p_objs):
            v = o.value
            if v is None:
                kind = "Param" if o.is_parameter_type() else "fixed Var"
                raise ModelError(f"{kind} {o.name!r} has no value")
            values[i] = v
        return values

    def variable_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.x_vars)
        lb = np.empty(n)
        ub = np.empty(n)
        for i, v in enumerate(self.x_vars):
            if v.fixed:   # a pinned Var
                if v.value is None:
                    raise ModelError(f"fixed Var {v.name!r} has no value")
                lo = hi = v.value
            else:
                lo, hi = v.bounds
            lb[i] = -INF if lo is None else lo
            ub[i] = INF if hi is None else hi
        bad = np.nonzero(lb > ub)[0]
        if len(bad):
            v = self.x_vars[bad[0]]
            raise ModelError(f"variable {v.name!r} has lower bound {lb[bad[0]]} > upper bound {ub[bad[0]]}")
        return lb * self.x_scale, ub * self.x_scale

    def constraint_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lb = self._const_lb.copy()
        ub = self._const_ub.copy()
        for i, which, expr in self._param_bounds:
            (lb if which == "lower" else ub)[i] = pyo.value(expr)
        bad = np.nonzero(lb > ub)[0]
        if len(bad):
            raise ModelError(f"constraint {self.rows[bad[0]].con.name!r} has lower bound {lb[bad[0]]} > upper bound {ub[bad[0]]}")
        return lb * self.g_scale, ub * self.g_scale

    def initial_point(self, lbx, ubx) -> np.ndarray:
        x0 = np.array([0.0 if v.value is None else v.value for v in self.x_vars], dtype=float) * self.x_scale
        return np.clip(x0, lbx, ubx)

    # -- CasADi functions ------------------------------------------------------
    def functions(self) -> "NLPFunctions":
        if self._functions is None:
            self._functions = NLPFunctions(self)
        return self._functions

    def check_point(self, x, p, what="the starting point", derivatives=False):
        """Raise ModelError naming the first objective/constraint that is NaN or inf at x."""
        fn = self.functions()
        f, g = fn.eval_fg(x, p)
        if not np.isfinite(f):
            raise ModelError(f"objective {self.objective.name!r} evaluates to {f} at {what}{self._hint(self.objective_expr)}")
        bad = np.nonzero(~np.isfinite(g))[0]
        if len(bad):
            r = self.rows[bad[0]]
            raise ModelError(
                f"constraint {r.con.name!r} evaluates to {g[bad[0]]} at {what}{self._hint(r.expr)}"
                + (f" ({len(bad) - 1} more constraints too)" if len(bad) > 1 else "")
            )
        if self._d is not None:
            dv = fn.eval_defined(x, p)
            bad = np.nonzero(~np.isfinite(dv))[0]
            if len(bad):
                c = self.def_cons[bad[0]]
                raise ModelError(f"constraint {c.name!r} evaluates to {dv[bad[0]]} at {what}{self._hint(c.expr)}")
        if not derivatives:
            return
        jac = fn.eval_jac(x, p)
        bad = np.nonzero(~np.isfinite(jac))[0]
        if len(bad):
            row = fn.jac_rows[bad[0]]
            r = self.rows[row]
            raise ModelError(f"the derivative of constraint {r.con.name!r} is {jac[bad[0]]} at {what} (sqrt or log at 0, pow of a negative base?){self._hint(r.expr)}")
        grad = fn.eval_grad(x, p)
        if not np.all(np.isfinite(grad)):
            raise ModelError(f"the gradient of objective {self.objective.name!r} is not finite at {what}")

    @staticmethod
    def _hint(expr) -> str:
        from pyomo.core.expr.visitor import identify_variables

        values = []
        for v in identify_variables(expr, include_fixed=True):
            values.append(f"{v.name}={v.value}")
            if len(values) == 6:
                values.append("...")
                break
        text = str(expr)
        if len(text) > 160:
            text = text[:157] + "..."
        return f": {text}  [{', '.join(values)}] -- log of a negative number or a division by zero? Give the variables starting values inside the domain."

    # -- solution ------------------------------------------------------------
    def defined_values(self, x, p) -> np.ndarray:
        return self.functions().eval_defined(x, p) if self._d is not None else np.empty(0)

    def primal_values(self, x_s, p) -> list[tuple[object, float]]:
        """(VarData, value) for the decision and the substituted variables, unscaled (not the pinned
        Vars that are fixed: they keep their value exactly)."""
        out = [(v, value) for v, value in zip(self.x_vars, (x_s / self.x_scale).tolist()) if not v.fixed]
        if self.e_vars:
            out += zip(self.e_vars, self.defined_values(x_s, p).tolist())
        return out

    def constraint_duals(self, x_s, p, lam_g_s) -> list[tuple[object, float]]:
        """(ConstraintData, dual) in Pyomo's ipopt convention, dual = d objective / d bound,
        for every row and every substituted definition."""
        s = self.sense
        out = [(r.con, -s * float(v)) for r, v in zip(self.rows, self.unscaled_lam_g(lam_g_s))]
        if self.e_vars:
            out += [(c, -s * float(v)) for c, v in
                    zip(self.def_cons, self.functions().eval_def_multipliers(x_s, p, lam_g_s))]
        return out

    def bound_multipliers(self, zl_s, zu_s) -> tuple[np.ndarray, np.ndarray]:
        """(zL, zU) of the decision variables in Pyomo's ipopt convention (``ipopt_zL/zU_out``)."""
        factor = self.sense * self.x_scale / self.obj_scale
        return zl_s * factor, -zu_s * factor

    def load(self, x_s, p, lam_g_s=None, zl_s=None, zu_s=None):
        """Write primal values (and multipliers, if the model has import suffixes) into the model."""
        for v, val in self.primal_values(x_s, p):
            v.set_value(val, skip_validation=True)
        suffixes = {s.local_name: s for s in self._import_suffixes()}
        if lam_g_s is not None and "dual" in suffixes:
            dual = suffixes["dual"]
            dual.clear()
            for c, value in self.constraint_duals(x_s, p, lam_g_s):
                dual[c] = value
        if zl_s is not None and zu_s is not None:
            for name, z in zip(("ipopt_zL_out", "ipopt_zU_out"), self.bound_multipliers(zl_s, zu_s)):
                if name in suffixes:
                    suf = suffixes[name]
                    suf.clear()
                    for v, value in zip(self.x_vars, z.tolist()):
                        if not v.fixed:   # a fixed (pinned) Var has no bound multipliers, as a parameter
                            suf[v] = value

    def unscaled_lam_g(self, lam_g_s):
        return lam_g_s * self.g_scale / self.obj_scale

    def warm_multipliers(self):
        """(lam_g_s, zl_s, zu_s) from the model's ``dual``/``ipopt_zL_in``/``ipopt_zU_in`` suffixes."""
        suffixes = {s.local_name: s for s in self._export_suffixes()}
        s = self.sense
        lam = zl = zu = None
        dual = suffixes.get("dual")
        if dual is not None and len(dual):
            vals = np.array([dual.get(r.con, 0.0) or 0.0 for r in self.rows], dtype=float)
            lam = -s * vals * self.obj_scale / self.g_scale
        for name, sign in (("ipopt_zL_in", 1.0), ("ipopt_zU_in", -1.0)):
            suf = suffixes.get(name)
            if suf is not None and len(suf):
                vals = np.array([suf.get(v, 0.0) or 0.0 for v in self.x_vars], dtype=float)
                z = sign * s * vals * self.obj_scale / self.x_scale
                if name == "ipopt_zL_in":
                    zl = z
                else:
                    zu = z
        return lam, zl, zu

    def _import_suffixes(self):
        return [s for s in self.model.component_objects(Suffix, active=True, descend_into=False) if s.import_enabled()]

    def _export_suffixes(self):
        return [s for s in self.model.component_objects(Suffix, active=True, descend_into=False) if s.export_enabled()]

    # -- sizes ---------------------------------------------------------------
    def sizes(self) -> dict[str, int]:
        (jr, _), (hr, _) = self.functions().structures()
        lb, ub = self.constraint_bounds()   # with the Params' current values: x == p is an equality too
        eq = int(np.sum(lb == ub))
        return {
            "variables": len(self.x_vars),
            "eliminated": len(self.e_vars),
            "parameters": len(self.p_objs),
            "equalities": eq,
            "inequalities": len(self.rows) - eq,
            "jacobian_nonzeros": len(jr),
            "hessian_nonzeros": len(hr),
        }


class NLPFunctions:
    """CasADi callbacks with zero-copy numpy buffers, each compiled on first use.

    ``fg`` (objective and constraints) is cheap and always needed for the
    start-point check; the derivative functions are built only for the
    callback backends, ipopt and cyipopt (CasADi's nlpsol builds its own).
    """

    def __init__(self, nlp: PyomoNLP):
        x, p, g = nlp.x_sym, nlp.p_sym, nlp.g
        self._nlp = nlp
        self.nx, self.ng, self.np = x.shape[0], g.shape[0], p.shape[0]
        self._x = np.zeros(self.nx)
        self._p = np.zeros(self.np)
        self._lam = np.zeros(self.ng)
        self._sigma = np.zeros(1)
        self._lam_sym = ca.SX.sym("lam", self.ng)
        self._sigma_sym = ca.SX.sym("sigma")
        self._compiled: dict[str, tuple] = {}
        self._jac_structure = self._hess_structure = None
        self.build_seconds = 0.0

    def _get(self, name):
        c = self._compiled.get(name)
        if c is None:
            t0 = time.perf_counter()
            c = self._compiled[name] = getattr(self, "_build_" + name)()
            self.build_seconds += time.perf_counter() - t0
        return c

    def build_derivatives(self):
        for name in ("fg", "grad", "jac", "hess"):
            self._get(name)

    def _build_fg(self):
        n = self._nlp
        return self._compile("fg", [n.x_sym, n.p_sym], [self._x, self._p], [n.f_min, n.g], [1, self.ng])

    def _build_grad(self):
        n = self._nlp
        return self._compile("grad", [n.x_sym, n.p_sym], [self._x, self._p], [ca.gradient(n.f_min, n.x_sym)], [self.nx])

    def _build_jac(self):
        n = self._nlp
        jac = ca.jacobian(n.g, n.x_sym)
        self.jac_rows, self.jac_cols = (np.array(a, dtype=int) for a in jac.sparsity().get_triplet())
        return self._compile("jac", [n.x_sym, n.p_sym], [self._x, self._p], [_nonzeros(jac)], [jac.nnz()])

    def _build_hess(self):
        n = self._nlp
        lag = self._sigma_sym * n.f_min + (ca.dot(self._lam_sym, n.g) if self.ng else 0)
        hess = ca.tril(ca.hessian(lag, n.x_sym)[0])
        self.hess_rows, self.hess_cols = (np.array(a, dtype=int) for a in hess.sparsity().get_triplet())
        return self._compile("hess", [n.x_sym, n.p_sym, self._sigma_sym, self._lam_sym],
                             [self._x, self._p, self._sigma, self._lam], [_nonzeros(hess)], [hess.nnz()])

    def _build_defined(self):
        n = self._nlp
        return self._compile("defined", [n.x_sym, n.p_sym], [self._x, self._p], [n._d], [n._d.shape[0]])

    def structures(self):
        """((jac_rows, jac_cols), (hess_rows, hess_cols)), building the functions if needed."""
        self._get("jac")
        self._get("hess")
        return (self.jac_rows, self.jac_cols), (self.hess_rows, self.hess_cols)

    def _definition_multipliers(self):
        """Multipliers of eliminated definitions x_e - d(x) = 0, from stationarity of the
        full Lagrangian in x_e: grad_xe(F + lam^T g) + lam_e = 0 (built on first use)."""
        nlp, lam = self._nlp, self._lam_sym
        f_full = nlp.sense * nlp.obj_scale * nlp.f_full
        g_full = nlp.g_full * ca.DM(nlp.g_scale) if self.ng else nlp.g_full
        lag = f_full + (ca.dot(lam, g_full) if self.ng else 0)
        lam_e = -ca.gradient(lag, nlp._xe)
        lam_e = ca.substitute(lam_e, nlp._xe, nlp._d)
        return self._compile("def_mult", [nlp.x_sym, nlp.p_sym, lam], [self._x, self._p, self._lam],
                             [lam_e], [nlp._xe.shape[0]])

    _build_def_mult = _definition_multipliers

    def _compile(self, name, inputs, arrays, outputs, sizes):
        fn = ca.Function("emodel_" + name, inputs, outputs)
        buf, ev = fn.buffer()
        for i, a in enumerate(arrays):
            buf.set_arg(i, memoryview(a))
        res = [np.zeros(n) for n in sizes]
        for i, r in enumerate(res):
            buf.set_res(i, memoryview(r))
        return buf, ev, res, fn

    def set_parameters(self, p):
        self._p[:] = p

    def _run(self, name, x):
        compiled = self._get(name)
        self._x[:] = x
        compiled[1]()
        return compiled[2]

    def eval_fg(self, x, p=None):
        if p is not None:
            self._p[:] = p
        f, g = self._run("fg", x)
        return float(f[0]), g.copy()

    def objective(self, x):
        return float(self._run("fg", x)[0][0])

    def constraints(self, x):
        return self._run("fg", x)[1].copy()

    def eval_grad(self, x, p=None):
        if p is not None:
            self._p[:] = p
        return self._run("grad", x)[0].copy()

    def eval_jac(self, x, p=None):
        if p is not None:
            self._p[:] = p
        return self._run("jac", x)[0].copy()

    def eval_hess(self, x, lam, sigma):
        self._lam[:] = lam
        self._sigma[0] = sigma
        return self._run("hess", x)[0].copy()

    def eval_defined(self, x, p):
        self._p[:] = p
        return self._run("defined", x)[0].copy()

    def eval_def_multipliers(self, x, p, lam):
        self._p[:] = p
        self._lam[:] = lam
        return self._run("def_mult", x)[0].copy()


def _nonzeros(m):
    """The structural nonzeros of a sparse SX matrix as a dense column (column-major order)."""
    return ca.sparsity_cast(m, ca.Sparsity.dense(m.nnz(), 1))
