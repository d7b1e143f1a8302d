"""The whole experiment in two other masters: an SSP archive run by libcosim and by fmpy.ssp.

Exports the scenario (default: the paper's star) with `delta-cosim export-ssp` unless an
archive is given, then runs it unchanged in libcosim (examples/ssp_libcosim.py, needs the
libcosim extra) and in fmpy.ssp (examples/ssp_fmpy.py), each in its own process, and prints
each one's peak tracking error per joint. Both are Jacobi masters: the controller answers
them with one sample of delay (README, the controller's rule), and the star tracks as in
our master (docs/results.md).
Run: python examples/05_ssp_elsewhere.py [FILE.ssp]
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
NAMES = [f"planner.theta_ref[{i}]" for i in (1, 2, 3)] + [f"plant.theta[{i}]" for i in (1, 2, 3)]


def run_in(runner: str, archive: Path) -> dict:
    """Run ``archive`` with ``runner`` in a fresh process; its RESULT document, series as an array."""
    proc = subprocess.run([sys.executable, str(HERE / runner), str(archive), *NAMES],
                          capture_output=True, text=True)
    lines = [s for s in proc.stdout.splitlines() if s.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        raise SystemExit(f"{runner} failed on {archive} (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    doc = json.loads(lines[-1][len("RESULT "):])
    doc["series"] = np.array(doc["series"]).reshape(-1, len(NAMES))
    return doc


def main(archive=None):
    """{master: peak tracking error per joint, rad}."""
    if archive is None:
        archive = Path("out/star.ssp")
        subprocess.run([sys.executable, "-m", "orchestrator.cli", "export-ssp", "--out", str(archive)], check=True)
    peaks = {}
    for master, runner in (("libcosim", "ssp_libcosim.py"), ("fmpy.ssp", "ssp_fmpy.py")):
        doc = run_in(runner, Path(archive))
        series = doc["series"]
        peak = np.max(np.abs(series[:, :3] - series[:, 3:]), axis=0)
        ended = "" if not doc.get("failed") else f" (stopped at step {doc['failed']['step']}: {doc['failed']['message']})"
        print(f"{master:9s} {len(series)} steps of {doc['step_size'] * 1e3:g} ms{ended}; peak tracking error "
              + " / ".join(f"{p * 1e3:.3f}" for p in peak) + " mrad")
        peaks[master] = peak
    return peaks


if __name__ == "__main__":
    main(*sys.argv[1:2])
