"""The run's helper processes (results.csv's writer, the plots' drawer) are kept off the run's own core
while it goes, and the drawer gets every CPU back to draw (orchestrator.common.process.other_cpu: left
to itself, Linux wakes a helper on the core of the process that woke it)."""
import os

import pytest

from orchestrator.common.process import other_cpu
from orchestrator.outputs import plot_process
from orchestrator.outputs.results_writer import ResultsWriter


def test_the_other_cpu_is_the_next_allowed_one_and_there_is_none_on_one_cpu():
    assert other_cpu(0, {0, 1}) == 1
    assert other_cpu(1, {0, 1}) == 0
    assert other_cpu(5, {0, 2, 5}) == 0          # after the last, the first
    assert other_cpu(2, {0, 2, 5}) == 5
    assert other_cpu(7, {0, 2, 5}) == 5          # not running on an allowed one (it was just narrowed)
    assert other_cpu(3, {3}) is None
    assert other_cpu(0, set()) is None


def test_other_cpu_reads_where_this_process_runs():
    mine = os.sched_getaffinity(0)
    try:
        first = min(mine)
        os.sched_setaffinity(0, {first})
        assert other_cpu() is None               # one CPU: nowhere else to go
        if len(mine) < 2:
            pytest.skip("this machine has one CPU: no other to keep a helper on")
        second = sorted(mine)[1]
        os.sched_setaffinity(0, {first, second})
        found = other_cpu()
        assert found in {first, second}
        os.sched_setaffinity(0, {second})        # it runs on `second` now (moved before the call returns)
        assert other_cpu(allowed={first, second}) == first
        os.sched_setaffinity(0, {first})
        assert other_cpu(allowed={first, second}) == second
        os.sched_setaffinity(0, {first, second})
        assert other_cpu(allowed={first, second}) in {first, second}
    finally:
        os.sched_setaffinity(0, mine)


def _two_cpus():
    mine = os.sched_getaffinity(0)
    if len(mine) < 2:
        pytest.skip("this machine has one CPU: no other to keep a helper on")
    return mine, set(sorted(mine)[:2])


def test_the_csv_writer_runs_on_one_cpu_of_ours_and_all_of_it_is_written(tmp_path):
    import numpy as np

    mine, two = _two_cpus()
    try:
        os.sched_setaffinity(0, two)
        writer = ResultsWriter(tmp_path / "r.csv")
        writer.start(["a", "b"], 3, {})
        where = os.sched_getaffinity(writer.pid)
        writer.chunk(np.arange(4), np.arange(4) * 0.5, np.arange(8.0).reshape(4, 2))
        writer.finish(True)
    finally:
        os.sched_setaffinity(0, mine)
    assert len(where) == 1 and where <= two
    assert (tmp_path / "r.csv").read_text() == "time,a,b\n0.0,0.0,1.0\n0.5,2.0,3.0\n1.0,4.0,5.0\n1.5,6.0,7.0\n"


def test_a_csv_writer_of_a_run_on_one_cpu_stays_on_it(tmp_path):
    mine = os.sched_getaffinity(0)
    try:
        os.sched_setaffinity(0, {min(mine)})
        writer = ResultsWriter(tmp_path / "r.csv")
        writer.start(["a"], 1, {})
        where = os.sched_getaffinity(writer.pid)
        writer.finish(True)
    finally:
        os.sched_setaffinity(0, mine)
    assert where == {min(mine)}


def test_the_plot_process_runs_on_one_cpu_of_ours_until_it_is_given_every_one_back(tmp_path):
    mine, two = _two_cpus()
    try:
        os.sched_setaffinity(0, two)
        process = plot_process.PlotProcess()
        while_run_goes = os.sched_getaffinity(process.pid)
        process.unpin()
        to_draw = os.sched_getaffinity(process.pid)
        process.close()
    finally:
        os.sched_setaffinity(0, mine)
    assert len(while_run_goes) == 1 and while_run_goes <= two
    assert to_draw == two

