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
* the types Real, Integer, Enumeration (as Integer), Boolean (fmiBoolean, a char) and String.

The siblings add the library and the stepping: :mod:`orchestrator.fmi.fmi1_cs`, :mod:`orchestrator.fmi.fmi1_me`.
"""
from __future__ import annotations

from fmpy import calloc, free
from fmpy.fmi1 import (fmi1CallbackAllocateMemoryTYPE, fmi1CallbackFreeMemoryTYPE, fmi1CallbackFunctions,
                       fmi1CallbackLoggerTYPE, fmi1Real, fmi1ValueReference)

from .access import normalised
from .base import FmuBase, FmuError


class Fmi1(FmuBase):
    """An FMI 1.0 instance (not opened itself: a sibling is)."""

    FMI = "fmi1"
    _GET_REAL, _SET_REAL = "fmi1GetReal", "fmi1SetReal"
    _GETTERS = {"Real": "getReal", "Integer": "getInteger", "Enumeration": "getInteger", "Boolean": "getBoolean",
                "String": "getString"}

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

    # --- typed access ----------------------------------------------------------------
    def _get_values(self, kind: str, refs: list, count: int) -> list:
        name = self._GETTERS.get(kind)
        if name is None:
            raise TypeError(f"FMU '{self.name}': the master cannot read FMI 1.0 {kind} variables")
        values = self._call(f"fmiGet{name[3:]}", getattr(self._slave, name), refs)
        return normalised(kind, values)

    def _set_values(self, kind: str, refs: list, values: list) -> None:
        name = "s" + self._GETTERS.get(kind, "g?")[1:]
        if not hasattr(self._slave, name):
            raise TypeError(f"FMU '{self.name}': the master cannot set FMI 1.0 {kind} variables")
        self._call(f"fmiSet{name[3:]}", getattr(self._slave, name), refs, values)

    def _real_call(self, function: str, names) -> tuple:
        """(ctypes ``function`` called without argument conversion, its arguments converted once, the value
        buffer) for the Reals ``names``, built once: fmiGetReal(c, vr, nvr, value), as FMI 2.0's."""
        refs = self.refs(names)
        n, buf = len(refs), (fmi1Real * len(refs))()
        return (*self._preset(function, (self._slave.component, (fmi1ValueReference * n)(*refs), n, buf)), buf)

    def get_reals(self, refs) -> list:
        return self._call("fmiGetReal", self._slave.getReal, refs)

    def set_reals(self, refs, values):
        self._call("fmiSetReal", self._slave.setReal, refs, values)

    # --- states: none in FMI 1.0 ---------------------------------------------------------------------
    def get_state(self):
        raise FmuError(self.name, "fmiGetFMUstate", self.time, "FMI 1.0 FMUs have no FMU state to get or set "
                                                              "(fmiGetFMUstate is FMI 2.0's)", self.log)

    set_state = free_state = get_state
