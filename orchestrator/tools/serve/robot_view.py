"""The robot drawn from the plant's outputs: seen from above (the platform's path over the reference path), and
its three arms and links in an oblique 3-D projection. Bokeh figures and their data; the geometry is Table 1's
(:func:`components.kinematics.skeleton`), since a plant FMU does not say its own.
"""
from __future__ import annotations

import math

import numpy as np

AZIMUTH, ELEVATION = math.radians(30.0), math.radians(25.0)
"""The 3-D view's direction: turned 30 degrees about z, looking 25 degrees down."""
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")
"""The page's line colours, in turn (matplotlib's first six)."""
COLOURS = PALETTE[:3]
"""Joints 1, 2, 3."""


def project(points) -> tuple:
    """(u, v): the screen coordinates (m) of ``points`` (..., 3) in the base frame (m), z up."""
    p = np.asarray(points, dtype=float)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    u = x * math.cos(AZIMUTH) - y * math.sin(AZIMUTH)
    depth = x * math.sin(AZIMUTH) + y * math.cos(AZIMUTH)
    return u, z * math.cos(ELEVATION) + depth * math.sin(ELEVATION)


def pose_lines(theta, p) -> dict:
    """{"xs": [...], "ys": [...], "colour": [...]} of the robot at joint angles ``theta`` (rad) and platform centre
    ``p`` (m), projected: the base and platform triangles, each upper arm and each link."""
    from components.kinematics import skeleton
    from components.parameters import RobotParameters

    shoulders, elbows, joints = skeleton(RobotParameters(), theta, p)
    lines = [np.vstack([shoulders, shoulders[:1]]), np.vstack([joints, joints[:1]])]
    colours = ["#555555", "#555555"]
    for i in range(3):
        lines += [np.vstack([shoulders[i], elbows[i]]), np.vstack([elbows[i], joints[i]])]
        colours += [COLOURS[i], COLOURS[i]]
    xs, ys = zip(*(project(line) for line in lines))
    return {"xs": [list(x) for x in xs], "ys": [list(y) for y in ys], "colour": colours}


def figures(live, width: int = 420):
    """(top view, 3-D view, their own sources): the paths drawn from ``live``'s columns ``x_ref``, ``y_ref``, ``x``,
    ``y`` (m) and ``u``, ``v`` (the platform's path, :func:`project`); the sources ``now`` (the platform's last
    point) and ``pose`` (:func:`pose_lines`), small, replaced at each refresh."""
    from bokeh.models import ColumnDataSource
    from bokeh.plotting import figure

    now = ColumnDataSource({"x": [], "y": []})
    top = figure(title="From above (m): the platform, red; the reference, dashed", width=width, height=width,
                 match_aspect=True, x_axis_label="x [m]", y_axis_label="y [m]", tools="pan,wheel_zoom,reset")
    top.line("x_ref", "y_ref", source=live, line_dash="dashed", color="#888888")
    top.line("x", "y", source=live, color="#d62728")
    top.scatter("x", "y", source=now, size=9, color="#d62728")
    pose = ColumnDataSource({"xs": [], "ys": [], "colour": []})
    view = figure(title="The arms and links (3-D, Table 1's geometry)", width=width, height=width,
                  match_aspect=True, tools="pan,wheel_zoom,reset", x_axis_label="m", y_axis_label="m")
    view.multi_line("xs", "ys", source=pose, line_color="colour", line_width=3)
    view.line("u", "v", source=live, color="#d62728", alpha=0.6)
    return top, view, {"now": now, "pose": pose}
