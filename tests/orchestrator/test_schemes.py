"""``[master] scheme``: Gauss-Seidel (ours, the default) and Jacobi (libcosim's). Under Jacobi the star equals
libcosim's run of the same FMUs; no loop is detected or iterated, and analyze reports the delayed loop."""
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from fmu_edit import copy_fmu

from orchestrator.cli import main
from orchestrator.cosim.master import run
from orchestrator.system.scenario import DEFAULT_SCENARIO, ScenarioError, parse_scenario
from orchestrator.tools.ssp_export import export_ssp

ROOT = Path(__file__).resolve().parents[2]
V3 = lambda name: [f"{name}[{i}]" for i in (1, 2, 3)]  # noqa: E731


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths):
    return str(next(iter(fmu_paths.values())).parent)


def _star(stop, **master):
    data = tomllib.loads(DEFAULT_SCENARIO.read_text())
    data["master"].update(stop_time=stop, **master)
    return data


def _toml(data) -> str:
    from orchestrator.tools.sweep import toml_text
    return toml_text(data)


def test_the_jacobi_star_equals_libcosim_on_the_same_fmus(fmu_paths, tmp_path):
    pytest.importorskip("libcosimpy")
    stop = 10.0
    scenario = parse_scenario(_star(stop, scheme="jacobi"))
    archive = export_ssp(scenario, fmu_paths, tmp_path / "jacobi.ssp").path
    theirs = subprocess.Popen([sys.executable, str(ROOT / "examples" / "ssp_libcosim.py"), str(archive),
                               *V3("plant.theta")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ours = run(scenario, fmu_paths)
    gauss_seidel = run(parse_scenario(_star(stop)), fmu_paths)
    out, err = theirs.communicate(timeout=900)
    assert theirs.returncode == 0, err[-3000:]
    lc = np.array(json.loads([s for s in out.splitlines() if s.startswith("RESULT ")][-1][7:])["series"])
    theta = ours.vector("plant.theta")
    assert len(lc) == len(theta) - 1 == round(stop / 5e-4)
    # our row k + 1 (t_(k+1)) is libcosim's row k (after step k + 1)
    assert np.max(np.abs(theta[1:] - lc)) <= 1e-12
    assert np.max(np.abs(gauss_seidel.vector("plant.theta")[1:] - lc)) > 1e-7     # the schemes differ
    assert ours.loops == []


def test_under_jacobi_no_loop_is_detected_and_the_loop_settings_get_a_note(fmu_paths, fmu_dir, tmp_path, capsys):
    def undeclared(root):        # the plant as an exporter without output dependencies writes it: a loop
        for unknown in root.iter("Unknown"):
            unknown.attrib.pop("dependencies", None)
            unknown.attrib.pop("dependenciesKind", None)
    plant = copy_fmu(fmu_paths["DeltaPlant"], tmp_path / "DeltaPlant.fmu", edit=undeclared)
    for scheme, loops, note in (("gauss_seidel", 1, False), ("jacobi", 0, True)):
        data = _star(0.05, scheme=scheme, loop_tolerance=1e-9)
        data["fmus"]["plant"]["fmu"] = str(plant)
        (tmp_path / f"{scheme}.toml").write_text(_toml(data))
        assert main(["run", str(tmp_path / f"{scheme}.toml"), "--out", str(tmp_path / scheme),
                     "--fmu-dir", fmu_dir]) == 0
        err = capsys.readouterr().err
        assert err.count("algebraic loop:") == loops, err
        assert ("scheme = 'jacobi': loop_tolerance ignored (no algebraic loop is iterated)" in err) == note, err
    data = _star(0.05, scheme="jacobi")              # nothing set, nothing said
    (tmp_path / "quiet.toml").write_text(_toml(data))
    assert main(["run", str(tmp_path / "quiet.toml"), "--out", str(tmp_path / "q"), "--fmu-dir", fmu_dir]) == 0
    assert "ignored" not in capsys.readouterr().err


def test_analyze_reports_the_loop_of_the_scheme(fmu_dir, tmp_path, capsys):
    docs = {}
    for scheme in ("gauss_seidel", "jacobi"):
        (tmp_path / f"{scheme}.toml").write_text(_toml(_star(10.0, scheme=scheme)))
        assert main(["analyze", str(tmp_path / f"{scheme}.toml"), "--out", str(tmp_path / scheme),
                     "--fmu-dir", fmu_dir]) == 0
        assert f"this scenario's scheme ({scheme}) runs the loop" in capsys.readouterr().out
        docs[scheme] = json.loads((tmp_path / scheme / "analysis.json").read_text())
    assert docs["jacobi"]["coupled_pole_radius_of_scheme"] == docs["jacobi"]["coupled_pole_radius_delayed"]
    assert docs["gauss_seidel"]["coupled_pole_radius_of_scheme"] == docs["gauss_seidel"]["coupled_pole_radius"]
    assert docs["jacobi"]["coupled_pole_radius_of_scheme"] != docs["gauss_seidel"]["coupled_pole_radius_of_scheme"]
    # --scheme in place of the file's
    assert main(["analyze", str(tmp_path / "gauss_seidel.toml"), "--scheme", "jacobi", "--out", str(tmp_path / "flag"),
                 "--fmu-dir", fmu_dir]) == 0
    assert "this scenario's scheme (jacobi) runs the loop" in capsys.readouterr().out
    assert json.loads((tmp_path / "flag" / "analysis.json").read_text()) == docs["jacobi"]


def test_scheme_and_connection_transformations_are_checked(tmp_path):
    with pytest.raises(ScenarioError, match=r"\[master\].scheme = 'newton' must be one of"):
        parse_scenario(_star(1.0, scheme="newton"))
    data = _star(1.0)
    data["connections"][1]["factor"] = "2"
    with pytest.raises(ScenarioError, match=r"\[\[connections\]\] #2: factor = '2' must be a finite number"):
        parse_scenario(data)
    data["connections"][1].update(factor=1, offset=0.0)      # the identity is no transformation
    assert parse_scenario(data).transforms == {}
    data["connections"][1].update(factor=-2.0)
    assert parse_scenario(data).transforms == {("planner.tau_ff", "controller.tau_ff"): (-2.0, 0.0)}


def _without_our_scheme(archive: Path, out: Path) -> Path:
    """The archive as OSP's tools write it: its DefaultExperiment's FixedStepAlgorithm, our annotation without
    its scheme."""
    import re
    import zipfile
    with zipfile.ZipFile(archive) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "SystemStructure.ssd":
                text = data.decode()
                assert "FixedStepAlgorithm" in text
                data = re.sub(r' scheme="[a-z_]+"', "", text, count=1).encode()
                assert data != text.encode()
            dst.writestr(item, data)
    return out


def test_an_osp_fixed_step_archive_runs_as_jacobi_unless_told_otherwise(fmu_paths, fmu_dir, tmp_path, capsys):
    """An SSP archive with OSP's FixedStepAlgorithm and no scheme of ours runs as libcosim runs it, Jacobi, with a
    note; our annotation's scheme wins where present; ``--scheme`` overrides both ways, for any system."""
    import orchestrator
    from orchestrator.common.notes import RunNote
    from orchestrator.tools.arguments import SCHEMES as FLAG_CHOICES
    from orchestrator.system.scenario import SCHEMES
    assert FLAG_CHOICES == SCHEMES
    stop = "0.05"
    results = {}
    for scheme in ("gauss_seidel", "jacobi"):
        (tmp_path / f"{scheme}.toml").write_text(_toml(_star(float(stop), scheme=scheme)))
    gauss = export_ssp(parse_scenario(_star(float(stop))), fmu_paths, tmp_path / "gauss.ssp").path
    osp = _without_our_scheme(gauss, tmp_path / "osp.ssp")
    runs = {"gauss": ["gauss_seidel.toml"], "jacobi": ["jacobi.toml"],
            "jacobi->gauss": ["jacobi.toml", "--scheme", "gauss_seidel"],
            "gauss->jacobi": ["gauss_seidel.toml", "--scheme", "jacobi"],
            "ours.ssp": ["gauss.ssp"], "osp.ssp": ["osp.ssp"], "osp.ssp->gauss": ["osp.ssp", "--scheme", "gauss_seidel"]}
    said = {}
    for name, (source, *flags) in runs.items():
        out = tmp_path / f"out-{name}"
        assert main(["run", str(tmp_path / source), "--out", str(out), "--stop-time", stop, "--fmu-dir", fmu_dir,
                     *flags]) == 0
        said[name] = capsys.readouterr().err
        results[name] = (out / "results.csv").read_bytes()
    assert results["gauss"] != results["jacobi"]
    for name, like in (("jacobi->gauss", "gauss"), ("gauss->jacobi", "jacobi"), ("ours.ssp", "gauss"),
                       ("osp.ssp", "jacobi"), ("osp.ssp->gauss", "gauss")):
        assert results[name] == results[like], name
    assert "OSP's FixedStepAlgorithm: run as libcosim runs it, under the Jacobi scheme" in said["osp.ssp"]
    assert "FixedStepAlgorithm" not in said["ours.ssp"]
    # from Python the same note is a warning (RunNote), and nothing is printed
    with pytest.warns(RunNote, match="OSP's FixedStepAlgorithm"):
        from_python = orchestrator.run(str(osp), stop_time=float(stop), fmu_dir=fmu_dir)
    assert "delta-cosim" not in capsys.readouterr().err
    logged = np.genfromtxt(tmp_path / "out-osp.ssp" / "results.csv", delimiter=",", names=True, deletechars="")
    for name in V3("plant.theta"):
        assert np.array_equal(from_python.column(name), logged[name]), name


def test_non_finite_is_checked():
    with pytest.raises(ScenarioError, match=r"\[master\].non_finite = 'skip' must be one of \['stop', 'record'\]"):
        parse_scenario(_star(1.0, non_finite="skip"))
    assert parse_scenario(_star(1.0)).non_finite == "stop"
    assert parse_scenario(_star(1.0, non_finite="record")).non_finite == "record"
    from orchestrator.system.documents import scenario_document     # what a sweep's runs are given

    recorded = parse_scenario(_star(1.0, non_finite="record"))
    assert parse_scenario(scenario_document(recorded)).non_finite == "record"
