"""The exchange at each communication point follows what the FMUs declare: dependency order, algebraic
loops solved by iteration (or reported when they diverge), every output type recorded, inputs from files,
terminate requests ending the run, a run without [metrics]. Real FMUs through the real master."""
import csv
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from fmu_edit import copy_fmu

from orchestrator.cli import main
from orchestrator.cosim.master import InitialisationError, run
from orchestrator.system.scenario import DEFAULT_SCENARIO, parse_scenario


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths):
    return str(next(iter(fmu_paths.values())).parent)


@pytest.fixture(scope="module")
def gain(test_fmu):
    return test_fmu("fmus/gain_fmu.py")


@pytest.fixture(scope="module")
def signals(test_fmu):
    return test_fmu("fmus/signals_fmu.py")


def _star(stop, step=5e-4, plant=None, order=("planner", "controller", "plant")):
    data = tomllib.loads(DEFAULT_SCENARIO.read_text())
    data["master"].update(stop_time=stop, step_size=step)
    if plant is not None:
        data["fmus"]["plant"]["fmu"] = str(plant)
    data["fmus"] = {name: data["fmus"][name] for name in order}
    return parse_scenario(data)


def _undeclared(src, dst):
    """The FMU ``src`` as an exporter that writes no output dependencies would have it (pythonfmu's default)."""
    def edit(root):
        for unknown in root.iter("Unknown"):
            unknown.attrib.pop("dependencies", None)
            unknown.attrib.pop("dependenciesKind", None)
    return copy_fmu(src, dst, edit=edit)


# --- dependency order and loops --------------------------------------------------------------------

@pytest.mark.parametrize("step", [5e-4, 1e-3])
def test_a_plant_declaring_no_dependencies_runs_as_the_one_that_does(fmu_paths, tmp_path, step):
    """With its dependencies removed the plant is direct feedthrough by the standard: the loop through the
    controller is solved each step, and the star is the declared plant's to 1e-12 rad, also at 1 ms where
    one step of delay would make it unstable (docs/results.md)."""
    plant = _undeclared(fmu_paths["DeltaPlant"], tmp_path / "DeltaPlant.fmu")
    declared = run(_star(1.0, step), fmu_paths)
    undeclared = run(_star(1.0, step, plant), fmu_paths)
    assert undeclared.complete and len(undeclared.loops) == 1
    assert np.max(np.abs(undeclared.vector("plant.theta") - declared.vector("plant.theta"))) <= 1e-12
    assert np.max(np.abs(undeclared.vector("controller.tau") - declared.vector("controller.tau"))) <= 1e-12


def test_run_prints_the_loop_it_found(fmu_paths, fmu_dir, tmp_path, capsys):
    plant = _undeclared(fmu_paths["DeltaPlant"], tmp_path / "DeltaPlant.fmu")
    assert main(["run", "--stop-time", "0.05", "--plant", str(plant), "--out", str(tmp_path / "o"),
                 "--fmu-dir", fmu_dir]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "algebraic loop" in line]
    assert lines == ["delta-cosim: algebraic loop: controller.tau -> plant.tau ... plant.theta -> controller.theta "
                     "(plant declares no output dependencies: each output taken to depend on each input); "
                     "solved by iteration"]


def test_a_plant_listed_before_its_controller_gets_this_steps_torque(fmu_paths):
    """The order comes from the dependencies, not from the listing: the same run to the last bit."""
    listed = run(_star(0.5), fmu_paths)
    reordered = run(_star(0.5, order=("plant", "controller", "planner")), fmu_paths)
    assert not reordered.loops
    for name in ("plant.theta", "controller.tau", "planner.theta_ref"):
        assert np.array_equal(reordered.vector(name), listed.vector(name))


def _ring(gain_path, k_a, extra=""):
    """Two GainOffset FMUs in a ring: a.y = k_a * a.u + 1 feeds b.u, b.y = b.u feeds a.u."""
    return f"""
[master]
stop_time = 0.01
step_size = 0.001
{extra}
[fmus.a]
fmu = "{gain_path}"
parameters = {{ k = {k_a}, b = 1.0 }}
[fmus.b]
fmu = "{gain_path}"
[[connections]]
from = "a.y"
to = "b.u"
[[connections]]
from = "b.y"
to = "a.u"
"""


def test_a_loop_of_two_feedthrough_fmus_converges_to_its_fixed_point(gain):
    """y_a = u_a / 2 + 1 and y_b = u_b wired in a ring: the fixed point y = y / 2 + 1 is 2."""
    res = run(parse_scenario(tomllib.loads(_ring(gain, 0.5))), {})
    assert res.loops == ["a.y -> b.u ... b.y -> a.u (a and b declare no output dependencies: each output taken "
                         "to depend on each input)"]
    for name in ("a.y", "b.y"):
        assert np.all(np.abs(res.column(name) - 2.0) <= 2e-10)


def test_a_diverging_loop_ends_the_run_naming_it(gain, tmp_path, capsys):
    """With a gain of 2 the iteration y <- 2 y + 1 runs away: exit 1, the loop, the time and the residual."""
    path = tmp_path / "ring.toml"
    path.write_text(_ring(gain, 2.0, "loop_iterations = 30"))
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "the algebraic loop a.y -> b.u ... b.y -> a.u" in err and "did not converge at t = 0 s" in err
    assert "after 30 iterations" in err and "loop_tolerance 1e-10" in err
    assert "Traceback" not in err


def test_a_loop_that_settles_on_nan_is_recorded_under_non_finite_record(gain):
    """k_a = NaN: the ring's fixed point is NaN, which stays NaN from one sweep to the next; recorded, that is
    a converged loop and NaN rows, not a loop that fails to converge (and under the default, the run stops)."""
    recorded = run(parse_scenario(tomllib.loads(_ring(gain, "nan", 'non_finite = "record"'))), {})
    assert recorded.complete and np.all(np.isnan(recorded.column("a.y"))) and np.all(np.isnan(recorded.column("b.y")))
    with pytest.raises(InitialisationError, match=r"FMU 'a': fmi2GetReal failed at t = 0 s: output y = nan is not "
                                                  r"finite"):
        run(parse_scenario(tomllib.loads(_ring(gain, "nan"))), {})


# --- types, inputs, termination, no metrics -----------------------------------------------------------

def _signals_scenario(tmp_path, signals, rows, stop=0.01, step=0.001, stop_at=0.0, connections=""):
    (tmp_path / "in.csv").write_text(rows)
    path = tmp_path / "s.toml"
    path.write_text(f"""
[master]
stop_time = {stop}
step_size = {step}
[fmus.m]
fmu = "{signals}"
parameters = {{ stop_at = {stop_at} }}
[[inputs]]
file = "in.csv"
fmu = "m"
{connections}
""")
    return path


def _csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def test_every_type_is_recorded_in_its_own_form(signals, tmp_path):
    """Integers as integers, Booleans 0/1, Strings as text (quoted where CSV needs it), a header name with a
    comma quoted; Reals linear between rows, everything else held, the later of two rows at one time."""
    rows = ('time,x,n,flag,label\n'
            '0.0,0.0,7,true,"a, b"\n'
            '0.004,4.0,2147483647,1,plain\n'
            '0.004,-4.0,-2147483648,false,"say ""hi"""\n')
    path = _signals_scenario(tmp_path, signals, rows)
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 0
    raw = (tmp_path / "o" / "results.csv").read_text().splitlines()[0]
    assert raw.endswith(',"m.A[1,2]"')
    header, body = _csv(tmp_path / "o" / "results.csv")
    col = {name: [r[header.index(name)] for r in body] for name in header}
    assert col["time"][:5] == ["0.0", "0.001", "0.002", "0.003", "0.004"]
    assert [float(x) for x in col["m.x_out"][:4]] == pytest.approx([0.0, 1.0, 2.0, 3.0], rel=1e-14)   # linear
    assert col["m.x_out"][4:] == ["-4.0"] * 7                      # from 4 ms on, the later row
    assert col["m.n_out"] == ["7"] * 4 + ["-2147483648"] * 7        # held, exact, never "7.0"
    assert col["m.flag_out"] == ["1"] * 4 + ["0"] * 7
    assert col["m.label_out"] == ["a, b"] * 4 + ['say "hi"'] * 7
    assert col["m.count"] == [str(k) for k in range(11)]
    assert col["m.A[1,2]"] == [repr(2.0 * float(x)) for x in col["m.x_out"]]


def test_an_input_file_refuses_what_it_cannot_feed(signals, tmp_path, capsys):
    cases = {"time,nothing\n0,1\n": "column 'nothing' names no input of FMU 'm'",
             "time,x\n0,1\n0.5,2\n0.25,3\n": "row 4: the time goes backwards",
             "time,n\n0,1.5\n": "n is an Integer, got '1.5'",
             "time,x\n0,1\n": None}
    for rows, message in cases.items():
        path = _signals_scenario(tmp_path, signals, rows,
                                 connections='[[connections]]\nfrom = "m.x_out"\nto = "m.x"' if message is None else "")
        assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1
        assert (message or "column 'x' feeds m.x, which the connection from m.x_out already feeds") in err


def test_a_terminate_request_ends_the_run_and_keeps_everything(signals, tmp_path, capsys):
    """A step discarded with no error and fmi2Terminated set (pythonfmu reports it so): exit 0, a last row at
    fmi2LastSuccessfulTime, one line on stderr, stopped_by in metrics.json."""
    path = _signals_scenario(tmp_path, signals, "time,x\n0,1\n", stop=0.02, stop_at=0.007)
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 0
    assert "delta-cosim: FMU 'm' ended the simulation at t = 0.007 s" in capsys.readouterr().err
    header, body = _csv(tmp_path / "o" / "results.csv")
    assert [r[0] for r in body] == [repr(k * 0.001) for k in range(8)] + ["0.007"]
    assert body[-1][header.index("m.count")] == "7"
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert metrics["stopped_by"] == {"fmu": "m", "time": 0.007}
    assert (tmp_path / "o" / "outputs.png").stat().st_size > 10_000


def test_a_run_without_metrics_only_records(gain, tmp_path):
    path = tmp_path / "one.toml"
    path.write_text(f'[master]\nstop_time = 0.01\nstep_size = 0.001\n[fmus.g]\nfmu = "{gain}"\n'
                    f'parameters = {{ b = 3.0 }}\n')
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 0
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert metrics["steps"] == 10 and metrics["stopped_by"] is None and "peak_tracking_error_rad" not in metrics
    header, body = _csv(tmp_path / "o" / "results.csv")
    assert header == ["time", "g.y"] and all(r[1] == "3.0" for r in body)


def test_torques_logged_from_a_run_drive_the_plant_alone_to_the_same_angles(fmu_paths, fmu_dir, tmp_path):
    """The README's use case: a torque log (here the coupled run's own, from its results.csv) fed to the
    plant through [[inputs]] gives the coupled run's angles, bit for bit: a Real input at a row's time is
    that row's value, held over the step as the coupled plant's was."""
    assert main(["run", "--stop-time", "0.5", "--out", str(tmp_path / "coupled"), "--fmu-dir", fmu_dir]) == 0
    header, body = _csv(tmp_path / "coupled" / "results.csv")
    taus = [header.index(f"controller.tau[{i}]") for i in (1, 2, 3)]
    theta = np.array([[float(r[header.index(f"plant.theta[{i}]")]) for i in (1, 2, 3)] for r in body])
    with open(tmp_path / "torques.csv", "w") as f:
        f.write("time,tau[1],tau[2],tau[3]\n")
        f.writelines(",".join([r[0]] + [r[j] for j in taus]) + "\n" for r in body)
    (tmp_path / "plant.toml").write_text(f"""
[master]
stop_time = 0.5
step_size = 5e-4
[fmus.plant]
fmu = "{fmu_paths['DeltaPlant']}"
parameters = {{ theta0 = {list(map(float, theta[0]))} }}
[[inputs]]
file = "torques.csv"
fmu = "plant"
""")
    assert main(["run", str(tmp_path / "plant.toml"), "--out", str(tmp_path / "alone")]) == 0
    header2, body2 = _csv(tmp_path / "alone" / "results.csv")
    alone = np.array([[float(r[header2.index(f"plant.theta[{i}]")]) for i in (1, 2, 3)] for r in body2])
    assert np.array_equal(alone, theta)


def test_the_readme_replay_example_follows_the_logged_run(fmu_paths, fmu_dir, tmp_path):
    """examples/replay_torques.toml: torques logged every 5 ms, interpolated, keep the open-loop plant within
    0.25 mrad of the coupled run over 2 s (0.04 mrad over the first second)."""
    example = Path(__file__).resolve().parents[2] / "examples" / "replay_torques.toml"
    assert main(["run", str(example), "--out", str(tmp_path / "replay"), "--fmu-dir", fmu_dir]) == 0
    header, body = _csv(tmp_path / "replay" / "results.csv")
    replay = np.array([[float(r[header.index(f"plant.theta[{i}]")]) for i in (1, 2, 3)] for r in body])
    coupled = run(_star(2.0), fmu_paths).vector("plant.theta")
    error = np.max(np.abs(replay - coupled), axis=1)
    assert error[:2001].max() < 4e-5 and error.max() < 2.5e-4
