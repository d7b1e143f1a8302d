"""FMI master, scenarios, metrics, plots and the ``delta-cosim`` command line.

Loads FMUs by name with fmpy and connects them by variable name; it knows
nothing of the robot's equations.
"""
