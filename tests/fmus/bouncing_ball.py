"""Build BouncingBall.fmu (FMI 2.0 Model Exchange, from bouncing_ball.c): a test FMU with a state event,
a time event and a step event, for the master's Model Exchange importer.

The variables are declared once, in :data:`VARIABLES`; their value references are the
``VR_*`` constants of bouncing_ball.c and the GUID reaches the C code as ``-DBB_GUID``.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from fmpy import platform, sharedLibraryExtension

from fmus.toolchain import compile_library

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "bouncing_ball.c"
MODEL = "BouncingBall"
GUID = "{5d3f2a9c-1b7e-4c0d-8e6a-bb0a11b0a11e}"
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror")

UNITS = {"m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s^2": {"m": 1, "s": -2}, "s": {"s": 1}}

#: name, type, value reference, causality, variability, start, unit, description (in modelDescription order)
VARIABLES = [
    ("h", "Real", 0, "output", "continuous", None, "m", "height of the ball above the ground"),
    ("der(h)", "Real", 1, "local", "continuous", None, "m/s", "derivative of h"),
    ("v", "Real", 2, "output", "continuous", None, "m/s", "vertical velocity of the ball, up positive"),
    ("der(v)", "Real", 3, "local", "continuous", None, "m/s^2", "derivative of v: -g + push (0 at rest)"),
    ("push", "Real", 4, "input", "continuous", 0.0, "m/s^2", "acceleration added to -g"),
    ("h0", "Real", 5, "parameter", "fixed", 1.0, "m", "initial height"),
    ("v0", "Real", 6, "parameter", "fixed", 0.0, "m/s", "initial velocity"),
    ("e", "Real", 7, "parameter", "fixed", 0.7, None, "coefficient of restitution"),
    ("g1", "Real", 8, "parameter", "fixed", 9.81, "m/s^2", "gravity before t_switch"),
    ("g2", "Real", 9, "parameter", "fixed", 3.0, "m/s^2", "gravity from t_switch on"),
    ("t_switch", "Real", 10, "parameter", "fixed", 0.3, "s", "time of the time event (g1 -> g2)"),
    ("v_rest", "Real", 11, "parameter", "fixed", 0.1, "m/s", "a rebound slower than this: the ball rests"),
    ("nan_time", "Real", 12, "parameter", "fixed", -1.0, "s", "der(v) is NaN from this time on (< 0: never)"),
    ("error_time", "Real", 13, "parameter", "fixed", -1.0, "s",
     "fmi2GetDerivatives returns fmi2Error from this time on (< 0: never)"),
    ("g", "Real", 14, "local", "discrete", None, "m/s^2", "gravity now (discrete state)"),
    ("bounces", "Integer", 0, "output", "discrete", None, None, "impacts so far"),
    ("apexes", "Integer", 1, "output", "discrete", None, None, "apexes passed so far (step events)"),
    ("max_bounces", "Integer", 2, "parameter", "fixed", 0, None,
     "ask to terminate at this impact (0: never)"),
]
INDEX = {v[0]: i + 1 for i, v in enumerate(VARIABLES)}


def model_description() -> str:
    root = ET.Element("fmiModelDescription", fmiVersion="2.0", modelName=MODEL, guid=GUID,
                      description="Bouncing ball with a state, a time and a step event (delta-cosim test FMU)",
                      generationTool="delta-cosim tests/fmus/bouncing_ball.py", variableNamingConvention="flat",
                      numberOfEventIndicators="1")
    ET.SubElement(root, "ModelExchange", modelIdentifier=MODEL, needsExecutionTool="false",
                  completedIntegratorStepNotNeeded="false",    # FMI 2.0's spelling of "needs it"
                  canBeInstantiatedOnlyOncePerProcess="false", canNotUseMemoryManagementFunctions="false",
                  canGetAndSetFMUstate="false", canSerializeFMUstate="false", providesDirectionalDerivative="false")
    defs = ET.SubElement(root, "UnitDefinitions")
    for name, exponents in UNITS.items():
        ET.SubElement(ET.SubElement(defs, "Unit", name=name), "BaseUnit", {k: str(v) for k, v in exponents.items()})
    cats = ET.SubElement(root, "LogCategories")
    for name in ("logEvents", "logStatusError"):
        ET.SubElement(cats, "Category", name=name)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime="2.0", tolerance="1e-08")
    mv = ET.SubElement(root, "ModelVariables")
    for name, kind, vr, causality, variability, start, unit, description in VARIABLES:
        attrs = dict(name=name, valueReference=str(vr), description=description, causality=causality,
                     variability=variability)
        if causality == "parameter":
            attrs["initial"] = "exact"
        elif causality in ("output", "local"):
            attrs["initial"] = "calculated"
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        typed = {}
        if start is not None:
            typed["start"] = repr(start)
        if unit:
            typed["unit"] = unit
        if name.startswith("der("):
            typed["derivative"] = str(INDEX[name[4:-1]])
        ET.SubElement(sv, kind, typed)
    ms = ET.SubElement(root, "ModelStructure")

    def unknowns(section, rows):
        element = ET.SubElement(ms, section)
        for name, deps in rows:
            attrs = {"index": str(INDEX[name])}
            if deps is not None:
                attrs["dependencies"] = " ".join(str(INDEX[d]) for d in sorted(deps, key=INDEX.get))
            ET.SubElement(element, "Unknown", attrs)

    unknowns("Outputs", [("h", ["h"]), ("v", ["v"]), ("bounces", []), ("apexes", [])])
    unknowns("Derivatives", [("der(h)", ["v"]), ("der(v)", ["push"])])
    unknowns("InitialUnknowns", [("h", ["h0"]), ("der(h)", ["v0"]), ("v", ["v0"]),
                                 ("der(v)", ["push", "g1", "nan_time"]), ("bounces", []), ("apexes", [])])
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def build_bouncing_ball(folder) -> Path:
    """Compile bouncing_ball.c and zip ``folder``/BouncingBall.fmu (GUID :data:`GUID`); returns its path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    library = compile_library([SOURCE], folder / f"{MODEL}{sharedLibraryExtension}",
                              flags=(*CFLAGS, f'-DBB_GUID="{GUID}"'), libraries=("m",))
    path = folder / f"{MODEL}.fmu"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", model_description())
        z.write(library, f"binaries/{platform}/{MODEL}{sharedLibraryExtension}")
        z.write(SOURCE, f"sources/{SOURCE.name}")
    library.unlink()
    return path
