"""Discrete per-joint PID on e = theta_ref - theta (rad), torque in N*m (paper section 4).

Default discretisation at a fixed sample time h (s), which other tools compare against:
    I_k = I_(k-1) + e_k h,   D_k = (e_k - e_(k-1)) / h with D_0 = 0,
    tau_k = Kp e_k + Ki I_k + Kd D_k + tau_ff_k.
Options, off by default: a first-order derivative filter with time constant Tf (s),
D_k = (Tf D_(k-1) + e_k - e_(k-1)) / (Tf + h) (backward Euler of Tf D' + D = de/dt);
a torque limit (N*m) with anti-windup by conditional integration (the integrator
is frozen on a joint while its output is saturated and the error pushes further).
The state is an explicit frozen value, so it can be saved and restored.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from .parameters import ParameterError

PAPER_KP = (75.0, 75.0, 70.0)    #: proportional gains, N*m/rad
PAPER_KI = (3.05, 4.05, 3.05)    #: integral gains, N*m/(rad*s)
PAPER_KD = (10.0, 15.0, 10.0)    #: derivative gains, N*m*s/rad


def _triple(name, value):
    try:
        values = tuple(float(v) for v in value)
    except TypeError:
        raise ParameterError(f"{name}={value!r} must be 3 numbers (one per joint)") from None
    if len(values) != 3:
        raise ParameterError(f"{name}={value!r} must be 3 numbers (one per joint)")
    return values


@dataclass(frozen=True)
class PIDGains:
    """Gains and options of the joint PID; defaults are the paper's gains at h = 0.5 ms."""

    Kp: tuple = PAPER_KP                  #: N*m/rad, per joint
    Ki: tuple = PAPER_KI                  #: N*m/(rad*s), per joint
    Kd: tuple = PAPER_KD                  #: N*m*s/rad, per joint
    sample_time: float = 5e-4             #: h, s
    derivative_filter: float = 0.0        #: Tf, s (0 = no filter)
    torque_limit: float = math.inf        #: |tau| limit per joint, N*m (inf = none)

    def __post_init__(self) -> None:
        for name in ("Kp", "Ki", "Kd"):
            values = _triple(name, getattr(self, name))
            for i, v in enumerate(values):
                if not (math.isfinite(v) and v >= 0.0):
                    raise ParameterError(f"{name}[{i + 1}]={v!r} must be finite and >= 0")
            object.__setattr__(self, name, values)
        if not (math.isfinite(self.sample_time) and self.sample_time > 0.0):
            raise ParameterError(f"sample_time={self.sample_time!r} s must be finite and > 0")
        if not (math.isfinite(self.derivative_filter) and self.derivative_filter >= 0.0):
            raise ParameterError(f"derivative_filter={self.derivative_filter!r} s must be finite and >= 0")
        if not self.torque_limit > 0.0:
            raise ParameterError(f"torque_limit={self.torque_limit!r} N*m must be > 0 (inf for none)")


class PIDState(NamedTuple):
    """Integrator I (rad*s), previous error (rad), derivative D (rad/s), and whether a step was taken.

    Immutable (a named tuple rather than a frozen dataclass: the controller FMU makes one every step).
    """

    integral: tuple = (0.0, 0.0, 0.0)
    previous_error: tuple = (0.0, 0.0, 0.0)
    derivative: tuple = (0.0, 0.0, 0.0)
    started: bool = False


def pid_step(gains: PIDGains, state: PIDState, error, tau_ff=(0.0, 0.0, 0.0)):
    """One PID sample: returns (tau N*m as a tuple of 3, the next state).

    ``error`` = theta_ref - theta (rad), ``tau_ff`` the feedforward torque (N*m).
    """
    h, tf, limit = gains.sample_time, gains.derivative_filter, gains.torque_limit
    tau, integ, deriv = [], [], []
    for j in range(3):
        e = float(error[j])
        if not state.started:
            d = 0.0
        elif tf > 0.0:
            d = (tf * state.derivative[j] + e - state.previous_error[j]) / (tf + h)
        else:
            d = (e - state.previous_error[j]) / h
        i_new = state.integral[j] + e * h
        u = gains.Kp[j] * e + gains.Ki[j] * i_new + gains.Kd[j] * d + float(tau_ff[j])
        if abs(u) > limit:
            if u * e > 0.0:  # saturated and the error pushes further: freeze the integrator
                i_new = state.integral[j]
                u = gains.Kp[j] * e + gains.Ki[j] * i_new + gains.Kd[j] * d + float(tau_ff[j])
            u = max(-limit, min(limit, u))
        tau.append(u)
        integ.append(i_new)
        deriv.append(d)
    return tuple(tau), PIDState(tuple(integ), tuple(float(e) for e in error[:3]), tuple(deriv), True)


def pid_sampler(gains: PIDGains):
    """``sample(state, e1, e2, e3, ff1, ff2, ff3) -> (tau, next state)``: :func:`pid_step` for ``gains``
    on floats (errors theta_ref - theta in rad, feedforward in N*m), made once per set of gains.

    The paper's PID (no derivative filter, no torque limit, what the controller FMU runs every
    sample) is written out joint by joint: the same float operations in the same order as
    pid_step's, for the same floats (tests/components/test_fast_paths.py). Any other gains go
    through pid_step itself.
    """
    if gains.derivative_filter > 0.0 or gains.torque_limit != math.inf:
        return lambda state, e0, e1, e2, f0, f1, f2: pid_step(gains, state, (e0, e1, e2), (f0, f1, f2))
    h = gains.sample_time
    (p0, p1, p2), (i0, i1, i2), (d0, d1, d2) = gains.Kp, gains.Ki, gains.Kd
    new = tuple.__new__

    def sample(state, e0, e1, e2, f0, f1, f2):
        integral, previous, _, started = state
        if started:
            q0, q1, q2 = (e0 - previous[0]) / h, (e1 - previous[1]) / h, (e2 - previous[2]) / h
        else:
            q0 = q1 = q2 = 0.0
        n0, n1, n2 = integral[0] + e0 * h, integral[1] + e1 * h, integral[2] + e2 * h
        return ((p0 * e0 + i0 * n0 + d0 * q0 + f0, p1 * e1 + i1 * n1 + d1 * q1 + f1, p2 * e2 + i2 * n2 + d2 * q2 + f2),
                new(PIDState, ((n0, n1, n2), (e0, e1, e2), (q0, q1, q2), True)))
    return sample
