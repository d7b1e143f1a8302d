"""An FMI 2.0 Model Exchange FMU, integrated by the master so that it steps like a co-simulation FMU.

The importer's part of FMI 2.0 (section 3.1), over each communication step [t, t + h]:

* its inputs are set at t and held (zero-order hold, as for a co-simulation FMU), so
  the integrator is restarted at t;
* SUNDIALS CVode (BDF, the solver fmpy ships, ``fmpy.sundials``) integrates the
  continuous states with relative tolerance ``tolerance`` (absolute: the nominals
  times it), the FMU told the same tolerance in fmi2SetupExperiment;
* a time event (``nextEventTime``) ends an integration interval at that time; a
  state event (a sign change of an event indicator, found by CVode's root finding)
  at the root; a step event when fmi2CompletedIntegratorStep asks for one; at each,
  the FMU goes to event mode, its discrete states are updated until it needs no more
  (fmi2NewDiscreteStates), and back to continuous-time mode, and the integrator is
  restarted;
* a request to terminate, or a failing integration, is an :class:`FmuError` naming
  the FMU, the time and the solver's message.
"""
from __future__ import annotations

import math

from fmpy.fmi2 import FMU2Model

from .fmu import Fmu, FmuError

DEFAULT_TOLERANCE = 1e-8
"""Relative tolerance of the integration when the scenario gives none."""


class _HeldInputs:
    """fmpy's solver asks its input object to apply input signals: ours are held over the step."""

    def apply(self, time, continuous=True, discrete=True, after_event=False):
        pass

    def nextEvent(self, time):
        return math.inf


class ModelExchangeFmu(Fmu):
    """A Model Exchange FMU that the master drives with ``do_step`` (see the module docstring)."""

    interface = "model_exchange"

    def __init__(self, path, instance_name: str, logging_on: bool = True, description=None):
        super().__init__(path, instance_name, logging_on, description)
        self.tolerance = DEFAULT_TOLERANCE
        self._solver, self._next_event = None, None

    def _library(self):
        return FMU2Model(guid=self.md.guid, unzipDirectory=self._folder,
                         modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=self.name)

    def capability(self, flag: str) -> bool:
        if flag == "canHandleVariableCommunicationStepSize":
            return True           # the master integrates it: any step will do
        return bool(getattr(self.md.modelExchange, flag, False))

    def instantiate(self, start_time: float = 0.0, stop_time=None):
        self._load()
        self.time = start_time
        try:
            self._slave.instantiate(False, self._callbacks, self.logging_on)
        except Exception:
            said = "; ".join(self.log[-3:])
            raise FmuError(self.name, "fmi2Instantiate", start_time, "returned NULL" + (f": {said}" if said else ""),
                           self.log) from None
        self._instantiated = True
        self._call("fmi2SetupExperiment", self._slave.setupExperiment, self.tolerance, start_time, stop_time)
        self._call("fmi2EnterInitializationMode", self._slave.enterInitializationMode)

    def exit_initialization(self):
        self._call("fmi2ExitInitializationMode", self._slave.exitInitializationMode)
        self._initialised = True
        self._update_discrete_states()
        self._call("fmi2EnterContinuousTimeMode", self._slave.enterContinuousTimeMode)
        from fmpy.sundials import CVodeSolver

        md, fmu = self.md, self._slave
        self._solver = CVodeSolver(nx=md.numberOfContinuousStates, nz=md.numberOfEventIndicators,
                                   get_x=fmu.getContinuousStates, set_x=fmu.setContinuousStates,
                                   get_dx=fmu.getDerivatives, get_z=fmu.getEventIndicators,
                                   get_nominals=fmu.getNominalsOfContinuousStates, set_time=fmu.setTime,
                                   input=_HeldInputs(), startTime=self.time, relativeTolerance=self.tolerance)

    def _update_discrete_states(self):
        """Event iteration (fmi2NewDiscreteStates until none is needed); remembers the next time event."""
        needed = True
        while needed:
            needed, terminate, _, _, defined, next_time = self._call("fmi2NewDiscreteStates",
                                                                     self._slave.newDiscreteStates)
            if terminate:
                raise FmuError(self.name, "fmi2NewDiscreteStates", self.time, "the FMU asked to terminate", self.log)
        self._next_event = next_time if defined else None

    def do_step(self, t: float, h: float):
        """Integrate [t, t + h] with the inputs as they were set at t."""
        self.time, end = t, t + h
        self._solver.reset(t)                     # the inputs may have jumped at t
        time = t
        while end - time > 1e-12 * max(1.0, abs(end)):
            target = end
            if self._next_event is not None and time < self._next_event < end:
                target = self._next_event
            try:
                state_event, _, time = self._solver.step(time, target)
            except Exception as exc:
                raise FmuError(self.name, "CVode integration", time, " ".join(str(exc).split()), self.log) from None
            self.time = time
            self._call("fmi2SetTime", self._slave.setTime, time)
            step_event, terminate = False, False
            if self.md.modelExchange.needsCompletedIntegratorStep:
                step_event, terminate = self._call("fmi2CompletedIntegratorStep", self._slave.completedIntegratorStep)
            if terminate:
                raise FmuError(self.name, "fmi2CompletedIntegratorStep", time, "the FMU asked to terminate", self.log)
            time_event = self._next_event is not None and abs(time - self._next_event) <= 1e-12 * max(1.0, abs(time))
            if state_event or time_event or step_event:
                self._call("fmi2EnterEventMode", self._slave.enterEventMode)
                self._update_discrete_states()
                self._call("fmi2EnterContinuousTimeMode", self._slave.enterContinuousTimeMode)
                self._solver.reset(time)
        self.time = end
