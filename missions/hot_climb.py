"""The climb task (3) on a hot day with the battery bay sealed (beyond the paper; docs/MODEL.md s.12).

    minimise   W1 DoD(t_f) + W2 t_f                        (the climb of missions/climb.py)
    subject to the dynamics and path constraints and, with --thermal (thermal=True), the cells'
               temperature T_cell <= T_max (60 C for bwb6's NCR18650B), where
               the air is 40 C at sea level (ISA + 24.85 K) and no ram air cools the bay (sealed),
               t0: steady level flight at h0, x = 0, Q_B = Q_B0, T_cell = the air's temperature plus 18 K
                   (the sealed bay soaked in the sun before take-off),
               tf: steady level flight at h0 + dh (dh = 500 m), V(t_f) = V(0).

Without --thermal the temperature is not modelled and this is the climb task itself.
"""
from dataclasses import replace

import emodel

HOT_DAY_SEA_LEVEL_K = 313.15   # K, 40 C at sea level (ISA: 288.15 K)
# K, the cells above the air at take-off: a sealed bay parked in the sun (an estimate: a closed car
# reaches 15-30 K above the air on a sunny day)
SUN_SOAK_K = 18.0


def hot_day(aircraft):
    """``aircraft`` on the hot day: its [thermal] table with the air 40 C at sea level, the bay sealed
    and the cells soaked in the sun."""
    if aircraft.thermal is None:
        raise emodel.MissionError("hot_climb needs the aircraft file's [thermal] table (the bay's cooling; see "
                                  "emodel/data/bwb6.toml)")
    return replace(aircraft, thermal=replace(aircraft.thermal, T_offset=HOT_DAY_SEA_LEVEL_K - aircraft.environment.T0,
                                             sealed=True, T_start_above_air=SUN_SOAK_K))


def build(aircraft, *, NS=None, NP=None, dynamic=False, nfe=60):
    return emodel.build_mission("climb", hot_day(aircraft), NS=NS, NP=NP, dynamic=dynamic,
                                nfe=nfe)


if __name__ == "__main__":
    result = build(emodel.load_aircraft("bwb6").with_thermal(), NS=10, NP=6).solve()
    print(result.report())
