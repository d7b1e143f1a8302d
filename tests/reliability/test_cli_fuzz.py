"""The command line under a seeded fuzz (cli_fuzz.py): damaged scenarios and FMU archives, each run by
``delta-cosim run`` in its own process, folder and TMPDIR, two at a time. Every case ends with exit 0, 1 or 2,
no traceback, a refusal that names the file and the reason, and nothing written outside --out.

DELTA_FUZZ_SEED=<n> runs other cases (the default seed is the one docs/reliability.md reports)."""
import os

import pytest
from cli_fuzz import PLANTS, SEED, archive_cases, counts, run_all, said, scenario_cases

FUZZ_SEED = int(os.environ.get("DELTA_FUZZ_SEED", SEED))

# what the fixed cases must be refused with (exit 2), or their exit status: they run (0), the plant fails (1)
EXPECTED = {
    "not UTF-8": "not UTF-8 text: byte 0xe9 at offset",
    "binary": "binary file: not a TOML scenario",
    "empty": "[master].stop_time (s) is required",
    "UTF-8 BOM": 0,
    "acceleration = true": "acceleration is a Real, got True",
    "1e400": "samples_per_segment = 1e400: the number overflows a 64-bit float",
    "inf integer": "samples_per_segment is an Integer, got inf",
    "5,000-character fmu": "File name too long",
    "a gain that drives the robot out of its workspace": 1,
    ".ssp given as the scenario": "not an SSP archive (not a zip file)",
    "empty file": "not an FMU: the file is empty",
    "not a zip": "not an FMU: the file is not a zip archive",
    "truncated to half": "not an FMU: the file is not a zip archive",
    "end of the central directory cut": "not an FMU: the file is not a zip archive",
    "empty zip": "the archive has no modelDescription.xml",
    "no modelDescription.xml": "the archive has no modelDescription.xml",
    "modelDescription not XML": "invalid modelDescription.xml: not XML",
    "modelDescription cut in half": "invalid modelDescription.xml",
    "modelDescription of another root": "its root element is <html>",
    "fmiVersion 1.0": "invalid modelDescription.xml (read as FMI 1.0, as its fmiVersion says): ",   # a 2.0 one
    "fmiVersion 4.0": "declares fmiVersion = '4.0'",
    "no fmiVersion": "declares no fmiVersion",
    "no binary for this platform": "no binary for this platform",
    "binary not a library": "its library failed to load",
    "modelIdentifier renamed": "binaries/linux64/Other.so is missing",
    "contract input dropped": "does not meet the plant contract: missing input tau[3]",
    "binary CRC error": "archive member 'binaries/linux64/DeltaPlant.so' cannot be extracted: ",
    "modelDescription CRC error": "modelDescription.xml cannot be read from the archive: ",
    "member '..\\escaped.txt'": "unsafe archive member '..\\\\escaped.txt': a backslash in its path",
    "member 'C:/escaped.txt'": "unsafe archive member 'C:/escaped.txt': a drive letter",
    "symlink member": "unsafe archive member 'resources/link': a symbolic link",
    "a valid copy (control)": 0,
    "native plant, GUID changed": "fmi2Instantiate failed (returned NULL)",
    "FMI 3.0 plant, truncated": "not an FMU: the file is not a zip archive",
    "absolute member path": "escaped_absolute.txt': an absolute path; nothing was extracted",
    "member '../escaped.txt'": "unsafe archive member '../escaped.txt': a '..' in its path",
    "member 'resources/../../escaped.txt'": "a '..' in its path",
}


@pytest.fixture(scope="module")
def fuzzed(fmu_paths, tmp_path_factory):
    fmu_dir = next(iter(fmu_paths.values())).parent
    cases = scenario_cases(FUZZ_SEED) + archive_cases(FUZZ_SEED, {n: fmu_paths[n] for n in PLANTS})
    return cases, run_all(cases, fmu_dir, tmp_path_factory.mktemp("cli_fuzz"), fmu_paths["DeltaPlant"])


def test_every_case_ends_well_and_writes_nothing_outside_its_output(fuzzed):
    cases, results = fuzzed
    broken = [(r["kind"], r["what"][:200], r["violations"], said(r["stderr"])[-3:]) for r in results
              if r["violations"]]
    assert broken == []


def test_the_fuzz_covers_enough_cases_of_each_kind(fuzzed):
    cases, results = fuzzed
    n = counts(results)
    assert sum(n["scenario"].values()) >= 100 and sum(n["archive"].values()) >= 10
    assert n["scenario"][0] > 0 and n["scenario"][1] > 0 and n["scenario"][2] > 50   # run, failed, refused
    kinds = {k for r in results for k in r["kind"].split(" + ")}
    assert {"drop", "duplicate", "number", "truncated", "random bytes", "empty string", "long string",
            "rename key", "controller gain"} <= kinds, kinds


def test_each_fixed_case_is_refused_for_its_own_reason(fuzzed):
    cases, results = fuzzed
    fixed = {r["what"]: r for r in results if r["kind"].startswith("fixed")}
    assert set(fixed) == set(EXPECTED)
    for what, expected in EXPECTED.items():
        r = fixed[what]
        if expected in (0, 1):
            assert r["code"] == expected, (what, said(r["stderr"])[-2:])
        else:
            assert r["code"] == 2 and expected in said(r["stderr"])[0], (what, said(r["stderr"])[:2])
