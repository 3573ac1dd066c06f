"""Steady level flight in plain numpy: the static chain, the cruise optimum and
the design method (MODEL.md sections 9 and 10; paper Section 3 and Fig. 16).

Independent of the Pyomo blocks (it is their cross-check) and vectorised over
airspeed and consumed capacity, so that a sweep over the (NS, NP) grid takes
seconds.  Infeasible points are reported (``feasible``, ``violations``), never
raised.
"""

from __future__ import annotations

import math

import numpy as np

from emodel.params import Aircraft

__all__ = ["steady_state", "steady_point", "cruise_optimum", "cruise_point", "design_topology"]

_NEWTON_STEPS = 50
_QUADRATURE_NODES = 8      # Gauss-Legendre in Q: I_B(Q) is smooth, 8 nodes are exact to ~1e-12
_SPEED_GRID = 48           # coarse grid over [V_min, V_max] before the golden-section refinement
_ZOOM_POINTS = 9          # speeds per zoom step of the cruise optimum (the bracket shrinks 4x a step)


def _level_trim(aircraft: Aircraft, mass, rho, V):
    """Angle of attack and thrust of level unaccelerated flight (MODEL.md s.1, gamma = 0):
    T cos(alpha + phi) = D,  T sin(alpha + phi) + L = W.  Eliminating T gives
    f(alpha) = D tan(alpha + phi) + L - W = 0, solved by Newton from the
    thrust-free alpha (L = W)."""
    af = aircraft.airframe
    weight = mass * aircraft.environment.g
    qS = 0.5 * rho * V**2 * af.S
    phi = af.mount_angle
    alpha = (weight / qS - af.CL0) / af.CLalpha
    for _ in range(_NEWTON_STEPS):
        CL = af.CL0 + af.CLalpha * alpha
        drag = qS * (af.CD0 + af.k * CL**2)
        tangent = np.tan(alpha + phi)
        residual = drag * tangent + qS * CL - weight
        slope = qS * 2 * af.k * CL * af.CLalpha * tangent + drag / np.cos(alpha + phi)**2 + qS * af.CLalpha
        step = residual / slope
        alpha = alpha - step
        if np.all(np.abs(step) < 1e-15):
            break
    CL = af.CL0 + af.CLalpha * alpha
    drag = qS * (af.CD0 + af.k * CL**2)
    return alpha, drag / np.cos(alpha + phi), CL, qS


def _advance_ratio(fan, c):
    """Root J of CT(J) - c J^2 = 0, c = T_P/(rho V^2 D^2) (Eq. 17-18 with n = V/(J D)).

    Safeguarded Newton on a bracket [0, J_hi]; the bracket extends past the
    table (to 4 J_max) so that a J beyond the table is reported, not lost.
    NaN where even the extended bracket holds no sign change.
    """
    def g(J):
        return fan.thrust_coefficient(J) - c * J**2

    if fan.fit is None:   # the default polynomial fit: its derivative exactly
        slope = np.polyder(np.asarray(fan.CT_coefficients))

        def dg(J):
            return np.polyval(slope, J) - 2 * c * J
    else:
        def dg(J, h=1e-6):
            return (fan.thrust_coefficient(J + h) - fan.thrust_coefficient(J - h)) / (2 * h) - 2 * c * J

    lo = np.zeros_like(c)
    hi = np.full_like(c, fan.J_max)
    for _ in range(2):  # widen to 2 J_max, 4 J_max where CT(J_max) is still above c J_max^2
        hi = np.where(g(hi) > 0, 2 * hi, hi)
    has_root = (g(lo) > 0) & (g(hi) <= 0)
    J = 0.5 * (lo + hi)
    for _ in range(_NEWTON_STEPS):
        value = g(J)
        lo = np.where(value > 0, J, lo)
        hi = np.where(value > 0, hi, J)
        newton = J - value / dg(J)
        # inside the bracket, its ends included: at the root Newton stays where it is, which is an end
        # of the bracket (a strict test sent that step to the bisection, and the converged root was
        # bisected away until the bracket was 1e-14 wide: 46 steps instead of 3-5, measured)
        J_new = np.where((newton >= lo) & (newton <= hi), newton, 0.5 * (lo + hi))
        converged = np.all(np.abs(J_new - J) < 1e-14)
        J = J_new
        if converged:
            break
    return np.where(has_root, J, np.nan)


def static_chain(aircraft: Aircraft, NS, NP, h, V, Q_B):
    """The static chain of MODEL.md s.9 on broadcast arrays; a dict of arrays.

    trim -> fan speed from thrust -> fan torque -> motor current (torque
    balance, Eq. 16) -> motor voltage (Eq. 15) -> cell current and voltage
    (the aircraft's ESC model, Eq. 12-14) -> duty cycle.
    """
    ac = aircraft
    fan, motor, cell = ac.ducted_fan, ac.motor, ac.cell
    NS, NP, h, V, Q_B = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (NS, NP, h, V, Q_B)))
    rho = ac.environment.density(h)
    mass = ac.airframe.mass + NS * NP * cell.mass                              # Eq. 26
    alpha, thrust, CL, qS = _level_trim(ac, mass, rho, V)
    T_P = thrust / motor.n_units
    D = fan.diameter
    J = _advance_ratio(fan, T_P / (rho * V**2 * D**2))
    n = V / (J * D)                                                            # Eq. 17
    CT, CQ = fan.thrust_coefficient(J), fan.torque_coefficient(J)
    Q_P = CQ * rho * n**2 * D**5                                               # Eq. 18
    omega = 2 * math.pi * n
    I_M = (Q_P + motor.damping * omega) / motor.KT                             # Eq. 16, Q_M = Q_P
    U_M = motor.KV * omega + motor.R * I_M                                     # Eq. 15
    if ac.esc_model == "current":
        I_B = motor.n_units * I_M / NP                                         # I_BP = n I_M
        no_power = np.zeros_like(I_B, dtype=bool)
    else:
        # eta NS NP U_B I_B = n U_M I_M with U_B = a - b I_B: the smaller root
        a, b = cell.voltage_affine(Q_B)
        p = motor.n_units * U_M * I_M / (NS * NP * ac.esc.efficiency)
        discriminant = a**2 - 4 * b * p
        no_power = discriminant < 0
        I_B = np.where(no_power, np.nan, 2 * p / (a + np.sqrt(np.maximum(discriminant, 0.0))))
    U_B = cell.voltage(Q_B, I_B)
    U_BP, I_BP = NS * U_B, NP * I_B
    CD = ac.airframe.CD0 + ac.airframe.k * CL**2
    return dict(NS=NS, NP=NP, h=h, V=V, Q_B=Q_B, rho=rho, mass=mass, weight=mass * ac.environment.g,
                alpha=alpha, gamma=np.zeros_like(V), CL=CL, CD=CD, L=qS * CL, D=qS * CD,
                thrust=thrust, T_P=T_P, J=J, n=n, omega=omega, CT=CT, CQ=CQ, Q_P=Q_P,
                eta_P=J * CT / (2 * math.pi * CQ), Q_M=Q_P, I_M=I_M, U_M=U_M,
                I_B=I_B, U_B=U_B, U_BP=U_BP, I_BP=I_BP, nu=U_M / U_BP,
                power_battery=U_BP * I_BP, power_motor=motor.n_units * U_M * I_M,
                power_shaft=motor.n_units * Q_P * omega, power_air=thrust * np.cos(alpha + ac.airframe.mount_angle) * V,
                soc=1 - Q_B / cell.Q_rated, _no_power=no_power)


def limit_checks(aircraft: Aircraft, s):
    """(mask of violation, message(i)) pairs: the path limits the components declare
    (MODEL.md s.6, :func:`emodel.components.path_limits`) on the quantities this
    chain computes, and the two ways the chain itself can fail to close."""
    from emodel.components import path_limits
    from emodel.components.base import format_quantity

    out = [
        (np.isnan(s["J"]),
         lambda i: f"the fans cannot produce {s['thrust'][i]:.2f} N at {s['V'][i]:.2f} m/s "
                   f"(no advance ratio solves CT(J) rho n^2 D^4 = T/n_units)"),
        (s["_no_power"],
         lambda i: f"the pack cannot deliver {s['power_motor'][i]:.1f} W to the motors "
                   f"(power ESC model: no cell current solves eta U_BP I_BP = n U_M I_M)"),
    ]
    for limit in path_limits(aircraft):
        if limit.quantity not in s:
            continue  # not a quantity of the steady chain (held by the trim itself, e.g. gamma = 0)
        values = s[limit.quantity]

        def message(i, limit=limit, values=values):
            verb = "exceeds" if limit.side == "upper" else "is below"
            if limit.quantity == "nu":
                return f"duty cycle would need {values[i]:.2f} (> 1)"
            return (f"{limit.label}: {format_quantity(values[i], limit.units)} {verb} the limit "
                    f"{format_quantity(limit.value, limit.units)}")
        out.append((limit.violated(values), message))
    return out


def _feasible(aircraft, s):
    infeasible = np.zeros(np.shape(s["V"]), dtype=bool)
    for mask, _ in limit_checks(aircraft, s):
        infeasible |= mask
    return ~infeasible


def _violations(aircraft, s, index=()):
    return [message(index) for mask, message in limit_checks(aircraft, s) if mask[index]]


def steady_point(aircraft: Aircraft, *, NS, NP, h, V, Q_B=0.0) -> dict:
    """:func:`steady_state` as a plain dict (no pandas: what a solve's initial guess needs)."""
    s = static_chain(aircraft, NS, NP, h, V, Q_B)
    violations = _violations(aircraft, s)
    out = {k: float(v) for k, v in s.items() if not k.startswith("_")}
    out.update(esc_model=aircraft.esc_model, feasible=not violations, violations="; ".join(violations))
    return out


def steady_state(aircraft: Aircraft, *, NS, NP, h, V, Q_B=0.0, esc_model=None):
    """Steady level flight at airspeed V (m/s), altitude h (m), with Q_B Ah per
    cell already drawn, for an NS x NP pack (MODEL.md s.9).

    Returns a Series (SI units; angles in rad): the trim (alpha, CL, CD, L, D,
    thrust), the fan (J, n, omega, CT, CQ, T_P, Q_P, eta_P), the motor (I_M,
    U_M, Q_M), the cell and pack (I_B, U_B, I_BP, U_BP, soc), the duty cycle
    nu, the powers (power_battery = U_BP I_BP, power_motor, power_shaft,
    power_air), ``feasible`` and ``violations`` (the limits of MODEL.md s.6
    that the point breaks, as sentences; empty when feasible).  ``esc_model``:
    "current" or "power" (None: the aircraft's, ``aircraft.esc_model``).
    """
    import pandas as pd

    return pd.Series(steady_point(aircraft.with_esc_model(esc_model), NS=NS, NP=NP, h=h, V=V, Q_B=Q_B),
                     dtype=object)


def _ideal_current(aircraft: Aircraft, NS, NP, h, V, Q_B):
    """Cell current of the idealised chain of MODEL.md s.9: thrust along the path
    (L = W, T = D), every efficiency 1, and a cell without resistance or
    polarisation-current drop (U_B = a(Q_B), R_B = 0), so I_B = D V/(NS NP a)."""
    ac = aircraft
    af = ac.airframe
    rho = ac.environment.density(h)
    mass = af.mass + NS * NP * ac.cell.mass
    qS = 0.5 * rho * V**2 * af.S
    CL = mass * ac.environment.g / qS
    open_circuit, _ = ac.cell.voltage_affine(Q_B)
    I_B = qS * (af.CD0 + af.k * CL**2) * V / (NS * NP * open_circuit)
    alpha = (CL - af.CL0) / af.CLalpha
    alpha_min, alpha_max = af.alpha_bounds
    feasible = (alpha >= alpha_min) & (alpha <= alpha_max) & (V >= af.V_min) & (V <= af.V_max)
    return I_B, CL, feasible


def cruise_optimum(aircraft: Aircraft, *, NS, NP, h, Q_B, capacity, esc_model=None,
                   ideal=False, refine=True):
    """Range-optimal constant cruise speed spending ``capacity`` Ah per cell from
    ``Q_B`` Ah drawn (MODEL.md s.9).

    range(V) = integral over Q in [Q_B, Q_B + capacity] of 3600 V / I_B(V, Q) dQ
    (8-point Gauss-Legendre), maximised over V in [V_min, V_max] on a grid and
    refined by zooming to 1e-9 V_max (``refine=False``: the best grid speed, for
    a starting guess); a speed counts only if every quadrature node is feasible.  ``ideal=True`` uses the idealised chain (see ``_ideal_current``),
    whose optimum is the closed form CL* = sqrt(CD0/k).

    Returns a pandas Series: V, CL, alpha, range (m), endurance (s), I_B
    (time-mean, A), CL_ideal = sqrt(CD0/k), V_ideal (level speed at CL_ideal),
    feasible and violations (of the least-violating speed when no speed is
    feasible).  ``esc_model``: as :func:`steady_state`'s.
    """
    import pandas as pd

    return pd.Series(cruise_point(aircraft.with_esc_model(esc_model), NS=NS, NP=NP, h=h, Q_B=Q_B,
                                  capacity=capacity, ideal=ideal, refine=refine), dtype=object)


def cruise_point(aircraft: Aircraft, *, NS, NP, h, Q_B, capacity, ideal=False, refine=True) -> dict:
    """:func:`cruise_optimum` as a plain dict (no pandas)."""
    af = aircraft.airframe
    nodes, weights = np.polynomial.legendre.leggauss(_QUADRATURE_NODES)
    Q = Q_B + 0.5 * capacity * (nodes + 1.0)
    dQ = 0.5 * capacity * weights

    def evaluate(V):
        V = np.asarray(V, dtype=float)[..., None]
        if ideal:
            I_B, CL, ok = _ideal_current(aircraft, NS, NP, h, V, Q)
            s = None
        else:
            s = static_chain(aircraft, NS, NP, h, V, Q)
            I_B, CL, ok = s["I_B"], s["CL"], _feasible(aircraft, s)
        hours = np.sum(dQ / I_B, axis=-1)
        feasible = np.all(ok, axis=-1) & np.isfinite(hours)
        return np.where(feasible, 3600.0 * V[..., 0] * hours, -np.inf), hours, CL[..., 0], feasible, s

    grid = np.linspace(af.V_min, af.V_max, _SPEED_GRID)
    ranges, _, _, feasible, s_grid = evaluate(grid)
    CL_ideal = af.CL_ideal
    rho = aircraft.environment.density(h)
    weight = (af.mass + NS * NP * aircraft.cell.mass) * aircraft.environment.g
    result = dict(NS=float(NS), NP=float(NP), h=float(h), Q_B=float(Q_B), capacity=float(capacity),
                  CL_ideal=CL_ideal, V_ideal=math.sqrt(2 * weight / (rho * af.S * CL_ideal)))
    if not feasible.any():
        if s_grid is None:
            violation = "no speed in the envelope keeps alpha within its bounds"
        else:
            count = sum(mask.any(axis=-1).astype(int) for mask, _ in limit_checks(aircraft, s_grid))
            best = int(np.argmin(count))
            violation = "; ".join(sorted(set(
                m for j in range(len(Q)) for m in _violations(aircraft, s_grid, (best, j)))))
        result.update(V=np.nan, CL=np.nan, alpha=np.nan, range=np.nan, endurance=np.nan, I_B=np.nan,
                      feasible=False, violations=f"no feasible cruise speed; e.g. at "
                      f"{grid[best] if s_grid is not None else grid[0]:.1f} m/s: {violation}")
        return result

    best = int(np.argmax(ranges))
    low, high = grid[max(best - 1, 0)], grid[min(best + 1, len(grid) - 1)]
    candidates = np.array([grid[best]])
    # zoom: 9 speeds across the bracket, then the bracket around the best of them (a quarter
    # as wide), until it is 1e-9 V_max wide; range(V) is unimodal near its optimum
    while refine and high - low > 1e-9 * af.V_max:
        speeds = np.linspace(low, high, _ZOOM_POINTS)
        values = evaluate(speeds)[0]
        k = int(np.argmax(values))
        low, high = speeds[max(k - 1, 0)], speeds[min(k + 1, _ZOOM_POINTS - 1)]
        candidates = np.array([grid[best], speeds[k]])
    values, hours, CL, _, _ = evaluate(candidates)
    pick = int(np.argmax(values))
    V = candidates[pick]
    result.update(V=float(V), CL=float(CL[pick]), alpha=float((CL[pick] - af.CL0) / af.CLalpha),
                  range=float(values[pick]), endurance=float(3600.0 * hours[pick]),
                  I_B=float(capacity / hours[pick]), feasible=True, violations="")
    if not ideal:  # the trim angle includes the thrust's lift share
        result["alpha"] = float(static_chain(aircraft, NS, NP, h, V, Q_B)["alpha"])
    return result


def design_topology(aircraft: Aircraft, mission: str = "max_range", *, margin: float = 0.1,
                    esc_model=None, max_iterations: int = 50, tolerance: float = 1e-8):
    """Initial topology (NS, NP) for a mission by the paper's design method
    (MODEL.md s.10, Fig. 16).

    From the mission table: altitude ``h0``, start ``initial_consumed`` and the
    capacity budget ``capacity_fraction`` of what is left (default 0.1).  Then,
    until NS and NP stop moving:

    1. cruise speed: the steady range optimum (``cruise_optimum``) of the
       current design, or the speed of CL* = sqrt(CD0/k) while it is infeasible;
    2. thrust -> fan speed -> torque -> motor current I_M, and NP = n_units I_M
       / ((1 - margin) I_max): the cells carry the current with ``margin``
       spare for manoeuvres;
    3. motor voltage U_M -> NS = (1 + margin) U_M / U_B, with U_B the loaded
       cell voltage at the end of the budget (the lowest of the cruise):
       ``margin`` is the redundancy for voltage drop and manoeuvres;
    4. mass update m = m_A + NS NP m_C.

    NS, NP are continuous; NS_int, NP_int are rounded up and, like the
    continuous ones, clamped into the design box.  ``steady_*`` entries are the
    steady state of the rounded design at the final speed.  ``esc_model``: as
    :func:`steady_state`'s.
    """
    import pandas as pd

    return pd.Series(design_point(aircraft.with_esc_model(esc_model), mission, margin=margin,
                                  max_iterations=max_iterations, tolerance=tolerance), dtype=object)


def design_point(aircraft: Aircraft, mission: str = "max_range", *, margin: float = 0.1,
                 max_iterations: int = 50, tolerance: float = 1e-8) -> dict:
    """:func:`design_topology` as a plain dict (no pandas)."""
    if mission not in aircraft.missions:
        raise KeyError(f"mission {mission!r} not in the aircraft file; it has: "
                       f"{', '.join(aircraft.missions) or 'none'}")
    table = aircraft.missions[mission]
    cell, motor, box = aircraft.cell, aircraft.motor, aircraft.design
    h = float(table.get("h0", 0.0))
    Q_start = float(table.get("initial_consumed", 0.0))
    capacity = float(table.get("capacity_fraction", 0.1)) * (cell.Q_max - Q_start)
    Q_end = Q_start + capacity
    I_cell = (1.0 - margin) * cell.I_max
    U_cell = float(cell.voltage(Q_end, I_cell))

    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or max_iterations < 1:
        raise ValueError(f"design_topology: max_iterations must be a whole number >= 1, got {max_iterations!r}")
    NS, NP = float(box.NS_min), float(box.NP_min)
    V = math.nan
    converged = False
    for iteration in range(1, max_iterations + 1):
        optimum = cruise_point(aircraft, NS=NS, NP=NP, h=h, Q_B=Q_start, capacity=capacity)
        V = optimum["V"] if optimum["feasible"] else optimum["V_ideal"]
        V = min(max(V, aircraft.airframe.V_min), aircraft.airframe.V_max)
        s = static_chain(aircraft, NS, NP, h, V, Q_end)
        NP_new = float(np.clip(motor.n_units * s["I_M"] / I_cell, box.NP_min, box.NP_max))
        NS_new = float(np.clip((1.0 + margin) * s["U_M"] / U_cell, box.NS_min, box.NS_max))
        step = max(abs(NS_new - NS), abs(NP_new - NP))
        NS, NP = NS_new, NP_new
        if step < tolerance:
            converged = True
            break
    NS_int = int(min(max(math.ceil(NS - 1e-9), box.NS_min), box.NS_max))
    NP_int = int(min(max(math.ceil(NP - 1e-9), box.NP_min), box.NP_max))
    steady = steady_point(aircraft, NS=NS_int, NP=NP_int, h=h, V=V, Q_B=Q_end)
    result = dict(mission=mission, NS=NS, NP=NP, NS_int=NS_int, NP_int=NP_int, V=V, h=h, Q_B=Q_start,
                  capacity=capacity, margin=margin, iterations=iteration, converged=converged)
    result.update({f"steady_{name}": value for name, value in steady.items()})
    return result
