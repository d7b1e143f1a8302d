"""modelDescription.xml of the native plant FMUs, written from the :func:`fmus.native.variables.variables`
table: FMI 2.0 (Model Exchange + Co-Simulation, DeltaPlantNative) and FMI 3.0 (Co-Simulation,
DeltaPlantNative3).

Model Exchange has the continuous states theta[1..3] (rad) and omega[1..3] (rad/s) and no events.
No output depends directly on the torque inputs tau (N*m): outputs are states or the forward kinematics
of the states. Units are declared with their SI base-unit exponents (:data:`UNITS`).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

from .variables import FMUS, Variable, number, variables

AUTHOR = "delta-cosim"
DESCRIPTION = {
    2: "Delta parallel robot, lumped rigid-body model (paper eqs. 13-22) in C: explicit RK4 (Co-Simulation), "
       "continuous states theta, omega (Model Exchange)",
    3: "Delta parallel robot, lumped rigid-body model (paper eqs. 13-22) in C: explicit RK4 (Co-Simulation)",
}
#: the generationTool attribute (the build entry's module path, kept as it was when the build was one module)
GENERATION_TOOL = "delta-cosim fmus.native.build"
STEP_SIZE = 5e-4  #: default communication step, s (the paper's 0.5 ms)

#: SI base-unit exponents of every unit used (FMI <BaseUnit>, factor 1, offset 0)
UNITS = {
    "s": {"s": 1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s^2": {"rad": 1, "s": -2},
    "m": {"m": 1},
    "m/s^2": {"m": 1, "s": -2},
    "kg": {"kg": 1},
    "kg*m^2": {"kg": 1, "m": 2},
    "N*m": {"kg": 1, "m": 2, "s": -2},
    "N*m*s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
}

STATES = tuple(f"theta[{i}]" for i in (1, 2, 3)) + tuple(f"omega[{i}]" for i in (1, 2, 3))
TAUS = tuple(f"tau[{i}]" for i in (1, 2, 3))


def model_description(model: str, token: str) -> str:
    """modelDescription.xml of ``model`` (a key of FMUS) with GUID / instantiation token ``token``."""
    version = FMUS[model][0]
    root = fmi2_description(model, token) if version == 2 else fmi3_description(model, token)
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


# --- shared by both versions ------------------------------------------------------------------------------------

def _unit_definitions(parent, used) -> None:
    """<UnitDefinitions>: each unit in ``used``, sorted by name, with its SI base-unit exponents."""
    defs = ET.SubElement(parent, "UnitDefinitions")
    for name in sorted(used):
        unit = ET.SubElement(defs, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in UNITS[name].items()}, factor="1")


def _log_categories(parent) -> None:
    """<LogCategories>: one per status the C instance logs, and logAll."""
    cats = ET.SubElement(parent, "LogCategories")
    for status in ("Warning", "Discard", "Error", "Fatal"):
        ET.SubElement(cats, "Category", name=f"logStatus{status}",
                      description=f"Log messages with status {status}.")
    ET.SubElement(cats, "Category", name="logAll", description="Log all messages.")


def _units_logs_experiment(root, vs: list[Variable]) -> None:
    """The elements between the interface and <ModelVariables>: units of ``vs``, log categories and the
    default experiment (start 0 s, step :data:`STEP_SIZE` s)."""
    _unit_definitions(root, {v.unit for v in vs if v.unit})
    _log_categories(root)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stepSize=repr(STEP_SIZE))


def _attributes(v: Variable, calculated) -> dict:
    """The attributes a variable has in both FMI versions; ``initial = "calculated"`` for the causalities in
    ``calculated``."""
    attrs = dict(name=v.name, valueReference=str(v.vr), description=v.full_description, causality=v.causality)
    if v.causality == "parameter":
        attrs["variability"] = "fixed"
    elif v.type == "Real":
        attrs["variability"] = "continuous"
    if v.causality in calculated:
        attrs["initial"] = "calculated"
    return attrs


# --- FMI 2.0: DeltaPlantNative ----------------------------------------------------------------------------------

def fmi2_description(model: str, token: str) -> ET.Element:
    """The FMI 2.0 <fmiModelDescription> of ``model`` (Model Exchange and Co-Simulation), GUID ``token``;
    every variable but the independent time, which FMI 2.0 does not declare."""
    vs = [v for v in variables() if v.causality != "independent"]
    index = {v.name: str(i + 1) for i, v in enumerate(vs)}
    root = ET.Element("fmiModelDescription", fmiVersion="2.0", modelName=model, guid=token,
                      description=DESCRIPTION[2], author=AUTHOR, generationTool=GENERATION_TOOL,
                      variableNamingConvention="structured", numberOfEventIndicators="0")
    _fmi2_interfaces(root, model)
    _units_logs_experiment(root, vs)
    _fmi2_variables(ET.SubElement(root, "ModelVariables"), vs, index)
    _fmi2_structure(ET.SubElement(root, "ModelStructure"), vs, index)
    return root


def _fmi2_interfaces(root, model: str) -> None:
    """<ModelExchange> and <CoSimulation> with their capability flags."""
    common = dict(modelIdentifier=model, needsExecutionTool="false", canBeInstantiatedOnlyOncePerProcess="false",
                  canNotUseMemoryManagementFunctions="true", canGetAndSetFMUstate="true",
                  canSerializeFMUstate="true", providesDirectionalDerivative="false")
    ET.SubElement(root, "ModelExchange", common, completedIntegratorStepNotNeeded="true")
    ET.SubElement(root, "CoSimulation", common, canHandleVariableCommunicationStepSize="true",
                  canInterpolateInputs="false", maxOutputDerivativeOrder="0", canRunAsynchronuously="false")


def _fmi2_variables(parent, vs: list[Variable], index: dict) -> None:
    """One <ScalarVariable> per variable; the type element carries unit, derivative (an index) and start."""
    for v in vs:
        sv = ET.SubElement(parent, "ScalarVariable", _attributes(v, calculated=("output", "local")))
        t = {}
        if v.unit and v.type == "Real":
            t["unit"] = v.unit
        if v.derivative_of:
            t["derivative"] = index[v.derivative_of]
        if v.start is not None:
            t["start"] = number(v.start)
        ET.SubElement(sv, v.type, t)


def _fmi2_structure(ms, vs: list[Variable], index: dict) -> None:
    """<Outputs>, <Derivatives> and <InitialUnknowns> with their dependencies (variable indices)."""
    outputs = ET.SubElement(ms, "Outputs")
    for v in vs:
        if v.causality == "output":
            # outputs are states or FK of the states: no direct feedthrough from tau
            deps = [v.name] if v.name in STATES else STATES[:3]
            ET.SubElement(outputs, "Unknown", index=index[v.name], dependencies=_indices(index, deps))
    ders = ET.SubElement(ms, "Derivatives")
    for v in vs:
        if v.derivative_of:
            # der(theta[i]) = omega[i]; der(omega[i]) depends on every state and every torque
            deps = [v.derivative_of.replace("theta", "omega")] if v.derivative_of.startswith("theta") \
                else STATES + TAUS
            ET.SubElement(ders, "Unknown", index=index[v.name], dependencies=_indices(index, deps))
    initial = ET.SubElement(ms, "InitialUnknowns")
    for v in vs:
        if v.causality in ("output", "local"):
            ET.SubElement(initial, "Unknown", index=index[v.name])


def _indices(index: dict, names) -> str:
    """FMI 2.0 dependencies: variable indices in ascending order."""
    return " ".join(str(i) for i in sorted(int(index[n]) for n in names))


# --- FMI 3.0: DeltaPlantNative3 ---------------------------------------------------------------------------------

def fmi3_description(model: str, token: str) -> ET.Element:
    """The FMI 3.0 <fmiModelDescription> of ``model`` (Co-Simulation), instantiation token ``token``;
    the variables with ``fmi3`` set, time first."""
    vs = [v for v in variables() if v.fmi3]
    vs.sort(key=lambda v: v.causality != "independent")  # time first
    root = ET.Element("fmiModelDescription", fmiVersion="3.0", modelName=model, instantiationToken=token,
                      description=DESCRIPTION[3], author=AUTHOR, generationTool=GENERATION_TOOL,
                      variableNamingConvention="structured")
    _fmi3_interface(root, model)
    _units_logs_experiment(root, vs)
    _fmi3_variables(ET.SubElement(root, "ModelVariables"), vs)
    _fmi3_structure(ET.SubElement(root, "ModelStructure"), vs)
    return root


def _fmi3_interface(root, model: str) -> None:
    """<CoSimulation> with its capability flags (no event mode, no intermediate update)."""
    ET.SubElement(root, "CoSimulation", modelIdentifier=model, needsExecutionTool="false",
                  canBeInstantiatedOnlyOncePerProcess="false", canGetAndSetFMUState="true",
                  canSerializeFMUState="true", providesDirectionalDerivatives="false",
                  providesAdjointDerivatives="false", providesPerElementDependencies="false",
                  canHandleVariableCommunicationStepSize="true", maxOutputDerivativeOrder="0",
                  providesIntermediateUpdate="false", canReturnEarlyAfterIntermediateUpdate="false",
                  hasEventMode="false", providesEvaluateDiscreteStates="false")


def _fmi3_variables(parent, vs: list[Variable]) -> None:
    """One <Float64>, <Int32> or <String> per variable; start and unit are attributes, except a String's
    start, which FMI 3.0 writes as a <Start value=""/> child."""
    for v in vs:
        attrs = _attributes(v, calculated=("output",))
        if v.start is not None and v.type != "String":
            attrs["start"] = number(v.start)
        if v.unit and v.type == "Real":
            attrs["unit"] = v.unit
        element = ET.SubElement(parent, {"Real": "Float64", "Integer": "Int32", "String": "String"}[v.type], attrs)
        if v.start is not None and v.type == "String":
            ET.SubElement(element, "Start", value=v.start)


def _fmi3_structure(ms, vs: list[Variable]) -> None:
    """<Output> (no direct feedthrough: an output depends on no input), then <InitialUnknown>, per output."""
    outs = [v for v in vs if v.causality == "output"]
    for v in outs:
        ET.SubElement(ms, "Output", valueReference=str(v.vr), dependencies="")
    for v in outs:
        ET.SubElement(ms, "InitialUnknown", valueReference=str(v.vr))
