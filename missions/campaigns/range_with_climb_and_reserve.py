"""One pack for three missions: the longest range that still climbs fast and cruises with a reserve
(issue 11 s.3).

    maximise   x(t_f) of task (1), max_range                       (its own trajectory)
    subject to climb:   500 m in at most 120 s (task (3)'s climb, t_f <= 120 s)
               reserve: 10 km at 100 m with SoC(t_f) >= 20 % (task (2)'s constraints)
               one pack: the same cell, NS and NP for all three.

The climb and the reserve cruise keep their own trajectories and their own
constraints; only their objectives are dropped (they are requirements here).
The distance and the reserve are bwb6's [missions.min_capacity] table.
"""
import emodel

CLIMB_TIME_MAX = 120.0   # s, to climb the 500 m of [missions.climb]


def build(aircraft, *, NS=None, NP=None, dynamic=False, nfe=None, scheme=None, ncp=None):
    campaign = emodel.Campaign(aircraft, name="range_with_climb_and_reserve", NS=NS, NP=NP)
    mesh = {"nfe": nfe, "scheme": scheme, "ncp": ncp}
    campaign.add("max_range", **mesh)
    climb = campaign.add("climb", **mesh)
    campaign.add("min_capacity", name="reserve", **mesh)
    campaign.constrain("climb_time", climb.last.tf <= CLIMB_TIME_MAX, label="climb 500 m in t_f <= 120 s")
    campaign.optimize("max_range")
    return campaign


if __name__ == "__main__":
    print(emodel.campaign_design(build(emodel.load_aircraft("bwb6"), nfe=30))["report"])
