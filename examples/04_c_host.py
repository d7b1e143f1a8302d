"""Our FMUs in a host that is not Python: a 60-line C program (examples/chost.c).

Compiles chost.c with the system C compiler against the FMI headers fmpy ships, then, for each
of our three FMUs, extracts it and runs the host in a fresh process with no environment variable
set (no LD_PRELOAD, no PYTHONHOME): dlopen, fmi2Instantiate, 100 steps of 0.5 ms with constant
inputs, fmi2Terminate, fmi2FreeInstance, exit 0. Prints what the host printed.
Run: python examples/04_c_host.py [fmu_dir]
"""
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from fmus.build import ensure_fmus
from fmus.toolchain import compile_library

HERE = Path(__file__).resolve().parent
#: per FMU: (set in initialisation mode, set before every step, read after 100 steps), by name
SPEC = {
    "DeltaPlanner": ({}, {}, [f"theta_ref[{i}]" for i in (1, 2, 3)] + ["omega_ref[1]", "x_ref"]),
    "DeltaController": ({}, {**{f"theta_ref[{i}]": 0.2 for i in (1, 2, 3)}, **{f"theta[{i}]": 0.17135 for i in (1, 2, 3)}},
                        [f"tau[{i}]" for i in (1, 2, 3)]),
    "DeltaPlant": ({f"theta0[{i}]": 0.17135 for i in (1, 2, 3)}, {f"tau[{i}]": 0.5 for i in (1, 2, 3)},
                   [f"theta[{i}]" for i in (1, 2, 3)] + ["x", "y", "z"]),
}
#: what a plain C host's process starts with: no Python variables, no preloads
CLEAN_ENV = {"PATH": "/usr/bin:/bin"}


def compile_host(out: Path) -> Path:
    """Compile examples/chost.c into the executable ``out``."""
    return compile_library([HERE / "chost.c"], out, ("-std=c11", "-D_GNU_SOURCE", "-O2"), libraries=("dl",))


def run_host(host: Path, folder: Path, name: str, env=CLEAN_ENV):
    """Run ``host`` on the FMU ``name`` extracted in ``folder``.

    Returns (the finished process, {output name: value read by the host}); value references are
    looked up by name in the FMU's modelDescription.xml and passed on the host's command line."""
    root = ET.parse(folder / "modelDescription.xml").getroot()
    vr = {v.get("name"): v.get("valueReference") for v in root.iter("ScalarVariable")}
    init, step, gets = SPEC[name]
    args = [str(host), str(folder), name, root.get("guid"), ",".join(f"{vr[k]}={v!r}" for k, v in init.items()),
            ",".join(f"{vr[k]}={v!r}" for k, v in step.items()), ",".join(vr[k] for k in gets)]
    proc = subprocess.run(args, env=env, capture_output=True, text=True, timeout=300)
    by_vr = {}
    for line in proc.stdout.splitlines():
        if line.startswith("t = "):
            by_vr = dict(word[2:].split("=") for word in line.split()[4:])
    return proc, {g: float(by_vr[vr[g]]) for g in gets if vr[g] in by_vr}


def main(fmu_dir="build/fmus"):
    """Run the host on each FMU; returns {FMU name: (exit status, outputs)}."""
    paths = ensure_fmus(fmu_dir, list(SPEC))
    answers = {}
    with tempfile.TemporaryDirectory(prefix="chost-") as tmp:
        host = compile_host(Path(tmp) / "chost")
        for name in SPEC:
            folder = Path(tmp) / name
            zipfile.ZipFile(paths[name]).extractall(folder)
            proc, outputs = run_host(host, folder, name)
            print(f"{name}: exit {proc.returncode}; " + ", ".join(f"{k} = {v:.6g}" for k, v in outputs.items()))
            if proc.returncode != 0:
                print(proc.stdout[-2000:] + proc.stderr[-2000:])
            answers[name] = (proc.returncode, outputs)
    return answers


if __name__ == "__main__":
    answers = main(*sys.argv[1:2])
    sys.exit(0 if all(code == 0 for code, _ in answers.values()) else 1)
