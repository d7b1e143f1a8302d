"""The variables of the native plant FMUs, declared once: the table that writes both modelDescription.xml
files (:mod:`fmus.native.model_description`) and the C header (:mod:`fmus.native.c_header`), so that
the two cannot disagree.

Units (each variable names its own): angles in rad, rates in rad/s, angular accelerations in rad/s^2,
torques in N*m, lengths in m, accelerations (gravity) in m/s^2, masses in kg, inertias in kg*m^2, time in s.
The start values of the robot parameters are the defaults of :class:`components.parameters.RobotParameters`
(paper Table 1).
"""
from __future__ import annotations

from dataclasses import dataclass, fields

from components.parameters import ROBOT_PARAMETER_DOCS, RobotParameters

#: FMU model name -> (FMI version, C wrapper source in fmus/native/)
FMUS = {"DeltaPlantNative": (2, "fmi2_plant.c"), "DeltaPlantNative3": (3, "fmi3_plant.c")}

THETA0 = 0.17135  #: default initial joint angle, rad (DeltaPlant's)


@dataclass(frozen=True)
class Variable:
    """One scalar variable of both FMUs; ``unit`` is also the suffix of its description."""

    name: str
    vr: int
    causality: str            # parameter, input, output, local, independent
    description: str
    unit: str | None = None
    start: float | int | str | None = None
    type: str = "Real"        # Real (FMI 3: Float64), Integer (FMI 3: Int32) or String
    derivative_of: str | None = None
    fmi3: bool = True         # declared in the FMI 3.0 build too

    @property
    def c_name(self) -> str:
        """The C identifier of the value reference: theta0[1] -> DP_VR_theta0_1, der(theta[1]) -> DP_VR_der_theta_1."""
        s = self.name.replace("der(", "der_").replace("[", "_").replace("]", "").replace(")", "")
        return f"DP_VR_{s}"

    @property
    def full_description(self) -> str:
        """The description with the unit appended: "angle of joint 1, rad"."""
        return f"{self.description}, {self.unit}" if self.unit else self.description


def number(value) -> str:
    """The text of a start value as both the XML and the C header write it: a string as it is, an int in
    decimal, a float as ``repr`` (shortest round-tripping form, so the C double is the Python one)."""
    if isinstance(value, str):
        return value
    return str(value) if isinstance(value, int) else repr(float(value))


def variables() -> list[Variable]:
    """Every variable, in value-reference order (the order of pythonfmu's DeltaPlant, then the derivatives)."""
    out: list[Variable] = []

    def add(name, causality, description, unit=None, start=None, **kw):
        out.append(Variable(name, len(out), causality, description, unit, start, **kw))

    def vector(name, causality, what, unit, start=None):
        for i in (1, 2, 3):
            add(f"{name}[{i}]", causality, f"{what} {i}", unit, start)

    vector("theta0", "parameter", "initial angle of joint", "rad", THETA0)
    vector("omega0", "parameter", "initial rate of joint", "rad/s", 0.0)
    add("substeps", "parameter", "RK4 steps per communication step (integer >= 1)", start=1, type="Integer")
    _robot_parameters(add)
    vector("tau", "input", "torque of joint", "N*m", 0.0)
    vector("theta", "output", "angle of joint", "rad")
    vector("omega", "output", "rate of joint", "rad/s")
    for axis in "xyz":
        add(axis, "output", f"platform position {axis} in the base frame", "m")
    for i in (1, 2, 3):
        add(f"der(theta[{i}])", "local", f"rate of joint {i} (derivative of theta[{i}])", "rad/s",
            derivative_of=f"theta[{i}]", fmi3=False)
    for i in (1, 2, 3):
        add(f"der(omega[{i}])", "local", f"acceleration of joint {i} (derivative of omega[{i}])", "rad/s^2",
            derivative_of=f"omega[{i}]", fmi3=False)
    add("time", "independent", "simulation time", "s", fmi3=True)
    vector("friction_viscous", "parameter", "viscous friction of joint", "N*m*s/rad", 0.0)
    vector("friction_coulomb", "parameter", "Coulomb friction of joint", "N*m", 0.0)
    add("friction_smoothing", "parameter", "rate over which the Coulomb friction turns (tanh scale)", "rad/s", 0.01)
    return out


def _robot_parameters(add) -> None:
    """One parameter per field of RobotParameters, in field order, its default as start value (a str field
    is a String variable, every other a Real)."""
    defaults = RobotParameters()
    for f in fields(RobotParameters):
        what, unit = ROBOT_PARAMETER_DOCS[f.name]
        unit = unit or None
        value = getattr(defaults, f.name)
        if isinstance(value, str):
            add(f.name, "parameter", what, unit, value, type="String")
        else:
            add(f.name, "parameter", what, unit, float(value))
