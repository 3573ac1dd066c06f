"""Battery pack of NS series x NP parallel identical cells (MODEL.md section 3, Eq. 12-13, 26)."""

from __future__ import annotations

import pyomo.environ as pyo
from pyomo.common.config import Bool, ConfigValue
from pyomo.core.base.var import VarData

from emodel import params
from emodel.components.base import ComponentData, component_block, instance_of, time_config, units

__all__ = ["Pack"]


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
    ``I_BP = NP I_B``, ``cell_mass = NS NP m_C``.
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
        p, design = self.config.params, self.config.design
        boxes = {"NS": (design.NS_min, design.NS_max) if design else (1, None),
                 "NP": (design.NP_min, design.NP_max) if design else (1, None)}
        for name, (low, high) in boxes.items():
            shared = getattr(self.config, name)
            if shared is not None:
                self.add_component(name, pyo.Reference(shared))
                continue
            start = low if high is None else round((low + high) / 2)
            self.add_var(name, units=units.dimensionless, bounds=(low, high), initialize=start,
                         scale=1.0 / (high or start), over_time=False,
                         domain=pyo.Integers if self.config.integer else pyo.Reals,
                         doc=f"number of cells {'in series' if name == 'NS' else 'in parallel'}")

        self.add_input("U_B", self.config.U_B, units=units.V, default=p.U_nom,
                       doc="cell terminal voltage")
        self.add_input("I_B", self.config.I_B, units=units.A, default=p.I_curve, doc="cell current")
        self.add_expression("U_BP", lambda b, t: b.NS[None] * b.U_B[t], doc="pack voltage, Eq. 12")
        self.add_expression("I_BP", lambda b, t: b.NP[None] * b.I_B[t], doc="pack current, Eq. 13")
        self.add_expression("cell_mass", lambda b, t: b.NS[None] * b.NP[None] * p.mass * units.kg,
                            doc="mass of the cells, NS NP m_C (Eq. 26)", over_time=False)
