"""Trajectory figures (the paper's Fig. 12): time histories of one or more results."""
from __future__ import annotations

import math

from matplotlib.figure import Figure

PANELS = [
    ("V", "airspeed V [m/s]", 1.0),
    ("alpha", "angle of attack alpha [deg]", 180 / math.pi),
    ("gamma", "flight-path angle gamma [deg]", 180 / math.pi),
    ("h", "altitude h [m]", 1.0),
    ("I_B", "cell current I_B [A]", 1.0),
    ("voltage", "pack U_BP (solid) / motor U_M (dashed) [V]", 1.0),
    ("soc", "state of charge [-]", 1.0),
    ("nu", "duty cycle nu [-]", 1.0),
]


def plot_trajectories(results, path=None, *, labels=None, title=None):
    """One 4 x 2 figure; each result a colour.  Saves to ``path`` if given."""
    fig = Figure(figsize=(11, 11), constrained_layout=True)
    axes = fig.subplots(4, 2, sharex=False).ravel()
    for k, res in enumerate(results):
        df = res.trajectory
        if df.empty:
            continue
        s = res.summary
        label = labels[k] if labels else f"NS={s['NS']:g}, NP={s['NP']:g}"
        color = f"C{k}"
        for ax, (name, ylabel, factor) in zip(axes, PANELS):
            if name == "voltage":
                ax.plot(df["t"], df["U_BP"], color=color, label=label)
                ax.plot(df["t"], df["U_M"], color=color, ls="--")
            else:
                ax.plot(df["t"], df[name] * factor, color=color, label=label)
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
    for ax in axes[-2:]:
        ax.set_xlabel("time t [s]")
    handles, names = axes[0].get_legend_handles_labels()
    if handles:  # below the panels, where it hides no curve
        fig.legend(handles, names, loc="outside lower center", ncol=min(len(names), 4), fontsize=9)
    if title:
        fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
