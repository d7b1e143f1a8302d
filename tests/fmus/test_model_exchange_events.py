"""The master's Model Exchange importer (orchestrator/fmi/integration.py) on an FMU with all three kinds of event.

BouncingBall.fmu (bouncing_ball.c) has a state event (impact: the event indicator h
crosses 0), a time event (gravity g1 -> g2 at t_switch, announced by nextEventTime)
and a step event (fmi2CompletedIntegratorStep asks for event mode once an apex is
passed). Its motion is piecewise parabolic, so the reference is exact: impact times
from the quadratic of each flight, apex times where v = 0.

Accuracy expected: the master integrates with CVode at relative tolerance RTOL = 1e-8
(absolute: RTOL times the nominal 1), which keeps the local errors near 1e-8 m; over
2 s the height stays within STATE_TOL = 100 * RTOL = 1e-6 m of the exact one. An
event is located to within the error of its indicator over the speed at which the
indicator crosses zero: an impact to STATE_TOL / |v| (the slowest, 0.1 m/s: 1e-5 s),
an apex to the velocity error over g. After an impact found dt late the velocity is
off by up to (1 + e) g dt. Every event is seen at the first communication point after
it (master step H = 1 ms); the cases keep their events clear of the grid by more than
their timing error, so that point is unambiguous.
"""
import math
import re

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from bouncing_ball import GUID, build_bouncing_ball
from fmu_edit import copy_fmu
from fmus.toolchain import missing
from orchestrator.common.errors import FmuFileError
from orchestrator.cosim.master import CosimError, run
from orchestrator.system.scenario import parse_scenario

H = 1e-3         #: master step, s
STOP = 2.0       #: s
RTOL = 1e-8      #: CVode relative tolerance given in the scenario
STATE_TOL = 1e-6  #: m, and m/s before the first impact (100 * RTOL, see the module docstring)
DEFAULTS = dict(h0=1.0, v0=0.0, e=0.7, g1=9.81, g2=3.0, t_switch=0.3, v_rest=0.1, push=0.0)
#: the FMU's defaults: one impact and one apex in 2 s
AS_DECLARED = {}
#: twelve impacts, the last one at rest (no Zeno cascade); the time event between two communication points
MANY = dict(g2=20.0, t_switch=0.3004)
#: an input held at a constant value (it adds to the acceleration), set like a parameter before the run
PUSHED = dict(g2=20.0, t_switch=0.3004, push=4.0, h0=0.8, v0=1.5)
CASES = {"as_declared": AS_DECLARED, "many_bounces": MANY, "pushed": PUSHED}


@pytest.fixture(scope="module")
def ball(tmp_path_factory):
    reason = missing()
    if reason:
        pytest.skip(reason)
    return build_bouncing_ball(tmp_path_factory.mktemp("bouncing_ball"))


def scenario(path, **parameters):
    return parse_scenario({"master": {"stop_time": STOP, "step_size": H},
                           "fmus": {"ball": {"fmu": str(path), "interface": "model_exchange", "tolerance": RTOL,
                                             "parameters": parameters}}})


class Exact:
    """The exact motion: free flights (t0 s, h0 m, v0 m/s, a m/s^2), impact times (s) and speeds (m/s),
    apex times (s), the time it comes to rest (s, or None)."""

    def __init__(self, h0, v0, e, g1, g2, t_switch, v_rest, push, stop=STOP):
        self.flights, self.impacts, self.speeds, self.apexes, self.rest = [], [], [], [], None
        t, h, v, g, switched = 0.0, h0, v0, g1, False
        while t < stop:
            a = push - g
            assert a < 0, "the reference assumes the ball always falls back"
            self.flights.append((t, h, v, a))
            s = math.sqrt(v * v - 2 * a * h)
            tau = (v + s) / -a if v >= 0 else 2 * h / (s - v)   # no cancellation either way
            if not switched and t < t_switch <= t + tau:         # the time event comes first
                dt = t_switch - t
                if v > 0 and v / -a < dt:
                    self.apexes.append(t + v / -a)
                t, h, v, g, switched = t_switch, h + v * dt + a * dt * dt / 2, v + a * dt, g2, True
                continue
            if v > 0:
                self.apexes.append(t + v / -a)
            t, rebound = t + tau, -e * (v + a * tau)
            self.impacts.append(t)
            self.speeds.append(-(v + a * tau))
            if rebound < v_rest:
                self.rest = t
                self.flights.append((t, 0.0, 0.0, 0.0))
                break
            h, v = 0.0, rebound
        self.speeds = [x for x, t in zip(self.speeds, self.impacts) if t <= stop]
        self.impacts = [x for x in self.impacts if x <= stop]
        self.apexes = [x for x in self.apexes if x <= stop]
        self.g_max = max(g1, g2) - push     #: the largest downward acceleration, m/s^2
        self.g_min = min(g1, g2) - push     #: the smallest, m/s^2

    def impact_tolerances(self):
        """How late or early each impact may be found, s: the height tolerance over the impact speed."""
        return [STATE_TOL / v for v in self.speeds]

    def velocity_tolerance(self, times):
        """m/s at ``times``: STATE_TOL, plus (1 + e) g dt <= 2 g dt after an impact found dt off."""
        dt = np.concatenate([[0.0], self.impact_tolerances()])[np.searchsorted(self.impacts, times, side="right")]
        return STATE_TOL + 2 * self.g_max * dt

    def apex_tolerances(self):
        """How late or early each apex may be found, s: the velocity tolerance there over g."""
        return list(self.velocity_tolerance(np.array(self.apexes)) / self.g_min)

    def state(self, times):
        starts = np.array([f[0] for f in self.flights])
        i = np.searchsorted(starts, times, side="right") - 1
        t0, h0, v0, a = (np.array([f[k] for f in self.flights])[i] for k in range(4))
        tau = times - t0
        return h0 + v0 * tau + a * tau ** 2 / 2, v0 + a * tau


def exact(**parameters):
    return Exact(**{**DEFAULTS, **parameters})


def counted_at(results, column):
    """Times of the rows at which an Integer output went up by one (each increment once)."""
    n = results.column(f"ball.{column}")
    assert np.all(np.diff(n) >= 0) and np.all(n == np.round(n))
    return [results.time[k] for k in range(1, len(n)) for _ in range(int(n[k] - n[k - 1]))]


def first_points_after(times):
    """The communication point at or after each time: where the master first sees an event."""
    return [math.ceil(t / H - 1e-9) * H for t in times]


def assert_clear_of_the_grid(times, tolerances):
    """An event within its timing error of a communication point could be seen on either side of it."""
    for t, tol in zip(times, tolerances):
        assert abs(t / H - round(t / H)) * H > 2 * tol, f"event at {t} s is within 2 x {tol:.1e} s of the grid"


def test_validation_is_clean(ball):
    assert validate_fmu(str(ball)) == []


@pytest.mark.parametrize("case", CASES)
def test_states_and_impacts_equal_the_exact_motion(ball, case):
    params = CASES[case]
    ref = exact(**params)
    assert_clear_of_the_grid(ref.impacts, ref.impact_tolerances())
    res = run(scenario(ball, **params), {})
    assert res.complete and res.time[-1] == pytest.approx(STOP)
    h, v = res.column("ball.h"), res.column("ball.v")
    h_exact, v_exact = ref.state(res.time)
    assert np.max(np.abs(h - h_exact)) < STATE_TOL
    assert np.all(np.abs(v - v_exact) < ref.velocity_tolerance(res.time))
    assert np.all(h >= -STATE_TOL)
    # each impact counted at the first communication point after it
    assert counted_at(res, "bounces") == pytest.approx(first_points_after(ref.impacts), abs=1e-12)
    # the impact time itself, from (h, v) at that point: h = v tau + g tau^2 / 2 since the impact
    assert ref.impacts[0] > {**DEFAULTS, **params}["t_switch"]
    g = {**DEFAULTS, **params}["g2"] - {**DEFAULTS, **params}["push"]
    for t_impact, tol in zip(ref.impacts, ref.impact_tolerances()):
        if t_impact == ref.rest:
            continue
        k = int(np.searchsorted(res.time, t_impact))
        tau = (-v[k] + math.sqrt(v[k] ** 2 + 2 * g * h[k])) / g
        assert res.time[k] - tau == pytest.approx(t_impact, abs=tol)


def test_the_ball_comes_to_rest_instead_of_bouncing_forever(ball):
    ref = exact(**MANY)
    assert ref.rest is not None and ref.rest < STOP - 0.1 and len(ref.impacts) == 12 and len(ref.apexes) == 11
    res = run(scenario(ball, **MANY), {})
    after = res.time > ref.rest + H
    assert np.all(res.column("ball.h")[after] == 0) and np.all(res.column("ball.v")[after] == 0)
    assert res.column("ball.bounces")[-1] == len(ref.impacts)


#: t_switch (s), h0 (m): on a communication point; between two; on the point k = 1026, where the master's
#: t_1025 + H rounds to 1 ulp short of t_switch, so the step ends just before the time event
SWITCHES = {"on_the_grid": (0.3, 1.0), "between": (0.3004, 1.0), "an_ulp_short": (1.026, 10.0)}


@pytest.mark.parametrize("switch", SWITCHES)
def test_the_time_event_takes_effect_at_t_switch(ball, switch):
    """The velocity is a straight line of slope -g1 before t_switch and -g2 after: the lines meet at t_switch.
    Handled at the next communication point instead, they would meet up to H = 1 ms later."""
    t_switch, h0 = SWITCHES[switch]
    if switch == "an_ulp_short":
        assert 1025 * H + H < t_switch <= 1026 * H
    params = dict(MANY, t_switch=t_switch, h0=h0)
    ref = exact(**params)
    assert ref.impacts[0] > t_switch + 0.05
    res = run(scenario(ball, **params), {})
    t, v = res.time, res.column("ball.v")
    before = (t > 0.05) & (t < t_switch - H / 2)
    after = (t > t_switch + H / 2) & (t < ref.impacts[0])
    (a1, b1), (a2, b2) = np.polyfit(t[before], v[before], 1), np.polyfit(t[after], v[after], 1)
    assert a1 == pytest.approx(-DEFAULTS["g1"], rel=1e-6) and a2 == pytest.approx(-MANY["g2"], rel=1e-6)
    assert (b2 - b1) / (a1 - a2) == pytest.approx(t_switch, abs=1e-6)   # the lines' error ~ RTOL / 10 m/s^2


@pytest.mark.parametrize("case", CASES)
def test_step_events_count_the_apexes(ball, case):
    ref = exact(**CASES[case])
    assert_clear_of_the_grid(ref.apexes, ref.apex_tolerances())
    assert ref.apexes
    res = run(scenario(ball, **CASES[case]), {})
    assert counted_at(res, "apexes") == pytest.approx(first_points_after(ref.apexes), abs=1e-12)


@pytest.mark.parametrize("case", CASES)
def test_fmpy_simulate_fmu_agrees(ball, case):
    """fmpy's own Model Exchange loop (fmpy.simulation.simulateME) is a second, independent importer."""
    params = CASES[case]
    ours = run(scenario(ball, **params), {})
    theirs = simulate_fmu(str(ball), fmi_type="ModelExchange", start_time=0.0, stop_time=STOP, output_interval=H,
                          relative_tolerance=RTOL, record_events=False, start_values=params,
                          output=["h", "v", "bounces", "apexes"])
    assert len(theirs) == len(ours.time)
    assert np.allclose(theirs["time"], ours.time, rtol=0, atol=1e-12)
    ref = exact(**params)
    assert np.max(np.abs(theirs["h"] - ours.column("ball.h"))) < 10 * RTOL    # one solver, one tolerance
    assert np.all(np.abs(theirs["v"] - ours.column("ball.v")) < ref.velocity_tolerance(ours.time))
    for name in ("bounces", "apexes"):
        assert np.array_equal(theirs[name], ours.column(f"ball.{name}"))


def reported_time(message: str) -> float:
    return float(re.search(r"at t = ([-+0-9.e]+) s", message).group(1))


def test_failing_derivatives_are_an_error_naming_the_call_and_time(ball):
    with pytest.raises(CosimError) as err:
        run(scenario(ball, error_time=0.5), {})
    message = str(err.value)
    assert "FMU 'ball'" in message and "CVode" in message and "fmi2GetDerivatives" in message
    # the time at which CVode asked for the derivatives (within its own step, which may reach past
    # the communication point), and the FMU's own message
    assert 0.5 <= reported_time(message) <= 0.6 and "error_time = 0.5 s" in message
    kept = err.value.results
    assert not kept.complete and kept.time[-1] < 0.5


def test_a_nan_derivative_stops_the_integration_with_the_time(ball):
    with pytest.raises(CosimError) as err:
        run(scenario(ball, nan_time=0.5), {})
    message = str(err.value)
    assert "FMU 'ball'" in message and "CVode" in message
    assert 0.5 - H <= reported_time(message) <= 0.5 + H
    assert np.all(np.isfinite(err.value.results.data)) and err.value.results.time[-1] < 0.5 + H


def test_a_request_to_terminate_ends_the_run_at_its_time(ball):
    """terminateSimulation from the event update ends the run there: not a failure, a last row at the
    event time (the third impact) holding the FMU's values after it, everything before it kept."""
    ref = exact(**MANY)
    res = run(scenario(ball, max_bounces=3, **MANY), {})
    assert res.complete and res.stopped_by["fmu"] == "ball"
    assert res.stopped_by["time"] == pytest.approx(ref.impacts[2], abs=1e-7)
    assert res.time[-1] == res.stopped_by["time"] and res.time[-2] < ref.impacts[2] <= res.time[-2] + 1e-3
    assert res.column("ball.bounces")[-2] == 2 and res.column("ball.bounces")[-1] == 3


def test_a_wrong_guid_is_refused_by_the_fmu_at_instantiation(ball, tmp_path):
    other = copy_fmu(ball, tmp_path / "BouncingBall.fmu",
                     edit=lambda root: root.set("guid", "{00000000-0000-0000-0000-000000000000}"))
    with pytest.raises(FmuFileError) as err:       # an FMU that cannot be instantiated: one line, exit 2
        run(scenario(other), {})
    message = str(err.value)
    assert len(message.splitlines()) == 1 and str(other) in message
    assert "fmi2Instantiate" in message and "wrong GUID {00000000-0000-0000-0000-000000000000}" in message
    assert GUID in message
