"""Ctrl-C at seeded random moments of a real run: rows kept, FMUs terminated and freed (or, when the
interrupt landed inside a pythonfmu call and left it fatal, reported and left allocated), never a crash.
How often each case happens over many more trials: benchmarks/reliability.py, docs/reliability.md."""
import numpy as np
from interrupt_trial import OUTCOMES, trial


def test_ctrl_c_at_random_moments(tmp_path, fmu_paths):
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    rng = np.random.default_rng(7)
    early = [trial(tmp_path / f"a{i}", fmu_dir, float(d)) for i, d in enumerate(rng.uniform(0.2, 1.0, 4))]
    in_run = [trial(tmp_path / f"b{i}", fmu_dir, float(d), in_run=True) for i, d in enumerate(rng.uniform(0, 0.3, 6))]
    assert set(early + in_run) <= set(OUTCOMES)
    landed = [s for s in in_run if s in ("between FMU calls", "inside an FMU call")]
    assert len(landed) >= 3, in_run     # most of those sent during the run landed in it
