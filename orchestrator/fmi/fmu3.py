"""An FMI 3.0 co-simulation instance through fmpy's FMU3Slave, driven like an FMI 2.0 one.

Same interface as :class:`orchestrator.fmi.fmu.Fmu` (names, typed values, errors naming the
FMU, the call and the time, the same load policies and capability checks), over the
FMI 3.0 calls: fmi3InstantiateCoSimulation, fmi3EnterConfigurationMode (when the scenario
sets a structural parameter), fmi3EnterInitializationMode (with the start and stop time:
FMI 3.0 has no setupExperiment), fmi3Get/Set<Type> for every type (arrays whole, one value
reference with several values), fmi3DoStep (a step that asks to terminate ends the run at
the time the FMU reached, :class:`FmuTerminated`; the master does not use early return or
event mode), fmi3Terminate and fmi3FreeInstance.

An array's size comes from its ``<Dimension>``s: a fixed ``start``, or a structural parameter,
whose value the scenario may set (in configuration mode, before initialisation).
"""
from __future__ import annotations

from ctypes import byref

from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3ValueReference

from ..common.errors import FmuTerminated
from .fmu import _LABELS, Fmu, FmuError, FmuFileError

_TYPES = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64",
          "Boolean", "String", "Binary")


def _call_name(kind: str) -> str:
    """The fmpy method suffix for values of ``kind`` (an Enumeration goes through Int64, FMI 3.0 2.2.6.5)."""
    return "Int64" if kind == "Enumeration" else kind


class Fmu3(Fmu):
    """A loaded FMI 3.0 co-simulation instance."""

    def __init__(self, path, instance_name: str, logging_on: bool = True, description=None):
        super().__init__(path, instance_name, logging_on, description)
        self.structural = {}      #: structural parameter name -> value, set in configuration mode
        self._by_ref = {v.valueReference: v for v in self.md.modelVariables}

    def _library(self):
        return FMU3Slave(guid=self.md.guid, unzipDirectory=self._folder,
                         modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)

    def _log3(self, env, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        self.log.append(f"[{_LABELS[status] if 0 <= status < 6 else status}] {text}")

    def _instantiate_library(self):
        self._slave.instantiate(visible=False, loggingOn=self.logging_on, logMessage=self._log3)

    def instantiate(self, start_time: float = 0.0, stop_time=None):
        self._load()
        self.time = start_time
        call = "fmi3InstantiateModelExchange" if self.interface == "model_exchange" else "fmi3InstantiateCoSimulation"
        try:
            self._instantiate_library()
        except Exception:
            said = "; ".join(self.log[-3:])
            raise FmuFileError(self.path, f"{call} failed (returned NULL)" + (f": {said}" if said else "")) from None
        self._instantiated = True
        if self.interface == "co_simulation":
            # the raw fmi3DoStep with its four out-arguments built once (it is called every step)
            self._do_step = self._raw("fmi3DoStep")
            self._step_out = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
            self._step_refs = tuple(byref(x) for x in self._step_out)
        if self.structural:
            self._call("fmi3EnterConfigurationMode", self._slave.enterConfigurationMode)
            for name, value in self.structural.items():
                super().set(name, value)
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
        from .fmu import _normalised

        if kind not in _TYPES and kind != "Enumeration":
            raise TypeError(f"FMU '{self.name}': the master cannot read FMI 3.0 {kind} variables")
        suffix = _call_name(kind)
        values = self._call(f"fmi3Get{suffix}", getattr(self._slave, "get" + suffix), refs, count)
        return _normalised(kind, values)

    def _set_values(self, kind: str, refs: list, values: list) -> None:
        if kind not in _TYPES and kind != "Enumeration":
            raise TypeError(f"FMU '{self.name}': the master cannot set FMI 3.0 {kind} variables")
        suffix = _call_name(kind)
        self._call(f"fmi3Set{suffix}", getattr(self._slave, "set" + suffix), refs, values)

    def get_reals(self, refs) -> list:
        return self._call("fmi3GetFloat64", self._slave.getFloat64, refs)

    def set_reals(self, refs, values):
        self._call("fmi3SetFloat64", self._slave.setFloat64, refs, values)

    def real_reader(self, names):
        refs = self.refs(names)
        n, vr, buf = len(refs), (fmi3ValueReference * len(refs))(*refs), (fmi3Float64 * len(refs))()
        fn, comp, check = self._raw("fmi3GetFloat64"), self._slave.component, self._check

        def read():
            status = fn(comp, vr, n, buf, n)
            if status > 1:
                check("fmi3GetFloat64", status)
            return buf[:]
        return read

    def real_writer(self, names):
        refs = self.refs(names)
        n, vr, buf = len(refs), (fmi3ValueReference * len(refs))(*refs), (fmi3Float64 * len(refs))()
        fn, comp, check = self._raw("fmi3SetFloat64"), self._slave.component, self._check

        def write(values):
            buf[:] = values
            status = fn(comp, vr, n, buf, n)
            if status > 1:
                check("fmi3SetFloat64", status)
        return write

    def do_step(self, t: float, h: float):
        """fmi3DoStep over [t, t + h] (s); a request to terminate raises :class:`FmuTerminated` at the time
        the FMU reached (``lastSuccessfulTime`` when it returned early, else t + h)."""
        self.time = t
        status = self._do_step(self._slave.component, t, h, True, *self._step_refs)  # noSetFMUStatePrior...
        if status > 1:
            self._check("fmi3DoStep", status)
        _, terminate, early, last = self._step_out
        if terminate.value:
            raise FmuTerminated(self.name, last.value if early.value else t + h)
        if early.value:
            raise FmuError(self.name, "fmi3DoStep", t, f"it returned early at t = {last.value:.6g} s, which the "
                                                       f"master did not allow", self.log)

    def get_state(self):
        return self._call("fmi3GetFMUState", self._slave.getFMUState)

    def set_state(self, state):
        self._call("fmi3SetFMUState", self._slave.setFMUState, state)

    def free_state(self, state):
        self._call("fmi3FreeFMUState", self._slave.freeFMUState, state)
