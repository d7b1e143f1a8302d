"""``delta-cosim serve`` without a browser: the token on every request, the folder nothing leaves, the address it
binds, a failing run's error in the page's state, and Ctrl-C. (The page in a real browser: test_serve_browser.py.)"""
import http.client
import shutil
import time
from pathlib import Path

import pytest

from orchestrator.tools.serve.gate import OutsideFolder, under
from orchestrator.tools.serve.page import Page
from orchestrator.tools.serve.runs import Runs
from tests.orchestrator.serve_helpers import Served, alive, descendants, wait_for


@pytest.fixture(scope="module")
def served(tmp_path_factory, fmu_paths):
    root = tmp_path_factory.mktemp("served")
    (root / "notes.txt").write_text("under the folder\n")
    server = Served(root, next(iter(fmu_paths.values())).parent)
    yield server
    server.stop()


def _get(served, path, headers=None, method="GET"):
    connection = http.client.HTTPConnection("127.0.0.1", served.port, timeout=20)
    connection.request(method, path, headers=headers or {})
    answer = connection.getresponse()
    body = answer.read()
    connection.close()
    return answer, body


def test_every_request_without_the_token_gets_403_websockets_included(served):
    for path in ("/", "/static/js/bokeh.min.js", "/files/notes.txt", f"/?token={served.token[:-1]}x"):
        assert _get(served, path)[0].status == 403, path
    upgrade = {"Connection": "Upgrade", "Upgrade": "websocket", "Sec-WebSocket-Version": "13",
               "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==", "Origin": served.base}
    assert _get(served, "/ws", upgrade)[0].status == 403
    assert _get(served, "/ws", {**upgrade, "Cookie": f"delta_cosim_token_{served.port}=wrong"})[0].status == 403
    other_port = {"Cookie": f"delta_cosim_token_{served.port + 1}={served.token}"}     # another server's cookie
    assert _get(served, "/", other_port)[0].status == 403


def test_the_token_in_the_query_sets_the_cookie_and_the_cookie_alone_then_admits(served):
    answer, body = _get(served, f"/?token={served.token}")
    assert answer.status == 200 and b"bokeh" in body
    cookie = answer.getheader("Set-Cookie")
    assert cookie.startswith(f"delta_cosim_token_{served.port}={served.token};") and "HttpOnly" in cookie
    page = _get(served, "/", {"Cookie": f"delta_cosim_token_{served.port}={served.token}"})[1]
    assert served.token.encode() not in page     # not in the session token Bokeh writes into the page either
    script = _get(served, "/static/js/bokeh.min.js", {"Cookie": f"delta_cosim_token_{served.port}={served.token}"})
    assert script[0].status == 200 and len(script[1]) > 100_000     # Bokeh's own script, from the package
    notes = _get(served, "/files/notes.txt", {"Cookie": f"delta_cosim_token_{served.port}={served.token}"})
    assert notes[0].status == 200 and notes[1] == b"under the folder\n"
    assert notes[0].getheader("Content-Security-Policy") == "sandbox"


def test_a_path_outside_the_folder_is_refused(served, tmp_path):
    cookie = {"Cookie": f"delta_cosim_token_{served.port}={served.token}"}
    for path in ("/files/..%2F..%2F..%2Fetc%2Fpasswd", "/files/%2Fetc%2Fpasswd", "/files/../../etc/passwd"):
        assert _get(served, path, cookie)[0].status in (403, 404), path
        assert b"root:" not in _get(served, path, cookie)[1]
    assert _get(served, "/files/..%2F..%2F..%2Fetc%2Fpasswd", cookie)[0].status == 403
    (tmp_path / "inside").mkdir()
    (tmp_path / "inside" / "away").symlink_to("/etc")
    for name in ("../x.toml", "/etc/passwd", "away/passwd", "inside/../../x"):
        with pytest.raises(OutsideFolder, match="outside"):
            under(tmp_path / "inside", name)
    assert under(tmp_path, "inside/../inside") == (tmp_path / "inside").resolve()


def test_the_page_refuses_a_system_or_plant_it_did_not_offer(tmp_path, fmu_paths):
    page = Page(Runs(tmp_path, str(next(iter(fmu_paths.values())).parent)), tmp_path)
    page.what.value = "../../etc/passwd"
    with pytest.raises(ValueError, match="not one of the systems offered"):
        page.request()
    page.what.value = page.what.options[0][0]
    page.plant.value = "/etc/passwd"
    with pytest.raises(ValueError, match="'/etc/passwd' is not one of the plants offered"):
        page.request()
    page.plant.value, page.stop.value = "", "-2"
    with pytest.raises(ValueError, match="'-2'"):
        page.request()
    page.stop.value = ""
    page.what.options = page.what.options + [("/etc/passwd", "x")]     # as a browser could rewrite them
    page.what.value = "/etc/passwd"
    with pytest.raises(ValueError, match="not one of the systems offered"):
        page.request()
    page.what.value, page.pace.value = page.what.options[0][0], "1e-12"
    with pytest.raises(ValueError, match="pace '1e-12' is not one of"):
        page.request()


def _listening(port: int) -> list:
    """The local addresses listening on ``port``, from /proc/net/tcp and tcp6."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if int(hex_port, 16) == port and state == "0A":
                found.append(address)
    return found


def test_the_port_is_bound_to_127_0_0_1_only(served):
    assert _listening(served.port) == ["0100007F"]      # 127.0.0.1, little-endian; nothing on IPv6 or 0.0.0.0


def test_another_host_is_warned_about(tmp_path, fmu_paths):
    server = Served(tmp_path, next(iter(fmu_paths.values())).parent, "--host", "0.0.0.0")
    try:
        assert _listening(server.port) == ["00000000"]
    finally:
        assert server.stop() == 0
    assert "warning: serving on 0.0.0.0" in server.process.stderr.read()


def test_a_failing_runs_error_reaches_the_pages_state_with_the_rows_up_to_it(tmp_path, fmu_paths, test_fmu):
    shutil.copy(test_fmu("reliability/nan_plant_fmu.py"), tmp_path / "NanPlant.fmu")
    runs = Runs(tmp_path, str(next(iter(fmu_paths.values())).parent))
    page = Page(runs, tmp_path)
    page.plant.value, page.stop.value = "NanPlant.fmu", "1"
    assert ("NanPlant.fmu", "NanPlant.fmu") in page.plant.options
    page._on_run()
    run = runs.current
    try:
        wait_for(lambda: (page.refresh(), not run.active)[1], 120, "the run to end")
    finally:
        runs.shutdown()
    assert run.state == "failed"
    assert "theta[2]" in run.error and "t = 0.1" in run.error, run.error
    assert 0.09 <= run.time < 0.1 + 1e-9
    assert "failed" in page.status.text and "theta[2]" in page.status.text
    assert {"results.csv", "error.txt"} <= set(run.files)
    assert "results.csv" in page.links.text
    assert run.folder.parent == (tmp_path / "out" / "serve").resolve()


def test_ctrl_c_with_no_run_leaves_no_process(tmp_path, fmu_paths):
    server = Served(tmp_path, next(iter(fmu_paths.values())).parent)
    under_it = descendants(server.process.pid)
    assert server.stop(30) == 0
    time.sleep(0.2)
    assert not any(alive(pid) for pid in under_it | {server.process.pid})


HOLDER = """
import sys, time
from orchestrator.tools.serve.runs import Runs
runs = Runs(sys.argv[1], sys.argv[2])
run = runs.start({"scenario": None, "stop_time": 60.0, "realtime": 1.0})
while run.state != "running":
    runs.poll(); time.sleep(0.05)
    if not run.active:
        print(-1, run.error, flush=True); sys.exit(1)
print(runs._process.pid, flush=True)
time.sleep(120)
"""


def test_a_server_killed_outright_leaves_no_run_behind(tmp_path, fmu_paths):
    import signal
    import subprocess
    import sys

    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(tmp_path), str(next(iter(fmu_paths.values())).parent)],
                              stdout=subprocess.PIPE, text=True, cwd=tmp_path,
                              env={"PYTHONPATH": str(Path(__file__).resolve().parents[2]), "PATH": "/usr/bin:/bin"})
    line = holder.stdout.readline()
    assert not line.startswith("-1"), line
    worker = int(line)
    under_it = descendants(worker) | {worker}
    holder.send_signal(signal.SIGKILL)
    holder.wait()
    wait_for(lambda: not any(alive(pid) for pid in under_it), 20, "the run's processes to end")
    metrics = tmp_path / "out" / "serve" / "1-star" / "metrics.json"
    wait_for(metrics.is_file, 5, "the stopped run's metrics.json")


def test_a_run_whose_process_is_killed_fails_saying_so(tmp_path, fmu_paths):
    import os
    import signal

    runs = Runs(tmp_path, str(next(iter(fmu_paths.values())).parent))
    try:
        run = runs.start({"scenario": None, "stop_time": 60.0, "realtime": 1.0})
        wait_for(lambda: (runs.poll(), run.state == "running")[1], 60, "the run to go")
        os.kill(runs._process.pid, signal.SIGKILL)
        wait_for(lambda: (runs.poll(), not run.active)[1], 10, "the run to end")
        assert run.state == "failed" and f"exit code {-signal.SIGKILL}" in run.error
    finally:
        runs.shutdown()


def test_a_trace_keeps_every_stride_th_row_however_the_rows_come():
    import numpy as np

    from orchestrator.tools.serve.traces import Trace

    for chunk in (1, 7, 171, 512):
        trace, k = Trace(["k"], width=100), np.arange(5000)
        for start in range(0, len(k), chunk):
            trace.add(k[start:start + chunk] * 0.1, k[start:start + chunk, None])
        kept = trace.column("k")
        assert 100 <= len(trace) <= 200 and kept[0] == 0
        assert set(np.diff(kept)) == {trace.stride}, chunk      # evenly spaced, at the stride
        assert np.allclose(trace.time, kept * 0.1)


def test_pause_holds_a_change_made_while_paused_is_set_at_once_and_resume_moves_the_pacer_on(tmp_path):
    import multiprocessing
    import threading

    from orchestrator.cosim.realtime import Pacer
    from orchestrator.tools.serve.steering import Steering, StopRequested

    ours, theirs = multiprocessing.Pipe()
    pacer = Pacer(5e-4, 1.0)
    pacer(0)
    start = pacer.start
    steering = Steering(theirs, tmp_path / "events.csv", pacer)
    ours.send(("pause",))
    threading.Timer(0.3, lambda: ours.send(("set", "controller", "Kp[1]", 90.0))).start()
    t0 = time.perf_counter()
    assert steering(16, 0.008) == [("controller", "Kp[1]", 90.0)]     # set while paused: handed over at once
    assert time.perf_counter() - t0 >= 0.25
    assert ours.recv() == ("paused", 0.008)
    threading.Timer(0.3, lambda: ours.send(("resume",))).start()
    assert steering(16, 0.008) == []                # asked again at the same point: held there until Resume
    assert ours.recv() == ("resumed", 0.008)
    assert pacer.start - start >= 0.5               # the pacer moved on by the time paused: no race to catch up
    steering.applied(0.008, "controller.Kp[1]", 75.0, 90.0)
    ours.send(("stop",))
    with pytest.raises(StopRequested):
        steering(17, 0.0085)                        # a paced run looks at every point
    steering.close()
    assert (tmp_path / "events.csv").read_text() == "time,variable,old,new\n0.008,controller.Kp[1],75.0,90.0\n"
