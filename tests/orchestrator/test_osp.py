"""OSP system structures in (``delta-cosim run DIR``): the star with our three FMUs, initial values and a
LinearTransformation runs here under the Jacobi scheme as libcosim runs the same file, and what cannot be
run is refused, named. Real FMUs; libcosim and our runs each in a process of their own."""
import csv
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from osp_runs import ECCO, ecco_configuration

from components.planner import PlannerSettings
from orchestrator.cli import main
from orchestrator.system.osp import read_osp

ROOT = Path(__file__).resolve().parents[2]
LIBCOSIM = ROOT / "tests" / "fmus" / "libcosim_osp.py"
H, STOP = 5e-4, 2.0
THETA0 = [float(v) for v in PlannerSettings().plan()(0.0).theta]
V3 = lambda name: [f"{name}[{i}]" for i in (1, 2, 3)]  # noqa: E731


def _structure(folder: Path, fmu_paths, algorithm="fixedStep", functions=None, connections="", top="") -> Path:
    """The star as an OspSystemStructure.xml beside copies of our FMUs: the plant's start pose and the PID's
    sample time as initial values, the first joint's feedforward through a LinearTransformation (half of it,
    plus 0.01 N*m), one connection written input first."""
    folder.mkdir(parents=True, exist_ok=True)
    for model in ("DeltaPlanner", "DeltaController", "DeltaPlant"):
        shutil.copy(fmu_paths[model], folder / f"{model}.fmu")

    def var(simulator, name):
        return f'<Variable simulator="{simulator}" name="{name}"/>'
    links = []
    for i in (1, 2, 3):
        links.append(f"<VariableConnection>{var('planner', f'theta_ref[{i}]')}"
                     f"{var('controller', f'theta_ref[{i}]')}</VariableConnection>")
        links.append(f"<VariableConnection>{var('controller', f'theta[{i}]')}"     # input first
                     f"{var('plant', f'theta[{i}]')}</VariableConnection>")
        links.append(f"<VariableConnection>{var('controller', f'tau[{i}]')}{var('plant', f'tau[{i}]')}"
                     f"</VariableConnection>")
        if i > 1:
            links.append(f"<VariableConnection>{var('planner', f'tau_ff[{i}]')}"
                         f"{var('controller', f'tau_ff[{i}]')}</VariableConnection>")
    links.append(f'<SignalConnection><Signal function="ff1" name="in"/>{var("planner", "tau_ff[1]")}'
                 f'</SignalConnection>')
    links.append(f'<SignalConnection>{var("controller", "tau_ff[1]")}<Signal function="ff1" name="out"/>'
                 f'</SignalConnection>')
    theta0 = "".join(f'<InitialValue variable="theta0[{i}]"><Real value="{v!r}"/></InitialValue>'
                     for i, v in enumerate(THETA0, start=1))
    functions = '<LinearTransformation name="ff1" factor="0.5" offset="0.01"/>' if functions is None else functions
    text = f"""<?xml version="1.0" encoding="utf-8"?>
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
  <StartTime>0.0</StartTime>
  <EndTime>{STOP}</EndTime>
  <BaseStepSize>{H}</BaseStepSize>
  <Algorithm>{algorithm}</Algorithm>
  <Simulators>
    <Simulator name="planner" source="DeltaPlanner.fmu" stepSize="{H}"/>
    <Simulator name="controller" source="DeltaController.fmu">
      <InitialValues><InitialValue variable="sample_time"><Real value="{H}"/></InitialValue></InitialValues>
    </Simulator>
    <Simulator name="plant" source="{(folder / 'DeltaPlant.fmu').resolve().as_uri()}">
      <InitialValues>{theta0}</InitialValues></Simulator>
  </Simulators>
  <Functions>{functions}</Functions>
  <Connections>{"".join(links)}{connections}</Connections>
  {top}
</OspSystemStructure>
"""
    (folder / "OspSystemStructure.xml").write_text(text)
    return folder


def test_the_star_as_an_osp_structure_runs_here_as_in_libcosim(fmu_paths, tmp_path):
    pytest.importorskip("libcosimpy")
    folder = _structure(tmp_path / "star", fmu_paths)
    steps = round(STOP / H)
    names = V3("plant.theta") + ["controller.tau[1]"]
    theirs = subprocess.Popen([sys.executable, str(LIBCOSIM), str(folder), str(steps), *names],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    scenario = read_osp(folder / "OspSystemStructure.xml")
    assert scenario.scheme == "jacobi" and scenario.stop_time == STOP and scenario.step_size == H
    assert scenario.transforms == {("planner.tau_ff[1]", "controller.tau_ff[1]"): (0.5, 0.01)}
    assert ("plant.theta[1]", "controller.theta[1]") in scenario.connections
    ours = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(folder), "--out", str(tmp_path / "o")],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert ours.returncode == 0, ours.stderr[-3000:]
    out, err = theirs.communicate(timeout=900)
    assert theirs.returncode == 0, err[-3000:]
    lc = np.array(json.loads([s for s in out.splitlines() if s.startswith("RESULT ")][-1][7:])["series"])
    with open(tmp_path / "o" / "results.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    column = {name: i for i, name in enumerate(rows[0])}
    here = np.array([[float(r[column[n]]) for n in V3("plant.theta")] for r in rows[1:]])
    assert len(here) == steps + 1 and len(lc) == steps
    # row k + 1 here (t_(k+1)) is libcosim's row k (after step k + 1): the same plant angles
    difference = np.max(np.abs(here[1:] - lc[:, :3]))
    assert difference <= 1e-9, difference
    assert np.max(np.abs(here[-1] - here[0])) > 0.1          # the robot moved
    # a transformation of factor 1 and offset 0 is a plain connection
    plain = read_osp(_structure(tmp_path / "plain", fmu_paths, functions='<LinearTransformation name="ff1"/>'))
    assert plain.transforms == {}


@pytest.mark.parametrize("edit, named", [
    ({"algorithm": "ecco"}, r"line \d+: <Algorithm> ecco: the ecco algorithm needs its <EccoConfiguration>"),
    ({"algorithm": "ECCO", "top": "<EccoConfiguration><SafetyFactor>0.9</SafetyFactor></EccoConfiguration>"},
     r"<EccoConfiguration>: StepSize, MinimumStepSize, .*AbsoluteTolerance missing"),
    ({"algorithm": "ecco", "top": ecco_configuration(dict(ECCO, MinimumStepSize=1e-10))},
     r"<EccoConfiguration>: ecco min_step_size = 1e-10 s must be at least 1e-9 s"),
    ({"algorithm": "variableStep"}, r"<Algorithm> 'variableStep': an algorithm delta-cosim does not know"),
    ({"connections": '<VariableGroupConnection><VariableGroup simulator="plant" name="angles"/>'
                     '<VariableGroup simulator="controller" name="angles"/></VariableGroupConnection>'},
     r"<VariableGroup> of simulator 'plant': no variable group 'angles' \(groups: none\)"),
    ({"connections": '<SignalGroupConnection><SignalGroup function="s" name="in"/>'
                     '<VariableGroup simulator="plant" name="angles"/></SignalGroupConnection>'},
     r"<SignalGroupConnection>: s:in is no signal group of a VectorSum"),
    ({"functions": '<LinearTransformation name="ff1" factor="0.5" offset="0.01"/><Sum name="s" inputCount="2"/>'},
     r"the Sum 's' has no connection to its signal 'in\[0\]': every signal of a function must be connected"),
    ({"functions": '<LinearTransformation name="ff1" factor="0.5"/><VectorLinearTransformation name="v"/>'},
     r"<VectorLinearTransformation> name = 'v': libcosim has no VectorLinearTransformation"),
    ({"connections": '<SignalConnection><Signal function="nowhere" name="in"/>'
                     '<Variable simulator="plant" name="x"/></SignalConnection>'},
     r"<SignalConnection>: nowhere:in is no signal of a function in <Functions>"),
    ({"top": "<Scenario/>"}, r"<Scenario>: an element delta-cosim does not know"),
    ({"connections": '<VariableConnection><Variable simulator="plant" name="theta[1]"/>'
                     '<Variable simulator="controller" name="tau[1]"/></VariableConnection>'},
     r"<VariableConnection> joins plant.theta\[1\] \(output\) and controller.tau\[1\] \(output\)"),
])
def test_what_the_master_cannot_run_is_refused_by_name(fmu_paths, tmp_path, capsys, edit, named):
    folder = _structure(tmp_path / "refused", fmu_paths, **edit)
    assert main(["run", str(folder / "OspSystemStructure.xml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert str(folder / "OspSystemStructure.xml") in err and re.search(named, err), err
    assert not (tmp_path / "out" / "results.csv").exists()


def test_without_an_end_time_the_stop_time_is_asked_for(fmu_paths, tmp_path, capsys):
    folder = _structure(tmp_path / "open", fmu_paths)
    xml = folder / "OspSystemStructure.xml"
    xml.write_text(xml.read_text().replace(f"<EndTime>{STOP}</EndTime>", ""))
    assert main(["run", str(folder), "--out", str(tmp_path / "out")]) == 2
    assert "no <EndTime>: give the stop time with --stop-time" in capsys.readouterr().err
    assert read_osp(folder, stop_time=0.01).stop_time == 0.01


def test_a_structure_under_any_file_name_runs_as_under_its_own(fmu_paths, tmp_path, capsys):
    """libcosim's load_osp_config takes any file (its own test data: OspSystemStructure_Bond.xml, ...): read by
    its root element, it gives the same rows; an .xml with another root is refused naming it."""
    folder = _structure(tmp_path / "named", fmu_paths)
    renamed = folder / "OspSystemStructure_Star.xml"
    shutil.copy(folder / "OspSystemStructure.xml", renamed)
    for name, path in (("own", folder / "OspSystemStructure.xml"), ("other", renamed)):
        assert main(["run", str(path), "--stop-time", "0.05", "--out", str(tmp_path / name)]) == 0
    assert (tmp_path / "own" / "results.csv").read_bytes() == (tmp_path / "other" / "results.csv").read_bytes()
    capsys.readouterr()
    stranger = folder / "settings.xml"
    stranger.write_text('<?xml version="1.0"?><Settings xmlns="urn:x"><a/></Settings>')
    ssd = folder / "system.xml"
    ssd.write_text('<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"'
                   ' version="1.0" name="s"/>')
    for path, said in ((stranger, "the root element is <Settings>"), (ssd, "an SSD on its own"),
                       (folder / "broken.xml", "not well-formed XML")):
        if path.name == "broken.xml":
            path.write_text("<OspSystemStructure")
        assert main(["run", str(path), "--out", str(tmp_path / "refused")]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and str(path) in err and said in err, err


def test_a_step_size_off_the_base_step_is_rounded_down_as_libcosim_does_and_said(fmu_paths, tmp_path, capfd):
    """libcosim steps a simulator every max(1, floor(stepSize / BaseStepSize)) base steps: 2.5 base steps is
    2, 0.4 is 1. The run equals the structure written with those steps, and a note names each."""
    runs = {}
    for name, planner, controller in (("off", 2.5 * H, None), ("whole", 2 * H, None), ("below", H, 0.4 * H),
                                      ("one", H, H)):
        folder = _structure(tmp_path / name, fmu_paths)
        xml = folder / "OspSystemStructure.xml"
        text = xml.read_text().replace(f'source="DeltaPlanner.fmu" stepSize="{H}"',
                                       f'source="DeltaPlanner.fmu" stepSize="{planner!r}"')
        if controller is not None:
            text = text.replace('source="DeltaController.fmu">', f'source="DeltaController.fmu" stepSize="{controller!r}">')
        xml.write_text(text)
        assert main(["run", str(folder), "--stop-time", "0.05", "--out", str(tmp_path / f"o_{name}")]) == 0
        runs[name] = (tmp_path / f"o_{name}" / "results.csv").read_bytes(), capfd.readouterr().err
    assert runs["off"][0] == runs["whole"][0] and runs["below"][0] == runs["one"][0]
    assert f"simulator 'planner': stepSize {2.5 * H!r} s is not a whole multiple of BaseStepSize {H!r} s; it " \
           f"steps every 2 base step(s), {2 * H!r} s" in runs["off"][1]
    assert "simulator 'controller'" in runs["below"][1] and "every 1 base step(s)" in runs["below"][1]
    assert "is not a whole multiple" not in runs["whole"][1] + runs["one"][1]


@pytest.mark.parametrize("written, value", [("1", 1), ("true", 1), ("0", 0), ("false", 0)])
def test_a_boolean_initial_value_is_read_as_libcosim_reads_it(test_fmu, tmp_path, written, value):
    """xs:boolean, as libcosim's parser takes it: "1" and "true" alike (and "0", "false"). The Signals FMU's
    flag_out shows the flag it was given, on every row."""
    folder = tmp_path / "flag"
    folder.mkdir()
    shutil.copy(test_fmu("fmus/signals_fmu.py"), folder / "Signals.fmu")
    (folder / "OspSystemStructure.xml").write_text(f"""<?xml version="1.0" encoding="utf-8"?>
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
  <EndTime>0.01</EndTime><BaseStepSize>0.001</BaseStepSize>
  <Simulators><Simulator name="s" source="Signals.fmu"><InitialValues>
    <InitialValue variable="flag"><Boolean value="{written}"/></InitialValue>
  </InitialValues></Simulator></Simulators>
</OspSystemStructure>
""")
    assert main(["run", str(folder), "--out", str(tmp_path / "out")]) == 0
    with open(tmp_path / "out" / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 11 and {r["s.flag_out"] for r in rows} == {str(value)}
