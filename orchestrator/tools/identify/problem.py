"""What a fit needs before its first run (:func:`prepare_fit`): the scenario and the plant chosen, the log read
for the signals its method compares, the estimates checked against the plant FMU, and the runs that one
candidate makes (:meth:`FitProblem.runs`) and the residuals of their answer (:meth:`FitProblem.residuals`).

Nothing here knows the robot: the signals are the scenario's ``[metrics] measured`` and ``torque``, element by
element as results.csv names them, and the plant is the instance ``plant``.
"""
from __future__ import annotations

import copy
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...common.errors import ScenarioError
from ..tune.trial import with_values
from .log import Log, read_log
from .spec import DEFAULT_NOISE, METHODS, Estimate, expand_estimates, parse_estimate

PLANT = "plant"
"""The instance a fit estimates the parameters of."""


def _elements(scenario, where: dict, signal: str) -> list:
    """The columns the recorded ``signal`` ("instance.variable") has in results.csv: a contract variable's elements
    (through the instance's contract), else the FMU variable's (``name`` itself, or ``name[1..n]``)."""
    from ...fmi.files import read_fmu_file
    from ...fmi.values import expand_name
    from ...system.contracts import CONTRACTS

    instance, variable = signal.split(".", 1)
    spec = scenario.fmu(instance)
    contract = CONTRACTS.get(spec.contract, {})
    if variable in contract:
        return [f"{instance}.{e}" for e in contract[variable].elements]
    variables = {v.name: v for v in read_fmu_file(where[instance], spec.interface)[0].modelVariables}
    try:
        return [f"{instance}.{e}" for e in expand_name(variables, lambda v: (), variable, signal)]
    except KeyError:
        raise ScenarioError(f"{scenario.source}: [metrics] names {signal!r}, not a variable of its FMU") from None


def _header(path) -> list:
    import csv

    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"log not found: {path}", argument="log")
    with open(path, newline="") as fh:
        return [h.strip() for h in next(csv.reader(fh), [])]


@dataclass(frozen=True)
class Signals:
    """The log's columns a method compares: ``measured`` and ``torque`` elements, and the plant's rates
    (``omega``, for replay's restarts; [] when the log has none)."""

    measured: list
    torque: list
    omega: list


@dataclass(frozen=True)
class FitProblem:
    """Everything a fit needs: the scenario (its file, the Scenario with the plant chosen, its document as on this
    machine and as shipped, the FMU files), the log, the estimates, the method and its window (s), the noise
    levels given ({"measured", "torque"}: rad, N*m), and the tuned span of the log (start, stop: s)."""

    path: Path
    scenario: object
    document: dict
    shipped: dict
    fmus: dict
    fmus_key: str
    log: Log
    signals: Signals
    estimates: list
    method: str
    window: float
    noise: dict
    span: tuple
    notes: list = field(default_factory=list)

    @property
    def names(self) -> list:
        return [e.name for e in self.estimates]

    def groups(self) -> list:
        """(noise key, log columns) of the residuals, in their order."""
        return [("measured", self.signals.measured)] + \
            ([("torque", self.signals.torque)] if self.method == "closed_loop" else [])

    def rows(self) -> np.ndarray:
        """The log's rows the residuals use: within the span, after its start."""
        t = self.log.time
        return np.flatnonzero((t > self.span[0]) & (t <= self.span[1] + 1e-12))

    def runs(self, values: dict) -> tuple:
        """(runs, files) of one candidate, ``values`` ({estimate: value}) set on the plant: the host's
        request (:mod:`orchestrator.tools.tune.host`)."""
        doc = with_values(self.shipped, PLANT, values)
        t = self.log.time[self.rows()].tolist()
        record = [c for _, cols in self.groups() for c in cols]
        if self.method == "closed_loop":
            doc.setdefault("master", {})["stop_time"] = float(self.span[1])
            return [{"label": "fit", "document": doc, "record": {"signals": record, "times": t}}], {}
        return replay_runs(self, doc, record)

    def residuals(self, answer: dict, noise: dict):
        """The weighted residuals (simulated - logged) / sigma, signal group by group, of a candidate's answer;
        None when a run failed."""
        runs = answer.get("runs", [])
        if answer.get("status", "ok") != "ok" or not runs or any(r["status"] != "ok" for r in runs):
            return None
        rows = self.rows()
        parts = []
        for key, cols in self.groups():
            for c in cols:
                simulated = np.concatenate([r["record"][c] for r in runs])
                parts.append((simulated - self.log[c][rows]) / noise[key])
        return np.concatenate(parts)


def replay_runs(problem: FitProblem, doc: dict, record: list) -> tuple:
    """replay's runs: the plant alone in each window of ``problem.window`` s, restarted from the logged angles
    and rates there, the logged torque fed through ``[[inputs]]`` (a file each, shipped with the request)."""
    log, s = problem.log, problem.signals
    t = log.time
    plant = copy.deepcopy(doc["fmus"][PLANT])
    step = problem.scenario.step_size
    starts = np.arange(problem.span[0], problem.span[1] - step / 2, problem.window)
    rates = {m: (log[w] if w else np.gradient(log[m], t))
             for m, w in zip(s.measured, s.omega or [None] * len(s.measured))}
    runs, files = [], {}
    for ta in starts:
        tb = min(ta + problem.window, problem.span[1])
        ta, tb = round(ta / step) * step, round(tb / step) * step
        if not tb > ta:
            continue
        table = copy.deepcopy(plant)
        params = table.setdefault("parameters", {})
        for j, m in enumerate(s.measured):       # the logged state at ta, interpolated as [[inputs]] reads a file
            params[f"theta0[{j + 1}]"] = float(np.interp(ta, t, log[m]))
            params[f"omega0[{j + 1}]"] = float(np.interp(ta, t, rates[m]))
        name = f"replay_{len(runs)}.csv"
        i0, i1 = np.searchsorted(t, ta - 1e-12), np.searchsorted(t, tb + 1e-12, side="right")
        inside = np.zeros(len(t), dtype=bool)
        inside[max(i0 - 1, 0):min(i1 + 1, len(t))] = True     # a row either side: the torque interpolated at both ends
        lines = ["time," + ",".join(f"tau[{j + 1}]" for j in range(len(s.torque)))]
        lines += [",".join(repr(float(v)) for v in (t[i], *(log[c][i] for c in s.torque)))
                  for i in np.flatnonzero(inside)]
        files[name] = "\n".join(lines) + "\n"
        window_doc = {"master": {"start_time": float(ta), "stop_time": float(tb), "step_size": step},
                      "fmus": {PLANT: table}, "inputs": [{"file": name, "fmu": PLANT}]}
        times = t[(t > ta + 1e-12) & (t <= tb + 1e-12)].tolist()
        runs.append({"label": f"window {len(runs) + 1}", "document": window_doc,
                     "record": {"signals": record[:len(s.measured)], "times": times}})
    return runs, files


def _estimates(estimate) -> list:
    """``estimate`` as Estimates: strings ``NAME=LO:HI[:START]``, or {name: (lo, hi) or (lo, hi, start)}."""
    if isinstance(estimate, dict):
        out = []
        for name, bounds in estimate.items():
            if not isinstance(bounds, (list, tuple)) or len(bounds) not in (2, 3):
                raise ScenarioError(f"estimate {name}: {bounds!r} must be (LO, HI) or (LO, HI, START)",
                                    argument="estimate")
            out.append(Estimate(name, float(bounds[0]), float(bounds[1]),
                                float(bounds[2]) if len(bounds) == 3 else None))
        return out
    return [parse_estimate(item) for item in estimate]


def prepare_fit(log, scenario=None, *, plant=None, plant_interface=None, estimate=(), method="closed_loop",
                window=0.5, noise=None, fmu_dir="build/fmus", scheme=None) -> FitProblem:
    """Check everything and build our FMUs the scenario names (see :func:`orchestrator.identify`)."""
    from ...fmi.files import read_fmu_file
    from ...system.load import load_scenario
    from ..prepare import built_fmus, with_choices
    from ..sweep.checks import check_fmus
    from ..sweep.runs import ship_files
    from ..tune.problem import local_document, scenario_path

    if method not in METHODS:
        raise ScenarioError(f"method {method!r} is not one we know: {', '.join(METHODS)}", argument="method")
    if not (isinstance(window, (int, float)) and window > 0):
        raise ScenarioError(f"window {window!r} must be a number of seconds > 0", argument="window")
    estimates = _estimates(estimate)
    if not estimates:
        raise ScenarioError("estimate: name at least one plant parameter to estimate (NAME=LO:HI)",
                            argument="estimate")
    path = scenario_path(scenario)
    chosen = with_choices(load_scenario(path), None, plant, plant_interface, scheme)
    source = str(path)
    if PLANT not in {s.name for s in chosen.fmus}:
        raise ScenarioError(f"{source}: no FMU instance 'plant': a fit estimates the parameters of the plant")
    for key in ("measured", "torque"):
        if key not in chosen.metrics:
            raise ScenarioError(f"{source}: [metrics] {key} is needed: it names the logged signal a fit compares")
    header = _header(log)
    built = built_fmus(fmu_dir, chosen)
    where = {s.name: Path(built[s.fmu]) if s.fmu in built else Path(s.fmu) for s in chosen.fmus}
    check_fmus(chosen, where)
    measured, torque = (_elements(chosen, where, chosen.metrics[k]) for k in ("measured", "torque"))
    omega = [m.replace(chosen.metrics["measured"], f"{PLANT}.omega", 1) for m in measured]
    omega = omega if all(o in header for o in omega) else []
    logged = read_log(log, measured + torque, omega)
    notes = []
    if method == "replay" and not omega:
        notes.append(f"{logged.path.name} has no {PLANT}.omega columns: replay restarts each window from rates "
                     f"differentiated from the angles")
    spec = chosen.fmu(PLANT)
    variables = {v.name: v for v in read_fmu_file(where[PLANT], spec.interface)[0].modelVariables}
    estimates = expand_estimates(estimates, variables, spec.parameters, f"the plant FMU ({where[PLANT].name})")
    start = chosen.start_time
    if method == "replay":     # the first window starts where the log does (on the step grid)
        start += math.ceil(max(float(logged.time[0]) - start, 0.0) / chosen.step_size - 1e-9) * chosen.step_size
    stop = min(chosen.stop_time, float(logged.time[-1]))
    stop = start + np.floor((stop - start) / chosen.step_size + 1e-9) * chosen.step_size
    if not stop > start:
        raise ScenarioError(f"{logged.path}: the log ends at {logged.time[-1]!r} s, before the scenario's first step")
    local = local_document(path, chosen)
    files, ship = ship_files(chosen, built, local)
    digest = hashlib.sha256(b"".join(hashlib.sha256(files[n]).digest() for n in sorted(files)))
    given = dict(noise or {})
    for key, sigma in given.items():
        if key not in DEFAULT_NOISE or isinstance(sigma, bool) or not isinstance(sigma, (int, float)) \
                or not (math.isfinite(sigma) and sigma > 0):
            raise ScenarioError(f"noise {key}={sigma!r}: give measured and torque noise levels > 0 (rad, N*m)",
                                argument="noise")
    if method == "replay" and window < chosen.step_size:
        raise ScenarioError(f"window {window!r} s is shorter than the scenario's step {chosen.step_size!r} s",
                            argument="window")
    return FitProblem(path, chosen, local, ship, files, digest.hexdigest(), logged, Signals(measured, torque, omega),
                      estimates, method, float(window), given, (start, float(stop)), notes)


def noise_levels(problem: FitProblem, estimated: dict = None) -> dict:
    """The noise levels a pass weights the residuals by: those given, else those ``estimated``, else the
    defaults."""
    return {k: problem.noise.get(k, (estimated or {}).get(k, DEFAULT_NOISE[k])) for k in DEFAULT_NOISE}
