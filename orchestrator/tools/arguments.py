"""What the scenario commands (run, compare, analyze, export-ssp) share: their arguments (the ``add_*``
functions, for the parsers the tools hand the command line) and the scenario the parsed arguments name
(:func:`scenario_from_args`).

Light at import, as the command line needs: the scenario modules are imported by the functions that read one.
"""
from __future__ import annotations

from fmus import FMU_DIR

SCHEMES = ("gauss_seidel", "jacobi")
"""The scheme option's choices (orchestrator.system.scenario.SCHEMES, named here: this module stays light)."""


SCENARIO_FILES = ("scenario TOML file (default: the paper's star), an SSP archive (.ssp) or an OSP system "
                  "structure (OspSystemStructure.xml or its folder)")
"""What ``run`` and ``compare`` read (their positional argument's help)."""


def add_scenario(parser, help_: str = SCENARIO_FILES) -> None:
    """The optional positional ``scenario`` (default: the paper's star)."""
    parser.add_argument("scenario", nargs="?", help=help_)


def add_fmu_dir(parser) -> None:
    """``--fmu-dir``: where our FMUs are built."""
    parser.add_argument("--fmu-dir", default=FMU_DIR, help=f"where our FMUs are built (default {FMU_DIR})")


def add_run_options(parser, name: str) -> None:
    """What ``run`` and ``compare`` (``name``) both take after their own arguments: the plant in place of the
    scenario's, the output folder, the stop time, the scheme, the output interval and ``--fmu-dir``."""
    parser.add_argument("--plant", help="a plant FMU file that meets the plant contract, or the name of one of "
                                        "ours (DeltaPlantNative, DeltaPlantNative3, DeltaMultibody), in place of "
                                        "the scenario's")
    parser.add_argument("--plant-interface", choices=("co_simulation", "model_exchange"),
                        help="the plant FMU's interface to use (default: co-simulation if it has it); the "
                             "master integrates a model-exchange FMU with CVode")
    parser.add_argument("--out", default=f"out/{name}", help=f"output folder (default out/{name})")
    add_stop_time(parser)
    add_scheme(parser)
    parser.add_argument("--output-interval", type=float, metavar="S",
                        help="write a row of results.csv every S seconds, a multiple of the master step "
                             "(default: every step); the metrics still use every step")
    parser.add_argument("--format", choices=("csv", "parquet"),
                        help="the results file: results.csv or results.parquet (typed columns, zstd; needs the "
                             "'parquet' extra); default: the scenario's [outputs] format, else csv")
    add_fmu_dir(parser)


def add_scheme(parser) -> None:
    """The scheme option: the master's scheme, in place of the scenario's (any system: TOML, SSP, OSP, a lone FMU)."""
    parser.add_argument("--scheme", choices=SCHEMES,
                        help="the master's scheme, whatever the scenario says: gauss_seidel (ours: in dependency "
                             "order) or jacobi (libcosim's: every FMU steps on the last point's outputs)")


def add_stop_time(parser) -> None:
    """``--stop-time``: the simulated time, in place of the scenario's."""
    parser.add_argument("--stop-time", type=float, help="simulated time in s (overrides the scenario)")


def scenario_from_args(args, mode=None):
    """The :class:`~orchestrator.system.scenario.Scenario` the parsed arguments name: the scenario file (a lone
    FMU: :func:`lone_fmu`) with the stop time, the plant and its interface given, and the planner's ``mode``.
    Refusals are :class:`~orchestrator.common.errors.ScenarioError` about the argument (``argument="plant"``)."""
    from ..system.load import load_scenario
    from ..system.reading import scenario_kind
    from .prepare import with_choices

    if args.scenario and scenario_kind(args.scenario) == "fmu":
        return lone_fmu(args, mode)
    scenario = load_scenario(args.scenario, getattr(args, "stop_time", None))
    return with_choices(scenario, mode, getattr(args, "plant", None), getattr(args, "plant_interface", None),
                        getattr(args, "scheme", None))


def lone_fmu(args, mode=None):
    """``run FILE.fmu``: the FMU alone on its DefaultExperiment (:mod:`orchestrator.system.one_fmu`); a plant,
    its interface or a planner mode given with it is refused (``compare`` gives a mode: it needs our planner).
    Commands without the lone FMU's own flags (``export-ssp``) take its defaults."""
    from ..common.errors import ScenarioError
    from ..system.one_fmu import fmu_scenario
    from .prepare import with_choices

    for argument in ("plant", "plant_interface", "mode"):
        if getattr(args, argument, None):
            raise ScenarioError(f"{argument} applies to a scenario, not to an FMU run alone ({args.scenario})",
                                argument=argument)
    if mode:
        raise ScenarioError(f"{args.command} needs a scenario with our planner, not an FMU alone ({args.scenario})")
    given = {name: getattr(args, name, None) for name in ("interface", "stop_time", "step_size", "tolerance", "input")}
    alone = fmu_scenario(args.scenario, given["interface"] or "", given["stop_time"], given["step_size"],
                         given["tolerance"], given["input"])
    return with_choices(alone, scheme=getattr(args, "scheme", None))
