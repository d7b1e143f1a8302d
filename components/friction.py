"""Joint friction of the three motors: viscous plus smoothed Coulomb, per joint.

The torque friction takes from joint i, opposing its rate omega_i (rad/s):

    tau_f,i = b_i omega_i + fc_i tanh(omega_i / omega_s)      (N*m)

with ``viscous`` b_i in N*m*s/rad, ``coulomb`` fc_i in N*m and ``smoothing`` omega_s in rad/s. The smoothed
Coulomb term is the friction model of the robot-identification literature (Coulomb plus viscous), made
continuous so that an explicit integrator can step through omega = 0: tanh reaches 99 % of fc at
omega = 2.65 omega_s. A stick-slip model (static friction above fc, a true stop) was not chosen: it needs
event handling that a fixed-step co-simulation plant does not have, and its stuck phases are not identifiable
from a PID-driven log that is never at rest for long.

Near omega = 0 the Coulomb term is stiff: its slope is fc / omega_s, so with inertia J the rate relaxes with
an eigenvalue about -(b + fc / omega_s) / J. :func:`stable_substeps` is the number of RK4 steps a step of h
seconds needs so that |h lambda| stays within 2 (RK4 is stable on the negative real axis to 2.78).

All three defaults make friction vanish; ``smoothing`` defaults to 0.01 rad/s, never 0 (tanh(omega / 0) is
not a number).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .parameters import ParameterError

RK4_REAL_LIMIT = 2.0
"""The largest |h lambda| a step may take on the negative real axis (RK4's own limit is 2.785)."""
MAX_SUBSTEPS = 1000
"""The most RK4 steps a communication step is divided into for friction's sake; a friction stiffer than that
at the step is refused (:func:`stable_substeps`)."""


@dataclass(frozen=True)
class JointFriction:
    """Friction per joint: ``viscous`` (N*m*s/rad) and ``coulomb`` (N*m), three each, >= 0; ``smoothing``
    (rad/s) > 0. Validated when built (ParameterError naming the value)."""

    viscous: tuple = (0.0, 0.0, 0.0)
    coulomb: tuple = (0.0, 0.0, 0.0)
    smoothing: float = 0.01

    def __post_init__(self):
        for name in ("viscous", "coulomb"):
            values = getattr(self, name)
            if len(values) != 3:
                raise ParameterError(f"friction_{name} = {list(values)!r} must have 3 values, one per joint")
            for i, v in enumerate(values):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                    raise ParameterError(f"friction_{name}[{i + 1}] = {v!r} must be a finite number >= 0")
        s = self.smoothing
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s) or s <= 0:
            raise ParameterError(f"friction_smoothing = {s!r} rad/s must be a finite number > 0 "
                                 f"(tanh(omega / 0) is not a number)")

    @property
    def active(self) -> bool:
        """Whether any joint has friction."""
        return any(self.viscous) or any(self.coulomb)

    def torque(self, w0: float, w1: float, w2: float) -> tuple:
        """(tau_f1, tau_f2, tau_f3) in N*m at the rates (rad/s): b omega + fc tanh(omega / omega_s)."""
        (b0, b1, b2), (c0, c1, c2), s = self.viscous, self.coulomb, self.smoothing
        tanh = math.tanh
        return (b0 * w0 + c0 * tanh(w0 / s), b1 * w1 + c1 * tanh(w1 / s), b2 * w2 + c2 * tanh(w2 / s))

    def slope(self) -> float:
        """The largest d tau_f / d omega of any joint (at omega = 0), N*m*s/rad."""
        return max(b + c / self.smoothing for b, c in zip(self.viscous, self.coulomb))

    def power(self, w0: float, w1: float, w2: float) -> float:
        """The power friction dissipates at the rates (rad/s), W (>= 0)."""
        f = self.torque(w0, w1, w2)
        return f[0] * w0 + f[1] * w1 + f[2] * w2


def stable_substeps(friction: JointFriction, inertia: float, h: float, substeps: int = 1) -> int:
    """RK4 steps for a step of ``h`` s: ``substeps`` (the plant's setting), or more where friction's slope
    over the smallest joint ``inertia`` (kg*m^2) would take |h lambda| past :data:`RK4_REAL_LIMIT`; a
    ParameterError naming the friction parameters where that is more than :data:`MAX_SUBSTEPS`."""
    if not friction.active:
        return substeps
    needed = h * friction.slope() / inertia / RK4_REAL_LIMIT
    if not needed <= MAX_SUBSTEPS:
        raise ParameterError(f"friction_viscous + friction_coulomb / friction_smoothing = {friction.slope():.6g} "
                             f"N*m*s/rad at rest is too stiff for a step of {h:.6g} s: it would take "
                             f"{needed:.3g} RK4 steps, more than {MAX_SUBSTEPS}")
    return max(substeps, math.ceil(needed))
