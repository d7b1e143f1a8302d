"""Our FMUs: thin pythonfmu adapters over ``components`` (``sources/``), the native plant in C
(``native/``), and how they are built (:mod:`fmus.build`).

Importing this package is cheap: the names below are all it holds.
"""

BUILT_IN = ("DeltaPlanner", "DeltaController", "DeltaPlant", "DeltaMultibody", "DeltaPlantNative",
            "DeltaPlantNative3", "DeltaPlantElastic")
"""Every FMU this project builds, by model name (a scenario may name them instead of a file)."""

FMU_DIR = "build/fmus"
"""Where our FMUs are built by default, relative to the current folder (the command line's ``--fmu-dir``,
:func:`orchestrator.run`'s ``fmu_dir``)."""

DEFAULT = ("DeltaPlanner", "DeltaController", "DeltaPlant")
"""What the paper's experiment needs (pythonfmu only: no compiler, no optional extra)."""
