"""Our FMUs in a host that is not Python: a C program, compiled here against fmpy's FMI headers,
dlopens each FMU in a fresh process with no environment variable set (no LD_PRELOAD, no PYTHON*),
runs 100 steps, terminates, frees and exits 0, with the outputs fmpy gets in this process."""
import os
import runpy
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestrator.fmi.fmi2_cs import Fmi2CoSimulation as Fmu

EXAMPLE = runpy.run_path(str(Path(__file__).resolve().parents[2] / "examples" / "04_c_host.py"))
SPEC, compile_host, run_host = EXAMPLE["SPEC"], EXAMPLE["compile_host"], EXAMPLE["run_host"]
H = 5e-4


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    return compile_host(tmp_path_factory.mktemp("chost") / "chost")


def _fmpy(fmu, name):
    init, step, gets = SPEC[name]
    with Fmu(fmu, "host") as f:
        f.instantiate(0.0)
        for k, v in init.items():
            f.set(k, v)
        f.exit_initialization()
        for k in range(100):
            for key, value in step.items():
                f.set(key, value)
            f.do_step(k * H, H)
        return [f.get(g) for g in gets]


@pytest.mark.parametrize("name", ["DeltaPlanner", "DeltaController", "DeltaPlant"])
def test_fmu_runs_in_a_plain_c_host_without_any_environment(host, fmu_paths, tmp_path, name):
    zipfile.ZipFile(fmu_paths[name]).extractall(tmp_path)
    out, got = run_host(host, tmp_path, name)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "freed; exiting with 0" in out.stdout
    want = _fmpy(fmu_paths[name], name)
    np.testing.assert_allclose([got[g] for g in SPEC[name][2]], want, rtol=1e-12, atol=1e-15)


def test_without_a_usable_python_instantiate_returns_null_and_says_why(host, fmu_paths, tmp_path):
    zipfile.ZipFile(fmu_paths["DeltaController"]).extractall(tmp_path)
    (tmp_path / "resources" / "pythonfmu_shim.txt").write_text("libpython = /nonexistent/libpython3.11.so\n")
    out, _ = run_host(host, tmp_path, "DeltaController")
    assert out.returncode == 5, out.stdout + out.stderr          # the host's "fmi2Instantiate returned NULL"
    assert "fmi2Instantiate returned NULL" in out.stdout
    assert "no Python runtime in this process and none could be loaded" in out.stdout
    assert "/nonexistent/libpython3.11.so" in out.stdout


def test_in_a_python_host_no_second_libpython_is_loaded(fmu_paths):
    for name in SPEC:
        _fmpy(fmu_paths[name], name)
    with open("/proc/self/maps") as fh:
        mapped = {line.split()[-1] for line in fh if "libpython" in line.split()[-1]}
    assert len({os.path.realpath(m) for m in mapped}) <= 1, mapped
