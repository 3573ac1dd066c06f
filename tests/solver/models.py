"""Small reference problems shared by the solver tests."""
import pyomo.environ as pyo
from pyomo.dae import ContinuousSet, DerivativeVar


def hs071(rhs_prod=25.0, rhs_sq=40.0):
    """Hock & Schittkowski problem 71; optimum f* = 17.0140173 (HS 1981, IPOPT's example)."""
    m = pyo.ConcreteModel()
    m.x = pyo.Var([1, 2, 3, 4], bounds=(1, 5), initialize={1: 1, 2: 5, 3: 5, 4: 1})
    m.prod = pyo.Constraint(expr=m.x[1] * m.x[2] * m.x[3] * m.x[4] >= rhs_prod)
    m.sq = pyo.Constraint(expr=sum(m.x[i] ** 2 for i in m.x) == rhs_sq)
    m.obj = pyo.Objective(expr=m.x[1] * m.x[4] * (m.x[1] + m.x[2] + m.x[3]) + m.x[3])
    return m


def double_integrator(nfe):
    """min int_0^1 u^2 dt, x'' = u, x(0)=v(0)=0, x(1)=1, v(1)=0.

    Closed form (Bryson & Ho, minimum-energy transfer): u*(t) = 6 - 12 t,
    J* = int (6 - 12t)^2 dt = 12.
    """
    m = pyo.ConcreteModel()
    m.t = ContinuousSet(bounds=(0, 1))
    m.x = pyo.Var(m.t, initialize=0.5)
    m.v = pyo.Var(m.t, initialize=1.0)
    m.E = pyo.Var(m.t, initialize=6.0)
    m.u = pyo.Var(m.t, initialize=0.0)
    m.dx = DerivativeVar(m.x, wrt=m.t)
    m.dv = DerivativeVar(m.v, wrt=m.t)
    m.dE = DerivativeVar(m.E, wrt=m.t)
    m.ode_x = pyo.Constraint(m.t, rule=lambda m, t: m.dx[t] == m.v[t])
    m.ode_v = pyo.Constraint(m.t, rule=lambda m, t: m.dv[t] == m.u[t])
    m.ode_E = pyo.Constraint(m.t, rule=lambda m, t: m.dE[t] == m.u[t] ** 2)
    pyo.TransformationFactory("emodel.trapezoidal").apply_to(m, wrt=m.t, nfe=nfe)
    t0, t1 = m.t.first(), m.t.last()
    for var, value in ((m.x[t0], 0), (m.v[t0], 0), (m.E[t0], 0)):
        var.fix(value)
    m.end_x = pyo.Constraint(expr=m.x[t1] == 1)
    m.end_v = pyo.Constraint(expr=m.v[t1] == 0)
    m.obj = pyo.Objective(expr=m.E[t1])
    return m
