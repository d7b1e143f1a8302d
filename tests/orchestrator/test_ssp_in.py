"""SSP archives in (``delta-cosim run SYSTEM.ssp``): our own exports run as their scenarios to the last bit, an
archive laid out as another tool writes it runs with the expected values, and what cannot be run is refused,
named. Real FMUs through the real master; the runs each in a process of their own."""
import csv
import json
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from components.planner import PlannerSettings
from orchestrator.cli import main
from orchestrator.common.errors import ScenarioError
from orchestrator.system.load import load_scenario
from orchestrator.system.ssp_read import read_ssp

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "orchestrator" / "scenarios"
NOT_COMPARED = ("wall_time_s", "real_time_factor")       # wall-clock figures
NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
      'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
      'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
      'xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping" '
      'xmlns:ssb="http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"')
V3 = lambda name: [f"{name}[{i}]" for i in (1, 2, 3)]  # noqa: E731


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths):
    return str(next(iter(fmu_paths.values())).parent)


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    """Archives' FMUs are extracted into a cache of the test's own."""
    monkeypatch.setenv("DELTA_COSIM_CACHE", str(tmp_path / "cache"))


def _cli(*args) -> subprocess.CompletedProcess:
    """``delta-cosim ARGS`` in a fresh process (the environment's cache included)."""
    proc = subprocess.run([sys.executable, "-m", "orchestrator.cli", *map(str, args)], cwd=ROOT, env=os.environ,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def _metrics(folder: Path) -> dict:
    doc = json.loads((folder / "metrics.json").read_text())
    for key in NOT_COMPARED:
        doc.pop(key)
    return doc


def _columns(path: Path) -> dict:
    """{column: [cell text, ...]} of a results.csv."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return {name: [row[i] for row in rows[1:]] for i, name in enumerate(rows[0])}


# --- our own archives come back as their scenarios ----------------------------------------------------------------

@pytest.mark.parametrize("name", ["star.toml", "star_multibody.toml"])
def test_an_exported_archive_runs_as_its_scenario_to_the_last_bit(fmu_paths, fmu_dir, tmp_path, name):
    if name == "star_multibody.toml" and "DeltaMultibody" not in fmu_paths:
        pytest.skip("the multibody plant needs the optional extra 'multibody'")
    scenario, archive = SCENARIOS / name, tmp_path / "system.ssp"
    _cli("run", scenario, "--out", tmp_path / "toml", "--fmu-dir", fmu_dir)
    _cli("export-ssp", scenario, "--out", archive, "--fmu-dir", fmu_dir)
    run = _cli("run", archive, "--out", tmp_path / "ssp", "--fmu-dir", fmu_dir)
    assert (tmp_path / "ssp" / "results.csv").read_bytes() == (tmp_path / "toml" / "results.csv").read_bytes()
    theirs, ours = _metrics(tmp_path / "ssp"), _metrics(tmp_path / "toml")
    assert theirs == ours
    # the planner-derived metrics came back with the planner's identity, its file taken from the archive
    assert theirs["mode"] == "combined" and theirs["peak_path_deviation_m"] > 0
    assert "building" not in run.stderr
    back = read_ssp(archive)      # each FMU a file of the archive, named as ours
    assert [s.built_in for s in back.fmus] == [s.fmu for s in load_scenario(scenario).fmus]
    assert all(Path(s.fmu).is_relative_to(tmp_path / "cache") for s in back.fmus)


# --- an archive as another tool lays it out ---------------------------------------------------------------------

THETA0 = [float(v) for v in PlannerSettings().plan()(0.0).theta]


def _real(name, value, unit=None):
    unit = f' unit="{unit}"' if unit else ""
    return f'<ssv:Parameter name="{name}"><ssv:Real value="{value!r}"{unit}/></ssv:Parameter>'


def _connector(name, kind, unit=None):
    unit = f' unit="{unit}"' if unit else ""
    return f'<ssd:Connector name="{name}" kind="{kind}"><ssc:Real{unit}/></ssd:Connector>'


def _foreign_ssd(extra_elements="", extra_binding="", theta_attrs="", theta1_content="", units="",
                 plant_units=("", "")) -> str:
    """Another tool's SSD of the star: the components in another order, FMUs under numbered names, inline
    parameter sets (one at the system level, with a prefix), a connection written input first, a
    LinearTransformation on the feedforward, geometry and an annotation of its own (both ignored)."""
    plant_out, ctrl_in = plant_units
    conns = []
    for i in (1, 2, 3):
        conns.append(f'<ssd:Connection startElement="planner" startConnector="theta_ref[{i}]" endElement="controller" '
                     f'endConnector="theta_ref[{i}]"><ssd:ConnectionGeometry pointsX="1 2" pointsY="3 4"/>'
                     f'</ssd:Connection>')
        conns.append(f'<ssd:Connection startElement="planner" startConnector="tau_ff[{i}]" endElement="controller" '
                     f'endConnector="tau_ff[{i}]"><ssc:LinearTransformation factor="0.5" offset="0.01"/>'
                     f'</ssd:Connection>')
        conns.append(f'<ssd:Connection startElement="controller" startConnector="theta[{i}]" endElement="plant" '
                     f'endConnector="theta[{i}]"{theta_attrs}>{theta1_content if i == 1 else ""}</ssd:Connection>')
        conns.append(f'<ssd:Connection startElement="controller" startConnector="tau[{i}]" endElement="plant" '
                     f'endConnector="tau[{i}]"/>')
    plant = "".join(_connector(n, "input") for n in V3("tau")) + \
        "".join(_connector(n, "output", plant_out) for n in V3("theta"))
    controller = "".join(_connector(n, "input") for n in V3("theta_ref") + V3("tau_ff")) + \
        "".join(_connector(n, "input", ctrl_in) for n in V3("theta")) + \
        "".join(_connector(n, "output") for n in V3("tau"))
    planner = "".join(_connector(n, "output") for n in V3("theta_ref") + V3("tau_ff"))
    theta0 = "".join(_real(f"theta0[{i}]", v) for i, v in enumerate(THETA0, start=1))
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {NS} name="star" version="1.0" generationTool="AnotherTool 4.2">
  <ssd:System name="Root">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="system">
        <ssv:Parameters><ssv:Parameter name="planner.speed"><ssv:Real value="0.06"/></ssv:Parameter>
          <ssv:Parameter name="planner.mode"><ssv:String value="cartesian"/></ssv:Parameter></ssv:Parameters>
      </ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>
      <ssd:ParameterBinding prefix="planner."><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p">
        <ssv:Parameters>{_real("acceleration", 1.2)}</ssv:Parameters>
      </ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="plant" source="resources/0001_plant.fmu" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>{plant}</ssd:Connectors>
        <ssd:ElementGeometry x1="0" y1="0" x2="10" y2="10"/>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="plant"><ssv:Parameters>{theta0}</ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
        <ssd:Annotations><ssc:Annotation type="com.anothertool.layout"><x:Layout xmlns:x="urn:another" rank="2"/>
        </ssc:Annotation></ssd:Annotations>
      </ssd:Component>
      <ssd:Component name="controller" source="resources/0002_controller.fmu" implementation="CoSimulation">
        <ssd:Connectors>{controller}</ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="controller"><ssv:Parameters>{_real("sample_time", 5e-4)}
            {_real("Kp[1]", 80.0)}</ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues>{extra_binding}</ssd:ParameterBinding></ssd:ParameterBindings>
        <ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">
          <osp:StepSizeHint xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" value="0.0005"/>
        </ssc:Annotation></ssd:Annotations>
      </ssd:Component>
      <ssd:Component name="planner" source="resources/0003_planner.fmu">
        <ssd:Connectors>{planner}</ssd:Connectors>
      </ssd:Component>
      {extra_elements}
    </ssd:Elements>
    <ssd:Connections>{"".join(conns)}</ssd:Connections>
  </ssd:System>
  {units}
  <ssd:DefaultExperiment startTime="0.0" stopTime="1.0"/>
</ssd:SystemStructureDescription>
"""


def _archive(path: Path, fmu_paths, ssd: str) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        for name, model in (("0001_plant", "DeltaPlant"), ("0002_controller", "DeltaController"),
                            ("0003_planner", "DeltaPlanner")):
            z.write(fmu_paths[model], f"resources/{name}.fmu")
    return path


EXPECTED = """
[master]
stop_time = 1.0
step_size = 5e-4
[fmus.planner]
fmu = "{DeltaPlanner}"
parameters = {{ speed = 0.06, mode = "cartesian", acceleration = 1.2 }}
[fmus.controller]
fmu = "{DeltaController}"
parameters = {{ sample_time = 5e-4, "Kp[1]" = 80.0 }}
step_size = 5e-4
[fmus.plant]
fmu = "{DeltaPlant}"
parameters = {{ theta0 = {theta0} }}
[[connections]]
from = "planner.theta_ref"
to = "controller.theta_ref"
[[connections]]
from = "planner.tau_ff"
to = "controller.tau_ff"
factor = 0.5
offset = 0.01
[[connections]]
from = "plant.theta"
to = "controller.theta"
[[connections]]
from = "controller.tau"
to = "plant.tau"
"""


def test_an_archive_laid_out_by_another_tool_runs_with_its_values(fmu_paths, fmu_dir, tmp_path):
    archive = _archive(tmp_path / "foreign.ssp", fmu_paths, _foreign_ssd())
    scenario = read_ssp(archive)
    assert [s.name for s in scenario.fmus] == ["plant", "controller", "planner"]
    assert scenario.fmu("planner").parameters == {"speed": 0.06, "mode": "cartesian", "acceleration": 1.2}
    assert scenario.transforms == {(f"planner.tau_ff[{i}]", f"controller.tau_ff[{i}]"): (0.5, 0.01) for i in (1, 2, 3)}
    assert ("plant.theta[2]", "controller.theta[2]") in scenario.connections      # written input first
    assert scenario.step_size == 5e-4 and scenario.stop_time == 1.0 and scenario.scheme == "gauss_seidel"
    toml = tmp_path / "expected.toml"
    toml.write_text(EXPECTED.format(theta0=THETA0, **{k: str(v) for k, v in fmu_paths.items()}))
    _cli("run", toml, "--out", tmp_path / "toml", "--fmu-dir", fmu_dir)
    _cli("run", archive, "--out", tmp_path / "ssp", "--fmu-dir", fmu_dir)
    ours, theirs = _columns(tmp_path / "toml" / "results.csv"), _columns(tmp_path / "ssp" / "results.csv")
    assert list(theirs)[1].startswith("plant.") and list(ours)[1].startswith("planner.")   # the archive's order
    assert theirs == ours                                 # every column, every row, to the last digit
    assert len(theirs["time"]) == 2001


def test_connector_units_convert_before_the_transformation_unless_suppressed(fmu_paths, tmp_path):
    units = """<ssd:Units>
      <ssc:Unit name="deg"><ssc:BaseUnit rad="1" factor="0.017453292519943295"/></ssc:Unit>
      <ssc:Unit name="rad"><ssc:BaseUnit rad="1"/></ssc:Unit>
      <ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit></ssd:Units>"""
    extra = '<ssc:LinearTransformation factor="2.0" offset="0.1"/>'

    def theta_link(**options):
        ssd = _foreign_ssd(units=units, theta1_content=extra, **options)
        scenario = read_ssp(_archive(tmp_path / "u.ssp", fmu_paths, ssd))
        return scenario.transforms.get(("plant.theta[1]", "controller.theta[1]")), scenario

    converted, scenario = theta_link(plant_units=("deg", "rad"))
    assert converted == (2.0 * 0.017453292519943295, 0.1)         # SSP 1.0: units first, then factor and offset
    assert scenario.transforms[("plant.theta[2]", "controller.theta[2]")] == (0.017453292519943295, 0.0)
    suppressed, _ = theta_link(plant_units=("deg", "rad"), theta_attrs=' suppressUnitConversion="true"')
    assert suppressed == (2.0, 0.1)
    with pytest.raises(ScenarioError, match=r"line \d+: <ssd:Connection>.*'mm'.*'rad'.*different dimensions"):
        theta_link(plant_units=("mm", "rad"))


# --- what is refused ----------------------------------------------------------------------------------------------

ENUM_MAPPING = """<ssd:ParameterMapping><ssm:ParameterMapping version="1.0"><ssm:MappingEntry source="gain"
  target="Kp[2]"><ssc:EnumerationMappingTransformation><ssc:MapEntry source="low" target="high"/>
  </ssc:EnumerationMappingTransformation></ssm:MappingEntry></ssm:ParameterMapping></ssd:ParameterMapping>"""
LINEAR_ON_A_STRING = """<ssd:ParameterMapping><ssm:ParameterMapping version="1.0"><ssm:MappingEntry
  source="sample_time" target="sample_time"><ssc:LinearTransformation factor="2"/></ssm:MappingEntry>
  </ssm:ParameterMapping></ssd:ParameterMapping>"""


@pytest.mark.parametrize("edit, named", [
    ({"extra_elements": '<ssd:System name="inner"/>'}, r"line \d+: <ssd:System> is a nested system"),
    ({"extra_elements": '<ssd:Component name="sub" source="resources/0001_plant.fmu" '
                        'type="application/x-ssp-definition"/>'}, r"<ssd:Component> 'sub' has type.*nested system"),
    ({"extra_elements": '<ssd:SignalDictionaryReference name="bus" dictionary="d"/>'},
     r"<ssd:SignalDictionaryReference> is a signal dictionary reference"),
    ({"extra_binding": ENUM_MAPPING}, r"<ssc:EnumerationMappingTransformation> is a parameter mapping with an "
                                      r"enumeration mapping"),
    ({"theta1_content": '<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>'
                        '</ssc:BooleanMappingTransformation>'},
     r"<ssc:BooleanMappingTransformation> is a mapping transformation on a connection"),
    ({"extra_elements": '<ssd:Component name="x" source="resources/0001_plant.fmu"><y:Extra xmlns:y="urn:y"/>'
                        '</ssd:Component>'}, r"<\{urn:y\}Extra> \(in <ssd:Component>\): an element delta-cosim does "
                                             r"not know"),
])
def test_what_the_master_cannot_run_is_refused_by_name(fmu_paths, tmp_path, capsys, edit, named):
    ssd = _foreign_ssd(**edit)
    archive = _archive(tmp_path / "refused.ssp", fmu_paths, ssd)
    assert main(["run", str(archive), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{archive}: SystemStructure.ssd" in err
    assert re.search(named, err), err
    assert not (tmp_path / "out" / "results.csv").exists()


def test_a_signal_dictionary_and_a_linear_map_of_a_string_are_refused(fmu_paths, tmp_path, capsys):
    ssd = _foreign_ssd().replace("<ssd:Connections>", '<ssd:Connections>').replace(
        "</ssd:Connections>", '</ssd:Connections><ssd:SignalDictionaries><ssd:SignalDictionary name="d">'
        '<ssb:SignalDictionary version="1.0"/></ssd:SignalDictionary></ssd:SignalDictionaries>')
    assert main(["run", str(_archive(tmp_path / "d.ssp", fmu_paths, ssd)), "--out", str(tmp_path / "o")]) == 2
    assert "<ssd:SignalDictionaries> is a signal dictionary" in capsys.readouterr().err
    ssd = _foreign_ssd(extra_binding=LINEAR_ON_A_STRING).replace(
        _real("sample_time", 5e-4), '<ssv:Parameter name="sample_time"><ssv:String value="fast"/></ssv:Parameter>')
    assert main(["run", str(_archive(tmp_path / "m.ssp", fmu_paths, ssd)), "--out", str(tmp_path / "o")]) == 2
    assert "<ssm:MappingEntry>: a LinearTransformation of the String parameter" in capsys.readouterr().err


def test_a_sweep_runs_an_archive_with_its_planner_identity(fmu_dir, tmp_path):
    pytest.importorskip("distributed")
    archive = tmp_path / "star.ssp"
    _cli("export-ssp", "--out", archive, "--stop-time", 0.2, "--fmu-dir", fmu_dir)
    (tmp_path / "spec.toml").write_text('scenario = "star.ssp"\n[grid]\n"planner.speed" = [0.06, 0.08]\n')
    _cli("sweep", tmp_path / "spec.toml", "--out", tmp_path / "sweep", "--workers", 1, "--fmu-dir", fmu_dir)
    with open(tmp_path / "sweep" / "sweep.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["status"] for r in rows] == ["ok", "ok"] and {r["mode"] for r in rows} == {"combined"}
    assert float(rows[0]["peak_path_deviation_m"]) > 0
    assert rows[0]["peak_tracking_error_rad[1]"] != rows[1]["peak_tracking_error_rad[1]"]
    _cli("run", archive, "--out", tmp_path / "direct", "--fmu-dir", fmu_dir)      # speed 0.08, as the archive
    assert float(rows[1]["peak_tracking_error_rad[1]"]) == _metrics(tmp_path / "direct")["peak_tracking_error_rad"][0]
