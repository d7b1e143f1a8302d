"""What the page offers to run: our built-in scenarios, and the systems and FMUs under the served folder."""
from __future__ import annotations

import os
from pathlib import Path

SKIPPED = {".git", ".venv", "venv", "node_modules", "__pycache__", "build", "out", ".pytest_cache"}
"""Folders not looked into: environments, caches and outputs (our own FMUs are offered by name)."""
MAX_DEPTH, MAX_FILES = 4, 400
SYSTEM_SUFFIXES = (".toml", ".ssp", ".fmu")


def built_in_scenarios() -> dict:
    """{label: path} of the scenarios shipped with us, the paper's star first."""
    from ...system.scenario import DEFAULT_SCENARIO, SCENARIO_DIR

    found = {f"{DEFAULT_SCENARIO.stem} (built-in: the paper's star)": str(DEFAULT_SCENARIO)}
    for path in sorted(Path(SCENARIO_DIR).glob("*.toml")):
        if path != DEFAULT_SCENARIO:
            found[f"{path.stem} (built-in)"] = str(path)
    return found


def _is_osp(path: Path) -> bool:
    from ...system.reading import scenario_kind

    try:
        return scenario_kind(path) == "osp"
    except Exception:        # not an OSP structure (an unreadable or other XML file): not offered
        return False


def files_under(root: Path) -> tuple:
    """(systems, fmus): paths relative to ``root`` of the scenario files, SSP archives, OSP structures and
    FMUs under it, at most :data:`MAX_DEPTH` folders deep and :data:`MAX_FILES` in all, sorted."""
    root = Path(root).resolve()
    systems, fmus = [], []
    for folder, dirs, names in os.walk(root):
        depth = len(Path(folder).relative_to(root).parts)
        dirs[:] = sorted(d for d in dirs if d not in SKIPPED and not d.startswith(".") and depth < MAX_DEPTH)
        for name in sorted(names):
            path = Path(folder) / name
            suffix = path.suffix.lower()
            if suffix in SYSTEM_SUFFIXES or (suffix == ".xml" and _is_osp(path)):
                relative = str(path.relative_to(root))
                systems.append(relative)
                if suffix == ".fmu":
                    fmus.append(relative)
            if len(systems) >= MAX_FILES:
                return systems, fmus
    return systems, fmus


def plants() -> list:
    """Our plant FMUs by name, for the plant choice."""
    from fmus import BUILT_IN

    return [name for name in BUILT_IN if name not in ("DeltaPlanner", "DeltaController")]
