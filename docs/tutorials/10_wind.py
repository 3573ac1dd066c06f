# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     name: python3
# ---

# %% [markdown]
# # 10. Flying in wind
#
# A phase's `wind` input is the horizontal wind $W_x$ (m/s, positive along
# $x$: a tailwind). The point mass then moves relative to the air and the
# distance is the one over the ground (Miele, Wang and Melvin, *Optimal take-off
# trajectories in the presence of windshear*, JOTA 1986):
#
# $$\dot V = \frac{T\cos(\alpha+\varphi) - D}{m} - g\sin\gamma - \dot W_x\cos\gamma,\qquad
#   V\dot\gamma = \frac{T\sin(\alpha+\varphi) + L}{m} - g\cos\gamma + \dot W_x\sin\gamma,\qquad
#   \dot x = V\cos\gamma + W_x .$$
#
# The wind is a number, or a steady profile $W_x(h)$ given as a function of the
# altitude in metres; then $\dot W_x = W_x'(h)\, V \sin\gamma$ along the path,
# differentiated by Pyomo. The terms go into the equations when the phase is
# added, so the wind is given there: `add_phase(..., inputs={"wind": -5.0})`.

# %%
import matplotlib.pyplot as plt
import numpy as np

import emodel
from emodel.mission import Mission

aircraft = emodel.load_aircraft("bwb6")
BUDGET_AH = 0.5


def cruise(wind):
    mission = Mission(aircraft, NS=10, NP=6, esc_model="power", scheme="radau")
    leg = mission.add_phase("leg", nfe=30, inputs={"wind": wind})
    mission.start_steady_level(h=100.0, Q_B=0.335)
    mission.end_steady_level(h=100.0)
    mission.constrain("budget", leg.end("Q_B") - leg.start("Q_B") == BUDGET_AH)
    mission.maximize(leg.end("x"), label="ground range x(t_f)")
    return mission


print("\n".join(line for line in cruise(-5.0).describe().splitlines() if line.strip().startswith(("dx/dt", "Phase"))))

# %%
results = {wind: cruise(wind).solve() for wind in (-5.0, 0.0, 5.0)}
for wind, r in results.items():
    print(f"wind {wind:+.0f} m/s: ground range {r.summary['objective']:8.1f} m in {r.summary['t_f']:6.1f} s, "
          f"mean airspeed {r.trajectory.V.mean():.3f} m/s")
assert all(r.ok for r in results.values())

# %% [markdown]
# Into a headwind the best airspeed is higher, with a tailwind lower: the
# classic *speed to fly* for range. With the ideal ESC the optimum is a steady
# cruise (tutorial 4), so it should be the airspeed that maximises the ground
# distance per unit of charge, $(V + W_x)/I_B(V)$, on the steady chain
# (`emodel.steady`, numpy, written independently of the optimiser's model),
# at the budget's mid-point of charge drawn:

# %%
speeds = np.linspace(14.0, 30.0, 1601)
current = np.array([emodel.steady.steady_point(aircraft.with_esc_model("power"), NS=10, NP=6, h=100.0, V=V,
                                               Q_B=0.335 + BUDGET_AH / 2)["I_B"] for V in speeds])
speed_to_fly = {}
for wind, r in results.items():
    speed_to_fly[wind] = speeds[np.argmax((speeds + wind) / current)]
    print(f"wind {wind:+.0f} m/s: trajectory optimum {np.median(r.trajectory.V):.3f} m/s, "
          f"steady speed to fly {speed_to_fly[wind]:.3f} m/s")
    assert abs(np.median(r.trajectory.V) / speed_to_fly[wind] - 1) < 0.01
assert speed_to_fly[-5.0] > speed_to_fly[0.0] > speed_to_fly[5.0]

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
for wind, r in results.items():
    ax.plot(r.trajectory.x / 1000, r.trajectory.V, label=f"W = {wind:+.0f} m/s")
ax.set_xlabel("x over the ground [km]")
ax.set_ylabel("airspeed V [m/s]")
ax.legend()
fig.tight_layout()

# %% [markdown]
# ## A wind that changes with height
#
# A profile is a function of the altitude in metres, written with numbers and
# `emodel.pyo`'s functions; it is checked to be finite at every altitude a
# phase may fly. `describe` shows the wind and its rate along the path:

# %%
gradient = Mission(aircraft, NS=10, NP=6, esc_model="power")
gradient.add_phase("climb", nfe=10, inputs={"wind": lambda h: -3.0 - 0.02 * (h - 100.0)})
gradient.maximize(gradient.first.end("x"))
print("\n".join(line for line in gradient.describe().splitlines() if "wind" in line))

# %% [markdown]
# ## What to take away
#
# * `inputs={"wind": ...}` puts a head or tail wind, or a steady wind profile,
#   into a phase's equations of motion; the trajectory table has the column
#   `wind`, the re-simulation integrates the same equations.
# * The range optimum in wind is the speed to fly, a result the steady chain
#   confirms independently.
#
# ## Exercises
#
# 1. How strong a headwind halves the ground range of the calm cruise?
#
# Solutions: [solutions/10_wind.py](solutions/10_wind.md).
