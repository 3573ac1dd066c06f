"""No tramp parameters (STYLE.md, issue 20): a setting of the aircraft, the ESC model, travels inside the
aircraft (``Aircraft.with_esc_model``), not through the signatures of the modules it passes.  Only the
public functions a user calls take ``esc_model=``, and each turns it into the aircraft's at once."""
from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import warnings
from pathlib import Path

import emodel

ROOT = Path(emodel.__file__).resolve().parents[1]

# what users call with esc_model= today (emodel's top-level names and the CLI's --esc-model, which
# emodel.cli.options.aircraft puts into the aircraft): the boundary, where it goes into the aircraft
BOUNDARY = {"emodel.mission.mission.Mission", "emodel.mission.campaign.Campaign",
            "emodel.mission.library.build_mission", "emodel.mission.campaign_files.build_campaign",
            "emodel.studies.design.design", "emodel.studies.mission_sweep.mission_sweep",
            "emodel.studies.pareto.pareto_front",
            "emodel.steady.steady_state", "emodel.steady.cruise_optimum", "emodel.steady.design_topology"}


def _modules():
    with warnings.catch_warnings():   # emodel.topology: the old name of emodel.search, which says so
        warnings.simplefilter("ignore", DeprecationWarning)
        return [importlib.import_module(info.name) for info in pkgutil.walk_packages(emodel.__path__, "emodel.")
                if info.name != "emodel.__main__"]   # importing it runs the command line


def _own(module):
    """(qualified name, object) of the functions and classes ``module`` defines, and of their methods."""
    for name, obj in vars(module).items():
        if getattr(obj, "__module__", None) != module.__name__ or not callable(obj):
            continue
        yield f"{module.__name__}.{name}", obj
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                member = getattr(member, "__func__", member)   # a staticmethod's or classmethod's function
                if inspect.isfunction(member):
                    yield f"{module.__name__}.{name}.{attr}", member


def _takes(obj, parameter):
    try:
        return parameter in inspect.signature(obj).parameters
    except (TypeError, ValueError):   # a builtin without a signature
        return False


def test_only_the_public_boundary_takes_an_esc_model():
    taking = {name.removesuffix(".__init__") for module in _modules() for name, obj in _own(module)
              if _takes(obj, "esc_model")}
    assert taking == BOUNDARY, f"esc_model= is a setting of the aircraft; these take it besides the public " \
                               f"boundary: {sorted(taking - BOUNDARY)}"
    public = {id(getattr(emodel, name)) for name in emodel.__all__}
    for name in BOUNDARY:
        module, attribute = name.rsplit(".", 1)
        assert id(getattr(importlib.import_module(module), attribute)) in public, f"{name} is not emodel's"


def test_no_component_has_an_esc_model_option():
    configs = {name: obj.CONFIG for module in _modules() if module.__name__.startswith("emodel.components.")
               for name, obj in _own(module) if inspect.isclass(obj) and hasattr(obj, "CONFIG")}
    # the walk sees the components' options (the propulsion takes its aircraft, the ESC its parameters) ...
    assert "aircraft" in configs["emodel.components.propulsion.PropulsionData"]
    assert "esc" in configs["emodel.components.esc_motor.EscMotorData"]
    # ... and none of them is a second way to say the ESC model: it is aircraft.esc.model
    offending = {name: key for name, config in configs.items() for key in ("esc_model", "model") if key in config}
    assert offending == {}


def _fills_a_table(call):
    """``dict(esc_model=...)``, ``row.update(esc_model=...)``: a keyword that names an entry, not a parameter."""
    func = call.func
    return (isinstance(func, ast.Name) and func.id == "dict") or (isinstance(func, ast.Attribute)
                                                                  and func.attr == "update")


def test_nothing_in_emodel_or_the_ready_missions_passes_an_esc_model_on():
    # the boundary turns esc_model= into the aircraft's; a call that hands it on is the tramp coming back
    files = sorted((ROOT / "emodel").rglob("*.py")) + sorted((ROOT / "missions").rglob("*.py"))
    assert len(files) > 50
    calls = [f"{path.relative_to(ROOT)}:{node.lineno}" for path in files
             for node in ast.walk(ast.parse(path.read_text(), filename=str(path)))
             if isinstance(node, ast.Call) and not _fills_a_table(node)
             and any(k.arg == "esc_model" for k in node.keywords)]
    assert calls == []


# -- the solver settings (issue 20): the backend and the IPOPT options travel inside the problem ------------
# (Problem.solver, an emodel.solver.SolverSettings), so between the command line and the solve no function
# takes them.  What takes a backend outside emodel.solver: a problem's own solve (this solve's choice, laid
# over the problem's settings) and the setter of its settings.
BACKEND_BOUNDARY = {"emodel.mission.mission.Mission.solve", "emodel.mission.mission.Mission.solve_outcome",
                    "emodel.mission.campaign.Campaign.solve", "emodel.mission.problem.Problem.use_solver",
                    "emodel.mission.campaign.Campaign.use_solver", "emodel.mission.problem.Problem._solving_with"}
# What takes solver=: where a problem is built (the public functions and classes a user calls, and the one
# wrap of a user's build function), and where it is built again in another process (a sweep's worker, a
# cluster's worker).  pareto._search is pareto_front's body (it runs twice: with and without the
# temperature), CellFront the constructor of the campaign it searches.
SOLVER_BOUNDARY = {"emodel.mission.mission.Mission", "emodel.mission.campaign.Campaign",
                   "emodel.mission.library.build_mission", "emodel.mission.campaign_files.build_campaign",
                   "emodel.studies.design.design",
                   "emodel.studies.design.refine_choice", "emodel.studies.cells.design_cells",
                   "emodel.studies.cells.design_campaign_cells", "emodel.studies.pareto.pareto_front",
                   "emodel.studies.campaign_design.campaign_design", "emodel.studies.mission_sweep.mission_sweep",
                   "emodel.studies.campaign_design.built_with",
                   "emodel.studies.mission_sweep.solve_point", "emodel.studies.mission_sweep.cached_mission",
                   "emodel.studies.cluster.rebuild_mission",
                   "emodel.studies.pareto._search", "emodel.studies.pareto.CellFront"}


def _taking(parameter):
    return {name.removesuffix(".__init__") for module in _modules() for name, obj in _own(module)
            if _takes(obj, parameter) and not name.startswith("emodel.solver.")}


def test_only_a_problems_solve_and_its_settings_take_a_backend():
    taking = _taking("backend")
    assert taking == BACKEND_BOUNDARY, f"the backend travels in the problem's solver settings; these take it " \
                                       f"besides: {sorted(taking - BACKEND_BOUNDARY)}"


def test_solver_settings_are_taken_only_where_a_problem_is_built():
    taking = _taking("solver")
    assert taking == SOLVER_BOUNDARY, f"solver= is taken where a problem is built; these take it besides: " \
                                      f"{sorted(taking - SOLVER_BOUNDARY)}"


def test_nothing_outside_the_solver_hands_a_backend_on_but_a_problems_own_solve():
    # the calls with backend= outside emodel/solver: a problem's IPOPT run (its settings' backend), a
    # campaign's missions solved one by one with the campaign's settings, and the command line's
    # `translate` (a plain Pyomo model, no problem to carry settings)
    files = [p for p in sorted((ROOT / "emodel").rglob("*.py")) if "solver" not in p.relative_to(ROOT).parts]
    calls = sorted({str(path.relative_to(ROOT)) for path in files
                    for node in ast.walk(ast.parse(path.read_text(), filename=str(path)))
                    if isinstance(node, ast.Call) and not _fills_a_table(node)
                    and any(k.arg == "backend" for k in node.keywords)
                    and not (isinstance(node.func, ast.Attribute) and node.func.attr in ("of", "over", "use_solver"))})
    assert calls == ["emodel/cli/solve.py", "emodel/mission/campaign.py", "emodel/mission/mission.py"]


def test_a_study_solves_with_its_problems_settings(monkeypatch):
    # where the settings go: every IPOPT run of a study of a mission built with solver="casadi" and an option
    # uses them (the plugin's solve sees the backend and the option), none falls back to the default
    from emodel.solver.plugin import EmodelIpopt
    from emodel.studies.design import DesignProblem, integer_design

    seen = []
    original = EmodelIpopt.solve

    def spy(self, model, *args, **kwargs):
        seen.append((kwargs.get("backend"), (kwargs.get("options") or {}).get("max_iter")))
        return original(self, model, *args, **kwargs)

    monkeypatch.setattr(EmodelIpopt, "solve", spy)
    ac = emodel.load_aircraft("bwb6")
    ms = emodel.build_mission("max_range", ac, nfe=10, mesh="fixed", solver="casadi").use_solver(
        options={"max_iter": 900})
    problem = DesignProblem(ms)
    problem.box = {"NS": (11, 12), "NP": (15, 16)}
    result = integer_design(ms, progress=False, problem=problem)
    assert result.point is not None
    assert seen and set(seen) == {("casadi", 900)}, sorted(set(seen))
