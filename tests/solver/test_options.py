"""A bad IPOPT option is refused in one line naming it and IPOPT's reason, by every backend (issue 22,
item 10: the ipopt backend said 'IPOPT printed the reason above' and printed it on standard output,
cyipopt raised a bare TypeError('Error while assigning an option'), nlpsol a RuntimeError from its
C++ and took max_iter=2.5 silently; a bad line in ./ipopt.opt came back as 'failed (Invalid Option)').

The expected reasons are IPOPT 3.14's own option documentation (its type, range and default: tol a
real number with 0 < tol, default 1e-8; max_iter an integer >= 0, default 3000; mu_strategy one of
monotone, adaptive, default monotone), as IPOPT prints it on a refusal.
"""
import re

import pytest
import pyomo.environ as pyo

from emodel.solver import backends, ipopt_c, ipopt_options
from tests.solver.models import hs071

BACKENDS = ("ipopt", "cyipopt", "casadi")

CASES = [
    ({"no_such_option": 1}, "IPOPT rejected option no_such_option=1: no such option"),
    ({"tol": -1.0}, "IPOPT rejected option tol=-1.0: not a valid setting: tol is a real number, "
                    "0 < tol <= +inf (default 1e-08)"),
    ({"mu_strategy": "nonsense"}, "IPOPT rejected option mu_strategy='nonsense': not a valid setting: "
                                  "mu_strategy is one of monotone, adaptive (default monotone)"),
    ({"tol": "abc"}, "IPOPT rejected option tol='abc': wrong type (a String): tol is a real number, "
                     "0 < tol <= +inf (default 1e-08)"),
]
# nlpsol takes a number for an integer option (it converts it), the C interfaces do not
INTEGER_AS_NUMBER = ({"max_iter": 2.5}, "IPOPT rejected option max_iter=2.5: wrong type (a Number): max_iter is an "
                                        "integer, 0 <= max_iter <= +inf (default 3000)")


def solve(backend, options):
    return pyo.SolverFactory("emodel_ipopt").solve(hs071(), backend=backend, options=options)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("options, line", CASES, ids=[next(iter(c[0])) + "=" + repr(next(iter(c[0].values())))
                                                     for c in CASES])
def test_a_bad_option_is_one_line_with_its_name_and_reason(backend, options, line, capfd):
    with pytest.raises(ipopt_options.OptionError) as caught:
        solve(backend, options)
    assert str(caught.value) == line
    assert capfd.readouterr().out == ""     # IPOPT's own text does not reach standard output


@pytest.mark.parametrize("backend", ("ipopt", "cyipopt"))
def test_an_integer_option_given_a_number_is_refused(backend):
    options, line = INTEGER_AS_NUMBER
    with pytest.raises(ipopt_options.OptionError) as caught:
        solve(backend, options)
    assert str(caught.value) == line


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_value_no_ipopt_type_holds_is_named(backend):
    with pytest.raises(TypeError, match=r"IPOPT option 'tol': value \[1e-08\] must be a str, int or float"):
        solve(backend, {"tol": [1e-8]})


@pytest.mark.parametrize("backend", BACKENDS)
def test_good_options_still_act(backend):
    capped = solve(backend, {"max_iter": 2})
    assert capped.solver.termination_condition == pyo.TerminationCondition.maxIterations


def test_nlpsol_without_the_c_interface_names_the_option(monkeypatch, capfd):
    """With CasADi's library unusable for the C interface nothing is checked beforehand: nlpsol's own
    refusal is translated (its message, and what IPOPT printed)."""
    monkeypatch.setattr(ipopt_c, "unusable", lambda: "hidden for the test")
    with pytest.raises(ipopt_options.OptionError, match=r"^IPOPT rejected option no_such_option=1: no such option$"):
        solve("casadi", {"no_such_option": 1})
    with pytest.raises(ipopt_options.OptionError,
                       match=re.escape("IPOPT rejected option tol=-1.0: not a valid setting: tol is a real number")):
        solve("casadi", {"tol": -1.0})
    assert capfd.readouterr().out == ""


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_strangers_ipopt_opt_is_not_read(backend, tmp_path, monkeypatch, capfd):
    """IPOPT reads ./ipopt.opt unless told not to: a bad line there failed every solve with 'Invalid
    Option', and a good one would change every answer unseen.  It is named once on stderr, not read."""
    (tmp_path / "ipopt.opt").write_text("max_iter 1\nno_such_option 3\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(ipopt_options, "_IGNORED_SHOWN", False)
    res = solve(backend, {})
    assert res.solver.termination_condition == pyo.TerminationCondition.optimal
    assert abs(pyo.value(res.solver.objective) - 17.0140173) < 1e-6   # HS 71's optimum (models.hs071)
    err = capfd.readouterr().err
    assert err.count("ipopt.opt is not read") == 1


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_named_option_file_is_read_and_its_bad_line_named(backend, tmp_path):
    good = tmp_path / "good.opt"
    good.write_text("# two iterations\nmax_iter 2\n")
    assert solve(backend, {"option_file_name": str(good)}).solver.termination_condition == \
        pyo.TerminationCondition.maxIterations
    bad = tmp_path / "bad.opt"
    bad.write_text("tol 1e-6\n\nmu_strategy adaptiv   # a typo\n")
    with pytest.raises(ipopt_options.OptionError) as caught:
        solve(backend, {"option_file_name": str(bad)})
    assert str(caught.value) == (f"IPOPT option file {bad}, line 3: IPOPT rejected option mu_strategy='adaptiv': "
                                 "not a valid setting: mu_strategy is one of monotone, adaptive (default monotone)")


def test_a_mission_solve_passes_the_refusal_on(capfd):
    """Through Mission.solve (what a script calls), the same line."""
    import emodel
    from emodel.mission.library import build_mission

    ms = build_mission("max_range", emodel.load_aircraft("bwb6"), nfe=6)
    ms.fix_topology(NS=12, NP=16)
    with pytest.raises(ValueError, match=r"^IPOPT rejected option bound_push=0.0: not a valid setting: "
                                         r"bound_push is a real number, 0 < bound_push <= \+inf"):
        ms.solve(options={"bound_push": 0.0}, mesh="fixed")
    assert backends.DEFAULT_BACKEND == "ipopt"


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_option_files_number_out_of_range_is_named_as_such_not_as_a_wrong_type(backend, tmp_path):
    # a word is read as an integer first (IPOPT reads by the option's type): "-1" for the real option tol
    # is refused as a wrong type, then as the number -1.0 for its range; the range is the reason to give
    bad = tmp_path / "bad.opt"
    bad.write_text("tol -1\n")
    with pytest.raises(ipopt_options.OptionError) as caught:
        solve(backend, {"option_file_name": str(bad)})
    assert str(caught.value) == (f"IPOPT option file {bad}, line 1: IPOPT rejected option tol=-1.0: not a valid "
                                 "setting: tol is a real number, 0 < tol <= +inf (default 1e-08)")


def test_command_line_words_are_read_by_their_options_type():
    # what `--ipopt NAME=VALUE` gives: IPOPT's own types (tol a number even when written "1")
    read = backends.read_options({"tol": "1", "max_iter": "300", "mu_strategy": "adaptive", "mu_init": "1e-3"})
    assert read == {"tol": 1.0, "max_iter": 300, "mu_strategy": "adaptive", "mu_init": 1e-3}
    assert [type(read[k]) for k in ("tol", "max_iter", "mu_strategy")] == [float, int, str]
    with pytest.raises(ipopt_options.OptionError, match="IPOPT rejected option max_iter=2.5: wrong type"):
        backends.read_options({"max_iter": "2.5"})
