"""Our FMUs in a host that is not Python: a C program, compiled here against fmpy's FMI headers,
dlopens each FMU in a fresh process with no environment variable set (no LD_PRELOAD, no PYTHON*),
runs 100 steps, terminates, frees and exits 0, with the outputs fmpy gets in this process."""
import os
import re
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmus.toolchain import compile_library
from orchestrator.fmu import Fmu

H = 5e-4
#: per FMU: (set in initialisation mode, set before every step, read after 100 steps), by name
SPEC = {
    "DeltaPlanner": ({"mode": None}, {}, [f"theta_ref[{i}]" for i in (1, 2, 3)] + ["omega_ref[1]", "x_ref"]),
    "DeltaController": ({}, {**{f"theta_ref[{i}]": 0.2 for i in (1, 2, 3)}, **{f"theta[{i}]": 0.17135 for i in (1, 2, 3)}},
                        [f"tau[{i}]" for i in (1, 2, 3)]),
    "DeltaPlant": ({f"theta0[{i}]": 0.17135 for i in (1, 2, 3)}, {f"tau[{i}]": 0.5 for i in (1, 2, 3)},
                   [f"theta[{i}]" for i in (1, 2, 3)] + ["x", "y", "z"]),
}
CLEAN_ENV = {"PATH": "/usr/bin:/bin"}


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    out = tmp_path_factory.mktemp("chost") / "chost"
    return compile_library([Path(__file__).with_name("chost.c")], out, ("-std=c11", "-D_GNU_SOURCE", "-O2"),
                           libraries=("dl",))


def _run_host(host, folder, name, env=CLEAN_ENV):
    """Run the C host on the FMU extracted in ``folder``; returns (process, value references by name)."""
    root = ET.parse(folder / "modelDescription.xml").getroot()
    vr = {v.get("name"): v.get("valueReference") for v in root.iter("ScalarVariable")}
    init, step, gets = SPEC[name]
    init = {k: v for k, v in init.items() if v is not None}
    args = [str(host), str(folder), name, root.get("guid"), ",".join(f"{vr[k]}={v!r}" for k, v in init.items()),
            ",".join(f"{vr[k]}={v!r}" for k, v in step.items()), ",".join(vr[k] for k in gets)]
    return subprocess.run(args, env=env, capture_output=True, text=True, timeout=300), vr


def _fmpy(fmu, name):
    init, step, gets = SPEC[name]
    with Fmu(fmu, "host") as f:
        f.instantiate(0.0)
        for k, v in init.items():
            if v is not None:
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
    out, vr = _run_host(host, tmp_path, name)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "freed; exiting with 0" in out.stdout
    got = {int(k): float(v) for k, v in re.findall(r"vr(\d+)=(\S+)", out.stdout)}
    want = _fmpy(fmu_paths[name], name)
    np.testing.assert_allclose([got[int(vr[g])] for g in SPEC[name][2]], want, rtol=1e-12, atol=1e-15)


def test_without_a_usable_python_instantiate_returns_null_and_says_why(host, fmu_paths, tmp_path):
    zipfile.ZipFile(fmu_paths["DeltaController"]).extractall(tmp_path)
    (tmp_path / "resources" / "pythonfmu_shim.txt").write_text("libpython = /nonexistent/libpython3.11.so\n")
    out, _ = _run_host(host, tmp_path, "DeltaController")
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
