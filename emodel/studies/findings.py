"""The measures of the paper's findings (MODEL.md s.11) on response surfaces.

Used by ``scripts/reproduce_paper.py`` (full grids) and by the tests (reduced
grids): elasticities of a surface along NS and NP, the best NS per NP, the
voltage boundary from the steady chain, the steady-state range surface.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from emodel.steady import cruise_optimum, steady_state


def feasible(df):
    return df[(df.status == "optimal") & np.isfinite(df.objective.astype(float))]


def elasticity(df, column, axis, statistic=np.nanmean):
    """Mean (or ``statistic``) of |d ln z / d ln axis| over neighbouring feasible grid points
    along ``axis`` ('NS' or 'NP'; neighbours: consecutive grid values, the other index equal).

    Log-log so that the NS and NP measures are comparable though the axes have different
    ranges and steps: 1 means z proportional to the axis value, 0 means insensitive.
    """
    other = "NP" if axis == "NS" else "NS"
    table = feasible(df).pivot_table(index=other, columns=axis, values=column)
    values = table.to_numpy(float)
    steps = np.log(table.columns.to_numpy(float))
    slopes = np.diff(np.log(np.abs(values)), axis=1) / np.diff(steps)
    return float(statistic(np.abs(slopes)))


def argbest_per_np(df, column, sense):
    """{NP: NS of the best feasible point of that NP} for sense 'max' or 'min'."""
    out = {}
    for NP, group in feasible(df).groupby("NP"):
        best = group[column].idxmax() if sense == "max" else group[column].idxmin()
        out[int(NP)] = int(group.loc[best, "NS"])
    return out


def voltage_boundary(ac, NP, *, h, Q_B, ns=None):
    """Smallest NS for which steady level flight at (h, Q_B) is feasible at some airspeed of
    [V_min, V_max] (emodel.steady_state at 48 speeds), or None: the series count at which the
    cells just supply the motor voltage, independent of any trajectory solve."""
    af = ac.airframe
    for NS in ns or range(ac.design.NS_min, ac.design.NS_max + 1):
        for V in np.linspace(af.V_min, af.V_max, 48):
            if steady_state(ac, NS=NS, NP=NP, h=h, V=V, Q_B=Q_B).feasible:
                return NS
    return None


def grid_optimum(df, column="objective", sense="max"):
    best = feasible(df)
    if best.empty:
        return None
    row = best.loc[best[column].idxmax() if sense == "max" else best[column].idxmin()]
    return row


def steady_range_surface(ac, *, ns=None, np_=None, path=None):
    """The steady cruise range (km) of every (NS, NP) as a sweep-shaped DataFrame
    (NS, NP, status, objective, V, CL, I_B, message); plotted to ``path`` if given
    (the paper's Fig. 10 analogue)."""
    mission = ac.missions["max_range"]
    Q_B = mission["initial_consumed"]
    capacity = mission["capacity_fraction"] * (ac.cell.Q_max - Q_B)
    ns = ns or range(ac.design.NS_min, ac.design.NS_max + 1)
    np_ = np_ or range(ac.design.NP_min, ac.design.NP_max + 1)
    rows = []
    for NS in ns:
        for NP in np_:
            c = cruise_optimum(ac, NS=NS, NP=NP, h=mission["h0"], Q_B=Q_B, capacity=capacity)
            rows.append(dict(NS=NS, NP=NP, status="optimal" if c.feasible else "infeasible",
                             objective=c.range / 1000.0, V=c.V, CL=c.CL, I_B=c.I_B,
                             message=c.violations))
    df = pd.DataFrame(rows)
    if path is not None:
        from emodel.studies.plots import plot_surface

        plot_surface(df, z="objective", optimum="max", zlabel="steady cruise range (km)",
                     title=f"{ac.name}: steady-state range, {capacity:.4f} Ah per cell from "
                           f"{Q_B:g} Ah, h = {mission['h0']:g} m, ESC model '{ac.esc_model}'",
                     path=path)
    return df
