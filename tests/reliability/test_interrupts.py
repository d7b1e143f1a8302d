"""Ctrl-C at seeded random moments of a real run: rows kept, FMUs terminated and freed (or, when the
interrupt landed inside a pythonfmu call and left it fatal, reported and left allocated), never a crash.
How often each case happens over many more trials: benchmarks/reliability.py, docs/reliability.md."""
import numpy as np
from interrupt_trial import OUTCOMES, trial


def test_ctrl_c_at_random_moments(tmp_path, fmu_paths):
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    rng = np.random.default_rng(7)
    seen = [trial(tmp_path / f"t{i}", fmu_dir, float(delay)) for i, delay in enumerate(rng.uniform(0.3, 2.2, 10))]
    assert set(seen) <= set(OUTCOMES)
    assert any(s in ("between FMU calls", "inside an FMU call") for s in seen), seen   # some landed in the run
