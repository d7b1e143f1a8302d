"""A plant from another tool runs by writing a scenario only: port maps translate its names and units
(deg, deg/s, mm, N.mm, a flipped sign, a shifted zero) and it keeps its own fixed 1 ms step."""
import math
import re

import numpy as np
import pytest
from fmu_edit import copy_fmu

from orchestrator.cli import main
from orchestrator.cosim.master import ContractError, run
from orchestrator.system.load import load_scenario
from orchestrator.system.scenario import DEFAULT_SCENARIO, ScenarioError

VENDOR_OPTIONS = dict(canHandleVariableCommunicationStepSize=False, canGetAndSetFMUstate=False,
                      canSerializeFMUstate=False)
PORTS = """
[fmus.plant.ports]
tau    = ["motor_torque_1", "motor_torque_2", "motor_torque_3"]
theta  = ["joint_angle_1", "joint_angle_2", "joint_angle_3"]
omega  = { names = ["joint_rate_1", "joint_rate_2", "joint_rate_3"], scale = -0.017453292519943295 }
x = "tcp_x"
y = "tcp_y"
z = { names = ["tcp_z"], scale = 0.001, offset = -0.1 }
theta0 = ["initial_angle_1", "initial_angle_2", "initial_angle_3"]
omega0 = ["initial_rate_1", "initial_rate_2", "initial_rate_3"]
"""


@pytest.fixture(scope="module")
def vendor(test_fmu):
    return test_fmu("fmus/vendor_plant_fmu.py", **VENDOR_OPTIONS)


def _scenario(tmp_path, plant, ports=PORTS, stop=2.0, name="s.toml"):
    """star.toml with the controller at 1 ms and the plant replaced (its own step: what it declares)."""
    text = DEFAULT_SCENARIO.read_text().replace("stop_time = 10.0", f"stop_time = {stop}")
    text = text.replace('step_size_parameter = "sample_time"', 'step_size = 1e-3\nstep_size_parameter = "sample_time"')
    text = text.replace('fmu = "DeltaPlant"', f'fmu = "{plant}"' if plant != "DeltaPlant" else
                        'fmu = "DeltaPlant"\nstep_size = 1e-3')
    text = text.replace('contract = "plant"              # checked on load: any plant FMU with this interface fits',
                        'contract = "plant"\n' + ports)
    (tmp_path / name).write_text(text)
    return tmp_path / name


def test_foreign_plant_gives_our_plants_trajectory_at_the_same_rates(tmp_path, vendor, fmu_paths):
    ours = run(load_scenario(_scenario(tmp_path, "DeltaPlant", ports="", name="ours.toml")), fmu_paths)
    theirs = run(load_scenario(_scenario(tmp_path, vendor)), fmu_paths)
    assert theirs.fmu_steps_s == {"planner": 5e-4, "controller": 1e-3, "plant": 1e-3}
    # recorded under the contract's names, in SI, whatever the FMU speaks
    for name in ("plant.theta", "plant.omega", "controller.tau"):
        np.testing.assert_allclose(theirs.vector(name), ours.vector(name), rtol=0, atol=1e-9, err_msg=name)
    for axis in "xyz":
        np.testing.assert_allclose(theirs.column(f"plant.{axis}"), ours.column(f"plant.{axis}"), atol=1e-12)
    assert "plant.joint_angle_1" not in theirs.names and "plant.theta[1]" in theirs.names
    assert np.ptp(theirs.vector("plant.theta")) > 0.1      # the robot really moved


def test_cli_runs_the_foreign_plant_from_a_scenario_file(tmp_path, vendor, fmu_paths):
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    assert main(["run", str(_scenario(tmp_path, vendor, stop=0.5)), "--out", str(tmp_path / "o"),
                 "--fmu-dir", fmu_dir]) == 0
    header = (tmp_path / "o" / "results.csv").read_text().splitlines()[0]
    assert "plant.theta[1]" in header and "joint_angle_1" not in header


@pytest.mark.parametrize("ports,match", [
    ("", "missing input tau[1]; missing input tau[2]; missing input tau[3]; missing output theta[1]"),
    (PORTS.replace('theta  = ["joint_angle_1"', 'theta  = ["initial_angle_1"'),
     "theta[1] (mapped to initial_angle_1) has causality parameter, expected output"),
    (PORTS.replace('x = "tcp_x"', 'x = "no_such_variable"'), "missing output x (mapped to no_such_variable)"),
])
def test_a_wrong_map_stops_the_run_naming_every_problem(tmp_path, vendor, fmu_paths, capsys, ports, match):
    scenario = _scenario(tmp_path, vendor, ports=ports)
    with pytest.raises(ContractError, match=re.escape(match)):
        run(load_scenario(scenario), fmu_paths)
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    assert main(["run", str(scenario), "--out", str(tmp_path / "o"), "--fmu-dir", fmu_dir]) == 2
    assert match in capsys.readouterr().err


def test_an_undefined_unit_stops_the_run_naming_variable_and_unit(tmp_path, vendor, fmu_paths):
    def furlong(root):
        for sv in root.find("ModelVariables"):
            if sv.get("name") == "joint_angle_2":
                sv.find("Real").set("unit", "furlong")

    odd = copy_fmu(vendor, tmp_path / "Odd.fmu", edit=furlong)
    with pytest.raises(ContractError, match=r"theta\[2\] \(mapped to joint_angle_2\): its unit 'furlong' is neither "
                                            r"rad nor defined"):
        run(load_scenario(_scenario(tmp_path, odd)), fmu_paths)


def test_a_unit_of_another_dimension_is_refused(tmp_path, vendor, fmu_paths):
    ports = PORTS.replace('x = "tcp_x"', 'x = "joint_angle_1"')    # deg where a length is needed
    with pytest.raises(ContractError, match=r"x \(mapped to joint_angle_1\): its unit 'deg' is dimensionless, "
                                            r"not the m the contract needs"):
        run(load_scenario(_scenario(tmp_path, vendor, ports=ports)), fmu_paths)


@pytest.mark.parametrize("ports,match", [
    ('[fmus.plant.ports]\ntheta = ["a", "b"]', "must be 3 FMU variable name(s)"),
    ('[fmus.plant.ports]\nspeed = "v"', "are not variables of the plant contract"),
    ('[fmus.plant.ports]\nz = { names = ["tcp_z"], scale = 0 }', "scale = 0 must be a finite number other than 0"),
])
def test_malformed_maps_are_scenario_errors(tmp_path, vendor, ports, match):
    with pytest.raises(ScenarioError, match=re.escape(match)):
        load_scenario(_scenario(tmp_path, vendor, ports=ports))


def test_unit_conversion_is_the_declared_factor(tmp_path, vendor):
    """The map built from the FMU's own UnitDefinitions is exactly its BaseUnit factor."""
    from orchestrator.fmi.fmi2_cs import Fmi2CoSimulation as Fmu
    from orchestrator.system.ports import ports_for

    with Fmu(vendor, "plant") as fmu:
        specs = load_scenario(_scenario(tmp_path, "DeltaPlant")).fmu("plant").ports
        ports = {p.contract: p for p in ports_for(fmu, "plant", specs, "test")}
    assert ports["theta[1]"].scale == math.pi / 180 and ports["tau[3]"].scale == 1e-3
    assert ports["omega[2]"].scale == -0.017453292519943295 and ports["omega[2]"].offset == 0.0
    assert ports["z"].scale == 0.001 and ports["z"].offset == -0.1 and ports["x"].scale == 1e-3

