"""Communication steps (s) as integer multiples of one another: the one tolerance for comparing steps.

Every place that asks "is this step the same as that one?" or "is this time span a
whole number of steps?" (the controller's sample time, the master's step, a fixed-step
FMU, a stop time, an output interval) uses :data:`STEP_RTOL` through these functions.
"""
from __future__ import annotations

import math

STEP_RTOL = 1e-9
"""Relative tolerance for comparing step sizes and whole numbers of steps (dimensionless)."""


def same_step(a: float, b: float) -> bool:
    """True when the step sizes a and b (s) are equal within :data:`STEP_RTOL`."""
    return abs(a - b) <= STEP_RTOL * max(abs(a), abs(b))


def whole_steps(span: float, step: float):
    """The number of steps of ``step`` (s) in ``span`` (s) when it is whole within
    :data:`STEP_RTOL` (relative to the count), else None."""
    if not (math.isfinite(span) and math.isfinite(step) and step > 0.0):
        return None
    count = span / step
    if not math.isfinite(count):        # 1e308 s in steps of 1 ms: no whole number a run could take
        return None
    k = round(count)
    return int(k) if abs(count - k) <= STEP_RTOL * max(1.0, abs(count)) else None
