# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     name: python3
# ---

# %% [markdown]
# # 8. Your own mission
#
# The ready missions are short files written with the public API only. Yours
# can be too: a *mission file* defines
# `build(aircraft, *, NS=None, NP=None, dynamic=False) -> Mission` (the ESC model
# comes inside the aircraft), and then every tool takes it by its path —
# `build_mission`, `design`, `mission_sweep` and the command line
# (`--mission survey.py`).
#
# The mission: a **survey flight**. Climb from 100 m to 250 m, fly a 4 km
# survey leg at constant altitude and no slower than 18 m/s (the camera's
# limit), descend to 100 m; use the least pack energy. Three phases, linked by
# continuity of the states and sharing NS and NP; a hold, a path constraint,
# two constraints at phase ends. The file is `docs/tutorials/survey.py`:

# %%
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import emodel

SURVEY = Path(__file__).with_name("survey.py")      # docs/tutorials/survey.py
print(SURVEY.read_text())
aircraft = emodel.load_aircraft("bwb6")

# %% [markdown]
# ## One topology
#
# `build_mission` loads the file from its path (never by importing a module
# called `missions`), checks that `build` has the right signature and that the
# mission has exactly one objective, and returns the Mission. The part of its
# formulation that the file wrote (the dynamics and limits are the components'):

# %%
mission = emodel.build_mission(SURVEY, aircraft, NS=10, NP=6)
lines = mission.describe().splitlines()
first = next(k for k, line in enumerate(lines) if "hold_h" in line)      # from the path constraints ...
last = lines.index("2. The transcription")                               # ... to the objective
print("\n".join(lines[first:last]).rstrip())

# %% [markdown]
# The solve refines the mesh of every phase (the file asked for 10 intervals
# each, the starting mesh), and the mission flies with the aircraft's rate
# limits (bwb6's `[rate_limits]`, which every mission on it applies: the
# report's `formulation` line). With the paper's ESC the least-energy survey
# leg cycles the throttle within those limits (the report's `periodic
# control` lines: slow enough to fly, resolved by the mesh), and the answer
# passes its checks.

# %%
result = mission.solve()
print(result.report())
assert result.checks["mesh"]["converged"] and not result.warnings()

# %%
trajectory = result.trajectory
leg = trajectory[trajectory.phase == "survey"]
print(f"survey leg: h in [{leg.h.min():.3f}, {leg.h.max():.3f}] m, slowest {leg.V.min():.3f} m/s, "
      f"length {leg.x.iloc[-1] - leg.x.iloc[0]:.1f} m")
assert result.ok
assert np.ptp(leg.h) < 1e-6 and leg.V.min() > 18.0 - 1e-6 and abs(leg.x.iloc[-1] - leg.x.iloc[0] - 4000) < 1e-6

# %%
fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
for phase, df in trajectory.groupby("phase", sort=False):
    axes[0].plot(df.t, df.h, ".-", label=phase)
    axes[1].plot(df.t, df.V, ".-")
    axes[2].plot(df.t, df.power_battery, ".-")
axes[0].set_ylabel("h [m]")
axes[1].set_ylabel("V [m/s]")
axes[1].axhline(18.0, color="k", ls="--", lw=0.8)
axes[2].set_ylabel("pack power [W]")
axes[2].set_xlabel("t [s]")
axes[0].legend()
fig.suptitle(f"Survey flight, NS 10 x NP 6: {result.summary['objective']:.1f} Wh")
fig.tight_layout()

# %% [markdown]
# ## Design the pack for it
#
# `design` takes the file like a ready mission: relaxed optimum, branch and
# bound, integer polish, over the whole design box.
#
# Branch and bound compares the designs on the starting mesh; the integer
# optimum is then refined and compared with its neighbours on its final mesh
# (the report's `mesh:` line).

# %%
job = emodel.design(SURVEY, aircraft, progress=False)
print(job["report"])
warned = [line for line in job["report"].splitlines() if line.startswith("warning")]
assert all("chattering" in line and "alpha" in line for line in warned)

# %% [markdown]
# If the report ends with a `warning (integer optimum): chattering` line, it
# says this: a phase of that optimum (the descent, when this was written),
# refined until its error estimate is under the tolerance, still swings the
# angle of attack up and down
# faster than the checks accept as a periodic control the mesh resolves, so the
# trajectory cannot be flown as it stands, while the design comparison (the
# energy of each pack on the refined mesh) is not what the warning is about.
# The remedies it names are the ones of tutorial 5: limit or smooth the control
# that pulses, in the phase that pulses (`descent.rate_limit("alpha", ...)` or
# `descent.smooth("alpha", ...)` in the mission file), or another scheme. Each
# changes the problem; a remedy in one phase can move the pulsing to another
# (smoothing the descent's angle of attack at 8 x 8, weight 200, moved it to
# the survey leg, measured), and the checks of the new answer say whether it
# did. A rate limit on the descent's angle of attack, 0.02 rad/s against
# bwb6's 0.087 rad/s, gives the chosen pack an answer that passes every check:

# %%
integer = job["json"]["integer"]
energy_best = integer["objective"]["value"]
fixed = emodel.build_mission(SURVEY, aircraft, NS=integer["NS"], NP=integer["NP"])
descent = next(p for p in fixed.phases if p.name == "descent")
descent.rate_limit("alpha", per_second=0.02)
flyable = fixed.solve()
print(f"{integer['NS']} x {integer['NP']}, the descent's alpha limited to 0.02 rad/s: "
      f"{flyable.summary['objective']:.2f} Wh ({100 * (flyable.summary['objective'] / energy_best - 1):+.2f} % "
      f"against the design's {energy_best:.2f} Wh), {len(flyable.warnings())} warning(s)")
assert flyable.ok and not flyable.warnings()

# %%
relaxed, integer = job["json"]["relaxed"], job["json"]["integer"]
energy_10x6 = result.summary["objective"]
energy_best = integer["objective"]["value"]
print(f"integer optimum {integer['NS']} x {integer['NP']}: {energy_best:.2f} Wh "
      f"({100 * (1 - energy_best / energy_10x6):.0f} % less than the 10 x 6 pack), "
      f"gap to the relaxed optimum {100 * job['json']['bound']['gap']:.2f} %")
assert integer["status"] == "optimal" and energy_best < energy_10x6
assert job["json"]["bound"]["gap"] < 0.02

# %% [markdown]
# A pack-energy objective charges the pack's mass: unlike the per-cell
# objectives of the paper's tasks (which drive NP to the edge of the box,
# tutorial 7), it settles inside the box, on a pack just big enough for the
# climb power and the survey's speed.
#
# The same file works from the command line:
#
# ```bash
# python -m emodel solve --mission docs/tutorials/survey.py --ns 8 --np 8
# python -m emodel design --mission docs/tutorials/survey.py --json
# python -m emodel describe --mission docs/tutorials/survey.py --format markdown
# ```
#
# ## What to take away
#
# * A mission is a short script: phases, boundary conditions, constraints on
#   phase ends, path constraints and holds, one objective.
# * A file with `build()` plugs it into every tool: one solve, `design`,
#   sweeps, the command line.
# * The objective decides the design as much as the physics: per-cell
#   objectives reward big packs, pack energy charges their mass.
#
# ## Exercises
#
# 1. The survey's camera also needs a steady platform: limit the rate of the
#    angle of attack on the survey leg, `survey.rate_limit("alpha", per_second=0.005)`.
#    How much energy does it cost the 10 x 6 pack?
# 2. Run the survey mission from the command line for the integer optimum
#    found above, `python -m emodel solve --mission docs/tutorials/survey.py --ns NS --np NP --json`,
#    and check that its JSON output reports the same energy.
#
# Solutions: [solutions/08_your_mission.py](solutions/08_your_mission.md).
