"""The FMI 2.0 calls that co-simulation and model exchange share (fmpy's ``_FMU2``), over :class:`FmuBase`.

fmi2Instantiate with our logger and memory callbacks, fmi2SetupExperiment and
fmi2EnterInitializationMode, fmi2ExitInitializationMode, fmi2FreeInstance, fmi2Get/Set<Type>
for Real, Integer (and Enumeration), Boolean and String, the raw fmi2GetReal/fmi2SetReal for the
master's hot path (both :class:`~orchestrator.fmi.scalar_calls.ScalarCalls`, as FMI 1.0's), and
fmi2Get/Set/FreeFMUstate. The siblings add the library and the stepping:
:mod:`orchestrator.fmi.fmi2_cs`, :mod:`orchestrator.fmi.fmi2_me`.
"""
from __future__ import annotations

from fmpy import calloc, free
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)

from .scalar_calls import ScalarCalls


class Fmi2(ScalarCalls):
    """An FMI 2.0 instance (not opened itself: a sibling is)."""

    FMI = "fmi2"
    _instantiate_call = "fmi2Instantiate"
    CALLS = "fmi2"
    _GET_REAL, _SET_REAL = "fmi2GetReal", "fmi2SetReal"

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

    # --- states --------------------------------------------------------------------------
    def get_state(self):
        return self._call("fmi2GetFMUstate", self._slave.getFMUstate)

    def set_state(self, state):
        self._call("fmi2SetFMUstate", self._slave.setFMUstate, state)

    def free_state(self, state):
        self._call("fmi2FreeFMUstate", self._slave.freeFMUstate, state)
