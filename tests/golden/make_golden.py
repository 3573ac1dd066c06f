"""The command line's JSON answers on the ready missions, small meshes: the golden files beside this one.

    python tests/golden/make_golden.py            # write every golden file (from the code as it is)
    python tests/golden/make_golden.py solve_climb design_cells_max_range   # only these

Each case runs ``python -m emodel ... --json`` in a fresh process, as a user does, and keeps its exit
code and its JSON less what differs from run to run or machine to machine (:func:`steady_fields`);
a few cases keep the text report instead, less its seconds and core count (:func:`steady_text`).
``test_golden.py`` runs them again and compares to the last printed digit: a change of layout, of
the solver's plumbing or of the order of operations that moves any answer fails it.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
NFE = "20"
MISSIONS = ("max_range", "min_capacity", "climb", "climb_cruise_descent", "loiter")
CAMPAIGNS = ("range_with_climb_and_reserve", "range_and_climb_weighted")
TWO_CELLS = "NCR18650B,INR21700-P42A"
QUIET = ("--json", "--no-progress")


def _cases():
    cases = {}
    # the starting mesh as it is (--mesh fixed): the transcription's own answers, fast; refinement has cases
    # of its own below
    for mission in MISSIONS:
        cases[f"solve_{mission}"] = ["solve", "--mission", mission, "--ns", "10", "--np", "6", "--nfe", NFE,
                                     "--mesh", "fixed", "--json"]
    for mission in MISSIONS:
        cases[f"design_{mission}"] = ["design", "--mission", mission, "--nfe", NFE, "--mesh", "fixed", *QUIET]
    for mission in ("climb", "max_range"):   # adaptive refinement (the default)
        cases[f"solve_{mission}_refined"] = ["solve", "--mission", mission, "--ns", "10", "--np", "6", "--nfe", NFE,
                                             "--mesh", "auto", "--json"]
    for mission in ("max_range", "climb"):
        cases[f"design_cells_{mission}"] = ["design", "--mission", mission, "--cells", TWO_CELLS,
                                            "--max-pack-mass", "12", "--nfe", NFE, "--mesh", "fixed", *QUIET]
    cases["pareto_max_range_climb"] = ["pareto", "--missions", "max_range,climb", "--nfe", NFE, "--mesh", "fixed",
                                       *QUIET]
    for campaign in CAMPAIGNS:
        cases[f"campaign_{campaign}"] = ["campaign", campaign, "--nfe", NFE, "--mesh", "fixed", *QUIET]
    cases["campaign_cells_range_and_climb_weighted"] = ["campaign", "range_and_climb_weighted", "--cells", TWO_CELLS,
                                                        "--max-pack-mass", "12", "--nfe", NFE, "--mesh", "fixed", *QUIET]
    cases["sweep_max_range"] = ["sweep", "--mission", "max_range", "--ns", "10:11", "--np", "6:7", "--nfe", NFE,
                                "--mesh", "fixed", *QUIET]
    cases["describe_climb_cruise_descent"] = ["describe", "--mission", "climb_cruise_descent", "--nfe", "4", "--json"]
    # the other ESC model (--esc-model power), which travels in the aircraft: recorded before it did (when it
    # was a keyword threaded through the missions, studies and components), so that its route is checked too
    cases["solve_max_range_power"] = [*cases["solve_max_range"], "--esc-model", "power"]
    cases["design_max_range_power"] = [*cases["design_max_range"], "--esc-model", "power"]
    cases["design_cells_max_range_power"] = [*cases["design_cells_max_range"], "--esc-model", "power"]
    cases["campaign_range_with_climb_and_reserve_power"] = [*cases["campaign_range_with_climb_and_reserve"],
                                                            "--esc-model", "power"]
    cases["sweep_max_range_power"] = [*cases["sweep_max_range"], "--esc-model", "power"]
    cases["describe_max_range_power"] = ["describe", "--mission", "max_range", "--nfe", "4", "--esc-model", "power",
                                         "--json"]
    # the reports a user reads, for the commands whose text is written apart from their JSON
    for name in ("solve_loiter", "design_max_range", "design_cells_climb", "pareto_max_range_climb",
                 "campaign_range_and_climb_weighted", "campaign_cells_range_and_climb_weighted",
                 "design_max_range_power"):
        cases[f"{name}_report"] = [arg for arg in cases[name] if arg != "--json"]
    cases["describe_climb_cruise_descent_report"] = ["describe", "--mission", "climb_cruise_descent", "--nfe", "4",
                                                     "--format", "markdown"]
    return cases


CASES = _cases()


def steady_fields(value):
    """A JSON answer less its wall times (keys with "seconds") and the worker count of this machine
    (``effort.jobs``, every core by default): what is left must be the same on every run."""
    if isinstance(value, dict):
        return {k: steady_fields(v) for k, v in value.items()
                if "seconds" not in k and not (k == "jobs" and isinstance(v, int))}
    if isinstance(value, list):
        return [steady_fields(v) for v in value]
    return value


# what a report prints that differs from run to run or machine to machine: the seconds of a solve, and
# how many point solves ran side by side (every core by default)
VOLATILE_TEXT = ((re.compile(r"(IPOPT runs?), [0-9.]+ s$", re.M), r"\1, <seconds> s"),
                 (re.compile(r"; point solves \d+ side by side"), ""))


def steady_text(text):
    for pattern, replacement in VOLATILE_TEXT:
        text = pattern.sub(replacement, text)
    return text


def answer(name):
    """Case ``name`` run now: its command, exit code and steady JSON (or for a report, its steady lines)."""
    argv = CASES[name]
    env = {k: v for k, v in os.environ.items() if k != "EMODEL_MESH"}   # a user's default (the suite's is fixed)
    proc = subprocess.run([sys.executable, "-m", "emodel", *argv], capture_output=True, text=True, cwd=ROOT,
                          timeout=600, env=env)
    if "--json" not in argv:
        return {"argv": argv, "exit_code": proc.returncode, "output": steady_text(proc.stdout).splitlines()}
    try:
        output = json.loads(proc.stdout)
    except json.JSONDecodeError:
        raise RuntimeError(f"{name}: `emodel {' '.join(argv)}` printed no JSON (exit {proc.returncode}):\n"
                           f"{proc.stderr[-2000:]}") from None
    return {"argv": argv, "exit_code": proc.returncode, "output": steady_fields(output)}


def path(name):
    return HERE / f"{name}.json"


def main(names):
    for name in names or CASES:
        path(name).write_text(json.dumps(answer(name), indent=1) + "\n")
        print(f"wrote {path(name).relative_to(ROOT)}")


if __name__ == "__main__":
    main(sys.argv[1:])
