"""One FMI 1.0 co-simulation instance (fmpy's FMU1Slave), stepped by fmiDoStep.

fmiInitializeSlave(tStart, stopTimeDefined, tStop) initialises it.

fmpy 0.3.32 declares fmiInitializeSlave, fmiDoStep and the other slave calls that return an fmiStatus as
returning a string (``fmi1String``): their status is then never checked, and a status other than fmiOK would
be read as a pointer. The wrapper declares them as returning fmiStatus (:data:`_STATUS_CALLS`), so fmpy's own
check applies to them too. FMI 1.0 has no fmiTerminated status: a
slave cannot ask to end the run (fmpy runs such an FMU on, as the master does); a status worse than a warning
from fmiDoStep raises :class:`~orchestrator.fmi.base.FmuError`.
"""
from __future__ import annotations

from fmpy.fmi1 import FMU1Slave, fmi1Status, fmi1True

from .fmi1 import Fmi1

_STATUS_CALLS = ("fmi1InitializeSlave", "fmi1SetRealInputDerivatives", "fmi1GetRealOutputDerivatives",
                 "fmi1CancelStep", "fmi1DoStep", "fmi1GetStatus", "fmi1GetRealStatus", "fmi1GetIntegerStatus",
                 "fmi1GetBooleanStatus", "fmi1GetStringStatus")
"""The FMI 1.0 slave calls that return an fmiStatus and that fmpy declares as returning a string."""


class Fmi1CoSimulation(Fmi1):
    """A loaded FMI 1.0 co-simulation instance; use as a context manager so it is always terminated and freed."""

    interface = "co_simulation"
    _instantiate_call = "fmiInstantiateSlave"

    def _library(self):
        slave = FMU1Slave(guid=self.md.guid, unzipDirectory=self._folder,
                          modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        for name in _STATUS_CALLS:
            if name in slave._functions:
                slave._functions[name].restype = fmi1Status
        return slave

    def _instantiate_library(self):
        self._slave.instantiate(functions=self._callbacks, loggingOn=self.logging_on)
        if not self._slave.component:
            raise RuntimeError("fmiInstantiateSlave returned NULL")

    def _initialise(self):
        self._call("fmiInitializeSlave", self._slave.initialize, self._start_time, self._stop_time)

    def _free_instance(self):
        self._slave.fmi1FreeSlaveInstance(self._slave.component)

    def _bind_step(self):
        """fmiDoStep without argument conversion; newStep is fmiTrue (every step is a new one)."""
        self._do_step = self._raw("fmi1DoStep")

    def do_step(self, t: float, h: float):
        """fmiDoStep over [t, t + h] (s); a status worse than a warning raises FmuError."""
        self.time = t
        status = self._do_step(self._slave.component, t, h, fmi1True)
        if status > 1:
            self._check("fmiDoStep", status)
