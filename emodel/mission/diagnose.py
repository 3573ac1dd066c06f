"""Why a design point cannot fly a mission, and which limits shape a solution.

Steady level flight at t0 is a necessary condition of every task (MODEL.md
s.7: the initial state is level and unaccelerated), so if no airspeed in
[V_min, V_max] admits it, the point is infeasible without a solve.  The check
can never rule out a point a solve would accept.

The limits checked here are the path limits the components declare
(:func:`emodel.components.path_limits`), together with the path constraints
a mission states (``phase.path`` and friends): nothing is listed twice.
"""
from __future__ import annotations

import numpy as np

from emodel import pyo, steady

SPEEDS = 48  # airspeeds tried between V_min and V_max


def screen_point(aircraft, NS, NP, h, Q_B) -> str | None:
    """None if steady level flight exists at (h, Q_B) for some speed, else the reason."""
    return screen_points(aircraft, [(NS, NP)], h, Q_B)[(NS, NP)]


def screen_points(aircraft, points, h, Q_B) -> dict:
    """:func:`screen_point` of many (NS, NP) at once (one vectorised steady chain):
    {(NS, NP): None or the reason}."""
    af = aircraft.airframe
    V = np.linspace(af.V_min, af.V_max, SPEEDS)
    points = list(points)
    NS = np.array([p[0] for p in points], dtype=float)[:, None]
    NP = np.array([p[1] for p in points], dtype=float)[:, None]
    with np.errstate(all="ignore"):
        s = steady.static_chain(aircraft, NS, NP, h, V[None, :], Q_B)
        limits = steady.limit_checks(aircraft, s)   # (mask over points x speeds, message) pairs, made once
    counts = sum(mask.astype(int) for mask, _ in limits)
    nu = np.where(np.isfinite(s["nu"]), s["nu"], np.inf)
    out = {}
    for k, point in enumerate(points):
        if not counts[k].all():
            out[point] = None   # some speed breaks no limit
            continue
        best = min(range(len(V)), key=lambda i: (counts[k, i], nu[k, i]))
        at = (k, best)
        msgs = [message(at) for mask, message in limits if mask[at]]
        if np.isfinite(s["nu"][at]) and s["nu"][at] > 1:
            msgs = [m if not m.startswith("duty cycle") else
                    f"{m}: motor voltage short by {s['U_M'][at] - s['U_BP'][at]:.1f} V "
                    f"(needs {s['U_M'][at]:.1f} V, pack gives {s['U_BP'][at]:.1f} V)" for m in msgs]
        af = aircraft.airframe
        out[point] = (f"no steady level flight at h = {h:g} m for any airspeed in [{af.V_min:g}, {af.V_max:g}] "
                      f"m/s (NS = {point[0]:g}, NP = {point[1]:g}); closest at V = {V[best]:.1f} m/s: "
                      + "; ".join(msgs))
    return out


def screen(mission, h, Q_B) -> str | None:
    return screen_point(start_aircraft(mission), pyo.value(mission.NS), pyo.value(mission.NP), h, Q_B)


def start_aircraft(mission):
    """The aircraft as the first phase flies it: the mission's, with the first phase's own mass
    without the cells m_A where it sets one (``Phase.set_input``), so that the steady-flight screen
    at t0 judges the mass that flies there (a wind leaves steady level flight in the air unchanged)."""
    import dataclasses

    aircraft = mission.aircraft
    given = mission.first.inputs.get("m_A") if mission.phases else None
    if given is None:
        return aircraft
    mass = float(mission.first.input_values("m_A")[0])
    return dataclasses.replace(aircraft, airframe=dataclasses.replace(aircraft.airframe, mass=mass))


def _where(hit, n, phase):
    count = int(hit.sum())
    return f"phase {phase}, {count} of {n} nodes" if count < n else f"phase {phase}, all nodes"


def binding_limits(mission, rtol=1e-3) -> list[str]:
    """Path limits (MODEL.md s.6) and the mission's own path constraints that are
    active (within ``rtol`` of their bound) at the current point, and where."""
    out = []
    for ph in mission.phases:
        n = len(ph.tau)
        for limit in ph.vehicle.path_limits():
            comp = ph.quantity(limit.quantity)
            values = np.array([pyo.value(comp[t]) for t in ph.tau])
            hit = limit.active(values, rtol)
            if not hit.any():
                continue
            extra = ""
            if limit.quantity == "nu" and limit.side == "upper":
                U_M = np.array([pyo.value(ph.quantity("U_M")[t]) for t in ph.tau])
                U_BP = np.array([pyo.value(ph.quantity("U_BP")[t]) for t in ph.tau])
                short = np.max(U_M - U_BP)
                if short > 1e-3:
                    extra = f", motor voltage short by {short:.1f} V"
            side = "lower" if limit.side == "lower" else "upper"
            out.append(f"{limit.label} at its {side} limit {_value(limit.value, limit.units)} "
                       f"({_where(hit, n, ph.name)}{extra})")
        for c in ph.path_constraints:
            active = _active_path(ph, c, rtol)
            if active is not None:
                out.append(f"path constraint {c.name!r} ({c.text}) active ({_where(active, len(active), ph.name)})")
        tf = ph.tf
        if not tf.fixed:
            for side, bound in (("lower", tf.lb), ("upper", tf.ub)):
                if bound is not None and abs(tf.value - bound) <= rtol * max(abs(bound), 1.0):
                    out.append(f"phase duration t_f at its {side} bound {bound:g} s (phase {ph.name}; "
                               f"tf_bounds of add_phase)")
        for comp in _user_constraints(ph):
            hits = _active_rows(comp, rtol)
            if hits is not None:
                out.append(f"constraint {comp.getname(fully_qualified=True, relative_to=mission.model)!r} added to "
                           f"the phase active ({_where(hits, len(hits), ph.name)})")
    for name in mission.constraint_names:
        comp = mission.model.component(name)
        hits = None if comp is None else _active_rows(comp, rtol)
        if hits is not None:
            text = str(comp.expr) if not comp.is_indexed() else f"{len(hits)} relations"
            out.append(f"constraint {name!r} ({text[:80]}) active" + (f" ({int(hits.sum())} of {len(hits)} rows)"
                                                                     if len(hits) > 1 else ""))
    return out


def _user_constraints(ph):
    """The Constraints on a phase's block that neither a component, a path constraint nor a scheme
    wrote: what a user added with plain Pyomo."""
    known = {id(c) for c, _ in ph.vehicle.model_equations().values()}
    names = {c.name for c in ph.path_constraints}
    for comp in ph.block.component_objects(pyo.Constraint, active=True, descend_into=True):
        if id(comp) in known or comp.local_name.endswith("_disc_eq") or comp.local_name == "legendre_control_ties":
            continue
        if comp.parent_block() is ph.block and comp.local_name in names:
            continue
        yield comp


def _active_rows(component, rtol):
    """Boolean array over the inequality rows of ``component`` that are within ``rtol`` of a bound, or None."""
    hits = []
    for data in (component.values() if component.is_indexed() else [component]):
        if data.equality or not data.active:
            continue
        body = pyo.value(data.body)
        scale = max(abs(body), 1.0)
        lo, hi = data.lower, data.upper
        hits.append((lo is not None and body <= pyo.value(lo) + rtol * scale)
                    or (hi is not None and body >= pyo.value(hi) - rtol * scale))
    hits = np.array(hits, dtype=bool)
    return hits if hits.any() else None


def _value(value, units):
    from emodel.components.base import format_quantity

    return format_quantity(value, units)


def _active_path(ph, c, rtol):
    """Boolean array over the constraint's rows that are active, or None if none is."""
    if c.kind == "hold":
        return None  # an equality: always "active", never news
    component = ph.block.component(c.name)
    if component is None:
        return None
    hits = []
    for data in component.values():
        body = pyo.value(data.body)
        scale = max(abs(body), 1.0)
        lo, hi = data.lower, data.upper
        near = ((lo is not None and body <= pyo.value(lo) + rtol * scale)
                or (hi is not None and body >= pyo.value(hi) - rtol * scale))
        hits.append(near)
    hits = np.array(hits, dtype=bool)
    return hits if hits.any() else None
