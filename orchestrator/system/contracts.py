"""Contracts: the variables, causalities and SI units an FMU in a given role must offer.

A scenario says ``contract = "plant"`` for an FMU; the master then checks, after the
port maps (:mod:`orchestrator.system.ports`) have been applied, that every contract variable
is there with the right causality, and converts every value to the contract's SI unit.
Only names, causalities and units live here: no robot equations.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..common.errors import ScenarioError


@dataclass(frozen=True)
class ContractVariable:
    """One variable of a contract: ``name`` (a vector of ``size`` elements ``name[1..size]``,
    or one scalar when ``size`` is 1), its causality and its SI unit."""

    name: str
    causality: str      #: "input", "output" or "parameter"
    size: int
    unit: str           #: SI unit, a key of :data:`SI_UNITS`

    @property
    def elements(self) -> list:
        return [self.name] if self.size == 1 else [f"{self.name}[{i}]" for i in range(1, self.size + 1)]


#: SI unit -> base-unit exponents (rad counted as a base unit, as FMI's BaseUnit does)
SI_UNITS = {
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "m": {"m": 1},
    "N*m": {"kg": 1, "m": 2, "s": -2},
}
#: other spellings of those SI units that exporters write
SI_ALIASES = {"rad": "rad", "rad/s": "rad/s", "1/s": "rad/s", "m": "m", "N*m": "N*m", "N.m": "N*m", "Nm": "N*m",
              "N m": "N*m", "J": "N*m"}

PLANT = (
    ContractVariable("tau", "input", 3, "N*m"),
    ContractVariable("theta", "output", 3, "rad"),
    ContractVariable("omega", "output", 3, "rad/s"),
    ContractVariable("x", "output", 1, "m"),
    ContractVariable("y", "output", 1, "m"),
    ContractVariable("z", "output", 1, "m"),
    ContractVariable("theta0", "parameter", 3, "rad"),
    ContractVariable("omega0", "parameter", 3, "rad/s"),
)
"""The plant contract (README, "The FMU interface")."""

CONTRACTS = {"plant": {v.name: v for v in PLANT}}
"""Contract name -> {variable name: ContractVariable}."""


class ContractError(ScenarioError):
    """An FMU does not meet its contract (after port maps): every problem is named."""
