"""Scenario files: the co-simulation's wiring as data (TOML).

A scenario names the FMUs (in Gauss-Seidel order), their parameters,
connections and initial connections by variable name, the step and stop time,
and which signals the metrics read. ``scenarios/star.toml`` is the paper's
experiment and the default. Errors name the file, key and value.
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
from .errors import ScenarioError
from .ports import parse_ports
from .reading import check_numbers, parse_float, refuse_unread, scenario_kind, shown, toml_text

DEFAULT_SCENARIO = Path(__file__).resolve().parent / "scenarios" / "star.toml"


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

    def step(self, master_step: float, fixed: float = None) -> float:
        """Its communication step (s): the scenario's, else ``fixed`` (the step a fixed-step FMU declares,
        None if it can vary its step), else ``master_step``."""
        if self.step_size is not None:
            return self.step_size
        return fixed if fixed is not None else master_step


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

    @property
    def built_in(self) -> tuple:
        """The built-in FMUs this scenario uses (by model name)."""
        return tuple(dict.fromkeys(s.fmu for s in self.fmus if s.fmu in BUILTIN_FMUS))

    @property
    def steps(self) -> int:
        """Master steps from start to stop (a whole number: checked when the scenario is built)."""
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
        return self._with_spec(replace(spec, fmu=fmu, interface=spec.interface if interface is None else interface))

    def _with_spec(self, new: FmuSpec) -> "Scenario":
        return replace(self, fmus=tuple(new if s.name == new.name else s for s in self.fmus))

    def with_times(self, stop_time=None, step_size=None) -> "Scenario":
        """A copy with another stop time or step (s)."""
        stop = self.stop_time if stop_time is None else _positive("stop_time", stop_time, self.source)
        step = self.step_size if step_size is None else _positive("step_size", step_size, self.source)
        _check_whole(self.start_time, stop, step, self.source)
        return replace(self, stop_time=stop, step_size=step)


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
    """A list value sets the elements of a vector: ``Kp = [75, 75, 70]`` is ``Kp[1]``, ``Kp[2]``, ``Kp[3]``."""
    out = {}
    for key, value in params.items():
        if isinstance(value, list) and value and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                      for v in value):
            out.update({f"{key}[{i}]": v for i, v in enumerate(value, start=1)})
        else:
            out[key] = value
    return out


def _check_keys(where, table, allowed, source):
    if not isinstance(table, dict):
        raise ScenarioError(f"{source}: {where} must be a table, got {table!r}")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ScenarioError(f"{source}: unknown key(s) {unknown} in {where}; allowed: {sorted(allowed)}")


def _pairs(raw, key, source):
    if not isinstance(raw, list):
        raise ScenarioError(f"{source}: [[{key}]] must be an array of tables")
    out = []
    for i, item in enumerate(raw):
        _check_keys(f"[[{key}]] #{i + 1}", item, ("from", "to"), source)
        for end in ("from", "to"):
            value = item.get(end)
            if not isinstance(value, str) or "." not in value:
                raise ScenarioError(f"{source}: [[{key}]] #{i + 1}: '{end}' = {value!r} must be 'instance.variable'")
        out.append((item["from"], item["to"]))
    return tuple(out)


def parse_scenario(data: dict, source: str = "<built-in>", base_dir: Path | None = None) -> Scenario:
    """Validate a parsed TOML document and build a :class:`Scenario`."""
    _check_keys("the top level", data, ("master", "fmus", "connections", "initial", "metrics"), source)
    master = data.get("master", {})
    _check_keys("[master]", master, ("start_time", "stop_time", "step_size"), source)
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
        _check_keys(f"[fmus.{name}]", table, ("fmu", "parameters", "step_size_parameter", "contract", "step_size",
                                              "ports", "interface", "tolerance"), source)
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
        specs.append(FmuSpec(name, fmu, dict(params), ssp, contract, own_step, ports, interface, tolerance))
    connections = _pairs(data.get("connections", []), "connections", source)
    initial = _pairs(data.get("initial", []), "initial", source)
    names = {s.name for s in specs}
    for key, pairs in (("connections", connections), ("initial", initial)):
        for a, b in pairs:
            for end in (a, b):
                if end.split(".", 1)[0] not in names:
                    raise ScenarioError(f"{source}: [[{key}]] refers to {end!r}, but no FMU instance "
                                        f"{end.split('.', 1)[0]!r} is declared in [fmus]")
    metrics = data.get("metrics", {})
    _check_keys("[metrics]", metrics, ("reference", "measured", "torque", "reference_acceleration",
                                       "reference_position", "position", "plan_duration", "time_scale"), source)
    return Scenario(tuple(specs), connections, initial, float(start), stop, step, copy.deepcopy(metrics), source)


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


def load_scenario(path=None) -> Scenario:
    """Read a scenario TOML file (default: the paper's star)."""
    path = Path(path) if path is not None else DEFAULT_SCENARIO
    refuse_unread(path, scenario_kind(path))     # .fmu, .ssp, OSP structures: not read (yet)
    return parse_scenario(read_toml(path, "scenario file"), str(path), path.parent)
