"""Robot parameters of the delta robot (paper Table 1).

All parameters are in SI units: lengths in m, masses in kg, inertia in kg*m^2,
gravity in m/s^2. Frames and signs follow ``docs/paper-notes.md``: base frame
at the centre of the fixed triangle, Z up, platform below the base (z < 0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields


class ParameterError(ValueError):
    """A robot, planner or controller parameter is invalid; the message names it."""


#: Lumpings of a passive link: "paper" (2/3 at the elbow, eqs. 21-22), "uniform_rod" (1/2 at the elbow).
PASSIVE_LINK_SPLITS = ("paper", "uniform_rod")


@dataclass(frozen=True)
class RobotParameters:
    """Geometry and lumped masses of a 3-DoF delta robot.

    Defaults are the paper's Table 1. The lumped model (paper eqs. 16, 21-22)
    splits each passive link 2/3 to the elbow and 1/3 to the platform
    (``passive_link_split="paper"``). ``passive_link_split="uniform_rod"`` splits
    it 1/2-1/2 instead, where a uniform rod's weight acts (its midpoint): then
    the holding torque is exact for a multibody robot with uniform rods
    (components.mjcf). I_eq, m_eq and arm_mass_moment, and through them all of
    dynamics.py and plant.py, follow the split.
    """

    la: float = 0.18          #: active (upper) arm length, m
    lb: float = 0.5           #: passive (lower) link length, m
    R: float = 0.135          #: fixed-platform radius (base centre to shoulder axis), m
    r: float = 0.04           #: moving-platform radius (platform centre to joint), m
    m_p: float = 0.2231       #: moving-platform mass, kg
    m_b: float = 0.3392       #: active-arm mass, kg
    m_l: float = 0.1412       #: passive-link mass (one link), kg
    I_m: float = 7.3e-5       #: motor rotor inertia, kg*m^2 (used as is, no gear ratio)
    m_c: float = 0.0          #: spherical-joint mass at the elbow, kg (not given: 0)
    payload: float = 0.0      #: payload carried by the platform, kg
    g: float = 9.81           #: gravitational acceleration (acts along -Z), m/s^2
    passive_link_split: str = "paper"  #: lumping of m_l: "paper" (2/3 elbow) or "uniform_rod" (1/2 elbow)

    def __post_init__(self) -> None:
        if self.passive_link_split not in PASSIVE_LINK_SPLITS:
            raise ParameterError(f"robot parameter passive_link_split={self.passive_link_split!r} must be one of "
                                 f"{list(PASSIVE_LINK_SPLITS)}")
        for f in fields(self):
            if f.name == "passive_link_split":
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"robot parameter {f.name}={value!r} must be a real number")
            if not math.isfinite(value):
                raise ParameterError(f"robot parameter {f.name}={value!r} must be finite")
        for name in ("la", "lb", "R", "r", "m_p", "m_b", "m_l", "I_m"):
            if getattr(self, name) <= 0.0:
                raise ParameterError(f"robot parameter {name}={getattr(self, name)!r} must be > 0")
        for name in ("m_c", "payload", "g"):
            if getattr(self, name) < 0.0:
                raise ParameterError(f"robot parameter {name}={getattr(self, name)!r} must be >= 0")
        # A chain closes for some pose on the axis iff the horizontal offset
        # |R - r| can be bridged: |R - r| < la + lb.
        if abs(self.R - self.r) >= self.la + self.lb:
            raise ParameterError(
                f"geometry cannot be assembled: |R - r| = {abs(self.R - self.r)!r} m "
                f">= la + lb = {self.la + self.lb!r} m"
            )

    @property
    def elbow_passive_mass(self) -> float:
        """Part of one passive link lumped at its elbow, kg: 2 m_l/3 ("paper") or m_l/2 ("uniform_rod")."""
        return 2.0 * self.m_l / 3.0 if self.passive_link_split == "paper" else self.m_l / 2.0

    @property
    def I_eq(self) -> float:
        """Equivalent joint inertia I_m + (m_b/3 + m_elbow + m_c) la^2, kg*m^2 (eq. 22).

        m_elbow = elbow_passive_mass: 2 m_l/3 as in the paper, m_l/2 for "uniform_rod".
        """
        return self.I_m + (self.m_b / 3.0 + self.elbow_passive_mass + self.m_c) * self.la ** 2

    @property
    def m_eq(self) -> float:
        """Equivalent platform mass, kg (eqs. 21-22): the rest of the three passive links.

        m_p + m_l + payload as in the paper (3 x m_l/3); m_p + 3 m_l/2 + payload for "uniform_rod".
        """
        if self.passive_link_split == "paper":
            return self.m_p + self.m_l + self.payload
        return self.m_p + 1.5 * self.m_l + self.payload

    @property
    def arm_mass_moment(self) -> float:
        """First mass moment of one arm about its shoulder, (m_b/2 + m_elbow + m_c) la, kg*m."""
        return (self.m_b / 2.0 + self.elbow_passive_mass + self.m_c) * self.la

    @classmethod
    def from_mapping(cls, values: dict) -> "RobotParameters":
        """Build from a mapping of field names; an unknown name is an error naming it."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ParameterError(f"unknown robot parameter(s) {unknown}; known: {sorted(known)}")
        return cls(**{k: v if k == "passive_link_split" else float(v) for k, v in values.items()})



#: Names of the robot parameters, in declaration order (used by the FMU adapters).
ROBOT_PARAMETER_NAMES = tuple(f.name for f in fields(RobotParameters))

#: What each robot parameter is and its SI unit ("" for a choice), as the FMUs describe them.
ROBOT_PARAMETER_DOCS = {
    "la": ("active arm length", "m"), "lb": ("passive link length", "m"),
    "R": ("fixed-platform radius", "m"), "r": ("moving-platform radius", "m"),
    "m_p": ("moving-platform mass", "kg"), "m_b": ("active-arm mass", "kg"),
    "m_l": ("passive-link mass", "kg"), "I_m": ("motor inertia", "kg*m^2"),
    "m_c": ("spherical-joint mass", "kg"), "payload": ("payload mass", "kg"),
    "g": ("gravitational acceleration along -Z", "m/s^2"),
    "passive_link_split": ("lumping of a passive link: 'paper' (2/3 at the elbow) or 'uniform_rod' (1/2)", ""),
}
