"""The house's rules, checked on the source so that a later change cannot slip past them.

- One-way layers: components/ never imports FMI code or MuJoCo; fmus/ never imports the
  orchestrator or fmpy; inside orchestrator/ each subpackage imports only from its own layer
  or the ones below (:data:`LAYERS`), the command line from anything, nothing from the command line.
- No import circle among the orchestrator's modules, counting the imports made inside functions.
- No private name (``_x``) used outside the module that defines it.
- No module over 400 lines in orchestrator/ or fmus/.
- A module path written in a string (a subprocess's ``-c``/``-m``) names a module that exists.
"""
import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

LAYERS = {"common": 0, "fmi": 1, "system": 2, "cosim": 3, "outputs": 4, "tools": 5, "api": 6, "results": 6, "__init__": 6, "cli": 7}
"""orchestrator's layers, bottom up: the first part of a module's name below ``orchestrator``."""

MAX_LINES = 400

OURS = {"orchestrator", "fmus", "components", "tests", "benchmarks"}


def _sources(*folders):
    for folder in folders:
        yield from sorted((ROOT / folder).rglob("*.py"))


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path):
    """(line, imported module, names taken from it) for every import in ``path``, at any depth;
    relative imports resolved to absolute module names."""
    package = _module(path) if path.name == "__init__.py" else _module(path).rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name, []
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            names = [a.name for a in node.names]
            yield node.lineno, module, names
            for name in names:          # ``from . import sweep``: the submodule is imported too
                if (ROOT / Path(*module.split("."), f"{name}.py")).is_file() or (ROOT / Path(*module.split("."), name)).is_dir():
                    yield node.lineno, f"{module}.{name}", []


def _orchestrator_modules() -> dict:
    return {_module(p): p for p in _sources("orchestrator")}


def _layer(module: str):
    parts = module.split(".")
    return LAYERS["__init__"] if len(parts) == 1 else LAYERS.get(parts[1])


def test_components_import_no_fmi_or_upper_layer():
    for path in _sources("components"):
        for line, name, _ in _imports(path):
            root = name.split(".")[0]
            assert root not in {"fmpy", "pythonfmu", "libcosimpy", "fmus", "orchestrator", "mujoco"}, (path, line, name)


def test_fmus_do_not_import_the_orchestrator_or_fmpy():
    for path in _sources("fmus"):
        for line, name, _ in _imports(path):
            assert name.split(".")[0] not in {"orchestrator", "fmpy"}, (path, line, name)


def test_every_orchestrator_module_has_a_layer():
    unplaced = [m for m in _orchestrator_modules() if _layer(m) is None]
    assert not unplaced, f"modules in no layer of LAYERS: {unplaced}"


def test_orchestrator_imports_only_downwards():
    upward = []
    for module, path in _orchestrator_modules().items():
        for line, name, _ in _imports(path):
            if name.split(".")[0] == "orchestrator" and name != "orchestrator" and _layer(name) > _layer(module):
                upward.append(f"{path.relative_to(ROOT)}:{line} imports {name}")
    assert not upward, "\n".join(upward)


def test_no_import_circle_in_the_orchestrator():
    modules = _orchestrator_modules()
    graph = {m: set() for m in modules}
    for module, path in modules.items():
        for _, name, _ in _imports(path):
            while name and name not in modules:     # orchestrator.fmi.fmu.Fmu -> orchestrator.fmi.fmu
                name = name.rpartition(".")[0]
            if name and name != module and not module.startswith(name + "."):
                graph[module].add(name)             # a package's __init__ runs first: no edge to it from inside
    circles, state = [], {}

    def visit(node, trail):
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                circles.append(" -> ".join(trail[trail.index(nxt):] + [nxt]))
            elif nxt not in state:
                visit(nxt, trail + [nxt])
        state[node] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not circles, "import circles:\n" + "\n".join(circles)


def _private_uses(path: Path):
    """Private names this file takes from other modules: ``from m import _x`` and ``m._x``
    where ``m`` is a module it imported."""
    tree = ast.parse(path.read_text())
    modules = set()
    for line, name, names in _imports(path):
        for n in names:
            if n.startswith("_") and not n.startswith("__"):
                yield line, f"{name}.{n}"
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules.update(a.asname or a.name for a in node.names if a.name.split(".")[0] in OURS)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            for a in node.names:
                target = ROOT / Path(*(base.split(".") if base else []), f"{a.name}.py")
                if node.level or target.is_file() or base.split(".")[0] in OURS:
                    modules.add(a.asname or a.name)
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                and isinstance(node.value, ast.Name) and node.value.id in modules):
            yield node.lineno, f"{node.value.id}.{node.attr}"


def test_no_private_name_is_used_outside_its_module():
    found = [f"{p.relative_to(ROOT)}:{line} uses {what}"
             for p in _sources("orchestrator", "fmus", "components", "benchmarks", "examples", "tests")
             for line, what in _private_uses(p)]
    assert not found, "\n".join(found)


def test_no_module_over_400_lines():
    long = [f"{p.relative_to(ROOT)}: {n} lines" for p in _sources("orchestrator", "fmus")
            if (n := len(p.read_text().splitlines())) > MAX_LINES]
    assert not long, "\n".join(long)


def _code_strings(tree):
    """The string constants in ``tree`` that are not docstrings, as nodes."""
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
            and n.body and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
    return [n for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


def test_module_paths_in_strings_name_real_modules():
    """``orchestrator.x.y`` in a string (a subprocess's ``-c`` or ``-m``, a wrapped attribute) names a module, or
    an attribute of the longest module it starts with."""
    import importlib

    missing = []
    for path in _sources("orchestrator", "fmus", "benchmarks", "examples", "tests"):
        for node in _code_strings(ast.parse(path.read_text())):
            for dotted in re.findall(r"\borchestrator(?:\.[A-Za-z_][A-Za-z_0-9]*)+", node.value):
                parts = dotted.split(".")
                k = max(k for k in range(1, len(parts) + 1)
                        if (ROOT / Path(*parts[:k])).with_suffix(".py").is_file()
                        or (ROOT / Path(*parts[:k]) / "__init__.py").is_file())
                target = importlib.import_module(".".join(parts[:k]))
                for attr in parts[k:]:
                    target = getattr(target, attr, None)
                if target is None:
                    missing.append(f"{path.relative_to(ROOT)}:{node.lineno} names {dotted}")
    assert not missing, "\n".join(missing)


def test_no_library_message_names_a_command_line_flag():
    """Only the command line and the parsers the tools hand it know the flags: a library message
    says what is wrong in the terms of the call (``stop_time``), not of a command line."""
    found = []
    for path in _sources("orchestrator"):
        if path.name in {"cli.py"}:
            continue
        tree = ast.parse(path.read_text())
        parser_args = {id(a) for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)
                       and n.func.attr in {"add_argument", "add_parser", "add_argument_group", "ArgumentParser"}
                       for a in ast.walk(n)}
        for node in _code_strings(tree):
            if id(node) not in parser_args and re.search(r"(?<![\w-])--[a-z][a-z-]+", node.value):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.value.strip()[:80]!r}")
    assert not found, "\n".join(found)
