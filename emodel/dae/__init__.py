"""pyomo.dae extensions: the trapezoidal collocation transformation.

Importing this package registers ``TransformationFactory('emodel.trapezoidal')``.
"""
from emodel.dae.trapezoidal import TrapezoidalTransformation

__all__ = ["TrapezoidalTransformation"]
