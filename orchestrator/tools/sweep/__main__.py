"""``python -m orchestrator.tools.sweep SCENARIO OUT``: one run of a sweep, in the process its task started
(:func:`orchestrator.tools.sweep.task.run_main`; the exit status says how the run ended)."""
from ...common.process import leave
from .task import run_main

if __name__ == "__main__":
    leave(run_main())
