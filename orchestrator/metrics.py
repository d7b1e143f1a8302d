"""Tracking metrics from recorded signals (signal statistics only; no robot equations).

Signal names come from the scenario's [metrics] table. Rates are first
differences over the communication step; the reference jerk is the first
difference of the reference acceleration.
"""
from __future__ import annotations

import numpy as np

from components.cartesian import distance_to_polyline

PAPER_REDUCTION_PERCENT = {
    "peak_tracking_error_rad": [10.53, 41.18, 44.44],
    "peak_torque_Nm": [3.5, 11.6, 1.6],
}


def _peak(a):
    return np.max(np.abs(a), axis=0).tolist()


def _rms(a):
    return np.sqrt(np.mean(a * a, axis=0)).tolist()


def compute_metrics(results, spec: dict, mode: str = "", waypoints=None) -> dict:
    """The metrics of one run (lists are per joint 1-3)."""
    h = results.step_size_s
    ref, meas = results.vector(spec["reference"]), results.vector(spec["measured"])
    tau = results.vector(spec["torque"])
    error = ref - meas
    out = {
        "mode": mode,
        "peak_tracking_error_rad": _peak(error),
        "rms_tracking_error_rad": _rms(error),
        "peak_torque_Nm": _peak(tau),
        "rms_torque_Nm": _rms(tau),
        "peak_torque_rate_Nm_per_s": _peak(np.diff(tau, axis=0) / h) if len(tau) > 1 else [0.0] * 3,
    }
    if "reference_acceleration" in spec:
        acc = results.vector(spec["reference_acceleration"])
        out["peak_ref_jerk_rad_per_s3"] = _peak(np.diff(acc, axis=0) / h) if len(acc) > 1 else [0.0] * 3
    if "reference_position" in spec and waypoints is not None:
        path = np.stack([results.column(n) for n in spec["reference_position"]], axis=1)
        out["peak_path_deviation_m"] = float(np.max(distance_to_polyline(path, waypoints)))
    out["steps"] = len(results.time) - 1
    out["step_size_s"] = h
    out["wall_time_s"] = results.wall_time_s
    simulated = results.time[-1] - results.time[0] if len(results.time) else 0.0
    out["real_time_factor"] = simulated / results.wall_time_s if results.wall_time_s > 0 else float("inf")
    return out


def reduction_percent(baseline: dict, improved: dict) -> dict:
    """100 (baseline - improved) / baseline for each per-joint metric."""
    out = {}
    for key, base in baseline.items():
        if isinstance(base, list) and key in improved:
            out[key] = [100.0 * (b - i) / b if b else 0.0 for b, i in zip(base, improved[key])]
    return out
