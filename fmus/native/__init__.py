"""Native (C) plant FMUs: DeltaPlantNative (FMI 2.0 ME + CS) and DeltaPlantNative3 (FMI 3.0 CS).

Build them with :func:`fmus.native.build.build_native_fmus`.
"""
