"""Cells and campaigns on bwb6 (issue 11 s.4): which cell wins, the range-climb Pareto front, and how
a campaign ties its missions' blocks.  Prints the tables of docs/cells_and_campaigns.md, writes its
figures (docs/figures/cells_*.png, pareto_*.png) and the measured numbers
(docs/figures/cells_and_campaigns.json).

    python scripts/cells_and_campaigns.py                       # every part, nfe 60
    python scripts/cells_and_campaigns.py --part ties --nfe 30  # one part

Two design boxes are compared.  'box': bwb6's own NS 2..16 x NP 1..16 for
every cell (the same number of cells, so a 21700 pack is 45 % heavier).
'limits': the same pack limits for every cell, those of bwb6's largest
NCR18650B pack, 16 x 16 x 48.5 g = 12.4 kg and 16 x 4.20 V = 67.2 V at full
charge, so that each cell gets the box its mass and voltage allow.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pyomo.environ as pyo

import emodel
from emodel.mission.library import build_mission
from emodel.params import cell_catalogue
from emodel.solver.backends import BACKENDS, DEFAULT_BACKEND
from emodel.mission.campaign import Campaign
from emodel.mission.campaign_files import build_campaign
from emodel.studies.cells import design_cells
from emodel.studies.choice_plots import plot_cells, plot_front
from emodel.studies.design import solve_fixed
from emodel.studies.mission_sweep import mission_sweep
from emodel.studies.pack_limits import PackLimits
from emodel.studies.pareto import pareto_front
from emodel.studies.campaign_design import built_with, limited, set_references

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"
LIMITS = PackLimits(max_mass=12.4, max_voltage=67.2)
SETTINGS = {"box": PackLimits(), "limits": LIMITS}
PARTS = ("catalogue", "cells", "campaigns", "pareto", "pareto_check", "ties", "figures")
REPEATS = 3   # timing runs of the ties part (median)


def climb_time(aircraft, nfe):
    """Task (3)'s climb with the climb time alone as its objective (W1 = 0): the current-limited case."""
    ms = build_mission("climb", aircraft, nfe=nfe)
    ms.minimize(ms.last.tf, label="climb time t_f")
    return ms


def builders(nfe):
    return {"max_range": lambda a: build_mission("max_range", a, nfe=nfe),
            "climb": lambda a: build_mission("climb", a, nfe=nfe),
            "climb_time": lambda a: climb_time(a, nfe)}


# -- the catalogue ------------------------------------------------------------------------------
def part_catalogue(args, record):
    print("\n### The cells (emodel/data/cells.toml; curve points and resistances partly estimates)\n")
    print("| cell | form | mass g | Q_rated Ah | I_max A | I_max / Q_rated (C) | R_B mOhm | "
          "Wh/kg at 3.6 V | A/kg | cells in 12.4 kg |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for name, c in cell_catalogue().items():
        row = {"cell": name, "form": c.form_factor, "mass_g": 1e3 * c.mass, "Q_rated": c.Q_rated, "I_max": c.I_max,
               "C_rate": c.I_max / c.Q_rated, "R_mohm": 1e3 * c.R_internal, "Wh_per_kg": c.Q_rated * 3.6 / c.mass,
               "A_per_kg": c.I_max / c.mass, "cells_12kg": LIMITS.cell_count(c)}
        rows.append(row)
        print(f"| {name} | {c.form_factor} | {row['mass_g']:.1f} | {c.Q_rated:.2f} | {c.I_max:.1f} | "
              f"{row['C_rate']:.1f} | {row['R_mohm']:.0f} | {row['Wh_per_kg']:.0f} | {row['A_per_kg']:.0f} | "
              f"{row['cells_12kg']} |")
    record["catalogue"] = rows


# -- which cell wins -------------------------------------------------------------------------------
def _details(entry):
    """The chosen-cell design's summary: flight time, pack energy, peak cell current against I_max."""
    ms = entry.problem.ms
    result, _ = solve_fixed(ms, entry.bnb.point["NS"], entry.bnb.point["NP"])   # with the study's solver settings
    if not result.ok:
        return {}
    if hasattr(result, "missions"):   # a mission within pack limits is a one-mission campaign
        result = next(iter(result.missions.values()))
    s = result.summary
    peak = float(result.trajectory["I_B"].max())
    return {"t_f": s["t_f"], "E_Wh": s["E_Wh"], "peak_I_B": peak, "peak_over_I_max": peak / entry.cell.I_max}


def part_cells(args, record):
    out = record.setdefault("cells", {})
    cells = list(cell_catalogue())
    for mission, build in builders(args.nfe).items():
        for setting, limits in SETTINGS.items():
            t0 = time.perf_counter()
            full = design_cells(build, AC, cells, limits=limits, solver=args.backend, prune=False)
            full_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            pruned = design_cells(build, AC, cells, limits=limits, solver=args.backend, prune=True)
            pruned_s = time.perf_counter() - t0
            j = full["json"]
            details = {e.cell.name: _details(e) for e in full["entries"] if e.objective is not None}
            out[f"{mission}/{setting}"] = {"full": j, "pruned": pruned["json"], "details": details,
                                          "seconds": {"no_prune": full_s, "prune": pruned_s}}
            o = j["objective"]
            print(f"\n### {mission}, {setting} ({LIMITS.describe(AC.cell) if setting == 'limits' else 'NS 2-16 x NP 1-16'})"
                  f": {o['sense']} {o['name']} [{o['units']}]\n")
            print("| cell | NS x NP | objective | vs best | pack kg | t_f s | E Wh | peak I_B / I_max | "
                  "relaxed bound (before B&B) | bound shortfall |")
            print("|---|---|---|---|---|---|---|---|---|---|")
            best = j["chosen"]["objective"]["value"]
            for r in j["cells"]:
                if r["integer"] is None:
                    print(f"| {r['cell']} | - | - | - | - | - | - | - | - | {r['status']} |")
                    continue
                v = r["integer"]["objective"]["value"]
                d = details.get(r["cell"], {})
                before = r["relaxed"]["before_branch_and_bound"]
                shortfall = (o["sense"] == "max") * (v - before) + (o["sense"] == "min") * (before - v)
                print(f"| {r['cell']} | {r['integer']['NS']} x {r['integer']['NP']} | {v:.6g} | "
                      f"{100 * (v - best) / abs(best):+.1f} % | {r['integer']['pack']['mass_kg']:.2f} | "
                      f"{d.get('t_f', float('nan')):.1f} | {d.get('E_Wh', float('nan')):.1f} | "
                      f"{d.get('peak_over_I_max', float('nan')):.2f} | {before:.6g} | "
                      f"{100 * max(shortfall, 0) / abs(v):.2f} % |")
            p = pruned["json"]
            same = (p["chosen"]["cell"], p["chosen"]["NS"], p["chosen"]["NP"]) == (
                j["chosen"]["cell"], j["chosen"]["NS"], j["chosen"]["NP"])
            binds = [r["limit"] for r in j["chosen"]["limits"] if r["binds"]]
            print(f"\nchosen {j['chosen']['cell']} {j['chosen']['NS']} x {j['chosen']['NP']}; binding: "
                  f"{', '.join(binds) or 'none'}; with pruning: {p['effort']['nlp_solves']} NLP solves "
                  f"({pruned_s:.0f} s) against {j['effort']['nlp_solves']} ({full_s:.0f} s) without, pruned "
                  f"{', '.join(p['pruning']['pruned']) or 'none'}, same answer: {same}")


def part_campaigns(args, record):
    out = record.setdefault("campaigns", {})
    cells = list(cell_catalogue())
    for name in ("range_with_climb_and_reserve", "range_and_climb_weighted"):
        for setting, limits in SETTINGS.items():
            def build(a, name=name):
                return build_campaign(name, a, nfe=args.nfe)

            references = {}
            if name == "range_and_climb_weighted":
                # one set of references (bwb6's own cell's optima), so that losses compare across cells
                references, _ = set_references(limited(built_with(build, args.backend), AC, limits), limits=limits)

            def referenced(a, build=build, references=references):
                campaign = build(a)
                for mission, r in references.items():
                    campaign.set_reference(mission, r["value"])
                return campaign

            t0 = time.perf_counter()
            res = design_cells(referenced, AC, cells, limits=limits, solver=args.backend, prune=False)
            seconds = time.perf_counter() - t0
            j = res["json"]
            missions = {}
            for e in res["entries"]:
                if e.objective is None:
                    continue
                result, _ = solve_fixed(e.problem.ms, e.bnb.point["NS"], e.bnb.point["NP"])
                missions[e.cell.name] = result.as_dict()
            out[f"{name}/{setting}"] = {"json": j, "missions": missions, "references": references,
                                        "seconds": seconds}
            o = j["objective"]
            print(f"\n### campaign {name}, {setting}: {o['sense']} {o['name']} [{o['units']}]\n")
            print("| cell | NS x NP | campaign objective | range m | climb objective | climb t_f s |")
            print("|---|---|---|---|---|---|")
            for r in j["cells"]:
                m = missions.get(r["cell"])
                if m is None:
                    print(f"| {r['cell']} | - | - | - | - | {r['status']}: {r['message'][:60]} |")
                    continue
                climb = next(rr for rr in res["entries"] if rr.cell.name == r["cell"]).problem.ms.missions["climb"]
                print(f"| {r['cell']} | {r['integer']['NS']} x {r['integer']['NP']} | "
                      f"{r['integer']['objective']['value']:.6g} | {m['missions']['max_range']['value']:.6g} | "
                      f"{m['missions']['climb']['value']:.6g} | {pyo.value(climb.last.tf):.1f} |")
            if j["chosen"] is not None:
                print(f"\nchosen {j['chosen']['cell']} {j['chosen']['NS']} x {j['chosen']['NP']}; binding: "
                      f"{', '.join(r['limit'] for r in j['chosen']['limits'] if r['binds']) or 'none'}; "
                      f"{j['effort']['nlp_solves']} NLP solves, {seconds:.0f} s")


# -- the range-climb front -------------------------------------------------------------------------------
def _ends_summary(j):
    (a, b) = (m["name"] for m in j["missions"])
    ea, eb = j["ends"][a], j["ends"][b]
    ra, rb = ea["objectives"][a]["value"], eb["objectives"][b]["value"]
    # the losses of taking one end for both missions, relative to each mission's own best
    return {"range_end": f"{ea['NS']} x {ea['NP']}", "climb_end": f"{eb['NS']} x {eb['NP']}",
            "climb_loss_at_range_end": (ea["objectives"][b]["value"] - rb) / abs(rb),
            "range_loss_at_climb_end": (ra - eb["objectives"][a]["value"]) / abs(ra),
            "compromise": min(j["front"], key=lambda p: (ra - p["objectives"][a]["value"]) / abs(ra)
                              + (p["objectives"][b]["value"] - rb) / abs(rb))}


def part_pareto(args, record):
    out = record.setdefault("pareto", {})
    missions = ["max_range", "climb"]
    for key, cells, limits in (("bwb6 box", None, PackLimits()), ("bwb6 cell, 12.4 kg / 67.2 V", None, LIMITS),
                               ("every cell, 12.4 kg / 67.2 V", list(cell_catalogue()), LIMITS)):
        t0 = time.perf_counter()
        res = pareto_front(AC, missions, cells=cells, nfe=args.nfe, solver=args.backend, limits=limits)
        seconds = time.perf_counter() - t0
        j = res["json"]
        cloud = None
        if key == "bwb6 box":
            sweeps = {m: mission_sweep(m, AC, ns=range(2, 17), np_=range(1, 17), nfe=args.nfe, solver=args.backend,
                                       jobs=args.jobs, warm_start=False, progress=False).set_index(["NS", "NP"])
                      for m in missions}
            both = [k for k in sweeps[missions[0]].index if all(sweeps[m].loc[k, "status"] == "optimal" for m in missions)]
            cloud = [(sweeps[missions[0]].loc[k, "objective"], sweeps[missions[1]].loc[k, "objective"]) for k in both]
        ends = _ends_summary(j)
        out[key] = {"json": j, "ends": ends, "seconds": seconds, "cloud": cloud}
        print(f"\n### Pareto front, {key}: {len(j['front'])} non-dominated designs, "
              f"{j['effort']['nlp_solves']} NLP solves, {seconds:.0f} s\n")
        print("| cell | NS x NP | range m | climb W1 DoD + W2 t_f |")
        print("|---|---|---|---|")
        for p in j["front"]:
            print(f"| {p['cell']} | {p['NS']} x {p['NP']} | {p['objectives']['max_range']['value']:.6g} | "
                  f"{p['objectives']['climb']['value']:.6g} |")
        c = ends["compromise"]
        print(f"\nrange end {ends['range_end']}: the climb loses {100 * ends['climb_loss_at_range_end']:.2f} %; "
              f"climb end {ends['climb_end']}: the range loses {100 * ends['range_loss_at_climb_end']:.2f} %; "
              f"least summed loss at {c['cell']} {c['NS']} x {c['NP']}")
        for name, own in j.get("own_optima", {}).items():
            if not own["on_front"]:
                other = [o for o in own["objectives"] if o != name][0]
                flies = "cannot be flown by " + other if own["objectives"][other]["value"] is None else "dominated"
                print(f"{name} alone: {own['cell']} {own['NS']} x {own['NP']}, "
                      f"{own['objectives'][name]['value']:.6g}, off the front ({flies})")


def part_pareto_check(args, record):
    """The bwb6-cell front under the pack limits against a sweep of the band of designs along the mass
    limit (NS 6..12, the 9 largest NP each allows): the front's points in that band must be the band's
    non-dominated designs (the band is not the whole box, so this checks the front where it lies)."""
    from emodel.studies.pareto import non_dominated

    front = record.get("pareto", {}).get("bwb6 cell, 12.4 kg / 67.2 V")
    if front is None:
        print("run the part 'pareto' first")
        return
    ac = LIMITS.aircraft(AC)
    cells = LIMITS.cell_count(AC.cell)
    band = {NS: range(max(1, cells // NS - 8), cells // NS + 1) for NS in range(6, 13)}
    values = {}
    for m in ("max_range", "climb"):
        for NS, nps in band.items():
            df = mission_sweep(m, ac, ns=[NS], np_=nps, nfe=args.nfe, solver=args.backend, jobs=args.jobs,
                               warm_start=False, progress=False)
            for r in df.itertuples():
                values.setdefault((int(r.NS), int(r.NP)), {})[m] = r.objective if r.status == "optimal" else None
    both = [(k, v["max_range"], v["climb"]) for k, v in values.items() if None not in (v["max_range"], v["climb"])]
    nd = {p[0] for p in non_dominated(both, ["max", "min"], key=lambda p: (p[1], p[2]))}
    on_front = {(p["NS"], p["NP"]) for p in front["json"]["front"]}
    inside = {k for k in on_front if k in values}
    print(f"\n### Front check: band of {len(values)} designs along the mass limit, {len(both)} feasible for both\n")
    print(f"front points in the band: {len(inside)} of {len(on_front)}; the band's non-dominated designs: {len(nd)}; "
          f"equal: {inside == nd}; on the front only: {sorted(inside - nd)}; in the band's set only: "
          f"{sorted(nd - inside)}")
    record["pareto_check"] = {"band": {str(k): list(v) for k, v in band.items()}, "non_dominated": sorted(nd),
                              "front_in_band": sorted(inside), "equal": inside == nd}


# -- ties against holding every block --------------------------------------------------------------------
def part_ties(args, record):
    """Fixed-design solves of a max_range + climb campaign three ways, on the same designs in one run."""
    designs = [(NS, NP) for NS in (8, 10, 12, 14) for NP in (8, 12, 16)]
    campaign = Campaign(AC, name="ties")
    for m in ("max_range", "climb"):
        campaign.add(m, nfe=args.nfe)
    campaign.weighted({"max_range": 1.0, "climb": 1.0}, reference={"max_range": 14000.0, "climb": 0.18})

    def joint_ties(NS, NP):
        campaign.fix_topology(NS=NS, NP=NP)
        return campaign.solve(backend=args.backend, decompose=False, screen=False)

    def joint_held(NS, NP):
        campaign.fix_topology(NS=NS, NP=NP)
        for ms in campaign.missions.values():
            ms.fix_topology(NS=NS, NP=NP)
        return campaign.solve(backend=args.backend, decompose=False, screen=False)

    def decomposed(NS, NP):
        campaign.fix_topology(NS=NS, NP=NP)
        return campaign.solve(backend=args.backend, decompose=True, screen=False)

    def ties_off():
        campaign.model.ties.deactivate()   # one structure for the whole loop: one translation

    def ties_on():
        campaign.model.ties.activate()
        for ms in campaign.missions.values():
            ms.free_topology()

    rows = {}
    for label, fn, setup, teardown in (
            ("joint NLP, blocks tied to the shared NS, NP", joint_ties, None, None),
            ("joint NLP, every block held at NS, NP (ties off)", joint_held, ties_off, ties_on),
            ("each mission's own NLP (decomposed)", decomposed, None, None)):
        if setup:
            setup()
        fn(*designs[0])   # translation outside the timing
        totals = []
        for _ in range(REPEATS):
            t0, values, runs = time.perf_counter(), [], 0
            for d in designs:
                r = fn(*d)
                runs += r.ipopt_runs
                values.append([r.summary["missions"][m]["value"] if r.ok else np.nan for m in campaign.missions])
            totals.append(time.perf_counter() - t0)
        if teardown:
            teardown()
        rows[label] = {"seconds": float(np.median(totals)), "ipopt_runs": runs, "values": values}
    print(f"\n### Fixed-design campaign solves, {len(designs)} designs (max_range + climb, nfe {args.nfe}, "
          f"{args.backend}; median of {REPEATS} runs)\n")
    print("| how | total s | per design s | IPOPT runs | time / decomposed | designs where a mission's objective "
          "differs from its own solve by > 1e-6 | largest difference |")
    print("|---|---|---|---|---|---|---|")
    alone = rows["each mission's own NLP (decomposed)"]
    own = np.array(alone["values"])
    for label, r in rows.items():
        rel = np.abs(np.array(r["values"]) - own) / np.maximum(np.abs(own), 1e-12)
        r["differs"] = int((np.nanmax(rel, axis=1) > 1e-6).sum())
        r["largest_difference"] = float(np.nanmax(rel))
        print(f"| {label} | {r['seconds']:.2f} | {r['seconds'] / len(designs):.3f} | {r['ipopt_runs']} | "
              f"{r['seconds'] / alone['seconds']:.2f} | {r['differs']} of "
              f"{len(designs)} | {r['largest_difference']:.1e} |")
    campaign.free_topology()
    t0 = time.perf_counter()
    relaxed = campaign.solve(backend=args.backend)
    print(f"\nrelaxed campaign (NS, NP free, joint NLP): {time.perf_counter() - t0:.2f} s, {relaxed.status}, "
          f"NS = {relaxed.summary['NS']:.3f}, NP = {relaxed.summary['NP']:.3f}")
    record["ties"] = {"designs": designs, "rows": rows}


def part_figures(args, record):
    """Every figure, from the measured record (so a figure can be redrawn without solving again)."""
    for mission in ("max_range", "climb_time"):
        key = f"{mission}/limits"
        if key in record.get("cells", {}):
            plot_cells(record["cells"][key]["full"], FIGURES / f"cells_{mission}.png",
                       title=f"{mission}: best design of each cell within 12.4 kg and 67.2 V (bwb6)")
    key = "range_with_climb_and_reserve/limits"
    if key in record.get("campaigns", {}):
        plot_cells(record["campaigns"][key]["json"], FIGURES / "cells_campaign.png",
                   title="range with a 120 s climb and a 10 km reserve: best design of each cell (12.4 kg, 67.2 V)")
    names = {"bwb6 box": "pareto_range_climb.png", "bwb6 cell, 12.4 kg / 67.2 V": "pareto_range_climb_limits.png",
             "every cell, 12.4 kg / 67.2 V": "pareto_range_climb_cells.png"}
    for key, front in record.get("pareto", {}).items():
        plot_front(front["json"], FIGURES / names[key], cloud=front.get("cloud"),
                   title=f"range against climb over integer designs: {key}")


AC = emodel.load_aircraft("bwb6")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--part", choices=(*PARTS, "all"), default="all")
    ap.add_argument("--nfe", type=int, default=60)
    ap.add_argument("--backend", default=DEFAULT_BACKEND, choices=tuple(BACKENDS))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(FIGURES / "cells_and_campaigns.json"))
    args = ap.parse_args()
    path = Path(args.out)
    record = json.loads(path.read_text()) if path.exists() else {}
    record["settings"] = {"nfe": args.nfe, "backend": args.backend, "limits": LIMITS.as_dict()}
    for part in PARTS if args.part == "all" else (args.part,):
        t0 = time.perf_counter()
        globals()[f"part_{part}"](args, record)
        print(f"\n(part {part}: {time.perf_counter() - t0:.0f} s)", flush=True)
        path.write_text(json.dumps(record, indent=1, default=float))


if __name__ == "__main__":
    main()
