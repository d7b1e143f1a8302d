"""How an FMU of a given kind is extracted, loaded and released: the one place for such policy.

The FMI wrapper (:mod:`orchestrator.fmi.base`) is generic; what differs between FMU
exporters is decided here and handed to it as a :class:`LoadPolicy`.

* :data:`STANDARD`: each instance gets its own extraction folder; the instance is
  always freed, its library unloaded and its folder removed when it closes.
* :data:`PYTHONFMU`: FMUs exported by pythonfmu 0.7 (``generationTool`` starts with
  "PythonFMU"). Its library keeps interpreter state per loaded copy and loading or
  unloading many copies in one process has crashed it, so each FMU file is extracted
  and its library loaded once per process and never unloaded (the folder is removed
  when the process leaves). With the library loaded, the process must also leave
  without native teardown: pythonfmu 0.7 releases its static interpreter state twice
  in its exit-time destructors, a write into freed heap (README, known limitations).
  Its every call runs Python code in this process under the GIL (PyGILState_Ensure), so the
  calls the master makes every step keep the GIL instead of releasing it for the FMU to take
  straight back (``hold_gil``: about a tenth of what such a call costs).
* :data:`PYTHONFMU_SHIMMED`: the same with our bootstrap library in front
  (``resources/pythonfmu_shim.txt``, :mod:`fmus.pythonfmu_shim`), which resets that
  state once, in time: such a process may exit normally.

Not policy but the standard, for every FMU: after ``fmi2Fatal`` no function of the
FMU is called again (FMI 2.0, section 2.1.3), so such an instance is left allocated.
(pythonfmu 0.7 would release its Python object a second time in ``fmi2FreeInstance``.)
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class LoadPolicy:
    """What the wrapper does with one kind of FMU."""

    name: str                       #: for messages
    share_extraction: bool          #: one extraction (and library) per FMU file per process, never unloaded
    hard_exit: bool = False         #: once loaded, the process must leave without native teardown
    hold_gil: bool = False          #: the per-step calls (get, set, doStep) keep the GIL held (ctypes' PyDLL way)


STANDARD = LoadPolicy("standard", share_extraction=False)
PYTHONFMU = LoadPolicy("pythonfmu", share_extraction=True, hard_exit=True, hold_gil=True)
PYTHONFMU_SHIMMED = LoadPolicy("pythonfmu with the delta-cosim shim", share_extraction=True, hold_gil=True)
SHIM_MARK = "resources/pythonfmu_shim.txt"


def policy_for(model_description, members=()) -> LoadPolicy:
    """The policy for an FMU, from its modelDescription's ``generationTool`` and its archive members."""
    tool = (getattr(model_description, "generationTool", None) or "").strip()
    if not tool.lower().startswith("pythonfmu"):
        return STANDARD
    return PYTHONFMU_SHIMMED if SHIM_MARK in members else PYTHONFMU
