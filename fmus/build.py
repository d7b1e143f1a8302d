"""Build DeltaPlanner.fmu, DeltaController.fmu and DeltaPlant.fmu with pythonfmu.

Each FMU carries its slave script, ``delta_fmi_support.py``, a copy of the
``components`` package and ``resources/requirements.txt`` (numpy, scipy), so it
runs in any Python environment that has those and an FMI 2.0 master.
"""
from __future__ import annotations

import importlib.metadata
import shutil
import sys
import tempfile
from pathlib import Path

import components

SOURCES = Path(__file__).resolve().parent / "sources"
COMPONENTS = Path(components.__file__).resolve().parent
DEFAULT_OUT = Path("build") / "fmus"

#: FMU model name -> slave script
SCRIPTS = {
    "DeltaPlanner": "delta_planner_fmu.py",
    "DeltaController": "delta_controller_fmu.py",
    "DeltaPlant": "delta_plant_fmu.py",
}

_OPTIONS = dict(canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                canHandleVariableCommunicationStepSize=True)


def _requirements() -> str:
    lines = []
    for dist in ("numpy", "scipy"):
        try:
            major = importlib.metadata.version(dist).split(".")[0]
            lines.append(f"{dist}>={major}")
        except importlib.metadata.PackageNotFoundError:
            lines.append(dist)
    return "\n".join(lines) + "\n"


def _sources_mtime() -> float:
    files = list(SOURCES.glob("*.py")) + list(COMPONENTS.glob("*.py")) + [Path(__file__)]
    return max(f.stat().st_mtime for f in files)


def build_fmus(out_dir=DEFAULT_OUT, names=None) -> dict:
    """Build the FMUs (all, or ``names``) into ``out_dir``; returns {model name: path}."""
    from pythonfmu import FmuBuilder

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    built = {}
    with tempfile.TemporaryDirectory(prefix="delta_fmu_") as tmp:
        req = Path(tmp) / "requirements.txt"
        req.write_text(_requirements())
        # a clean copy of the package: no caches, no stray files
        pkg = Path(tmp) / "components"
        shutil.copytree(COMPONENTS, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        for name in names or SCRIPTS:
            if name not in SCRIPTS:
                raise ValueError(f"unknown FMU {name!r}; known: {sorted(SCRIPTS)}")
            path = FmuBuilder.build_FMU(SOURCES / SCRIPTS[name], dest=out,
                                        project_files=[pkg, SOURCES / "delta_fmi_support.py", req], **_OPTIONS)
            built[name] = Path(path)
    # the builder leaves the sources folder on sys.path; keep the caller's path clean
    while str(SOURCES) in sys.path:
        sys.path.remove(str(SOURCES))
    return built


def ensure_fmus(out_dir=DEFAULT_OUT) -> dict:
    """The FMUs in ``out_dir``, (re)built when missing or older than their sources."""
    out = Path(out_dir)
    paths = {name: out / f"{name}.fmu" for name in SCRIPTS}
    newest = _sources_mtime()
    stale = [n for n, p in paths.items() if not p.exists() or p.stat().st_mtime < newest]
    if stale:
        paths.update(build_fmus(out, stale))
    return paths
