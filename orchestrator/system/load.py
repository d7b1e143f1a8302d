"""Loading a scenario by its kind (:func:`load_scenario`): a TOML file, an SSP archive, an OSP system
structure or one FMU alone. The readers build :class:`~orchestrator.system.scenario.Scenario`s; this module
only picks the reader, so that none of them depends on another."""
from __future__ import annotations

from pathlib import Path

from .reading import scenario_kind
from .scenario import DEFAULT_SCENARIO, Scenario, parse_scenario, read_toml


def load_scenario(path=None, stop_time=None) -> Scenario:
    """The scenario at ``path`` (default: the paper's star), read by its kind (:func:`scenario_kind`): a TOML
    file, an SSP archive (:func:`orchestrator.system.ssp_read.read_ssp`), an OSP system structure
    (:func:`orchestrator.system.osp.read_osp`) or one FMU run alone on its DefaultExperiment
    (:func:`orchestrator.system.one_fmu.fmu_scenario`). ``stop_time`` (s), if given, replaces the file's."""
    path = Path(path) if path is not None else DEFAULT_SCENARIO
    kind = scenario_kind(path)
    if kind == "ssp":
        from .ssp_read import read_ssp
        return read_ssp(path, stop_time)
    if kind == "osp":
        from .osp import read_osp
        return read_osp(path, stop_time)
    if kind == "fmu":
        from .one_fmu import fmu_scenario
        return fmu_scenario(path, stop_time=stop_time)
    scenario = parse_scenario(read_toml(path, "scenario file"), str(path), path.parent)
    return scenario if stop_time is None else scenario.with_times(stop_time=stop_time)
