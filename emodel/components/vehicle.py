"""The whole aircraft: the airframe flown by the propulsion chain (MODEL.md s.1-5).

One place wires the two: the propulsion reads the airframe's airspeed and air
density, the airframe's thrust is the propulsion's and its mass is m_A plus the
cells' (Eq. 26).  A mission phase builds one over its time set; the
steady-flight screen and ``path_limits`` build one at a steady point.
"""

from __future__ import annotations

from pyomo.common.config import ConfigValue, In

from emodel import params, pyo
from emodel.components.airframe import Airframe
from emodel.components.base import ComponentData, component_block, instance_of, time_config, units
from emodel.components.propulsion import Propulsion

__all__ = ["Vehicle", "path_limits"]


@component_block("Vehicle")
class VehicleData(ComponentData):
    """Sub-blocks ``airframe`` and ``propulsion``, wired without extra variables.

    Options: ``aircraft`` (emodel.params.Aircraft), ``time``, ``time_scale``,
    ``dynamic``, ``esc_model`` (None: the aircraft's), ``NS``/``NP`` (shared
    scalar Vars; None: the pack's own), ``integer``.
    """

    CONFIG = time_config(dynamic=True)
    REQUIRED = ("aircraft",)
    CONFIG.declare("aircraft", ConfigValue(domain=instance_of(params.Aircraft), doc="parameter set"))
    CONFIG.declare("esc_model", ConfigValue(default=None, domain=In((None,) + params.ESC.MODELS),
                                            doc='"current" or "power"; None: aircraft.esc.model'))
    CONFIG.declare("NS", ConfigValue(default=None, doc="shared NS Var"))
    CONFIG.declare("NP", ConfigValue(default=None, doc="shared NP Var"))
    CONFIG.declare("integer", ConfigValue(default=False, doc="own NS, NP over the Integers"))

    def build(self):
        super().build()
        ac = self.config.aircraft
        time, time_scale = self.time, self.config.time_scale
        self.airframe = Airframe(params=ac.airframe, env=ac.environment, time=time, time_scale=time_scale)
        self.propulsion = Propulsion(aircraft=ac, time=time, time_scale=time_scale, dynamic=self.config.dynamic,
                                     esc_model=self.config.esc_model, NS=self.config.NS, NP=self.config.NP,
                                     integer=self.config.integer, V=self.airframe.V, rho=self.airframe.rho)
        self.airframe.connect("thrust", self.propulsion.thrust)
        self.airframe.connect("mass", ac.airframe.mass * units.kg + self.propulsion.cell_mass)  # Eq. 26


_LIMITS: dict[int, tuple] = {}


def path_limits(aircraft) -> list:
    """The physical path limits of ``aircraft`` (MODEL.md s.6) as the components
    declare them (:class:`emodel.components.base.PathLimit`), read off a steady
    point Vehicle built once per parameter set."""
    cached = _LIMITS.get(id(aircraft))
    if cached is None or cached[0] is not aircraft:
        if len(_LIMITS) > 32:
            _LIMITS.clear()
        m = pyo.ConcreteModel()
        m.vehicle = Vehicle(aircraft=aircraft)
        cached = _LIMITS[id(aircraft)] = (aircraft, m.vehicle.path_limits())
    return list(cached[1])
