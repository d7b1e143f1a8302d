"""results.csv and results.parquet as `delta-cosim run` writes them, read back by orchestrator.read_results.

results.csv must stay what it was: each float in its shortest round-trip repr, the values those an in-process
run records (the bytes are checked against Python's repr of the in-process values, an independent writer).
results.parquet holds the same values, typed, bit for bit."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import orchestrator
from orchestrator.cli import main
from orchestrator.outputs.results_writer import csv_header

pq = pytest.importorskip("pyarrow.parquet", reason="the test extra pulls in pyarrow (the parquet extra)")


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths):
    return str(next(iter(fmu_paths.values())).parent)


@pytest.fixture(scope="module")
def star(tmp_path_factory, fmu_dir):
    """{plant: (the CLI's run folder, the in-process Results)} for the whole star on both paths, and the native
    path written as Parquet too."""
    out = tmp_path_factory.mktemp("star")
    runs = {}
    for plant in ("DeltaPlant", "DeltaPlantNative"):
        chosen = [] if plant == "DeltaPlant" else ["--plant", plant]      # DeltaPlant: the scenario's own
        assert main(["run", *chosen, "--out", str(out / plant), "--fmu-dir", fmu_dir]) == 0
        runs[plant] = (out / plant, orchestrator.run(plant=chosen[1] if chosen else None, fmu_dir=fmu_dir))
    assert main(["run", "--plant", "DeltaPlantNative", "--format", "parquet", "--out", str(out / "parquet"),
                 "--fmu-dir", fmu_dir]) == 0
    runs["parquet"] = out / "parquet"
    return runs


@pytest.mark.parametrize("plant", ["DeltaPlant", "DeltaPlantNative"])
def test_results_csv_is_the_repr_of_every_value_the_run_recorded(star, plant):
    folder, results = star[plant]
    expected = csv_header(results.names) + "".join(
        ",".join(map(repr, row)) + "\n" for row in np.column_stack([results.time, results.data]).tolist())
    assert (folder / "results.csv").read_text() == expected
    assert len(results.time) == 20001


def test_results_parquet_holds_the_values_of_results_csv_bit_for_bit(star):
    csv_run = orchestrator.read_results(star["DeltaPlantNative"][0])
    table = pq.read_table(star["parquet"] / "results.parquet")
    assert table.column_names == ["time"] + csv_run.names
    assert {str(t) for t in table.schema.types} == {"double"}
    data = np.column_stack([table.column(i).to_numpy() for i in range(table.num_columns)])
    assert np.array_equal(data.view(np.uint64), np.column_stack([csv_run.time, csv_run.data]).view(np.uint64))
    assert pq.ParquetFile(star["parquet"] / "results.parquet").metadata.row_group(0).column(1).compression == "ZSTD"
    assert not (star["parquet"] / "results.csv").exists()


def test_a_saved_run_reads_back_as_the_run_returned_it(star):
    folder, results = star["DeltaPlantNative"]
    for where in (folder, star["parquet"], star["parquet"] / "results.parquet"):
        saved = orchestrator.read_results(where)
        assert saved.names == results.names and saved.complete
        assert np.array_equal(saved.time, results.time) and np.array_equal(saved.data, results.data)
        written = json.loads((Path(where).parent if Path(where).is_file() else Path(where)).joinpath(
            "metrics.json").read_text())
        assert saved.metrics == written and written["peak_tracking_error_rad"] == results.metrics["peak_tracking_error_rad"]
        frame = saved.to_pandas()
        assert list(frame.columns) == ["time"] + results.names
        assert np.array_equal(frame["plant.theta[2]"].to_numpy(), results.column("plant.theta[2]"))
        lines = saved.plot("plant.theta").axes[0].get_lines()
        assert [line.get_label() for line in lines] == ["plant.theta[1]", "plant.theta[2]", "plant.theta[3]"]
        assert np.array_equal(lines[2].get_ydata(), results.column("plant.theta[3]"))


def _same_values(csv_file: Path, parquet_file: Path) -> None:
    """Every cell of the Parquet file equal to the one of results.csv: floats bit for bit (from their repr),
    integers exactly, Booleans 0/1, Strings as text, Binary as its hex."""
    import csv

    with open(csv_file, newline="") as fh:
        header, *rows = list(csv.reader(fh))
    table = pq.read_table(parquet_file)
    assert table.column_names == header and table.num_rows == len(rows)
    for j, field in enumerate(table.schema):
        cells = [r[j] for r in rows]
        values = table.column(j).to_pylist()
        kind = str(field.type)
        if kind == "double":
            assert np.array_equal(np.array(values).view(np.uint64), np.array([float(c) for c in cells]).view(np.uint64))
        elif kind in ("int64", "uint64"):
            assert values == [int(c) for c in cells], field.name
        elif kind == "bool":
            assert [int(v) for v in values] == [int(c) for c in cells], field.name
        elif kind == "binary":
            assert [v.hex() for v in values] == cells, field.name
        else:
            assert kind == "string" and values == cells, field.name


def _signals_scenario(tmp_path, signals, rows, stop=0.01, stop_at=0.0, input_file="in.csv"):
    (tmp_path / "in.csv").write_text(rows)
    path = tmp_path / "s.toml"
    path.write_text(f"""
[master]
stop_time = {stop}
step_size = 0.001
[fmus.m]
fmu = "{signals}"
parameters = {{ stop_at = {stop_at} }}
[[inputs]]
file = "{input_file}"
fmu = "m"
""")
    return path


SIGNAL_ROWS = ('time,x,n,flag,label\n0.0,0.0,7,true,"a, b"\n0.004,4.0,2147483647,1,plain\n'
               '0.004,-4.0,-2147483648,false,"say ""hi"""\n')


def test_parquet_types_every_fmi2_column_and_holds_what_results_csv_holds(test_fmu, tmp_path):
    path = _signals_scenario(tmp_path, test_fmu("fmus/signals_fmu.py"), SIGNAL_ROWS)
    for fmt in ("csv", "parquet"):
        assert main(["run", str(path), "--format", fmt, "--out", str(tmp_path / fmt)]) == 0
    types = {f.name: str(f.type) for f in pq.read_table(tmp_path / "parquet" / "results.parquet").schema}
    assert types["m.n_out"] == "int64" and types["m.flag_out"] == "bool" and types["m.label_out"] == "string"
    assert types["m.x_out"] == "double" and types["time"] == "double"
    _same_values(tmp_path / "csv" / "results.csv", tmp_path / "parquet" / "results.parquet")


def test_parquet_of_a_run_ended_by_a_terminate_request(test_fmu, tmp_path):
    path = _signals_scenario(tmp_path, test_fmu("fmus/signals_fmu.py"), "time,x\n0,1\n", stop=0.02, stop_at=0.007)
    for fmt in ("csv", "parquet"):
        assert main(["run", str(path), "--format", fmt, "--out", str(tmp_path / fmt)]) == 0
    _same_values(tmp_path / "csv" / "results.csv", tmp_path / "parquet" / "results.parquet")
    saved = orchestrator.read_results(tmp_path / "parquet")
    assert saved.time[-1] == 0.007 and saved.metrics["stopped_by"] == {"fmu": "m", "time": 0.007}


def test_a_reference_fmu_with_every_fmi3_type_is_the_same_in_both_files(tmp_path):
    from conformance import reference_cases as rc

    root = rc.reference_root()
    if root is None:
        pytest.skip(rc.SKIP_REASON)
    fmu, inputs = root / "fmi3" / "Feedthrough.fmu", root / "expected" / "Feedthrough_in.csv"
    for fmt in ("csv", "parquet"):
        done = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(fmu), "--input", str(inputs),
                               "--format", fmt, "--out", str(tmp_path / fmt)], capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
    types = {str(f.type) for f in pq.read_table(tmp_path / "parquet" / "results.parquet").schema}
    assert types == {"double", "int64", "uint64", "bool", "string", "binary"}
    _same_values(tmp_path / "csv" / "results.csv", tmp_path / "parquet" / "results.parquet")


def test_the_outputs_table_chooses_the_format_and_a_bad_one_is_refused_naming_it(test_fmu, tmp_path, capsys):
    path = _signals_scenario(tmp_path, test_fmu("fmus/signals_fmu.py"), SIGNAL_ROWS)
    path.write_text(path.read_text() + '[outputs]\nformat = "parquet"\n')
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 0
    assert (tmp_path / "o" / "results.parquet").is_file() and not (tmp_path / "o" / "results.csv").exists()
    assert f"written to {tmp_path / 'o'}/ (results.parquet, metrics.json" in capsys.readouterr().out
    assert main(["run", str(path), "--format", "csv", "--out", str(tmp_path / "o")]) == 0    # the flag wins
    assert (tmp_path / "o" / "results.csv").is_file() and not (tmp_path / "o" / "results.parquet").exists()
    capsys.readouterr()
    path.write_text(path.read_text().replace('format = "parquet"', 'format = "hdf5"'))
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "[outputs].format = 'hdf5'" in err and "'parquet'" in err


def test_parquet_without_pyarrow_is_refused_in_one_line_naming_the_extra(tmp_path, fmu_dir):
    blocked = "import sys; sys.modules['pyarrow'] = None; from orchestrator.cli import entry; sys.argv[0] = 'delta-cosim'; entry()"
    done = subprocess.run([sys.executable, "-c", blocked, "run", "--stop-time", "0.01", "--format", "parquet",
                           "--out", str(tmp_path / "o"), "--fmu-dir", fmu_dir], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == ["delta-cosim: error: --format 'parquet' needs pyarrow, which is not "
                                                "installed: pip install 'delta-cosim[parquet]'"]


def test_an_input_file_may_be_parquet_and_feeds_what_its_csv_feeds(test_fmu, tmp_path):
    import pyarrow as pa

    signals = test_fmu("fmus/signals_fmu.py")
    rows = [(0.0, 0.0, 7, True, "a, b"), (0.004, 4.0, 2147483647, True, "plain"),
            (0.004, -4.0, -2147483648, False, 'say "hi"')]
    pq.write_table(pa.table({"time": [r[0] for r in rows], "x": [r[1] for r in rows],
                             "n": pa.array([r[2] for r in rows], pa.int32()), "flag": [r[3] for r in rows],
                             "label": [r[4] for r in rows]}), tmp_path / "in.parquet")
    (tmp_path / "c").mkdir()
    csv_run = _signals_scenario(tmp_path / "c", signals, SIGNAL_ROWS)
    parquet_run = _signals_scenario(tmp_path, signals, "time\n", input_file="in.parquet")
    assert main(["run", str(csv_run), "--out", str(tmp_path / "from_csv")]) == 0
    assert main(["run", str(parquet_run), "--out", str(tmp_path / "from_parquet")]) == 0
    assert (tmp_path / "from_csv" / "results.csv").read_bytes() == (tmp_path / "from_parquet" / "results.csv").read_bytes()


def test_an_identify_log_may_be_parquet_and_reads_as_its_csv(star):
    from orchestrator.tools.identify.log import read_log

    needed = ["plant.theta[1]", "controller.tau[1]"]
    from_csv = read_log(star["DeltaPlantNative"][0] / "results.csv", needed)
    from_parquet = read_log(star["parquet"] / "results.parquet", needed)
    assert np.array_equal(from_csv.time, from_parquet.time)
    assert all(np.array_equal(from_csv[n], from_parquet[n]) for n in needed)
