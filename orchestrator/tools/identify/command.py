"""``delta-cosim identify LOG.csv [SCENARIO]``: its arguments (:func:`add_parser`) and the command
(:func:`cmd_identify`). Light at import: the fit's modules are imported when the command runs."""
from __future__ import annotations

from pathlib import Path

from fmus import FMU_DIR

from ..arguments import add_scheme


def add_parser(subparsers) -> None:
    """The ``identify`` command and its arguments, in ``subparsers`` (of :func:`orchestrator.cli.build_parser`)."""
    i = subparsers.add_parser("identify", help="fit plant parameters to a logged run, with confidence intervals, "
                                               "co-simulations on Dask (the sweep extra)")
    i.add_argument("log", help="the log: a CSV file with time (s) and the scenario's [metrics] signals as "
                               "results.csv names them (a results.csv of delta-cosim run is one)")
    i.add_argument("scenario", nargs="?", help="scenario TOML file or a built-in scenario's name (default: the "
                                               "paper's star)")
    i.add_argument("--plant", help="a plant FMU file or the name of one of ours, in place of the scenario's")
    i.add_argument("--plant-interface", choices=("co_simulation", "model_exchange"),
                   help="the plant FMU's interface (default: co-simulation if it has it)")
    i.add_argument("--estimate", nargs="+", required=True, metavar="NAME=LO:HI[:START]",
                   help="plant parameters to estimate, by the plant FMU's own names (a vector name for all its "
                        "elements), within inclusive bounds, from START (default: the scenario's value)")
    i.add_argument("--method", default="closed_loop", metavar="closed_loop|replay",
                   help="closed_loop (default): the scenario's planner and controller drive the plant; replay: the "
                        "logged torques drive the plant alone over windows restarted from the logged state")
    i.add_argument("--window", type=float, default=0.5, metavar="S", help="replay's window, s (default 0.5)")
    i.add_argument("--noise", metavar="measured=SIGMA,torque=SIGMA",
                   help="the log's noise levels (rad, N*m); default: estimated from the fit's residuals")
    i.add_argument("--validate", metavar="LOG2.csv", help="a second log, simulated with the estimates")
    i.add_argument("--validate-scenario", metavar="SCENARIO2", help="with --validate: its scenario (default: "
                                                                     "the fit's)")
    i.add_argument("--workers", type=int, help="local workers (default: the cores)")
    i.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster (tcp://host:8786)")
    add_scheme(i)
    i.add_argument("--out", default="out/identify", help="output folder (default out/identify)")
    i.add_argument("--fmu-dir", default=FMU_DIR, help=f"where our FMUs are built (default {FMU_DIR})")
    i.set_defaults(func=cmd_identify)


def cmd_identify(args) -> None:
    """A fit into the output folder, then its table."""
    from ...common.errors import ScenarioError
    from ..sweep.run import require_dask
    from .outputs import closing
    from .problem import prepare_fit
    from .progress import FitProgress
    from .run import finish_fit, prepare_validation
    from .spec import parse_noise

    if args.validate_scenario and not args.validate:
        raise ScenarioError("validate_scenario needs a validation log", argument="validate_scenario")
    require_dask()
    noise = parse_noise(args.noise) if args.noise else None
    problem = prepare_fit(args.log, args.scenario, plant=args.plant, plant_interface=args.plant_interface,
                          estimate=args.estimate, method=args.method, window=args.window, noise=noise,
                          fmu_dir=args.fmu_dir, scheme=args.scheme)
    validation = prepare_validation(problem, args.validate, args.validate_scenario, args.plant, args.plant_interface,
                                    args.fmu_dir, args.scheme)
    out, progress = Path(args.out), FitProgress()
    try:
        fit, data = finish_fit(problem, out, args.workers, args.scheduler, validation, progress)
    finally:
        progress.close()
    print(closing(data, out))
