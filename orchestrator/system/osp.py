"""OSP system structures in: ``delta-cosim run DIR/OspSystemStructure.xml`` (or ``DIR``), :func:`read_osp`.

The file is read as libcosim's ``from_osp_config_file`` reads it (namespace :data:`OSP_NS`,
libcosim's ``osp_config_parser.cpp``):

* ``<Simulators>``: each ``<Simulator name source stepSize>`` is an FMU instance; ``source`` is a
  path relative to the file's folder, or a ``file:///`` URI; ``stepSize`` its own step (without
  it: the base step, or the step a fixed-step FMU declares); ``<InitialValues>`` set its
  variables (``<Real|Integer|Boolean|String value>``) before it leaves initialisation;
* ``<Connections>``: a ``<VariableConnection>`` joins two variables, output to input whichever
  comes first (libcosim looks at the causality of the first); a ``<LinearTransformation>`` of
  ``<Functions>``, with one ``<SignalConnection>`` from a variable to its ``in`` and one from its
  ``out`` to a variable, is a connection with that transformation (out = factor * in + offset),
  computed at the same communication point, as libcosim computes its functions;
* ``<StartTime>`` (default 0), ``<EndTime>`` (the stop time; a ``stop_time`` given replaces it, and is
  needed without it), ``<BaseStepSize>`` (else the smallest ``stepSize``, else libcosim's
  default of 0.1 s), ``<Algorithm>`` ``fixedStep``.

An OSP structure runs with ``scheme = "jacobi"``, as libcosim's fixed-step algorithm does.
Refused, naming the file, the element and its line (:class:`~orchestrator.common.errors.ScenarioError`,
exit 2): the ``ecco`` algorithm and its ``<EccoConfiguration>``, a ``<VariableGroupConnection>``
or ``<SignalGroupConnection>`` (they need the FMUs' OspModelDescription.xml), the ``Sum`` and
``VectorSum`` functions, a ``<SignalConnection>`` that is not one end of a linear
transformation, a source that is not a local file, an element it does not know.
"""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from urllib.parse import unquote, urlparse

from ..common.errors import ScenarioError
from .scenario import FmuSpec, Scenario, check_times

OSP_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
STRUCTURE = "OspSystemStructure.xml"
DEFAULT_BASE_STEP = 0.1
"""libcosim's base step when the file gives none (osp_config_parser.cpp: SimulationInformation.stepSize)."""
_TOP = ("StartTime", "EndTime", "BaseStepSize", "Algorithm", "Simulators", "Functions", "Connections",
        "EccoConfiguration")
_TYPES = ("Real", "Integer", "Boolean", "String")
_GROUPS = "it connects variable groups, which need the FMUs' OspModelDescription.xml; delta-cosim does not read those"


def _tag(el) -> str:
    return el.tag.split("}", 1)[1] if el.tag.startswith(f"{{{OSP_NS}}}") else el.tag


def _elements(el) -> list:
    return [c for c in el if isinstance(c.tag, str)]


def read_osp(path, stop_time=None) -> Scenario:
    """The scenario an OSP system structure describes (module docstring). ``stop_time`` (s), if given, replaces
    ``<EndTime>``. Raises ScenarioError naming the file and the element."""
    from lxml import etree

    path = Path(path)
    file = path / STRUCTURE if path.is_dir() else path
    if not file.is_file():
        raise ScenarioError(f"OSP system structure not found: {file}")
    try:
        root = etree.parse(str(file)).getroot()
    except etree.XMLSyntaxError as exc:
        raise ScenarioError(f"{file}: not valid XML: {exc}") from None

    def where(el) -> str:
        return f"{file} line {el.sourceline}: <{_tag(el)}>"

    if root.tag != f"{{{OSP_NS}}}OspSystemStructure":
        raise ScenarioError(f"{file}: the root element is {root.tag}, not <OspSystemStructure> in the namespace "
                            f"{OSP_NS}")
    top = {}
    for el in _elements(root):
        name = _tag(el)
        if name not in _TOP or not el.tag.startswith(f"{{{OSP_NS}}}"):
            raise ScenarioError(f"{where(el)}: an element delta-cosim does not know (an OSP system structure has "
                                f"{', '.join(_TOP)})")
        if name == "EccoConfiguration":
            raise ScenarioError(f"{where(el)}: the ecco algorithm's configuration; delta-cosim runs fixedStep only")
        top[name] = el
    if "Algorithm" in top:
        algorithm = (top["Algorithm"].text or "").strip()
        if algorithm.lower() == "ecco":
            raise ScenarioError(f"{where(top['Algorithm'])} {algorithm}: the ecco algorithm (energy-conservation "
                                f"based adaptive steps) is not run here; delta-cosim runs fixedStep")
        if algorithm.lower() != "fixedstep":
            raise ScenarioError(f"{where(top['Algorithm'])} {algorithm!r}: an algorithm delta-cosim does not know "
                                f"(libcosim's are fixedStep and ecco)")
    if "Simulators" not in top:
        raise ScenarioError(f"{file}: no <Simulators>")
    specs, fmus = _simulators(top["Simulators"], file, where)
    functions = _functions(top.get("Functions"), where)
    pairs, transforms = _connections(top.get("Connections"), fmus, functions, where, file)
    start = _seconds(top, "StartTime", 0.0, where)
    stop = stop_time if stop_time is not None else _seconds(top, "EndTime", None, where)
    if stop is None:
        raise ScenarioError(f"{file}: no <EndTime>: give the stop time", argument="stop_time")
    step = _seconds(top, "BaseStepSize", None, where, positive=True)
    if step is None:
        own = [s.step_size for s in specs if s.step_size is not None]
        step = min(own) if own else DEFAULT_BASE_STEP
    check_times(start, float(stop), step, str(file))
    specs, notes = _decimated(specs, step, file)
    return Scenario(tuple(specs), tuple(pairs), (), start, float(stop), step, {}, str(file), None, None, (),
                    "jacobi", transforms, notes=notes)


def _decimated(specs, base: float, file: Path) -> tuple:
    """The simulators' ``stepSize`` as libcosim's fixed-step algorithm takes it: a whole number of base steps,
    max(1, floor(stepSize / BaseStepSize)); ([FmuSpec], notes naming each step that was rounded)."""
    from components.stepping import whole_steps

    out, notes = [], []
    for spec in specs:
        step = spec.step_size
        if step is not None and whole_steps(step, base) is None:
            factor = max(1, math.floor(step / base))
            rounded = factor * base
            notes.append(f"{file}: simulator {spec.name!r}: stepSize {step!r} s is not a whole multiple of "
                         f"BaseStepSize {base!r} s; it steps every {factor} base step(s), {rounded!r} s, as libcosim does")
            spec = replace(spec, step_size=rounded)
        out.append(spec)
    return out, tuple(notes)


def _seconds(top: dict, name: str, default, where, positive: bool = False):
    el = top.get(name)
    if el is None:
        return default
    value = _number((el.text or "").strip(), where(el), positive)
    return value


def _number(text, where: str, positive: bool = False) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ScenarioError(f"{where} {text!r} must be a number") from None
    if not math.isfinite(value) or (positive and value <= 0):
        raise ScenarioError(f"{where} {text!r} must be a finite number{' > 0' if positive else ''}")
    return value


def _source(el, file: Path, where) -> Path:
    """The FMU file a simulator's ``source`` names: a URI reference resolved against the structure's folder, as
    libcosim resolves it: a relative path, or a ``file://`` URI with an empty or ``localhost`` authority."""
    source = el.get("source") or ""
    parsed = urlparse(source)
    if parsed.scheme and parsed.scheme != "file":
        raise ScenarioError(f"{where(el)} source = {source!r}: only local FMU files are run (not {parsed.scheme}:)")
    if parsed.scheme == "file" and (not source.startswith("file://") or parsed.netloc not in ("", "localhost")):
        raise ScenarioError(f"{where(el)} source = {source!r}: a file URI needs an empty or localhost authority "
                            f"(file:///path), as libcosim requires; or give a path relative to {file.name}")
    path = Path(unquote(parsed.path))
    if not path.is_absolute():
        path = file.parent / path
    if not path.is_file():
        raise ScenarioError(f"{where(el)} source = {source!r}: no such FMU file ({path})")
    return path


def _simulators(simulators, file: Path, where) -> tuple:
    """([FmuSpec], {name: model description}) of ``<Simulators>``."""
    from ..common.errors import FmuFileError
    from ..fmi.files import read_fmu_file

    specs, fmus = [], {}
    for el in _elements(simulators):
        if _tag(el) != "Simulator":
            raise ScenarioError(f"{where(el)} in <Simulators>: an element delta-cosim does not know")
        name = el.get("name")
        if not name or name in fmus:
            raise ScenarioError(f"{where(el)} name = {name!r} must be given, once per simulator")
        path = _source(el, file, where)
        try:
            md, _ = read_fmu_file(path, "co_simulation")     # libcosim runs co-simulation FMUs
        except FmuFileError as exc:
            raise ScenarioError(f"{where(el)} {name!r}: {exc}") from None
        variables = {v.name: v for v in md.modelVariables}
        step = None if el.get("stepSize") is None else _number(el.get("stepSize"), f"{where(el)} stepSize",
                                                               positive=True)
        values = {}
        for child in _elements(el):
            if _tag(child) != "InitialValues":
                raise ScenarioError(f"{where(child)} in <Simulator name={name!r}>: an element delta-cosim does not know")
            for iv in _elements(child):
                variable = iv.get("variable")
                typed = _elements(iv)
                if _tag(iv) != "InitialValue" or len(typed) != 1 or _tag(typed[0]) not in _TYPES:
                    raise ScenarioError(f"{where(iv)}: an initial value is <InitialValue variable=...> holding one "
                                        f"of <{'>, <'.join(_TYPES)}>")
                if variable not in variables:
                    raise ScenarioError(f"{where(iv)} variable = {variable!r}: FMU {path.name} of simulator "
                                        f"{name!r} has no such variable")
                values[variable] = _value(_tag(typed[0]), typed[0].get("value"), where(typed[0]))
        fmus[name] = md
        specs.append(FmuSpec(name, str(path), values, step_size=step, interface="co_simulation"))
    if not specs:
        raise ScenarioError(f"{where(simulators)}: no <Simulator>")
    return specs, fmus


def _value(kind: str, text, where: str):
    try:
        if kind == "Real":
            return float(text)
        if kind == "Integer":
            return int(text)
        if kind == "Boolean":
            return {"true": True, "1": True, "false": False, "0": False}[str(text).strip()]
        return "" if text is None else str(text)
    except (KeyError, TypeError, ValueError):
        raise ScenarioError(f"{where} value = {text!r} is not a {kind}") from None


def _functions(functions, where) -> dict:
    """{name: (factor, offset)} of the ``<LinearTransformation>`` functions (the others are refused)."""
    out = {}
    if functions is None:
        return out
    for el in _elements(functions):
        name = _tag(el)
        if name in ("Sum", "VectorSum"):
            raise ScenarioError(f"{where(el)} name = {el.get('name')!r}: a {name} function, which delta-cosim "
                                f"does not compute (it applies LinearTransformation functions)")
        if name != "LinearTransformation":
            raise ScenarioError(f"{where(el)} in <Functions>: a function delta-cosim does not know")
        factor = _number(el.get("factor", "1.0"), f"{where(el)} factor")
        offset = _number(el.get("offset", "0.0"), f"{where(el)} offset")
        out[el.get("name")] = (factor, offset)
    return out


def _endpoint(el, fmus: dict, where) -> tuple:
    simulator, name = el.get("simulator"), el.get("name")
    md = fmus.get(simulator)
    if md is None:
        raise ScenarioError(f"{where(el)} simulator = {simulator!r} is no simulator of <Simulators>")
    var = next((v for v in md.modelVariables if v.name == name), None)
    if var is None:
        raise ScenarioError(f"{where(el)} simulator {simulator!r} has no variable {name!r}")
    return simulator, name, var.causality


def _connections(connections, fmus: dict, functions: dict, where, file: Path) -> tuple:
    """([(from, to)], {(from, to): (factor, offset)}) of ``<Connections>``."""
    pairs, transforms, fed, signals = [], {}, {}, {}
    if connections is None:
        return pairs, transforms

    def add(a, b, el, transform=None):
        if b in fed:
            raise ScenarioError(f"{where(el)}: {b} is fed twice (also from {fed[b]})")
        fed[b] = a
        pairs.append((a, b))
        if transform is not None and transform != (1.0, 0.0):
            transforms[a, b] = transform

    for el in _elements(connections):
        name = _tag(el)
        if name in ("VariableGroupConnection", "SignalGroupConnection"):
            raise ScenarioError(f"{where(el)}: {_GROUPS}")
        if name == "VariableConnection":
            ends = [c for c in _elements(el) if _tag(c) == "Variable"]
            if len(ends) != 2 or len(_elements(el)) != 2:
                raise ScenarioError(f"{where(el)} must hold two <Variable simulator=... name=...>")
            (sa, va, ca), (sb, vb, cb) = (_endpoint(e, fmus, where) for e in ends)
            if ca not in ("output", "calculatedParameter"):      # as libcosim: the first's causality decides
                (sa, va, ca), (sb, vb, cb) = (sb, vb, cb), (sa, va, ca)
            if ca != "output" or cb != "input":
                raise ScenarioError(f"{where(el)} joins {sa}.{va} ({ca}) and {sb}.{vb} ({cb}): the master "
                                    f"connects an output to an input")
            add(f"{sa}.{va}", f"{sb}.{vb}", el)
        elif name == "SignalConnection":
            parts = {_tag(c): c for c in _elements(el)}
            if set(parts) != {"Variable", "Signal"}:
                raise ScenarioError(f"{where(el)} must hold one <Variable> and one <Signal>")
            function, signal = parts["Signal"].get("function"), parts["Signal"].get("name")
            if function not in functions or signal not in ("in", "out"):
                raise ScenarioError(f"{where(el)}: signal {function}:{signal} is no end (in, out) of a "
                                    f"LinearTransformation in <Functions>; delta-cosim reads signal connections "
                                    f"to those only")
            if (function, signal) in signals:
                raise ScenarioError(f"{where(el)}: a second connection to {function}:{signal} (libcosim connects "
                                    f"the first only)")
            simulator, variable, causality = _endpoint(parts["Variable"], fmus, where)
            want = "output" if signal == "in" else "input"
            if causality != want:
                raise ScenarioError(f"{where(el)}: {function}:{signal} needs an {want}, but {simulator}.{variable} "
                                    f"is an {causality}")
            signals[function, signal] = (f"{simulator}.{variable}", el)
        else:
            raise ScenarioError(f"{where(el)} in <Connections>: an element delta-cosim does not know")
    for function, transform in functions.items():
        ends = [signals.get((function, s)) for s in ("in", "out")]
        if None in ends:
            missing = "in" if ends[0] is None else "out"
            raise ScenarioError(f"{file}: the LinearTransformation {function!r} has no <SignalConnection> to its "
                                f"{missing!r} signal")
        add(ends[0][0], ends[1][0], ends[1][1], transform)
    return pairs, transforms
