"""The one-way layers: components/ never imports FMI code or MuJoCo; the orchestrator never reaches into the FMU sources."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _imports(folder):
    for path in (ROOT / folder).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                yield path, [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                yield path, [node.module]


def test_components_import_no_fmi_or_upper_layer():
    for path, names in _imports("components"):
        for name in names:
            root = name.split(".")[0]
            assert root not in {"fmpy", "pythonfmu", "libcosimpy", "fmus", "orchestrator", "mujoco"}, (path, name)


def test_fmus_do_not_import_the_orchestrator_or_fmpy():
    for path, names in _imports("fmus"):
        for name in names:
            assert name.split(".")[0] not in {"orchestrator", "fmpy"}, (path, name)
