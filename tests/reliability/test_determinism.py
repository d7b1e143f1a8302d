"""A rerun of the same scenario gives a byte-identical results file."""
import hashlib

from orchestrator.cli import main


def test_rerun_gives_a_byte_identical_results_file(tmp_path, fmu_paths):
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    digests = []
    for run in ("a", "b"):
        assert main(["run", "--stop-time", "1", "--mode", "cartesian", "--out", str(tmp_path / run),
                     "--fmu-dir", fmu_dir]) == 0
        digests.append(hashlib.sha256((tmp_path / run / "results.csv").read_bytes()).hexdigest())
    assert digests[0] == digests[1]
    assert (tmp_path / "a" / "results.csv").stat().st_size > 2001 * 100   # every row, not an empty file
