"""The fast paths compute the same floats as the plain ones, bit for bit (README, Speed).

The planner's grid look-up against evaluating the plan time by time, the vectorised forward
kinematics against the scalar pose, the written-out PID against pid_step, RK4 with the start
pose given against RK4 without, and the acceleration closures against the method-by-method
transcription they replace.
"""
import random
import struct

import numpy as np
import pytest

from components.closed_loop import ReferenceGrid
from components.parameters import RobotParameters
from components.pid import PIDGains, PIDState, pid_sampler, pid_step
from components.planner import PlannerSettings
from components.plant import ScalarModel


def bits(values) -> bytes:
    """The exact bits of a flat sequence of floats (== would let 0.0 and -0.0 pass as equal)."""
    values = [float(v) for v in values]
    return struct.pack(f"{len(values)}d", *values)


def flat(lists) -> list:
    return [v for part in lists for v in part]


STAR_GRID = [(PlannerSettings(), 0.0, 5e-4, 20000),
             (PlannerSettings(ends="paper", samples_per_segment=7, speed=0.05), 0.3, 1e-3, 3000),
             (PlannerSettings(feedforward="none", samples_per_segment=23), 1.0, 2e-4, 4000)]


@pytest.mark.parametrize("settings,start,step,steps", STAR_GRID)
def test_grid_look_up_equals_evaluating_the_plan_at_each_step(settings, start, step, steps):
    """Every step of the grid, the star's 20,000 among them: the row is lists(t) at the step's end."""
    reference = settings.plan(start)
    grid = ReferenceGrid.of(reference, start, step)
    for k in range(steps):
        t = start + k * step
        assert bits(grid.row(t, step)) == bits(flat(reference.lists(t + step))), f"k = {k}"


def test_grid_answers_only_on_its_grid_and_for_its_step():
    reference = PlannerSettings().plan()
    grid = ReferenceGrid.of(reference, 0.0, 5e-4)
    t = 0.0
    for _ in range(1000):          # a master that adds up its time drifts off the grid
        t += 5e-4
    assert t != 1000 * 5e-4 and grid.row(t, 5e-4) is None
    assert grid.row(1000 * 5e-4, 1e-3) is None          # another step size
    assert grid.row(-5e-4, 5e-4) is None                # before the start
    assert grid.row(float("nan"), 5e-4) is None
    assert grid.row(1000 * 5e-4, 5e-4) is not None


def test_plans_that_cannot_be_sampled_on_arrays_have_no_grid():
    assert ReferenceGrid.of(PlannerSettings(mode="cartesian").plan(), 0.0, 5e-4) is None
    assert ReferenceGrid.of(PlannerSettings(feedforward="gravity").plan(), 0.0, 5e-4) is None


def test_random_plans_sampled_on_arrays_equal_their_lists():
    rng = random.Random(5)
    for _ in range(4):
        waypoints = ";".join(",".join(f"{v:.4f}" for v in (rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1),
                                                             rng.uniform(-0.45, -0.35))) for _ in range(5))
        reference = PlannerSettings(waypoints=waypoints, samples_per_segment=rng.randint(2, 15)).plan()
        end = reference.joint.t_end
        times = np.sort([rng.uniform(-0.5, end + 0.5) for _ in range(500)] + [0.0, end])
        rows = reference.sample(times)
        for t, row in zip(times.tolist(), rows):
            assert bits(row) == bits(flat(reference.lists(t)))


@pytest.mark.parametrize("split", ["paper", "uniform_rod"])
def test_vectorised_positions_equal_the_scalar_pose(split):
    model = ScalarModel(RobotParameters(passive_link_split=split))
    theta = np.random.default_rng(3).uniform(-0.6, 1.2, (3000, 3))
    got = model.positions(theta)
    closed = 0
    for row, want in zip(theta, got):
        try:
            position = model.position(row)
        except ValueError:
            assert not np.all(np.isfinite(want))
            continue
        closed += 1
        assert bits(want) == bits(position)
    assert closed > 1000


@pytest.mark.parametrize("gains", [PIDGains(), PIDGains(Kp=(1.0, 2.0, 3.0), sample_time=1e-3),
                                   PIDGains(derivative_filter=2e-3), PIDGains(torque_limit=0.05)])
def test_pid_sampler_equals_pid_step(gains):
    sample, rng = pid_sampler(gains), np.random.default_rng(4)
    a = b = PIDState()
    for _ in range(2000):
        e, ff = rng.normal(0, 0.05, 3).tolist(), rng.normal(0, 0.5, 3).tolist()
        tau_a, a = pid_step(gains, a, e, ff)
        tau_b, b = sample(b, *e, *ff)
        assert bits(tau_a) == bits(tau_b)
        assert type(b) is PIDState and b.started == a.started
        assert bits(flat(a[:3])) == bits(flat(b[:3]))


def _reference_acceleration(model, th, w, tau):
    """The acceleration as it was written before the closures: _terms, then M and Cramer's rule."""
    S, jx, bias = model._terms(th, w)
    (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = jx
    meq, ieq, k = model._meq, model._ieq, model._k
    b0, b1, b2 = bias[0], bias[1], bias[2] + model._g
    r = (tau[0] + k * S[0][4] - meq * (j00 * b0 + j10 * b1 + j20 * b2),
         tau[1] + k * S[1][4] - meq * (j01 * b0 + j11 * b1 + j21 * b2),
         tau[2] + k * S[2][4] - meq * (j02 * b0 + j12 * b1 + j22 * b2))
    m00 = ieq + meq * (j00 * j00 + j10 * j10 + j20 * j20)
    m11 = ieq + meq * (j01 * j01 + j11 * j11 + j21 * j21)
    m22 = ieq + meq * (j02 * j02 + j12 * j12 + j22 * j22)
    m01 = meq * (j00 * j01 + j10 * j11 + j20 * j21)
    m02 = meq * (j00 * j02 + j10 * j12 + j20 * j22)
    m12 = meq * (j01 * j02 + j11 * j12 + j21 * j22)
    (a, b, c), (d, e, f), (g, h, kk) = (m00, m01, m02), (m01, m11, m12), (m02, m12, m22)
    A, B, C = e * kk - f * h, f * g - d * kk, d * h - e * g
    det = a * A + b * B + c * C
    return [(r[0] * A + r[1] * (c * h - b * kk) + r[2] * (b * f - c * e)) / det,
            (r[0] * B + r[1] * (a * kk - c * g) + r[2] * (c * d - a * f)) / det,
            (r[0] * C + r[1] * (b * g - a * h) + r[2] * (a * e - b * d)) / det]


def _reference_rk4(model, theta, omega, tau, h, substeps):
    """RK4 as it was written before the closures, on :func:`_reference_acceleration`."""
    (t0, t1, t2), (w0, w1, w2) = theta, omega
    dt = h / substeps
    half, sixth = 0.5 * dt, dt / 6.0
    acc = lambda th, w: _reference_acceleration(model, th, w, tau)  # noqa: E731
    for _ in range(substeps):
        a1 = acc((t0, t1, t2), (w0, w1, w2))
        v2 = (w0 + half * a1[0], w1 + half * a1[1], w2 + half * a1[2])
        a2 = acc((t0 + half * w0, t1 + half * w1, t2 + half * w2), v2)
        v3 = (w0 + half * a2[0], w1 + half * a2[1], w2 + half * a2[2])
        a3 = acc((t0 + half * v2[0], t1 + half * v2[1], t2 + half * v2[2]), v3)
        v4 = (w0 + dt * a3[0], w1 + dt * a3[1], w2 + dt * a3[2])
        a4 = acc((t0 + dt * v3[0], t1 + dt * v3[1], t2 + dt * v3[2]), v4)
        t0, t1, t2 = (t0 + sixth * (w0 + 2.0 * (v2[0] + v3[0]) + v4[0]),
                      t1 + sixth * (w1 + 2.0 * (v2[1] + v3[1]) + v4[1]),
                      t2 + sixth * (w2 + 2.0 * (v2[2] + v3[2]) + v4[2]))
        w0, w1, w2 = (w0 + sixth * (a1[0] + 2.0 * (a2[0] + a3[0]) + a4[0]),
                      w1 + sixth * (a1[1] + 2.0 * (a2[1] + a3[1]) + a4[1]),
                      w2 + sixth * (a1[2] + 2.0 * (a2[2] + a3[2]) + a4[2]))
    return [t0, t1, t2, w0, w1, w2]


@pytest.mark.parametrize("split", ["paper", "uniform_rod"])
def test_acceleration_and_rk4_closures_equal_the_method_by_method_model(split):
    model, rng = ScalarModel(RobotParameters(passive_link_split=split)), random.Random(2)
    checked = 0
    for n in range(3000):
        th = [0.17 + rng.uniform(-0.6, 0.8) for _ in range(3)]
        w, tau = [rng.uniform(-3, 3) for _ in range(3)], [rng.uniform(-2, 2) for _ in range(3)]
        try:
            want = _reference_acceleration(model, th, w, tau)
        except ValueError:
            with pytest.raises(ValueError):
                model.acceleration(th, w, tau)
            continue
        checked += 1
        assert bits(model.acceleration(th, w, tau)) == bits(want)
        assert bits(model.position(th)) == bits(model._fk(model._centres(th)))
        substeps = 1 + n % 3
        try:
            want = _reference_rk4(model, th, w, tau, 5e-4, substeps)
        except ValueError:
            continue
        assert bits(flat(model.rk4_step(th, w, tau, 5e-4, substeps))) == bits(want)
        assert bits(flat(model.rk4_step(th, w, tau, 5e-4, substeps, model.pose(th)))) == bits(want)
    assert checked > 2000


@pytest.mark.parametrize("split", ["paper", "uniform_rod"])
def test_rk4_and_acceleration_closures_equal_the_reference_where_values_are_zero(split):
    """The closures fold signs and reuse products (``q * (-bd)`` for ``(-q) * bd``, ``-z`` of an elbow for
    ``la * sin``): the same floats also where many of them are zeros of either sign: at rest, without
    torque, at zero and negative-zero angles, with rates and torques that are small whole numbers."""
    model, rng = ScalarModel(RobotParameters(passive_link_split=split)), random.Random(7)
    angles = [0.0, -0.0, 0.17135, -0.17135, 0.5, 1.0]
    checked = 0
    for n in range(1500):
        th = [rng.choice(angles) if rng.random() < 0.5 else rng.uniform(-0.4, 1.0) for _ in range(3)]
        w = [rng.choice([0.0, -0.0, 1.0, -1.0, 2.0]) for _ in range(3)]
        tau = [rng.choice([0.0, -0.0, 1.0, -1.0]) for _ in range(3)]
        try:
            want = _reference_acceleration(model, th, w, tau)
        except (ValueError, ZeroDivisionError):
            continue
        checked += 1
        assert bits(model.acceleration(th, w, tau)) == bits(want)
        substeps = 1 + n % 2
        try:
            want = _reference_rk4(model, th, w, tau, 5e-4, substeps)
        except (ValueError, ZeroDivisionError):
            continue
        assert bits(flat(model.rk4_step(th, w, tau, 5e-4, substeps))) == bits(want)
        assert bits(flat(model.rk4_step(th, w, tau, 5e-4, substeps, model.pose(th)))) == bits(want)
    assert checked > 1000


def _distance_on_3d_arrays(points, waypoints):
    """distance_to_polyline as it was written on (M, segments, 3) arrays: the reference for its fast form."""
    pts = np.asarray(points, float)[:, None, :]
    a = np.asarray(waypoints, float)[:-1][None]
    ab = np.diff(np.asarray(waypoints, float), axis=0)[None]
    u = np.clip(np.sum((pts - a) * ab, axis=-1) / np.sum(ab * ab, axis=-1), 0.0, 1.0)
    return np.min(np.linalg.norm(pts - (a + u[..., None] * ab), axis=-1), axis=1)


@pytest.mark.parametrize("seed", range(6))
def test_distance_to_polyline_equals_the_3d_array_form(seed):
    """Bit for bit, on random points and polylines (some points on segments, at waypoints, beyond the ends)
    and on the star's waypoints with points near its path."""
    from components.cartesian import distance_to_polyline, star_waypoints

    rng = np.random.default_rng(seed)
    waypoints = rng.normal(0, 0.1, (int(rng.integers(2, 14)), 3)) if seed else np.asarray(star_waypoints(), float)
    t = rng.uniform(-0.2, 1.2, (700, 1))
    i = rng.integers(0, len(waypoints) - 1, 700)
    points = waypoints[i] + t * (waypoints[i + 1] - waypoints[i]) + rng.normal(0, 1e-3, (700, 3)) * (t > 0.5)
    points[:20] = waypoints[rng.integers(0, len(waypoints), 20)]
    got, want = distance_to_polyline(points, waypoints), _distance_on_3d_arrays(points, waypoints)
    assert got.dtype == want.dtype and got.shape == want.shape
    assert got.tobytes() == want.tobytes()
