"""What a scenario needs before it runs: the caller's choices applied (:func:`with_choices`: planner mode, plant),
our FMUs that it names, built where needed (:func:`built_fmus`), and our planner's settings
(:func:`planner_settings`); and the ``build`` command, which builds them all (:func:`add_parser`, :func:`cmd_build`)."""
from __future__ import annotations

from pathlib import Path

from fmus import FMU_DIR

from ..common.errors import ScenarioError
from ..common.notes import note


def with_choices(scenario, mode=None, plant=None, plant_interface=None, scheme=None):
    """A copy of ``scenario`` with the planner's ``mode`` ("cartesian" or "combined"), the ``plant`` (an FMU file,
    relative to the current folder, or the name of one of ours, built where needed), the plant's
    ``plant_interface`` ("co_simulation" or "model_exchange") and the master's ``scheme`` ("gauss_seidel" or
    "jacobi", whatever the scenario's file says) replaced where given (None: the scenario's)."""
    if scheme:
        scenario = scenario.with_scheme(scheme)
    if plant:
        from fmus import BUILT_IN

        path = Path(plant)
        if path.is_file():
            scenario = scenario.with_fmu("plant", str(path.resolve()), plant_interface)
        elif plant in BUILT_IN:           # one of ours by name: built into the FMU folder when needed
            scenario = scenario.with_fmu("plant", plant, plant_interface)
        else:
            raise ScenarioError(f"plant {plant}: no such FMU file, nor one of our FMUs ({', '.join(BUILT_IN)})",
                                argument="plant")
    elif plant_interface:
        scenario = scenario.with_fmu("plant", scenario.fmu("plant").fmu, plant_interface)
    if mode:
        scenario = scenario.with_parameters("planner", mode=mode)
    return scenario


def built_fmus(fmu_dir, scenario) -> dict:
    """{name: path} of our FMUs that the scenario uses (``scenario.built_in``), built in ``fmu_dir`` if missing
    or older than their sources; one that cannot be built here (its extra is not installed) is a
    :class:`~orchestrator.common.errors.ScenarioError` naming the extra."""
    from fmus.build import ensure_fmus, unavailable

    for name in scenario.built_in:
        why = unavailable(name)
        if why is not None:
            raise ScenarioError(f"{scenario.source}: {why}")

    def announce(names):
        note(f"building {', '.join(names)} in {fmu_dir} (missing, or older than their sources)")
    return ensure_fmus(fmu_dir, scenario.built_in, announce)


def planner_settings(scenario):
    """The scenario's settings of our planner (None for another planner or invalid settings:
    the planner's own initialisation reports those)."""
    from components.parameters import ParameterError
    from components.planner import PlannerSettings

    spec = next((s for s in scenario.fmus if s.name == "planner"), None)
    if spec is None or spec.model != "DeltaPlanner":     # ours by name, or an archive's copy of ours
        return None
    try:
        return PlannerSettings.from_parameters(spec.parameters)
    except (ParameterError, TypeError, ValueError, ArithmeticError):
        return None


def add_parser(subparsers) -> None:
    """The ``build`` command and its arguments, in ``subparsers`` (of :func:`orchestrator.cli.build_parser`)."""
    b = subparsers.add_parser("build", help="build every FMU of this project (one whose extra or compiler is "
                                            "missing is skipped, with a line saying why)")
    b.add_argument("--out", default=FMU_DIR, help=f"output folder (default {FMU_DIR})")
    b.set_defaults(func=cmd_build)


def cmd_build(args) -> None:
    """Every FMU of this project into the output folder, a line each; then a line for each one skipped, saying
    why (its extra or compiler is missing)."""
    from fmus import BUILT_IN
    from fmus.build import build_fmus, unavailable
    from fmus.pythonfmu_shim import unavailable_reason as shim_missing

    for name, path in build_fmus(args.out).items():
        print(f"{name}: {path}")
    skipped = [unavailable(n) for n in BUILT_IN if unavailable(n) is not None]
    for line in dict.fromkeys(skipped + [shim_missing()]):
        if line:
            print(line)
