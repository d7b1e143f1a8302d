"""A sweep run on Dask (:func:`run_sweep`): every run a task, on a local cluster or an existing one, and the
files it writes into its folder (:data:`CSV_NAME`, :data:`PLOT_NAME`, :data:`RUNS_DIR`). Only this module
imports Dask (the ``sweep`` extra), and only inside its functions."""
from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path

from ...common.errors import CosimError, ScenarioError
from ...common.process import write_file
from .plot import sweep_plot
from .progress import SweepProgress
from .runs import Prepared
from .table import SweepTable
from .task import run_task
from .toml_writer import toml_text

CSV_NAME, PLOT_NAME, RUNS_DIR = "sweep.csv", "sweep.png", "runs"


class SweepFailed(CosimError):
    """Some runs of a sweep failed (command line: exit status 1); every row was written all the same."""

    def __init__(self, message: str):
        super().__init__(message, None)


def require_dask() -> None:
    """ScenarioError, saying what to install, when Dask (the ``sweep`` extra) is not installed."""
    try:
        import distributed    # the sweep extra
    except ImportError:
        raise ScenarioError("delta-cosim sweep needs Dask: pip install 'delta-cosim[sweep]'") from None
    del distributed           # imported only to see that it imports


def default_workers() -> int:
    """The machine's cores (as Dask counts them: CPU affinity and cgroup quotas included)."""
    from dask.system import CPU_COUNT

    return CPU_COUNT


@contextlib.contextmanager
def dask_client(workers=None, scheduler=None):
    """A Dask client for the tasks of a sweep, a study (:mod:`orchestrator.tools.tune`) or a fit: connected to
    ``scheduler``, the address of an existing cluster (tcp://host:8786; one that cannot be reached is a
    ScenarioError about the ``scheduler`` argument, before anything is written), else to a LocalCluster of
    ``workers`` single-thread workers (default: the cores) in this process. Threads, not processes: a task
    only waits for the process that does its work, so in-process workers start at once and isolate nothing
    less. The client, and the local cluster, are closed on leaving."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler:   # connect first: a scheduler that is not there is refused before anything is written
        cluster = None
        try:
            client = Client(scheduler)
        except (OSError, ValueError) as exc:   # includes the time-out of distributed.comm.timeouts.connect
            raise ScenarioError(f"scheduler {scheduler}: cannot reach a Dask scheduler there: {exc}",
                                argument="scheduler") from None
    else:
        # the local cluster is ours: its own logging stays at ERROR for good, since a worker's comm may still
        # report its closing (at INFO, with a traceback) after close() returns, on the command's stderr
        logging.getLogger("distributed").setLevel(logging.ERROR)
        cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=False,
                               dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def task_failure(exc: BaseException) -> str:
    """A Dask task that failed itself (its worker died, or lacks our package), not the work it ran, as a
    status line."""
    message = " ".join(str(exc).split()) or type(exc).__name__
    return f"the Dask task failed: {type(exc).__name__}: {message}"


def run_sweep(prepared: Prepared, out_dir, workers=None, scheduler=None, stream=None) -> SweepTable:
    """Run every run on Dask and write sweep.csv (as runs finish), runs/<index>.toml and sweep.png into ``out_dir``.

    ``scheduler``, ``workers``: where the runs go (:func:`dask_client`).
    """
    from distributed import as_completed

    with dask_client(workers, scheduler) as client:
        out = Path(out_dir)
        (out / RUNS_DIR).mkdir(parents=True, exist_ok=True)
        width = len(str(max(len(prepared.runs) - 1, 0)))
        for run, doc in zip(prepared.runs, prepared.documents):
            write_file(out / RUNS_DIR / f"{run.index:0{width}d}.toml", toml_text(doc))
        table = SweepTable(out / CSV_NAME, prepared.spec.names, prepared.base)
        table.write()
        progress = SweepProgress(len(prepared.runs), stream)
        [fmus] = client.scatter([prepared.fmus], broadcast=True)
        futures = {client.submit(run_task, run.index, doc, fmus, prepared.spec.timeout, pure=False,
                                 key=f"delta-cosim-run-{run.index}-{os.getpid()}-{time.time_ns()}"): run
                   for run, doc in zip(prepared.runs, prepared.shipped)}
        for future in as_completed(futures):
            run = futures[future]
            try:
                result = future.result()
            except Exception as exc:   # the task itself failed (e.g. its worker died, or lacks our package)
                result = {"status": task_failure(exc), "exit_code": None, "metrics": None, "wall_time_s": None}
            table.add(run, result)
            progress(run.index, result["status"])
    sweep_plot(table, prepared.kinds, out / PLOT_NAME)
    return table
