"""One FMI 2.0 co-simulation instance (fmpy's FMU2Slave), stepped by fmi2DoStep.

A step the FMU discards because it asks to end the simulation raises
:class:`~orchestrator.common.errors.FmuTerminated` at fmi2LastSuccessfulTime; any other status
worse than a warning raises :class:`~orchestrator.fmi.base.FmuError`.
"""
from __future__ import annotations

from fmpy.fmi2 import FMU2Slave, fmi2Real

from ..common.errors import FmuTerminated
from .base import DISCARD
from .fmi2 import Fmi2

_LAST_SUCCESSFUL_TIME, _TERMINATED = 2, 3     # fmi2StatusKind: fmi2LastSuccessfulTime, fmi2Terminated


class Fmi2CoSimulation(Fmi2):
    """A loaded FMI 2.0 co-simulation instance; use as a context manager so it is always terminated and freed."""

    interface = "co_simulation"

    def _library(self):
        return FMU2Slave(guid=self.md.guid, unzipDirectory=self._folder,
                         modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)

    def _bind_step(self):
        """fmi2DoStep without argument conversion, its constant arguments (the component, fmi2True for
        noSetFMUStatePriorToCurrentPoint) converted once (:meth:`_preset`); the two times are converted by
        their own type as ctypes would (the step size once while it is the same object)."""
        self._do_step, (self._component, _, _, self._no_prior) = self._preset("fmi2DoStep",
                                                                              (self._slave.component, 0.0, 0.0, 1))
        self._real = fmi2Real.from_param
        self._size = self._size_param = None     # the last step size given (the very object) and its conversion

    def do_step(self, t: float, h: float):
        """fmi2DoStep over [t, t + h] (s). A step the FMU discards because it asks to end the simulation
        raises :class:`FmuTerminated` at fmi2LastSuccessfulTime (:meth:`_asks_to_terminate`); any other
        status worse than a warning raises FmuError."""
        self.time, logged = t, len(self.log)
        real = self._real
        if h is not self._size:     # the master gives each FMU the same step size object every step
            self._size, self._size_param = h, real(h)
        status = self._do_step(self._component, real(t), self._size_param, self._no_prior)
        if status > 1:
            if status == DISCARD and self._asks_to_terminate(logged):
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
