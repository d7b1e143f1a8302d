"""The planner's settings, in one home, and the planning they drive (paper eqs. 23-33, and beyond).

:class:`PlannerSettings` holds every setting of the trajectory planner with its
default: the DeltaPlanner FMU takes its parameters and their defaults from here, and
the command line reads a scenario's planner parameters through it. Planning itself
is :meth:`PlannerSettings.plan`, which is what the planner FMU runs when it leaves
initialisation, so a scenario is checked by the planner's own code and nowhere else.

Beyond the paper (its defaults change nothing):

* ``path_tolerance`` (m, 0: off): the smallest number of samples per segment whose
  smoothed path stays within it of the straight segments (:mod:`components.path_tolerance`);
* joint limits ``max_velocity``, ``max_acceleration``, ``max_jerk``, ``max_torque``
  (per joint, 1e30 and above: none), checked on the plan sampled every
  ``sample_time``; ``limits = "check"`` refuses a plan outside them naming the joint,
  the quantity, the peak and the limit, ``"scale"`` slows it uniformly until they hold
  (:mod:`components.limits`);
* ``timing = "time_optimal"`` (combined mode) re-times the joint spline by TOPP-RA as
  fast as the velocity, acceleration and torque limits allow; jerk is then reported,
  not limited (:mod:`components.time_optimal`).

Units: waypoints in m (base frame of paper-notes.md), speed in m/s, acceleration
in m/s^2, times in s, limits in rad/s, rad/s^2, rad/s^3 and N*m.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from .cartesian import CartesianPlan, parse_waypoints
from .closed_loop import FEEDFORWARD, Reference
from .joint_spline import END_CONDITIONS, JointPlan, path_deviation
from .kinematics import WorkspaceError, inverse_kinematics
from .limits import POLICIES, SAMPLE_TIME, UNLIMITED, JointLimits, PlanPeaks, enforce_limits, measure_peaks
from .parameters import ROBOT_PARAMETER_NAMES, ParameterError, RobotParameters
from .path_tolerance import samples_for_tolerance
from .time_optimal import TIMINGS, check_timing

MODES = ("combined", "cartesian")
MAX_SAMPLES_PER_SEGMENT = 10_000
"""More interpolation points per segment than this is a mistake, not a plan (it would take minutes)."""
LIMIT_FIELDS = ("max_velocity", "max_acceleration", "max_jerk", "max_torque")
"""The per-joint limit settings, FMU parameters ``<name>[1..3]``."""
_NONE3 = (UNLIMITED, UNLIMITED, UNLIMITED)


@dataclass(frozen=True)
class PlanReport:
    """What planning decided and measured (the planner FMU outputs the numbers, analyze prints them)."""

    samples_per_segment: int      #: the n used (chosen by path_tolerance, or as set)
    path_deviation_m: float       #: largest distance of the smoothed path from the segments, m (combined; else 0)
    time_scale: float             #: uniform slowing applied to meet the limits (1: none)
    plan_duration_s: float        #: from the first waypoint to the end of the motion, s
    peaks: PlanPeaks = None       #: peaks per joint and quantity (None when no limit is set)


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
    path_tolerance: float = 0.0         #: m; > 0: choose samples_per_segment to meet it
    limits: str = "check"               #: "check" (refuse a plan outside its limits) or "scale" (slow it)
    timing: str = "fixed"               #: "fixed" (the paper's LSPB timing) or "time_optimal" (TOPP-RA)
    sample_time: float = SAMPLE_TIME    #: s, the step the plan is checked against its limits at
    max_velocity: tuple = _NONE3        #: rad/s per joint (>= 1e30: none)
    max_acceleration: tuple = _NONE3    #: rad/s^2 per joint
    max_jerk: tuple = _NONE3            #: rad/s^3 per joint
    max_torque: tuple = _NONE3          #: N*m per joint, of the inverse dynamics with the payload
    robot: RobotParameters = field(default_factory=RobotParameters)

    def __post_init__(self) -> None:
        if not isinstance(self.waypoints, str):
            raise ParameterError(f"waypoints={self.waypoints!r} must be a string 'x,y,z;x,y,z;...' in m")
        parse_waypoints(self.waypoints)          # raises naming the malformed entry
        for name in ("speed", "acceleration", "sample_time"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and value > 0.0):
                raise ParameterError(f"{name}={value!r} must be a finite number > 0")
        n = self.samples_per_segment
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= MAX_SAMPLES_PER_SEGMENT:
            raise ParameterError(f"samples_per_segment={n!r} must be an integer from 1 to {MAX_SAMPLES_PER_SEGMENT}")
        tol = self.path_tolerance
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (math.isfinite(tol) and tol >= 0.0):
            raise ParameterError(f"path_tolerance={tol!r} m must be a finite number >= 0 (0: off)")
        for name, allowed in (("mode", MODES), ("ends", tuple(END_CONDITIONS)), ("feedforward", FEEDFORWARD),
                              ("limits", POLICIES), ("timing", TIMINGS)):
            if getattr(self, name) not in allowed:
                raise ParameterError(f"{name}={getattr(self, name)!r} must be one of {list(allowed)}")
        check_timing(self.timing, self.mode)
        self.joint_limits()                       # validates the limits, naming joint and value
        if not isinstance(self.robot, RobotParameters):
            raise ParameterError(f"robot={self.robot!r} must be a RobotParameters")

    def joint_limits(self) -> JointLimits:
        return JointLimits(*(getattr(self, name) for name in LIMIT_FIELDS))

    @classmethod
    def from_parameters(cls, values: dict) -> "PlannerSettings":
        """Build from FMU-style parameter names (the planner FMU's and a scenario's): the settings'
        own names, the limits as ``max_velocity[1]`` .. ``[3]`` (or whole), and the robot parameters
        (``la``, ``lb``, ...). An unknown name is an error naming it."""
        own = {f.name for f in fields(cls)} - {"robot"}
        elements = {f"{name}[{i}]": (name, i - 1) for name in LIMIT_FIELDS for i in (1, 2, 3)}
        unknown = sorted(set(values) - own - set(elements) - set(ROBOT_PARAMETER_NAMES))
        if unknown:
            raise ParameterError(f"unknown planner parameter(s) {unknown}; known: "
                                 f"{sorted(own) + sorted(elements) + list(ROBOT_PARAMETER_NAMES)}")
        settings = {k: v for k, v in values.items() if k in own}
        for key, (name, i) in elements.items():
            if key in values:
                limit = list(settings.get(name, cls.__dataclass_fields__[name].default))
                limit[i] = values[key]
                settings[name] = tuple(limit)
        robot = RobotParameters.from_mapping({k: v for k, v in values.items() if k in ROBOT_PARAMETER_NAMES})
        return cls(robot=robot, **settings)

    def waypoint_array(self) -> np.ndarray:
        """The waypoints as an (N, 3) array in m."""
        return parse_waypoints(self.waypoints)

    def cartesian_plan(self, t_start: float = 0.0) -> CartesianPlan:
        """The LSPB plan through the waypoints starting at t_start (s) (eqs. 23-27)."""
        return CartesianPlan.plan(self.waypoint_array(), float(self.speed), float(self.acceleration), t_start)

    def plan(self, t_start: float = 0.0) -> Reference:
        """The references from t_start (s): :meth:`plan_with_report` without the report."""
        return self.plan_with_report(t_start)[0]

    def plan_with_report(self, t_start: float = 0.0):
        """Plan the references from t_start (s); returns (Reference, PlanReport).

        Raises ParameterError (LimitError for a limit) or WorkspaceError naming the value.
        Every interpolation point is checked for reach in both modes (an unreachable one is
        named with its waypoint or segment); in combined mode they are the spline's samples
        (eqs. 28-33).
        """
        plan = self.cartesian_plan(t_start)
        n, deviation, chosen = int(self.samples_per_segment), 0.0, None
        if self.path_tolerance > 0.0:
            chosen = samples_for_tolerance(self.robot, plan, float(self.path_tolerance), self.ends)
            n, deviation = chosen.samples_per_segment, chosen.deviation
        if chosen is not None and self.mode == "combined":
            joint = chosen.plan                  # its samples were reached: they were planned
        else:
            times, points, segments = plan.interpolation_points(n)
            try:
                samples = inverse_kinematics(self.robot, points)
            except WorkspaceError as exc:
                raise _where(exc, plan.waypoints, segments, n) from None
            joint = JointPlan.from_samples(times, samples, self.ends) if self.mode == "combined" else None
        if joint is not None and not deviation:
            deviation = path_deviation(self.robot, joint, plan.waypoints)
        limits = self.joint_limits()
        if self.timing == "time_optimal":
            from .time_optimal import time_optimal_plan

            joint = time_optimal_plan(self.robot, joint, limits, segment_starts=plan.starts)
            reference = Reference(self.robot, plan, joint, self.mode, self.feedforward)
            peaks = measure_peaks(self.robot, joint, self.sample_time)
            return reference, PlanReport(n, deviation, 1.0, joint.t_end - joint.t_start, peaks)
        reference = Reference(self.robot, plan, joint, self.mode, self.feedforward)
        scale, peaks = 1.0, None
        if not limits.unlimited:
            scaled = enforce_limits(self.robot, reference, limits, self.limits, self.sample_time)
            reference, scale, peaks = scaled.plan, scaled.factor, scaled.peaks
        end = reference.joint.t_end if reference.joint is not None else reference.cartesian.t_end
        return reference, PlanReport(n, deviation, scale, end - t_start, peaks)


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
