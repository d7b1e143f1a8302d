"""Build the native plant FMUs from C: DeltaPlantNative.fmu and DeltaPlantNative3.fmu.

``DeltaPlantNative.fmu`` is one FMI 2.0 FMU with both interfaces, Model Exchange
(continuous states theta[1..3] rad, omega[1..3] rad/s, no events) and
Co-Simulation (RK4 with tau held over the communication step, as
:meth:`components.plant.ScalarModel.rk4_step`). ``DeltaPlantNative3.fmu`` is the
FMI 3.0 Co-Simulation build of the same C model. Both have the variables and
contract of the pythonfmu ``DeltaPlant`` (fmus/sources/delta_plant_fmu.py).

The variables are declared once, in :func:`variables`: that table writes
modelDescription.xml and the C header ``delta_plant_variables.h`` (value
references, start values, names), so the two cannot disagree. Start values of
the robot parameters are the defaults of
:class:`components.parameters.RobotParameters` (paper Table 1).

The system C compiler builds the binaries (plain ``cc``, no CMake) against the
FMI headers that fmpy ships in ``fmpy/c-code``, with ``-O2 -ffp-contract=off``
and no ``-ffast-math``, so that the C arithmetic rounds exactly as the Python
model does.
"""
from __future__ import annotations

import hashlib
import platform
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, fields
from pathlib import Path

from components import parameters as _parameters
from components.parameters import ROBOT_PARAMETER_DOCS, RobotParameters

from ..toolchain import ToolchainError, compile_library, missing

NATIVE = Path(__file__).resolve().parent
DEFAULT_OUT = Path("build") / "fmus"

#: C sources of the model and the instance logic, shared by both FMUs
MODEL_SOURCES = ("delta_plant_model.c", "delta_plant_instance.c")
HEADERS = ("delta_plant_model.h", "delta_plant_instance.h")
#: FMU model name -> (FMI version, wrapper source)
FMUS = {"DeltaPlantNative": (2, "fmi2_plant.c"), "DeltaPlantNative3": (3, "fmi3_plant.c")}

CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-fPIC", "-shared", "-fvisibility=hidden",
          "-Wall", "-Wextra")

AUTHOR = "delta-cosim"
DESCRIPTION = {
    2: "Delta parallel robot, lumped rigid-body model (paper eqs. 13-22) in C: explicit RK4 (Co-Simulation), "
       "continuous states theta, omega (Model Exchange)",
    3: "Delta parallel robot, lumped rigid-body model (paper eqs. 13-22) in C: explicit RK4 (Co-Simulation)",
}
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
}

#: the lumpings of a passive link that delta_plant_model.c implements (dp_split_names there), in that order
C_PASSIVE_LINK_SPLITS = ("paper", "uniform_rod")
#: longest String value an instance keeps, bytes (DP_STRING_MAX; longer values are rejected when set)
STRING_MAX = 255
THETA0 = 0.17135  #: default initial joint angle, rad (DeltaPlant's)


class NativeBuildError(RuntimeError):
    """The C compiler failed; the message carries its command line and output."""


@dataclass(frozen=True)
class Variable:
    """One scalar variable of both FMUs; ``unit`` is also the suffix of its description."""

    name: str
    vr: int
    causality: str            # parameter, input, output, local, independent
    description: str
    unit: str | None = None
    start: float | int | str | None = None
    type: str = "Real"        # Real (FMI 3: Float64), Integer (FMI 3: Int32) or String
    derivative_of: str | None = None
    fmi3: bool = True         # declared in the FMI 3.0 build too

    @property
    def c_name(self) -> str:
        """The C identifier of the value reference: theta0[1] -> DP_VR_theta0_1, der(theta[1]) -> DP_VR_der_theta_1."""
        s = self.name.replace("der(", "der_").replace("[", "_").replace("]", "").replace(")", "")
        return f"DP_VR_{s}"

    @property
    def full_description(self) -> str:
        return f"{self.description}, {self.unit}" if self.unit else self.description


def variables() -> list[Variable]:
    """Every variable, in value-reference order (the order of pythonfmu's DeltaPlant, then the derivatives)."""
    out: list[Variable] = []

    def add(name, causality, description, unit=None, start=None, **kw):
        out.append(Variable(name, len(out), causality, description, unit, start, **kw))

    def vector(name, causality, what, unit, start=None):
        for i in (1, 2, 3):
            add(f"{name}[{i}]", causality, f"{what} {i}", unit, start)

    vector("theta0", "parameter", "initial angle of joint", "rad", THETA0)
    vector("omega0", "parameter", "initial rate of joint", "rad/s", 0.0)
    add("substeps", "parameter", "RK4 steps per communication step (integer >= 1)", start=1, type="Integer")
    defaults = RobotParameters()
    for f in fields(RobotParameters):
        what, unit = ROBOT_PARAMETER_DOCS[f.name]
        unit = unit or None
        value = getattr(defaults, f.name)
        if isinstance(value, str):
            add(f.name, "parameter", what, unit, value, type="String")
        else:
            add(f.name, "parameter", what, unit, float(value))
    vector("tau", "input", "torque of joint", "N*m", 0.0)
    vector("theta", "output", "angle of joint", "rad")
    vector("omega", "output", "rate of joint", "rad/s")
    for axis in "xyz":
        add(axis, "output", f"platform position {axis} in the base frame", "m")
    for i in (1, 2, 3):
        add(f"der(theta[{i}])", "local", f"rate of joint {i} (derivative of theta[{i}])", "rad/s",
            derivative_of=f"theta[{i}]", fmi3=False)
    for i in (1, 2, 3):
        add(f"der(omega[{i}])", "local", f"acceleration of joint {i} (derivative of omega[{i}])", "rad/s^2",
            derivative_of=f"omega[{i}]", fmi3=False)
    add("time", "independent", "simulation time", "s", fmi3=True)
    return out


def _number(value) -> str:
    if isinstance(value, str):
        return value
    return str(value) if isinstance(value, int) else repr(float(value))


def _units(parent, used) -> None:
    defs = ET.SubElement(parent, "UnitDefinitions")
    for name in sorted(used):
        unit = ET.SubElement(defs, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in UNITS[name].items()}, factor="1")


def _log_categories(parent) -> None:
    cats = ET.SubElement(parent, "LogCategories")
    for status in ("Warning", "Discard", "Error", "Fatal"):
        ET.SubElement(cats, "Category", name=f"logStatus{status}",
                      description=f"Log messages with status {status}.")
    ET.SubElement(cats, "Category", name="logAll", description="Log all messages.")


def _indices(index: dict, names) -> str:
    """FMI 2.0 dependencies: variable indices in ascending order."""
    return " ".join(str(i) for i in sorted(int(index[n]) for n in names))


def _attributes(v, calculated) -> dict:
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


def _fmi2_description(model: str, token: str) -> ET.Element:
    vs = [v for v in variables() if v.causality != "independent"]
    index = {v.name: str(i + 1) for i, v in enumerate(vs)}
    root = ET.Element("fmiModelDescription", fmiVersion="2.0", modelName=model, guid=token,
                      description=DESCRIPTION[2], author=AUTHOR, generationTool=GENERATION_TOOL,
                      variableNamingConvention="structured", numberOfEventIndicators="0")
    common = dict(modelIdentifier=model, needsExecutionTool="false", canBeInstantiatedOnlyOncePerProcess="false",
                  canNotUseMemoryManagementFunctions="true", canGetAndSetFMUstate="true",
                  canSerializeFMUstate="true", providesDirectionalDerivative="false")
    ET.SubElement(root, "ModelExchange", common, completedIntegratorStepNotNeeded="true")
    ET.SubElement(root, "CoSimulation", common, canHandleVariableCommunicationStepSize="true",
                  canInterpolateInputs="false", maxOutputDerivativeOrder="0", canRunAsynchronuously="false")
    _units(root, {v.unit for v in vs if v.unit})
    _log_categories(root)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stepSize=repr(STEP_SIZE))
    mv = ET.SubElement(root, "ModelVariables")
    for v in vs:
        sv = ET.SubElement(mv, "ScalarVariable", _attributes(v, calculated=("output", "local")))
        t = {}
        if v.unit and v.type == "Real":
            t["unit"] = v.unit
        if v.derivative_of:
            t["derivative"] = index[v.derivative_of]
        if v.start is not None:
            t["start"] = _number(v.start)
        ET.SubElement(sv, v.type, t)
    ms = ET.SubElement(root, "ModelStructure")
    states = [f"theta[{i}]" for i in (1, 2, 3)] + [f"omega[{i}]" for i in (1, 2, 3)]
    taus = [f"tau[{i}]" for i in (1, 2, 3)]
    outputs = ET.SubElement(ms, "Outputs")
    for v in vs:
        if v.causality == "output":
            # outputs are states or FK of the states: no direct feedthrough from tau
            deps = [v.name] if v.name in states else states[:3]
            ET.SubElement(outputs, "Unknown", index=index[v.name], dependencies=_indices(index, deps))
    ders = ET.SubElement(ms, "Derivatives")
    for v in vs:
        if v.derivative_of:
            deps = [v.derivative_of.replace("theta", "omega")] if v.derivative_of.startswith("theta") \
                else states + taus
            ET.SubElement(ders, "Unknown", index=index[v.name], dependencies=_indices(index, deps))
    initial = ET.SubElement(ms, "InitialUnknowns")
    for v in vs:
        if v.causality in ("output", "local"):
            ET.SubElement(initial, "Unknown", index=index[v.name])
    return root


def _fmi3_description(model: str, token: str) -> ET.Element:
    vs = [v for v in variables() if v.fmi3]
    vs.sort(key=lambda v: v.causality != "independent")  # time first
    root = ET.Element("fmiModelDescription", fmiVersion="3.0", modelName=model, instantiationToken=token,
                      description=DESCRIPTION[3], author=AUTHOR, generationTool=GENERATION_TOOL,
                      variableNamingConvention="structured")
    ET.SubElement(root, "CoSimulation", modelIdentifier=model, needsExecutionTool="false",
                  canBeInstantiatedOnlyOncePerProcess="false", canGetAndSetFMUState="true",
                  canSerializeFMUState="true", providesDirectionalDerivatives="false",
                  providesAdjointDerivatives="false", providesPerElementDependencies="false",
                  canHandleVariableCommunicationStepSize="true", maxOutputDerivativeOrder="0",
                  providesIntermediateUpdate="false", canReturnEarlyAfterIntermediateUpdate="false",
                  hasEventMode="false", providesEvaluateDiscreteStates="false")
    _units(root, {v.unit for v in vs if v.unit})
    _log_categories(root)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stepSize=repr(STEP_SIZE))
    mv = ET.SubElement(root, "ModelVariables")
    for v in vs:
        attrs = _attributes(v, calculated=("output",))
        if v.start is not None and v.type != "String":
            attrs["start"] = _number(v.start)
        if v.unit and v.type == "Real":
            attrs["unit"] = v.unit
        element = ET.SubElement(mv, {"Real": "Float64", "Integer": "Int32", "String": "String"}[v.type], attrs)
        if v.start is not None and v.type == "String":  # FMI 3.0: a String's start is a <Start value=""/> child
            ET.SubElement(element, "Start", value=v.start)
    ms = ET.SubElement(root, "ModelStructure")
    outs = [v for v in vs if v.causality == "output"]
    for v in outs:  # no direct feedthrough: an output depends on no input
        ET.SubElement(ms, "Output", valueReference=str(v.vr), dependencies="")
    for v in outs:
        ET.SubElement(ms, "InitialUnknown", valueReference=str(v.vr))
    return root


def model_description(model: str, token: str) -> str:
    """modelDescription.xml of ``model`` (a key of FMUS) with GUID / instantiation token ``token``."""
    version = FMUS[model][0]
    root = _fmi2_description(model, token) if version == 2 else _fmi3_description(model, token)
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def variables_header(model: str, token: str) -> str:
    """The generated C header delta_plant_variables.h for ``model``."""
    version = FMUS[model][0]
    vs = variables()
    declared = [(v.fmi3 if version == 3 else v.causality != "independent") for v in vs]
    kinds = {"parameter": "DP_KIND_PARAMETER", "input": "DP_KIND_INPUT", "output": "DP_KIND_OUTPUT",
             "local": "DP_KIND_LOCAL", "independent": "DP_KIND_INDEPENDENT"}
    substeps = next(v for v in vs if v.name == "substeps")
    split = next(v for v in vs if v.name == "passive_link_split")
    lines = [
        f"/* Generated by fmus/native/build.py for {model} from its variables() table: do not edit. */",
        "#ifndef DELTA_PLANT_VARIABLES_H", "#define DELTA_PLANT_VARIABLES_H", "",
        f'#define DP_MODEL_NAME "{model}"', f'#define DP_TOKEN "{token}"',
        f"#define DP_N_VR {len(vs)}", f"#define DP_SUBSTEPS_START {substeps.start}",
        f"#define DP_PASSIVE_LINK_SPLIT_START {_c_string(split.start)}", f"#define DP_STRING_MAX {STRING_MAX}", "",
    ]
    lines += [f"#define {v.c_name} {v.vr}" for v in vs]
    lines += [
        "",
        "enum { DP_KIND_NONE, DP_KIND_PARAMETER, DP_KIND_INPUT, DP_KIND_OUTPUT, DP_KIND_LOCAL, DP_KIND_INDEPENDENT };",
        "enum { DP_TYPE_REAL, DP_TYPE_INTEGER, DP_TYPE_STRING };",
        "extern const char *const dp_var_names[DP_N_VR];",
        "extern const unsigned char dp_var_kinds[DP_N_VR];  /* DP_KIND_NONE: not a variable of this FMU */",
        "extern const unsigned char dp_var_types[DP_N_VR];",
        "extern const double dp_var_starts[DP_N_VR];",
        "",
        "#ifdef DP_DEFINE_VARIABLES",
        "const char *const dp_var_names[DP_N_VR] = {" + ", ".join(f'"{v.name}"' for v in vs) + "};",
        "const unsigned char dp_var_kinds[DP_N_VR] = {"
        + ", ".join(kinds[v.causality] if d else "DP_KIND_NONE" for v, d in zip(vs, declared)) + "};",
        "const unsigned char dp_var_types[DP_N_VR] = {"
        + ", ".join(f"DP_TYPE_{v.type.upper()}" for v in vs) + "};",
        "const double dp_var_starts[DP_N_VR] = {"  # a String's start is its own #define above
        + ", ".join(_number(float(v.start)) if v.start is not None and v.type != "String" else "0.0"
                    for v in vs) + "};",
        "#endif", "", "#endif", "",
    ]
    return "\n".join(lines)


def _c_string(text: str) -> str:
    """A C string literal of plain printable ASCII ``text``."""
    if not all(" " <= ch <= "~" and ch not in '"\\' for ch in text):
        raise ValueError(f"{text!r} is not plain printable ASCII without quotes or backslashes")
    return f'"{text}"'


def _c_files() -> list[Path]:
    return [NATIVE / f for f in MODEL_SOURCES + HEADERS] + [NATIVE / w for _, w in FMUS.values()]


def source_files() -> list[Path]:
    """Every file a build reads from this project (to watch for staleness): the C sources and headers,
    this module (the variables table) and components/parameters.py (the start values)."""
    return _c_files() + [Path(__file__).resolve(), Path(_parameters.__file__).resolve()]


def _platforms() -> tuple[str, str] | None:
    """(FMI 2.0 binaries folder, FMI 3.0 platform tuple) of this machine, or None if not supported."""
    if sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64"):
        return "linux64", "x86_64-linux"
    return None


def unavailable_reason() -> str | None:
    """None when the native FMUs can be built here, else one line that says why not."""
    if _platforms() is None:
        return (f"native FMUs not built: they are built on Linux x86_64 only "
                f"(this is {sys.platform} {platform.machine()})")
    why = missing()
    return None if why is None else f"native FMUs not built: {why}"


def _token(model: str) -> str:
    """A GUID that changes whenever the sources, the variables or the flags change."""
    h = hashlib.sha256()
    h.update(model_description(model, "").encode())
    h.update(" ".join(CFLAGS).encode())
    for f in _c_files():
        h.update(f.read_bytes())
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"delta-cosim:{model}:{h.hexdigest()}")) + "}"


def is_current(model: str, description: bytes) -> bool:
    """True when a built FMU's modelDescription.xml carries the token the current sources give
    (the token covers the C sources, the variables table and the flags)."""
    try:
        root = ET.fromstring(description)
    except ET.ParseError:
        return False
    return (root.get("guid") or root.get("instantiationToken")) == _token(model)


def _compile(model: str, token: str, work: Path, out: Path) -> None:
    wrapper = FMUS[model][1]
    (work / "delta_plant_variables.h").write_text(variables_header(model, token))
    try:
        compile_library([NATIVE / s for s in MODEL_SOURCES + (wrapper,)], out, CFLAGS, include=(work, NATIVE),
                        libraries=("m",))
    except ToolchainError as exc:
        raise NativeBuildError(str(exc)) from None


def _zip(path: Path, files: dict) -> None:
    """A deterministic zip: fixed timestamps, sorted names."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, files[name])


def build_native_fmus(out_dir=DEFAULT_OUT) -> dict:
    """Build both FMUs into ``out_dir``: {"DeltaPlantNative": Path, "DeltaPlantNative3": Path}.

    Returns {} when they cannot be built here (see :func:`unavailable_reason`);
    raises NativeBuildError when the compiler fails.
    """
    if unavailable_reason() is not None:
        return {}
    if tuple(_parameters.PASSIVE_LINK_SPLITS) != C_PASSIVE_LINK_SPLITS:
        raise NativeBuildError(f"components.parameters.PASSIVE_LINK_SPLITS = {_parameters.PASSIVE_LINK_SPLITS} "
                               f"but the C model implements {C_PASSIVE_LINK_SPLITS}: extend dp_model_init and "
                               f"dp_split_names in fmus/native/delta_plant_model.c")
    fmi2_dir, fmi3_tuple = _platforms()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    built = {}
    with tempfile.TemporaryDirectory(prefix="delta_native_") as tmp:
        for model, (version, _) in FMUS.items():
            work = Path(tmp) / model
            work.mkdir()
            token = _token(model)
            library = work / f"{model}.so"
            _compile(model, token, work, library)
            folder = fmi2_dir if version == 2 else fmi3_tuple
            path = out / f"{model}.fmu"
            _zip(path, {"modelDescription.xml": model_description(model, token).encode(),
                        f"binaries/{folder}/{model}.so": library.read_bytes()})
            built[model] = path
    return built


if __name__ == "__main__":  # python -m fmus.native.build [out_dir]
    reason = unavailable_reason()
    if reason:
        print(reason)
    for name, p in build_native_fmus(sys.argv[1] if len(sys.argv) > 1 else DEFAULT_OUT).items():
        print(f"{name}: {p}")
