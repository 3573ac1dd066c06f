"""Pyomo's modelling names, without ``pyomo.environ``.

``import pyomo.environ`` imports some 30 of Pyomo's plugin packages (writers, solver
interfaces, GDP, MindtPy, APPSI, PyNumero, ...) to register them; emodel uses none of
them.  Pyomo's own ``pyomo.core``, ``pyomo.opt`` and ``pyomo.dae`` hold every name
emodel models with, and importing only them takes 0.17-0.18 s on this machine where
``pyomo.environ`` takes 0.33-0.39 s (measured: ``python -c "import pyomo.environ"``
against ``python -c "import pyomo.core, pyomo.dae, pyomo.opt"``, four runs each,
interleaved): that difference is a fifth of a ``solve``.

Inside emodel, ``from emodel import pyo`` replaces ``import pyomo.environ as pyo``:
the same objects (``pyo.Var is pyomo.environ.Var``), so a user's model built with
``pyomo.environ`` mixes freely with emodel's blocks.  A user script that imports
``pyomo.environ`` itself loads the plugins as usual.
"""
from pyomo.core import (  # noqa: F401  (re-exported)
    Any,
    Block,
    ConcreteModel,
    Constraint,
    ConstraintList,
    Expression,
    Integers,
    NonNegativeReals,
    Objective,
    Param,
    Reals,
    Reference,
    Suffix,
    TransformationFactory,
    Var,
    cos,
    exp,
    inequality,
    log,
    maximize,
    minimize,
    sin,
    sqrt,
    value,
)
from pyomo.core.base.units_container import units  # noqa: F401
from pyomo.opt import SolverFactory, SolverStatus, TerminationCondition  # noqa: F401
