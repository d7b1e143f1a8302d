"""One FMI 2.0 co-simulation instance driven through fmpy, looked up by variable name.

Two layers, as in fmpy itself: fmpy's raw calls below, and this thin wrapper above,
which is generic: what differs between exporters (where the FMU is extracted,
whether its library may be unloaded) comes from a :class:`~orchestrator.policy.LoadPolicy`.

* An FMU file that cannot be used (not a zip, no or invalid modelDescription.xml, no
  binary for this platform, a library that fails to load or to instantiate) raises
  :class:`FmuFileError`, one line naming the file and the reason.
* Every FMI call that fails raises :class:`FmuError`, which names the instance, the
  FMI function, the simulation time and the FMU's own log messages.
"""
from __future__ import annotations

import zipfile
from pathlib import Path

from fmpy import calloc, extract, free, platform, platform_tuple, read_model_description, sharedLibraryExtension
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2ValueReference)

from .errors import FmuFileError  # noqa: F401  (raised here; importable from here)
from .policy import policy_for
from .process import needs_hard_exit, remove_folder, temporary_folder

_LABELS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]
_FATAL = 4


def _raise_status(function: str, status: int):
    raise FMICallException(function, status)


class FmuError(RuntimeError):
    """An FMU call failed: names the instance, the FMI call, the time and the FMU's log."""

    def __init__(self, instance: str, call: str, time, detail: str, log=()):
        where = "" if time is None else f" at t = {time:.6g} s"
        text = f"FMU '{instance}': {call} failed{where}: {detail}"
        said = [line for line in log if not line.startswith("[OK]")]    # its warnings and errors
        if said:
            text += "\n  FMU log:\n" + "\n".join(f"    {line}" for line in said)
        super().__init__(text)
        self.instance, self.call, self.time, self.log = instance, call, time, list(log)


INTERFACES = {"co_simulation": "coSimulation", "model_exchange": "modelExchange"}
"""A scenario's ``interface`` -> the modelDescription element it needs."""


def read_fmu_file(path, interface: str = ""):
    """(model description, archive member names) of the FMU at ``path``, checked for use on this platform.

    ``interface``: "co_simulation", "model_exchange" or "" (co-simulation if the FMU has it,
    else model exchange). Raises :class:`FmuFileError` naming the file and the reason.
    """
    path = Path(path)
    if not path.is_file():
        raise FmuFileError(path, "no such file")
    if not zipfile.is_zipfile(path):
        raise FmuFileError(path, "not an FMU: the file is not a zip archive")
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
    if "modelDescription.xml" not in names:
        raise FmuFileError(path, "not an FMU: the archive has no modelDescription.xml")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:   # lxml, fmpy's own checks: the message says what is wrong
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise FmuFileError(path, f"invalid modelDescription.xml: {reason}") from None
    element = INTERFACES.get(interface) or ("coSimulation" if md.coSimulation is not None else "modelExchange")
    kind = getattr(md, element, None)
    if kind is None:
        offers = [k for k, e in INTERFACES.items() if getattr(md, e, None) is not None]
        raise FmuFileError(path, f"the FMU (FMI {md.fmiVersion}) has no {element} interface; it offers "
                                 f"{', '.join(offers) or 'none'}")
    folder = platform_tuple if md.fmiVersion.startswith("3") else platform
    binary = f"binaries/{folder}/{kind.modelIdentifier}{sharedLibraryExtension}"
    if binary not in names:
        found = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
        raise FmuFileError(path, f"no binary for this platform ({binary} is missing; the FMU has binaries for "
                                 f"{', '.join(found) or 'no platform'})")
    return md, names


_SHARED = {}


def _extraction(path: Path, policy) -> tuple:
    """(folder, owned): a shared extraction per file and content, or a new one owned by the caller.

    A shared one is reused across runs from our cache folder, keyed by the file's SHA-256
    (:func:`orchestrator.cache.extraction`; a temporary one when there is no usable cache)."""
    if not policy.share_extraction:
        return extract(str(path), unzipdir=temporary_folder(f"{path.stem}_")), True
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _SHARED:
        from . import cache

        _SHARED[key] = (cache.extraction(path, extract)
                        or extract(str(path), unzipdir=temporary_folder(f"{path.stem}_")))
    return _SHARED[key], False


def declared_fixed_step(md, interface: str = "co_simulation"):
    """The step (s) that a co-simulation FMU which cannot handle a variable communication step declares
    (its DefaultExperiment stepSize); None when it can, declares none, or is integrated by the master."""
    experiment, cs = md.defaultExperiment, md.coSimulation
    if interface == "model_exchange" or cs is None or cs.canHandleVariableCommunicationStepSize \
            or experiment is None or experiment.stepSize is None:
        return None
    return float(experiment.stepSize)


def open_fmu(path, instance_name: str, interface: str = "", logging_on: bool = True):
    """The right wrapper for the FMU at ``path``: FMI 2.0 co-simulation (:class:`Fmu`), FMI 2.0 model
    exchange integrated by the master (:class:`orchestrator.fmu_me.ModelExchangeFmu`) or FMI 3.0
    co-simulation (:class:`orchestrator.fmu3.Fmu3`). ``interface`` as in :func:`read_fmu_file`."""
    if interface and interface not in INTERFACES:
        raise ValueError(f"interface = {interface!r} must be one of {list(INTERFACES)}")
    md, members = read_fmu_file(path, interface)
    if md.fmiVersion.startswith("3"):
        if interface == "model_exchange":
            raise FmuFileError(path, "FMI 3.0 model exchange is not supported; use its co-simulation interface")
        from .fmu3 import Fmu3
        return Fmu3(path, instance_name, logging_on, (md, members))
    if interface == "model_exchange" or (not interface and md.coSimulation is None):
        from .fmu_me import ModelExchangeFmu
        return ModelExchangeFmu(path, instance_name, logging_on, (md, members))
    return Fmu(path, instance_name, logging_on, (md, members))


class Fmu:
    """A loaded FMI 2.0 co-simulation instance; use as a context manager so it is always terminated and freed."""

    interface = "co_simulation"
    tolerance = None        #: relative tolerance told the FMU in fmi2SetupExperiment (None: not defined)

    def __init__(self, path, instance_name: str, logging_on: bool = True, description=None):
        self.path = Path(path)
        self.name = instance_name
        self.md, members = description or read_fmu_file(self.path, self.interface)
        self.policy = policy_for(self.md, members)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.log = []
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log_message)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._slave = None
        self._folder, self._owned = None, False
        self._instantiated = self._initialised = self._fatal = False
        self.time = None
        self.logging_on = logging_on
        self.closed_as = "not instantiated"   #: what close() did, for reports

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
            if exc.status == _FATAL:
                self._fatal = True
            raise FmuError(self.name, call, self.time, str(exc), self.log) from None
        except Exception as exc:
            raise FmuError(self.name, call, self.time, repr(exc), self.log) from None

    def _library(self):
        """The fmpy object for this FMU's library (loaded here)."""
        return FMU2Slave(guid=self.md.guid, unzipDirectory=self._folder,
                         modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)

    def _load(self):
        if self.policy.hard_exit:
            needs_hard_exit(f"{self.path.name} ({self.policy.name})")
        self._folder, self._owned = _extraction(self.path, self.policy)
        try:
            self._slave = self._library()
        except Exception as exc:
            said = " ".join(str(exc).split())
            if said.startswith("Failed to load shared library") and ". " in said:
                said = said.split(". ", 1)[1]      # fmpy's prefix repeats the path that dlerror gives
            raise FmuFileError(self.path, f"its library failed to load: {said}") from None

    def instantiate(self, start_time: float = 0.0, stop_time=None):
        """Load the library, instantiate, set up the experiment and enter initialisation mode."""
        self._load()
        self.time = start_time
        try:
            self._slave.instantiate(False, self._callbacks, self.logging_on)
        except Exception:
            said = "; ".join(self.log[-3:])
            raise FmuFileError(self.path, "fmi2Instantiate failed (returned NULL)"
                                          + (f": {said}" if said else "")) from None
        self._instantiated = True
        if self.interface == "co_simulation":
            self._do_step = self._raw("fmi2DoStep")
        self._call("fmi2SetupExperiment", self._slave.setupExperiment, self.tolerance, start_time, stop_time)
        self._call("fmi2EnterInitializationMode", self._slave.enterInitializationMode)

    def exit_initialization(self):
        self._call("fmi2ExitInitializationMode", self._slave.exitInitializationMode)
        self._initialised = True

    def close(self):
        """Terminate (if initialised) and free the instance, unless it is fatal (FMI 2.0: no call after
        fmi2Fatal); unload the library and remove its folder where the policy allows."""
        try:
            if self._slave is not None and self._instantiated and self._fatal:
                self.closed_as = "left allocated after fmi2Fatal"
            elif self._slave is not None and self._instantiated:
                self.closed_as = "freed"
                try:
                    if self._initialised:
                        self._slave.terminate()
                        self.closed_as = "terminated and freed"
                except FMICallException:
                    pass  # a failed instance may refuse to terminate; it is still freed
                self._free_instance()
            if self._slave is not None and self._owned and not self._fatal:
                self._slave.freeLibrary()
        finally:
            if self._owned and self._folder is not None:
                remove_folder(self._folder)
            self._slave, self._instantiated, self._initialised, self._folder = None, False, False, None

    def _free_instance(self):
        """fmi2FreeInstance, without unloading the library (close() does that where the policy allows)."""
        self._slave.fmi2FreeInstance(self._slave.component)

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

    def output_names(self) -> list:
        """Every output variable, in modelDescription order."""
        return [v.name for v in self.md.modelVariables if v.causality == "output"]

    def _raw(self, function: str):
        """fmpy's ctypes function itself (argument types set, no Python wrapper): for the calls the master
        makes every step. Its status is checked by :meth:`_check`."""
        return self._slave._functions[function]

    def _check(self, call: str, status: int):
        """Raise FmuError for a status worse than warning, as :meth:`_call` does for fmpy's wrappers."""
        if status > 1:
            self._call(call, _raise_status, call, status)

    def real_reader(self, names):
        """A function returning the Reals ``names`` as a list, on arrays built once, through the raw
        ctypes call: fmpy's getReal builds its arrays and wraps the call in Python on every call, and
        the master reads every FMU every step (20,000 steps a run)."""
        refs = self.refs(names)
        n, vr, buf = len(refs), (fmi2ValueReference * len(refs))(*refs), (fmi2Real * len(refs))()
        fn, comp, check = self._raw("fmi2GetReal"), self._slave.component, self._check

        def read():
            status = fn(comp, vr, n, buf)
            if status > 1:
                check("fmi2GetReal", status)
            return buf[:]
        return read

    def real_writer(self, names):
        """A function setting the Reals ``names`` from a sequence, on arrays built once (raw ctypes call)."""
        refs = self.refs(names)
        n, vr, buf = len(refs), (fmi2ValueReference * len(refs))(*refs), (fmi2Real * len(refs))()
        fn, comp, check = self._raw("fmi2SetReal"), self._slave.component, self._check

        def write(values):
            buf[:] = values
            status = fn(comp, vr, n, buf)
            if status > 1:
                check("fmi2SetReal", status)
        return write

    def do_step(self, t: float, h: float):
        self.time = t
        status = self._do_step(self._slave.component, t, h, 1)     # noSetFMUStatePriorToCurrentPoint
        if status > 1:
            self._check("fmi2DoStep", status)

    def get_state(self):
        return self._call("fmi2GetFMUstate", self._slave.getFMUstate)

    def set_state(self, state):
        self._call("fmi2SetFMUstate", self._slave.setFMUstate, state)

    def free_state(self, state):
        self._call("fmi2FreeFMUstate", self._slave.freeFMUstate, state)

    def capability(self, flag: str) -> bool:
        return bool(getattr(self.md.coSimulation, flag, False))

    def fixed_step(self):
        """The step (s) this FMU declares when it cannot handle a variable communication step, else None."""
        return declared_fixed_step(self.md, self.interface)
