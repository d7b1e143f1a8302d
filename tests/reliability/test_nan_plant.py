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
