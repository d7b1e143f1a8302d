"""Joint limits, a path tolerance and time-optimal timing, through the planner FMU and delta-cosim run."""
import json

import numpy as np
import pytest

from components.limits import JointLimits
from components.path_tolerance import samples_for_tolerance
from components.planner import PlannerSettings
from components.time_optimal import time_optimal_plan
from orchestrator.cli import main
from orchestrator.system.scenario import DEFAULT_SCENARIO

LIMITS = dict(max_velocity=[2.0, 2.0, 2.0], max_acceleration=[20.0, 20.0, 20.0], max_torque=[1.2, 1.2, 1.2])


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths):
    return str(next(iter(fmu_paths.values())).parent)


def _scenario(tmp_path, stop, **planner):
    lines = "".join(f"{json.dumps(key)} = {json.dumps(value)}\n" for key, value in planner.items())
    text = DEFAULT_SCENARIO.read_text().replace('feedforward = "hold"', 'feedforward = "hold"\n' + lines)
    (tmp_path / "s.toml").write_text(text.replace("stop_time = 10.0", f"stop_time = {stop}"))
    return tmp_path / "s.toml"


def _run(tmp_path, fmu_dir, stop, *args, **planner):
    code = main(["run", str(_scenario(tmp_path, stop, **planner)), "--out", str(tmp_path / "o"), "--fmu-dir", fmu_dir,
                 *args])
    return code, tmp_path / "o"


def _recorded(out, name):
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    data = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
    return data[:, 0], data[:, [header.index(f"{name}[{j}]") for j in (1, 2, 3)]]


def test_a_plan_outside_its_limits_stops_the_run_naming_joint_quantity_peak_and_limit(tmp_path, fmu_dir, capsys):
    code, out = _run(tmp_path, fmu_dir, 1.0, **{"max_velocity[2]": 0.2})
    err = capsys.readouterr().err
    assert code == 2 and not (out / "results.csv").exists()
    assert "joint 2 velocity peak 0.3094 rad/s" in err and "exceeds max_velocity = 0.2 rad/s" in err, err


def test_scale_slows_the_plan_until_the_limits_hold(tmp_path, fmu_dir):
    code, out = _run(tmp_path, fmu_dir, 16.0, limits="scale", **{"max_velocity[2]": 0.2})
    assert code == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["plan_time_scale"] == pytest.approx(0.3094 / 0.2, rel=2e-3)     # velocity scales as 1/k
    assert metrics["plan_duration_s"] == pytest.approx(9.8818 * metrics["plan_time_scale"], rel=1e-4)
    _, omega = _recorded(out, "planner.omega_ref")
    assert np.max(np.abs(omega[:, 1])) <= 0.2 and np.max(np.abs(omega[:, 1])) > 0.2 * (1 - 1e-3)


def test_path_tolerance_chooses_the_samples_per_segment(tmp_path, fmu_dir):
    settings = PlannerSettings()
    chosen = samples_for_tolerance(settings.robot, settings.cartesian_plan(), 5e-5)
    code, out = _run(tmp_path, fmu_dir, 1.0, path_tolerance=5e-5)
    assert code == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert chosen.samples_per_segment > 10 and metrics["peak_path_deviation_m"] <= 5e-5


def test_time_optimal_plan_is_played_out_and_then_held_at_rest(tmp_path, fmu_dir):
    settings = PlannerSettings()
    direct = time_optimal_plan(settings.robot, settings.plan().joint, JointLimits(**LIMITS),
                               segment_starts=settings.cartesian_plan().starts)
    # the scenario file the README runs: 3 s, timing = "time_optimal" under LIMITS
    scenario = DEFAULT_SCENARIO.with_name("star_time_optimal.toml")
    out = tmp_path / "o"
    assert main(["run", str(scenario), "--out", str(out), "--fmu-dir", fmu_dir]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["plan_duration_s"] == pytest.approx(direct.t_end - direct.t_start, rel=1e-12)
    assert 2.0 < metrics["plan_duration_s"] < 2.5                       # the paper's star takes 9.88 s
    t, omega = _recorded(out, "planner.omega_ref")
    _, alpha = _recorded(out, "planner.alpha_ref")
    _, theta = _recorded(out, "planner.theta_ref")
    assert np.max(np.abs(omega)) <= 2.0 and np.max(np.abs(alpha)) <= 20.0
    after = t >= metrics["plan_duration_s"]
    assert after.sum() > 100 and np.all(omega[after] == 0.0) and np.all(theta[after] == theta[after][0])
    np.testing.assert_allclose(theta[after][0], settings.plan().joint.samples[-1], atol=1e-12)


def test_time_optimal_in_cartesian_mode_is_refused(tmp_path, fmu_dir, capsys):
    code, _ = _run(tmp_path, fmu_dir, 1.0, "--mode", "cartesian", timing="time_optimal", **LIMITS)
    assert code == 2 and "timing='time_optimal' needs mode='combined'" in capsys.readouterr().err
