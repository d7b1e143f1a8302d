"""The command line under a seeded fuzz (docs/reliability.md, "Bad input at the command line").

Damaged scenario files (mutants of orchestrator/scenarios/star.toml) and damaged FMU archives (made from the
built plant FMUs), each given to ``delta-cosim run --stop-time 0.01`` in a process of its own with its own
empty working folder and TMPDIR, two at a time; prints the cases, their exit statuses, which check refused
them, and every violation (a traceback, an exit status other than 0, 1 or 2, a refusal that names nothing,
a file written outside --out). The cases are tests/reliability/cli_fuzz.py's, as the test suite runs them.
Run: python benchmarks/fuzz_cli.py [--seed N] [--fmu-dir DIR] [--workers N] (DELTA_FUZZ_SEED sets the seed too)
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "reliability"))

from cli_fuzz import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
