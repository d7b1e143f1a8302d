"""Delta robot kinematics, dynamics, planners and PID in plain numpy/scipy.

No FMI code lives here: the FMUs in ``fmus/`` are thin adapters over this package.
All quantities are SI (m, rad, s, kg, N*m); frames and signs follow
``docs/paper-notes.md``.
"""

__version__ = "0.2.0"
