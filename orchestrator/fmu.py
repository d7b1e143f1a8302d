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

import ctypes
import io
import re
import stat
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from fmpy import calloc, free, platform, platform_tuple, read_model_description, sharedLibraryExtension
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2ValueReference)

from .errors import FmuFileError, FmuTerminated  # noqa: F401  (raised here; importable from here)
from .policy import policy_for
from .process import needs_hard_exit, remove_folder, temporary_folder
from .values import coerce, element_names, expand_name, flat_index, split_element


_LABELS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]
_DISCARD, _FATAL = 2, 4
_LAST_SUCCESSFUL_TIME, _TERMINATED = 2, 3     # fmi2StatusKind: fmi2LastSuccessfulTime, fmi2Terminated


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
    if path.stat().st_size == 0:
        raise FmuFileError(path, "not an FMU: the file is empty")
    if not zipfile.is_zipfile(path):
        raise FmuFileError(path, "not an FMU: the file is not a zip archive")
    names = _safe_members(path)
    if "modelDescription.xml" not in names:
        raise FmuFileError(path, "not an FMU: the archive has no modelDescription.xml")
    _check_fmi_version(path)
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:   # lxml, fmpy's own checks: the message says what is wrong
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise FmuFileError(path, f"invalid modelDescription.xml: {reason}") from None
    if md.coSimulation is None and md.modelExchange is None and getattr(md, "scheduledExecution", None) is not None:
        raise FmuFileError(path, f"the FMU (FMI {md.fmiVersion}) offers only Scheduled Execution (Clocks), "
                                 f"which the master does not run; it runs co-simulation and model exchange")
    clocked = [v.name for v in md.modelVariables if getattr(v, "clocks", None) or v.type == "Clock"]
    if clocked:
        raise FmuFileError(path, f"the FMU has clocks or clocked variables ({', '.join(clocked[:5])}"
                                 f"{', ...' if len(clocked) > 5 else ''}), which the master does not run")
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


def _said(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


_DRIVE = re.compile(r"^[A-Za-z]:")


def unsafe_member(info: zipfile.ZipInfo) -> str:
    """Why the archive member ``info`` must not be extracted ("" when it may): an absolute path, a ``..``
    part, a drive letter, a backslash (a Windows separator: ``..\\`` climbs out there), a symlink (zip-slip)."""
    name = info.filename
    if name.startswith(("/", "\\")):
        return "an absolute path"
    if _DRIVE.match(name):
        return "a drive letter"
    if ":" in name:
        return "a ':' in its path (a drive or device name on Windows)"
    if "\\" in name:
        return "a backslash in its path"
    if ".." in name.split("/"):
        return "a '..' in its path"
    if "\0" in name:
        return "a NUL character in its name"
    if stat.S_ISLNK(info.external_attr >> 16):
        return "a symbolic link"
    return ""


def _safe_members(path: Path) -> set:
    """The archive's member names, checked before anything is extracted: FmuFileError naming the first member
    that could land outside the extraction folder, or the damage that stops the archive being read."""
    try:
        with zipfile.ZipFile(path) as z:
            infos = z.infolist()
    except Exception as exc:       # BadZipFile, a truncated or garbled central directory (OSError, EOFError...)
        raise FmuFileError(path, f"not an FMU: the zip archive is damaged: {_said(exc)}") from None
    for info in infos:
        why = unsafe_member(info)
        if why:
            raise FmuFileError(path, f"unsafe archive member {info.filename!r}: {why}; nothing was extracted")
    return {info.filename for info in infos}


FMI_VERSIONS = ("2.0", "3.0")
"""The fmiVersion values whose FMUs the master runs (FMI 3.0 also as 3.0.x)."""


def _check_fmi_version(path: Path) -> None:
    """FmuFileError unless modelDescription.xml starts as XML with an fmiModelDescription of an FMI version
    we read, naming what it is instead; the rest is fmpy's to check."""
    try:
        with zipfile.ZipFile(path) as z:
            data = z.read("modelDescription.xml")
    except Exception as exc:       # a CRC error, an unknown compression, a truncated member
        raise FmuFileError(path, f"modelDescription.xml cannot be read from the archive: {_said(exc)}") from None
    try:
        root = next(ET.iterparse(io.BytesIO(data), events=("start",)))[1]
    except (ET.ParseError, StopIteration) as exc:
        raise FmuFileError(path, f"invalid modelDescription.xml: not XML ({_said(exc)})") from None
    if root.tag != "fmiModelDescription":
        raise FmuFileError(path, f"invalid modelDescription.xml: its root element is <{root.tag}>, not "
                                 f"<fmiModelDescription>")
    version = root.get("fmiVersion")
    if version not in FMI_VERSIONS and not re.fullmatch(r"3\.0\.\d+", version or ""):
        said = "no fmiVersion" if version is None else f"fmiVersion = {version!r}"
        raise FmuFileError(path, f"modelDescription.xml declares {said}; delta-cosim reads FMI "
                                 f"{' and '.join(FMI_VERSIONS)} FMUs")


def _extract(path, unzipdir=None) -> str:
    """Extract the FMU (its members checked by :func:`read_fmu_file`) into ``unzipdir``, else a new temporary
    folder, member by member: one that cannot be extracted (a CRC error, garbled data, a full disk) is
    FmuFileError naming it, and a temporary folder is removed."""
    path = Path(path)
    folder = unzipdir or temporary_folder(f"{path.stem}_")
    member = None
    try:
        with zipfile.ZipFile(path) as z:
            for member in z.infolist():
                z.extract(member, folder)
    except Exception as exc:
        if unzipdir is None:
            remove_folder(folder)
        what = f"archive member {member.filename!r}" if member is not None else "the archive"
        raise FmuFileError(path, f"{what} cannot be extracted: {_said(exc)}") from None
    return folder


_SHARED = {}


def _extraction(path: Path, policy) -> tuple:
    """(folder, owned): a shared extraction per file and content, or a new one owned by the caller.

    A shared one is reused across runs from our cache folder, keyed by the file's SHA-256
    (:func:`orchestrator.cache.extraction`; a temporary one when there is no usable cache)."""
    if not policy.share_extraction:
        return _extract(path), True
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _SHARED:
        from . import cache

        _SHARED[key] = cache.extraction(path, _extract) or _extract(path)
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
    exchange integrated by the master (:class:`orchestrator.fmu_me.ModelExchangeFmu`), FMI 3.0
    co-simulation (:class:`orchestrator.fmu3.Fmu3`) or model exchange
    (:class:`orchestrator.fmu_me.Fmu3ModelExchange`). ``interface`` as in :func:`read_fmu_file`."""
    if interface and interface not in INTERFACES:
        raise ValueError(f"interface = {interface!r} must be one of {list(INTERFACES)}")
    md, members = read_fmu_file(path, interface)
    exchange = interface == "model_exchange" or (not interface and md.coSimulation is None)
    if md.fmiVersion.startswith("3"):
        if exchange:
            from .fmu_me import Fmu3ModelExchange
            return Fmu3ModelExchange(path, instance_name, logging_on, (md, members))
        from .fmu3 import Fmu3
        return Fmu3(path, instance_name, logging_on, (md, members))
    if exchange:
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
        """The model variable ``name``, or the array that holds the element ``name`` (``y[2]``)."""
        try:
            return self.element(name)[0]
        except KeyError:
            raise KeyError(f"FMU '{self.name}' ({self.path.name}) has no variable '{name}'") from None

    def shape(self, var) -> tuple:
        """The dimensions of ``var``: () for a scalar (every FMI 2.0 variable)."""
        return ()

    def element(self, name: str):
        """(variable, row-major index of the element, or None for the whole variable) of ``name``."""
        var = self.variables.get(name)
        if var is not None:
            return var, None
        base, index = split_element(name)
        var = self.variables.get(base) if index is not None else None
        if var is not None and self.shape(var):
            flat = flat_index(index, self.shape(var))
            if flat is not None:
                return var, flat
        raise KeyError(f"FMU '{self.name}' ({self.path.name}) has no variable '{name}'")

    def elements(self, name: str) -> list:
        """The scalar names ``name`` stands for: itself, an array's elements, or FMI 2.0's ``name[1..n]``."""
        return expand_name(self.variables, self.shape, name, f"FMU '{self.name}' ({self.path.name})")

    def kind(self, name: str) -> str:
        """The FMI type of the variable or element ``name`` (Real, Float64, Int8, ..., Binary)."""
        return self.variable(name).type

    def refs(self, names) -> list:
        return [self.variable(n).valueReference for n in names]

    def set(self, name: str, value):
        """Set one variable, array or array element by name, from a scenario value, checked against its type
        (a list, nested or flat, for a whole array; TypeError names the variable and the value)."""
        var, flat = self.element(name)
        where = f"FMU '{self.name}': {name}"
        if self.shape(var) and flat is None:
            values = list(_flatten(value)) if isinstance(value, (list, tuple)) else None
            size = _size(self.shape(var))
            if values is None or len(values) != size:
                raise TypeError(f"{where} is an array of {size} {var.type} values {list(self.shape(var))}, "
                                f"got {value!r}")
            self.writer([name])([[coerce(var.type, v, where) for v in values]])
            return
        self.writer([name])([coerce(var.type, value, where)])

    def get(self, name: str):
        """The value of a variable or element (a whole array as a flat list)."""
        var, flat = self.element(name)
        if self.shape(var) and flat is None:
            return self._get_values(var.type, [var.valueReference], _size(self.shape(var)))
        return self.reader([name])()[0]

    def get_reals(self, refs) -> list:
        return self._call("fmi2GetReal", self._slave.getReal, refs)

    def set_reals(self, refs, values):
        self._call("fmi2SetReal", self._slave.setReal, refs, values)

    def output_names(self) -> list:
        """Every output, in modelDescription order, arrays as their elements."""
        return self._names_of("output")

    def input_names(self) -> list:
        """Every input, in modelDescription order, arrays as their elements."""
        return self._names_of("input")

    def _names_of(self, causality: str) -> list:
        return [e for v in self.md.modelVariables if v.causality == causality
                for e in element_names(v.name, self.shape(v))]

    def dependencies(self) -> dict:
        """{output element: the input elements it depends on directly, or None for "every input"}, from
        ModelStructure (FMI 2.0 section 2.2.8, FMI 3.0 2.4.8: an output without a ``dependencies`` attribute
        depends on every input). Dependencies on states or parameters are not listed: they are not inputs."""
        deps = {}
        for unknown in self.md.outputs:
            listed = unknown.dependencies
            names = None if listed is None else {e for d in listed if d.causality == "input"
                                                 for e in element_names(d.name, self.shape(d))}
            for e in element_names(unknown.variable.name, self.shape(unknown.variable)):
                deps[e] = names
        return deps

    def declares_dependencies(self) -> bool:
        """Whether every output lists its dependencies (an exporter that writes none, like pythonfmu 0.7,
        makes each output depend on each input)."""
        return all(u.dependencies is not None for u in self.md.outputs)

    # --- typed access: one call per FMI type, whole arrays -------------------------------------
    _GETTERS = {"Real": "getReal", "Integer": "getInteger", "Enumeration": "getInteger", "Boolean": "getBoolean",
                "String": "getString"}

    def _get_values(self, kind: str, refs: list, count: int) -> list:
        """The ``count`` values of the variables ``refs``, all of FMI type ``kind``, as the master keeps them
        (orchestrator.values)."""
        name = self._GETTERS.get(kind)
        if name is None:
            raise TypeError(f"FMU '{self.name}': the master cannot read FMI 2.0 {kind} variables")
        values = self._call(f"fmi2{name[0].upper()}{name[1:]}", getattr(self._slave, name), refs)
        return _normalised(kind, values)

    def _set_values(self, kind: str, refs: list, values: list) -> None:
        name = "s" + self._GETTERS.get(kind, "g?")[1:]
        if not hasattr(self._slave, name):
            raise TypeError(f"FMU '{self.name}': the master cannot set FMI 2.0 {kind} variables")
        self._call(f"fmi2{name[0].upper()}{name[1:]}", getattr(self._slave, name), refs, values)

    def _scalar_floats(self, names) -> bool:
        """Whether every one of ``names`` is a scalar Real (Float64): the fast path's case."""
        for n in names:
            var = self.variable(n)
            if var.type not in ("Real", "Float64") or self.shape(var):
                return False
        return True

    def reader(self, names):
        """A function returning the values of the outputs (or any variables) ``names``, typed
        (orchestrator.values): Reals through :meth:`real_reader`, others one call per type."""
        if self._scalar_floats(names):
            return self.real_reader(names)
        plan = _TypedPlan(self, names)
        get = self._get_values

        def read():
            got = {kind: get(kind, refs, count) for kind, (refs, count) in plan.groups.items()}
            return [got[kind][i] for kind, i in plan.picks]
        return read

    def writer(self, names):
        """A function setting the variables ``names`` from a sequence of values of their types (an array's
        element is written by writing the whole array, its other elements as they are)."""
        if self._scalar_floats(names):
            return self.real_writer(names)
        plan = _TypedPlan(self, names)
        get, put = self._get_values, self._set_values

        def write(values):
            for kind, (refs, count) in plan.groups.items():
                whole = plan.whole_values(kind, values, lambda: get(kind, refs, count))
                put(kind, refs, whole)
        return write

    def _raw(self, function: str):
        """fmpy's ctypes function itself (argument types set, no Python wrapper): for the calls the master
        makes every step. Its status is checked by :meth:`_check`. Under a policy that holds the GIL
        (an FMU whose calls run Python under it, pythonfmu's), the same C function called the way
        ctypes calls a PyDLL's: the GIL stays held, so the FMU's PyGILState_Ensure finds it held
        instead of waiting to take it back."""
        fn = self._slave._functions[function]
        if self.policy.hold_gil:
            fn = ctypes.PYFUNCTYPE(fn.restype, *fn.argtypes)(ctypes.cast(fn, ctypes.c_void_p).value)
        return fn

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
        """fmi2DoStep over [t, t + h] (s). A step the FMU discards because it asks to end the simulation
        raises :class:`FmuTerminated` at fmi2LastSuccessfulTime (:meth:`_asks_to_terminate`); any other
        status worse than a warning raises FmuError."""
        self.time, logged = t, len(self.log)
        status = self._do_step(self._slave.component, t, h, 1)     # noSetFMUStatePriorToCurrentPoint
        if status > 1:
            if status == _DISCARD and self._asks_to_terminate(logged):
                raise FmuTerminated(self.name, self._last_successful_time(t))
            self._check("fmi2DoStep", status)

    def _asks_to_terminate(self, logged: int) -> bool:
        """After a discarded step: whether the FMU asks to end the simulation (fmi2GetBooleanStatus(
        fmi2Terminated); False when it cannot say). A step it discards while logging a discard, an error
        or worse (``self.log[logged:]``) failed, whatever the flag: pythonfmu 0.7 sets fmi2Terminated
        on every discarded step."""
        if any(line.startswith(("[DISCARD]", "[ERROR]", "[FATAL]")) for line in self.log[logged:]):
            return False
        try:
            return bool(self._slave.getBooleanStatus(_TERMINATED))
        except Exception:
            return False

    def _last_successful_time(self, fallback: float) -> float:
        try:
            return float(self._slave.getRealStatus(_LAST_SUCCESSFUL_TIME))
        except Exception:
            return fallback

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


def _size(shape: tuple) -> int:
    n = 1
    for d in shape:
        n *= d
    return n


def _flatten(value):
    for v in value:
        if isinstance(v, (list, tuple)):
            yield from _flatten(v)
        else:
            yield v


def _normalised(kind: str, values) -> list:
    """Values from fmpy as the master keeps them: Booleans 0/1, Strings as text (FMI 2.0 gives bytes)."""
    if kind == "Boolean":
        return [int(bool(v)) for v in values]
    if kind == "String":
        return [v.decode("utf-8", "replace") if isinstance(v, bytes) else ("" if v is None else v) for v in values]
    if kind in ("Real", "Float64", "Float32"):
        return [float(v) for v in values]
    return list(values)


class _TypedPlan:
    """How to move the values of ``names`` in one FMI call per type: for each type the value references
    of the variables involved (each once, whole arrays) and their value count, and where each name's
    value sits in its type's values."""

    def __init__(self, fmu, names):
        self.groups, self.picks, self._starts = {}, [], {}
        for name in names:
            var, flat = fmu.element(name)
            kind = "Enumeration" if var.type == "Enumeration" else var.type
            refs, count = self.groups.setdefault(kind, ([], 0))
            starts = self._starts.setdefault(kind, {})
            if var.valueReference not in starts:
                starts[var.valueReference] = count
                refs.append(var.valueReference)
                self.groups[kind] = (refs, count + _size(fmu.shape(var)))
            self.picks.append((kind, starts[var.valueReference] + (flat or 0)))

    def whole_values(self, kind: str, values, current) -> list:
        """The whole values of ``kind``'s variables with ``values`` (one per name) put in place; ``current()``
        reads them first when the names do not cover every element."""
        refs, count = self.groups[kind]
        mine = [(pos, v) for (k, pos), v in zip(self.picks, values) if k == kind]
        whole = [None] * count
        for pos, v in mine:
            if isinstance(v, list):            # a whole array given as one value
                whole[pos:pos + len(v)] = v
            else:
                whole[pos] = v
        if any(v is None for v in whole):
            now = current()
            whole = [n if w is None else w for w, n in zip(whole, now)]
        return whole
