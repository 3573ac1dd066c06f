"""emodel.pyo: Pyomo's modelling names without pyomo.environ (issue 12), the very objects
pyomo.environ gives, so a user's model built with pyomo.environ mixes with emodel's blocks."""
import pyomo.environ

import emodel.pyo


def test_every_name_is_pyomo_environs_own_object():
    names = [n for n in vars(emodel.pyo) if not n.startswith("_") and n != "annotations"]
    assert len(names) >= 25
    for name in names:
        assert getattr(emodel.pyo, name) is getattr(pyomo.environ, name), name
