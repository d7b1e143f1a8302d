"""What the command line does to start and finish quickly keeps what it must (README, Speed).

The plots are decimated to one bucket per pixel column, each drawn as its min and max; a second
process draws them; FMU extractions are reused across runs from our cache folder, keyed by the
file's content; the FMUs' freshness check remembers what the sources import, by their text.
"""
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestrator.fmi import cache
from orchestrator.outputs import plot_process, plots

SPEC = {"reference": "a.r", "measured": "a.m", "torque": "a.u"}
NAMES = [f"a.{s}[{j}]" for s in "rmu" for j in (1, 2, 3)]


def _fed(steps: int, seed: int = 1, spec=SPEC, told=None):
    """PlotData of a random walk with isolated spikes on every signal, fed in chunks as a run does; told the run
    takes ``told`` steps (default: ``steps``), as an ecco run's are an estimate."""
    rng = np.random.default_rng(seed)
    rows = np.cumsum(rng.normal(0, 1e-3, (steps + 1, 9)), axis=0)
    spikes = np.arange(40) * (steps // 40) + rng.integers(0, steps // 80, 40)   # one a bucket at most
    rows[spikes] += rng.choice([-1.0, 1.0], (40, 9)) * rng.uniform(5.0, 10.0, (40, 9))   # far beyond the walk
    data = plots.PlotData(spec, 5e-4)
    data.start(NAMES, steps if told is None else told)
    for k0 in range(0, steps + 1, 512):
        k = np.arange(k0, min(k0 + 512, steps + 1))
        data.chunk(k, k * 5e-4, rows[k])
    data.finish(True)
    return data, rows, spikes


@pytest.mark.parametrize("told", [None, 1_000, 3_001])
def test_decimated_plot_keeps_every_columns_min_and_max(told):
    """Also when the run takes more steps than it said (ecco's vary): the buckets widen as the rows come."""
    steps = 100_000
    data, rows, spikes = _fed(steps, told=told)
    t, y = data.envelope("a.r")
    assert data.used <= plots.MAX_BUCKETS * (1 if told is None else 2) and len(t) == 2 * data.used
    for b in range(data.used):            # each bucket is drawn as the min and the max of its rows, exactly
        block = rows[b * data.bucket:(b + 1) * data.bucket, :3]
        np.testing.assert_array_equal(y[2 * b], block.min(axis=0))
        np.testing.assert_array_equal(y[2 * b + 1], block.max(axis=0))
    for k in spikes:                      # so no spike is lost
        assert np.all(np.isin(rows[k, :3], y))

    # and a bucket is no wider than a pixel column of the axes the figures draw it on
    plt = plots.pyplot()
    fig, ax = plt.subplots(figsize=(plots.TIME_FIGURE_WIDTH, 7))
    plots.lay_out(fig)
    ax.plot(t, y[:, 0])
    fig.set_dpi(plots.DPI)
    fig.canvas.draw()
    width = ax.get_window_extent().width
    assert abs(width - plots.TIME_AXES_PIXELS) <= 1
    (x0, _), (x1, _) = ax.transData.transform([(t[0], 0.0), (t[-1], 0.0)])
    assert (x1 - x0) / data.used <= 1.0
    plt.close(fig)


def test_the_plot_process_writes_what_run_plots_writes(tmp_path):
    spec = dict(SPEC, reference_acceleration="a.u")
    data, _, _ = _fed(3000, spec=spec)
    files = plot_process.PlotProcess().run_plots(data, spec, tmp_path, label="(x)")
    assert [f.name for f in files] == ["tracking.png", "torque.png", "tracking_error.png", "reference_jerk.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f.name for f in files)
    for f in files:
        assert f.read_bytes()[:4] == b"\x89PNG"
    closed = plot_process.PlotProcess()
    closed.close()                       # nothing sent: it leaves without drawing
    assert closed._proc is None


def test_a_plot_process_that_fails_says_why(tmp_path):
    data, _, _ = _fed(100)
    with pytest.raises(RuntimeError, match="drawing the plots"):
        plot_process.PlotProcess().run_plots(data, SPEC, tmp_path / "no" / "such" / "folder")


def _zip_copy(src: Path, dst: Path, comment: bytes = b""):
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            zout.writestr(info, zin.read(info))
        zout.comment = comment
    return dst


def test_an_extraction_is_reused_and_a_changed_file_gets_its_own(fmu_paths, tmp_path, monkeypatch):
    monkeypatch.setenv("DELTA_COSIM_CACHE", str(tmp_path / "cache"))
    calls = []

    def extract(path, unzipdir):
        calls.append(path)
        from fmpy import extract as fmpy_extract
        return fmpy_extract(path, unzipdir=unzipdir)

    fmu = _zip_copy(fmu_paths["DeltaController"], tmp_path / "DeltaController.fmu")
    first = cache.extraction(fmu, extract)
    assert first and Path(first).is_relative_to(tmp_path / "cache") and len(calls) == 1
    assert (Path(first) / "modelDescription.xml").is_file()
    assert cache.extraction(fmu, extract) == first and len(calls) == 1        # reused, not extracted again
    _zip_copy(fmu_paths["DeltaController"], fmu, comment=b"changed")          # same name, other content
    second = cache.extraction(fmu, extract)
    assert second != first and len(calls) == 2
    assert not any(p.name.startswith(".") for p in (tmp_path / "cache" / "extracted").iterdir())


def test_a_read_only_fmu_is_extracted_into_our_cache_never_beside_it(fmu_paths, tmp_path, monkeypatch):
    monkeypatch.setenv("DELTA_COSIM_CACHE", str(tmp_path / "cache"))
    folder = tmp_path / "read_only"
    folder.mkdir()
    fmu = _zip_copy(fmu_paths["DeltaPlant"], folder / "DeltaPlant.fmu")
    os.chmod(fmu, 0o444)
    os.chmod(folder, 0o555)
    try:
        from fmpy import extract
        where = cache.extraction(fmu, extract)
        assert Path(where).is_relative_to(tmp_path / "cache")
        assert sorted(p.name for p in folder.iterdir()) == ["DeltaPlant.fmu"]
    finally:
        os.chmod(folder, 0o755)


def test_an_unwritable_cache_means_a_temporary_extraction(fmu_paths, tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    monkeypatch.setenv("DELTA_COSIM_CACHE", str(blocked))
    from fmpy import extract
    assert cache.extraction(fmu_paths["DeltaPlant"], extract) is None


def test_a_second_run_reuses_the_extractions(tmp_path, fmu_paths):
    """Two `delta-cosim run` processes: the first extracts each FMU into the cache, the second finds them."""
    env = {**os.environ, "DELTA_COSIM_CACHE": str(tmp_path / "cache")}
    fmu_dir = Path(fmu_paths["DeltaPlanner"]).parent
    seen = []
    for run in ("a", "b"):
        out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", "--stop-time", "0.01", "--out",
                              str(tmp_path / run), "--fmu-dir", str(fmu_dir)], env=env, capture_output=True,
                             text=True, timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
        seen.append({p.name: p.stat().st_ino for p in (tmp_path / "cache" / "extracted").iterdir()})
    assert sorted(n.split("-")[0] for n in seen[0]) == ["DeltaController", "DeltaPlanner", "DeltaPlant"]
    assert seen[1] == seen[0]
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()


def test_the_freshness_check_remembers_imports_by_text(tmp_path, monkeypatch):
    from fmus import build

    monkeypatch.setenv("DELTA_COSIM_CACHE", str(tmp_path / "cache"))
    build.known_imports.cache_clear()
    build.IMPORTS.clear()
    try:
        want = {name: build.packed_files(script) for name, script in build.SCRIPTS.items()}
        assert (tmp_path / "cache" / "fmu-source-imports.json").is_file()
        build.known_imports.cache_clear()
        build.IMPORTS.clear()
        monkeypatch.setattr(build, "_parse_imports", lambda *a: pytest.fail("parsed a text it knows"))
        assert {name: build.packed_files(script) for name, script in build.SCRIPTS.items()} == want
    finally:
        build.known_imports.cache_clear()
        build.IMPORTS.clear()


@pytest.mark.parametrize("name,holds", [("DeltaPlanner", True), ("DeltaController", True), ("DeltaPlant", True),
                                        ("DeltaPlantNative", False)])
def test_a_pythonfmu_fmus_per_step_calls_keep_the_gil_and_give_what_fmpy_gives(fmu_paths, name, holds):
    """A pythonfmu FMU runs Python under the GIL in every call: the master's get, set and doStep keep it
    held (ctypes' PyDLL way) instead of releasing it for the FMU to take back. Any other FMU's calls
    release it, as fmpy's do. Either way a read gives what fmpy's getReal gives, and an instance stepped
    by the master's calls (their arguments converted once) goes exactly as one stepped by fmpy's own
    setReal, doStep and getReal."""
    import ctypes

    from orchestrator.fmi.fmi2_cs import Fmi2CoSimulation as Fmu

    with Fmu(fmu_paths[name], name) as fmu, Fmu(fmu_paths[name], name + "_fmpy") as plain:
        for f in (fmu, plain):
            f.instantiate(0.0)
            f.exit_initialization()
        assert fmu.policy.hold_gil == holds
        for call in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"):
            assert bool(fmu._raw(call)._flags_ & ctypes._FUNCFLAG_PYTHONAPI) == holds
            assert bool(fmu._preset(call, (fmu._slave.component,))[0]._flags_ & ctypes._FUNCFLAG_PYTHONAPI) == holds
        assert bool(fmu._do_step._flags_ & ctypes._FUNCFLAG_PYTHONAPI) == holds
        names = fmu.output_names()
        inputs = fmu.input_names()
        read, write = fmu.real_reader(names), fmu.real_writer(inputs) if inputs else None
        holding = [0.0, 0.0, 2.0] * (len(inputs) // 3) if name != "DeltaController" else [0.17, 0.17, 0.17] * 3
        t = 0.0
        for k in range(40):
            # the step size: the same object, then another one of the same value, then (but for the
            # controller, which refuses it) another value
            h = 5e-4 if k < 10 else float("5e-4") if k < 20 or name == "DeltaController" else [5e-4, 2.5e-4][k % 2]
            if inputs:
                values = [v + 0.01 * ((k * 7 + i) % 5 - 2) for i, v in enumerate(holding)]
                write(values)
                plain._slave.setReal(plain.refs(inputs), values)
                assert plain._slave.getReal(plain.refs(inputs)) == fmu._slave.getReal(fmu.refs(inputs)) == values
                assert read() == plain._slave.getReal(plain.refs(names))      # the controller's feedthrough
            fmu.do_step(t, h)
            plain._slave.doStep(t, h)
            t += h
            got = read()
            assert got == fmu._slave.getReal(fmu.refs(names)) == plain._slave.getReal(plain.refs(names))
            assert all(type(v) is float for v in got)
