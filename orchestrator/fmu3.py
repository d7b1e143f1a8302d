"""An FMI 3.0 co-simulation instance through fmpy's FMU3Slave, driven like an FMI 2.0 one.

Same interface as :class:`orchestrator.fmu.Fmu` (names, SI values, errors naming the
FMU, the call and the time, the same load policies and capability checks), over the
FMI 3.0 calls: fmi3InstantiateCoSimulation, fmi3EnterInitializationMode (with the
start and stop time: FMI 3.0 has no setupExperiment), fmi3Get/SetFloat64 and the other
types, fmi3DoStep (a step that ends early or asks to terminate is an error: the master
does not use early return or event mode), fmi3Terminate and fmi3FreeInstance. Scalar
variables only (the contract's ``theta[1]`` ..., not FMI 3.0 arrays).
"""
from __future__ import annotations

from ctypes import byref

from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3ValueReference

from .fmu import _LABELS, Fmu, FmuError, FmuFileError

_SET = {"Float64": "setFloat64", "Float32": "setFloat32", "Int32": "setInt32", "Int64": "setInt64",
        "UInt32": "setUInt32", "Boolean": "setBoolean", "String": "setString"}
_GET = {k: "g" + v[1:] for k, v in _SET.items()}
_CAST = {"Float64": float, "Float32": float, "Int32": int, "Int64": int, "UInt32": int, "Boolean": bool, "String": str}


class Fmu3(Fmu):
    """A loaded FMI 3.0 co-simulation instance."""

    def _library(self):
        return FMU3Slave(guid=self.md.guid, unzipDirectory=self._folder,
                         modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)

    def _log3(self, env, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        self.log.append(f"[{_LABELS[status] if 0 <= status < 6 else status}] {text}")

    def instantiate(self, start_time: float = 0.0, stop_time=None):
        self._load()
        self.time = start_time
        try:
            self._slave.instantiate(visible=False, loggingOn=self.logging_on, logMessage=self._log3)
        except Exception:
            said = "; ".join(self.log[-3:])
            raise FmuFileError(self.path, "fmi3InstantiateCoSimulation failed (returned NULL)"
                                          + (f": {said}" if said else "")) from None
        self._instantiated = True
        # the raw fmi3DoStep with its four out-arguments built once (it is called every step)
        self._do_step = self._raw("fmi3DoStep")
        self._step_out = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        self._step_refs = tuple(byref(x) for x in self._step_out)
        self._call("fmi3EnterInitializationMode", self._slave.enterInitializationMode, None, start_time, stop_time)

    def exit_initialization(self):
        self._call("fmi3ExitInitializationMode", self._slave.exitInitializationMode)
        self._initialised = True

    def _free_instance(self):
        self._slave.fmi3FreeInstance(self._slave.component)

    def set(self, name: str, value):
        from .fmu import ValueTypeError, fitted

        var = self.variable(name)
        if var.type not in _SET:
            raise ValueTypeError(f"FMU '{self.name}' ({self.path.name}): {name} is an FMI 3.0 {var.type}, which "
                                 f"the master does not set")
        value = fitted(var.type, value, f"FMU '{self.name}' ({self.path.name}): {name}")
        self._call(f"fmi3Set{var.type}({name})", getattr(self._slave, _SET[var.type]), [var.valueReference],
                   [_CAST[var.type](value)])

    def get(self, name: str):
        var = self.variable(name)
        return self._call(f"fmi3Get{var.type}({name})", getattr(self._slave, _GET[var.type]), [var.valueReference])[0]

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
        self.time = t
        status = self._do_step(self._slave.component, t, h, True, *self._step_refs)  # noSetFMUStatePrior...
        if status > 1:
            self._check("fmi3DoStep", status)
        _, terminate, early, last = self._step_out
        if terminate.value or early.value:
            raise FmuError(self.name, "fmi3DoStep", t, "the FMU asked to terminate" if terminate.value else
                           f"it returned early at t = {last.value:.6g} s", self.log)

    def get_state(self):
        return self._call("fmi3GetFMUState", self._slave.getFMUState)

    def set_state(self, state):
        self._call("fmi3SetFMUState", self._slave.setFMUState, state)

    def free_state(self, state):
        self._call("fmi3FreeFMUState", self._slave.freeFMUState, state)
