"""BondSpring.fmu: a spring k (N/m) and damper c (N s/m) moved at a velocity v (m/s, input), giving the force F
(N) it pushes back with and its stretch x (m): dx/dt = v, F = -(k x + c v). The other side of a power bond (v F,
W) for the ecco tests, as the wheel's suspension of a quarter car."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial


class BondSpring(Fmi2Slave):
    author = "delta-cosim tests"
    description = "F = -(k x + c v): a spring-damper on a power bond (velocity in, force out)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k, self.c, self.v, self.x = 100.0, 2.0, 0.0, 0.0
        self.register_variable(Real("v", causality=Fmi2Causality.input, description="velocity of the end, m/s",
                                    getter=lambda: self.v, setter=lambda value: setattr(self, "v", value)))
        for name, unit in (("k", "N/m"), ("c", "N*s/m")):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        description=f"{name}, {unit}", getter=lambda n=name: getattr(self, n),
                                        setter=lambda value, n=name: setattr(self, n, value)))
        self.register_variable(Real("F", causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                                    description="force it pushes back with, N", getter=lambda: self.force))
        self.register_variable(Real("x", causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                                    description="stretch, m", getter=lambda: self.x))

    @property
    def force(self) -> float:
        return -(self.k * self.x + self.c * self.v)

    def do_step(self, current_time, step_size):
        self.x += self.v * step_size
        return True
