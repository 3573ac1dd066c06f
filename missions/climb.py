"""Flight task (3), climb (paper Eq. 38; MODEL.md s.7).

    minimise   W1 DoD(t_f) + W2 t_f
    subject to the dynamics and path constraints,
               t0: steady level flight at h0, x = 0, Q_B = Q_B0,
               tf: steady level flight at h0 + dh (dh = 500 m), V(t_f) = V(0).
"""
import emodel
from emodel.pyo import units   # Pyomo's units (pyomo.environ.units) without pyomo.environ's plugins

from emodel.mission import Mission
from emodel.params import ClimbTable


def build(aircraft, *, NS=None, NP=None, dynamic=False, nfe=60):
    task = aircraft.mission_table("climb", ClimbTable)   # validated [missions.climb]
    h0, Q0 = task.h0, task.initial_consumed

    mission = Mission(aircraft, name="climb", NS=NS, NP=NP, dynamic=dynamic)
    climb = mission.add_phase("climb", nfe=nfe)
    mission.start_steady_level(h=h0, Q_B=Q0)
    mission.end_steady_level(h=h0 + task.dh)
    mission.minimize(task.W1 * climb.end("dod") + task.W2 / units.s * climb.tf, label="W1 DoD(t_f) + W2 t_f")
    return mission


if __name__ == "__main__":
    result = build(emodel.load_aircraft("bwb6"), NS=10, NP=6).solve()
    print(result.report())
