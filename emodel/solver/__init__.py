"""Pyomo model -> CasADi graph -> IPOPT (emodel's C-interface binding, cyipopt or CasADi nlpsol).

Importing this package registers ``pyo.SolverFactory('emodel_ipopt')``.
"""
from emodel.solver.nlp import ModelError, PyomoNLP, pin
from emodel.solver.plugin import EmodelIpopt, forget, translated
from emodel.solver.translate import TranslationError

__all__ = ["EmodelIpopt", "ModelError", "PyomoNLP", "TranslationError", "forget", "pin", "translated"]
