"""Typed, validated parameter sets of an aircraft (MODEL.md sections 1-6).

One frozen dataclass per TOML section; field names are the TOML keys, values
in SI unless the key says otherwise (Ah, deg).  Every dataclass validates
itself in ``__post_init__``, so a set built in Python, loaded from TOML or
modified with ``dataclasses.replace`` is checked the same way, and a problem
is reported as :class:`ParameterError` naming the key (``"cell.Q_exp: ..."``).

    >>> ac = load_aircraft("bwb6")
    >>> from dataclasses import replace
    >>> ac_power = replace(ac, esc=replace(ac.esc, model="power"))
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

__all__ = [
    "ParameterError",
    "Environment",
    "Airframe",
    "Cell",
    "ESC",
    "Motor",
    "DuctedFan",
    "Design",
    "Aircraft",
    "load_aircraft",
]


class ParameterError(ValueError):
    """An aircraft parameter is missing, unknown or out of its valid range."""


def _fail(section: str, key: str, message: str):
    raise ParameterError(f"{section}.{key}: {message}")


class _Section:
    """Shared checks of the parameter dataclasses; ``section`` is the TOML table."""

    section: ClassVar[str]

    def _number(self, key: str, *, positive: bool = False, nonnegative: bool = False):
        value = getattr(self, key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            _fail(self.section, key, f"expected a number, got {value!r}")
        if not math.isfinite(value):
            _fail(self.section, key, f"must be finite, got {value!r}")
        if positive and not value > 0:
            _fail(self.section, key, f"must be positive, got {value!r}")
        if nonnegative and not value >= 0:
            _fail(self.section, key, f"must be non-negative, got {value!r}")
        return value

    def _integer(self, key: str, *, minimum: int):
        value = getattr(self, key)
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
                object.__setattr__(self, key, value)
            else:
                _fail(self.section, key, f"expected an integer, got {value!r}")
        if value < minimum:
            _fail(self.section, key, f"must be at least {minimum}, got {value}")
        return value

    def _decreasing(self, keys: tuple[str, ...]):
        values = [getattr(self, k) for k in keys]
        for (k_hi, hi), (k_lo, lo) in zip(zip(keys, values), zip(keys[1:], values[1:])):
            if not hi > lo:
                _fail(self.section, k_lo,
                      f"datasheet points out of order: need {' > '.join(keys)}, "
                      f"got {k_hi} = {hi} <= {k_lo} = {lo}")

    @classmethod
    def from_table(cls, table: Mapping[str, Any]):
        """Build from one TOML table, reporting missing and unknown keys by name."""
        if not isinstance(table, Mapping):
            raise ParameterError(f"{cls.section}: expected a table, got {type(table).__name__}")
        fields = {f.name: f for f in dataclasses.fields(cls) if f.init and f.name != "fit"}
        unknown = sorted(set(table) - set(fields))
        if unknown:
            _fail(cls.section, unknown[0],
                  f"unknown key (known keys: {', '.join(fields)})")
        for name, f in fields.items():
            required = (f.default is dataclasses.MISSING
                        and f.default_factory is dataclasses.MISSING)
            if required and name not in table:
                _fail(cls.section, name, "missing key")
        return cls(**table)


@dataclass(frozen=True)
class Environment(_Section):
    """ISA troposphere constants (MODEL.md section 1)."""

    section: ClassVar[str] = "environment"
    g: float                # m/s^2
    rho0: float             # kg/m^3, sea-level density
    T0: float               # K, sea-level temperature
    lapse_rate: float       # K/m, temperature lapse rate L
    R_air: float            # J/(kg K), specific gas constant

    def __post_init__(self):
        for key in ("g", "rho0", "T0", "lapse_rate", "R_air"):
            self._number(key, positive=True)

    @property
    def density_exponent(self) -> float:
        """g/(R L) - 1 of rho = rho0 (1 - L h/T0)^(g/(R L) - 1) (MODEL.md s.1)."""
        return self.g / (self.R_air * self.lapse_rate) - 1.0

    def density(self, h):
        """ISA troposphere density, kg/m^3, at altitude h (m); numpy."""
        return self.rho0 * (1.0 - self.lapse_rate * np.asarray(h) / self.T0) ** self.density_exponent


@dataclass(frozen=True)
class Airframe(_Section):
    """Point-mass airframe and its flight envelope (MODEL.md sections 1 and 6)."""

    section: ClassVar[str] = "airframe"
    mass: float             # kg, everything except the cells (m_A)
    S: float                # m^2, reference area
    span: float             # m
    CL0: float              # lift coefficient at alpha = 0
    CLalpha: float          # 1/rad
    CD0: float              # zero-lift drag coefficient
    k: float                # induced-drag factor, CD = CD0 + k CL^2
    mount_angle_deg: float  # engine mounting angle phi
    alpha_min_deg: float
    alpha_max_deg: float
    gamma_min_deg: float
    gamma_max_deg: float
    V_min: float            # m/s
    V_max: float            # m/s

    def __post_init__(self):
        for key in ("mass", "S", "span", "CLalpha", "CD0", "k", "V_min", "V_max"):
            self._number(key, positive=True)
        for key in ("CL0", "mount_angle_deg", "alpha_min_deg", "alpha_max_deg",
                    "gamma_min_deg", "gamma_max_deg"):
            self._number(key)
        for lo, hi in (("alpha_min_deg", "alpha_max_deg"),
                       ("gamma_min_deg", "gamma_max_deg"), ("V_min", "V_max")):
            if not getattr(self, lo) < getattr(self, hi):
                _fail(self.section, lo, f"must be below {hi} "
                      f"({getattr(self, lo)} >= {getattr(self, hi)})")

    @property
    def mount_angle(self) -> float:
        """phi, rad."""
        return math.radians(self.mount_angle_deg)

    @property
    def alpha_bounds(self) -> tuple[float, float]:
        """(alpha_min, alpha_max), rad."""
        return math.radians(self.alpha_min_deg), math.radians(self.alpha_max_deg)

    @property
    def gamma_bounds(self) -> tuple[float, float]:
        """(gamma_min, gamma_max), rad."""
        return math.radians(self.gamma_min_deg), math.radians(self.gamma_max_deg)

    @property
    def CL_ideal(self) -> float:
        """Range-optimal lift coefficient at constant efficiencies, sqrt(CD0/k) (MODEL.md s.9)."""
        return math.sqrt(self.CD0 / self.k)


@dataclass(frozen=True)
class Cell(_Section):
    """Li-ion cell, Tremblay-Dessaint discharge model (MODEL.md section 2).

    ``tau_F`` (s, optional, default 30 s) is the time constant of the filtered
    current of the dynamic mode; the datasheet does not give it, 30 s is the
    order of magnitude of the Li-ion polarisation dynamics in Tremblay and
    Dessaint (2009).
    """

    section: ClassVar[str] = "cell"
    name: str
    mass: float             # kg (m_C)
    U_full: float           # V, fully charged voltage U_F
    U_exp: float            # V, end of the exponential zone U_E
    U_nom: float            # V, end of the nominal zone U_N
    Q_max: float            # Ah, model capacity Q
    Q_exp: float            # Ah, end of the exponential zone Q_E
    Q_nom: float            # Ah, end of the nominal zone
    Q_rated: float          # Ah, rated capacity used for SoC
    R_internal: float       # ohm, R_B
    I_curve: float          # A, current of the datasheet discharge curve
    I_max: float            # A, maximum continuous discharge current
    U_cutoff: float         # V, lowest allowed terminal voltage
    tau_F: float = 30.0     # s, filtered-current time constant (dynamic mode)

    def __post_init__(self):
        if not isinstance(self.name, str):
            _fail(self.section, "name", f"expected a string, got {self.name!r}")
        for key in ("mass", "U_full", "U_exp", "U_nom", "Q_max", "Q_exp", "Q_nom",
                    "Q_rated", "I_curve", "I_max", "U_cutoff", "tau_F"):
            self._number(key, positive=True)
        self._number("R_internal", nonnegative=True)
        self._decreasing(("U_full", "U_exp", "U_nom", "U_cutoff"))
        self._decreasing(("Q_max", "Q_nom", "Q_exp"))
        if not self.Q_rated <= self.Q_max:
            _fail(self.section, "Q_rated",
                  f"must not exceed Q_max ({self.Q_rated} > {self.Q_max})")

    @property
    def B(self) -> float:
        """Exponential-zone constant B = 3/Q_E, 1/Ah (MODEL.md s.2)."""
        return 3.0 / self.Q_exp

    @functools.cached_property
    def coefficients(self) -> tuple[float, float, float]:
        """(U_C [V], K [V/Ah], A [V]) from the three datasheet points (MODEL.md s.2).

        Each point (Q_i, U_i) of the curve at I_curve gives one equation linear
        in the unknowns:  U_C - K Q/(Q - Q_i) (Q_i + I_curve) + A exp(-B Q_i)
        = U_i + R_B I_curve.
        """
        Q, B, I = self.Q_max, self.B, self.I_curve
        points = ((0.0, self.U_full), (self.Q_exp, self.U_exp), (self.Q_nom, self.U_nom))
        matrix = np.array([[1.0, -Q / (Q - q) * (q + I), math.exp(-B * q)] for q, _ in points])
        rhs = np.array([u + self.R_internal * I for _, u in points])
        U_C, K, A = np.linalg.solve(matrix, rhs)
        return float(U_C), float(K), float(A)

    @property
    def U_C(self) -> float:
        """Battery constant voltage, V."""
        return self.coefficients[0]

    @property
    def K(self) -> float:
        """Polarisation constant, V/Ah (numerically also the polarisation resistance, ohm)."""
        return self.coefficients[1]

    @property
    def A(self) -> float:
        """Exponential-zone amplitude, V."""
        return self.coefficients[2]

    def voltage(self, Q_B, I_B, I_F=None):
        """Terminal voltage U_B (V) at consumed capacity Q_B (Ah), current I_B (A)
        and filtered current I_F (A; static mode I_F = I_B), MODEL.md s.2; numpy."""
        Q_B = np.asarray(Q_B, dtype=float)
        I_B = np.asarray(I_B, dtype=float)
        I_F = I_B if I_F is None else np.asarray(I_F, dtype=float)
        U_C, K, A = self.coefficients
        Q = self.Q_max
        return U_C - self.R_internal * I_B - K * Q / (Q - Q_B) * (Q_B + I_F) + A * np.exp(-self.B * Q_B)

    def voltage_affine(self, Q_B):
        """(a, b) with static-mode U_B = a - b I_B at consumed capacity Q_B (MODEL.md s.2)."""
        Q_B = np.asarray(Q_B, dtype=float)
        U_C, K, A = self.coefficients
        polarisation = K * self.Q_max / (self.Q_max - Q_B)
        return U_C - polarisation * Q_B + A * np.exp(-self.B * Q_B), self.R_internal + polarisation


@dataclass(frozen=True)
class ESC(_Section):
    """Electronic speed controller (MODEL.md section 4)."""

    section: ClassVar[str] = "esc"
    MODELS: ClassVar[tuple[str, ...]] = ("current", "power")
    model: str              # "current" (the paper's) or "power" (ideal converter)
    efficiency: float       # eta_ESC, "power" model only
    Kp: float               # V/(rad/s), PI speed controller (dynamic mode)
    Ki: float               # V/rad

    def __post_init__(self):
        if self.model not in self.MODELS:
            _fail(self.section, "model", f"must be one of {', '.join(map(repr, self.MODELS))}, "
                  f"got {self.model!r}")
        self._number("efficiency", positive=True)
        if self.efficiency > 1:
            _fail(self.section, "efficiency", f"must not exceed 1, got {self.efficiency}")
        self._number("Kp", nonnegative=True)
        self._number("Ki", nonnegative=True)


@dataclass(frozen=True)
class Motor(_Section):
    """BLDC motor, one per fan; ``n_units`` of them share the pack (MODEL.md section 4)."""

    section: ClassVar[str] = "motor"
    n_units: int
    KV: float               # V s/rad, back-EMF constant
    KT: float               # N m/A, torque constant
    R: float                # ohm, winding resistance R_M
    damping: float          # N m s/rad, viscous damping K_D
    inertia: float          # kg m^2, rotor inertia J_M
    I_max: float            # A
    omega_max: float        # rad/s

    def __post_init__(self):
        self._integer("n_units", minimum=1)
        for key in ("KV", "KT", "R", "inertia", "I_max", "omega_max"):
            self._number(key, positive=True)
        self._number("damping", nonnegative=True)

    @property
    def speed_gain(self) -> float:
        """K_M = K_T/(K_T K_V + R_M K_D), rad/(s V): steady no-load speed per volt (Eq. 22-24)."""
        return self.KT / (self.KT * self.KV + self.R * self.damping)


FanFit = tuple[Callable[[Any], Any], Callable[[Any], Any]]


@dataclass(frozen=True)
class DuctedFan(_Section):
    """Ducted fan with a CT(J), CQ(J) coefficient table (MODEL.md section 5).

    The model uses a smooth fit of the table: by default the least-squares
    cubic in J (``CT_coefficients``, ``CQ_coefficients``, highest power
    first as numpy.polyfit returns them).  ``fit=(CT, CQ)`` overrides it with
    two smooth callables of J that accept floats, numpy arrays and Pyomo
    expressions alike.
    """

    section: ClassVar[str] = "ducted_fan"
    FIT_DEGREE: ClassVar[int] = 3
    diameter: float        # m, D_P
    inertia: float         # kg m^2, J_P
    J: tuple[float, ...]   # advance ratio table
    CT: tuple[float, ...]  # thrust coefficient table
    CQ: tuple[float, ...]  # torque coefficient table
    fit: FanFit | None = field(default=None, compare=False)

    def __post_init__(self):
        self._number("diameter", positive=True)
        self._number("inertia", positive=True)
        for key in ("J", "CT", "CQ"):
            values = getattr(self, key)
            if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
                _fail(self.section, key, f"expected a list of numbers, got {values!r}")
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
                _fail(self.section, key, f"expected a list of numbers, got {values!r}")
            object.__setattr__(self, key, tuple(float(v) for v in values))
        points = self.FIT_DEGREE + 1
        if len(self.J) < points:
            _fail(self.section, "J", f"needs at least {points} table points for the cubic fit, "
                  f"got {len(self.J)}")
        for key in ("CT", "CQ"):
            if len(getattr(self, key)) != len(self.J):
                _fail(self.section, key, f"has {len(getattr(self, key))} values but J has {len(self.J)}")
        if any(b <= a for a, b in zip(self.J, self.J[1:])):
            _fail(self.section, "J", f"must be strictly increasing, got {list(self.J)}")
        if self.J[0] < 0:
            _fail(self.section, "J", f"must start at J >= 0, got {self.J[0]}")
        if any(c <= 0 for c in self.CQ):
            _fail(self.section, "CQ", "must be positive on the whole table")
        if self.fit is not None and (len(self.fit) != 2 or not all(map(callable, self.fit))):
            _fail(self.section, "fit", "must be a pair of callables (CT(J), CQ(J))")

    @property
    def J_max(self) -> float:
        """Last table point: the fit is data only up to here (MODEL.md s.6)."""
        return self.J[-1]

    @functools.cached_property
    def CT_coefficients(self) -> tuple[float, ...]:
        """Least-squares cubic of CT in J, highest power first (numpy.polyfit)."""
        return tuple(float(c) for c in np.polyfit(self.J, self.CT, self.FIT_DEGREE))

    @functools.cached_property
    def CQ_coefficients(self) -> tuple[float, ...]:
        """Least-squares cubic of CQ in J, highest power first (numpy.polyfit)."""
        return tuple(float(c) for c in np.polyfit(self.J, self.CQ, self.FIT_DEGREE))

    def thrust_coefficient(self, J):
        """CT(J) from the smooth fit; floats, numpy arrays or Pyomo expressions."""
        return self.fit[0](J) if self.fit is not None else _horner(self.CT_coefficients, J)

    def torque_coefficient(self, J):
        """CQ(J) from the smooth fit; floats, numpy arrays or Pyomo expressions."""
        return self.fit[1](J) if self.fit is not None else _horner(self.CQ_coefficients, J)

    def efficiency(self, J):
        """eta_P = J CT/(2 pi CQ) (MODEL.md s.5)."""
        return J * self.thrust_coefficient(J) / (2 * math.pi * self.torque_coefficient(J))


def _horner(coefficients, x):
    """Polynomial with coefficients highest power first; works on Pyomo expressions."""
    result = coefficients[0]
    for c in coefficients[1:]:
        result = result * x + c
    return result


@dataclass(frozen=True)
class Design(_Section):
    """Topology search box for (NS, NP)."""

    section: ClassVar[str] = "design"
    NS_min: int
    NS_max: int
    NP_min: int
    NP_max: int

    def __post_init__(self):
        for key in ("NS_min", "NS_max", "NP_min", "NP_max"):
            self._integer(key, minimum=1)
        for lo, hi in (("NS_min", "NS_max"), ("NP_min", "NP_max")):
            if getattr(self, lo) > getattr(self, hi):
                _fail(self.section, lo, f"must not exceed {hi} "
                      f"({getattr(self, lo)} > {getattr(self, hi)})")


_SECTIONS = {
    "environment": Environment,
    "airframe": Airframe,
    "cell": Cell,
    "esc": ESC,
    "motor": Motor,
    "ducted_fan": DuctedFan,
    "design": Design,
}


@dataclass(frozen=True)
class Aircraft:
    """A complete parameter set; ``missions`` holds the raw [missions.*] tables."""

    name: str
    environment: Environment
    airframe: Airframe
    cell: Cell
    esc: ESC
    motor: Motor
    ducted_fan: DuctedFan
    design: Design
    missions: dict[str, dict] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], name: str = "aircraft") -> "Aircraft":
        """Build and validate from a dict shaped like the TOML file."""
        unknown = sorted(set(data) - set(_SECTIONS) - {"missions"})
        if unknown:
            raise ParameterError(f"{unknown[0]}: unknown section "
                                 f"(known: {', '.join(_SECTIONS)}, missions)")
        sections = {}
        for key, section_cls in _SECTIONS.items():
            if key not in data:
                raise ParameterError(f"{key}: missing section")
            sections[key] = section_cls.from_table(data[key])
        missions = data.get("missions", {})
        if not isinstance(missions, Mapping) or not all(isinstance(v, Mapping) for v in missions.values()):
            raise ParameterError("missions: expected a table of [missions.<name>] tables")
        return cls(name=name, missions={k: dict(v) for k, v in missions.items()}, **sections)


def load_aircraft(name_or_path: str | Path) -> Aircraft:
    """Load a parameter set: a bundled name ('bwb6') or a path to a TOML file."""
    bundled = resources.files("emodel") / "data" / f"{name_or_path}.toml"
    if isinstance(name_or_path, str) and bundled.is_file():
        text, name = bundled.read_text(encoding="utf-8"), str(name_or_path)
    else:
        path = Path(name_or_path)
        if not path.is_file():
            raise FileNotFoundError(
                f"no bundled aircraft {name_or_path!r} and no such file; "
                f"bundled: {', '.join(sorted(p.name[:-5] for p in (resources.files('emodel') / 'data').iterdir() if p.name.endswith('.toml')))}")
        text, name = path.read_text(encoding="utf-8"), path.stem
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ParameterError(f"{name_or_path}: not valid TOML ({error})") from None
    return Aircraft.from_dict(data, name=name)
