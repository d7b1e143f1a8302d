"""The one place that chooses an FMU's wrapper: :func:`open_fmu`, over the six siblings.

FMI 2.0 co-simulation (:class:`~orchestrator.fmi.fmi2_cs.Fmi2CoSimulation`), FMI 2.0 model exchange
integrated by the master (:class:`~orchestrator.fmi.fmi2_me.Fmi2ModelExchange`), FMI 3.0 co-simulation
(:class:`~orchestrator.fmi.fmi3_cs.Fmi3CoSimulation`) or model exchange
(:class:`~orchestrator.fmi.fmi3_me.Fmi3ModelExchange`), FMI 1.0 co-simulation
(:class:`~orchestrator.fmi.fmi1_cs.Fmi1CoSimulation`) or model exchange
(:class:`~orchestrator.fmi.fmi1_me.Fmi1ModelExchange`). The FMI 1.0, 3.0 and model exchange ones (with
fmpy's FMI 3.0 and SUNDIALS modules) are imported when an FMU needs them.
"""
from __future__ import annotations

from .files import INTERFACES, read_fmu_file
from .fmi2_cs import Fmi2CoSimulation


def open_fmu(path, instance_name: str, interface: str = "", logging_on: bool = True):
    """The right wrapper for the FMU at ``path``, not yet instantiated. ``interface``: "co_simulation",
    "model_exchange" or "" (co-simulation if the FMU has it, else model exchange), as in
    :func:`~orchestrator.fmi.files.read_fmu_file`."""
    if interface and interface not in INTERFACES:
        raise ValueError(f"interface = {interface!r} must be one of {list(INTERFACES)}")
    md, members = read_fmu_file(path, interface)
    exchange = interface == "model_exchange" or (not interface and md.coSimulation is None)
    if md.fmiVersion == "1.0":
        if exchange:
            from .fmi1_me import Fmi1ModelExchange
            return Fmi1ModelExchange(path, instance_name, logging_on, (md, members))
        from .fmi1_cs import Fmi1CoSimulation
        return Fmi1CoSimulation(path, instance_name, logging_on, (md, members))
    if md.fmiVersion.startswith("3"):
        if exchange:
            from .fmi3_me import Fmi3ModelExchange
            return Fmi3ModelExchange(path, instance_name, logging_on, (md, members))
        from .fmi3_cs import Fmi3CoSimulation
        return Fmi3CoSimulation(path, instance_name, logging_on, (md, members))
    if exchange:
        from .fmi2_me import Fmi2ModelExchange
        return Fmi2ModelExchange(path, instance_name, logging_on, (md, members))
    return Fmi2CoSimulation(path, instance_name, logging_on, (md, members))
