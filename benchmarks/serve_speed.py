"""Speed of a run under ``delta-cosim serve``'s page against the same ``delta-cosim run``: the paper's star, as fast
as it can go, best of three each.

``run``: ``delta-cosim run --out DIR`` in a fresh process, three times: the loop as metrics.json records it
(``wall_time_s``) and the whole command (start to exit). ``serve``: one server, one page in Debian's Chromium
(Playwright, ``executable_path``), ``Run`` clicked three times one run after the other: the loop from the run
folder's metrics.json, and the whole run as the page shows it (the click to the metrics on the page). The
server and the browser share the machine's two cores with the run, as a user's do.

Run: python benchmarks/serve_speed.py [--repeat 3] [--chromium /usr/bin/chromium]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FMU_DIR = str(Path("build/fmus").resolve())
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"]
COMMAND = [sys.executable, "-m", "orchestrator.cli"]


def command_runs(repeat: int, folder: Path) -> list:
    """[(loop s, whole s)] of ``delta-cosim run`` itself."""
    found = []
    for i in range(repeat):
        out = folder / f"run{i}"
        t0 = time.perf_counter()
        subprocess.run(COMMAND + ["run", "--out", str(out), "--fmu-dir", FMU_DIR], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        whole = time.perf_counter() - t0
        found.append((json.loads((out / "metrics.json").read_text())["wall_time_s"], whole))
    return found


def page_runs(repeat: int, folder: Path, chromium: str) -> list:
    """[(loop s, whole s)] of runs clicked on the page, one browser attached."""
    from playwright.sync_api import sync_playwright

    server = subprocess.Popen(COMMAND + ["serve", "--no-browser", "--port", "0", "--fmu-dir", FMU_DIR], cwd=folder,
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                              env={**os.environ, "PYTHONPATH": str(Path.cwd())})
    url = server.stdout.readline().strip()
    found = []
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=chromium, args=FLAGS)
            page = browser.new_page(viewport={"width": 1400, "height": 1150})
            page.goto(url)
            page.get_by_role("button", name="Run").wait_for()
            for i in range(repeat):
                t0 = time.perf_counter()
                page.get_by_role("button", name="Run").click()
                page.wait_for_function(f"Bokeh.documents[0].get_model_by_name('status').text.startsWith("
                                       f"'run {i + 1} ') && "
                                       f"Bokeh.documents[0].get_model_by_name('metrics').text.includes('metrics')",
                                       timeout=120_000, polling=20)
                whole = time.perf_counter() - t0
                metrics = json.loads((folder / "out" / "serve" / f"{i + 1}-star" / "metrics.json").read_text())
                found.append((metrics["wall_time_s"], whole))
            browser.close()
    finally:
        server.send_signal(2)
        server.wait(60)
    return found


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    args = ap.parse_args()
    subprocess.run(COMMAND + ["build", "--out", FMU_DIR], check=True, stdout=subprocess.DEVNULL)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "page").mkdir()
        plain = command_runs(args.repeat, tmp)
        served = page_runs(args.repeat, tmp / "page", args.chromium)
    print(f"the star, as fast as it can go, best of {args.repeat} (each: loop s, whole s)")
    print("  delta-cosim run:        " + "  ".join(f"({a:.3f}, {b:.2f})" for a, b in plain))
    print("  under the page:         " + "  ".join(f"({a:.3f}, {b:.2f})" for a, b in served))
    loop_run, loop_page = min(a for a, _ in plain), min(a for a, _ in served)
    whole_run, whole_page = min(b for _, b in plain), min(b for _, b in served)
    print(f"loop (metrics.json wall_time_s): run {loop_run:.3f} s, page {loop_page:.3f} s: "
          f"{(loop_page / loop_run - 1) * 100:+.1f} % (goal: at most +10 %)")
    print(f"whole (command start to exit / click to the metrics on the page): run {whole_run:.2f} s, page "
          f"{whole_page:.2f} s: {(whole_page / whole_run - 1) * 100:+.1f} %")


if __name__ == "__main__":
    main()
