"""One FMI 1.0 Model Exchange instance (fmpy's FMU1Model), integrated by the master like an FMI 2.0 one
(:mod:`orchestrator.fmi.integration`), over FMI 1.0's calls (FMI 1.0 for Model Exchange, section 3):

* fmiSetTime(t0), then fmiInitialize with the tolerance; its eventInfo is the initial event iteration's
  (iterated further with fmiEventUpdate while ``iterationConverged`` is false);
* no event or continuous-time mode: at an event the master calls fmiEventUpdate until
  ``iterationConverged``, and ``upcomingTimeEvent``/``nextEventTime`` give the next time event;
  ``terminateSimulation`` ends the run there (:class:`~orchestrator.common.errors.FmuTerminated`);
* fmiCompletedIntegratorStep after every completed integrator step, as FMI 1.0 requires (it has no
  ``completedIntegratorStepNotNeeded``); ``callEventUpdate`` is a step event.
"""
from __future__ import annotations

from fmpy.fmi1 import FMU1Model

from ..common.errors import FmuTerminated
from .fmi1 import Fmi1
from .integration import Integrated

_CONVERGED, _TERMINATE, _UPCOMING, _NEXT = 0, 3, 4, 5     # fields of fmiEventInfo as fmpy returns them


class Fmi1ModelExchange(Integrated, Fmi1):
    """A loaded FMI 1.0 Model Exchange instance, driven with ``do_step``."""

    _instantiate_call = "fmiInstantiateModel"
    _DERIVATIVES = "getDerivatives"
    _NOMINALS = "getNominalContinuousStates"

    def __init__(self, path, instance_name: str, logging_on: bool = True, description=None):
        super().__init__(path, instance_name, logging_on, description)
        self._event_info = None     # fmiInitialize's eventInfo, until the initial event iteration uses it

    def _library(self):
        return FMU1Model(guid=self.md.guid, unzipDirectory=self._folder,
                         modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=self.name)

    def _instantiate_library(self):
        self._slave.instantiate(functions=self._callbacks, loggingOn=self.logging_on)

    def _initialise(self):
        self._call("fmiSetTime", self._slave.setTime, self._start_time)
        self._event_info = self._call("fmiInitialize", self._slave.initialize, True, self.tolerance)

    def _free_instance(self):
        self._slave.fmi1FreeModelInstance(self._slave.component)

    def _fmi(self, name: str) -> str:
        return "fmi" + name

    def _event_mode(self):
        """FMI 1.0 has no event mode."""

    def _continuous_time_mode(self):
        """FMI 1.0 has no continuous-time mode."""

    def _completed_step(self) -> tuple:
        return self._call("fmiCompletedIntegratorStep", self._slave.completedIntegratorStep), False

    def _update_discrete_states(self):
        """fmiEventUpdate until the iteration converges (after fmiInitialize: only while its own did not);
        remembers the next time event. A request to terminate raises :class:`FmuTerminated` at the FMU's time."""
        info, self._event_info = self._event_info, None
        while True:
            if info is not None and info[_TERMINATE]:
                raise FmuTerminated(self.name, self.time)
            if info is not None and info[_CONVERGED]:
                break
            info = self._call("fmiEventUpdate", self._slave.eventUpdate)
        self._next_event = info[_NEXT] if info[_UPCOMING] else None
