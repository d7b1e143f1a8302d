"""DeltaPlant.fmu: the lumped delta robot model (eqs. 13-22) integrated by RK4.

Input tau (N*m) is held constant over each communication step [t, t + h], which
is integrated with ``substeps`` classical RK4 steps (components.plant). Outputs
have no direct feedthrough: they are the state at the end of the last step.

Joint friction (components.friction): tau_f = b omega + fc tanh(omega / omega_s) per joint, the parameters
``friction_viscous[i]`` (b, N*m*s/rad), ``friction_coulomb[i]`` (fc, N*m) and ``friction_smoothing``
(omega_s, rad/s); zero by default, when a step is the frictionless RK4 itself. With friction each RK4 stage
takes it off the torque (components.plant.friction_rk4), and a step takes more RK4 steps than ``substeps``
where the Coulomb term's slope at rest would make it unstable (components.friction.stable_substeps).
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave
from pythonfmu.enums import Fmi2Status

from components.friction import JointFriction, stable_substeps
from components.plant import ScalarModel, friction_rk4
from delta_fmi_support import (BlockReals, check_finite, fail, finish_model_description, register_output,
                               register_parameter, register_robot_parameters, register_vector,
                               robot_parameters, tidy_sys_path)


_OUTPUT_ORDER = [f"{name}[{j}]" for name in ("theta", "omega") for j in (1, 2, 3)] + ["x", "y", "z"]


class DeltaPlant(BlockReals, Fmi2Slave):
    author = "delta-cosim"
    description = "Delta parallel robot, lumped rigid-body model (paper eqs. 13-22), explicit RK4"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        tidy_sys_path()
        self.theta0 = [0.17135, 0.17135, 0.17135]
        self.omega0 = [0.0, 0.0, 0.0]
        register_vector(self, "theta0", Fmi2Causality.parameter, "initial angle of joint", "rad")
        register_vector(self, "omega0", Fmi2Causality.parameter, "initial rate of joint", "rad/s")
        self.substeps = 1
        register_parameter(self, "substeps", "RK4 steps per communication step (integer >= 1)")
        register_robot_parameters(self)
        self.tau = [0.0, 0.0, 0.0]
        register_vector(self, "tau", Fmi2Causality.input, "torque of joint", "N*m")
        self.theta = [0.0, 0.0, 0.0]
        self.omega = [0.0, 0.0, 0.0]
        register_vector(self, "theta", Fmi2Causality.output, "angle of joint", "rad")
        register_vector(self, "omega", Fmi2Causality.output, "rate of joint", "rad/s")
        self.x = self.y = self.z = 0.0
        for axis in "xyz":
            register_output(self, axis, f"platform position {axis} in the base frame", "m")
        self.friction_viscous = [0.0, 0.0, 0.0]
        self.friction_coulomb = [0.0, 0.0, 0.0]
        register_vector(self, "friction_viscous", Fmi2Causality.parameter, "viscous friction of joint",
                        "N*m*s/rad")
        register_vector(self, "friction_coulomb", Fmi2Causality.parameter, "Coulomb friction of joint", "N*m")
        self.friction_smoothing = 0.01
        register_parameter(self, "friction_smoothing", "rate over which the Coulomb friction turns (tanh scale)",
                           "rad/s")
        #: every output's value reference, in order: theta, omega, x, y, z (the row _set_state makes)
        self._outputs = [vr for vr, v in self.vars.items() if v.causality == Fmi2Causality.output]
        assert [self.vars[vr].name for vr in self._outputs] == _OUTPUT_ORDER
        self._model = self._rk4 = self._pose_of = self._friction = None
        self._substeps = {}     # step size (s) -> RK4 steps it takes, with friction
        self._pose = None       # ScalarModel.pose of theta, once initialised
        self._row = None        # the outputs in that order, once initialised
        self._time = 0.0

    def to_xml(self, model_options=None):
        return finish_model_description(super().to_xml(model_options or {}), {})

    def setup_experiment(self, start_time, *args):
        self._time = float(start_time)

    def get_real(self, vrs):
        """In initialisation mode the outputs are calculated from the parameters (FMI 2.0: initial =
        calculated): the initial state theta0, omega0 and the platform position there. Once initialised,
        a read of every output in order (the master's, every step) is the row of the state itself."""
        if vrs == self._outputs and self._row is not None:
            return self._row
        if self._model is None:
            self.theta[:], self.omega[:] = self.theta0, self.omega0
            try:
                self.x, self.y, self.z = ScalarModel(robot_parameters(self)).position(self.theta0)
            except Exception:
                pass            # a pose that cannot be assembled: exit_initialization_mode says so
        return super().get_real(vrs)

    def exit_initialization_mode(self):
        try:
            if not (isinstance(self.substeps, int) and self.substeps >= 1):
                raise ValueError(f"substeps={self.substeps!r} must be an integer >= 1")
            self._model = ScalarModel(robot_parameters(self))
            self._rk4, self._pose_of = self._model.rk4_floats, self._model.pose_floats
            friction = JointFriction(tuple(self.friction_viscous), tuple(self.friction_coulomb),
                                     self.friction_smoothing)
            if friction.active:
                self._friction, self._rk4 = friction, friction_rk4(self._model, friction)
            init = [(f"theta0[{i + 1}]", v) for i, v in enumerate(self.theta0)]
            init += [(f"omega0[{i + 1}]", v) for i, v in enumerate(self.omega0)]
            bad = [f"{n} = {v!r}" for n, v in init if not math.isfinite(v)]
            if bad:
                raise ValueError(f"initial state must be finite: {', '.join(bad)}")
            self._set_state(list(self.theta0), list(self.omega0))
        except Exception as exc:
            fail(self, "could not initialise", exc, self._time)

    def _set_state(self, theta, omega):
        # the pose of theta gives the position outputs, and the next step's first RK4 stage reuses it
        pose = self._model.pose(theta)
        self.x, self.y, self.z = position = pose[-3:]
        self.theta[:] = theta
        self.omega[:] = omega
        self._pose, self._row = pose, [*theta, *omega, *position]

    def do_step(self, current_time, step_size):
        """One step of the state (floats: as set, as computed) through the model's float functions
        (ScalarModel.rk4_floats, pose_floats): what rk4_step and _set_state do, without their conversions."""
        tau0, tau1, tau2 = tau = self.tau
        total = tau0 + tau1 + tau2
        if total - total != 0.0 and not check_finite(self, ("tau[1]", "tau[2]", "tau[3]"), tau, current_time):
            return False        # (a finite sum means every input is finite; check_finite names the one that is not)
        theta, omega, substeps = self.theta, self.omega, self.substeps
        if self._friction is not None:
            try:
                substeps = self._substeps.get(step_size) or self._substeps.setdefault(
                    step_size, stable_substeps(self._friction, self._model.params.I_eq, step_size, substeps))
            except ValueError as exc:
                self.log(f"DeltaPlant '{self.instance_name}': step from t = {current_time:.6g} s refused: {exc}",
                         Fmi2Status.error)
                return False
        try:
            t0, t1, t2, w0, w1, w2 = self._rk4(theta[0], theta[1], theta[2], omega[0], omega[1], omega[2],
                                               tau0, tau1, tau2, step_size / substeps, substeps, self._pose)
            total = t0 + t1 + t2 + w0 + w1 + w2
            if total - total != 0.0 and not all(map(math.isfinite, (t0, t1, t2, w0, w1, w2))):
                raise ValueError(f"the state is not finite: theta = {[t0, t1, t2]} rad, omega = {[w0, w1, w2]} rad/s")
            try:
                pose = self._pose_of(t0, t1, t2)
            except ValueError:
                pose = self._model.pose((t0, t1, t2))       # raises, naming the angles
            self._pose = pose
            x, y, z = pose[15:]             # the platform position
            self.x, self.y, self.z = x, y, z
            theta[0], theta[1], theta[2] = t0, t1, t2
            omega[0], omega[1], omega[2] = w0, w1, w2
            self._row = [t0, t1, t2, w0, w1, w2, x, y, z]
        except (ValueError, ZeroDivisionError, OverflowError) as exc:
            self.log(f"DeltaPlant '{self.instance_name}': integration failed on [{current_time:.6g}, "
                     f"{current_time + step_size:.6g}] s: {exc} (the robot left its workspace)", Fmi2Status.error)
            return False
        self._time = current_time + step_size
        return True

    def _get_fmu_state(self):
        return {"time": self._time, "theta": list(self.theta), "omega": list(self.omega), "tau": list(self.tau)}

    def _set_fmu_state(self, state):
        self._time = state["time"]
        self.tau[:] = state["tau"]
        self._set_state(list(state["theta"]), list(state["omega"]))
