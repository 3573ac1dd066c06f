"""The text reports of the studies, each made from the study's JSON (what ``--json`` prints), so that
the report and the JSON cannot say different things.

:func:`design_report` (``design``), :func:`cells_report` (``design --cells``), :func:`pareto_report`
(``pareto``), :func:`campaign_design_report` (``campaign``).
"""
from __future__ import annotations

import math

from emodel.studies.thermal import thermal_lines, without_lines

# the report's first line after Ctrl-C (design, campaign_design)
INTERRUPTED = ("INTERRUPTED (Ctrl-C): the search stopped before it finished: the integer design below is the best "
               "found so far, not shown to be the integer optimum")


def _design_value(v, width=12):
    return f"{v:{width}.6g}" if v is not None else " " * (width - 1) + "-"


def design_report(j, warnings=()):
    """The report of :func:`~emodel.studies.design.design` from its JSON; ``warnings``: the integer
    optimum's (``Result.warnings``)."""
    o = j["objective"]
    r, i, b, e = j["relaxed"], j["integer"], j["bound"], j["effort"]
    head = f"{o['sense']}imise {o['name']} [{o['units']}]"
    lines = [f"mission {j['mission']} on {j['aircraft']} (cell {j['cell']}, {j['esc_model']} ESC model): {head}",
             *([f"formulation: {j['formulation']}"] if j.get("formulation") else []), "",
             "|          | NS      | NP      | objective    | status |",
             "|----------|---------|---------|--------------|--------|"]
    if j.get("interrupted"):
        lines[1:1] = ["", f"{INTERRUPTED}; the relaxed one is the best relaxed solve so far"]
    if r["NS"] is not None:
        lines.append(f"| relaxed  | {r['NS']:7.3f} | {r['NP']:7.3f} | {_design_value(r['objective']['value'])} | {r['status']} |")
    else:
        lines.append(f"| relaxed  | -       | -       | -            | {r['status']} |")
    if i["NS"] is not None:
        lines.append(f"| integer  | {i['NS']:7d} | {i['NP']:7d} | {_design_value(i['objective']['value'])} | {i['status']} |")
    else:
        lines.append("| integer  | -       | -       | -            | " + ("none found before the interruption |"
                                                                     if j.get("interrupted") else
                                                                     "no feasible integer point |"))
    lines.append("")
    if r["start"]:
        lines.append(f"relaxed optimum: best of {r['starts_tried']} starts, reached from {r['start']}")
    if b["gap"] is not None:
        lines.append(f"gap: {100 * b['gap']:.3g} % between the relaxed and the integer optimum (the price of "
                     "integrality); not a certified bound: the trajectory NLP is nonconvex (local optima)")
    if j.get("thermal"):
        lines += thermal_lines(j["thermal"], o)
    m = j.get("mesh") or {}
    final = m.get("final")
    if final is not None:
        lines.append(final_mesh_text(final, m["search_intervals"]) + "; the relaxed optimum is on that mesh too")
    elif m.get("mode") == "fixed":
        lines.append(f"mesh: fixed ({m['search_intervals']} intervals, --mesh fixed): not refined, its checks say "
                     "whether it resolves the answer")
    lines.append(f"effort: {e['ipopt_runs']} IPOPT runs in {e['solves']} solves ({e['branch_and_bound_solves']} in "
                 f"branch and bound, {e['polish_solves']} of them in the integer polish"
                 + (f", {e['final_mesh_solves']} on the final mesh" if e.get("final_mesh_solves") else "")
                 + f") against {e['box_points']} points in the box"
                 + (f"; point solves {e['jobs']} side by side" if e["jobs"] > 1 else ""))
    lines += [f"warning (integer optimum): {w}" for w in warnings]
    return "\n".join(lines)


def _front_mesh_text(j) -> str:
    """The Pareto report's line on the front's designs solved again on refined meshes."""
    m = j["mesh"]
    searched = ", ".join(f"{n} {k}" for n, k in m["search_intervals"].items())
    intervals = ", ".join(f"{n} {min(p['refined'][n]['intervals'] for p in j['front'])}"
                          + (f"-{max(p['refined'][n]['intervals'] for p in j['front'])}"
                             if len({p['refined'][n]['intervals'] for p in j['front']}) > 1 else "")
                          for n in m["search_intervals"])
    unconverged = sum(1 for p in j["front"] for r in p["refined"].values() if not r["converged"])
    warned = sum(1 for p in j["front"] for r in p["refined"].values() if r["warnings"])
    dominated = [f"{p['cell']} {p['NS']} x {p['NP']}" for p in j["front"] if p.get("dominated_when_refined")]
    return (f"mesh: the front searched on the starting mesh (intervals: {searched}); each of its designs solved again "
            f"by each mission with its mesh refined ({intervals} intervals; "
            + ("every one converged" if not unconverged else f"{unconverged} NOT converged")
            + (f", {warned} with warnings from their checks" if warned else ", their checks pass") + "): "
            + (f"dominated on the refined values: {', '.join(dominated)}" if dominated else
               "no front design is dominated on the refined values"))


def campaign_mesh_line(m, design, *, searched="the design searched") -> str | None:
    """The report's line on a campaign's answer at its integer ``design`` ({'NS', 'NP'}) refined mission by
    mission (``m``: campaign_design.mesh_at_design's entry), or on why it was not; None with nothing to say."""
    if m.get("refined") and m.get("joint"):
        return (f"mesh: {searched} on the missions' starting meshes; at {design['NS']} x {design['NP']} the campaign "
                f"(its requirements couple its missions: one NLP) solved again with every mission's mesh refined, "
                f"{m['passes']} pass(es), {'converged' if m['converged'] else 'NOT converged: ' + m['reason']}: "
                f"objective {m['objective']:.6g}; " + ", ".join(
                    f"{n} " + (f"{r['objective']:.6g}" if r["objective"] is not None else r["status"])
                    + f" ({r['intervals']} intervals, "
                    + (f"{len(r['warnings'])} warning(s) below)" if r["warnings"] else "its checks pass)")
                    for n, r in m["missions"].items()))
    if m.get("refined"):
        return (f"mesh: {searched} on the missions' starting meshes; at {design['NS']} x {design['NP']} each mission "
                "solved again alone, with the requirements on it, its mesh refined: " + ", ".join(
                    f"{n} " + (f"{r['objective']:.6g}" if r["objective"] is not None else r["status"])
                    + f" ({r['intervals']} intervals, {'converged' if r['converged'] else 'NOT converged'}, "
                    + (f"{len(r['warnings'])} warning(s) below)" if r["warnings"] else "its checks pass)")
                    for n, r in m["missions"].items()))
    if m.get("mode") == "auto" and design is not None and m.get("reason") != "interrupted":
        return f"mesh: the design's answer is on the missions' starting meshes, not refined: {m['reason']}"
    return None


def final_mesh_text(final, search_intervals, *, searched="branch and bound searched", what="the integer optimum",
                    box="the box", checks="checks in its report") -> str:
    """The report's line on a search's choice refined and compared with its neighbours on its final mesh
    (``final``: :meth:`emodel.studies.design.FinalMesh.as_dict`)."""
    neighbours = ", ".join(f"{n['NS']} x {n['NP']}: " + (f"{n['objective']:.6g}" if n["objective"] is not None
                                                         else n["status"]) for n in final["neighbours"])
    moved = "".join(f"; moved from {p['NS']} x {p['NP']}" for p in final["moved_from"])
    return (f"mesh: {searched} on the starting mesh ({search_intervals} intervals, where {what} scored "
            f"{final['search_objective']:.6g}); {what} was refined to {final['intervals']} intervals "
            f"({'converged' if final['converged'] else 'NOT converged'}, {checks}) and compared there "
            f"with its neighbours: {neighbours or 'none in ' + box}{moved}")


def campaign_design_report(j, solution=None, warnings=()):
    """The report of :func:`~emodel.studies.campaign_design.campaign_design` from its JSON; ``solution``:
    the report of the campaign solved at its integer design, ``warnings`` its missions' checks (none
    when nothing was solved: no design, or Ctrl-C)."""
    name, o, i = j["campaign"], j["objective"], j["integer"]
    stage = j.get("interrupted_in")
    if solution is not None:
        report = solution
    elif not j["interrupted"]:
        report = f"campaign {name}: no feasible integer design in the box ({j['status']})"
    elif stage == "the references":
        report = (f"campaign {name}: interrupted while computing the references of its weighted objective (each "
                  f"mission's own integer optimum): found for {', '.join(j['references']) or 'none'}, not for "
                  f"{', '.join(j['references_pending'])}; the campaign's design was not searched")
    elif stage == "the solve at the design found":
        report = (f"campaign {name}: integer design {i['NS']} x {i['NP']}, {o['name']} = {i['objective']['value']:.6g} "
                  f"{o['units']}: the search finished; the solve there (trajectories, checks) was interrupted")
    elif i is not None:
        report = (f"campaign {name}: best integer design found so far {i['NS']} x {i['NP']}, {o['name']} = "
                  f"{i['objective']['value']:.6g} {o['units']} (nothing more is solved after Ctrl-C: no trajectory)")
    else:
        report = f"campaign {name}: no integer design found before the interruption"
    if j["interrupted"]:
        report = f"{INTERRUPTED}\n{report}" if stage in (None, "the search") else f"INTERRUPTED (Ctrl-C)\n{report}"
    line = campaign_mesh_line(j.get("mesh") or {}, i)
    if line:
        report += f"\n{line}"
    if j.get("thermal"):
        report += "".join(f"\n{line}" for line in thermal_lines(j["thermal"], o, "the integer design"))
    e = j["effort"]
    report += (f"\neffort: {e['ipopt_runs']} IPOPT runs in {e['solves']} solves "
               f"({e['branch_and_bound_solves']} in branch and bound"
               + (f"; {e['refined_solves']} refined solves at the design" if e.get("refined_solves") else "") + ")")
    report += "".join(f"\nwarning (integer design) {w}" for w in warnings)
    if j["references"]:
        report += "\nreferences (each mission's own integer optimum): " + ", ".join(
            f"{n} {r['value']:.6g} at {r['NS']} x {r['NP']}" for n, r in j["references"].items())
    return report


def _cell_value(value, width=10):
    return f"{value:{width}.6g}" if value is not None and not (isinstance(value, float) and math.isnan(value)) \
        else " " * (width - 1) + "-"


def cells_report(j):
    """The report of :func:`~emodel.studies.cells.design_cells` from its JSON."""
    o = j["objective"]
    lines = [f"{j['target']} on {j['aircraft']} ({j['esc_model']} ESC model): {o['sense']}imise {o['name']} "
             f"[{o['units']}] over the cell and NS x NP", ""]
    if j.get("interrupted_in") == "the references":
        return "\n".join(lines + [
            f"INTERRUPTED (Ctrl-C) while computing the references of the weighted objective (each mission's own "
            f"integer optimum, cell {j['references']['cell']}): found for "
            f"{', '.join(n for n in j['references'] if n != 'cell') or 'none'}, not for "
            f"{', '.join(j['references_pending'])}; not searched: {', '.join(j['interrupted'])}"])
    if j.get("interrupted"):
        lines += [_cells_interrupted(j), ""]
    stated = [f"{k} {v['value']:g} {v['units']}" for k, v in j["limits"].items() if v["value"] is not None]
    lines.append("pack limits: " + (", ".join(stated) if stated else "none stated (each cell in the aircraft's box)"))
    lines += ["", "| cell | box NS x NP | relaxed | relaxed NS, NP | integer NS x NP | objective | status | "
                  "NLP solves | IPOPT runs |",
              "|---|---|---|---|---|---|---|---|---|"]
    estimated = False
    for r in j["cells"]:
        box = f"{r['box']['NS'][0]}-{r['box']['NS'][1]} x {r['box']['NP'][0]}-{r['box']['NP'][1]}" if r["box"] else "-"
        rel = r["relaxed"]
        bound = _cell_value(rel["objective"]["value"]) if rel else "-"
        if rel and rel["kind"] == "estimate" and rel["objective"]["value"] is not None:
            bound, estimated = bound + " (est.)", True
        rel_design = f"{rel['NS']:.2f}, {rel['NP']:.2f}" if rel and rel["NS"] is not None else "-"
        integer = r["integer"]
        design = f"{integer['NS']} x {integer['NP']}" if integer else "-"
        value = _cell_value(integer["objective"]["value"]) if integer else "-"
        effort = r["effort"] or {"nlp_solves": 0, "ipopt_runs": 0}
        lines.append(f"| {r['cell']} | {box} | {bound} | {rel_design} | {design} | {value} | {r['status']} | "
                     f"{effort['nlp_solves']} | {effort['ipopt_runs']} |")
    lines.append("")
    starts = sorted({r["relaxed"]["estimate_starts"] for r in j["cells"] if r["relaxed"] and r["relaxed"]["kind"] ==
                     "estimate"})
    lines.append("relaxed: NS, NP continuous; after a cell's branch and bound the best of its relaxed estimate, its "
                 "integer optimum's trajectory with NS, NP freed and the integer optimum itself (never worse than "
                 "it, as design reports it)" + (f"; (est.): only the relaxed estimate, the best of "
                                                f"{'/'.join(map(str, starts))} starts" if estimated else "")
                 + "; not a bound: the trajectory NLP is nonconvex (local optima)")
    c = j["chosen"]
    if c is None:
        lines.append("no integer design was found before the interruption" if j.get("interrupted_in") else
                     "no cell has a feasible integer design within the limits")
        return "\n".join(lines)
    p = c["pack"]
    lines.append(f"chosen: {c['cell']}, NS = {c['NS']}, NP = {c['NP']}: {o['name']} = {c['objective']['value']:.6g} "
                 f"{o['units']} ({p['cells']} cells, {p['mass_kg']:.3g} kg, {p['voltage_full_V']:.3g} V at full charge)")
    if c["cell"] in j.get("searched_in_part", []):
        lines[-1] += "; the best found before the interruption, not shown to be this cell's integer optimum"
    if j["runner_up"]:
        r = j["runner_up"]
        if r["kind"] == "integer optimum":
            lines.append(f"runner-up: {r['cell']}, {r['NS']} x {r['NP']}: {r['objective']['value']:.6g} {o['units']} "
                         f"({r['kind']}), {r['behind_percent']:.3g} % behind")
        else:   # a pruned cell: its estimate is not a bound, so its distance says nothing certain
            lines.append(f"runner-up: {r['cell']} (pruned), relaxed estimate {r['objective']['value']:.6g} "
                         f"{o['units']} at {r['NS']:.2f} x {r['NP']:.2f}, {r['behind_percent']:.3g} % behind the "
                         "chosen design: an estimate, not a bound (its integer optimum was not computed; "
                         "--no-prune computes it)")
    binds = [row["limit"] for row in c["limits"] if row["binds"]]
    at = [row["limit"] for row in c["limits"] if row["at_limit"] and not row["binds"]]
    lines.append("binding limit: " + (", ".join(binds) if binds else "none (the relaxed optimum is inside every limit)")
                 + (f"; at the limit but not pressing on it: {', '.join(at)}" if at else ""))
    if j.get("thermal"):
        lines += thermal_lines(j["thermal"], o, "the chosen design")
        each = [r for r in j["cells"] if r.get("thermal")]
        if len(each) > 1:
            lines.append("the hottest cell of each cell's integer optimum: " + ", ".join(
                f"{r['cell']} {r['integer']['NS']} x {r['integer']['NP']} "
                + ("on the limit" if r["thermal"]["on_limit"] else f"{r['thermal']['T_cell_max'] - 273.15:.2f} C")
                for r in each))
    if j["pruning"]["pruned"]:
        lines.append(f"pruned without branch and bound: {', '.join(j['pruning']['pruned'])} ({j['pruning']['rule']})")
    e = j["effort"]
    final = (j.get("mesh") or {}).get("final")
    if final is not None:
        warned = final["warnings"]
        lines.append(f"chosen design on its final mesh: {final['cell']}, NS = {final['NS']}, NP = {final['NP']}: "
                     f"{o['name']} = {final['objective']:.6g} {o['units']}")
        lines.append(final_mesh_text(final, final["search_intervals"], searched="each cell's branch and bound searched",
                                     what="the chosen design", box="the cell's box",
                                     checks=f"{len(warned)} warning(s) below" if warned else "its checks pass")
                     + "; the cells were compared on the starting mesh")
        lines += [f"warning (chosen design, final mesh): {w}" for w in warned]
    elif (j.get("mesh") or {}).get("mode") == "auto" and "refined" not in j["mesh"]:   # a campaign's: its own lines
        lines.append("mesh: refining the chosen design did not end optimal "
                     f"({j['mesh'].get('status', 'interrupted')}): its values are the starting mesh's")
    lines.append(f"effort: {e['nlp_solves']} NLP solves, {e['ipopt_runs']} IPOPT runs over {len(j['cells'])} cells"
                 + (f"; {final['ipopt_runs']} more refining the chosen design" if final is not None else ""))
    where = "chosen design, starting mesh" if final is not None else "chosen design"
    lines += [f"warning ({where}): {w}" for w in c.get("warnings", [])]
    return "\n".join(lines)


def _cells_interrupted(j):
    """What a Ctrl-C left of a search over cells: which cells were searched in part, which not at all."""
    partial = j.get("searched_in_part", [])
    untouched = [name for name in j["interrupted"] if name not in partial]
    parts = [f"not searched: {', '.join(untouched)}"] if untouched else []
    if partial:
        parts.append(f"searched in part: {', '.join(partial)} (its branch and bound stopped; its best design so far "
                     "is kept)")
    when = " during the relaxed estimates, before any branch and bound" if j.get("interrupted_in") == \
        "the relaxed estimates" else ""
    return (f"INTERRUPTED (Ctrl-C){when}: {'; '.join(parts)}; the choice below is among the designs found, not over "
            "the catalogue asked for")


def _pareto_interrupted(j):
    """What a Ctrl-C left of a Pareto search: for each cell not finished, the levels it finished and the
    level it was in (whose best design so far is kept), or that it was not searched."""
    cells = {c["cell"]: c for c in j["cells"]}

    def state(name):
        cut = cells.get(name, {}).get("cut_level")
        if cut is None:
            return f"{name} (not searched)" if name in cells else name
        kept = (f"its best design so far, {cut['point']['NS']} x {cut['point']['NP']}, kept" if cut["point"]
                else "no design found in it yet")
        return f"{name} ({cut['levels_finished']} level(s) finished, the next one cut: {kept})"

    when = " during the ideal points, before any front" if j.get("interrupted_in") == "the ideal points" else ""
    return (f"INTERRUPTED (Ctrl-C){when}: not finished: {', '.join(map(state, j['interrupted']))}; the front "
            "below covers what was searched before (it may go on beyond it), and no mission's own optimum is known")


def _end_label(j, name):
    own = j.get("own_optima", {}).get(name)
    return f"best {name}" if own is None or own["on_front"] else f"best {name} of the designs both fly"


def pareto_report(j, max_levels):
    """The report of :func:`~emodel.studies.pareto.pareto_front` from its JSON (``max_levels``: where a
    cell's front is cut)."""
    a, b = j["missions"]
    t = j.get("thermal")
    lines = [f"Pareto front on {j['aircraft']} ({j['esc_model']} ESC model): {a['objective']['sense']} "
             f"{a['objective']['name']} ({a['name']}) against {b['objective']['sense']} {b['objective']['name']} "
             f"({b['name']}) over integer designs", "",
             f"| cell | NS x NP | {a['name']} [{a['objective']['units']}] | {b['name']} [{b['objective']['units']}] | end |"
             + (" hottest cell |" if t else ""),
             "|---|---|---|---|---|" + ("---|" if t else "")]
    refined = (j.get("mesh") or {}).get("front_refined")
    if refined:   # the refined values beside the search's
        lines[2] = lines[2].replace(" end |", f" {a['name']} refined | {b['name']} refined | end |", 1)
        lines[3] += "---|---|"
    if j.get("interrupted"):
        lines[2:2] = [_pareto_interrupted(j), ""]

    def refined_text(p, name):
        v = p["refined"][name]["objective"]["value"]
        return p["refined"][name]["status"] if v is None else f"{v:.6g}"

    for p in j["front"]:
        end = [n for n, e in j["ends"].items() if e is p]
        columns = (f" {refined_text(p, a['name'])} | {refined_text(p, b['name'])} |" if refined else "")
        lines.append(f"| {p['cell']} | {p['NS']} x {p['NP']} | {p['objectives'][a['name']]['value']:.6g} | "
                     f"{p['objectives'][b['name']]['value']:.6g} |{columns} {', '.join(_end_label(j, n) for n in end)} |"
                     + (f" {_hottest(p['thermal'])} |" if t else ""))
    lines.append("")
    if refined:
        lines.append(_front_mesh_text(j))
    if j.get("interrupted") and j["front"]:
        lines.append(f"{len(j['front'])} non-dominated design(s) found before the interruption; the ends are the "
                     "best found so far")
    elif len(j["front"]) == 1:
        lines.append("one design is best for both missions: there is no trade-off in this box")
    elif j["front"]:
        ea, eb = j["ends"][a["name"]], j["ends"][b["name"]]
        va = (ea["objectives"][a["name"]]["value"], eb["objectives"][a["name"]]["value"])
        vb = (eb["objectives"][b["name"]]["value"], ea["objectives"][b["name"]]["value"])
        lines.append(f"{len(j['front'])} non-dominated designs; between the ends {a['name']} gives up "
                     f"{100 * abs(va[0] - va[1]) / abs(va[0]):.3g} % and {b['name']} "
                     f"{100 * abs(vb[0] - vb[1]) / abs(vb[0]):.3g} %")
    if j["front"]:
        lines.append("a design is on the front only if both missions fly it: each end is that mission's best "
                     "such design")
    for p in j["front"]:
        if p.get("found_by"):
            lines.append(f"{p['cell']} {p['NS']} x {p['NP']} is on the front as {p['found_by']}: no front design "
                         "dominates it")
    for name, o in j.get("own_optima", {}).items():
        if o["on_front"]:
            continue
        other = next(m["name"] for m in j["missions"] if m["name"] != name)
        value = o["objectives"][name]
        flies = ("which " + other + " cannot fly" if o["objectives"][other]["value"] is None else
                 f"off the front ({other} {o['objectives'][other]['value']:.6g} there)")
        lines.append(f"best {name} alone: {o['cell']} {o['NS']} x {o['NP']}, {value['value']:.6g} {value['units']}, "
                     f"{flies}")
    for c in j["cells"]:
        if c["status"] == "pruned":
            lines.append(f"cell {c['cell']} pruned (a heuristic): its ideal point, a relaxed estimate and not a bound, "
                         "is dominated by the front; --no-prune searches it")
        elif c["status"] == "no design":
            lines.append(f"cell {c['cell']}: {c['message']}")
        elif c.get("truncated"):
            lines.append(f"cell {c['cell']}: front cut at {max_levels} levels")
        elif c.get("why_empty"):
            lines.append(f"cell {c['cell']}: no design both missions fly: {c['why_empty']}")
    if t:
        lines += _pareto_thermal(j, t)
    e = j["effort"]
    lines.append(f"effort: {e['nlp_solves']} NLP solves, {e['ipopt_runs']} IPOPT runs"
                 + (f" in the search; {e['refined_solves']} refined solves of the front's designs"
                    if e.get("refined_solves") else ""))
    return "\n".join(lines)


def _hottest(t):
    """A front design's hottest cell, in the table: on the limit (in which mission) or its temperature."""
    if t["on_limit"]:
        return "on the limit (" + ", ".join(n for n, m in t["missions"].items() if m["on_limit"]) + ")"
    return f"{t['T_cell_max'] - 273.15:.2f} C"


def _pareto_thermal(j, t):
    """The thermal lines of a Pareto report: where on the front the limit binds, each end against the
    front without the limit, and the designs only that front has."""
    binds = ", ".join(f"{p['cell']} {p['NS']} x {p['NP']} ({', '.join(p['missions'])})" for p in t["binds_at"])
    lines = [f"thermal limit {t['limit']['text']}: "
             + (f"binds at {len(t['binds_at'])} of the {len(j['front'])} front designs: {binds}" if t["binds_at"] else
                f"not reached at any front design (the hottest cell: {t['T_cell_max'] - 273.15:.2f} C)")]
    objectives = {m["name"]: m["objective"] for m in j["missions"]}
    for name, end in t["ends"].items():
        best = j["ends"][name]
        lines += without_lines(end, objectives[name], f"best {name} ({best['cell']} {best['NS']} x {best['NP']} with "
                                                      "the limit) without the thermal limit")
    if t["front_without"] is not None:
        only = t["only_without"]
        n = len(t["front_without"])
        lines.append(f"the front without the thermal limit (the same search, temperature not modelled; "
                     f"{t['ipopt_runs_without']} IPOPT runs more): {n} design{'s' if n != 1 else ''}"
                     + (", of which only there: " + ", ".join(f"{p['cell']} {p['NS']} x {p['NP']}" for p in only)
                        if only else ", on this front too" if n == 1 else ", each on this front too"))
    return lines
