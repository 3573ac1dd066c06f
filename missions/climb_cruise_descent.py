"""Three linked phases: climb 500 m, cruise a given distance, descend to the start
altitude; minimum pack energy (Wh).  A custom mission composed with the public API.

    minimise   E = sum over phases of  integral U_BP I_BP dt   (Wh)
    subject to the dynamics and path constraints in every phase,
               continuity of x, h, V, gamma, Q_B between phases (shared NS, NP),
               t0: steady level flight at h0, x = 0, Q_B = Q_B0,
               end of climb: h = h0 + 500 m; end of cruise: x = x_climb + distance,
               tf: steady level flight at h0, V(t_f) = V(0).
"""
import emodel
from emodel.mission import Mission
from emodel.params import MaxRangeTable

CLIMB_M = 500.0        # m, height gained in the climb
CRUISE_M = 5000.0      # m, ground distance of the cruise phase


def build(aircraft, *, NS=None, NP=None, dynamic=False, nfe=40):
    task = aircraft.mission_table("max_range", MaxRangeTable)   # start state of the bwb6 tasks
    h0, Q0 = task.h0, task.initial_consumed

    mission = Mission(aircraft, name="climb_cruise_descent", NS=NS, NP=NP, dynamic=dynamic)
    climb = mission.add_phase("climb", nfe=nfe)
    cruise = mission.add_phase("cruise", nfe=nfe)
    descent = mission.add_phase("descent", nfe=nfe)
    mission.start_steady_level(h=h0, Q_B=Q0)
    mission.constrain("top_of_climb", climb.end("h") == h0 + CLIMB_M)
    mission.constrain("cruise_level", cruise.end("h") == h0 + CLIMB_M)
    mission.constrain("cruise_distance", cruise.end("x") - cruise.start("x") == CRUISE_M)
    mission.end_steady_level(h=h0)
    mission.minimize(climb.energy_Wh + cruise.energy_Wh + descent.energy_Wh, label="pack energy E")
    return mission


if __name__ == "__main__":
    result = build(emodel.load_aircraft("bwb6"), NS=10, NP=6).solve()
    print(result.report())
