"""A study's settings: the scenario's ``[tune]`` table read and checked on its own (:class:`TuneSpec`), and the
search space it makes against the controller FMU's variables (:class:`Gain`, :func:`gain_space`).

The table (every key optional)::

    [tune]
    controller = "controller"          # the instance whose parameters are tuned
    gains = ["Kp", "Ki", "Kd"]         # its parameter names (a vector name stands for its elements)
    per_joint = false                  # the default: one value per name, shared by its elements (the joints);
                                       # true: each element its own
    bounds = { Kp = [1.0, 5000.0], Ki = [0.0, 500.0], Kd = [0.0, 50.0] }
    max_torque = 2.0                   # N*m, peak |tau| of any joint; default 1.5x the baseline run's
    max_torque_rate = 400.0            # N*m/s; default: none
    robustness = ["gain", "delay"]     # the robustness runs; default both; [] for none

A range whose ends are both > 0 is searched on a log scale, one that starts at 0 linearly. A gain without
bounds is searched on [value / 20, 20 value] (log scale) about the scenario's value (else the FMU's start
value), or on [0, 1] where that value is 0; a shared gain about its elements' smallest and largest values.
Shared gains are the default: a delta robot's three joints are alike, and three dimensions are searched far
better in a few tens of trials than nine (measured in docs/results.md, "Tuning"). A ``bounds`` key is a gain's name or one element's
(``"Kd[2]"``), which then overrides its vector's range.

Every error names the key and the value (:class:`~orchestrator.common.errors.ScenarioError`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ...common.errors import ScenarioError

TUNE_KEYS = ("controller", "gains", "per_joint", "bounds", "max_torque", "max_torque_rate", "robustness")
ROBUSTNESS = ("gain", "delay")
"""The robustness runs: ``gain``, every tuned gain times 2 (a 6 dB gain margin); ``delay``, the nominal run under
``scheme = "jacobi"`` (one more step of delay around the loop)."""
OBJECTIVES = ("peak", "rms", "iae")
"""``peak``: the largest |error| of any joint (rad); ``rms``: the largest per-joint rms error (rad); ``iae``: the
integral of |error| over time, summed over the joints (rad*s)."""
UNITS = {"peak": ("rad", "mrad", 1e3), "rms": ("rad", "mrad", 1e3), "iae": ("rad*s", "mrad*s", 1e3)}
"""Each objective's unit, the unit it is shown in and the factor between them."""
ROBUST_RATIO = 3.0
"""A robustness run holds when it completes with an objective at most this many times the nominal run's."""
DEFAULT_SPAN = 20.0
"""A gain without bounds is searched on [value / DEFAULT_SPAN, DEFAULT_SPAN * value]."""


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _positive(where: str, value):
    if value is None:
        return None
    if not _number(value) or not math.isfinite(value) or value <= 0:
        raise ScenarioError(f"{where} = {value!r} must be a number > 0")
    return float(value)


def check_range(where: str, value) -> tuple:
    """(low, high, log) of a bound ``[low, high]``: log scale when both ends are > 0, linear from 0; a range
    that is reversed, empty, not finite or reaches below 0 is a ScenarioError naming ``where``."""
    if not (isinstance(value, (list, tuple)) and len(value) == 2 and all(_number(v) for v in value)):
        raise ScenarioError(f"{where} = {value!r} must be [low, high], two numbers")
    low, high = (float(v) for v in value)
    if not (math.isfinite(low) and math.isfinite(high)):
        raise ScenarioError(f"{where} = {value!r}: the bounds must be finite")
    if not low < high:
        raise ScenarioError(f"{where} = {value!r} is reversed or empty: give [low, high] with low < high")
    if low < 0:
        raise ScenarioError(f"{where} = {value!r}: a range is searched on a log scale (both ends > 0) or "
                            f"linearly from 0; {low!r} is below 0")
    return low, high, low > 0


@dataclass(frozen=True)
class TuneSpec:
    """A parsed ``[tune]`` table, validated when built. ``bounds``: ((name, (low, high)), ...) as given;
    ``max_torque`` in N*m and ``max_torque_rate`` in N*m/s (None: 1.5x the baseline's peak torque; no limit)."""

    controller: str = "controller"
    gains: tuple = ("Kp", "Ki", "Kd")
    per_joint: bool = False
    bounds: tuple = ()
    max_torque: float = None
    max_torque_rate: float = None
    robustness: tuple = ROBUSTNESS
    source: str = "<scenario>"

    def __post_init__(self):
        where = f"{self.source}: [tune]"
        if not isinstance(self.controller, str) or not self.controller:
            raise ScenarioError(f"{where}.controller = {self.controller!r} must be an FMU instance's name")
        if not self.gains or not all(isinstance(g, str) and g for g in self.gains):
            raise ScenarioError(f"{where}.gains = {list(self.gains)!r} must be a non-empty list of parameter names")
        if len(set(self.gains)) != len(self.gains):
            raise ScenarioError(f"{where}.gains = {list(self.gains)!r} names a parameter twice")
        if not isinstance(self.per_joint, bool):
            raise ScenarioError(f"{where}.per_joint = {self.per_joint!r} must be true or false")
        for name, value in self.bounds:
            check_range(f"{where}.bounds.{name}", value)
        _positive(f"{where}.max_torque", self.max_torque)
        _positive(f"{where}.max_torque_rate", self.max_torque_rate)
        unknown = [r for r in self.robustness if r not in ROBUSTNESS]
        if unknown or len(set(self.robustness)) != len(self.robustness):
            raise ScenarioError(f"{where}.robustness = {list(self.robustness)!r} must list some of "
                                f"{list(ROBUSTNESS)}, each once ([] for none)")

    @classmethod
    def parse(cls, table: dict, source: str = "<scenario>") -> "TuneSpec":
        """The spec of a scenario's ``[tune]`` table (``{}``: every default)."""
        unknown = sorted(set(table) - set(TUNE_KEYS))
        if unknown:
            raise ScenarioError(f"{source}: unknown key(s) {unknown} in [tune]; allowed: {list(TUNE_KEYS)}")
        gains, bounds, robustness = table.get("gains", cls.gains), table.get("bounds", {}), \
            table.get("robustness", cls.robustness)
        for key, value, kind in (("gains", gains, (list, tuple)), ("bounds", bounds, dict),
                                 ("robustness", robustness, (list, tuple))):
            if not isinstance(value, kind):
                raise ScenarioError(f"{source}: [tune].{key} = {value!r} must be "
                                    f"{'a table' if kind is dict else 'a list'}")
        return cls(table.get("controller", cls.controller), tuple(gains), table.get("per_joint", cls.per_joint),
                   tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in bounds.items()),
                   table.get("max_torque"), table.get("max_torque_rate"), tuple(robustness), source)


@dataclass(frozen=True)
class Gain:
    """One dimension of the search: ``name`` as the study and tune.csv call it (an element ``Kp[1]``, or ``Kp``
    shared by its elements), the controller's scalar ``elements`` it sets, its range and scale, and the
    ``baseline``: each element's value in the scenario (else the FMU's start value)."""

    name: str
    elements: tuple
    low: float
    high: float
    log: bool
    baseline: tuple

    def values(self, value: float) -> dict:
        """{element: value} that ``value`` of this gain sets."""
        return {e: float(value) for e in self.elements}


def _default_range(values) -> tuple:
    low, high = min(values), max(values)
    if high <= 0:
        return 0.0, 1.0, False
    return (low / DEFAULT_SPAN, high * DEFAULT_SPAN, True) if low > 0 else (0.0, high * DEFAULT_SPAN, False)


def gain_space(spec: TuneSpec, variables: dict, own: dict, where: str) -> tuple:
    """The search's dimensions (:class:`Gain`, in the order of ``spec.gains``, elements in index order).

    ``variables``: {name: fmpy model variable} of the controller FMU; ``own``: the parameters the scenario sets
    on the controller (elements by name). A name that is not a Real parameter of the FMU, or a bound for a name
    that is not tuned, is a ScenarioError naming ``where`` and the key."""
    bounds = dict(spec.bounds)
    elements_of = {}
    for name in spec.gains:
        elements = [name] if name in variables else \
            sorted((v for v in variables if v.startswith(name + "[") and v.endswith("]")), key=_index)
        if not elements:
            raise ScenarioError(f"{where}: [tune].gains: {name!r} is not a variable of the FMU of instance "
                                f"{spec.controller!r} (its parameters: "
                                f"{sorted({_base(v) for v, x in variables.items() if x.causality == 'parameter'})})")
        for e in elements:
            var = variables[e]
            if var.causality != "parameter" or var.type not in ("Real", "Float64"):
                raise ScenarioError(f"{where}: [tune].gains: {e!r} is not a Real parameter of instance "
                                    f"{spec.controller!r} (causality {var.causality!r}, type {var.type})")
        elements_of[name] = elements
    tuned = {e for es in elements_of.values() for e in es} | set(elements_of)
    for key in bounds:
        if key not in tuned:
            raise ScenarioError(f"{where}: [tune].bounds.{key}: {key!r} is not a tuned gain (tuned: "
                                f"{list(spec.gains)})")
        if not spec.per_joint and key not in elements_of:
            raise ScenarioError(f"{where}: [tune].bounds.{key}: with per_joint = false the elements of "
                                f"{_base(key)!r} share one value: bound {_base(key)!r}, or set per_joint = true")

    def baseline(e):
        value = own.get(e, variables[e].start)
        return float(value) if value is not None else 0.0

    space = []
    for name, elements in elements_of.items():
        groups = [[e] for e in elements] if spec.per_joint else [elements]
        for group in groups:
            label = group[0] if len(group) == 1 else name
            values = [baseline(e) for e in group]
            given = bounds.get(label, bounds.get(name))
            low, high, log = check_range(f"{where}: [tune].bounds.{label}", given) if given is not None \
                else _default_range(values)
            space.append(Gain(label, tuple(group), low, high, log, tuple(values)))
    return tuple(space)


def _base(name: str) -> str:
    return name.split("[", 1)[0]


def _index(name: str) -> tuple:
    inner = name[name.index("[") + 1:-1]
    return tuple(int(i) if i.strip().isdigit() else i for i in inner.split(","))
