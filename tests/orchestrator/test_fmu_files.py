"""An FMU file that cannot be used stops the run before it starts: exit 2, one line naming the file and why."""
import os
import zipfile
from pathlib import Path

import pytest
from fmu_edit import copy_fmu

from orchestrator.cli import main


@pytest.fixture(scope="module")
def fmu_dir(fmu_paths):
    return str(next(iter(fmu_paths.values())).parent)


def _not_a_zip(path, plant):
    path.write_bytes(b"this is not an FMU\n" * 10)


def _no_model_description(path, plant):
    copy_fmu(plant, path, files={"modelDescription.xml": None})


def _invalid_xml(path, plant):
    copy_fmu(plant, path, files={"modelDescription.xml": b"<fmiModelDescription fmiVersion='2.0'><oops>"})


def _no_binary(path, plant):
    with zipfile.ZipFile(plant) as z:
        binaries = [n for n in z.namelist() if n.startswith("binaries/linux64/")]
    copy_fmu(plant, path, files={n: None for n in binaries})


def _library_does_not_load(path, plant):
    copy_fmu(plant, path, files={"binaries/linux64/DeltaPlant.so": b"\x7fELF but not really" * 8})


def _refuses_to_instantiate(path, plant):
    """The native plant with another GUID than its binary's: fmi2Instantiate returns NULL, saying why."""
    native = Path(plant).with_name("DeltaPlantNative.fmu")
    copy_fmu(native, path, edit=lambda root: root.set("guid", "{00000000-0000-0000-0000-000000000000}"))


@pytest.mark.parametrize("make,reason", [
    (_not_a_zip, "not a zip archive"),
    (_no_model_description, "no modelDescription.xml"),
    (_invalid_xml, "invalid modelDescription.xml"),
    (_no_binary, "no binary for this platform (binaries/linux64/DeltaPlant.so is missing"),
    (_library_does_not_load, "its library failed to load"),
    (_refuses_to_instantiate, "fmi2Instantiate failed (returned NULL): [ERROR] DeltaPlantNative 'plant': wrong GUID "
                              "{00000000-0000-0000-0000-000000000000}"),
])
def test_unusable_plant_exits_2_with_one_line(tmp_path, fmu_paths, fmu_dir, capsys, make, reason):
    plant = tmp_path / "junk.fmu"
    make(plant, fmu_paths["DeltaPlant"])
    cwd = os.getcwd()
    code = main(["run", "--stop-time", "0.01", "--plant", str(plant), "--out", str(tmp_path / "o"),
                 "--fmu-dir", fmu_dir])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert os.getcwd() == cwd     # not left in the extraction of the library that did not load (later removed)
    assert len(err) == 1, err
    assert str(plant) in err[0] and reason in err[0], err[0]
    assert not (tmp_path / "o" / "results.csv").exists()
