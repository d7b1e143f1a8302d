"""The FMI 1.0 calls that co-simulation and model exchange share (fmpy's ``_FMU1``), over :class:`FmuBase`.

FMI 1.0 differs from 2.0 where the master meets it (FMI 1.0 for Co-Simulation, FMI 1.0 for Model
Exchange; fmpy's ``simulateCS``/``simulateME`` drive it the same way):

* one file per interface, ``fmiVersion="1.0"``, function names prefixed by the model identifier
  (``Stair_fmiGetReal``: fmpy binds them as ``fmi1GetReal``);
* no initialisation mode: the start values and parameters are set on the instantiated FMU, and
  one call, fmiInitializeSlave (co-simulation) or fmiInitialize (model exchange), initialises it, so
  :meth:`Fmi1.exit_initialization` is where that call is made;
* no ModelStructure: every output is taken to depend on every input (:meth:`Fmi1.dependencies`);
* no FMU state (fmiGetFMUstate is FMI 2.0's): :meth:`Fmi1.get_state` is an FmuError saying so;
* the types Real, Integer, Enumeration (as Integer), Boolean (fmiBoolean, a char) and String, got and set as
  FMI 2.0's are (:class:`~orchestrator.fmi.scalar_calls.ScalarCalls`).

The siblings add the library and the stepping: :mod:`orchestrator.fmi.fmi1_cs`, :mod:`orchestrator.fmi.fmi1_me`.
"""
from __future__ import annotations

from fmpy import calloc, free
from fmpy.fmi1 import (fmi1CallbackAllocateMemoryTYPE, fmi1CallbackFreeMemoryTYPE, fmi1CallbackFunctions,
                       fmi1CallbackLoggerTYPE)

from .base import FmuError
from .scalar_calls import ScalarCalls


class Fmi1(ScalarCalls):
    """An FMI 1.0 instance (not opened itself: a sibling is)."""

    FMI = "fmi1"
    CALLS = "fmi"
    _GET_REAL, _SET_REAL = "fmi1GetReal", "fmi1SetReal"

    def __init__(self, path, instance_name: str, logging_on: bool = True, description=None):
        super().__init__(path, instance_name, logging_on, description)
        self._callbacks = fmi1CallbackFunctions()
        self._callbacks.logger = fmi1CallbackLoggerTYPE(self._log_message)
        self._callbacks.allocateMemory = fmi1CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi1CallbackFreeMemoryTYPE(free)
        self._callbacks.stepFinished = None
        self._start_time, self._stop_time = 0.0, None

    def _log_message(self, component, instance, status, category, message):
        self._log_status(status, message)

    # --- lifecycle: initialised in one call, when initialisation is left --------------------------
    def _enter_initialization(self, start_time: float, stop_time):
        """FMI 1.0 has no initialisation mode: the instance takes values as it is; the times are kept for
        :meth:`exit_initialization`."""
        self._start_time, self._stop_time = start_time, stop_time

    def exit_initialization(self):
        self._initialise()
        self._initialised = True

    def _initialise(self):
        """fmiInitializeSlave or fmiInitialize: the sibling's."""
        raise NotImplementedError

    # --- no ModelStructure in FMI 1.0 ----------------------------------------------------------------
    def dependencies(self) -> dict:
        """Every output depends on every input (FMI 1.0 declares no dependencies)."""
        return {name: None for name in self.output_names()}

    def declares_dependencies(self) -> bool:
        return False

    # --- states: none in FMI 1.0 ---------------------------------------------------------------------
    def get_state(self):
        raise FmuError(self.name, "fmiGetFMUstate", self.time, "FMI 1.0 FMUs have no FMU state to get or set "
                                                              "(fmiGetFMUstate is FMI 2.0's)", self.log)

    set_state = free_state = get_state
