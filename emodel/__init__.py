"""emodel: battery-pack topology and trajectory optimisation for small electric aircraft.

What the command line does, from Python::

    ac = emodel.load_aircraft("bwb6")
    emodel.build_mission("max_range", ac, NS=10, NP=6).solve()          # solve
    emodel.design("max_range", ac)                                       # design
    emodel.design_cells(build, ac, ["NCR18650B", "INR21700-P42A"],       # design --cells
                        limits=emodel.PackLimits(max_mass=12.0))
    emodel.sweep("max_range", ac, ns=range(2, 17), np_=range(1, 17))     # sweep
    emodel.pareto_front(ac, ["max_range", "climb"])                      # pareto
    emodel.campaign_design(emodel.build_campaign("range_with_climb_and_reserve", ac))   # campaign

``emodel.Mission`` and ``emodel.Campaign`` write problems of one's own.  The names of the missions,
campaigns, studies and sweep files are imported on first use, so ``import emodel`` stays small (no
pandas, no matplotlib, no study).

Importing emodel registers the Pyomo solver ``SolverFactory('emodel_ipopt')``
and the transformation ``TransformationFactory('emodel.trapezoidal')``.  It does
not import ``pyomo.environ`` (:mod:`emodel.pyo`): a script that uses Pyomo's
plugins (its solver interfaces, writers, GDP, ...) imports it itself.
"""
import importlib

import emodel.dae  # noqa: F401  (registers emodel.trapezoidal)
import emodel.solver  # noqa: F401  (registers emodel_ipopt)
from emodel.params import (  # parameter sets (issue 3)
    Aircraft, Airframe, Cell, Design, DuctedFan, ESC, Environment, Motor, ParameterError, cell_catalogue,
    load_aircraft, load_cell,
)
from emodel.steady import cruise_optimum, design_topology, steady_state  # (issue 3)
from emodel.version import __version__  # noqa: F401

# name -> (module, attribute): imported when first asked for (module __getattr__, PEP 562)
_ON_FIRST_USE = {
    "Mission": ("emodel.mission.mission", "Mission"),
    "Phase": ("emodel.mission.phase", "Phase"),
    "MissionError": ("emodel.mission.phase", "MissionError"),
    "Result": ("emodel.mission.result", "Result"),
    "build_mission": ("emodel.mission.library", "build_mission"),
    "ready_missions": ("emodel.mission.library", "ready_missions"),
    "MissionFileError": ("emodel.mission.library", "MissionFileError"),
    "Transcription": ("emodel.mission.transcription", "Transcription"),
    "MeshSettings": ("emodel.mission.refinement", "MeshSettings"),
    "SolverSettings": ("emodel.solver.settings", "SolverSettings"),
    "Campaign": ("emodel.mission.campaign", "Campaign"),
    "CampaignError": ("emodel.mission.campaign", "CampaignError"),
    "CampaignResult": ("emodel.mission.campaign", "CampaignResult"),
    "build_campaign": ("emodel.mission.campaign_files", "build_campaign"),
    "ready_campaigns": ("emodel.mission.campaign_files", "ready_campaigns"),
    "design": ("emodel.studies.design", "design"),
    "sweep": ("emodel.studies.mission_sweep", "mission_sweep"),
    "design_cells": ("emodel.studies.cells", "design_cells"),
    "design_campaign_cells": ("emodel.studies.cells", "design_campaign_cells"),
    "pareto_front": ("emodel.studies.pareto", "pareto_front"),
    "campaign_design": ("emodel.studies.campaign_design", "campaign_design"),
    "PackLimits": ("emodel.studies.pack_limits", "PackLimits"),
    "read_sweep": ("emodel.search.sweep_file", "read_sweep"),
    "load_solution": ("emodel.search.sweep_file", "load_solution"),
    "SweepFileError": ("emodel.search.sweep_file", "SweepFileError"),
}

__all__ = [
    "Aircraft", "Airframe", "Cell", "Design", "DuctedFan", "ESC", "Environment", "Motor", "ParameterError",
    "cell_catalogue", "load_aircraft", "load_cell", "cruise_optimum", "design_topology", "steady_state",
    *_ON_FIRST_USE,
]


def __getattr__(name):
    try:
        module, attribute = _ON_FIRST_USE[name]
    except KeyError:
        raise AttributeError(f"module 'emodel' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value
    return value


def __dir__():
    return sorted({*globals(), *_ON_FIRST_USE})
