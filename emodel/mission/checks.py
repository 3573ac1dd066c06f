"""Answers that check themselves: re-simulation, chattering, costates, mesh convergence.

``run_all(result)`` returns, for an optimal result,

* ``resimulation``: the dynamics integrated on every element of the mesh from
  the collocated state at its start, with the optimal controls interpolated as
  the scheme assumes them (linear between nodes for the trapezoid, constant
  over the interval for backward Euler, the element's collocation polynomial
  for Radau and Legendre), by CasADi's IDAS (a stiff DAE integrator: the
  algebraic equations are solved at every step).  Reported: the largest
  difference from the collocated state at the element's end, relative to the
  state's range over the phase or its declared scale, whichever is larger
  (the scheme's local error, as GPOPS-II's and
  Dymos' mesh-error estimates measure it).
* ``chattering``: controls and algebraic quantities whose node-to-node
  differences alternate in sign over a sustained stretch of a phase, or that
  pulse (swing up and down by a quarter of their range three times or more in a
  phase, whatever the period), with the likely cause and the standard remedies.
* ``hamiltonian``: H(t) = lambda(t) . f(x, u) from the NLP's multipliers of
  the discretised dynamics (:func:`costates`); for a free-final-time
  autonomous phase the continuous H is constant, so its spread relative to
  its scale is a check a student can run.

:func:`mesh_history` solves the same mission on meshes 2, 4, ... times finer
(``solve(check_mesh=True)``), each started from the coarser solution, until the
objective moves by less than a tolerance.  It follows the local optimum it
starts from: a solve started afresh on a finer mesh may find another one, which
no mesh check can tell from a discretisation error.

Costate convention.  lambda_i(t) is the sensitivity of the optimal objective,
written as a minimisation J (J = -objective when maximising), to a jump of
state i at t: lambda = dJ*/dx(t).  Then H = lambda . f, lambda' = -dH/dx and
lambda(t_f) = dPhi/dx(t_f) (Pontryagin, with H = lambda . f for a Mayer
objective).  From the multiplier nu of a discretisation row c = 0 (Pyomo's
``dual`` = d objective / d bound): integral-form rows (trapezoid,
x_k - x_k-1 - h/2 (x'_k + x'_k-1) = 0) give lambda(t_k-1/2) = nu_J dc/dx_k;
differential-form rows at a point t_j (backward Euler, Radau, Legendre:
x'_j - (polynomial slope) = 0) give lambda(t_j) = -nu_J (dc/dx'_j) / w_j with
w_j the scheme's quadrature weight of the point (in tau), nu_J = nu for a
minimisation and -nu for a maximisation.
"""
from __future__ import annotations

import bisect
import contextlib
import os
import sys

import casadi as ca
import numpy as np
from pyomo.core.expr.calculus.derivatives import differentiate
from pyomo.dae import DerivativeVar

from emodel import pyo
from emodel.components.base import ALGEBRAIC, CONTROL, STATE
from emodel.dae import schemes
from emodel.mission.phase import MissionError
from emodel.solver.translate import Translator

RESIM_TOL = 1e-2          # local error (share of the state's range or scale) above which the mesh is too coarse
CHATTER_FRACTION = 0.25   # share of a phase's nodes in alternating steps that counts as chattering
CHATTER_MIN_RUN = 4       # alternating steps in a row that count as ringing
# the quantities of the electric chain, which pulse together when the throttle does
ELECTRIC = frozenset({"nu", "I_B", "U_B", "I_M", "U_M"})
PULSE_AMPLITUDE = 0.25    # swing, relative to the same reference, that counts as a pulse
PULSE_MIN_SWINGS = 6      # turning points in a phase (three up-and-down cycles) that count as pulsing
# nodes from one turning point of a rate-limited control to the next, for its pulsing to count as a
# periodic control the mesh resolves, not as chattering: at least this many for the median half-cycle (a
# ramp of three intervals or more), and no two reversals at the very next node in a row (that is node-to-node
# alternation).  The median, not the shortest: the refined loiter's descent cycles its angle of attack within
# the rate limit along the speed limit with half-cycles of 4-5 nodes, and entering the cycle it spans fewer
# (bwb6, re-simulation error under 0.1 %: at 10 x 6, 1077 nodes, 3 of 19 half-cycles of 2 nodes; at 7 x 7,
# 1029 nodes, one of 17 a single node)
PERIODIC_MIN_NODES = 3
CHATTER_AMPLITUDE = 0.02  # step size, relative to the quantity's range (or its limit), that counts
# what the variation of H over the arcs could still change the objective by, relative to the objective,
# that counts as constant: on max_range at 12 x 16 refined to 332 intervals (0.03 % short of the range on
# 1920 uniform intervals) it is 0.034 %, on the 60-interval mesh 4 %
HAMILTONIAN_TOL = 1e-3
BOUND_RTOL = 1e-3   # t_f this close to a bound (relative) is on it, for the Hamiltonian as for the active limits
# |mean H - expected| relative to H's scale: the mean is the t_f stationarity of the NLP itself, which
# IPOPT satisfies to its tolerance (1e-8), so a larger gap means the multipliers are read wrongly
STATIONARITY_TOL = 1e-5


# -- the DAE at one node -----------------------------------------------------------------
class NodeDAE:
    """The phase's model equations at one node as CasADi functions of
    (x states, z algebraics, u controls, p the rest): ``f`` gives dx/dtau, ``g``
    the algebraic residuals.  Names in ``states``, ``algebraics``, ``controls``."""

    def __init__(self, phase):
        taus = list(phase.tau)
        t_star = taus[len(taus) // 2]
        quantities = phase.quantities()
        role: dict[int, tuple[str, str]] = {}
        self.states, self.algebraics, self.controls = [], [], []
        for name, q in quantities.items():
            if q.kind not in (STATE, ALGEBRAIC, CONTROL) or t_star not in q.component.index_set():
                continue
            data = q.component[t_star]
            {STATE: self.states, ALGEBRAIC: self.algebraics, CONTROL: self.controls}[q.kind].append(name)
            role[id(data)] = (q.kind, name)
            if q.kind == STATE:
                role[id(q.block.component(f"d{name}_dt")[t_star])] = ("derivative", name)
        sym = {STATE: {n: ca.SX.sym(n) for n in self.states},
               ALGEBRAIC: {n: ca.SX.sym(n) for n in self.algebraics},
               CONTROL: {n: ca.SX.sym(n) for n in self.controls}}
        self.params: list = []
        p_syms: list = []
        p_of: dict[int, object] = {}

        def leaf(obj):
            r = role.get(id(obj))
            if r is not None:
                if r[0] == "derivative":
                    raise ValueError(f"{obj.name}: a rate appears outside its own ODE")
                return sym[r[0]][r[1]]
            s = p_of.get(id(obj))
            if s is None:
                s = p_of[id(obj)] = ca.SX.sym(f"p{len(p_syms)}")
                p_syms.append(s)
                self.params.append(obj)
            return s

        translate = Translator(leaf)
        rates, residuals = {}, []
        for path, (constraint, kind) in phase.vehicle.model_equations().items():
            if t_star not in constraint.index_set():
                continue
            data = constraint[t_star]
            translate.where = data
            lhs, rhs = data.expr.args
            if kind == "ode":
                _, name = role[id(lhs)]
                rates[name] = translate(rhs)
            else:
                residuals.append(ca.SX(translate(lhs)) - ca.SX(translate(rhs)))
        if len(residuals) != len(self.algebraics):
            raise ValueError(f"phase {phase.name!r}: {len(residuals)} algebraic equations for "
                             f"{len(self.algebraics)} algebraic quantities ({', '.join(self.algebraics)}): "
                             "the components' declarations do not close the DAE")
        x = ca.vertcat(*sym[STATE].values())
        z = ca.vertcat(*sym[ALGEBRAIC].values())
        u = ca.vertcat(*sym[CONTROL].values())
        p = ca.vertcat(*p_syms) if p_syms else ca.SX(0, 1)
        f = ca.vertcat(*[ca.SX(rates[n]) for n in self.states])
        g = ca.vertcat(*residuals) if residuals else ca.SX(0, 1)
        self.x, self.z, self.u, self.p, self.f, self.g = x, z, u, p, f, g
        self.rate = ca.Function("rate", [x, z, u, p], [f])

    def parameter_values(self):
        return np.array([pyo.value(o) for o in self.params], dtype=float)


def _values(phase, name):
    comp = phase.quantity(name)
    return np.array([pyo.value(comp[t]) for t in phase.tau], dtype=float)


def _control_nodes(phase):
    """(local positions s of the control nodes in an element, and per element the
    indices of those nodes): how the scheme interpolates a control."""
    taus = list(phase.tau)
    index = {t: k for k, t in enumerate(taus)}
    out = []
    for a, b, inside in schemes.elements(phase.tau):
        if phase.scheme == "trapezoidal":
            nodes = [a, b]
        elif phase.scheme == "backward_euler":
            nodes = [b]
        else:
            nodes = inside
        out.append((a, b, [(t - a) / (b - a) for t in nodes], [index[t] for t in nodes]))
    return out


def resimulate(result) -> dict:
    """Integrate every element of every phase (see the module docstring)."""
    worst = {"max_error": 0.0, "state": None, "phase": None, "element": None}
    per_phase = []
    for phase in result.mission.phases:
        try:
            dae = NodeDAE(phase)
        except ValueError as exc:
            return {"ok": False, "error": str(exc)}
        p = dae.parameter_values()
        X = np.array([_values(phase, n) for n in dae.states])
        Z = np.array([_values(phase, n) for n in dae.algebraics])
        U = np.array([_values(phase, n) for n in dae.controls])
        # relative to the state's range over the phase, or to its declared scale (1 / scaling
        # factor: 35 m/s for V, 0.26 rad for gamma) where it hardly moves
        typical = np.array([1.0 / phase.quantities()[n].block.scaling_factor[phase.quantity(n)]
                            for n in dae.states])
        scale = np.maximum(np.ptp(X, axis=1), typical)
        layout = _control_nodes(phase)
        local_positions = layout[0][2]
        npts = len(local_positions)
        s = ca.SX.sym("s")
        U_nodes = ca.SX.sym("U", len(dae.controls), npts)
        basis = [_lagrange(local_positions, j, s) for j in range(npts)]
        u_of_s = sum((U_nodes[:, j] * basis[j] for j in range(npts)), ca.SX.zeros(len(dae.controls)))
        width = ca.SX.sym("width")
        ode = width * ca.substitute(dae.f, dae.u, u_of_s)
        alg = ca.substitute(dae.g, dae.u, u_of_s)
        params = ca.vertcat(width, ca.vec(U_nodes), dae.p)
        integrator = ca.integrator("resim", "idas", {"x": dae.x, "z": dae.z, "p": params, "t": s,
                                                     "ode": ode, "alg": alg},
                                   0.0, 1.0, {"abstol": 1e-10, "reltol": 1e-10, "calc_ic": True,
                                              "max_num_steps": 20000, "disable_internal_warnings": True})
        errors = np.zeros(len(layout))
        failed = []
        taus = list(phase.tau)
        index = {t: k for k, t in enumerate(taus)}
        starts = [index[a] for a, _, _, _ in layout]
        ends = [index[b] for _, b, _, _ in layout]
        P = np.array([np.concatenate([[b - a], U[:, nodes].ravel(order="F"), p]) for a, b, _, nodes in layout]).T
        for e, xf in enumerate(_integrate_elements(integrator, X[:, starts], Z[:, starts], P)):
            if xf is None:
                # no consistent algebraic state for the controls as interpolated at the element's
                # start (they leave the region where the equations have a solution): unresolved
                errors[e] = np.nan
                failed.append(e)
                continue
            rel = np.abs(xf - X[:, ends[e]]) / scale
            errors[e] = rel.max()
            if rel.max() > worst["max_error"]:
                worst.update(max_error=float(rel.max()), state=dae.states[int(rel.argmax())], phase=phase.name,
                             element=e, t=float(pyo.value(phase.tf) * layout[e][1]))
        per_phase.append({"phase": phase.name, "max_error": float(np.nanmax(errors)) if len(failed) < len(errors)
                          else None, "element_errors": errors.tolist(), "failed_elements": failed})
    failures = sum(len(p["failed_elements"]) for p in per_phase)
    worst.update(ok=worst["max_error"] <= RESIM_TOL and failures == 0, tol=RESIM_TOL, phases=per_phase,
                 failed_elements=failures)
    return worst


def _integrate_elements(integrator, X0, Z0, P) -> list:
    """The state at the end of each element (column e of the start states ``X0``, algebraics ``Z0``
    and parameters ``P``), None where IDAS could not integrate it.  Every element in one call of the
    integrator mapped over them (CasADi's serial map: the same integration of each element, measured
    on max_range at 12 x 16, 330 elements: 0.11 s against 0.19 s in one call each, every end state
    equal to the last bit); when an element fails, element by element to tell which."""
    n = P.shape[1]
    try:
        with _quiet_stderr():   # SUNDIALS prints its own failure notes; the report says it
            out = np.asarray(integrator.map(n)(x0=X0, z0=Z0, p=P)["xf"], dtype=float)
        return [out[:, e] for e in range(n)]
    except RuntimeError:
        pass
    ends = []
    for e in range(n):
        try:
            with _quiet_stderr():
                ends.append(np.asarray(integrator(x0=X0[:, e], z0=Z0[:, e], p=P[:, e])["xf"]).ravel())
        except RuntimeError:
            ends.append(None)
    return ends


def modes(phase) -> dict:
    """The lightly damped modes of the phase's linearised dynamics, element by element.

    At every node the DAE (x' = f(x, z, u), 0 = g(x, z, u)) is linearised and reduced to the
    states, A = f_x - f_z g_z^-1 g_x; its eigenvalues lambda with |Im| > |Re| are the lightly damped
    modes (the phugoid of the point mass; a stiff, well-damped mode is not one).  Returns
    ``{'resolution': h |lambda|_max per element (h its width in tau, lambda per unit tau: the same
    product in seconds), 'omega': |lambda|_max per node in rad/s}``; an element whose product exceeds
    the scheme's :meth:`~emodel.dae.schemes.Scheme.resolution` does not resolve the mode."""
    dae = NodeDAE(phase)
    taus = list(phase.tau)
    X = np.array([_values(phase, n) for n in dae.states])
    Z = np.array([_values(phase, n) for n in dae.algebraics])
    U = np.array([_values(phase, n) for n in dae.controls])
    parts = [ca.jacobian(dae.f, dae.x), ca.jacobian(dae.f, dae.z), ca.jacobian(dae.g, dae.x),
             ca.jacobian(dae.g, dae.z)]
    n = len(taus)
    jac = ca.Function("linearised", [dae.x, dae.z, dae.u, dae.p], [ca.densify(m) for m in parts]).map(n)
    p = np.repeat(dae.parameter_values()[:, None], n, axis=1)
    nx, nz = len(dae.states), len(dae.algebraics)
    # one call for every node: CasADi puts the mapped outputs side by side (rows x (n * cols))
    A, B, C, D = (np.array(m, dtype=float).reshape(r, n, c).transpose(1, 0, 2) if c else
                  np.zeros((n, r, 0)) for m, (r, c) in zip(jac(X, Z, U, p), ((nx, nx), (nx, nz), (nz, nx), (nz, nz))))
    omega = np.zeros(n)
    try:
        reduced = A - B @ np.linalg.solve(D, C) if nz else A
        lam = np.linalg.eigvals(reduced)
        light = np.where(np.abs(lam.imag) > np.abs(lam.real), np.abs(lam), 0.0)
        omega = light.max(axis=1)
    except np.linalg.LinAlgError:   # a singular algebraic Jacobian somewhere: node by node
        for k in range(n):
            try:
                lam = np.linalg.eigvals(A[k] - B[k] @ np.linalg.solve(D[k], C[k]) if nz else A[k])
            except np.linalg.LinAlgError:
                continue
            light = lam[np.abs(lam.imag) > np.abs(lam.real)]
            omega[k] = float(np.abs(light).max()) if len(light) else 0.0
    index = {t: k for k, t in enumerate(taus)}
    resolution = np.array([(b - a) * max(omega[index[a]], omega[index[b]], *(omega[index[t]] for t in inside))
                           for a, b, inside in schemes.elements(phase.tau)])
    return {"resolution": resolution, "omega": omega / pyo.value(phase.tf)}


@contextlib.contextmanager
def _quiet_stderr():
    """Silence the C libraries' writes to file descriptor 2 for a moment."""
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def _lagrange(nodes, j, s):
    term = 1.0
    for m, nm in enumerate(nodes):
        if m != j:
            term = term * (s - nm) / (nodes[j] - nm)
    return term


# -- chattering ----------------------------------------------------------------------------
def _alternation(values, amplitude):
    """(fraction of steps that alternate, longest run, first, last node of the runs)."""
    d = np.diff(values)
    big = np.abs(d) > amplitude
    flips = (d[:-1] * d[1:] < 0) & big[:-1] & big[1:]
    if not flips.any():
        return 0.0, 0, None, None
    runs, best, current = [], 0, 0
    for f in flips:
        current = current + 1 if f else 0
        best = max(best, current)
    where = np.nonzero(flips)[0]
    return float(flips.mean()), best, int(where[0]), int(where[-1] + 2)


def _swings(values, amplitude):
    """Indices of the turning points of ``values`` whose swing exceeds ``amplitude``
    (a zigzag with hysteresis: a reversal counts once the value has moved back by
    more than ``amplitude`` from the last extreme)."""
    turns, direction = [], 0
    extreme_index, extreme = 0, values[0]
    for k in range(1, len(values)):
        v = values[k]
        if direction >= 0 and v > extreme:
            extreme_index, extreme = k, v
            direction = 1 if direction == 0 and v - values[0] > amplitude else direction
        elif direction <= 0 and v < extreme:
            extreme_index, extreme = k, v
            direction = -1 if direction == 0 and values[0] - v > amplitude else direction
        if direction > 0 and extreme - v > amplitude:
            turns.append(extreme_index)
            direction, extreme_index, extreme = -1, k, v
        elif direction < 0 and v - extreme > amplitude:
            turns.append(extreme_index)
            direction, extreme_index, extreme = 1, k, v
    return turns


def chattering(result) -> dict:
    """Controls and algebraic quantities that alternate node to node, or pulse (swing up
    and down by a sizeable part of their range again and again) over a phase (see the
    module doc)."""
    mission = result.mission
    found, ringing = [], []
    for phase in mission.phases:
        limits = {(l.quantity, l.side): l.value for l in phase.vehicle.path_limits()}
        for name, q in phase.quantities().items():
            if q.kind not in (CONTROL, ALGEBRAIC):
                continue
            values = _values(phase, name)
            lo, hi = limits.get((name, "lower")), limits.get((name, "upper"))
            # the size a step must have to count: 2 % of the quantity's range over the phase, of
            # its limits' span or of its declared scale (1 / scaling factor), whichever is largest
            typical = 1.0 / q.block.scaling_factor[q.component]
            reference = max(np.ptp(values), 0.1 * typical, 1e-12)
            if lo is not None and hi is not None:
                reference = max(reference, 0.1 * (hi - lo))
            fraction, run, first, last = _alternation(values, CHATTER_AMPLITUDE * reference)
            turns = _swings(values, PULSE_AMPLITUDE * reference)
            if fraction >= CHATTER_FRACTION and run >= CHATTER_MIN_RUN:
                found.append({"phase": phase.name, "quantity": name, "units": q.units, "pattern": "node to node",
                              "reference": reference,
                              "fraction": fraction, "nodes": [first, last],
                              "amplitude": float(np.max(np.abs(np.diff(values[first:last + 1]))))})
            elif len(turns) >= PULSE_MIN_SWINGS:
                times = np.array(list(phase.tau))[turns] * pyo.value(phase.tf)
                found.append({"phase": phase.name, "quantity": name, "units": q.units, "pattern": "pulsing",
                              "reference": reference,
                              "swings": len(turns), "period_s": float(2 * np.mean(np.diff(times))),
                              "nodes": [int(turns[0]), int(turns[-1])],
                              "amplitude": float(np.ptp(values[turns[0]:turns[-1] + 1]))})
            elif run >= CHATTER_MIN_RUN:
                ringing.append({"phase": phase.name, "quantity": name, "nodes": [first, last], "run": run})
    found, periodic = _periodic_within_rate_limits(mission, found)
    if not found:
        return {"detected": False, "quantities": [], "ringing": ringing, "periodic": periodic}
    controls = {c for ph in mission.phases for c in ph.control_names()}
    pulsing = [q for q in found if q["quantity"] in controls]
    # the control that pulses: the throttle when the electric chain pulses (it drives the cell current and
    # the voltages, and the angle of attack follows: the loiter), else the one whose swing is the largest
    # share of its range (the angle of attack at a corner of max_range), with the phase where it does
    electric = bool({q["quantity"] for q in found} & ELECTRIC)
    throttle = [q for q in pulsing if q["quantity"] in ELECTRIC]
    primary = max(throttle or pulsing, key=lambda q: q["amplitude"] / q["reference"]) if pulsing else None
    causes = []
    if mission.aircraft.esc_model == "current" and electric:
        causes.append("with the 'current' ESC model part throttle wastes the pack voltage the ESC does not pass on, "
                      "so pulsing the throttle (pulse-and-glide) beats steady flight: the continuous optimum "
                      "chatters (a relaxed control) and the mesh pulses at its own spacing")
    if any(ph.scheme == "trapezoidal" for ph in mission.phases):
        causes.append("the trapezoid's node-to-node mode: a control enters each interval's defect only as the "
                      "mean of its two nodes, so an alternating component costs nothing where the optimum has "
                      "a corner or a singular arc")
    if not causes:
        causes.append("an arc switch or a singular arc the mesh does not resolve (the optimum of the "
                      "continuous problem may be a relaxed control)")
    cause = "; or ".join(causes)
    remedies = []
    if primary is not None:
        name, where = primary["quantity"], primary["phase"]
        others = sorted({q["quantity"] for q in pulsing} - {name})
        also = f" (and {', '.join(others)}, which follow{'s' if len(others) == 1 else ''} it)" if others else ""
        remedies.append(f"limit or smooth {name}, the control that pulses (phase {where}){also}: a rate limit the "
                        f"aircraft can fly (the aircraft file's [rate_limits], which the ready missions apply; in "
                        f"a script {where}.rate_limit('{name}', per_second=...)) or {where}.smooth('{name}', "
                        "weight=...)")
    if mission.aircraft.esc_model == "current" and electric:
        remedies.append("the 'power' ESC model (an ideal converter: --esc-model power)")
    if any(ph.scheme == "trapezoidal" for ph in mission.phases) and not electric:
        remedies.append("an L-stable collocation (--scheme radau)")
    if (result.mesh_history or {}).get("mode") == "auto":
        remedies.append("(adaptive refinement ran: pulsing that follows the mesh is the continuous optimum's own, "
                        "a relaxed control, not an error of the mesh)")
    else:
        remedies.append("adaptive refinement, to see whether the pulsing follows the mesh (--mesh auto)")
    return {"detected": True, "quantities": found, "ringing": ringing, "cause": cause, "remedies": remedies,
            "periodic": periodic}


def _periodic_within_rate_limits(mission, found):
    """(chattering, periodic): a phase whose every pulsing control is held by a rate limit and swings
    over PERIODIC_MIN_NODES nodes or more from one turning point to the next (:func:`_resolved_cycle`)
    is a periodic control a pilot or an autopilot can fly (the rate-limited optimum of a pulse-and-glide),
    not chattering; the algebraic quantities that pulse with it in that phase go with it.  Node-to-node
    alternation always stays chattering."""
    by_phase = {}
    for q in found:
        by_phase.setdefault(q["phase"], []).append(q)
    keep, periodic = [], []
    for phase in mission.phases:
        items = by_phase.get(phase.name, [])
        limited = {c.quantity for c in phase.path_constraints if c.kind == "rate_limit"}
        controls = set(phase.control_names())
        pulsing = [q for q in items if q["quantity"] in controls]
        flyable = bool(pulsing) and all(q["pattern"] == "pulsing" and q["quantity"] in limited and
                                        _resolved_cycle(_values(phase, q["quantity"]),
                                                        PULSE_AMPLITUDE * q["reference"])
                                        for q in pulsing)
        if flyable and all(q["pattern"] == "pulsing" for q in items):
            periodic += [{**q, "pattern": "periodic within its rate limit" if q["quantity"] in controls
                          else "periodic, with the rate-limited controls"} for q in items]
        else:
            keep += items
    return keep, periodic


def _resolved_cycle(values, amplitude) -> bool:
    """Whether the pulsing of ``values`` (turning points by a swing of ``amplitude``) spans the mesh's
    nodes: the median half-cycle PERIODIC_MIN_NODES nodes or more, and no two half-cycles of one node in a
    row (node-to-node alternation)."""
    turns = _swings(values, amplitude)
    if len(turns) < 2:
        return False
    spans = np.diff(turns)
    alternating = bool(np.any((spans[1:] == 1) & (spans[:-1] == 1)))
    return not alternating and float(np.median(spans)) >= PERIODIC_MIN_NODES


# -- costates and the Hamiltonian -------------------------------------------------------------
def phase_states(phase) -> list[tuple]:
    """Every differential state of a phase, declared by a component or added by the user with
    pyomo.dae on the phase's block: (name, state Var, derivative Var, its discretisation rows)."""
    out, seen = [], set()
    for var in phase.block.component_objects(pyo.Var, descend_into=True):
        if not isinstance(var, DerivativeVar):
            continue
        rows = var.parent_block().component(var.local_name + "_disc_eq")
        state = var.get_state_var()
        if rows is None or id(state) in seen:
            continue
        seen.add(id(state))
        out.append((state.local_name, state, var, rows))
    return out


def _costates_by_phase(result) -> list[dict]:
    """Per phase: {'phase', 'tau', 't', 'lambda_<state>'...} as numpy arrays at the trapezoid's
    interval midpoints or the other schemes' collocation points, every state (user-added too)."""
    mission = result.mission
    duals = result._duals or {}
    if not duals:
        raise ValueError("no multipliers were loaded for this solve (the model has no 'dual' suffix)")
    sign = 1.0 if mission.sense == "min" else -1.0
    out, t0 = [], 0.0
    for phase in mission.phases:
        taus = list(phase.tau)
        tf = pyo.value(phase.tf)
        w = phase.weights()
        index = {t: k for k, t in enumerate(taus)}
        columns, where = {}, None
        trapezoid = schemes.scheme(phase.scheme).name == "trapezoidal"
        for name, state, deriv, rows in phase_states(phase):
            lam, at = [], []
            for t, row in rows.items():
                nu = sign * duals.get(row, 0.0)
                k = index[t]
                if trapezoid:
                    lam.append(nu * differentiate(row.body, wrt=state[t]))
                    at.append(0.5 * (taus[k - 1] + taus[k]))
                else:
                    lam.append(-nu * differentiate(row.body, wrt=deriv[t]) / w[k])
                    at.append(t)
            columns[f"lambda_{name}"] = np.array(lam, dtype=float)
            where = np.array(at)
        out.append({"phase": phase.name, "tau": where, "t": t0 + where * tf, **columns})
        t0 += tf
    return out


def costates(result):
    """A DataFrame: phase, t (s), one column ``lambda_<state>`` per state (user-added states too),
    at the trapezoid's interval midpoints or the other schemes' collocation points (convention in
    the module docstring); the Hamiltonian of each element is in ``hamiltonian(result)``."""
    import pandas as pd

    return pd.concat([pd.DataFrame(p) for p in _costates_by_phase(result)], ignore_index=True)


def _d_dtf(tf, expressions):
    """d value(e) / d tf of each expression, by a central difference (the rows that depend on t_f
    are linear in it: the ODE rows dX/dtau = t_f f, the rate limits, the smoothing terms)."""
    base = tf.value
    step = 1e-6 * max(abs(base), 1.0)
    values = []
    for delta in (step, -step):
        tf.set_value(base + delta, skip_validation=True)
        values.append(np.array([pyo.value(e) for e in expressions], dtype=float))
    tf.set_value(base, skip_validation=True)
    return (values[0] - values[1]) / (2 * step)


def _shares(phase):
    """For every mesh point, [(element, share of the point's quadrature weight)]: a trapezoid node
    splits its weight between the intervals on either side, a collocation point belongs to its element."""
    taus = list(phase.tau)
    index = {t: k for k, t in enumerate(taus)}
    out = {t: [] for t in taus}
    els = schemes.elements(phase.tau)
    if schemes.scheme(phase.scheme).name == "trapezoidal":
        for e, (a, b, _) in enumerate(els):
            out[a].append((e, 0.5 * (b - a)))
            out[b].append((e, 0.5 * (b - a)))
        for t, parts in out.items():
            total = sum(w for _, w in parts)
            out[t] = [(e, w / total) for e, w in parts]
    else:
        for e, (_, _, inside) in enumerate(els):
            for t in inside:
                out[t].append((e, 1.0))
        out[taus[0]] = [(0, 1.0)]
    return out, index


def _phase_hamiltonian(result, phase, duals, sign):
    """The Hamiltonian of every element of ``phase`` from the full Lagrangian (see hamiltonian())."""
    tf = phase.tf
    tfv = pyo.value(tf)
    els = schemes.elements(phase.tau)
    element_of = _element_finder(els)
    widths = np.array([b - a for a, b, _ in els])
    contrib = np.zeros(len(els))
    magnitude = np.zeros(len(els))
    shares, _ = _shares(phase)
    declared_odes = {id(c) for c, kind in phase.vehicle.model_equations().values() if kind == "ode"}
    no_tf = {id(c) for c, kind in phase.vehicle.model_equations().values() if kind != "ode"}
    rate_limits = {c.name: c for c in phase.path_constraints if c.kind == "rate_limit"}
    local_rows, local_where = [], []
    nonlocal_of_phase = []
    for comp in phase.block.component_objects(pyo.Constraint, active=True, descend_into=True):
        if comp.local_name.endswith("_disc_eq") or id(comp) in no_tf or comp.local_name == "legendre_control_ties":
            continue
        if comp.parent_block() is phase.block and comp.local_name in rate_limits:
            points = list(phase.tau)   # row k bounds the change from point k to point k + 1
            for (k, side), row in comp.items():
                local_rows.append(row)
                local_where.append([(element_of(points[k + 1]), 1.0)])
            continue
        if id(comp) in declared_odes:   # dX/dtau[t] == t_f * f[t]: d/dt_f = -f[t] = -dX/dtau[t] / t_f
            for t, row in comp.items():
                pi = sign * duals.get(row, 0.0)
                dx = row.expr.args[0]
                c = -pi * (-pyo.value(dx) / tfv)
                for e, share in shares[t]:
                    contrib[e] += share * c
                    magnitude[e] += share * abs(c)
            continue
        indexed_by_tau = comp.is_indexed() and any(s is phase.tau for s in _index_sets(comp))
        for idx, row in comp.items():
            t = _tau_of(idx, phase.tau) if indexed_by_tau else None
            if t is not None:
                local_rows.append(row)
                local_where.append(shares[t])
            else:
                nonlocal_of_phase.append(row)
    if local_rows:
        derivs = _d_dtf(tf, [r.body for r in local_rows])
        for row, d, where in zip(local_rows, derivs, local_where):
            c = -sign * duals.get(row, 0.0) * d
            for e, share in where:
                contrib[e] += share * c
                magnitude[e] += share * abs(c)
    # the smoothing terms of the phase: weight (dq/scale)^2 / ((z - a) t_f) per interval, in J_min with +
    if phase.smoothing:
        points = list(phase.tau)
        for sm in phase.smoothing:
            declared = phase.quantities()[sm.quantity]
            q = declared.component
            scale = 1.0 / declared.block.scaling_factor[q]
            for k, (a, z) in enumerate(zip(points[:-1], points[1:])):
                term = sm.weight * ((pyo.value(q[z]) - pyo.value(q[a])) / scale) ** 2 / ((z - a) * tfv)
                e = element_of(z)
                contrib[e] += -term / tfv
                magnitude[e] += term / tfv
    H = contrib / widths
    return H, magnitude / widths, nonlocal_of_phase


def _index_sets(comp):
    index = comp.index_set()
    return list(index.subsets()) if hasattr(index, "subsets") else [index]


def _tau_of(idx, tau):
    for part in (idx if isinstance(idx, tuple) else (idx,)):
        if part.__class__ is float or isinstance(part, (int, float)):
            if part in tau:
                return part
    return None


def _element_finder(els):
    """t -> the element e of ``els`` with a_e < t <= b_e (0 for none: t at or before the start), by
    bisection over the element ends (the elements follow one another)."""
    starts, ends = [a for a, _, _ in els], [b for _, b, _ in els]

    def find(t):
        e = bisect.bisect_left(ends, t)
        return e if e < len(ends) and starts[e] < t else 0
    return find


def hamiltonian(result) -> dict:
    """The Hamiltonian of each element from the NLP's full Lagrangian, and the value it should take.

    For every phase, H_e (per element e of width dtau_e) is the element's share of -dL/dt_f per unit
    tau: the ODE rows dX/dtau = t_f f contribute lambda . f (their multipliers, user-added states
    included), the rate limits, the smoothing terms and any other row at a point of the phase that
    depends on t_f (a user's path constraint on t_f) their own terms; the bounds on states and
    controls and the path constraints that do not contain t_f contribute nothing (complementarity:
    an active limit has c = 0, an inactive one a zero multiplier).  For an autonomous phase the
    continuous H is constant, and stationarity of the NLP in t_f gives the constant it must take:

        E = -dJ/dt_f (the objective's explicit t_f terms: 1 for minimum time, W2 for the climb)
            + the multipliers of the other rows that contain t_f (a requirement on t_f, a duration)
            + the multiplier of t_f's own bound when t_f sits on it,

    0 for a free final time with none of these (maximum range).  The mean of H over the phase (its
    quadrature, sum dtau_e H_e) equals E by the NLP's own stationarity in t_f: a mean off E means the
    multipliers are misread (``STATIONARITY_TOL``).  Constancy is judged on the arc, the elements
    between the first and the last: there the boundary conditions hold the rates and controls at t0
    and t_f (steady flight), while the continuous optimum's control may jump right after t0 (the
    climb's angle of attack: 0.151 rad trimmed at t0, 0.135 on the arc), so the element that holds
    the jump carries it in its H (their values are ``ends``).  How constant H is, is measured in the
    objective's own units: H_e = -dL/dh_e, so sum |H_e+1 - H_e| min(h_e, h_e+1) over the arc is what
    moving every node by up to its element's width could still gain, to first order
    (``variation``): a control switch that falls between two nodes shows as a jump of H there
    (max_range's climb and glide: H = 4.15 and -1.21 m/s), and the gain of moving it is the jump
    times the width of the element it falls in.  The check passes when that is at most
    ``HAMILTONIAN_TOL`` of the objective and the mean is E; with t_f fixed only the variation is
    checked (its multiplier is not part of the NLP)."""
    mission = result.mission
    duals = result._duals or {}
    if not duals:
        return {"ok": None, "error": "no multipliers were loaded for this solve (the model has no 'dual' suffix)"}
    try:
        sign = 1.0 if mission.sense == "min" else -1.0
    except MissionError:   # a mission solved inside a campaign: its multipliers are the campaign's objective's
        return {"ok": None, "error": "the mission was solved without an objective of its own (in a campaign): "
                                     "the Hamiltonian is the campaign's"}
    phase_rows = set()
    per_phase = []
    for phase in mission.phases:
        H, magnitude, _ = _phase_hamiltonian(result, phase, duals, sign)
        per_phase.append((phase, H, magnitude))
        for comp in phase.block.component_objects(pyo.Constraint, active=True, descend_into=True):
            phase_rows.add(id(comp))
    others = [row for comp in mission.model.component_objects(pyo.Constraint, active=True, descend_into=True)
              if id(comp) not in phase_rows for row in (comp.values() if comp.is_indexed() else [comp])]
    objective = mission.objective_value
    value = pyo.value(objective)
    reference = max(abs(value), 1e-12)
    out = []
    for phase, H, magnitude in per_phase:
        tf = phase.tf
        scale = float(magnitude.max()) if len(magnitude) else 0.0
        widths = np.array([b - a for a, b, _ in schemes.elements(phase.tau)])
        mean = float(np.dot(widths, H))
        arc = slice(1, len(H) - 1) if len(H) > 2 else slice(0, len(H))
        seconds = widths[arc] * pyo.value(tf)
        # what moving each node of the arc by up to its element's width could change the objective by, to
        # first order: H_e is -dL/dh_e, so a difference between neighbouring elements is the gain of moving
        # the node between them (a control switch that falls between nodes shows as a jump of H there)
        variation = float(np.sum(np.abs(np.diff(H[arc])) * np.minimum(seconds[1:], seconds[:-1])))
        entry = {"phase": phase.name, "free_final_time": not tf.fixed, "mean": mean,
                 "arc_mean": float(np.mean(H[arc])) if len(H) else 0.0,
                 "spread": float(np.ptp(H[arc])) if len(H) else 0.0, "scale": scale,
                 "ends": [float(H[0]), float(H[-1])] if len(H) else [],
                 "variation": variation, "relative_variation": variation / reference}
        entry["relative_spread"] = entry["spread"] / max(scale, 1e-300)
        expected, basis = None, "t_f is fixed: H is constant, at a value the NLP does not compute"
        if not tf.fixed:
            d_obj = float(_d_dtf(tf, [objective])[0]) * sign
            rows = [r for r in others if r.active]
            d_rows = _d_dtf(tf, [r.body for r in rows]) if rows else np.zeros(0)
            terms = sum(sign * duals.get(r, 0.0) * d for r, d in zip(rows, d_rows) if d != 0.0)
            expected = -d_obj + terms
            basis = "-dJ/dt_f" + (" + the multipliers of the rows with t_f" if terms else "")
            lo, hi = tf.bounds
            # the tolerance of the active limits (diagnose.binding_limits): an interior point stops a
            # little inside a bound whose multiplier is small, and both must call it the same
            at_bound = any(b is not None and abs(tf.value - b) <= BOUND_RTOL * max(abs(b), 1.0) for b in (lo, hi))
            if at_bound:   # the bound's multiplier closes the t_f stationarity: z = E_total - (above)
                expected = mean
                basis = f"t_f on its bound ({tf.value:g} s): the bound's multiplier"
        entry["expected"] = expected
        entry["expected_basis"] = basis
        off = 0.0 if expected is None else abs(mean - expected) / max(scale, 1e-300)
        entry["mean_error"] = None if expected is None else off
        entry["constant"] = bool(entry["relative_variation"] <= HAMILTONIAN_TOL and off <= STATIONARITY_TOL)
        settled = _settled_by_halving(result)
        if not entry["constant"] and off <= STATIONARITY_TOL and settled is not None:
            # the first-order bound overstates what moving the nodes can gain (a cycle at rate limits:
            # H jumps at every switch of a limit); the solve on every element halved measured it
            entry["settled_by_halving"] = settled
            entry["constant"] = settled["change"] <= HAMILTONIAN_TOL
        out.append(entry)
    return {"ok": all(p["constant"] for p in out) if out else None, "tol": HAMILTONIAN_TOL, "phases": out}


def _settled_by_halving(result):
    """{'change', 'intervals'} of the result's mesh confirmation (every element halved, solved again
    from the answer: Result.confirm_mesh), or None when there is none."""
    c = (result.mesh_history or {}).get("confirmation")
    if c is None or c.get("change") is None:
        return None
    return {"change": float(c["change"]), "intervals": c["intervals"]}


def variation_only(h) -> bool:
    """True when the Hamiltonian check ``h`` fails only on the first-order bound of its variation in some
    phase (its mean as expected, no confirmation by halving yet): what a solve on every element halved
    can settle (``Mission.solve``)."""
    return h.get("ok") is False and all(
        p["constant"] or (p.get("settled_by_halving") is None and (p.get("mean_error") or 0.0) <= STATIONARITY_TOL)
        for p in h["phases"])


# -- all of them ---------------------------------------------------------------------------
CHECKS = {"resimulation": resimulate, "chattering": chattering, "hamiltonian": hamiltonian}


def run_all(result) -> dict:
    return {name: check(result) for name, check in CHECKS.items()}


def warnings(checks) -> list[str]:
    """A line per check that says the answer may not mean what it seems."""
    out = []
    r = checks.get("resimulation", {})
    m = checks.get("mesh")
    if m is not None and m.get("mode") == "auto":   # refinement ran and stopped short: say why, not "refine"
        refine = (f"adaptive refinement stopped before it resolved it ({m.get('reason')}): a tighter budget or "
                  "tolerance (mesh_tol, max_intervals; --mesh-tol on the command line) or another scheme")
    else:
        refine = "refine the mesh: solve(mesh='auto') (the default; --mesh auto on the command line)"
    if r.get("ok") is False:
        if "error" in r:
            out.append(f"re-simulation could not run: {r['error']}")
        elif r.get("failed_elements"):
            out.append(f"the mesh does not resolve the dynamics: on {r['failed_elements']} element(s) the controls, "
                       "interpolated as the scheme assumes, admit no consistent start of the algebraic equations "
                       f"(largest error on the others {100 * r['max_error']:.2g} % of a state's range); {refine}")
        else:
            out.append(f"the mesh does not resolve the dynamics: re-simulating with the optimal controls moves "
                       f"{r['state']} by {100 * r['max_error']:.2g} % of its range in one element "
                       f"(phase {r['phase']}, t = {r['t']:.0f} s); {refine}")
    c = checks.get("chattering", {})
    if c.get("detected"):
        names = ", ".join(sorted({f"{q['quantity']}" for q in c["quantities"]}))
        phases = ", ".join(sorted({q["phase"] for q in c["quantities"]}))
        patterns = " and ".join(sorted({q["pattern"] for q in c["quantities"]}))
        out.append(f"chattering: {names} oscillate ({patterns}) in phase {phases}: the trajectory is not one "
                   f"you can fly as it stands. Likely cause: {c['cause']}. Remedies: " + "; ".join(c["remedies"]))
    if m is not None and m.get("mode") == "auto" and not m.get("converged"):
        out.append(f"not mesh-converged: {m.get('reason')}")
    confirmation = (m or {}).get("confirmation")
    if confirmation is not None and confirmation.get("settled") is False:
        out.append(f"not mesh-converged: halving every element moved the objective by "
                   f"{100 * confirmation['change']:.2g} % (tolerance {100 * m['objective_tol']:.2g} %)")
    h = checks.get("hamiltonian", {})
    if h.get("ok") is False and not c.get("detected"):
        worst = max((p for p in h["phases"] if p["constant"] is False), key=lambda p: p["relative_variation"])
        halved = worst.get("settled_by_halving")
        if halved is not None:
            out.append(f"the Hamiltonian is not constant in phase {worst['phase']}: halving every element moved the "
                       f"objective by {100 * halved['change']:.2g} % (tolerance {100 * h['tol']:.2g} %): the optimum "
                       "is not resolved on this mesh")
        elif worst["relative_variation"] > h["tol"]:
            out.append(f"the Hamiltonian is not constant in phase {worst['phase']}: moving the mesh nodes could still "
                       f"change the objective by {100 * worst['relative_variation']:.2g} % (to first order): the "
                       "optimum is not resolved (a control switch between nodes, a coarse mesh) or is not an "
                       "optimum of the continuous problem")
        else:
            out.append(f"the Hamiltonian in phase {worst['phase']} is constant but at {worst['mean']:.4g}, not at "
                       f"{worst['expected']:.4g} ({worst['expected_basis']}): the multipliers do not satisfy "
                       "the final-time condition")
    return out


def report_lines(checks) -> list[str]:
    """The checks as report lines (``check``) followed by the warnings."""
    lines = []
    r = checks.get("resimulation", {})
    if "max_error" in r:
        lines.append(f"check       re-simulation: largest local state error {100 * r['max_error']:.2g} % of the "
                     f"state's range ({r['state']}, phase {r['phase']})" if r["state"] else
                     "check       re-simulation: no state error")
    c = checks.get("chattering", {})
    if c:
        lines.append("check       chattering: " + ("detected" if c.get("detected") else "none") +
                     (f" ({len(c['ringing'])} short ringing stretches)" if c.get("ringing") else ""))
        resimulated = {p["phase"]: p for p in r.get("phases", [])}
        for phase in sorted({q["phase"] for q in c.get("periodic", [])}):
            names = ", ".join(q["quantity"] for q in c["periodic"] if q["phase"] == phase)
            # the cycle's ramps span nodes; whether the elements resolve the dynamics is the re-simulation's word
            own = resimulated.get(phase) or {}
            unresolved = bool(own.get("failed_elements")) or (own.get("max_error") or 0.0) > RESIM_TOL
            lines.append(f"check       periodic control in phase {phase}: {names} cycle within the rate limits, "
                         + (f"a trajectory that can be flown once the mesh resolves it (re-simulation error "
                            f"{100 * (own.get('max_error') or 0.0):.2g} % of a state's range in this phase)"
                            if unresolved else "resolved by the mesh: a trajectory that can be flown"))
    h = checks.get("hamiltonian", {})
    for p in h.get("phases", []):
        expected = (f"expected {p['expected']:.4g} ({p['expected_basis']})" if p["expected"] is not None
                    else f"expected constant ({p['expected_basis']})")
        verdict = "as expected" if p["constant"] else "NOT as expected"
        halved = p.get("settled_by_halving")
        measured = (f"; every element halved ({halved['intervals']} intervals) moved it by "
                    f"{100 * halved['change']:.2g} %" if halved else "")
        lines.append(f"check       Hamiltonian in phase {p['phase']}: mean {p['mean']:.4g}, {expected}; its variation "
                     f"could still move the objective by {100 * p['relative_variation']:.2g} %"
                     + (" to first order" if halved else "") + measured
                     + f" (tolerance {100 * h['tol']:.2g} %): {verdict}")
    lines += mesh_lines(checks.get("mesh"))
    lines += [f"warning     {w}" for w in warnings(checks)]
    return lines


def mesh_lines(m) -> list[str]:
    """The refinement history and the mesh confirmation as report lines."""
    if m is None:
        return []
    lines = []
    passes = m.get("passes") or []
    if m.get("mode") == "auto" and passes:
        steps = ", ".join(f"{p['nodes'] if 'nodes' in p else '?'} nodes: "
                          + ("failed" if p.get("objective") is None else f"{p['objective']:.6g}"
                             + (f" (error {100 * p['max_error']:.2g} %)" if p.get("max_error") is not None else ""))
                          for p in passes)
        verdict = "converged" if m.get("converged") else "NOT converged"
        lines.append(f"check       mesh: refined in {len(passes) - 1} pass(es), {verdict}: {m.get('reason')} "
                     f"(tolerance {100 * m['tol']:.2g} % of a state's range, objective {100 * m['objective_tol']:.2g} %); "
                     f"{steps}")
        start = m.get("start_mesh")
        if start is not None:
            lines.append("check       mesh: starting mesh " + ", ".join(
                f"{name} {start['requested'][name]} -> {n}" for name, n in start["used"].items()
                if n != start["requested"][name]) + f" intervals: {start['reason']}")
        if m.get("starts") and len(m["starts"]) > 1:
            lines.append("check       mesh: each start refined on its own mesh, the best kept: "
                         + ", ".join("failed" if v is None else f"{v:.6g}" for v in m["starts"]))
        if m.get("merged_starts"):
            lines.append(f"check       mesh: {m['merged_starts']} more start(s) ended at the optimum another start "
                         f"reached on the starting mesh (every variable within {m['same_point']:g}, relative): "
                         "refined once")
    c = m.get("confirmation")
    if c is not None:
        if c.get("change") is None:
            lines.append(f"check       mesh confirmation: {c['status']}")
        else:
            lines.append(f"check       mesh confirmation: every element halved ({c['intervals']} intervals) moves the "
                         f"objective by {100 * c['change']:.2g} % ({c['objective']:.6g}): "
                         + ("settled" if c["settled"] else "NOT settled")
                         + " for this local optimum (a solve from another start may find another one)")
    return lines
