"""The transcriptions a mission phase can use, in one table (MODEL.md section 8).

=================  ===============================================  ==========================
scheme             what it writes on each interval                  order (smooth problems)
=================  ===============================================  ==========================
``trapezoidal``    X[k] - X[k-1] = h/2 (X'[k] + X'[k-1])             2   (emodel.trapezoidal)
``backward_euler`` X[k] - X[k-1] = h X'[k]                           1   (dae.finite_difference)
``radau``          X'(t_ij) = interpolating polynomial's slope       2 ncp - 1  (dae.collocation,
                   at the ncp Radau points of each element                     LAGRANGE-RADAU)
``legendre``       the same at the ncp Gauss points, plus continuity 2 ncp  (LAGRANGE-LEGENDRE)
                   X(t_i+1) = polynomial at the element's end
=================  ===============================================  ==========================

Every model equation (the ODE definitions X' = t_f f and the algebraic
equations) holds at every point of the mesh.  :func:`quadrature_weights` gives
the scheme's own quadrature on those points, so that a time mean or an
integral computed from node values is exact to the scheme's order.

Radau is L-stable, so a stiff mode (the rotor in the dynamic mode, time
constant 0.04 s against intervals of seconds) is damped instead of ringing from
node to node as it does with the A-stable trapezoid.

With Gauss (Legendre) collocation the element boundaries are not collocation
points: the controls there enter no collocation equation.  :func:`discretize`
ties each control at an interior element boundary to the polynomial through
the collocation values of the element that ends there, so that those values
mean something (and the NLP has no free, objective-neutral directions).
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from emodel import pyo

__all__ = ["SCHEMES", "Scheme", "scheme", "discretize", "quadrature_weights", "elements"]


@dataclass(frozen=True)
class Scheme:
    name: str
    collocation: bool          # ncp points per element (radau, legendre) or one interval per element
    default_ncp: int | None
    doc: str
    defect: str                # the per-interval equation, as text
    l_stable: bool             # damps a stiff mode in one step (no node-to-node ringing)

    def order(self, ncp=None) -> int:
        """The order of the state at the mesh points on a smooth problem (theory)."""
        ncp = ncp or self.default_ncp
        return {"trapezoidal": 2, "backward_euler": 1, "radau": 2 * (ncp or 0) - 1,
                "legendre": 2 * (ncp or 0)}[self.name]

    def local_order(self, ncp=None) -> int:
        """p with the error an element adds to the state ~ h^p on a smooth stretch: what mesh
        refinement uses to decide into how many parts to split an element (3 for the trapezoid,
        2 for backward Euler; ncp + 1, the stage order plus one, for collocation: the error at a
        corner of the solution, where refinement works, is not the superconvergent one)."""
        ncp = ncp or self.default_ncp
        return {"trapezoidal": 3, "backward_euler": 2}.get(self.name, (ncp or 0) + 1)

    def resolution(self, ncp=None) -> float:
        """The largest h |lambda| an element of width h may have for a lightly damped mode lambda of
        the linearised dynamics (|Im lambda| > |Re lambda|, e.g. the phugoid): beyond it the scheme
        aliases the oscillation, and an optimiser can gain from the discretisation error (the
        trapezoid's R(i w h) has modulus 1 and phase 2 atan(w h / 2): at w h = 2 the phase per step is
        79 % of the true one; measured on max_range, coarser elements in the glide let the optimum
        pump a phugoid the mesh does not resolve).  One interval of the trapezoid or backward Euler
        is one step; an element of ncp collocation points counts as ncp steps."""
        return 2.0 * (ncp or self.default_ncp or 1)


SCHEMES = {
    "trapezoidal": Scheme(
        "trapezoidal", False, None, "trapezoidal collocation (implicit trapezoid rule; A-stable, 2nd order)",
        "X[k] - X[k-1] = (tau_k - tau_k-1)/2 * (dX/dtau[k] + dX/dtau[k-1])", False),
    "backward_euler": Scheme(
        "backward_euler", False, None, "backward Euler finite differences (L-stable, 1st order)",
        "X[k] - X[k-1] = (tau_k - tau_k-1) * dX/dtau[k]", True),
    "radau": Scheme(
        "radau", True, 3, "Lagrange polynomials on Radau points (L-stable, order 2 ncp - 1)",
        "dX/dtau(t_i,j) = 1/h_i * sum_l a'_l(c_j) X(t_i,l),  j = 1..ncp  (slope of the degree-ncp "
        "polynomial through the element's start and its ncp Radau points)", True),
    "legendre": Scheme(
        "legendre", True, 3, "Lagrange polynomials on Gauss-Legendre points (A-stable, order 2 ncp)",
        "dX/dtau(t_i,j) = 1/h_i * sum_l a'_l(c_j) X(t_i,l),  j = 1..ncp;  X(t_i+1,0) = sum_l a_l(1) X(t_i,l)",
        False),
}


def scheme(name) -> Scheme:
    """The Scheme called ``name``; a one-line error naming the known ones otherwise."""
    try:
        return SCHEMES[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown scheme {name!r}; known: {', '.join(SCHEMES)}") from None


def discretize(block, tau, *, scheme_name, nfe, ncp=None, controls=(), owner=None):
    """Apply ``scheme_name`` with ``nfe`` intervals (elements of ``ncp`` points) to
    ``block`` along ``tau`` (every component of ``block`` indexed by ``tau`` is
    expanded onto the mesh).  ``controls``: indexed Vars over ``tau`` that are
    controls; Legendre ties them at interior element boundaries (see the module
    doc) with a Constraint ``legendre_control_ties`` on ``owner`` (default ``block``)."""
    s = scheme(scheme_name)
    if s.name == "trapezoidal":
        pyo.TransformationFactory("emodel.trapezoidal").apply_to(block, wrt=tau, nfe=nfe)
        return
    # pyomo.dae's own schemes register themselves when their module is imported (pyomo.environ
    # would import them; emodel does not import pyomo.environ: emodel.pyo)
    from pyomo.dae.plugins import colloc, finitedifference  # noqa: F401

    if s.name == "backward_euler":
        pyo.TransformationFactory("dae.finite_difference").apply_to(block, wrt=tau, nfe=nfe, scheme="BACKWARD")
    else:
        pyo.TransformationFactory("dae.collocation").apply_to(
            block, wrt=tau, nfe=nfe, ncp=ncp or s.default_ncp,
            scheme="LAGRANGE-RADAU" if s.name == "radau" else "LAGRANGE-LEGENDRE")
        if s.name == "legendre" and controls:
            _tie_boundary_controls(owner if owner is not None else block, tau, controls)


def elements(tau) -> list[tuple[float, float, list[float]]]:
    """(start, end, points) per finite element of a discretised ``tau``; ``points``
    are the mesh points in (start, end] (the end included when it is a point of
    the scheme's equations: all but Legendre, where only the interior ones are)."""
    info = tau.get_discretization_info()
    bounds = list(tau.get_finite_elements())
    points = list(tau)
    legendre = "LEGENDRE" in str(info.get("scheme", ""))
    out = []
    for a, b in zip(bounds[:-1], bounds[1:]):   # (the points are sorted: a ContinuousSet is)
        first, last = bisect.bisect_right(points, a), bisect.bisect_left(points, b)   # a < t < b: [first, last)
        if not legendre and last < len(points) and points[last] == b:
            last += 1
        inside = points[first:last]
        out.append((a, b, inside))
    return out


def _lagrange_weights(nodes, x):
    """Weights w with p(x) = sum w_j p(nodes_j) for every polynomial of degree < len(nodes)."""
    nodes = np.asarray(nodes, dtype=float)
    w = np.ones(len(nodes))
    for j, nj in enumerate(nodes):
        for m, nm in enumerate(nodes):
            if m != j:
                w[j] *= (x - nm) / (nj - nm)
    return w


def _integration_weights(nodes):
    """Weights b with integral_0^1 p = sum b_j p(nodes_j), nodes in [0, 1] (exact for
    degree < len(nodes)): the moment equations sum b_j c_j^k = 1/(k+1)."""
    nodes = np.asarray(nodes, dtype=float)
    k = np.arange(len(nodes))
    return np.linalg.solve(nodes[None, :] ** k[:, None], 1.0 / (k + 1.0))


def quadrature_weights(tau) -> np.ndarray:
    """Weights w on the points of a discretised ``tau`` (in order) with
    integral over tau of g ~ sum w_k g(tau_k), by the scheme's own quadrature:
    trapezoid, right-end rectangle (backward Euler), or the Radau / Gauss
    weights of each element (element boundaries get 0 with Legendre, and so
    does the start of each Radau element)."""
    info = tau.get_discretization_info()
    name = str(info.get("scheme", ""))
    points = list(tau)
    index = {t: k for k, t in enumerate(points)}
    w = np.zeros(len(points))
    if "TRAPEZOIDAL" in name:
        dt = np.diff(points)
        w[:-1] += dt / 2
        w[1:] += dt / 2
        return w
    if "BACKWARD" in name:
        w[1:] = np.diff(points)
        return w
    for a, b, inside in elements(tau):
        local = [(t - a) / (b - a) for t in inside]
        for t, bj in zip(inside, _integration_weights(local)):
            w[index[t]] += (b - a) * bj
    return w


def _tie_boundary_controls(block, tau, controls):
    """Legendre: u(element boundary) = the previous element's control polynomial there."""
    ties = []
    for (a, b, inside), _next in zip(elements(tau)[:-1], elements(tau)[1:]):
        local = [(t - a) / (b - a) for t in inside]
        weights = _lagrange_weights(local, 1.0)
        ties.append((b, list(zip(inside, weights))))

    def rule(blk, k, name):
        u = blk.find_component(name)
        boundary, terms = ties[k]
        return u[boundary] == sum(float(w) * u[t] for t, w in terms)

    names = [u.getname(fully_qualified=True, relative_to=block) for u in controls]
    block.legendre_control_ties = pyo.Constraint(range(len(ties)), names, rule=rule,
                                                 doc="Legendre: controls at interior element boundaries "
                                                     "follow the element's collocation polynomial")
