"""Tracking metrics from recorded signals (signal statistics only; no robot equations).

Signal names come from the scenario's [metrics] table. The metrics are computed
on the fly from every row the master produces (:class:`MetricsObserver`), whatever
the output interval of the results file, without holding the rows.

Each FMU's signals are taken at its own communication points: a signal is sampled
on the rows where its FMU's step starts (elsewhere it is held), the tracking error
on the rows where both the reference's and the measurement's FMUs have fresh
values. Rates are first differences of those samples divided by the producing FMU's
step (a held signal then shows its true rate, not a spike); the reference jerk is
the first difference of the reference acceleration. With one rate for every FMU
that is every row. The integral of the absolute tracking error (``iae_tracking_error_rad_s``,
rad*s, per joint; ``delta-cosim tune --objective iae`` sums it over the joints) is the
rectangle rule over those samples: |error| times the interval between two of them, for each
sample after the first.
"""
from __future__ import annotations

import math

import numpy as np

from components.cartesian import distance_to_polyline
from components.stepping import whole_steps

from ..common.errors import ScenarioError
from ..cosim.recording import signal_columns

REQUIRED = ("reference", "measured", "torque")
"""The [metrics] keys every metrics run needs; the others are optional."""
SIGNALS = ("reference", "measured", "torque", "reference_acceleration", "plan_duration", "time_scale")
"""The [metrics] keys that name one signal ("instance.variable", a vector name for all its elements)."""
XYZ = ("reference_position", "position")
"""The [metrics] keys that name three scalar signals, x, y and z (m)."""

PAPER_REDUCTION_PERCENT = {
    "peak_tracking_error_rad": [10.53, 41.18, 44.44],
    "peak_torque_Nm": [3.5, 11.6, 1.6],
}


class _Peak:
    """Running max |x| per column."""

    def __init__(self, width):
        self.value = np.zeros(width)

    def add(self, x):
        if len(x):
            self.value = np.maximum(self.value, np.max(np.abs(x), axis=0))


class _Rms:
    """Running root mean square per column."""

    def __init__(self, width):
        self.sum, self.count = np.zeros(width), 0

    def add(self, x):
        self.sum += np.sum(x * x, axis=0)
        self.count += len(x)

    @property
    def value(self):
        return np.sqrt(self.sum / self.count) if self.count else np.zeros_like(self.sum)


class _Integral:
    """Running integral of |x| over time per column: the sum of |x| times the sample interval ``dt`` (s),
    rectangle rule, one rectangle per sample after the first (a run of n + 1 samples spans n intervals)."""

    def __init__(self, width, dt):
        self.value, self.dt, self.first = np.zeros(width), dt, True

    def add(self, x):
        if len(x):
            self.value += np.sum(np.abs(x[1:] if self.first else x), axis=0) * self.dt
            self.first = False


class _PeakRate:
    """Running max |first difference| / step per column, across chunk boundaries."""

    def __init__(self, width, step):
        self.peak, self.step, self.previous = _Peak(width), step, None

    def add(self, x):
        if not len(x):
            return
        joined = x if self.previous is None else np.vstack([self.previous, x])
        self.peak.add(np.diff(joined, axis=0) / self.step)
        self.previous = x[-1:]

    @property
    def value(self):
        return self.peak.value


class RunMetrics:
    """What every run reports, with or without [metrics]: steps, the steps of each FMU, wall time and the
    real-time factor (the observer of a run that only records)."""

    def __init__(self, step_size: float):
        self.step_size, self.steps = float(step_size), {}
        self.rows, self.first_time, self.last_time = 0, None, None

    def start(self, names, steps, fmu_steps=None):
        self.steps = dict(fmu_steps or {})

    def chunk(self, k, t, rows):
        self.rows += len(t)
        self.first_time = float(t[0]) if self.first_time is None else self.first_time
        self.last_time = float(t[-1])

    def finish(self, complete):
        pass

    def result(self, wall_time_s: float, calculated=None) -> dict:
        out = {"steps": max(self.rows - 1, 0), "step_size_s": self.step_size, "fmu_steps_s": dict(self.steps),
               "wall_time_s": wall_time_s}
        simulated = (self.last_time - self.first_time) if self.rows else 0.0
        out["real_time_factor"] = simulated / wall_time_s if wall_time_s > 0 else float("inf")
        return out


class MetricsObserver(RunMetrics):
    """The metrics of one run, updated from each chunk of rows (lists are per joint 1-3).

    Rates divide by the communication step of the instance that produces the signal,
    as the run reports it (``start``); an instance it does not name uses ``step_size``.
    """

    def __init__(self, spec: dict, step_size: float, mode: str = "", waypoints=None):
        super().__init__(step_size)
        self.spec, self.mode = spec, mode
        self.waypoints = None if waypoints is None else np.asarray(waypoints, float)

    def _step(self, signal: str) -> float:
        return self.steps.get(signal.split(".", 1)[0], self.step_size)

    def _ratio(self, *signals) -> int:
        """Master steps between the rows where every one of ``signals`` is fresh."""
        return math.lcm(*(whole_steps(self._step(s), self.step_size) or 1 for s in signals))

    def check(self, names, where: str = "<scenario>") -> None:
        """Before the run: every signal the [metrics] table names is among the recorded ``names``, and the
        reference and the measurement have as many elements; raises ScenarioError naming what is not."""
        spec = self.spec
        missing = [key for key in REQUIRED if key not in spec]
        if missing:
            raise ScenarioError(f"{where}: [metrics] needs {', '.join(missing)} (the recorded signals it compares)")
        _check_kinds(spec, names, where)
        width = {}
        for key in ("reference", "measured", "torque", "reference_acceleration", "reference_position", "position"):
            for name in ([spec[key]] if isinstance(spec.get(key), str) else spec.get(key) or []):
                try:
                    width[key] = len(signal_columns(names, name))
                except KeyError:
                    raise ScenarioError(f"{where}: [metrics] {key} = {name!r} is not an output of any FMU "
                                        f"(the recorded signals are {', '.join(names)})") from None
        if width["reference"] != width["measured"]:
            raise ScenarioError(f"{where}: [metrics] reference {spec['reference']!r} has {width['reference']} "
                                f"elements, measured {spec['measured']!r} has {width['measured']}")

    def start(self, names, steps, fmu_steps=None):
        super().start(names, steps, fmu_steps)
        spec = self.spec
        col = lambda key: signal_columns(names, spec[key])  # noqa: E731
        self._ref, self._meas, self._tau = col("reference"), col("measured"), col("torque")
        width = len(self._ref)
        self._error_peak, self._error_rms = _Peak(width), _Rms(width)
        self._tau_peak, self._tau_rms = _Peak(len(self._tau)), _Rms(len(self._tau))
        self._tau_rate = _PeakRate(len(self._tau), self._step(spec["torque"]))
        self._acc = col("reference_acceleration") if "reference_acceleration" in spec else None
        if self._acc is not None:
            self._jerk = _PeakRate(len(self._acc), self._step(spec["reference_acceleration"]))
        self._path = None
        if "reference_position" in spec and self.waypoints is not None:
            self._path = [names.index(n) for n in spec["reference_position"]]
            self._deviation = 0.0
        self._every = {"error": self._ratio(spec["reference"], spec["measured"]), "tau": self._ratio(spec["torque"]),
                       "acc": self._ratio(spec.get("reference_acceleration", spec["reference"])),
                       "path": self._ratio(spec.get("reference_position", [spec["reference"]])[0])}
        self._error_iae = _Integral(width, self._every["error"] * self.step_size)

    def chunk(self, k, t, rows):
        fresh = {key: rows if every == 1 else rows[k % every == 0] for key, every in self._every.items()}
        error = fresh["error"][:, self._ref] - fresh["error"][:, self._meas]
        tau = fresh["tau"][:, self._tau]
        self._error_peak.add(error)
        self._error_rms.add(error)
        self._error_iae.add(error)
        self._tau_peak.add(tau)
        self._tau_rms.add(tau)
        self._tau_rate.add(tau)
        if self._acc is not None:
            self._jerk.add(fresh["acc"][:, self._acc])
        if self._path is not None and len(fresh["path"]):
            self._deviation = max(self._deviation, float(np.max(distance_to_polyline(fresh["path"][:, self._path],
                                                                                     self.waypoints))))
        super().chunk(k, t, rows)

    def result(self, wall_time_s: float, calculated=None) -> dict:
        """The metrics as plain numbers (for metrics.json); ``calculated``: the run's calculated parameters
        (Results.calculated), for the [metrics] keys that name one (``plan_duration``, ``time_scale``)."""
        out = {
            "mode": self.mode,
            "peak_tracking_error_rad": self._error_peak.value.tolist(),
            "rms_tracking_error_rad": self._error_rms.value.tolist(),
            "iae_tracking_error_rad_s": self._error_iae.value.tolist(),
            "peak_torque_Nm": self._tau_peak.value.tolist(),
            "rms_torque_Nm": self._tau_rms.value.tolist(),
            "peak_torque_rate_Nm_per_s": self._tau_rate.value.tolist(),
        }
        if self._acc is not None:
            out["peak_ref_jerk_rad_per_s3"] = self._jerk.value.tolist()
        if self._path is not None:
            out["peak_path_deviation_m"] = self._deviation
        for key, name in (("plan_duration", "plan_duration_s"), ("time_scale", "plan_time_scale")):
            if key in self.spec and calculated and self.spec[key] in calculated:
                out[name] = calculated[self.spec[key]]
        out.update(super().result(wall_time_s))
        return out


def compute_metrics(results, spec: dict, mode: str = "", waypoints=None) -> dict:
    """The metrics of a run held in memory (:class:`~orchestrator.cosim.recording.Results`)."""
    obs = MetricsObserver(spec, results.step_size_s, mode, waypoints)
    obs.start(results.names, len(results.time) - 1, results.fmu_steps_s)
    if len(results.time):
        obs.chunk(np.arange(len(results.time)), results.time, results.data)
    return obs.result(results.wall_time_s, results.calculated)


def reduction_percent(baseline: dict, improved: dict) -> dict:
    """100 (baseline - improved) / baseline for each per-joint metric."""
    out = {}
    for key, base in baseline.items():
        if isinstance(base, list) and key in improved:
            out[key] = [100.0 * (b - i) / b if b else 0.0 for b, i in zip(base, improved[key])]
    return out


def _check_kinds(spec: dict, names, where: str) -> None:
    """Each [metrics] value of the kind its key needs: one signal name (:data:`SIGNALS`), or three names of
    recorded scalar signals (:data:`XYZ`); raises ScenarioError naming the key and the value."""
    from ..system.reading import shown

    for key in SIGNALS:
        if key in spec and not (isinstance(spec[key], str) and spec[key]):
            raise ScenarioError(f"{where}: [metrics] {key} = {shown(spec[key])} must be a signal name "
                                f"'instance.variable'")
    for key in XYZ:
        value = spec.get(key)
        if value is None:
            continue
        if not (isinstance(value, list) and len(value) == 3 and all(isinstance(n, str) and n for n in value)):
            raise ScenarioError(f"{where}: [metrics] {key} = {shown(value)} must be three signal names [x, y, z] (m)")
        for name in value:
            if name not in names and name in {n.split("[", 1)[0] for n in names}:
                raise ScenarioError(f"{where}: [metrics] {key}: {name!r} is a vector; give one element per "
                                    f"coordinate")
