"""The Modelica Reference FMUs through ``delta-cosim run``, compared with fmpy's ``simulate_fmu``.

One home for the conformance logic, used by tests/conformance/test_reference_fmus.py and by
benchmarks/conformance.py (the table in docs/conformance.md).

The FMUs are test data from outside the project: they are found only through the environment
variable ``REFERENCE_FMUS``, a folder laid out like the Reference-FMUs release
(``fmi2/*.fmu``, ``fmi3/*.fmu``, ``expected/<Model>_out.csv``, ``expected/Feedthrough_in.csv``), and
``fmi1/cs/*.fmu``, ``fmi1/me/*.fmu``: FMI 1.0 has one file per interface (issue 25).

A *case* is one FMU file and one interface it offers (co-simulation or model exchange); fmpy
0.3.32 runs 37 of them: 26 in FMI 2.0 and 3.0, 11 in FMI 1.0 (Resource has no FMI 1.0 model exchange
build). Out of scope: Roberts (a DAE) and Clocks (Scheduled Execution only,
which ``delta-cosim run`` must refuse with exit 2).

The grid (issue 14): start = DefaultExperiment startTime else 0 s; stop = its stopTime else
start + 1 s; step = its stepSize else (stop - start) / 500; communication points
t_k = start + k * step, k = 0..n. fmpy is given exactly that grid (``start_time``, ``stop_time``,
``output_interval`` = step), so its rows at the grid are computed with the same expression
(``start_time + (n_steps + 1) * output_interval`` in fmpy.simulation).

Tolerances (b is fmpy's value, a ours, at the same grid time):

- integer, Enumeration and Boolean outputs: exactly equal, in both interfaces;
- co-simulation, floating-point outputs: ``|a - b| <= 1e-9 * max(1, |b|)`` (numpy's ``isclose``
  with rtol = atol = 1e-9: relative for |b| >= 1, absolute 1e-9 in the signal's unit below);
- model exchange (CVode at relative tolerance 1e-8 on both sides), floating-point outputs:
  ``|a - b| <= 1e-5 * R`` with R the signal's range over fmpy's run (max - min over all its rows),
  floored at ``1e-3 * max(1, max |b|)`` so that a constant signal gets a finite tolerance; b is
  fmpy's *last* row at that time, which is the row after any event there.

The "difference" reported for a signal is the normalised one: ``|a - b| / max(1, |b|)`` (CS) or
``|a - b| / R`` (ME), so a case agrees when its largest difference is at most its tolerance.
"""
from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ENV = "REFERENCE_FMUS"
SKIP_REASON = (f"{ENV} is unset: the Modelica Reference FMUs (test data from outside, the release zip of "
               "github.com/modelica/Reference-FMUs unpacked as fmi2/, fmi3/, expected/) are found only "
               f"through it; .ci/run sets {ENV}")

INSTANCE = "m"
"""The instance name of ``delta-cosim run FILE.fmu``: columns are ``m.<name>``."""
CS_TOL = 1e-9
"""Co-simulation: |a - b| <= CS_TOL * max(1, |b|) for floating-point outputs."""
ME_TOL = 1e-5
"""Model exchange: |a - b| <= ME_TOL * (the signal's range over fmpy's run, floored)."""
ME_RELATIVE_TOLERANCE = 1e-8
"""CVode's relative tolerance on both sides (our --tolerance default, fmpy's relative_tolerance)."""
ME_RANGE_FLOOR = 1e-3
"""A signal's range is floored at ME_RANGE_FLOOR * max(1, max |b|) (constant signals)."""
GRID_SLACK = 1e-9
"""A row belongs to grid point t_k when |t - t_k| <= GRID_SLACK * step."""
INT53 = 2 ** 53
"""fmpy reads input files through float64: integers of the Feedthrough comparison stay within +-2^53."""
CLI_TIMEOUT = 300.0
"""s: one ``delta-cosim run`` of a Reference FMU takes 1-2 s; this only catches a hang."""

INTERFACES = ("co_simulation", "model_exchange")
FMPY_TYPE = {"co_simulation": "CoSimulation", "model_exchange": "ModelExchange"}
OUT_OF_SCOPE = {"Roberts": "a DAE (fmpy's simulate_fmu does not finish it), out of scope of issue 14"}
MODELS = {"fmi2": ("BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "VanDerPol"),
          "fmi3": ("BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "StateSpace", "VanDerPol")}
"""The models fmpy 0.3.32 runs in both interfaces: 6 x 2 + 7 x 2 = 26 cases."""
FMI1_MODELS = {"co_simulation": ("BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "VanDerPol"),
               "model_exchange": ("BouncingBall", "Dahlquist", "Feedthrough", "Stair", "VanDerPol")}
"""The FMI 1.0 builds, one file per interface (fmi1/cs, fmi1/me): 6 + 5 = 11 cases."""
FMI1_FOLDERS = {"co_simulation": "cs", "model_exchange": "me"}
EXPECTED_CASE_IDS = (tuple(f"{v}/{m}/{i}" for v, ms in MODELS.items() for m in ms for i in INTERFACES)
                     + tuple(f"fmi1/{m}/{i}" for i, ms in FMI1_MODELS.items() for m in ms))
STOPPING = {"Stair": 9.0}
"""Models that ask to terminate, and when (s): Stair at 9 s, in FMI 2 and 3, CS and ME, and in FMI 1.0 ME.
An FMI 1.0 slave cannot ask (FMI 1.0 has no fmiTerminated status): its Stair runs on to the stop time,
its counter held at 10 (the FMU logs an error at the 10 s event and returns fmiOK), in fmpy as in ours."""

FLOAT_TYPES = {"Real", "Float32", "Float64"}
INT_TYPES = {"Integer", "Enumeration", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64"}
TEXT_TYPES = {"String", "Binary"}
"""fmpy records no String or Binary outputs: these columns are checked elsewhere (start values, inputs)."""


# --- cases and grids -------------------------------------------------------------------------

def reference_root() -> Path | None:
    """The folder ``$REFERENCE_FMUS`` (made absolute), or None where it is unset or empty."""
    value = os.environ.get(ENV, "").strip()
    return Path(value).resolve() if value else None     # the runs start in folders of their own


@dataclass(frozen=True)
class Case:
    """One FMU file in one interface (``co_simulation`` or ``model_exchange``)."""
    fmi: str            # "fmi1", "fmi2" or "fmi3"
    model: str          # "BouncingBall", ...
    interface: str
    path: Path

    @property
    def id(self) -> str:
        return f"{self.fmi}/{self.model}/{self.interface}"

    @property
    def me(self) -> bool:
        return self.interface == "model_exchange"

    @property
    def stops_at(self) -> float | None:
        """The time (s) the model asks to terminate, or None when it runs to its stop time."""
        if self.fmi == "fmi1" and not self.me:
            return None
        return STOPPING.get(self.model)

    @property
    def needs_input(self) -> bool:
        return self.model == "Feedthrough"


def _model_description(path: Path):
    from fmpy import read_model_description
    return read_model_description(str(path), validate=False)


def cases(root: Path) -> list[Case]:
    """Every model x interface case under ``root`` that fmpy's simulate_fmu runs, sorted by id.

    An FMU offering neither co-simulation nor model exchange (Clocks: Scheduled Execution only) is
    no case (see :func:`refused`), nor is a model of OUT_OF_SCOPE."""
    found = []
    folders = [("fmi2", Path(root) / "fmi2"), ("fmi3", Path(root) / "fmi3")]
    folders += [("fmi1", Path(root) / "fmi1" / f) for f in FMI1_FOLDERS.values()]
    for fmi, folder in folders:
        for path in sorted(folder.glob("*.fmu")):
            if path.stem in OUT_OF_SCOPE:
                continue
            md = _model_description(path)
            for interface, offered in zip(INTERFACES, (md.coSimulation, md.modelExchange)):
                if offered is not None:
                    found.append(Case(fmi, path.stem, interface, path))
    return sorted(found, key=lambda c: c.id)


def refused(root: Path) -> list[Path]:
    """The FMUs under ``root`` that offer only Scheduled Execution (fmi3/Clocks.fmu)."""
    out = []
    for path in sorted((Path(root) / "fmi3").glob("*.fmu")):
        md = _model_description(path)
        if md.coSimulation is None and md.modelExchange is None:
            out.append(path)
    return out


@dataclass(frozen=True)
class Grid:
    """The communication points t_k = start + k * step (s), k = 0..n."""
    start: float
    stop: float
    step: float

    @property
    def n(self) -> int:
        return int(round((self.stop - self.start) / self.step))

    def times(self) -> np.ndarray:
        return self.start + np.arange(self.n + 1) * self.step


def default_grid(path: Path) -> Grid:
    """The grid of ``delta-cosim run FILE.fmu`` without --stop-time/--step-size (issue 14, part 4)."""
    exp = _model_description(path).defaultExperiment
    start = float(exp.startTime) if exp is not None and exp.startTime is not None else 0.0
    stop = float(exp.stopTime) if exp is not None and exp.stopTime is not None else start + 1.0
    step = float(exp.stepSize) if exp is not None and exp.stepSize is not None else (stop - start) / 500
    return Grid(start, stop, step)


# --- columns ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class Column:
    """One results.csv column of an output: ``m.y`` or ``m.y[1]`` / ``m.A[1,2]`` (1-based, row-major)."""
    name: str           # the header, e.g. "m.y[2]"
    variable: str       # the model variable, e.g. "y"
    type: str           # the model variable's type, e.g. "Float64"
    index: tuple = ()   # 0-based index into the variable's shape, () for a scalar


def output_columns(path: Path) -> list[Column]:
    """The columns ``delta-cosim run`` writes after ``time``: one per output, one per array element."""
    cols = []
    for v in _model_description(path).modelVariables:
        if v.causality != "output":
            continue
        shape = tuple(v.shape or ())
        if not shape:
            cols.append(Column(f"{INSTANCE}.{v.name}", v.name, v.type))
            continue
        for idx in np.ndindex(*shape):          # C order: row-major
            label = ",".join(str(i + 1) for i in idx)
            cols.append(Column(f"{INSTANCE}.{v.name}[{label}]", v.name, v.type, tuple(idx)))
    return cols


def parse_cell(text: str, type_: str):
    """A results.csv cell read by the output's type: int() for integers and Booleans (0/1), float() for
    Float32/Float64, the text itself for String and Binary (hex)."""
    if type_ in INT_TYPES or type_ == "Boolean":
        return int(text)
    if type_ in FLOAT_TYPES:
        return float(text)
    return text


@dataclass
class Results:
    """Our results.csv: the header, the times (s), the raw cells and the typed values per column."""
    header: list
    times: np.ndarray
    raw: dict           # column name -> list of str
    values: dict        # column name -> list of int / float / str


def read_results(csv_path: Path, fmu_path: Path) -> Results:
    """Read results.csv with the csv module, each column by its output's type (integers exactly)."""
    types = {c.name: c.type for c in output_columns(fmu_path)}
    with open(csv_path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = [row for row in reader if row]
    raw = {name: [row[j] for row in rows] for j, name in enumerate(header)}
    values = {}
    for name, cells in raw.items():
        if name == "time":
            values[name] = [float(c) for c in cells]
        elif name in types:
            values[name] = [parse_cell(c, types[name]) for c in cells]
    return Results(header, np.array(values.get("time", []), dtype=float), raw, values)


# --- inputs ----------------------------------------------------------------------------------

def feedthrough_input(root: Path, path: Path, folder: Path) -> Path:
    """expected/Feedthrough_in.csv for this Feedthrough build, written to ``folder``.

    Only the columns naming one of this FMU's inputs are kept (FMI 2's Feedthrough has only
    Int32_input; an unknown column is an error for us, ignored by fmpy), and every integer is
    clamped to +-2^53, where float64 (fmpy's read_csv) still holds it exactly: the 64-bit minima and
    maxima become -2^53 and 2^53. Cells stay integers in decimal."""
    inputs = {v.name for v in _model_description(path).modelVariables if v.causality == "input"}
    with open(Path(root) / "expected" / "Feedthrough_in.csv", newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = [row for row in reader if row]
    keep = [0] + [j for j, name in enumerate(header) if j > 0 and name in inputs]
    out = Path(folder) / f"{path.parent.name}_Feedthrough_in.csv"
    with open(out, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([header[j] for j in keep])
        for row in rows:
            w.writerow([row[0]] + [str(max(-INT53, min(INT53, int(row[j])))) for j in keep[1:]])
    return out


def read_input_signals(csv_path: Path) -> np.ndarray:
    """The input file as fmpy's command line reads it (fmpy.util.read_csv: every column float64)."""
    from fmpy.util import read_csv
    return read_csv(str(csv_path))


# --- fmpy's side -----------------------------------------------------------------------------

def _after_input_rows(md, signals):
    """fmpy's step_finished callback for co-simulation with an input: re-take the row just recorded
    after applying the inputs at that time (after any input event there).

    fmpy's simulateCS records the row at t_k right after doStep, *before* it applies the inputs at
    t_k (it does that at the start of the next step). A direct-feedthrough output in that row shows
    the inputs of t_{k-1}: for Feedthrough_in.csv, fmpy's row at t = 1 s still holds the minima. The
    issue's row at t_k holds the values after any event at t_k, so this applies fmpy's own
    ``Input`` (after_event=True, as fmpy's next step does anyway: the FMU's trajectory is unchanged)
    and samples again with fmpy's ``Recorder``. Model exchange needs no such help: fmpy records the
    row after the event itself."""
    from fmpy.simulation import Input
    state = {}

    def step_finished(time, recorder):
        if "input" not in state:
            with contextlib.redirect_stdout(io.StringIO()):     # "Warning: missing input ..."
                state["input"] = Input(recorder.fmu, md, signals)
        state["input"].apply(time, continuous=True, discrete=True, after_event=True)
        recorder.rows.pop()
        recorder.sample(time, force=True)
        return True

    return step_finished


def fmpy_reference(case: Case, grid: Grid, input_csv: Path | None = None,
                   relative_tolerance: float = ME_RELATIVE_TOLERANCE) -> np.ndarray:
    """fmpy's simulate_fmu on ``grid``: a structured array (``time`` in s, then every output fmpy
    records, arrays as sub-arrays). Co-simulation: the rows at the grid (and, for Stair, the last one
    at the time it stopped). Model exchange (CVode, ``relative_tolerance``): the grid rows plus two
    rows at each event (before and after), and, where the FMU terminates in an event, only the row
    before it."""
    from fmpy import simulate_fmu
    md = _model_description(case.path)
    signals = read_input_signals(input_csv) if input_csv is not None else None
    kwargs = dict(fmi_type=FMPY_TYPE[case.interface], start_time=grid.start, stop_time=grid.stop,
                  output_interval=grid.step, input=signals, model_description=md)
    if case.me:
        kwargs.update(solver="CVode", relative_tolerance=relative_tolerance, record_events=True)
    elif signals is not None:
        kwargs.update(step_finished=_after_input_rows(md, signals))
    with contextlib.redirect_stdout(io.StringIO()):
        return simulate_fmu(str(case.path), **kwargs)


def reference_values(result: np.ndarray, col: Column) -> np.ndarray:
    """One column of fmpy's result: float64 for floats, Python-int-exact object array for integers."""
    data = result[col.variable]
    if col.index:
        data = data[(slice(None),) + col.index]
    if col.type in FLOAT_TYPES:
        return np.asarray(data, dtype=np.float64)
    return np.array([int(x) for x in data], dtype=object)     # uint64 / bool exactly


def grid_rows(times: np.ndarray, grid: Grid) -> dict:
    """{k: index of the LAST row at grid point t_k} (the row after any event at t_k)."""
    k = np.rint((times - grid.start) / grid.step).astype(int)
    on = np.abs(times - (grid.start + k * grid.step)) <= GRID_SLACK * grid.step
    rows = {}
    for i in np.flatnonzero(on):
        rows[int(k[i])] = int(i)
    return rows


# --- our side --------------------------------------------------------------------------------

def cli() -> list:
    """The command ``delta-cosim``: ``$DELTA_COSIM_CLI`` if set (split like a shell line: another build
    under test), else the console script next to this Python, else ``python -m orchestrator.cli``."""
    override = os.environ.get("DELTA_COSIM_CLI", "").strip()
    if override:
        return shlex.split(override)
    script = Path(sys.executable).parent / "delta-cosim"
    return [str(script)] if script.exists() else [sys.executable, "-m", "orchestrator.cli"]


def run_command(fmu: Path, out: Path, interface: str | None = None, input_csv: Path | None = None,
                stop_time: float | None = None, step_size: float | None = None,
                tolerance: float | None = None) -> list:
    """``delta-cosim run FILE.fmu --out DIR`` with the flags given (None: left to the defaults)."""
    cmd = cli() + ["run", str(fmu), "--out", str(out)]
    for flag, value in (("--interface", interface), ("--input", input_csv), ("--stop-time", stop_time),
                        ("--step-size", step_size), ("--tolerance", tolerance)):
        if value is not None:
            cmd += [flag, repr(value) if isinstance(value, float) else str(value)]
    return cmd


@dataclass
class Run:
    """One finished ``delta-cosim run``: its exit status, stdout and stderr, and its output folder."""
    cmd: list
    returncode: int
    stdout: str
    stderr: str
    out: Path
    input_csv: Path | None = None

    @property
    def results_csv(self) -> Path:
        return self.out / "results.csv"

    def metrics(self) -> dict:
        return json.loads((self.out / "metrics.json").read_text())


def run_cli(cmd: list, out: Path, input_csv: Path | None = None, cwd: Path | None = None) -> Run:
    """Run ``cmd`` (from :func:`run_command`) in ``cwd`` (default: ``out``'s parent, never the repository)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=CLI_TIMEOUT, cwd=cwd or out.parent)
    return Run(cmd, p.returncode, p.stdout, p.stderr, out, input_csv)


def run_case(case: Case, root: Path, workdir: Path) -> Run:
    """``delta-cosim run`` of one case on its default grid, under ``workdir``/<case id>: the interface
    always given, ME at --tolerance 1e-8, Feedthrough with :func:`feedthrough_input`."""
    folder = Path(workdir) / case.id.replace("/", "-")
    folder.mkdir(parents=True, exist_ok=True)
    input_csv = feedthrough_input(root, case.path, folder) if case.needs_input else None
    cmd = run_command(case.path, folder / "out", case.interface, input_csv,
                      tolerance=ME_RELATIVE_TOLERANCE if case.me else None)
    return run_cli(cmd, folder / "out", input_csv)


# --- the comparison --------------------------------------------------------------------------

@dataclass
class Verdict:
    """How one case compares: rows ours/fmpy's at the grid, the largest normalised difference (see the
    module docstring) and where, and every problem found (none: the case agrees)."""
    case: str
    interface: str
    rows: int = 0
    fmpy_rows: int = 0
    compared: int = 0
    largest: float = 0.0
    signal: str = ""
    at: float | None = None
    tolerance: float = 0.0
    problems: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def explain(self) -> str:
        return f"{self.case}: " + "; ".join(self.problems[:8]) + (" ..." if len(self.problems) > 8 else "")


def me_scale(b_all: np.ndarray) -> float:
    """ME: what a difference is divided by, the signal's range over fmpy's run (all rows), floored at
    ME_RANGE_FLOOR * max(1, max |b|) so that a constant signal gets a finite tolerance."""
    if not b_all.size:
        return 1.0
    span = float(np.max(b_all) - np.min(b_all))
    return max(span, ME_RANGE_FLOOR * max(1.0, float(np.max(np.abs(b_all)))))


def compare(case: Case, run: Run, reference: np.ndarray, grid: Grid) -> Verdict:
    """Compare our results.csv with fmpy's ``reference`` at every grid time both have.

    Checks, each a problem when it fails: exit status 0; the header is ``time`` and one ``m.<name>``
    column per output (array elements included, String and Binary too); our rows are exactly the grid
    points t_0, t_1, ... fmpy recorded (the same count: a stopped run ends where fmpy's does); each
    integer/Boolean value equals fmpy's; each float is within the tolerance of the module docstring.
    In ME, where fmpy stopped early its last row is the one *before* the terminating event (fmpy breaks
    out of the event iteration before sampling), so that one time is not compared here: the Stair test
    checks it against expected/Stair_out.csv."""
    v = Verdict(case.id, case.interface, tolerance=ME_TOL if case.me else CS_TOL)
    if run.returncode != 0:
        v.problems.append(f"exit {run.returncode}: {run.stderr.strip()[-400:]}")
    if not run.results_csv.is_file():
        v.problems.append("no results.csv")
        return v
    try:
        ours = read_results(run.results_csv, case.path)
    except (ValueError, IndexError, StopIteration) as exc:
        v.problems.append(f"results.csv unreadable by type: {exc!r}")
        return v
    cols = output_columns(case.path)
    _check_header(v, ours, cols)
    ref_rows = grid_rows(np.asarray(reference["time"], dtype=float), grid)
    ks = _check_times(v, case, ours, reference, ref_rows, grid)
    ref_index = np.array([ref_rows[k] for k in ks], dtype=int)
    times = grid.times()[ks]
    for col in cols:
        if col.type not in TEXT_TYPES and col.name in ours.values:
            a = [ours.values[col.name][k] for k in ks]
            _compare_column(v, case, col, a, reference_values(reference, col), ref_index, times)
    return v


def _check_header(v: Verdict, ours: Results, cols: list) -> None:
    want = ["time"] + [c.name for c in cols]
    if sorted(ours.header) != sorted(want) or len(set(ours.header)) != len(ours.header):
        v.problems.append(f"columns {ours.header}, expected {want} (in any order)")


def _check_times(v: Verdict, case: Case, ours: Results, reference, ref_rows: dict, grid: Grid) -> list:
    """Our rows against the grid points fmpy recorded; returns the grid indices k to compare."""
    v.rows, v.fmpy_rows = len(ours.times), len(ref_rows)
    if sorted(ref_rows) != list(range(len(ref_rows))):
        v.problems.append(f"fmpy's grid rows are not t_0..t_{len(ref_rows) - 1}")
    if v.rows != v.fmpy_rows:
        v.problems.append(f"{v.rows} rows, fmpy has {v.fmpy_rows} at the grid "
                          f"(ours end at t = {float(ours.times[-1]) if v.rows else None} s)")
    n = min(v.rows, v.fmpy_rows)
    grid_t = grid.times()[:n]
    off = np.flatnonzero(np.abs(ours.times[:n] - grid_t) > GRID_SLACK * grid.step)
    if off.size:
        i = int(off[0])
        v.problems.append(f"row {i} at t = {float(ours.times[i])!r} s, the grid's t_{i} = {float(grid_t[i])!r} s")
    ks = list(range(n))
    ended_early = float(reference["time"][-1]) < grid.stop - GRID_SLACK * grid.step
    if case.me and ended_early and ks and ks[-1] == max(ref_rows):
        ks = ks[:-1]        # fmpy's row before the terminating event: see compare()
    v.compared = len(ks)
    return ks


def _compare_column(v: Verdict, case: Case, col: Column, a: list, b_all: np.ndarray, ref_index, times) -> None:
    """One column: ours ``a`` at the grid times ``times`` (s) against fmpy's rows ``b_all[ref_index]``."""
    b = b_all[ref_index]
    if col.type not in FLOAT_TYPES:
        bad = [i for i, (x, y) in enumerate(zip(a, b)) if x != y]
        if bad:
            i = bad[0]
            v.problems.append(f"{col.name} at t = {float(times[i])!r} s: {a[i]!r}, fmpy {b[i]!r} "
                              f"(integers must be equal; {len(bad)} rows)")
        return
    a = np.asarray(a, dtype=np.float64)
    d = np.abs(a - b) / (me_scale(b_all) if case.me else np.maximum(1.0, np.abs(b)))
    d = np.where(np.isnan(a) | np.isnan(b), np.where(np.isnan(a) & np.isnan(b), 0.0, np.inf), d)
    if d.size and float(np.max(d)) > v.largest:
        i = int(np.argmax(d))
        v.largest, v.signal, v.at = float(d[i]), col.name, float(times[i])
    bad = np.flatnonzero(d > v.tolerance)
    if bad.size:
        i = int(bad[0])
        v.problems.append(f"{col.name} at t = {float(times[i])!r} s: {float(a[i])!r}, fmpy {float(b[i])!r} "
                          f"(difference {d[i]:.3g} > {v.tolerance:g}; {bad.size} rows)")


def check_case(case: Case, root: Path, run: Run, grid: Grid | None = None) -> Verdict:
    """fmpy's reference for ``case`` (with the run's input file, if any) compared with ``run``."""
    grid = grid or default_grid(case.path)
    return compare(case, run, fmpy_reference(case, grid, run.input_csv), grid)


# --- Stair and Clocks ------------------------------------------------------------------------

def expected_last_row(root: Path, model: str) -> tuple:
    """The last row of expected/<model>_out.csv (the Reference-FMUs' own output): (time in s, {name: text})."""
    with open(Path(root) / "expected" / f"{model}_out.csv", newline="") as fh:
        rows = [row for row in csv.reader(fh) if row]
    return float(rows[-1][0]), dict(zip(rows[0][1:], rows[-1][1:]))


def stop_line(time: float) -> str:
    """The stderr line of a terminate request (issue 14, part 2), for instance at t = 9 s."""
    return f"FMU '{INSTANCE}' ended the simulation at t = {time:g} s"


# --- fmpy-only sanity ------------------------------------------------------------------------

def fmpy_summary(case: Case, root: Path, workdir: Path) -> dict:
    """fmpy's side of one case alone: grid, rows (all, at the grid), columns, last row's time (s)."""
    grid = default_grid(case.path)
    folder = Path(workdir) / case.id.replace("/", "-")
    folder.mkdir(parents=True, exist_ok=True)
    input_csv = feedthrough_input(root, case.path, folder) if case.needs_input else None
    r = fmpy_reference(case, grid, input_csv)
    t = np.asarray(r["time"], dtype=float)
    columns = sum(int(np.prod(r.dtype[name].shape)) if r.dtype[name].shape else 1 for name in r.dtype.names[1:])
    return {"case": case.id, "grid": grid, "rows": len(r), "grid_rows": len(grid_rows(t, grid)),
            "events": int(np.sum(np.diff(t) == 0)), "columns": columns, "last_time": float(t[-1]),
            "last": r[-1]}
