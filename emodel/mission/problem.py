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
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from emodel import pyo
from emodel.mission.phase import MissionError, finite

__all__ = ["Problem", "Start", "Starts", "WHOLE_CELLS_TOL"]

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


class Problem:
    """The shared design, the warm start and the solve from several starts of a Mission or a Campaign
    (see the module docstring).  A subclass has ``model`` (with ``NS``, ``NP``), ``aircraft``,
    ``objective_info`` and ``initialize(excursion=...)``."""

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
