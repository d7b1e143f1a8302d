"""One FMI 3.0 co-simulation instance (fmpy's FMU3Slave), stepped by fmi3DoStep like an FMI 2.0 one.

A step that asks to terminate ends the run at the time the FMU reached
(:class:`~orchestrator.common.errors.FmuTerminated`); the master does not use early return or
event mode, so a step that returns early is an :class:`~orchestrator.fmi.base.FmuError`.
"""
from __future__ import annotations

from ctypes import byref

from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64

from ..common.errors import FmuTerminated
from .base import FmuError
from .fmi3 import Fmi3


class Fmi3CoSimulation(Fmi3):
    """A loaded FMI 3.0 co-simulation instance."""

    interface = "co_simulation"
    _instantiate_call = "fmi3InstantiateCoSimulation"

    def _library(self):
        return FMU3Slave(guid=self.md.guid, unzipDirectory=self._folder,
                         modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)

    def _bind_step(self):
        """The raw fmi3DoStep with its four out-arguments built once (it is called every step)."""
        self._do_step = self._raw("fmi3DoStep")
        self._step_out = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        self._step_refs = tuple(byref(x) for x in self._step_out)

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
