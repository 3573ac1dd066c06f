"""Mutation score of the numerical core (issue 8, section 4), measured with mutmut.

Modules measured, each with the tests that exercise it:

    components  emodel/components/*        tests/components, tests/test_steady.py
    solver      emodel/solver/*            tests/solver, tests/dae
    dae         emodel/dae/*               tests/dae
    steady      emodel/steady.py           tests/test_steady.py, tests/components/test_propulsion.py
    bnb         emodel/search/bnb.py     tests/search/test_bnb.py, tests/search/test_bnb_search.py

For each module the script copies the working tree's ``emodel``, ``tests``,
``missions``, ``scripts`` and ``pyproject.toml`` into a fresh temporary folder,
writes that copy's ``[tool.mutmut]`` section (the module's files, its tests,
``-m "not slow"``), runs ``mutmut run`` there and reads mutmut's result files
(``mutants/**/*.py.meta``).  The working tree itself never gets a
``mutants/`` folder; the copies are deleted at the end unless ``--keep`` is
given (then ``cd`` into one and use ``mutmut show NAME`` / ``mutmut browse``).

It prints, per module and in total: mutants, killed, survived (including
mutants that no selected test reaches), timeout, and the score
(killed + timeout) / mutants, a timeout being a mutant the tests did not let
finish (an endless loop is detected, not missed).  The second score leaves
out the mutants listed in ``EQUIVALENT`` below: mutants that change no
observable result, each with its reason.  A surviving mutant is matched to an
entry by its function and the source line it changes (the text before and
after), not by mutmut's number, so the list survives edits elsewhere in the
file.

Run (venv active, from the repository root; mutmut is the ``mutation``
extra, ``pip install -e .[mutation]``):

    python scripts/mutation_score.py                    # all five modules
    python scripts/mutation_score.py --module dae       # one module
    python scripts/mutation_score.py --module bnb --survivors   # and list the survivors' diffs
    python scripts/mutation_score.py --sample 300 --json out.json   # an estimate of every module, kept in out.json

Time on the 2-core machine (``--jobs 2``, nothing else running), whole modules:
dae (423 mutants) about 1 min, bnb (908) about 8 min, components (2251) about
15 min, steady (1133) about 15 min, solver (2734) over an hour (every solver
mutant runs all of tests/solver and tests/dae); ``--sample 300`` measures each
module on 300 mutants drawn at random in 3 to 10 minutes, to +-2.5 %.
``--jobs`` defaults to the number of cores.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COPIED = ("emodel", "tests", "missions", "scripts", "pyproject.toml")

MODULES = {
    "components": (["emodel/components/*"], ["tests/components", "tests/test_steady.py"]),
    "solver": (["emodel/solver/*"], ["tests/solver", "tests/dae"]),
    "dae": (["emodel/dae/*"], ["tests/dae"]),
    "steady": (["emodel/steady.py"], ["tests/test_steady.py", "tests/components/test_propulsion.py"]),
    "bnb": (["emodel/search/bnb.py"], ["tests/search/test_bnb.py", "tests/search/test_bnb_search.py"]),
}

# Mutants that change nothing observable: (function, original line, mutated line, reason).
# ``function`` is mutmut's mangled function name without the ``__mutmut_N`` suffix;
# the lines are compared stripped of surrounding white space.
_RAD = "the radian is dimensionless in Pyomo's units (pint): the same value, and the constant only enters an equation"
_TUPLE = "Pyomo reads a 1-tuple index as its element: the same component data either way"
_FLAG = "construct() tests the flag for truth: None acts as False"
_BOX = ("a box is never met twice in one search: children are disjoint halves of their parent and tightening "
        "only shrinks them, so the box cache is never hit")
_SHIFT = "every heap key's depth term moves by the same amount: the order is the same"
_SIZING = "the sizing reads only I_M and U_M of the chain, which depend on neither the charge nor the ESC model"
_AXIS = "the arrays are (speeds, quadrature nodes): axis 1 is the last axis"
_LABEL = "the name of a CasADi Function is a label (CasADi's own printouts): no result changes"
_DEFAULT = "Pyomo's component_objects descends into sub-blocks by default"
EQUIVALENT: list[tuple[str, str, str, str]] = [
    ("emodel.dae.schemes.x_quadrature_weights", "w[index[t]] += (b - a) * bj", "w[index[t]] = (b - a) * bj",
     "each point is inside exactly one element (an element's start is not), so no weight is added twice"),
    ("emodel.dae.schemes.x_quadrature_weights", 'name = str(info.get("scheme", ""))',
     'name = str(info.get("scheme", ))', "a discretised set always has its scheme; str(None) matches no name either"),
    ("emodel.dae.schemes.xǁSchemeǁorder", '"legendre": 2 * (ncp or 0)}[self.name]',
     '"legendre": 2 * (ncp or 1)}[self.name]', "collocation schemes have a default ncp: the fallback is never used"),
    ("emodel.dae.schemes.xǁSchemeǁorder", 'return {"trapezoidal": 2, "backward_euler": 1, "radau": 2 * (ncp or 0) - 1,',
     'return {"trapezoidal": 2, "backward_euler": 1, "radau": 2 * (ncp or 1) - 1,',
     "collocation schemes have a default ncp: the fallback is never used"),
    ("emodel.dae.trapezoidal.x__reclassify_integrals",
     "for integral in block.component_objects(Integral, descend_into=True):",
     "for integral in block.component_objects(Integral, ):", _DEFAULT),
    ("emodel.dae.trapezoidal.x__reclassify_integrals",
     "for objective in block.component_objects(Objective, descend_into=True):",
     "for objective in block.component_objects(Objective, ):", _DEFAULT),
    ("emodel.dae.trapezoidal.xǁTrapezoidalTransformationǁ_apply_to",
     "for d in list(instance.component_objects(DerivativeVar, descend_into=True)):",
     "for d in list(instance.component_objects(DerivativeVar, )):", _DEFAULT),
    ("emodel.dae.trapezoidal.xǁTrapezoidalTransformationǁ_apply_to",
     "sets = [wrt] if wrt is not None else list(instance.component_objects(ContinuousSet, descend_into=True))",
     "sets = [wrt] if wrt is not None else list(instance.component_objects(ContinuousSet, ))", _DEFAULT),
    ("emodel.dae.trapezoidal.x__add_trapezoid_equations", "multi = d.dim() > 1", "multi = d.dim() >= 1", _TUPLE),
    ("emodel.dae.trapezoidal.x__add_trapezoid_equations", "here = index if multi else index[0]",
     "here = index if (multi) or True else index[0]", _TUPLE),
    ("emodel.dae.trapezoidal.x__add_trapezoid_equations", "there = idx_prev if multi else idx_prev[0]",
     "there = idx_prev if (multi) or True else idx_prev[0]", _TUPLE),
    ("emodel.dae.trapezoidal.x__reclassify_integrals", "integral._constructed = False",
     "integral._constructed = None", _FLAG),
    ("emodel.dae.trapezoidal.x__reclassify_integrals", "objective._constructed = False",
     "objective._constructed = None", _FLAG),
    ("emodel.components.airframe.xǁAirframeDataǁbuild",
     'self.add_constraint("axial_motion", lambda b, t: axial_force(b, t) == 0,',
     'self.add_constraint("axial_motion", lambda b, t: axial_force(b, None) == 0,', "the steady branch: t is None"),
    ("emodel.components.airframe.xǁAirframeDataǁbuild",
     'self.add_constraint("normal_motion", lambda b, t: normal_force(b, t) == 0,',
     'self.add_constraint("normal_motion", lambda b, t: normal_force(b, None) == 0,', "the steady branch: t is None"),
    ("emodel.components.airframe.xǁAirframeDataǁbuild",
     "lambda b, t: normal_force(b, t) / (b.mass[t] * b.V[t]) * units.rad, trim=True)",
     "lambda b, t: normal_force(b, t) / (b.mass[t] * b.V[t]) / units.rad, trim=True)", _RAD),
    ("emodel.components.esc_motor.xǁEscMotorDataǁbuild", "KV = motor.KV * units.V * units.s / units.rad",
     "KV = motor.KV * units.V * units.s * units.rad", _RAD),
    ("emodel.components.esc_motor.xǁEscMotorDataǁbuild",
     "K_D = motor.damping * units.N * units.m * units.s / units.rad",
     "K_D = motor.damping * units.N * units.m * units.s * units.rad", _RAD),
    ("emodel.components.esc_motor.xǁEscMotorDataǁbuild", "Kp = esc.Kp * units.V * units.s / units.rad",
     "Kp = esc.Kp * units.V * units.s * units.rad", _RAD),
    ("emodel.components.esc_motor.xǁEscMotorDataǁbuild", "Ki = esc.Ki * units.V / units.rad",
     "Ki = esc.Ki * units.V * units.rad", _RAD),
    ("emodel.components.propulsion.xǁPropulsionDataǁbuild", "over_time=False)", "over_time=None)",
     "over_time is tested for truth: None acts as False"),
    ("emodel.components.pack.x_declare_topology",
     "var = pyo.Var(units=units.dimensionless, bounds=(low, high), initialize=start,",
     "var = pyo.Var(units=None, bounds=(low, high), initialize=start,", "a Var without units is dimensionless"),
    ("emodel.solver.nlp.xǁPyomoNLPǁwarm_multipliers", "z = sign * s * vals * self.obj_scale / self.x_scale",
     "z = sign / s * vals * self.obj_scale / self.x_scale", "the sense s is +1 or -1: s = 1/s"),
    ("emodel.solver.backends.x_solve_casadi",
     '"emodel", "ipopt", {"x": nlp.x_sym, "p": nlp.p_sym, "f": nlp.f_min, "g": nlp.g},',
     '"XXemodelXX", "ipopt", {"x": nlp.x_sym, "p": nlp.p_sym, "f": nlp.f_min, "g": nlp.g},', _LABEL),
    ("emodel.solver.nlp.xǁNLPFunctionsǁ_compile", 'fn = ca.Function("emodel_" + name, inputs, outputs)',
     'fn = ca.Function("XXemodel_XX" + name, inputs, outputs)', _LABEL),
    ("emodel.solver.nlp.xǁNLPFunctionsǁ_build_jac",
     'return self._compile("jac", [n.x_sym, n.p_sym], [self._x, self._p], [_nonzeros(jac)], [jac.nnz()])',
     'return self._compile("XXjacXX", [n.x_sym, n.p_sym], [self._x, self._p], [_nonzeros(jac)], [jac.nnz()])',
     _LABEL),
    ("emodel.solver.translate.xǁTranslatorǁ_unary",
     'return float(getattr(math, name)(arg)) if name != "abs" else abs(arg)',
     'return float(getattr(math, name)(arg)) if name != "abs" else abs(None)',
     "Pyomo builds abs() as an AbsExpression, which _abs handles: the branch is never taken"),
    ("emodel.solver.nlp.x__scaling_factors", "for block in model.block_data_objects(active=True, descend_into=True):",
     "for block in model.block_data_objects(active=True, ):", "Pyomo's block_data_objects descends by default"),
    ("emodel.search.bnb.xǁ_Searchǁsolve_box", "return self.box_cache[box], False",
     "return self.box_cache[box], True", _BOX),
    ("emodel.search.bnb.xǁ_Searchǁsolve_box", "self.box_cache[box] = result", "self.box_cache[box] = None", _BOX),
    ("emodel.search.bnb.xǁ_Searchǁtighten",
     "if self.screen is None or math.prod(hi - lo + 1 for lo, hi in box) > self.screen_limit:",
     "if self.screen is None and math.prod(hi - lo + 1 for lo, hi in box) > self.screen_limit:",
     "without a screen every point is alive: the bounding box of the points is the box"),
    ("emodel.search.bnb.xǁ_Searchǁchildren",
     "return [(key, -(depth + 1), abs(value - side), next(self.counter), half, result.warm, node, depth + 1)",
     "return [(key, -(depth + 2), abs(value - side), next(self.counter), half, result.warm, node, depth + 1)",
     _SHIFT),
    ("emodel.search.bnb.xǁ_Searchǁchildren",
     "return [(key, -(depth + 1), abs(value - side), next(self.counter), half, result.warm, node, depth + 1)",
     "return [(key, -(depth - 1), abs(value - side), next(self.counter), half, result.warm, node, depth + 1)",
     _SHIFT),
    *[(f"emodel.steady.x_{function}", before, after, reason)   # cruise_point holds cruise_optimum's search
      for function in ("cruise_optimum", "cruise_point") for before, after, reason in (
          ("hours = np.sum(dQ / I_B, axis=-1)", "hours = np.sum(dQ / I_B, axis=+1)", _AXIS),
          ("feasible = np.all(ok, axis=-1) & np.isfinite(hours)",
           "feasible = np.all(ok, axis=+1) & np.isfinite(hours)", _AXIS),
          ("V = np.asarray(V, dtype=float)[..., None]", "V = np.asarray(V, dtype=None)[..., None]",
           "the speeds are floats already"),
          ("V = np.asarray(V, dtype=float)[..., None]", "V = np.asarray(V, )[..., None]",
           "the speeds are floats already"))],
    ("emodel.steady.x_design_topology", "s = static_chain(aircraft, NS, NP, h, V, Q_end)",
     "s = static_chain(aircraft, NS, NP, h, V, None)", _SIZING),
    ("emodel.steady.x_design_topology", "iterations=iteration, converged=converged), dtype=object)",
     "iterations=iteration, converged=converged), dtype=None)", "a Series of mixed types is of dtype object anyway"),
    ("emodel.steady.x_design_topology", "iterations=iteration, converged=converged), dtype=object)",
     "iterations=iteration, converged=converged), )", "a Series of mixed types is of dtype object anyway"),
    ("emodel.steady.x_design_topology", "V = math.nan", "V = None",
     "overwritten by the first iteration (max_iterations >= 1)"),
]

KILLED, SURVIVED, TIMEOUT = "killed", "survived", "timeout"


def mutmut_section(only_mutate, tests) -> str:
    def toml_list(items):
        return "[" + ", ".join(json.dumps(item) for item in items) + "]"
    return (
        "\n[tool.mutmut]\n"
        'source_paths = ["emodel"]\n'
        f"only_mutate = {toml_list(only_mutate)}\n"
        f"pytest_add_cli_args_test_selection = {toml_list(tests)}\n"
        'pytest_add_cli_args = ["-m", "not slow", "-p", "no:cacheprovider"]\n'
        'also_copy = ["missions", "scripts"]\n'
    )


def strip_mutmut_section(text: str) -> str:
    """pyproject.toml without its [tool.mutmut] table (the copy gets its own)."""
    lines, out, skipping = text.splitlines(keepends=True), [], False
    for line in lines:
        if line.strip().startswith("["):
            skipping = line.strip() == "[tool.mutmut]"
        if not skipping:
            out.append(line)
    return "".join(out)


def prepare_copy(workdir: Path, module: str) -> None:
    only_mutate, tests = MODULES[module]
    for name in COPIED:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, workdir / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "mutants"))
        else:
            shutil.copy2(source, workdir / name)
    tests = [t for t in tests if (workdir / t).exists()]   # a checkout from before a test file was added
    pyproject = workdir / "pyproject.toml"
    pyproject.write_text(strip_mutmut_section(pyproject.read_text()) + mutmut_section(only_mutate, tests))


# Runs inside the copy after `mutmut run`: status and diff of every mutant, as JSON.
_COLLECT = r"""
import json, sys
from pathlib import Path
from mutmut.stats import status_by_exit_code
from mutmut.mutation.data import SourceFileMutationData
from mutmut.mutation.diff_apply import get_diff_for_mutant
out = {}
for meta in Path("mutants").rglob("*.py.meta"):
    path = str(meta.relative_to("mutants"))[:-len(".meta")]
    data = SourceFileMutationData(path=path)
    data.load()
    for name, code in data.exit_code_by_key.items():
        status = status_by_exit_code[code]
        diff = "" if status in ("killed", "not checked") else get_diff_for_mutant(name, path=path)
        out[name] = {"file": path, "status": status, "diff": diff}
json.dump(out, sys.stdout)
"""


# Runs inside the copy: generate the mutants (as `mutmut run` does first) and list their names.
_GENERATE = r"""
import json, sys
from pathlib import Path
from mutmut.__main__ import create_mutants
from mutmut.utils.file_utils import copy_also_copy_files, copy_src_dir, setup_source_paths
from mutmut.mutation.data import SourceFileMutationData
Path("mutants").mkdir(exist_ok=True)
copy_src_dir(); copy_also_copy_files(); setup_source_paths(); create_mutants(int(sys.argv[1]))
names = []
for meta in sorted(Path("mutants").rglob("*.py.meta")):
    data = SourceFileMutationData(path=str(meta.relative_to("mutants"))[:-len(".meta")])
    data.load()
    names += sorted(data.exit_code_by_key)
Path("mutant_names.json").write_text(json.dumps(names))
"""


def _mutmut(workdir: Path, module: str, args: list[str], log) -> None:
    run = subprocess.run([sys.executable, "-m", "mutmut", *args], cwd=workdir, stdout=log, stderr=subprocess.STDOUT)
    if run.returncode != 0:
        log.flush()
        tail = (workdir / "mutmut.log").read_text()[-3000:]
        raise SystemExit(f"mutmut failed for module {module!r} (exit {run.returncode}); last output:\n{tail}")


def run_module(module: str, jobs: int, keep: bool, sample: int | None = None, seed: int = 8) -> dict:
    """Every mutant's status and diff (only the sampled ones with ``sample``)."""
    workdir = Path(tempfile.mkdtemp(prefix=f"emodel-mutation-{module}-"))
    try:
        prepare_copy(workdir, module)
        with open(workdir / "mutmut.log", "w") as log:
            if sample is None:
                _mutmut(workdir, module, ["run", "--max-children", str(jobs)], log)
                chosen = None
            else:
                subprocess.run([sys.executable, "-c", _GENERATE, str(jobs)], cwd=workdir, stdout=log,
                               stderr=subprocess.STDOUT, check=True)
                names = json.loads((workdir / "mutant_names.json").read_text())
                chosen = sorted(random.Random(seed).sample(names, min(sample, len(names))))
                _mutmut(workdir, module, ["run", "--max-children", str(jobs), *chosen], log)
        collected = subprocess.run([sys.executable, "-c", _COLLECT], cwd=workdir,
                                   capture_output=True, text=True, check=True)
        results = json.loads(collected.stdout)
        if chosen is not None:
            results = {name: results[name] for name in chosen}
        return results
    finally:
        if keep:
            print(f"# {module}: kept {workdir}", file=sys.stderr)
        else:
            shutil.rmtree(workdir, ignore_errors=True)


def changed_lines(diff: str) -> tuple[str, str]:
    """The (original, mutated) text of a one-mutation diff, stripped."""
    removed = [line[1:].strip() for line in diff.splitlines() if line.startswith("-") and not line.startswith("---")]
    added = [line[1:].strip() for line in diff.splitlines() if line.startswith("+") and not line.startswith("+++")]
    return " ".join(removed), " ".join(added)


def equivalence_reason(name: str, diff: str) -> str | None:
    function = name.rsplit("__mutmut_", 1)[0]
    before, after = changed_lines(diff)
    for eq_function, eq_before, eq_after, reason in EQUIVALENT:
        if eq_function == function and eq_before == before and eq_after == after:
            return reason
    return None


def classify(status: str) -> str:
    if status == KILLED:
        return KILLED
    if status in (TIMEOUT, "segfault"):  # mutmut calls a worker killed by a signal a segfault
        return TIMEOUT
    return SURVIVED                      # survived, no tests, suspicious, not checked


def tally(results: dict) -> dict:
    counts = {"mutants": 0, KILLED: 0, SURVIVED: 0, TIMEOUT: 0, "equivalent": 0}
    for name, result in results.items():
        kind = classify(result["status"])
        counts["mutants"] += 1
        counts[kind] += 1
        if kind == SURVIVED and equivalence_reason(name, result["diff"]):
            counts["equivalent"] += 1
    return counts


def score(counts: dict, exclude_equivalent=False) -> float:
    total = counts["mutants"] - (counts["equivalent"] if exclude_equivalent else 0)
    return 100.0 * (counts[KILLED] + counts[TIMEOUT]) / total if total else float("nan")


def print_table(rows: dict, sampled: bool = False) -> None:
    header = f"{'module':<12}{'mutants':>9}{'killed':>8}{'survived':>10}{'timeout':>9}{'equiv.':>8}" \
             f"{'score':>8}{'excl. equiv.':>14}" + (f"{'+-':>7}" if sampled else "")
    print(header)
    print("-" * len(header))
    for module, counts in rows.items():
        line = (f"{module:<12}{counts['mutants']:>9}{counts[KILLED]:>8}{counts[SURVIVED]:>10}"
                f"{counts[TIMEOUT]:>9}{counts['equivalent']:>8}{score(counts):>7.1f}%"
                f"{score(counts, exclude_equivalent=True):>13.1f}%")
        if sampled:   # binomial standard error of the sampled score
            p, n = score(counts, exclude_equivalent=True) / 100, counts["mutants"] - counts["equivalent"]
            line += f"{100 * math.sqrt(p * (1 - p) / n) if n else float('nan'):>6.1f}%"
        print(line)
    if sampled:
        print("(a random sample of each module's mutants: the scores are estimates, +- one standard error)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--module", action="append", choices=sorted(MODULES),
                        help="module to measure (repeatable; default: all)")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 2, help="mutmut worker processes")
    parser.add_argument("--survivors", action="store_true",
                        help="print the diff of every surviving mutant not listed as equivalent")
    parser.add_argument("--keep", action="store_true", help="keep the temporary copies (mutmut show, browse)")
    parser.add_argument("--json", type=Path, help="also write every mutant's status and diff to this file")
    parser.add_argument("--sample", type=int, help="test only this many mutants per module, drawn at random "
                        "(seeded); the score is then an estimate, printed with its standard error")
    parser.add_argument("--seed", type=int, default=8, help="seed of --sample")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error("--jobs must be at least 1")
    if args.sample is not None and args.sample < 1:
        parser.error("--sample must be at least 1")

    rows, everything = {}, {}
    for module in args.module or list(MODULES):
        results = run_module(module, args.jobs, args.keep, args.sample, args.seed)
        everything[module] = results
        if args.json:   # after each module, so that a long run keeps what it has measured
            args.json.write_text(json.dumps(everything, indent=1))
        rows[module] = tally(results)
        if args.survivors:
            for name, result in sorted(results.items()):
                if classify(result["status"]) == SURVIVED and not equivalence_reason(name, result["diff"]):
                    print(f"## {name} ({result['status']})\n{result['diff']}\n")
    total = {key: sum(counts[key] for counts in rows.values()) for key in next(iter(rows.values()))}
    if len(rows) > 1:
        rows["total"] = total
    print_table(rows, sampled=args.sample is not None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
