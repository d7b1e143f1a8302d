"""The settings of OSP's ``ecco`` algorithm (``<EccoConfiguration>``), validated when they are built.

libcosim's ``ecco_algorithm_params`` (libcosim 0.11, ``ecco_algorithm.hpp``); the structure's element names map to
them as :data:`ELEMENTS` says. libcosim gives no defaults: its schema requires every element, and so does this.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from ..common.errors import ScenarioError
from .osp_xml import number, tag


NS = 1_000_000_000
"""Nanoseconds per second: libcosim's time unit."""


def to_ns(seconds: float) -> int:
    """A time or duration in s as libcosim's ``to_duration`` makes it: truncated to whole ns."""
    return int(seconds * NS)


@dataclass(frozen=True)
class EccoSettings:
    """The step-size controller of :mod:`orchestrator.cosim.ecco` (times in s, gains and rates without unit)."""

    safety_factor: float       #: the controller's safety factor on the new step
    step_size: float           #: s, the first two steps
    min_step_size: float       #: s
    max_step_size: float       #: s
    min_change_rate: float     #: the smallest factor from one step to the next
    max_change_rate: float     #: the largest factor from one step to the next
    p_gain: float              #: the PI controller's proportional gain
    i_gain: float              #: the PI controller's integral gain
    rel_tolerance: float       #: relative tolerance on the residual energy
    abs_tolerance: float       #: J, absolute tolerance on the residual energy

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"ecco {f.name} = {value!r} must be a finite number")
        if to_ns(self.min_step_size) < 1:
            raise ValueError(f"ecco min_step_size = {self.min_step_size!r} s must be at least 1e-9 s (libcosim keeps "
                             f"time in whole ns)")
        if not self.min_step_size <= self.step_size <= self.max_step_size:
            raise ValueError(f"ecco step_size = {self.step_size!r} s must lie between min_step_size "
                             f"{self.min_step_size!r} s and max_step_size {self.max_step_size!r} s")
        if not 0 < self.min_change_rate <= self.max_change_rate:
            raise ValueError(f"ecco min_change_rate = {self.min_change_rate!r} must be > 0 and <= max_change_rate "
                             f"{self.max_change_rate!r}")
        if self.abs_tolerance < 0 or self.rel_tolerance < 0 or self.abs_tolerance + self.rel_tolerance <= 0:
            raise ValueError(f"ecco tolerances (abs {self.abs_tolerance!r}, rel {self.rel_tolerance!r}) must be >= 0 "
                             f"and not both 0")


    def expected_steps(self, span: float) -> int:
        """The steps a run of ``span`` s would take at its first step size (in ns, as libcosim counts): what the
        observers lay out their rows for. The real count varies; observers take the rows as they come."""
        return max(1, -(-to_ns(span) // to_ns(self.step_size)))


ELEMENTS = {"SafetyFactor": "safety_factor", "StepSize": "step_size", "MinimumStepSize": "min_step_size",
            "MaximumStepSize": "max_step_size", "MinimumChangeRate": "min_change_rate",
            "MaximumChangeRate": "max_change_rate", "ProportionalGain": "p_gain", "IntegralGain": "i_gain",
            "RelativeTolerance": "rel_tolerance", "AbsoluteTolerance": "abs_tolerance"}
"""``<EccoConfiguration>``'s elements -> :class:`EccoSettings`' fields (libcosim's osp_config_parser)."""


def read_ecco(el, where) -> EccoSettings:
    """The settings of an ``<EccoConfiguration>`` element: each of :data:`ELEMENTS` once. ``where(el)`` places an
    element."""
    values = {}
    for child in el:
        if not isinstance(child.tag, str):
            continue
        name = tag(child)
        if name not in ELEMENTS or ELEMENTS[name] in values:
            raise ScenarioError(f"{where(child)}: an element <EccoConfiguration> does not have, or has twice (it has "
                                f"{', '.join(ELEMENTS)})")
        values[ELEMENTS[name]] = number((child.text or "").strip(), where(child))
    missing = [k for k, v in ELEMENTS.items() if v not in values]
    if missing:
        raise ScenarioError(f"{where(el)}: {', '.join(missing)} missing (libcosim's schema requires every one)")
    try:
        return EccoSettings(**values)
    except ValueError as exc:
        raise ScenarioError(f"{where(el)}: {exc}") from None
