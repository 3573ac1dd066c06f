"""Ready missions, written with emodel's public API only.

Each module defines ``build(aircraft, *, NS=None, NP=None, dynamic=False, ...)
-> emodel.mission.Mission`` and runs as a script (``python missions/max_range.py``);
the ESC model travels inside the aircraft (``aircraft.with_esc_model``).  A
user's own mission file for ``python -m emodel solve --mission path/to/file.py``
follows the same shape.
emodel finds these files by their location (``emodel.mission.library``), not
by importing this package, so a ``missions/`` folder of the user's cannot
shadow them.
"""
