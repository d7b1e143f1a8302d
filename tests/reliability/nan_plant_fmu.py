"""NanPlant.fmu: a plant that meets the plant contract, holds still at theta0, and outputs NaN in
theta[2] from t >= nan_after (s). Built by the tests, to check how the master meets a plant gone bad."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial


class NanPlant(Fmi2Slave):
    author = "delta-cosim tests"
    description = "Holds still at theta0; theta[2] becomes NaN at t >= nan_after"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.nan_after = 0.1
        self.register_variable(Real("nan_after", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed, description="time of the NaN, s"))
        self.state = {}
        names = ([(f"theta0[{i}]", "parameter") for i in (1, 2, 3)] + [(f"omega0[{i}]", "parameter") for i in (1, 2, 3)]
                 + [(f"tau[{i}]", "input") for i in (1, 2, 3)] + [(f"theta[{i}]", "output") for i in (1, 2, 3)]
                 + [(f"omega[{i}]", "output") for i in (1, 2, 3)] + [(n, "output") for n in ("x", "y", "z")])
        for name, causality in names:
            self.state[name] = 0.17135 if name.startswith("theta0") else (-0.45 if name == "z" else 0.0)
            kwargs = dict(causality=getattr(Fmi2Causality, causality), description=f"{name}, SI",
                          getter=lambda n=name: self.state[n])
            if causality != "output":
                kwargs["setter"] = lambda v, n=name: self.state.__setitem__(n, v)
            if causality == "parameter":
                kwargs["variability"] = Fmi2Variability.fixed
            elif causality == "output":
                kwargs["initial"] = Fmi2Initial.calculated
            self.register_variable(Real(name, **kwargs), nested=False)

    def exit_initialization_mode(self):
        for i in (1, 2, 3):
            self.state[f"theta[{i}]"] = self.state[f"theta0[{i}]"]

    def do_step(self, current_time, step_size):
        if current_time + step_size >= self.nan_after - 1e-12:
            self.state["theta[2]"] = float("nan")
        return True
