"""delta-cosim identify: plant parameters fitted to logs made in the test by a plant whose parameters are known,
each candidate a real co-simulation on a Dask LocalCluster (a worker's host process)."""
import csv
import json

import numpy as np
import pytest

from orchestrator.cli import main
from orchestrator.system.scenario import DEFAULT_SCENARIO

pytest.importorskip("distributed")

STOP = 1.5                     # s of the star: short logs keep each fit in seconds
TRUTH = {"payload": 0.25, "m_b": 0.40, "friction_viscous[1]": 0.02, "friction_coulomb[1]": 0.015}
ESTIMATE = ["payload=0:1", "m_b=0.1:1", "friction_viscous[1]=0:0.1", "friction_coulomb[1]=0:0.1"]
SIGMA = {"plant.theta": 1e-5, "controller.tau": 1e-3}    # rad, N*m
SEEDS = (1, 2, 3)


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths):
    return str(next(iter(fmu_paths.values())).parent)


def _star(tmp, name, params=None, stop=STOP, extra=""):
    text = DEFAULT_SCENARIO.read_text().replace("stop_time = 10.0", f"stop_time = {stop}") + extra
    if params:
        text += "\n[fmus.plant.parameters]\n" + "".join(f'"{k}" = {v!r}\n' for k, v in params.items())
    path = tmp / f"{name}.toml"
    path.write_text(text)
    return path


def _known(tmp, *estimated):
    """The star with TRUTH's values for every parameter not ``estimated`` (the fit starts the others from the
    defaults)."""
    return _star(tmp, "known_" + "_".join(n.split("[")[0] for n in estimated),
                 {k: v for k, v in TRUTH.items() if k not in estimated})


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], float)


def _write(path, head, data):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(head)
        w.writerows([[repr(float(v)) for v in row] for row in data])


def _noisy(clean, out, seed):
    head, data = _read(clean)
    rng = np.random.default_rng(seed)
    for j, n in enumerate(head):
        sigma = next((s for p, s in SIGMA.items() if n.startswith(p + "[")), 0.0)
        if sigma:
            data[:, j] += rng.normal(0.0, sigma, len(data))
    _write(out, head, data)
    return out


@pytest.fixture(scope="module")
def logs(tmp_path_factory, fmu_dir):
    """The star made by the C plant with TRUTH, clean (results.csv); the path the fits start from: the scenario
    with the default plant."""
    tmp = tmp_path_factory.mktemp("identify")
    truth = _star(tmp, "truth", TRUTH)
    assert main(["run", str(truth), "--plant", "DeltaPlantNative", "--out", str(tmp / "truth"), "--fmu-dir",
                 fmu_dir]) == 0
    return tmp, tmp / "truth" / "results.csv"


def _identify(args, fmu_dir, out):
    assert main(["identify", *map(str, args), "--out", str(out), "--fmu-dir", fmu_dir, "--workers", "2"]) == 0
    return json.loads((out / "identify.json").read_text())


def test_recovery_from_noisy_logs_within_the_intervals(logs, fmu_dir):
    """Three seeds of noise on the C plant's log, each fitted with the Python plant: every estimate within
    4 standard errors of the truth, and the truth inside its 95 % interval for at least 10 of the 12 values
    (measured here: 12 of 12) and inside its 99 % interval for all."""
    tmp, clean = logs
    in95 = in99 = 0
    for seed in SEEDS:
        log = _noisy(clean, tmp / f"noisy{seed}.csv", seed)
        data = _identify([log, _star(tmp, "start"), "--estimate", *ESTIMATE], fmu_dir, tmp / f"fit{seed}")
        for name, truth in TRUTH.items():
            e = data["estimates"][name]
            assert abs(e["estimate"] - truth) < 4 * e["stderr"], (seed, name, e, truth)
            assert e["stderr"] < 0.02 * truth
            in95 += e["ci95"][0] <= truth <= e["ci95"][1]
            in99 += e["ci99"][0] <= truth <= e["ci99"][1]
        assert 0.7e-5 < data["noise"]["measured"] < 1.3e-5 and 0.7e-3 < data["noise"]["torque"] < 1.3e-3
    assert in95 >= 10 and in99 == 12, (in95, in99)


def test_a_pair_the_log_cannot_separate_is_flagged(logs, fmu_dir):
    """m_p and payload enter the lumped model only as their sum (m_eq = m_p + m_l + payload)."""
    tmp, clean = logs
    data = _identify([clean, _known(tmp, "payload"), "--estimate", "payload=0:1", "m_p=0.05:1",
                      "--noise", "measured=1e-5,torque=1e-3"], fmu_dir, tmp / "pair")
    warnings = data["correlation"]["warnings"]
    assert any("payload and m_p" in w and "not separable from this log" in w for w in warnings), warnings
    r = np.array(data["correlation"]["matrix"])
    assert r[0, 1] < -0.95 and r[0, 0] == pytest.approx(1.0)
    # their intervals say so: unbounded, or wider than the whole range, never the precision of the sum
    for name in ("payload", "m_p"):
        se = data["estimates"][name]["stderr"]
        assert se is None or se > 1.0, (name, se)
    # the sum is what the log fixes
    total = data["estimates"]["payload"]["estimate"] + data["estimates"]["m_p"]["estimate"]
    assert total == pytest.approx(TRUTH["payload"] + 0.2231, abs=1e-4)


def test_replay_recovers_on_short_windows(logs, fmu_dir):
    """The logged torques drive the plant alone, 0.25 s at a time from the logged state. On the clean log:
    replay feeds the logged torque in as it is, so noise on it would be noise on an input, which the output
    error does not model (docs/identification.md measures the bias it gives)."""
    tmp, clean = logs
    data = _identify([clean, _known(tmp, "payload", "friction_viscous[1]"), "--method", "replay", "--window",
                      "0.25", "--estimate", "payload=0:1", "friction_viscous[1]=0:0.1",
                      "--noise", "measured=1e-5"], fmu_dir, tmp / "replay")
    for name in ("payload", "friction_viscous[1]"):
        e = data["estimates"][name]
        assert abs(e["estimate"] - TRUTH[name]) < 1e-5 * TRUTH[name], (name, e)
    assert list(data["fit"]["nrmse"]) == ["plant.theta[1]", "plant.theta[2]", "plant.theta[3]"]
    assert data["method"] == "replay" and data["window_s"] == 0.25


def _nrmse(log, run):
    """NRMSE per signal of a results.csv against a log, computed here on the log's rows after its first."""
    head, logged = _read(log)
    rhead, ran = _read(run)
    out = {}
    for j, n in enumerate(head):
        if n.startswith(("plant.theta[", "controller.tau[")):
            sim = np.interp(logged[1:, 0], ran[:, 0], ran[:, rhead.index(n)])
            out[n] = float(np.sqrt(np.mean((sim - logged[1:, j]) ** 2)) / np.std(logged[1:, j]))
    return out


def test_identified_toml_reproduces_the_fit_and_the_validation_reports_its_nrmse(logs, fmu_dir):
    tmp, clean = logs
    log = _noisy(clean, tmp / "valfit.csv", 11)
    # the validation path: the star from another speed, made the same way
    other = _star(tmp, "other_truth", TRUTH, stop=1.0)
    other.write_text(other.read_text().replace("speed = 0.08", "speed = 0.12"))
    assert main(["run", str(other), "--plant", "DeltaPlantNative", "--out", str(tmp / "other"), "--fmu-dir",
                 fmu_dir]) == 0
    vlog = _noisy(tmp / "other" / "results.csv", tmp / "vlog.csv", 12)
    vscenario = _star(tmp, "other_start", {k: v for k, v in TRUTH.items() if k not in ("payload", "friction_viscous[1]")},
                      stop=1.0)
    vscenario.write_text(vscenario.read_text().replace("speed = 0.08", "speed = 0.12"))
    out = tmp / "val"
    data = _identify([log, _known(tmp, "payload", "friction_viscous[1]"), "--estimate", "payload=0:1",
                      "friction_viscous[1]=0:0.1", "--validate", vlog, "--validate-scenario", vscenario], fmu_dir, out)
    assert (out / "identify.png").is_file() and (out / "identify_validation.png").is_file()
    assert main(["run", str(out / "identified.toml"), "--stop-time", str(STOP), "--out", str(tmp / "again"),
                 "--fmu-dir", fmu_dir]) == 0
    mine = _nrmse(log, tmp / "again" / "results.csv")
    assert mine == pytest.approx(data["fit"]["nrmse"], rel=1e-9)
    # the validation: the estimates in the validation scenario, against its log
    values = {**TRUTH, **{n: e["estimate"] for n, e in data["estimates"].items()}}
    check = _star(tmp, "check", values, stop=1.0)
    check.write_text(check.read_text().replace("speed = 0.08", "speed = 0.12"))
    assert main(["run", str(check), "--out", str(tmp / "check"), "--fmu-dir", fmu_dir]) == 0
    assert _nrmse(vlog, tmp / "check" / "results.csv") == pytest.approx(data["validation"]["nrmse"], rel=1e-9)
    assert data["validation"]["nrmse_max"] == max(data["validation"]["nrmse"].values()) < 0.05


def _drop(name):
    def edit(head, data):
        j = head.index(name)
        return head[:j] + head[j + 1:], np.delete(data, j, axis=1)
    return edit


BAD = [
    (_drop("plant.theta[2]"), [], "no column 'plant.theta[2]'"),
    (_drop("controller.tau[1]"), [], "no column 'controller.tau[1]'"),
    (lambda h, d: (h, d[[0, 2, 1] + list(range(3, len(d)))]), [], "does not increase"),
    (None, ["--estimate", "payloads=0:1"], "no parameter 'payloads'"),
    (None, ["--estimate", "theta[1]=0:1"], "not a Real parameter"),
    (None, ["--estimate", "payload=1:0"], "LO 1.0 must be below HI 0.0"),
    (None, ["--estimate", "payload=0:1:2"], "START 2.0 lies outside"),
    (None, ["--estimate", "payload=0:1", "--method", "ols"], "--method"),
    (None, ["--estimate", "payload=0:1", "--noise", "angle=1e-5"], "--noise"),
]


@pytest.mark.parametrize("edit, flags, said", BAD, ids=[b[2] for b in BAD])
def test_bad_input_exits_2_with_one_line(logs, fmu_dir, capsys, edit, flags, said):
    tmp, clean = logs
    log = clean
    if edit is not None:
        head, data = edit(*_read(clean))
        log = tmp / "bad.csv"
        _write(log, head, data)
    args = ["identify", str(log), str(_star(tmp, "start")), *(flags or ["--estimate", "payload=0:1"]),
            "--out", str(tmp / "bad_out"), "--fmu-dir", fmu_dir]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and said in err[0], err
    assert not (tmp / "bad_out").exists()


def _resampled(clean, out, offset=3e-4, every=7e-4):
    """The clean log linearly interpolated at times off the 0.5 ms grid (``offset`` + k ``every``)."""
    head, data = _read(clean)
    t = np.arange(offset, data[-1, 0], every)
    _write(out, head, np.column_stack([t] + [np.interp(t, data[:, 0], data[:, j]) for j in range(1, len(head))]))
    return out


@pytest.mark.parametrize("method", ["closed_loop", "replay"])
def test_a_log_off_the_step_grid_with_other_noise_through_python(logs, fmu_dir, method):
    """orchestrator.identify on a log sampled every 0.7 ms from 0.3 ms, noise 3x the defaults: the fit estimates
    the noise levels (a second pass), recovers the values and returns its table and its figure."""
    import orchestrator

    tmp, clean = logs
    head, data = _read(_resampled(clean, tmp / f"offgrid_{method}.csv"))
    rng = np.random.default_rng(5)
    for j, n in enumerate(head):
        sigma = 3e-5 if n.startswith("plant.theta[") else 3e-3 if n.startswith("controller.tau[") else 0.0
        data[:, j] += rng.normal(0.0, sigma, len(data)) if sigma and method == "closed_loop" else 0.0
    log = tmp / f"offgrid_noisy_{method}.csv"
    _write(log, head, data)
    r = orchestrator.identify(log, _known(tmp, "payload", "friction_viscous[1]"), method=method, window=0.25,
                              estimate={"payload": (0.0, 1.0), "friction_viscous[1]": (0.0, 0.1)},
                              fmu_dir=fmu_dir, workers=2)
    for name in ("payload", "friction_viscous[1]"):
        e = r.estimates[name]
        # replay: the plant's torque is re-interpolated from the 0.7 ms samples, no longer the one it was driven
        # by (measured 2.5e-3 relative on the viscous term)
        tolerance = max(4 * e["stderr"], 2e-3 * TRUTH[name]) if method == "closed_loop" else 5e-3 * TRUTH[name]
        assert abs(e["estimate"] - TRUTH[name]) < tolerance, (name, e)
    if method == "closed_loop":
        assert r.summary["passes"] >= 2
        assert r.summary["noise"]["measured"] == pytest.approx(3e-5, rel=0.1)
        assert r.summary["noise"]["torque"] == pytest.approx(3e-3, rel=0.1)
    table = r.to_pandas()
    assert list(table["name"]) == ["payload", "friction_viscous[1]"] and r.covariance.shape == (2, 2)
    assert len(r.plot().axes) == (12 if method == "closed_loop" else 6)


def test_the_scheme_given_reaches_the_validation_run(logs, fmu_dir):
    """``--scheme`` (``scheme=``) for identify: the fit's runs and the validation log's run alike, whatever the
    scenario's file says; without it, the file's scheme."""
    from orchestrator.tools.identify.problem import prepare_fit
    from orchestrator.tools.identify.run import prepare_validation

    tmp, clean = logs
    path = _star(tmp, "schemes")
    path.write_text(path.read_text().replace("[master]\n", '[master]\nscheme = "jacobi"\n', 1))
    for given, expected in ((None, "jacobi"), ("gauss_seidel", "gauss_seidel"), ("jacobi", "jacobi")):
        problem = prepare_fit(clean, path, estimate={"payload": (0.0, 1.0)}, fmu_dir=fmu_dir, scheme=given)
        validation = prepare_validation(problem, clean, None, fmu_dir=fmu_dir, scheme=given)
        assert problem.scenario.scheme == validation.scenario.scheme == expected
        assert validation.document["master"]["scheme"] == expected
