"""A Model Exchange FMU (FMI 1.0, 2.0 or 3.0), integrated by the master so that it steps like a co-simulation FMU.

The importer's part of FMI 2.0 (section 3.1), over each communication step [t, t + h]:

* its inputs are set at t and held (zero-order hold, as for a co-simulation FMU), so
  the integrator is restarted at t when they changed (or anything else was set);
  otherwise it goes on: a restart begins again at first order with a small step, and
  restarting at every communication point adds that start-up error each time (on the
  bouncing ball of tests/fmus, 1 ms steps, tolerance 1e-8: 5e-5 m after 2 s, against
  3e-7 m without);
* SUNDIALS CVode (BDF, the solver fmpy ships, ``fmpy.sundials``) integrates the
  continuous states with relative tolerance ``tolerance`` (absolute: the nominals
  times it), the FMU told the same tolerance in fmi2SetupExperiment;
* a time event (``nextEventTime``) ends an integration interval at that time (the FMU is
  told that very time, also when the step's end t + h is only within rounding of it); a
  state event (a sign change of an event indicator, found by CVode's root finding)
  at the root; a step event when fmi2CompletedIntegratorStep asks for one; at each,
  the FMU goes to event mode, its discrete states are updated until it needs no more
  (fmi2NewDiscreteStates), and back to continuous-time mode, and the integrator is
  restarted;
* a request to terminate (``terminateSimulation`` from the event update or from
  fmi2CompletedIntegratorStep) ends the run at that time (:class:`FmuTerminated`);
* a failing integration is an :class:`FmuError` naming the FMU, the time and the
  solver's message, or the FMI call that failed inside the solver's callbacks (fmpy's
  own callbacks would swallow it: :func:`_solver`);
* an input that is not a continuous Real (an Integer, a Boolean, a discrete Real ...) may
  change only in event mode (FMI 2.0 section 3.2.3): when such a value changes, the FMU
  goes to event mode at t, gets it, updates its discrete states and goes back.

:class:`Integrated` holds this for both versions; the siblings
:class:`orchestrator.fmi.fmi2_me.Fmi2ModelExchange` and :class:`orchestrator.fmi.fmi3_me.Fmi3ModelExchange`
put it over their version's calls (FMI 3.0: fmi3UpdateDiscreteStates,
fmi3GetContinuousStateDerivatives), and :class:`orchestrator.fmi.fmi1_me.Fmi1ModelExchange` over FMI 1.0's
(fmiEventUpdate, no modes, fmiCompletedIntegratorStep after every step).
"""
from __future__ import annotations

import math

from ..common.errors import FmuTerminated
from .base import FATAL, FmuBase, FmuError

DEFAULT_TOLERANCE = 1e-8
"""Relative tolerance of the integration when the scenario gives none."""


class _HeldInputs:
    """fmpy's solver asks its input object to apply input signals: ours are held over the step."""

    def apply(self, time, continuous=True, discrete=True, after_event=False):
        pass

    def nextEvent(self, time):
        return math.inf


def _solver(**kw):
    """fmpy's CVodeSolver, with callbacks that report a failing FMI call to CVode.

    fmpy's right-hand side and root callbacks return 0 whatever happens: an FMI call in them
    that fails (fmi2GetDerivatives returning fmi2Error, say) raises inside a ctypes callback,
    where the exception is only printed, and CVode integrates on with a derivative that was
    never written. Here the first such exception is kept in ``failure`` ((time s, exception))
    and the callback returns -1, an unrecoverable failure for CVode (CV_RHSFUNC_FAIL,
    CV_RTFUNC_FAIL), so that the step ends at once.
    """
    from fmpy.sundials import CVodeSolver

    class Solver(CVodeSolver):
        failure = None

        def f(self, t, y, ydot, user_data):
            try:
                return CVodeSolver.f(self, t, y, ydot, user_data)
            except Exception as exc:
                self.failure = self.failure or (t, exc)
                return -1

        def g(self, t, y, gout, user_data):
            try:
                return CVodeSolver.g(self, t, y, gout, user_data)
            except Exception as exc:
                self.failure = self.failure or (t, exc)
                return -1

    return Solver(**kw)


class Integrated(FmuBase):
    """A Model Exchange FMU that the master drives with ``do_step`` (see the module docstring); first in a
    sibling's bases, before its FMI version's class, which supplies ``FMI`` and the calls."""

    interface = "model_exchange"
    _UPDATE = ("", "")          #: the event update: (FMI name, fmpy method), the sibling's
    _DERIVATIVES = ""           #: the fmpy method that gets the state derivatives, the sibling's
    _NOMINALS = "getNominalsOfContinuousStates"     #: the fmpy method that gets the states' nominals

    def __init__(self, path, instance_name: str, logging_on: bool = True, description=None):
        super().__init__(path, instance_name, logging_on, description)
        self.tolerance = DEFAULT_TOLERANCE
        self._solver, self._next_event = None, None
        self._restart, self._solver_time = True, None   # restart CVode at the next step; where it stands, s

    def exit_initialization(self):
        super().exit_initialization()
        self._update_discrete_states()
        self._continuous_time_mode()
        md, fmu = self.md, self._slave
        self._solver = _solver(nx=md.numberOfContinuousStates, nz=md.numberOfEventIndicators,
                               get_x=fmu.getContinuousStates, set_x=fmu.setContinuousStates,
                               get_dx=getattr(fmu, self._DERIVATIVES), get_z=fmu.getEventIndicators,
                               get_nominals=getattr(fmu, self._NOMINALS), set_time=fmu.setTime,
                               input=_HeldInputs(), startTime=self.time, relativeTolerance=self.tolerance)

    def _fmi(self, name: str) -> str:
        """The FMI function's name in this FMU's version, for messages."""
        return self.FMI + name

    def _event_mode(self):
        """Into event mode (FMI 2.0, 3.0; FMI 1.0 has no modes)."""
        self._call(self._fmi("EnterEventMode"), self._slave.enterEventMode)

    def _continuous_time_mode(self):
        """Back into continuous-time mode (FMI 2.0, 3.0; FMI 1.0 has no modes)."""
        self._call(self._fmi("EnterContinuousTimeMode"), self._slave.enterContinuousTimeMode)

    def _completed_step(self) -> tuple:
        """(step event, terminate) from the completed-integrator-step call, where the FMU needs it."""
        if not self.md.modelExchange.needsCompletedIntegratorStep:
            return False, False
        return self._call(self._fmi("CompletedIntegratorStep"), self._slave.completedIntegratorStep)

    def _update_discrete_states(self):
        """Event iteration until no more is needed; remembers the next time event. A request to terminate
        raises :class:`FmuTerminated` at the FMU's time."""
        needed, call = True, self._UPDATE
        while needed:
            needed, terminate, _, _, defined, next_time = self._call(call[0], getattr(self._slave, call[1]))
            if terminate:
                raise FmuTerminated(self.name, self.time)
        self._next_event = next_time if defined else None

    # --- anything set from outside may make the derivatives jump: restart the integrator -----------
    def set(self, name: str, value):
        self._restart = True
        super().set(name, value)

    def set_reals(self, refs, values):
        self._restart = True
        super().set_reals(refs, values)

    def set_state(self, state):
        self._restart = True
        super().set_state(state)

    def real_writer(self, names):
        """As :meth:`FmuBase.real_writer`; new values (not the same ones again) restart the integrator."""
        write, last = super().real_writer(names), [None]

        def write_held(values):
            values = list(values)
            if values != last[0]:
                self._restart, last[0] = True, values
            write(values)
        return write_held

    def writer(self, names):
        """As :meth:`FmuBase.writer`; new values of inputs that are not continuous Reals are set in event mode
        (and restart the integrator), once the FMU is initialised."""
        if self._scalar_floats(names) and all(self.variable(n).variability == "continuous" for n in names):
            return self.real_writer(names)
        write, last = super().writer(names), [None]

        def write_in_event_mode(values):
            values = list(values)
            if values == last[0]:
                return
            last[0] = values
            self._restart = True
            if not self._initialised:
                return write(values)
            self._event_mode()
            write(values)
            self._update_discrete_states()
            self._continuous_time_mode()
        return write_in_event_mode

    def do_step(self, t: float, h: float):
        """Integrate [t, t + h] with the inputs as they were set at t."""
        self.time, end = t, t + h
        moved = self._solver_time is None or abs(t - self._solver_time) > 1e-12 * max(1.0, abs(t))
        if self._restart or moved:    # the inputs jumped at t (or the run did; not the last ulp of t0 + k h)
            self._solver.reset(t)
            self._restart = False
        time = t
        while end - time > 1e-12 * max(1.0, abs(end)):
            target = end
            if self._next_event is not None and time < self._next_event < end:
                target = self._next_event
            try:
                state_event, _, time = self._solver.step(time, target)
            except Exception as exc:
                if self._solver.failure is not None:    # an FMI call in a callback failed: name it
                    time, exc = self._solver.failure
                    self._fatal = self._fatal or getattr(exc, "status", None) == FATAL
                raise FmuError(self.name, "CVode integration", time, " ".join(str(exc).split()), self.log) from None
            time_event = self._next_event is not None and abs(time - self._next_event) <= 1e-12 * max(1.0, abs(time))
            if time_event:   # at nextEventTime itself (FMI 2.0), not the ulp short of it that t + h may round to
                time = self._next_event
            self.time = time
            self._call(self._fmi("SetTime"), self._slave.setTime, time)
            step_event, terminate = self._completed_step()
            if terminate:
                raise FmuTerminated(self.name, time)
            if state_event or time_event or step_event:
                self._event_mode()
                self._update_discrete_states()
                self._continuous_time_mode()
                self._solver.reset(time)
        self.time = self._solver_time = end
