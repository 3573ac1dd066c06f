"""The studies on a Dask cluster: :func:`connect` to a running scheduler, and how a worker builds its
copy of a mission (:func:`mission_recipe`).

The cluster itself (tasks, replicas, the state each task carries) is
:mod:`emodel.parallel.cluster`, which knows no mission; this module tells it how to build one again:
from the mission's source (a ready name, or a mission file by its absolute path, which the workers
must see at that path), its aircraft (with the cell, the ESC model and the design box of the study),
and each phase's transcription, exactly as ``emodel.studies.campaign_design.standalone`` builds a
campaign's mission again on its own.  A mission built another way (by hand, in a script) has no
source: its point solves run in the calling process, as with ``jobs=1``.

    from emodel.studies.cluster import connect
    with connect("tcp://127.0.0.1:8786") as cluster:
        out = design("max_range", jobs=cluster)          # the point solves on the cluster's workers
"""
from __future__ import annotations

import functools
import os

from emodel.parallel.cluster import Cluster, ClusterError

__all__ = ["Cluster", "ClusterError", "connect", "mission_recipe", "rebuild_mission"]


def rebuild_mission(source, aircraft, dynamic, transcription, solver=None):
    """On a worker: the mission ``source`` for ``aircraft`` (which carries the ESC model), each phase on
    its entry of ``transcription`` (emodel.mission.transcription.phases), solving with ``solver`` (its
    SolverSettings)."""
    from emodel.mission.library import build_mission
    from emodel.mission.transcription import copy_phases

    ms = build_mission(source, aircraft, dynamic=dynamic, solver=solver)
    copy_phases(ms, transcription)
    return ms


def mission_recipe(ms):
    """A picklable ``recipe()`` that builds ``ms`` again, or None for a mission without a source."""
    from emodel.mission.library import READY
    from emodel.mission.transcription import phases

    source = getattr(ms, "source", None)
    if source is None or not hasattr(ms, "phases"):
        return None
    if source not in READY:
        source = os.path.abspath(source)   # a worker's working folder is not this one's
    return functools.partial(rebuild_mission, source, ms.aircraft, bool(getattr(ms, "dynamic", False)),
                             phases(ms), ms.solver)


def connect(address: str, *, timeout: float = 20.0) -> Cluster:
    """The workers of the Dask scheduler at ``address``, for ``jobs=`` of the studies and
    ``executor=cluster.executor()`` of a sweep (ClusterError if it cannot be reached or has none)."""
    return Cluster(address, mission_recipe, timeout=timeout)
