"""Survey flight: climb to 250 m, a 4 km survey leg level at no less than 18 m/s,
descend to the start altitude; least pack energy (Wh)."""
from emodel.mission import Mission
from emodel.params import MaxRangeTable

SURVEY_H = 250.0       # m, survey altitude
SURVEY_M = 4000.0      # m, length of the survey leg
SURVEY_V_MIN = 18.0    # m/s, slowest speed the camera allows


def build(aircraft, *, NS=None, NP=None, dynamic=False, nfe=10):
    start = aircraft.mission_table("max_range", MaxRangeTable)   # h0 and Q_B(t0) of the bwb6 tasks
    mission = Mission(aircraft, name="survey", NS=NS, NP=NP, dynamic=dynamic)
    climb = mission.add_phase("climb", nfe=nfe)
    survey = mission.add_phase("survey", nfe=nfe)
    descent = mission.add_phase("descent", nfe=nfe)
    mission.start_steady_level(h=start.h0, Q_B=start.initial_consumed)
    mission.constrain("top_of_climb", climb.end("h") == SURVEY_H)
    survey.hold("h")                                   # h(t) = h(t0) over the survey leg
    survey.path("V", lower=SURVEY_V_MIN)               # V >= 18 m/s at every node of the leg
    mission.constrain("survey_leg", survey.end("x") - survey.start("x") == SURVEY_M)
    mission.end_steady_level(h=start.h0)
    mission.minimize(climb.energy_Wh + survey.energy_Wh + descent.energy_Wh, label="pack energy E")
    return mission
