"""The multibody delta robot simulated by MuJoCo: the stand-in for a vendor's plant.

:class:`DeltaMultibodyModel` compiles the MJCF of :func:`components.mjcf.delta_mjcf`
(bodies, joints, closure constraints and solver settings are described there),
assembles the closed chains at given joint angles, steps with the motor torques
held over a communication step, and reads the state back in SI units: theta (rad),
omega (rad/s), platform position (m), closure violation (m), energy (J).
Frames as in paper-notes.md (Z up, platform below the base, theta positive down).

This module imports mujoco, so it lives in fmus/ (components/ stays numpy/scipy);
it travels inside DeltaMultibody.fmu next to its slave script.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np

from components.friction import JointFriction
from components.kinematics import U, elbows, forward_kinematics
from components.mjcf import RODS, MultibodyOptions, delta_mjcf
from components.parameters import RobotParameters


def _arm_frame(alpha: float, theta: float) -> np.ndarray:
    """Rotation of upper arm i's body: Rz(alpha_i) Ry(theta_i) (local x along the arm)."""
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    rz = np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])
    return rz @ ry


class DeltaMultibodyModel:
    """A MuJoCo multibody delta robot for ``params`` with ``options`` (SI units throughout).

    ``friction`` (components.friction.JointFriction, SI) acts on the three motor joints.

    Call :meth:`assemble` to place it at joint angles theta (rad) and rates omega
    (rad/s), then :meth:`step` with the motor torques (N*m). ``params.passive_link_split``
    plays no role: the rods are real bodies here.
    """

    def __init__(self, params: RobotParameters = RobotParameters(), options: MultibodyOptions = MultibodyOptions(),
                 friction: JointFriction = JointFriction()):
        self.params, self.options, self.friction = params, options, friction
        self.xml = delta_mjcf(params, options)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)   # for analyses that must not disturb the simulation
        m = self.model
        self._shoulder_q = [int(m.joint(f"shoulder_{i}").qposadr[0]) for i in (1, 2, 3)]
        self._shoulder_v = [int(m.joint(f"shoulder_{i}").dofadr[0]) for i in (1, 2, 3)]
        self._rod_q = {f"{i}{s}": (int(m.joint(f"swing_{i}{s}").qposadr[0]), int(m.joint(f"tilt_{i}{s}").qposadr[0]))
                       for i in (1, 2, 3) for s, _ in RODS}
        self._platform_q = int(m.joint("platform").qposadr[0])
        self._platform_v = int(m.joint("platform").dofadr[0])
        self._closures = [(int(m.site(f"rod_end_{i}{s}").id), int(m.site(f"pivot_{i}{s}").id))
                          for i in (1, 2, 3) for s, _ in RODS]
        passive = np.ones(m.nv, dtype=bool)
        passive[self._shoulder_v] = False
        self._passive_v = np.flatnonzero(passive)
        self._alpha = [math.atan2(U[i, 1], U[i, 0]) for i in range(3)]
        # friction: the viscous part as the motor joints' damping (MuJoCo applies it in every integration
        # stage), the Coulomb part by step(), from the rates at the start of each timestep
        self.model.dof_damping[self._shoulder_v] = friction.viscous
        self._coulomb = np.asarray(friction.coulomb, float) if any(friction.coulomb) else None
        self.assembled = False

    # -- assembly ----------------------------------------------------------------------------------
    def assemble(self, theta, omega=(0.0, 0.0, 0.0)) -> None:
        """Reset to time 0 at rest-or-moving state theta (rad), omega (rad/s), chains closed.

        Raises components.kinematics.WorkspaceError when the chains cannot close.
        """
        self._assemble_into(self.data, theta, omega)
        self.assembled = True

    def _assemble_into(self, d, theta, omega=(0.0, 0.0, 0.0)) -> None:
        """Positions: the platform at FK(theta) (components.kinematics), each rod's universal
        joint pointing it from its elbow pivot B_i + s w_i to its platform pivot C_i + s w_i.
        Rates: the passive ones solve J_passive qdot_passive = -J_shoulder omega, J the closures'
        Jacobian, so the velocities satisfy the constraints too."""
        params, m = self.params, self.model
        theta = np.asarray(theta, dtype=float)
        p = forward_kinematics(params, theta)
        b = p + params.r * U - elbows(params, theta)          # rows b_i = C_i - B_i, |b_i| = lb
        mujoco.mj_resetData(m, d)
        qpos = d.qpos
        for i in range(3):
            qpos[self._shoulder_q[i]] = theta[i]
            # the rod lies along its local -z; in the arm's frame it points along
            # Ry(swing) Rx(tilt) (0, 0, -1) = (-cos tilt sin swing, sin tilt, -cos tilt cos swing)
            n = _arm_frame(self._alpha[i], theta[i]).T @ (b[i] / params.lb)
            swing, tilt = math.atan2(-n[0], -n[2]), math.asin(max(-1.0, min(1.0, float(n[1]))))
            for s, _ in RODS:
                qs, qt = self._rod_q[f"{i + 1}{s}"]
                qpos[qs], qpos[qt] = swing, tilt
        k = self._platform_q
        qpos[k:k + 3] = p
        qpos[k + 3:k + 7] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_forward(m, d)
        omega = np.asarray(omega, dtype=float)
        if np.any(omega != 0.0):
            jac = self._closure_jacobian(d)
            d.qvel[self._shoulder_v] = omega
            d.qvel[self._passive_v] = np.linalg.solve(jac[:, self._passive_v], -jac[:, self._shoulder_v] @ omega)
            mujoco.mj_forward(m, d)

    def _closure_jacobian(self, d) -> np.ndarray:
        """d(rod tip - platform pivot)/dqvel for the six closures, shape (18, nv); needs mj_forward on d."""
        m = self.model
        jp1, jp2 = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        rows = []
        for s1, s2 in self._closures:
            mujoco.mj_jacSite(m, d, jp1, None, s1)
            mujoco.mj_jacSite(m, d, jp2, None, s2)
            rows.append(jp1 - jp2)
        return np.vstack(rows)

    # -- simulation --------------------------------------------------------------------------------
    def step(self, tau, duration: float) -> None:
        """Advance ``duration`` s (a whole number of timesteps) with motor torques tau (N*m) held.

        Afterwards every derived quantity (site positions, energy) belongs to the new state.
        """
        if not self.assembled:
            raise RuntimeError("assemble() the robot at its initial joint angles before stepping it")
        n = duration / self.options.timestep
        steps = int(round(n))
        if steps < 1 or abs(n - steps) > 1e-6:
            raise ValueError(f"a step of {duration!r} s is not a whole number of {self.options.timestep!r} s "
                             f"timesteps")
        self.data.ctrl[:] = tau
        if self._coulomb is None:
            mujoco.mj_step(self.model, self.data, steps)
        else:
            d, v, s = self.data, self._shoulder_v, self.friction.smoothing
            for _ in range(steps):
                d.qfrc_applied[v] = -self._coulomb * np.tanh(d.qvel[v] / s)
                mujoco.mj_step(self.model, d)
        mujoco.mj_forward(self.model, self.data)

    def rigid_inverse_dynamics(self, theta, omega, alpha) -> np.ndarray:
        """Motor torques (N*m) for joint angles (rad), rates (rad/s), accelerations (rad/s^2), rigid closures.

        Solves M qacc + c(q, qdot) = S^T tau + J^T lambda (21 equations) for tau and the
        18 closure forces lambda, with qacc consistent with the closures:
        J qacc = -Jdot qdot (Jdot qdot by a central difference along qdot, step 1e-6 s).
        M, c (gravity included) and J are MuJoCo's; the simulation state is untouched.
        With omega = alpha = 0 this is the multibody model's exact holding torque.
        """
        m, d = self.model, self._scratch
        omega, alpha = np.asarray(omega, dtype=float), np.asarray(alpha, dtype=float)
        self._assemble_into(d, theta, omega)
        qpos, qvel = d.qpos.copy(), d.qvel.copy()
        jac = self._closure_jacobian(d)
        jdot_qdot = np.zeros(jac.shape[0])
        if np.any(omega != 0.0):
            eps, parts = 1e-6, []
            for sign in (1.0, -1.0):
                d.qpos[:] = qpos
                mujoco.mj_integratePos(m, d.qpos, qvel, sign * eps)
                mujoco.mj_forward(m, d)
                parts.append(self._closure_jacobian(d) @ qvel)
            jdot_qdot = (parts[0] - parts[1]) / (2.0 * eps)
            d.qpos[:] = qpos
            mujoco.mj_forward(m, d)
        qacc = np.zeros(m.nv)
        qacc[self._shoulder_v] = alpha
        qacc[self._passive_v] = np.linalg.solve(jac[:, self._passive_v], -jdot_qdot - jac[:, self._shoulder_v] @ alpha)
        force = np.zeros(m.nv)
        mujoco.mj_mulM(m, d, force, qacc)               # M includes the rotor armature
        force += d.qfrc_bias                            # Coriolis, centrifugal and gravity
        select = np.zeros((m.nv, 3))
        select[self._shoulder_v, [0, 1, 2]] = 1.0
        solution = np.linalg.solve(np.hstack([select, jac.T]), force)
        return solution[:3]

    # -- outputs (SI) ------------------------------------------------------------------------------
    @property
    def theta(self) -> np.ndarray:
        """Joint angles, rad (positive when an arm swings down)."""
        return self.data.qpos[self._shoulder_q].copy()

    @property
    def omega(self) -> np.ndarray:
        """Joint rates, rad/s."""
        return self.data.qvel[self._shoulder_v].copy()

    @property
    def platform_position(self) -> np.ndarray:
        """Platform centre p (m) in the base frame."""
        k = self._platform_q
        return self.data.qpos[k:k + 3].copy()

    @property
    def platform_velocity(self) -> np.ndarray:
        """Platform centre velocity (m/s) in the base frame."""
        k = self._platform_v
        return self.data.qvel[k:k + 3].copy()

    @property
    def platform_rotation(self) -> float:
        """Angle (rad) by which the platform has turned from its initial orientation (ideally 0)."""
        q = self.data.qpos[self._platform_q + 3:self._platform_q + 7]
        return 2.0 * math.atan2(float(np.linalg.norm(q[1:])), abs(float(q[0])))

    @property
    def closure_error(self) -> float:
        """Largest distance (m) between a rod tip and its platform pivot: the closure violation."""
        x = self.data.site_xpos
        return max(float(np.linalg.norm(x[a] - x[b])) for a, b in self._closures)

    def warnings(self) -> dict:
        """MuJoCo's warnings since assemble(), {name: count}; e.g. mjWARN_BADQACC (then MuJoCo resets the state)."""
        return {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(self.data.warning) if w.number}

    @property
    def potential_energy(self) -> float:
        """Gravitational potential energy, J (zero with every centre of mass at z = 0)."""
        return float(self.data.energy[0])

    @property
    def kinetic_energy(self) -> float:
        """Kinetic energy including the motor rotors (armature), J."""
        return float(self.data.energy[1])

    @property
    def total_energy(self) -> float:
        """Kinetic plus potential energy, J."""
        return float(self.data.energy[0] + self.data.energy[1])
