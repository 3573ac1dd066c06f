"""Missions: phases, linkage, objectives, initialisation, results (MODEL.md s.6-8)."""
from emodel.mission.mission import Mission
from emodel.mission.phase import Phase
from emodel.mission.result import Result

__all__ = ["Mission", "Phase", "Result"]
