"""One FMI 2.0 co-simulation instance driven through fmpy, looked up by variable name.

Every FMI call that fails raises :class:`FmuError`, which names the instance, the
FMI function, the simulation time and the FMU's own log messages.
"""
from __future__ import annotations

import atexit
import ctypes
import shutil
import tempfile
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2ValueReference)

_LABELS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]
_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


_EXTRACTED = {}


def _extracted(path: Path) -> str:
    """One extraction folder per FMU file and content for the whole process.

    The shared library is then loaded once and never unloaded: pythonfmu's
    library keeps interpreter state per loaded copy, and loading or unloading
    many copies in one process has crashed it.
    """
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _EXTRACTED:
        _EXTRACTED[key] = extract(str(path), unzipdir=tempfile.mkdtemp(prefix=f"{path.stem}_"))
    return _EXTRACTED[key]


@atexit.register
def _remove_extracted():
    for folder in _EXTRACTED.values():
        shutil.rmtree(folder, ignore_errors=True)


class FmuError(RuntimeError):
    """An FMU call failed: names the instance, the FMI call, the time and the FMU's log."""

    def __init__(self, instance: str, call: str, time, detail: str, log=()):
        where = "" if time is None else f" at t = {time:.6g} s"
        text = f"FMU '{instance}': {call} failed{where}: {detail}"
        if log:
            text += "\n  FMU log:\n" + "\n".join(f"    {line}" for line in log)
        super().__init__(text)
        self.instance, self.call, self.time, self.log = instance, call, time, list(log)


class Fmu:
    """A loaded FMU instance; use as a context manager so it is always terminated and freed."""

    def __init__(self, path, instance_name: str, logging_on: bool = True):
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"FMU file for '{instance_name}' not found: {self.path}")
        self.name = instance_name
        self.md = read_model_description(str(self.path), validate=False)
        if self.md.coSimulation is None:
            raise FmuError(instance_name, "load", None, f"{self.path.name} does not support co-simulation")
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.log = []
        self._unzip = _extracted(self.path)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log_message)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        self._slave = None
        self._instantiated = self._initialised = self._fatal = False
        self.time = None
        self.logging_on = logging_on

    # --- logging ---------------------------------------------------------------
    def _log_message(self, env, instance, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        self.log.append(f"[{_LABELS[status] if 0 <= status < 6 else status}] {text}")

    # --- lifecycle -----------------------------------------------------------------
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def _call(self, call: str, fn, *args):
        try:
            return fn(*args)
        except FMICallException as exc:
            if exc.status == 4:
                self._fatal = True
            raise FmuError(self.name, call, self.time, str(exc), self.log) from None
        except Exception as exc:
            raise FmuError(self.name, call, self.time, repr(exc), self.log) from None

    def instantiate(self, start_time: float = 0.0, stop_time=None):
        """Load the library, instantiate, set up the experiment and enter initialisation mode."""
        cs = self.md.coSimulation
        self._slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzip,
                                modelIdentifier=cs.modelIdentifier, instanceName=self.name)
        self.time = start_time
        self._call("fmi2Instantiate", self._slave.instantiate, False, self._callbacks, self.logging_on)
        self._instantiated = True
        self._call("fmi2SetupExperiment", self._slave.setupExperiment, None, start_time, stop_time)
        self._call("fmi2EnterInitializationMode", self._slave.enterInitializationMode)

    def exit_initialization(self):
        self._call("fmi2ExitInitializationMode", self._slave.exitInitializationMode)
        self._initialised = True

    def close(self):
        """Terminate (if initialised) and free the instance."""
        try:
            # after fmi2Fatal, pythonfmu 0.7 has already released its Python object and
            # releases it again in fmi2FreeInstance (a crash later in the process):
            # a dead instance is left allocated instead
            if self._slave is not None and self._instantiated and not self._fatal:
                try:
                    if self._initialised:
                        self._slave.terminate()
                except FMICallException:
                    pass  # a failed instance may refuse to terminate; it is still freed
                # fmi2FreeInstance without unloading the shared library: pythonfmu's
                # library tears down its interpreter state when unloaded, which has
                # crashed later Python code in the same process.
                self._slave.fmi2FreeInstance(self._slave.component)
        finally:
            self._slave, self._instantiated, self._initialised = None, False, False

    # --- variables -------------------------------------------------------------------
    def variable(self, name: str):
        try:
            return self.variables[name]
        except KeyError:
            raise KeyError(f"FMU '{self.name}' ({self.path.name}) has no variable '{name}'") from None

    def refs(self, names) -> list:
        return [self.variable(n).valueReference for n in names]

    def set(self, name: str, value):
        """Set one variable by name, by its declared type."""
        var = self.variable(name)
        setter = {"Real": self._slave.setReal, "Integer": self._slave.setInteger,
                  "Boolean": self._slave.setBoolean, "String": self._slave.setString}[var.type]
        if var.type == "Integer" and (isinstance(value, bool) or int(value) != value):
            raise TypeError(f"FMU '{self.name}': {name} is an Integer, got {value!r}")
        if var.type == "String" and not isinstance(value, str):
            raise TypeError(f"FMU '{self.name}': {name} is a String, got {value!r}")
        if var.type == "Real" and (isinstance(value, (bool, str))):
            raise TypeError(f"FMU '{self.name}': {name} is a Real, got {value!r}")
        cast = {"Real": float, "Integer": int, "Boolean": bool, "String": str}[var.type]
        self._call(f"fmi2Set{var.type}({name})", setter, [var.valueReference], [cast(value)])

    def get(self, name: str):
        var = self.variable(name)
        getter = {"Real": self._slave.getReal, "Integer": self._slave.getInteger,
                  "Boolean": self._slave.getBoolean, "String": self._slave.getString}[var.type]
        return self._call(f"fmi2Get{var.type}({name})", getter, [var.valueReference])[0]

    def get_reals(self, refs) -> list:
        return self._call("fmi2GetReal", self._slave.getReal, refs)

    def set_reals(self, refs, values):
        self._call("fmi2SetReal", self._slave.setReal, refs, values)

    def real_reader(self, refs):
        """A function returning the Reals at ``refs`` as a list, on arrays built once.

        fmpy's getReal builds its ctypes arrays on every call; in the master's loop
        (20,000 steps a run) reusing them saves about 3.5 us a call.
        """
        n, vr, buf = len(refs), (fmi2ValueReference * len(refs))(*refs), (fmi2Real * len(refs))()
        fn, comp = self._slave.fmi2GetReal, self._slave.component

        def read():
            self._call("fmi2GetReal", fn, comp, vr, n, buf)
            return buf[:]
        return read

    def real_writer(self, refs):
        """A function setting the Reals at ``refs`` from a sequence, on arrays built once."""
        n, vr, buf = len(refs), (fmi2ValueReference * len(refs))(*refs), (fmi2Real * len(refs))()
        fn, comp = self._slave.fmi2SetReal, self._slave.component

        def write(values):
            buf[:] = values
            self._call("fmi2SetReal", fn, comp, vr, n, buf)
        return write

    def do_step(self, t: float, h: float):
        self.time = t
        self._call("fmi2DoStep", self._slave.doStep, t, h)

    def get_state(self):
        return self._call("fmi2GetFMUstate", self._slave.getFMUstate)

    def set_state(self, state):
        self._call("fmi2SetFMUstate", self._slave.setFMUstate, state)

    def free_state(self, state):
        self._call("fmi2FreeFMUstate", self._slave.freeFMUstate, state)

    def capability(self, flag: str) -> bool:
        return bool(getattr(self.md.coSimulation, flag, False))
