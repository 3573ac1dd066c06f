"""Loiter: climb to a loiter altitude, hold it for a given time, return to the start
altitude; minimum pack energy (Wh).  Uses the phase path constraints.

    minimise   E = sum over phases of  integral U_BP I_BP dt   (Wh)
    subject to the dynamics and path constraints in every phase,
               continuity of the states between phases (shared NS, NP),
               t0: steady level flight at h0, x = 0, Q_B = Q_B0,
               climb:   h(t_f) = h_loiter,
               loiter:  t_f = 600 s, h(t) = h_loiter at every node (hold),
               descent: tf: steady level flight at h0, V(t_f) = V(0).

With the paper's 'current' ESC model the loiter's optimum chatters: part
throttle wastes the pack voltage the ESC does not pass on, so pulsing the
throttle while trading airspeed (pulse-and-glide) beats steady flight, and
without rate limits (the paper's formulation, ``Aircraft.without_rate_limits``,
``--no-rate-limits``) the throttle flips from node to node: a relaxed control,
which the chattering check flags.  That answer is built as the paper's: the
trapezoid, the loiter on 2 nfe intervals.

With the aircraft's rate limits (bwb6: |d nu/dt| <= 0.05 /s, |d alpha/dt| <= 5
deg/s, emodel/data/bwb6.toml [rate_limits]) the pulse is a cycle the
autopilot can fly: the throttle ramps at its limit between about 0.3 and the
cell-current limit (0.68 at 10 x 6), a period of about 20 s (measured: 19.4 s
on 240 Radau elements, 20 s on the loiter alone at 2.5 s elements with either
scheme).  Resolving it takes a scheme without the trapezoid's node-to-node mode
(a control enters each interval's defect only as the mean of its two nodes, so
an alternation of up to the rate limit x the interval costs nothing and the
trapezoid chatters within the limits: measured on 30, 60 and 120 loiter
intervals) and elements of a fraction of the period.  So this formulation is
built with Radau (ncp 3, L-stable) in every phase and the loiter on 8 nfe
elements (2.5 s at nfe 30: measured at 10 x 6 the loiter's largest
re-simulation error is 11 % on 5 s elements and 0.5-0.7 % on 2.5 s ones, the
objective 247.0285 and 247.0257 Wh); refinement (the default) resolves the
climb's and the descent's corners (at 10 x 6 from 903 to 1077 nodes in two
passes: 247.154 Wh, largest re-simulation error 0.092 %; the descent's angle of
attack cycles too, within its limit, along the speed limit).  ``scheme=``
overrides the choice.

``smoothing=`` (the weight, in Wh s, of the smoothing penalty on every control
of every phase, see Phase.smooth) is the other standard remedy; the result's
checks say whether the answer chatters or cycles within the rate limits.
"""
import emodel
from emodel.mission import Mission
from emodel.params import MaxRangeTable

LOITER_H = 300.0       # m, loiter altitude
LOITER_S = 600.0       # s, loiter time
# loiter elements per nfe: the paper's formulation (trapezoid) and the rate-limited one (Radau, elements of
# LOITER_S / (8 nfe) = 2.5 s at nfe 30 against the cycle's 20 s: see the module docstring)
LOITER_PER_NFE = {"paper": 2, "rate_limited": 8}
RATE_LIMITED_SCHEME = "radau"


def build(aircraft, *, NS=None, NP=None, dynamic=False, nfe=30, smoothing=None, scheme=None):
    limited = aircraft.rate_limits is not None
    scheme = scheme or (RATE_LIMITED_SCHEME if limited else None)   # None: the mission's default, the trapezoid
    task = aircraft.mission_table("max_range", MaxRangeTable)   # start state of the bwb6 tasks
    h0, Q0 = task.h0, task.initial_consumed

    mission = Mission(aircraft, name="loiter", NS=NS, NP=NP, dynamic=dynamic)
    climb = mission.add_phase("climb", nfe=nfe, scheme=scheme)
    loiter = mission.add_phase("loiter", nfe=LOITER_PER_NFE["rate_limited" if limited else "paper"] * nfe,
                               duration=LOITER_S, scheme=scheme)
    descent = mission.add_phase("descent", nfe=nfe, scheme=scheme)
    mission.start_steady_level(h=h0, Q_B=Q0)
    mission.constrain("top_of_climb", climb.end("h") == LOITER_H)
    loiter.hold("h")
    if smoothing:
        for phase in (climb, loiter, descent):
            for control in phase.control_names():   # nu and alpha (the duty cycle and the angle of attack)
                phase.smooth(control, weight=smoothing)
    mission.end_steady_level(h=h0)
    mission.minimize(climb.energy_Wh + loiter.energy_Wh + descent.energy_Wh, label="pack energy E")
    return mission


if __name__ == "__main__":
    result = build(emodel.load_aircraft("bwb6"), NS=10, NP=6).solve()
    print(result.report())
