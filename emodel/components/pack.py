"""Battery pack of NS series x NP parallel identical cells (MODEL.md section 3, Eq. 12-13, 26)."""

from __future__ import annotations

from pyomo.common.config import Bool, ConfigValue
from pyomo.core.base.var import VarData

from emodel import params, pyo
from emodel.components.base import SECONDS_PER_HOUR, ComponentData, component_block, instance_of, time_config, units

__all__ = ["Pack", "declare_topology"]


def _var_or_none(value):
    if value is not None and not isinstance(value, VarData):
        raise ValueError(f"expected a scalar pyomo Var or Var element (a shared design variable), "
                         f"got {type(value).__name__}")
    return value


@component_block("Pack")
class PackData(ComponentData):
    """NS x NP cells; the topology (NS, NP) is the design variable.

    Options: ``params`` (emodel.params.Cell), ``design`` (emodel.params.Design,
    bounds of NS and NP; optional), ``NS``/``NP`` (scalar Vars shared with
    other blocks, e.g. across mission phases; None: the pack declares its
    own), ``integer`` (own NS, NP with domain Integers), ``time``, and the
    inputs ``U_B``, ``I_B`` (the cell's).

    ``NS``, ``NP``: fix them (``pack.NS.fix(10)``), relax them (default,
    continuous) or make them integer.  When passed in they are References
    (indexed by [None]) to the shared Vars.  Expressions: ``U_BP = NS U_B``,
    ``I_BP = NP I_B``, ``cell_mass = NS NP m_C``.  With a time set, the state
    ``E`` (Wh): the pack energy drawn, dE/dt = U_BP I_BP (``energy_drawn``).
    """

    CONFIG = time_config(dynamic=False)
    REQUIRED = ("params",)
    CONFIG.declare("params", ConfigValue(domain=instance_of(params.Cell), doc="cell parameters"))
    CONFIG.declare("design", ConfigValue(default=None, domain=instance_of(params.Design),
                                         doc="topology box: bounds of NS and NP"))
    CONFIG.declare("NS", ConfigValue(default=None, domain=_var_or_none, doc="shared NS Var"))
    CONFIG.declare("NP", ConfigValue(default=None, domain=_var_or_none, doc="shared NP Var"))
    CONFIG.declare("integer", ConfigValue(default=False, domain=Bool,
                                          doc="declare own NS, NP over the Integers"))
    CONFIG.declare("U_B", ConfigValue(default=None, doc="cell terminal voltage (V)"))
    CONFIG.declare("I_B", ConfigValue(default=None, doc="cell current (A)"))

    def build(self):
        super().build()
        p = self.config.params
        for name in ("NS", "NP"):
            shared = getattr(self.config, name)
            if shared is not None:
                self.add_component(name, pyo.Reference(shared))
        if self.config.NS is None or self.config.NP is None:
            declare_topology(self, self.config.design, integer=self.config.integer,
                             names=[n for n in ("NS", "NP") if getattr(self.config, n) is None])

        self.add_input("U_B", self.config.U_B, units=units.V, default=p.U_nom,
                       doc="cell terminal voltage")
        self.add_input("I_B", self.config.I_B, units=units.A, default=p.I_curve, doc="cell current")
        self.add_expression("U_BP", lambda b, t: b.NS[None] * b.U_B[t], doc="pack voltage, Eq. 12")
        self.add_expression("I_BP", lambda b, t: b.NP[None] * b.I_B[t], doc="pack current, Eq. 13")
        self.add_expression("cell_mass", lambda b, t: b.NS[None] * b.NP[None] * p.mass * units.kg,
                            doc="mass of the cells, NS NP m_C (Eq. 26)", over_time=False)
        if self.time is not None:
            # The pack energy as a state, so that every transcription integrates it
            # with its own scheme (MODEL.md s.7: E = integral of U_BP I_BP dt).
            E_scale = 100.0  # Wh, the order of a bwb6 mission
            # No bound: E(t0) = 0 is fixed, and a lower bound of 0 beside it makes IPOPT's bound
            # push move the early nodes off their defects (max_range, nfe 240: 99 iterations
            # with the bound, 63 without); I_B >= 0 keeps E non-decreasing anyway.
            self.add_state("E", units=units.W * units.hr, bounds=(None, None), initialize=0.0,
                           scale=1.0 / E_scale, doc="pack energy drawn", ode_name="energy_drawn",
                           rhs=lambda b, t: b.U_BP[t] * b.I_BP[t] / SECONDS_PER_HOUR)


def declare_topology(block, design, *, integer=False, names=("NS", "NP")):
    """The design variables NS and NP on ``block`` (MODEL.md s.3), bounded by the
    design box (``emodel.params.Design``; None: at least one cell), continuous
    unless ``integer``, starting mid-box.  The one place they are declared: a
    pack without shared ones calls it, and so does a mission for its phases."""
    boxes = {"NS": (design.NS_min, design.NS_max) if design else (1, None),
             "NP": (design.NP_min, design.NP_max) if design else (1, None)}
    for name in names:
        low, high = boxes[name]
        start = low if high is None else 0.5 * (low + high)
        var = pyo.Var(units=units.dimensionless, bounds=(low, high), initialize=start,
                      domain=pyo.Integers if integer else pyo.Reals,
                      doc=f"number of cells {'in series' if name == 'NS' else 'in parallel'} (design variable)")
        block.add_component(name, var)
        if not hasattr(block, "scaling_factor"):
            block.scaling_factor = pyo.Suffix(direction=pyo.Suffix.EXPORT)
        block.scaling_factor[var] = 1.0 / (high or start)
