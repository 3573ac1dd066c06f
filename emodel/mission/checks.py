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

import contextlib
import os
import sys

import casadi as ca
import numpy as np
from pyomo.core.expr.calculus.derivatives import differentiate

from emodel import pyo
from emodel.components.base import ALGEBRAIC, CONTROL, STATE
from emodel.dae import schemes
from emodel.solver.translate import Translator

RESIM_TOL = 1e-2          # local error (share of the state's range or scale) above which the mesh is too coarse
CHATTER_FRACTION = 0.25   # share of a phase's nodes in alternating steps that counts as chattering
CHATTER_MIN_RUN = 4       # alternating steps in a row that count as ringing
# the quantities of the electric chain, which pulse together when the throttle does
ELECTRIC = frozenset({"nu", "I_B", "U_B", "I_M", "U_M"})
PULSE_AMPLITUDE = 0.25    # swing, relative to the same reference, that counts as a pulse
PULSE_MIN_SWINGS = 6      # turning points in a phase (three up-and-down cycles) that count as pulsing
CHATTER_AMPLITUDE = 0.02  # step size, relative to the quantity's range (or its limit), that counts
HAMILTONIAN_TOL = 1e-2    # spread of H relative to its scale that counts as constant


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
        for e, (a, b, _, nodes) in enumerate(layout):
            k0, k1 = index[a], index[b]
            args = {"x0": X[:, k0], "z0": Z[:, k0],
                    "p": np.concatenate([[b - a], U[:, nodes].ravel(order="F"), p])}
            try:
                with _quiet_stderr():   # SUNDIALS prints its own failure notes; the report says it
                    out = integrator(**args)
            except RuntimeError:
                # no consistent algebraic state for the controls as interpolated at the element's
                # start (they leave the region where the equations have a solution): unresolved
                errors[e] = np.nan
                failed.append(e)
                continue
            rel = np.abs(np.asarray(out["xf"]).ravel() - X[:, k1]) / scale
            errors[e] = rel.max()
            if rel.max() > worst["max_error"]:
                worst.update(max_error=float(rel.max()), state=dae.states[int(rel.argmax())], phase=phase.name,
                             element=e, t=float(pyo.value(phase.tf) * b))
        per_phase.append({"phase": phase.name, "max_error": float(np.nanmax(errors)) if len(failed) < len(errors)
                          else None, "element_errors": errors.tolist(), "failed_elements": failed})
    failures = sum(len(p["failed_elements"]) for p in per_phase)
    worst.update(ok=worst["max_error"] <= RESIM_TOL and failures == 0, tol=RESIM_TOL, phases=per_phase,
                 failed_elements=failures)
    return worst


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
                              "fraction": fraction, "nodes": [first, last],
                              "amplitude": float(np.max(np.abs(np.diff(values[first:last + 1]))))})
            elif len(turns) >= PULSE_MIN_SWINGS:
                times = np.array(list(phase.tau))[turns] * pyo.value(phase.tf)
                found.append({"phase": phase.name, "quantity": name, "units": q.units, "pattern": "pulsing",
                              "swings": len(turns), "period_s": float(2 * np.mean(np.diff(times))),
                              "nodes": [int(turns[0]), int(turns[-1])],
                              "amplitude": float(np.ptp(values[turns[0]:turns[-1] + 1]))})
            elif run >= CHATTER_MIN_RUN:
                ringing.append({"phase": phase.name, "quantity": name, "nodes": [first, last], "run": run})
    if not found:
        return {"detected": False, "quantities": [], "ringing": ringing}
    chattering_names = {q["quantity"] for q in found}
    causes = []
    if mission.esc_model == "current" and chattering_names & ELECTRIC:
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
    controls = sorted({q["quantity"] for q in found} & {c for ph in mission.phases for c in ph.control_names()}) \
        or sorted({c for ph in mission.phases for c in ph.control_names()})
    remedies = [f"smooth the control: phase.smooth('{controls[0]}', weight=...) or "
                f"phase.rate_limit('{controls[0]}', per_second=...)"]
    if mission.esc_model == "current":
        remedies.append("the 'power' ESC model (an ideal converter: --esc-model power)")
    if any(ph.scheme == "trapezoidal" for ph in mission.phases):
        remedies.append("an L-stable collocation (--scheme radau)")
    remedies.append("a finer mesh, to see whether the pulsing follows the mesh (solve(check_mesh=True); "
                    "--check-mesh on the command line)")
    return {"detected": True, "quantities": found, "ringing": ringing, "cause": cause, "remedies": remedies}


# -- costates and the Hamiltonian -------------------------------------------------------------
def _costates_by_phase(result) -> list[dict]:
    """Per phase: {'phase', 'tau', 't', 'lambda_<state>'..., 'H', 'scale'} as numpy arrays at the
    trapezoid's interval midpoints or the other schemes' collocation points; 'scale' is the
    largest sum of |lambda_i f_i| (the size of the terms H is the sum of)."""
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
        columns, where, rates = {}, None, {}
        for name in phase.state_names():
            q = phase.quantities()[name]
            state = q.component
            deriv = q.block.component(f"d{name}_dt")
            rows = q.block.component(f"d{name}_dt_disc_eq")
            rates[name] = np.array([pyo.value(deriv[t]) for t in taus]) / tf   # dX/dt, physical time
            lam, at = [], []
            for t, row in rows.items():
                nu = sign * duals.get(row, 0.0)
                k = index[t]
                if phase.scheme == "trapezoidal":
                    lam.append(nu * differentiate(row.body, wrt=state[t]))
                    at.append(0.5 * (taus[k - 1] + taus[k]))
                else:
                    lam.append(-nu * differentiate(row.body, wrt=deriv[t]) / w[k])
                    at.append(t)
            columns[f"lambda_{name}"] = np.array(lam, dtype=float)
            where = np.array(at)
        H = np.zeros(len(where))
        terms = np.zeros(len(where))
        for name in phase.state_names():
            f = rates[name]
            f_at = 0.5 * (f[1:] + f[:-1]) if phase.scheme == "trapezoidal" else f[[index[t] for t in where]]
            H += columns[f"lambda_{name}"] * f_at
            terms += np.abs(columns[f"lambda_{name}"] * f_at)
        out.append({"phase": phase.name, "tau": where, "t": t0 + where * tf, **columns, "H": H,
                    "scale": float(terms.max()) if len(terms) else 0.0})
        t0 += tf
    return out


def costates(result):
    """A DataFrame: phase, t (s), one column ``lambda_<state>`` per state and ``H``,
    at the trapezoid's interval midpoints or the other schemes' collocation points
    (convention in the module docstring)."""
    import pandas as pd

    frames = [pd.DataFrame({k: v for k, v in p.items() if k != "scale"}) for p in _costates_by_phase(result)]
    return pd.concat(frames, ignore_index=True)


def hamiltonian(result) -> dict:
    """Spread of H over each phase relative to its scale (the largest sum of |lambda_i f_i|)."""
    try:
        phases = _costates_by_phase(result)
    except (ValueError, KeyError, AttributeError) as exc:
        return {"ok": None, "error": str(exc)}
    out = []
    for p, phase in zip(phases, result.mission.phases):
        H = p["H"]
        spread = float(np.ptp(H)) if len(H) else 0.0
        rel = spread / max(p["scale"], 1e-300)
        out.append({"phase": phase.name, "free_final_time": not phase.tf.fixed, "mean": float(np.mean(H)),
                    "spread": spread, "relative_spread": rel,
                    "constant": bool(rel <= HAMILTONIAN_TOL) if not phase.tf.fixed else None})
    checked = [p["constant"] for p in out if p["constant"] is not None]
    return {"ok": all(checked) if checked else None, "tol": HAMILTONIAN_TOL, "phases": out}


# -- all of them ---------------------------------------------------------------------------
def run_all(result) -> dict:
    return {"resimulation": resimulate(result), "chattering": chattering(result),
            "hamiltonian": hamiltonian(result)}


def warnings(checks) -> list[str]:
    """A line per check that says the answer may not mean what it seems."""
    out = []
    r = checks.get("resimulation", {})
    m = checks.get("mesh")
    if m is not None and m.get("converged"):   # the mesh check ran: asking for it again would not help
        refine = ("refine the mesh all the same to trust the trajectory (nfe: --nfe on the command line): "
                  "the objective has converged with the mesh, the trajectory has not")
    else:
        refine = "refine the mesh (solve(check_mesh=True); --check-mesh on the command line)"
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
    if m is not None and not m.get("converged"):
        out.append(f"not mesh-converged: the objective still moved by {100 * (m['history'][-1]['change'] or 0):.2g} % "
                   f"at the finest mesh tried (tolerance {100 * m['tol']:.2g} %)")
    h = checks.get("hamiltonian", {})
    if h.get("ok") is False and not c.get("detected"):
        worst = max((p for p in h["phases"] if p["constant"] is False), key=lambda p: p["relative_spread"])
        out.append(f"the Hamiltonian is not constant in phase {worst['phase']} (spread "
                   f"{100 * worst['relative_spread']:.2g} % of its scale): the optimum may be poorly resolved "
                   "(an arc switch between nodes)")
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
    h = checks.get("hamiltonian", {})
    for p in h.get("phases", []):
        verdict = ("constant" if p["constant"] else "NOT constant") if p["constant"] is not None else "(fixed t_f)"
        lines.append(f"check       Hamiltonian in phase {p['phase']}: mean {p['mean']:.4g}, spread "
                     f"{100 * p['relative_spread']:.2g} % of its scale, {verdict}")
    m = checks.get("mesh")
    if m is not None:
        steps = ", ".join(f"nfe {s['nfe']}: {s['objective']:.6g}" for s in m["history"])
        lines.append(f"check       mesh: {'converged' if m['converged'] else 'NOT converged'} for this local optimum "
                     f"({steps})")
    lines += [f"warning     {w}" for w in warnings(checks)]
    return lines


# -- mesh refinement -----------------------------------------------------------------------
def mesh_history(mission, result, *, tol, max_refinements, backend=None, options=None) -> dict:
    """Solve on meshes 2, 4, ... times finer, each started from the previous solution,
    until the objective changes by less than ``tol`` (relative)."""
    import time

    def nfe_of(ms):
        return "+".join(str(p.nfe) for p in ms.phases)

    history = [{"nfe": nfe_of(mission), "nodes": sum(p.nodes for p in mission.phases),
                "objective": result.summary["objective"], "change": None, "iterations": result.iterations,
                "seconds": result.solve_seconds}]
    current, previous = mission, result.summary["objective"]
    converged = False
    for _ in range(max_refinements):
        t0 = time.perf_counter()
        finer = current.refine(2)
        r = finer.solve(backend=backend, options=options, initialize=False, screen=False, restarts=())
        if not r.ok:
            history.append({"nfe": nfe_of(finer), "nodes": sum(p.nodes for p in finer.phases), "objective": None,
                            "change": None, "iterations": r.iterations, "seconds": time.perf_counter() - t0,
                            "status": r.status})
            break
        value = r.summary["objective"]
        change = abs(value - previous) / max(abs(previous), 1e-12)
        history.append({"nfe": nfe_of(finer), "nodes": sum(p.nodes for p in finer.phases), "objective": value,
                        "change": change, "iterations": r.iterations, "seconds": time.perf_counter() - t0})
        current, previous = finer, value
        if change < tol:
            converged = True
            break
    return {"converged": converged, "tol": tol, "history": history}
