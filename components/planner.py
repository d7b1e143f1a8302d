"""The planner's settings, in one home, and the planning they drive (paper eqs. 23-33).

:class:`PlannerSettings` holds every setting of the trajectory planner with its
default: the DeltaPlanner FMU takes its parameters and their defaults from here, and
the command line reads a scenario's planner parameters through it. Planning itself
is :meth:`PlannerSettings.plan`, which is what the planner FMU runs when it leaves
initialisation, so a scenario is checked by the planner's own code and nowhere else.

Units: waypoints in m (base frame of paper-notes.md), speed in m/s, acceleration
in m/s^2, times in s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from .cartesian import CartesianPlan, parse_waypoints
from .closed_loop import FEEDFORWARD, Reference
from .joint_spline import END_CONDITIONS, JointPlan
from .kinematics import WorkspaceError, inverse_kinematics
from .parameters import ROBOT_PARAMETER_NAMES, ParameterError, RobotParameters

MODES = ("combined", "cartesian")
MAX_SAMPLES_PER_SEGMENT = 10_000
"""More interpolation points per segment than this is a mistake, not a plan (it would take minutes)."""


@dataclass(frozen=True)
class PlannerSettings:
    """Settings of the trajectory planner; defaults are the paper's star experiment (paper-notes.md)."""

    waypoints: str = ""                 #: "x,y,z;x,y,z;..." in m; empty: the paper's star
    speed: float = 0.08                 #: Cartesian cruise speed v, m/s (eq. 25)
    acceleration: float = 1.0           #: Cartesian blend acceleration a, m/s^2 (eq. 25)
    samples_per_segment: int = 10       #: interpolation points per segment n (eq. 27)
    mode: str = "combined"              #: "combined" (quintic joint spline) or "cartesian" (IK of LSPB)
    ends: str = "rest"                  #: spline end conditions, "rest" or "paper" (eq. 32)
    feedforward: str = "hold"           #: tau_ff: "none", "hold", "gravity" or "inverse_dynamics"
    robot: RobotParameters = field(default_factory=RobotParameters)

    def __post_init__(self) -> None:
        if not isinstance(self.waypoints, str):
            raise ParameterError(f"waypoints={self.waypoints!r} must be a string 'x,y,z;x,y,z;...' in m")
        parse_waypoints(self.waypoints)          # raises naming the malformed entry
        for name in ("speed", "acceleration"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and value > 0.0):
                raise ParameterError(f"{name}={value!r} must be a finite number > 0")
        n = self.samples_per_segment
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= MAX_SAMPLES_PER_SEGMENT:
            raise ParameterError(f"samples_per_segment={n!r} must be an integer from 1 to {MAX_SAMPLES_PER_SEGMENT}")
        for name, allowed in (("mode", MODES), ("ends", tuple(END_CONDITIONS)), ("feedforward", FEEDFORWARD)):
            if getattr(self, name) not in allowed:
                raise ParameterError(f"{name}={getattr(self, name)!r} must be one of {list(allowed)}")
        if not isinstance(self.robot, RobotParameters):
            raise ParameterError(f"robot={self.robot!r} must be a RobotParameters")

    @classmethod
    def from_parameters(cls, values: dict) -> "PlannerSettings":
        """Build from FMU-style parameter names (the planner FMU's and a scenario's): the settings'
        own names plus the robot parameters (``la``, ``lb``, ...). An unknown name is an error naming it."""
        own = {f.name for f in fields(cls)} - {"robot"}
        unknown = sorted(set(values) - own - set(ROBOT_PARAMETER_NAMES))
        if unknown:
            raise ParameterError(f"unknown planner parameter(s) {unknown}; known: "
                                 f"{sorted(own) + list(ROBOT_PARAMETER_NAMES)}")
        robot = RobotParameters.from_mapping({k: v for k, v in values.items() if k in ROBOT_PARAMETER_NAMES})
        return cls(robot=robot, **{k: v for k, v in values.items() if k in own})

    def parameters(self) -> dict:
        """The settings as FMU parameter names and values (the inverse of :meth:`from_parameters`)."""
        own = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "robot"}
        return {**own, **{name: getattr(self.robot, name) for name in ROBOT_PARAMETER_NAMES}}

    def waypoint_array(self) -> np.ndarray:
        """The waypoints as an (N, 3) array in m."""
        return parse_waypoints(self.waypoints)

    def cartesian_plan(self, t_start: float = 0.0) -> CartesianPlan:
        """The LSPB plan through the waypoints starting at t_start (s) (eqs. 23-27)."""
        return CartesianPlan.plan(self.waypoint_array(), float(self.speed), float(self.acceleration), t_start)

    def plan(self, t_start: float = 0.0) -> Reference:
        """Plan the references from t_start (s); raises ParameterError or WorkspaceError naming the value.

        Every interpolation point is checked for reach in both modes (an unreachable one is
        named with its waypoint or segment); in combined mode they are the spline's samples
        (eqs. 28-33).
        """
        plan = self.cartesian_plan(t_start)
        n = int(self.samples_per_segment)
        times, points, segments = plan.interpolation_points(n)
        try:
            samples = inverse_kinematics(self.robot, points)
        except WorkspaceError as exc:
            raise _where(exc, plan.waypoints, segments, n) from None
        joint = JointPlan.from_samples(times, samples, self.ends) if self.mode == "combined" else None
        return Reference(self.robot, plan, joint, self.mode, self.feedforward)


def _fmt(p) -> str:
    return "(" + ", ".join(f"{float(c):.6g}" for c in p) + ") m"


def _where(exc: WorkspaceError, waypoints, segments, n: int) -> WorkspaceError:
    """The same error, saying which waypoint, or which segment between two waypoints, is out of reach."""
    k = exc.index or 0
    if k % n == 0:
        where = f"waypoint {k // n} {_fmt(waypoints[k // n])} is out of reach of the robot"
    else:
        i = int(segments[k])
        where = (f"point {_fmt(exc.point)} on the segment from waypoint {i} {_fmt(waypoints[i])} to waypoint "
                 f"{i + 1} {_fmt(waypoints[i + 1])} is out of reach of the robot")
    return WorkspaceError(where, exc.point, k)

