"""What a study tunes, made before its first trial (:func:`prepare_study`): the scenario and the plant chosen,
the ``[tune]`` table checked against the controller FMU (:mod:`.spec`), the tuned window, and the scenario
document the trials start from, its FMU files read as the bytes the tasks ship (the sweep's
:func:`~orchestrator.tools.sweep.runs.ship_files`). Every refusal is a ScenarioError naming the key, the file or
the argument, raised before anything runs.
"""
from __future__ import annotations

import copy
import hashlib
from dataclasses import dataclass
from pathlib import Path

from fmus import BUILT_IN

from ...common.errors import ScenarioError
from ...system.reading import scenario_kind
from ...system.scenario import DEFAULT_SCENARIO, SCENARIO_DIR, parse_scenario, read_toml
from .spec import OBJECTIVES, TuneSpec, gain_space
from .trial import trial_runs


def scenario_path(scenario) -> Path:
    """The TOML file a study reads: ``scenario`` (None: the paper's star), a path or a built-in scenario's name
    (``star_multibody``). An SSP archive, an OSP structure or an FMU is refused: tuned.toml could not refer
    to it."""
    if scenario is None:
        return DEFAULT_SCENARIO
    path = Path(scenario)
    if not path.suffix and len(path.parts) == 1 and not path.exists():
        named = {p.stem: p for p in sorted(SCENARIO_DIR.glob("*.toml"))}
        if str(scenario) not in named:
            raise ScenarioError(f"scenario {str(scenario)!r}: no such file, nor a built-in scenario "
                                f"({', '.join(named)})", argument="scenario")
        return named[str(scenario)]
    kind = scenario_kind(path)
    if kind != "toml":
        raise ScenarioError(f"{path}: a study tunes a TOML scenario, not an {kind.upper()} "
                            f"{'file' if kind == 'fmu' else 'system'} (tuned.toml would have to refer to it); "
                            f"write a scenario that names its FMUs", argument="scenario")
    return path


@dataclass(frozen=True)
class Problem:
    """Everything a study needs before its first trial."""

    path: Path              #: the scenario file
    scenario: object        #: the Scenario, with the plant chosen
    spec: TuneSpec
    space: tuple            #: the search's dimensions (spec.Gain)
    document: dict          #: the scenario as data, FMUs as on this machine (built-in names, absolute paths)
    shipped: dict           #: the same, FMUs named as the tasks write them
    fmus: dict              #: {file name: bytes}
    fmus_key: str           #: the FMU set's digest: a worker's host serves one set
    objective: str
    trials: int
    seed: object
    window: tuple           #: (start, stop) of the tuned runs, s

    @property
    def stop_time(self):
        """The tuned window's end (s) where it is not the scenario's, else None."""
        return None if self.window[1] == self.scenario.stop_time else self.window[1]

    def baseline_values(self) -> dict:
        """{element: value} of the scenario's own gains: trial 0."""
        return {e: v for g in self.space for e, v in zip(g.elements, g.baseline)}

    def values_of(self, params: dict) -> dict:
        """{element: value} that the study's ``params`` ({gain name: value}) set."""
        return {e: v for g in self.space for e, v in g.values(params[g.name]).items()}

    def baseline_params(self):
        """The baseline as the study's params, or None where the search cannot hold it: a shared gain whose
        elements differ in the scenario, or a value outside its gain's bounds (trial 0 is then run all the same,
        and not told to the sampler)."""
        if any(len(set(g.baseline)) > 1 or not g.low <= g.baseline[0] <= g.high for g in self.space):
            return None
        return {g.name: g.baseline[0] for g in self.space}


def local_document(path: Path, scenario) -> dict:
    """The scenario file as data with the choices made (the plant and its interface, the scheme), FMU and input
    files as absolute paths."""
    from ..sweep.runs import file_document

    doc = file_document(path)
    doc.setdefault("master", {})["scheme"] = scenario.scheme
    for spec in scenario.fmus:
        table = doc["fmus"][spec.name]
        table["fmu"] = spec.fmu if spec.fmu in BUILT_IN else str(Path(spec.fmu).resolve())
        if spec.interface:
            table["interface"] = spec.interface
    for item, spec in zip(doc.get("inputs", []), scenario.inputs):
        item["file"] = str(Path(spec.file).resolve())
    return doc


def prepare_study(scenario=None, *, plant=None, plant_interface=None, trials=50, stop_time=None,
                  objective="peak", seed=None, fmu_dir="build/fmus", scheme=None) -> Problem:
    """Check everything and build our FMUs the scenario names; see :func:`orchestrator.tune` for the
    arguments."""
    from ...fmi.files import read_fmu_file
    from ...system.load import load_scenario
    from ..prepare import built_fmus, with_choices
    from ..sweep.checks import check_fmus
    from ..sweep.runs import ship_files

    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ScenarioError(f"trials = {trials!r} must be a whole number >= 1", argument="trials")
    if objective not in OBJECTIVES:
        raise ScenarioError(f"objective {objective!r} is not one we know: {', '.join(OBJECTIVES)}",
                            argument="objective")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ScenarioError(f"seed = {seed!r} must be a whole number >= 0", argument="seed")
    path = scenario_path(scenario)
    chosen = with_choices(load_scenario(path), None, plant, plant_interface, scheme)
    window = chosen.with_times(stop_time=stop_time) if stop_time is not None else chosen
    source = str(path)
    spec = TuneSpec.parse(read_toml(path, "scenario file").get("tune", {}), source)
    instances = [s.name for s in chosen.fmus]
    if spec.controller not in instances:
        raise ScenarioError(f"{source}: [tune].controller = {spec.controller!r} is not an FMU instance of the "
                            f"scenario (it has {', '.join(instances)})")
    for key in ("reference", "measured", "torque"):
        if key not in chosen.metrics:
            raise ScenarioError(f"{source}: [metrics] {key} is needed: the objective is the tracking error between "
                                f"[metrics] reference and measured, the torque limits read [metrics] torque")
    built = built_fmus(fmu_dir, chosen)
    where = {s.name: Path(built[s.fmu]) if s.fmu in built else Path(s.fmu) for s in chosen.fmus}
    check_fmus(chosen, where)
    controller = chosen.fmu(spec.controller)
    variables = {v.name: v for v in read_fmu_file(where[spec.controller], controller.interface)[0].modelVariables}
    space = gain_space(spec, variables, controller.parameters, source)
    local = local_document(path, chosen)
    files, ship = ship_files(chosen, built, local)
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    problem = Problem(path, chosen, spec, space, local, ship, files, digest.hexdigest(), objective, trials, seed,
                      (window.start_time, window.stop_time))
    for run in trial_runs(local, spec.controller, problem.baseline_values(), spec.robustness, problem.stop_time):
        parse_scenario(copy.deepcopy(run["document"]), f"{source}: the {run['label']} run of trial 0", path.parent)
    return problem
