"""DeltaMultibody.fmu: the delta robot as a MuJoCo multibody model, exported the way a vendor would.

The stand-in for a vendor's multibody plant (the paper's Adams model): it speaks
its own language, not our plant's. Angles in deg, lengths in mm, torques in N.mm,
declared in <UnitDefinitions> with their factor to SI, and its own names:

- inputs ``motor_torque_1..3`` (N.mm), held over each communication step;
- outputs ``Joint_1.phi .. Joint_3.phi`` (deg, positive when an arm swings down),
  ``Joint_1.phi_dot ..`` (deg/s), ``tcp_x``, ``tcp_y``, ``tcp_z`` (mm, platform
  centre in the base frame), ``closure_error`` (mm, largest closure-constraint
  violation) and ``mechanical_energy`` (J); no direct feedthrough;
- parameters ``Joint_1.phi_start .. Joint_3.phi_start`` (deg) and
  ``Joint_1.phi_dot_start ..`` (deg/s, default 0: at rest), the initial state, chains
  assembled, and ``payload_mass`` (kg); the geometry and the other masses are the
  paper's Table 1, built in;
- joint friction, tau_f = b omega + fc tanh(omega / omega_s) per motor joint (components.friction):
  ``Joint_1.friction_viscous ..`` (b, N.mm.s/deg), ``Joint_1.friction_coulomb ..`` (fc, N.mm) and
  ``friction_smoothing`` (omega_s, deg/s, default 0.573 deg/s = 0.01 rad/s), zero by default. The viscous
  part is MuJoCo's joint damping (in every RK4 stage); the Coulomb part an applied torque (qfrc_applied) from
  the joint rates at the start of each 0.1 ms internal step.

The internal step is fixed (0.1 ms, RK4) and so is the communication step: 1 ms
(DefaultExperiment stepSize; canHandleVariableCommunicationStepSize=false); any
other doStep size is refused with fmi2Error. No FMU state (build it with
canGetAndSetFMUstate=false, canSerializeFMUstate=false,
canHandleVariableCommunicationStepSize=false; to_xml also writes them).
The model has no joint limits and no collisions: driven hard, the arms swing
through anything, as in a multibody tool without contacts. A step fails
(fmi2Error) on a non-finite torque, a MuJoCo warning (e.g. a bad acceleration,
after which MuJoCo would reset) or a closure violation above 1 mm.
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from components.friction import JointFriction, stable_substeps
from components.mjcf import MultibodyOptions
from components.kinematics import forward_kinematics, inverse_kinematics
from components.parameters import RobotParameters
from components.stepping import same_step
from delta_fmi_support import check_finite, fail, finish_model_description, tidy_sys_path
from delta_multibody_model import DeltaMultibodyModel

COMMUNICATION_STEP = 1e-3   #: s, the only doStep size accepted
MAX_CLOSURE_ERROR = 1e-3    #: m; a larger closure violation means the solution broke down (typically 1e-10 m)
_DEG = math.pi / 180.0
_TORQUE_NAMES = ("motor_torque_1", "motor_torque_2", "motor_torque_3")

#: unit name -> (SI base-unit exponents, factor to SI); value in SI = factor * value
UNITS = {
    "deg": ({"rad": 1}, _DEG),
    "deg/s": ({"rad": 1, "s": -1}, _DEG),
    "mm": ({"m": 1}, 1e-3),
    "N.mm": ({"kg": 1, "m": 2, "s": -2}, 1e-3),
    "kg": ({"kg": 1}, 1.0),
    "J": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "N.mm.s/deg": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, 1e-3 / _DEG),
}
#: declared type -> (quantity, unit)
TYPES = {
    "JointAngle": ("Angle", "deg"),
    "JointAngularVelocity": ("AngularVelocity", "deg/s"),
    "Position": ("Length", "mm"),
    "MotorTorque": ("Torque", "N.mm"),
    "Mass": ("Mass", "kg"),
    "Energy": ("Energy", "J"),
    "JointDamping": ("RotationalDampingConstant", "N.mm.s/deg"),
}


class DeltaMultibody(Fmi2Slave):
    author = "delta-cosim"
    description = ("Delta parallel robot, multibody model (MuJoCo): parallelogram forearms of uniform rods, "
                   "closed chains as connect constraints; deg, mm, N.mm")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=COMMUNICATION_STEP)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        tidy_sys_path()
        self._units = {}                      # variable name -> declared type
        start = inverse_kinematics(RobotParameters(), [0.0, 0.0, -0.45])
        self.phi_start = [float(v) / _DEG for v in start]
        self.phi_dot_start = [0.0, 0.0, 0.0]
        self.payload_mass = 0.0
        self.friction_viscous = [0.0, 0.0, 0.0]     # N.mm.s/deg
        self.friction_coulomb = [0.0, 0.0, 0.0]     # N.mm
        self.friction_smoothing = [0.01 / _DEG]     # deg/s
        self.motor_torque = [0.0, 0.0, 0.0]
        self.phi = list(self.phi_start)
        self.phi_dot = [0.0, 0.0, 0.0]
        self.tcp = [0.0, 0.0, -450.0]
        self.closure_error = 0.0
        self.mechanical_energy = 0.0
        for i in range(3):
            self._parameter(f"Joint_{i + 1}.phi_start", self.phi_start, i, "JointAngle",
                            f"initial angle of joint {i + 1}")
        for i in range(3):
            self._parameter(f"Joint_{i + 1}.phi_dot_start", self.phi_dot_start, i, "JointAngularVelocity",
                            f"initial angular velocity of joint {i + 1}")
        self._register(Real("payload_mass", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                            description="payload carried by the platform",
                            getter=lambda: self.payload_mass, setter=self._set_payload), "Mass")
        for i in range(3):
            self._parameter(f"Joint_{i + 1}.friction_viscous", self.friction_viscous, i, "JointDamping",
                            f"viscous friction of joint {i + 1}")
        for i in range(3):
            self._parameter(f"Joint_{i + 1}.friction_coulomb", self.friction_coulomb, i, "MotorTorque",
                            f"Coulomb friction of joint {i + 1}")
        self._parameter("friction_smoothing", self.friction_smoothing, 0, "JointAngularVelocity",
                        "rate over which the Coulomb friction turns (tanh scale)")
        for i in range(3):
            self._register(Real(f"motor_torque_{i + 1}", causality=Fmi2Causality.input,
                                description=f"motor torque of joint {i + 1}, held over the step",
                                getter=lambda i=i: self.motor_torque[i],
                                setter=lambda v, i=i: self.motor_torque.__setitem__(i, v)), "MotorTorque")
        for i in range(3):
            self._output(f"Joint_{i + 1}.phi", lambda i=i: self.phi[i], "JointAngle",
                         f"angle of joint {i + 1}, positive when the arm swings down")
        for i in range(3):
            self._output(f"Joint_{i + 1}.phi_dot", lambda i=i: self.phi_dot[i], "JointAngularVelocity",
                         f"angular velocity of joint {i + 1}")
        for i, axis in enumerate("xyz"):
            self._output(f"tcp_{axis}", lambda i=i: self.tcp[i], "Position",
                         f"platform centre {axis} in the base frame (Z up)")
        self._output("closure_error", lambda: self.closure_error, "Position",
                     "largest distance between a rod tip and its platform pivot")
        self._output("mechanical_energy", lambda: self.mechanical_energy, "Energy",
                     "kinetic plus gravitational potential energy")
        self._model = None
        self._t0 = 0.0

    # -- registration with units -------------------------------------------------------------------
    def _register(self, var, declared_type):
        self.register_variable(var, nested=False)
        self._units[var.name] = declared_type

    def _parameter(self, name, values, i, declared_type, what):
        def setter(v):
            values[i] = v
        self._register(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                            description=what, getter=lambda: values[i], setter=setter), declared_type)

    def _set_payload(self, v):
        self.payload_mass = v

    def _output(self, name, getter, declared_type, what):
        self._register(Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                            description=what, getter=getter), declared_type)

    def to_xml(self, model_options=None):
        root = finish_model_description(super().to_xml(model_options or {}), {})
        cosim = root.find("CoSimulation")
        for option, value in (("canHandleVariableCommunicationStepSize", "false"),
                              ("canGetAndSetFMUstate", "false"), ("canSerializeFMUstate", "false")):
            cosim.set(option, value)
        at = list(root).index(cosim) + 1
        units = root.makeelement("UnitDefinitions", {})
        for name, (exponents, factor) in UNITS.items():
            unit = units.makeelement("Unit", {"name": name})
            base = {k: str(v) for k, v in exponents.items()}
            base.update(factor=repr(factor), offset="0")
            unit.append(unit.makeelement("BaseUnit", base))
            units.append(unit)
        types = root.makeelement("TypeDefinitions", {})
        for name, (quantity, unit) in TYPES.items():
            simple = types.makeelement("SimpleType", {"name": name})
            simple.append(simple.makeelement("Real", {"quantity": quantity, "unit": unit}))
            types.append(simple)
        root.insert(at, units)
        root.insert(at + 1, types)
        for variable in root.find("ModelVariables"):
            declared = self._units.get(variable.get("name"))
            if declared is not None:
                real = variable.find("Real")
                real.set("declaredType", declared)
                real.set("unit", TYPES[declared][1])
        return root

    # -- lifecycle ---------------------------------------------------------------------------------
    def setup_experiment(self, start_time, *args):
        self._t0 = float(start_time)

    def get_real(self, vrs):
        """In initialisation mode the outputs are calculated from the parameters (FMI 2.0: initial =
        calculated): the initial angles and rates, and the platform position there (our FK)."""
        if self._model is None:
            self.phi[:], self.phi_dot[:] = self.phi_start, self.phi_dot_start
            try:
                self.tcp[:] = [float(v) * 1e3 for v in forward_kinematics(RobotParameters(),
                                                                          [v * _DEG for v in self.phi_start])]
            except Exception:
                pass            # a pose that cannot be assembled: exit_initialization_mode says so
        return super().get_real(vrs)

    def exit_initialization_mode(self):
        try:
            bad = [f"{n} = {v!r}" for n, v in [(f"Joint_{i + 1}.phi_start", x) for i, x in enumerate(self.phi_start)]
                   + [(f"Joint_{i + 1}.phi_dot_start", x) for i, x in enumerate(self.phi_dot_start)]
                   + [("payload_mass", self.payload_mass)] if not math.isfinite(v)]
            if bad:
                raise ValueError(f"parameters must be finite: {', '.join(bad)}")
            params = RobotParameters(payload=float(self.payload_mass))
            # N.mm.s/deg and N.mm to N*m*s/rad and N*m, deg/s to rad/s
            try:
                friction = JointFriction(tuple(v * 1e-3 / _DEG for v in self.friction_viscous),
                                         tuple(v * 1e-3 for v in self.friction_coulomb),
                                         self.friction_smoothing[0] * _DEG)
            except ValueError as exc:
                raise ValueError(f"Joint_i.friction_viscous (N.mm.s/deg) = {self.friction_viscous}, "
                                 f"Joint_i.friction_coulomb (N.mm) = {self.friction_coulomb}, friction_smoothing "
                                 f"(deg/s) = {self.friction_smoothing[0]!r}: in SI, {exc}") from None
            if stable_substeps(friction, params.I_eq, MultibodyOptions().timestep) > 1:
                raise ValueError(f"friction too stiff for the internal step of {MultibodyOptions().timestep!r} s: "
                                 f"friction_viscous + friction_coulomb / friction_smoothing = {friction.slope():.6g} "
                                 f"N*m*s/rad at rest (in SI) takes |h lambda| past 2")
            self._model = DeltaMultibodyModel(params, friction=friction)
            self._model.assemble([v * _DEG for v in self.phi_start], [v * _DEG for v in self.phi_dot_start])
            self._read(list(self._model.theta), list(self._model.omega), self._model.closure_error)
        except Exception as exc:
            fail(self, "could not initialise", exc, self._t0)

    def _read(self, theta, omega, closure):
        """Publish the model's state: ``theta`` (rad), ``omega`` (rad/s), ``closure`` (m) as read from it."""
        model = self._model
        self.phi[:] = [float(v) / _DEG for v in theta]
        self.phi_dot[:] = [float(v) / _DEG for v in omega]
        self.tcp[:] = [float(v) * 1e3 for v in model.platform_position]
        self.closure_error = closure * 1e3
        self.mechanical_energy = model.total_energy

    def do_step(self, current_time, step_size):
        if not same_step(step_size, COMMUNICATION_STEP):
            self.log(f"DeltaMultibody '{self.instance_name}': doStep of {step_size!r} s at t = {current_time:.6g} s; "
                     f"this FMU has a fixed communication step of {COMMUNICATION_STEP!r} s", Fmi2Status.error)
            return False
        if not check_finite(self, _TORQUE_NAMES, self.motor_torque, current_time):
            return False
        model = self._model
        model.step([v * 1e-3 for v in self.motor_torque], COMMUNICATION_STEP)
        theta, omega, closure = list(model.theta), list(model.omega), model.closure_error
        warnings = model.warnings()
        if warnings or not all(math.isfinite(v) for v in theta + omega) or closure > MAX_CLOSURE_ERROR:
            self.log(f"DeltaMultibody '{self.instance_name}': the multibody solution broke down on "
                     f"[{current_time:.6g}, {current_time + step_size:.6g}] s: closure error "
                     f"{closure:.3g} m, MuJoCo warnings {warnings or 'none'}", Fmi2Status.error)
            return False
        self._read(theta, omega, closure)
        return True
