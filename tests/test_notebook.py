"""examples/star.ipynb executes afresh (nbclient, ipykernel) and shows what it claims, on a shorter run."""
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "star.ipynb"
STOP_TIME = 0.5      # s, in place of the notebook's 10 s


def test_star_notebook_executes(fmu_paths, tmp_path):
    nbformat = pytest.importorskip("nbformat")
    from nbclient import NotebookClient

    nb = nbformat.read(NOTEBOOK, as_version=4)
    (parameters,) = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert parameters.source.startswith("STOP_TIME = 10.0")
    parameters.source = f"STOP_TIME = {STOP_TIME!r}"
    (tmp_path / "build").mkdir()        # the notebook builds into build/fmus under its folder: ours are there
    (tmp_path / "build" / "fmus").symlink_to(next(iter(fmu_paths.values())).parent, target_is_directory=True)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.execution_count for c in code)
    outputs = [o for c in code for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert sum("image/png" in o.get("data", {}) for o in outputs) == 3          # three figures, drawn inline
    assert f"({round(STOP_TIME / 5e-4) + 1}, 28)" in "".join(o.get("text", "") for o in outputs)   # df.shape
    assert not (tmp_path / "out").exists()                                      # nothing written but figures shown
