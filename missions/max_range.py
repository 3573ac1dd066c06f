"""Flight task (1), maximum range (paper Eq. 36; MODEL.md section 7).

    maximise   x(t_f)
    subject to the coupled airframe + electric-system dynamics (MODEL.md s.1-5),
               the path constraints (s.6),
               t0: steady level flight at h0, x = 0, Q_B = Q_B0,
               tf: steady level flight at h0 + dh, V(t_f) = V(0),
               Q_B(t_f) - Q_B(0) = capacity_fraction (Q_max - Q_B0).
"""
import emodel
from emodel.mission import Mission
from emodel.params import MaxRangeTable


def build(aircraft, *, NS=None, NP=None, dynamic=False, nfe=60):
    task = aircraft.mission_table("max_range", MaxRangeTable)   # validated [missions.max_range]
    h0, Q0 = task.h0, task.initial_consumed
    budget = task.budget(aircraft.cell)   # Ah per cell: capacity_fraction (Q_max - Q_B0)

    mission = Mission(aircraft, name="max_range", NS=NS, NP=NP, dynamic=dynamic)
    cruise = mission.add_phase("cruise", nfe=nfe)
    mission.start_steady_level(h=h0, Q_B=Q0)
    mission.end_steady_level(h=h0 + task.dh)
    mission.constrain("capacity_budget", cruise.end("Q_B") - cruise.start("Q_B") == budget)
    mission.maximize(cruise.end("x"), label="range x(t_f)")
    return mission


if __name__ == "__main__":
    result = build(emodel.load_aircraft("bwb6"), NS=10, NP=6).solve()
    print(result.report())
