"""--realtime paces communication points to the wall clock and reports missed deadlines and lateness."""
import json
import time

import pytest

from orchestrator.cli import main
from orchestrator.cosim.realtime import Pacer


def test_a_second_paced_at_real_time_takes_at_least_a_second_and_reports_lateness(tmp_path, fmu_paths):
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    t0 = time.perf_counter()
    assert main(["run", "--realtime", "--stop-time", "1", "--out", str(tmp_path), "--fmu-dir", fmu_dir]) == 0
    assert time.perf_counter() - t0 >= 1.0
    realtime = json.loads((tmp_path / "metrics.json").read_text())["realtime"]
    assert realtime["factor"] == 1.0 and realtime["points"] == 2001
    assert 0 <= realtime["missed_deadlines"] <= 2000
    assert 0.0 <= realtime["lateness_mean_s"] <= realtime["lateness_max_s"]
    assert (realtime["missed_deadlines"] == 0) == (realtime["lateness_max_s"] == 0.0)


def test_twice_as_fast_takes_half_the_time(tmp_path, fmu_paths):
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    t0 = time.perf_counter()
    assert main(["run", "--realtime", "--realtime-factor", "2", "--stop-time", "1", "--out", str(tmp_path),
                 "--fmu-dir", fmu_dir]) == 0
    assert time.perf_counter() - t0 >= 0.5
    assert json.loads((tmp_path / "metrics.json").read_text())["realtime"]["factor"] == 2.0


class _Clock:
    """A clock the test moves: the test adds each point's work; sleeping moves it to the wake-up time."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now

    def sleep(self, seconds):
        self.now += max(seconds, 1e-6)       # sleep(0) yields: a microsecond passes


def test_pacer_waits_for_each_point_and_measures_the_lateness_of_the_late_ones():
    work = [0.2e-3, 0.7e-3, 0.1e-3, 1.6e-3, 0.1e-3, 0.1e-3]      # s per point at a 0.5 ms step
    clock = _Clock()
    pacer = Pacer(5e-4, 1.0, clock=clock, sleep=clock.sleep)
    starts = []
    for k, w in enumerate(work):
        pacer(k)
        starts.append(clock.now)
        clock.now += w
    pacer(len(work))
    # point 1 ends at 1.2 ms, 0.2 ms past the 1.0 ms at which point 2 is due; point 3 ends at 3.1 ms, so
    # points 4, 5 and 6 come 1.1, 0.7 and 0.3 ms late (due at 2.0, 2.5 and 3.0 ms); each late one starts at once
    assert starts == pytest.approx([0.0, 5e-4, 1.2e-3, 1.5e-3, 3.1e-3, 3.2e-3], abs=1e-5)
    report = pacer.report()
    assert report["missed_deadlines"] == 4 and report["points"] == 7
    assert report["lateness_max_s"] == pytest.approx(1.1e-3, abs=1e-5)
    assert report["lateness_mean_s"] == pytest.approx((0.2e-3 + 1.1e-3 + 0.7e-3 + 0.3e-3) / 4, abs=1e-5)
