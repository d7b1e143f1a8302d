"""OSP system structures in: ``delta-cosim run DIR/OspSystemStructure.xml`` (or ``DIR``, or any file whose root is
``<OspSystemStructure>``), :func:`read_osp`.

The file is read as libcosim's ``from_osp_config_file`` reads it (namespace :data:`OSP_NS`,
libcosim's ``osp_config_parser.cpp``):

* ``<Simulators>``: each ``<Simulator name source stepSize>`` is an FMU instance; ``source`` is a
  path relative to the file's folder, or a ``file:///`` URI; ``stepSize`` its own step (without
  it: the base step, or the step a fixed-step FMU declares); ``<InitialValues>`` set its
  variables (``<Real|Integer|Boolean|String value>``, a Boolean ``true``/``false`` or ``1``/``0``) before it
  leaves initialisation; its variable groups come from its ``<model>_OspModelDescription.xml``
  (:mod:`orchestrator.system.osp_groups`);
* ``<Connections>``: a ``<VariableConnection>`` joins two variables, output to input whichever
  comes first (libcosim looks at the causality of the first); a ``<VariableGroupConnection>`` joins two
  groups element by element; ``<SignalConnection>`` and ``<SignalGroupConnection>`` wire the functions of
  ``<Functions>`` (LinearTransformation, Sum, VectorSum: :mod:`orchestrator.system.osp_functions`);
* **power bonds**: ``powerBond="NAME"`` on exactly two ``<VariableConnection>``s, each ``<Variable>`` saying its
  role with ``causality="input|output"`` (read from the structure, not the FMU, as libcosim does): the first
  connection's input and the second's output are one side (a), the second's input and the first's output the
  other (b) (``Scenario.bonds``);
* ``<StartTime>`` (default 0), ``<EndTime>`` (the stop time; a ``stop_time`` given replaces it, and is
  needed without it), ``<BaseStepSize>`` (else the smallest ``stepSize``, else libcosim's
  default of 0.1 s), ``<Algorithm>`` ``fixedStep`` or ``ecco`` in any letter case, with ``<EccoConfiguration>``
  (:mod:`orchestrator.system.ecco_settings`) for ecco, which needs a power bond.

An OSP structure runs with ``scheme = "jacobi"``, as libcosim's algorithms do.
Refused, naming the file, the element and its line (:class:`~orchestrator.common.errors.ScenarioError`,
exit 2): a bond that is not a pair, a power bond on a group connection (libcosim cannot run one either),
groups of mismatched size, a function signal left unconnected, a ``VectorLinearTransformation``, a source that
is not a local file, an element it does not know.
"""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from urllib.parse import unquote, urlparse

from ..common.errors import ScenarioError
from .ecco_settings import read_ecco
from .osp_functions import Signals, read_functions
from .osp_groups import find_group, model_groups, paired_variables
from .osp_xml import elements, number, tag
from .scenario import FmuSpec, Scenario, check_times

OSP_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
STRUCTURE = "OspSystemStructure.xml"
DEFAULT_BASE_STEP = 0.1
"""libcosim's base step when the file gives none (osp_config_parser.cpp: SimulationInformation.stepSize)."""
_TOP = ("StartTime", "EndTime", "BaseStepSize", "Algorithm", "Simulators", "Functions", "Connections",
        "EccoConfiguration")
_TYPES = ("Real", "Integer", "Boolean", "String")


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
        return f"{file} line {el.sourceline}: <{tag(el)}>"

    if root.tag != f"{{{OSP_NS}}}OspSystemStructure":
        raise ScenarioError(f"{file}: the root element is {root.tag}, not <OspSystemStructure> in the namespace "
                            f"{OSP_NS}")
    top = {}
    for el in elements(root):
        name = tag(el)
        if name not in _TOP or not el.tag.startswith(f"{{{OSP_NS}}}"):
            raise ScenarioError(f"{where(el)}: an element delta-cosim does not know (an OSP system structure has "
                                f"{', '.join(_TOP)})")
        top[name] = el
    algorithm = (top["Algorithm"].text or "").strip() if "Algorithm" in top else "fixedStep"
    if algorithm.lower() not in ("fixedstep", "ecco"):
        raise ScenarioError(f"{where(top['Algorithm'])} {algorithm!r}: an algorithm delta-cosim does not know "
                            f"(libcosim's are fixedStep and ecco)")
    ecco, notes = None, ()
    if algorithm.lower() == "ecco":
        if "EccoConfiguration" not in top:
            raise ScenarioError(f"{where(top['Algorithm'])} ecco: the ecco algorithm needs its <EccoConfiguration>")
        ecco = read_ecco(top["EccoConfiguration"], where)
    elif "EccoConfiguration" in top:
        notes = (f"{where(top['EccoConfiguration'])}: ignored, the algorithm is {algorithm}",)
    if "Simulators" not in top:
        raise ScenarioError(f"{file}: no <Simulators>")
    specs, fmus, groups = _simulators(top["Simulators"], file, where)
    functions = read_functions(top.get("Functions"), where)
    pairs, transforms, sums, bonds = _connections(top.get("Connections"), fmus, groups, functions, where, file)
    if ecco is not None and not bonds:
        raise ScenarioError(f"{where(top['Algorithm'])} ecco: the ecco algorithm needs a power bond (powerBond on "
                            f"two <VariableConnection>s); this structure has none")
    start = _seconds(top, "StartTime", 0.0, where)
    stop = stop_time if stop_time is not None else _seconds(top, "EndTime", None, where)
    if stop is None:
        raise ScenarioError(f"{file}: no <EndTime>: give the stop time", argument="stop_time")
    step = _seconds(top, "BaseStepSize", None, where, positive=True)
    if step is None:
        own = [s.step_size for s in specs if s.step_size is not None]
        step = min(own) if own else DEFAULT_BASE_STEP
    if ecco is not None:        # every simulator steps with ecco's step; the base step only lays out the grid check
        specs, step = [replace(s, step_size=None) for s in specs], ecco.step_size
        check_times(start, float(stop), (float(stop) - start), str(file))
    else:
        check_times(start, float(stop), step, str(file))
        specs, rounded = _decimated(specs, step, file)
        notes += rounded
    return Scenario(tuple(specs), tuple(pairs), (), start, float(stop), step, {}, str(file), None, None, (),
                    "jacobi", transforms, notes=notes, sums=sums, bonds=bonds, ecco=ecco)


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
                         f"BaseStepSize {base!r} s; it steps every {factor} base step(s), {rounded!r} s, "
                         f"as libcosim does")
            spec = replace(spec, step_size=rounded)
        out.append(spec)
    return out, tuple(notes)


def _seconds(top: dict, name: str, default, where, positive: bool = False):
    el = top.get(name)
    if el is None:
        return default
    value = number((el.text or "").strip(), where(el), positive)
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
    """([FmuSpec], {name: model description}, {name: its variable groups}) of ``<Simulators>``."""
    from ..common.errors import FmuFileError
    from ..fmi.files import read_fmu_file

    specs, fmus, groups = [], {}, {}
    for el in elements(simulators):
        if tag(el) != "Simulator":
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
        step = None if el.get("stepSize") is None else number(el.get("stepSize"), f"{where(el)} stepSize",
                                                               positive=True)
        values = {}
        for child in elements(el):
            if tag(child) != "InitialValues":
                raise ScenarioError(f"{where(child)} in <Simulator name={name!r}>: an element delta-cosim does "
                                    f"not know")
            for iv in elements(child):
                variable = iv.get("variable")
                typed = elements(iv)
                if tag(iv) != "InitialValue" or len(typed) != 1 or tag(typed[0]) not in _TYPES:
                    raise ScenarioError(f"{where(iv)}: an initial value is <InitialValue variable=...> holding one "
                                        f"of <{'>, <'.join(_TYPES)}>")
                if variable not in variables:
                    raise ScenarioError(f"{where(iv)} variable = {variable!r}: FMU {path.name} of simulator "
                                        f"{name!r} has no such variable")
                values[variable] = _value(tag(typed[0]), typed[0].get("value"), where(typed[0]))
        fmus[name] = md
        groups[name] = model_groups(path, md.modelName, file)[0]
        specs.append(FmuSpec(name, str(path), values, step_size=step, interface="co_simulation"))
    if not specs:
        raise ScenarioError(f"{where(simulators)}: no <Simulator>")
    return specs, fmus, groups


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


def _endpoint(el, fmus: dict, where) -> tuple:
    simulator, name = el.get("simulator"), el.get("name")
    md = fmus.get(simulator)
    if md is None:
        raise ScenarioError(f"{where(el)} simulator = {simulator!r} is no simulator of <Simulators>")
    var = next((v for v in md.modelVariables if v.name == name), None)
    if var is None:
        raise ScenarioError(f"{where(el)} simulator {simulator!r} has no variable {name!r}")
    return simulator, name, var.causality


def _directed(a: tuple, b: tuple, where: str) -> tuple:
    """(output end, input end) of two (simulator, variable, causality): the first's causality decides, as in
    libcosim; an output to an input, or ScenarioError."""
    if a[2] not in ("output", "calculatedParameter"):
        a, b = b, a
    if a[2] != "output" or b[2] != "input":
        raise ScenarioError(f"{where} joins {a[0]}.{a[1]} ({a[2]}) and {b[0]}.{b[1]} ({b[2]}): the master "
                            f"connects an output to an input")
    return f"{a[0]}.{a[1]}", f"{b[0]}.{b[1]}"


def _two(el, kind: str, where) -> list:
    ends = [c for c in elements(el) if tag(c) == kind]
    if len(ends) != 2 or len(elements(el)) != 2:
        raise ScenarioError(f"{where(el)} must hold two <{kind} simulator=... name=...>")
    return ends


def _bond_roles(ends, points, where) -> dict:
    """{"input": "sim.var", "output": "sim.var"} of a power-bond connection, from its Variables' causality, which
    must be the FMU's (``points``: (simulator, variable, causality) of each end)."""
    roles = {}
    for end, (simulator, variable, causality) in zip(ends, points):
        role = end.get("causality")
        if role not in ("input", "output") or role in roles:
            raise ScenarioError(f"{where(end)} causality = {role!r}: each <Variable> of a power bond says its role, "
                                f"one input and one output (libcosim reads it from the structure)")
        if role != ("output" if causality == "calculatedParameter" else causality):
            raise ScenarioError(f"{where(end)} causality = {role!r}, but {simulator}.{variable} is an {causality} "
                                f"of its FMU: the bond's power would be computed from the wrong ends")
        roles[role] = f"{simulator}.{variable}"
    return roles


def _connections(connections, fmus: dict, groups: dict, functions: dict, where, file: Path) -> tuple:
    """([(from, to)], {(from, to): (factor, offset)}, {to: (from, ...)}, {bond: (input_a, output_a, input_b,
    output_b)}) of ``<Connections>`` (the module docstring)."""
    pairs, fed, signals, bonded = [], {}, Signals(functions), {}
    if connections is None:
        return pairs, {}, {}, {}

    def add(a, b, el):
        if b in fed:
            raise ScenarioError(f"{where(el)}: {b} is fed twice (also from {fed[b]})")
        fed[b] = a
        pairs.append((a, b))

    def group(el):
        simulator = el.get("simulator")
        if simulator not in groups:
            raise ScenarioError(f"{where(el)} simulator = {simulator!r} is no simulator of <Simulators>")
        return simulator, find_group(groups[simulator], el.get("name"), f"{where(el)} of simulator {simulator!r}")

    for el in elements(connections):
        name = tag(el)
        if name == "VariableConnection":
            ends = _two(el, "Variable", where)
            points = [_endpoint(e, fmus, where) for e in ends]
            add(*_directed(*points, where(el)), el)
            if el.get("powerBond"):
                bonded.setdefault(el.get("powerBond"), []).append(_bond_roles(ends, points, where))
        elif name == "VariableGroupConnection":
            if el.get("powerBond"):
                raise ScenarioError(f"{where(el)} powerBond = {el.get('powerBond')!r}: a power bond on a group "
                                    f"connection has no causality to say its roles (libcosim fails on one too); "
                                    f"put it on two <VariableConnection>s")
            (sa, ga), (sb, gb) = (group(e) for e in _two(el, "VariableGroup", where))
            for x, y in paired_variables(ga, gb, where(el)):
                ends = [(sa, x, _endpoint_causality(fmus, sa, x, el, where)),
                        (sb, y, _endpoint_causality(fmus, sb, y, el, where))]
                add(*_directed(*ends, where(el)), el)
        elif name in ("SignalConnection", "SignalGroupConnection"):
            _signal_connection(el, name, signals, fmus, group, where)
        else:
            raise ScenarioError(f"{where(el)} in <Connections>: an element delta-cosim does not know")
    made, transforms, sums = signals.wiring(file)
    for a, b in made:
        if b in fed:
            raise ScenarioError(f"{file}: {b} is fed twice (from {fed[b]} and, through a function, from {a})")
    pairs += made
    return pairs, transforms, sums, _bonds(bonded, file)


def _endpoint_causality(fmus, simulator, variable, el, where) -> str:
    var = next((v for v in fmus[simulator].modelVariables if v.name == variable), None)
    if var is None:
        raise ScenarioError(f"{where(el)}: the group's variable {variable!r} is no variable of simulator {simulator!r}")
    return var.causality


def _signal_connection(el, name, signals, fmus, group, where) -> None:
    """One ``<SignalConnection>`` (a variable and a signal) or ``<SignalGroupConnection>`` (a variable group and a
    signal group, element by element) into ``signals``."""
    single = name == "SignalConnection"
    parts = {tag(c): c for c in elements(el)}
    want = {"Variable", "Signal"} if single else {"VariableGroup", "SignalGroup"}
    if set(parts) != want or len(elements(el)) != 2:
        raise ScenarioError(f"{where(el)} must hold one <{'> and one <'.join(sorted(want))}>")
    sig = parts["Signal" if single else "SignalGroup"]
    function = sig.get("function")
    if single:
        simulator, variable, causality = _endpoint(parts["Variable"], fmus, where)
        signals.connect(function, sig.get("name"), f"{simulator}.{variable}", causality, where(el))
        return
    names = signals.group(function, sig.get("name"), where(el))
    simulator, g = group(parts["VariableGroup"])
    if len(g.variables) < len(names):
        raise ScenarioError(f"{where(el)}: group {g.name!r} of simulator {simulator!r} holds {len(g.variables)} "
                            f"variables, {function}:{sig.get('name')} needs {len(names)}")
    for signal, variable in zip(names, g.variables):
        signals.connect(function, signal, f"{simulator}.{variable}",
                        _endpoint_causality(fmus, simulator, variable, el, where), where(el))


def _bonds(bonded: dict, file: Path) -> dict:
    """{bond: (input_a, output_a, input_b, output_b)}: the first connection's input and the second's output are
    side a, the second's input and the first's output side b (libcosim's osp_config_parser)."""
    out = {}
    for name, roles in bonded.items():
        if len(roles) != 2:
            raise ScenarioError(f"{file}: power bond {name!r} is on {len(roles)} connection(s); a bond is a pair of "
                                f"connections")
        first, second = roles
        out[name] = (first["input"], second["output"], second["input"], first["output"])
    return out
