"""The FMI 3.0 calls that co-simulation and model exchange share (fmpy's ``_FMU3``), over :class:`FmuBase`.

The same interface as FMI 2.0's (:mod:`orchestrator.fmi.fmi2`: names, typed values, errors naming
the FMU, the call and the time, the same load policies and capability checks), over the FMI 3.0
calls: fmi3Instantiate<Interface> (the sibling's), fmi3EnterConfigurationMode (when the scenario
sets a structural parameter), fmi3EnterInitializationMode (with the tolerance, start and stop
time: FMI 3.0 has no setupExperiment), fmi3Get/Set<Type> for every type (arrays whole, one value
reference with several values), fmi3Get/Set/FreeFMUState, fmi3Terminate and fmi3FreeInstance.
The siblings add the library and the stepping: :mod:`orchestrator.fmi.fmi3_cs`,
:mod:`orchestrator.fmi.fmi3_me`.

An array's size comes from its ``<Dimension>``s: a fixed ``start``, or a structural parameter,
whose value the scenario may set (in configuration mode, before initialisation).
"""
from __future__ import annotations

from fmpy.fmi3 import fmi3Float64, fmi3ValueReference

from .access import normalised
from .base import FmuBase

_TYPES = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64",
          "Boolean", "String", "Binary")


def _call_name(kind: str) -> str:
    """The fmpy method suffix for values of ``kind`` (an Enumeration goes through Int64, FMI 3.0 2.2.6.5)."""
    return "Int64" if kind == "Enumeration" else kind


class Fmi3(FmuBase):
    """An FMI 3.0 instance (not opened itself: a sibling is)."""

    FMI = "fmi3"
    _GET_REAL, _SET_REAL = "fmi3GetFloat64", "fmi3SetFloat64"

    def __init__(self, path, instance_name: str, logging_on: bool = True, description=None):
        super().__init__(path, instance_name, logging_on, description)
        self.structural = {}      #: structural parameter name -> value, set in configuration mode
        self._by_ref = {v.valueReference: v for v in self.md.modelVariables}

    def _log3(self, env, status, category, message):
        self._log_status(status, message)

    # --- lifecycle -----------------------------------------------------------------
    def _instantiate_library(self):
        self._slave.instantiate(visible=False, loggingOn=self.logging_on, logMessage=self._log3)

    def _enter_initialization(self, start_time: float, stop_time):
        if self.structural:
            self._call("fmi3EnterConfigurationMode", self._slave.enterConfigurationMode)
            for name, value in self.structural.items():
                super().set(name, value)      # not our set, which skips a structural parameter once instantiated
            self._call("fmi3ExitConfigurationMode", self._slave.exitConfigurationMode)
        self._call("fmi3EnterInitializationMode", self._slave.enterInitializationMode, self.tolerance, start_time,
                   stop_time)

    def exit_initialization(self):
        self._call("fmi3ExitInitializationMode", self._slave.exitInitializationMode)
        self._initialised = True

    def _free_instance(self):
        self._slave.fmi3FreeInstance(self._slave.component)

    # --- variables: arrays and every FMI 3.0 type --------------------------------------------------
    def shape(self, var) -> tuple:
        dims = []
        for d in getattr(var, "dimensions", ()):
            if d.start is not None:
                dims.append(int(d.start))
            else:
                size = self._by_ref[d.valueReference]
                dims.append(int(self.structural.get(size.name, size.start)))
        return tuple(dims)

    def set(self, name: str, value):
        if self.variable(name).causality == "structuralParameter" and self._instantiated:
            return      # set in configuration mode, before initialisation (instantiate)
        super().set(name, value)

    def _get_values(self, kind: str, refs: list, count: int) -> list:
        if kind not in _TYPES and kind != "Enumeration":
            raise TypeError(f"FMU '{self.name}': the master cannot read FMI 3.0 {kind} variables")
        suffix = _call_name(kind)
        values = self._call(f"fmi3Get{suffix}", getattr(self._slave, "get" + suffix), refs, count)
        return normalised(kind, values)

    def _set_values(self, kind: str, refs: list, values: list) -> None:
        if kind not in _TYPES and kind != "Enumeration":
            raise TypeError(f"FMU '{self.name}': the master cannot set FMI 3.0 {kind} variables")
        suffix = _call_name(kind)
        self._call(f"fmi3Set{suffix}", getattr(self._slave, "set" + suffix), refs, values)

    def _real_call(self, function: str, names) -> tuple:
        """(ctypes ``function`` called without argument conversion, its arguments converted once
        (:meth:`_preset`), the value buffer) for the Float64s ``names``, built once."""
        refs = self.refs(names)
        n, buf = len(refs), (fmi3Float64 * len(refs))()
        return (*self._preset(function, (self._slave.component, (fmi3ValueReference * n)(*refs), n, buf, n)), buf)

    def get_reals(self, refs) -> list:
        return self._call("fmi3GetFloat64", self._slave.getFloat64, refs)

    def set_reals(self, refs, values):
        self._call("fmi3SetFloat64", self._slave.setFloat64, refs, values)

    # --- states --------------------------------------------------------------------------
    def get_state(self):
        return self._call("fmi3GetFMUState", self._slave.getFMUState)

    def set_state(self, state):
        self._call("fmi3SetFMUState", self._slave.setFMUState, state)

    def free_state(self, state):
        self._call("fmi3FreeFMUState", self._slave.freeFMUState, state)
