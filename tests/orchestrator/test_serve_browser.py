"""``delta-cosim serve`` in a real browser: Debian's Chromium driven by Playwright (``executable_path``; CI installs
both). One server and one page for the module, as a user has them: load, Run, Pause, Resume, a Kp change, the end,
then Ctrl-C during a second run. Every request the page makes is recorded."""
import csv
import json
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from orchestrator.cli import main
from tests.orchestrator.serve_helpers import Served, alive, descendants, wait_for

CHROMIUM = os.environ.get("CHROMIUM", shutil.which("chromium") or "/usr/bin/chromium")
SCREENSHOT = os.environ.get("SERVE_SCREENSHOT")
"""Where the mid-run screenshot goes (docs/img/serve_star.png is made so); default: the test's folder."""
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"]
"""Root needs no sandbox; the rest keep Chromium's own connections (updates, sync) from trying a closed network."""
STOP_TIME, PACE = 10.0, "1"         # s: the whole star at real time, so that Pause and Resume land mid-run


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    if not Path(CHROMIUM).is_file():
        raise AssertionError(f"no Chromium at {CHROMIUM}: apt-get install -y chromium (.ci/run does), or set "
                             f"CHROMIUM to one")
    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield chromium
        chromium.close()


@pytest.fixture(scope="module")
def session(tmp_path_factory, fmu_paths, browser):
    root = tmp_path_factory.mktemp("served")
    server = Served(root, next(iter(fmu_paths.values())).parent)
    page = browser.new_page(viewport={"width": 1400, "height": 1150})
    requests = []
    page.on("request", lambda request: requests.append(request.url))
    page.goto(server.url)
    page.get_by_role("button", name="Run").wait_for()
    yield server, page, requests
    page.close()
    server.stop()


def _model(page, name, field="value"):
    return page.evaluate(f"Bokeh.documents[0].get_model_by_name({name!r}).{field}")


def _set(page, name, value):
    page.evaluate(f"Bokeh.documents[0].get_model_by_name({name!r}).value = {json.dumps(value)}")


def _rows(page) -> int:
    return _model(page, "live", "data.t.length")


def _status(page) -> str:
    """The status line as the page holds it (its Div's text, drawn in a shadow root)."""
    return _model(page, "status", "text")


def _read_csv(path):
    with open(path) as f:
        reader = csv.reader(f)
        names = next(reader)
        return names, np.array([[float(x) for x in row] for row in reader])


def test_the_page_loads_with_the_token_and_a_page_without_it_is_403(session, browser):
    server, page, _ = session
    other = browser.new_page()
    assert other.goto(server.base + "/").status == 403
    other.close()
    assert page.goto(server.url).status == 200      # (the fixture loaded it first: again, as a reload)
    page.get_by_role("button", name="Run").wait_for()
    assert "the paper's star" in str(_model(page, "what", "options"))


def test_run_pause_resume_a_kp_change_and_the_metrics_of_the_run_folder(session, tmp_path):
    server, page, _ = session
    _set(page, "stop", str(STOP_TIME))
    _set(page, "pace", PACE)
    page.get_by_role("button", name="Run").click()
    wait_for(lambda: _rows(page) > 50, 60, "rows on the page")
    before = _rows(page)
    wait_for(lambda: _rows(page) > before, 5, "the plot's data to grow")
    page.get_by_role("button", name="Pause").click()
    wait_for(lambda: "paused" in _status(page), 10, f"the run to pause: {_status(page)}")
    held = _rows(page)
    time.sleep(1.0)
    assert _rows(page) == held
    kp = page.locator(".gain-Kp-1 input")
    kp.fill("300")
    kp.press("Enter")
    events = server.root / "out" / "serve" / "1-star" / "events.csv"
    page.get_by_role("button", name="Resume").click()
    wait_for(lambda: _rows(page) > held, 10, "the plot's data to grow again")
    wait_for(lambda: len(events.read_text().splitlines()) > 1, 10, "the Kp change in events.csv")
    wait_for(lambda: _model(page, "live", "data.t.at(-1)") > 4.0, 20, "the star half drawn")
    page.evaluate("window.scrollTo(0, 0)")
    page.screenshot(path=SCREENSHOT or str(tmp_path / "serve_star.png"))
    wait_for(lambda: "finished" in _status(page), 60, "the run to finish")
    header, change = events.read_text().splitlines()
    assert header == "time,variable,old,new"
    t, variable, old, new = change.split(",")
    assert (variable, float(old), float(new)) == ("controller.Kp[1]", 75.0, 300.0)
    assert 0.0 < float(t) < STOP_TIME
    # the torque: the same as a plain run's up to the change, and at it by (300 - 75) * e[1] (Gauss-Seidel)
    assert main(["run", "--stop-time", str(STOP_TIME), "--out", str(tmp_path / "plain"), "--fmu-dir",
                 str(Path(server.process.args[server.process.args.index("--fmu-dir") + 1]))]) == 0
    names, plain = _read_csv(tmp_path / "plain" / "results.csv")
    _, served = _read_csv(events.parent / "results.csv")
    k = int(round(float(t) / 5e-4))
    tau, ref, theta = (names.index(n) for n in ("controller.tau[1]", "planner.theta_ref[1]", "plant.theta[1]"))
    assert np.array_equal(served[:k], plain[:k])
    error = plain[k, ref] - plain[k, theta]
    assert served[k, tau] - plain[k, tau] == pytest.approx(225.0 * error, rel=1e-6, abs=1e-12)
    # the metrics on the page are the run folder's metrics.json
    metrics = json.loads((events.parent / "metrics.json").read_text())
    shown = {}
    for row in page.locator("table.metrics tr").all():
        shown[row.get_attribute("data-key")] = [cell.inner_text() for cell in row.locator("td").all()]
    numbers = {k: v if isinstance(v, list) else [v] for k, v in metrics.items()
               if isinstance(v, (int, float, list)) and not isinstance(v, bool)
               and all(isinstance(x, (int, float)) for x in (v if isinstance(v, list) else [v]))}
    assert shown == {k: [f"{x:.6g}" for x in v] for k, v in numbers.items()}
    assert "peak_tracking_error_rad" in shown
    link = page.locator(".links a", has_text="metrics.json")
    assert json.loads(page.request.get(server.base + link.get_attribute("href")).text()) == metrics


def test_the_page_asked_nothing_of_any_host_but_127_0_0_1(session):
    _, _, requests = session
    assert requests
    outside = [url for url in requests if not url.startswith("http://127.0.0.1:")]
    assert not outside, outside


def test_ctrl_c_during_a_run_stops_it_and_leaves_no_process(session):
    server, page, _ = session
    _set(page, "stop", "60")
    _set(page, "pace", PACE)
    page.get_by_role("button", name="Run").click()
    wait_for(lambda: "running" in _status(page) and _rows(page) > 20, 60, "the second run to go")
    under_it = descendants(server.process.pid)
    assert under_it                    # the run's process (and its figures' process)
    assert server.stop(60) == 0
    wait_for(lambda: not any(alive(pid) for pid in under_it), 10, "every process under serve to end")
    folder = max((server.root / "out" / "serve").iterdir(), key=lambda p: int(p.name.split("-")[0]))
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["stopped_by"] == "Stop" and 0 < metrics["steps"] < 120_000
