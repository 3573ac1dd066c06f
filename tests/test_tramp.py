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
