"""A process that loaded a pythonfmu FMU without our loader shim ends normally, with its own exit status, and
skips the native teardown by itself (orchestrator.common.process): no exit call is needed in user code."""
import os
import subprocess
import sys

import pytest

SCRIPT = """
import sys
from orchestrator.fmi.factory import open_fmu
from orchestrator.common.process import needs_hard_exit
with open_fmu(sys.argv[1], "gain") as fmu:
    fmu.instantiate(0.0, 1.0)
    fmu.exit_initialization()
    fmu.set("u", 2.0)
    fmu.do_step(0.0, 0.1)
    print("y =", fmu.get("y"), "needs a hard exit:", needs_hard_exit())
if sys.argv[2] == "raise":
    raise RuntimeError("an uncaught error")
sys.exit(int(sys.argv[2]))
"""


@pytest.fixture(scope="module")
def foreign_fmu(test_fmu):
    """GainOffset.fmu as pythonfmu builds it: no shim, so its library's exit-time destructors are unsafe."""
    return test_fmu("fmus/gain_fmu.py")


@pytest.mark.parametrize("how, status", [("0", 0), ("3", 3), ("raise", 1)])
def test_the_exit_status_is_kept_and_the_fmu_library_is_not_torn_down(foreign_fmu, how, status):
    if not sys.platform.startswith("linux"):
        pytest.skip("glibc's on_exit")
    done = subprocess.run([sys.executable, "-c", SCRIPT, str(foreign_fmu), how], capture_output=True, text=True,
                          timeout=300, env={**os.environ, "LD_DEBUG": "files"})
    assert done.returncode == status, done.stderr[-3000:]
    assert "y = 2.0 needs a hard exit: True" in done.stdout           # stdout flushed
    assert any("calling init" in line and "GainOffset" in line for line in done.stderr.splitlines())  # seen
    finalised = [line for line in done.stderr.splitlines() if "calling fini" in line]
    assert not [line for line in finalised if "GainOffset" in line]    # its destructors never ran
    assert ("an uncaught error" in done.stderr) == (how == "raise")
