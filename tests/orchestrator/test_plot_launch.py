"""`delta-cosim run` starts the process that draws its figures before its own imports, and a command that
does not get to its run leaves no such process behind."""
import os
import subprocess
import sys
import time
from pathlib import Path


def _processes_with(marker: str) -> list:
    """The live processes whose environment holds ``marker``."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if marker.encode() in (entry / "environ").read_bytes():
                    state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
                    if state != "Z":
                        found.append(int(entry.name))
            except OSError:
                continue
    return found


def test_a_refused_run_leaves_no_drawing_process(tmp_path):
    """Refused by its arguments (before `run` itself, which would take the process over and stop it) and by
    its scenario: the process started early is stopped and waited for before the command leaves."""
    for refused, said in ((["--stop-time", "soon"], "invalid float value"), ([str(tmp_path / "missing.toml")],
                                                                            "missing.toml")):
        marker = f"delta-cosim-test-{os.getpid()}-{time.monotonic_ns()}"
        env = {**os.environ, "DELTA_COSIM_TEST_MARKER": marker}
        done = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", *refused, "--out",
                               str(tmp_path / "o")], env=env, capture_output=True, text=True, timeout=120)
        assert done.returncode == 2 and said in done.stderr
        assert _processes_with(marker) == []


def test_the_drawing_process_is_started_before_the_command_imports_numpy(tmp_path):
    """The early start (plot_launch.start_early, called by entry before main): when it starts the drawing
    process, numpy is not imported yet; the run then draws its figures with that process."""
    probe = ("import sys; sys.argv = ['delta-cosim', 'run', '--stop-time', '0.01', '--out', sys.argv[1]]\n"
             "import orchestrator.outputs.plot_launch as pl\n"
             "start = pl.start_early\n"
             "def early():\n"
             "    print('NUMPY_LOADED', 'numpy' in sys.modules, flush=True)\n"
             "    start()\n"
             "    print('STARTED', pl._EARLY[0][0].pid, flush=True)\n"
             "pl.start_early = early\n"
             "import orchestrator.cli as cli\n"
             "cli.entry()\n")
    done = subprocess.run([sys.executable, "-c", probe, str(tmp_path / "o")], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "NUMPY_LOADED False" in done.stdout and "STARTED " in done.stdout
    assert (tmp_path / "o" / "tracking.png").stat().st_size > 10_000
