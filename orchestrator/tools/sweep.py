"""Parameter sweeps on Dask: many co-simulations of one scenario, one fresh process each.

A sweep spec (TOML) names a scenario and the FMU parameters to vary::

    scenario = "star.toml"            # optional, relative to this file; default the built-in star
    stop_time = 2.0                   # optional, s: overrides the scenario's [master].stop_time
    timeout = 120.0                   # optional, s: a run still going after this is stopped (a failed run)
    [grid]                            # full factorial over "instance.parameter" names
    "planner.mode"  = ["cartesian", "combined"]
    "planner.speed" = [0.06, 0.08, 0.10]
    [random]                          # optional: seeded samples added to the grid runs
    samples = 20
    seed = 1                          # numpy default_rng(seed); default 0
    "plant.payload" = { low = 0.0, high = 0.5 }        # a Real parameter, uniform on [low, high)
    "planner.samples_per_segment" = { choices = [5, 10, 20] }   # any type, one of the choices

The runs are the grid's full product (in the order of its keys, the last varying
fastest) followed by ``samples`` random runs. A run sets only its own swept
parameters; the others keep the scenario's values (else the FMU's start value),
and sweep.csv shows the value every run used.

Each run is one co-simulation in a fresh Python process (``python -m
orchestrator.tools.sweep SCENARIO OUT``, :func:`run_main`), started and waited for by a
Dask task (:func:`run_task`): a run that fails, or an FMU that crashes its process,
cannot touch another run or the worker, and pythonfmu loads its library afresh in
every run. The FMU files travel as bytes (scattered once to every worker), and the
task writes them and the run's scenario into a temporary folder of its own, so the
workers need the package installed but not our filesystem.

Only :func:`run_sweep` imports Dask (the ``sweep`` extra); the runner and
everything else here do not.
"""
from __future__ import annotations

import copy
import csv
import io
import itertools
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from fmus import BUILT_IN

from ..common.errors import ScenarioError
from ..cosim.master import CosimError
from ..common.process import leave, remove_folder, temporary_folder, write_file
from ..system.load import load_scenario
from ..system.scenario import DEFAULT_SCENARIO, parse_scenario, read_toml

SPEC_KEYS = ("scenario", "stop_time", "timeout", "grid", "random")
RANDOM_KEYS = ("samples", "seed")
CSV_NAME, PLOT_NAME, RUNS_DIR = "sweep.csv", "sweep.png", "runs"
PLOTTED = (("peak_tracking_error_rad", "peak tracking error [mrad]", 1e3),
           ("peak_torque_rate_Nm_per_s", "peak torque rate [N*m/s]", 1.0))
"""The metrics plotted against each swept parameter: (metric, axis label, scale); the largest joint's value."""


class SweepFailed(CosimError):
    """Some runs of a sweep failed (command line: exit status 1); every row was written all the same."""

    def __init__(self, message: str):
        super().__init__(message, None)


# ----------------------------------------------------------------------------------------------------------------
# the spec

@dataclass(frozen=True)
class Uniform:
    """A Real parameter drawn uniformly from [low, high)."""
    low: float
    high: float

    def draw(self, rng):
        return float(rng.uniform(self.low, self.high))


@dataclass(frozen=True)
class Choices:
    """A parameter of any type drawn from a list, each choice equally likely."""
    values: tuple

    def draw(self, rng):
        return self.values[int(rng.integers(len(self.values)))]


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _split_name(name, where: str) -> tuple:
    if not isinstance(name, str) or not re.fullmatch(r"[^.\s]+\.\S+", name):
        raise ScenarioError(f"{where}: {name!r} must be 'instance.parameter'")
    return tuple(name.split(".", 1))


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep spec; validated when built (errors name the file, key and value: :class:`ScenarioError`).

    ``grid``: ((name, (values...)), ...); ``random``: ((name, Uniform | Choices), ...);
    ``stop_time``, ``timeout`` in s (None: the scenario's stop time; no time limit).
    Names are "instance.parameter"; :meth:`check` checks them against the scenario and its FMUs.
    """
    scenario: Path
    grid: tuple = ()
    random: tuple = ()
    samples: int = 0
    seed: int = 0
    stop_time: float = None
    timeout: float = None
    source: str = "<spec>"

    def __post_init__(self):
        src = self.source
        for key in ("stop_time", "timeout"):
            value = getattr(self, key)
            if value is not None and (not _is_number(value) or not math.isfinite(value) or value <= 0):
                raise ScenarioError(f"{src}: {key} = {value!r} must be a number of seconds > 0")
        if not isinstance(self.samples, int) or isinstance(self.samples, bool) or self.samples < 0:
            raise ScenarioError(f"{src}: [random].samples = {self.samples!r} must be a whole number >= 0")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ScenarioError(f"{src}: [random].seed = {self.seed!r} must be a whole number >= 0")
        names = [n for n, _ in self.grid] + [n for n, _ in self.random]
        for name in names:
            _split_name(name, src)
        both = sorted({n for n, _ in self.grid} & {n for n, _ in self.random})
        if both:
            raise ScenarioError(f"{src}: {both} in both [grid] and [random]; sweep a parameter in one of them")
        for name, values in self.grid:
            if not isinstance(values, tuple) or not values:
                raise ScenarioError(f"{src}: [grid].{json.dumps(name)} = {values!r} must be a non-empty list")
        for name, law in self.random:
            if isinstance(law, Uniform):
                if not (_is_number(law.low) and _is_number(law.high) and math.isfinite(law.low)
                        and math.isfinite(law.high) and law.low < law.high):
                    raise ScenarioError(f"{src}: [random].{json.dumps(name)} = {{ low = {law.low!r}, high = "
                                        f"{law.high!r} }} needs finite numbers low < high")
            elif not isinstance(law, Choices) or not law.values:
                raise ScenarioError(f"{src}: [random].{json.dumps(name)} needs a non-empty list of choices")
        if self.random and not self.samples:
            raise ScenarioError(f"{src}: [random] lists parameters but samples = {self.samples!r}")
        if self.samples and not self.random:
            raise ScenarioError(f"{src}: [random].samples = {self.samples!r} but no parameter to draw")
        if not names:
            raise ScenarioError(f"{src}: nothing to sweep: give parameters in [grid] or [random]")

    @property
    def names(self) -> tuple:
        """Every swept parameter, grid first."""
        return tuple(n for n, _ in self.grid) + tuple(n for n, _ in self.random)

    @classmethod
    def load(cls, path) -> "SweepSpec":
        path = Path(path)
        return cls.parse(read_toml(path, "sweep spec"), str(path), path.parent)

    @classmethod
    def parse(cls, data: dict, source: str = "<spec>", base_dir: Path = None) -> "SweepSpec":
        unknown = sorted(set(data) - set(SPEC_KEYS))
        if unknown:
            raise ScenarioError(f"{source}: unknown key(s) {unknown}; allowed: {list(SPEC_KEYS)}")
        scenario = data.get("scenario")
        if scenario is None:
            path = DEFAULT_SCENARIO
        elif isinstance(scenario, str) and scenario:
            path = Path(scenario)
            if not path.is_absolute() and base_dir is not None:
                path = base_dir / path
        else:
            raise ScenarioError(f"{source}: scenario = {scenario!r} must be a path (relative to the spec)")
        grid, rand = data.get("grid", {}), data.get("random", {})
        for key, table in (("grid", grid), ("random", rand)):
            if not isinstance(table, dict):
                raise ScenarioError(f"{source}: [{key}] must be a table, got {table!r}")
        grid_items = []
        for name, values in grid.items():
            if not isinstance(values, list):
                raise ScenarioError(f"{source}: [grid].{json.dumps(name)} = {values!r} must be a list of values")
            grid_items.append((name, tuple(values)))
        laws = []
        for name, law in rand.items():
            if name in RANDOM_KEYS:
                continue
            if isinstance(law, dict) and set(law) == {"low", "high"}:
                laws.append((name, Uniform(law["low"], law["high"])))
            elif isinstance(law, dict) and set(law) == {"choices"} and isinstance(law["choices"], list):
                laws.append((name, Choices(tuple(law["choices"]))))
            else:
                raise ScenarioError(f"{source}: [random].{json.dumps(name)} = {law!r} must be {{ low = ..., "
                                    f"high = ... }} (a Real parameter) or {{ choices = [...] }}")
        return cls(path, tuple(grid_items), tuple(laws), rand.get("samples", 0), rand.get("seed", 0),
                   data.get("stop_time"), data.get("timeout"), source)


@dataclass(frozen=True)
class Run:
    """One run of a sweep: its index (from 0), "grid" or "random", and {name: value} of the swept parameters."""
    index: int
    sample: str
    values: dict


def expand(spec: SweepSpec) -> list:
    """The runs: the grid's full product (the last key varying fastest), then the seeded random samples,
    each drawing its parameters in the spec's order from ``numpy.random.default_rng(seed)``."""
    import numpy as np

    runs = []
    if spec.grid:
        names = [n for n, _ in spec.grid]
        for combo in itertools.product(*(values for _, values in spec.grid)):
            runs.append(Run(len(runs), "grid", dict(zip(names, combo))))
    rng = np.random.default_rng(spec.seed)
    for _ in range(spec.samples):
        runs.append(Run(len(runs), "random", {name: law.draw(rng) for name, law in spec.random}))
    return runs


# ----------------------------------------------------------------------------------------------------------------
# the scenario of each run

_TYPES = {"Real": "a number", "Integer": "a whole number", "Enumeration": "a whole number",
          "Boolean": "true or false", "String": "a string"}


def _fits(kind: str, value) -> bool:
    if kind == "Real":
        return _is_number(value)
    if kind in ("Integer", "Enumeration"):
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "Boolean":
        return isinstance(value, bool)
    return isinstance(value, str)


def _start_value(var):
    """A model variable's start value as Python (None when it has none)."""
    start = var.start
    if start is None:
        return None
    if var.type == "Real":
        return float(start)
    if var.type in ("Integer", "Enumeration"):
        return int(start)
    if var.type == "Boolean":
        return str(start).lower() in ("true", "1")
    return start


def check(spec: SweepSpec, scenario, fmu_files: dict) -> tuple:
    """Check every swept name and value against the scenario and its FMUs' model descriptions, before any run.

    ``fmu_files``: {instance: FMU path}. Returns ({name: the value a run that does not sweep it uses},
    {name: its FMI type}). Raises :class:`ScenarioError` naming the parameter.
    """
    from ..fmi.files import read_fmu_file

    instances = {s.name: s for s in scenario.fmus}
    variables, base, kinds = {}, {}, {}
    for name in spec.names:
        instance, parameter = _split_name(name, spec.source)
        if instance not in instances:
            raise ScenarioError(f"{spec.source}: {name!r}: the scenario {scenario.source} has no FMU instance "
                                f"{instance!r} (it has {sorted(instances)})")
        if instance not in variables:
            md = read_fmu_file(fmu_files[instance], instances[instance].interface)[0]
            variables[instance] = {v.name: v for v in md.modelVariables}
        var = variables[instance].get(parameter)
        if var is None:
            raise ScenarioError(f"{spec.source}: {name!r}: the FMU of instance {instance!r} "
                                f"({Path(fmu_files[instance]).name}) has no variable {parameter!r}")
        if var.causality != "parameter":
            raise ScenarioError(f"{spec.source}: {name!r} is not a parameter of its FMU (causality "
                                f"{var.causality!r}); a sweep sets parameters only")
        table = "grid" if name in dict(spec.grid) else "random"
        law = dict(spec.grid).get(name) or dict(spec.random)[name]
        if isinstance(law, Uniform) and var.type != "Real":
            raise ScenarioError(f"{spec.source}: [random].{json.dumps(name)}: {{ low, high }} is for Real "
                                f"parameters; {name!r} is {var.type}: use {{ choices = [...] }}")
        values = law if isinstance(law, tuple) else law.values if isinstance(law, Choices) else ()
        for value in values:
            if not _fits(var.type, value):
                raise ScenarioError(f"{spec.source}: [{table}].{json.dumps(name)}: {value!r} does not fit the "
                                    f"{var.type} parameter {name!r} (give {_TYPES.get(var.type, 'a value')})")
        own = instances[instance].parameters
        base[name] = own[parameter] if parameter in own else _start_value(var)
        kinds[name] = var.type
    return base, kinds


def check_fmus(scenario, fmu_files: dict) -> None:
    """Before any run, rather than the same refusal in every run: each FMU file (``fmu_files``: {instance: path})
    is one this machine can use (:func:`orchestrator.fmi.files.read_fmu_file`: FmuFileError), and each parameter the
    scenario sets by the FMU variable's own name fits that variable's type (a boolean for a Real, inf for an
    Integer do not: ScenarioError naming the file, the key and the value). Names a port map translates are
    left to the runs."""
    from ..fmi.files import read_fmu_file
    from ..fmi.values import coerce

    for spec in scenario.fmus:
        variables = {v.name: v for v in read_fmu_file(fmu_files[spec.name], spec.interface)[0].modelVariables}
        for key, value in spec.parameters.items():
            var = variables.get(key)
            if var is not None and key.split("[", 1)[0] not in spec.ports:
                coerce(var.type, value, f"{scenario.source}: [fmus.{spec.name}.parameters].{key}")


def _document(scenario_path: Path) -> dict:
    """The scenario file as data (already checked by load_scenario), FMU paths made absolute."""
    doc = read_toml(scenario_path, "scenario file")
    for table in doc.get("fmus", {}).values():
        fmu = table.get("fmu")
        if fmu not in BUILT_IN and not Path(fmu).is_absolute():
            table["fmu"] = str((Path(scenario_path).parent / fmu).resolve())
    return doc


def run_document(base: dict, run: Run, stop_time=None) -> dict:
    """The scenario document of one run: ``base`` with the run's values under [fmus.<instance>.parameters]."""
    doc = copy.deepcopy(base)
    for name, value in run.values.items():
        instance, parameter = name.split(".", 1)
        doc["fmus"][instance].setdefault("parameters", {})[parameter] = value
    if stop_time is not None:
        doc.setdefault("master", {})["stop_time"] = float(stop_time)
    return doc


_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _key(k: str) -> str:
    return k if _BARE.fullmatch(k) else _string(k)


def _string(s: str) -> str:
    return json.dumps(s).replace("\x7f", "\\u007f")   # JSON's escapes are TOML's; TOML also escapes DEL


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} ({type(v).__name__}) as TOML")


def toml_text(doc: dict) -> str:
    """``doc`` (what tomllib gives: tables, arrays, strings, numbers, booleans) as TOML text;
    tomllib.loads(toml_text(doc)) == doc. Arrays of tables are written inline."""
    lines = []

    def table(d: dict, path: list):
        if path:
            lines.append("[" + ".".join(_key(p) for p in path) + "]")
        for k, v in d.items():
            if not isinstance(v, dict):
                lines.append(f"{_key(k)} = {_value(v)}")
        for k, v in d.items():
            if isinstance(v, dict):
                table(v, path + [k])

    table(doc, [])
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------------------------------------------
# one run: the Dask task and the process it starts

def _one_line(text: str) -> str:
    """A run's error as one line: the first line of the message, and the FMU's own first error, if logged."""
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    if not lines:
        return ""
    logged = next((ln for ln in lines[1:] if ln.startswith(("[ERROR]", "[FATAL]"))), None)
    return lines[0] + (f" -- {logged.split(']', 1)[1].strip()}" if logged else "")


def _crash(code: int, stderr: str) -> str:
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        what = f"the run's process was killed by {name}"
    else:
        what = f"the run's process exited with status {code}"
    tail = [ln.strip() for ln in stderr.splitlines() if ln.strip() and not ln.startswith("run [")]
    return what + (f": {tail[-1]}" if tail else "")


def run_task(index: int, document: dict, fmus: dict, timeout=None) -> dict:
    """The Dask task of one run: write the FMUs (``fmus``: {file name: bytes}) and the run's scenario
    (``document``: built-in FMUs by name, other FMUs by file name) into a temporary folder of its own,
    run ``python -m orchestrator.tools.sweep`` there and wait for it (at most ``timeout`` s), then remove the folder.

    Returns {"index", "exit_code", "status" ("ok" or the one-line error), "metrics" (metrics.json, or None),
    "wall_time_s" (the whole run: process start to exit), "host"}. Never raises for a failed run.
    """
    import socket

    folder = Path(temporary_folder(f"delta-sweep-{index}-"))
    try:
        for name, data in fmus.items():
            (folder / name).write_bytes(data)
        scenario = folder / "scenario.toml"
        scenario.write_text(toml_text(document))
        out = folder / "out"
        cmd = [sys.executable, "-m", __spec__.name, str(scenario), str(out)]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, cwd=folder, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                                  timeout=timeout)
            code, stderr = proc.returncode, proc.stderr
        except subprocess.TimeoutExpired:   # subprocess.run has killed it
            code, stderr = None, ""
        wall = time.perf_counter() - t0
        metrics = None
        if code is None:
            status = f"timed out: still running after {timeout:g} s, stopped"
        elif code == 0 and (out / "metrics.json").is_file():
            status, metrics = "ok", json.loads((out / "metrics.json").read_text())
        elif (out / "error.txt").is_file():
            status = _one_line((out / "error.txt").read_text()) or _crash(code, stderr)
        else:
            status = _crash(code, stderr)
        if code == 0 and status != "ok":
            code = 1
        return {"index": index, "exit_code": code, "status": status, "metrics": metrics, "wall_time_s": wall,
                "host": socket.gethostname()}
    finally:
        remove_folder(str(folder))


def run_main(argv=None) -> int:
    """The run's process: ``python -m orchestrator.tools.sweep SCENARIO OUT``; our FMUs are ``<name>.fmu`` beside SCENARIO.

    Writes OUT/metrics.json (exit 0), or OUT/error.txt: 1 the co-simulation failed, 2 the scenario or an FMU
    was refused, 130 interrupted. Metrics as ``delta-cosim run`` computes them; no plots, and results.csv
    keeps the first and last rows only (the metrics use every step).
    """
    from .run_folder import run_into_folder
    from ..common.errors import FmuFileError

    scenario_path, out = (sys.argv[1:] if argv is None else argv)
    out = Path(out)
    try:
        scenario = load_scenario(scenario_path)
        paths = {name: Path(scenario_path).parent / f"{name}.fmu" for name in scenario.built_in}
        run_into_folder(scenario, paths, out, "run", scenario.stop_time - scenario.start_time, plots=False)
    except CosimError as exc:   # run_into_folder wrote error.txt
        return 130 if exc.interrupted else 1
    except (ScenarioError, FmuFileError, FileNotFoundError) as exc:
        out.mkdir(parents=True, exist_ok=True)
        write_file(out / "error.txt", f"{exc}\n")
        return 2
    except KeyboardInterrupt:
        return 130
    return 0


# ----------------------------------------------------------------------------------------------------------------
# the results

def flatten_metrics(metrics: dict) -> dict:
    """metrics.json as columns: lists as ``<metric>[1]``..., tables as ``<metric>.<key>``; its ``wall_time_s``
    (the co-simulation loop's) as ``cosim_wall_time_s``, since the sweep's ``wall_time_s`` is the whole run's;
    ``stopped_by`` as ``stopped_at_s``, the time an FMU ended the run (empty when none did)."""
    out = {}
    for key, value in metrics.items():
        if key == "stopped_by":
            out["stopped_at_s"] = value["time"] if value else None
            continue
        key = "cosim_wall_time_s" if key == "wall_time_s" else key
        if isinstance(value, list):
            out.update({f"{key}[{i + 1}]": v for i, v in enumerate(value)})
        elif isinstance(value, dict):
            out.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            out[key] = value
    return out


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) else str(v)


class SweepTable:
    """The rows of a sweep (sweep.csv): rewritten whole, ordered by run index, each time a run finishes,
    so every finished run is on disk at once and the file is never half written."""

    FIXED = ("run", "sample")

    def __init__(self, path: Path, names: tuple, base: dict):
        self.path, self.names, self.base = Path(path), tuple(names), dict(base)
        self.rows, self.metric_columns = {}, {}

    def add(self, run: Run, result: dict) -> None:
        metrics = flatten_metrics(result["metrics"]) if result.get("metrics") else {}
        self.metric_columns.update(dict.fromkeys(metrics))
        values = {n: run.values.get(n, self.base.get(n)) for n in self.names}
        self.rows[run.index] = {"run": run.index, "sample": run.sample, **values, "status": result["status"],
                                "exit_code": result["exit_code"], "wall_time_s": result["wall_time_s"], **metrics}
        self.write()

    @property
    def columns(self) -> list:
        return [*self.FIXED, *self.names, "status", "exit_code", "wall_time_s", *self.metric_columns]

    def write(self) -> None:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        columns = self.columns
        w.writerow(columns)
        for index in sorted(self.rows):
            w.writerow([_cell(self.rows[index].get(c)) for c in columns])
        write_file(self.path, buf.getvalue())

    @property
    def failed(self) -> list:
        return [r for r in self.rows.values() if r["status"] != "ok"]


def sweep_plot(table: SweepTable, kinds: dict, path: Path) -> Path:
    """Peak tracking error and peak torque rate (largest joint) of the runs that ended ok, against each swept
    parameter: numeric parameters as a scatter (log scale when they span more than two decades), the others
    as categories. Failed runs are red crosses along the bottom, at their parameter value."""
    from matplotlib.transforms import blended_transform_factory

    from ..outputs.plots import pyplot, save_figure

    plt = pyplot()
    names = list(table.names)
    rows_all = [r for _, r in sorted(table.rows.items())]
    fig, axes = plt.subplots(len(PLOTTED), len(names), figsize=(3.6 * len(names) + 0.6, 6.0), squeeze=False)
    for col, name in enumerate(names):
        numeric = kinds.get(name) in ("Real", "Integer", "Enumeration")
        rows = [r for r in rows_all if r.get(name) is not None]
        labels = list(dict.fromkeys(_cell(r[name]) for r in rows))
        x_of = (lambda r: float(r[name])) if numeric else (lambda r: labels.index(_cell(r[name])))
        ok, bad = [r for r in rows if r["status"] == "ok"], [r for r in rows if r["status"] != "ok"]
        xs = [x_of(r) for r in rows]
        log = numeric and xs and min(xs) > 0 and max(xs) > 100 * min(xs)
        for row, (metric, label, scale) in enumerate(PLOTTED):
            ax = axes[row][col]
            y = [max(r[k] for k in r if k.startswith(metric + "[")) * scale for r in ok]
            if ok:
                ax.scatter([x_of(r) for r in ok], y, s=18, alpha=0.8, label="ok")
            if bad:
                ax.scatter([x_of(r) for r in bad], [0.03] * len(bad), marker="x", color="tab:red", s=30,
                           transform=blended_transform_factory(ax.transData, ax.transAxes), label="failed")
            if log:
                ax.set_xscale("log")
                ax.set_xlim(min(xs) / 1.6, max(xs) * 1.6)
            elif numeric and xs:   # by hand: the crosses are not in the data limits
                lo, hi = min(xs), max(xs)
                pad = 0.08 * (hi - lo) or 0.1 * abs(lo) or 1.0
                ax.set_xlim(lo - pad, hi + pad)
            if not numeric:
                ax.set_xticks(range(len(labels)), labels)
                ax.set_xlim(-0.5, max(len(labels), 1) - 0.5)
            ax.grid(True, alpha=0.3)
            if col == 0:
                ax.set_ylabel(label)
            if row == len(PLOTTED) - 1:
                ax.set_xlabel(name)
    failed = len(table.failed)
    fig.suptitle(f"Sweep: {len(rows_all) - failed} runs ok" +
                 (f", {failed} failed (red crosses)" if failed else ""))
    return save_figure(fig, path)


class SweepProgress:
    """Runs done / total on stderr, in the style of :class:`orchestrator.outputs.progress.Progress`; each failure on a line."""

    def __init__(self, total: int, stream=None):
        from ..outputs.progress import Progress

        self.bar = Progress("sweep", stream)
        self.total, self.done, self.failed = total, 0, 0

    def __call__(self, index: int, status: str) -> None:
        bar = self.bar
        self.done += 1
        if status != "ok":
            self.failed += 1
            bar.stream.write(("\n" if bar.every == 1 else "") + f"sweep: run {index} failed: {status}\n")
            bar.shown = -1   # redraw the bar below the failure
        pct = 100 * self.done // max(self.total, 1)
        if pct // bar.every == bar.shown // bar.every and self.done != self.total:
            return
        bar.shown = pct
        line = (f"sweep [{'#' * (pct // 4)}{'-' * (25 - pct // 4)}] {pct:3d}% run {self.done}/{self.total}"
                f"{f', {self.failed} failed' if self.failed else ''} {time.perf_counter() - bar.t0:5.1f} s")
        end = "\n" if self.done == self.total or bar.every != 1 else ""
        bar.stream.write(("\r" if bar.every == 1 else "") + line + end)
        bar.stream.flush()


# ----------------------------------------------------------------------------------------------------------------
# the sweep

@dataclass(frozen=True)
class Prepared:
    """Everything a sweep needs before it starts: its runs, their scenario documents and the FMU files' bytes."""
    spec: SweepSpec
    runs: list
    documents: list        #: per run, FMUs named as on this machine (built-in names, absolute paths)
    shipped: list          #: per run, FMUs named as the task writes them
    fmus: dict             #: {file name: bytes}
    base: dict             #: {name: the value a run that does not sweep it uses}
    kinds: dict            #: {name: its FMI type}


def prepare(spec: SweepSpec, fmu_dir) -> Prepared:
    """Build our FMUs, check the spec against the scenario and the FMUs, and make every run's scenario
    (each one parsed as a scenario, so a bad one stops the sweep before any run)."""
    from .prepare import built_fmus
    from ..system.reading import scenario_kind
    from ..system.load import load_scenario
    from ..system.documents import scenario_document

    scenario = load_scenario(spec.scenario)    # a TOML file, an SSP archive or an OSP system structure
    built = built_fmus(fmu_dir, scenario)
    where = {s.name: Path(built[s.fmu]) if s.fmu in built else Path(s.fmu) for s in scenario.fmus}
    check_fmus(scenario, where)
    base, kinds = check(spec, scenario, where)
    local = _document(spec.scenario) if scenario_kind(spec.scenario) == "toml" else scenario_document(scenario)
    files, shipped_name = {}, {}
    for spec_ in scenario.fmus:
        if spec_.fmu in BUILT_IN:
            files[f"{spec_.fmu}.fmu"] = Path(built[spec_.fmu]).read_bytes()
        elif spec_.fmu not in shipped_name:
            shipped_name[spec_.fmu] = f"file{len(shipped_name) + 1}_{Path(spec_.fmu).name}"
            files[shipped_name[spec_.fmu]] = Path(spec_.fmu).read_bytes()
    shipped_base = copy.deepcopy(local)
    for name, table in shipped_base["fmus"].items():
        path = scenario.fmu(name).fmu
        if path in shipped_name:
            table["fmu"] = shipped_name[path]
    runs = [Run(r.index, r.sample, {n: float(v) if kinds[n] == "Real" else v for n, v in r.values.items()})
            for r in expand(spec)]   # a Real given as 1 is 1.0
    documents, shipped = [], []
    for run in runs:
        doc = run_document(local, run, spec.stop_time)
        parse_scenario(doc, f"{spec.source}: run {run.index} ({_describe(run)})",
                       Path(spec.scenario).parent)
        documents.append(doc)
        shipped.append(run_document(shipped_base, run, spec.stop_time))
    return Prepared(spec, runs, documents, shipped, files, base, kinds)


def _describe(run: Run) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in run.values.items())


def default_workers() -> int:
    """The machine's cores (as Dask counts them: CPU affinity and cgroup quotas included)."""
    from dask.system import CPU_COUNT

    return CPU_COUNT


def run_sweep(prepared: Prepared, out_dir, workers=None, scheduler=None, stream=None) -> SweepTable:
    """Run every run on Dask and write sweep.csv (as runs finish), runs/<index>.toml and sweep.png into ``out_dir``.

    ``scheduler``: the address of an existing Dask cluster (tcp://host:8786); else a LocalCluster of
    ``workers`` single-thread workers (default: the cores) in this process. Threads, not processes: a task
    only waits for the run's own process, so in-process workers start at once and isolate nothing less.
    """
    import logging

    from distributed import Client, LocalCluster, as_completed

    if scheduler:   # connect first: a scheduler that is not there is refused before anything is written
        cluster = None
        try:
            client = Client(scheduler)
        except (OSError, ValueError) as exc:   # includes the time-out of distributed.comm.timeouts.connect
            raise ScenarioError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there: {exc}") from None
    else:
        cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=False,
                               dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    try:
        out = Path(out_dir)
        (out / RUNS_DIR).mkdir(parents=True, exist_ok=True)
        width = len(str(max(len(prepared.runs) - 1, 0)))
        for run, doc in zip(prepared.runs, prepared.documents):
            write_file(out / RUNS_DIR / f"{run.index:0{width}d}.toml", toml_text(doc))
        table = SweepTable(out / CSV_NAME, prepared.spec.names, prepared.base)
        table.write()
        progress = SweepProgress(len(prepared.runs), stream)
        [fmus] = client.scatter([prepared.fmus], broadcast=True)
        futures = {client.submit(run_task, run.index, doc, fmus, prepared.spec.timeout, pure=False,
                                 key=f"delta-cosim-run-{run.index}-{os.getpid()}-{time.time_ns()}"): run
                   for run, doc in zip(prepared.runs, prepared.shipped)}
        for future in as_completed(futures):
            run = futures[future]
            try:
                result = future.result()
            except Exception as exc:   # the task itself failed (e.g. its worker died, or lacks our package)
                message = " ".join(str(exc).split()) or type(exc).__name__
                result = {"status": f"the Dask task failed: {type(exc).__name__}: {message}", "exit_code": None,
                          "metrics": None, "wall_time_s": None}
            table.add(run, result)
            progress(run.index, result["status"])
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    sweep_plot(table, prepared.kinds, out / PLOT_NAME)
    return table


if __name__ == "__main__":
    leave(run_main())
