"""The FMI 2.0 calls that co-simulation and model exchange share (fmpy's ``_FMU2``), over :class:`FmuBase`.

fmi2Instantiate with our logger and memory callbacks, fmi2SetupExperiment and
fmi2EnterInitializationMode, fmi2ExitInitializationMode, fmi2FreeInstance, fmi2Get/Set<Type>
for Real, Integer (and Enumeration), Boolean and String, the raw fmi2GetReal/fmi2SetReal for the
master's hot path, and fmi2Get/Set/FreeFMUstate. The siblings add the library and the stepping:
:mod:`orchestrator.fmi.fmi2_cs`, :mod:`orchestrator.fmi.fmi2_me`.
"""
from __future__ import annotations

from fmpy import calloc, free
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE, fmi2Real, fmi2ValueReference)

from .access import normalised
from .base import FmuBase


class Fmi2(FmuBase):
    """An FMI 2.0 instance (not opened itself: a sibling is)."""

    FMI = "fmi2"
    _instantiate_call = "fmi2Instantiate"
    _GET_REAL, _SET_REAL = "fmi2GetReal", "fmi2SetReal"
    _GETTERS = {"Real": "getReal", "Integer": "getInteger", "Enumeration": "getInteger", "Boolean": "getBoolean",
                "String": "getString"}

    def __init__(self, path, instance_name: str, logging_on: bool = True, description=None):
        super().__init__(path, instance_name, logging_on, description)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log_message)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def _log_message(self, env, instance, status, category, message):
        self._log_status(status, message)

    # --- lifecycle -----------------------------------------------------------------
    def _instantiate_library(self):
        self._slave.instantiate(False, self._callbacks, self.logging_on)

    def _enter_initialization(self, start_time: float, stop_time):
        self._call("fmi2SetupExperiment", self._slave.setupExperiment, self.tolerance, start_time, stop_time)
        self._call("fmi2EnterInitializationMode", self._slave.enterInitializationMode)

    def exit_initialization(self):
        self._call("fmi2ExitInitializationMode", self._slave.exitInitializationMode)
        self._initialised = True

    def _free_instance(self):
        """fmi2FreeInstance, without unloading the library (close() does that where the policy allows)."""
        self._slave.fmi2FreeInstance(self._slave.component)

    # --- typed access ----------------------------------------------------------------
    def _get_values(self, kind: str, refs: list, count: int) -> list:
        """The ``count`` values of the variables ``refs``, all of FMI type ``kind``, as the master keeps them
        (orchestrator.fmi.values)."""
        name = self._GETTERS.get(kind)
        if name is None:
            raise TypeError(f"FMU '{self.name}': the master cannot read FMI 2.0 {kind} variables")
        values = self._call(f"fmi2{name[0].upper()}{name[1:]}", getattr(self._slave, name), refs)
        return normalised(kind, values)

    def _set_values(self, kind: str, refs: list, values: list) -> None:
        name = "s" + self._GETTERS.get(kind, "g?")[1:]
        if not hasattr(self._slave, name):
            raise TypeError(f"FMU '{self.name}': the master cannot set FMI 2.0 {kind} variables")
        self._call(f"fmi2{name[0].upper()}{name[1:]}", getattr(self._slave, name), refs, values)

    def _real_call(self, function: str, names) -> tuple:
        """(ctypes ``function`` called without argument conversion, its arguments converted once
        (:meth:`_preset`), the value buffer) for the Reals ``names``, built once."""
        refs = self.refs(names)
        n, buf = len(refs), (fmi2Real * len(refs))()
        return (*self._preset(function, (self._slave.component, (fmi2ValueReference * n)(*refs), n, buf)), buf)

    def get_reals(self, refs) -> list:
        return self._call("fmi2GetReal", self._slave.getReal, refs)

    def set_reals(self, refs, values):
        self._call("fmi2SetReal", self._slave.setReal, refs, values)

    # --- states --------------------------------------------------------------------------
    def get_state(self):
        return self._call("fmi2GetFMUstate", self._slave.getFMUstate)

    def set_state(self, state):
        self._call("fmi2SetFMUstate", self._slave.setFMUstate, state)

    def free_state(self, state):
        self._call("fmi2FreeFMUstate", self._slave.freeFMUstate, state)
