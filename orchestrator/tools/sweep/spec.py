"""A sweep spec (TOML) read and checked on its own (:class:`SweepSpec`), and the runs it makes (:func:`expand`).

The spec names a scenario and the FMU parameters to vary::

    scenario = "star.toml"            # optional, relative to this file; default the built-in star
    stop_time = 2.0                   # optional, s: overrides the scenario's [master].stop_time
    timeout = 120.0                   # optional, s: a run still going after this is stopped (a failed run)
    [grid]                            # full factorial over "instance.parameter" names
    "planner.mode"  = ["cartesian", "combined"]
    "planner.speed" = [0.06, 0.08, 0.10]
    [random]                          # optional: seeded samples added to the grid runs
    samples = 20
    seed = 1                          # numpy default_rng(seed); default 0
    "plant.payload" = { low = 0.0, high = 0.5 }        # a Real parameter, uniform on [low, high)
    "planner.samples_per_segment" = { choices = [5, 10, 20] }   # any type, one of the choices

The runs are the grid's full product (in the order of its keys, the last varying
fastest) followed by ``samples`` random runs. A run sets only its own swept
parameters; the others keep the scenario's values (else the FMU's start value),
and sweep.csv shows the value every run used.

Every error names the file, the key and the value (:class:`~orchestrator.common.errors.ScenarioError`);
checking the names and values against the scenario's FMUs is :mod:`orchestrator.tools.sweep.checks`.
"""
from __future__ import annotations

import itertools
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

from ...common.errors import ScenarioError
from ...system.scenario import DEFAULT_SCENARIO, read_toml

SPEC_KEYS = ("scenario", "stop_time", "timeout", "grid", "random")
RANDOM_KEYS = ("samples", "seed")


@dataclass(frozen=True)
class Uniform:
    """A Real parameter drawn uniformly from [low, high)."""
    low: float
    high: float

    def draw(self, rng):
        return float(rng.uniform(self.low, self.high))


@dataclass(frozen=True)
class Choices:
    """A parameter of any type drawn from a list, each choice equally likely."""
    values: tuple

    def draw(self, rng):
        return self.values[int(rng.integers(len(self.values)))]


def is_number(x) -> bool:
    """A TOML number (an int or a float, not a boolean)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def split_name(name, where: str) -> tuple:
    """(instance, parameter) of a swept name "instance.parameter"; ScenarioError naming ``where`` else."""
    if not isinstance(name, str) or not re.fullmatch(r"[^.\s]+\.\S+", name):
        raise ScenarioError(f"{where}: {name!r} must be 'instance.parameter'")
    return tuple(name.split(".", 1))


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep spec; validated when built (errors name the file, key and value: :class:`ScenarioError`).

    ``grid``: ((name, (values...)), ...); ``random``: ((name, Uniform | Choices), ...);
    ``stop_time``, ``timeout`` in s (None: the scenario's stop time; no time limit).
    Names are "instance.parameter"; :func:`orchestrator.tools.sweep.checks.check` checks them against the
    scenario and its FMUs.
    """
    scenario: Path
    grid: tuple = ()
    random: tuple = ()
    samples: int = 0
    seed: int = 0
    stop_time: float = None
    timeout: float = None
    source: str = "<spec>"

    def __post_init__(self):
        src = self.source
        for key in ("stop_time", "timeout"):
            value = getattr(self, key)
            if value is not None and (not is_number(value) or not math.isfinite(value) or value <= 0):
                raise ScenarioError(f"{src}: {key} = {value!r} must be a number of seconds > 0")
        if not isinstance(self.samples, int) or isinstance(self.samples, bool) or self.samples < 0:
            raise ScenarioError(f"{src}: [random].samples = {self.samples!r} must be a whole number >= 0")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ScenarioError(f"{src}: [random].seed = {self.seed!r} must be a whole number >= 0")
        names = [n for n, _ in self.grid] + [n for n, _ in self.random]
        for name in names:
            split_name(name, src)
        both = sorted({n for n, _ in self.grid} & {n for n, _ in self.random})
        if both:
            raise ScenarioError(f"{src}: {both} in both [grid] and [random]; sweep a parameter in one of them")
        for name, values in self.grid:
            if not isinstance(values, tuple) or not values:
                raise ScenarioError(f"{src}: [grid].{json.dumps(name)} = {values!r} must be a non-empty list")
        for name, law in self.random:
            if isinstance(law, Uniform):
                if not (is_number(law.low) and is_number(law.high) and math.isfinite(law.low)
                        and math.isfinite(law.high) and law.low < law.high):
                    raise ScenarioError(f"{src}: [random].{json.dumps(name)} = {{ low = {law.low!r}, high = "
                                        f"{law.high!r} }} needs finite numbers low < high")
            elif not isinstance(law, Choices) or not law.values:
                raise ScenarioError(f"{src}: [random].{json.dumps(name)} needs a non-empty list of choices")
        if self.random and not self.samples:
            raise ScenarioError(f"{src}: [random] lists parameters but samples = {self.samples!r}")
        if self.samples and not self.random:
            raise ScenarioError(f"{src}: [random].samples = {self.samples!r} but no parameter to draw")
        if not names:
            raise ScenarioError(f"{src}: nothing to sweep: give parameters in [grid] or [random]")

    @property
    def names(self) -> tuple:
        """Every swept parameter, grid first."""
        return tuple(n for n, _ in self.grid) + tuple(n for n, _ in self.random)

    @classmethod
    def load(cls, path) -> "SweepSpec":
        path = Path(path)
        return cls.parse(read_toml(path, "sweep spec"), str(path), path.parent)

    @classmethod
    def parse(cls, data: dict, source: str = "<spec>", base_dir: Path = None) -> "SweepSpec":
        unknown = sorted(set(data) - set(SPEC_KEYS))
        if unknown:
            raise ScenarioError(f"{source}: unknown key(s) {unknown}; allowed: {list(SPEC_KEYS)}")
        scenario = data.get("scenario")
        if scenario is None:
            path = DEFAULT_SCENARIO
        elif isinstance(scenario, str) and scenario:
            path = Path(scenario)
            if not path.is_absolute() and base_dir is not None:
                path = base_dir / path
        else:
            raise ScenarioError(f"{source}: scenario = {scenario!r} must be a path (relative to the spec)")
        grid, rand = data.get("grid", {}), data.get("random", {})
        for key, table in (("grid", grid), ("random", rand)):
            if not isinstance(table, dict):
                raise ScenarioError(f"{source}: [{key}] must be a table, got {table!r}")
        grid_items = []
        for name, values in grid.items():
            if not isinstance(values, list):
                raise ScenarioError(f"{source}: [grid].{json.dumps(name)} = {values!r} must be a list of values")
            grid_items.append((name, tuple(values)))
        laws = []
        for name, law in rand.items():
            if name in RANDOM_KEYS:
                continue
            if isinstance(law, dict) and set(law) == {"low", "high"}:
                laws.append((name, Uniform(law["low"], law["high"])))
            elif isinstance(law, dict) and set(law) == {"choices"} and isinstance(law["choices"], list):
                laws.append((name, Choices(tuple(law["choices"]))))
            else:
                raise ScenarioError(f"{source}: [random].{json.dumps(name)} = {law!r} must be {{ low = ..., "
                                    f"high = ... }} (a Real parameter) or {{ choices = [...] }}")
        return cls(path, tuple(grid_items), tuple(laws), rand.get("samples", 0), rand.get("seed", 0),
                   data.get("stop_time"), data.get("timeout"), source)


@dataclass(frozen=True)
class Run:
    """One run of a sweep: its index (from 0), "grid" or "random", and {name: value} of the swept parameters."""
    index: int
    sample: str
    values: dict


def expand(spec: SweepSpec) -> list:
    """The runs: the grid's full product (the last key varying fastest), then the seeded random samples,
    each drawing its parameters in the spec's order from ``numpy.random.default_rng(seed)``."""
    import numpy as np

    runs = []
    if spec.grid:
        names = [n for n, _ in spec.grid]
        for combo in itertools.product(*(values for _, values in spec.grid)):
            runs.append(Run(len(runs), "grid", dict(zip(names, combo))))
    rng = np.random.default_rng(spec.seed)
    for _ in range(spec.samples):
        runs.append(Run(len(runs), "random", {name: law.draw(rng) for name, law in spec.random}))
    return runs
