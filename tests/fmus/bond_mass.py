"""BondMass.fmu: a mass m (kg) pushed by a force F (N, input), giving its velocity v (m/s) and position x (m):
m dv/dt = F, dx/dt = v, stepped semi-implicitly (v first). One side of a power bond (F v, W) for the ecco tests,
as the chassis of a quarter car."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial


class BondMass(Fmi2Slave):
    author = "delta-cosim tests"
    description = "m dv/dt = F: a mass on a power bond (force in, velocity out)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m, self.v0, self.F, self.v, self.x = 1.0, 1.0, 0.0, 1.0, 0.0
        self.register_variable(Real("F", causality=Fmi2Causality.input, description="force on the mass, N",
                                    getter=lambda: self.F, setter=lambda value: setattr(self, "F", value)))
        for name, unit in (("m", "kg"), ("v0", "m/s")):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        description=f"{name}, {unit}", getter=lambda n=name: getattr(self, n),
                                        setter=lambda value, n=name: setattr(self, n, value)))
        for name, unit in (("v", "velocity, m/s"), ("x", "position, m")):
            self.register_variable(Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                                        description=unit, getter=lambda n=name: getattr(self, n)))

    def exit_initialization_mode(self):
        self.v = self.v0

    def do_step(self, current_time, step_size):
        self.v += self.F / self.m * step_size
        self.x += self.v * step_size
        return True
