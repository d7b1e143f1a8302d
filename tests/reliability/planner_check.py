"""What a planned reference must satisfy, and what a refusal must say (shared by both fuzz tests)."""
import numpy as np

from components.kinematics import forward_kinematics


def check_reference(reference, robot, grid_points: int = 200) -> None:
    """Finite everywhere on a grid, and through every waypoint at its time (1e-9 m). Raises AssertionError."""
    plan = reference.cartesian
    for i, t in enumerate(plan.starts):
        r = reference(float(t))
        at = forward_kinematics(robot, r.theta)
        assert np.max(np.abs(at - plan.waypoints[i])) < 1e-9, (i, at, plan.waypoints[i])
    for t in np.linspace(plan.t_start - 0.1, plan.t_end + 0.1, grid_points):
        r = reference(float(t))
        for name in ("theta", "omega", "alpha", "position", "tau_ff"):
            assert np.all(np.isfinite(getattr(r, name))), (name, t)


def check_refusal(message: str, kind: str, needle) -> None:
    """A refusal names the offending value: the malformed value, or the waypoint out of reach."""
    if needle is not None:
        assert needle in message, (needle, message)
    else:
        assert kind in ("near", "outside"), f"a case of kind {kind!r} was refused: {message}"
        assert "out of reach" in message and "waypoint" in message, message
