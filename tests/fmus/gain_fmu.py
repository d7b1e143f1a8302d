"""GainOffset.fmu: y = k * u + b, computed when y is read (direct feedthrough), for the algebraic-loop tests.

pythonfmu writes no ``dependencies`` for y, so by FMI 2.0 (2.2.8) y depends on u: two of these wired
in a ring are an algebraic loop.
"""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial


class GainOffset(Fmi2Slave):
    author = "delta-cosim tests"
    description = "y = k * u + b (direct feedthrough)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u, self.k, self.b = 0.0, 1.0, 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="input, 1",
                                    getter=lambda: self.u, setter=lambda v: setattr(self, "u", v)))
        for name in ("k", "b"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        description=f"{name}, 1", getter=lambda n=name: getattr(self, n),
                                        setter=lambda v, n=name: setattr(self, n, v)))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                                    description="k * u + b, 1", getter=lambda: self.k * self.u + self.b))

    def do_step(self, current_time, step_size):
        return True
