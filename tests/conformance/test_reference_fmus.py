"""The Modelica Reference FMUs through the real ``delta-cosim run``, against fmpy (issue 14).

Every case (37, FMI 1.0, 2.0 and 3.0: tests/conformance/reference_cases.py) is run as a subprocess on its
DefaultExperiment grid and compared with fmpy's simulate_fmu on the same grid (CS to 1e-9
relative, ME within 1e-5 of each signal's range at CVode tolerance 1e-8; integers exactly).
Then: Stair's terminate request at 9 s (exit 0, the stderr line, metrics.json), Clocks refused
(exit 2), String/Binary/UInt64 cells against the model's own start values and our inputs, and
the --stop-time/--step-size flags.

The command lines run two at a time in a thread pool started by the session fixture, so each
test waits only for its own (each costs ~1-2 s of start-up).
"""
import csv
import math
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import reference_cases as rc  # noqa: E402

ROOT = rc.reference_root()
if ROOT is None:
    pytest.skip(rc.SKIP_REASON, allow_module_level=True)

CASES = rc.cases(ROOT)
STAIRS = [c for c in CASES if c.stops_at is not None]
U64_MAX = 2 ** 64 - 1
I64_MIN, I64_MAX = -2 ** 63, 2 ** 63 - 1

# Inputs of the type checks: row 0 from t = 0 s, row 1 from t = 1 s (held: discrete inputs).
FMI3_TYPES = [["time", "UInt64_input", "Int64_input", "String_input", "Binary_input", "Boolean_input"],
              ["0", str(U64_MAX), str(I64_MIN), 'hello, "world"', "00ff7f", "1"],
              ["1", str(U64_MAX - 1), str(I64_MAX), "second row", "deadbeef", "0"]]
FMI3_TYPES_OUT = {"UInt64_output": 1, "Int64_output": 2, "String_output": 3, "Binary_output": 4,
                  "Boolean_output": 5}
FMI2_TYPES = [["time", "String_input", "Int32_input", "Boolean_input"],
              ["0", "a, b", "-2147483648", "true"],
              ["1", "c", "2147483647", "false"]]
FMI2_TYPES_OUT = {"String_output": 1, "Int32_output": 2, "Boolean_output": 3}
BOOL_CELL = {"true": "1", "false": "0", "1": "1", "0": "0"}


def _fmu(fmi, model):
    return Path(ROOT) / fmi / f"{model}.fmu"


def _write_csv(path, rows):
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    return path


def _extra_runs(work):
    """The command lines beyond the 37 cases: name -> (command, out folder, input file or None)."""
    def folder(name):
        (work / name).mkdir(parents=True, exist_ok=True)
        return work / name

    ft3, ft2 = _fmu("fmi3", "Feedthrough"), _fmu("fmi2", "Feedthrough")
    types3 = _write_csv(folder("types") / "types3.csv", FMI3_TYPES)
    types2 = _write_csv(folder("types") / "types2.csv", FMI2_TYPES)
    extra = {
        "clocks": (_fmu("fmi3", "Clocks"), None, {}),
        "bouncing-ball-me": (_fmu("fmi3", "BouncingBall"), None, {"interface": "model_exchange"}),
        "flags": (_fmu("fmi3", "VanDerPol"), None, {"interface": "co_simulation", "stop_time": 2.0,
                                                     "step_size": 0.05}),
        "start-values": (ft3, None, {"interface": "co_simulation"}),
        "types3-cs": (ft3, types3, {"interface": "co_simulation"}),
        "types3-me": (ft3, types3, {"interface": "model_exchange"}),
        "types2-cs": (ft2, types2, {"interface": "co_simulation"}),
    }
    return {name: (rc.run_command(fmu, folder(name) / "out", input_csv=inp, **kw), folder(name) / "out", inp)
            for name, (fmu, inp, kw) in extra.items()}


@pytest.fixture(scope="session")
def runs(tmp_path_factory):
    """Every ``delta-cosim run`` of this module, started at once on 2 threads: name -> Future[rc.Run]."""
    work = tmp_path_factory.mktemp("reference_fmus")
    pool = ThreadPoolExecutor(max_workers=2)
    futures = {c.id: pool.submit(rc.run_case, c, ROOT, work) for c in CASES}
    for name, (cmd, out, inp) in _extra_runs(work).items():
        futures[name] = pool.submit(rc.run_cli, cmd, out, inp)
    yield futures
    pool.shutdown(wait=True, cancel_futures=True)


@pytest.fixture(scope="session")
def reference():
    """fmpy's result per (case, grid, input file), computed once a session."""
    cache = {}

    def get(case, grid, input_csv=None, **kw):
        key = (case.id, grid, input_csv, tuple(sorted(kw.items())))
        if key not in cache:
            cache[key] = rc.fmpy_reference(case, grid, input_csv, **kw)
        return cache[key]
    return get


def _result(runs, name):
    return runs[name].result(timeout=2 * rc.CLI_TIMEOUT)


def _case(case_id):
    return next(c for c in CASES if c.id == case_id)


def test_the_cases_are_the_37_fmpy_runs():
    """$REFERENCE_FMUS holds every case fmpy runs (a partial folder would silently test less)."""
    assert tuple(c.id for c in CASES) == tuple(sorted(rc.EXPECTED_CASE_IDS))
    assert [p.name for p in rc.refused(ROOT)] == ["Clocks.fmu"]


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.id)
def test_agrees_with_fmpy(case, runs, reference):
    """Rows at the DefaultExperiment grid, columns ``m.<output>``, values as fmpy's at the same times."""
    run = _result(runs, case.id)
    grid = rc.default_grid(case.path)
    verdict = rc.compare(case, run, reference(case, grid, run.input_csv), grid)
    assert verdict.ok, verdict.explain()
    if case.stops_at is None:
        assert run.metrics()["stopped_by"] is None
        assert "ended the simulation" not in run.stderr


@pytest.mark.parametrize("case", STAIRS, ids=lambda c: c.id)
def test_stair_terminate_request_ends_the_run_at_9_s(case, runs):
    """exit 0, one stderr line, metrics.json's stopped_by, and a last row at 9 s holding the values
    after the event there (expected/Stair_out.csv's last row, the Reference-FMUs' own output)."""
    run = _result(runs, case.id)
    assert run.returncode == 0, run.stderr
    assert any(rc.stop_line(case.stops_at) in line for line in run.stderr.splitlines()), run.stderr
    stopped = run.metrics()["stopped_by"]
    assert stopped["fmu"] == rc.INSTANCE
    assert math.isclose(stopped["time"], case.stops_at, rel_tol=1e-12)
    ours = rc.read_results(run.results_csv, case.path)
    t_end, last = rc.expected_last_row(ROOT, case.model)
    assert t_end == case.stops_at
    assert math.isclose(ours.times[-1], t_end, rel_tol=1e-12), ours.times[-3:]
    assert ours.values["m.counter"][-1] == int(last["counter"])


def test_clocks_is_refused_with_exit_2(runs):
    """Scheduled Execution only: exit 2 before any step, one stderr line naming the FMU and the reason."""
    run = _result(runs, "clocks")
    assert run.returncode == 2, (run.returncode, run.stderr)
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, run.stderr
    assert "Clocks" in lines[0] or f"'{rc.INSTANCE}'" in lines[0], lines[0]
    assert "scheduled" in lines[0].lower(), lines[0]
    if run.results_csv.is_file():
        assert len(run.results_csv.read_text().splitlines()) <= 1, "a refused FMU wrote rows"


def test_fmi3_bouncing_ball_model_exchange_on_the_defaults(runs, reference):
    """``delta-cosim run fmi3/BouncingBall.fmu --interface model_exchange``: the default tolerance is 1e-8."""
    run = _result(runs, "bouncing-ball-me")
    case = _case("fmi3/BouncingBall/model_exchange")
    grid = rc.default_grid(case.path)
    verdict = rc.compare(case, run, reference(case, grid), grid)
    assert verdict.ok, verdict.explain()


def test_stop_time_and_step_size_set_the_grid(runs, reference):
    """--stop-time 2 --step-size 0.05: 41 rows at t_k = 0.05 k, as fmpy on that grid."""
    run = _result(runs, "flags")
    case = _case("fmi3/VanDerPol/co_simulation")
    grid = rc.Grid(0.0, 2.0, 0.05)
    verdict = rc.compare(case, run, reference(case, grid), grid)
    assert verdict.ok, verdict.explain()
    assert verdict.rows == 41


def _cells(run, fmu):
    assert run.returncode == 0, run.stderr
    ours = rc.read_results(run.results_csv, fmu)
    return ours.times, ours.raw


def test_string_binary_uint64_from_the_model_start_values(runs):
    """No input: each output copies its input's start value from modelDescription.xml, on every row."""
    fmu = _fmu("fmi3", "Feedthrough")
    times, raw = _cells(_result(runs, "start-values"), fmu)
    start = {v.name: v.start for v in rc._model_description(fmu).modelVariables if v.causality == "input"}
    assert len(times) == rc.default_grid(fmu).n + 1
    assert set(raw["m.String_output"]) == {start["String_input"]}
    assert set(raw["m.Binary_output"]) == {start["Binary_input"].lower()}
    assert set(raw["m.UInt64_output"]) == {str(int(start["UInt64_input"]))}


@pytest.mark.parametrize("name, fmi, table, outputs", [
    ("types3-cs", "fmi3", FMI3_TYPES, FMI3_TYPES_OUT),
    ("types3-me", "fmi3", FMI3_TYPES, FMI3_TYPES_OUT),
    ("types2-cs", "fmi2", FMI2_TYPES, FMI2_TYPES_OUT)], ids=["fmi3-cs", "fmi3-me", "fmi2-cs"])
def test_typed_inputs_round_trip_exactly(runs, name, fmi, table, outputs):
    """Feedthrough copies each input to its output: UInt64's maximum and Int64's extremes as exact
    integers, Strings as text (a comma and quotes included), Binary as lowercase hex, Booleans as 0/1;
    held from each input row on (the row at t = 1 s already holds the second row's values)."""
    times, raw = _cells(_result(runs, name), _fmu(fmi, "Feedthrough"))
    for output, j in outputs.items():
        cells = raw[f"m.{output}"]
        for i, t in enumerate(times):
            src = table[2] if t >= 1.0 - 1e-12 else table[1]
            want = BOOL_CELL[src[j]] if output.startswith("Boolean") else src[j]
            assert cells[i] == want, (output, t, cells[i], want)
