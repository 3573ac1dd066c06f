"""The solver settings of a problem: which backend runs IPOPT and the IPOPT options laid over a
solve's own (issue 20: one value object that the problem carries, instead of ``backend`` and
``options`` handed down through every function between the command line and the solve).

A :class:`~emodel.mission.problem.Problem` (a Mission, a Campaign) holds one
(``Mission(..., solver=...)``, :meth:`~emodel.mission.problem.Problem.use_solver`); every mission
built from it (a remeshed twin, a mission of a campaign solved alone) takes it along, and every
study solves with its problem's settings::

    ms = emodel.build_mission("max_range", ac).use_solver(backend="cyipopt", options={"max_iter": 300})
    ms.solve()                       # cyipopt, max_iter 300 over the mission's own options
    ms.solve(options={"tol": 1e-6})  # for this solve only, laid over the mission's settings

The options of a solve are, from below: the problem's defaults (a mission's
``emodel.mission.mission.IPOPT_OPTIONS``), what the solve itself needs (a refinement pass's start
options), then these.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType

from emodel.solver.backends import BACKENDS, DEFAULT_BACKEND

__all__ = ["SolverSettings"]


def _option_value(name, value):
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise ValueError(f"IPOPT option {name!r} must be a string or a number, got {value!r}")
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"IPOPT option {name!r} must be finite, got {value!r}")
    return value


@dataclass(frozen=True, eq=True)
class SolverSettings:
    """``backend``: 'ipopt', 'cyipopt' or 'casadi' (None: :data:`~emodel.solver.backends.DEFAULT_BACKEND`,
    whose reasons emodel.solver.backends gives); ``options``: IPOPT options by name, laid over the
    problem's own (read-only)."""

    backend: str | None = None
    options: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self):
        if self.backend is not None and self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(sorted(BACKENDS))}, got {self.backend!r}")
        options = self.options
        if options is None:
            options = {}
        if not hasattr(options, "items"):
            raise ValueError(f"IPOPT options must be a mapping of option names to values, got {options!r}")
        for name in options:
            if not isinstance(name, str):
                raise ValueError(f"IPOPT option names are strings, got {name!r}")
        object.__setattr__(self, "options",
                           MappingProxyType({name: _option_value(name, v) for name, v in options.items()}))

    def __hash__(self):
        return hash((self.backend, tuple(sorted(self.options.items()))))

    def __reduce__(self):   # a read-only mapping does not pickle; a sweep's workers get the settings
        return (SolverSettings, (self.backend, dict(self.options)))

    @classmethod
    def of(cls, value=None, *, backend=None, options=None) -> "SolverSettings":
        """Settings from None (the defaults), a backend name or SolverSettings, with ``backend``
        (if given) and ``options`` (laid over its options) on top."""
        if value is None:
            base = cls()
        elif isinstance(value, cls):
            base = value
        elif isinstance(value, str):
            base = cls(backend=value)
        else:
            raise TypeError(f"solver settings are an emodel.solver.SolverSettings, a backend name or None, "
                            f"got {type(value).__name__}")
        return base.over(backend=backend, options=options)

    def over(self, *, backend=None, options=None) -> "SolverSettings":
        """These settings with ``backend`` in place of this one's (if given) and ``options`` laid
        over this one's; ``self`` when neither changes anything."""
        if backend is None and not options:
            return self
        return SolverSettings(backend=self.backend if backend is None else backend,
                              options={**self.options, **(options or {})})

    @property
    def backend_name(self) -> str:
        """The backend that runs: this one's, or the default."""
        return self.backend or DEFAULT_BACKEND

    def ipopt_options(self, *layers) -> dict:
        """The options of one IPOPT run: each mapping of ``layers`` laid over the one before (the
        problem's defaults first), then this one's options."""
        out = {}
        for layer in layers:
            out.update(layer or {})
        out.update(self.options)
        return out

    def as_dict(self) -> dict:
        """The backend that runs and these options (a JSON report, a sweep file's fingerprint)."""
        return {"backend": self.backend_name, "options": dict(self.options)}
