"""Bad input never meets a traceback (issue 18): every command refuses it with exit 2 and one line naming
the file, the key or archive member, and the reason; an unexpected error prints one line and leaves its
traceback in crash.txt (exit 1)."""
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmu_edit import copy_fmu

from orchestrator.cli import main
from orchestrator.system.reading import scenario_kind
from orchestrator.system.scenario import DEFAULT_SCENARIO

STAR = DEFAULT_SCENARIO.read_text()


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths):
    return str(next(iter(fmu_paths.values())).parent)


def _refused(capfd, code) -> str:
    """The one line of a refusal (asserting exit 2, one line, no traceback anywhere)."""
    out, err = capfd.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in out + err, err
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("delta-cosim: error: "), lines
    return lines[0]


def _run(path, tmp_path, fmu_dir, *extra):
    return main(["run", str(path), "--stop-time", "0.01", "--out", str(tmp_path / "out"), "--fmu-dir", fmu_dir,
                 *extra])


def _scenario(tmp_path, text, name="bad.toml"):
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


# --- the examples of the issue, one by one ------------------------------------------------------------------

def test_a_scenario_with_bytes_that_are_not_utf8_names_the_offset(tmp_path, fmu_dir, capfd):
    data = STAR.replace("# s\n", "# s \xe9\n", 1).encode("latin-1")      # saved in another encoding
    path = _scenario(tmp_path, data)
    offset = data.index(b"\xe9")
    line = _refused(capfd, _run(path, tmp_path, fmu_dir))
    line_no = data[:offset].count(b"\n") + 1
    assert f"{path}: not UTF-8 text: byte 0xe9 at offset {offset} (line {line_no}," in line
    assert not (tmp_path / "out").exists()


def test_a_binary_file_given_as_the_scenario_is_said_to_be_one(tmp_path, fmu_dir, capfd):
    path = _scenario(tmp_path, bytes(range(256)) * 8, "scenario.toml")
    assert _refused(capfd, _run(path, tmp_path, fmu_dir)) == \
        f"delta-cosim: error: {path}: binary file: not a TOML scenario"


@pytest.fixture(scope="module")
def ssp_archive(tmp_path_factory, fmu_dir):
    out = tmp_path_factory.mktemp("ssp") / "star.ssp"
    assert main(["export-ssp", "--out", str(out), "--stop-time", "0.01", "--fmu-dir", fmu_dir]) == 0
    return out


def test_an_ssp_archive_given_as_the_scenario_runs(tmp_path, fmu_dir, ssp_archive, capfd):
    """Once SSP archives are read (issue 17), ``run out/star.ssp`` runs instead of meeting a traceback."""
    assert _run(ssp_archive, tmp_path, fmu_dir) == 0
    assert "Traceback" not in capfd.readouterr().err
    assert (tmp_path / "out" / "results.csv").is_file()


@pytest.mark.parametrize("where", ["file", "folder"])
def test_a_broken_osp_structure_given_as_the_scenario_is_refused_naming_it(tmp_path, fmu_dir, capfd, where):
    (tmp_path / "OspSystemStructure.xml").write_text("<OspSystemStructure/>")
    given = tmp_path / "OspSystemStructure.xml" if where == "file" else tmp_path
    line = _refused(capfd, _run(given, tmp_path, fmu_dir))
    assert f"{tmp_path / 'OspSystemStructure.xml'}: the root element is OspSystemStructure, not" in line


def test_scenario_kind_goes_by_the_suffix(tmp_path):
    (tmp_path / "sys").mkdir()
    (tmp_path / "sys" / "OspSystemStructure.xml").write_text("<x/>")
    assert [scenario_kind(p) for p in ("a.toml", "A.TOML", "a.fmu", "a.ssp", "OspSystemStructure.xml",
                                       tmp_path / "sys", "a.txt", "noext", tmp_path)] == \
        ["toml", "toml", "fmu", "ssp", "osp", "osp", "toml", "toml", "toml"]


def test_an_fmu_path_of_5000_characters_is_named_by_its_key(tmp_path, fmu_dir, capfd):
    path = _scenario(tmp_path, STAR.replace('fmu = "DeltaPlant"', 'fmu = "' + "p" * 5000 + '.fmu"'))
    line = _refused(capfd, _run(path, tmp_path, fmu_dir))
    assert f"{path}: [fmus.plant].fmu = 'ppp" in line and "(5004 characters)" in line
    assert "File name too long" in line and len(line) < 300


def test_a_boolean_for_a_real_parameter_is_refused_naming_it(tmp_path, fmu_dir, capfd):
    path = _scenario(tmp_path, STAR.replace("acceleration = 1.0", "acceleration = true"))
    line = _refused(capfd, _run(path, tmp_path, fmu_dir))
    assert line == (f"delta-cosim: error: {path}: [fmus.planner.parameters].acceleration: FMU 'planner': "
                    f"acceleration is a Real, got True")
    assert not (tmp_path / "out" / "results.csv").exists()


@pytest.mark.parametrize("edit,said", [
    (("samples_per_segment = 10", "samples_per_segment = 1e400"),
     "[fmus.planner.parameters].samples_per_segment = 1e400: the number overflows a 64-bit float"),
    (("acceleration = 1.0", "acceleration = -1e400"),
     "[fmus.planner.parameters].acceleration = -1e400: the number overflows a 64-bit float"),
    (("step_size = 5e-4", "step_size = 5e-400000"), "[master].step_size = 0.0 must be a number > 0"),  # underflow
    (("samples_per_segment = 10", "samples_per_segment = inf"),
     "[fmus.planner.parameters].samples_per_segment: FMU 'planner': samples_per_segment is an Integer, got inf"),
    (("samples_per_segment = 10", "samples_per_segment = 99999999999999999999"),
     "[fmus.planner.parameters].samples_per_segment = 99999999999999999999: an integer beyond 64 bits"),
    (("samples_per_segment = 10", "samples_per_segment = 4294967296"),
     "samples_per_segment is an Integer, got 4294967296 (out of its range -2147483648 .. 2147483647)"),
    (("samples_per_segment = 10", "samples_per_segment = nan"), "samples_per_segment is an Integer, got nan"),
    (('mode = "combined"', "mode = 1"), "mode is a String, got 1"),
    (('contract = "plant"', "contract = [1]"), "[fmus.plant].contract = [1]"),
    (('reference = "planner.theta_ref"', "reference = []"), "[metrics] reference = [] must be a signal name"),
    (('position = ["plant.x", "plant.y", "plant.z"]', 'position = "plant.x"'),
     "[metrics] position = 'plant.x' must be three signal names [x, y, z] (m)"),
])
def test_numbers_and_kinds_that_do_not_fit_are_refused_naming_the_key(tmp_path, fmu_dir, capfd, edit, said):
    assert edit[0] in STAR
    path = _scenario(tmp_path, STAR.replace(*edit, 1))
    line = _refused(capfd, _run(path, tmp_path, fmu_dir))
    assert line.startswith(f"delta-cosim: error: {path}: ")
    assert said in line, line


# --- FMU archives ------------------------------------------------------------------------------------------

def _with_member(plant, path, info, data=b"out"):
    copy_fmu(plant, path)
    with zipfile.ZipFile(path, "a") as z:
        z.writestr(info, data)
    return path


def _symlink(name):
    info = zipfile.ZipInfo(name)
    info.create_system, info.external_attr = 3, (0o120777 << 16)
    return info


@pytest.mark.parametrize("member,why", [
    ("{tmp}/escaped.txt", "an absolute path"),
    ("../escaped.txt", "a '..' in its path"),
    ("resources/../../escaped.txt", "a '..' in its path"),
    ("{climb}{tmp}/escaped.txt", "a '..' in its path"),
    ("C:/escaped.txt", "a drive letter"),
    ("..\\escaped.txt", "a backslash in its path"),
    ("resources/a:b.txt", "a ':' in its path"),
    ("symlink", "a symbolic link"),
])
def test_an_archive_member_that_would_land_outside_is_refused_before_extraction(tmp_path, fmu_paths, fmu_dir,
                                                                              capfd, member, why):
    tmp = str(tmp_path).lstrip("/")
    name = member.format(tmp="/" + tmp if member.startswith("{tmp}") else tmp, climb="../" * 40)
    info = _symlink("resources/link") if member == "symlink" else zipfile.ZipInfo(name)
    plant = _with_member(fmu_paths["DeltaPlant"], tmp_path / "evil.fmu", info,
                         b"/etc/passwd" if member == "symlink" else b"out")
    line = _refused(capfd, _run(DEFAULT_SCENARIO, tmp_path, fmu_dir, "--plant", str(plant)))
    assert line.startswith(f"delta-cosim: error: {plant}: unsafe archive member {info.filename!r}: {why}"), line
    assert line.endswith("; nothing was extracted")
    assert not (tmp_path / "escaped.txt").exists()


def _fmi_version(version):
    return lambda root: root.set("fmiVersion", version)


@pytest.mark.parametrize("make,said", [
    (lambda p, src: p.write_bytes(b""), "not an FMU: the file is empty"),
    (lambda p, src: p.write_bytes(Path(src).read_bytes()[:5000]), "not an FMU: the file is not a zip archive"),
    (lambda p, src: zipfile.ZipFile(p, "w").close(), "not an FMU: the archive has no modelDescription.xml"),
    (lambda p, src: copy_fmu(src, p, files={"modelDescription.xml": b"\x00 not xml"}),
     "invalid modelDescription.xml: not XML"),
    (lambda p, src: copy_fmu(src, p, files={"modelDescription.xml": b"<html><body/></html>"}),
     "invalid modelDescription.xml: its root element is <html>, not <fmiModelDescription>"),
    (lambda p, src: copy_fmu(src, p, edit=_fmi_version("0.9")),
     "modelDescription.xml declares fmiVersion = '0.9'; delta-cosim reads FMI 1.0, 2.0 and 3.0 FMUs"),
    (lambda p, src: copy_fmu(src, p, edit=_fmi_version("4.0")), "modelDescription.xml declares fmiVersion = '4.0'"),
    (lambda p, src: copy_fmu(src, p, edit=lambda root: root.attrib.pop("fmiVersion")),
     "modelDescription.xml declares no fmiVersion"),
])
def test_a_damaged_archive_is_refused_naming_what_is_missing(tmp_path, fmu_paths, fmu_dir, capfd, make, said):
    plant = tmp_path / "damaged.fmu"
    make(plant, fmu_paths["DeltaPlant"])
    line = _refused(capfd, _run(DEFAULT_SCENARIO, tmp_path, fmu_dir, "--plant", str(plant)))
    assert line.startswith(f"delta-cosim: error: {plant}: {said}"), line


def test_an_archive_member_that_cannot_be_extracted_is_named(tmp_path, fmu_paths, fmu_dir, capfd):
    """Damaged data in the binary (a CRC or a zlib error) shows only when it is extracted: refused naming the
    member, its folder removed."""
    src, so = fmu_paths["DeltaPlantNative"], "binaries/linux64/DeltaPlantNative.so"
    raw = bytearray(Path(src).read_bytes())
    with zipfile.ZipFile(src) as z:
        info = z.getinfo(so)
    raw[info.header_offset + 30 + len(so) + len(info.extra) + info.compress_size // 2] ^= 0xFF
    plant = tmp_path / "crc.fmu"
    plant.write_bytes(bytes(raw))
    env = {**os.environ, "TMPDIR": str(tmp_path / "tmp")}
    (tmp_path / "tmp").mkdir()
    proc = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", "--stop-time", "0.01", "--plant",
                           str(plant), "--out", str(tmp_path / "out"), "--fmu-dir", fmu_dir], env=env,
                          capture_output=True, text=True, cwd=tmp_path)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"delta-cosim: error: {plant}: archive member '{so}' cannot be extracted: ")
    assert list((tmp_path / "tmp").iterdir()) == []


# --- every command --------------------------------------------------------------------------------------------

BAD_SCENARIOS = {
    "not UTF-8": (STAR.replace("# s\n", "# s \xe9\n", 1).encode("latin-1"), "not UTF-8 text: byte 0xe9 at offset"),
    "binary": (bytes(range(256)) * 4, "binary file: not a TOML scenario"),
    "5,000-character fmu": (STAR.replace('fmu = "DeltaPlant"', 'fmu = "' + "p" * 5000 + '.fmu"').encode(),
                            "File name too long"),
    "1e400": (STAR.replace("speed = 0.08", "speed = 1e400").encode(), "speed = 1e400: the number overflows"),
    "not TOML": (STAR.replace("[master]", "[master", 1).encode(), "not valid TOML"),
}
COMMANDS = ("run", "compare", "analyze", "export-ssp", "sweep", "tune")


def _command(command, scenario, tmp_path, fmu_dir):
    if command == "sweep":
        spec = tmp_path / "spec.toml"
        spec.write_text(f'scenario = {json.dumps(str(scenario))}\nstop_time = 0.01\n[grid]\n"planner.speed" = [0.08]\n')
        return ["sweep", str(spec), "--out", str(tmp_path / "out"), "--fmu-dir", fmu_dir, "--workers", "1"]
    if command == "tune":
        return ["tune", str(scenario), "--trials", "2", "--stop-time", "0.01", "--workers", "1",
                "--out", str(tmp_path / "out"), "--fmu-dir", fmu_dir]
    out = ["--out", str(tmp_path / ("out.ssp" if command == "export-ssp" else "out"))]
    stop = [] if command == "analyze" else ["--stop-time", "0.01"]
    return [command, str(scenario), *out, *stop, "--fmu-dir", fmu_dir]


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("bad", list(BAD_SCENARIOS))
def test_no_command_meets_bad_input_with_a_traceback(tmp_path, fmu_dir, capfd, command, bad):
    data, said = BAD_SCENARIOS[bad]
    scenario = _scenario(tmp_path, data, "scenario.toml")
    line = _refused(capfd, main(_command(command, scenario, tmp_path, fmu_dir)))
    assert str(scenario) in line and said in line, line
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.ssp").exists()


@pytest.mark.parametrize("command", COMMANDS)
def test_no_command_meets_a_bad_parameter_type_or_archive_with_a_traceback(tmp_path, fmu_paths, fmu_dir, capfd,
                                                                          command):
    """acceleration = true (the planner's Real) and a plant archive with a '../' member, in a scenario."""
    evil = _with_member(fmu_paths["DeltaPlant"], tmp_path / "evil.fmu", zipfile.ZipInfo("../escaped.txt"))
    text = STAR.replace('fmu = "DeltaPlant"', 'fmu = "evil.fmu"')
    typed = STAR.replace("acceleration = 1.0", "acceleration = true")
    for scenario, said in ((_scenario(tmp_path, text, "evil.toml"), f"{evil}: unsafe archive member '../escaped.txt'"),
                           (_scenario(tmp_path, typed, "typed.toml"), "acceleration")):
        line = _refused(capfd, main(_command(command, scenario, tmp_path, fmu_dir)))
        assert said in line, line
    assert not (tmp_path / "escaped.txt").exists()


# --- what is not bad input --------------------------------------------------------------------------------------

def test_an_output_folder_that_cannot_be_made_is_named(tmp_path, fmu_dir, capfd):
    (tmp_path / "file").write_text("a file, not a folder")
    code = main(["run", "--stop-time", "0.01", "--out", str(tmp_path / "file" / "out"), "--fmu-dir", fmu_dir])
    line = _refused(capfd, code)
    assert line == f"delta-cosim: error: {tmp_path / 'file' / 'out'}: Not a directory"


CRASH = """
import sys
from orchestrator.cli import report_crash
try:
    {{}}["no such key"]
except KeyError as exc:
    code = report_crash(exc, {folder}, "run")
sys.exit(code)
"""


@pytest.mark.parametrize("where", ["out", "temp"])
def test_an_unexpected_error_prints_one_line_and_leaves_its_traceback_in_crash_txt(tmp_path, where):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    folder = repr(str(tmp_path / "out")) if where == "out" else "None"
    proc = subprocess.run([sys.executable, "-c", CRASH.format(folder=folder)], capture_output=True, text=True,
                          env={**os.environ, "TMPDIR": str(tmp)})
    lines = proc.stderr.splitlines()
    assert proc.returncode == 1 and len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    crash = tmp_path / "out" / "crash.txt" if where == "out" else next(tmp.glob("delta-cosim-crash-*/crash.txt"))
    assert lines[0] == (f"delta-cosim: unexpected error (a bug: please report it): KeyError: 'no such key'; "
                        f"the traceback is in {crash}")
    text = crash.read_text()
    assert "Please report it" in text and "Traceback (most recent call last)" in text
    assert text.rstrip().endswith("KeyError: 'no such key'")


def test_a_lone_fmu_exports_as_an_archive_and_is_refused_by_compare(tmp_path, fmu_paths, fmu_dir, capfd):
    """``export-ssp FILE.fmu`` exports the FMU alone (on its DefaultExperiment, as ``run FILE.fmu`` runs it), and
    ``compare FILE.fmu`` says it needs our planner; both crashed on flags those commands do not have."""
    import zipfile

    fmu = fmu_paths["DeltaController"]
    archive = tmp_path / "lone.ssp"
    assert main(["export-ssp", str(fmu), "--out", str(archive), "--fmu-dir", fmu_dir]) == 0
    with zipfile.ZipFile(archive) as z:
        assert z.read(f"resources/{fmu.name}") == fmu.read_bytes()
    capfd.readouterr()
    assert _refused(capfd, main(["compare", str(fmu), "--out", str(tmp_path / "c"), "--fmu-dir", fmu_dir])) == \
        f"delta-cosim: error: compare needs a scenario with our planner, not an FMU alone ({fmu})"
    assert _refused(capfd, main(["run", str(fmu), "--mode", "cartesian", "--out", str(tmp_path / "r"),
                                 "--fmu-dir", fmu_dir])) == \
        f"delta-cosim: error: --mode applies to a scenario, not to an FMU run alone ({fmu})"


def test_a_flag_named_in_a_message_is_not_written_into_a_path():
    """The command line puts a keyword argument's flag where the message names the argument, never inside a
    file name that happens to contain it."""
    from orchestrator.cli import refusal
    from orchestrator.common.errors import ScenarioError

    exc = ScenarioError("runs/no_stop_time.ssp: give stop_time", argument="stop_time")
    assert refusal(exc) == "runs/no_stop_time.ssp: give --stop-time"
    assert refusal(ScenarioError("a.toml: needs a value", argument="stop_time")) == \
        "a.toml: needs a value with --stop-time"
