"""FMI 1.0 FMUs in systems (issue 25, part 1): the Reference FMUs' FMI 1.0 builds wired together with an FMI 2.0
one, as an OSP structure run here and in libcosim, and as a TOML scenario. Lone FMI 1.0 FMUs against fmpy are
tests/conformance's. The FMUs come from ``$REFERENCE_FMUS`` (fmi1/cs, fmi2)."""
import shutil
from pathlib import Path

import numpy as np
import pytest
from osp_runs import libcosim_run, our_run

H, STOP, K = 0.01, 1.0, 2.0          # s, s, 1/s: Dahlquist's dx/dt = -k x
SIGNALS = ["d.x", "f.Float64_continuous_output", "g.Float64_continuous_output"]


@pytest.fixture
def reference(tmp_path):
    """The three FMUs copied into a folder: FMI 1.0 Dahlquist and Feedthrough, FMI 2.0 Feedthrough."""
    from tests.conformance.reference_cases import SKIP_REASON, reference_root
    root = reference_root()
    if root is None:
        pytest.skip(SKIP_REASON)
    folder = tmp_path / "system"
    folder.mkdir()
    shutil.copy(root / "fmi1" / "cs" / "Dahlquist.fmu", folder / "D1.fmu")
    shutil.copy(root / "fmi1" / "cs" / "Feedthrough.fmu", folder / "F1.fmu")
    shutil.copy(root / "fmi2" / "Feedthrough.fmu", folder / "F2.fmu")
    return folder


def _osp(folder: Path) -> Path:
    """d.x -> f (FMI 1.0) -> g (FMI 2.0), k set as an initial value."""
    def link(a, x, b, y):
        return (f'<VariableConnection><Variable simulator="{a}" name="{x}"/><Variable simulator="{b}" name="{y}"/>'
                f'</VariableConnection>')
    path = folder / "OspSystemStructure.xml"
    path.write_text(f"""<?xml version="1.0" encoding="utf-8"?>
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
  <StartTime>0.0</StartTime><EndTime>{STOP}</EndTime><BaseStepSize>{H}</BaseStepSize><Algorithm>fixedStep</Algorithm>
  <Simulators>
    <Simulator name="d" source="D1.fmu"><InitialValues><InitialValue variable="k"><Real value="{K}"/></InitialValue>
    </InitialValues></Simulator>
    <Simulator name="f" source="F1.fmu"/>
    <Simulator name="g" source="F2.fmu"/>
  </Simulators>
  <Connections>{link("d", "x", "f", "Float64_continuous_input")}
    {link("f", "Float64_continuous_output", "g", "Float64_continuous_input")}</Connections>
</OspSystemStructure>
""")
    return path


def _toml(folder: Path, scheme: str) -> Path:
    path = folder / f"{scheme}.toml"
    path.write_text(f"""[master]
stop_time = {STOP}
step_size = {H}
scheme = "{scheme}"
[fmus.d]
fmu = "D1.fmu"
parameters = {{ k = {K} }}
[fmus.f]
fmu = "F1.fmu"
[fmus.g]
fmu = "F2.fmu"
[[connections]]
from = "d.x"
to = "f.Float64_continuous_input"
[[connections]]
from = "f.Float64_continuous_output"
to = "g.Float64_continuous_input"
""")
    return path


def _ours(source: Path, out: Path) -> np.ndarray:
    return our_run(source, out, SIGNALS)[0]


def test_fmi1_fmus_in_an_osp_structure_run_as_in_libcosim(reference, tmp_path):
    """libcosim (FMI Library) runs the same file to the same values, every step; the run is Jacobi there and
    here: each FMU's input is its source's output one step before."""
    structure = _osp(reference)
    steps = round(STOP / H)
    lc = np.array(libcosim_run(structure, steps, SIGNALS)["series"])
    here = _ours(structure, tmp_path / "osp")
    assert len(here) == steps + 1 and lc.shape == (steps, 3)
    assert np.max(np.abs(here[1:, 1:] - lc)) <= 1e-9
    x = here[:, 1]
    assert x[-1] == pytest.approx(0.8 ** 10, rel=1e-12)     # Dahlquist's explicit Euler at its own 0.1 s step
    assert np.array_equal(here[1:, 2], x[:-1]) and np.array_equal(here[2:, 3], x[:-2])    # Jacobi's delays


def test_fmi1_fmus_in_a_toml_scenario(reference, tmp_path):
    """As TOML under Jacobi, the OSP run's values exactly; under Gauss-Seidel (FMI 1.0 declares no dependencies,
    so every output is taken to depend on every input: d, then f, then g) no delay at all."""
    osp = _ours(_osp(reference), tmp_path / "osp")
    assert np.array_equal(_ours(_toml(reference, "jacobi"), tmp_path / "jacobi"), osp)
    seidel = _ours(_toml(reference, "gauss_seidel"), tmp_path / "seidel")
    assert np.array_equal(seidel[:, 1], osp[:, 1])
    assert np.array_equal(seidel[:, 2], seidel[:, 1]) and np.array_equal(seidel[:, 3], seidel[:, 1])
