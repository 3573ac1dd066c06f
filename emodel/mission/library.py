"""Finding and building missions: the ready ones by name, a user's file by path.

The ready missions are the files of the ``missions/`` folder that ships next to
the ``emodel`` package.  They are loaded from that location under private
module names, never by ``import missions``, so a ``missions/`` folder in the
user's working directory cannot shadow them.

A mission file defines ``build(aircraft, *, NS=None, NP=None, dynamic=False)
-> emodel.mission.Mission`` (it may take more keyword arguments, e.g. ``nfe``,
with defaults).  The mesh and the scheme are chosen after ``build``
(``Mission.set_transcription``), and the ESC model and the cells' temperature
travel inside the aircraft (``Aircraft.with_esc_model``, ``with_thermal``), so a
mission file need not know about them (an older file's ``esc_model=None`` is
left at None: the aircraft's).  Everything that can go wrong with a file (a
syntax error, an import error, no ``build``, a ``build`` with the wrong
signature, one that raises, calls ``sys.exit`` or returns something that is not
a Mission, a mission without exactly one objective) is a
:class:`MissionFileError` whose message is one line naming the file.

A relative path named while a user's file runs (``campaign.add("leg.py")``,
``build_mission("leg.py", ...)`` in a mission or campaign file) is the file beside
that file, never one of the working folder: :func:`locate`.
"""
from __future__ import annotations

import contextlib
import contextvars
import hashlib
import importlib.util
import inspect
import sys
import traceback
from pathlib import Path

from emodel.mission.phase import MissionError

__all__ = ["MissionFileError", "READY", "ready_missions", "locate", "running", "stopped", "mission_source",
           "load_mission_module", "build_mission"]

PAPER_TASKS = ("max_range", "min_capacity", "climb")
_READY_DIR = Path(__file__).resolve().parents[2] / "missions"
BUILD_SIGNATURE = "build(aircraft, *, NS=None, NP=None, dynamic=False)"


class MissionFileError(MissionError):
    """A mission name or file that cannot give a Mission (one line, naming the file)."""


def ready_missions() -> dict[str, Path]:
    """Name -> file of every ready mission (the .py files of the shipped missions/ folder)."""
    if not _READY_DIR.is_dir():
        return {}
    files = [p for p in _READY_DIR.glob("*.py") if not p.stem.startswith("_")]
    # the paper's three tasks first, in its order, then the others by name
    order = {name: k for k, name in enumerate(PAPER_TASKS)}
    return {p.stem: p for p in sorted(files, key=lambda p: (order.get(p.stem, len(order)), p.stem))}


READY = tuple(ready_missions())


# The folder of the user's file that is running (loaded or building), for locate().
_RUNNING_FILE_DIR: contextvars.ContextVar = contextvars.ContextVar("running_file_dir", default=None)


@contextlib.contextmanager
def running(path: Path):
    """While a user's file at ``path`` runs: relative files it names are beside it (:func:`locate`)."""
    token = _RUNNING_FILE_DIR.set(path.resolve().parent)
    try:
        yield
    finally:
        _RUNNING_FILE_DIR.reset(token)


def locate(name_or_path) -> str:
    """A ready mission's name as it is, or a mission file's path as it will be read: a relative path
    named while a user's mission or campaign file runs is beside that file (so it runs from any
    folder, and a stranger's file of the same name in the working folder is never taken)."""
    text = str(name_or_path)
    base = _RUNNING_FILE_DIR.get()
    if not text or text in ready_missions() or base is None or Path(text).is_absolute():
        return text
    return str(base / text)


def _resolve(name_or_path) -> tuple[str, Path]:
    """(label, file) of a ready mission's name or a mission file's path."""
    text = locate(name_or_path)
    ready = ready_missions()
    if text in ready:
        return text, ready[text]
    if not text.strip():
        raise MissionFileError(f"the mission name is empty; give a ready mission ({', '.join(ready)}) or a "
                               "mission .py file")
    path = Path(text)
    if text.endswith(".py") or "/" in text or path.exists():
        if path.is_dir():
            raise MissionFileError(f"{text} is a folder; give a mission .py file or a ready mission name")
        if not path.is_file():   # a FIFO or a device is never read: it would block, or never end
            raise MissionFileError(f"{text} is not a regular file; give a mission .py file" if path.exists()
                                   else f"mission file not found: {text}")
        return str(path), path
    raise MissionFileError(f"unknown mission {text!r}; ready missions: {', '.join(ready)} "
                           "(or give a path to a mission .py file)")


def mission_source(name_or_path) -> dict:
    """What identifies a mission for a result file: its name or path and the sha256
    of its file's content (so a changed file is a different mission)."""
    label, path = _resolve(name_or_path)
    return {"mission": label, "mission_sha256": hashlib.sha256(path.read_bytes()).hexdigest()}


_MODULES: dict = {}


def load_mission_module(name_or_path, *, kind="mission file"):
    """The module of a ready mission or a mission file, loaded from its location (``kind`` names it in
    messages: a "campaign file" is loaded alike)."""
    label, path = _resolve(name_or_path)
    key = (str(path.resolve()), path.stat().st_mtime_ns)
    module = _MODULES.get(key)
    if module is not None:
        return module
    if path.suffix != ".py":
        raise MissionFileError(f"{path}: not a Python file (a mission or a campaign file is a .py file "
                               "that defines build())")
    module_name = f"emodel_mission_{hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:12]}_{path.stem}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module   # dataclasses and pickling need to find it
    try:
        with running(path):
            spec.loader.exec_module(module)
    except SystemExit as exc:
        sys.modules.pop(module_name, None)
        raise stopped(kind, path, exc) from None
    except SyntaxError as exc:
        sys.modules.pop(module_name, None)
        raise MissionFileError(f"{path}:{exc.lineno}: syntax error: {exc.msg}") from None
    except Exception as exc:  # an import error, or any error while the file runs
        sys.modules.pop(module_name, None)
        raise MissionFileError(f"{path}: loading the file failed{_where(exc, path)}: "
                               f"{type(exc).__name__}: {exc}") from None
    build = getattr(module, "build", None)
    if not callable(build):
        raise MissionFileError(f"{path}: defines no function build(); a mission file defines {BUILD_SIGNATURE}")
    _check_signature(build, path)
    _MODULES[key] = module
    return module


def stopped(kind, path, exc) -> MissionFileError:
    """A user's file that called sys.exit, in one line."""
    return MissionFileError(f"the {kind} {path} stopped with sys.exit({exc.code!r}){_where(exc, path)}")


def _where(exc, path) -> str:
    """' (line N)' of the deepest frame of the traceback that is in ``path``."""
    line = None
    for frame in traceback.extract_tb(exc.__traceback__):
        if Path(frame.filename).resolve() == path.resolve():
            line = frame.lineno
    return f" (line {line})" if line else ""


def _check_signature(build, path):
    try:
        signature = inspect.signature(build)
    except (TypeError, ValueError):
        return
    params = signature.parameters
    positional = [p for p in params.values() if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    has_var_kw = any(p.kind is p.VAR_KEYWORD for p in params.values())
    missing = [name for name in ("NS", "NP", "dynamic") if name not in params and not has_var_kw]
    required = [p.name for p in positional[1:] if p.default is p.empty]
    if not positional or missing or required:
        problem = ("it takes no aircraft argument" if not positional else
                   f"it lacks the keyword argument(s) {', '.join(missing)}" if missing else
                   f"it requires more positional arguments ({', '.join(required)})")
        raise MissionFileError(f"{path}: build{signature} does not fit: {problem}; "
                               f"a mission file defines {BUILD_SIGNATURE}")


def build_mission(name_or_path, aircraft, *, NS=None, NP=None, esc_model=None, dynamic=False,
                  nfe=None, scheme=None, ncp=None, mesh=None, mesh_tol=None, thermal=None, solver=None,
                  transcription=None, **options):
    """Build a ready mission (by name) or a mission file for ``aircraft``; then set
    the starting mesh (``nfe``), the scheme (``scheme``, ``ncp``) of every phase and how solve()
    refines the mesh (``mesh``: 'auto' or 'fixed', ``mesh_tol``) if given.  ``esc_model``: "current"
    or "power" (None: the aircraft's, Aircraft.with_esc_model).  ``thermal``: model the cells'
    temperature or not (docs/MODEL.md s.12; None: as the aircraft says, Aircraft.with_thermal).
    ``transcription``: an emodel.mission.Transcription (or a dict of its fields) under ``nfe``,
    ``scheme``, ``ncp``, ``mesh``, ``mesh_tol``.  ``solver``: the mission's solver settings (emodel.solver.SolverSettings or a backend name; None:
    as the file leaves them).  ``options``: further keyword arguments the file's build() accepts."""
    from emodel.mission.mission import Mission
    from emodel.mission.transcription import Transcription

    asked = Transcription.of(transcription, nfe=nfe, scheme=scheme, ncp=ncp, mesh=mesh, mesh_tol=mesh_tol)
    # they travel inside the aircraft, so every Mission the file builds has them
    if esc_model is not None:
        aircraft = aircraft.with_esc_model(esc_model)
    if thermal is not None:
        aircraft = aircraft.with_thermal(bool(thermal))

    module = load_mission_module(name_or_path)
    label, path = _resolve(name_or_path)
    try:
        with running(path):
            mission = module.build(aircraft, NS=NS, NP=NP, dynamic=dynamic, **options)
    except SystemExit as exc:
        raise stopped("mission file", path, exc) from None
    except MissionError:
        raise
    except TypeError as exc:
        raise MissionFileError(f"{path}: build() {exc}{_where(exc, path)}") from None
    except Exception as exc:  # noqa: BLE001 - a user's file: report it in one line
        from emodel.params import ParameterError

        if isinstance(exc, ParameterError):
            raise
        raise MissionFileError(f"{path}: build() raised {type(exc).__name__}{_where(exc, path)}: {exc}") from None
    if not isinstance(mission, Mission):
        raise MissionFileError(f"{path}: build() returned {type(mission).__name__}, not an emodel.mission.Mission")
    if not mission.phases:
        raise MissionFileError(f"{path}: build() returned a mission with no phase (call mission.add_phase)")
    from emodel import pyo

    objectives = list(mission.model.component_objects(pyo.Objective, active=True))
    if len(objectives) != 1 or mission.objective_info is None:
        raise MissionFileError(f"{path}: the mission has {len(objectives)} objectives; it needs exactly one "
                               "(mission.minimize(...) or mission.maximize(...))")
    asked.apply(mission)
    if solver is not None:
        mission.use_solver(solver)
    mission.source = label
    return mission
