"""A plant that returns NaN mid-run: the master stops there, names the FMU, the variable and the time,
and keeps the rows recorded before it."""
from orchestrator.cli import main


def test_nan_output_stops_the_run_naming_fmu_variable_and_time(tmp_path, fmu_paths, test_fmu, capsys):
    plant = test_fmu("reliability/nan_plant_fmu.py")
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    code = main(["run", "--stop-time", "0.5", "--plant", str(plant), "--out", str(tmp_path), "--fmu-dir", fmu_dir])
    err = capsys.readouterr().err
    assert code == 1
    assert "FMU 'plant'" in err and "theta[2] = nan is not finite" in err and "at t = 0.1 s" in err, err
    rows = (tmp_path / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 200                      # t = 0 .. 0.0995 s: every row before the NaN
    assert float(rows[-1].split(",")[0]) == 0.0995
    assert "nan" not in "".join(rows[1:])


def test_alone_its_nan_is_recorded_as_fmpy_records_it_with_one_note(tmp_path, test_fmu, capsys):
    """``run NanPlant.fmu``: an FMU alone records what it gives, as fmpy does (non_finite = "record"): every row
    from t = 0.1 s holds NaN in theta[2] and only there; exit 0; one note names the output and the time."""
    plant = test_fmu("reliability/nan_plant_fmu.py")
    code = main(["run", str(plant), "--stop-time", "0.5", "--step-size", "0.01", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 0, err
    notes = [line for line in err.splitlines() if "not finite" in line]
    assert notes == ["delta-cosim: FMU 'm': output theta[2] = nan at t = 0.1 s is not finite; recorded as it is "
                     "(non_finite = \"record\"), and every later value too"], err
    rows = [line.split(",") for line in (tmp_path / "results.csv").read_text().splitlines()]
    j = rows[0].index("m.theta[2]")
    assert len(rows) == 1 + 51
    for row in rows[1:]:
        gone = float(row[0]) >= 0.1 - 1e-12
        assert (row[j] == "nan") == gone, row
        assert all(cell != "nan" for k, cell in enumerate(row) if k != j), row
