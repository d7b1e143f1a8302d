"""Native (C) plant FMUs: DeltaPlantNative (FMI 2.0 ME + CS) and DeltaPlantNative3 (FMI 3.0 CS).

Build them with :func:`fmus.native.build.build_native_fmus` (or ``python -m fmus.native.build [out_dir]``);
that module's docstring names the parts the build is made of.
"""
