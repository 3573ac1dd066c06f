"""Campaign files: the ready ones by name, a user's file by path (issue 11 s.3).

A campaign file is a mission file whose ``build`` returns a
:class:`~emodel.mission.campaign.Campaign`::

    def build(aircraft, *, NS=None, NP=None, dynamic=False, nfe=None, scheme=None, ncp=None):
        campaign = Campaign(aircraft, name="...", NS=NS, NP=NP)
        ...
        return campaign

It is loaded by ``emodel.mission.library.load_mission_module`` (so its errors
are the same one-line ``MissionFileError``s); the mesh options are passed only
when given, so a file's own defaults stand otherwise.  The ready campaigns
are the files of ``missions/campaigns/``.
"""
from __future__ import annotations

from pathlib import Path

from emodel.mission.library import MissionFileError, load_mission_module, running, stopped
from emodel.mission.phase import MissionError
from emodel.mission.campaign import Campaign

_READY_DIR = Path(__file__).resolve().parents[2] / "missions" / "campaigns"


def ready_campaigns() -> dict[str, Path]:
    """Name -> file of every ready campaign (missions/campaigns/*.py)."""
    if not _READY_DIR.is_dir():
        return {}
    return {p.stem: p for p in sorted(_READY_DIR.glob("*.py")) if not p.stem.startswith("_")}


def _resolve(name_or_path) -> Path:
    text = str(name_or_path)
    ready = ready_campaigns()
    if text in ready:
        return ready[text]
    path = Path(text)
    if path.is_file():
        return path
    if path.is_dir():
        raise MissionFileError(f"{text} is a folder; give a campaign .py file or a ready campaign name")
    if path.exists():   # a FIFO or a device is never read: it would block, or never end
        raise MissionFileError(f"{text} is not a regular file; give a campaign .py file or a ready campaign name")
    raise MissionFileError(f"campaign file not found: {text}; ready campaigns: {', '.join(ready) or 'none'} "
                           "(or give a path to a campaign .py file)")


def build_campaign(name_or_path, aircraft, *, esc_model=None, nfe=None, scheme=None, ncp=None,
                   solver=None) -> Campaign:
    """Build a ready campaign (by name) or a campaign file for ``aircraft`` (with the ESC model
    ``esc_model`` if given: Aircraft.with_esc_model); every error in the file is one MissionFileError
    line naming it.  ``solver``: the campaign's solver settings (emodel.solver.SolverSettings or a
    backend name; None: as the file leaves them), which its missions take too."""
    if esc_model is not None:   # it travels inside the aircraft to every mission
        aircraft = aircraft.with_esc_model(esc_model)
    path = _resolve(name_or_path)
    module = load_mission_module(str(path), kind="campaign file")
    options = {k: v for k, v in (("nfe", nfe), ("scheme", scheme), ("ncp", ncp)) if v is not None}
    try:
        with running(path):   # a relative mission file in it is the one beside it
            campaign = module.build(aircraft, **options)
    except SystemExit as exc:
        raise stopped("campaign file", path, exc) from None
    except MissionFileError as exc:
        raise MissionFileError(exc if str(exc).startswith(str(path)) else f"{path}: {exc}") from None
    except MissionError as exc:   # the campaign API refused what the file asked: name the file
        raise MissionFileError(f"{path}: {exc}") from None
    except TypeError as exc:
        raise MissionFileError(f"{path}: build() {exc} (a campaign file's build takes nfe=, scheme=, ncp= "
                               "when the command line gives them)") from None
    except Exception as exc:  # noqa: BLE001 - a user's file: report it in one line
        from emodel.params import ParameterError

        if isinstance(exc, ParameterError):
            raise
        raise MissionFileError(f"{path}: build() raised {type(exc).__name__}: {exc}") from None
    if not isinstance(campaign, Campaign):
        raise MissionFileError(f"{path}: build() returned {type(campaign).__name__}, not an "
                               "emodel.Campaign (a mission file goes to `design --mission`)")
    if not campaign.missions:
        raise MissionFileError(f"{path}: the campaign has no mission (campaign.add(...))")
    if campaign.objective_info is None:
        raise MissionFileError(f"{path}: the campaign has no objective (campaign.optimize(name), "
                               "campaign.weighted({...}) or campaign.minimize/maximize(expr))")
    if solver is not None:
        campaign.use_solver(solver)
    campaign.source = path.stem
    return campaign
