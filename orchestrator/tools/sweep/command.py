"""``delta-cosim sweep SPEC``: its arguments (:func:`add_parser`) and the command (:func:`cmd_sweep`).

Light at import, as the command line needs: the sweep's modules are imported when the command runs.
"""
from __future__ import annotations

import sys
from pathlib import Path

from fmus import FMU_DIR


def add_parser(subparsers) -> None:
    """The ``sweep`` command and its arguments, in ``subparsers`` (of :func:`orchestrator.cli.build_parser`)."""
    w = subparsers.add_parser("sweep", help="a parameter sweep, each run in its own process, on Dask (the sweep "
                                            "extra)")
    w.add_argument("spec", help="sweep spec TOML file: scenario, [grid], [random] (see "
                                "orchestrator/tools/sweep/spec.py)")
    w.add_argument("--out", default="out/sweep", help="output folder (default out/sweep)")
    w.add_argument("--workers", type=int, help="local workers, one run each at a time (default: the cores)")
    w.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster (tcp://host:8786); "
                                                          "its workers need delta-cosim installed")
    w.add_argument("--fmu-dir", default=FMU_DIR, help=f"where our FMUs are built (default {FMU_DIR})")
    w.set_defaults(func=cmd_sweep)


def cmd_sweep(args) -> None:
    """A parameter sweep on Dask (:mod:`orchestrator.tools.sweep`); :class:`~.run.SweepFailed` (exit status 1)
    when any run failed, after every row is written."""
    from .run import CSV_NAME, PLOT_NAME, RUNS_DIR, SweepFailed, default_workers, require_dask, run_sweep
    from .runs import prepare
    from .spec import SweepSpec

    spec = SweepSpec.load(args.spec)
    require_dask()
    prepared = prepare(spec, args.fmu_dir)
    out = Path(args.out)
    where = args.scheduler or f"a local cluster of {args.workers or default_workers()} workers"
    print(f"sweep: {len(prepared.runs)} runs of {spec.scenario} on {where}", file=sys.stderr)
    table = run_sweep(prepared, out, args.workers, args.scheduler)
    failed = table.failed
    print(f"{len(table.rows)} runs: {len(table.rows) - len(failed)} ok, {len(failed)} failed; written to {out}/ "
          f"({CSV_NAME}, {PLOT_NAME}, {RUNS_DIR}/<run>.toml)")
    if failed:
        raise SweepFailed(f"{len(failed)} of {len(table.rows)} runs failed (runs "
                          f"{', '.join(str(r['run']) for r in sorted(failed, key=lambda r: r['run']))}); "
                          f"their errors are in {out / CSV_NAME}")
