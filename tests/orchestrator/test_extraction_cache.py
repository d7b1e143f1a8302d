"""The extraction cache never removes an extraction another process is using (orchestrator/fmi/cache.py).

Found in a suite run beside other runs: a process that built and ran other versions of an FMU pruned
the least recently used extraction while a second process was still loading it ("cannot open shared
object file"). Here a real second process holds an extraction while this one makes more than the cache
keeps; the held one must survive, and go once its process has exited.
"""
import os
import subprocess
import sys
import zipfile
from pathlib import Path

from orchestrator.fmi import cache


def _archive(path: Path, text: str) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", text)
    return path


def _extract(path, unzipdir):
    with zipfile.ZipFile(path) as z:
        z.extractall(unzipdir)
    return unzipdir


HOLDER = """
import sys, zipfile
from orchestrator.fmi import cache
def extract(path, unzipdir):
    zipfile.ZipFile(path).extractall(unzipdir)
print(cache.extraction(sys.argv[1], extract), flush=True)
sys.stdin.read()           # hold it until the parent closes our stdin
"""


def test_an_extraction_in_use_by_another_process_is_never_pruned(tmp_path, monkeypatch):
    monkeypatch.setenv("DELTA_COSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(cache, "KEEP_EXTRACTIONS", 3)
    held_fmu = _archive(tmp_path / "Held.fmu", "held")
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(held_fmu)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env={**os.environ, "DELTA_COSIM_CACHE": str(tmp_path / "cache")})
    try:
        held = Path(holder.stdout.readline().strip())
        assert (held / "modelDescription.xml").read_text() == "held"
        for i in range(8):      # each let go at once, as by a process that exited
            cache.release(cache.extraction(_archive(tmp_path / f"Other{i}.fmu", f"other {i}"), _extract))
        folders = sorted(p.name for p in (tmp_path / "cache" / "extracted").iterdir() if not p.name.startswith("."))
        assert (held / "modelDescription.xml").read_text() == "held", folders     # still there, still whole
        assert len(folders) <= cache.KEEP_EXTRACTIONS + 1, folders      # the others are pruned as before
    finally:
        holder.stdin.close()
        holder.wait(timeout=60)
    assert holder.returncode == 0
    cache.release(cache.extraction(_archive(tmp_path / "Late.fmu", "late"), _extract))
    assert not held.exists()                               # once its process is gone, the held one can go
