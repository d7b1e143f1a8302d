"""``delta-cosim tune [SCENARIO]``: its arguments (:func:`add_parser`) and the command (:func:`cmd_tune`).

Light at import, as the command line needs: the study's modules are imported when the command runs.
"""
from __future__ import annotations

import sys
from pathlib import Path

from fmus import FMU_DIR

from ..arguments import add_scheme


def add_parser(subparsers) -> None:
    """The ``tune`` command and its arguments, in ``subparsers`` (of :func:`orchestrator.cli.build_parser`)."""
    t = subparsers.add_parser("tune", help="find the controller's gains by co-simulation on the plant FMU, trials "
                                           "on Dask (the sweep extra and optuna)")
    t.add_argument("scenario", nargs="?", help="scenario TOML file, or a built-in scenario's name (default: the "
                                               "paper's star); its optional [tune] table refines the search")
    t.add_argument("--plant", help="a plant FMU file that meets the plant contract, or the name of one of ours "
                                   "(DeltaPlantNative, DeltaPlantNative3, DeltaMultibody), in place of the scenario's")
    t.add_argument("--plant-interface", choices=("co_simulation", "model_exchange"),
                   help="the plant FMU's interface (default: co-simulation if it has it)")
    t.add_argument("--trials", default=50, type=_whole, metavar="N",
                   help="trials in all, trial 0 the scenario's own gains (default 50)")
    t.add_argument("--workers", type=int, help="local workers, one trial each at a time (default: the cores)")
    t.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster (tcp://host:8786); "
                                                          "its workers need delta-cosim installed")
    t.add_argument("--stop-time", type=float, metavar="S",
                   help="tune over the first S seconds (default: the scenario's whole run); tuned.toml keeps the "
                        "scenario's own stop time")
    t.add_argument("--objective", default="peak", metavar="peak|rms|iae",
                   help="peak: the largest |error| of any joint (default); rms: the largest per-joint rms error; "
                        "iae: the integral of |error| over time, summed over the joints")
    t.add_argument("--seed", type=_whole, metavar="N", help="the sampler's seed: with one worker the trials repeat")
    t.add_argument("--trial-timeout", type=float, metavar="S",
                   help="a trial still running after S seconds is ended and infeasible (default: 20x the "
                        "baseline's wall time)")
    add_scheme(t)
    t.add_argument("--out", default="out/tune", help="output folder (default out/tune)")
    t.add_argument("--fmu-dir", default=FMU_DIR, help=f"where our FMUs are built (default {FMU_DIR})")
    t.set_defaults(func=cmd_tune)


def _whole(text: str):
    """A whole number, or the text itself (the study refuses it with one line naming the flag)."""
    try:
        return int(text)
    except ValueError:
        return text


def cmd_tune(args) -> None:
    """A study (:func:`orchestrator.tools.tune.study.run_study`) into the output folder, then its closing lines."""
    from ..sweep.run import default_workers
    from .outputs import closing
    from .problem import prepare_study
    from .progress import TuneProgress
    from .run import finish_study

    check_timeout(args.trial_timeout)
    require_optuna()
    problem = prepare_study(args.scenario, plant=args.plant, plant_interface=args.plant_interface,
                            trials=args.trials, stop_time=args.stop_time, objective=args.objective, seed=args.seed,
                            fmu_dir=args.fmu_dir, scheme=args.scheme)
    where = args.scheduler or f"a local cluster of {args.workers or default_workers()} workers"
    print(f"tune: {problem.trials} trials of {problem.path.name} on {where}, {problem.objective} objective over "
          f"{problem.window[0]:g}-{problem.window[1]:g} s, {len(problem.space)} gains", file=sys.stderr)
    out = Path(args.out)
    study, data = finish_study(problem, out, args.workers, args.scheduler, args.trial_timeout, args.fmu_dir,
                               TuneProgress(problem.trials, problem.objective))
    print(closing(study, data, out))
    if study.interrupted:
        from ...common.errors import CosimError

        raise CosimError(f"study interrupted by the user after {len(study.trials)} of {problem.trials} trials; "
                         f"theirs are written to {out}/", None, interrupted=True)


def require_optuna() -> None:
    """ScenarioError, saying what to install, when optuna or Dask (the ``tune`` extra) is not installed."""
    from ...common.errors import ScenarioError
    from ..sweep.run import require_dask

    try:
        import optuna    # the tune extra
    except ImportError:
        raise ScenarioError("delta-cosim tune needs optuna: pip install 'delta-cosim[tune]'") from None
    del optuna
    require_dask()


def check_timeout(trial_timeout) -> None:
    """ScenarioError unless ``trial_timeout`` is None or a number of seconds > 0."""
    import math

    from ...common.errors import ScenarioError

    if trial_timeout is not None and not (isinstance(trial_timeout, (int, float)) and math.isfinite(trial_timeout)
                                          and trial_timeout > 0):
        raise ScenarioError(f"trial_timeout {trial_timeout!r} must be a number of seconds > 0",
                            argument="trial_timeout")
