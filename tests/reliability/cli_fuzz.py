"""Seeded fuzz of the command line: damaged scenario files and damaged FMU archives, each one given to
``delta-cosim run`` in a process of its own, with its own empty working folder and TMPDIR.

Cases: mutants of ``orchestrator/scenarios/star.toml`` (lines dropped or duplicated, numbers replaced by
nan, inf, -1, 0, strings, lists, booleans or literals too big for 64 bits, the file truncated, random
bytes inserted, strings emptied or made very long, keys renamed, two of these at once) and archives
made from the built plant FMUs (empty, truncated, not a zip, members missing or garbled, members that
would land outside the extraction folder, other FMI versions, random bytes flipped).

Every case must end with exit status 0, 1 or 2 and no traceback; a refusal (2) with one line
"delta-cosim: error: <file>: <reason>" (an FMU's log may follow it); a failure (1) with error.txt naming
the FMU; nothing written outside --out and the FMU folder; no crash.txt. :func:`violations` says what
a case broke; ``python tests/reliability/cli_fuzz.py --seed N`` runs them all and prints the counts.
"""
from __future__ import annotations

import argparse
import collections
import os
import re
import shutil
import stat
import subprocess
import sys
import tempfile
import time
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
STAR = ROOT / "orchestrator" / "scenarios" / "star.toml"
SEED = 20261218
SCENARIOS, ARCHIVES = 120, 24          #: seeded cases; the fixed ones come on top
STOP_TIME = "0.01"                     #: s, each run's --stop-time
TIMEOUT = 180.0                        #: s, a case still running then is a violation (a hang)
PLANTS = ("DeltaPlant", "DeltaPlantNative", "DeltaPlantNative3")
NUMBER = re.compile(r"(?<== )-?\d[\d_]*(\.\d+)?([eE][-+]?\d+)?(?=\s|$)")
STRING = re.compile(r'"[^"\n]*"')
KEY = re.compile(r"^(\s*)([A-Za-z_][A-Za-z0-9_]*)(\s*=)", re.M)
REPLACEMENTS = ("nan", "inf", "-inf", "-1", "0", '"text"', "[1, 2]", "[]", "true", "false", "1e400", "-1e400",
                "99999999999999999999", "{ a = 1 }", '""')
CONTROLLER = 'step_size_parameter = "sample_time"'
NOT_DIGITS = bytes(b for b in range(256) if not (48 <= b <= 57))   # a digit in a number makes a long run, not bad input


@dataclass
class Case:
    """One fuzz case: ``kind`` (the mutation), ``files`` ({name: bytes} written into the case's input folder)
    and the arguments after ``delta-cosim run`` (``{in}`` is the input folder)."""
    kind: str
    what: str
    files: dict
    args: list
    outside: list = field(default_factory=list)    #: paths an archive member aims at: must not exist after


# ---------------------------------------------------------------------------------------------------------------
# scenario mutants

def _lines(text: str) -> list:
    return text.splitlines(keepends=True)


def _pick(rng, items):
    return items[int(rng.integers(len(items)))]


def _mutate_text(text: str, rng) -> tuple:
    """(kind, description, new text): one seeded edit of a scenario's text."""
    lines = _lines(text)
    numbers = [(n, m) for n, line in enumerate(lines) for m in NUMBER.finditer(line.split("#")[0])]
    strings = [(n, m) for n, line in enumerate(lines) for m in STRING.finditer(line.split("#")[0])]
    keys, tables = list(KEY.finditer(text)), list(re.finditer(r"^\[+([^\]\n]+)\]+", text, re.M))
    gains = CONTROLLER in text and "[fmus.controller.parameters]" not in text
    ops = ["drop", "duplicate"] * bool(lines) + ["number"] * 3 * bool(numbers) + \
        ["empty string", "long string", "string to other"] * bool(strings) + ["rename key"] * bool(keys) + \
        ["rename table"] * bool(tables) + ["controller gain"] * 2 * gains
    if not ops:
        return "nothing to edit", "an empty file", text
    op = _pick(rng, ops)
    if op in ("drop", "duplicate"):
        i = int(rng.integers(len(lines)))
        kept = lines[:i] + lines[i + 1:] if op == "drop" else lines[:i + 1] + lines[i:]
        return op, f"line {i + 1} {'dropped' if op == 'drop' else 'duplicated'}: {lines[i].strip()!r}", "".join(kept)
    if op == "number":
        n, m = _pick(rng, numbers)
        new = _pick(rng, REPLACEMENTS)
        lines[n] = lines[n][:m.start()] + new + lines[n][m.end():]
        return op, f"line {n + 1}: {m.group()} -> {new}", "".join(lines)
    if op in ("empty string", "long string", "string to other"):
        n, m = _pick(rng, strings)
        if op == "empty string":
            new = '""'
        elif op == "long string":
            new = '"' + _pick(rng, ["x", "/", ".", "planner.", "0,0,-0.45;"]) * int(rng.integers(300, 6000)) + '"'
        else:
            new = _pick(rng, ["1", "0.5", "true", "[]", '["a", "b"]', "nan", "{}"])
        lines[n] = lines[n][:m.start()] + new + lines[n][m.end():]
        return op, f"line {n + 1}: {m.group()[:40]} -> {new[:40]}", "".join(lines)
    if op == "rename key":
        m = _pick(rng, keys)
        new = _pick(rng, [m.group(2) + "_x", m.group(2).upper(), m.group(2)[:-1], "fmu", "from", "mode"])
        return op, f"key {m.group(2)!r} -> {new!r}", text[:m.start(2)] + new + text[m.end(2):]
    if op == "controller gain":      # a gain, sane or not: the loop may diverge (exit 1) or be refused
        key = _pick(rng, ['"Kp[1]"', '"Kd[2]"', '"Ki[3]"', "Kp", '"Kp[4]"'])
        value = _pick(rng, [f"{10 ** rng.uniform(0, 9):.4g}", f"{-10 ** rng.uniform(0, 3):.4g}", *REPLACEMENTS])
        added = f'{CONTROLLER}\n[fmus.controller.parameters]\n{key} = {value}'
        return op, f"controller parameter {key} = {value}", text.replace(CONTROLLER, added, 1)
    m = _pick(rng, tables)
    name = m.group(1)
    new = _pick(rng, [name + "x", name.split(".")[0], name.replace(".", ". "), name + ".extra", "fmus"])
    return op, f"table [{name}] -> [{new}]", text[:m.start(1)] + new + text[m.end(1):]


def _mutate_bytes(data: bytes, rng) -> tuple:
    """(kind, description, new bytes): the file truncated, or random bytes inserted."""
    if not data:
        return "random bytes", "2 random bytes into an empty file", b"\xff\xfe"
    if rng.random() < 0.5:
        cut = int(rng.integers(len(data)))
        return "truncated", f"truncated to {cut} bytes", data[:cut]
    at, n = int(rng.integers(len(data))), int(rng.integers(1, 9))
    junk = bytes(NOT_DIGITS[int(k)] for k in rng.integers(len(NOT_DIGITS), size=n))
    return "random bytes", f"{n} random bytes {junk!r} at offset {at}", data[:at] + junk + data[at:]


def scenario_cases(seed: int, count: int = SCENARIOS) -> list:
    """``count`` seeded mutants of star.toml (one or two edits each), then the fixed ones."""
    rng = np.random.default_rng(seed)
    star = STAR.read_text()
    cases = []
    for _ in range(count):
        text, kinds, whats = star, [], []
        for _ in range(1 if rng.random() < 0.8 else 2):
            if rng.random() < 0.2:
                kind, what, data = _mutate_bytes(text.encode("utf-8", "surrogateescape"), rng)
                text = data.decode("utf-8", "surrogateescape")
            else:
                kind, what, text = _mutate_text(text, rng)
            kinds.append(kind)
            whats.append(what)
        data = text.encode("utf-8", "surrogateescape")
        cases.append(Case(" + ".join(kinds), "; ".join(whats), {"scenario.toml": data}, ["{in}/scenario.toml"]))
    fixed = {
        "not UTF-8": star.replace("# s\n", "# s \xe9\n", 1).encode("latin-1"),
        "binary": bytes(rng.integers(256, size=4096, dtype=np.uint8)),
        "empty": b"",
        "UTF-8 BOM": b"\xef\xbb\xbf" + star.encode(),
        "acceleration = true": star.replace("acceleration = 1.0", "acceleration = true").encode(),
        "1e400": star.replace("samples_per_segment = 10", "samples_per_segment = 1e400").encode(),
        "inf integer": star.replace("samples_per_segment = 10", "samples_per_segment = inf").encode(),
        "5,000-character fmu": star.replace('fmu = "DeltaPlant"', 'fmu = "' + "p" * 5000 + '.fmu"').encode(),
        "a gain that drives the robot out of its workspace": star.replace(
            CONTROLLER, f'{CONTROLLER}\n[fmus.controller.parameters]\n"Kp[1]" = 1e9').encode(),
    }
    for what, data in fixed.items():
        cases.append(Case("fixed scenario", what, {"scenario.toml": data}, ["{in}/scenario.toml"]))
    cases.append(Case("fixed scenario", ".ssp given as the scenario", {"star.ssp": b"PK\x03\x04" + bytes(300)},
                      ["{in}/star.ssp"]))
    return cases


# ---------------------------------------------------------------------------------------------------------------
# damaged archives

def _members(src) -> list:
    with zipfile.ZipFile(src) as z:
        return [(info, z.read(info.filename)) for info in z.infolist()]


def _zip(members) -> bytes:
    """A zip archive of (ZipInfo or name, bytes) members."""
    import io

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for info, data in members:
            z.writestr(info, data)
    return buf.getvalue()


def _edited(src, name=None, data=None, drop=(), add=()) -> bytes:
    """``src``'s members, ``name`` replaced by ``data``, names in ``drop`` left out, ``add`` appended."""
    out = [(i, data if i.filename == name else d) for i, d in _members(src) if i.filename not in drop]
    return _zip(out + list(add))


def _md(src) -> bytes:
    return dict((i.filename, d) for i, d in _members(src))["modelDescription.xml"]


def _symlink(name: str, target: str):
    info = zipfile.ZipInfo(name)
    info.create_system = 3
    info.external_attr = (stat.S_IFLNK | 0o777) << 16
    return info, target.encode()


def _flip_inside(raw: bytes, src, member: str) -> bytes:
    """``raw`` (the archive's bytes) with a byte of ``member``'s compressed data flipped (a CRC error)."""
    with zipfile.ZipFile(src) as z:
        info = z.getinfo(member)
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    at = start + info.compress_size // 2
    return raw[:at] + bytes([raw[at] ^ 0xFF]) + raw[at + 1:]


def archive_cases(seed: int, plants: dict, count: int = ARCHIVES) -> list:
    """Damaged copies of the plant FMUs (``plants``: {name: path}), each given as ``--plant``: the fixed
    damages, then ``count`` seeded ones (bytes flipped, cut or removed at random places)."""
    rng = np.random.default_rng(seed + 1)
    plant, native, native3 = (Path(plants[n]) for n in PLANTS)
    raw, md = plant.read_bytes(), _md(plant).decode()
    so = "binaries/linux64/DeltaPlant.so"
    fixed = {
        "empty file": b"",
        "not a zip": bytes(rng.integers(256, size=4096, dtype=np.uint8)),
        "truncated to half": raw[:len(raw) // 2],
        "end of the central directory cut": raw[:-30],
        "empty zip": _zip([]),
        "no modelDescription.xml": _edited(plant, drop={"modelDescription.xml"}),
        "modelDescription not XML": _edited(plant, "modelDescription.xml", b"\x00\x01 not xml at all"),
        "modelDescription cut in half": _edited(plant, "modelDescription.xml", md[:len(md) // 2].encode()),
        "modelDescription of another root": _edited(plant, "modelDescription.xml", b"<html><body/></html>"),
        "fmiVersion 1.0": _edited(plant, "modelDescription.xml", md.replace('fmiVersion="2.0"', 'fmiVersion="1.0"')
                                  .encode()),
        "fmiVersion 4.0": _edited(plant, "modelDescription.xml", md.replace('fmiVersion="2.0"', 'fmiVersion="4.0"')
                                  .encode()),
        "no fmiVersion": _edited(plant, "modelDescription.xml", md.replace('fmiVersion="2.0"', "").encode()),
        "no binary for this platform": _edited(plant, drop={so}),
        "binary not a library": _edited(plant, so, b"\x7fELF but not really" * 8),
        "modelIdentifier renamed": _edited(plant, "modelDescription.xml",
                                           md.replace('modelIdentifier="DeltaPlant"', 'modelIdentifier="Other"')
                                           .encode()),
        "contract input dropped": _edited(plant, "modelDescription.xml", md.replace('name="tau[3]"', 'name="t3"')
                                          .encode()),
        "binary CRC error": _flip_inside(raw, plant, so),
        "modelDescription CRC error": _flip_inside(raw, plant, "modelDescription.xml"),
        "member '..\\escaped.txt'": _edited(plant, add=[("..\\escaped.txt", b"out")]),
        "member 'C:/escaped.txt'": _edited(plant, add=[("C:/escaped.txt", b"out")]),
        "symlink member": _edited(plant, add=[_symlink("resources/link", "/etc/passwd")]),
        "a valid copy (control)": raw,
        "native plant, GUID changed": _edited(native, "modelDescription.xml", re.sub(
            r'guid="[^"]*"', 'guid="{00000000-0000-0000-0000-000000000000}"', _md(native).decode()).encode()),
        "FMI 3.0 plant, truncated": native3.read_bytes()[:len(native3.read_bytes()) * 2 // 3],
    }
    cases = [Case("fixed archive", what, {"plant.fmu": data}, ["--plant", "{in}/plant.fmu"])
             for what, data in fixed.items()]
    # members aimed outside the extraction folder: an absolute path into the case's own folder, and ..
    cases.append(Case("fixed archive", "absolute member path", {}, ["--plant", "{in}/plant.fmu"],
                      outside=["{case}/escaped_absolute.txt"]))
    cases.append(Case("fixed archive", "member '../escaped.txt'",
                      {"plant.fmu": _edited(plant, add=[("../escaped.txt", b"out")])}, ["--plant", "{in}/plant.fmu"]))
    cases.append(Case("fixed archive", "member 'resources/../../escaped.txt'",
                      {"plant.fmu": _edited(plant, add=[("resources/../../escaped.txt", b"out")])},
                      ["--plant", "{in}/plant.fmu"]))
    bases = [plant, native, native3]
    for _ in range(count):
        base = bases[int(rng.integers(len(bases)))]
        data = bytearray(base.read_bytes())
        how = rng.choice(["flip", "cut", "remove"])
        if how == "flip":
            at = sorted(int(a) for a in rng.integers(len(data), size=int(rng.integers(1, 17))))
            for a in at:
                data[a] ^= int(rng.integers(1, 256))
            what = f"{base.name}: bytes flipped at {at[:4]}{'...' if len(at) > 4 else ''}"
        elif how == "cut":
            n = int(rng.integers(len(data)))
            data, what = data[:n], f"{base.name}: cut to {n} bytes"
        else:
            a = int(rng.integers(len(data)))
            n = int(rng.integers(1, 2000))
            data, what = data[:a] + data[a + n:], f"{base.name}: {n} bytes removed at {a}"
        cases.append(Case("seeded archive", what, {"plant.fmu": bytes(data)}, ["--plant", "{in}/plant.fmu"]))
    return cases


# ---------------------------------------------------------------------------------------------------------------
# running a case and checking what it did

def _command() -> list:
    script = Path(sys.executable).with_name("delta-cosim")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "orchestrator.cli"]


def _listing(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*"))} if folder.exists() else {}


def run_case(case: Case, fmu_dir, work: Path, plant=None) -> dict:
    """Run one case in ``work`` (a new folder: in/, cwd/, tmp/, out/) and return what it did and what it broke."""
    work.mkdir(parents=True)
    inputs, cwd, tmp, out = work / "in", work / "cwd", work / "tmp", work / "out"
    for folder in (inputs, cwd, tmp):
        folder.mkdir()
    outside = [p.format(case=work) for p in case.outside]
    files = dict(case.files)
    if outside:    # the absolute member aims into this case's own folder
        files["plant.fmu"] = _edited(plant, add=[(outside[0], b"out")])
    for name, data in files.items():
        (inputs / name).write_bytes(data)
    before_in, before_fmus = _listing(inputs), _listing(Path(fmu_dir))
    args = [a.format(**{"in": inputs}) for a in case.args]
    cmd = _command() + ["run", *args, "--stop-time", STOP_TIME, "--out", str(out), "--fmu-dir", str(fmu_dir)]
    env = {**os.environ, "TMPDIR": str(tmp), "PYTHONDONTWRITEBYTECODE": "1"}
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=cwd, env=env, stdin=subprocess.DEVNULL, capture_output=True, timeout=TIMEOUT)
        code, stdout, stderr = (proc.returncode, proc.stdout.decode(errors="replace"),
                                proc.stderr.decode(errors="replace"))
    except subprocess.TimeoutExpired:
        code, stdout, stderr = None, "", ""
    result = {"kind": case.kind, "what": case.what, "code": code, "stdout": stdout, "stderr": stderr,
              "wall_s": time.perf_counter() - t0}
    result["violations"] = violations(result, out, case) + _written_outside(cwd, tmp, inputs, before_in, fmu_dir,
                                                                               before_fmus, outside)
    return result


def said(stderr: str) -> list:
    """stderr without the progress bar and the build notices."""
    return [ln for ln in stderr.splitlines() if ln.strip() and not ln.startswith(("run [", "delta-cosim: building"))]


def violations(result: dict, out: Path, case: Case) -> list:
    """What a case's exit status, stdout, stderr and --out folder break of the rules (module docstring)."""
    code, lines, bad = result["code"], said(result["stderr"]), []
    if code is None:
        return [f"still running after {TIMEOUT:g} s"]
    if code not in (0, 1, 2):
        bad.append(f"exit status {code}")
    if "Traceback" in result["stdout"] + result["stderr"]:
        bad.append("a traceback was printed")
    if list(out.rglob("crash.txt")) or "unexpected error" in result["stderr"]:
        bad.append("an unexpected error (crash.txt)")
    if code == 2:
        if not lines or not lines[0].startswith("delta-cosim: error: "):
            bad.append(f"a refusal without its line: {lines[:2]}")
        else:
            reason = lines[0][len("delta-cosim: error: "):]
            if not re.search(r"\.(toml|fmu|ssp)\b|^--", reason) or len(reason.split(": ", 1)) < 2 or \
                    not reason.split(": ", 1)[1].strip():
                bad.append(f"a refusal that names no file or no reason: {lines[0]}")
            if len(lines) > 1 and lines[1].strip() != "FMU log:":
                bad.append(f"a refusal of more than one line (and not an FMU's log): {lines[:3]}")
            if not lines[-1].strip():
                bad.append("a refusal whose last line is empty")
        if (out / "results.csv").exists():
            bad.append("a refusal that wrote results.csv (it must come before any step)")
    if code == 1:
        error = out / "error.txt"
        if not error.is_file() or "FMU '" not in error.read_text():
            bad.append(f"exit 1 without an error.txt naming the FMU: {lines[-2:]}")
    if code == 0 and not (out / "metrics.json").is_file():
        bad.append("exit 0 without metrics.json")
    return bad


def _written_outside(cwd, tmp, inputs, before_in, fmu_dir, before_fmus, outside) -> list:
    bad = []
    for folder, name in ((cwd, "the working folder"), (tmp, "TMPDIR")):
        left = sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))
        if left:
            bad.append(f"{name} is not empty: {left[:5]}")
    if _listing(inputs) != before_in:
        bad.append("the input folder changed")
    if _listing(Path(fmu_dir)) != before_fmus:
        bad.append("the FMU folder changed")
    for path in outside:
        if Path(path).exists():
            bad.append(f"an archive member was written outside the extraction: {path}")
    return bad


def run_all(cases, fmu_dir, work: Path, plant, workers: int = 2) -> list:
    """Every case, ``workers`` at a time, each in work/<index>; the results in case order."""
    with ThreadPoolExecutor(workers) as pool:
        return list(pool.map(lambda ic: run_case(ic[1], fmu_dir, work / f"{ic[0]:03d}", plant), enumerate(cases)))


STAGES = (("not valid TOML", "TOML syntax"), ("not UTF-8 text", "encoding"), ("binary file", "encoding"),
          ("FMU log:", "an FMU refused its parameters"), ("unsafe archive member", "archive member"),
          ("not an FMU", "archive"), ("modelDescription", "archive"), ("no binary", "archive"),
          ("cannot be extracted", "archive"), ("library failed", "archive"), ("fmi2Instantiate", "archive"),
          ("is a Real, got", "value type"), ("is a String, got", "value type"), ("is an Integer, got", "value type"),
          ("is a Boolean, got", "value type"), ("overflows", "number"), ("beyond 64 bits", "number"),
          ("has no variable", "names and wiring"), ("not an output", "names and wiring"),
          ("refers to", "names and wiring"), ("[metrics]", "names and wiring"), ("contract", "names and wiring"),
          ("could not plan", "the planner's own check"), ("not an SSP archive", "the SSP reader"))
"""(text in a refusal, the check it names), first match wins; anything else: the scenario's keys and values."""


def stage(result: dict) -> str:
    """Which check refused a case (exit 2): the TOML parser, the encoding, a scenario check, an FMU..."""
    text = "\n".join(said(result["stderr"]))
    return next((name for needle, name in STAGES if needle in text), "the scenario's keys and values")


def counts(results) -> dict:
    """{"scenario"|"archive": Counter of exit statuses}."""
    out = {"scenario": collections.Counter(), "archive": collections.Counter()}
    for r in results:
        out["archive" if "archive" in r["kind"] else "scenario"][r["code"]] += 1
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=int(os.environ.get("DELTA_FUZZ_SEED", SEED)))
    ap.add_argument("--fmu-dir", default=str(ROOT / "build" / "fmus"))
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    from fmus.build import ensure_fmus

    plants = ensure_fmus(args.fmu_dir, ("DeltaPlanner", "DeltaController") + PLANTS)
    cases = scenario_cases(args.seed) + archive_cases(args.seed, plants)
    work = Path(tempfile.mkdtemp(prefix="delta-cli-fuzz-"))
    try:
        t0 = time.perf_counter()
        results = run_all(cases, args.fmu_dir, work, plants["DeltaPlant"], args.workers)
        wall = time.perf_counter() - t0
    finally:
        shutil.rmtree(work, ignore_errors=True)
    for what, c in counts(results).items():
        print(f"{what} cases: {sum(c.values())}; exit 0: {c[0]}, exit 1: {c[1]}, exit 2: {c[2]}"
              f"{', other: ' + str({k: v for k, v in c.items() if k not in (0, 1, 2)}) if set(c) - {0, 1, 2} else ''}")
    for code in (0, 1, 2):
        walls = sorted(r["wall_s"] for r in results if r["code"] == code)
        if walls:
            print(f"    exit {code}: {len(walls)} cases, {sum(walls):.0f} s in all, "
                  f"median {walls[len(walls) // 2]:.2f} s")
    stages = collections.Counter(stage(r) for r in results if r["code"] == 2)
    print("    refused by: " + ", ".join(f"{name} {n}" for name, n in stages.most_common()))
    broken = [r for r in results if r["violations"]]
    for r in broken:
        print(f"VIOLATION {r['kind']} ({r['what'][:120]}): {r['violations']}\n    {said(r['stderr'])[-3:]}")
    print(f"seed {args.seed}: {len(results)} cases in {wall:.0f} s with {args.workers} workers; "
          f"{len(broken)} violations")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
