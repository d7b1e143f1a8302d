"""OSP system structures complete (issue 25, part 2), each run here and in libcosim (libcosimpy) to the same values:
Sum and VectorSum functions wired by SignalConnection and SignalGroupConnection, a VariableGroupConnection of groups
from the FMUs' OspModelDescription.xml, and a power bond of a mass and a spring-damper (a quarter car's wheel)
under the ecco algorithm, with the same step sizes to the nanosecond. Real FMUs of our own (tests/fmus/bond_*.py,
pair_probe.py, gain_fmu.py), each system in libcosim in a process of its own."""
import shutil
from pathlib import Path

import numpy as np
import pytest
from osp_runs import ecco_configuration, libcosim_run, our_run

from orchestrator.cli import main

NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
GROUPS = """<?xml version="1.0" encoding="utf-8"?>
<OspModelDescription xmlns="https://open-simulation-platform.com/OspModelDescription/1.0.0" version="1.0">
  <VariableGroups>{}</VariableGroups>
</OspModelDescription>
"""


@pytest.fixture(scope="module")
def fmus(test_fmu):
    return {"BondMass": test_fmu("fmus/bond_mass.py"), "BondSpring": test_fmu("fmus/bond_spring.py"),
            "PairProbe": test_fmu("fmus/pair_probe.py"), "GainOffset": test_fmu("fmus/gain_fmu.py")}


def _var(simulator, name, causality=""):
    role = f' causality="{causality}"' if causality else ""
    return f'<Variable simulator="{simulator}" name="{name}"{role}/>'


def _system(folder: Path, fmus, simulators: dict, connections: str, functions="", algorithm="fixedStep",
            stop=1.0, groups=None) -> Path:
    """An OspSystemStructure.xml in ``folder`` with copies of the FMUs ({instance: model}), and, for each model in
    ``groups``, its <model>_OspModelDescription.xml beside the FMU."""
    folder.mkdir(parents=True, exist_ok=True)
    for model in set(simulators.values()):
        shutil.copy(fmus[model], folder / f"{model}.fmu")
    for model, body in (groups or {}).items():
        (folder / f"{model}_OspModelDescription.xml").write_text(GROUPS.format(body))
    sims = "".join(f'<Simulator name="{n}" source="{m}.fmu"/>' for n, m in simulators.items())
    ecco = "" if algorithm != "ecco" else ecco_configuration()
    path = folder / "OspSystemStructure.xml"
    path.write_text(f"""<?xml version="1.0" encoding="utf-8"?>
<OspSystemStructure xmlns="{NS}" version="0.1">
  <StartTime>0.0</StartTime><EndTime>{stop}</EndTime><BaseStepSize>0.001</BaseStepSize>
  <Algorithm>{algorithm}</Algorithm>
  <Simulators>{sims}</Simulators>
  <Functions>{functions}</Functions>
  <Connections>{connections}</Connections>
  {ecco}
</OspSystemStructure>
""")
    return path


MASS_GROUPS = ('<LinearMechanicalPort name="wheel"><Force name="force"><Variable ref="F"/></Force>'
               '<LinearVelocity name="velocity"><Variable ref="v"/></LinearVelocity></LinearMechanicalPort>'
               '<Generic name="state"><Variable ref="v"/><Variable ref="x"/></Generic>')
SPRING_GROUPS = ('<LinearMechanicalPort name="wheel"><Force name="force"><Variable ref="F"/></Force>'
                 '<LinearVelocity name="velocity"><Variable ref="v"/></LinearVelocity></LinearMechanicalPort>'
                 '<Generic name="state"><Variable ref="F"/><Variable ref="x"/><Variable ref="k"/></Generic>')
PROBE_GROUPS = '<Generic name="inputs"><Variable ref="u1"/><Variable ref="u2"/></Generic>'
SIMULATORS = {"mass": "BondMass", "spring": "BondSpring", "gain": "GainOffset", "probe": "PairProbe"}


def _functions_system(folder, fmus, groups=None):
    """The wheel (mass and spring) joined by a VariableGroupConnection of their LinearMechanicalPort groups; a Sum
    of mass.v and spring.F into gain.u; a VectorSum of mass's [v, x] and spring's [F, x] into probe's [u1, u2]."""
    functions = '<Sum name="sum" inputCount="2"/><VectorSum name="vsum" inputCount="2" dimension="2"/>'
    connections = (
        '<VariableGroupConnection><VariableGroup simulator="mass" name="wheel"/>'
        '<VariableGroup simulator="spring" name="wheel"/></VariableGroupConnection>'
        f'<SignalConnection>{_var("mass", "v")}<Signal function="sum" name="in[0]"/></SignalConnection>'
        f'<SignalConnection><Signal function="sum" name="in[1]"/>{_var("spring", "F")}</SignalConnection>'
        f'<SignalConnection><Signal function="sum" name="out"/>{_var("gain", "u")}</SignalConnection>'
        '<SignalGroupConnection><VariableGroup simulator="mass" name="state"/>'
        '<SignalGroup function="vsum" name="in[0]"/></SignalGroupConnection>'
        '<SignalGroupConnection><SignalGroup function="vsum" name="in[1]"/>'
        '<VariableGroup simulator="spring" name="state"/></SignalGroupConnection>'
        '<SignalGroupConnection><SignalGroup function="vsum" name="out"/>'
        '<VariableGroup simulator="probe" name="inputs"/></SignalGroupConnection>')
    return _system(folder, fmus, SIMULATORS, connections, functions,
                   groups=groups or {"BondMass": MASS_GROUPS, "BondSpring": SPRING_GROUPS, "PairProbe": PROBE_GROUPS})


def test_sum_vector_sum_and_variable_groups_run_as_inlibcosim_run(fmus, tmp_path):
    """Every step to 1e-9 of libcosim; and what the functions compute, checked on our own rows: gain.y is
    mass.v + spring.F of the point before (Jacobi: the sum is set at a point, read at the next), probe.y1, y2 are
    mass.v + spring.F and mass.x + spring.x of the point before (the probe holds what it was set over its step); the
    spring's third grouped variable, k, is beyond the VectorSum's dimension and not summed (as in libcosim)."""
    structure = _functions_system(tmp_path / "functions", fmus)
    names = ["mass.v", "mass.x", "spring.F", "spring.x", "gain.y", "probe.y1", "probe.y2"]
    theirs = libcosim_run(structure, 1000, names)
    here, _ = our_run(structure, tmp_path / "out", names)
    lc = np.array(theirs["series"])
    assert here.shape == (1001, 8) and lc.shape == (1000, 7)
    assert np.max(np.abs(here[1:, 1:] - lc)) <= 1e-9
    v, x, f, xs, y, y1, y2 = here[:, 1:].T
    assert np.max(np.abs(v)) > 0.5 and np.max(np.abs(xs)) > 0.05        # the wheel oscillates
    assert np.allclose(y[1:], v[:-1] + f[:-1], rtol=0, atol=1e-15)
    assert np.allclose(y1[1:], v[:-1] + f[:-1], rtol=0, atol=1e-15)
    assert np.allclose(y2[1:], x[:-1] + xs[:-1], rtol=0, atol=1e-15)


def _wheel(folder, fmus, algorithm="ecco", stop=1.0, bond="wheel", second=True):
    """mass.v -> spring.v and spring.F -> mass.F, both on the power bond ``bond``."""
    first = (f'<VariableConnection powerBond="{bond}">{_var("mass", "v", "output")}{_var("spring", "v", "input")}'
             f'</VariableConnection>')
    other = (f'<VariableConnection powerBond="{bond}">{_var("spring", "F", "output")}{_var("mass", "F", "input")}'
             f'</VariableConnection>')
    return _system(folder, fmus, {"mass": "BondMass", "spring": "BondSpring"}, first + (other if second else ""),
                   algorithm=algorithm, stop=stop)


def test_a_power_bond_under_ecco_steps_as_libcosim_does(fmus, tmp_path):
    """The quarter car's wheel under ecco: the same step sizes as libcosim's to the nanosecond, the same values to
    1e-9; the steps vary within their bounds; metrics.json reports them and the bond's residual energy."""
    structure = _wheel(tmp_path / "ecco", fmus)
    names = ["mass.v", "spring.F"]
    here, metrics = our_run(structure, tmp_path / "out", names)
    steps = len(here) - 1
    theirs = libcosim_run(structure, steps, names)
    times = np.array(theirs["times_ns"])
    h = np.diff(np.concatenate([[0], times]))
    ours_h = np.rint(np.diff(here[:, 0]) * 1e9)
    assert np.array_equal(ours_h, h), (ours_h[:8], h[:8])
    assert np.max(np.abs(here[1:, 1:] - np.array(theirs["series"]))) <= 1e-9
    assert h[0] == h[1] == 1_000_000 and len(set(h)) > 10               # adapted after the second step
    assert h.min() >= 10_000 and h.max() <= 50_000_000
    report = metrics["ecco"]
    assert report["steps"] == steps and report["min_step_size_s"] == h.min() / 1e9
    assert report["max_step_size_s"] == h.max() / 1e9
    assert report["end_time_s"] == here[-1, 0] and 1.0 - 0.01 * h[-1] / 1e9 <= here[-1, 0] < 1.0 + h[-1] / 1e9
    assert 1.0 - here[-2, 0] >= 0.01 * h[-2] / 1e9              # the first such point: the one before was not
    # the bond's residual energy from the rows: over step k, the spring moves at v[k] and pushes back with F[k + 1],
    # the mass is pushed by F[k] and moves at v[k + 1] (each input is the other side's output at the point before)
    v, f, dt = here[:, 1], here[:, 2], np.diff(here[:, 0])
    energy = np.sum(np.abs(v[:-1] * f[1:] - f[:-1] * v[1:]) * dt)
    assert report["residual_energy_J"]["wheel"] == pytest.approx(energy, rel=1e-9) and energy > 0


@pytest.mark.parametrize("edit, named", [
    (dict(second=False), r"power bond 'wheel' is on 1 connection\(s\); a bond is a pair of connections"),
    (dict(algorithm="ecco", bond=""), r"<Algorithm> ecco: the ecco algorithm needs a power bond"),
])
def test_a_bond_that_is_no_pair_is_refused(fmus, tmp_path, capsys, edit, named):
    import re
    structure = _wheel(tmp_path / "refused", fmus, **edit)
    if not edit.get("bond", "wheel"):
        structure.write_text(structure.read_text().replace(' powerBond=""', ""))
    assert main(["run", str(structure), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert re.search(named, err), err


def test_a_bond_whose_roles_are_not_the_fmus_causality_is_refused(fmus, tmp_path, capsys):
    """libcosim takes a bond's roles from the structure: a role that is not the FMU's would compute the bond's
    power from the wrong ends, so it is refused, naming the variable."""
    structure = _wheel(tmp_path / "swapped", fmus)
    text = structure.read_text()
    structure.write_text(text.replace(_var("mass", "v", "output"), _var("mass", "v", "input"), 1)
                         .replace(_var("spring", "v", "input"), _var("spring", "v", "output"), 1))
    assert main(["run", str(structure), "--out", str(tmp_path / "out")]) == 2
    assert "causality = 'input', but mass.v is an output of its FMU" in capsys.readouterr().err


def test_an_ecco_run_need_not_be_a_whole_number_of_its_first_step(fmus, tmp_path):
    """EndTime 0.2345 s with a first step of 1 ms: ecco's steps vary, so it runs, to the first point at or just
    short of (less than 1 % of a step) the stop time."""
    structure = _wheel(tmp_path / "odd", fmus, stop=0.2345)
    here, metrics = our_run(structure, tmp_path / "out", ["mass.v"])
    steps = np.diff(here[:, 0])
    assert 0.2345 - 0.01 * steps[-1] <= here[-1, 0] < 0.2345 + steps[-1]
    assert metrics["ecco"]["end_time_s"] == here[-1, 0]
    assert 0.2345 - here[-2, 0] >= 0.01 * steps[-2]             # the first such point: the one before was not


def test_a_bonded_structure_is_not_turned_into_toml_or_ssp(fmus, tmp_path):
    """A sweep runs TOML documents of its scenario, and export-ssp writes SSP: neither has power bonds or ecco,
    so both refuse, rather than run the wheel at a fixed step without saying so."""
    from orchestrator.system.documents import scenario_document
    from orchestrator.system.osp import read_osp
    from orchestrator.system.scenario import ScenarioError
    from orchestrator.tools.ssp_export import export_ssp

    scenario = read_osp(_wheel(tmp_path / "bonded", fmus))
    with pytest.raises(ScenarioError, match="the ecco algorithm has no TOML form"):
        scenario_document(scenario)
    with pytest.raises(ScenarioError, match="the ecco algorithm is OSP's, and SSP 1.0 has no form for it"):
        export_ssp(scenario, {}, tmp_path / "wheel.ssp")
    fixed = read_osp(_wheel(tmp_path / "fixed", fmus, algorithm="fixedStep"))
    with pytest.raises(ScenarioError, match="power bond 'wheel' has no TOML form"):
        scenario_document(fixed)
    with pytest.raises(ScenarioError, match="power bond 'wheel' is OSP's, and SSP 1.0 has no form for it"):
        export_ssp(fixed, {}, tmp_path / "wheel.ssp")


@pytest.mark.parametrize("groups, said", [
    ({"PairProbe": PROBE_GROUPS.replace('<Variable ref="u2"/>', "")},
     "group 'inputs' of simulator 'probe' holds 1 variables, vsum:out needs 2"),
    ({"BondSpring": SPRING_GROUPS.replace('<Variable ref="v"/></LinearVelocity>', "</LinearVelocity>")},
     "group 'velocity' holds 1 variables and 'velocity' holds 0: connected groups must have the same size"),
])
def test_groups_of_different_sizes_are_refused_naming_both(fmus, tmp_path, capsys, groups, said):
    """A signal group fed by a shorter variable group, and two variable groups connected element by element whose
    nested groups differ in size."""
    chosen = {"BondMass": MASS_GROUPS, "BondSpring": SPRING_GROUPS, "PairProbe": PROBE_GROUPS, **groups}
    structure = _functions_system(tmp_path / "uneven", fmus, chosen)
    assert main(["run", str(structure), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert said in err, err
