"""What a fit estimates (:class:`Estimate`, from ``NAME=LO:HI[:START]``: :func:`parse_estimate`, checked against
the plant FMU: :func:`expand_estimates`), the noise levels given (:func:`parse_noise`) and the methods.

Names are the plant FMU's own parameter names (``payload``, ``m_b``, ``friction_viscous[2]``; a vector name
stands for all its elements, each estimated on its own). Bounds are inclusive. The start is START if given,
else the plant's value in the scenario, else the FMU's start value, moved into [LO, HI] if it lies outside.
Every refusal is a ScenarioError naming the argument and the value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ...common.errors import ScenarioError
from ...fmi.values import expand_name

METHODS = ("closed_loop", "replay")
"""``closed_loop`` (output error): the scenario's planner and controller drive the candidate plant, and the
residuals are the measured angles and the torques at the log's times. ``replay``: the logged torques drive the
plant alone over windows, each restarted from the logged state; the residuals are the angles."""
NOISE_KEYS = ("measured", "torque")
DEFAULT_NOISE = {"measured": 1e-5, "torque": 1e-3}
"""The noise levels a fit starts from when none are given (rad, N*m); the fit then estimates them from its
residuals."""


@dataclass(frozen=True)
class Estimate:
    """One estimated scalar parameter of the plant: its name, inclusive bounds and start."""

    name: str
    low: float
    high: float
    start: float = None

    def __post_init__(self):
        where = f"estimate {self.name}={self.low!r}:{self.high!r}"
        if not (math.isfinite(self.low) and math.isfinite(self.high)) or not self.low < self.high:
            raise ScenarioError(f"{where}: LO {self.low!r} must be below HI {self.high!r}, both finite",
                                argument="estimate")
        if self.start is not None and not self.low <= self.start <= self.high:
            raise ScenarioError(f"{where}: START {self.start!r} lies outside [LO, HI] = [{self.low!r}, "
                                f"{self.high!r}]", argument="estimate")

    def scaled(self, value: float) -> float:
        """``value`` on [0, 1] over the bounds: the scale the fit works on."""
        return (value - self.low) / (self.high - self.low)

    def unscaled(self, u: float) -> float:
        return self.low + u * (self.high - self.low)


def _number(text: str, what: str, item: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ScenarioError(f"estimate {item}: {what} {text!r} is not a number", argument="estimate") from None
    return value


def parse_estimate(item: str) -> Estimate:
    """``NAME=LO:HI[:START]`` as an :class:`Estimate` (its name not checked yet: :func:`expand_estimates`)."""
    name, eq, rest = item.partition("=")
    parts = rest.split(":")
    if not eq or not name.strip() or len(parts) not in (2, 3):
        raise ScenarioError(f"estimate {item!r} must be NAME=LO:HI or NAME=LO:HI:START", argument="estimate")
    low, high = (_number(p, w, item) for p, w in zip(parts, ("LO", "HI")))
    start = _number(parts[2], "START", item) if len(parts) == 3 else None
    return Estimate(name.strip(), low, high, start)


def parse_noise(text: str) -> dict:
    """``measured=SIGMA,torque=SIGMA`` (either or both, > 0: rad, N*m) as {key: sigma}."""
    out = {}
    for part in (p for p in text.split(",") if p.strip()):
        key, eq, value = part.partition("=")
        key = key.strip()
        if not eq or key not in NOISE_KEYS:
            raise ScenarioError(f"noise {part!r} must be measured=SIGMA or torque=SIGMA", argument="noise")
        sigma = _number(value, "SIGMA", part) if value.strip() else math.nan
        if not (math.isfinite(sigma) and sigma > 0):
            raise ScenarioError(f"noise {part!r}: SIGMA must be a number > 0", argument="noise")
        out[key] = sigma
    return out


def expand_estimates(estimates, variables: dict, own: dict, where: str) -> list:
    """The scalar estimates: a vector name as one Estimate per element, each checked to be a Real parameter of
    the plant FMU (``variables``: {name: fmpy model variable}), its start from ``own`` (the scenario's
    parameters of the plant) or the FMU's start value, clamped into the bounds."""
    out, seen = [], set()
    for e in estimates:
        try:
            names = expand_name(variables, lambda v: (), e.name, where)
        except KeyError:
            raise ScenarioError(f"estimate {e.name}: {where} has no parameter {e.name!r} (its parameters: "
                                f"{', '.join(sorted(v for v, x in variables.items() if x.causality == 'parameter'))})",
                                argument="estimate") from None
        for name in names:
            var = variables[name]
            if var.causality != "parameter" or var.type not in ("Real", "Float64"):
                raise ScenarioError(f"estimate {name}: not a Real parameter of {where} (causality "
                                    f"{var.causality!r}, type {var.type})", argument="estimate")
            if name in seen:
                raise ScenarioError(f"estimate {name}: given twice", argument="estimate")
            seen.add(name)
            start = e.start
            if start is None:
                value = own.get(name, var.start)
                start = min(max(float(value) if value is not None else e.low, e.low), e.high)
            out.append(Estimate(name, e.low, e.high, start))
    return out
