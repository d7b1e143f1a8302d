"""The runs of a sweep, made before the first one starts (:func:`prepare`): our FMUs built, the spec checked
against the scenario and its FMUs, each run's scenario document (:func:`run_document`) parsed as a
scenario, and the FMU files read as the bytes the tasks ship."""
from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

from fmus import BUILT_IN

from ...system.load import load_scenario
from ...system.scenario import parse_scenario, read_toml
from .checks import check, check_fmus
from .spec import Run, SweepSpec, expand


def file_document(scenario_path: Path) -> dict:
    """The scenario file as data (already checked by load_scenario), FMU paths made absolute."""
    doc = read_toml(scenario_path, "scenario file")
    for table in doc.get("fmus", {}).values():
        fmu = table.get("fmu")
        if fmu not in BUILT_IN and not Path(fmu).is_absolute():
            table["fmu"] = str((Path(scenario_path).parent / fmu).resolve())
    return doc


def ship_files(scenario, built: dict, local: dict) -> tuple:
    """What the tasks of ``scenario`` get instead of this machine's files: ({file name: bytes} of every FMU
    file, the scenario document ``local`` with each FMU named by its file name there). ``built``: {name: path}
    of our FMUs; our FMUs travel as ``<name>.fmu``, the others as ``file<n>_<their name>``."""
    files, shipped_name = {}, {}
    for spec in scenario.fmus:
        if spec.fmu in BUILT_IN:
            files[f"{spec.fmu}.fmu"] = Path(built[spec.fmu]).read_bytes()
        elif spec.fmu not in shipped_name:
            shipped_name[spec.fmu] = f"file{len(shipped_name) + 1}_{Path(spec.fmu).name}"
            files[shipped_name[spec.fmu]] = Path(spec.fmu).read_bytes()
    document = copy.deepcopy(local)
    for name, table in document["fmus"].items():
        path = scenario.fmu(name).fmu
        if path in shipped_name:
            table["fmu"] = shipped_name[path]
    return files, document


def run_document(base: dict, run: Run, stop_time=None) -> dict:
    """The scenario document of one run: ``base`` with the run's values under [fmus.<instance>.parameters]."""
    doc = copy.deepcopy(base)
    for name, value in run.values.items():
        instance, parameter = name.split(".", 1)
        doc["fmus"][instance].setdefault("parameters", {})[parameter] = value
    if stop_time is not None:
        doc.setdefault("master", {})["stop_time"] = float(stop_time)
    return doc


@dataclass(frozen=True)
class Prepared:
    """Everything a sweep needs before it starts: its runs, their scenario documents and the FMU files' bytes."""
    spec: SweepSpec
    runs: list
    documents: list        #: per run, FMUs named as on this machine (built-in names, absolute paths)
    shipped: list          #: per run, FMUs named as the task writes them
    fmus: dict             #: {file name: bytes}
    base: dict             #: {name: the value a run that does not sweep it uses}
    kinds: dict            #: {name: its FMI type}


def prepare(spec: SweepSpec, fmu_dir) -> Prepared:
    """Build our FMUs, check the spec against the scenario and the FMUs, and make every run's scenario
    (each one parsed as a scenario, so a bad one stops the sweep before any run)."""
    from ...system.documents import scenario_document
    from ...system.reading import scenario_kind
    from ..prepare import built_fmus

    scenario = load_scenario(spec.scenario)    # a TOML file, an SSP archive or an OSP system structure
    built = built_fmus(fmu_dir, scenario)
    where = {s.name: Path(built[s.fmu]) if s.fmu in built else Path(s.fmu) for s in scenario.fmus}
    check_fmus(scenario, where)
    base, kinds = check(spec, scenario, where)
    local = file_document(spec.scenario) if scenario_kind(spec.scenario) == "toml" else scenario_document(scenario)
    files, shipped_base = ship_files(scenario, built, local)
    runs = [Run(r.index, r.sample, {n: float(v) if kinds[n] == "Real" else v for n, v in r.values.items()})
            for r in expand(spec)]   # a Real given as 1 is 1.0
    documents, shipped = [], []
    for run in runs:
        doc = run_document(local, run, spec.stop_time)
        parse_scenario(doc, f"{spec.source}: run {run.index} ({_describe(run)})",
                       Path(spec.scenario).parent)
        documents.append(doc)
        shipped.append(run_document(shipped_base, run, spec.stop_time))
    return Prepared(spec, runs, documents, shipped, files, base, kinds)


def _describe(run: Run) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in run.values.items())
