"""DeltaController.fmu: the discrete joint PID of components.pid, right under any master.

The rule for ``tau`` (README, "The FMU interface"):

* If any input has been set since the last doStep, ``tau`` is the PID of those inputs
  at the current sample: direct feedthrough. A Gauss-Seidel master sets theta_ref,
  theta, tau_ff at t_k and reads tau_k.
* Otherwise ``tau`` is the value computed at the last sample, held: a master that
  reads after doStep without setting new inputs (a Jacobi master such as libcosim)
  gets the previous sample's torque, one sample of computational delay as in a servo
  drive, and never a recomputation with a zero derivative.

doStep(t_k, h) commits the sample at t_k (integrator, last error, the torque held).
The held torque and the "inputs set" flag are part of the FMU state. A doStep whose
size differs from the ``sample_time`` parameter is refused: the discrete gains are
only valid at h.

The gains Kp, Ki, Kd are tunable parameters: a master may set them between steps (FMI 2.0
section 2.2.7), and the next sample uses them; the integrator keeps its error integral, so a new Ki
scales what was integrated. They are part of the FMU state.
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave
from pythonfmu.enums import Fmi2Status

from components.pid import PIDGains, PIDState, pid_sampler, pid_step
from components.stepping import same_step
from delta_fmi_support import (BlockReals, check_finite, fail, finish_model_description, register_parameter,
                               register_vector, tidy_sys_path)


_INPUT_NAMES = [f"{n}[{j}]" for n in ("theta_ref", "theta", "tau_ff") for j in (1, 2, 3)]


class DeltaController(BlockReals, Fmi2Slave):
    author = "delta-cosim"
    description = "Discrete per-joint PID on e = theta_ref - theta, plus feedforward torque"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        tidy_sys_path()
        defaults = PIDGains()
        self.Kp, self.Ki, self.Kd = list(defaults.Kp), list(defaults.Ki), list(defaults.Kd)
        for name, what, unit in (("Kp", "proportional gain of joint", "N*m/rad"),
                                 ("Ki", "integral gain of joint", "N*m/(rad*s)"),
                                 ("Kd", "derivative gain of joint", "N*m*s/rad")):   # tunable: _retune
            register_vector(self, name, Fmi2Causality.parameter, what, unit, on_set=self._retune, tunable=True)
        self.sample_time = defaults.sample_time
        self.derivative_filter = defaults.derivative_filter
        self.torque_limit = 1e30      # FMI has no inf: 1e30 and above mean no limit
        register_parameter(self, "sample_time", "PID sample time h; every doStep must have this size", "s")
        register_parameter(self, "derivative_filter", "derivative filter time constant Tf (0: none)", "s")
        register_parameter(self, "torque_limit", "torque limit per joint with anti-windup (1e30: none)", "N*m")
        self.theta_ref = [0.0, 0.0, 0.0]
        self.theta = [0.0, 0.0, 0.0]
        self.tau_ff = [0.0, 0.0, 0.0]
        self.tau = [0.0, 0.0, 0.0]
        for name, what, unit in (("theta_ref", "reference angle of joint", "rad"), ("theta", "angle of joint", "rad"),
                                 ("tau_ff", "feedforward torque of joint", "N*m")):
            register_vector(self, name, Fmi2Causality.input, what, unit, on_set=self._invalidate)
        register_vector(self, "tau", Fmi2Causality.output, "commanded torque of joint", "N*m", read=self._output)
        #: the value references of every input in order (theta_ref, theta, tau_ff) and of the output tau: the
        #: master's write and read every step, answered here without BlockReals' look-ups
        self._inputs = [vr for vr, v in self.vars.items() if v.causality == Fmi2Causality.input]
        self._outputs = [vr for vr, v in self.vars.items() if v.causality == Fmi2Causality.output]
        assert [self.vars[vr].name for vr in self._inputs] == _INPUT_NAMES
        self._gains = None
        self._sampler = None    # pid_sampler of the gains, once initialised
        self._h = None          # their sample time, s
        self._state = PIDState()
        self._next = None       # (tau, state) of the current inputs at the current sample, once computed
        self._fresh = False     # an input was set since the last doStep
        self._time = 0.0

    def set_real(self, vrs, values):
        """A write of every input in order (the master's, every step) goes straight into the three input lists,
        as BlockReals would put it (and invalidates the sample once); any other, BlockReals' way."""
        if vrs == self._inputs:
            self.theta_ref[:], self.theta[:], self.tau_ff[:] = values[0:3], values[3:6], values[6:9]
            self._next, self._fresh = None, True
            return None
        return super().set_real(vrs, values)

    def get_real(self, vrs):
        """Once initialised, a read of tau (the master's, every step) is _output's torque as a list, as
        BlockReals would read it; any other read, BlockReals' way."""
        if vrs == self._outputs and self._gains is not None:
            if not self._fresh:          # the torque of the last sample, held
                return self.tau[:]
            sample = self._next
            if sample is None:
                r, y, f = self.theta_ref, self.theta, self.tau_ff
                sample = self._next = self._sampler(self._state, r[0] - y[0], r[1] - y[1], r[2] - y[2],
                                                    f[0], f[1], f[2])
            return list(sample[0])
        return super().get_real(vrs)

    def _retune(self):
        """A gain set once initialised (a tunable parameter, set by the master between steps): the next sample
        uses it. An invalid one (negative, not finite) fails the call, naming it (pythonfmu reports it as
        fmi2Fatal), with the gains put back as they were."""
        if self._gains is None:          # before exitInitializationMode, which reads them all
            return
        try:
            gains = self._parameters()
        except Exception as exc:
            old = self._gains
            self.Kp[:], self.Ki[:], self.Kd[:] = old.Kp, old.Ki, old.Kd
            fail(self, "refused a gain set while running", exc, self._time)
        self._gains, self._sampler = gains, pid_sampler(gains)
        self._next = None

    def _invalidate(self):
        self._next = None       # tau is recomputed from the new inputs when next read
        self._fresh = True

    def to_xml(self, model_options=None):
        deps = {f"tau[{i}]": (f"theta_ref[{i}]", f"theta[{i}]", f"tau_ff[{i}]") for i in (1, 2, 3)}
        return finish_model_description(super().to_xml(model_options or {}), deps)

    def setup_experiment(self, start_time, *args):
        self._time = float(start_time)

    def _parameters(self) -> PIDGains:
        """The gains of the parameters as they are set (raises for invalid ones)."""
        limit = math.inf if self.torque_limit >= 1e30 else float(self.torque_limit)
        return PIDGains(tuple(self.Kp), tuple(self.Ki), tuple(self.Kd), float(self.sample_time),
                        float(self.derivative_filter), limit)

    def exit_initialization_mode(self):
        try:
            self._gains = self._parameters()
        except Exception as exc:
            fail(self, "has invalid parameters", exc, self._time)
        self._sampler, self._h = pid_sampler(self._gains), self._gains.sample_time

    def _pid(self, gains):
        error = [self.theta_ref[j] - self.theta[j] for j in range(3)]
        return pid_step(gains, self._state, error, self.tau_ff)

    def _sample(self):
        """(tau, next state) of the PID at the current sample for the current inputs."""
        sample = self._next
        if sample is None:
            r, y, f = self.theta_ref, self.theta, self.tau_ff
            sample = self._next = self._sampler(self._state, r[0] - y[0], r[1] - y[1], r[2] - y[2], f[0], f[1], f[2])
        return sample

    def _output(self):
        if self._gains is None:      # initialisation mode: the first sample's torque for the inputs so far
            try:
                return self._pid(self._parameters())[0]
            except Exception:        # invalid parameters: exitInitializationMode reports them
                return self.tau
        if not self._fresh:          # the torque of the last sample, held
            return self.tau
        return self._sample()[0]

    def do_step(self, current_time, step_size):
        h = self._h
        if step_size != h and not same_step(step_size, h):
            self.log(f"DeltaController '{self.instance_name}': doStep of {step_size!r} s at t = {current_time:.6g} s "
                     f"differs from sample_time = {h!r} s; set sample_time to the communication step",
                     Fmi2Status.error)
            return False
        r, y, f = self.theta_ref, self.theta, self.tau_ff
        total = r[0] + r[1] + r[2] + y[0] + y[1] + y[2] + f[0] + f[1] + f[2]
        if total - total != 0.0 and not check_finite(self, _INPUT_NAMES, r + y + f, current_time):
            return False        # (a finite sum means every input is finite; check_finite names the one that is not)
        tau, self._state = self._next or self._sample()
        self.tau[:] = tau
        self._next, self._fresh = None, False
        self._time = current_time + step_size
        return True

    def _get_fmu_state(self):
        s = self._state
        return {"time": self._time, "integral": list(s.integral), "previous_error": list(s.previous_error),
                "derivative": list(s.derivative), "started": s.started, "held": list(self.tau),
                "fresh": self._fresh, "inputs": [list(self.theta_ref), list(self.theta), list(self.tau_ff)],
                "gains": [list(self.Kp), list(self.Ki), list(self.Kd)]}   # tunable: a restored state has its gains

    def _set_fmu_state(self, state):
        self._time = state["time"]
        self._state = PIDState(*(tuple(map(float, state[key])) for key in ("integral", "previous_error", "derivative")),
                               bool(state["started"]))
        for vec, values in zip((self.theta_ref, self.theta, self.tau_ff), state["inputs"]):
            vec[:] = map(float, values)
        self.tau[:] = state["held"]
        if "gains" in state:
            for vec, values in zip((self.Kp, self.Ki, self.Kd), state["gains"]):
                vec[:] = map(float, values)
            self._retune()
        self._next, self._fresh = None, bool(state["fresh"])
