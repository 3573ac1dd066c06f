"""The outcome of a mission solve: status, summary, trajectory, checks, CSV, JSON, plots.

Every number carries its units: the summary's in ``Result.units``, the
trajectory's in ``trajectory.attrs['units']`` (both derived from the
components' declarations), the objective's in ``Result.objective``.

Checks (``Result.checks``, computed on first use, see ``emodel.mission.checks``):
re-simulation of the dynamics with the optimal controls, chattering controls,
the Hamiltonian from the NLP's multipliers (``Result.costates()``) and, after
``solve(check_mesh=True)``, the mesh-refinement history.
"""
from __future__ import annotations

import contextlib
import math

import numpy as np

from emodel import pyo
from emodel.mission.problem import Answer

TC = pyo.TerminationCondition

_STATUS = {
    TC.optimal: "optimal", TC.locallyOptimal: "optimal", TC.infeasible: "infeasible",
    TC.maxIterations: "max_iterations", TC.maxTimeLimit: "time_limit",
}

# Summary entries: (key, quantity whose units it has (None: given), where, doc)
SUMMARY = (
    ("t_f", None, "s", "flight time, all phases"),
    ("x_f", "x", "end", "distance at the end"),
    ("h_f", "h", "end", "altitude at the end"),
    ("Q_B_0", "Q_B", "start", "consumed capacity per cell at the start"),
    ("Q_B_f", "Q_B", "end", "consumed capacity per cell at the end"),
    ("soc_f", "soc", "end", "state of charge at the end"),
    ("E_Wh", "E", "energy", "pack energy drawn"),
    ("V_0", "V", "start", "airspeed at the start"),
    ("CL_mean", "CL", "mean", "time-mean lift coefficient"),
)


class ResultError(ValueError):
    """A result asked for something it does not have (a trajectory of a point never solved)."""


class Result(Answer):
    """status ('optimal', 'infeasible', 'max_iterations', 'time_limit', 'failed'),
    ``objective`` (name, sense, units, value), ``summary`` (dict, units in
    ``units``), ``trajectory`` (DataFrame), ``active`` (the limits and path
    constraints that bind), ``diagnosis`` (why a point is not optimal),
    ``checks``, ``costates()``, ``to_csv()``, ``to_json()``, ``plot()``."""

    def __init__(self, mission, status, message, iterations, seconds, diagnosis=(), screened=False,
                 ipopt_runs=0, active=None):
        self.mission = mission
        self.status = status
        self.message = message
        self.iterations = iterations
        self.ipopt_runs = ipopt_runs
        self.solve_seconds = seconds
        self.timing = {}                 # the kept IPOPT run's: translate, derivatives, ipopt, total (s)
        self.diagnosis = list(diagnosis)
        self.screened = screened
        self._active = None if active is None else list(active)
        self.summary = self._summary()
        self._values = mission.values()
        self._duals = None if screened else _row_duals(mission)
        self._table = None
        self._checks = None
        self._mesh = None

    @classmethod
    def from_solve(cls, mission, res, iterations, seconds, ipopt_runs=1):
        from emodel.mission import diagnose

        tc = res.solver.termination_condition
        status = _STATUS.get(tc, "failed")
        if status == "optimal":   # the active limits are found when asked for (a sweep never asks)
            result = cls(mission, status, res.solver.message, iterations, seconds, ipopt_runs=ipopt_runs)
        else:
            diagnosis = diagnose.binding_limits(mission)
            result = cls(mission, status, res.solver.message, iterations, seconds, diagnosis,
                         ipopt_runs=ipopt_runs, active=diagnosis)
        result.timing = dict(getattr(res.solver, "timing", None) or {})
        result.solver_results = res
        return result

    @classmethod
    def screened(cls, mission, reason, seconds):
        return cls(mission, "infeasible", "screened by the steady-flight check at t0, not solved", 0, seconds,
                   [reason], screened=True)

    @property
    def problem(self):
        """The Mission solved (emodel.mission.problem.Answer)."""
        return self.mission

    @property
    def active(self) -> list[str]:
        """The path limits and path constraints within 0.1 % of their bound, and where."""
        if self._active is None:
            from emodel.mission import diagnose

            with self._restored():
                self._active = [] if self.screened else diagnose.binding_limits(self.mission)
        return self._active

    @property
    def warm_start(self) -> np.ndarray:
        """Every variable's value at this result (``Mission.values`` order): a start for a solve of a
        neighbouring design (``Mission.load_values``)."""
        return self._values

    def restore(self):
        """Answer.restore: fixed variables keep the values a later solve fixed them at; reading the
        result goes through :meth:`_restored`, which sets those too."""
        super().restore()

    @contextlib.contextmanager
    def _restored(self):
        """The model at exactly this result's values while the block runs: the free variables as
        :meth:`restore`, and the fixed ones (NS, NP held by a later solve at another design) set to
        this result's values for the block and put back after it, so that a trajectory, a check or
        a costate of an earlier result never mixes its states with another design's NS, NP."""
        held = [(v, v.value, float(x)) for v, x in zip(self.mission._var_list(), self._values)
                if v.fixed and np.isfinite(x) and v.value != x]
        self.restore()
        for v, _, x in held:
            v.set_value(x, skip_validation=True)
        try:
            yield
        finally:
            for v, old, _ in held:
                v.set_value(old, skip_validation=True)

    # -- the summary -----------------------------------------------------------------

    @property
    def units(self) -> dict:
        """Units of the summary entries."""
        ph = self.mission.first
        out = {"objective": self.mission.objective_info.units}
        for key, quantity, where, _ in SUMMARY:
            out[key] = where if quantity is None else ph.quantities()[quantity].units
        return out

    def _summary(self) -> dict:
        ms = self.mission
        m = ms.model
        out = {"status": self.status, "objective": None, "NS": _number(pyo.value(m.NS)),
               "NP": _number(pyo.value(m.NP)), **dict.fromkeys(key for key, *_ in SUMMARY)}
        if self.ok:
            first, last = ms.first, ms.last
            out["objective"] = pyo.value(ms.objective_value)
            out["t_f"] = sum(pyo.value(p.tf) for p in ms.phases)
            for key, quantity, where, _ in SUMMARY:
                if where == "start":
                    out[key] = pyo.value(first.start(quantity))
                elif where == "end":
                    out[key] = pyo.value(last.end(quantity))
            out["E_Wh"] = sum(pyo.value(p.energy_Wh) for p in ms.phases)
            out["CL_mean"] = self._time_mean("CL")
            penalty = pyo.value(m.smoothing_total)
            if penalty:
                out["smoothing_penalty"] = penalty
        out["iterations"] = self.iterations
        out["ipopt_runs"] = self.ipopt_runs
        out["solve_seconds"] = self.solve_seconds
        out["message"] = self.message
        if self.diagnosis:
            out["diagnosis"] = "; ".join(self.diagnosis)
        return out

    def _time_mean(self, name):
        num = den = 0.0
        for p in self.mission.phases:
            tf = pyo.value(p.tf)
            vals = np.array([pyo.value(p.quantity(name)[t]) for t in p.tau])
            num += tf * float(np.dot(p.weights(), vals))
            den += tf
        return num / den

    # -- the trajectory ---------------------------------------------------------------
    @property
    def trajectory(self):
        """The time histories, one row per mesh node, every declared quantity
        (units in ``trajectory.attrs['units']``); built on first access.

        Built from the values this result was solved to: if the mission was
        solved again since, those values are written back into the model first.
        Of a result that is not optimal, this is IPOPT's last iterate.
        """
        if self.screened:
            raise ResultError("this design point was screened out by the steady-flight check and never "
                              f"solved; it has no trajectory ({self.diagnosis[0] if self.diagnosis else ''})")
        if self._table is None:
            with self._restored():
                self._table = self._trajectory()
        return self._table

    def _trajectory(self):
        import pandas as pd

        from emodel.components.vehicle import PHASE_INPUTS

        frames, units = [], {"t": "s", "tau": "-"}
        t0 = 0.0
        # a phase input set in any phase is a column, each phase's own value (its default where unset)
        inputs = [name for name in PHASE_INPUTS if any(name in p.inputs for p in self.mission.phases)]
        for p in self.mission.phases:
            taus = list(p.tau)
            data = {"phase": [p.name] * len(taus), "tau": taus, "t": t0 + np.array(taus) * pyo.value(p.tf)}
            for name, q in p.quantities().items():
                comp = q.component
                data[name] = [pyo.value(comp[t]) for t in taus]
                units[name] = q.units
            for name in inputs:
                data[name] = p.input_values(name)
                units[name] = PHASE_INPUTS[name].units
            frames.append(pd.DataFrame(data))
            t0 += pyo.value(p.tf)
        df = pd.concat(frames, ignore_index=True)
        df.attrs["units"] = {k: v for k, v in units.items() if k in df}
        return df

    def _need_solution(self, what):
        if self.screened:
            self.trajectory  # noqa: B018  (raises, with the reason)
        if not self.ok:
            raise ResultError(f"{what}: the solve ended '{self.status}' ({self.message}), so there is no "
                              "solution to write; result.trajectory holds IPOPT's last iterate for diagnosis")

    # -- checks --------------------------------------------------------------------------
    @property
    def checks(self) -> dict:
        """Checks a user can act on (``emodel.mission.checks``), computed on first use:
        'resimulation', 'chattering', 'hamiltonian' and 'mesh' (the refinement history, after an
        adaptive solve or a mesh check)."""
        if not self.ok:
            return {}
        from emodel.mission import checks

        for name in checks.CHECKS:
            self.check(name)
        out = dict(self._checks)
        if self._mesh is not None:
            out["mesh"] = self._mesh
        return out

    def check(self, name) -> dict:
        """One check (a key of ``emodel.mission.checks.CHECKS``), computed on first use."""
        from emodel.mission import checks

        if self._checks is None:
            self._checks = {}
        if name not in self._checks:
            with self._restored():
                self._checks[name] = checks.CHECKS[name](self)
        return self._checks[name]

    def set_checks(self, checks: dict) -> None:
        """Adopt :attr:`checks` computed elsewhere for this result's own optimum (in a forked copy of
        this process: ``solve(checks_ahead=True)``, ``design``); those computed here stay."""
        if self.ok:
            adopted = {k: v for k, v in checks.items() if k != "mesh"}
            self._checks = {**adopted, **(self._checks or {})}

    def set_mesh_check(self, history):
        self._mesh = history

    @property
    def mesh_history(self) -> dict | None:
        """The refinement history (``emodel.mission.refinement``): None for a solve on a fixed mesh."""
        return self._mesh

    def count_effort(self, *, iterations, runs, seconds) -> None:
        """Credit this result with the IPOPT work of everything that led to it (the starts and the
        refinement passes of ``Mission.solve``)."""
        self.iterations, self.ipopt_runs, self.solve_seconds = iterations, runs, seconds
        self.summary.update(iterations=iterations, ipopt_runs=runs, solve_seconds=seconds)

    def note_start_mesh(self, note) -> None:
        """The starting mesh the solve used instead of the requested one, and why."""
        if self._mesh is not None:
            self._mesh = {**self._mesh, "start_mesh": note}

    def note_starts(self, objectives, *, merged=0, same_point=None) -> None:
        """The refined objective each start reached (the best is this result's); ``merged``: starts
        that ended at an optimum another start had reached (every variable within ``same_point``,
        relative), refined once with it."""
        if self._mesh is not None:
            self._mesh = {**self._mesh, "starts": [None if v is None else float(v) for v in objectives]}
            if merged:
                self._mesh.update(merged_starts=int(merged), same_point=same_point)

    def confirm_mesh(self, settings) -> None:
        """One more solve on this result's mesh with every element halved, started from this answer
        (with its mission's solver settings): how far the objective moves is
        ``checks['mesh']['confirmation']`` (for this local optimum)."""
        from emodel.mission import refinement

        entry = refinement.confirm(self, settings)
        base = self._mesh or {"mode": settings.mode, "converged": None, "reason": "", "tol": settings.tol,
                              "objective_tol": settings.objective_tol, "passes": []}
        self._mesh = {**base, "confirmation": entry}
        if self._checks:   # the Hamiltonian's verdict reads the confirmation (checks.hamiltonian)
            self._checks.pop("hamiltonian", None)

    def costates(self):
        """The multipliers of the dynamics as costates, and the Hamiltonian, at every
        node: a DataFrame (see ``emodel.mission.checks.costates`` for the convention)."""
        self._need_solution("costates()")
        from emodel.mission import checks

        with self._restored():
            return checks.costates(self)

    def warnings(self) -> list[str]:
        """One line per check that says the answer may not mean what it seems."""
        from emodel.mission import checks

        return checks.warnings(self.checks) if self.ok else []

    # -- export ------------------------------------------------------------------------
    def to_csv(self, path):
        """The trajectory, one row per node, column names with units (e.g. 'V [m/s]')."""
        self._need_solution("to_csv")
        units = self.trajectory.attrs.get("units", {})
        df = self.trajectory.rename(columns={c: f"{c} [{units[c]}]" for c in self.trajectory if c in units})
        df.to_csv(path, index=False)
        return path

    def to_dict(self) -> dict:
        out = {"status": self.status, "objective": self.objective, "aircraft": self.mission.aircraft.name,
               "cell": self.mission.aircraft.cell.name}
        for k, v in self.summary.items():
            if k in ("status", "objective"):
                continue
            out[k] = _json_value(v)
        out["units"] = self.units
        out["active_constraints"] = list(self.active)
        out["diagnosis"] = list(self.diagnosis)
        from emodel.mission.transcription import phases

        out["transcription"] = phases(self.mission, nodes=True)
        out["checks"] = _json_value(self.checks)
        extensions = self.extensions()
        if extensions:
            out["extensions"] = _json_value(extensions)
        return out

    def extensions(self) -> list[dict]:
        """Per phase that has any: the inputs it sets, the states declared for it (their units, start
        and end values, bounds and limits) and what was added to it with plain Pyomo, with the checks
        that cannot see that (``Phase.undeclared``)."""
        out = []
        with self._restored() if self.ok else contextlib.nullcontext():
            for p in self.mission.phases:
                entry = {}
                if p.inputs:
                    entry["inputs"] = dict(p.inputs)
                states = []
                for s in p.user_states:
                    q = p.quantities()[s.name]
                    sample = q.sample
                    states.append({"name": s.name, "units": q.units, "start": pyo.value(p.start(s.name)),
                                   "end": pyo.value(p.end(s.name)), "bounds": [sample.lb, sample.ub],
                                   "limits": [{"side": side, "label": label} for side, label in q.declared.limits],
                                   "linked_to": list(s.linked)})
                if states:
                    entry["states"] = states
                undeclared = p.undeclared()
                if undeclared:
                    entry["undeclared"] = undeclared
                if entry:
                    out.append({"phase": p.name, **entry})
        return out

    def __repr__(self):
        s = self.summary
        head = f"Result(status={self.status!r}, NS={s['NS']:g}, NP={s['NP']:g}"
        if s.get("objective") is not None:
            o = self.objective
            head += f", {o['name']}={o['value']:.6g} {o['units']}, t_f={s['t_f']:.1f} s"
        return head + ")"

    def report(self) -> str:
        """A short human-readable summary."""
        from emodel.mission import checks

        s = self.summary
        u = self.units
        lines = [f"status      {self.status}  ({self.message})",
                 f"topology    NS = {s['NS']:g}, NP = {s['NP']:g} of cell {self.mission.aircraft.cell.name} "
                 f"({self.mission.aircraft.name})"]
        o = self.objective
        if self.ok:
            lines += [
                f"objective   {o['sense']}imise {o['name']} = {o['value']:.6g} {o['units']}",
                f"t_f         {s['t_f']:.1f} s",
                f"x_f         {s['x_f']:.1f} {u['x_f']}",
                f"Q_B         {s['Q_B_0']:.4f} -> {s['Q_B_f']:.4f} {u['Q_B_f']} per cell (SoC_f = {s['soc_f']:.3f})",
                f"energy      {s['E_Wh']:.2f} {u['E_Wh']} from the pack",
                f"mean CL     {s['CL_mean']:.4f}",
            ]
            if s.get("smoothing_penalty"):
                lines.append(f"smoothing   penalty {s['smoothing_penalty']:.4g} {o['units']} "
                             "(in the optimised objective, not in the value above)")
        else:
            lines.append(f"objective   {o['sense']}imise {o['name']} [{o['units']}]: no value (not optimal)")
        if not self.screened:
            runs = f" in {self.ipopt_runs} IPOPT runs" if self.ipopt_runs > 1 else ""
            lines.append(f"IPOPT       {self.iterations} iterations{runs}, {self.solve_seconds:.2f} s")
        transcription = "; ".join(f"{p.name}: {p.description}" for p in self.mission.phases)
        lines.append(f"mesh        {transcription}")
        for p in self.mission.phases:
            for name, text in p.inputs.items():
                lines.append(f"input       phase {p.name}: {name} = {text}")
            for s in p.user_states:
                lines.append(f"state       phase {p.name}: {s.name} [{s.units}] declared for the phase"
                             + (f", continued from/to {', '.join(s.linked)}" if s.linked else ""))
            for u in p.undeclared():
                lines.append(f"unchecked   phase {p.name}: {u['kind']} {u['name']} was added with plain Pyomo: "
                             f"{', '.join(u['unseen_by'])} cannot see it (Phase.add_state declares a state)")
        lines.append(f"formulation {self.mission.aircraft.formulation}")
        for d in self.active if self.ok else []:
            lines.append(f"active      {d}")
        for d in self.diagnosis:
            lines.append(f"binding     {d}")
        if self.ok:
            lines += checks.report_lines(self.checks)
        return "\n".join(lines)

    def plot(self, path=None, *, title=None, quantities=None):
        """Time histories (the paper's Fig. 12): V, alpha, gamma, h, x, I_B, U_BP vs U_M, SoC,
        nu, J by default, or the declared ``quantities`` given; limit lines where declared."""
        self._need_solution("plot")
        from emodel.mission.plots import plot_trajectories

        return plot_trajectories([self], path=path, title=title, quantities=quantities)


def _number(value):
    """An integral float as int (NS, NP), else the float."""
    if value is not None and float(value).is_integer():
        return int(value)
    return value


def _json_value(v):
    if isinstance(v, dict):
        return {k: _json_value(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_value(x) for x in v]
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, np.bool_):
        return bool(v)
    return v


def _row_duals(mission):
    """The multipliers IPOPT returned ({ConstraintData: dual}), kept with the result."""
    dual = mission.model.component("dual")
    return dict(dual.items()) if dual is not None else {}
