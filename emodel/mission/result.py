"""The outcome of a mission solve: status, summary, trajectory table, CSV, plots."""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pyomo.environ as pyo

from emodel.mission.phase import COLUMNS

TC = pyo.TerminationCondition

_STATUS = {
    TC.optimal: "optimal", TC.locallyOptimal: "optimal", TC.infeasible: "infeasible",
    TC.maxIterations: "max_iterations", TC.maxTimeLimit: "time_limit",
}


class Result:
    """status ('optimal', 'infeasible', 'max_iterations', 'time_limit', 'failed'),
    ``summary`` (dict, SI units, Q_B in Ah per cell), ``trajectory`` (DataFrame,
    units in ``trajectory.attrs['units']``), ``diagnosis`` (binding limits when
    not optimal), ``to_csv()``, ``to_json()``, ``plot()``."""

    def __init__(self, mission, status, message, iterations, seconds, diagnosis=(), screened=False):
        self.mission = mission
        self.status = status
        self.message = message
        self.iterations = iterations
        self.solve_seconds = seconds
        self.diagnosis = list(diagnosis)
        self.screened = screened
        self.summary = self._summary()
        self._values = mission.values()
        self._table = pd.DataFrame() if screened else None

    @property
    def trajectory(self) -> pd.DataFrame:
        """The time histories, built on first access (sweeps never pay for it).

        Built from the values this result was solved to: if the mission was
        solved again since, those values are written back into the model first.
        """
        if self._table is None:
            if not np.array_equal(self.mission.values(), self._values, equal_nan=True):
                self.mission.load_values(self._values)
            self._table = self._trajectory()
        return self._table

    @classmethod
    def from_solve(cls, mission, res, iterations, seconds):
        from emodel.mission import diagnose

        tc = res.solver.termination_condition
        status = _STATUS.get(tc, "failed")
        diagnosis = [] if status == "optimal" else diagnose.binding_limits(mission)
        return cls(mission, status, res.solver.message, iterations, seconds, diagnosis)

    @classmethod
    def screened(cls, mission, reason, seconds):
        return cls(mission, "infeasible", "screened by the steady-flight check at t0, not solved", 0, seconds,
                   [reason], screened=True)

    @property
    def ok(self) -> bool:
        return self.status == "optimal"

    # -- tables -----------------------------------------------------------------
    def _summary(self) -> dict:
        ms = self.mission
        m = ms.model
        out = {"status": self.status, "objective": None, "NS": pyo.value(m.NS), "NP": pyo.value(m.NP),
               **dict.fromkeys(("t_f", "x_f", "h_f", "Q_B_0", "Q_B_f", "soc_f", "E_Wh", "V_0", "CL_mean"))}
        if not self.screened:
            first, last = ms.first, ms.last
            ac = ms.aircraft
            Q_f = pyo.value(last.end("Q_B"))
            out.update(
                objective=pyo.value(ms.objective),
                t_f=sum(pyo.value(p.tf) for p in ms.phases),
                x_f=pyo.value(last.end("x")),
                h_f=pyo.value(last.end("h")),
                Q_B_0=pyo.value(first.start("Q_B")),
                Q_B_f=Q_f,
                soc_f=1 - Q_f / ac.cell.Q_rated,
                E_Wh=sum(pyo.value(p.energy_Wh) for p in ms.phases),
                V_0=pyo.value(first.start("V")),
            )
            out["CL_mean"] = self._time_mean("CL")
        out["iterations"] = self.iterations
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
            num += tf * float(np.dot(p.weights, vals))
            den += tf
        return num / den

    def _trajectory(self) -> pd.DataFrame:
        frames = []
        t0 = 0.0
        for p in self.mission.phases:
            taus = list(p.tau)
            data = {"phase": [p.name] * len(taus), "tau": taus, "t": t0 + np.array(taus) * pyo.value(p.tf)}
            for name in COLUMNS:
                try:
                    comp = p.quantity(name)
                except KeyError:
                    continue
                data[name] = [pyo.value(comp[t]) for t in taus]
            frames.append(pd.DataFrame(data))
            t0 += pyo.value(p.tf)
        df = pd.concat(frames, ignore_index=True)
        df.attrs["units"] = {"t": "s", "tau": "-", **{k: v for k, v in COLUMNS.items() if k in df}}
        return df

    # -- export -----------------------------------------------------------------
    def to_csv(self, path):
        """The trajectory, one row per node, column names with units (e.g. 'V [m/s]')."""
        units = self.trajectory.attrs.get("units", {})
        df = self.trajectory.rename(columns={c: f"{c} [{units[c]}]" for c in self.trajectory if c in units})
        df.to_csv(path, index=False)
        return path

    def to_dict(self) -> dict:
        out = {}
        for k, v in self.summary.items():
            if isinstance(v, (np.floating, float)):
                v = float(v) if math.isfinite(v) else None
            out[k] = v
        return out

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    def __repr__(self):
        s = self.summary
        head = f"Result(status={self.status!r}, NS={s['NS']:g}, NP={s['NP']:g}"
        if s.get("objective") is not None:
            head += f", objective={s['objective']:.6g}, t_f={s['t_f']:.1f} s, x_f={s['x_f']:.1f} m"
        return head + ")"

    def report(self) -> str:
        """A short human-readable summary."""
        s = self.summary
        lines = [f"status      {self.status}  ({self.message})"]
        lines.append(f"topology    NS = {s['NS']:g}, NP = {s['NP']:g}")
        if s.get("objective") is not None:
            lines += [
                f"objective   {s['objective']:.6g}",
                f"t_f         {s['t_f']:.1f} s",
                f"x_f         {s['x_f']:.1f} m",
                f"Q_B         {s['Q_B_0']:.4f} -> {s['Q_B_f']:.4f} Ah per cell (SoC_f = {s['soc_f']:.3f})",
                f"energy      {s['E_Wh']:.2f} Wh from the pack",
                f"mean CL     {s['CL_mean']:.4f}",
            ]
        lines.append(f"IPOPT       {self.iterations} iterations, {self.solve_seconds:.2f} s")
        for d in self.diagnosis:
            lines.append(f"binding     {d}")
        return "\n".join(lines)

    def plot(self, path=None, *, title=None):
        """Time histories (the paper's Fig. 12): V, alpha, gamma, h, I_B, U_BP vs U_M, SoC, nu."""
        from emodel.mission.plots import plot_trajectories

        return plot_trajectories([self], path=path, title=title)
