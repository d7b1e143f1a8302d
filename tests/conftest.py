import pytest


def pytest_sessionfinish(session, exitstatus):
    session.config.stash[_STATUS] = int(exitstatus)


def pytest_unconfigure(config):
    """Leave without native teardown once pytest has reported, if a library that needs it was
    loaded (orchestrator.common.process); our own FMUs carry the shim and do not."""
    from orchestrator.common.process import leave, needs_hard_exit

    if _STATUS in config.stash and needs_hard_exit():
        leave(config.stash[_STATUS])


_STATUS = pytest.StashKey[int]()


@pytest.fixture(scope="session")
def fmu_paths(tmp_path_factory):
    """Every FMU that can be built here (all of them with the test extra), built once per session into a temporary folder."""
    from fmus.build import build_fmus

    return build_fmus(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def test_fmu(tmp_path_factory):
    """Build a test FMU from a pythonfmu script under tests/ (once per session and script)."""
    from pathlib import Path

    from pythonfmu import FmuBuilder

    built = {}

    def build(script, **options):
        """``options``: pythonfmu's capability flags (canHandleVariableCommunicationStepSize=False, ...)."""
        script = Path(__file__).resolve().parent / script
        key = (script, tuple(sorted(options.items())))
        if key not in built:
            built[key] = Path(FmuBuilder.build_FMU(script, dest=tmp_path_factory.mktemp("test_fmus"), **options))
        return built[key]
    return build
