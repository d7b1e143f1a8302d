"""Cartesian planner: straight segments timed by LSPB (paper eqs. 23-27).

Each segment p_i -> p_{i+1} is p = p_i + lambda (p_{i+1} - p_i) (eq. 23-24), with
lambda(s) a linear segment with parabolic blends in normalised time s = t / T_i.
Each segment starts and stops at rest (velocity continuous, acceleration jumps at
every blend: the shock the joint-space spline removes). Positions in m, time in
s, speed in m/s, acceleration in m/s^2; frames as in paper-notes.md.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from .parameters import ParameterError


def lspb_blend_fraction(length: float, speed: float, accel: float):
    """Segment duration T_i (s) and normalised blend time s_p = T_p / T_i (eqs. 25-26).

    T_p = v / a, L_p = a T_p^2 / 2, T_i = 2 T_p + (L_i - 2 L_p) / v; when
    L_i < 2 L_p there is no cruise (triangular profile): T_p = sqrt(L_i / a), T_i = 2 T_p.
    """
    t_p = speed / accel
    l_p = 0.5 * accel * t_p ** 2
    if length >= 2.0 * l_p:
        duration = 2.0 * t_p + (length - 2.0 * l_p) / speed
    else:
        t_p = math.sqrt(length / accel)
        duration = 2.0 * t_p
    return duration, t_p / duration


def lspb(s, s_p):
    """Normalised factor lambda(s) and its derivatives d/ds, d2/ds2 for s in [0, 1] (eq. 27).

    Eq. 27's third piece is printed wrong; with a_s = 1 / (s_p (1 - s_p)):
    lambda = a_s s^2 / 2 on [0, s_p]; a_s s_p^2 / 2 + a_s s_p (s - s_p) on [s_p, 1 - s_p];
    1 - a_s (1 - s)^2 / 2 on [1 - s_p, 1], so lambda(1) = 1 exactly.
    ``s`` may be a float or an array; it is clipped to [0, 1].
    """
    if isinstance(s, float) and isinstance(s_p, float):   # the per-step path: no array overhead
        s = min(max(s, 0.0), 1.0)
        a_s = 1.0 / (s_p * (1.0 - s_p))
        if s <= s_p:
            return 0.5 * a_s * s * s, a_s * s, a_s
        if s >= 1.0 - s_p:
            return 1.0 - 0.5 * a_s * (1.0 - s) ** 2, a_s * (1.0 - s), -a_s
        return a_s * s_p * (s - 0.5 * s_p), a_s * s_p, 0.0
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    a_s = 1.0 / (s_p * (1.0 - s_p))
    acc = s <= s_p
    dec = s >= 1.0 - s_p
    lam = np.where(acc, 0.5 * a_s * s * s,
                   np.where(dec, 1.0 - 0.5 * a_s * (1.0 - s) ** 2, a_s * s_p * (s - 0.5 * s_p)))
    dlam = np.where(acc, a_s * s, np.where(dec, a_s * (1.0 - s), a_s * s_p))
    ddlam = np.where(acc, a_s, np.where(dec, -a_s, 0.0))
    if np.ndim(lam) == 0:
        return float(lam), float(dlam), float(ddlam)
    return lam, dlam, ddlam


@dataclass(frozen=True)
class CartesianPlan:
    """A planned sequence of LSPB straight segments, evaluated at any time t (s).

    Build with :meth:`plan`. Before ``t_start`` and after the end it holds still.
    """

    waypoints: np.ndarray        #: (N, 3) waypoints, m
    speed: float                 #: cruise speed v, m/s
    accel: float                 #: blend acceleration a, m/s^2
    durations: np.ndarray        #: (N-1,) segment durations T_i, s
    blend_fractions: np.ndarray  #: (N-1,) normalised blend times s_p
    starts: np.ndarray           #: (N,) segment start times (last: end of plan), s
    t_start: float = 0.0         #: time of the first waypoint, s

    @classmethod
    def plan(cls, waypoints, speed: float, accel: float, t_start: float = 0.0) -> "CartesianPlan":
        """Plan LSPB segments through ``waypoints`` (N >= 2 points in m) at speed v and accel a."""
        pts = np.asarray(waypoints, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ParameterError(f"waypoints must be an (N, 3) array of points in m, got shape {pts.shape}")
        if len(pts) < 2:
            raise ParameterError(f"at least 2 waypoints are needed, got {len(pts)}")
        if not np.all(np.isfinite(pts)):
            bad = int(np.argwhere(~np.all(np.isfinite(pts), axis=1))[0, 0])
            raise ParameterError(f"waypoint {bad} {pts[bad].tolist()} is not finite")
        for name, value in (("speed", speed), ("acceleration", accel)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ParameterError(f"{name}={value!r} must be a finite number > 0")
        lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        for i, length in enumerate(lengths):
            if length <= 1e-12:
                raise ParameterError(
                    f"waypoints {i} and {i + 1} coincide at {pts[i].tolist()} m: a segment needs a length > 0")
        timing = [lspb_blend_fraction(float(length), float(speed), float(accel)) for length in lengths]
        durations = np.array([d for d, _ in timing])
        starts = t_start + np.concatenate(([0.0], np.cumsum(durations)))
        return cls(pts, float(speed), float(accel), durations, np.array([s for _, s in timing]),
                   starts, float(t_start))

    @property
    def t_end(self) -> float:
        """Time at which the last waypoint is reached, s."""
        return float(self.starts[-1])

    def _segment(self, t: float):
        i = bisect.bisect_right(self.starts, t) - 1
        return min(max(i, 0), len(self.durations) - 1)

    def evaluate(self, t: float):
        """Position (m), velocity (m/s) and acceleration (m/s^2) at time t (s), each shape (3,)."""
        i = self._segment(t)
        T = float(self.durations[i])
        s = float((t - self.starts[i]) / T)
        if s <= 0.0 or s >= 1.0:
            p = self.waypoints[i] if s <= 0.0 else self.waypoints[i + 1]
            return p.copy(), np.zeros(3), np.zeros(3)
        lam, dlam, ddlam = lspb(s, float(self.blend_fractions[i]))
        delta = self.waypoints[i + 1] - self.waypoints[i]
        return self.waypoints[i] + lam * delta, (dlam / T) * delta, (ddlam / T ** 2) * delta

    def positions(self, times) -> np.ndarray:
        """Positions (m) at an array of times (s), shape (len(times), 3)."""
        return np.array([self.evaluate(float(t))[0] for t in np.ravel(times)])

    def interpolation_points(self, n: int):
        """The n interpolation points per segment, s = k/n, k = 0..n (eq. 27).

        Shared segment ends are kept once. Returns (times s, points m, segment index),
        with shapes (M,), (M, 3), (M,), M = n (N-1) + 1.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ParameterError(f"samples per segment n={n!r} must be an integer >= 1")
        s = np.arange(1, n + 1) / n                                   # (n,)
        lam, _, _ = lspb(s[None, :], self.blend_fractions[:, None])  # (segments, n)
        a, delta = self.waypoints[:-1], np.diff(self.waypoints, axis=0)
        pts = a[:, None, :] + lam[..., None] * delta[:, None, :]
        pts[:, -1] = self.waypoints[1:]  # exact at the waypoints, not up to round-off
        times = self.starts[:-1, None] + s[None, :] * self.durations[:, None]
        times[:, -1] = self.starts[1:]
        times = np.concatenate(([self.starts[0]], times.ravel()))
        points = np.concatenate((self.waypoints[:1], pts.reshape(-1, 3)))
        seg = np.concatenate(([0], np.repeat(np.arange(len(self.durations)), n)))
        return times, points, seg


def star_waypoints(centre=(0.0, 0.0, -0.45), outer_radius: float = 0.10,
                   inner_ratio: float = 0.381966, first_angle_deg: float = 90.0) -> np.ndarray:
    """The paper's five-pointed star: 11 points (closed), m (paper-notes.md, section 4).

    Outer and inner vertices alternate every 36 deg counter-clockwise from
    ``first_angle_deg`` (an outer vertex), in the plane z = centre[2].
    """
    c = np.asarray(centre, dtype=float)
    k = np.arange(11)
    radius = np.where(k % 2 == 0, outer_radius, outer_radius * inner_ratio)
    ang = np.radians(first_angle_deg + 36.0 * k)
    pts = np.stack([c[0] + radius * np.cos(ang), c[1] + radius * np.sin(ang), np.full(11, c[2])], axis=1)
    pts[-1] = pts[0]
    return pts


def parse_waypoints(text: str) -> np.ndarray:
    """Parse "x,y,z;x,y,z;..." (m) into an (N, 3) array; empty text gives the paper's star.

    Raises ParameterError naming the malformed entry.
    """
    text = (text or "").strip()
    if not text:
        return star_waypoints()
    points = []
    for i, chunk in enumerate(text.split(";")):
        chunk = chunk.strip()
        if not chunk and i == len(text.split(";")) - 1:
            continue  # a trailing ';'
        parts = chunk.split(",")
        try:
            values = [float(v) for v in parts]
        except ValueError:
            raise ParameterError(f"waypoint {i} {chunk!r} is not three numbers 'x,y,z' in m") from None
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise ParameterError(f"waypoint {i} {chunk!r} must be three finite numbers 'x,y,z' in m")
        points.append(values)
    return np.array(points)


def format_waypoints(points) -> str:
    """Inverse of :func:`parse_waypoints` ("x,y,z;..." with 17 significant digits)."""
    return ";".join(",".join(f"{float(c):.17g}" for c in p) for p in np.asarray(points, float))


def distance_to_polyline(points, waypoints) -> np.ndarray:
    """Distance (m) of each point (M, 3) to the nearest segment of the polyline (N, 3).

    Coordinate by coordinate on (M, segments) arrays: the projection u = clip((p - a).ab / ab.ab, 0, 1) and
    the norm of p - (a + u ab), each sum of three terms added left to right, the order of numpy's sum (and
    norm) over an axis of three, so the same floats as on (M, segments, 3) arrays, about twice as fast (the
    metrics take it of every row of a run; tests/components/test_fast_paths.py)."""
    pts = np.asarray(points, float)
    w = np.asarray(waypoints, float)
    a, ab = w[:-1], np.diff(w, axis=0)
    px, py, pz = pts[:, 0:1], pts[:, 1:2], pts[:, 2:3]
    ax, ay, az = a[:, 0], a[:, 1], a[:, 2]
    bx, by, bz = ab[:, 0], ab[:, 1], ab[:, 2]
    u = np.clip((((px - ax) * bx + (py - ay) * by) + (pz - az) * bz) / ((bx * bx + by * by) + bz * bz), 0.0, 1.0)
    dx, dy, dz = px - (ax + u * bx), py - (ay + u * by), pz - (az + u * bz)
    return np.min(np.sqrt((dx * dx + dy * dy) + dz * dz), axis=1)
