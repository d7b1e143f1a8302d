"""Compile the C sources of a native plant FMU into its shared library and zip it with its
modelDescription.xml into the .fmu.

The system C compiler builds the binaries (plain ``cc``, no CMake, see :mod:`fmus.toolchain`) against
the FMI headers that fmpy ships in ``fmpy/c-code``, with ``-O2 -ffp-contract=off`` and no
``-ffast-math``, so that the C arithmetic rounds exactly as the Python model does. The zip is
deterministic (fixed timestamps, sorted names), so the same sources give the same .fmu bytes.
"""
from __future__ import annotations

import platform
import sys
import zipfile
from pathlib import Path

from ..toolchain import ToolchainError, compile_library
from .c_header import variables_header
from .variables import FMUS

NATIVE = Path(__file__).resolve().parent  #: fmus/native/, the folder of the C sources

#: C sources of the model and the instance logic, shared by both FMUs
MODEL_SOURCES = ("delta_plant_model.c", "delta_plant_instance.c")
HEADERS = ("delta_plant_model.h", "delta_plant_instance.h")
#: the lumpings of a passive link that delta_plant_model.c implements (dp_split_names there), in that order
C_PASSIVE_LINK_SPLITS = ("paper", "uniform_rod")

CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-fPIC", "-shared", "-fvisibility=hidden",
          "-Wall", "-Wextra")

ZIP_DATE_TIME = (2020, 1, 1, 0, 0, 0)  #: the timestamp of every zip entry (year, month, day, h, min, s)


class NativeBuildError(RuntimeError):
    """The C compiler failed; the message carries its command line and output."""


def c_files() -> list[Path]:
    """Every C source and header in fmus/native/ that a build compiles: the model, the instance logic and
    both FMI wrappers (the generated delta_plant_variables.h is not among them)."""
    return [NATIVE / f for f in MODEL_SOURCES + HEADERS] + [NATIVE / w for _, w in FMUS.values()]


def platforms() -> tuple[str, str] | None:
    """(FMI 2.0 binaries folder, FMI 3.0 platform tuple) of this machine, or None if not supported."""
    if sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64"):
        return "linux64", "x86_64-linux"
    return None


def binary_name(model: str) -> str:
    """The path of ``model``'s shared library inside its .fmu, in its FMI version's binaries folder."""
    fmi2_dir, fmi3_tuple = platforms()
    folder = fmi2_dir if FMUS[model][0] == 2 else fmi3_tuple
    return f"binaries/{folder}/{model}.so"


def compile_fmu(model: str, token: str, work: Path, out: Path) -> None:
    """Write ``model``'s delta_plant_variables.h (token ``token``) into ``work`` and compile the model
    sources and ``model``'s wrapper into the shared library ``out``; raises NativeBuildError."""
    wrapper = FMUS[model][1]
    (work / "delta_plant_variables.h").write_text(variables_header(model, token))
    try:
        compile_library([NATIVE / s for s in MODEL_SOURCES + (wrapper,)], out, CFLAGS, include=(work, NATIVE),
                        libraries=("m",))
    except ToolchainError as exc:
        raise NativeBuildError(str(exc)) from None


def zip_fmu(path: Path, files: dict) -> None:
    """Write ``files`` ({name in the zip: bytes}) as the deterministic zip ``path``: fixed timestamps
    (:data:`ZIP_DATE_TIME`), sorted names, mode 0644, deflated."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, files[name])
