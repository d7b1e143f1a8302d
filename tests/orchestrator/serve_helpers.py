"""What the serve tests share: a ``delta-cosim serve`` process on a free port in a folder, and the processes
under it."""
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path




class Served:
    """``delta-cosim serve --no-browser --port 0`` in ``root``; ``url`` is the line it printed (with the token)."""

    def __init__(self, root: Path, fmu_dir: Path, *extra):
        self.root = Path(root)
        self.process = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "serve", "--no-browser", "--port",
                                         "0", "--fmu-dir", str(fmu_dir), *extra], cwd=root, text=True,
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])})
        ready, _, _ = select.select([self.process.stdout], [], [], 120)
        self.url = self.process.stdout.readline().strip() if ready else ""
        if not self.url.startswith("http://"):
            self.process.kill()
            raise AssertionError(f"serve printed {self.url!r}; stderr: {self.process.stderr.read()}")
        self.base = self.url.split("?", 1)[0].rstrip("/")
        self.port = int(self.base.rsplit(":", 1)[1])
        self.token = self.url.split("token=", 1)[1]

    def stop(self, timeout: float = 60.0) -> int:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            raise


def descendants(pid: int) -> set:
    """Every live process under ``pid`` (from /proc)."""
    children = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry.name))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def wait_for(predicate, timeout: float, what: str, every: float = 0.1):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")
