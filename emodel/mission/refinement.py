"""Adaptive mesh refinement: an answer is done when its own error estimate says so.

After the solve on the starting mesh (each phase's ``nfe`` elements), every
phase's elements are split where

* the **local error estimate** exceeds the tolerance: the element-wise
  re-simulation error (:func:`emodel.mission.checks.resimulate`: the dynamics
  integrated over the element by IDAS from the collocated state at its start,
  with the controls interpolated as the scheme assumes them, compared with the
  collocated state at its end, relative to the state's range), into
  ``ceil((error / tol)^(1/p))`` parts, p the scheme's local order
  (:meth:`~emodel.dae.schemes.Scheme.local_order`: 3 for the trapezoid) — the
  rule of Betts (*Practical Methods for Optimal Control Using Nonlinear
  Programming*, s.4.7), with at least two parts and at most :data:`MAX_PIECES`;
* for a scheme that is not L-stable (trapezoid, Legendre), the element does not
  **resolve a lightly damped mode** of the linearised dynamics
  (:func:`emodel.mission.checks.modes`; the phugoid, 0.4-0.7 rad/s on bwb6):
  h |lambda| above :meth:`~emodel.dae.schemes.Scheme.resolution`.  Without this
  rule the optimiser pumps a phugoid in the coarse elements the error rule has
  not reached yet (the trapezoid aliases it and the error gains range), and each
  pass moves the pumping elsewhere: measured on max_range, the largest error
  stayed at 60 % of gamma's range for three passes.

and the mission is solved again on the refined mesh (:meth:`Mission.remesh`),
started from the interpolated solution.  Once no element needs splitting, the
worst elements (error at least a quarter of the largest) are halved until the
objective moves by less than ``objective_tol`` in a pass: the local error
estimate bounds the state, not the objective, whose error can be first order at
a corner (a climb to minimum time converges as 377.65, 376.86, 376.47 s on
uniform meshes of 240, 480, 960 intervals).  Each pass
is a new NLP; the solver's translation of the repeated node equations does not
grow with the mesh (emodel.solver).

The history (:meth:`Refinement.as_dict`) goes into the result's checks under
``'mesh'``: per pass the intervals of each phase, the largest error, the
objective, the IPOPT iterations and seconds, and whether and why it stopped.
Refinement follows the local optimum it starts from, so a mission with several
starts refines each start's optimum and keeps the best (``Mission.solve``).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from emodel import pyo
from emodel.dae import mesh, schemes
from emodel.mission import budget

__all__ = ["MeshSettings", "Refinement", "refine", "refine_campaign", "MAX_PIECES"]

MAX_PIECES = 8            # parts an element is split into in one pass at most
# An element is split as if the tolerance were this share of it: at a corner of the solution the
# error falls more slowly than h^p, and aiming at the tolerance itself left elements just above it
# for a further pass (max_range, 12 x 16: 4 passes to 318 nodes; with 0.5, 3 passes to 333 nodes)
SAFETY = 0.5
NEGLIGIBLE = 1e-9         # an element error below this (share of a state's range) is round-off
# IPOPT options for a solve started at a solution (a pass from the previous pass's solution, an
# integer optimum with NS, NP freed, a neighbour from the point's trajectory; Mission.solve(near_start=True)):
# a small first barrier parameter and bound push keep the interior point method near the start
# (with IPOPT's defaults, the first refinement of max_range at 12 x 16 ran 1000 iterations without
# converging, with these 20; min_capacity at nfe 30 freed from 11 x 16 at 0.545421 Ah wandered off to
# 0.551707 Ah with the defaults, and ended at 0.545238 with these).
NEAR_START = {"mu_init": 1e-4, "bound_push": 1e-6, "bound_frac": 1e-6}


ENVIRONMENT = "EMODEL_MESH"


def default_mode() -> str:
    """The mode of a solve that names none: 'auto', or the environment's ``EMODEL_MESH`` ('auto' or
    'fixed'), for a test suite or a script that wants every transcription's own answer unless it asks
    for refinement (emodel's own tests set it to 'fixed'; the tests of refinement name 'auto')."""
    import os

    value = os.environ.get(ENVIRONMENT, "").strip() or "auto"
    if value not in MeshSettings.MODES:
        raise ValueError(f"{ENVIRONMENT} must be one of {', '.join(MeshSettings.MODES)}, got {value!r}")
    return value


@dataclass(frozen=True)
class MeshSettings:
    """How the mesh of a solve is chosen.

    ``mode``: 'auto' (adaptive refinement, the default; see :func:`default_mode`) or 'fixed' (the
    starting mesh only);
    ``tol``: the local error below which an element counts as resolved (share of a state's range;
    the re-simulation check flags 1e-2, refinement aims ten times lower so that the objective is
    converged too: on max_range at 12 x 16, 2e-3 stopped 0.075 % short of the range on a uniform mesh of
    1920 intervals, 1e-3 0.03 % short, with 333 nodes); ``objective_tol``: the relative objective change of the last pass that counts as
    settled; ``max_passes``: refinement passes at most; ``max_intervals``: intervals (elements) of
    all phases together at most."""

    mode: str = field(default_factory=default_mode)
    tol: float = 1e-3
    objective_tol: float = 2e-4
    max_passes: int = 10
    max_intervals: int = budget.MAX_INTERVALS   # the whole problem's budget (emodel.mission.budget), or less

    MODES = ("auto", "fixed")

    def __post_init__(self):
        if self.mode not in self.MODES:
            raise ValueError(f"mesh mode must be one of {', '.join(self.MODES)}, got {self.mode!r}")
        for name in ("tol", "objective_tol"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or not 0 < value < 1:
                raise ValueError(f"mesh {name} must be a number in (0, 1), got {value!r}")
        for name in ("max_passes", "max_intervals"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"mesh {name} must be a positive integer, got {value!r}")
        if self.max_intervals > budget.MAX_INTERVALS:
            raise ValueError(f"mesh max_intervals must be at most the budget of {budget.MAX_INTERVALS} intervals for "
                             f"the whole problem (emodel.mission.budget), got {self.max_intervals}")

    @classmethod
    def of(cls, value=None, **changes) -> "MeshSettings":
        """Settings from None (the default), a mode name or MeshSettings, with ``changes`` laid over."""
        if value is None:
            base = cls()
        elif isinstance(value, cls):
            base = value
        elif isinstance(value, str):
            base = cls(mode=value)
        else:
            raise ValueError(f"mesh must be 'auto', 'fixed' or a MeshSettings, got {value!r}")
        changes = {k: v for k, v in changes.items() if v is not None}
        if not changes:
            return base
        from dataclasses import replace

        return replace(base, **changes)

    @property
    def adaptive(self) -> bool:
        return self.mode == "auto"


@dataclass
class Refinement:
    """The passes of one refinement (see the module docstring)."""

    settings: MeshSettings
    passes: list = field(default_factory=list)
    converged: bool = False
    reason: str = ""

    def as_dict(self) -> dict:
        return {"mode": self.settings.mode, "converged": self.converged, "reason": self.reason,
                "tol": self.settings.tol, "objective_tol": self.settings.objective_tol, "passes": self.passes}


def _intervals(mission) -> dict:
    return {ph.name: ph.nfe for ph in mission.phases}


def estimate(result) -> dict:
    """Per phase the local error of every element and, for a scheme that is not L-stable, how well
    each element resolves the lightly damped modes: ``{phase: {'errors', 'resolution', 'limit'}}``,
    and the re-simulation itself under ``'resimulation'`` (the result's check: computed once)."""
    from emodel.mission import checks

    resim = result.check("resimulation")
    out = {"resimulation": resim}
    per_phase = {p["phase"]: p for p in resim.get("phases", [])}
    for phase in result.mission.phases:
        spec = schemes.scheme(phase.scheme)
        errors = np.asarray(per_phase.get(phase.name, {}).get("element_errors", []), dtype=float)
        entry = {"errors": errors, "resolution": None, "limit": spec.resolution(phase.ncp)}
        if not spec.l_stable:
            with result._restored():
                entry["resolution"] = checks.modes(phase)["resolution"]
        out[phase.name] = entry
    return out


def plan(mission, est, settings, *, settle=False) -> dict:
    """{phase name: new element boundaries} of the phases that need splitting (see the module doc).
    ``settle``: every element is resolved but the objective still moved (or has not been seen to
    settle): split the worst elements, those whose error is at least a quarter of the largest."""
    out = {}
    largest = max((float(np.nanmax(est[ph.name]["errors"])) for ph in mission.phases
                   if len(est[ph.name]["errors"])), default=0.0)
    for phase in mission.phases:
        entry = est[phase.name]
        errors = entry["errors"]
        n = len(phase.mesh_points()) - 1
        if len(errors) != n:   # no estimate (the re-simulation could not run): split every element
            out[phase.name] = mesh.split(phase.mesh_points(), np.full(n, 2))
            continue
        order = schemes.scheme(phase.scheme).local_order(phase.ncp)
        errors = np.where(np.isfinite(errors), errors, 10 * settings.tol)   # IDAS could not start: unresolved
        if settle:
            pieces = np.where((errors >= largest / 4) & (errors > 0), 2, 1)
        else:
            ratio = np.maximum(errors / (SAFETY * settings.tol), 1.0)
            pieces = np.where(errors > settings.tol, np.clip(np.ceil(ratio ** (1.0 / order)), 2, MAX_PIECES), 1)
            if entry["resolution"] is not None:
                need = np.ceil(entry["resolution"] / entry["limit"])
                pieces = np.maximum(pieces, np.clip(need, 1, MAX_PIECES))
        pieces = pieces.astype(int)
        if pieces.max() > 1:
            out[phase.name] = mesh.split(phase.mesh_points(), pieces)
    return out


def _worst(est, mission):
    """(largest error, phase, state, t) and the count of elements that do not resolve a mode."""
    r = est["resimulation"]
    unresolved = 0
    for phase in mission.phases:
        entry = est[phase.name]
        if entry["resolution"] is not None:
            unresolved += int(np.sum(entry["resolution"] > entry["limit"]))
    return r.get("max_error"), r.get("phase"), r.get("state"), r.get("t"), unresolved


def _record(k, result, est, seconds, change):
    error, phase, state, t, unresolved = _worst(est, result.mission)
    return {"pass": k, "intervals": _intervals(result.mission), "nodes": sum(p.nodes for p in result.mission.phases),
            "objective": result.summary["objective"], "change": change, "max_error": error,
            "where": {"phase": phase, "state": state, "t": t}, "unresolved_modes": unresolved,
            "iterations": result.iterations, "seconds": seconds, "status": result.status}


def _total(mission, points) -> int:
    """The intervals of ``mission`` with the phases ``points`` names on those boundaries."""
    return sum(len(points.get(ph.name, ph.mesh_points())) - 1 for ph in mission.phases)


def _next_points(history, plan_at, total_of):
    """The next pass's boundaries (``plan_at(settle)``, see :func:`plan`), or None when refinement ends:
    every element resolved and the objective seen to settle (or the error negligible), which is
    converged, or the next pass over the interval budget (``total_of(points)``), which is not; the
    reason goes into ``history``."""
    settings, last = history.settings, history.passes[-1]
    points = plan_at(False)
    if not points:   # every element resolved: done once the objective is seen to settle
        if last["change"] is not None and last["change"] <= settings.objective_tol:
            history.converged = True
            history.reason = "the error estimate is under the tolerance in every element and the objective settled"
            return None
        if (last["max_error"] or 0.0) <= NEGLIGIBLE:
            history.converged, history.reason = True, "the error estimate is negligible in every element"
            return None
        points = plan_at(True)
    total = total_of(points)
    if total > settings.max_intervals:
        history.reason = (f"the next pass would need {total} intervals, more than the budget of "
                          f"{settings.max_intervals} (max_intervals): {budget.cost(total)}")
        return None
    return points


def refine(result, settings: MeshSettings, *, progress=None):
    """Refine ``result``'s mesh until its error estimate is under ``settings.tol`` everywhere and its
    objective settled (module docstring).  Returns the result on the final mesh, whose mission is a
    new Mission (``result.mission.remesh``), with the history under ``checks['mesh']``; ``result``
    itself if it needed no refinement.  ``progress(pass, record)`` is called after each pass.  Every
    pass solves with the mission's solver settings (``result.mission.solver``), started near the
    previous answer (:data:`NEAR_START`)."""
    return _refine(result, settings, _MissionPasses, progress)


def refine_campaign(result, settings: MeshSettings, *, progress=None):
    """:func:`refine` for a campaign's answer at a fixed design as one NLP (a CampaignResult of
    ``Campaign.solve(decompose=False)``: a requirement couples its missions, so they cannot be refined
    one by one): every mission's elements are split where its own error estimate asks, the campaign is
    remeshed (``Campaign.remesh``: its requirements and objective stated again) and solved again as one
    NLP, until every mission's estimate is under the tolerance and the campaign's objective settled.
    Returns the final CampaignResult, its history in ``mesh_history`` (intervals per mission and phase)."""
    return _refine(result, settings, _CampaignPasses, progress)


class _MissionPasses:
    """What :func:`_refine` does with a mission's Result."""

    @staticmethod
    def estimate(r):
        return estimate(r)

    @staticmethod
    def plan(r, est, settings, settle):
        return plan(r.mission, est, settings, settle=settle)

    @staticmethod
    def total(r, points):
        return _total(r.mission, points)

    @staticmethod
    def remesh(r, points):
        with r._restored():   # the start of the pass is this answer (its model may have been solved since)
            return r.mission.remesh(points)

    @staticmethod
    def solve(twin, near):
        return twin.solve(mesh="fixed", near_start=near, initialize=False, restarts=(), screen=False)

    @staticmethod
    def intervals(problem):
        return _intervals(problem)

    @staticmethod
    def record(k, r, est, seconds, change):
        return _record(k, r, est, seconds, change)

    @staticmethod
    def finish(r, history):
        r.set_mesh_check(history)


class _CampaignPasses:
    """What :func:`_refine` does with a campaign's CampaignResult: each mission's estimate and plan, by name."""

    @staticmethod
    def estimate(r):
        return {name: estimate(mr) for name, mr in r.missions.items()}

    @staticmethod
    def plan(r, est, settings, settle):
        out = {name: plan(mr.mission, est[name], settings, settle=settle) for name, mr in r.missions.items()}
        return {name: points for name, points in out.items() if points}

    @staticmethod
    def total(r, points):
        return sum(_total(mr.mission, points.get(name, {})) for name, mr in r.missions.items())

    @staticmethod
    def remesh(r, points):
        r.restore()
        return r.campaign.remesh(points)

    @staticmethod
    def solve(twin, near):
        return twin.solve(decompose=False, near_start=near, initialize=False, restarts=(), screen=False)

    @staticmethod
    def intervals(campaign):
        return {name: _intervals(ms) for name, ms in campaign.missions.items()}

    @staticmethod
    def record(k, r, est, seconds, change):
        per = {name: _record(k, mr, est[name], seconds, change) for name, mr in r.missions.items()}
        worst = max(per, key=lambda n: per[n]["max_error"] if per[n]["max_error"] is not None else -1.0)
        return {"pass": k, "intervals": {n: p["intervals"] for n, p in per.items()},
                "nodes": sum(p["nodes"] for p in per.values()), "objective": r.summary["objective"],
                "change": change, "max_error": per[worst]["max_error"],
                "where": {"mission": worst, **per[worst]["where"]},
                "unresolved_modes": sum(p["unresolved_modes"] for p in per.values()),
                "iterations": r.iterations, "seconds": seconds, "status": r.status}

    @staticmethod
    def finish(r, history):
        r.mesh_history = history


def _refine(result, settings, passes, progress):
    """The refinement loop of :func:`refine` and :func:`refine_campaign` (``passes``: how each step is
    done for that kind of answer)."""
    history = Refinement(settings)
    est = passes.estimate(result)
    history.passes.append(passes.record(0, result, est, result.solve_seconds, None))
    current = result
    for k in range(1, settings.max_passes + 1):
        last = history.passes[-1]
        points = _next_points(history, lambda settle: passes.plan(current, est, settings, settle),
                              lambda points: passes.total(current, points))
        if points is None:
            break
        t0 = time.perf_counter()
        twin = passes.remesh(current, points)
        r = passes.solve(twin, True)
        if not r.ok:   # from the near start the barrier method may stall: IPOPT's own start
            twin = passes.remesh(current, points)
            r = passes.solve(twin, False)
        seconds = time.perf_counter() - t0
        if not r.ok:
            history.passes.append({"pass": k, "intervals": passes.intervals(twin), "objective": None, "change": None,
                                   "max_error": None, "status": r.status, "iterations": r.iterations,
                                   "seconds": seconds})
            history.reason = f"the solve of pass {k} ended '{r.status}'; the last converged pass is kept"
            break
        value, previous = r.summary["objective"], last["objective"]
        change = abs(value - previous) / max(abs(previous), 1e-12)
        est = passes.estimate(r)
        history.passes.append(passes.record(k, r, est, seconds, change))
        current = r
        if progress is not None:
            progress(k, history.passes[-1])
    else:
        history.reason = (f"{settings.max_passes} passes (max_passes) did not bring the error under the tolerance "
                          "and settle the objective")
    passes.finish(current, history.as_dict())
    return current


def confirm(result, settings: MeshSettings) -> dict:
    """Solve once more on ``result``'s mesh with every element halved, from ``result``'s answer: the
    objective's relative change, and whether it is within ``settings.objective_tol``."""
    ms = result.mission
    total = 2 * total_intervals(ms)
    if total > settings.max_intervals:
        return {"intervals": total, "objective": None, "change": None, "settled": None,
                "status": f"not run: {total} intervals exceed the budget of {settings.max_intervals} "
                          f"({budget.cost(total)})"}
    t0 = time.perf_counter()
    with result._restored():
        finer = ms.refine(2)
    r = finer.solve(mesh="fixed", near_start=True, initialize=False, restarts=(), screen=False)
    entry = {"intervals": total, "objective": r.summary["objective"], "change": None, "settled": None,
             "status": r.status, "iterations": r.iterations, "seconds": time.perf_counter() - t0}
    if r.ok:
        base = result.summary["objective"]
        entry["change"] = abs(r.summary["objective"] - base) / max(abs(base), 1e-12)
        entry["settled"] = bool(entry["change"] <= settings.objective_tol)
    return entry


def total_intervals(mission) -> int:
    return sum(ph.nfe for ph in mission.phases)


def grid_times(mission) -> list:
    """Per phase the element boundaries in seconds from the mission's start (for figures)."""
    out, t0 = [], 0.0
    for ph in mission.phases:
        tf = pyo.value(ph.tf)
        out.append(t0 + tf * ph.mesh_points())
        t0 += tf
    return out
