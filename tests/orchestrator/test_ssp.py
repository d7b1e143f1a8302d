"""SSP export (``delta-cosim export-ssp``): one archive that libcosim and fmpy.ssp run unchanged.

Each runner runs in its own process (examples/ssp_libcosim.py, examples/ssp_fmpy.py): libcosim's and fmpy's copies
of the FMU libraries never meet. Both are Jacobi masters, so they are compared with the in-process
loop that has their delay, and with our Gauss-Seidel master within the controller's 5 % bound.
"""
import json
import math
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from components.analysis import coupled_pole_radius
from components.closed_loop import simulate
from components.kinematics import inverse_kinematics
from components.pid import PAPER_KD, PIDGains, PIDState, pid_step
from components.plant import ScalarModel
from components.planner import PlannerSettings
from orchestrator.cli import main
from orchestrator.common.errors import ScenarioError
from orchestrator.cosim.master import run
from orchestrator.system.load import load_scenario
from orchestrator.tools.ssp_export import SYSTEM_SSV, export_ssp

HERE = Path(__file__).resolve().parent
SCENARIOS = HERE.parents[1] / "orchestrator" / "scenarios"
RUNNERS = HERE.parents[1] / "examples"
MULTIBODY = SCENARIOS / "star_multibody.toml"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
H = 5e-4
V3 = lambda name: [f"{name}[{i}]" for i in (1, 2, 3)]  # noqa: E731


def _start(runner: str, archive: Path, names) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(RUNNERS / runner), str(archive), *names],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _finish(proc: subprocess.Popen) -> dict:
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err[-3000:]
    lines = [s for s in out.splitlines() if s.startswith("RESULT ")]
    assert lines, out[-3000:] + err[-3000:]
    doc = json.loads(lines[-1][len("RESULT "):])
    doc["log"] = out
    doc["series"] = np.array(doc["series"]).reshape(-1, len(doc["names"]))
    return doc


def _ssv(archive: Path, member: str) -> dict:
    """{name: value} of an .ssv in the archive, typed as it says."""
    with zipfile.ZipFile(archive) as z:
        root = ET.fromstring(z.read(member))
    cast = {"Real": float, "Integer": int, "String": str, "Boolean": lambda v: v == "true"}
    return {p.get("name"): cast[p[0].tag.split("}")[1]](p[0].get("value"))
            for p in root.iterfind(".//ssv:Parameter", NS)}


def _ssd(archive: Path) -> ET.Element:
    with zipfile.ZipFile(archive) as z:
        return ET.fromstring(z.read("SystemStructure.ssd"))


def _peak(reference, measured):
    return np.max(np.abs(np.asarray(reference) - np.asarray(measured)), axis=0)


def _jacobi_from_zero(settings: PlannerSettings, gains: PIDGains, steps: int):
    """fmpy.ssp.simulate_ssp's algorithm (fmpy/ssp/simulation.py) on our loop, from components alone:
    a Jacobi master whose connectors all start at 0.0. Each step sets every input from what the
    connections carried after the previous step, steps every FMU, then reads every output. So the PID's
    first sample sees zeros (tau_0 = 0, not the feedforward) and the plant holds tau_(k-1) over step k.
    Returns (theta_ref, theta) after each step (rad), one row per step."""
    reference, model = settings.plan(), ScalarModel(settings.robot)
    theta, omega, state = list(reference(0.0).theta), [0.0] * 3, PIDState()
    seen, applied = ([0.0] * 3, [0.0] * 3, [0.0] * 3), [0.0] * 3
    refs, thetas = np.empty((steps, 3)), np.empty((steps, 3))
    for k in range(steps):
        ref, meas, ff = seen
        tau, state = pid_step(gains, state, [r - m for r, m in zip(ref, meas)], ff)
        theta, omega = model.rk4_step(theta, omega, applied, gains.sample_time)
        after = reference((k + 1) * gains.sample_time)
        refs[k], thetas[k] = after.theta, theta
        seen, applied = (list(after.theta), list(theta), list(after.tau_ff)), list(tau)
    return refs, thetas


class SetRecorder:
    """Wraps a loaded FMU (``run(..., instrument=...)``) and records every value the master sets by name,
    in the FMU's own variables and units (port maps sit above this wrapper)."""

    def __init__(self, log: dict):
        self.log = log

    def __call__(self, fmu):
        return _Recording(fmu, self.log.setdefault(fmu.name, {}))


class _Recording:
    def __init__(self, fmu, log):
        object.__setattr__(self, "_fmu", fmu)
        object.__setattr__(self, "_log", log)

    def __getattr__(self, name):
        return getattr(self._fmu, name)

    def __setattr__(self, name, value):
        setattr(self._fmu, name, value)

    def set(self, name, value):
        self._log[name] = value
        return self._fmu.set(name, value)


# --- the paper's star ----------------------------------------------------------------------------------------

def test_star_runs_unchanged_in_libcosim_and_fmpy_as_their_delayed_loops(fmu_paths, tmp_path, capsys):
    pytest.importorskip("libcosimpy")
    stop = 3.0
    archive = tmp_path / "star.ssp"
    assert main(["export-ssp", "--out", str(archive), "--stop-time", str(stop),
                 "--fmu-dir", str(Path(fmu_paths["DeltaPlanner"]).parent)]) == 0
    printed = capsys.readouterr().out
    assert "parameter_set=read_ssv(" in printed and "note:" not in printed   # fmpy can run it as it is
    names = V3("planner.theta_ref") + V3("plant.theta")
    procs = {"libcosim": _start("ssp_libcosim.py", archive, names), "fmpy": _start("ssp_fmpy.py", archive, names)}
    steps = round(stop / H)
    settings, gains = PlannerSettings(), PIDGains()
    delayed = simulate(settings.robot, settings.plan(), gains, stop, delayed=True)
    refs, thetas = _jacobi_from_zero(settings, gains, steps)
    ours = run(load_scenario().with_times(stop_time=stop), fmu_paths)
    gauss_seidel = _peak(ours.vector("planner.theta_ref"), ours.vector("plant.theta"))
    lc, fp = _finish(procs["libcosim"]), _finish(procs["fmpy"])

    # libcosim: every step of the delayed in-process loop (row k is after step k)
    assert lc["failed"] is None and len(lc["series"]) == steps
    np.testing.assert_allclose(lc["series"][:, 3:], delayed["theta"][1:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(lc["series"][:, :3], delayed["theta_ref"][1:], rtol=0, atol=1e-12)
    # fmpy: the Jacobi loop from zero connectors; it accumulates t += h, so it may take one step more
    assert len(fp["series"]) in (steps, steps + 1)
    np.testing.assert_allclose(fp["series"][:steps, 3:], thetas, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fp["series"][:steps, :3], refs, rtol=0, atol=1e-9)
    for doc in (lc, fp):
        peak = _peak(doc["series"][:steps, :3], doc["series"][:steps, 3:])
        np.testing.assert_allclose(peak, gauss_seidel, rtol=0.05)
        assert np.all(peak > 1e-4)
    # libcosim applied every value of the bound .ssv files, and warned of none it could not
    assert "SSP parameter set" not in lc["log"]
    for comp in ("planner", "controller", "plant"):
        for name, value in _ssv(archive, f"resources/{comp}.ssv").items():
            assert lc["values"][f"{comp}.{name}"] == value, (comp, name)


def test_ssv_values_are_what_our_master_sets(fmu_paths, tmp_path):
    for source in (None, MULTIBODY):
        scenario = load_scenario(source).with_times(stop_time=2 * H)
        archive = export_ssp(scenario, fmu_paths, tmp_path / "x.ssp").path
        sets = {}
        run(scenario, fmu_paths, instrument=SetRecorder(sets))
        system = _ssv(archive, SYSTEM_SSV)
        for spec in scenario.fmus:
            assert _ssv(archive, f"resources/{spec.name}.ssv") == sets[spec.name], spec.name
            strings = {k for k, v in sets[spec.name].items() if isinstance(v, str)}
            # fmpy's set: all but the Strings, which fmpy cannot set and which here equal the FMU's start values
            assert {k.split(".", 1)[1]: v for k, v in system.items() if k.startswith(spec.name + ".")} == \
                {k: v for k, v in sets[spec.name].items() if k not in strings}
        # the plant starts at the plan's first point, in its own units (deg for the multibody plant)
        settings = PlannerSettings.from_parameters(scenario.fmu("planner").parameters)
        theta0 = inverse_kinematics(settings.robot, settings.waypoint_array()[0])
        names = V3("theta0") if source is None else [f"Joint_{i}.phi_start" for i in (1, 2, 3)]
        scale = 1.0 if source is None else 180 / math.pi
        np.testing.assert_allclose([sets["plant"][n] for n in names], theta0 * scale, rtol=1e-12)


def test_a_string_fmpy_cannot_set_is_kept_for_it_and_named(fmu_paths, tmp_path):
    export = export_ssp(load_scenario().with_parameters("planner", mode="cartesian"), fmu_paths, tmp_path / "c.ssp")
    assert _ssv(export.path, SYSTEM_SSV)["planner.mode"] == "cartesian"    # fmpy then fails, loudly
    assert _ssv(export.path, "resources/planner.ssv")["mode"] == "cartesian"
    assert [s for s in export.fmpy_limits if "planner.mode" in s and "String" in s]


# --- the multibody plant: units, port maps, its own 1 ms step -------------------------------------------------

def test_multibody_archive_carries_the_port_maps_as_transformations_and_the_steps(fmu_paths, tmp_path):
    from fmpy import read_model_description
    from fmpy.ssp.ssd import read_ssd

    scenario = load_scenario(MULTIBODY)
    export = export_ssp(scenario, fmu_paths, tmp_path / "mb.ssp")
    read_ssd(str(export.path))            # valid against fmpy's SSP 1.0 schema
    ssd = _ssd(export.path)
    md = read_model_description(str(fmu_paths["DeltaMultibody"]))
    factor = {u.name: u.baseUnit.factor for u in md.unitDefinitions}     # SI per FMU unit
    wires = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector")):
             c.find("ssc:LinearTransformation", NS) for c in ssd.iterfind(".//ssd:Connection", NS)}
    assert len(wires) == 12
    for j in (1, 2, 3):
        to_rad = wires["plant", f"Joint_{j}.phi", "controller", f"theta[{j}]"]       # deg -> rad
        assert float(to_rad.get("factor")) == pytest.approx(factor["deg"], rel=1e-15)
        to_nmm = wires["controller", f"tau[{j}]", "plant", f"motor_torque_{j}"]      # N*m -> N.mm
        assert float(to_nmm.get("factor")) * factor["N.mm"] == pytest.approx(1.0, rel=1e-15)
        assert float(to_rad.get("offset")) == float(to_nmm.get("offset")) == 0.0
        assert wires["planner", f"theta_ref[{j}]", "controller", f"theta_ref[{j}]"] is None
    units = {c.get("name"): c[0].get("unit") for c in
             ssd.find(".//ssd:Component[@name='plant']", NS).iterfind(".//ssd:Connector", NS)}
    assert units["Joint_1.phi"] == "deg" and units["motor_torque_1"] == "N.mm" and units["tcp_x"] == "mm"
    defined = {u.get("name"): float(u[0].get("factor")) for u in ssd.iterfind("ssd:Units/ssc:Unit", NS)}
    assert defined["deg"] == factor["deg"] and defined["N.mm"] == factor["N.mm"]
    hints = {c.get("name"): float(c.find(".//osp:StepSizeHint", NS).get("value"))
             for c in ssd.iterfind(".//ssd:Component", NS)}
    assert hints == {"planner": H, "controller": scenario.fmu("controller").step_size,
                     "plant": float(md.defaultExperiment.stepSize)}
    assert float(ssd.find(".//osp:FixedStepAlgorithm", NS).get("baseStepSize")) == scenario.step_size
    assert any("LinearTransformation" in s for s in export.fmpy_limits)
    assert any("StepSizeHint" in s for s in export.fmpy_limits)


def _with_kd(scenario, factor):
    return scenario.with_parameters("controller", **{f"Kd[{j}]": k * factor for j, k in zip((1, 2, 3), PAPER_KD)})


def test_multibody_in_libcosim_diverges_where_the_analysis_says_and_a_stable_variant_agrees(fmu_paths, tmp_path):
    pytest.importorskip("libcosimpy")
    if "DeltaMultibody" not in fmu_paths:
        pytest.skip("the multibody plant needs the optional extra 'multibody'")
    scenario = load_scenario(MULTIBODY)
    settings = PlannerSettings.from_parameters(scenario.fmu("planner").parameters)
    theta0 = inverse_kinematics(settings.robot, settings.waypoint_array()[0])
    h = scenario.fmu("controller").step_size

    def radius(kd):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gains = PIDGains(Kd=tuple(k * kd for k in PAPER_KD), sample_time=h)
            return coupled_pole_radius(settings.robot, gains, theta0, h, delayed=True)
    assert radius(1.0) > 1.0 > radius(0.5)   # one sample of delay at 1 ms: the paper's Kd diverges, half of it not

    stop = 2.0
    paper = export_ssp(scenario.with_times(stop_time=1.0), fmu_paths, tmp_path / "paper.ssp").path
    stable = _with_kd(scenario.with_times(stop_time=stop), 0.5)
    archive = export_ssp(stable, fmu_paths, tmp_path / "stable.ssp").path
    names = (V3("planner.theta_ref") + [f"plant.Joint_{j}.phi" for j in (1, 2, 3)] + ["controller.theta[1]",
             "controller.tau[1]", "plant.motor_torque_1"])
    procs = [_start("ssp_libcosim.py", paper, names[:6]), _start("ssp_libcosim.py", archive, names)]
    ours = run(stable, fmu_paths)
    diverged, lc = _finish(procs[0]), _finish(procs[1])
    assert diverged["failed"] is not None and "broke down" in diverged["failed"]["message"] + diverged["log"]

    assert lc["failed"] is None
    s = lc["series"]
    # libcosim applies the transformations and steps the 1 ms FMUs every other base step; its observer
    # shows a 1 ms FMU's values when its step is complete (rows 1, 3, 5, ...; row k: after k + 1 base
    # steps) and holds them over the next row. The controller's input is the plant's output of its
    # previous step, in rad; the plant's torque input is the controller's, in N.mm
    phi, theta_in, tau, torque_in = s[:, 3], s[:, 6], s[:, 7], s[:, 8]
    odd = np.arange(3, len(s) - 1, 2)
    np.testing.assert_array_equal(phi[odd + 1], phi[odd])
    np.testing.assert_allclose(theta_in[odd], phi[odd - 2] * math.pi / 180, rtol=1e-14)
    np.testing.assert_allclose(torque_in[odd], tau[odd - 2] * 1e3, rtol=1e-14)
    # against our Gauss-Seidel master, within the controller's 5 %, the whole run: libcosim's first plant
    # step takes the torque the PID computed during initialisation mode, from outputs our FMUs calculate there
    theirs = _peak(s[:, :3], s[:, 3:6] * math.pi / 180)
    gauss_seidel = _peak(ours.vector("planner.theta_ref")[1:], ours.vector("plant.theta")[1:])
    np.testing.assert_allclose(theirs, gauss_seidel, rtol=0.05)


# --- what cannot be exported ----------------------------------------------------------------------------------

def test_what_cannot_be_exported_is_refused_by_name(fmu_paths, tmp_path):
    star = load_scenario()
    with pytest.raises(ScenarioError, match=r"\[fmus.plant\].*model_exchange.*co-simulation FMUs only"):
        export_ssp(star.with_fmu("plant", str(fmu_paths["DeltaPlant"]), "model_exchange"), fmu_paths,
                   tmp_path / "me.ssp")
    with pytest.raises(ScenarioError, match=r"torque_limit = inf: libcosim reads finite numbers only"):
        export_ssp(star.with_parameters("controller", torque_limit=math.inf), fmu_paths, tmp_path / "inf.ssp")
    with pytest.raises(ScenarioError, match=r"must end in \.ssp"):
        export_ssp(star, fmu_paths, tmp_path / "star.zip")
    if "DeltaPlantNative3" in fmu_paths:
        with pytest.raises(ScenarioError, match=r"FMI 3\.0 FMU and cannot be exported"):
            export_ssp(star.with_fmu("plant", str(fmu_paths["DeltaPlantNative3"])), fmu_paths, tmp_path / "3.ssp")
    assert not list(tmp_path.iterdir())      # nothing half written
