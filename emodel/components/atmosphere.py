"""ISA troposphere density (MODEL.md section 1)."""

from __future__ import annotations

from pyomo.common.config import ConfigValue

from emodel import params
from emodel.components.base import ComponentData, component_block, instance_of, time_config, units

__all__ = ["Atmosphere"]


@component_block("Atmosphere")
class AtmosphereData(ComponentData):
    """Air density at altitude ``h``: rho = rho0 (1 - L h/T0)^(g/(R L) - 1).

    Options: ``params`` (emodel.params.Environment), ``time``, input ``h``
    (altitude, m).  Expression ``rho`` (kg/m^3): no variables, the density is
    substituted wherever it is used.
    """

    CONFIG = time_config(dynamic=False)
    REQUIRED = ("params",)
    CONFIG.declare("params", ConfigValue(domain=instance_of(params.Environment),
                                         doc="environment constants"))
    CONFIG.declare("h", ConfigValue(default=None, doc="altitude (m)"))

    def build(self):
        super().build()
        p = self.config.params
        self.add_input("h", self.config.h, units=units.m, default=0.0, doc="altitude")
        lapse = p.lapse_rate * units.K / units.m
        T0 = p.T0 * units.K
        self.add_expression("rho", lambda b, t: (
            p.rho0 * units.kg / units.m**3 * (1 - lapse * b.h[t] / T0) ** p.density_exponent),
            doc="ISA troposphere density")
