"""One pack for the range and the climb, traded by weights (issue 11 s.3).

    minimise   w_range l_range + w_climb l_climb
               l_range = (r_range - x(t_f)) / r_range          (task (1), maximised)
               l_climb = (J_climb - r_climb) / r_climb          (task (3), J = W1 DoD(t_f) + W2 t_f)
    subject to each mission's own dynamics, path and boundary constraints; one pack.

r_i is each mission's own integer optimum over the box (computed first), so
l_i is the fraction of its best that mission gives up for the shared pack.
"""
import emodel

WEIGHTS = {"max_range": 1.0, "climb": 1.0}


def build(aircraft, *, NS=None, NP=None, dynamic=False, nfe=None, scheme=None, ncp=None):
    campaign = emodel.Campaign(aircraft, name="range_and_climb_weighted", NS=NS, NP=NP)
    mesh = {"nfe": nfe, "scheme": scheme, "ncp": ncp}
    campaign.add("max_range", **mesh)
    campaign.add("climb", **mesh)
    campaign.weighted(WEIGHTS)
    return campaign


if __name__ == "__main__":
    print(emodel.campaign_design(build(emodel.load_aircraft("bwb6"), nfe=30))["report"])
