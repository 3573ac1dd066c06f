"""Response surfaces of a mission over NS x NP: the mission meets the generic sweep.

A mission (a ready one by name, or a user's file) is built once per process
and re-solved with NS and NP held at each grid point; NS and NP are variables
of the NLP held by equal bounds, so a new point costs no new translation.

Each sweep file records what produced it (:func:`fingerprint`): the mission
and its file's content hash, the aircraft (its file or bundled name, its cell,
its ESC model and a hash of its parsed parameters), the dynamic mode, the mesh
and scheme of every phase, the backend, the IPOPT options and the emodel
version.  A sweep resumes only into a file with the same fingerprint.
"""
from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

from emodel.mission import diagnose
from emodel.mission.transcription import Transcription
from emodel.studies.design import solve_fixed
from emodel.search.sweep import sweep

# The summary entries a sweep row carries, with their types (units come from the mission).
ROW = {"t_f": float, "x_f": float, "h_f": float, "Q_B_f": float, "soc_f": float, "E_Wh": float,
       "CL_mean": float, "iterations": int, "ipopt_runs": int, "solve_seconds": float, "diagnosis": str}
# the entries that mean something on a point that is not optimal (its end values are an iterate's)
EVERY_STATUS = ("iterations", "ipopt_runs", "solve_seconds", "diagnosis")


def _load(aircraft):
    from emodel.params import load_aircraft

    return aircraft if not isinstance(aircraft, (str, Path)) else load_aircraft(aircraft)


def _aircraft_key(aircraft) -> str:
    """A key that is the same in every process: the name/path, or the parameter set's repr."""
    return str(aircraft) if isinstance(aircraft, (str, Path)) else repr(aircraft)


def _column(name, units):
    return f"{name} [{units}]" if units and units != "-" else name


# -- one design point, in whatever process runs it --------------------------------
_MISSIONS: dict = {}


def cached_mission(mission, aircraft, transcription, dynamic=False, solver=None):
    """The mission built once per process for (mission, aircraft, transcription, dynamic, solver
    settings)."""
    from emodel.mission.library import build_mission

    key = (str(mission), _aircraft_key(aircraft), transcription, dynamic, solver)
    ms = _MISSIONS.get(key)
    if ms is None:
        ac = _load(aircraft)
        d = ac.design
        ms = _MISSIONS[key] = build_mission(mission, ac, NS=d.NS_min, NP=d.NP_min, dynamic=dynamic, solver=solver,
                                            transcription=transcription)
        ms.discretize()
    return ms


def row_columns(ms) -> dict:
    """Column name (with units) -> type, in table order."""
    probe = ms.first
    units = {"t_f": "s", **{k: probe.quantities()[q].units for k, q in
                            (("x_f", "x"), ("h_f", "h"), ("Q_B_f", "Q_B"), ("soc_f", "soc"), ("E_Wh", "E"),
                             ("CL_mean", "CL"))}, "solve_seconds": "s"}
    return {"objective": float, **{_column(k, units.get(k)): kind for k, kind in ROW.items()}}


def _every_status(ms) -> list:
    """The row columns (with units) of the EVERY_STATUS entries."""
    return [column for column, key in zip(list(row_columns(ms))[1:], ROW) if key in EVERY_STATUS]


def _summary_row(ms, result) -> dict:
    s = result.summary
    columns = list(row_columns(ms))
    row = {"objective": s.get("objective")}
    for name, column in zip(ROW, columns[1:]):
        row[column] = s.get(name)
    # optimal | infeasible (binding limits in 'diagnosis') | failed (<IPOPT outcome>)
    row["status"] = result.status if result.status in ("optimal", "infeasible") else f"failed ({result.status})"
    row["message"] = result.message
    row["diagnosis"] = s.get("diagnosis", "")
    return row


def solve_point(point, warm, *, mission, aircraft, transcription=None, solver=None, dynamic=False):
    """Sweep worker: one grid point -> a table row (module level, so it pickles)."""
    ms = cached_mission(mission, aircraft, transcription or Transcription(), dynamic, solver)
    result, _ = solve_fixed(ms, point["NS"], point["NP"], warm)
    row = _summary_row(ms, result)
    row["warm"] = ms.values() if result.ok else None
    return row


def screen_point(point, *, aircraft, h, Q_B):
    """The steady-flight screen of a grid point (None: may be feasible)."""
    return diagnose.screen_point(_load(aircraft), point["NS"], point["NP"], h, Q_B)


def fingerprint(mission, aircraft, ms, *, dynamic, screen) -> dict:
    """What produced a sweep (see the module docstring), as flat JSON-able values."""
    from emodel.mission.library import mission_source
    from emodel.mission.mission import IPOPT_OPTIONS
    from emodel.version import __version__

    return {**mission_source(mission),
            "aircraft": str(aircraft) if isinstance(aircraft, (str, Path)) else aircraft.name,
            "cell": _load(aircraft).cell.name,   # named, so that a sweep of another cell says so
            "esc_model": ms.aircraft.esc_model,   # named too (the parameters' hash below holds it as well)
            # the parsed parameter set (every value, the catalogue cell included), not the file's
            # bytes: a comment changes nothing, any value does, and an Aircraft built in Python has one too
            "aircraft_parameters_sha256": hashlib.sha256(repr(_load(aircraft)).encode()).hexdigest(),
            "screen": bool(screen), "dynamic": bool(dynamic),
            "transcription": "; ".join(f"{p.name}: {p.description}" for p in ms.phases),
            "backend": ms.solver.backend_name,
            "ipopt_options": json.dumps(ms.solver.ipopt_options(IPOPT_OPTIONS), sort_keys=True),
            "objective": f"{ms.objective_info.sense} {ms.objective_info.label} [{ms.objective_info.units}]",
            "emodel_version": __version__}


def mission_sweep(mission, aircraft, *, ns, np_, nfe=None, scheme=None, ncp=None, solver=None,
                  esc_model=None, dynamic=False, jobs=1, executor=None, out=None, warm_start=False, progress=True,
                  plot=None, screen=True):
    """Response surface over NS x NP: a DataFrame with one row per grid point
    (``df.attrs['sense']``: 'min' or 'max'; ``df.attrs['objective']``: its name and units).

    Each point is solved as ``solve`` solves it (the steady-state start and the mission's second start,
    on the starting mesh), so a point's value is the one ``solve``, ``design`` and the other studies
    report there.  ``warm_start``: start each point from its neighbour's solution along NP instead
    (faster, but the chain can settle in another local optimum: max_range at 12 x 16, 14473.4 m
    against solve's 14481.58 m).

    ``aircraft``: a bundled name, a TOML path or an ``Aircraft`` (e.g. a
    ``dataclasses.replace`` of one, for parameter studies); ``esc_model``: "current" or "power"
    (None: the aircraft's, Aircraft.with_esc_model); ``solver``: the backend and IPOPT options of
    every point's solve (emodel.solver.SolverSettings or a backend name).
    """
    from emodel.solver.settings import SolverSettings

    solver = SolverSettings.of(solver)
    loaded = _load(aircraft)
    ac = loaded.with_esc_model(esc_model)   # it travels inside the aircraft, to every worker
    if ac is not loaded:   # another ESC model than the file's: the Aircraft itself is what a sweep of it is of
        aircraft = ac
    transcription = Transcription(nfe=nfe, scheme=scheme, ncp=ncp)   # on the starting mesh (module docstring)
    # a name or path is loaded by each worker; an Aircraft object (a frozen dataclass) is pickled to it
    shipped = str(aircraft) if isinstance(aircraft, (str, Path)) else ac
    fn = functools.partial(solve_point, mission=str(mission), aircraft=shipped, transcription=transcription,
                           solver=solver, dynamic=dynamic)
    ms = cached_mission(mission, aircraft, transcription, dynamic, solver)  # this process's copy
    screen_fn = None
    if screen and ms.steady_start is not None:
        h0, Q0 = ms.steady_start
        # the loaded parameter set travels with the screen: no TOML read per point
        screen_fn = functools.partial(screen_point, aircraft=ac, h=h0, Q_B=Q0)
    sense = ms.sense
    df = sweep(fn, {"NS": list(ns), "NP": list(np_)}, jobs=jobs, executor=executor, out=out, progress=progress,
               warm_start=warm_start, screen=screen_fn, sense=sense,
               fingerprint=fingerprint(mission, aircraft, ms, dynamic=dynamic, screen=screen) if out is not None else None,
               columns=row_columns(ms), every_status=_every_status(ms))
    info = ms.objective_info
    df.attrs["sense"] = sense
    df.attrs["objective"] = {"name": info.label, "sense": sense, "units": info.units}
    if plot:
        plot_sweep(df, plot, mission=mission, aircraft=ac)
    return df


def plot_sweep(df, path, *, mission, aircraft):
    """The contour and surface figure of ``mission_sweep``'s table ``df`` (of ``mission`` on the
    ``aircraft`` loaded) into ``path``."""
    from emodel.studies.plots import plot_surface

    info = df.attrs["objective"]
    label = f"{info['name']} [{info['units']}]"
    plot_surface(df, optimum=info["sense"], title=f"{mission}: {label} over NS x NP ({aircraft.name})", zlabel=label,
                 path=path, full_box=_is_full_box(aircraft, df["NS"].unique(), df["NP"].unique()))


def _is_full_box(ac, ns, np_):
    d = ac.design
    return set(ns) == set(range(d.NS_min, d.NS_max + 1)) and set(np_) == set(range(d.NP_min, d.NP_max + 1))
