"""``python -m orchestrator.tools.tune FOLDER``: a study's host process on a worker
(:func:`orchestrator.tools.tune.host.host_main`), started by a trial's task; EOF on stdin ends it."""
from ...common.process import leave
from .host import host_main

if __name__ == "__main__":
    leave(host_main(), hard=True)
