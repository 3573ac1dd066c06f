"""Pyomo model -> CasADi graph -> IPOPT (emodel's C-interface binding, cyipopt or CasADi nlpsol).

Importing this package registers ``pyo.SolverFactory('emodel_ipopt')``.  A model that declares its
pointwise constraints (``declare_pointwise``, ``emodel.solver.pointwise``) is translated structured,
at a cost that hardly grows with its mesh (``emodel.solver.structured``).  The backend and the
IPOPT options a mission or a campaign solves with are one value it carries
(:class:`~emodel.solver.settings.SolverSettings`).
"""
from emodel.solver.nlp import ModelError, PyomoNLP, pin
from emodel.solver.plugin import EmodelIpopt, forget, translated
from emodel.solver.pointwise import check_declarations, declare_pointwise
from emodel.solver.settings import SolverSettings
from emodel.solver.translate import TranslationError

__all__ = ["EmodelIpopt", "ModelError", "PyomoNLP", "TranslationError", "check_declarations", "declare_pointwise",
           "SolverSettings", "forget", "pin", "translated"]
