"""Seeded random planner settings, inside, near and outside the workspace, and some malformed ones.

Each case is (parameters for the planner, the text an error must contain if the case is refused,
or None when any reachability error will do). Shared by the components fuzz and the FMU fuzz so
the two can be compared case by case.
"""
import math

import numpy as np

KINDS = ("inside", "near", "outside", "malformed")


def _point(rng, kind):
    if kind == "inside":
        radius, z = rng.uniform(0.0, 0.12), rng.uniform(-0.55, -0.36)
    elif kind == "near":
        radius, z = rng.uniform(0.1, 0.35), rng.uniform(-0.72, -0.3)
    else:
        radius, z = rng.choice([(rng.uniform(0.5, 2.0), -0.45), (0.0, rng.uniform(-1.5, -0.75)),
                                (rng.uniform(0.0, 0.2), rng.uniform(0.0, 0.3))])
    angle = rng.uniform(0.0, 2.0 * math.pi)
    return [float(radius * math.cos(angle)), float(radius * math.sin(angle)), float(z)]


def case(rng):
    """One random case: (kind, parameters, needle)."""
    kind = KINDS[rng.choice(4, p=[0.5, 0.25, 0.15, 0.1])]
    count = int(rng.integers(2, 8))
    points = [_point(rng, "inside" if kind == "malformed" else kind) for _ in range(count)]
    if kind == "outside":   # one point out of reach among reachable ones
        points = [_point(rng, "inside") for _ in range(count)]
        points[int(rng.integers(count))] = _point(rng, "outside")
    params = {"waypoints": ";".join(",".join(repr(c) for c in p) for p in points),
              "speed": float(10 ** rng.uniform(-2, 0.5)), "acceleration": float(10 ** rng.uniform(-1, 1.5)),
              "samples_per_segment": int(rng.integers(1, 31)),
              "mode": "combined" if rng.random() < 0.6 else "cartesian"}
    needle = None
    if kind == "malformed":
        what = int(rng.integers(6))
        if what == 0:
            params["speed"], needle = -abs(params["speed"]), f"speed={-abs(params['speed'])!r}"
        elif what == 1:
            params["acceleration"], needle = 0.0, "acceleration=0.0"
        elif what == 2:
            params["samples_per_segment"], needle = 0, "samples_per_segment=0"
        elif what == 3:
            params["samples_per_segment"], needle = 10 ** 7, "samples_per_segment=10000000"
        elif what == 4:
            chunks = params["waypoints"].split(";")
            chunks[1] = "0.01,nan,-0.45"
            params["waypoints"], needle = ";".join(chunks), "waypoint 1 '0.01,nan,-0.45'"
        else:
            chunks = params["waypoints"].split(";")
            chunks.insert(1, chunks[0])
            params["waypoints"], needle = ";".join(chunks), "waypoints 0 and 1 coincide"
    return kind, params, needle


def cases(seed: int, count: int):
    rng = np.random.default_rng(seed)
    return [case(rng) for _ in range(count)]
