"""DeltaPlantElastic.fmu: the delta robot with elastic joints, a two-mass drive per joint (components.elastic).

It meets the plant contract: torque in at the motor (``tau[1..3]``, N*m), the arms' ``theta``/``omega`` out
(rad, rad/s), the platform ``x``, ``y``, ``z`` (m); and more outputs: ``theta_motor[1..3]`` (rad, what a motor
encoder reads), ``omega_motor[1..3]`` (rad/s) and ``energy`` (J, kinetic + potential + spring). Parameters: the
contract's ``theta0``/``omega0`` (the arms' start), ``substeps`` (the least RK4 steps a step takes), the robot
parameters, ``joint_stiffness[i]`` (N*m/rad), ``joint_damping[i]`` (N*m*s/rad), ``motor_inertia[i]``
(kg*m^2), and the motors' friction (components.friction, as DeltaPlant's). The motors start at static
equilibrium, twisted by holding torque / k, at the arms' rates, so a run starts still.

Each step takes as many RK4 steps as the stiffness and the inertias need (components.elastic.ElasticModel.
substeps, any stiffness up to 1e7 N*m/rad), at least ``substeps``: the calculated parameter ``substeps_used``
says how many (for a 0.5 ms step after initialisation, then for the first step's size). Tau is held over each step; no output depends directly on it.
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from components.elastic import ElasticDrive, ElasticModel
from components.friction import JointFriction
from delta_fmi_support import (check_finite, fail, finish_model_description, register_output, register_parameter,
                               register_robot_parameters, register_vector, robot_parameters, tidy_sys_path)


DEFAULT_STEP = 5e-4
"""s: the step ``substeps_used`` is calculated for at initialisation (the paper's); the first step sets it."""


class DeltaPlantElastic(Fmi2Slave):
    author = "delta-cosim"
    description = "Delta parallel robot with elastic joints: a two-mass drive per joint, the lumped arms, RK4"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        tidy_sys_path()
        self.theta0 = [0.17135, 0.17135, 0.17135]
        self.omega0 = [0.0, 0.0, 0.0]
        register_vector(self, "theta0", Fmi2Causality.parameter, "initial angle of joint (arm side)", "rad")
        register_vector(self, "omega0", Fmi2Causality.parameter, "initial rate of joint (arm side)", "rad/s")
        self.substeps = 1
        register_parameter(self, "substeps", "least RK4 steps per communication step (integer >= 1)")
        register_robot_parameters(self)
        drive = ElasticDrive()
        self.joint_stiffness = list(drive.joint_stiffness)
        self.joint_damping = list(drive.joint_damping)
        self.motor_inertia = list(drive.motor_inertia)
        register_vector(self, "joint_stiffness", Fmi2Causality.parameter, "stiffness of the drive of joint",
                        "N*m/rad")
        register_vector(self, "joint_damping", Fmi2Causality.parameter, "damping of the drive of joint",
                        "N*m*s/rad")
        register_vector(self, "motor_inertia", Fmi2Causality.parameter,
                        "motor rotor and gear inertia, reflected to the arm, of joint", "kg*m^2")
        self.friction_viscous = [0.0, 0.0, 0.0]
        self.friction_coulomb = [0.0, 0.0, 0.0]
        register_vector(self, "friction_viscous", Fmi2Causality.parameter, "viscous friction of motor",
                        "N*m*s/rad")
        register_vector(self, "friction_coulomb", Fmi2Causality.parameter, "Coulomb friction of motor", "N*m")
        self.friction_smoothing = 0.01
        register_parameter(self, "friction_smoothing", "rate over which the Coulomb friction turns (tanh scale)",
                           "rad/s")
        self.substeps_used = 0
        self.register_variable(Integer("substeps_used", causality=Fmi2Causality.calculatedParameter,
                                       variability=Fmi2Variability.fixed, initial=Fmi2Initial.calculated,
                                       description="RK4 steps the first communication step took"))
        self.tau = [0.0, 0.0, 0.0]
        register_vector(self, "tau", Fmi2Causality.input, "motor torque of joint", "N*m")
        self.theta, self.omega = [0.0] * 3, [0.0] * 3
        self.theta_motor, self.omega_motor = [0.0] * 3, [0.0] * 3
        register_vector(self, "theta", Fmi2Causality.output, "angle of joint (arm side)", "rad")
        register_vector(self, "omega", Fmi2Causality.output, "rate of joint (arm side)", "rad/s")
        self.x = self.y = self.z = 0.0
        for axis in "xyz":
            register_output(self, axis, f"platform position {axis} in the base frame", "m")
        register_vector(self, "theta_motor", Fmi2Causality.output, "motor angle of joint (reflected to the arm)",
                        "rad")
        register_vector(self, "omega_motor", Fmi2Causality.output, "motor rate of joint (reflected to the arm)",
                        "rad/s")
        self.energy = 0.0
        register_output(self, "energy", "mechanical energy: kinetic + potential + spring", "J")
        self._model, self._state, self._steps, self._time, self._time_first = None, None, {}, 0.0, True

    def to_xml(self, model_options=None):
        return finish_model_description(super().to_xml(model_options or {}), {})

    def setup_experiment(self, start_time, *args):
        self._time = float(start_time)

    def exit_initialization_mode(self):
        try:
            if not (isinstance(self.substeps, int) and self.substeps >= 1):
                raise ValueError(f"substeps={self.substeps!r} must be an integer >= 1")
            bad = [f"{n}[{i + 1}] = {v!r}" for n in ("theta0", "omega0") for i, v in enumerate(getattr(self, n))
                   if not math.isfinite(v)]
            if bad:
                raise ValueError(f"initial state must be finite: {', '.join(bad)}")
            params = robot_parameters(self)
            drive = ElasticDrive(tuple(self.joint_stiffness), tuple(self.joint_damping), tuple(self.motor_inertia))
            friction = JointFriction(tuple(self.friction_viscous), tuple(self.friction_coulomb),
                                     self.friction_smoothing)
            self._model = ElasticModel(params, drive, friction)
            self.substeps_used = self._model.substeps(DEFAULT_STEP, self.substeps)   # until the first step says
            motors = self._model.equilibrium(self.theta0)
            self._publish([*map(float, self.theta0), *map(float, self.omega0), *motors, *map(float, self.omega0)])
        except Exception as exc:
            fail(self, "could not initialise", exc, self._time)

    def _publish(self, state):
        self._state = state
        self.x, self.y, self.z = self._model.pose(state[0], state[1], state[2])[15:]
        self.theta[:], self.omega[:] = state[0:3], state[3:6]
        self.theta_motor[:], self.omega_motor[:] = state[6:9], state[9:12]
        self.energy = self._model.energy(state)

    def do_step(self, current_time, step_size):
        if not check_finite(self, ("tau[1]", "tau[2]", "tau[3]"), self.tau, current_time):
            return False
        try:
            steps = self._steps.get(step_size) or self._steps.setdefault(
                step_size, self._model.substeps(step_size, self.substeps))
            if self._time_first:
                self.substeps_used, self._time_first = steps, False
            state = self._model.rk4(self._state, [float(v) for v in self.tau], step_size, steps)
            if not all(map(math.isfinite, state)):
                raise ValueError(f"the state is not finite: {state}")
            self._publish(state)
        except (ValueError, ZeroDivisionError, OverflowError) as exc:
            self.log(f"DeltaPlantElastic '{self.instance_name}': step on [{current_time:.6g}, "
                     f"{current_time + step_size:.6g}] s failed: {exc}", Fmi2Status.error)
            return False
        self._time = current_time + step_size
        return True
