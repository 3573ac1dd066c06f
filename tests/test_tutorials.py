"""Every tutorial and every solution in docs/tutorials runs, and the numbers its text claims hold.

Each notebook is run the way the site shows it (``docs/tutorials/run.py``: cell
by cell, in a temporary working directory, matplotlib's Agg backend) and its
outputs are recorded for the documentation build, which therefore never runs
a notebook a second time.  A notebook checks its own claims where it makes
them (``assert`` beside the number); the table below checks the headline
numbers again from the notebook's namespace, with the source of each, so that
a claim whose check is deleted from the notebook still fails here.

The notebooks run as a user runs them: with the users' default mesh, adaptive
refinement (the suite's ``EMODEL_MESH=fixed``, tests/conftest.py, is removed for
their run); a tutorial whose lesson is a fixed mesh says ``mesh="fixed"`` itself.
Those that take over about 20 s here are slow (``SLOW``, measured with
``python docs/tutorials/run.py``).
"""
from __future__ import annotations

import importlib.util
import math
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _runner():
    spec = importlib.util.spec_from_file_location("emodel_tutorial_runner", ROOT / "docs" / "tutorials" / "run.py")
    module = sys.modules.get(spec.name)
    if module is None:
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module   # dataclasses look their module up
        spec.loader.exec_module(module)
    return module


runner = _runner()
TUTORIALS = [p for p in runner.notebooks() if p.parent == runner.TUTORIALS]
SOLUTIONS = [p for p in runner.notebooks() if p.parent == runner.SOLUTIONS]
# over ~20 s each with adaptive refinement. Wall seconds of a headless run (docs/tutorials/run.py or
# the same cells) on the shared 2-core machine under load 9-16, where every run took 3-6 times its
# idle time: 05 284 s, 06 194 s, 07 155 s, 08 > 600 s; solutions/02 26 s, 04 147 s, 06 200 s, 07 114 s.
# In the default suite (pytest durations, same load): 01 15 s, 02 37 s, 03 3 s, 04 55 s, solutions/01
# 2 s, 03 2 s, 05 21 s; idle at the start of the session 02 7 s and 04 11 s.
SLOW = {"05_transcriptions", "06_duals_costates", "07_topology", "08_your_mission",
        "solutions/02_point_mass", "solutions/04_max_range", "solutions/06_duals_costates",
        "solutions/07_topology", "solutions/08_your_mission",
        # 33-45 s each under load: their tutorials stay in the default suite
        "solutions/09_payload_drop", "solutions/10_wind", "solutions/11_user_state",
        # 12: 72 s wall under load ~6 (24 s of CPU), in the default suite; its solutions 20 s of CPU
        "solutions/12_hot_pack"}


# name -> (what the text claims, the check on the notebook's namespace)
CLAIMS = {
    "01_ocp_to_nlp": [
        ("J* = tanh(T)/2 (Pontryagin, closed form)", lambda ns: ns["J_exact"] == math.tanh(2.0) / 2),
        ("trapezoid: error ratio ~4 per mesh doubling (second order)",
         lambda ns: all(3.8 < r < 4.1 for r in ns["ratios"][2:])),
        ("emodel.trapezoidal gives the hand-written NLP",
         lambda ns: abs(ns["pyo"].value(ns["m_dae"].J) - ns["pyo"].value(ns["m"].J)) < 1e-9),
    ],
    "02_point_mass": [
        ("10 x 10 climbs on the cell current limit (bwb6 cell I_max = 6.7 A)",
         lambda ns: ns["result"].trajectory.I_B.max() > 6.7 - 1e-3),
        ("8 x 12 climbs at full throttle", lambda ns: ns["other"].trajectory.nu.max() > 1 - 1e-3),
        ("the refined answers pass their checks; on the 20 intervals alone the climb is 2-10 % slower",
         lambda ns: not ns["result"].warnings() and not ns["other"].warnings() and 0.02 < ns["slower"] < 0.10),
    ],
    "03_battery": [
        ("fit from the datasheet points: U_C = 4.046009 V, K = 0.0211655 V/Ah, A = 0.2016716 V "
         "(the 3x3 solve, also asserted in tests/components)",
         lambda ns: all(abs(a - b) < 1e-6 for a, b in zip((ns["U_C"], ns["K"], ns["A"]),
                                                         (4.046009, 0.0211655, 0.2016716)))),
        ("current ESC: I_B grows only with the mass from NS 8 to 16; power ESC: about 1/NS",
         lambda ns: 1.0 < ns["current_ratio"]["current"] < 1.15 and ns["current_ratio"]["power"] < 0.6),
    ],
    "04_max_range": [
        ("climb-and-glide beats steady cruise by more than 3 % (5.9 % refined from 40 intervals), "
         "and the answer passes its checks",
         lambda ns: ns["gain"] > 1.03 and not ns["result"].warnings()),
        ("power ESC: the trajectory optimum is the steady cruise optimum",
         lambda ns: abs(ns["ideal"].summary["objective"] / ns["x_ideal_steady"] - 1) < 1e-4),
    ],
    "05_transcriptions": [
        ("uniform meshes, against the refined Radau reference: at ~40 nodes Radau beats the trapezoid "
         "more than 2-fold, the trapezoid beats backward Euler; the trapezoid converges at first order",
         lambda ns: ns["error"]["radau", 40] < ns["error"]["trapezoidal", 41] / 2
         and ns["error"]["trapezoidal", 41] < ns["error"]["backward_euler", 41]
         and all(1.5 < r < 3.0 for r in ns["ratios"])),
        ("smoothing cuts the throttle's total variation more than 5-fold for under 10 % energy",
         lambda ns: ns["tv_ratio"] > 5 and 0 < ns["cost"] < 0.10),
    ],
    "06_duals_costates": [
        ("defect multipliers converge to sinh(T - t)/cosh(T) at second order",
         lambda ns: all(3.5 < r < 4.2 for r in ns["ratios"])),
        ("mean H = -W2 on the climb (discrete transversality), and the check expects -W2 and passes",
         lambda ns: abs(ns["H_climb_mean"] / -ns["W2"] - 1) < 1e-4
         and abs(ns["check_climb"]["expected"] / -ns["W2"] - 1) < 1e-6 and ns["check_climb"]["constant"]),
        ("max range, ideal ESC: lambda_x = -1, H expected 0 and constant",
         lambda ns: ns["np"].allclose(ns["costates"].lambda_x, -1.0, atol=1e-6) and ns["check"]["expected"] == 0.0
         and ns["check"]["constant"]),
        ("budget multiplier = central finite difference",
         lambda ns: all(abs(d / f - 1) < 1e-4 for d, f in ns["sensitivity"].values())),
    ],
    "07_topology": [
        ("toy branch and bound: integer optimum (4, 2), found by rounding", lambda ns: ns["search"].point ==
         {"NS": 4, "NP": 2}),
        ("max range: NP on the box edge, NS far above the voltage boundary",
         lambda ns: ns["integer"]["NP"] == 16 and ns["integer"]["NS"] >= 9),
        ("at NP = 4 the trajectory optimum is the voltage boundary NS = 6", lambda ns: ns["best_NS"] == 6),
    ],
    "08_your_mission": [
        ("the survey leg holds h, V >= 18 m/s, 4000 m",
         lambda ns: ns["np"].ptp(ns["leg"].h) < 1e-6 and ns["leg"].V.min() > 18 - 1e-6),
        ("design beats 10 x 6 with a gap under 2 %",
         lambda ns: ns["energy_best"] < ns["energy_10x6"] and ns["job"]["json"]["bound"]["gap"] < 0.02),
    ],
    "12_hot_pack": [
        ("at 12 x 16 the limit (the catalogue's 60 C) binds only on the hot day with the sealed, soaked bay; "
         "every answer refined and without warnings",
         lambda ns: any(line.startswith("cell temperature") for line in ns["hot"].active)
         and all(r.trajectory.T_cell.max() < 333.15 - 10.0 for r in ns["cool"])
         and not any(r.warnings() for r in ns["climbs"].values())),
        ("the trapezoid of the net heat is m_C c_p (T(t_f) - T(t0)) (the trapezoidal defects, exactly)",
         lambda ns: abs(ns["net"] - ns["stored"]) < 1e-6 * abs(ns["stored"])),
        ("design under the limit: 9 x 16 on the limit, 12 x 16 without it, 15-25 % worse",
         lambda ns: ns["thermal"]["on_limit"] and (ns["integer"]["NS"], ns["integer"]["NP"]) == (9, 16)
         and (ns["thermal"]["without"]["NS"], ns["thermal"]["without"]["NP"]) == (12, 16)
         and 15 < ns["thermal"]["objective_change_percent"] < 25),
    ],
}


def _page_figures(path, record):
    page = runner.markdown(path, record, figure_prefix="FIGURES", source_link=path.name)
    return page, re.findall(r"!\[[^\]]*\]\(FIGURES/([^)]+)\)", page)


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow) if runner.relative(p) in SLOW else p
                                  for p in runner.notebooks()], ids=runner.relative)
def test_notebook_runs_and_its_claims_hold(path, monkeypatch):
    monkeypatch.delenv("EMODEL_MESH", raising=False)   # the users' default mesh: adaptive refinement
    run = runner.execute(path)          # raises NotebookError naming the file and line of a failing cell
    for claim, check in CLAIMS.get(runner.relative(path), []):
        assert check(run.namespace), f"{runner.relative(path)}: the claim '{claim}' no longer holds"
    # the page the site will show: every figure it references was written, every output is on it
    assert runner.load_record(path) is not None
    page, figures = _page_figures(path, run.record)
    for name in figures:
        assert (runner.output_dir(path) / name).is_file(), f"{runner.relative(path)}: figure {name} not written"
    for cell in run.record["cells"]:
        if cell and cell["stdout"].strip():
            assert cell["stdout"].strip().splitlines()[0] in page


def test_every_tutorial_has_exercises_and_their_solutions():
    assert [p.name for p in TUTORIALS] == sorted(p.name for p in TUTORIALS) and len(TUTORIALS) >= 8
    for path in TUTORIALS:
        text = path.read_text()
        assert "## Exercises" in text, f"{path.name} has no exercises"
        assert (runner.SOLUTIONS / path.name).is_file(), f"{path.name} has no solutions/{path.name}"
    assert {p.name for p in SOLUTIONS} <= {p.name for p in TUTORIALS}


def test_parse_reads_percent_cells_and_names_bad_ones(tmp_path):
    good = tmp_path / "99_probe.py"
    good.write_text("# ---\n# jupyter: {}\n# ---\n\n# %% [markdown]\n# # Title\n#\n# text\n\n# %%\nx = 1\n\n"
                    "# %% a titled cell\nx\n")
    cells = runner.parse(good)
    assert [(c.kind, c.source, c.line) for c in cells] == [
        ("markdown", "# Title\n\ntext", 6), ("code", "x = 1", 11), ("code", "x", 14)]
    bad = tmp_path / "98_bad.py"
    bad.write_text("# %% [markdown]\n# fine\nnot a comment\n")
    with pytest.raises(runner.NotebookError, match=r"98_bad.py:3: a markdown cell"):
        runner.parse(bad)


def test_a_failing_cell_is_reported_with_its_line(tmp_path, monkeypatch):
    monkeypatch.setattr(runner, "OUTPUTS", tmp_path / "out")
    monkeypatch.setattr(runner, "TUTORIALS", tmp_path)
    notebook = tmp_path / "97_fails.py"
    notebook.write_text("# %%\nx = 1\n\n# %%\ny = x / 0\n")
    with pytest.raises(runner.NotebookError, match=r"97_fails.py:5: ZeroDivisionError"):
        runner.execute(notebook)
