"""Flight task (2), minimum capacity for a given distance (paper Eq. 37; MODEL.md s.7).

    minimise   Q_B(t_f)
    subject to the dynamics and path constraints,
               t0: steady level flight at h0, x = 0, Q_B = Q_B0,
               tf: steady level flight at h0 + dh, V(t_f) = V(0),
               x(t_f) = distance,  SoC(t_f) >= soc_final_min.
"""
import emodel
from emodel.mission import Mission
from emodel.params import MinCapacityTable


def build(aircraft, *, NS=None, NP=None, dynamic=False, nfe=60):
    task = aircraft.mission_table("min_capacity", MinCapacityTable)   # validated [missions.min_capacity]
    h0, Q0 = task.h0, task.initial_consumed

    mission = Mission(aircraft, name="min_capacity", NS=NS, NP=NP, dynamic=dynamic)
    cruise = mission.add_phase("cruise", nfe=nfe)
    mission.start_steady_level(h=h0, Q_B=Q0)
    mission.end_steady_level(h=h0 + task.dh)
    mission.constrain("distance", cruise.end("x") == task.distance)
    mission.constrain("reserve", cruise.end("soc") >= task.soc_final_min)
    mission.minimize(cruise.end("Q_B"), label="consumed capacity Q_B(t_f)")
    return mission


if __name__ == "__main__":
    result = build(emodel.load_aircraft("bwb6"), NS=10, NP=6).solve()
    print(result.report())
