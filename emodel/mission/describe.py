"""mission.describe(): the formulation as a student reads it (blocks, equations, BCs, objective, NLP size)."""
from __future__ import annotations

import pyomo.environ as pyo
from pyomo.dae import DerivativeVar

from emodel.solver import translated


def _units(comp):
    u = pyo.units.get_units(comp)
    return str(u) if u is not None else "-"


def _bounds(data):
    lo, hi = data.bounds
    return f"[{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}]"


def readable(expr, strip="") -> str:
    """An expression as text, named Expressions by name (not inlined, as str() does),
    numbers to 6 significant digits, component names without the ``strip`` prefix."""
    from pyomo.core.base.expression import ExpressionData, ScalarExpression
    from pyomo.core.expr.numvalue import native_numeric_types

    def name(obj):
        n = obj.name
        return n[len(strip):] if strip and n.startswith(strip) else n

    from pyomo.core.expr.visitor import LEFT_TO_RIGHT, RIGHT_TO_LEFT

    def walk(node):
        if node.__class__ in native_numeric_types:
            return f"{node:.6g}"
        if isinstance(node, (ExpressionData, ScalarExpression)):
            return name(node)
        if not node.is_expression_type():
            if node.is_variable_type() or node.is_parameter_type():
                return name(node)
            return str(node)
        values = [walk(a) for a in node.args]
        # parentheses as Pyomo's own printer places them (precedence, associativity);
        # named Expressions print as names, so they need none
        prec = node.PRECEDENCE
        if prec is not None:
            for i, arg in enumerate(node.args):
                if isinstance(arg, (ExpressionData, ScalarExpression)):
                    continue
                arg_prec = getattr(arg, "PRECEDENCE", None)
                if arg_prec is None:
                    if values[i].startswith("-") and prec < 4:
                        values[i] = f"({values[i]})"
                    continue
                if prec < arg_prec:
                    paren = True
                elif prec == arg_prec:
                    if i == 0:
                        paren = node.ASSOCIATIVITY != LEFT_TO_RIGHT
                    elif i == node.nargs() - 1:
                        paren = node.ASSOCIATIVITY != RIGHT_TO_LEFT
                    else:
                        paren = True
                else:
                    paren = False
                if paren:
                    values[i] = f"({values[i]})"
        return node._to_string(values, False, None)

    return walk(expr)


def _short(expr, width=190, strip=""):
    text = readable(expr, strip)
    return text if len(text) <= width else text[: width - 3] + "..."


def describe(mission) -> str:
    m = mission.model
    ac = mission.aircraft
    out = [f"Mission {m.name!r} on aircraft {ac.name!r} ({mission.esc_model} ESC model, "
           f"{'dynamic' if mission.dynamic else 'static'} components)", ""]
    out.append("Design variables")
    for v in (m.NS, m.NP):
        state = f"fixed at {v.value:g}" if v.fixed else f"free in {_bounds(v)}"
        out.append(f"  {v.local_name:4s} {state}  ({v.doc})")
    for ph in mission.phases:
        blk = ph.block
        tau = list(ph.tau)
        t_mid = tau[len(tau) // 2]
        out += ["", f"Phase {ph.name!r}: tau in [0, 1], t = tau t_f, {ph.nfe} trapezoidal intervals; "
                f"t_f {'fixed' if ph.tf.fixed else 'free'} in {_bounds(ph.tf)} s"]
        for sub in blk.component_objects(pyo.Block, descend_into=True):
            vars_ = [v for v in sub.component_objects(pyo.Var, descend_into=False) if not isinstance(v, DerivativeVar)]
            cons = [c for c in sub.component_objects(pyo.Constraint, descend_into=False)
                    if not c.local_name.endswith("_disc_eq")]
            if not vars_ and not cons:
                continue
            out.append(f"  block {sub.name}")
            for v in vars_:
                sample = v[t_mid] if v.is_indexed() and t_mid in v.index_set() else next(iter(v.values()))
                out.append(f"    var  {v.local_name:22s} [{_units(v)}] bounds {_bounds(sample)}  {v.doc or ''}")
            for c in cons:
                sample = c[t_mid] if c.is_indexed() and t_mid in c.index_set() else next(iter(c.values()))
                out.append(f"    eq   {c.local_name:22s} {_short(sample.expr, strip=ph.name + '.')}")
        exprs = [e for e in blk.component_objects(pyo.Expression, descend_into=True) if e.is_indexed()]
        if exprs:
            out.append("  named quantities (at the mid node)")
            for e in exprs:
                if t_mid in e.index_set():
                    out.append(f"    {e.name[len(ph.name) + 1:]:32s} = {_short(e[t_mid].expr, 110, ph.name + '.')}")
        out.append("  trapezoid rule on every state: X[k] - X[k-1] = h_k/2 (dX/dtau[k] + dX/dtau[k-1])")
    out += ["", "Boundary conditions (MODEL.md s.7)"]
    for ph in mission.phases:
        for v in ph.block.component_data_objects(pyo.Var, descend_into=True):
            if v.fixed:
                out.append(f"  {v.name} = {v.value:g}")
    for c in list(m.boundary.values()) + list(m.links.values()):
        out.append(f"  {_short(c.expr)}")
    for c in m.component_objects(pyo.Constraint, descend_into=False):
        if c.local_name not in ("boundary", "links", "user"):
            for cd in c.values():
                out.append(f"  {c.local_name}: {_short(cd.expr)}")
    obj = mission.objective
    out += ["", f"Objective: {'maximise' if obj.sense == pyo.maximize else 'minimise'} {_short(obj.expr)}"]
    sizes = translated(m).sizes()
    out += ["", "NLP after discretisation (what IPOPT sees)",
            f"  variables          {sizes['variables']} (plus {sizes['eliminated']} derivative values substituted away)",
            f"  parameters         {sizes['parameters']} (fixed values: NS, NP, boundary values)",
            f"  equalities         {sizes['equalities']}",
            f"  inequalities       {sizes['inequalities']}",
            f"  Jacobian nonzeros  {sizes['jacobian_nonzeros']}",
            f"  Hessian nonzeros   {sizes['hessian_nonzeros']} (lower triangle)"]
    return "\n".join(out)
