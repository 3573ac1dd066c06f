"""The transcription a user asks of a mission (issue 20): one value object for the starting mesh
(``nfe``), the scheme (``scheme``, ``ncp``) of every phase and how ``solve`` refines the mesh
(``mesh``, ``mesh_tol``), instead of five keywords handed down through every study.

A :class:`Transcription` is what is asked: each field None leaves the mission's own (its file's
choice per phase, its MeshSettings).  A study turns its keywords into one at its boundary and hands
it to where the missions are built (``build_mission(..., transcription=...)``, a sweep's workers, a
Pareto front's campaign).  What a built mission has, phase by phase, is :func:`phases` (the reports'
``transcription`` entries) and is carried to a mission built again elsewhere by :func:`copy_phases`.
"""
from __future__ import annotations

from dataclasses import dataclass

from emodel.mission.phase import MissionError

__all__ = ["Transcription", "copy_phases", "phases"]


@dataclass(frozen=True)
class Transcription:
    """``nfe``: elements of every phase's starting mesh; ``scheme``, ``ncp``: every phase's scheme
    (emodel.dae.schemes) and its collocation points; ``mesh``: 'auto' or 'fixed' (or MeshSettings),
    ``mesh_tol``: the refinement's tolerance (emodel.mission.refinement.MeshSettings).  None: the
    mission's own."""

    nfe: int | None = None
    scheme: str | None = None
    ncp: int | None = None
    mesh: object = None
    mesh_tol: float | None = None

    def __post_init__(self):
        from emodel.dae import schemes
        from emodel.mission.refinement import MeshSettings

        if self.ncp is not None and self.scheme is not None and not schemes.scheme(self.scheme).collocation:
            raise MissionError(f"ncp is for the collocation schemes (radau, legendre), not {self.scheme!r}")
        if self.mesh is not None or self.mesh_tol is not None:   # a bad mode or tolerance fails here, unsolved
            try:
                MeshSettings.of(self.mesh, tol=self.mesh_tol)
            except ValueError as exc:
                raise MissionError(str(exc)) from None

    @classmethod
    def of(cls, value=None, **fields) -> "Transcription":
        """From None (the mission's own), a Transcription or a dict of its fields, with the ``fields``
        given (not None) laid over."""
        if value is None:
            base = {}
        elif isinstance(value, cls):
            base = value.given()
        elif isinstance(value, dict):
            base = dict(value)
        else:
            raise TypeError(f"a transcription is an emodel.mission.Transcription, a dict of its fields or None, "
                            f"got {type(value).__name__}")
        return cls(**{**base, **{k: v for k, v in fields.items() if v is not None}})

    def given(self) -> dict:
        """The fields asked for (not None), by name."""
        return {k: v for k, v in (("nfe", self.nfe), ("scheme", self.scheme), ("ncp", self.ncp),
                                  ("mesh", self.mesh), ("mesh_tol", self.mesh_tol)) if v is not None}

    def of_phases(self) -> dict:
        """The fields for every phase (``nfe``, ``scheme``, ``ncp``) asked for."""
        return {k: v for k, v in self.given().items() if k in ("nfe", "scheme", "ncp")}

    def apply(self, mission) -> None:
        """Set what is asked on ``mission`` (before it is discretised: Mission.set_transcription)."""
        if self.given():
            mission.set_transcription(**self.given())

    def mesh_settings(self, default):
        """The MeshSettings of a solve: ``mesh`` (or ``default``: a mission's MeshSettings or a mode)
        with ``mesh_tol``."""
        from emodel.mission.refinement import MeshSettings

        return MeshSettings.of(default if self.mesh is None else self.mesh, tol=self.mesh_tol)


def phases(mission, *, nodes=False) -> list[dict]:
    """Each phase's transcription as the reports give it: {'phase', 'scheme', 'nfe', 'ncp'} (and the
    collocation ``nodes`` if asked)."""
    return [{"phase": p.name, "scheme": p.scheme, "nfe": p.nfe, "ncp": p.ncp, **({"nodes": p.nodes} if nodes else {})}
            for p in mission.phases]


def copy_phases(mission, entries) -> None:
    """Set each phase of ``mission`` (not yet discretised) to the scheme and starting mesh of the
    matching entry of :func:`phases` (of the same mission built elsewhere)."""
    for phase, entry in zip(mission.phases, entries):
        phase.set_transcription(nfe=entry["nfe"], scheme=entry["scheme"], ncp=entry["ncp"])
