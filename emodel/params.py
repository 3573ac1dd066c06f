"""Typed, validated parameter sets of an aircraft (MODEL.md sections 1-7).

One frozen dataclass per TOML section; field names are the TOML keys, values
in SI unless the key says otherwise (Ah, deg).  Every field declares its unit
and its allowed interval where it is declared (``quantity("kg", 0, 2, "(]")``),
with the reason in a comment beside it; every dataclass validates itself in
``__post_init__``, so a set built in Python, loaded from TOML or modified with
``dataclasses.replace`` is checked the same way.  A problem is one
:class:`ParameterError` line naming the file (when there is one), the key and
the allowed range::

    aircraft.toml: airframe.alpha_max_deg: must be in (0, 30] deg, got 400.0

A mission declares its own table ``[missions.<name>]`` the same way, as a
:class:`MissionTable` subclass, and reads it with
``aircraft.mission_table(name, TableClass)``.  Cells can be taken from the
bundled catalogue (``emodel/data/cells.toml``): ``[cell] catalogue = "NAME"``
in an aircraft file, :func:`load_cell`, :meth:`Aircraft.with_cell`.

    >>> ac = load_aircraft("bwb6")
    >>> ac_power = ac.with_esc_model("power")
    >>> from dataclasses import replace
    >>> heavier = replace(ac, airframe=replace(ac.airframe, mass=25.0))
    >>> task = ac.mission_table("max_range", MaxRangeTable)
    >>> ac_p42a = ac.with_cell("INR21700-P42A")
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
from typing import Any, ClassVar, TypeVar

import numpy as np

__all__ = [
    "ParameterError",
    "Limits",
    "quantity",
    "count",
    "Environment",
    "Airframe",
    "Cell",
    "ESC",
    "Motor",
    "DuctedFan",
    "Design",
    "RateLimits",
    "MissionTable",
    "FlightTaskTable",
    "MaxRangeTable",
    "MinCapacityTable",
    "ClimbTable",
    "READY_TABLES",
    "Aircraft",
    "load_aircraft",
    "cell_catalogue",
    "load_cell",
    "CellThermal",
    "Thermal",
    "cell_thermal",
]


class ParameterError(ValueError):
    """A parameter set is unreadable, or a key is missing, unknown or out of its range.

    ``key`` is the dotted TOML path of the offending key (``"cell.U_exp"``,
    ``"missions.max_range.h0"``; None for a file that cannot be read at all),
    ``source`` the file it came from (None for a set built in Python) and
    ``detail`` what is wrong.  ``str()`` is the one-line message
    ``"<source>: <key>: <detail>"``.
    """

    def __init__(self, detail: str, *, key: str | None = None, source: str | None = None):
        self.detail, self.key, self.source = detail, key, source
        super().__init__(": ".join(part for part in (source, key, detail) if part))

    def located(self, source: str | None) -> "ParameterError":
        """The same error with the file named (unchanged if it already names one)."""
        if self.source is not None or source is None:
            return self
        return ParameterError(self.detail, key=self.key, source=source)

    def relabelled(self, prefix: str, new_prefix: str) -> "ParameterError":
        """The same error with the key path's leading ``prefix`` replaced (a table read under another name)."""
        if self.key is None or prefix == new_prefix or not (self.key == prefix or self.key.startswith(prefix + ".")):
            return self
        return ParameterError(self.detail, key=new_prefix + self.key[len(prefix):], source=self.source)


def _fail(section: str, key: str, message: str):
    raise ParameterError(message, key=f"{section}.{key}")


def _within(key: str, value, limits: "Limits", why: str):
    """Fail on ``key`` (a dotted path) unless ``value`` lies in ``limits``, a range that
    depends on other keys; ``why`` says which and why."""
    if value not in limits:
        raise ParameterError(f"must be in {limits} {why}, got {value!r}", key=key)


# -- declared ranges ---------------------------------------------------------------------

@dataclass(frozen=True)
class Limits:
    """Allowed interval of one number, in its unit; ``bounds`` says which ends are
    included: ``"[]"`` both, ``"(]"``, ``"[)"``, ``"()"`` neither."""

    low: float
    high: float
    bounds: str = "[]"
    unit: str = ""

    def __post_init__(self):
        if self.bounds not in ("[]", "(]", "[)", "()"):
            raise ValueError(f"Limits.bounds must be one of [], (], [), (), got {self.bounds!r}")

    def __contains__(self, value) -> bool:
        above = value > self.low if self.bounds[0] == "(" else value >= self.low
        below = value < self.high if self.bounds[1] == ")" else value <= self.high
        return bool(above and below)

    def __str__(self) -> str:
        text = f"{self.bounds[0]}{self.low:.6g}, {self.high:.6g}{self.bounds[1]}"
        return f"{text} {self.unit}" if self.unit else text


def quantity(unit: str, low: float, high: float, bounds: str = "[]", *, default=dataclasses.MISSING):
    """A number field with its unit and allowed interval; e.g. ``quantity("kg", 0, 2, "(]")``."""
    return field(default=default, metadata={"limits": Limits(low, high, bounds, unit)})


def count(low: int, high: int, *, default=dataclasses.MISSING):
    """An integer field with its allowed interval [low, high] (an integral float is accepted)."""
    return field(default=default, metadata={"limits": Limits(low, high, "[]"), "integer": True})


def _table(unit: str, low: float, high: float, bounds: str = "[]"):
    """A list-of-numbers field (a coefficient table); each entry must lie in the interval."""
    return field(metadata={"limits": Limits(low, high, bounds, unit), "table": True})


def _text(*, default=dataclasses.MISSING, compare: bool = True):
    """A string field."""
    return field(default=default, compare=compare, metadata={"text": True})


def _expected(f: dataclasses.Field) -> str:
    """What a field holds, for a message: 'a number in (0, 2] kg', 'a string', ..."""
    meta = f.metadata
    if meta.get("text"):
        return "a string"
    if meta.get("table"):
        return f"a list of numbers in {meta['limits']}"
    return f"{'an integer' if meta.get('integer') else 'a number'} in {meta['limits']}"


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class _Section:
    """Shared checks of the parameter dataclasses; ``section`` is the TOML table.

    ``__post_init__`` checks every declared field (type, finite, interval), then
    the class's own cross-checks in ``_check``.
    """

    section: ClassVar[str]

    def __post_init__(self):
        for f in dataclasses.fields(self):
            meta = f.metadata
            if meta.get("text"):
                value = getattr(self, f.name)
                if not isinstance(value, str):
                    _fail(self.section, f.name, f"expected a string, got {value!r}")
            elif meta.get("table"):
                self._table_values(f.name, meta["limits"])
            elif meta.get("integer"):
                self._integer(f.name, meta["limits"])
            elif "limits" in meta:
                self._number(f.name, meta["limits"])
        self._check()

    def _check(self):
        """Checks that involve more than one key (none by default)."""

    def _limits(self, key: str) -> Limits:
        return next(f for f in dataclasses.fields(self) if f.name == key).metadata["limits"]

    def _number(self, key: str, limits: Limits):
        value = getattr(self, key)
        if not _is_number(value):
            _fail(self.section, key, f"expected a number in {limits}, got {value!r}")
        if not math.isfinite(value):
            _fail(self.section, key, f"must be finite, in {limits}, got {value!r}")
        if value not in limits:
            _fail(self.section, key, f"must be in {limits}, got {value!r}")

    def _integer(self, key: str, limits: Limits):
        value = getattr(self, key)
        if not _is_number(value) or (isinstance(value, float) and not value.is_integer()):
            _fail(self.section, key, f"expected an integer in {limits}, got {value!r}")
        if isinstance(value, float):
            object.__setattr__(self, key, int(value))
            value = int(value)
        if value not in limits:
            _fail(self.section, key, f"must be in {limits}, got {value}")

    def _table_values(self, key: str, limits: Limits):
        values = getattr(self, key)
        if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
            _fail(self.section, key, f"expected a list of numbers in {limits}, got {values!r}")
        for i, v in enumerate(values):
            if not _is_number(v):
                _fail(self.section, f"{key}[{i}]", f"expected a number in {limits}, got {v!r}")
            if not math.isfinite(v):
                _fail(self.section, f"{key}[{i}]", f"must be finite, in {limits}, got {v!r}")
            if v not in limits:
                _fail(self.section, f"{key}[{i}]", f"must be in {limits}, got {v!r}")
        object.__setattr__(self, key, tuple(float(v) for v in values))

    def _within(self, key: str, limits: Limits, why: str):
        _within(f"{self.section}.{key}", getattr(self, key), limits, why)

    def _ordered(self, lo: str, hi: str, *, strict: bool = True):
        """Fail on ``lo`` unless lo < hi (lo <= hi when not strict): its declared range cut at ``hi``."""
        own = self._limits(lo)
        limits = Limits(own.low, getattr(self, hi), own.bounds[0] + (")" if strict else "]"), own.unit)
        self._within(lo, limits, f"({'below' if strict else 'at most'} {hi})")

    def _decreasing(self, keys: tuple[str, ...], unit: str):
        values = [getattr(self, k) for k in keys]
        for i in range(1, len(keys)):
            if not values[i - 1] > values[i]:
                upper = f"{values[i - 1]:g}"
                lower = f"{values[i + 1]:g}" if i + 1 < len(keys) else f"{self._limits(keys[i]).low:g}"
                _fail(self.section, keys[i],
                      f"datasheet points out of order: need {' > '.join(keys)}, so {keys[i]} in "
                      f"({lower}, {upper}) {unit}; got {keys[i - 1]} = {values[i - 1]:g} <= "
                      f"{keys[i]} = {values[i]:g}")

    @classmethod
    def from_table(cls, table: Mapping[str, Any], *, section: str | None = None):
        """Build from one TOML table, reporting missing and unknown keys by name;
        ``section`` names the table in messages when it is not ``cls.section``."""
        section = section or cls.section
        try:
            if not isinstance(table, Mapping):
                raise ParameterError(f"expected a table, got {type(table).__name__}", key=cls.section)
            fields = {f.name: f for f in dataclasses.fields(cls) if f.init and f.metadata.get("toml", True)}
            unknown = sorted(set(table) - set(fields))
            if unknown:
                _fail(cls.section, unknown[0], f"unknown key (known keys: {', '.join(fields)})")
            for name, f in fields.items():
                required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
                if required and name not in table:
                    _fail(cls.section, name, f"missing key ({_expected(f)})")
            return cls(**table)
        except ParameterError as error:
            raise error.relabelled(cls.section, section) from None


# -- the sections of an aircraft file -------------------------------------------------------

@dataclass(frozen=True)
class Environment(_Section):
    """ISA troposphere constants (MODEL.md section 1)."""

    section: ClassVar[str] = "environment"
    ALTITUDE_MAX: ClassVar[float] = 11000.0  # m, top of the ISA troposphere: the lapse-rate density ends here
    # Earth's surface gravity: 9.78 (equator) to 9.83 m/s^2 (poles), 0.3 % less at 11 km
    g: float = quantity("m/s^2", 9.7, 9.9)
    # sea-level density p/(R T): 1.06 kg/m^3 at +60 C to 1.58 kg/m^3 at -50 C (ISA: 1.225)
    rho0: float = quantity("kg/m^3", 1.0, 1.6)
    # sea-level temperature: -73 C to +67 C brackets every recorded surface temperature (ISA: 288.15 K)
    T0: float = quantity("K", 200.0, 340.0)
    # temperature lapse rate L > 0 (L = 0 is the isothermal layer, another formula); the upper
    # limit T0/ALTITUDE_MAX (_check) keeps 1 - L h/T0 > 0 up to 11 km (ISA: 0.0065 K/m)
    lapse_rate: float = quantity("K/m", 0.0, 0.1, "(]")
    # specific gas constant: 287.05 J/(kg K) for dry air, about 293 for saturated air at 40 C
    R_air: float = quantity("J/(kg K)", 280.0, 300.0)

    def _check(self):
        # the ISA density rho0 (1 - L h/T0)^(g/(R L) - 1) needs 1 - L h/T0 > 0 on 0 <= h <= 11000 m;
        # with T0 <= 340 K this also keeps L below the autoconvective g/R (~0.034 K/m), where
        # the exponent would change sign and the density rise with altitude
        self._within("lapse_rate", Limits(0.0, self.T0 / self.ALTITUDE_MAX, "()", "K/m"),
                     f"(0 < L < T0/{self.ALTITUDE_MAX:g} m: the ISA density needs 1 - L h/T0 > 0 up to "
                     f"{self.ALTITUDE_MAX:g} m, MODEL.md s.1)")

    @property
    def density_exponent(self) -> float:
        """g/(R L) - 1 of rho = rho0 (1 - L h/T0)^(g/(R L) - 1) (MODEL.md s.1)."""
        return self.g / (self.R_air * self.lapse_rate) - 1.0

    @property
    def speed_of_sound(self) -> float:
        """Sea-level speed of sound sqrt(gamma R T0), m/s, gamma = 1.4 (diatomic air)."""
        return math.sqrt(1.4 * self.R_air * self.T0)

    def density(self, h):
        """ISA troposphere density, kg/m^3, at altitude h (m); numpy."""
        return self.rho0 * (1.0 - self.lapse_rate * np.asarray(h) / self.T0) ** self.density_exponent


@dataclass(frozen=True)
class Airframe(_Section):
    """Point-mass airframe and its flight envelope (MODEL.md sections 1 and 6)."""

    section: ClassVar[str] = "airframe"
    ASPECT_RATIO: ClassVar[tuple[float, float]] = (1.0, 60.0)  # span^2/S: delta wings ~1.5, sailplanes ~50
    # m_A, everything except the cells; 5000 kg bounds any small electric aircraft (and catches grams)
    mass: float = quantity("kg", 0.0, 5000.0, "(]")
    S: float = quantity("m^2", 0.0, 100.0, "(]")      # reference area; light aircraft 10-20 m^2
    span: float = quantity("m", 0.0, 100.0, "(]")     # with S: aspect ratio in ASPECT_RATIO (_check)
    # lift at alpha = 0: cambered sections reach about 1 with flaps; negative for reflex sections
    CL0: float = quantity("", -0.5, 1.5)
    # lift slope: thin-airfoil theory's 2 pi per rad is the 2D limit, a finite wing is below it;
    # slender-wing theory pi AR/2 at the lowest accepted AR = 1 gives 1.57 (also catches per-degree slopes)
    CLalpha: float = quantity("1/rad", 1.5, 2 * math.pi)
    CD0: float = quantity("", 0.0, 0.2, "(]")         # zero-lift drag: sailplane 0.006, draggy UAV 0.05
    # induced-drag factor 1/(pi e AR); _check: e <= 1, no wing beats the elliptic loading
    k: float = quantity("", 0.0, 1.0, "(]")
    # engine mounting angle phi; _check keeps alpha + phi within (-90, 90) deg (thrust has a forward part)
    mount_angle_deg: float = quantity("deg", -90.0, 90.0, "()")
    # the linear lift curve CL0 + CLalpha alpha (MODEL.md Eq. 43) ends at stall, about 15 deg: 30 deg is
    # generous; alpha_max > 0 because the airframe block scales alpha by 1/alpha_max
    alpha_min_deg: float = quantity("deg", -30.0, 30.0, "[)")
    alpha_max_deg: float = quantity("deg", 0.0, 30.0, "(]")
    # flight-path angle: +-90 deg is vertical flight (dx/dt = V cos gamma = 0); level flight
    # (gamma = 0) starts and ends every task (MODEL.md s.7) so the box must hold it; the block
    # scales gamma by 1/gamma_max
    gamma_min_deg: float = quantity("deg", -90.0, 0.0, "(]")
    gamma_max_deg: float = quantity("deg", 0.0, 90.0, "()")
    # airspeed: V > 0 (the fan's J = V/(n D), the normal equation divides by V); 100 m/s is
    # Mach 0.3 at sea level, the end of the incompressible drag polar and fan table
    V_min: float = quantity("m/s", 0.0, 100.0, "()")
    V_max: float = quantity("m/s", 0.0, 100.0, "(]")

    def _check(self):
        self._ordered("alpha_min_deg", "alpha_max_deg")
        self._ordered("V_min", "V_max")
        low, high = self.ASPECT_RATIO
        self._within("span", Limits(math.sqrt(low * self.S), math.sqrt(high * self.S), "[]", "m"),
                     f"(aspect ratio span^2/S in [{low:g}, {high:g}] with S = {self.S:g} m^2)")
        AR = self.aspect_ratio
        self._within("k", Limits(1.0 / (math.pi * AR), 1.0, "[]"),
                     f"(k >= 1/(pi AR): Oswald efficiency e <= 1 at aspect ratio {AR:.4g})")
        self._within("mount_angle_deg", Limits(-90.0 - self.alpha_min_deg, 90.0 - self.alpha_max_deg, "()", "deg"),
                     f"(alpha + phi within (-90, 90) deg for alpha in [{self.alpha_min_deg:g}, "
                     f"{self.alpha_max_deg:g}] deg: the thrust keeps a forward part T cos(alpha + phi), MODEL.md s.1)")

    @property
    def aspect_ratio(self) -> float:
        """span^2/S."""
        return self.span**2 / self.S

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
    Dessaint (2009).  ``form_factor`` ("18650", "21700") and ``datasheet``
    (title and revision of the source) are descriptive and optional.

    An aircraft file's [cell] table may instead name a catalogue cell,
    ``catalogue = "INR21700-P42A"`` (see :func:`cell_catalogue`); any other key
    written next to it replaces that one catalogue value.
    """

    section: ClassVar[str] = "cell"
    C_RATE_MAX: ClassVar[float] = 100.0  # 1/h: no Li-ion cell discharges continuously above 100 C
    COND_MAX: ClassVar[float] = 1e10     # condition number of the 3x3 fit beyond which it is noise
    name: str = _text()
    # one cell: 18650 about 0.045 kg, 21700 about 0.07 kg, large pouch cells below 2 kg (catches grams)
    mass: float = quantity("kg", 0.0, 2.0, "(]")
    # the Li-ion voltage window: LTO cut-off 1.5 V ... high-voltage LCO full charge 4.45 V;
    # _check orders them U_full > U_exp > U_nom > U_cutoff
    U_full: float = quantity("V", 1.5, 4.5)       # fully charged voltage U_F
    U_exp: float = quantity("V", 1.5, 4.5)        # end of the exponential zone U_E
    U_nom: float = quantity("V", 1.5, 4.5)        # end of the nominal zone U_N
    # capacities: 18650 up to 3.6 Ah, large prismatic cells up to about 300 Ah (catches mAh);
    # _check orders Q_max > Q_nom > Q_exp and Q_rated <= Q_max
    Q_max: float = quantity("Ah", 0.0, 300.0, "(]")    # model capacity Q
    Q_exp: float = quantity("Ah", 0.0, 300.0, "(]")    # end of the exponential zone Q_E
    Q_nom: float = quantity("Ah", 0.0, 300.0, "(]")    # end of the nominal zone
    Q_rated: float = quantity("Ah", 0.0, 300.0, "(]")  # rated capacity used for SoC
    # R_B: 18650 DC resistance 0.01-0.1 ohm; 1 ohm is a dead cell (catches milliohm)
    R_internal: float = quantity("ohm", 0.0, 1.0)
    # current of the datasheet discharge curve, within the cell's rating I_max (_check)
    I_curve: float = quantity("A", 0.0, math.inf, "()")
    # maximum continuous discharge current, at most C_RATE_MAX Q_max (_check; catches mA)
    I_max: float = quantity("A", 0.0, math.inf, "()")
    U_cutoff: float = quantity("V", 1.5, 4.5)     # lowest allowed terminal voltage
    # filtered-current time constant (dynamic mode): polarisation acts in seconds to minutes
    tau_F: float = quantity("s", 0.0, 3600.0, "(]", default=30.0)
    form_factor: str = _text(default="", compare=False)
    datasheet: str = _text(default="", compare=False)

    def _check(self):
        if not self.name.strip():
            _fail(self.section, "name", "must not be empty")
        self._decreasing(("U_full", "U_exp", "U_nom", "U_cutoff"), "V")
        self._decreasing(("Q_max", "Q_nom", "Q_exp"), "Ah")
        self._ordered("Q_rated", "Q_max", strict=False)
        self._ordered("I_curve", "I_max", strict=False)
        self._within("I_max", Limits(0.0, self.C_RATE_MAX * self.Q_max, "(]", "A"),
                     f"(at most {self.C_RATE_MAX:g} C of Q_max = {self.Q_max:g} Ah)")
        self._check_fit()

    def _fit_system(self):
        """(matrix, rhs) of the three datasheet equations linear in (U_C, K, A), MODEL.md s.2."""
        Q, B, I = self.Q_max, self.B, self.I_curve
        points = ((0.0, self.U_full), (self.Q_exp, self.U_exp), (self.Q_nom, self.U_nom))
        matrix = np.array([[1.0, -Q / (Q - q) * (q + I), math.exp(-B * q)] for q, _ in points])
        rhs = np.array([u + self.R_internal * I for _, u in points])
        return matrix, rhs

    def _check_fit(self):
        """The fitted curve must be a Tremblay-Dessaint discharge curve: the 3x3 system well
        conditioned (so U_C, K, A are finite and mean something), K > 0 (the voltage falls
        towards its pole at Q_max) and A > 0 (the exponential zone falls from U_full); with
        K > 0 and A > 0 the voltage falls monotonically with the consumed capacity."""
        matrix, rhs = self._fit_system()
        condition = np.linalg.cond(matrix)
        if not condition < self.COND_MAX:
            _fail(self.section, "Q_nom", f"too close to Q_exp = {self.Q_exp:g} Ah: the 3x3 datasheet fit of "
                  f"MODEL.md s.2 is singular (condition number {condition:.3g}), got {self.Q_nom!r}")
        inverse = np.linalg.inv(matrix)
        U_C, K, A = inverse @ rhs
        if K > 0 and A > 0:
            return
        # K and A are affine in each datasheet voltage (a right-hand side): name the point whose
        # zone is wrong (K <= 0: the nominal zone falls too little; A <= 0: the exponential zone
        # falls too little) with the interval of its voltage that works, the others as given
        key, column, low, high = (("U_nom", 2, self.U_cutoff, self.U_exp) if not K > 0
                                  else ("U_exp", 1, self.U_nom, self.U_full))
        others = [j for j in range(3) if j != column]
        base = inverse[:, others] @ rhs[others] + inverse[:, column] * self.R_internal * self.I_curve
        for row in (1, 2):  # K, A: base + slope U > 0
            slope = inverse[row, column]
            if slope > 0:
                low = max(low, -base[row] / slope)
            elif slope < 0:
                high = min(high, -base[row] / slope)
            elif base[row] <= 0:
                high = low
        found = f"K = {K:.4g} V/Ah, A = {A:.4g} V"
        if low < high:
            self._within(key, Limits(low, high, "()", "V"), f"(the fitted curve through the other two "
                         f"datasheet points needs K > 0 and A > 0, MODEL.md s.2; here {found})")
        _fail(self.section, key, f"no value between the neighbouring datasheet points gives a discharge "
              f"curve with K > 0 and A > 0 through the other two points (MODEL.md s.2; {found}): move the "
              f"other points")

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
        U_C, K, A = np.linalg.solve(*self._fit_system())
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
    model: str = _text()    # "current" (the paper's) or "power" (ideal converter)
    # eta_ESC, "power" model only: hobby ESCs 0.85-0.98; below 0.5 an ESC is a heater
    efficiency: float = quantity("", 0.5, 1.0)
    # PI speed-controller gains (dynamic mode only): non-negative; no physical upper limit
    Kp: float = quantity("V/(rad/s)", 0.0, math.inf, "[)")
    Ki: float = quantity("V/rad", 0.0, math.inf, "[)")

    def _check(self):
        if self.model not in self.MODELS:
            _fail(self.section, "model", f"must be one of {', '.join(map(repr, self.MODELS))}, "
                  f"got {self.model!r}")


@dataclass(frozen=True)
class Motor(_Section):
    """BLDC motor, one per fan; ``n_units`` of them share the pack (MODEL.md section 4)."""

    section: ClassVar[str] = "motor"
    KT_OVER_KV: ClassVar[tuple[float, float]] = (0.5, 2.0)
    # motor+fan units sharing the pack: bwb6 has 6, distributed-propulsion demonstrators about 14-18
    n_units: int = count(1, 64)
    # back-EMF constant: hobby BLDC motors 100-3000 rpm/V = 0.003-0.1 V s/rad; 1 V s/rad is
    # 10 rpm/V, an industrial motor (catches rpm/V entries)
    KV: float = quantity("V s/rad", 0.0, 1.0, "(]")
    # torque constant: = KV in SI for an ideal motor (power balance); _check keeps KT/KV in
    # KT_OVER_KV (a ratio far from 1 is a unit mix-up)
    KT: float = quantity("N m/A", 0.0, 1.0, "(]")
    R: float = quantity("ohm", 0.0, 10.0, "(]")          # winding resistance R_M: small BLDC 0.01-1 ohm
    # viscous damping K_D >= 0; _check: the no-load current K_D omega_max/K_T stays below I_max
    damping: float = quantity("N m s/rad", 0.0, math.inf, "[)")
    inertia: float = quantity("kg m^2", 0.0, 1.0, "(]")  # rotor inertia J_M: small BLDC 1e-6 to 1e-3
    I_max: float = quantity("A", 0.0, 1000.0, "(]")      # maximum motor current
    # highest speed: 20000 rad/s is 190000 rpm (catches rpm entries); the fan tip stays
    # subsonic (Aircraft check)
    omega_max: float = quantity("rad/s", 0.0, 20000.0, "(]")

    def _check(self):
        low, high = self.KT_OVER_KV
        self._within("KT", Limits(low * self.KV, high * self.KV, "[]", "N m/A"),
                     f"(KT/KV in [{low:g}, {high:g}]: in SI KT = KV for an ideal motor, a ratio far from 1 mixes units)")
        self._within("damping", Limits(0.0, self.I_max * self.KT / self.omega_max, "[)", "N m s/rad"),
                     f"(the no-load current K_D omega_max/K_T below I_max = {self.I_max:g} A, Eq. 16)")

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
    expressions alike.  On the table's range the fit must give CT > 0,
    CQ > 0 and an efficiency eta_P = J CT/(2 pi CQ) < 1.
    """

    section: ClassVar[str] = "ducted_fan"
    FIT_DEGREE: ClassVar[int] = 3
    FIT_CHECK_POINTS: ClassVar[int] = 201  # where the fit is checked on [J_0, J_max]
    diameter: float = quantity("m", 0.0, 5.0, "(]")      # D_P: ducted fans of small aircraft 0.05-1 m
    inertia: float = quantity("kg m^2", 0.0, 10.0, "(]")  # J_P (dynamic mode only)
    # advance ratio table: forward flight J >= 0; fans and propellers stop producing thrust below J = 5
    J: tuple[float, ...] = _table("", 0.0, 10.0)
    # thrust coefficient: positive on the table, the model keeps J <= J_max (MODEL.md s.6) where the fans push
    CT: tuple[float, ...] = _table("", 0.0, math.inf, "()")
    CQ: tuple[float, ...] = _table("", 0.0, math.inf, "()")  # torque coefficient: the fan absorbs power
    fit: FanFit | None = field(default=None, compare=False, metadata={"toml": False})

    def _check(self):
        points = self.FIT_DEGREE + 1
        if len(self.J) < points:
            _fail(self.section, "J", f"needs at least {points} table points for the cubic fit, got {len(self.J)}")
        for key in ("CT", "CQ"):
            if len(getattr(self, key)) != len(self.J):
                _fail(self.section, key, f"has {len(getattr(self, key))} values but J has {len(self.J)}")
        if any(b <= a for a, b in zip(self.J, self.J[1:])):
            _fail(self.section, "J", f"must be strictly increasing, got {list(self.J)}")
        if self.fit is not None and (len(self.fit) != 2 or not all(map(callable, self.fit))):
            _fail(self.section, "fit", "must be a pair of callables (CT(J), CQ(J))")
        self._check_fit()

    def _check_fit(self):
        J = np.linspace(self.J[0], self.J[-1], self.FIT_CHECK_POINTS)
        key = "fit" if self.fit is not None else None
        try:
            CT = np.asarray(self.thrust_coefficient(J), dtype=float)
            CQ = np.asarray(self.torque_coefficient(J), dtype=float)
        except Exception as error:  # a user-supplied fit that fails on an array of J
            _fail(self.section, "fit", f"failed on a numpy array of J: {error}")
        for name, values in (("CT", CT), ("CQ", CQ)):
            bad = np.nonzero(~(np.isfinite(values) & (values > 0)))[0]
            if len(bad):
                _fail(self.section, key or name, f"the fit of {name} must be positive on the table's range "
                      f"[{self.J[0]:g}, {self.J[-1]:g}] (MODEL.md s.5-6), got {name}({J[bad[0]]:.4g}) = "
                      f"{values[bad[0]]:.4g}")
        eta = J * CT / (2 * math.pi * CQ)
        worst = int(np.argmax(eta))
        if not eta[worst] < 1:
            _fail(self.section, key or "CQ", f"the fitted efficiency eta_P = J CT/(2 pi CQ) must be in [0, 1) "
                  f"(a fan returns less power than its shaft takes, MODEL.md s.5), got {eta[worst]:.4g} "
                  f"at J = {J[worst]:.4g}")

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
    # cells in series and in parallel: at least one; 1000 is beyond any small aircraft's pack
    NS_min: int = count(1, 1000)
    NS_max: int = count(1, 1000)
    NP_min: int = count(1, 1000)
    NP_max: int = count(1, 1000)

    def _check(self):
        self._ordered("NS_min", "NS_max", strict=False)
        self._ordered("NP_min", "NP_max", strict=False)


# -- the cell's temperature (beyond the paper; docs/MODEL.md s.12) -----------------------------

GAS_CONSTANT = 8.314462618   # J/(mol K), the molar gas constant R (CODATA 2018, exact)
ZERO_CELSIUS = 273.15        # K


def _flag(section: str, key: str, value) -> bool:
    if not isinstance(value, bool):
        _fail(section, key, f"expected true or false, got {value!r}")
    return value


@dataclass(frozen=True)
class CellThermal(_Section):
    """A cell's thermal data (docs/MODEL.md s.12): the table ``[<cell>.thermal]`` of the catalogue
    (emodel/data/cells.toml), each value with its source there; :func:`cell_thermal`."""

    section: ClassVar[str] = "thermal"
    # specific heat of a whole Li-ion cell: measured values of 18650 and 21700 cells lie at
    # 800-1100 J/(kg K); water's 4186 bounds anything a cell is made of (catches kJ/(kg K))
    c_p: float = quantity("J/(kg K)", 100.0, 4186.0)
    # can diameter and length: the surface area pi d L + pi d^2/2 through which the cell is cooled
    # (18650: 18 x 65 mm, 21700: 21 x 70 mm); 1 m bounds any cell (catches mm)
    diameter: float = quantity("m", 0.0, 1.0, "(]")
    length: float = quantity("m", 0.0, 1.0, "(]")
    # the datasheet's highest discharge temperature: 60 C for most Li-ion cells, 80 C for some power
    # cells; above 0 C and at most 120 C (separators melt at 130 C)
    T_max: float = quantity("K", ZERO_CELSIUS, ZERO_CELSIUS + 120.0, "(]")
    # activation energy of the internal resistance, R(T) = R_ref exp(E_a/R (1/T - 1/T_ref)):
    # 0 is a resistance independent of temperature; 100 kJ/mol is beyond any Li-ion cell's
    E_a: float = quantity("J/mol", 0.0, 1.0e5)
    # where the cell's R_internal holds: the datasheets' 25 C
    T_ref: float = quantity("K", ZERO_CELSIUS - 40.0, ZERO_CELSIUS + 80.0, default=ZERO_CELSIUS + 25.0)

    @property
    def area(self) -> float:
        """Surface of the cylindrical can, pi d L + pi d^2/2, m^2."""
        return math.pi * self.diameter * self.length + 0.5 * math.pi * self.diameter**2

    def arrhenius_exponent(self, T):
        """E_a/R (1/T - 1/T_ref) at cell temperature T (K): R(T) = R_ref exp(this); numpy or Pyomo."""
        return self.E_a / GAS_CONSTANT * (1.0 / T - 1.0 / self.T_ref)

    def resistance(self, R_ref, T):
        """R(T) = R_ref exp(E_a/R (1/T - 1/T_ref)), ohm, at cell temperature T (K); numpy."""
        return R_ref * np.exp(self.arrhenius_exponent(T))


@dataclass(frozen=True)
class Thermal(_Section):
    """The aircraft file's ``[thermal]`` table: how the battery bay is cooled, the cooling air and the
    cells' start temperature (docs/MODEL.md s.12).  Off unless ``enabled`` (``thermal=True``,
    ``--thermal``): the paper's tasks have no temperature.

    The film coefficient is h = h_still + h_forced (V/V_ref)^forced_exponent, or h_still alone in a
    ``sealed`` bay; the cooling air is the ISA temperature T0 - L h plus ``T_offset`` (a hot day);
    the cells start at that air temperature plus ``T_start_above_air``.  ``cell`` (a table
    ``[thermal.cell]`` of :class:`CellThermal` keys) is the thermal data of the aircraft's cell, in
    place of the catalogue's (for a cell the catalogue has none for; ``with_cell`` drops it).
    """

    section: ClassVar[str] = "thermal"
    # natural convection from a cylinder in still air: 2-25 W/(m^2 K); 100 bounds it
    h_still: float = quantity("W/(m^2 K)", 0.0, 100.0)
    # forced convection at V_ref: air-cooled packs reach 10-100 W/(m^2 K); 1000 is liquid cooling
    h_forced: float = quantity("W/(m^2 K)", 0.0, 1000.0)
    V_ref: float = quantity("m/s", 0.0, 100.0, "(]")
    # Nu ~ Re^n: 0.5 laminar, 0.8 turbulent flow over the cells (Incropera and DeWitt, ch. 7)
    forced_exponent: float = quantity("", 0.0, 1.0, default=0.8)
    # ISA + offset: hot days are ISA + 15 to + 35 K at sea level (a 40 C day is ISA + 24.85 K)
    T_offset: float = quantity("K", -60.0, 60.0, default=0.0)
    # cells soaked warmer (or colder) than the air at the start: a bay in the sun
    T_start_above_air: float = quantity("K", -60.0, 60.0, default=0.0)
    sealed: bool = field(default=False, metadata={"flag": True})
    enabled: bool = field(default=False, metadata={"flag": True})
    cell: CellThermal | None = None

    def _check(self):
        for key in ("sealed", "enabled"):
            _flag(self.section, key, getattr(self, key))
        if self.cell is not None and not isinstance(self.cell, CellThermal):
            object.__setattr__(self, "cell", CellThermal.from_table(self.cell, section="thermal.cell"))

    def film_coefficient(self, V):
        """h (W/(m^2 K)) at airspeed V (m/s); numpy or Pyomo (V in m/s as a number)."""
        if self.sealed or self.h_forced == 0.0:
            return self.h_still
        return self.h_still + self.h_forced * (V / self.V_ref) ** self.forced_exponent

    def air_temperature(self, environment: Environment, h):
        """Cooling-air temperature, K: ISA T0 - L h plus T_offset (h in m; numpy or Pyomo)."""
        return environment.T0 - environment.lapse_rate * h + self.T_offset


@dataclass(frozen=True)
class RateLimits(_Section):
    """How fast the controls may move: |d alpha/dt| and |d nu/dt| at most these (beyond the paper,
    which has no rate limits: docs/MODEL.md, "Rate limits").  An aircraft file with this table has
    them applied in every phase of every mission built for it (Mission.add_phase);
    :meth:`Aircraft.without_rate_limits` (``--no-rate-limits``) is the paper's formulation."""

    section: ClassVar[str] = "rate_limits"
    # angle-of-attack rate: positive; a whole turn per second is beyond any airframe's pitch response
    alpha_deg_per_s: float = quantity("deg/s", 0.0, 360.0, "(]")
    # duty-cycle (throttle) slew, share of full throttle per second: positive; 100/s (0 to full in
    # 10 ms) is beyond any ESC's ramp
    duty_cycle_per_s: float = quantity("1/s", 0.0, 100.0, "(]")

    def per_second(self) -> dict[str, float]:
        """The limits in the model's units, by control: alpha in rad/s, nu in 1/s."""
        return {"alpha": math.radians(self.alpha_deg_per_s), "nu": self.duty_cycle_per_s}

    def describe(self) -> str:
        return f"|d alpha/dt| <= {self.alpha_deg_per_s:g} deg/s, |d nu/dt| <= {self.duty_cycle_per_s:g} /s"


_SECTIONS = {
    "environment": Environment,
    "airframe": Airframe,
    "cell": Cell,
    "esc": ESC,
    "motor": Motor,
    "ducted_fan": DuctedFan,
    "design": Design,
}

# sections an aircraft file may leave out: the key, its class; the Aircraft field is None without it
_OPTIONAL_SECTIONS = {
    "rate_limits": RateLimits,
    "thermal": Thermal,
}


# -- mission tables -------------------------------------------------------------------------

@dataclass(frozen=True)
class MissionTable(_Section):
    """A mission's table ``[missions.<name>]``, declared like the aircraft's sections.

    Subclass it as a frozen dataclass whose fields are the table's keys, each
    declared with ``quantity(unit, low, high, bounds)`` (or ``count``), set
    ``section = "missions.<name>"``, put checks between keys in ``_check``
    and checks against the aircraft (its cell, its altitude range) in
    ``check(aircraft)``; then read it with
    ``aircraft.mission_table("<name>", MyTable)``.
    """

    section: ClassVar[str] = "missions"

    def check(self, aircraft: "Aircraft") -> None:
        """Checks that need the aircraft (none by default); raise through ``self._within``."""


@dataclass(frozen=True)
class FlightTaskTable(MissionTable):
    """Start and end of the paper's flight tasks (MODEL.md s.7): steady level flight at
    ``h0``, ending at ``h0 + dh``, with ``initial_consumed`` Ah per cell already drawn."""

    section: ClassVar[str] = "missions.task"
    # the ISA troposphere the model holds: 0 <= h <= 11000 m (Environment.ALTITUDE_MAX)
    h0: float = quantity("m", 0.0, Environment.ALTITUDE_MAX)
    dh: float = quantity("m", -Environment.ALTITUDE_MAX, Environment.ALTITUDE_MAX)  # check(): h0 + dh too
    # Q_B(t0) per cell; check(): below the cell's Q_rated (SoC > 0 at the start)
    initial_consumed: float = quantity("Ah", 0.0, 300.0, "[)")

    def check(self, aircraft):
        top = Environment.ALTITUDE_MAX
        self._within("dh", Limits(-self.h0, top - self.h0, "[]", "m"),
                     f"(the final altitude h0 + dh in [0, {top:g}] m with h0 = {self.h0:g} m)")
        cell = aircraft.cell
        self._within("initial_consumed", Limits(0.0, cell.Q_rated, "[)", "Ah"),
                     f"(below Q_rated of cell {cell.name}: SoC > 0 at the start)")


@dataclass(frozen=True)
class MaxRangeTable(FlightTaskTable):
    """Flight task (1), maximum range: spend ``capacity_fraction`` of the capacity
    left, Q_B(t_f) - Q_B(0) = capacity_fraction (Q_max - Q_B(0)) (MODEL.md s.7)."""

    section: ClassVar[str] = "missions.max_range"
    # a fraction of what is left: 0 flies nowhere; check(): the end must keep SoC >= 0
    capacity_fraction: float = quantity("", 0.0, 1.0, "(]")

    def check(self, aircraft):
        super().check(aircraft)
        cell, Q0 = aircraft.cell, self.initial_consumed
        # SoC(t_f) >= 0 (MODEL.md s.6): Q0 + f (Q_max - Q0) <= Q_rated; this also keeps the end
        # short of the voltage's pole at Q_max
        self._within("capacity_fraction", Limits(0.0, (cell.Q_rated - Q0) / (cell.Q_max - Q0), "(]"),
                     f"(SoC >= 0 at the end for cell {cell.name}: initial_consumed + capacity_fraction "
                     f"(Q_max - initial_consumed) <= Q_rated = {cell.Q_rated:g} Ah)")

    def budget(self, cell: Cell) -> float:
        """Ah per cell to spend: capacity_fraction (Q_max - initial_consumed)."""
        return self.capacity_fraction * (cell.Q_max - self.initial_consumed)


@dataclass(frozen=True)
class MinCapacityTable(FlightTaskTable):
    """Flight task (2), minimum capacity for ``distance`` with SoC(t_f) >= ``soc_final_min``."""

    section: ClassVar[str] = "missions.min_capacity"
    # ground distance x(t_f): positive; 1000 km is beyond any battery-electric small aircraft
    distance: float = quantity("m", 0.0, 1.0e6, "(]")
    # final state-of-charge reserve; check(): below the SoC at the start
    soc_final_min: float = quantity("", 0.0, 1.0, "[)")

    def check(self, aircraft):
        super().check(aircraft)
        self._within("soc_final_min", Limits(0.0, 1.0 - self.initial_consumed / aircraft.cell.Q_rated, "[)"),
                     f"(below the SoC at the start, 1 - initial_consumed/Q_rated for cell {aircraft.cell.name})")


@dataclass(frozen=True)
class ClimbTable(FlightTaskTable):
    """Flight task (3), climb: minimise W1 DoD(t_f) + W2 t_f (MODEL.md s.7)."""

    section: ClassVar[str] = "missions.climb"
    W1: float = quantity("", 0.0, math.inf, "[)")     # weight on the depth of discharge
    W2: float = quantity("1/s", 0.0, math.inf, "[)")  # weight on the flight time

    def _check(self):
        if not self.W1 + self.W2 > 0:
            _fail(self.section, "W1", "W1 and W2 must not both be 0: the objective W1 DoD(t_f) + W2 t_f "
                  "would be constant; give one a positive weight")


READY_TABLES: dict[str, type[MissionTable]] = {
    cls.section.split(".", 1)[1]: cls for cls in (MaxRangeTable, MinCapacityTable, ClimbTable)
}
"""The tables of the ready flight tasks, validated whenever an aircraft is built."""

_Table = TypeVar("_Table", bound=MissionTable)


def _check_free_table(name: str, table: Mapping[str, Any]):
    """A table no mission declared here: finite numbers only."""
    for key, value in table.items():
        if not _is_number(value) or not math.isfinite(value):
            raise ParameterError(f"must be a finite number (a mission table holds numbers), got {value!r}",
                                 key=f"missions.{name}.{key}")


# -- the aircraft ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Aircraft:
    """A complete parameter set.

    ``missions`` holds the raw [missions.*] tables (read one validated with
    :meth:`mission_table`); ``source`` is the file the set came from (None
    for a set built in Python), named in every error message.
    """

    name: str
    environment: Environment
    airframe: Airframe
    cell: Cell
    esc: ESC
    motor: Motor
    ducted_fan: DuctedFan
    design: Design
    missions: dict[str, dict] = field(default_factory=dict)
    thermal: Thermal | None = None      # the [thermal] table (beyond the paper), None without one
    rate_limits: RateLimits | None = None   # the [rate_limits] table (beyond the paper), None without one
    source: str | None = field(default=None, compare=False)

    def __post_init__(self):
        try:
            self._check()
        except ParameterError as error:
            raise error.located(self.source) from None

    def _check(self):
        for key, cls in _SECTIONS.items():
            if not isinstance(getattr(self, key), cls):
                raise ParameterError(f"expected an emodel.params.{cls.__name__}, got "
                                     f"{type(getattr(self, key)).__name__}", key=key)
        for key, cls in _OPTIONAL_SECTIONS.items():
            if getattr(self, key) is not None and not isinstance(getattr(self, key), cls):
                raise ParameterError(f"expected an emodel.params.{cls.__name__} or None, got "
                                     f"{type(getattr(self, key)).__name__}", key=key)
        # the fan tip, omega D/2, stays subsonic: the CT(J), CQ(J) table is incompressible
        a0, D = self.environment.speed_of_sound, self.ducted_fan.diameter
        _within("motor.omega_max", self.motor.omega_max, Limits(0.0, 2 * a0 / D, "()", "rad/s"),
                f"(fan tip speed omega D/2 below the speed of sound {a0:.4g} m/s for D = {D:g} m)")
        if not isinstance(self.missions, Mapping):
            raise ParameterError("expected a table of [missions.<name>] tables", key="missions")
        for name, table in self.missions.items():
            if not isinstance(table, Mapping):
                raise ParameterError(f"expected a table, got {type(table).__name__}", key=f"missions.{name}")
            if name in READY_TABLES:
                self._mission_table(name, READY_TABLES[name])
            else:
                _check_free_table(name, table)

    def _mission_table(self, name: str, table: type[_Table]) -> _Table:
        section = f"missions.{name}"
        if name not in self.missions:
            known = ", ".join(self.missions) or "none"
            raise ParameterError(f"missing table [{section}] (tables in this file: {known})", key=section)
        result = table.from_table(self.missions[name], section=section)
        try:
            result.check(self)
        except ParameterError as error:
            raise error.relabelled(table.section, section) from None
        return result

    def mission_table(self, name: str, table: type[_Table]) -> _Table:
        """The table ``[missions.<name>]`` validated as ``table`` (a MissionTable subclass),
        e.g. ``aircraft.mission_table("max_range", MaxRangeTable)``; a missing table, a
        missing or unknown key or a value out of range is one ParameterError line."""
        try:
            return self._mission_table(name, table)
        except ParameterError as error:
            raise error.located(self.source) from None

    def with_cell(self, cell: "str | Cell") -> "Aircraft":
        """This aircraft with another cell: a catalogue name (``"INR18650-30Q"``, see
        :func:`cell_catalogue`) or a Cell; the mission tables are checked against it.  A [thermal.cell]
        table was the old cell's: the new cell's thermal data are the catalogue's."""
        new = load_cell(cell) if isinstance(cell, str) else cell
        source = None if self.source is None else f"{self.source} with cell {new.name}"
        thermal = self.thermal if self.thermal is None or self.thermal.cell is None else \
            dataclasses.replace(self.thermal, cell=None)
        return dataclasses.replace(self, cell=new, thermal=thermal, source=source)

    def without_rate_limits(self) -> "Aircraft":
        """This aircraft without its [rate_limits]: the paper's formulation (MODEL.md), in which the
        controls may jump between nodes."""
        if self.rate_limits is None:
            return self
        source = None if self.source is None else f"{self.source} without rate limits"
        return dataclasses.replace(self, rate_limits=None, source=source)

    @property
    def formulation(self) -> str:
        """Which formulation a mission on this aircraft solves, in one phrase for a report."""
        if self.rate_limits is None:
            text = "the paper's (no rate limits on the controls)"
        else:
            text = f"the paper's with the aircraft's rate limits ({self.rate_limits.describe()})"
        if self.thermal_enabled:   # beyond the paper too
            text += ", plus the cells' temperature and its limit (docs/MODEL.md s.12)"
        return text

    @property
    def esc_model(self) -> str:
        """How the ESCs are modelled (MODEL.md s.4): "current" (the paper's) or "power" (an ideal
        converter); the aircraft file's ``[esc] model`` unless :meth:`with_esc_model` changed it."""
        return self.esc.model

    def with_esc_model(self, model: str | None) -> "Aircraft":
        """This aircraft with its ESCs modelled as ``model`` (one of ``ESC.MODELS``; None: as they
        are); every mission, steady state and study built for it uses that model."""
        if model is None:
            return self
        if model not in ESC.MODELS:
            raise ParameterError(f"unknown ESC model {model!r}; the ESC models are {', '.join(ESC.MODELS)}",
                                 key="esc.model")
        if model == self.esc.model:
            return self
        return dataclasses.replace(self, esc=dataclasses.replace(self.esc, model=model))

    def with_thermal(self, enabled: bool = True) -> "Aircraft":
        """This aircraft with its cells' temperature modelled (docs/MODEL.md s.12) or not; it needs a
        [thermal] table, and thermal data for its cell (the catalogue's, or [thermal.cell])."""
        if enabled:
            self.cell_thermal()
        elif self.thermal is None:
            return self
        return dataclasses.replace(self, thermal=dataclasses.replace(self.thermal, enabled=bool(enabled)))

    @property
    def thermal_enabled(self) -> bool:
        """True when the cells' temperature is modelled (a [thermal] table with enabled = true)."""
        return self.thermal is not None and self.thermal.enabled

    def cell_thermal(self) -> CellThermal:
        """The thermal data of this aircraft's cell: [thermal.cell] if given, else the catalogue's."""
        where = self.source or "the aircraft"
        if self.thermal is None:
            raise ParameterError(f"{where} has no [thermal] table: the cell temperature needs the bay's cooling "
                                 "(h_still, h_forced, V_ref; see emodel/data/bwb6.toml)", key="thermal")
        if self.thermal.cell is not None:
            return self.thermal.cell
        try:
            return cell_thermal(self.cell.name)
        except ParameterError as error:
            raise ParameterError(f"{error.detail}; give it in a [thermal.cell] table (keys: "
                                 f"{', '.join(f.name for f in dataclasses.fields(CellThermal))})",
                                 key="thermal.cell", source=self.source) from None

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], name: str = "aircraft", source: str | None = None) -> "Aircraft":
        """Build and validate from a dict shaped like the TOML file; ``source`` is named in errors."""
        try:
            if not data:
                raise ParameterError("no sections; an aircraft file has the tables "
                                     f"[{'], ['.join(_SECTIONS)}] (see emodel/data/bwb6.toml)")
            unknown = sorted(set(data) - set(_SECTIONS) - set(_OPTIONAL_SECTIONS) - {"missions"})
            if unknown:
                raise ParameterError(f"unknown section (known: {', '.join([*_SECTIONS, *_OPTIONAL_SECTIONS])}, "
                                     "missions)", key=unknown[0])
            sections = {}
            for key, section_cls in _SECTIONS.items():
                if key not in data:
                    raise ParameterError("missing section", key=key)
                table = data[key]
                if section_cls is Cell and isinstance(table, Mapping) and "catalogue" in table:
                    table = _catalogue_cell_table(table)
                sections[key] = section_cls.from_table(table)
            for key, section_cls in _OPTIONAL_SECTIONS.items():
                if key in data:
                    sections[key] = section_cls.from_table(data[key])
            missions = data.get("missions", {})
            if not isinstance(missions, Mapping):
                raise ParameterError("expected a table of [missions.<name>] tables", key="missions")
            missions = {k: dict(v) if isinstance(v, Mapping) else v for k, v in missions.items()}
            return cls(name=name, missions=missions, source=source, **sections)
        except ParameterError as error:
            raise error.located(source) from None


# -- files -----------------------------------------------------------------------------------

_DATA = "data"
_CATALOGUE_FILE = "cells.toml"


def _data_dir():
    return resources.files("emodel") / _DATA


def _bundled_aircraft() -> list[str]:
    return sorted(p.name[:-5] for p in _data_dir().iterdir()
                  if p.name.endswith(".toml") and p.name != _CATALOGUE_FILE)


def _parse(raw: bytes, source: str) -> dict:
    """TOML text of a file as a dict; any failure one ParameterError naming the file."""
    try:
        text = raw.decode("utf-8-sig")  # a byte-order mark from a Windows editor is harmless
    except UnicodeDecodeError as error:
        line = raw[:error.start].count(b"\n") + 1
        raise ParameterError(f"not UTF-8 text (byte 0x{raw[error.start]:02x} in line {line}); "
                             f"save the file as UTF-8", source=source) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ParameterError(f"not valid TOML: {error}", source=source) from None


def load_aircraft(name_or_path: str | Path) -> Aircraft:
    """Load a parameter set: a bundled name ('bwb6') or a path to a TOML file.

    Everything that can be wrong with the file (missing, a directory, not
    UTF-8, not TOML, a key missing, unknown or out of range) is one
    :class:`ParameterError` line naming the file.
    """
    if isinstance(name_or_path, str) and name_or_path in _bundled_aircraft():
        resource = _data_dir() / f"{name_or_path}.toml"
        raw, name, source = resource.read_bytes(), name_or_path, f"emodel/data/{name_or_path}.toml"
    else:
        path = Path(name_or_path)
        source = str(path)
        if path.is_dir():
            raise ParameterError("is a directory, not an aircraft TOML file", source=source)
        if path.exists() and not path.is_file():   # a FIFO or a device is never read: it would block, or never end
            raise ParameterError("is not a regular file, not an aircraft TOML file", source=source)
        if not path.is_file():
            raise ParameterError(f"aircraft file not found: {path} (and no bundled aircraft of that name; "
                                 f"bundled: {', '.join(_bundled_aircraft())})")
        try:
            raw = path.read_bytes()
        except OSError as error:
            raise ParameterError(f"cannot read the file ({error.strerror or error})", source=source) from None
        name = path.stem
    if not raw.strip():
        raise ParameterError("empty file; an aircraft file has the tables "
                             f"[{'], ['.join(_SECTIONS)}] (see emodel/data/bwb6.toml)", source=source)
    return Aircraft.from_dict(_parse(raw, source), name=name, source=source)


# -- the cell catalogue ----------------------------------------------------------------------

@functools.cache
def _catalogue() -> tuple[tuple[str, Cell], ...]:
    source = f"emodel/data/{_CATALOGUE_FILE}"
    data = _parse((_data_dir() / _CATALOGUE_FILE).read_bytes(), source)
    cells = []
    for name, table in data.items():
        try:
            if not isinstance(table, Mapping):
                raise ParameterError(f"expected a table [{name}] of cell parameters", key=name)
            if "name" in table:
                raise ParameterError("the cell's name is its table's name; remove the key", key=f"{name}.name")
            table = {k: v for k, v in table.items() if k != "thermal"}   # its [<cell>.thermal]: cell_thermal()
            cells.append((name, Cell.from_table({"name": name, **table}, section=name)))
        except ParameterError as error:
            raise error.located(source) from None
    return tuple(cells)


@functools.cache
def _thermal_catalogue() -> dict[str, CellThermal]:
    source = f"emodel/data/{_CATALOGUE_FILE}"
    data = _parse((_data_dir() / _CATALOGUE_FILE).read_bytes(), source)
    try:
        return {name: CellThermal.from_table(table["thermal"], section=f"{name}.thermal")
                for name, table in data.items() if isinstance(table, Mapping) and "thermal" in table}
    except ParameterError as error:
        raise error.located(source) from None


def cell_thermal(name: str) -> CellThermal:
    """A catalogue cell's thermal data (its [<name>.thermal] table, docs/MODEL.md s.12)."""
    found = _thermal_catalogue()
    if name not in found:
        raise ParameterError(f"cell {name!r} has no thermal data in the catalogue (cells with thermal data: "
                             f"{', '.join(found)})")
    return found[name]


def cell_catalogue() -> dict[str, Cell]:
    """The bundled catalogue of cells (emodel/data/cells.toml), by name."""
    return dict(_catalogue())


def load_cell(name: str) -> Cell:
    """One catalogue cell by name; an unknown name is a ParameterError listing the known ones."""
    cells = cell_catalogue()
    if name not in cells:
        raise ParameterError(f"unknown cell {name!r}; known cells: {', '.join(cells)}")
    return cells[name]


def _catalogue_cell_table(table: Mapping[str, Any]) -> dict:
    """The [cell] table of an aircraft file that names a catalogue cell: the catalogue's
    values, with each other key of the table replacing the catalogue's value."""
    name = table["catalogue"]
    if not isinstance(name, str):
        raise ParameterError(f"expected a catalogue cell name, got {name!r}", key="cell.catalogue")
    try:
        cell = load_cell(name)
    except ParameterError as error:
        raise ParameterError(error.detail, key="cell.catalogue") from None
    values = {f.name: getattr(cell, f.name) for f in dataclasses.fields(Cell) if f.init}
    overrides = {k: v for k, v in table.items() if k != "catalogue"}
    return {**values, **overrides}
