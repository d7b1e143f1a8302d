"""MJCF text of a multibody delta robot, generated from RobotParameters (no MuJoCo import here).

The model is the stand-in for a vendor's multibody plant (the paper's Adams
model). Frames as in paper-notes.md: world = base frame {O-XYZ}, Z up, the
platform below the base. All lengths in m, masses in kg, inertia in kg*m^2,
angles in rad (``<compiler angle="radian">``).

Bodies and joints, per arm i (alpha_i = 2 (i-1) pi/3, u_i, w_i = e_z x u_i):

- ``upper_arm_i``: a body at the shoulder A_i = R u_i, rotated by alpha_i about Z
  so that its local x is u_i and its local y is w_i. Hinge ``shoulder_i`` about
  local y: theta_i = qpos, positive when the arm swings down (x -> cos theta x -
  sin theta z), the elbow at local (la, 0, 0). Armature I_m (the motor rotor,
  eq. 22 uses I_m as is). Mass m_b as a uniform rod (inertia m_b la^2/3 about
  the shoulder, first moment m_b la/2) plus m_c at the elbow.
- ``rod_i{a,b}``: the forearm is a parallelogram of two identical uniform rods of
  length lb and mass m_l/2 each, so that the passive mass of one arm is m_l, as
  in the lumped model (paper-notes.md: m_eq = m_p + m_l is 1/3 of each of the
  three arms' m_l). Their elbow pivots are B_i -/+ d w_i (d =
  ``parallelogram_half_width``), their platform pivots C_i -/+ d w_i, so both
  rods are parallel to b_i = C_i - B_i: the kinematics are those of
  components.kinematics. Each rod hangs from the arm on a universal joint
  (hinge ``swing_i{a,b}`` about local y = w_i, then hinge ``tilt_i{a,b}`` about
  the rotated local x); the rod lies along its local -z.
- ``platform``: a free body (mass m_p + payload, disc inertia of radius r).
- Six ``connect`` equality constraints close the chains: site ``rod_end_i{a,b}``
  (rod tip) coincides with site ``pivot_i{a,b}`` on the platform. Two rods per
  arm keep the platform from turning, as a real parallelogram does; a rod's
  spin about its own axis is fixed by its universal joint.
- Motors ``motor_i`` on ``shoulder_i``, gear 1, no control limits: ctrl is the
  motor torque in N*m. Gravity (0, 0, -g); no contacts, friction or damping.

Static lumping of this model: each rod's weight acts at its midpoint, i.e. 1/2
at the elbow and 1/2 at the platform. Its holding torque is therefore the
lumped formula with RobotParameters(passive_link_split="uniform_rod"), exactly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .kinematics import ALPHA
from .parameters import ParameterError, RobotParameters

INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")

#: suffixes of the two rods of a parallelogram and their offset sign along w_i
RODS = (("a", -1.0), ("b", 1.0))


@dataclass(frozen=True)
class MultibodyOptions:
    """Solver and modelling choices of the multibody model; SI units.

    ``solref`` = (time constant s, damping ratio) and ``solimp`` = (d0, dwidth,
    width m, midpoint, power) of the closure constraints (MuJoCo's soft-constraint
    model). A time constant of two timesteps (the smallest MuJoCo accepts) and
    an impedance of 0.9999 make the closures stiff: violations of order 1e-8 m.
    """

    timestep: float = 1e-4                          #: internal integration step, s
    integrator: str = "RK4"                         #: one of INTEGRATORS
    solref: tuple = (2e-4, 1.0)                     #: closure time constant (s) and damping ratio
    solimp: tuple = (0.9999, 0.9999, 0.001, 0.5, 2.0)  #: closure impedance
    parallelogram_half_width: float = 0.03          #: d: half the spacing of a parallelogram's rods, m
    rod_radius: float = 0.004                       #: radius of a thin solid rod (axial inertia, drawing), m
    solver_tolerance: float = 1e-12                 #: MuJoCo Newton solver tolerance (dimensionless)
    solver_iterations: int = 50                     #: MuJoCo Newton solver iteration limit

    def __post_init__(self) -> None:
        for name in ("timestep", "parallelogram_half_width", "rod_radius", "solver_tolerance"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0.0):
                raise ParameterError(f"multibody option {name}={v!r} must be a finite number > 0")
        if self.integrator not in INTEGRATORS:
            raise ParameterError(f"multibody option integrator={self.integrator!r} must be one of {list(INTEGRATORS)}")
        if not (isinstance(self.solver_iterations, int) and self.solver_iterations >= 1):
            raise ParameterError(f"multibody option solver_iterations={self.solver_iterations!r} must be an int >= 1")
        for name, size in (("solref", 2), ("solimp", 5)):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != size or not all(math.isfinite(x) for x in v):
                raise ParameterError(f"multibody option {name}={getattr(self, name)!r} must be {size} finite numbers")
            object.__setattr__(self, name, v)
        if not all(1e-4 <= x <= 0.9999 for x in self.solimp[:2]) or self.solref[1] <= 0.0:
            # MuJoCo silently clamps the impedance into [1e-4, 0.9999]
            raise ParameterError(f"multibody options solimp={self.solimp!r} (d0, dwidth in [1e-4, 0.9999]) or "
                                 f"solref={self.solref!r} (damping ratio > 0) out of range")
        if self.solref[0] < 2.0 * self.timestep:
            # MuJoCo silently raises a time constant below two timesteps to 2 timesteps
            raise ParameterError(f"multibody option solref[0]={self.solref[0]!r} s must be >= 2 timesteps "
                                 f"({2.0 * self.timestep!r} s)")


def _f(x: float) -> str:
    return repr(float(x))


def _v(*xs) -> str:
    return " ".join(_f(x) for x in xs)


def delta_mjcf(params: RobotParameters, options: MultibodyOptions = MultibodyOptions()) -> str:
    """The MJCF document (str) of the delta robot for ``params`` (see the module docstring).

    ``params.passive_link_split`` is a lumping choice of the lumped model and does
    not change this model; every other field does.
    """
    la, lb, R, r = params.la, params.lb, params.R, params.r
    d, rho = options.parallelogram_half_width, options.rod_radius
    # upper arm: uniform rod m_b on [0, la] plus m_c at la, along local x
    m_arm = params.m_b + params.m_c
    x_arm = (params.m_b * la / 2.0 + params.m_c * la) / m_arm
    i_shoulder = params.m_b * la ** 2 / 3.0 + params.m_c * la ** 2       # about the shoulder axis
    i_arm = i_shoulder - m_arm * x_arm ** 2                              # about the arm's centre of mass
    i_arm_axial = params.m_b * rho ** 2 / 2.0
    # one rod of the parallelogram: uniform, m_l / 2, along local -z
    m_rod = params.m_l / 2.0
    i_rod = m_rod * lb ** 2 / 12.0 + m_rod * rho ** 2 / 4.0
    i_rod_axial = m_rod * rho ** 2 / 2.0
    m_plat = params.m_p + params.payload
    i_plat = m_plat * r ** 2 / 4.0

    solref, solimp = _v(*options.solref), _v(*options.solimp)
    lines = [
        '<mujoco model="delta_multibody">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{_f(options.timestep)}" integrator="{options.integrator}" gravity="0 0 {_f(-params.g)}"'
        f' solver="Newton" tolerance="{_f(options.solver_tolerance)}" iterations="{options.solver_iterations}">',
        '    <flag contact="disable" energy="enable" frictionloss="disable"/>',
        '  </option>',
        '  <default>',
        '    <geom contype="0" conaffinity="0" group="1"/>',
        '    <joint damping="0" frictionloss="0" limited="false"/>',
        '  </default>',
        '  <worldbody>',
    ]
    for i, alpha in enumerate(ALPHA, start=1):
        ca, sa = math.cos(alpha), math.sin(alpha)
        quat = _v(math.cos(alpha / 2.0), 0.0, 0.0, math.sin(alpha / 2.0))
        lines += [
            f'    <body name="upper_arm_{i}" pos="{_v(R * ca, R * sa, 0.0)}" quat="{quat}">',
            f'      <joint name="shoulder_{i}" type="hinge" axis="0 1 0" armature="{_f(params.I_m)}"/>',
            f'      <inertial pos="{_v(x_arm, 0.0, 0.0)}" mass="{_f(m_arm)}"'
            f' diaginertia="{_v(i_arm_axial, i_arm, i_arm)}"/>',
            f'      <geom type="capsule" fromto="0 0 0 {_f(la)} 0 0" size="{_f(rho)}"/>',
            f'      <geom type="capsule" fromto="{_v(la, -d, 0.0, la, d, 0.0)}" size="{_f(rho)}"/>',
        ]
        for suffix, sign in RODS:
            name = f"{i}{suffix}"
            lines += [
                f'      <body name="rod_{name}" pos="{_v(la, sign * d, 0.0)}">',
                f'        <joint name="swing_{name}" type="hinge" axis="0 1 0"/>',
                f'        <joint name="tilt_{name}" type="hinge" axis="1 0 0"/>',
                f'        <inertial pos="{_v(0.0, 0.0, -lb / 2.0)}" mass="{_f(m_rod)}"'
                f' diaginertia="{_v(i_rod, i_rod, i_rod_axial)}"/>',
                f'        <geom type="capsule" fromto="0 0 0 0 0 {_f(-lb)}" size="{_f(rho)}"/>',
                f'        <site name="rod_end_{name}" pos="{_v(0.0, 0.0, -lb)}"/>',
                '      </body>',
            ]
        lines.append('    </body>')
    lines += [
        # any position will do: DeltaMultibodyModel.assemble() places the platform by FK
        f'    <body name="platform" pos="{_v(0.0, 0.0, -lb)}">',
        '      <freejoint name="platform"/>',
        f'      <inertial pos="0 0 0" mass="{_f(m_plat)}" diaginertia="{_v(i_plat, i_plat, 2.0 * i_plat)}"/>',
        f'      <geom type="cylinder" size="{_v(r, rho)}"/>',
    ]
    for i, alpha in enumerate(ALPHA, start=1):
        ca, sa = math.cos(alpha), math.sin(alpha)
        for suffix, sign in RODS:
            # C_i + sign d w_i in the platform frame, w_i = (-sin alpha_i, cos alpha_i, 0)
            pos = _v(r * ca - sign * d * sa, r * sa + sign * d * ca, 0.0)
            lines.append(f'      <site name="pivot_{i}{suffix}" pos="{pos}"/>')
    lines += ['    </body>', '  </worldbody>', '  <equality>']
    for i in (1, 2, 3):
        for suffix, _ in RODS:
            lines.append(f'    <connect name="closure_{i}{suffix}" site1="rod_end_{i}{suffix}"'
                         f' site2="pivot_{i}{suffix}" solref="{solref}" solimp="{solimp}"/>')
    lines += ['  </equality>', '  <actuator>']
    for i in (1, 2, 3):
        lines.append(f'    <motor name="motor_{i}" joint="shoulder_{i}" gear="1" ctrllimited="false"/>')
    lines += ['  </actuator>', '</mujoco>', '']
    return "\n".join(lines)
