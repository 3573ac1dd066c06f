"""What the cells' temperature limit does to a design (docs/MODEL.md s.12, beyond the paper).

Every study over designs (``design``, ``design --cells``, ``campaign``, ``pareto``) that is handed an
aircraft which models the cells' temperature runs itself a second time on the same aircraft with the
temperature not modelled (``Aircraft.with_thermal(False)``), and its answer gains a ``thermal`` entry:

- :func:`temperature`: a solved design's hottest cell against the limit (a mission's Result, or a
  campaign's, mission by mission), and whether it is on the limit (the limit shapes the trajectory);
- :func:`thermal_design`: that, and the design the same study chose without the limit, with the
  objective's change (and, for a campaign, each mission's own objective at the two designs);
- :func:`thermal_lines`: its lines in the study's report (:func:`without_lines` the comparison's).

``pareto`` applies :func:`temperature` to every design of its front and compares the fronts
(``emodel.studies.pareto``).
"""
from __future__ import annotations

import numpy as np

__all__ = ["thermal_design", "thermal_lines", "temperature", "study_without", "celsius", "ON_LIMIT_K", "COMPARED",
           "INTERRUPTED", "without_lines"]

# K: T_cell this close to its limit is on it.  IPOPT (tol 1e-8) ends a variable held by its bound
# within about 1e-6 K of it; 1e-3 K also takes a bound met only to the solver's tolerance.
ON_LIMIT_K = 1e-3
COMPARED = "the same study with the cells' temperature not modelled (Aircraft.with_thermal(False))"
INTERRUPTED = "the study without it was interrupted (Ctrl-C)"   # why nothing was compared


def _temperature_limit(result):
    for phase in result.mission.phases:
        for limit in phase.vehicle.path_limits():
            if limit.quantity == "T_cell" and limit.side == "upper":
                return limit
    return None


def celsius(T) -> str:
    """A temperature in K as the reports print it: '333.15 K = 60.00 C'."""
    return f"{T:.2f} K = {T - 273.15:.2f} C"


def temperature(result) -> dict:
    """The hottest cell of a solved design against its limit: ``limit`` ({text, value, units}),
    ``T_cell_max`` (K, the largest T_cell of the trajectory), ``on_limit`` (within ON_LIMIT_K of it
    somewhere) and ``nodes_on_limit``.  ``result``: a mission's Result, a CampaignResult or a dict
    {mission: Result} (the missions flown at one design); of several missions ``missions`` holds the
    same for each (the whole: the hottest of them).  A result that is missing or not optimal gives
    ``limit`` None."""
    out = {"limit": None, "T_cell_max": None, "on_limit": False, "nodes_on_limit": 0}
    if result is None or (not isinstance(result, dict) and not result.ok):
        return out
    parts = result if isinstance(result, dict) else getattr(result, "missions", None)
    if parts is not None:
        each = {name: temperature(r) for name, r in parts.items()}
        if not each or any(e["limit"] is None for e in each.values()):
            return out
        out.update(limit=next(iter(each.values()))["limit"],
                   T_cell_max=max(e["T_cell_max"] for e in each.values()),
                   on_limit=any(e["on_limit"] for e in each.values()),
                   nodes_on_limit=sum(e["nodes_on_limit"] for e in each.values()),
                   missions={name: {k: e[k] for k in ("T_cell_max", "on_limit", "nodes_on_limit")}
                             for name, e in each.items()})
        return out
    limit = _temperature_limit(result)
    T = np.asarray(result.trajectory["T_cell"], dtype=float)
    on = T >= limit.value - ON_LIMIT_K
    out.update(limit={"text": f"{limit.label} <= {limit.value:.2f} K ({limit.value - 273.15:.4g} C)",
                      "value": limit.value, "units": limit.units},
               T_cell_max=float(T.max()), on_limit=bool(on.any()), nodes_on_limit=int(on.sum()))
    return out


def study_without(run, aircraft):
    """The same study on ``aircraft`` with the temperature not modelled: ``run(that aircraft)`` (a study's
    answer, {'json', 'report', ...}), or None when Ctrl-C stopped it (then nothing is compared)."""
    try:
        out = run(aircraft.with_thermal(False))
    except KeyboardInterrupt:
        return None
    j = out["json"]
    return None if j.get("interrupted") or j.get("interrupted_in") else out


def _design(entry) -> tuple:
    return tuple(entry.get(k) for k in ("cell", "NS", "NP"))


def thermal_design(result, here, without, missing=INTERRUPTED, ipopt_runs=None) -> dict:
    """The thermal part of a study's JSON: :func:`temperature` of ``result`` (the chosen design's
    Result or CampaignResult) and ``without``, the design the same study chose on the aircraft with the
    temperature not modelled.  ``here`` and ``without`` are design entries as the studies' JSON write
    them: NS, NP, ``objective`` ({value, ...}), and where the study has them ``cell`` (a choice of
    cell), ``status``, ``missions`` ({name: {value, ...}}, a campaign's own objectives) and
    ``references`` ({name: value}, a weighted campaign's, which each study computes for itself).
    ``without`` None: not compared, for the reason ``missing``.  ``ipopt_runs``: what the study
    without the limit cost (the price of the comparison, in the report)."""
    out = {**temperature(result), "compared": COMPARED, "without": None, "changed": None,
           "objective": here["objective"]["value"], "objective_change_percent": None}
    if without is None:
        out["not_compared"] = missing
        return out
    out["ipopt_runs_without"] = ipopt_runs
    before = without["objective"]["value"]
    out["without"] = {**({"cell": without["cell"]} if "cell" in without else {}), "NS": without["NS"],
                      "NP": without["NP"], "objective": before, "status": without.get("status")}
    out["changed"] = _design(without) != _design(here)
    out["objective_change_percent"] = _percent(out["objective"], before)
    if here.get("missions") and without.get("missions"):
        out["missions_change"] = {name: {"with": v["value"], "without": without["missions"][name]["value"],
                                         "change_percent": _percent(v["value"], without["missions"][name]["value"])}
                                  for name, v in here["missions"].items() if name in without["missions"]}
    if here.get("references") and without.get("references"):
        out["references"] = {"with": here["references"], "without": without["references"]}
    return out


def _percent(here, before):
    return 100.0 * (here - before) / abs(before) if here is not None and before else None


def _reached(t, design):
    """The line that says whether the limit binds at ``design`` (the study's name for it)."""
    if t["limit"] is None:
        return f"thermal limit: not looked at ({design} has no solved trajectory)"
    where = ""
    if t.get("missions") and len(t["missions"]) > 1:
        hot = [name for name, m in t["missions"].items() if m["on_limit"]]
        where = f" in {', '.join(hot)}" if t["on_limit"] else \
            f" in {max(t['missions'], key=lambda n: t['missions'][n]['T_cell_max'])}"
    if t["on_limit"]:
        nodes = t["nodes_on_limit"]
        return (f"thermal limit binds: {t['limit']['text']}, {design}'s cells reach it ({celsius(t['T_cell_max'])} "
                f"at {nodes} node{'s' if nodes != 1 else ''}{where})")
    return f"thermal limit: {t['limit']['text']}, not reached (the hottest cell: {celsius(t['T_cell_max'])}{where})"


def thermal_lines(t, objective, design="the integer optimum") -> list[str]:
    """The report's lines of :func:`thermal_design`'s JSON ``t`` (``objective``: the study's objective
    entry; ``design``: what the study calls the design it chose)."""
    return [_reached(t, design), *without_lines(t, objective)]


def without_lines(t, objective, label="without the thermal limit") -> list[str]:
    """The lines of ``t`` (:func:`thermal_design`'s) on the design chosen without the limit (``label``:
    how the line begins)."""
    w = t["without"]
    if w is None:
        return [f"{label}: not compared ({t['not_compared']})"]
    if w["NS"] is None:
        return [f"{label}: no integer design ({w['status']})"]
    change = ""
    if t["objective_change_percent"] is not None:
        change = f"; with the limit {t['objective']:.6g} ({t['objective_change_percent']:+.3g} %"
        better = t["objective"] > w["objective"] if objective["sense"] == "max" else t["objective"] < w["objective"]
        if better and not t.get("references"):   # a weighted objective's references say why (below)
            change += (": better, as the two models differ by more than the limit: with the temperature R_B is "
                       "R_B(T), below its 25 C value in a warm cell")
        change += ")"
    cell = f"{w['cell']}, " if w.get("cell") else ""
    lines = [f"{label} (temperature not modelled): {cell}NS = {w['NS']}, NP = {w['NP']}, "
             f"{objective['name']} = {w['objective']:.6g} {objective['units']}"
             + (" (the same pack)" if not t["changed"] else "") + change]
    if t.get("ipopt_runs_without") is not None:
        lines[-1] += f" (that study: {t['ipopt_runs_without']} IPOPT runs more)"
    if t.get("missions_change"):
        lines.append("each mission's own objective, with the limit against without it: " + ", ".join(
            f"{name} {m['with']:.6g} against {m['without']:.6g}"
            + (f" ({m['change_percent']:+.3g} %)" if m["change_percent"] is not None else "")
            for name, m in t["missions_change"].items()))
    if t.get("references"):
        r = t["references"]
        lines.append("the weighted objectives are normalised by each study's own references (each mission's own "
                     "integer optimum): with the limit " + ", ".join(f"{n} {v:.6g}" for n, v in r["with"].items())
                     + "; without it " + ", ".join(f"{n} {v:.6g}" for n, v in r["without"].items()))
    return lines
