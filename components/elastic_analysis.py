"""The elastic drives analysed (components.elastic): the first natural frequency f1 with the motors held
(:func:`natural_frequency`), the stiffness that gives an f1 (:func:`stiffness_for`), and one joint's sampled loop
with the paper's PID on either sensor (:func:`sensor_loop_radius`). Not carried by the FMU: python-control and
scipy.linalg are imported here only."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .elastic import ElasticDrive, arm_mass_matrix
from .parameters import RobotParameters


def natural_frequency(params: RobotParameters, drive: ElasticDrive, theta) -> float:
    """f1 (Hz): the lowest natural frequency of the arms with the motors held fixed, linearised at ``theta``."""
    from .analysis import linearise_coupled

    _, gravity = linearise_coupled(params, theta)
    stiffness = gravity + np.diag(drive.joint_stiffness)
    w2 = np.linalg.eigvals(np.linalg.solve(arm_mass_matrix(params, theta), stiffness)).real
    return math.sqrt(max(float(np.min(w2)), 0.0)) / (2 * math.pi)


def stiffness_for(params: RobotParameters, f1: float, theta, drive: ElasticDrive = ElasticDrive()) -> float:
    """The stiffness k (N*m/rad, the same on every joint) whose f1 at ``theta`` is ``f1`` Hz (by bisection)."""
    lo, hi = 1e-3, 1e9
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        if natural_frequency(params, replace(drive, joint_stiffness=(mid,) * 3), theta) < f1:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


def sensor_loop_radius(jm: float, ja: float, k: float, c: float, kp: float, ki: float, kd: float, h: float,
                       sensor: str = "motor") -> float:
    """The largest |pole| of one joint's sampled loop: the paper's discrete PID (components.pid) at step h (s),
    a zero-order hold, and the two-mass drive (motor inertia ``jm``, arm inertia ``ja`` in kg*m^2, stiffness
    ``k``, damping ``c``), the PID reading the ``"motor"`` encoder or the ``"arm"`` angle. Below 1: stable."""
    from scipy.linalg import expm

    A = np.array([[0.0, 1.0, 0.0, 0.0], [-k / ja, -c / ja, k / ja, c / ja],
                  [0.0, 0.0, 0.0, 1.0], [k / jm, c / jm, -k / jm, -c / jm]])
    B = np.array([[0.0], [0.0], [0.0], [1.0 / jm]])
    M = expm(np.block([[A, B], [np.zeros((1, 5))]]) * h)
    Ad, Bd = M[:4, :4], M[:4, 4:]
    e = -np.array([1.0, 0.0, 0.0, 0.0] if sensor == "arm" else [0.0, 0.0, 1.0, 0.0])   # e = -y about rest
    F = np.zeros((6, 6))              # state: x, the integral I_k, the previous error
    F[:4, :4] = Ad + Bd @ ((kp + ki * h + kd / h) * e)[None, :]
    F[:4, 4] = Bd[:, 0] * ki
    F[:4, 5] = -Bd[:, 0] * kd / h
    F[4, :4], F[4, 4] = h * e, 1.0
    F[5, :4] = e
    return float(max(abs(np.linalg.eigvals(F))))
