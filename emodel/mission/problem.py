"""What a Mission and a Campaign share (issue 20): one pack design, one warm start, one solve from
several starts.

Both hold a Pyomo model with the pack design ``NS``, ``NP`` (a mission's own, or a campaign's shared
one) inside the aircraft's design box: fixed at whole cells for a point solve, freed for the
relaxation (:meth:`Problem.fix_topology`, :meth:`Problem.free_topology`).  Both take every
variable's value as a warm start (:meth:`Problem.values`, :meth:`Problem.load_values`).  And both
solve from the steady-state start and then from each second start (an altitude excursion:
``initialize(excursion=...)``), keeping the best optimum (:meth:`Problem.best_of_starts`).  What
differs is what one IPOPT run keeps (a mission its multipliers, for its checks) and the result it
reads, so each passes its own ``run_once``.

Both carry their solver settings (:attr:`Problem.solver`, an :class:`~emodel.solver.SolverSettings`:
the backend and the IPOPT options), so a study solves a problem as the problem says, and every
mission made from it (a remeshed twin, a campaign's mission solved alone) solves the same way.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass, field

import numpy as np

from emodel import pyo
from emodel.mission.phase import MissionError, finite
from emodel.solver.settings import SolverSettings

__all__ = ["Answer", "Problem", "Start", "Starts", "WHOLE_CELLS_TOL"]

# A held NS or NP within this of a whole number is that number (branch and bound's integrality
# tolerance, emodel.studies.campaign_design.INTEGRAL_TOL); farther off, it is not a pack.
WHOLE_CELLS_TOL = 1e-6

_OPTIMAL = (pyo.TerminationCondition.optimal, pyo.TerminationCondition.locallyOptimal)


def ended_optimal(res) -> bool:
    """True when an IPOPT run's SolverResults say (locally) optimal."""
    return res.solver.termination_condition in _OPTIMAL


@dataclass
class Start:
    """One start's IPOPT run: its SolverResults, every variable's value, the objective's value and
    what the problem keeps besides (a mission: the constraint multipliers)."""
    res: object
    values: np.ndarray
    value: float
    extra: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return ended_optimal(self.res)


@dataclass
class Starts:
    """Every start of a solve: the best, the first, all that ended optimal (in order; the first
    always), and the IPOPT iterations and runs of them all."""
    best: Start
    first: Start
    kept: list
    iterations: int
    runs: int
    ahead: object = None   # what the ``ahead`` handle computed, when the first start is the one kept


class Answer:
    """What a problem's solve returns, one contract for both (issue 20): a Mission's
    :class:`~emodel.mission.result.Result`, a Campaign's :class:`~emodel.mission.campaign.CampaignResult`
    (which holds a Result per mission).  ``status`` ('optimal', 'infeasible', 'max_iterations',
    'time_limit', 'failed'), ``message``, ``iterations``, ``ipopt_runs``, ``solve_seconds``,
    ``diagnosis`` (why a point is not optimal), ``summary``; :attr:`ok`, :attr:`objective`,
    :meth:`restore`, :meth:`warnings`, :meth:`report`, :meth:`to_dict`, :meth:`to_json`.  A subclass
    sets ``problem`` (the Mission or Campaign solved), ``status``, ``summary`` (with 'objective') and
    ``_values`` (every variable's value at the answer)."""

    @property
    def ok(self) -> bool:
        """True when the solve ended at a (local) optimum."""
        return self.status == "optimal"

    @property
    def objective(self) -> dict:
        """{'name', 'sense', 'units', 'value'}: value None unless the solve is optimal."""
        return self.problem.objective_info.as_dict(self.summary["objective"])

    def restore(self):
        """Write this answer's values back into the problem's free variables if it was solved again
        since (they stay: a warm start)."""
        if not np.array_equal(self.problem.values(), self._values, equal_nan=True):
            self.problem.load_values(self._values)

    def warnings(self) -> list[str]:
        """The checks' lines that say the answer may not mean what it seems (none by default)."""
        return []

    def to_dict(self) -> dict:   # pragma: no cover - each answer has its own
        raise NotImplementedError

    def to_json(self) -> str:
        """:meth:`to_dict` as JSON."""
        import json

        return json.dumps(self.to_dict())


class Problem:
    """The shared design, the warm start and the solve from several starts of a Mission or a Campaign
    (see the module docstring).  A subclass has ``model`` (with ``NS``, ``NP``), ``aircraft``,
    ``objective_info`` and ``initialize(excursion=...)``."""

    solver: SolverSettings = SolverSettings()   # the backend and IPOPT options of its solves

    # -- the solver settings --------------------------------------------------------------------------
    def use_solver(self, settings=None, *, backend=None, options=None):
        """Solve with ``settings`` (SolverSettings or a backend name; None: the present ones) with
        ``backend`` and ``options`` laid over; returns the problem, for chaining."""
        self.solver = SolverSettings.of(self.solver if settings is None else settings, backend=backend,
                                        options=options)
        return self

    @contextlib.contextmanager
    def _solving_with(self, backend, options):
        """This solve's ``backend`` and ``options`` laid over the problem's settings while it runs, so
        that the problems it makes (remeshed twins) solve the same way; the settings are restored after."""
        saved = self.solver
        self.solver = SolverSettings.of(saved, backend=backend, options=options)
        try:
            yield self.solver
        finally:
            self.solver = saved

    # -- the pack design ------------------------------------------------------------------------------
    @property
    def NS(self):
        return self.model.NS

    @property
    def NP(self):
        return self.model.NP

    def fix_topology(self, *, NS=None, NP=None):
        """Fix NS and/or NP at a value (within the design box): they become parameters of
        the NLP.  (The translation of the free and of the fixed structure are both
        cached, so relaxed and fixed solves of one mission translate once each; branch and
        bound pins them instead, ``emodel.solver.pin``: fixed, they stay decision variables
        held by equal bounds, and one translation serves both.)"""
        d = self.aircraft.design
        for var, value, lo, hi, label in ((self.model.NS, NS, d.NS_min, d.NS_max, "NS"),
                                          (self.model.NP, NP, d.NP_min, d.NP_max, "NP")):
            if value is None:
                continue
            value = finite(value, label)
            if not (lo <= value <= hi):
                raise MissionError(f"{label} = {value:g} is outside the design box [{lo}, {hi}] "
                                   f"of aircraft {self.aircraft.name!r}")
            if abs(value - round(value)) > WHOLE_CELLS_TOL:
                raise MissionError(f"{label} = {value:g} is not a whole number of cells; a pack has whole cells "
                                   "(leave NS, NP unset for the continuous relaxation, as `design` solves it)")
            value = float(round(value))
            var.setlb(lo)
            var.setub(hi)
            var.fix(value)

    def free_topology(self):
        """NS and NP free in the design box again."""
        d = self.aircraft.design
        for var, lo, hi in ((self.model.NS, d.NS_min, d.NS_max), (self.model.NP, d.NP_min, d.NP_max)):
            var.unfix()
            var.setlb(lo)
            var.setub(hi)

    def _take_design(self, other):
        """NS and NP as ``other`` (the same problem on another mesh) holds them: value, bounds, fixed."""
        for name in ("NS", "NP"):
            mine, theirs = self.model.component(name), other.model.component(name)
            mine.setlb(theirs.lb)
            mine.setub(theirs.ub)
            mine.set_value(theirs.value, skip_validation=True)
            if theirs.fixed:
                mine.fix()

    @property
    def topology_fixed(self) -> bool:
        """True when both NS and NP are held at one value (fixed, or equal bounds)."""
        return all(v.fixed or (v.lb is not None and v.lb == v.ub) for v in (self.model.NS, self.model.NP))

    # -- warm starts ------------------------------------------------------------------------------------
    def _var_list(self):
        return list(self.model.component_data_objects(pyo.Var, descend_into=True))

    def values(self) -> np.ndarray:
        """Every variable's value (model order): a warm start for a neighbouring design point."""
        return np.array([np.nan if v.value is None else v.value for v in self._var_list()])

    def load_values(self, values):
        """Set every free variable from :meth:`values` of the same problem (fixed ones stay)."""
        vars_ = self._var_list()
        if len(values) != len(vars_):
            raise ValueError(f"warm start has {len(values)} values, the problem has {len(vars_)} variables")
        values = np.asarray(values, dtype=float)
        # (as Python floats and flags in bulk: one numpy scalar per variable took most of the call)
        for v, value, finite in zip(vars_, values.tolist(), np.isfinite(values).tolist()):
            if finite and not v.fixed:
                v.set_value(value, skip_validation=True)

    # -- several starts ---------------------------------------------------------------------------------
    def best_of_starts(self, run_once, restarts, *, ahead=None) -> Starts:
        """``run_once()`` (one IPOPT run from the model as it is, returning a :class:`Start`) from the
        start already in the model, then from ``initialize(excursion=a)`` for each ``a`` of
        ``restarts``; the best optimum by the objective's sense (the first if none ended optimal).
        ``ahead(first)``: a handle (``result()``, ``stop()``) started once the first run ended optimal
        and before the others, e.g. a forked copy computing the first's checks meanwhile; its
        ``result()`` is ``Starts.ahead`` when the first start is the one kept."""
        first = best = run_once()
        kept, iterations, runs = [first], first.res.solver.iterations, 1
        handle = ahead(first) if ahead is not None and restarts and first.ok else None
        try:
            for amplitude in restarts:
                self.initialize(excursion=amplitude)
                this = run_once()
                iterations += this.res.solver.iterations
                runs += 1
                if this.ok:
                    kept.append(this)
                    if not best.ok or self.objective_info.better(this.value, best.value):
                        best = this
            return Starts(best, first, kept, iterations, runs,
                          ahead=handle.result() if handle is not None and best is first else None)
        finally:
            if handle is not None:
                handle.stop()
