"""Ready missions, written with emodel's public API only.

Each module defines ``build(aircraft, *, NS=None, NP=None, nfe=60,
esc_model=None, dynamic=False) -> emodel.mission.Mission`` and runs as a
script (``python missions/max_range.py``).  A user's own mission file for
``python -m emodel solve --mission path/to/file.py`` follows the same shape.
"""
READY = ("max_range", "min_capacity", "climb", "climb_cruise_descent")
