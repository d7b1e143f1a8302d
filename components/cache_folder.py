"""Our cache folder, the one rule for where a run may leave what the next can reuse (standard library only).

``$DELTA_COSIM_CACHE`` if set, else ``$XDG_CACHE_HOME/delta-cosim``, else ``~/.cache/delta-cosim``. Its
users keep their own subfolders: the planner's plans (:mod:`components.plan_cache`), FMU extractions
(orchestrator.fmi.cache), FMUs from SSP archives (orchestrator.system.ssp_archive) and what the FMU sources
import (fmus.build)."""
from __future__ import annotations

import os
from pathlib import Path


def cache_folder() -> Path:
    """The cache folder (not necessarily existing yet)."""
    return Path(os.environ.get("DELTA_COSIM_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "delta-cosim"))
