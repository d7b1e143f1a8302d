"""Scenario files: the co-simulation's wiring as data (TOML).

A scenario names the FMUs (in Gauss-Seidel order), their parameters,
connections and initial connections by variable name, the step and stop time,
and which signals the metrics read. ``scenarios/star.toml`` is the paper's
experiment and the default. An optional ``[tune]`` table is read by ``delta-cosim tune``
alone (:mod:`orchestrator.tools.tune.spec`); every other command accepts it and ignores it.
Errors name the file, key and value.
"""
from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

from components.stepping import whole_steps
from fmus import BUILT_IN as BUILTIN_FMUS

from .contracts import CONTRACTS
from ..common.errors import ScenarioError
from .ports import parse_ports
from .connections import check_keys, read_connections, read_pairs
from .reading import check_numbers, parse_float, shown, toml_text

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
"""The built-in scenarios: ``orchestrator/scenarios/NAME.toml``."""
DEFAULT_SCENARIO = SCENARIO_DIR / "star.toml"
SCHEMES = ("gauss_seidel", "jacobi")
"""``[master].scheme``: Gauss-Seidel in dependency order (ours, the default), or Jacobi (libcosim's: every FMU
steps on the outputs of the last communication point)."""
LOOP_TOLERANCE, LOOP_ITERATIONS = 1e-10, 50
"""What ``loop_tolerance`` and ``loop_iterations`` are when a scenario does not set them."""
NON_FINITE = ("stop", "record")
"""``[master].non_finite``: what a NaN or infinite output of an FMU does: "stop" the run there (the default for a
scenario: our FMUs refuse such inputs anyway), or "record" it as it is, as fmpy does, with one note naming the first
(the default for a lone FMU, ``run FILE.fmu``)."""


@dataclass(frozen=True)
class FmuSpec:
    name: str                    #: instance name
    fmu: str                     #: built-in name or path to an .fmu
    parameters: dict = field(default_factory=dict)
    step_size_parameter: str = ""   #: a parameter that receives the FMU's own step (s)
    contract: str = ""
    step_size: float = None      #: its own communication step, s (None: its fixed step, else the master's)
    ports: dict = field(default_factory=dict)   #: contract variable -> ports.PortSpec
    interface: str = ""          #: "co_simulation", "model_exchange" or "" (co-simulation if it has it)
    tolerance: float = None      #: relative tolerance of a model-exchange FMU's integration (None: 1e-8)
    built_in: str = ""           #: which of our FMUs the file ``fmu`` is a copy of (an archive's), or ""

    @property
    def model(self) -> str:
        """Which of our FMUs the instance runs (by name, or a copy of one, e.g. an archive's), or "" for another."""
        return self.fmu if self.fmu in BUILTIN_FMUS else self.built_in

    def step(self, master_step: float, fixed: float = None) -> float:
        """Its communication step (s): the scenario's, else ``fixed`` (the step a fixed-step FMU declares,
        None if it can vary its step), else ``master_step``."""
        if self.step_size is not None:
            return self.step_size
        return fixed if fixed is not None else master_step


@dataclass(frozen=True)
class InputSpec:
    """``[[inputs]]``: a CSV file (time in s, then input names) whose columns feed inputs of one FMU."""

    file: str                    #: path to the CSV file
    fmu: str                     #: the instance whose inputs the columns name


@dataclass(frozen=True)
class Scenario:
    fmus: tuple                  #: FmuSpec, in Gauss-Seidel order
    connections: tuple           #: (from "inst.var", to "inst.var")
    initial: tuple               #: (from, to) applied during initialisation
    start_time: float            #: s
    stop_time: float             #: s
    step_size: float             #: s
    metrics: dict
    source: str = "<built-in>"
    loop_tolerance: float = None     #: algebraic loops: largest change relative to the value (absolute below 1);
                                     #: None: not set (LOOP_TOLERANCE)
    loop_iterations: int = None      #: algebraic loops: sweeps before the run fails; None: not set (LOOP_ITERATIONS)
    inputs: tuple = ()               #: InputSpec: inputs fed from files
    scheme: str = "gauss_seidel"     #: SCHEMES
    transforms: dict = field(default_factory=dict)
    """{(from, to): (factor, offset)} of the connections that carry a linear transformation: to = factor * from
    + offset, in the units the master sees (SI through port maps)."""
    outputs: dict = field(default_factory=dict)     #: ``[outputs]``: ``format`` of the results file (csv, parquet)
    notes: tuple = ()                #: one-line notes on how the file was read, said before the run (str)
    non_finite: str = "stop"         #: NON_FINITE
    sums: dict = field(default_factory=dict)
    """{to: (from, ...)}: inputs fed by the sum of several outputs (OSP's Sum and VectorSum functions); each (from, to)
    is also in ``connections``."""
    bonds: dict = field(default_factory=dict)
    """{name: (input_a, output_a, input_b, output_b)}: OSP power bonds, "instance.variable" each; the bond's residual
    power is |input_a * output_a - input_b * output_b| (libcosim's ecco_algorithm)."""
    ecco: object = None              #: EccoSettings: OSP's ecco algorithm (adaptive steps), else None: fixed step

    @property
    def built_in(self) -> tuple:
        """The built-in FMUs this scenario uses (by model name)."""
        return tuple(dict.fromkeys(s.fmu for s in self.fmus if s.fmu in BUILTIN_FMUS))

    @property
    def steps(self) -> int:
        """Master steps from start to stop (a whole number: checked when the scenario is built); under ecco, the
        number its first step size would take (:meth:`~orchestrator.system.ecco_settings.EccoSettings.
        expected_steps`: the real one varies)."""
        if self.ecco is not None:
            return self.ecco.expected_steps(self.stop_time - self.start_time)
        return whole_steps(self.stop_time - self.start_time, self.step_size)

    def fmu(self, name: str) -> FmuSpec:
        for spec in self.fmus:
            if spec.name == name:
                return spec
        raise ScenarioError(f"{self.source}: no FMU instance named {name!r}")

    def with_parameters(self, instance: str, **values) -> "Scenario":
        """A copy with parameters of one FMU instance changed."""
        spec = self.fmu(instance)
        return self._with_spec(replace(spec, parameters={**spec.parameters, **values}))

    def with_fmu(self, instance: str, fmu: str, interface: str = None) -> "Scenario":
        """A copy with the FMU file (and interface) of one instance replaced (e.g. ``--plant``)."""
        spec = self.fmu(instance)
        same = fmu == spec.fmu       # another file is no longer the copy of ours it was
        return self._with_spec(replace(spec, fmu=fmu, interface=spec.interface if interface is None else interface,
                                       built_in=spec.built_in if same else ""))

    def _with_spec(self, new: FmuSpec) -> "Scenario":
        return replace(self, fmus=tuple(new if s.name == new.name else s for s in self.fmus))

    def with_scheme(self, scheme: str) -> "Scenario":
        """The same scenario under ``scheme`` (SCHEMES), whatever its file says; ScenarioError for another."""
        if scheme not in SCHEMES:
            raise ScenarioError(f"{self.source}: scheme {scheme!r} must be one of {list(SCHEMES)}")
        return replace(self, scheme=scheme)

    def with_times(self, stop_time=None, step_size=None) -> "Scenario":
        """A copy with another stop time or step (s)."""
        stop = self.stop_time if stop_time is None else _positive("stop_time", stop_time, self.source)
        step = self.step_size if step_size is None else _positive("step_size", step_size, self.source)
        if self.ecco is None:
            _check_whole(self.start_time, stop, step, self.source)
        elif stop <= self.start_time:     # ecco's steps vary: the run need not be a whole number of them
            raise ScenarioError(f"{self.source}: [master].stop_time = {stop!r} must be after start_time = "
                                f"{self.start_time!r}")
        return replace(self, stop_time=stop, step_size=step)


def check_times(start, stop, step, source) -> None:
    """Raise ScenarioError unless start is finite, stop after it and the run a whole number of steps (s)."""
    if isinstance(start, bool) or not isinstance(start, (int, float)) or not math.isfinite(start):
        raise ScenarioError(f"{source}: [master].start_time = {start!r} must be a finite number")
    _check_whole(float(start), _positive("stop_time", stop, source), _positive("step_size", step, source), source)


def _check_whole(start, stop, step, source):
    if stop <= start:
        raise ScenarioError(f"{source}: [master].stop_time = {stop!r} must be after start_time = {start!r}")
    if whole_steps(stop - start, step) is None:
        raise ScenarioError(f"{source}: stop_time - start_time = {stop - start!r} s is not a whole number of "
                            f"steps of step_size = {step!r} s")


def _positive(key, value, source, table="[master]"):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ScenarioError(f"{source}: {table}.{key} = {value!r} must be a number > 0")
    return float(value)


def _expand_vectors(params: dict) -> dict:
    """A list value sets the elements of a vector: ``Kp = [75, 75, 70]`` is ``Kp[1]``, ``Kp[2]``, ``Kp[3]``;
    nested lists set an array's elements row-major: ``A = [[1, 0], [0, 1]]`` is ``A[1,1]`` .. ``A[2,2]``."""
    out = {}
    for key, value in params.items():
        elements = _elements(value) if isinstance(value, list) and value else None
        if elements is None:
            out[key] = value
        else:
            out.update({f"{key}[{','.join(map(str, index))}]": v for index, v in elements})
    return out


def _elements(value, index=()):
    """[(1-based index tuple, scalar)] of a (nested, rectangular) list of scalars; None if it is not one."""
    if all(isinstance(v, list) for v in value):
        parts = [_elements(v, index + (i,)) for i, v in enumerate(value, start=1)]
        if any(p is None for p in parts) or len({len(p) for p in parts}) > 1 or not all(parts):
            return None
        return [e for p in parts for e in p]
    if all(isinstance(v, (str, int, float)) for v in value):
        return [(index + (i,), v) for i, v in enumerate(value, start=1)]
    return None


def parse_scenario(data: dict, source: str = "<built-in>", base_dir: Path | None = None) -> Scenario:
    """Validate a parsed TOML document and build a :class:`Scenario`."""
    check_keys("the top level", data, ("master", "fmus", "connections", "initial", "metrics", "inputs", "tune",
                                        "outputs"), source)
    if not isinstance(data.get("tune", {}), dict):     # read by delta-cosim tune only; every other command ignores it
        raise ScenarioError(f"{source}: [tune] must be a table, got {shown(data['tune'])}")
    master = data.get("master", {})
    check_keys("[master]", master, ("start_time", "stop_time", "step_size", "loop_tolerance", "loop_iterations",
                                      "scheme", "non_finite"), source)
    start = master.get("start_time", 0.0)
    if isinstance(start, bool) or not isinstance(start, (int, float)) or not math.isfinite(start):
        raise ScenarioError(f"{source}: [master].start_time = {start!r} must be a finite number")
    for key in ("stop_time", "step_size"):
        if key not in master:
            raise ScenarioError(f"{source}: [master].{key} (s) is required")
    stop = _positive("stop_time", master["stop_time"], source)
    step = _positive("step_size", master["step_size"], source)
    _check_whole(float(start), stop, step, source)
    fmus_raw = data.get("fmus")
    if not isinstance(fmus_raw, dict) or not fmus_raw:
        raise ScenarioError(f"{source}: [fmus] must list at least one FMU instance")
    specs = []
    for name, table in fmus_raw.items():
        check_keys(f"[fmus.{name}]", table, ("fmu", "parameters", "step_size_parameter", "contract", "step_size",
                                              "ports", "interface", "tolerance", "built_in"), source)
        fmu = table.get("fmu")
        if not isinstance(fmu, str) or not fmu:
            raise ScenarioError(f"{source}: [fmus.{name}].fmu = {fmu!r} must be a built-in name or an .fmu path")
        if fmu not in BUILTIN_FMUS:
            path = Path(fmu)
            if base_dir is not None and not path.is_absolute():
                path = base_dir / path
            if not _is_fmu_file(path, f"{source}: [fmus.{name}].fmu = {shown(fmu)}"):
                raise ScenarioError(f"{source}: [fmus.{name}].fmu = {fmu!r}: no such FMU file ({path}); "
                                    f"built-in names are {list(BUILTIN_FMUS)}")
            fmu = str(path)
        params = table.get("parameters", {})
        if not isinstance(params, dict):
            raise ScenarioError(f"{source}: [fmus.{name}.parameters] must be a table")
        params = _expand_vectors(params)
        for key, value in params.items():
            if not isinstance(value, (str, int, float, bool)):
                raise ScenarioError(f"{source}: [fmus.{name}.parameters].{key} = {value!r} must be a number, "
                                    f"string or boolean")
        contract = table.get("contract", "")
        if not isinstance(contract, str) or contract and contract not in CONTRACTS:
            raise ScenarioError(f"{source}: [fmus.{name}].contract = {contract!r}; known: {sorted(CONTRACTS)}")
        ssp = table.get("step_size_parameter", "")
        if not isinstance(ssp, str):
            raise ScenarioError(f"{source}: [fmus.{name}].step_size_parameter = {ssp!r} must be a string")
        own_step = table.get("step_size")
        if own_step is not None:
            own_step = _positive("step_size", own_step, source, f"[fmus.{name}]")
        ports = parse_ports(table.get("ports", {}), contract, f"{source}: [fmus.{name}.ports]") \
            if "ports" in table else {}
        interface = table.get("interface", "")
        if interface not in ("", "co_simulation", "model_exchange"):
            raise ScenarioError(f"{source}: [fmus.{name}].interface = {interface!r} must be 'co_simulation' or "
                                f"'model_exchange'")
        tolerance = table.get("tolerance")
        if tolerance is not None:
            tolerance = _positive("tolerance", tolerance, source, f"[fmus.{name}]")
        built_in = table.get("built_in", "")
        if built_in and (built_in not in BUILTIN_FMUS or fmu in BUILTIN_FMUS):
            raise ScenarioError(f"{source}: [fmus.{name}].built_in = {built_in!r} names which of our FMUs "
                                f"({', '.join(BUILTIN_FMUS)}) the file given by fmu is a copy of")
        specs.append(FmuSpec(name, fmu, dict(params), ssp, contract, own_step, ports, interface, tolerance,
                             built_in))
    connections, transforms, sums = read_connections(data.get("connections", []), source)
    initial = read_pairs(data.get("initial", []), "initial", source)
    names = {s.name for s in specs}
    for key, pairs in (("connections", connections), ("initial", initial)):
        for a, b in pairs:
            for end in (a, b):
                if end.split(".", 1)[0] not in names:
                    raise ScenarioError(f"{source}: [[{key}]] refers to {end!r}, but no FMU instance "
                                        f"{end.split('.', 1)[0]!r} is declared in [fmus]")
    metrics = data.get("metrics", {})
    check_keys("[metrics]", metrics, ("reference", "measured", "torque", "reference_acceleration",
                                       "reference_position", "position", "plan_duration", "time_scale"), source)
    tolerance = master.get("loop_tolerance")
    if tolerance is not None:
        tolerance = _positive("loop_tolerance", tolerance, source)
    iterations = master.get("loop_iterations")
    if iterations is not None and (isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1):
        raise ScenarioError(f"{source}: [master].loop_iterations = {iterations!r} must be a whole number >= 1")
    scheme = master.get("scheme", "gauss_seidel")
    if scheme not in SCHEMES:
        raise ScenarioError(f"{source}: [master].scheme = {scheme!r} must be one of {list(SCHEMES)}")
    non_finite = master.get("non_finite", "stop")
    if non_finite not in NON_FINITE:
        raise ScenarioError(f"{source}: [master].non_finite = {shown(non_finite)} must be one of {list(NON_FINITE)}")
    inputs = _inputs(data.get("inputs", []), names, source, base_dir)
    return Scenario(tuple(specs), connections, initial, float(start), stop, step, copy.deepcopy(metrics), source,
                    tolerance, iterations, inputs, scheme, transforms, _outputs(data.get("outputs", {}), source),
                    non_finite=non_finite, sums=sums)


OUTPUT_FORMATS = ("csv", "parquet")
"""``[outputs] format``: the results file a run writes, results.csv or results.parquet."""


def _outputs(raw, source) -> dict:
    """The ``[outputs]`` table: ``format`` ("csv", the default, or "parquet")."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"{source}: [outputs] must be a table, got {shown(raw)}")
    check_keys("[outputs]", raw, ("format",), source)
    fmt = raw.get("format", "csv")
    if fmt not in OUTPUT_FORMATS:
        raise ScenarioError(f"{source}: [outputs].format = {shown(fmt)} must be one of {list(OUTPUT_FORMATS)}")
    return dict(raw)


def _inputs(raw, names, source, base_dir) -> tuple:
    """The ``[[inputs]]`` tables: each a ``file`` (relative to the scenario) and the ``fmu`` it feeds."""
    if not isinstance(raw, list):
        raise ScenarioError(f"{source}: [[inputs]] must be an array of tables")
    out = []
    for i, item in enumerate(raw):
        where = f"{source}: [[inputs]] #{i + 1}"
        check_keys(f"[[inputs]] #{i + 1}", item, ("file", "fmu"), source)
        file, fmu = item.get("file"), item.get("fmu")
        if not isinstance(file, str) or not file:
            raise ScenarioError(f"{where}: file = {file!r} must be the path of a CSV file")
        if fmu not in names:
            raise ScenarioError(f"{where}: fmu = {fmu!r} must be an FMU instance declared in [fmus] "
                                f"({', '.join(sorted(names))})")
        path = Path(file)
        if base_dir is not None and not path.is_absolute():
            path = base_dir / path
        if not path.is_file():
            raise ScenarioError(f"{where}: file = {file!r}: no such file ({path})")
        out.append(InputSpec(str(path), fmu))
    return tuple(out)


def _is_fmu_file(path: Path, key: str) -> bool:
    """Whether ``path`` is a file; a path the file system refuses (too long) is a ScenarioError naming ``key``
    (the file, the key and its value)."""
    try:
        return path.is_file()
    except OSError as exc:
        raise ScenarioError(f"{key}: {exc.strerror or exc}: not a path this file system can open") from None


def read_toml(path, what: str) -> dict:
    """A TOML file as data. Raises ScenarioError "<what> not found: <path>" when there is no such file, and
    "<path>: not valid TOML: ..." when it does not parse."""
    path = Path(path)
    text = toml_text(path, what)     # not found, a folder, binary, not UTF-8: ScenarioError naming it
    try:
        doc = tomllib.loads(text, parse_float=parse_float)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{path}: not valid TOML: arrays or tables nested too deep") from None
    check_numbers(doc, str(path))
    return doc

