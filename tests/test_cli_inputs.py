"""Every bad input on the command line is refused before any work, in one line, naming what
is wrong (issue 8 s.2): arguments, output paths, mission files, aircraft files, sweep files;
the ready missions are found from any folder; a closed pipe ends quietly."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from emodel.cli import main

ROOT = Path(__file__).resolve().parents[1]


def run_main(capsys, *args):
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def one_line_error(capsys, *args):
    code, out, err = run_main(capsys, *args)
    assert code == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err and out == ""
    return lines[0]


@pytest.mark.parametrize("args, message", [
    (("solve", "--ns", "10.5", "--np", "6"), "--ns: expected a whole number of cells, got '10.5'"),
    (("solve", "--ns", "10", "--np", "0"), "--np: expected at least 1 cell, got 0"),
    (("solve", "--ns", "10", "--np", "6", "--nfe", "100000"), "--nfe: must be in [2, 2000] intervals per phase"),
    (("solve", "--ns", "10", "--np", "6", "--nfe", "1"), "--nfe: must be in [2, 2000]"),
    (("solve", "--ns", "10", "--np", "6", "--scheme", "euler"), "--scheme: invalid choice: 'euler'"),
    (("solve", "--ns", "10", "--np", "6", "--ncp", "3"), "--ncp is for --scheme radau or legendre"),
    (("solve", "--ns", "10"), "the following arguments are required: --np"),
    (("solve", "--ns", "10", "--np", "6", "--typo"), "unrecognized arguments: --typo"),
    (("sweep", "--jobs", "0"), "--jobs: must be at least 1, got 0"),
    (("sweep", "--ns", "2,4,2"), "--ns: 2 given twice in '2,4,2'"),
    (("sweep", "--ns", "16:2"), "--ns: expected a range like 2:16"),
    (("fly",), "argument command: invalid choice: 'fly'"),
    (("solve", "--ns", "10", "--np", "6", "--cell", "NOPE"), "--cell NOPE: "),
])
def test_bad_arguments_are_one_line_with_a_hint(capsys, args, message):
    line = one_line_error(capsys, *args)
    assert message in line
    if args[0] != "fly" and "--cell" not in args and "--ncp" not in args:
        assert "(see `python -m emodel" in line   # where to look, not the whole usage block


def test_output_paths_are_checked_before_the_solve(capsys, tmp_path):
    for flag, path, message in (("--plot", tmp_path / "nowhere" / "t.png", "does not exist"),
                                ("--plot", tmp_path / "t.txt", "give a file ending in .png"),
                                ("--csv", tmp_path, "is a folder")):
        line = one_line_error(capsys, "solve", "--ns", "10", "--np", "6", flag, str(path))
        assert flag in line and message in line
    line = one_line_error(capsys, "sweep", "--ns", "10", "--np", "6", "--out", str(tmp_path / "no" / "s.csv"))
    assert "--out" in line and "does not exist" in line


MISSION_FILES = {
    "syntax": ("def build(aircraft, *, NS=None, NP=None, dynamic=False)\n    pass\n",
               ":1: syntax error"),
    "import": ("import no_such_module_anywhere\n", "loading the file failed (line 1): ModuleNotFoundError"),
    "nobuild": ("X = 1\n", "defines no function build()"),
    "signature": ("def build(aircraft):\n    return None\n", "lacks the keyword argument(s) NS, NP, dynamic"),
    "raises": ("def build(aircraft, *, NS=None, NP=None, dynamic=False):\n"
               "    raise RuntimeError('no lift today')\n", "build() raised RuntimeError (line 2): no lift today"),
    "notmission": ("def build(aircraft, *, NS=None, NP=None, dynamic=False):\n    return 42\n",
                   "build() returned int, not an emodel.mission.Mission"),
    "noobjective": ("from emodel.mission import Mission\n"
                    "def build(aircraft, *, NS=None, NP=None, dynamic=False):\n"
                    "    m = Mission(aircraft, NS=NS, NP=NP)\n    m.add_phase('cruise', nfe=5)\n    return m\n",
                    "the mission has 0 objectives; it needs exactly one"),
    "twoobjectives": ("import pyomo.environ as pyo\nfrom emodel.mission import Mission\n"
                      "def build(aircraft, *, NS=None, NP=None, dynamic=False):\n"
                      "    m = Mission(aircraft, NS=NS, NP=NP)\n    c = m.add_phase('cruise', nfe=5)\n"
                      "    m.maximize(c.end('x'))\n    m.model.other = pyo.Objective(expr=c.tf)\n    return m\n",
                      "the mission has 2 objectives"),
}


@pytest.mark.parametrize("case", sorted(MISSION_FILES))
def test_a_broken_mission_file_is_one_line_naming_the_file(capsys, tmp_path, case):
    text, message = MISSION_FILES[case]
    path = tmp_path / f"{case}.py"
    path.write_text(text)
    line = one_line_error(capsys, "solve", "--mission", str(path), "--ns", "10", "--np", "6")
    assert str(path) in line and message in line


@pytest.mark.parametrize("command", [("solve", "--ns", "10", "--np", "6", "--mission"), ("campaign",)])
def test_a_file_that_is_not_python_is_one_line(capsys, tmp_path, command):
    # a mission or campaign given as a file of another kind (a user's typo, a TOML for a .py)
    path = tmp_path / "mission.toml"
    path.write_text("[cell]\nQ = 3.2\n")
    line = one_line_error(capsys, *command, str(path))
    assert str(path) in line and "not a Python file" in line


def test_a_bad_aircraft_file_is_one_line(capsys, tmp_path):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes("[airframe]\nname = 'caf\xe9'\n".encode("latin-1"))
    line = one_line_error(capsys, "solve", "--aircraft", str(bad), "--ns", "10", "--np", "6")
    assert str(bad) in line and "not UTF-8" in line


def test_ready_missions_are_found_from_a_folder_with_missions_of_its_own(tmp_path):
    """A user's folder with a missions/ package must not shadow the ready missions."""
    (tmp_path / "missions").mkdir()
    (tmp_path / "missions" / "__init__.py").write_text("# the user's own package\n")
    proc = subprocess.run([sys.executable, "-m", "emodel", "solve", "--mission", "climb", "--ns", "10", "--np", "6",
                           "--nfe", "10", "--json"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["status"] == "optimal"


def test_a_closed_pipe_ends_quietly():
    proc = subprocess.run(f"{sys.executable} -m emodel describe --mission max_range --nfe 5 | head -n 2",
                          shell=True, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert len(proc.stdout.splitlines()) == 2
    assert proc.stderr == "", proc.stderr


def test_a_sweep_file_is_resumed_only_by_the_sweep_that_made_it(capsys, tmp_path):
    out = tmp_path / "s.csv"
    code, stdout, err = run_main(capsys, "sweep", "--mission", "max_range", "--ns", "10", "--np", "6",
                                 "--nfe", "10", "--out", str(out), "--no-progress")
    assert code == 0, err
    assert "best grid point: NS = 10, NP = 6, max range x(t_f) = " in stdout and " m" in stdout
    line = one_line_error(capsys, "sweep", "--mission", "climb", "--ns", "10", "--np", "6", "--nfe", "10",
                          "--out", str(out), "--no-progress")
    assert "holds another sweep's results" in line and "'climb'" in line and "delete" in line
    line = one_line_error(capsys, "sweep", "--mission", "max_range", "--ns", "10", "--np", "6", "--nfe", "12",
                          "--out", str(out), "--no-progress")
    assert "transcription" in line
    line = one_line_error(capsys, "sweep", "--mission", "max_range", "--ns", "10", "--np", "6", "--nfe", "10",
                          "--esc-model", "power", "--out", str(out), "--no-progress")
    assert "esc_model" in line
    # the same sweep again: resumed, nothing to solve, the same answer
    code, again, err = run_main(capsys, "sweep", "--mission", "max_range", "--ns", "10", "--np", "6", "--nfe", "10",
                                "--out", str(out), "--no-progress")
    assert code == 0 and again.splitlines()[1] == stdout.splitlines()[1]


def test_solve_json_names_the_objective_and_carries_the_checks(capsys):
    code, out, err = run_main(capsys, "solve", "--mission", "min_capacity", "--ns", "10", "--np", "6", "--nfe",
                              "10", "--json")
    assert code == 0, err
    j = json.loads(out)
    assert j["objective"]["name"] == "consumed capacity Q_B(t_f)" and j["objective"]["units"] == "Ah"
    assert j["objective"]["sense"] == "min" and j["objective"]["value"] == pytest.approx(j["Q_B_f"], rel=1e-12)
    assert set(j["checks"]) >= {"resimulation", "chattering", "hamiltonian"}
    assert j["transcription"][0]["scheme"] == "trapezoidal" and j["units"]["t_f"] == "s"


def test_dynamic_with_the_trapezoid_says_how_to_avoid_the_ringing(capsys):
    code, out, err = run_main(capsys, "solve", "--mission", "max_range", "--ns", "10", "--np", "6", "--nfe", "10",
                              "--dynamic")
    assert code == 0 and "--scheme radau" in err


def test_the_command_line_offers_every_backend():
    from emodel import cli
    from emodel.solver.backends import BACKENDS, DEFAULT_BACKEND

    assert set(cli.BACKENDS) == set(BACKENDS) and cli.BACKENDS[0] == DEFAULT_BACKEND


def test_the_command_line_offers_every_esc_model():
    from emodel.cli import options
    from emodel.params import ESC

    assert options.ESC_MODELS == ESC.MODELS


@pytest.mark.parametrize("args, message", [
    (("--ipopt", "max_iter"), "--ipopt: expected NAME=VALUE (e.g. max_iter=300), got 'max_iter'"),
    (("--ipopt", "no_such_option=3"), "--ipopt: "),
    (("--ipopt", "max_iter=many"), "--ipopt: "),
    (("--ipopt", "tol=-1"), "--ipopt: IPOPT rejected option tol=-1.0: not a valid setting: tol is a real number"),
])
def test_a_bad_ipopt_option_is_refused_before_any_solve(capsys, args, message):
    line = one_line_error(capsys, "solve", "--ns", "10", "--np", "6", "--mesh", "fixed", *args)
    assert message in line
    assert args[1].split("=")[0] in line   # it names the option IPOPT refused


def test_an_ipopt_option_reaches_every_solve(capsys):
    # IPOPT's own limit of 3 iterations: the solve ends at it instead of the optimum (a 10-interval climb
    # takes tens of iterations), so the option was in the run that ended
    code, out, err = run_main(capsys, "solve", "--mission", "climb", "--ns", "10", "--np", "6", "--nfe", "10",
                              "--mesh", "fixed", "--ipopt", "max_iter=3", "--json")
    result = json.loads(out)
    assert result["status"] == "max_iterations", (result["status"], err)
    assert result["iterations"] <= 3 * result["ipopt_runs"]
    # a number written as an integer is the number IPOPT's real options take
    code, out, err = run_main(capsys, "solve", "--mission", "climb", "--ns", "10", "--np", "6", "--nfe", "10",
                              "--mesh", "fixed", "--ipopt", "tol=1", "--json")
    assert code == 0 and json.loads(out)["status"] == "optimal", err
