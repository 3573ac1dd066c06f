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


def _short(expr, width=150):
    text = str(expr)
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
                out.append(f"    eq   {c.local_name:22s} {_short(sample.expr)}")
        out.append(f"  trapezoid rule on every state: X[k] - X[k-1] = h_k/2 (dX/dtau[k] + dX/dtau[k-1])")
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
