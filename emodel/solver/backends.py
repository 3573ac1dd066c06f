"""Three IPOPT front ends on one translated NLP: ``ipopt`` (the default), ``cyipopt``, ``casadi``.

All take the same scaled NLP (``PyomoNLP``) and return the same
``Outcome``; the Pyomo plugin turns it into ``SolverResults`` and suffixes.

* ``ipopt``, **the default**: emodel's exact CasADi callbacks (gradient,
  sparse Jacobian, sparse lower-triangular Hessian of the Lagrangian) on the
  libipopt in CasADi's wheel (Ipopt 3.14.19, MUMPS 5.8, METIS), through
  IPOPT's C interface (:mod:`emodel.solver.ipopt_c`): the linear algebra of
  nlpsol with no per-element copies.  Why it is the default: measured on the
  ready missions it takes 0.98-1.06x nlpsol's IPOPT time with the same
  iterations, and cyipopt 2.0-2.6x (MUMPS 5.5.1's linear solves are 2-3x
  slower per iteration, and cyipopt copies every Jacobian and Hessian entry
  through Python); see docs/backends.md.  It depends on a file inside another
  wheel, so it cannot break silently: before its first solve, the library is
  checked against the ``IpoptConfig.h`` shipped with it
  (:func:`emodel.solver.ipopt_c.unusable`); if anything is missing or
  different, one line on stderr says so and every solve goes to ``casadi``
  (the same Ipopt through nlpsol) instead.
* ``cyipopt``: the same callbacks through cyipopt-wheels (its own Ipopt
  3.14.11, MUMPS 5.5.1): the route of the design card, kept and tested on
  every ready mission to the default's answers.
* ``casadi``: CasADi's nlpsol, which builds its own derivative functions
  from the same SX graph.
"""
from __future__ import annotations

import contextlib
import re
import sys
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from emodel.solver import ipopt_options

BIG = 1e20  # IPOPT treats |bound| >= nlp_upper_bound_inf (1e19) as infinite


@dataclass
class Outcome:
    status: str              # IPOPT's return status name, e.g. "Solve_Succeeded"
    message: str
    x: np.ndarray | None     # scaled primal solution
    lam_g: np.ndarray | None  # scaled constraint multipliers (IPOPT sign)
    zl: np.ndarray | None
    zu: np.ndarray | None
    objective: float          # scaled, minimised objective value
    iterations: int
    seconds: float
    extra: dict = field(default_factory=dict)


# cyipopt's integer status -> IPOPT's ApplicationReturnStatus name
_IPOPT_STATUS = {
    0: "Solve_Succeeded", 1: "Solved_To_Acceptable_Level", 2: "Infeasible_Problem_Detected",
    3: "Search_Direction_Becomes_Too_Small", 4: "Diverging_Iterates", 5: "User_Requested_Stop",
    6: "Feasible_Point_Found", -1: "Maximum_Iterations_Exceeded", -2: "Restoration_Failed",
    -3: "Error_In_Step_Computation", -4: "Maximum_CpuTime_Exceeded", -5: "Maximum_WallTime_Exceeded",
    -10: "Not_Enough_Degrees_Of_Freedom", -11: "Invalid_Problem_Definition", -12: "Invalid_Option",
    -13: "Invalid_Number_Detected", -100: "Unrecoverable_Exception", -101: "NonIpopt_Exception_Thrown",
    -102: "Insufficient_Memory", -199: "Internal_Error",
}


def _clip_infinite(a):
    return np.clip(a, -BIG, BIG)


def _ipopt_options(options, tee):
    opts = ipopt_options.with_file_default(options or {})
    if not tee:
        opts.setdefault("print_level", 0)
        opts.setdefault("sb", "yes")
    return opts


class NonFiniteDerivative(ArithmeticError):
    """A derivative evaluated to NaN/inf at ``x`` (IPOPT crashes on those, see ``_finite``)."""

    def __init__(self, what, x):
        super().__init__(f"{what} is not finite")
        self.what, self.x = what, np.array(x)


def _finite(values, what, x):
    """``values``, or NonFiniteDerivative.  Every backend with our callbacks
    checks derivatives before IPOPT sees them: a non-finite Jacobian entry
    crashes the process with cyipopt-wheels 1.7.0.dev0 (segfault) and with
    CasADi's libipopt 3.14.19 (bus error), both reproduced here, while an
    exception stops IPOPT cleanly."""
    if not np.isfinite(values).all():
        raise NonFiniteDerivative(what, x)
    return values


class _CyipoptCallbacks:
    """cyipopt's problem object (derivatives through ``_finite``)."""

    def __init__(self, fn):
        self.fn = fn
        self.iterations = 0
        self.objective = fn.objective
        self.constraints = fn.constraints
        self._jac_structure, self._hess_structure = fn.structures()

    def gradient(self, x):
        return _finite(self.fn.eval_grad(x), "objective gradient", x)

    def jacobian(self, x):
        return _finite(self.fn.eval_jac(x), "constraint Jacobian", x)

    def hessian(self, x, lam, sigma):
        return _finite(self.fn.eval_hess(x, lam, sigma), "Hessian of the Lagrangian", x)

    def jacobianstructure(self):
        return self._jac_structure

    def hessianstructure(self):
        return self._hess_structure

    def intermediate(self, alg_mod, iter_count, *args):
        self.iterations = iter_count
        return True


def solve_cyipopt(nlp, p, x0, bounds, warm, options, tee) -> Outcome:
    import cyipopt

    fn = nlp.functions()
    fn.set_parameters(p)
    lbx, ubx, lbg, ubg = bounds
    cb = _CyipoptCallbacks(fn)
    problem = cyipopt.Problem(
        n=fn.nx, m=fn.ng, problem_obj=cb,
        lb=_clip_infinite(lbx), ub=_clip_infinite(ubx), cl=_clip_infinite(lbg), cu=_clip_infinite(ubg),
    )
    try:
        ipopt_options.set_all(problem.add_option, _ipopt_options(options, tee))
    except ipopt_options.OptionError:
        problem.close()
        raise
    lam, zl, zu = warm
    t0 = time.perf_counter()
    try:
        x, info = problem.solve(
            x0,
            lagrange=lam if lam is not None else [],
            zl=zl if zl is not None else [],
            zu=zu if zu is not None else [],
        )
    except NonFiniteDerivative as exc:
        problem.close()
        return Outcome("Invalid_Number_Detected", f"Invalid number: {exc}", None, None, None, None, float("nan"),
                       cb.iterations, time.perf_counter() - t0, {"bad_point": exc.x})
    seconds = time.perf_counter() - t0
    status = _IPOPT_STATUS.get(info["status"], "Internal_Error")
    msg = info["status_msg"]
    if isinstance(msg, bytes):
        msg = msg.decode()
    problem.close()
    return Outcome(status, msg, np.asarray(x), np.asarray(info["mult_g"]), np.asarray(info["mult_x_L"]),
                   np.asarray(info["mult_x_U"]), float(info["obj_val"]), cb.iterations, seconds)


class _CInterfaceEvaluator:
    """``ipopt_c.Evaluator`` on ``NLPFunctions``, derivatives through ``_finite``.

    Objective and constraints come from one evaluation of ``fg`` per point
    (IPOPT asks for both at each new x).  The Hessian goes to IPOPT as
    nlpsol passes it, the upper triangle in column order, so that both
    backends hand MUMPS the same matrix: with the lower triangle the rounding
    differs, and max_range at nfe 480 took 207 iterations to another local
    optimum instead of nlpsol's 197."""

    def __init__(self, fn):
        self.fn = fn
        self.iterations = 0
        self._g = None          # constraints at the current x, when already evaluated
        (jr, jc), (hr, hc) = fn.structures()
        self._hess_order = np.lexsort((hc, hr))  # lower triangle by rows = upper by columns
        self.jac_structure = (jr, jc)
        self.hess_structure = (hc[self._hess_order], hr[self._hess_order])

    def _fg(self, x, new_x):
        if new_x or self._g is None:
            self._f, self._g = self.fn.eval_fg(x)
        return self._f, self._g

    def objective(self, x, new_x):
        return self._fg(x, new_x)[0]

    def constraints(self, x, new_x, out):
        out[:] = self._fg(x, new_x)[1]

    def gradient(self, x, new_x, out):
        if new_x:
            self._g = None
        out[:] = _finite(self.fn.eval_grad(x), "objective gradient", x)

    def jacobian(self, x, new_x, out):
        if new_x:
            self._g = None
        out[:] = _finite(self.fn.eval_jac(x), "constraint Jacobian", x)

    def hessian(self, x, new_x, sigma, lam, out):
        if new_x:
            self._g = None
        values = _finite(self.fn.eval_hess(x, lam, sigma), "Hessian of the Lagrangian", x)
        np.take(values, self._hess_order, out=out)

    def intermediate(self, alg_mod, iter_count):
        self.iterations = iter_count


def _fallback_notice(reason: str) -> None:
    """The one line that says the default backend is not used, once per process."""
    global _NOTICE_SHOWN
    if not _NOTICE_SHOWN:
        _NOTICE_SHOWN = True
        print(f"emodel: notice: backend 'ipopt' is unavailable ({reason}); solving with backend 'casadi' "
              "(the same Ipopt through CasADi's nlpsol) instead", file=sys.stderr, flush=True)


_NOTICE_SHOWN = False


def solve_ipopt(nlp, p, x0, bounds, warm, options, tee) -> Outcome:
    from emodel.solver import ipopt_c

    reason = ipopt_c.unusable()
    if reason is not None:
        _fallback_notice(reason)
        return solve_casadi(nlp, p, x0, bounds, warm, options, tee)
    fn = nlp.functions()   # derivatives built and the start point checked by the plugin
    fn.set_parameters(p)
    ev = _CInterfaceEvaluator(fn)
    lbx, ubx, lbg, ubg = bounds
    problem = ipopt_c.Problem(fn.nx, fn.ng, (_clip_infinite(lbx), _clip_infinite(ubx)),
                              (_clip_infinite(lbg), _clip_infinite(ubg)), ev.jac_structure, ev.hess_structure, ev)
    try:
        ipopt_options.set_all(problem.add_option, _ipopt_options(options, tee))
        t0 = time.perf_counter()
        try:
            status, x, _, obj, lam_g, zl, zu = problem.solve(x0, *warm)
        except NonFiniteDerivative as exc:
            return Outcome("Invalid_Number_Detected", f"Invalid number: {exc}", None, None, None, None, float("nan"),
                           ev.iterations, time.perf_counter() - t0, {"bad_point": exc.x})
        seconds = time.perf_counter() - t0
    finally:
        problem.close()
    name = _IPOPT_STATUS.get(status, "Internal_Error")
    return Outcome(name, name.replace("_", " "), x, lam_g, zl, zu, obj, ev.iterations, seconds)


def solve_casadi(nlp, p, x0, bounds, warm, options, tee) -> Outcome:
    opts = _ipopt_options(options, tee)
    key = tuple(sorted((k, repr(v)) for k, v in opts.items()))
    cache = nlp.__dict__.setdefault("_nlpsol_cache", {})
    solver = cache.get(key)
    if solver is None:
        t0 = time.perf_counter()
        for name, value in opts.items():
            ipopt_options.check_type(name, value)
        with ipopt_options.captured_stdout() as printed:
            try:
                solver = ca.nlpsol(
                    "emodel", "ipopt", {"x": nlp.x_sym, "p": nlp.p_sym, "f": nlp.f_min, "g": nlp.g},
                    {"ipopt": opts, "print_time": False, "verbose": False, "error_on_fail": False},
                )
            except RuntimeError as exc:
                failure = exc
            else:
                failure = None
        if failure is not None:   # IPOPT's own check names the option; nlpsol's message when it cannot run
            if check_options(opts):
                raise failure   # the options are good: something else failed
            raise _nlpsol_refusal(opts, str(failure), printed[0]) from None
        cache[key] = solver
        build = time.perf_counter() - t0
    else:
        build = 0.0
    lbx, ubx, lbg, ubg = bounds
    lam, zl, zu = warm
    args = {"x0": x0, "p": p, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
    if lam is not None:
        args["lam_g0"] = lam
    if zl is not None or zu is not None:
        zl0 = zl if zl is not None else np.zeros_like(x0)
        zu0 = zu if zu is not None else np.zeros_like(x0)
        args["lam_x0"] = zu0 - zl0
    t0 = time.perf_counter()
    sol = solver(**args)
    seconds = time.perf_counter() - t0
    stats = solver.stats()
    status = stats.get("return_status", "Internal_Error")
    lam_x = np.asarray(sol["lam_x"]).ravel()
    return Outcome(
        status, status.replace("_", " "), np.asarray(sol["x"]).ravel(), np.asarray(sol["lam_g"]).ravel(),
        np.maximum(-lam_x, 0.0), np.maximum(lam_x, 0.0), float(sol["f"]),
        int(stats.get("iter_count", 0)), seconds, {"nlpsol_build_seconds": build},
    )


@contextlib.contextmanager
def _throwaway_problem():
    """A one-variable problem of the libipopt in CasADi's wheel, to set options on (None if that library
    is unusable: emodel.solver.ipopt_c.unusable)."""
    from emodel.solver import ipopt_c

    if ipopt_c.unusable() is not None:
        yield None
        return
    none = np.zeros(0, dtype=np.int32)
    problem = ipopt_c.Problem(1, 0, (np.zeros(1), np.ones(1)), (np.zeros(0), np.zeros(0)), (none, none),
                              (np.zeros(1, dtype=np.int32), np.zeros(1, dtype=np.int32)), None)
    try:
        yield problem
    finally:
        problem.close()


def check_options(opts) -> bool:
    """Check ``opts`` with the libipopt in CasADi's wheel (the one nlpsol loads) on a throwaway problem:
    an OptionError names the first one it refuses.  Returns False (nothing checked) if that library
    is unusable (emodel.solver.ipopt_c.unusable).  nlpsol calls it only after a refusal, so a solve
    through it does not load the library the default backend checks on first use."""
    for key, value in opts.items():
        ipopt_options.check_type(key, value)
    with _throwaway_problem() as problem:
        if problem is None:
            return False
        ipopt_options.set_all(problem.add_option, opts)
    return True


def read_options(words) -> dict | None:
    """``{key: 'word'}`` (a command line's option values) read by each option's type as IPOPT accepts
    it (``tol=1`` is the number 1.0, ``max_iter=300`` the integer): {key: value}, or an OptionError
    naming the first refusal.  If the library to ask is unusable, each word as it first parses (an
    int, else a float, else the word), unchecked."""
    with _throwaway_problem() as problem:
        if problem is None:
            return {key: ipopt_options.readings(word)[0] for key, word in words.items()}
        return ipopt_options.read_words(problem.add_option, words)


def _nlpsol_refusal(opts, message, printed):
    """nlpsol's RuntimeError on building its IPOPT as an OptionError: the option it names ('No such IPOPT
    option: X') or that IPOPT's output names, with IPOPT's reason when it printed one."""
    named = re.search(r"No such IPOPT option: (\S+)", message)
    key = named.group(1) if named else next((k for k in opts if re.search(rf"\b{re.escape(k)}\b", printed)), None)
    if key is None:
        return ipopt_options.OptionError(f"IPOPT (through nlpsol) refused the options: {message.strip().splitlines()[-1]}")
    why = ipopt_options.reason(printed) if printed.strip() else "no such option"
    return ipopt_options.OptionError(f"IPOPT rejected option {key}={opts.get(key)!r}: {why}")


BACKENDS = {"ipopt": solve_ipopt, "cyipopt": solve_cyipopt, "casadi": solve_casadi}
DEFAULT_BACKEND = "ipopt"   # why: the module docstring
# The backends that are handed emodel's own derivative callbacks (nlpsol builds its own).
CALLBACK_BACKENDS = ("ipopt", "cyipopt")
