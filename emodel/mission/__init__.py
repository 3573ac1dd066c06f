"""Missions and campaigns: phases, linkage, objectives, initialisation, results and their checks,
the formulation a mission prints (describe), the ready missions and mission files (library), and
campaigns, several missions sharing one pack, with their files (MODEL.md s.6-8); what a mission and
a campaign share (problem: the design, the starts, the answer's contract), the transcription a study
asks of them (transcription) and the refinement of their meshes (refinement)."""
from emodel.mission.campaign import Campaign
from emodel.mission.mission import Mission
from emodel.mission.phase import Phase
from emodel.mission.result import Result

__all__ = ["Campaign", "Mission", "Phase", "Result"]
