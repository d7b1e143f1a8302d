"""One trial, on this side of Dask: the scenario documents of its runs (:func:`trial_runs`) and what its runs'
metrics say of it (:func:`evaluate`: the objective, each constraint's value and the status).

Nothing here knows the robot: the objective is a statistic of the tracking error between the scenario's
``[metrics] reference`` and ``measured``, and the constraints read the recorded torque (``[metrics] torque``).
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

from .spec import ROBUST_RATIO

ROBUST_LABELS = {"gain": "gain x2", "delay": "delay (jacobi)"}


def objective_of(metrics: dict, objective: str) -> float:
    """The study's objective of one run's metrics: ``peak`` the largest |error| of any joint (rad), ``rms`` the
    largest per-joint rms error (rad), ``iae`` the integral of |error| summed over the joints (rad*s)."""
    if objective == "peak":
        return max(metrics["peak_tracking_error_rad"])
    if objective == "rms":
        return max(metrics["rms_tracking_error_rad"])
    return math.fsum(metrics["iae_tracking_error_rad_s"])


def with_values(document: dict, instance: str, values: dict) -> dict:
    """A copy of the scenario ``document`` with the parameters ``values`` ({element: value}) of one FMU
    ``instance`` set (the study's controller, a fit's plant),
    one key per element (``"Kp[1]"``). A vector the scenario gives whole (``Kp = [...]``) whose elements are
    among them is written element by element, so that the elements not tuned keep the scenario's values."""
    doc = copy.deepcopy(document)
    params = doc["fmus"][instance].setdefault("parameters", {})
    bases = {name.split("[", 1)[0] for name in values}
    for key in [k for k in params if k in bases and isinstance(params[k], list)]:
        vector = params.pop(key)
        params.update({f"{key}[{i}]": v for i, v in enumerate(vector, start=1)})
    params.update(values)
    return doc


def trial_runs(document: dict, controller: str, values: dict, robustness: tuple, stop_time=None,
               trace: bool = True) -> list:
    """The runs of a trial with the controller's parameters ``values``: the nominal run (its tracking error
    traced for tune.png), then each robustness run: ``gain``, every tuned value times 2; ``delay``, the nominal
    run under ``[master] scheme = "jacobi"``. ``stop_time`` (s): the tuned window's end, if not the scenario's."""
    base = copy.deepcopy(document)
    if stop_time is not None:
        base.setdefault("master", {})["stop_time"] = float(stop_time)
    runs = [{"label": "nominal", "document": with_values(base, controller, values), "trace": trace}]
    for kind in robustness:
        if kind == "gain":
            doc = with_values(base, controller, {k: 2.0 * v for k, v in values.items()})
        else:
            doc = with_values(base, controller, values)
            doc.setdefault("master", {})["scheme"] = "jacobi"
        runs.append({"label": kind, "document": doc, "trace": False})
    return runs


@dataclass(frozen=True)
class Limits:
    """What a feasible trial stays within: ``max_torque`` (N*m, peak |tau| of any joint) and ``max_torque_rate``
    (N*m/s); None: no limit."""

    max_torque: float = None
    max_torque_rate: float = None


@dataclass(frozen=True)
class Outcome:
    """What a trial's runs say: the ``objective`` (None when the nominal run failed), ``values`` ({column: the
    constraint's measure}), ``violations`` (each constraint's, <= 0 when it holds, for the sampler), ``status``
    ("ok", or each constraint broken or the failure), ``trace`` of the nominal run and its ``loop_s``."""

    objective: float
    values: dict
    violations: tuple
    status: str
    trace: dict = None
    loop_s: float = 0.0
    metrics: dict = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        return self.status == "ok"


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def evaluate(answer: dict, objective: str, robustness: tuple, limits: Limits) -> Outcome:
    """The :class:`Outcome` of a trial from its task's answer (:func:`orchestrator.tools.tune.task.trial_task`)."""
    runs = {r["label"]: r for r in answer.get("runs", [])}
    loop = math.fsum(r["loop_s"] or 0.0 for r in runs.values())
    broken = []
    nominal = runs.get("nominal")
    values = {"peak_torque_Nm": None, "peak_torque_rate_Nm_per_s": None,
              **{f"{kind}_objective": None for kind in robustness}}
    if answer.get("status", "ok") != "ok" or nominal is None or nominal["status"] != "ok":
        why = answer.get("status", "ok")
        why = nominal["status"] if why == "ok" and nominal is not None else why
        return Outcome(None, values, (1.0,) * (3 + len(robustness)), f"failed: {why}", None, loop)
    metrics = nominal["metrics"]
    value = objective_of(metrics, objective)
    torque, rate = max(metrics["peak_torque_Nm"]), max(metrics["peak_torque_rate_Nm_per_s"])
    values.update(peak_torque_Nm=torque, peak_torque_rate_Nm_per_s=rate)
    violations = [0.0]                                     # the nominal run completed
    for kind in robustness:
        run = runs.get(kind)
        if run is None or run["status"] != "ok":
            violations.append(1.0)
            broken.append(f"{ROBUST_LABELS[kind]} run failed: {run['status'] if run else 'not run'}")
            continue
        robust = objective_of(run["metrics"], objective)
        values[f"{kind}_objective"] = robust
        violations.append(robust / (ROBUST_RATIO * value) - 1.0 if value > 0 else 0.0)
        if robust > ROBUST_RATIO * value:
            broken.append(f"{ROBUST_LABELS[kind]} objective {_fmt(robust)} > {ROBUST_RATIO:g}x the nominal "
                          f"{_fmt(value)}")
    for measure, limit, what, unit in ((torque, limits.max_torque, "peak torque", "N*m"),
                                       (rate, limits.max_torque_rate, "peak torque rate", "N*m/s")):
        violations.append(0.0 if limit is None else measure / limit - 1.0)
        if limit is not None and measure > limit:
            broken.append(f"{what} {_fmt(measure)} {unit} > {_fmt(limit)} {unit}")
    status = "ok" if not broken else "infeasible: " + "; ".join(broken)
    return Outcome(value, values, tuple(violations), status, nominal.get("trace"), loop, metrics)
