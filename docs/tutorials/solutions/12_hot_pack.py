# %% [markdown]
# # Solutions to tutorial 12
#
# ## Exercise 1: room for more cells in parallel
#
# The same search as the tutorial's (20 intervals, `mesh="fixed"`, for the same
# reason), on a box that goes up to NP = 24.

# %%
from dataclasses import replace

import emodel

aircraft = emodel.load_aircraft("bwb6").with_thermal()
wide = replace(aircraft, design=replace(aircraft.design, NP_max=24))
job = emodel.design("hot_climb", wide, nfe=20, mesh="fixed", progress=False, jobs=1)
thermal, integer = job["json"]["thermal"], job["json"]["integer"]
print("\n".join(line for line in job["report"].splitlines()
                if line.startswith(("|", "thermal", "without the thermal"))))
assert integer["NP"] == 24 and not thermal["changed"]

# %% [markdown]
# With room to grow, the pack takes every cell in parallel it may, with the limit
# or without it: 24 cells share the current, each making (16/24)^2, under half,
# of the loss it would make among 16 at the same pack current, and the climb's
# heat fits in the 2.65 K the soak left. The limit still
# touches (the hottest node is at 60 °C) but no longer moves the pack. The
# tutorial's 9 x 16 was the box's edge at work: with NP held at 16 the only relief
# left was a lighter pack.
#
# The objective with the temperature modelled is slightly *better* than without
# it: the two models differ by more than the limit. With the temperature, the
# internal resistance is $R_B(T)$, and a cell near 60 °C has about 0.6 of its
# 25 °C resistance (the catalogue's activation energy, an estimate); the report
# says so.

# %%
assert thermal["objective"] < thermal["without"]["objective"]
assert "the two models differ by more than the limit" in job["report"]

# %% [markdown]
# ## Exercise 2: the air, the bay or the soak?

# %%
bay = aircraft.thermal
HOT_AIR = 313.15 - aircraft.environment.T0
variants = {
    "hot_climb: sealed, soaked 18 K": replace(bay, T_offset=HOT_AIR, sealed=True, T_start_above_air=18.0),
    "ram air, soaked 18 K": replace(bay, T_offset=HOT_AIR, sealed=False, T_start_above_air=18.0),
    "sealed, soaked 10 K": replace(bay, T_offset=HOT_AIR, sealed=True, T_start_above_air=10.0),
}
for label, table in variants.items():
    r = emodel.build_mission("climb", replace(aircraft, thermal=table), NS=12, NP=16, nfe=30).solve()
    T = r.trajectory.T_cell
    binds = any(line.startswith("cell temperature") for line in r.active)
    print(f"{label:32s} T(t0) {T.iloc[0] - 273.15:5.2f} C, T max {T.max() - 273.15:5.2f} C, "
          f"t_f {r.summary['t_f']:4.0f} s, limit {'binds' if binds else 'free'}")
    assert r.ok and not r.warnings()
    assert binds == label.startswith("hot_climb")

# %% [markdown]
# Both are needed. With ram air through the bay the soaked cells cool from the
# start (their hottest moment is take-off); sealed but soaked only 10 K, they
# start 10.65 K below the limit and the two-minute climb warms them by a few
# kelvin. The climb's design is limited by the heat the bay cannot shed *and*
# by how little room the soak leaves.
