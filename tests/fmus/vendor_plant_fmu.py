"""VendorDelta.fmu: our lumped plant as another tool would export it, for the port-map tests.

Its own names, deg / deg/s / mm / N.mm declared in <UnitDefinitions>, joint rates with the
opposite sign, tcp_z measured from a zero 0.1 m above our base frame, a fixed 1 ms
communication step (one RK4 step of components.plant, as DeltaPlant does with
substeps = 1) and no FMU state. Built by the tests; it imports the working tree's
components, so it runs only in the test process.
"""
import math
import xml.etree.ElementTree as ET

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial

from components.parameters import RobotParameters
from components.plant import ScalarModel

STEP = 1e-3
DEG = math.pi / 180.0
UNITS = {"deg": ({"rad": "1"}, DEG), "deg/s": ({"rad": "1", "s": "-1"}, DEG), "mm": ({"m": "1"}, 1e-3),
         "N.mm": ({"kg": "1", "m": "2", "s": "-2"}, 1e-3)}


class VendorDelta(Fmi2Slave):
    author = "another tool"
    description = "Delta robot plant exported by another tool"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=STEP)
        self.v = {}
        self.units = {}
        for i in (1, 2, 3):
            self._add(f"motor_torque_{i}", Fmi2Causality.input, "N.mm", 0.0)
            self._add(f"joint_angle_{i}", Fmi2Causality.output, "deg", 0.0)
            self._add(f"joint_rate_{i}", Fmi2Causality.output, "deg/s", 0.0)
            self._add(f"initial_angle_{i}", Fmi2Causality.parameter, "deg", 9.818)
            self._add(f"initial_rate_{i}", Fmi2Causality.parameter, "deg/s", 0.0)
        for axis in "xyz":
            self._add(f"tcp_{axis}", Fmi2Causality.output, "mm", 0.0)
        self._model = ScalarModel(RobotParameters())
        self._theta = self._omega = None

    def _add(self, name, causality, unit, start):
        self.v[name] = start
        self.units[name] = unit
        kw = dict(causality=causality, description=f"{name}, {unit}", getter=lambda n=name: self.v[n])
        if causality != Fmi2Causality.output:
            kw["setter"] = lambda value, n=name: self.v.__setitem__(n, value)
        if causality == Fmi2Causality.parameter:
            kw["variability"] = Fmi2Variability.fixed
        if causality == Fmi2Causality.output:
            kw["initial"] = Fmi2Initial.calculated
        self.register_variable(Real(name, **kw))

    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        definitions = ET.Element("UnitDefinitions")
        for unit, (exponents, factor) in UNITS.items():
            ET.SubElement(ET.SubElement(definitions, "Unit", name=unit), "BaseUnit", factor=repr(factor), **exponents)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
        for sv in root.find("ModelVariables"):
            sv.find("Real").set("unit", self.units[sv.get("name")])
        structure = root.find("ModelStructure")
        initial = ET.SubElement(structure, "InitialUnknowns")
        for unknown in structure.find("Outputs"):
            unknown.set("dependencies", "")
            ET.SubElement(initial, "Unknown", index=unknown.get("index"))
        return root

    def _publish(self):
        p = self._model.position(self._theta)
        for i in range(3):
            self.v[f"joint_angle_{i + 1}"] = self._theta[i] / DEG
            self.v[f"joint_rate_{i + 1}"] = -self._omega[i] / DEG     # this tool counts rates the other way
        self.v["tcp_x"], self.v["tcp_y"] = p[0] * 1e3, p[1] * 1e3
        self.v["tcp_z"] = (p[2] + 0.1) * 1e3                        # zero 0.1 m above our base frame

    def exit_initialization_mode(self):
        self._theta = [self.v[f"initial_angle_{i}"] * DEG for i in (1, 2, 3)]
        self._omega = [self.v[f"initial_rate_{i}"] * DEG for i in (1, 2, 3)]
        self._publish()

    def do_step(self, current_time, step_size):
        if abs(step_size - STEP) > 1e-12:
            self.log(f"VendorDelta: only steps of {STEP} s, not {step_size}")
            return False
        tau = [self.v[f"motor_torque_{i}"] * 1e-3 for i in (1, 2, 3)]
        self._theta, self._omega = self._model.rk4_step(self._theta, self._omega, tau, step_size)
        self._publish()
        return True
