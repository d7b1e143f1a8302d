"""Build DeltaPlanner.fmu, DeltaController.fmu and DeltaPlant.fmu with pythonfmu.

Each FMU carries its slave script and, in one private package, the modules of
``components`` and of ``sources/`` that the script needs (found by following its
imports) and nothing else, plus ``resources/requirements.txt`` (numpy, scipy). The
private package is named for this FMU build: ``deltacosim_<version>_<digest>``, the
digest covering every file packed. An FMU therefore always runs the code it
carries, even in a process that has imported ``components`` (ours, or a host's own
package of that name), and two builds never share modules unless their code is
identical. The slave module gets the same private prefix.

Where a C compiler is found, each FMU is then repacked with our bootstrap library
(:mod:`fmus.pythonfmu_shim`), so that it loads in C and C++ hosts as well and leaves
any process cleanly.

The digest is also the staleness check: :func:`ensure_fmus` rebuilds an FMU whose
private package is not the one the current sources would give (the digest covers the
shim's source too), or that lacks the shim where it could have it.
"""
from __future__ import annotations

import ast
import hashlib
import importlib.metadata
import re
import sys
import tempfile
import zipfile
from pathlib import Path

import components

from . import pythonfmu_shim

SOURCES = Path(__file__).resolve().parent / "sources"
COMPONENTS = Path(components.__file__).resolve().parent
DEFAULT_OUT = Path("build") / "fmus"

#: FMU model name -> slave script
SCRIPTS = {
    "DeltaPlanner": "delta_planner_fmu.py",
    "DeltaController": "delta_controller_fmu.py",
    "DeltaPlant": "delta_plant_fmu.py",
}

_OPTIONS = dict(canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                canHandleVariableCommunicationStepSize=True)


def _requirements() -> str:
    lines = []
    for dist in ("numpy", "scipy"):
        try:
            major = importlib.metadata.version(dist).split(".")[0]
            lines.append(f"{dist}>={major}")
        except importlib.metadata.PackageNotFoundError:
            lines.append(dist)
    return "\n".join(lines) + "\n"


def _helpers() -> set:
    """Module names of the helper modules in ``sources/`` (everything but the slave scripts)."""
    return {p.stem for p in SOURCES.glob("*.py")} - {Path(s).stem for s in SCRIPTS.values()}


def _imports(path: Path) -> tuple:
    """(components modules, helper modules) that the file at ``path`` imports."""
    mods, helpers = set(), set()
    in_components = path.parent == COMPONENTS
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level == 1 and in_components:
            mods.add(node.module)
        elif node.level == 0 and node.module and node.module.startswith("components."):
            mods.add(node.module.split(".", 1)[1])
        elif node.level == 0 and node.module in _helpers():
            helpers.add(node.module)
    return mods, helpers


def packed_files(script: str) -> dict:
    """Files packed with a slave script: {name inside the private package: source path}.

    The slave script itself is under the key ``None``.
    """
    files, todo = {}, [SOURCES / script]
    while todo:
        path = todo.pop()
        mods, helpers = _imports(path)
        for name in sorted(mods):
            if f"{name}.py" not in files:
                files[f"{name}.py"] = COMPONENTS / f"{name}.py"
                todo.append(COMPONENTS / f"{name}.py")
        for name in sorted(helpers):
            if f"{name}.py" not in files:
                files[f"{name}.py"] = SOURCES / f"{name}.py"
                todo.append(SOURCES / f"{name}.py")
    return {None: SOURCES / script, **dict(sorted(files.items()))}


def private_name(name: str) -> str:
    """The private package of the FMU ``name`` as the current sources would build it."""
    digest = hashlib.sha256()
    for key, path in packed_files(SCRIPTS[name]).items():
        digest.update(f"{key}\0".encode() + path.read_bytes() + b"\0")
    for extra in (Path(__file__).read_bytes(), _requirements().encode(), repr(sorted(_OPTIONS.items())).encode(),
                  importlib.metadata.version("pythonfmu").encode(), pythonfmu_shim.SOURCE.read_bytes()):
        digest.update(extra + b"\0")
    version = components.__version__.replace(".", "_")
    return f"deltacosim_{version}_{digest.hexdigest()[:10]}"


def _rewrite(text: str, package: str, inside: bool) -> str:
    """Point imports of ``components.*`` and of helper modules at the private package.

    ``inside``: the file lives in the package (relative imports) rather than beside it.
    """
    target = "." if inside else f"{package}."
    text = re.sub(r"^(\s*)from components\.(\w+) import", lambda m: f"{m[1]}from {target}{m[2]} import", text,
                  flags=re.M)
    helpers = "|".join(sorted(_helpers()))
    if helpers:
        text = re.sub(rf"^(\s*)from ({helpers}) import", lambda m: f"{m[1]}from {target}{m[2]} import", text,
                      flags=re.M)
    return text


def _stage(name: str, folder: Path) -> tuple:
    """Write the slave script and its private package into ``folder``; returns (script, package dir)."""
    package = private_name(name)
    files = packed_files(SCRIPTS[name])
    pkg = folder / package
    pkg.mkdir()
    (pkg / "__init__.py").write_text(f'"""Private copy of delta-cosim {components.__version__} code for {name}.fmu."""\n')
    for key, path in files.items():
        if key is not None:
            (pkg / key).write_text(_rewrite(path.read_text(), package, inside=True))
    script = folder / f"{package}_{Path(SCRIPTS[name]).stem}.py"
    script.write_text(_rewrite(files[None].read_text(), package, inside=False))
    return script, pkg


def _forget(prefix: str) -> None:
    """Drop the build's own imports of the staged modules, so the FMUs import what they carry."""
    for module in [m for m in sys.modules if m.startswith(prefix)]:
        del sys.modules[module]


def build_fmus(out_dir=DEFAULT_OUT, names=None) -> dict:
    """Build the FMUs (all, or ``names``) into ``out_dir``; returns {model name: path}.

    Each gets the shim when :func:`fmus.pythonfmu_shim.unavailable_reason` is None.
    """
    from pythonfmu import FmuBuilder

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    built = {}
    with tempfile.TemporaryDirectory(prefix="delta_shim_") as shim_dir:
        shim = None
        if pythonfmu_shim.unavailable_reason() is None:
            shim = pythonfmu_shim.compile_shim(Path(shim_dir) / "pythonfmu_shim.so")
        for name in names or SCRIPTS:
            if name not in SCRIPTS:
                raise ValueError(f"unknown FMU {name!r}; known: {sorted(SCRIPTS)}")
            with tempfile.TemporaryDirectory(prefix="delta_fmu_") as tmp:
                folder = Path(tmp)
                script, pkg = _stage(name, folder)
                req = folder / "requirements.txt"
                req.write_text(_requirements())
                try:
                    path = FmuBuilder.build_FMU(script, dest=out, project_files=[pkg, req], **_OPTIONS)
                finally:
                    # the builder imports the script from its folder and leaves that on sys.path
                    while str(folder) in sys.path:
                        sys.path.remove(str(folder))
                    _forget(pkg.name)
            if shim is not None:
                pythonfmu_shim.add_shim(path, shim)
            built[name] = Path(path)
    return built


def is_current(name: str, path: Path) -> bool:
    """True when the FMU file at ``path`` carries the private package the current sources give."""
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
    except (OSError, zipfile.BadZipFile):
        return False
    shim_wanted = pythonfmu_shim.unavailable_reason() is None
    return (f"resources/{private_name(name)}/__init__.py" in names
            and (pythonfmu_shim.CONFIG_NAME in names or not shim_wanted))


def ensure_fmus(out_dir=DEFAULT_OUT) -> dict:
    """The FMUs in ``out_dir``, (re)built when missing or not built from the current sources."""
    out = Path(out_dir)
    paths = {name: out / f"{name}.fmu" for name in SCRIPTS}
    stale = [n for n, p in paths.items() if not is_current(n, p)]
    if stale:
        paths.update(build_fmus(out, stale))
    return paths
