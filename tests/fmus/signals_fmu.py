"""Signals.fmu: outputs of every FMI 2.0 type that follow their inputs, and a request to end the run.

Inputs x (Real), n (Integer), flag (Boolean), label (String); outputs copy them as they were set
(``x_out`` etc., direct feedthrough), ``count`` counts the steps, and ``A[1,2]`` (a structured name
with a comma) is x times 2. With ``stop_at`` > 0, the doStep that would pass that time (s) is
discarded without an error: pythonfmu then reports fmi2Terminated, a request to end the simulation.
"""
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial


class Signals(Fmi2Slave):
    author = "delta-cosim tests"
    description = "typed pass-through and a terminate request"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x, self.n, self.flag, self.label, self.count, self.stop_at = 0.0, 0, False, "", 0, 0.0
        for name, cls in (("x", Real), ("n", Integer), ("flag", Boolean), ("label", String)):
            kw = {} if cls is Real else {"variability": Fmi2Variability.discrete}
            self.register_variable(cls(name, causality=Fmi2Causality.input, description=f"input {name}",
                                       getter=lambda n=name: getattr(self, n),
                                       setter=lambda v, n=name: setattr(self, n, v), **kw))
            self.register_variable(cls(f"{name}_out", causality=Fmi2Causality.output, description=f"{name} as set",
                                       initial=Fmi2Initial.calculated, getter=lambda n=name: getattr(self, n), **kw))
        self.register_variable(Integer("count", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.calculated, description="steps taken",
                                       getter=lambda: self.count))
        self.register_variable(Real("A[1,2]", causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                                    description="2 x", getter=lambda: 2.0 * self.x))
        self.register_variable(Real("stop_at", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                    description="end the run at this time, s (0: never)",
                                    getter=lambda: self.stop_at, setter=lambda v: setattr(self, "stop_at", v)))

    def do_step(self, current_time, step_size):
        if self.stop_at > 0 and current_time + step_size > self.stop_at + 1e-12:
            return False            # no error logged: a request to terminate
        self.count += 1
        return True
