"""delta-cosim tune: studies on a real Dask LocalCluster, every trial real co-simulations of our FMUs in a host
process on its worker, the gains asked of optuna's TPE sampler."""
import csv
import json
import os
import signal
import subprocess
import sys
import time
import tempfile
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

from orchestrator.cli import main
from orchestrator.system.scenario import DEFAULT_SCENARIO

pytest.importorskip("distributed")
pytest.importorskip("optuna")

HEAVY = "[fmus.plant.parameters]\npayload = 1.0\n[tune]\nrobustness = [\"gain\", \"delay\"]\n"   # 1 kg: the paper's gains
                                                                                     # track it poorly
UNSTABLE = 1e5        # N*m/rad on joint 1: drives the robot out of its workspace within 0.1 s


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths):
    return str(next(iter(fmu_paths.values())).parent)


def _scenario(tmp_path, name, extra="", stop=None):
    """The star as a file in ``tmp_path``, with TOML appended (a [tune] table, plant parameters)."""
    text = DEFAULT_SCENARIO.read_text()
    if stop is not None:
        text = text.replace("stop_time = 10.0", f"stop_time = {stop}")
    path = tmp_path / f"{name}.toml"
    path.write_text(text + "\n" + extra)
    return path


def _rows(out):
    with open(out / "tune.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _tune(args, fmu_dir, out):
    assert main(["tune", *map(str, args), "--out", str(out), "--fmu-dir", fmu_dir]) == 0
    return _rows(out), json.loads((out / "tune.json").read_text())


@pytest.fixture(scope="module")
def heavy_study(tmp_path_factory, fmu_dir):
    """16 trials on the star with a 1 kg payload, two workers, tuned over its first second."""
    tmp = tmp_path_factory.mktemp("heavy")
    scenario = _scenario(tmp, "heavy", HEAVY)
    out = tmp / "out"
    rows, data = _tune([scenario, "--trials", 16, "--workers", 2, "--stop-time", 1.0, "--seed", 3], fmu_dir, out)
    return tmp, out, rows, data


def test_the_tuned_gains_track_a_heavy_payload_far_better_than_the_papers(heavy_study):
    _, _, rows, data = heavy_study
    baseline, best = data["baseline"], data["best"]
    assert baseline["trial"] == 0 and rows[0]["Kp[1]"] == "75.0" and rows[0]["Kd[2]"] == "15.0"
    assert best is not None and best["status"] == "ok"
    assert best["objective"] < baseline["objective"] / 3, (best["objective"], baseline["objective"])
    feasible = [float(r["objective"]) for r in rows if r["status"] == "ok"]
    assert best["objective"] == min(feasible) and len(rows) == 16
    # the best holds both robustness runs, and its own objective is the one its rows say
    for kind in ("gain", "delay"):
        assert best["robustness_objectives"][kind] <= 3 * best["objective"]
    assert best["objective"] == max(best["peak_tracking_error_rad"])


def test_tuned_toml_run_over_the_window_gives_the_best_objective(heavy_study, fmu_dir):
    tmp, out, _, data = heavy_study
    tuned = tomllib.loads((out / "tuned.toml").read_text())
    assert tuned["master"]["stop_time"] == 10.0                    # the scenario's own, not the window's
    assert tuned["fmus"]["plant"]["parameters"]["payload"] == 1.0
    assert tuned["fmus"]["controller"]["parameters"] == data["best"]["gains"]
    assert tuned["tune"] == {"robustness": ["gain", "delay"]}     # kept as the scenario has it
    run_out = tmp / "rerun"
    window = data["window"]["stop_time_s"]
    assert main(["run", str(out / "tuned.toml"), "--stop-time", str(window), "--out", str(run_out),
                 "--fmu-dir", fmu_dir]) == 0
    metrics = json.loads((run_out / "metrics.json").read_text())
    assert abs(max(metrics["peak_tracking_error_rad"]) - data["best"]["objective"]) <= 1e-12


def test_trials_on_two_workers_overlap_in_time(heavy_study):
    _, _, rows, data = heavy_study
    spans = sorted((float(r["start_s"]), float(r["end_s"])) for r in rows[1:])
    overlapping = sum(b[0] < a[1] for a, b in zip(spans, spans[1:]))
    assert data["workers"] == 2
    assert overlapping >= len(spans) // 3, spans
    assert len({r["worker"] for r in rows}) == 2
    assert not _hosts_under(tempfile.gettempdir())             # the study ended its hosts


def test_a_torque_rate_limit_holds_and_costs_trials_that_would_be_better(tmp_path, fmu_dir):
    limit = 7.2     # N*m/s: the paper's gains give 7.0 over the first 0.5 s, stiffer gains more
    scenario = _scenario(tmp_path, "limited", f"[tune]\nmax_torque_rate = {limit}\nrobustness = []\n")
    rows, data = _tune([scenario, "--trials", 14, "--workers", 1, "--stop-time", 0.5, "--seed", 2], fmu_dir,
                       tmp_path / "out")
    feasible = [r for r in rows if r["status"] == "ok"]
    assert feasible and all(float(r["peak_torque_rate_Nm_per_s"]) <= limit for r in feasible)
    limited = [r for r in rows if "peak torque rate" in r["status"]]
    assert limited and all(float(r["peak_torque_rate_Nm_per_s"]) > limit for r in limited)
    best = data["best"]["objective"]
    assert any(float(r["objective"]) < best for r in limited), "no trial was better but for the limit"
    assert data["limits"]["max_torque_rate_Nm_per_s"] == limit


def _radius(kd: float, factor: float) -> float:
    """The coupled sampled loop's largest |pole| at the star's first point, the paper's Kp and Ki and this Kd,
    every gain times ``factor``: an independent prediction by python-control's model of the loop."""
    from components.analysis import coupled_pole_radius
    from components.kinematics import inverse_kinematics
    from components.pid import PAPER_KI, PAPER_KP, PIDGains
    from components.planner import PlannerSettings

    settings = PlannerSettings()
    theta0 = inverse_kinematics(settings.robot, settings.waypoint_array()[0])
    gains = PIDGains(tuple(factor * k for k in PAPER_KP), tuple(factor * k for k in PAPER_KI), (factor * kd,) * 3,
                     sample_time=5e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return coupled_pole_radius(settings.robot, gains, theta0, 5e-4)


def test_the_gain_robustness_run_catches_gains_that_fail_once_doubled(tmp_path, fmu_dir):
    kd = 30.0    # N*m*s/rad on every joint: stable as it is, unstable doubled (the check below)
    assert _radius(kd, 1.0) < 1.0 < _radius(kd, 2.0)
    scenario = _scenario(tmp_path, "edge", f"[fmus.controller.parameters]\nKd = [{kd}, {kd}, {kd}]\n"
                                           f"[tune]\nrobustness = [\"gain\"]\n")
    rows, data = _tune([scenario, "--trials", 1, "--workers", 1, "--stop-time", 0.5], fmu_dir, tmp_path / "out")
    [row] = rows
    assert row["Kd[3]"] == "30.0" and row["objective"] and float(row["objective"]) < 5e-3   # nominal: it tracks
    assert row["status"].startswith("infeasible: gain x2 "), row["status"]
    assert data["best"] is None


def test_a_diverging_baseline_is_infeasible_and_the_study_goes_on(tmp_path, fmu_dir, capsys):
    scenario = _scenario(tmp_path, "wild", f"[fmus.controller.parameters]\n\"Kp[1]\" = {UNSTABLE}\n"
                                           "[tune]\nbounds = { Kp = [20.0, 300.0] }\n")
    rows, data = _tune([scenario, "--trials", 5, "--workers", 2, "--stop-time", 0.5, "--seed", 1], fmu_dir,
                       tmp_path / "out")
    assert rows[0]["status"].startswith("failed: ") and rows[0]["objective"] == ""
    assert data["baseline"]["objective"] is None and data["improvement"] is None
    assert len(rows) == 5 and any(r["status"] == "ok" for r in rows[1:])
    assert "baseline: failed: " in capsys.readouterr().out


def test_a_trial_past_its_timeout_is_ended_and_recorded(tmp_path, fmu_dir):
    scenario = _scenario(tmp_path, "slow")
    rows, _ = _tune([scenario, "--trials", 2, "--workers", 1, "--stop-time", 2.0, "--trial-timeout", 0.05,
                     "--seed", 1], fmu_dir, tmp_path / "out")
    assert [r["status"][:31] for r in rows] == ["failed: timed out: still runnin"] * 2
    assert all(float(r["wall_time_s"]) < 5.0 for r in rows)


def _hosts_under(folder) -> list:
    """The pids of host processes (``python -m orchestrator.tools.tune FOLDER``) whose folder is under ``folder``."""
    found = []
    for proc in Path("/proc").iterdir():
        try:
            argv = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"orchestrator.tools.tune" in argv and any(a.startswith(str(folder).encode()) for a in argv):
            found.append(int(proc.name))
    return found


def test_ctrl_c_keeps_the_finished_trials_and_leaves_no_host(tmp_path, fmu_dir):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "tune", str(_scenario(tmp_path, "long")),
                             "--trials", "500", "--workers", "2", "--stop-time", "0.5", "--seed", "1", "--out",
                             str(out), "--fmu-dir", fmu_dir], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "TMPDIR": str(tmp)})
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(_rows(out) if (out / "tune.csv").is_file() else []) < 4:
        time.sleep(0.1)
    assert _hosts_under(tmp), "no host process was running"
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    data = json.loads((out / "tune.json").read_text())
    rows = _rows(out)
    assert data["interrupted"] and data["trials"] == len(rows) >= 4 < 500
    assert [int(r["trial"]) for r in rows] == sorted(int(r["trial"]) for r in rows)
    assert "interrupted by the user" in stderr and "Traceback" not in stderr
    assert (out / "tuned.toml").is_file() and (out / "tune.png").is_file()
    assert not _hosts_under(tmp)


def test_one_worker_and_a_seed_repeat_the_trials(tmp_path, fmu_dir):
    import orchestrator

    scenario = _scenario(tmp_path, "again")
    runs = [orchestrator.tune(scenario, trials=5, workers=1, seed=11, stop_time=0.3, fmu_dir=fmu_dir)
            for _ in range(2)]
    frames = [r.to_pandas() for r in runs]
    gains = [c for c in frames[0].columns if c[:2] in ("Kp", "Ki", "Kd")]
    assert len(gains) == 9
    assert frames[0][gains + ["objective", "status"]].equals(frames[1][gains + ["objective", "status"]])
    other = orchestrator.tune(scenario, trials=5, workers=1, seed=12, stop_time=0.3, fmu_dir=fmu_dir).to_pandas()
    assert not other[gains].iloc[1:].equals(frames[0][gains].iloc[1:])
    r = runs[0]
    feasible = frames[0][frames[0]["status"] == "ok"]
    assert r.best.objective == feasible["objective"].min() and r.baseline.gains["Kp[3]"] == 70.0
    assert r.scenario.fmu("controller").parameters["Kd[1]"] == r.best.gains["Kd[1]"]
    fig = r.plot()
    assert len(fig.axes) == 2 and len(fig.axes[1].lines) == 2


BAD = [
    ("[tune]\ngains = [\"Kp\", \"Kq\"]\n", [], "'Kq'"),
    ("[tune]\nbounds = { Kp = [10.0, 1.0] }\n", [], "bounds.Kp"),
    ("[tune]\nbounds = { Ki = [-1.0, 10.0] }\n", [], "bounds.Ki"),
    ("[tune]\ncontroller = \"pid\"\n", [], "controller = 'pid'"),
    ("[tune]\nbounds = { Kz = [1.0, 10.0] }\n", [], "bounds.Kz"),
    ("", ["--trials", "0"], "--trials"),
    ("", ["--trials", "many"], "--trials"),
    ("", ["--objective", "max"], "--objective"),
    ("", ["--trial-timeout", "-1"], "--trial-timeout"),
]


@pytest.mark.parametrize("extra, flags, named", BAD, ids=[b[2] for b in BAD])
def test_bad_input_exits_2_with_one_line_naming_it(tmp_path, fmu_dir, capsys, extra, flags, named):
    scenario = _scenario(tmp_path, "bad", extra)
    assert main(["tune", str(scenario), *flags, "--out", str(tmp_path / "out"), "--fmu-dir", fmu_dir]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and named in err[0], err
    assert not (tmp_path / "out").exists()


def test_a_scenario_without_metrics_or_of_another_kind_is_refused(tmp_path, fmu_dir, capsys):
    text = DEFAULT_SCENARIO.read_text()
    bare = tmp_path / "bare.toml"
    bare.write_text(text[:text.index("[metrics]")])
    ssp = tmp_path / "star.ssp"
    ssp.write_bytes(b"PK\x05\x06" + bytes(18))
    for path, named in ((bare, "[metrics] reference"), (ssp, "not an SSP")):
        assert main(["tune", str(path), "--fmu-dir", fmu_dir, "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and named in err[0], err


def test_every_other_command_accepts_and_ignores_the_tune_table(tmp_path):
    from orchestrator.system.load import load_scenario

    plain = load_scenario(_scenario(tmp_path, "plain"))
    tuned = load_scenario(_scenario(tmp_path, "tuned", "[tune]\nmax_torque = 2.0\nrobustness = []\n"))
    assert tuned == plain.__class__(**{**plain.__dict__, "source": tuned.source})


def test_a_host_serves_trial_after_trial_and_a_crashed_one_is_replaced(tmp_path, fmu_dir):
    """The worker side alone: the same host process answers a worker's trials; once it is killed mid-study,
    only the trial it was on is lost and the next trial starts a new host."""
    from orchestrator.tools.tune import task
    from orchestrator.tools.tune.problem import prepare_study
    from orchestrator.tools.tune.trial import trial_runs

    problem = prepare_study(_scenario(tmp_path, "host"), trials=1, stop_time=0.1, fmu_dir=fmu_dir)
    runs = trial_runs(problem.shipped, "controller", problem.baseline_values(), ("gain",), problem.stop_time)
    try:
        first = task.trial_task(0, runs, problem.fmus, problem.fmus_key)
        second = task.trial_task(1, runs, problem.fmus, problem.fmus_key)
        assert first["status"] == second["status"] == "ok"
        assert first["host_started"] and not second["host_started"]
        assert first["runs"][0]["metrics"]["peak_tracking_error_rad"] == \
            second["runs"][0]["metrics"]["peak_tracking_error_rad"]
        [host] = task.hosts()
        os.kill(host.proc.pid, signal.SIGKILL)
        lost = task.trial_task(2, runs, problem.fmus, problem.fmus_key)
        assert "killed by SIGKILL" in lost["status"] and lost["runs"] == []
        again = task.trial_task(3, runs, problem.fmus, problem.fmus_key)
        assert again["status"] == "ok" and again["host_started"]
        assert again["runs"][1]["metrics"]["peak_tracking_error_rad"] == \
            first["runs"][1]["metrics"]["peak_tracking_error_rad"]
    finally:
        assert task.close_hosts() == 1


def test_iae_is_the_integral_of_the_absolute_tracking_error(fmu_dir):
    """metrics' iae_tracking_error_rad_s against the rows themselves: sum of |theta_ref - theta| times the step,
    one rectangle per step."""
    import orchestrator

    r = orchestrator.run(stop_time=0.4, fmu_dir=fmu_dir)
    error = np.abs(r.vector("planner.theta_ref") - r.vector("plant.theta"))
    expected = np.sum(error[1:], axis=0) * 5e-4
    assert np.allclose(r.metrics["iae_tracking_error_rad_s"], expected, rtol=1e-12, atol=0)
    assert min(expected) > 0


def test_a_plant_file_elsewhere_and_a_partly_tuned_vector_carry_into_tuned_toml(tmp_path, fmu_paths, fmu_dir):
    """The plant by a relative path from the scenario's folder, the controller's Kp given whole and only Kp[2]
    tuned: every trial and tuned.toml keep Kp[1] and Kp[3], and tuned.toml, written elsewhere, runs from a third
    folder with its paths rewritten."""
    import shutil

    (tmp_path / "fmus").mkdir()
    shutil.copy(fmu_paths["DeltaPlant"], tmp_path / "fmus" / "vendor_plant.fmu")
    (tmp_path / "scen").mkdir()
    text = DEFAULT_SCENARIO.read_text().replace('fmu = "DeltaPlant"', 'fmu = "../fmus/vendor_plant.fmu"')
    scenario = tmp_path / "scen" / "s.toml"
    scenario.write_text(text + '\n[fmus.controller.parameters]\nKp = [100.0, 110.0, 120.0]\n'
                               '[tune]\ngains = ["Kp[2]"]\nrobustness = []\n')
    out = tmp_path / "a" / "b" / "out"
    rows, data = _tune([scenario, "--trials", 4, "--workers", 1, "--stop-time", 0.2, "--seed", 1], fmu_dir, out)
    assert [list(r)[1:2] for r in rows][0] == ["Kp[2]"] and rows[0]["Kp[2]"] == "110.0"
    assert len({r["Kp[2]"] for r in rows}) == 4
    tuned = tomllib.loads((out / "tuned.toml").read_text())
    params = tuned["fmus"]["controller"]["parameters"]
    assert params["Kp[1]"] == 100.0 and params["Kp[3]"] == 120.0 and params["Kp[2]"] == data["best"]["gains"]["Kp[2]"]
    assert tuned["fmus"]["plant"]["fmu"] == "../../../fmus/vendor_plant.fmu"
    elsewhere = tmp_path / "c"
    elsewhere.mkdir()
    cwd = os.getcwd()
    try:
        os.chdir(elsewhere)
        assert main(["run", str(out / "tuned.toml"), "--stop-time", "0.2", "--out", "rerun", "--fmu-dir", fmu_dir]) == 0
    finally:
        os.chdir(cwd)
    metrics = json.loads((elsewhere / "rerun" / "metrics.json").read_text())
    assert abs(max(metrics["peak_tracking_error_rad"]) - data["best"]["objective"]) <= 1e-12


def _space(fmu_paths, table, own=None):
    from orchestrator.fmi.files import read_fmu_file
    from orchestrator.tools.tune.spec import TuneSpec, gain_space

    variables = {v.name: v for v in read_fmu_file(fmu_paths["DeltaController"])[0].modelVariables}
    return gain_space(TuneSpec.parse(table, "s.toml"), variables, own or {}, "s.toml")


def test_the_search_space_per_joint_or_shared_log_or_linear(fmu_paths):
    from orchestrator.common.errors import ScenarioError

    joint = _space(fmu_paths, {"per_joint": True, "bounds": {"Ki": [0.0, 50.0], "Kd[2]": [1.0, 2.0]}})
    assert [g.name for g in joint] == [f"{k}[{i}]" for k in ("Kp", "Ki", "Kd") for i in (1, 2, 3)]
    by = {g.name: g for g in joint}
    assert (by["Kp[3]"].low, by["Kp[3]"].high, by["Kp[3]"].log) == (70.0 / 20, 70.0 * 20, True)
    assert (by["Ki[2]"].low, by["Ki[2]"].high, by["Ki[2]"].log) == (0.0, 50.0, False)
    assert (by["Kd[2]"].low, by["Kd[2]"].high, by["Kd[1]"].high) == (1.0, 2.0, 200.0)
    shared = _space(fmu_paths, {}, {"Kd[1]": 0.0, "Kd[2]": 4.0, "Kd[3]": 0.0})
    assert [(g.name, g.elements) for g in shared][2] == ("Kd", ("Kd[1]", "Kd[2]", "Kd[3]"))
    assert (shared[0].low, shared[0].high) == (70.0 / 20, 75.0 * 20)
    assert (shared[2].low, shared[2].high, shared[2].log) == (0.0, 80.0, False)
    with pytest.raises(ScenarioError, match=r"bounds.Kd\[2\]: with per_joint = false"):
        _space(fmu_paths, {"bounds": {"Kd[2]": [1.0, 2.0]}})


def test_a_baseline_outside_its_log_bounds_is_run_and_not_told(tmp_path, fmu_dir):
    scenario = _scenario(tmp_path, "zero", "[fmus.controller.parameters]\nKd = [0.0, 0.0, 0.0]\n"
                                           "[tune]\nbounds = { Kd = [0.1, 50.0] }\nrobustness = []\n")
    rows, data = _tune([scenario, "--trials", 3, "--workers", 1, "--stop-time", 0.2, "--seed", 1], fmu_dir,
                       tmp_path / "out")
    assert rows[0]["Kd[1]"] == "0.0" and rows[0]["status"] == "ok"
    assert len(rows) == 3 and all(0.1 <= float(r["Kd[2]"]) <= 50.0 for r in rows[1:])


def test_the_scheme_given_reaches_every_trial_run(tmp_path, fmu_dir):
    """``--scheme`` (``scheme=``) for tune: the documents the workers parse, every run of a trial, say it, whatever
    the scenario's file says; without it, the file's scheme."""
    from orchestrator.system.scenario import parse_scenario
    from orchestrator.tools.tune.problem import prepare_study
    from orchestrator.tools.tune.trial import trial_runs

    path = _scenario(tmp_path, "scheme")
    path.write_text(path.read_text().replace("[master]\n", '[master]\nscheme = "jacobi"\n', 1))
    for given, expected in ((None, "jacobi"), ("gauss_seidel", "gauss_seidel"), ("jacobi", "jacobi")):
        problem = prepare_study(path, trials=1, stop_time=0.1, fmu_dir=fmu_dir, scheme=given)
        assert problem.scenario.scheme == expected
        runs = trial_runs(problem.shipped, "controller", problem.baseline_values(), ("gain",), problem.stop_time)
        assert [parse_scenario(r["document"]).scheme for r in runs] == [expected] * len(runs)
