"""mission.describe(): the formulation as a student reads it, in three forms.

1. The continuous optimal-control problem: states with their rate equations,
   controls, algebraic quantities and equations, named quantities, path
   limits and path constraints, boundary conditions, phase links, the
   objective, free or fixed final times, all with units.  Written from the
   components' declarations and the model's own equations (one node of the
   first phase, with every quantity by its name).
2. The transcription: what each phase's scheme does to every ODE (the
   per-interval defect equation), how integrals are computed, the mesh; with
   ``nodes=True`` every node equation of the discretised model.
3. The NLP IPOPT sees: variables, equalities, inequalities, degrees of
   freedom, Jacobian and Hessian nonzeros, scaling factors.

``format``: 'text', 'markdown' (LaTeX math, renders on GitHub and in
notebooks) or 'json'.  :func:`spy` draws the Jacobian and Hessian sparsity
with the variables ordered by time, so the banded structure shows.
"""
from __future__ import annotations

import json

from pyomo.core.base.expression import ExpressionData, ScalarExpression
from pyomo.core.base.units_container import _PyomoUnit
from pyomo.core.expr import numeric_expr as nx
from pyomo.core.expr.numvalue import NumericConstant, native_numeric_types

from emodel import pyo
from emodel.components.base import ALGEBRAIC, CONTROL, OUTPUT, STATE, format_quantity
from emodel.dae import schemes
from emodel.display import Markdown

_GREEK = {"alpha", "beta", "gamma", "delta", "eta", "lambda", "mu", "nu", "omega", "phi", "rho", "sigma", "tau",
          "theta"}
_FUNCTIONS = {"exp": r"\exp", "log": r"\ln", "sin": r"\sin", "cos": r"\cos", "tan": r"\tan", "sqrt": r"\sqrt",
              "atan": r"\arctan", "asin": r"\arcsin", "acos": r"\arccos", "tanh": r"\tanh", "log10": r"\log_{10}"}


def latex_symbol(name: str) -> str:
    """'I_B' -> 'I_{B}', 'alpha' -> '\\alpha', 'eta_P' -> '\\eta_{P}', 'dV/dtau' -> ..."""
    base, _, sub = name.partition("_")
    base = f"\\{base}" if base in _GREEK else (base if len(base) == 1 else f"\\mathrm{{{base}}}")
    return f"{base}_{{{sub}}}" if sub else base


def _number(value, latex):
    text = f"{value:.6g}"
    if latex and "e" in text:
        mantissa, exponent = text.split("e")
        return f"{mantissa}\\times 10^{{{int(exponent)}}}"
    return text


def render(expr, namer=lambda obj: None, *, latex=False) -> str:
    """An expression as text or LaTeX.  ``namer(obj)`` gives the symbol of a Var,
    Param or named Expression (None: its full name for a Var, its content for a
    named Expression)."""

    def leaf_name(obj):
        name = namer(obj)
        if name is None:
            name = obj.name
        return latex_symbol(name) if latex and name.replace("_", "").isalnum() else name

    def walk(node):
        """(text, precedence): 1 sum, 2 negation, 3 product, 4 power, 5 atom."""
        if node.__class__ in native_numeric_types:
            text = _number(node, latex)
            return text, (2 if text.startswith("-") else 5)
        if isinstance(node, _PyomoUnit):
            unit = "hr" if str(node) == "h" else str(node)   # not to be read as the altitude h
            return (f"\\mathrm{{{unit}}}" if latex else unit), 5
        if isinstance(node, NumericConstant):
            return walk(node.value)
        if isinstance(node, (ExpressionData, ScalarExpression)):
            name = namer(node)
            if name is not None:
                return leaf_name(node), 5
            return walk(node.expr)
        if not node.is_expression_type():
            if node.is_parameter_type() and namer(node) is None and node.is_constant():
                return walk(float(node.value))
            return leaf_name(node), 5
        args = node.args
        if isinstance(node, (nx.SumExpression, nx.LinearExpression)):
            parts = [walk(a)[0] for a in args]
            text = parts[0]
            for p in parts[1:]:
                text += f" - {p[1:]}" if p.startswith("-") else f" + {p}"
            return text, 1
        if isinstance(node, nx.NegationExpression):
            inner, prec = walk(args[0])
            return f"-({inner})" if prec < 3 else f"-{inner}", 2
        if isinstance(node, (nx.ProductExpression, nx.MonomialTermExpression)):
            a, pa = walk(args[0])
            b, pb = walk(args[1])
            if a == "1":
                return b, pb
            if a == "-1":
                return f"-{b}" if pb >= 3 else f"-({b})", 2
            a = f"({a})" if pa < 3 and not (pa == 2 and a.startswith("-") and isinstance(args[0], float)) else a
            b = f"({b})" if pb < 3 else b
            return (f"{a} \\, {b}" if latex else f"{a}*{b}"), 3
        if isinstance(node, nx.DivisionExpression):
            a, pa = walk(args[0])
            b, pb = walk(args[1])
            if latex:
                return f"\\frac{{{a}}}{{{b}}}", 5
            return f"{f'({a})' if pa < 3 else a}/{f'({b})' if pb <= 3 else b}", 3
        if isinstance(node, nx.PowExpression):
            a, pa = walk(args[0])
            b, _ = walk(args[1])
            a = f"({a})" if pa < 5 else a
            return (f"{{{a}}}^{{{b}}}" if latex else f"{a}**{b}"), 4
        if isinstance(node, nx.UnaryFunctionExpression):
            inner, _ = walk(args[0])
            fname = node.getname()
            if latex:
                return (f"{_FUNCTIONS.get(fname, fname)}\\left({inner}\\right)" if fname != "sqrt"
                        else f"\\sqrt{{{inner}}}"), 5
            return f"{fname}({inner})", 5
        if isinstance(node, nx.AbsExpression):
            inner, _ = walk(args[0])
            return (f"\\left|{inner}\\right|" if latex else f"abs({inner})"), 5
        return str(node), 5

    return walk(expr)[0]


def readable(expr, strip="") -> str:
    """An expression as text, named Expressions by name, numbers to 6 significant
    digits, component names without the ``strip`` prefix."""
    def namer(obj):
        name = obj.name
        if isinstance(obj, (ExpressionData, ScalarExpression)) or obj.is_variable_type() or obj.is_parameter_type():
            return name[len(strip):] if strip and name.startswith(strip) else name
        return None

    return render(expr, namer)


def relation(expr, namer, latex=False) -> str:
    """A relational expression (==, <=, ranged) as text or LaTeX."""
    from pyomo.core.expr.relational_expr import EqualityExpression, InequalityExpression, RangedExpression

    sides = [render(a, namer, latex=latex) for a in expr.args]
    if isinstance(expr, EqualityExpression):
        op = " = "
    elif isinstance(expr, RangedExpression):
        le = " \\le " if latex else " <= "
        return le.join(sides)
    elif isinstance(expr, InequalityExpression):
        op = " \\le " if latex else " <= "
    else:
        return render(expr, namer, latex=latex)
    return op.join(sides)


# -- the model, read ----------------------------------------------------------------------
class _NodeNamer:
    """Symbols of one node of a phase: quantities by name, rates as dX/dtau, t_f, NS, NP."""

    def __init__(self, mission, phase, t, *, with_node=False, other_phases=True):
        self.names = {}
        phases = mission.phases if other_phases else [phase]
        for ph in phases:
            prefix = f"{ph.name}." if len(mission.phases) > 1 and (with_node or ph is not phase) else ""
            for point in (list(ph.tau) if with_node or ph is not phase else [t]):
                suffix = f"[{point:g}]" if with_node or ph is not phase else ""
                for name, q in ph.quantities().items():
                    comp = q.component
                    if comp.is_indexed() and point in comp.index_set():
                        self.names[id(comp[point])] = f"{prefix}{name}{suffix}"
                        if q.kind == STATE:
                            self.names[id(q.block.component(f"d{name}_dt")[point])] = f"{prefix}d{name}/dtau{suffix}"
            self.names[id(ph.tf)] = f"{prefix}t_f" if prefix else "t_f"
        self.names[id(mission.model.NS)] = "NS"
        self.names[id(mission.model.NP)] = "NP"
        # input ports fed by an expression (not by another block's quantity): by their name
        self.inputs = {}
        for block in phase.vehicle.component_blocks():
            for port_name in block.input_units:
                port = block.component(port_name)
                data = port[t] if port.is_indexed() and t in port.index_set() else (
                    None if port.is_indexed() else port)
                if data is None or port_name == "time_scale":
                    continue
                source = data.expr
                if source.__class__ in native_numeric_types or not source.is_expression_type() or \
                        isinstance(source, (ExpressionData, ScalarExpression)):
                    continue   # another block's quantity (shown by its name) or a number
                if port_name not in self.inputs.values():
                    self.names[id(data)] = port_name
                    self.inputs[id(data)] = port_name
        self.port_definitions = {}
        for block in phase.vehicle.component_blocks():
            for port_name in block.input_units:
                port = block.component(port_name)
                data = port[t] if port.is_indexed() and t in port.index_set() else (
                    None if port.is_indexed() else port)
                if data is not None and id(data) in self.inputs and port_name not in self.port_definitions:
                    self.port_definitions[port_name] = (data, block)

    def __call__(self, obj):
        return self.names.get(id(obj))


def _physical_rate(data, block):
    """The right side of ``dX/dtau == time_scale * f`` without the time scale: f (per second)."""
    rhs = data.expr.args[1]
    if isinstance(rhs, nx.ProductExpression) and rhs.args[0] is block.component("time_scale"):
        return rhs.args[1]
    return rhs


def formulation(mission) -> dict:
    """The formulation as data (what the three formats print)."""
    from emodel.solver import translated

    mission.discretize()
    m = mission.model
    ph = mission.first
    taus = list(ph.tau)
    t = taus[len(taus) // 2]
    namer = _NodeNamer(mission, ph, t, other_phases=False)
    def both(expr, rel=False):
        text = relation(expr, namer) if rel else render(expr, namer)
        tex = relation(expr, namer, latex=True) if rel else render(expr, namer, latex=True)
        return text, tex

    quantities = ph.quantities()
    states, controls, algebraic, outputs = [], [], [], []
    for name, q in quantities.items():
        if name in ph.user_state_names():
            continue   # the phase's own (below, with the phase)
        entry = {"name": name, "units": q.units, "doc": q.doc, "block": q.block.local_name}
        if q.kind == STATE:
            ode = q.block.component(q.declared.rate)[t]
            text, tex = both(_physical_rate(ode, q.block))
            entry.update(rate=text, rate_latex=tex, trim=q.declared.trim, equation=q.declared.rate)
            if q.declared.trim and name in ph.vehicle.propulsion.SETTLING_STATES:
                entry["settles_after_tf"] = True   # Mission.end_steady_level (Propulsion.settled_rows)
            states.append(entry)
        elif q.kind == CONTROL:
            controls.append(entry)
        elif q.kind == ALGEBRAIC:
            algebraic.append(entry)
        elif q.kind == OUTPUT:
            text, tex = both(q.component[t].expr)
            entry.update(definition=text, definition_latex=tex)
            outputs.append(entry)
    inputs = []
    for port_name, (data, block) in namer.port_definitions.items():
        saved = namer.names.pop(id(data))
        text, tex = both(data.expr)
        namer.names[id(data)] = saved
        inputs.append({"name": port_name, "block": block.local_name, "definition": text, "definition_latex": tex,
                       "units": str(block.input_units[port_name])})
    equations = []
    common = {s["name"]: s["rate"] for s in states}
    for path, (constraint, kind) in ph.vehicle.model_equations().items():
        if kind == "ode" or t not in constraint.index_set():
            continue
        text, tex = both(constraint[t].expr, rel=True)
        equations.append({"name": path.split(".")[-1], "block": path.split(".")[-2], "text": text, "latex": tex,
                          "doc": constraint.doc})
    limits = [{"quantity": l.quantity, "side": l.side, "value": l.value, "units": l.units, "label": l.label,
               "text": l.describe()} for l in ph.vehicle.path_limits() if l.quantity not in ph.user_state_names()]
    phases = []
    for p in mission.phases:
        spec = schemes.SCHEMES[p.scheme]
        phases.append({
            "name": p.name, "scheme": p.scheme, "nfe": p.nfe, "ncp": p.ncp, "nodes": p.nodes,
            "description": spec.doc, "defect": spec.defect, "order": spec.order(p.ncp),
            "t_f": ({"fixed": True, "value": pyo.value(p.tf)} if p.tf.fixed else
                    {"fixed": False, "bounds": list(p.tf.bounds)}),
            "path_constraints": [{"name": c.name, "kind": c.kind, "text": c.text} for c in p.path_constraints],
            "smoothing": [{"name": s.name, "quantity": s.quantity, "weight": s.weight} for s in p.smoothing],
            **_extensions(mission, p, common),
        })
    end_namer = _NodeNamer(mission, ph, t, with_node=True)
    boundary = []
    for p in mission.phases:
        for point, where in ((p.tau.first(), "t0"), (p.tau.last(), "tf")):
            for name, q in p.quantities().items():
                comp = q.component
                if comp.ctype is pyo.Var and point in comp.index_set() and comp[point].fixed:
                    boundary.append(f"{p.name}: {name}({where}) = {format_quantity(comp[point].value, q.units)}")
    boundary += [relation(c.expr, end_namer) for c in m.boundary.values()]
    links = [relation(c.expr, end_namer) for c in m.links.values()]
    user = []
    for c in m.component_objects(pyo.Constraint, descend_into=False):
        if c.local_name in ("boundary", "links"):
            continue
        for data in c.values():
            user.append(f"{c.local_name}: {relation(data.expr, end_namer)}")
    info = mission.objective_info
    objective = None
    if info is not None:
        objective = {"name": info.label, "sense": info.sense, "units": info.units,
                     "expression": render(mission.model.objective_value.expr, end_namer),
                     "latex": render(mission.model.objective_value.expr, end_namer, latex=True)}
    nlp = translated(m)
    sizes = nlp.sizes()
    lbx, ubx = nlp.variable_bounds()
    sizes["held_by_equal_bounds"] = int((lbx == ubx).sum())   # e.g. a branch-and-bound node at one point
    sizes["degrees_of_freedom"] = sizes["variables"] - sizes["held_by_equal_bounds"] - sizes["equalities"]
    scaling = {}
    for q in quantities.values():
        sample = q.component
        factor = q.block.scaling_factor.get(sample)
        if factor is not None:
            scaling[q.name] = float(factor)
    return {
        "mission": m.name, "aircraft": mission.aircraft.name, "esc_model": mission.aircraft.esc_model,
        "dynamic": mission.dynamic,
        "design_variables": [{"name": v.local_name, "fixed": v.fixed or v.lb == v.ub, "value": v.value,
                              "bounds": [v.lb, v.ub], "doc": v.doc} for v in (m.NS, m.NP)],
        "states": states, "controls": controls, "algebraic": algebraic, "equations": equations,
        "outputs": outputs, "inputs": inputs, "path_limits": limits, "phases": phases, "boundary_conditions": boundary,
        "links": links, "user_constraints": user, "objective": objective, "nlp": sizes, "scaling": scaling,
    }


def _extensions(mission, phase, common) -> dict:
    """What a phase has of its own (keys only where it has some): the inputs it sets, the states
    declared for it (``Phase.add_state``) with their rate equations and limits, the rate equations
    that differ from the first phase's (a wind's terms) and what was added with plain Pyomo."""
    out = {}
    taus = list(phase.tau)
    t = taus[len(taus) // 2]
    namer = _NodeNamer(mission, phase, t, other_phases=False)
    if phase.inputs:
        out["inputs"] = [{"name": name, "value": text} for name, text in phase.inputs.items()]
    quantities = phase.quantities()
    user, dynamics = [], []
    for name, q in quantities.items():
        if q.kind != STATE:
            continue
        ode = q.block.component(q.declared.rate)[t]
        rate = _physical_rate(ode, q.block)
        text, tex = render(rate, namer), render(rate, namer, latex=True)
        if name in phase.user_state_names():
            sample = q.sample
            limits = [{"side": side, "label": label, "value": sample.lb if side == "lower" else sample.ub}
                      for side, label in q.declared.limits]
            user.append({"name": name, "units": q.units, "doc": q.doc, "rate": text, "rate_latex": tex,
                         "bounds": [sample.lb, sample.ub], "limits": limits})
        elif name in common and text != common[name]:
            dynamics.append({"name": name, "units": q.units, "rate": text, "rate_latex": tex})
    if user:
        out["user_states"] = user
    if dynamics:
        out["dynamics"] = dynamics
    undeclared = phase.undeclared()
    if undeclared:
        out["undeclared"] = undeclared
    return out


def node_equations(mission) -> list[str]:
    """Every equation of the discretised model, node by node (use a small nfe)."""
    mission.discretize()
    out = []
    for ph in mission.phases:
        namer = _NodeNamer(mission, ph, None, with_node=True)
        for c in ph.block.component_objects(pyo.Constraint, active=True, descend_into=True):
            for index, data in c.items():
                out.append(f"{ph.name}: {c.local_name}[{_index_text(index)}]: {relation(data.expr, namer)}")
    return out


def _index_text(index):
    if isinstance(index, tuple):
        return ", ".join(_index_text(i) for i in index)
    return f"{index:g}" if isinstance(index, float) else str(index)


# -- the three formats -------------------------------------------------------------------------
def describe(mission, *, format="text", nodes=False) -> str:
    if format not in ("text", "markdown", "json"):
        raise ValueError(f"format must be 'text', 'markdown' or 'json', got {format!r}")
    f = formulation(mission)
    if nodes:
        f["node_equations"] = node_equations(mission)
    if format == "json":
        return json.dumps(f, indent=1)
    return Markdown(_markdown(f)) if format == "markdown" else _text(f)   # Markdown: rendered in Jupyter


def _text(f) -> str:
    out = [f"Mission {f['mission']!r} on aircraft {f['aircraft']!r} ({f['esc_model']} ESC model, "
           f"{'dynamic' if f['dynamic'] else 'static'} components)", ""]
    out.append("1. The continuous optimal-control problem (every phase has these dynamics; t = tau t_f)")
    out.append("  Design variables")
    for v in f["design_variables"]:
        state = f"fixed at {v['value']:g}" if v["fixed"] else f"free in [{v['bounds'][0]:g}, {v['bounds'][1]:g}]"
        out.append(f"    {v['name']:4s} {state}  ({v['doc']})")
    out.append("  States and their rate equations")
    for s in f["states"]:
        trim = ("  (held at 0 in steady flight at t0; at tf it may still settle, the settled cell holding the flight)"
                if s.get("settles_after_tf") else "  (held at 0 in steady flight at t0, tf)" if s["trim"] else "")
        out.append(f"    d{s['name']}/dt = {s['rate']}   [{s['units']}/s]{trim}")
    out.append("  Controls")
    for c in f["controls"]:
        out.append(f"    {c['name']:8s} [{c['units']}]  {c['doc']}")
    out.append("  Algebraic quantities (fixed by the algebraic equations)")
    out.append("    " + ", ".join(f"{a['name']} [{a['units']}]" for a in f["algebraic"]))
    out.append("  Algebraic equations")
    for e in f["equations"]:
        out.append(f"    {e['name']:20s} {e['text']}")
    if f["inputs"]:
        out.append("  Inputs of the blocks (expressions wired in)")
        for i in f["inputs"]:
            out.append(f"    {i['name']:14s} = {i['definition']}   [{i['units']}]  ({i['block']})")
    out.append("  Named quantities")
    for o in f["outputs"]:
        out.append(f"    {o['name']:14s} = {o['definition']}   [{o['units']}]")
    for p in f["phases"]:
        out += _phase_extension_lines(p)
    out.append("  Path limits (every node)")
    for l in f["path_limits"]:
        out.append(f"    {l['text']:44s} ({l['quantity']}, {l['side']})")
    for p in f["phases"]:
        for c in p["path_constraints"]:
            out.append(f"    phase {p['name']}: {c['name']}: {c['text']}")
        for s in p["smoothing"]:
            out.append(f"    phase {p['name']}: {s['name']}: objective + {s['weight']:g} * integral "
                       f"(d{s['quantity']}/dt)^2 dt")
    out.append("  Boundary conditions (MODEL.md s.7)")
    out += [f"    {b}" for b in f["boundary_conditions"]]
    if f["links"]:
        out.append("  Phase links (state continuity)")
        out += [f"    {link}" for link in f["links"]]
    if f["user_constraints"]:
        out.append("  Mission constraints")
        out += [f"    {u}" for u in f["user_constraints"]]
    o = f["objective"]
    if o:
        out.append(f"  Objective: {o['sense']}imise {o['name']} = {o['expression']}   [{o['units']}]")
    out += ["", "2. The transcription"]
    for p in f["phases"]:
        tf = (f"t_f fixed at {p['t_f']['value']:g} s" if p["t_f"]["fixed"] else
              f"t_f free in [{p['t_f']['bounds'][0]:g}, {p['t_f']['bounds'][1]:g}] s")
        mesh = f"{p['nfe']} elements x {p['ncp']} points" if p["ncp"] else f"{p['nfe']} intervals"
        out.append(f"  phase {p['name']!r}: {p['description']}; {mesh}, {p['nodes']} nodes; {tf}")
        out.append(f"    on every interval, for every state X:  {p['defect']}")
    out.append("    every model equation holds at every node; integrals (the pack energy E) are states, "
               "integrated by the same scheme")
    if "node_equations" in f:
        out += ["", "  Node equations"] + [f"    {e}" for e in f["node_equations"]]
    n = f["nlp"]
    out += ["", "3. The NLP IPOPT sees",
            f"  variables            {n['variables']} (plus {n['eliminated']} rates dX/dtau substituted away)",
            f"  parameters           {n['parameters']} (fixed values: boundary values, durations)",
            f"  equalities           {n['equalities']}",
            f"  inequalities         {n['inequalities']}",
            f"  held by equal bounds {n['held_by_equal_bounds']} (IPOPT makes them parameters)",
            f"  degrees of freedom   {n['degrees_of_freedom']} (variables - held - equalities)",
            f"  Jacobian nonzeros    {n['jacobian_nonzeros']}",
            f"  Hessian nonzeros     {n['hessian_nonzeros']} (lower triangle)",
            "  scaling factors      " + ", ".join(f"{k} {v:.3g}" for k, v in f["scaling"].items())]
    return "\n".join(out)


def _phase_extension_lines(p) -> list[str]:
    """The text lines of what phase ``p`` (an entry of formulation()['phases']) has of its own."""
    out = []
    for i in p.get("inputs", []):
        out.append(f"  Phase {p['name']}: input {i['name']} = {i['value']}")
    for d in p.get("dynamics", []):
        out.append(f"  Phase {p['name']}: d{d['name']}/dt = {d['rate']}   [{d['units']}/s]  (not the first phase's: its inputs differ)")
    for s in p.get("user_states", []):
        limits = "".join(f"; {l['label']}: {s['name']} {'<=' if l['side'] == 'upper' else '>='} {l['value']:g}"
                         for l in s["limits"])
        bounds = " <= ".join([*([f"{s['bounds'][0]:g}"] if s["bounds"][0] is not None else []), s["name"],
                              *([f"{s['bounds'][1]:g}"] if s["bounds"][1] is not None else [])])
        out.append(f"  Phase {p['name']}: state {s['name']} (declared for the phase): d{s['name']}/dt = {s['rate']}"
                   f"   [{s['units']}/s]; {bounds} [{s['units']}]{limits}")
    for u in p.get("undeclared", []):
        out.append(f"  Phase {p['name']}: {u['kind']} {u['name']} added with plain Pyomo: not seen by "
                   f"{', '.join(u['unseen_by'])} (Phase.add_state declares a state)")
    return out


def _markdown(f) -> str:
    out = [f"# Mission `{f['mission']}` on `{f['aircraft']}`", "",
           f"{f['esc_model']} ESC model, {'dynamic' if f['dynamic'] else 'static'} components; "
           "time is normalised, $t = \\tau\\, t_f$.", "", "## 1. The continuous optimal-control problem", "",
           "**States**", "", "| state | units | rate equation |", "|---|---|---|"]
    for s in f["states"]:
        out.append(f"| ${latex_symbol(s['name'])}$ | {s['units']} | "
                   f"$\\dot{{{latex_symbol(s['name'])}}} = {s['rate_latex']}$ |")
    out += ["", "**Controls**: " + ", ".join(f"${latex_symbol(c['name'])}$ [{c['units']}]" for c in f["controls"]),
            "", "**Algebraic quantities**: " + ", ".join(f"${latex_symbol(a['name'])}$ [{a['units']}]"
                                                          for a in f["algebraic"]),
            "", "**Algebraic equations**", ""]
    for e in f["equations"]:
        out.append(f"- {e['name']}: $${e['latex']}$$")
    if f["inputs"]:
        out += ["", "**Inputs of the blocks**", ""]
        for i in f["inputs"]:
            out.append(f"- ${latex_symbol(i['name'])} = {i['definition_latex']}$ [{i['units']}]")
    out += ["", "**Named quantities**", ""]
    for o in f["outputs"]:
        out.append(f"- ${latex_symbol(o['name'])} = {o['definition_latex']}$ [{o['units']}]")
    extension = [line.strip() for p in f["phases"] for line in _phase_extension_lines(p)]
    if extension:
        out += ["", "**Phases of their own**", ""] + [f"- `{line}`" for line in extension]
    out += ["", "**Path limits** (every node)", ""]
    for l in f["path_limits"]:
        op = "\\le" if l["side"] == "upper" else "\\ge"
        out.append(f"- {l['label']}: ${latex_symbol(l['quantity'])} {op} {l['value']:.4g}$ {l['units']}")
    for p in f["phases"]:
        for c in p["path_constraints"]:
            out.append(f"- phase {p['name']}, `{c['name']}`: {c['text']}")
        for s in p["smoothing"]:
            out.append(f"- phase {p['name']}, `{s['name']}`: objective $+\\,{s['weight']:g}\\int "
                       f"\\dot{{{latex_symbol(s['quantity'])}}}^2\\,dt$")
    out += ["", "**Boundary conditions**", ""] + [f"- `{b}`" for b in f["boundary_conditions"]]
    if f["links"]:
        out += ["", "**Phase links**", ""] + [f"- `{link}`" for link in f["links"]]
    if f["user_constraints"]:
        out += ["", "**Mission constraints**", ""] + [f"- `{u}`" for u in f["user_constraints"]]
    o = f["objective"]
    if o:
        out += ["", f"**Objective**: {o['sense']}imise {o['name']} [{o['units']}]", "", f"$${o['latex']}$$"]
    out += ["", "## 2. The transcription", ""]
    for p in f["phases"]:
        tf = "fixed" if p["t_f"]["fixed"] else "free"
        mesh = f"{p['nfe']} elements × {p['ncp']} points" if p["ncp"] else f"{p['nfe']} intervals"
        out.append(f"- phase `{p['name']}`: {p['description']}; {mesh}, {p['nodes']} nodes; $t_f$ {tf}; "
                   f"defect: `{p['defect']}`")
    if "node_equations" in f:
        out += ["", "```"] + f["node_equations"] + ["```"]
    n = f["nlp"]
    out += ["", "## 3. The NLP", "", "| | |", "|---|---|"]
    for key in ("variables", "eliminated", "parameters", "held_by_equal_bounds", "equalities", "inequalities",
                "degrees_of_freedom",
                "jacobian_nonzeros", "hessian_nonzeros"):
        out.append(f"| {key.replace('_', ' ')} | {n[key]} |")
    return "\n".join(out)


# -- sparsity ------------------------------------------------------------------------------------
def spy(mission, path=None):
    """Jacobian (left) and Hessian (right) sparsity of the mission's NLP, variables
    ordered by phase and time (then by quantity), so the banded structure of a
    collocation NLP is visible.  Returns the matplotlib Figure."""
    import numpy as np
    from emodel.display import Figure

    from emodel.solver import translated

    mission.discretize()
    nlp = translated(mission.model)
    (jr, jc), (hr, hc) = nlp.functions().structures()
    phase_order = {p.name: k for k, p in enumerate(mission.phases)}

    def key(i):
        v = nlp.x_vars[i]
        index = v.index()
        t = index if isinstance(index, float) else (index[0] if isinstance(index, tuple) and index else -1.0)
        phase = v.name.split(".")[0]
        return (phase_order.get(phase, -1), float(t) if isinstance(t, (int, float)) else -1.0, v.name)

    order = sorted(range(len(nlp.x_vars)), key=key)
    position = np.empty(len(order), dtype=int)
    position[order] = np.arange(len(order))
    rows = [r.con for r in nlp.rows]

    def row_key(i):
        c = rows[i]
        index = c.index()
        t = index if isinstance(index, float) else (index[0] if isinstance(index, tuple) and index and
                                                     isinstance(index[0], float) else -1.0)
        return (phase_order.get(c.name.split(".")[0], -1), t if isinstance(t, float) else -1.0, c.name)

    row_order = sorted(range(len(rows)), key=row_key)
    row_position = np.empty(len(row_order), dtype=int)
    row_position[row_order] = np.arange(len(row_order))
    fig = Figure(figsize=(11, 5.2), constrained_layout=True)
    a, b = fig.subplots(1, 2)
    marker = max(0.05, min(2.0, 300.0 / max(len(order), 1)))
    a.plot(position[jc], row_position[jr], "s", markersize=marker, color="k")
    a.set_xlim(-0.5, len(order) - 0.5)
    a.set_ylim(len(rows) - 0.5, -0.5)
    a.set_title(f"Jacobian of the constraints: {len(rows)} x {len(order)}, {len(jr)} nonzeros")
    a.set_xlabel("variables (by phase, then time)")
    a.set_ylabel("constraints (by phase, then time)")
    hp, hq = position[hr], position[hc]
    b.plot(np.concatenate([hq, hp]), np.concatenate([hp, hq]), "s", markersize=marker, color="k")
    b.set_xlim(-0.5, len(order) - 0.5)
    b.set_ylim(len(order) - 0.5, -0.5)
    b.set_title(f"Hessian of the Lagrangian: {len(hr)} nonzeros (lower triangle)")
    b.set_xlabel("variables (by phase, then time)")
    fig.suptitle(f"NLP sparsity of mission {mission.model.name!r}\n"
                 f"{'; '.join(p.name + ': ' + p.description for p in mission.phases)}", fontsize=10)
    if path is not None:
        fig.savefig(path, dpi=130)
    return fig


__all__ = ["describe", "formulation", "latex_symbol", "node_equations", "readable", "render", "spy"]
