"""Where in the (NS, NP) box the cells' temperature limit binds (issue 21, item 5; docs/guide/thermal.md).

For the climb and the max-range task on bwb6 (and, with ``--cells``, on catalogue cells), on a
standard day (the aircraft file's [thermal] table: ISA air, ram air through the bay, the cells
starting at the air's temperature) and on the hot day of missions/hot_climb.py (40 C at sea level,
a sealed bay, the cells soaked 18 K above the air), each point of a grid of the box is solved with
the temperature modelled and, where that fails, without it.  A point is

    free       the hottest cell stays below T_max (by more than emodel.studies.thermal.ON_LIMIT_K);
    binds      the hottest cell is on T_max (the limit shapes the trajectory);
    too hot    the mission flies without the temperature but not within it;
    no flight  not even without the temperature (too few cells: voltage or current).

Prints one map per cell, mission and day (rows NS, columns NP), writes the table as CSV (``--csv``)
and draws the maps (``--plot``: one row per cell, one column per mission and day; a free point
shows its hottest cell in C).

    python scripts/thermal_finding.py --csv thermal_finding.csv --plot docs/figures/thermal_finding.png
    python scripts/thermal_finding.py --cells all --ns 4:16:4 --np 2:14:4 --plot docs/figures/thermal_finding_cells.png
"""
from __future__ import annotations

import argparse
import csv
import sys
import time

import emodel
from emodel.mission.library import build_mission, load_mission_module
from emodel.studies.cells import catalogue_names
from emodel.studies.thermal import temperature

KINDS = ("free", "binds", "too hot", "no flight", "failed")
SYMBOLS = {"free": ".", "binds": "B", "too hot": "H", "no flight": "x", "failed": "?"}
COLOURS = {"free": "#cfe8cf", "binds": "#f4a259", "too hot": "#c0392b", "no flight": "#d0d0d0", "failed": "#ffffff"}


def days(aircraft):
    """The standard day (the aircraft file's) and missions/hot_climb.py's hot day."""
    return {"standard day": aircraft, "hot day": load_mission_module("hot_climb").hot_day(aircraft)}


def classify(mission_name, aircraft, NS, NP, nfe):
    """(kind, the hottest cell in K or None, the objective or None) of one point."""
    hot = build_mission(mission_name, aircraft, NS=NS, NP=NP, nfe=nfe, mesh="fixed", thermal=True).solve()
    if hot.ok:
        t = temperature(hot)
        return ("binds" if t["on_limit"] else "free"), t["T_cell_max"], hot.summary["objective"]
    cold = build_mission(mission_name, aircraft, NS=NS, NP=NP, nfe=nfe, mesh="fixed", thermal=False).solve()
    if cold.ok:
        return "too hot", None, None
    return ("no flight" if cold.status == "infeasible" else "failed"), None, None


def grid(text):
    first, last, step = (int(v) for v in text.split(":"))
    return list(range(first, last + 1, step))


def print_map(rows, ns_values, np_values, title):
    found = {(r["NS"], r["NP"]): r["kind"] for r in rows}
    print(f"\n{title} (B binds, H too hot, . free, x no flight; rows NS, columns NP)")
    print("NS \\ NP " + " ".join(f"{n:>2d}" for n in np_values))
    for NS in ns_values:
        print(f"{NS:>7d} " + " ".join(f"{SYMBOLS[found[NS, NP]]:>2s}" for NP in np_values))
    sys.stdout.flush()


def print_summary(rows):
    """One line of a Markdown table per cell, mission and day: how many points of each kind, and the
    hottest cell of a free point."""
    print("\n| cell | mission | day | binds | too hot | free | no flight | hottest free point |")
    print("|---|---|---|---|---|---|---|---|")
    for key in dict.fromkeys((r["cell"], r["mission"], r["day"]) for r in rows):
        case = [r for r in rows if (r["cell"], r["mission"], r["day"]) == key]
        count = {kind: sum(r["kind"] == kind for r in case) for kind in KINDS}
        free = [r for r in case if r["kind"] == "free"]
        top = max(free, key=lambda r: r["T_cell_max_K"]) if free else None
        hottest = f"{top['T_cell_max_K'] - 273.15:.1f} C at {top['NS']} x {top['NP']}" if top else "-"
        failed = f" ({count['failed']} failed)" if count["failed"] else ""
        print(f"| {' | '.join(key)} | {count['binds']} | {count['too hot']} | {count['free']} | "
              f"{count['no flight']}{failed} | {hottest} |")


def plot(rows, ns_values, np_values, path):
    """The maps: a row of panels per cell, a panel per mission and day."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    cells = list(dict.fromkeys(r["cell"] for r in rows))
    cases = list(dict.fromkeys((r["mission"], r["day"]) for r in rows))
    small = len(ns_values) * len(np_values) <= 30
    fig, axes = plt.subplots(len(cells), len(cases), figsize=(3.1 * len(cases), 2.9 * len(cells) + 0.6),
                             squeeze=False, sharex=True, sharey=True)
    cmap = ListedColormap([COLOURS[k] for k in KINDS])
    for i, cell in enumerate(cells):
        for k, (mission, day) in enumerate(cases):
            ax = axes[i, k]
            here = {(r["NS"], r["NP"]): r for r in rows if (r["cell"], r["mission"], r["day"]) == (cell, mission, day)}
            image = [[KINDS.index(here[NS, NP]["kind"]) for NP in np_values] for NS in ns_values]
            ax.imshow(image, cmap=cmap, vmin=0, vmax=len(KINDS) - 1, origin="lower", aspect="auto",
                      extent=(-0.5, len(np_values) - 0.5, -0.5, len(ns_values) - 0.5))
            for a, NS in enumerate(ns_values):
                for b, NP in enumerate(np_values):
                    r = here[NS, NP]
                    if r["kind"] == "free":   # near the limit, the digits that show it is not on it
                        T, gap = r["T_cell_max_K"], r["T_max_K"] - r["T_cell_max_K"]
                        digits = 1 if gap >= 0.1 else 2 if gap >= 0.01 else 3
                        ax.text(b, a, f"{T - 273.15:.{digits}f}", ha="center", va="center",
                                fontsize=7 if small else 5.5)
            ax.set_xticks(range(len(np_values)), [str(n) for n in np_values], fontsize=7)
            ax.set_yticks(range(len(ns_values)), [str(n) for n in ns_values], fontsize=7)
            if i == 0:
                ax.set_title(f"{mission}, {day}", fontsize=9)
            if k == 0:
                ax.set_ylabel(f"{cell}\nNS", fontsize=8)
            if i == len(cells) - 1:
                ax.set_xlabel("NP", fontsize=8)
    fig.legend(handles=[Patch(color=COLOURS[k], label=k) for k in KINDS[:4]], loc="lower center", ncol=4,
               fontsize=8, frameon=False)
    fig.suptitle("Where the cell temperature limit (60 C) binds; a free point shows its hottest cell in C",
                 fontsize=9)
    fig.tight_layout(rect=(0, 0.04, 1, 0.97))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--missions", default="climb,max_range")
    parser.add_argument("--cells", default=None, help="'all' or a comma list of catalogue cells (default: bwb6's)")
    parser.add_argument("--ns", default="4:16:2", help="first:last:step (default 4:16:2)")
    parser.add_argument("--np", default="2:16:2", help="first:last:step (default 2:16:2)")
    parser.add_argument("--nfe", type=int, default=30)
    parser.add_argument("--csv", default=None)
    parser.add_argument("--plot", default=None, metavar="PNG")
    args = parser.parse_args(argv)
    ns_values, np_values = grid(args.ns), grid(args.np)
    bwb6 = emodel.load_aircraft("bwb6")
    aircraft = [bwb6.with_cell(name) for name in catalogue_names(args.cells)] if args.cells else [bwb6]
    rows = []
    start = time.time()
    for ac in aircraft:
        for mission_name in args.missions.split(","):
            for day, flying in days(ac).items():
                case = []
                for NS in ns_values:
                    for NP in np_values:
                        kind, T_top, objective = classify(mission_name, flying, NS, NP, args.nfe)
                        case.append({"cell": ac.cell.name, "mission": mission_name, "day": day, "NS": NS, "NP": NP,
                                     "kind": kind, "T_cell_max_K": T_top, "T_max_K": ac.cell_thermal().T_max,
                                     "objective": objective})
                print_map(case, ns_values, np_values, f"{ac.cell.name}, {mission_name}, {day}")
                rows += case
    if args.csv:
        with open(args.csv, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    if args.plot:
        plot(rows, ns_values, np_values, args.plot)
    print_summary(rows)
    print(f"\n({len(rows)} points, {time.time() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
