"""emodel: battery-pack topology and trajectory optimisation for small electric aircraft.

Importing emodel registers the Pyomo solver ``SolverFactory('emodel_ipopt')``
and the transformation ``TransformationFactory('emodel.trapezoidal')``.  It does
not import ``pyomo.environ`` (:mod:`emodel.pyo`): a script that uses Pyomo's
plugins (its solver interfaces, writers, GDP, ...) imports it itself.
"""
import emodel.dae  # noqa: F401  (registers emodel.trapezoidal)
import emodel.solver  # noqa: F401  (registers emodel_ipopt)

__version__ = "0.1.0"
from emodel.params import (  # noqa: E402  parameter sets (issue 3)
    Aircraft, Airframe, Cell, Design, DuctedFan, ESC, Environment, Motor, ParameterError,
    load_aircraft,
)
from emodel.steady import cruise_optimum, design_topology, steady_state  # noqa: E402  (issue 3)
