"""VectorEcho.fmu: a vector input u[1], u[2] (1) and y[k] = u[k] + b_k, computed when read (direct feedthrough),
with parameters b1, b2 (1): the element-by-element sums of [[connections]] from = [...], for the wiring tests."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial


class VectorEcho(Fmi2Slave):
    author = "delta-cosim tests"
    description = "y[k] = u[k] + b_k (direct feedthrough)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u, self.b = [0.0, 0.0], [0.0, 0.0]
        for i in (0, 1):
            self.register_variable(Real(f"u[{i + 1}]", causality=Fmi2Causality.input, description=f"input {i + 1}, 1",
                                        getter=lambda i=i: self.u[i], setter=lambda v, i=i: self.u.__setitem__(i, v)))
            self.register_variable(Real(f"b{i + 1}", causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed, description=f"offset {i + 1}, 1",
                                        getter=lambda i=i: self.b[i], setter=lambda v, i=i: self.b.__setitem__(i, v)))
            self.register_variable(Real(f"y[{i + 1}]", causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                                        description=f"u[{i + 1}] + b{i + 1}, 1",
                                        getter=lambda i=i: self.u[i] + self.b[i]))

    def do_step(self, current_time, step_size):
        return True
