"""The master algorithm: fixed-step co-simulation of FMUs connected by variable name.

At each communication point t_k = t0 + k h (from a step counter) the master first
reads the outputs that depend on no input (ModelStructure dependencies), then
goes through the FMUs in scenario order (Gauss-Seidel): it sets each FMU's inputs
from the latest outputs of their sources and re-reads the outputs of an FMU with
direct feedthrough, so the controller answers at t_k for inputs at t_k. Then it
records the row and steps every FMU over [t_k, t_k + h]. Every output of every
FMU is recorded at every communication point.
"""
from __future__ import annotations

import contextlib
import csv
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .fmu import Fmu, FmuError
from .scenario import CONTRACTS, Scenario, ScenarioError


class ContractError(ScenarioError):
    """An FMU lacks variables of its contract or has them with the wrong causality."""


class CosimError(RuntimeError):
    """The run stopped early; ``results`` holds what was recorded up to then."""

    def __init__(self, message: str, results: "Results"):
        super().__init__(message)
        self.results = results


@dataclass
class Results:
    """Recorded signals: ``time`` (s) and one column per ``instance.variable``."""

    names: list
    time: np.ndarray
    data: np.ndarray
    complete: bool = True
    error: str = ""
    wall_time_s: float = 0.0
    step_size_s: float = 0.0
    timing_s: dict = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"no recorded signal {name!r}") from None

    def vector(self, name: str) -> np.ndarray:
        """``name`` as one column, or ``name[1..n]`` stacked as (rows, n)."""
        if name in self.names:
            return self.column(name)[:, None]
        cols = [n for n in self.names if n.startswith(name + "[")]
        if not cols:
            raise KeyError(f"no recorded signal {name!r}")
        return np.stack([self.column(c) for c in cols], axis=1)

    def write_csv(self, path) -> Path:
        path = Path(path)
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["time"] + self.names)
            for t, row in zip(self.time, self.data):
                w.writerow([repr(float(t))] + [repr(float(v)) for v in row])
        return path


def check_contract(fmu: Fmu, contract: str) -> None:
    """Refuse an FMU that lacks a contract variable or has one with the wrong causality."""
    problems = []
    for name, causality in CONTRACTS[contract].items():
        var = fmu.variables.get(name)
        if var is None:
            problems.append(f"missing {causality} {name}")
        elif var.causality != causality:
            problems.append(f"{name} has causality {var.causality}, expected {causality}")
    if problems:
        raise ContractError(f"FMU '{fmu.name}' ({fmu.path.name}) does not meet the {contract} contract: "
                            + "; ".join(problems))


def _expand(fmu: Fmu, name: str) -> list:
    if name in fmu.variables:
        return [name]
    elements, i = [], 1
    while f"{name}[{i}]" in fmu.variables:
        elements.append(f"{name}[{i}]")
        i += 1
    if not elements:
        raise ScenarioError(f"FMU '{fmu.name}' ({fmu.path.name}) has no variable '{name}'")
    return elements


def _pairs(fmus: dict, pairs) -> list:
    out = []
    for a, b in pairs:
        (ia, va), (ib, vb) = a.split(".", 1), b.split(".", 1)
        ea, eb = _expand(fmus[ia], va), _expand(fmus[ib], vb)
        if len(ea) != len(eb):
            raise ScenarioError(f"cannot connect {a} ({len(ea)} values) to {b} ({len(eb)} values)")
        out.extend((ia, x, ib, y) for x, y in zip(ea, eb))
    return out


def _check_capabilities(specs, fmus, step: float):
    """Refuse what an FMU's capability flags forbid: another step than its fixed one,
    or a second instance of an FMU that allows one per process."""
    seen = {}
    for spec in specs:
        fmu = fmus[spec.name]
        fixed = fmu.md.defaultExperiment.stepSize if fmu.md.defaultExperiment is not None else None
        if not fmu.capability("canHandleVariableCommunicationStepSize") and fixed is not None:
            if abs(float(fixed) - step) > 1e-12 * step:
                raise ScenarioError(f"FMU '{spec.name}' ({fmu.path.name}) cannot handle a variable communication "
                                    f"step and declares stepSize = {fixed} s, but the master steps {step!r} s: "
                                    f"set [master].step_size = {fixed}")
        if fmu.capability("canBeInstantiatedOnlyOncePerProcess"):
            key = fmu.md.guid
            if key in seen:
                raise ScenarioError(f"FMU '{spec.name}' and '{seen[key]}' are the same FMU ({fmu.path.name}), "
                                    f"which can be instantiated only once per process")
            seen[key] = spec.name


@dataclass
class _Member:
    """One FMU in the loop: where its inputs come from and where its outputs go in the row."""

    fmu: Fmu
    input_names: list            #: its connected inputs
    sources: list                #: row position of the source of each input
    output_names: list           #: all its outputs, recorded
    offset: int                  #: position of its first output in the row
    feedthrough: bool            #: an output depends directly on a connected input
    read: object = None          #: set once instantiated: () -> list of outputs
    write: object = None         #: set once instantiated: (values) -> None


def _parameters(spec, step: float) -> dict:
    params = dict(spec.parameters)
    if spec.step_size_parameter:
        params[spec.step_size_parameter] = step
    return params


def _wire(scenario: Scenario, fmus: dict):
    """Check names and causalities and lay out the row; returns (members, initial links, names)."""
    order = [s.name for s in scenario.fmus]
    for spec in scenario.fmus:
        for key in _parameters(spec, scenario.step_size):
            if key not in fmus[spec.name].variables:
                raise ScenarioError(f"[fmus.{spec.name}.parameters].{key}: FMU '{spec.name}' "
                                    f"({fmus[spec.name].path.name}) has no variable '{key}'")
    links, initial = _pairs(fmus, scenario.connections), _pairs(fmus, scenario.initial)
    outputs = {i: [v.name for v in f.md.modelVariables if v.causality == "output"] for i, f in fmus.items()}
    for ia, x, ib, y in links + initial:
        if x not in outputs[ia]:
            raise ScenarioError(f"'{ia}.{x}' is not an output of FMU '{ia}'")
    for ia, x, ib, y in initial:
        if order.index(ia) >= order.index(ib):
            raise ScenarioError(f"initial connection {ia}.{x} -> {ib}.{y}: '{ia}' must come before '{ib}' in [fmus]")
    offsets, pos = {}, 0
    for i in order:
        offsets[i], pos = pos, pos + len(outputs[i])
    members = []
    for i in order:
        mine = [(y, offsets[ia] + outputs[ia].index(x)) for ia, x, ib, y in links if ib == i]
        # missing dependencies mean "depends on every input"
        feedthrough = bool(mine) and any(u.dependencies is None or u.dependencies for u in fmus[i].md.outputs)
        members.append(_Member(fmus[i], [y for y, _ in mine], [p for _, p in mine], outputs[i], offsets[i],
                               feedthrough))
    return members, initial, [f"{i}.{v}" for i in order for v in outputs[i]]


def _initialise(scenario: Scenario, fmus: dict, members, initial) -> None:
    """Instantiate, set parameters, then leave initialisation in order, applying initial links."""
    for spec in scenario.fmus:
        fmus[spec.name].instantiate(scenario.start_time, scenario.stop_time)
        for key, value in _parameters(spec, scenario.step_size).items():
            fmus[spec.name].set(key, value)
    for m in members:
        for ia, x, ib, y in initial:
            if ib == m.fmu.name:
                m.fmu.set(y, fmus[ia].get(x))
        m.fmu.exit_initialization()
        m.read = m.fmu.real_reader(m.fmu.refs(m.output_names))
        m.write = m.fmu.real_writer(m.fmu.refs(m.input_names)) if m.input_names else None


def _exchange(members, row: list, t: float, timing: dict, clock=_time.perf_counter) -> None:
    """Fill the row at the communication point t (s), in Gauss-Seidel order."""
    for m in members:  # outputs that depend on no input are final right after the step ...
        if not m.feedthrough:
            c0 = clock()
            row[m.offset:m.offset + len(m.output_names)] = m.read()
            timing[m.fmu.name] += clock() - c0
    for m in members:  # ... the others are read once their inputs are set at t
        if m.write is not None:
            c0 = clock()
            m.fmu.time = t
            m.write([row[p] for p in m.sources])
            if m.feedthrough:
                row[m.offset:m.offset + len(m.output_names)] = m.read()
            timing[m.fmu.name] += clock() - c0


def run(scenario: Scenario, fmu_paths: dict, progress=None) -> Results:
    """Run the scenario. ``fmu_paths`` maps built-in FMU names to files.

    Raises ScenarioError (before any FMU is instantiated) for wiring problems and
    CosimError, carrying the partial results, when an FMU fails or the run is
    interrupted. Every FMU is terminated and freed in all cases.
    """
    h, t0, n = scenario.step_size, scenario.start_time, scenario.steps
    with contextlib.ExitStack() as stack:
        fmus = {}
        for spec in scenario.fmus:
            fmus[spec.name] = stack.enter_context(Fmu(fmu_paths.get(spec.fmu, spec.fmu), spec.name))
            if spec.contract:
                check_contract(fmus[spec.name], spec.contract)
        _check_capabilities(scenario.fmus, fmus, h)
        members, initial, names = _wire(scenario, fmus)
        rows, times, timing = [], [], {i: 0.0 for i in fmus}
        row = [0.0] * len(names)
        clock = _time.perf_counter
        wall0, t = clock(), t0

        def results(complete: bool, message: str = "") -> Results:
            data = np.array(rows).reshape(len(rows), len(names))
            return Results(names, np.array(times), data, complete, message, clock() - wall0, h, timing)

        try:
            _initialise(scenario, fmus, members, initial)
            for k in range(n + 1):
                t = t0 + k * h
                _exchange(members, row, t, timing)
                rows.append(list(row))
                times.append(t)
                if k < n:
                    for m in members:
                        c0 = clock()
                        m.fmu.do_step(t, h)
                        timing[m.fmu.name] += clock() - c0
                if progress is not None:
                    progress(k, n)
        except FmuError as exc:
            raise CosimError(str(exc), results(False, str(exc))) from None
        except KeyboardInterrupt:
            message = f"run interrupted by the user at t = {t:.6g} s"
            raise CosimError(message, results(False, message)) from None
        return results(True)
