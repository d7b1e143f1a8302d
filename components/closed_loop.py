"""The paper's experiment in-process: planner, PID and plant stepped without FMI.

Same algorithm as the co-simulation master (Gauss-Seidel, fixed step h): at
t_k = t0 + k h the references and plant outputs are sampled, the PID gives tau_k
from them (direct feedthrough), the plant integrates [t_k, t_k + h] with tau_k
held. Used as the reference the co-simulation is tested against and by the
benchmark that measures the cost of FMI.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .dynamics import holding_torque, inverse_dynamics
from .kinematics import inverse_kinematics
from .parameters import ParameterError, RobotParameters
from .pid import PIDGains, PIDState, pid_step
from .plant import ScalarModel

FEEDFORWARD = ("none", "hold", "gravity", "inverse_dynamics")


class ReferenceSample(NamedTuple):
    """Joint references (rad, rad/s, rad/s^2), Cartesian reference (m) and feedforward (N*m).

    A named tuple, not a frozen dataclass: the planner FMU makes one every step.
    """

    theta: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    position: np.ndarray
    tau_ff: np.ndarray


class Reference:
    """Joint references at any time t (s) from a Cartesian plan, in one of two modes.

    ``mode="cartesian"``: IK of the Cartesian LSPB plan at t (the paper's baseline),
    rates through the Jacobian (eqs. 9-10). ``mode="combined"``: the quintic
    joint-space spline (eqs. 28-33); the reported position is FK of its angles.
    ``feedforward``: "none"; "hold" (holding torque of the first point, constant);
    "gravity" (G(theta_ref)); "inverse_dynamics" (tau(theta_ref, omega_ref, alpha_ref)).
    """

    def __init__(self, params: RobotParameters, cartesian_plan, joint_plan=None, mode: str = "combined",
                 feedforward: str = "hold"):
        if mode not in ("cartesian", "combined"):
            raise ParameterError(f"mode={mode!r} must be 'cartesian' or 'combined'")
        if feedforward not in FEEDFORWARD:
            raise ParameterError(f"feedforward={feedforward!r} must be one of {list(FEEDFORWARD)}")
        if mode == "combined" and joint_plan is None:
            raise ParameterError("mode='combined' needs a joint plan")
        self.params, self.cartesian, self.joint = params, cartesian_plan, joint_plan
        self.mode, self.feedforward = mode, feedforward
        self._model = ScalarModel(params)
        theta0 = inverse_kinematics(params, cartesian_plan.waypoints[0])
        self._hold = holding_torque(params, theta0).tolist()

    def __reduce__(self):
        """Pickled as what it is made from (its ScalarModel holds compiled functions, not data); loading
        makes it again from them, to the same floats (components.plan_cache keeps plans so)."""
        return type(self), (self.params, self.cartesian, self.joint, self.mode, self.feedforward)

    def __call__(self, t: float) -> ReferenceSample:
        """The references at t (s), as arrays of shape (3,)."""
        return ReferenceSample(*(np.array(values, dtype=float) for values in self.lists(t)))

    @property
    def samplable(self) -> bool:
        """Whether :meth:`sample` serves this reference: a quintic joint plan (not a re-timed one,
        components.time_optimal) and a feedforward that does not depend on the state."""
        return (self.mode == "combined" and self.feedforward in ("none", "hold")
                and hasattr(self.joint, "evaluate_many"))

    def sample(self, times):
        """The flattened :meth:`lists` at each of ``times`` (s), one row per time: theta, omega, alpha,
        position, tau_ff (15 floats), as an array; the same floats as ``lists(t)``, time by time
        (:meth:`JointPlan.evaluate_many`, :meth:`ScalarModel.positions`). None where that is not
        made on whole arrays (not :attr:`samplable`: mode "cartesian", a re-timed plan, or a feedforward
        that depends on the state, "gravity" or "inverse_dynamics"). A row that lists(t) would refuse
        (a pose that does not close) is not finite: its caller asks lists(t) instead, which says why.
        """
        if not self.samplable:
            return None
        motion = self.joint.evaluate_many(times)                     # (n, 3, 3): theta, omega, alpha
        out = np.empty((len(motion), 15))
        out[:, :9] = motion.reshape(len(motion), 9)
        out[:, 9:12] = self._model.positions(motion[:, 0])
        out[:, 12:] = self._hold if self.feedforward == "hold" else 0.0
        return out

    def lists(self, t: float) -> tuple:
        """The same references as plain lists of floats (theta, omega, alpha, position, tau_ff): what
        the planner FMU publishes every step, without building arrays only to take them apart."""
        params = self.params
        if self.mode == "combined":
            theta, omega, alpha = (q.tolist() for q in self.joint.evaluate(t)[:3])
            p = list(self._model.position(theta))
        else:
            p, v, a = self.cartesian.evaluate(t)
            theta, omega, alpha = self._model.joint_motion(p, v, a)
            p = p.tolist()
        if self.feedforward == "hold":
            ff = self._hold
        elif self.feedforward == "gravity":
            ff = holding_torque(params, theta, p).tolist()
        elif self.feedforward == "inverse_dynamics":
            ff = inverse_dynamics(params, theta, omega, alpha, p).tolist()
        else:
            ff = [0.0, 0.0, 0.0]
        return theta, omega, alpha, p, list(ff)


class ReferenceGrid:
    """:meth:`Reference.sample` on one time grid, made a chunk at a time when first asked for.

    The grid is that of a master stepping by ``step`` from ``start``: the k-th step starts at
    ``start + k * step`` (k an integer, the float a master makes from a step counter) and its
    references are those at its end, ``(start + k * step) + step``. :meth:`row` answers for a
    step on that grid, bit for bit, and None for any other (another step size, a time off the
    grid, a pose that does not close): the caller then evaluates the reference itself.
    """

    CHUNK = 1024      #: rows made at a time (about 1 ms of numpy work, half a MB of lists)
    KEEP = 4          #: chunks kept (a run goes forward; a rolled-back one makes a chunk again)

    def __init__(self, reference: Reference, start: float, step: float):
        self.reference, self.start, self.step = reference, float(start), float(step)
        self._chunks = {}

    @classmethod
    def of(cls, reference: Reference, start: float, step: float):
        """The grid, or None when the reference cannot be sampled on whole arrays (:meth:`Reference.sample`)."""
        return cls(reference, start, step) if reference.samplable else None

    def row(self, current_time: float, step_size: float):
        """The 15 references (list: theta, omega, alpha, position, tau_ff) at current_time + step_size for
        the step [current_time, current_time + step_size] on the grid; None off the grid."""
        step, start = self.step, self.start
        if step_size != step:
            return None
        count = (current_time - start) / step
        if not 0.0 <= count < 1e15:       # before the start, NaN or beyond any run
            return None
        k = round(count)
        if start + k * step != current_time:
            return None
        chunk = self._chunks.get(k // self.CHUNK)
        if chunk is None:
            chunk = self._make(k // self.CHUNK)
        flat, finite = chunk
        i = k % self.CHUNK
        return flat[15 * i:15 * i + 15] if finite[i] else None

    def _make(self, c: int) -> tuple:
        """(the chunk's rows as one flat list, whether each row is finite). One list, not one per row:
        a row is sliced out when asked for, and freed with the next, so the chunks add no objects for
        the cyclic garbage collector to go through while the run goes."""
        k = np.arange(c * self.CHUNK, (c + 1) * self.CHUNK, dtype=float)
        sampled = self.reference.sample((self.start + k * self.step) + self.step)
        chunk = (sampled.ravel().tolist(), np.isfinite(sampled).all(axis=1).tolist())
        if len(self._chunks) >= self.KEEP:
            del self._chunks[next(iter(self._chunks))]
        self._chunks[c] = chunk
        return chunk


def simulate(params: RobotParameters, reference: Reference, gains: PIDGains, stop_time: float,
             t0: float = 0.0, substeps: int = 1, delayed: bool = False) -> dict:
    """Run the closed loop from rest at the reference's start, step h = gains.sample_time.

    ``delayed``: the plant integrates [t_k, t_k + h] with the torque of the previous sample,
    the one sample of computational delay that a Jacobi master gives (README, the
    controller's rule), and its first step with the first sample's torque (which such a
    master reads from the controller during initialisation); otherwise with tau_k
    (Gauss-Seidel).
    Returns arrays keyed ``time`` (s), ``theta_ref``, ``theta`` (rad), ``omega`` (rad/s),
    ``tau`` (N*m, the controller's output), with n + 1 rows for n = round((stop_time - t0) / h) steps.
    """
    h = gains.sample_time
    n = int(round((stop_time - t0) / h))
    model = ScalarModel(params)
    theta = list(reference(t0).theta)
    omega = [0.0, 0.0, 0.0]
    state = PIDState()
    applied = None
    out = {k: np.empty((n + 1, 3)) for k in ("theta_ref", "theta", "omega", "tau")}
    out["time"] = t0 + h * np.arange(n + 1)
    for k in range(n + 1):
        theta_ref, _, _, _, tau_ff = reference.lists(t0 + k * h)
        error = [theta_ref[j] - theta[j] for j in range(3)]
        tau, next_state = pid_step(gains, state, error, tau_ff)
        out["theta_ref"][k], out["theta"][k], out["omega"][k], out["tau"][k] = theta_ref, theta, omega, tau
        if k < n:
            state = next_state
            theta, omega = model.rk4_step(theta, omega, (applied or tau) if delayed else tau, h, substeps)
            applied = tau
    return out
