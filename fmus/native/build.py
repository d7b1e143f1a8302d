"""Build the native plant FMUs from C: DeltaPlantNative.fmu and DeltaPlantNative3.fmu.

``DeltaPlantNative.fmu`` is one FMI 2.0 FMU with both interfaces, Model Exchange
(continuous states theta[1..3] rad, omega[1..3] rad/s, no events) and
Co-Simulation (RK4 with tau held over the communication step, as
:meth:`components.plant.ScalarModel.rk4_step`). ``DeltaPlantNative3.fmu`` is the
FMI 3.0 Co-Simulation build of the same C model. Both have the variables and
contract of the pythonfmu ``DeltaPlant`` (fmus/sources/delta_plant_fmu.py).

This module is the build entry (``python -m fmus.native.build [out_dir]``). The parts:

* :mod:`fmus.native.variables`: the variables table, declared once, which writes both
* :mod:`fmus.native.model_description`: modelDescription.xml, FMI 2.0 and FMI 3.0, and
* :mod:`fmus.native.c_header`: the C header ``delta_plant_variables.h``;
* :mod:`fmus.native.compile_and_zip`: the C compiler call and the deterministic .fmu zip;
* :mod:`fmus.native.build_token`: the token that names the sources, and the staleness check.

The public names of the former one-module build stay importable from here.
"""
from __future__ import annotations

import platform
import sys
import tempfile
from pathlib import Path

from components import parameters as _parameters

from .. import FMU_DIR
from ..toolchain import missing
from .build_token import is_current, token
from .c_header import STRING_MAX, c_string, variables_header
from .compile_and_zip import (C_PASSIVE_LINK_SPLITS, CFLAGS, HEADERS, MODEL_SOURCES, NATIVE, NativeBuildError,
                              binary_name, c_files, compile_fmu, platforms, zip_fmu)
from .model_description import AUTHOR, DESCRIPTION, GENERATION_TOOL, STEP_SIZE, UNITS, model_description
from .variables import FMUS, THETA0, Variable, variables

__all__ = ["AUTHOR", "CFLAGS", "C_PASSIVE_LINK_SPLITS", "DEFAULT_OUT", "DESCRIPTION", "FMUS", "GENERATION_TOOL",
           "HEADERS", "MODEL_SOURCES", "NATIVE", "NativeBuildError", "PYTHON_SOURCES", "STEP_SIZE", "STRING_MAX",
           "THETA0", "UNITS", "Variable", "binary_name", "build_native_fmus", "c_files", "c_string", "compile_fmu",
           "is_current", "main", "model_description", "platforms", "source_files", "token",
           "unavailable_reason", "variables", "variables_header", "zip_fmu"]

DEFAULT_OUT = Path(FMU_DIR)

#: the modules in fmus/native/ whose code decides what a build writes
PYTHON_SOURCES = ("variables.py", "model_description.py", "c_header.py", "compile_and_zip.py", "build_token.py",
                  "build.py")


def source_files() -> list[Path]:
    """Every file a build reads from this project (to watch for staleness): the C sources and headers,
    the modules of :data:`PYTHON_SOURCES` (the variables table and its writers) and
    components/parameters.py (the start values)."""
    return c_files() + [NATIVE / m for m in PYTHON_SOURCES] + [Path(_parameters.__file__).resolve()]


def unavailable_reason() -> str | None:
    """None when the native FMUs can be built here, else one line that says why not."""
    if platforms() is None:
        return (f"native FMUs not built: they are built on Linux x86_64 only "
                f"(this is {sys.platform} {platform.machine()})")
    why = missing()
    return None if why is None else f"native FMUs not built: {why}"


def check_passive_link_splits() -> None:
    """Raise NativeBuildError unless components.parameters names the passive-link lumpings that the C
    model implements, in the same order."""
    if tuple(_parameters.PASSIVE_LINK_SPLITS) != C_PASSIVE_LINK_SPLITS:
        raise NativeBuildError(f"components.parameters.PASSIVE_LINK_SPLITS = {_parameters.PASSIVE_LINK_SPLITS} "
                               f"but the C model implements {C_PASSIVE_LINK_SPLITS}: extend dp_model_init and "
                               f"dp_split_names in fmus/native/delta_plant_model.c")


def build_native_fmus(out_dir=DEFAULT_OUT) -> dict:
    """Build both FMUs into ``out_dir``: {"DeltaPlantNative": Path, "DeltaPlantNative3": Path}.

    Returns {} when they cannot be built here (see :func:`unavailable_reason`);
    raises NativeBuildError when the compiler fails.
    """
    if unavailable_reason() is not None:
        return {}
    check_passive_link_splits()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="delta_native_") as tmp:
        return {model: _build_one(model, Path(tmp) / model, out) for model in FMUS}


def _build_one(model: str, work: Path, out: Path) -> Path:
    """Compile ``model`` in the new folder ``work`` and zip it as ``out``/``model``.fmu; returns that path."""
    work.mkdir()
    current = token(model)
    library = work / f"{model}.so"
    compile_fmu(model, current, work, library)
    path = out / f"{model}.fmu"
    zip_fmu(path, {"modelDescription.xml": model_description(model, current).encode(),
                   binary_name(model): library.read_bytes()})
    return path


def main(argv=None) -> None:
    """``python -m fmus.native.build [out_dir]``: build both FMUs (into build/fmus/ by default) and print
    where, or print why they cannot be built here."""
    argv = sys.argv[1:] if argv is None else argv
    reason = unavailable_reason()
    if reason:
        print(reason)
    for name, p in build_native_fmus(argv[0] if argv else DEFAULT_OUT).items():
        print(f"{name}: {p}")


if __name__ == "__main__":
    main()
