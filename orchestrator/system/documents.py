"""A scenario as the TOML document :func:`orchestrator.system.scenario.parse_scenario` reads back (:func:`scenario_document`).

What a sweep runs when its ``scenario =`` is an SSP archive or an OSP system structure: every
run's scenario is a TOML document (orchestrator.tools.sweep). FMU files are absolute paths (an
archive's are its cached copies, with ``built_in`` naming which of our FMUs each one is), vectors
stay as their element names (``"Kp[1]" = 75.0``), each connection's transformation is its
``factor`` and ``offset``.
"""
from __future__ import annotations

import copy

from .scenario import Scenario, ScenarioError


def osp_only(scenario: Scenario) -> str:
    """What of ``scenario`` only an OSP structure holds ("the ecco algorithm", "power bond 'b'"), or ""."""
    if scenario.ecco is not None:
        return "the ecco algorithm"
    return f"power bond {next(iter(scenario.bonds))!r}" if scenario.bonds else ""


def scenario_document(scenario: Scenario) -> dict:
    """``scenario`` as TOML data: parse_scenario(scenario_document(s)) runs as ``s`` does. An OSP structure's
    power bonds and ecco algorithm have no TOML form: ScenarioError names them."""
    what = osp_only(scenario)
    if what:
        raise ScenarioError(f"{scenario.source}: {what} has no TOML form (TOML scenarios have no power bonds "
                            f"and run at a fixed step): run the OSP structure itself")
    master = {"start_time": scenario.start_time, "stop_time": scenario.stop_time, "step_size": scenario.step_size,
              "scheme": scenario.scheme}
    if scenario.non_finite != "stop":
        master["non_finite"] = scenario.non_finite
    if scenario.loop_tolerance is not None:
        master["loop_tolerance"] = scenario.loop_tolerance
    if scenario.loop_iterations is not None:
        master["loop_iterations"] = scenario.loop_iterations
    fmus = {}
    for spec in scenario.fmus:
        table = {"fmu": spec.fmu}
        for key in ("built_in", "contract", "step_size_parameter", "interface"):
            if getattr(spec, key):
                table[key] = getattr(spec, key)
        for key in ("step_size", "tolerance"):
            if getattr(spec, key) is not None:
                table[key] = getattr(spec, key)
        if spec.parameters:
            table["parameters"] = dict(spec.parameters)
        if spec.ports:
            table["ports"] = {}
            for name, port in spec.ports.items():
                entry = {"names": list(port.names)}
                if port.scale is not None:
                    entry["scale"] = port.scale
                if port.offset is not None:
                    entry["offset"] = list(port.offset)
                table["ports"][name] = entry
        fmus[spec.name] = table
    doc = {"master": master, "fmus": fmus}
    connections = []
    for a, b in scenario.connections:
        if b in scenario.sums:              # one connection for the sum, at its first term
            if a == scenario.sums[b][0]:
                connections.append({"from": list(scenario.sums[b]), "to": b})
            continue
        item = {"from": a, "to": b}
        if (a, b) in scenario.transforms:
            item["factor"], item["offset"] = scenario.transforms[a, b]
        connections.append(item)
    if connections:
        doc["connections"] = connections
    if scenario.initial:
        doc["initial"] = [{"from": a, "to": b} for a, b in scenario.initial]
    if scenario.inputs:
        doc["inputs"] = [{"file": i.file, "fmu": i.fmu} for i in scenario.inputs]
    if scenario.metrics:
        doc["metrics"] = copy.deepcopy(scenario.metrics)
    if scenario.outputs:
        doc["outputs"] = dict(scenario.outputs)
    return doc
