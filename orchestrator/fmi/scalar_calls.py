"""The typed get and set calls FMI 1.0 and FMI 2.0 share, as fmpy binds them for both (``getReal``,
``setInteger``, ...; value references as ``c_uint``, Reals as ``c_double``): :class:`ScalarCalls`, which
:class:`orchestrator.fmi.fmi1.Fmi1` and :class:`orchestrator.fmi.fmi2.Fmi2` take over :class:`FmuBase`.
"""
from __future__ import annotations

from ctypes import c_double, c_uint

from .access import normalised
from .base import FmuBase


class ScalarCalls(FmuBase):
    """Get and set by type (Real, Integer and Enumeration, Boolean, String) and the raw Real calls of the master's
    hot path. ``CALLS``: the prefix of the version's function names in messages ("fmi", "fmi2")."""

    CALLS = ""
    _GETTERS = {"Real": "getReal", "Integer": "getInteger", "Enumeration": "getInteger", "Boolean": "getBoolean",
                "String": "getString"}

    def _version(self) -> str:
        return f"FMI {self.FMI[3:]}.0"

    def _get_values(self, kind: str, refs: list, count: int) -> list:
        """The ``count`` values of the variables ``refs``, all of FMI type ``kind``, as the master keeps them
        (orchestrator.fmi.values)."""
        name = self._GETTERS.get(kind)
        if name is None:
            raise TypeError(f"FMU '{self.name}': the master cannot read {self._version()} {kind} variables")
        values = self._call(f"{self.CALLS}{name[0].upper()}{name[1:]}", getattr(self._slave, name), refs)
        return normalised(kind, values)

    def _set_values(self, kind: str, refs: list, values: list) -> None:
        name = "s" + self._GETTERS.get(kind, "g?")[1:]
        if not hasattr(self._slave, name):
            raise TypeError(f"FMU '{self.name}': the master cannot set {self._version()} {kind} variables")
        self._call(f"{self.CALLS}{name[0].upper()}{name[1:]}", getattr(self._slave, name), refs, values)

    def _real_call(self, function: str, names) -> tuple:
        """(ctypes ``function`` called without argument conversion, its arguments converted once
        (:meth:`_preset`), the value buffer) for the Reals ``names``, built once: get or set Real(c, vr, n, value)."""
        refs = self.refs(names)
        n, buf = len(refs), (c_double * len(refs))()
        return (*self._preset(function, (self._slave.component, (c_uint * n)(*refs), n, buf)), buf)

    def get_reals(self, refs) -> list:
        return self._call(f"{self.CALLS}GetReal", self._slave.getReal, refs)

    def set_reals(self, refs, values):
        self._call(f"{self.CALLS}SetReal", self._slave.setReal, refs, values)
