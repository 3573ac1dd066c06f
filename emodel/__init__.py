"""emodel: battery-pack topology and trajectory optimisation for small electric aircraft.

Importing emodel registers the Pyomo solver ``SolverFactory('emodel_ipopt')``
and the transformation ``TransformationFactory('emodel.trapezoidal')``.
"""
import emodel.dae  # noqa: F401  (registers emodel.trapezoidal)
import emodel.solver  # noqa: F401  (registers emodel_ipopt)

__version__ = "0.1.0"
