"""Why a design point cannot fly a mission: the steady-flight screen and binding limits.

Steady level flight at t0 is a necessary condition of every task (MODEL.md
s.7: the initial state is level and unaccelerated), so if no airspeed in
[V_min, V_max] admits it, the point is infeasible without a solve.  The check
can never rule out a point a solve would accept.
"""
from __future__ import annotations

import numpy as np
import pyomo.environ as pyo

from emodel import steady

SPEEDS = 48  # airspeeds tried between V_min and V_max


def screen_point(aircraft, NS, NP, h, Q_B, esc_model=None) -> str | None:
    """None if steady level flight exists at (h, Q_B) for some speed, else the reason."""
    af = aircraft.airframe
    V = np.linspace(af.V_min, af.V_max, SPEEDS)
    with np.errstate(all="ignore"):
        s = steady._chain(aircraft, NS, NP, h, V, Q_B, esc_model)
        feasible = steady._feasible(aircraft, s)
    if feasible.any():
        return None
    counts = [len(steady._violations(aircraft, s, (i,))) for i in range(len(V))]
    nu = np.where(np.isfinite(s["nu"]), s["nu"], np.inf)
    best = min(range(len(V)), key=lambda i: (counts[i], nu[i]))
    msgs = steady._violations(aircraft, s, (best,))
    if np.isfinite(s["nu"][best]) and s["nu"][best] > 1:
        msgs = [m if not m.startswith("duty cycle") else
                f"{m}: motor voltage short by {s['U_M'][best] - s['U_BP'][best]:.1f} V "
                f"(needs {s['U_M'][best]:.1f} V, pack gives {s['U_BP'][best]:.1f} V)" for m in msgs]
    return (f"no steady level flight at h = {h:g} m for any airspeed in [{af.V_min:g}, {af.V_max:g}] m/s "
            f"(NS = {NS:g}, NP = {NP:g}); closest at V = {V[best]:.1f} m/s: " + "; ".join(msgs))


def screen(mission, h, Q_B) -> str | None:
    return screen_point(mission.aircraft, pyo.value(mission.NS), pyo.value(mission.NP), h, Q_B,
                        mission.esc_model)


# (quantity, bound side, label, unit, limit from the aircraft)
def _limit_table(ac):
    return [
        ("nu", "upper", "duty cycle", "", 1.0),
        ("I_B", "upper", "cell current", "A", ac.cell.I_max),
        ("U_B", "lower", "cell voltage", "V", ac.cell.U_cutoff),
        ("I_M", "upper", "motor current", "A", ac.motor.I_max),
        ("omega", "upper", "shaft speed", "rad/s", ac.motor.omega_max),
        ("J", "upper", "fan advance ratio", "", ac.ducted_fan.J_max),
        ("Q_B", "upper", "consumed capacity (SoC = 0)", "Ah", ac.cell.Q_rated),
        ("alpha", "upper", "angle of attack", "rad", ac.airframe.alpha_bounds[1]),
        ("V", "lower", "airspeed", "m/s", ac.airframe.V_min),
        ("V", "upper", "airspeed", "m/s", ac.airframe.V_max),
    ]


def binding_limits(mission, rtol=1e-3) -> list[str]:
    """Path limits (MODEL.md s.6) active at the current point, with where they bind."""
    out = []
    for ph in mission.phases:
        n = len(ph.tau)
        for name, side, label, unit, limit in _limit_table(mission.aircraft):
            comp = ph.quantity(name)
            vals = np.array([pyo.value(comp[t]) for t in ph.tau])
            tol = rtol * max(abs(limit), 1.0)
            hit = vals >= limit - tol if side == "upper" else vals <= limit + tol
            if hit.any():
                where = f"{hit.sum()} of {n} nodes" if hit.sum() < n else "all nodes"
                extra = ""
                if name == "nu":
                    U_M = np.array([pyo.value(ph.quantity("U_M")[t]) for t in ph.tau])
                    U_BP = np.array([pyo.value(ph.quantity("U_BP")[t]) for t in ph.tau])
                    short = np.max(U_M - U_BP)
                    if short > 1e-3:
                        extra = f", motor voltage short by {short:.1f} V"
                out.append(f"{label} at its {limit:g}{(' ' + unit) if unit else ''} limit "
                           f"(phase {ph.name}, {where}{extra})")
    return out
