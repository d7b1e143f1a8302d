"""Build our FMUs: the pythonfmu ones, and the native plant where a C compiler is found.

The built-in FMUs (:data:`fmus.BUILT_IN`): DeltaPlanner, DeltaController and DeltaPlant
(pythonfmu, what the paper's experiment needs), DeltaMultibody (pythonfmu over MuJoCo,
with the optional extra ``multibody``), DeltaPlantNative and DeltaPlantNative3 (C,
:mod:`fmus.native.build`). :func:`unavailable` says in one line why one cannot be built
here.

A pythonfmu FMU:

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
import functools
import hashlib
import importlib.metadata
import importlib.util
import json
import os
import re
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import components
from components.cache_folder import cache_folder

from . import BUILT_IN, DEFAULT, FMU_DIR, pythonfmu_shim
from .native import build as native

SOURCES = Path(__file__).resolve().parent / "sources"
COMPONENTS = Path(components.__file__).resolve().parent
DEFAULT_OUT = Path(FMU_DIR)

_STATEFUL = dict(canGetAndSetFMUstate=True, canSerializeFMUstate=True, canHandleVariableCommunicationStepSize=True)
#: what a vendor's multibody export typically declares: no FMU state, its own fixed step
_VENDOR = dict(canGetAndSetFMUstate=False, canSerializeFMUstate=False, canHandleVariableCommunicationStepSize=False)


@dataclass(frozen=True)
class PythonFmu:
    """How one pythonfmu FMU is built."""

    script: str                              #: slave script in sources/
    options: dict                            #: pythonfmu builder options (capability flags)
    requirements: tuple = ("numpy", "scipy")  #: distributions for resources/requirements.txt
    extra: str = ""                          #: the optional extra that installs what it needs


PYTHON_FMUS = {
    "DeltaPlanner": PythonFmu("delta_planner_fmu.py", _STATEFUL),
    "DeltaController": PythonFmu("delta_controller_fmu.py", _STATEFUL),
    "DeltaPlant": PythonFmu("delta_plant_fmu.py", _STATEFUL),
    "DeltaPlantElastic": PythonFmu("delta_elastic_fmu.py", dict(canHandleVariableCommunicationStepSize=True)),
    "DeltaMultibody": PythonFmu("delta_multibody_fmu.py", _VENDOR, ("numpy", "scipy", "mujoco"), "multibody"),
}
SCRIPTS = {name: fmu.script for name, fmu in PYTHON_FMUS.items()}
"""FMU model name -> slave script."""


def unavailable(name: str):
    """None when the built-in FMU ``name`` can be built here, else one line saying why not."""
    if name in native.FMUS:
        return native.unavailable_reason()
    if name not in PYTHON_FMUS:
        raise ValueError(f"unknown FMU {name!r}; known: {list(BUILT_IN)}")
    for dist in PYTHON_FMUS[name].requirements:
        if importlib.util.find_spec(dist) is None:
            return (f"{name}.fmu not built: it needs {dist}, which is not installed "
                    f"(pip install -e '.[{PYTHON_FMUS[name].extra}]')")
    return None


@functools.lru_cache(maxsize=None)
def _version(dist: str):
    """The installed version of ``dist``, or None (looked up once a process: each look-up reads metadata)."""
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def _requirements(name: str) -> str:
    lines = []
    for dist in PYTHON_FMUS[name].requirements:
        version = _version(dist)
        lines.append(dist if version is None else f"{dist}>={version.split('.')[0]}")
    return "\n".join(lines) + "\n"


def _helpers() -> set:
    """Module names of the helper modules in ``sources/`` (everything but the slave scripts)."""
    return {p.stem for p in SOURCES.glob("*.py")} - {Path(s).stem for s in SCRIPTS.values()}


IMPORTS = {}
"""(path, helper module names, source text) -> what :func:`_imports` found: the FMUs share most of their
files, and the freshness check of every run reads them; each text is parsed once a process, and once at
all while it does not change (:func:`known_imports`)."""


def _cache_file() -> Path:
    """Where what the sources import is kept between processes, keyed by their text: in our cache folder
    (:func:`components.cache_folder.cache_folder`)."""
    return cache_folder() / "fmu-source-imports.json"


@functools.lru_cache(maxsize=1)
def known_imports() -> dict:
    """{key of a source text: [components modules, helper modules]} as kept by earlier processes."""
    try:
        known = json.loads(_cache_file().read_text())
        return known if isinstance(known, dict) else {}
    except (OSError, ValueError):
        return {}


def _remember_imports(key: str, found) -> None:
    known = known_imports()
    known[key] = [sorted(found[0]), sorted(found[1])]
    path = _cache_file()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".fmu-source-imports-", dir=path.parent)
        with os.fdopen(fd, "w") as fh:
            json.dump(known, fh)
        os.replace(tmp, path)
    except OSError:
        pass                # no cache folder: parse again next time


def _statements(tree):
    """Every statement of a module, nested ones included. An import is a statement, so this finds every
    one that walking all the nodes would, without visiting the expressions (most of the nodes)."""
    todo = list(tree.body)
    while todo:
        node = todo.pop()
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            for child in getattr(node, field, ()):
                todo.extend(child.body if isinstance(child, (ast.ExceptHandler, ast.match_case)) else [child])


def _imports(path: Path, helpers=None) -> tuple:
    """(components modules, helper modules) that the file at ``path`` imports."""
    helpers = frozenset(_helpers() if helpers is None else helpers)
    key = (path, helpers, path.read_text())
    if key not in IMPORTS:
        in_components = path.parent == COMPONENTS
        stored = hashlib.sha256(repr((in_components, sorted(helpers), key[2])).encode()).hexdigest()
        found = known_imports().get(stored)
        if found is None:
            found = _parse_imports(key[2], in_components, helpers)
            _remember_imports(stored, found)
        IMPORTS[key] = (frozenset(found[0]), frozenset(found[1]))
    mods, found = IMPORTS[key]
    return set(mods), set(found)


def _parse_imports(text: str, in_components: bool, helpers) -> tuple:
    mods, found = set(), set()
    for node in _statements(ast.parse(text)):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level == 1 and in_components:
            mods.update([node.module] if node.module else [a.name for a in node.names])   # from . import x
        elif node.level == 0 and node.module and node.module.startswith("components."):
            mods.add(node.module.split(".", 1)[1])
        elif node.level == 0 and node.module in helpers:
            found.add(node.module)
    return mods, found


def packed_files(script: str) -> dict:
    """Files packed with a slave script: {name inside the private package: source path}.

    The slave script itself is under the key ``None``.
    """
    files, todo, known = {}, [SOURCES / script], _helpers()
    while todo:
        path = todo.pop()
        mods, helpers = _imports(path, known)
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
    for extra in (Path(__file__).read_bytes(), _requirements(name).encode(),
                  repr(sorted(PYTHON_FMUS[name].options.items())).encode(),
                  _version("pythonfmu").encode(), pythonfmu_shim.SOURCE.read_bytes()):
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


def _build_python(names, out: Path) -> dict:
    import pythonfmu
    from pythonfmu import FmuBuilder

    if not FmuBuilder.has_binary():
        # a pythonfmu FMU puts its resources/ (with a copy of pythonfmu, without binaries) on sys.path:
        # in a process that ran one before importing pythonfmu, that copy is what "import pythonfmu" finds
        raise RuntimeError(f"pythonfmu imported from {Path(pythonfmu.__file__).parent} has no FMU binaries: "
                           f"import pythonfmu before loading any pythonfmu FMU in this process")

    built = {}
    with tempfile.TemporaryDirectory(prefix="delta_shim_") as shim_dir:
        shim = None
        if pythonfmu_shim.unavailable_reason() is None:
            shim = pythonfmu_shim.compile_shim(Path(shim_dir) / "pythonfmu_shim.so")
        for name in names:
            with tempfile.TemporaryDirectory(prefix="delta_fmu_") as tmp:
                folder = Path(tmp)
                script, pkg = _stage(name, folder)
                req = folder / "requirements.txt"
                req.write_text(_requirements(name))
                try:
                    path = FmuBuilder.build_FMU(script, dest=out, project_files=[pkg, req],
                                                **PYTHON_FMUS[name].options)
                finally:
                    # the builder imports the script from its folder and leaves that on sys.path
                    while str(folder) in sys.path:
                        sys.path.remove(str(folder))
                    _forget(pkg.name)
            if shim is not None:
                pythonfmu_shim.add_shim(path, shim)
            built[name] = Path(path)
    return built


def build_fmus(out_dir=DEFAULT_OUT, names=None) -> dict:
    """Build FMUs into ``out_dir``; returns {model name: path}.

    ``names``: the built-in FMUs to build; by default every one that can be built here
    (:func:`unavailable` says why one cannot). A pythonfmu FMU gets the shim when
    :func:`fmus.pythonfmu_shim.unavailable_reason` is None.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if names is None:
        names = [n for n in BUILT_IN if unavailable(n) is None]
    for name in names:
        why = unavailable(name)
        if why is not None:
            raise ValueError(why)
    built = _build_python([n for n in names if n in PYTHON_FMUS], out)
    if any(n in native.FMUS for n in names):
        built.update({n: p for n, p in native.build_native_fmus(out).items() if n in names})
    return {n: built[n] for n in names}


def is_current(name: str, path: Path) -> bool:
    """True when the FMU file at ``path`` is what the current sources would build."""
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            description = z.read("modelDescription.xml") if name in native.FMUS else b""
    except (OSError, KeyError, zipfile.BadZipFile):
        return False
    if name in native.FMUS:
        return native.is_current(name, description)
    shim_wanted = pythonfmu_shim.unavailable_reason() is None
    return (f"resources/{private_name(name)}/__init__.py" in names
            and (pythonfmu_shim.CONFIG_NAME in names or not shim_wanted))


def ensure_fmus(out_dir=DEFAULT_OUT, names=DEFAULT, announce=None) -> dict:
    """The built-in FMUs ``names`` in ``out_dir``, (re)built when missing or not built from the current sources.

    ``announce(names)``, if given, is called with the names about to be built (nothing when all are current)."""
    out = Path(out_dir)
    paths = {name: out / f"{name}.fmu" for name in names}
    stale = [n for n, p in paths.items() if not is_current(n, p)]
    if stale:
        if announce is not None:
            announce(stale)
        paths.update(build_fmus(out, stale))
    return paths
