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


def run(scenario: Scenario, fmu_paths: dict, progress=None) -> Results:
    """Run the scenario. ``fmu_paths`` maps built-in FMU names to files.

    Raises ScenarioError (before any step) for wiring problems and CosimError,
    carrying the partial results, when an FMU fails or the run is interrupted.
    """
    h, t0, n = scenario.step_size, scenario.start_time, scenario.steps
    with contextlib.ExitStack() as stack:
        fmus = {}
        for spec in scenario.fmus:
            path = fmu_paths.get(spec.fmu, spec.fmu)
            fmus[spec.name] = stack.enter_context(Fmu(path, spec.name))
            if spec.contract:
                check_contract(fmus[spec.name], spec.contract)
        _check_capabilities(scenario.fmus, fmus, h)
        links = _pairs(fmus, scenario.connections)
        initial = _pairs(fmus, scenario.initial)
        order = [s.name for s in scenario.fmus]
        for spec in scenario.fmus:
            params = dict(spec.parameters)
            if spec.step_size_parameter:
                params[spec.step_size_parameter] = h
            for key in params:
                if key not in fmus[spec.name].variables:
                    raise ScenarioError(f"[fmus.{spec.name}.parameters].{key}: FMU '{spec.name}' "
                                        f"({fmus[spec.name].path.name}) has no variable '{key}'")
        outputs = {i: [v.name for v in f.md.modelVariables if v.causality == "output"] for i, f in fmus.items()}
        names = [f"{i}.{v}" for i in order for v in outputs[i]]
        offsets, pos = {}, 0
        for i in order:
            offsets[i] = pos
            pos += len(outputs[i])
        for ia, x, ib, y in links + initial:
            if x not in outputs[ia]:
                raise ScenarioError(f"'{ia}.{x}' is not an output of FMU '{ia}'")
        # per FMU: input value references, the row positions of their sources, and whether any
        # output depends directly on an input (missing dependencies: assume it does)
        plan = []
        for i in order:
            mine = [(y, offsets[ia] + outputs[ia].index(x)) for ia, x, ib, y in links if ib == i]
            feedthrough = any(u.dependencies is None or u.dependencies for u in fmus[i].md.outputs)
            plan.append((fmus[i], fmus[i].refs([y for y, _ in mine]), [p for _, p in mine],
                         fmus[i].refs(outputs[i]), offsets[i], len(outputs[i]), feedthrough and bool(mine)))
        rows, times = [], []
        wall0 = _time.perf_counter()
        t = t0
        timing = {i: 0.0 for i in order}
        try:
            for spec in scenario.fmus:
                fmu = fmus[spec.name]
                fmu.instantiate(t0, scenario.stop_time)
                params = dict(spec.parameters)
                if spec.step_size_parameter:
                    params[spec.step_size_parameter] = h
                for key, value in params.items():
                    fmu.set(key, value)
            for i in order:
                for ia, x, ib, y in initial:
                    if ib == i:
                        if order.index(ia) >= order.index(ib):
                            raise ScenarioError(f"initial connection {ia}.{x} -> {ib}.{y}: '{ia}' must come "
                                                f"before '{ib}' in [fmus]")
                        fmus[ib].set(y, fmus[ia].get(x))
                fmus[i].exit_initialization()
            row = [0.0] * pos
            clock = _time.perf_counter
            steps = [(fmu, fmu.real_writer(in_refs) if in_refs else None, sources, fmu.real_reader(out_refs),
                      off, count, feedthrough) for fmu, in_refs, sources, out_refs, off, count, feedthrough in plan]
            for k in range(n + 1):
                t = t0 + k * h
                # outputs that do not depend on inputs are final right after the step ...
                for fmu, write, sources, read, off, count, feedthrough in steps:
                    if not feedthrough:
                        c0 = clock()
                        row[off:off + count] = read()
                        timing[fmu.name] += clock() - c0
                # ... the others are read, in order, once their inputs are set at t_k
                for fmu, write, sources, read, off, count, feedthrough in steps:
                    if write is not None:
                        c0 = clock()
                        fmu.time = t
                        write([row[p] for p in sources])
                        if feedthrough:
                            row[off:off + count] = read()
                        timing[fmu.name] += clock() - c0
                rows.append(list(row))
                times.append(t)
                if k < n:
                    for fmu, *_ in steps:
                        c0 = clock()
                        fmu.do_step(t, h)
                        timing[fmu.name] += clock() - c0
                if progress is not None:
                    progress(k, n)
        except (FmuError, KeyboardInterrupt, ScenarioError) as exc:
            if isinstance(exc, ScenarioError) and not rows:
                raise
            message = (f"run interrupted by the user at t = {t:.6g} s" if isinstance(exc, KeyboardInterrupt)
                       else str(exc))
            results = Results(names, np.array(times), np.array(rows).reshape(len(rows), pos), False, message,
                              _time.perf_counter() - wall0, h, timing)
            raise CosimError(message, results) from None
        return Results(names, np.array(times), np.array(rows), True, "", _time.perf_counter() - wall0, h, timing)
