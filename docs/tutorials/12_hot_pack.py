# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     name: python3
# ---

# %% [markdown]
# # 12. When does the pack get hot?
#
# A pack of 18650 cells drawn near their current limit in a closed wing bay heats
# up, and the datasheets stop the discharge at about 60 °C. The paper sizes the
# pack without temperature: the cell current limit is its only proxy. emodel can
# carry the cells' temperature as a state with the datasheet's limit (docs/MODEL.md
# s.12, *beyond the paper*), and design the pack under it. This tutorial turns it
# on, says where the heat comes from, flies the climb on four days, reads the
# temperature against its limit, and lets the limit move a design.
#
# ## The energy balance of one cell
#
# Every cell of the pack carries the same current, so one lumped temperature
# stands for all of them:
#
# $$m_C c_p \frac{\mathrm{d}T_\text{cell}}{\mathrm{d}t} = P_\text{loss} - h A\,(T_\text{cell} - T_\text{air}),
# \qquad P_\text{loss} = (U_\text{oc} - U_B)\, I_B .$$
#
# The heat is the cell's own electrical loss in the battery model of tutorial 3:
# the open-circuit voltage $U_\text{oc}$ (the terminal voltage at zero current) is
# what the chemistry gives up per coulomb, $U_B$ what reaches the terminals; the
# difference times the current is the ohmic loss $R_B(T) I_B^2$ plus the
# polarisation loss $K \frac{Q}{Q - Q_B} I_B^2$. No heat appears from nowhere and
# none is lost. The bay cools the can's surface $A$ with a film coefficient
# $h = h_\text{still} + h_\text{forced}(V/V_\text{ref})^{0.8}$ (ram air), or
# $h_\text{still}$ alone in a sealed bay, into air at the ISA temperature plus a
# hot day's offset. The temperature acts back on the cell through its internal
# resistance, $R_B(T) = R_\text{ref}\,e^{E_a/R\,(1/T - 1/T_\text{ref})}$: a warm
# cell has less (at 60 °C about 0.6 of its value at 25 °C, with the catalogue's
# activation energy, an estimate), so modelling the temperature changes the
# electrical answer too.
#
# All of it is off unless asked for: `aircraft.with_thermal()` (or `thermal=True`,
# `--thermal`). The bay is the aircraft file's `[thermal]` table, the cell's
# heat capacity, size and limit are its catalogue entry.

# %%
from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np

import emodel

aircraft = emodel.load_aircraft("bwb6").with_thermal()
cell, data, bay = aircraft.cell, aircraft.cell_thermal(), aircraft.thermal
heat_capacity = cell.mass * data.c_p                          # J/K, m_C c_p
print(f"{cell.name}: m_C c_p = {heat_capacity:.1f} J/K, A = {1e4 * data.area:.2f} cm^2, "
      f"T_max = {data.T_max:.2f} K ({data.T_max - 273.15:.0f} C)")
for label, h in (("sealed bay (still air)", bay.h_still), ("ram air at 20 m/s", bay.film_coefficient(20.0))):
    print(f"  {label:24s} h = {h:4.1f} W/(m^2 K): time constant m_C c_p/(h A) = "
          f"{heat_capacity / (h * data.area):5.0f} s")

# the loss at the cell's current limit (2 C) at half charge, from the cell's own voltage model
Q_half, current = 0.5 * cell.Q_rated, cell.I_max
U_oc, U_B = cell.voltage(Q_half, 0.0), cell.voltage(Q_half, current)
loss = (U_oc - U_B) * current
polarisation = cell.coefficients[1] * cell.Q_max / (cell.Q_max - Q_half)
print(f"at {current} A: U_oc - U_B = {1e3 * (U_oc - U_B):.0f} mV, P_loss = {loss:.2f} W "
      f"(ohmic {cell.R_internal * current**2:.2f} W + polarisation {polarisation * current**2:.2f} W)")
assert abs(loss - (cell.R_internal + polarisation) * current**2) < 1e-12   # the two are one loss
assert abs(data.resistance(1.0, 333.15) - 0.60) < 0.01                     # R_B(60 C) / R_B(25 C)
print(f"held there, a sealed bay's cells would settle {loss / (bay.h_still * data.area):.0f} K above the air; "
      f"a 2-minute climb heats them by at most {loss * 120 / heat_capacity:.1f} K")

# %% [markdown]
# The time constants say most of what follows. In a sealed bay the cells need
# over half an hour to shed their heat, so a climb of a few minutes keeps almost
# all of it: the limit is an energy budget, $m_C c_p (T_\text{max} - T_0)$ joules per
# cell, and what matters is how close to the limit the cells start.
#
# ## The climb on four days
#
# The climb task (3) at its own design, 12 x 16, from a standard day to
# `hot_climb`'s day: the air 40 °C at sea level, the bay sealed, and the cells
# soaked 18 K above the air before take-off (a bay parked in the sun). Each is
# solved as a user solves it, with the default adaptive mesh, so each answer
# has passed its checks; the refinement starts from 30 intervals (from the
# mission's 60, the hot day's refinement stops at its 10 passes not quite
# converged: a finer start is not always a better one).

# %%
HOT_AIR = 313.15 - aircraft.environment.T0                  # K above ISA: 40 C at sea level
days = {
    "standard day, ram air": bay,
    "40 C, ram air": replace(bay, T_offset=HOT_AIR),
    "40 C, sealed bay": replace(bay, T_offset=HOT_AIR, sealed=True),
    "40 C, sealed, soaked 18 K": replace(bay, T_offset=HOT_AIR, sealed=True, T_start_above_air=18.0),
}
climbs = {day: emodel.build_mission("climb", replace(aircraft, thermal=table), NS=12, NP=16, nfe=30).solve()
          for day, table in days.items()}
print(f"{'':27s} {'T(t0)':>7s} {'T max':>7s} {'t_f':>6s} {'objective':>9s}")
for day, r in climbs.items():
    T = r.trajectory.T_cell
    print(f"{day:27s} {T.iloc[0] - 273.15:6.1f}C {T.max() - 273.15:6.2f}C {r.summary['t_f']:5.0f}s "
          f"{r.summary['objective']:9.4f}")
assert all(r.ok and not r.warnings() for r in climbs.values())
hot = climbs["40 C, sealed, soaked 18 K"]
cool = [climbs[day] for day in days if day != "40 C, sealed, soaked 18 K"]
assert all(r.trajectory.T_cell.max() < data.T_max - 10.0 for r in cool)   # the limit far away on the others
print("\n".join(line for line in hot.active if "temperature" in line))
assert any(line.startswith("cell temperature (maximum discharge temperature) at its upper limit")
           for line in hot.active)
assert abs(data.T_max - hot.trajectory.T_cell.iloc[0] - 2.65) < 1e-9        # 60 C - (40 C - 0.65 K + 18 K)
slower = hot.summary["t_f"] / climbs["standard day, ram air"].summary["t_f"]
print(f"on the hot day the climb takes {slower:.1f} times as long")

# %% [markdown]
# Neither the hot air nor the sealed bay alone comes near the limit: the cells
# warm by a few kelvin in a climb of two minutes. The soak does: it starts the
# cells 2.65 K below 60 °C, and the optimal climb is then flown so that its heat
# fits in those 2.65 K — more slowly, at a smaller current, so the loss
# ($\propto I_B^2$) falls faster than the time grows. The limit appears in the
# active limits as every declared limit does (and in `describe`, the diagnosis
# of a point that cannot fly, and the figures); the active limits count the
# nodes within 0.1 % of the bound (0.33 K here).
#
# ## Reading the trajectory
#
# The trajectory has the thermal component's quantities as columns: `T_cell`,
# `P_loss`, `heat_to_air`, `R_T`, `T_air`, `film_coefficient`. The climb is
# transcribed with the trapezoidal rule, whose defects say exactly that each
# interval's temperature rise is the trapezoid of its rate, so the trapezoid of
# the net heat over the nodes must equal $m_C c_p\,(T(t_f) - T(t_0))$ to the
# solver's tolerance: the energy balance, checked on the answer.

# %%
df = hot.trajectory


def trapezoid(y, t):
    """The trapezoidal rule over the nodes, the scheme's own quadrature."""
    y, t = np.asarray(y), np.asarray(t)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


made, to_air = trapezoid(df.P_loss, df.t), trapezoid(df.heat_to_air, df.t)      # J per cell
net = trapezoid(df.P_loss - df.heat_to_air, df.t)
stored = heat_capacity * (df.T_cell.iloc[-1] - df.T_cell.iloc[0])
print(f"per cell: {made:.1f} J made, {to_air:.1f} J to the air, {net:.3f} J kept; m_C c_p dT = {stored:.3f} J")
assert abs(net - stored) < 1e-6 * made
standard = climbs["standard day, ram air"].trajectory
made_standard = trapezoid(standard.P_loss, standard.t)
print(f"the standard day's climb makes {made_standard:.0f} J per cell in {standard.t.iloc[-1]:.0f} s at up to "
      f"{standard.I_B.max():.2f} A; the hot day's {made:.0f} J in {df.t.iloc[-1]:.0f} s at up to {df.I_B.max():.2f} A")
assert made < made_standard   # slower, at less current: less heat in all
peak = {day: r.trajectory.P_loss.max() for day, r in climbs.items()}
assert 1.2 < peak["standard day, ram air"] / peak["40 C, ram air"] < 1.45   # colder cells, larger R_B(T)
print(f"R_T from {df.R_T.iloc[0] * 1e3:.1f} to {df.R_T.iloc[-1] * 1e3:.1f} mOhm "
      f"(R_internal {cell.R_internal * 1e3:.1f} mOhm at 25 C)")

fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
for day, r in climbs.items():
    axes[0].plot(r.trajectory.t, r.trajectory.T_cell - 273.15, label=day)
    axes[1].plot(r.trajectory.t, r.trajectory.P_loss)
    axes[2].plot(r.trajectory.t, r.trajectory.h)
axes[0].axhline(data.T_max - 273.15, color="k", ls="--", lw=0.8)
axes[0].set_ylabel("T_cell [C]")
axes[1].set_ylabel("P_loss [W]")
axes[2].set_ylabel("h [m]")
axes[2].set_xlabel("t [s]")
axes[0].legend(fontsize=8)
fig.tight_layout()

# %% [markdown]
# At the same current (the cell limit, 6.7 A) the standard day's cells lose about
# a third more than the hot day's: they are colder, and $R_B(T)$ larger. On the
# hot, soaked day the loss falls as the cells near 60 °C: the climb is flown at
# the current that keeps them there. `hot.plot()` draws the panels of every
# result's figure, with a `T_cell` panel and its limit line.
#
# ## Where the limit moves the design
#
# More cells in parallel share the pack's current: each carries $1/N_P$ of it and
# makes $1/N_P^2$ of the loss, into the same heat capacity. On the hot day the
# climb at NS = 12 cannot stay under the limit with few cells in parallel. The
# survey below solves four packs on one mesh (`mesh="fixed"`, 30 intervals): a
# comparison across designs wants one mesh, as design's branch and bound has.

# %%
survey = {}
for NP in (10, 12, 14, 16):
    r = emodel.build_mission("hot_climb", aircraft, NS=12, NP=NP, nfe=30, mesh="fixed").solve()
    survey[NP] = r
    print(f"12 x {NP}: {r.status}" + (f", t_f {r.summary['t_f']:.0f} s, objective {r.summary['objective']:.4f}"
                                      if r.ok else ", binding at IPOPT's last iterate:"))
    print("".join(f"    {line}\n" for line in (r.active if r.ok else r.diagnosis)), end="")
assert not survey[10].ok and not survey[12].ok and survey[14].ok and survey[16].ok
assert all(any(line.startswith("cell temperature") for line in (r.active if r.ok else r.diagnosis))
           for r in survey.values())   # the limit is in every answer's binding limits
assert survey[16].summary["objective"] < survey[14].summary["objective"]

# %% [markdown]
# `design` finds the integer optimum under the limit and, when the aircraft
# models the temperature, runs the same search without it to say what the
# limit changed. It searches on a 20-interval mesh and, with `mesh="fixed"`,
# does not refine the optimum it finds (refining it, the default, adds about
# half a minute; the guide's page shows that run): the lesson is which pack
# the limit picks, which the refined run confirms (9 x 16 against 12 x 16).

# %%
job = emodel.design("hot_climb", aircraft, nfe=20, mesh="fixed", progress=False, jobs=1)
thermal = job["json"]["thermal"]
print("\n".join(line for line in job["report"].splitlines()
                if line.startswith(("|", "thermal", "without the thermal"))))
integer = job["json"]["integer"]
assert thermal["on_limit"] and thermal["changed"] and (integer["NS"], integer["NP"]) == (9, 16)
assert (thermal["without"]["NS"], thermal["without"]["NP"]) == (12, 16) and 15 < thermal["objective_change_percent"] < 25

# %% [markdown]
# NP is already at the box's edge (16), so the limit moves NS instead: with the
# paper's current ESC model the pack's current is the motors', whatever NS is,
# and a series cell above the motors' voltage adds mass and no relief. Under the
# limit NS falls towards the voltage boundary; the climb costs 20 % more. The
# same comparison is in `design --cells` (another cell can win: a cell that
# stays cool), `campaign` and `pareto` (where on the front the limit binds).
#
# The catalogue's cells are made from their datasheets' discharge curves, and the
# page *When does the pack get hot?* of the user guide shows that this rule
# overstates the loss of a cell that PyBaMM models: the temperatures here are
# upper estimates, not predictions.
#
# ## What to take away
#
# * `aircraft.with_thermal()` (`--thermal`) adds the cell temperature with its
#   limit; the heat is the cell's own loss, $(U_\text{oc} - U_B) I_B$.
# * In a sealed bay a short flight is nearly adiabatic: the start temperature
#   decides whether the limit binds.
# * The limit is a declared limit: active limits, checks, figures, and every
#   design study says whether it binds and what it changed.
#
# ## Exercises
#
# 1. NP is at the box's edge. Give the aircraft a box up to NP = 24
#    (`replace(aircraft, design=replace(aircraft.design, NP_max=24))`) and design
#    the hot climb again (`nfe=20, mesh="fixed"`): does the limit now take more
#    cells in parallel?
# 2. Which of the three changes of the hot day matters most? Solve the hot climb
#    at 12 x 16 with the cells soaked but the bay open to ram air, and with the
#    bay sealed but the cells soaked only 10 K.
#
# Solutions: [solutions/12_hot_pack.py](solutions/12_hot_pack.md).
