"""Benchmark the emodel_ipopt backend against a native CasADi transcription.

One optimal-control problem, a point-mass minimum-time climb with free
final time (states V, gamma, x, h, E; controls CL, thrust; path constraints
on speed, lift coefficient and power), discretised with the trapezoidal
rule at N intervals, solved three ways:

  (a) Pyomo + emodel.trapezoidal, SolverFactory('emodel_ipopt'), backend cyipopt
  (b) the same Pyomo model, backend casadi (CasADi's nlpsol('ipopt'))
  (c) the same discretisation written natively in CasADi, nlpsol('ipopt')

Prints one table (times in seconds, measured in this run) and the ratios
to (c).  Usage: python scripts/bench_backend.py [--sizes 50 200 800]
"""
from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np
import pyomo.environ as pyo
from pyomo.dae import ContinuousSet, DerivativeVar

import emodel  # noqa: F401  (registers emodel_ipopt, emodel.trapezoidal)

# Problem data (SI): a 25 kg aircraft, S = 1.6 m^2, polar CD = 0.022 + 0.045 CL^2
M, G, S, RHO = 25.0, 9.80665, 1.6, 1.2
CD0, K = 0.022, 0.045
T_MAX, P_MAX = 60.0, 1500.0        # N, W
V0, H_F = 20.0, 500.0              # m/s, m
OPTS = {"tol": 1e-8, "max_iter": 500}


def _rhs(V, gamma, CL, T):
    """Point-mass dynamics (CasADi), the same equations as build_pyomo's ODEs."""
    q = 0.5 * RHO * V**2 * S
    L, D = q * CL, q * (CD0 + K * CL**2)
    return (
        (T - D) / M - G * ca.sin(gamma),
        (L - M * G * ca.cos(gamma)) / (M * V),
        V * ca.cos(gamma),
        V * ca.sin(gamma),
        T * V,
    )


def _guess(tau):
    tf = 60.0
    return {"V": V0, "gamma": 0.15, "x": V0 * tf * tau, "h": H_F * tau, "E": 500.0 * tf * tau, "CL": 0.8, "T": 40.0, "tf": tf}


def build_pyomo(N):
    m = pyo.ConcreteModel()
    m.tau = ContinuousSet(bounds=(0, 1))
    m.tf = pyo.Var(bounds=(1, 1000), initialize=60.0)
    m.V = pyo.Var(m.tau, bounds=(12, 35))
    m.gamma = pyo.Var(m.tau, bounds=(-0.3, 0.3))
    m.x = pyo.Var(m.tau)
    m.h = pyo.Var(m.tau, bounds=(0, None))
    m.E = pyo.Var(m.tau)
    m.CL = pyo.Var(m.tau, bounds=(-0.2, 1.2))
    m.T = pyo.Var(m.tau, bounds=(0, T_MAX))
    states = ("V", "gamma", "x", "h", "E")
    for s in states:
        setattr(m, "d" + s, DerivativeVar(getattr(m, s), wrt=m.tau))

    # Lift and drag as named Expressions, the way emodel's components write
    # derived quantities: translated once per node and shared by the ODEs.
    m.q = pyo.Expression(m.tau, rule=lambda m, t: 0.5 * RHO * m.V[t] ** 2 * S)
    m.L = pyo.Expression(m.tau, rule=lambda m, t: m.q[t] * m.CL[t])
    m.D = pyo.Expression(m.tau, rule=lambda m, t: m.q[t] * (CD0 + K * m.CL[t] ** 2))
    rhs = {
        "V": lambda m, t: (m.T[t] - m.D[t]) / M - G * pyo.sin(m.gamma[t]),
        "gamma": lambda m, t: (m.L[t] - M * G * pyo.cos(m.gamma[t])) / (M * m.V[t]),
        "x": lambda m, t: m.V[t] * pyo.cos(m.gamma[t]),
        "h": lambda m, t: m.V[t] * pyo.sin(m.gamma[t]),
        "E": lambda m, t: m.T[t] * m.V[t],
    }

    def ode(i):
        def rule(m, t):
            return getattr(m, "d" + states[i])[t] == m.tf * rhs[states[i]](m, t)
        return rule

    for i, s in enumerate(states):
        setattr(m, "ode_" + s, pyo.Constraint(m.tau, rule=ode(i)))
    m.power = pyo.Constraint(m.tau, rule=lambda m, t: m.T[t] * m.V[t] <= P_MAX)
    pyo.TransformationFactory("emodel.trapezoidal").apply_to(m, wrt=m.tau, nfe=N)
    t0, t1 = m.tau.first(), m.tau.last()
    for t in m.tau:
        for k, v in _guess(t).items():
            if k != "tf":
                getattr(m, k)[t].set_value(v)
    for s, v in (("V", V0), ("gamma", 0.0), ("x", 0.0), ("h", 0.0), ("E", 0.0)):
        getattr(m, s)[t0].fix(v)
    m.end_h = pyo.Constraint(expr=m.h[t1] == H_F)
    m.end_gamma = pyo.Constraint(expr=m.gamma[t1] == 0)
    m.end_V = pyo.Constraint(expr=m.V[t1] == V0)
    m.obj = pyo.Objective(expr=m.tf + 1e-4 * m.E[t1])
    return m


def build_native(N):
    """The same NLP written by hand: states at N+1 nodes, trapezoid defects."""
    tau = np.linspace(0, 1, N + 1)
    X = ca.SX.sym("X", 5, N + 1)
    U = ca.SX.sym("U", 2, N + 1)
    tf = ca.SX.sym("tf")
    F = ca.horzcat(*[ca.vertcat(*_rhs(X[0, k], X[1, k], U[0, k], U[1, k])) for k in range(N + 1)]) * tf
    h = np.diff(tau)
    defects = [X[:, k] - X[:, k - 1] - h[k - 1] / 2 * (F[:, k] + F[:, k - 1]) for k in range(1, N + 1)]
    power = [U[1, k] * X[0, k] for k in range(N + 1)]
    g = ca.vertcat(*defects, *power, X[3, N] - H_F, X[1, N], X[0, N] - V0)
    lbg = np.r_[np.zeros(5 * N), -np.inf * np.ones(N + 1), 0, 0, 0]
    ubg = np.r_[np.zeros(5 * N), P_MAX * np.ones(N + 1), 0, 0, 0]
    w = ca.vertcat(ca.vec(X), ca.vec(U), tf)
    lbX = np.tile([[12], [-0.3], [-np.inf], [0], [-np.inf]], (1, N + 1))
    ubX = np.tile([[35], [0.3], [np.inf], [np.inf], [np.inf]], (1, N + 1))
    lbX[:, 0] = ubX[:, 0] = [V0, 0, 0, 0, 0]
    lbU = np.tile([[-0.2], [0]], (1, N + 1))
    ubU = np.tile([[1.2], [T_MAX]], (1, N + 1))
    guess = [_guess(t) for t in tau]
    X0 = np.array([[gg[s] for gg in guess] for s in ("V", "gamma", "x", "h", "E")])
    X0[:, 0] = [V0, 0, 0, 0, 0]
    U0 = np.array([[gg[s] for gg in guess] for s in ("CL", "T")])
    lbw = np.r_[lbX.ravel("F"), lbU.ravel("F"), 1]
    ubw = np.r_[ubX.ravel("F"), ubU.ravel("F"), 1000]
    w0 = np.r_[X0.ravel("F"), U0.ravel("F"), 60.0]
    f = tf + 1e-4 * X[4, N]
    return {"x": w, "f": f, "g": g}, dict(x0=w0, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg)


def run(N):
    row = {"N": N}
    t0 = time.perf_counter()
    m = build_pyomo(N)
    row["build"] = time.perf_counter() - t0
    solver = pyo.SolverFactory("emodel_ipopt")
    res = {}
    for tag, backend in (("a", "cyipopt"), ("b", "casadi")):
        mm = m if tag == "a" else build_pyomo(N)
        t0 = time.perf_counter()
        r = solver.solve(mm, backend=backend, options=OPTS)
        total = time.perf_counter() - t0
        tm = r.solver.timing
        res[tag] = dict(total=total, translate=tm["translate"], derivatives=tm["derivatives"], ipopt=tm["ipopt"],
                        iters=r.solver.iterations, obj=pyo.value(mm.obj), status=str(r.solver.termination_condition))
    t0 = time.perf_counter()
    prob, args = build_native(N)
    native_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    S = ca.nlpsol("native", "ipopt", prob, {"ipopt": {**OPTS, "print_level": 0, "sb": "yes"}, "print_time": False})
    construct = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = S(**args)
    ipopt = time.perf_counter() - t0
    res["c"] = dict(total=construct + ipopt, translate=native_build, derivatives=construct, ipopt=ipopt,
                    iters=S.stats()["iter_count"], obj=float(sol["f"]), status=S.stats()["return_status"])
    row.update(res)
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 200, 800])
    args = ap.parse_args(argv)
    print("| N | variant | Pyomo build+discretise s | translate s (c: native SX build) | derivatives / nlpsol build s | IPOPT s | "
          "total s: (a), (b) whole solve(); (c) nlpsol build + solve | iters | objective | rel. diff to (c) | total / (c) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for N in args.sizes:
        row = run(N)
        c = row["c"]
        for tag, name in (("a", "(a) emodel_ipopt cyipopt"), ("b", "(b) emodel_ipopt casadi"), ("c", "(c) native CasADi")):
            r = row[tag]
            build = f"{row['build']:.3f}" if tag != "c" else "-"
            rel = abs(r["obj"] - c["obj"]) / abs(c["obj"])
            print(f"| {N} | {name} | {build} | {r['translate']:.3f} | {r['derivatives']:.3f} | {r['ipopt']:.3f} | "
                  f"{r['total']:.3f} | {r['iters']} | {r['obj']:.10g} | {rel:.1e} | {r['total'] / c['total']:.2f} |")


if __name__ == "__main__":
    main()
