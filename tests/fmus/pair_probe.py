"""PairProbe.fmu: two inputs u1, u2 (1) seen as outputs y1 = u1 and y2 = u2, held from the last step (no direct
feedthrough): what an OSP VectorSum of dimension 2 feeds, for the function tests."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real
from pythonfmu.enums import Fmi2Initial


class PairProbe(Fmi2Slave):
    author = "delta-cosim tests"
    description = "y1, y2 = u1, u2 at the last step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u, self.y = [0.0, 0.0], [0.0, 0.0]
        for i in (0, 1):
            self.register_variable(Real(f"u{i + 1}", causality=Fmi2Causality.input, description=f"input {i + 1}, 1",
                                        getter=lambda i=i: self.u[i], setter=lambda value, i=i: self.u.__setitem__(i, value)))
            self.register_variable(Real(f"y{i + 1}", causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                                        description=f"u{i + 1} at the last step, 1", getter=lambda i=i: self.y[i]))

    def do_step(self, current_time, step_size):
        self.y = list(self.u)
        return True
