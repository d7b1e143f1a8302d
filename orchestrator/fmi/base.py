"""What every FMU instance the master drives shares, whatever its FMI version and interface.

The shape is fmpy's (``_FMU`` -> ``_FMU2`` -> ``FMU2Model`` / ``FMU2Slave``): :class:`FmuBase`
here, one class per FMI version below it (:mod:`orchestrator.fmi.fmi1`, :mod:`orchestrator.fmi.fmi2`,
:mod:`orchestrator.fmi.fmi3`: the calls, the typed values, the states), and the six instances the master opens
as siblings (:mod:`~orchestrator.fmi.fmi1_cs`, :mod:`~orchestrator.fmi.fmi1_me`, :mod:`~orchestrator.fmi.fmi2_cs`,
:mod:`~orchestrator.fmi.fmi2_me`, :mod:`~orchestrator.fmi.fmi3_cs`, :mod:`~orchestrator.fmi.fmi3_me`), which
:func:`orchestrator.fmi.factory.open_fmu` chooses between.

The wrapper is generic: what differs between exporters (where the FMU is extracted, whether its
library may be unloaded) comes from a :class:`~orchestrator.fmi.policy.LoadPolicy`.

* An FMU file that cannot be used (:func:`~orchestrator.fmi.files.read_fmu_file`, a library that
  fails to load or to instantiate) raises :class:`~orchestrator.common.errors.FmuFileError`.
* Every FMI call that fails raises :class:`FmuError`, which names the instance, the FMI function,
  the simulation time and the FMU's own log messages.
"""
from __future__ import annotations

import ctypes
import os
from pathlib import Path

from fmpy.fmi1 import FMICallException

from ..common.errors import FmuFileError
from ..common.process import needs_hard_exit, remove_folder
from . import files
from .access import TypedPlan, flatten, real_reader, real_writer, size, typed_reader, typed_writer
from .policy import policy_for
from .values import coerce, element_names, expand_name, flat_index, split_element

STATUS_LABELS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")
"""The FMI status codes' names (fmi2Status, fmi3Status), by code, as the FMU's log lines begin."""
DISCARD, FATAL = 2, 4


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


class FmuBase:
    """A loaded FMU instance looked up by variable name; use as a context manager so it is always
    terminated and freed. A version below supplies the FMI calls, a sibling the library and stepping."""

    interface = ""          #: "co_simulation" or "model_exchange" (each sibling says which)
    FMI = ""                #: "fmi2" or "fmi3": the prefix of the version's function names
    tolerance = None        #: relative tolerance told the FMU at set-up (None: not defined)
    _instantiate_call = ""  #: the FMI instantiate function's name, for messages
    _GET_REAL = _SET_REAL = ""   #: the raw Real (Float64) get and set functions' names

    def __init__(self, path, instance_name: str, logging_on: bool = True, description=None):
        self.path = Path(path)
        self.name = instance_name
        self.md, members = description or files.read_fmu_file(self.path, self.interface)
        self.policy = policy_for(self.md, members)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.log = []
        self._slave = None
        self._folder, self._owned = None, False
        self._instantiated = self._initialised = self._fatal = False
        self.time = None
        self.logging_on = logging_on
        self.closed_as = "not instantiated"   #: what close() did, for reports

    # --- logging ---------------------------------------------------------------
    def _log_status(self, status: int, message):
        """Keep one of the FMU's log messages (bytes from its logger callback), labelled with its status."""
        text = message.decode("utf-8", "replace") if message else ""
        self.log.append(f"[{STATUS_LABELS[status] if 0 <= status < 6 else status}] {text}")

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
            if exc.status == FATAL:
                self._fatal = True
            raise FmuError(self.name, call, self.time, str(exc), self.log) from None
        except Exception as exc:
            raise FmuError(self.name, call, self.time, repr(exc), self.log) from None

    def _library(self):
        """The fmpy object for this FMU's library (loaded here): each sibling's own."""
        raise NotImplementedError

    def _load(self):
        if self.policy.hard_exit:
            needs_hard_exit(f"{self.path.name} ({self.policy.name})")
        self._folder, self._owned = files.extraction_folder(self.path, self.policy)
        cwd = os.getcwd()
        try:
            self._slave = self._library()
        except Exception as exc:
            said = " ".join(str(exc).split())
            if said.startswith("Failed to load shared library") and ". " in said:
                said = said.split(". ", 1)[1]      # fmpy's prefix repeats the path that dlerror gives
            raise FmuFileError(self.path, f"its library failed to load: {said}") from None
        finally:
            # fmpy changes into the library's folder to load it and stays there when the load fails: back to
            # where we were, or the process would go on in a folder that gets removed (ours, or a cache
            # extraction) and every later load would fail in os.getcwd()
            os.chdir(cwd)

    def instantiate(self, start_time: float = 0.0, stop_time=None):
        """Load the library, instantiate, set up the experiment and enter initialisation mode."""
        self._load()
        self.time = start_time
        try:
            self._instantiate_library()
        except Exception:
            said = "; ".join(self.log[-3:])
            raise FmuFileError(self.path, f"{self._instantiate_call} failed (returned NULL)"
                                          + (f": {said}" if said else "")) from None
        self._instantiated = True
        self._bind_step()
        self._enter_initialization(start_time, stop_time)

    def _bind_step(self):
        """Bind the raw calls a step makes, once the instance exists (co-simulation: its doStep)."""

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
            values = list(flatten(value)) if isinstance(value, (list, tuple)) else None
            count = size(self.shape(var))
            if values is None or len(values) != count:
                raise TypeError(f"{where} is an array of {count} {var.type} values {list(self.shape(var))}, "
                                f"got {value!r}")
            self.writer([name])([[coerce(var.type, v, where) for v in values]])
            return
        self.writer([name])([coerce(var.type, value, where)])

    def set_tunable(self, name: str, value):
        """Set ``name``, a tunable parameter, between steps; returns its old value. What FMI allows after
        initialisation (FMI 2.0 section 2.2.7, FMI 3.0 2.4.7.4): co-simulation sets it at a communication point,
        Model Exchange in event mode (:class:`~orchestrator.fmi.integration.Integrated` does that). Any other
        variable: ValueError naming it, its variability and causality."""
        var = self.variable(name)
        if not (var.causality == "parameter" and var.variability == "tunable"):
            raise ValueError(f"FMU '{self.name}': {name} is a {var.variability} {var.causality}; only tunable "
                             f"parameters can be changed while it runs")
        old = self.get(name)
        self.set(name, value)
        return old

    def get(self, name: str):
        """The value of a variable or element (a whole array as a flat list)."""
        var, flat = self.element(name)
        if self.shape(var) and flat is None:
            return self._get_values(var.type, [var.valueReference], size(self.shape(var)))
        return self.reader([name])()[0]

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

    # --- typed access (orchestrator.fmi.access): one call per FMI type, whole arrays ------------------
    def _scalar_floats(self, names) -> bool:
        """Whether every one of ``names`` is a scalar Real (Float64): the fast path's case."""
        for n in names:
            var = self.variable(n)
            if var.type not in ("Real", "Float64") or self.shape(var):
                return False
        return True

    def reader(self, names):
        """A function returning the values of the outputs (or any variables) ``names``, typed
        (orchestrator.fmi.values): Reals through :meth:`real_reader`, others one call per type."""
        if self._scalar_floats(names):
            return self.real_reader(names)
        return typed_reader(TypedPlan(self, names), self._get_values)

    def writer(self, names):
        """A function setting the variables ``names`` from a sequence of values of their types (an array's
        element is written by writing the whole array, its other elements as they are)."""
        if self._scalar_floats(names):
            return self.real_writer(names)
        return typed_writer(TypedPlan(self, names), self._get_values, self._set_values)

    def real_reader(self, names):
        """A function returning the Reals ``names`` as a list (:func:`orchestrator.fmi.access.real_reader`)."""
        return real_reader(self._GET_REAL, *self._real_call(self._GET_REAL, names), self._check)

    def real_writer(self, names):
        """A function setting the Reals ``names`` from a sequence (:func:`orchestrator.fmi.access.real_writer`)."""
        return real_writer(self._SET_REAL, *self._real_call(self._SET_REAL, names), self._check)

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

    def _preset(self, function: str, args: tuple) -> tuple:
        """(fmpy's ctypes ``function`` called without argument conversion, ``args`` converted once): for a
        call the master repeats every step with the same arguments (component, value references, count,
        buffer). Each argument goes through its declared type's ``from_param`` here, as ctypes would on every
        call, and an array comes out of it as a reference to its first element (ctypes.byref, what a pointer
        parameter gets): what the C function receives is what :meth:`_raw`'s call would pass, with none of
        the per-call conversion (about a tenth of an FMI call through a pythonfmu FMU). Called the way
        :meth:`_raw` says (the GIL held under such a policy)."""
        fn = self._slave._functions[function]
        converted = []
        for kind, value in zip(fn.argtypes, args):
            param = kind.from_param(value)
            converted.append(ctypes.byref(param) if isinstance(param, ctypes.Array) else param)
        prototype = ctypes.PYFUNCTYPE if self.policy.hold_gil else ctypes.CFUNCTYPE
        return prototype(fn.restype)(ctypes.cast(fn, ctypes.c_void_p).value), tuple(converted)

    def _check(self, call: str, status: int):
        """Raise FmuError for a status worse than warning, as :meth:`_call` does for fmpy's wrappers."""
        if status > 1:
            self._call(call, _raise_status, call, status)

    def capability(self, flag: str) -> bool:
        return bool(getattr(getattr(self.md, files.INTERFACES[self.interface]), flag, False))

    def fixed_step(self):
        """The step (s) this FMU declares when it cannot handle a variable communication step, else None."""
        return files.declared_fixed_step(self.md, self.interface)
