"""Reproduce the seed paper's figures and findings on the bwb6 test bed (issue 5, s.5;
MODEL.md s.9-11), under both ESC models.

    python scripts/reproduce_paper.py [--out out/paper] [--jobs 2] [--nfe 60] [--quick]

Writes to --out:
  fig10_steady_range_<esc>.png        steady-state range over NS x NP (emodel.cruise_optimum)
  fig12_<task>_<esc>.png              optimal trajectories of tasks 1-3 for a few topologies
  fig13_range_<esc>.png               task 1: range x(t_f)
  fig14_remaining_capacity_<esc>.png  task 2: capacity left per cell, Q_max - Q_B(t_f)
  fig15_climb_time_<esc>.png          task 3: climb time t_f (star: optimum of W1 DoD + W2 t_f)
  open_<study>_<esc>.png              the open findings (energy objectives, initial capacity)
  sweep_<mission>_<esc>_<grid>.csv    every sweep (resumed if present: delete to recompute)
  optima.md                           integer grid optima, design() results, findings numbers
Everything except the design() runs (default ESC, cached in design_<task>.json) is done for
both ESC models.  --quick: NS 2..16 step 2 x NP 1..16 step 3 at nfe = 30 (a smoke run).
"""

import argparse
import json
import math
import sys
import time
import re
from pathlib import Path

import numpy as np
import pandas as pd

import emodel
from emodel.mission.plots import plot_trajectories
from emodel.mission.library import build_mission
from emodel.studies.design import design
from emodel.studies.findings import argbest_per_np, elasticity, feasible, grid_optimum, steady_range_surface, voltage_boundary  # noqa: F401
from emodel.studies.mission_sweep import mission_sweep
from emodel.studies.plots import plot_surface

HERE = Path(__file__).resolve().parent

AIRCRAFT = "bwb6"
ESC_MODELS = ("current", "power")
PAPER_TASKS = ("max_range", "min_capacity", "climb")
TRAJECTORY_TOPOLOGIES = ((8, 8), (10, 6), (12, 16))
# Missions of the open findings, written like missions/*.py (a file path is a mission name).
CLIMB_ENERGY = str(HERE / "paper_missions" / "climb_energy.py")
CRUISE_ENERGY = str(HERE / "paper_missions" / "cruise_energy.py")
# Initial consumed capacity (Ah per cell) for finding (c); the bwb6 file has 0.335 (10 %).
INITIAL_CONSUMED = (0.0, 0.335, 1.675)
# The coarse grid of --quick, also the grid of finding (c) (12 sweeps of climbs are slow).
COARSE_NS, COARSE_NP = range(2, 17, 2), range(1, 17, 3)


# -- the run -------------------------------------------------------------------------------
class Run:
    def __init__(self, args):
        self.out, self.jobs, self.nfe = args.out, args.jobs, (30 if args.quick else args.nfe)
        self.quick = args.quick
        self.ns = COARSE_NS if args.quick else range(2, 17)
        self.np_ = COARSE_NP if args.quick else range(1, 17)
        self.grid = f"nfe{self.nfe}" + ("_coarse" if args.quick else "")
        self.ac = emodel.load_aircraft(AIRCRAFT).without_rate_limits()   # the paper's formulation (MODEL.md s.6)
        self.lines = []   # optima.md
        self.out.mkdir(parents=True, exist_ok=True)

    def log(self, text=""):
        print(text, flush=True)
        self.lines.append(text)

    def sweep(self, mission, esc, aircraft=None, tag=None, coarse=False):
        stem = Path(mission).stem
        ns, np_ = (COARSE_NS, COARSE_NP) if coarse else (self.ns, self.np_)
        grid = f"nfe{self.nfe}_coarse" if coarse else self.grid
        path = self.out / f"sweep_{stem}_{esc}_{tag or 'bwb6'}_{grid}.csv"
        start = time.perf_counter()
        aircraft = self.ac if aircraft is None else aircraft
        df = mission_sweep(mission, aircraft, ns=ns, np_=np_, nfe=self.nfe, esc_model=esc,
                           jobs=self.jobs, out=path, progress=False)
        df = df.sort_values(["NS", "NP"]).reset_index(drop=True)
        print(f"  sweep {stem:14s} {esc:8s} {tag or '':10s} {len(df)} points, "
              f"{(df.status == 'optimal').sum()} optimal, {time.perf_counter() - start:6.1f} s -> {path.name}",
              flush=True)
        return df

    # Fig. 10
    def steady(self, esc):
        df = steady_range_surface(self.ac.with_esc_model(esc), ns=self.ns, np_=self.np_,
                                  path=self.out / f"fig10_steady_range_{esc}.png")
        df.to_csv(self.out / f"steady_range_{esc}_{self.grid}.csv", index=False)
        return df

    # Fig. 12
    def trajectories(self, task, esc):
        results, labels = [], []
        for NS, NP in TRAJECTORY_TOPOLOGIES:
            result = build_mission(task, self.ac, NS=NS, NP=NP, nfe=self.nfe, esc_model=esc).solve()
            s = result.summary
            if not result.ok:
                print(f"  fig12 {task} {esc} NS={NS} NP={NP}: {result.status}")
                continue
            results.append(result)
            labels.append(f"NS={NS}, NP={NP}: x_f = {s['x_f'] / 1000:.2f} km, t_f = {s['t_f']:.0f} s, "
                          f"Q_B {s['Q_B_0']:.3f} -> {s['Q_B_f']:.3f} Ah")
        fig = plot_trajectories(results, labels=labels,
                                title=f"{AIRCRAFT}, task {task!r}, ESC model '{esc}': optimal trajectories "
                                      f"(nfe = {self.nfe})")
        top = fig.axes[0]
        top.get_legend().remove()   # it covers the airspeed curves: put it under the panels
        fig.legend(*top.get_legend_handles_labels(), loc="outside lower center", ncol=1, fontsize=9,
                   frameon=False)
        fig.savefig(self.out / f"fig12_{task}_{esc}.png", dpi=90)

    # Fig. 13-15
    def surfaces(self, sweeps, esc):
        Q_max = self.ac.cell.Q_max
        task1, task2, task3 = (sweeps[t].copy() for t in PAPER_TASKS)
        task1["x_km"] = task1["x_f [m]"] / 1000.0
        plot_surface(task1, z="x_km", optimum="max", zlabel="range $x(t_f)$ [km]",
                     title=f"Fig. 13 analogue: task 1 (max range, 10 % of the capacity left), ESC '{esc}'",
                     path=self.out / f"fig13_range_{esc}.png")
        task2["remaining"] = Q_max - task2["Q_B_f [Ah]"]
        plot_surface(task2, z="remaining", optimum="max",
                     zlabel="capacity left $Q_{max} - Q_B(t_f)$ [Ah/cell]",
                     title=f"Fig. 14 analogue: task 2 (10 km with the least capacity), ESC '{esc}'",
                     path=self.out / f"fig14_remaining_capacity_{esc}.png")
        best = grid_optimum(task3, sense="min")
        plot_surface(task3, z="t_f [s]", optimum=None if best is None else (best.NS, best.NP),
                     zlabel="climb time $t_f$ [s]",
                     title=f"Fig. 15 analogue: task 3 (climb 500 m), ESC '{esc}'; star: optimum of "
                           f"W1 DoD + W2 $t_f$",
                     path=self.out / f"fig15_climb_time_{esc}.png")

    def aircraft_with_initial_consumed(self, Q0):
        """A TOML copy of bwb6 with every mission's initial_consumed = Q0 (sweep workers
        load the aircraft by path)."""
        text = (Path(emodel.__file__).parent / "data" / f"{AIRCRAFT}.toml").read_text()
        text = re.sub(r"(?ms)^\[rate_limits\].*?(?=^\[)", "", text)   # the paper's formulation: no rate limits
        path = self.out / f"{AIRCRAFT}_Q0_{Q0:g}.toml"
        path.write_text(re.sub(r"(?m)^initial_consumed\s*=\s*[-+0-9.eE]+", f"initial_consumed = {Q0!r}", text))
        assert emodel.load_aircraft(path).missions["max_range"]["initial_consumed"] == Q0
        assert emodel.load_aircraft(path).rate_limits is None
        return str(path)


def optimum_row(df, column, sense):
    row = grid_optimum(df, column, sense)
    if row is None:
        return "no feasible point", None
    return f"NS = {int(row.NS):2d}, NP = {int(row.NP):2d} ({int(row.NS * row.NP):3d} cells)", row


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=Path("out/paper"), type=Path)
    parser.add_argument("--jobs", default=2, type=int)
    parser.add_argument("--nfe", default=60, type=int)
    parser.add_argument("--quick", action="store_true", help="coarse grid at nfe = 30")
    parser.add_argument("--skip-design", action="store_true", help="no design() runs")
    args = parser.parse_args()
    run = Run(args)
    ac = run.ac
    t0 = time.perf_counter()
    run.log(f"# Paper reproduction on {AIRCRAFT} (grid NS {list(run.ns)[0]}..{list(run.ns)[-1]} "
            f"x NP {list(run.np_)[0]}..{list(run.np_)[-1]}, nfe = {run.nfe})")
    task_h0 = ac.missions["max_range"]["h0"]
    task_Q0 = ac.missions["max_range"]["initial_consumed"]

    sweeps, steady = {}, {}
    for esc in ESC_MODELS:
        print(f"ESC model {esc}")
        steady[esc] = run.steady(esc)
        for task in PAPER_TASKS:
            run.trajectories(task, esc)
            sweeps[task, esc] = run.sweep(task, esc)
        run.surfaces({t: sweeps[t, esc] for t in PAPER_TASKS}, esc)
        for mission in (CLIMB_ENERGY, CRUISE_ENERGY):
            sweeps[Path(mission).stem, esc] = run.sweep(mission, esc)

    # -- integer grid optima --------------------------------------------------------------
    run.log("\n## Integer grid optima (from the sweeps)\n")
    run.log("| task | quantity | ESC | optimum | value | t_f [s] | Q_B(t_f) [Ah] | E [Wh] |")
    run.log("|---|---|---|---|---|---|---|---|")
    rows = [("Fig. 10 steady range", "range [km]", "max", steady, "objective"),
            ("1 max_range", "x(t_f) [km]", "max", {e: sweeps["max_range", e] for e in ESC_MODELS}, "x_f [m]"),
            ("2 min_capacity", "Q_B(t_f) [Ah]", "min", {e: sweeps["min_capacity", e] for e in ESC_MODELS},
             "Q_B_f [Ah]"),
            ("3 climb", "W1 DoD + W2 t_f", "min", {e: sweeps["climb", e] for e in ESC_MODELS}, "objective"),
            ("climb_energy", "E [Wh]", "min", {e: sweeps["climb_energy", e] for e in ESC_MODELS}, "E_Wh [Wh]"),
            ("cruise_energy", "E [Wh]", "min", {e: sweeps["cruise_energy", e] for e in ESC_MODELS}, "E_Wh [Wh]")]
    for name, quantity, sense, by_esc, column in rows:
        for esc in ESC_MODELS:
            text, row = optimum_row(by_esc[esc], column, sense)
            if row is None:
                run.log(f"| {name} | {quantity} | {esc} | {text} | | | | |")
                continue
            value = row[column] / (1000.0 if column == "x_f [m]" else 1.0)
            extra = ("| | | |" if name.startswith("Fig. 10") else
                     f"| {row['t_f [s]']:.1f} | {row['Q_B_f [Ah]']:.4f} | {row['E_Wh [Wh]']:.2f} |")
            run.log(f"| {name} | {quantity} | {esc} | {text} | {value:.5g} {extra}")

    # -- the paper's findings (s.11) --------------------------------------------------------
    run.log("\n## Findings: measures\n")
    run.log("Elasticity: mean (median) of |d ln z / d ln NS| (or NP) over neighbouring feasible grid "
            "points.\n")
    run.log("| quantity | ESC | elasticity NS | elasticity NP | more sensitive to (mean, median) |")
    run.log("|---|---|---|---|---|")
    measures = [("steady range", lambda e: steady[e], "objective"),
                ("task 1 range x_f", lambda e: sweeps["max_range", e], "x_f [m]"),
                ("task 2 capacity used Q_B_f - Q_B0", lambda e: sweeps["min_capacity", e].assign(
                    used=sweeps["min_capacity", e]["Q_B_f [Ah]"] - task_Q0), "used"),
                ("task 3 climb time t_f", lambda e: sweeps["climb", e], "t_f [s]"),
                ("task 3 objective", lambda e: sweeps["climb", e], "objective"),
                ("climb_energy E_Wh", lambda e: sweeps["climb_energy", e], "E_Wh [Wh]")]
    for name, frame, column in measures:
        for esc in ESC_MODELS:
            e_ns, e_np = elasticity(frame(esc), column, "NS"), elasticity(frame(esc), column, "NP")
            m_ns, m_np = (elasticity(frame(esc), column, axis, np.nanmedian) for axis in ("NS", "NP"))
            run.log(f"| {name} | {esc} | {e_ns:.3f} ({m_ns:.3f}) | {e_np:.3f} ({m_np:.3f}) "
                    f"| {'NP' if e_np > e_ns else 'NS'}, {'NP' if m_np > m_ns else 'NS'} |")

    run.log("\n### Range-optimal NS per NP versus the voltage boundary\n")
    run.log("Boundary: smallest NS with a feasible steady level flight at h0, Q_B0 (emodel.steady_state).\n")
    header = "| NP | boundary NS (current) | steady NS* (current) | task 1 NS* (current) " \
             "| boundary NS (power) | steady NS* (power) | task 1 NS* (power) |"
    run.log(header)
    run.log("|---|---|---|---|---|---|---|")
    per_np = {esc: (argbest_per_np(steady[esc], "objective", "max"),
                    argbest_per_np(sweeps["max_range", esc], "x_f [m]", "max")) for esc in ESC_MODELS}
    for NP in run.np_:
        cells = []
        for esc in ESC_MODELS:
            boundary = voltage_boundary(ac.with_esc_model(esc), NP, h=task_h0, Q_B=task_Q0, ns=run.ns)
            cells += [boundary, per_np[esc][0].get(NP), per_np[esc][1].get(NP)]
        run.log(f"| {NP} | " + " | ".join("-" if c is None else str(c) for c in cells) + " |")

    # -- (c) the optimum versus the initial capacity --------------------------------------
    run.log("\n## Open finding (c): integer optimum versus the initial consumed capacity\n")
    run.log(f"On the coarse grid NS {list(COARSE_NS)} x NP {list(COARSE_NP)}, nfe = {run.nfe}.\n")
    run.log("| task | ESC | Q_B(0) [Ah/cell] | optimum | objective |")
    run.log("|---|---|---|---|---|")
    for Q0 in INITIAL_CONSUMED:
        toml = run.aircraft_with_initial_consumed(Q0)
        for task, sense in (("max_range", "max"), ("climb", "min")):
            for esc in ESC_MODELS:
                if Q0 == task_Q0:
                    df = sweeps[task, esc]
                    df = df[df.NS.isin(COARSE_NS) & df.NP.isin(COARSE_NP)]
                else:
                    df = run.sweep(task, esc, toml, tag=f"Q0_{Q0:g}", coarse=True)
                text, row = optimum_row(df, "objective", sense)
                value = "" if row is None else f"{row.objective:.5g}"
                run.log(f"| {task} | {esc} | {Q0:g} | {text} | {value} |")
                if task == "max_range" and esc == ac.esc.model and Q0 != task_Q0:
                    frame = df.assign(x_km=df["x_f [m]"] / 1000.0)
                    plot_surface(frame, z="x_km", optimum="max", zlabel="range $x(t_f)$ [km]",
                                 title=f"task 1 from Q_B(0) = {Q0:g} Ah/cell, ESC '{esc}'",
                                 path=run.out / f"open_initial_capacity_{Q0:g}_{esc}.png")

    for esc in ESC_MODELS:
        df = sweeps["climb_energy", esc]
        best = grid_optimum(df, "E_Wh [Wh]", "min")
        plot_surface(df, z="E_Wh [Wh]", optimum=None if best is None else (best.NS, best.NP),
                     zlabel="pack energy $E$ [Wh]",
                     title=f"climb 500 m with the least pack energy, ESC '{esc}'",
                     path=run.out / f"open_climb_energy_{esc}.png")

    # -- design() for tasks 1-3, default ESC -----------------------------------------------
    if not args.skip_design:
        run.log(f"\n## design(): relaxed and integer optimum (ESC '{ac.esc.model}', nfe = {run.nfe})\n")
        run.log("| task | relaxed NS | relaxed NP | relaxed objective | integer NS | integer NP "
                "| integer objective | gap | NLP solves |")
        run.log("|---|---|---|---|---|---|---|---|---|")
        for task in PAPER_TASKS:
            cache = run.out / f"design_{task}_{run.grid}.json"
            if cache.exists():
                result = json.loads(cache.read_text())
            else:
                start = time.perf_counter()
                result = design(task, run.ac, nfe=run.nfe, progress=False)["json"]
                result["seconds"] = time.perf_counter() - start
                cache.write_text(json.dumps(result, default=float))
            r, i = result["relaxed"], result["integer"]
            run.log(f"| {task} | {r['NS']:.3f} | {r['NP']:.3f} | {_num(r['objective'])} | {i['NS']} | {i['NP']} "
                    f"| {_num(i['objective'])} | {_num(i['gap'])} | {i['nlp_solves']} |")

    (run.out / "optima.md").write_text("\n".join(run.lines) + "\n")
    print(f"\nwrote {run.out / 'optima.md'} and the figures in {run.out} "
          f"({time.perf_counter() - t0:.0f} s)")


def _num(value):
    return "-" if value is None or (isinstance(value, float) and not math.isfinite(value)) else f"{value:.6g}"


if __name__ == "__main__":
    main()
