"""``delta-cosim``: build the FMUs, run the paper's experiment, compare methods, analyse the loop."""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from .common.errors import CosimError, FmuFileError, ScenarioError
from .common.process import leave, write_file
from .system.reading import scenario_kind
from .system.load import load_scenario
from .system.scenario import DEFAULT_SCENARIO
from .tools.prepare import built_fmus, with_choices
from .tools.run_folder import run_into_folder

# numpy, fmpy and the master are imported by the commands that need them, not here: an
# interrupt while they load is then an interrupt of the command (exit status 130)


def _prepare(args, mode=None):
    if args.scenario and scenario_kind(args.scenario) == "fmu":
        return _lone_fmu(args)
    scenario = load_scenario(args.scenario, getattr(args, "stop_time", None))
    return with_choices(scenario, mode, getattr(args, "plant", None), getattr(args, "plant_interface", None))


def _lone_fmu(args):
    """``run FILE.fmu``: the FMU alone on its DefaultExperiment (orchestrator.system.one_fmu)."""
    from .system.one_fmu import fmu_scenario

    for flag in ("plant", "plant_interface", "mode"):
        if getattr(args, flag, None):
            raise ScenarioError(f"--{flag.replace('_', '-')} applies to a scenario, not to an FMU run alone "
                                f"({args.scenario})")
    return fmu_scenario(args.scenario, args.interface or "", args.stop_time, args.step_size, args.tolerance,
                        args.input)


def _joints(values, scale: float = 1.0, digits: int = 3) -> str:
    return " ".join(f"{x * scale:9.{digits}f}" for x in values)


def _summary(metrics: dict, out_dir: Path) -> str:
    f = _joints
    own = {f"{step * 1e3:g} ms" for step in metrics.get("fmu_steps_s", {}).values()}
    rates = "" if len(own) <= 1 else " (" + ", ".join(f"{name} {step * 1e3:g} ms" for name, step in
                                                     metrics["fmu_steps_s"].items()) + ")"
    lines = [f"mode {metrics.get('mode') or '-'}: {metrics['steps']} steps of {metrics['step_size_s'] * 1e3:g} ms{rates} "
             f"in {metrics['wall_time_s']:.2f} s (real-time factor {metrics['real_time_factor']:.2f})"]
    if "peak_tracking_error_rad" not in metrics:      # a run without [metrics]: it only recorded
        lines.append(f"written to {out_dir}/ (results.csv, metrics.json, outputs.png)")
        return "\n".join(lines)
    if "plan_duration_s" in metrics:
        scale = metrics.get("plan_time_scale", 1.0)
        lines.append(f"plan: {metrics['plan_duration_s']:.4g} s" + (f", slowed {scale:.4g}x to meet the joint limits"
                                                                    if scale != 1.0 else ""))
    lines += ["                              joint 1   joint 2   joint 3",
             f"peak tracking error [mrad] {f(metrics['peak_tracking_error_rad'], 1e3)}",
             f"rms tracking error [mrad]  {f(metrics['rms_tracking_error_rad'], 1e3)}",
             f"peak torque [N*m]          {f(metrics['peak_torque_Nm'])}",
             f"rms torque [N*m]           {f(metrics['rms_torque_Nm'])}",
             f"peak torque rate [N*m/s]   {f(metrics['peak_torque_rate_Nm_per_s'], 1, 1)}"]
    if "peak_ref_jerk_rad_per_s3" in metrics:
        lines.append(f"peak ref jerk [rad/s^3]    {f(metrics['peak_ref_jerk_rad_per_s3'], 1, 1)}")
    if "peak_path_deviation_m" in metrics:
        lines.append(f"peak path deviation from the straight segments: {metrics['peak_path_deviation_m'] * 1e3:.3f} mm")
    lines.append(f"written to {out_dir}/ (results.csv, metrics.json, *.png)")
    return "\n".join(lines)


def cmd_build(args):
    from fmus import BUILT_IN
    from fmus.build import build_fmus, unavailable
    from fmus.pythonfmu_shim import unavailable_reason as shim_missing

    for name, path in build_fmus(args.out).items():
        print(f"{name}: {path}")
    skipped = [unavailable(n) for n in BUILT_IN if unavailable(n) is not None]
    for line in dict.fromkeys(skipped + [shim_missing()]):
        if line:
            print(line)


def cmd_run(args):
    from .outputs.plots import PlotProcess

    plotter = PlotProcess()     # first: it imports matplotlib on the other core while this one prepares the run
    try:
        scenario = _prepare(args, args.mode)
        paths = built_fmus(args.fmu_dir, scenario)
        out = Path(args.out)
        if args.realtime_factor is not None and not args.realtime:
            raise ScenarioError("--realtime-factor needs --realtime")
        factor = (1.0 if args.realtime_factor is None else args.realtime_factor) if args.realtime else None
        if factor is not None and not factor > 0.0:
            raise ScenarioError(f"--realtime-factor {factor!r} must be a number > 0")
        metrics, _ = run_into_folder(scenario, paths, out, "run", args.output_interval, realtime=factor, plotter=plotter)
    finally:
        plotter.close()
    print(_summary(metrics, out))


def cmd_compare(args):
    from .outputs.metrics import PAPER_REDUCTION_PERCENT, reduction_percent
    from .outputs.plots import comparison_plots

    out = Path(args.out)
    runs, metrics = {}, {}
    for mode in ("cartesian", "combined"):
        scenario = _prepare(args, mode)
        paths = built_fmus(args.fmu_dir, scenario)
        metrics[mode], runs[mode] = run_into_folder(scenario, paths, out / mode, mode, args.output_interval)
    reduction = reduction_percent(metrics["cartesian"], metrics["combined"])
    doc = {"cartesian": metrics["cartesian"], "combined": metrics["combined"], "reduction_percent": reduction,
           "paper": {"reduction_percent": PAPER_REDUCTION_PERCENT}}
    write_file(out / "comparison.json", json.dumps(doc, indent=2) + "\n")
    table = _comparison_table(metrics, reduction)
    write_file(out / "comparison.md", table)
    comparison_plots(runs, scenario.metrics, out)
    print(table)
    print(f"written to {out}/ (comparison.json, comparison.md, compare_*.png, cartesian/, combined/)")


def _comparison_table(metrics, reduction) -> str:
    from .outputs.metrics import PAPER_REDUCTION_PERCENT

    keys = [("peak_tracking_error_rad", "peak tracking error", "mrad", 1e3),
            ("rms_tracking_error_rad", "RMS tracking error", "mrad", 1e3),
            ("peak_torque_Nm", "peak torque", "N*m", 1.0), ("rms_torque_Nm", "RMS torque", "N*m", 1.0),
            ("peak_torque_rate_Nm_per_s", "peak torque rate", "N*m/s", 1.0),
            ("peak_ref_jerk_rad_per_s3", "peak reference jerk", "rad/s^3", 1.0)]
    lines = ["# Cartesian-only planning vs combined Cartesian + joint-space planning", "",
             "| metric | joint | cartesian | combined | reduction % | paper reduction % |",
             "|---|---|---|---|---|---|"]
    for key, label, unit, scale in keys:
        if key not in metrics["cartesian"]:
            continue
        for j in range(3):
            paper = PAPER_REDUCTION_PERCENT.get(key)
            lines.append(f"| {label} [{unit}] | {j + 1} | {metrics['cartesian'][key][j] * scale:.4g} | "
                         f"{metrics['combined'][key][j] * scale:.4g} | {reduction[key][j]:.1f} | "
                         f"{'' if paper is None else paper[j]} |")
    return "\n".join(lines) + "\n"


def _own_steps(scenario, instances, fmu_dir) -> list:
    """The instances' communication steps (s) (:meth:`FmuSpec.step`); FMU files are read (and ours
    built) only for an instance whose step the scenario does not give."""
    from .fmi.files import declared_fixed_step, read_fmu_file

    paths, steps = None, []
    for instance in instances:
        spec, fixed = scenario.fmu(instance), None
        if spec.step_size is None:
            if spec.fmu in scenario.built_in and paths is None:
                paths = built_fmus(fmu_dir, scenario)
            path = paths[spec.fmu] if spec.fmu in scenario.built_in else spec.fmu
            fixed = declared_fixed_step(read_fmu_file(path, spec.interface)[0], spec.interface)
        steps.append(spec.step(scenario.step_size, fixed))
    return steps


def cmd_analyze(args):
    import warnings

    import numpy as np

    from components.analysis import analyse_pid, coupled_pole_radius
    from components.kinematics import inverse_kinematics
    from components.limits import measure_peaks
    from components.parameters import ParameterError
    from components.pid import PIDGains
    from components.planner import PlannerSettings

    from .outputs.plots import bode_plot

    scenario = load_scenario(args.scenario)
    c = scenario.fmu("controller").parameters
    h_pid, h_plant = _own_steps(scenario, ("controller", "plant"), args.fmu_dir)
    try:
        settings = PlannerSettings.from_parameters(scenario.fmu("planner").parameters)
        default = PIDGains()
        gains = PIDGains(*(tuple(c.get(f"{name}[{i}]", d) for i, d in zip((1, 2, 3), getattr(default, name)))
                           for name in ("Kp", "Ki", "Kd")), sample_time=h_pid)
    except ParameterError as exc:
        raise ScenarioError(f"{scenario.source}: {exc}") from None
    robot = settings.robot
    theta0 = inverse_kinematics(robot, settings.waypoint_array()[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        loops = analyse_pid(robot, gains, theta0, h_plant)
        radius = coupled_pole_radius(robot, gains, theta0, h_plant)
        radius_delayed = coupled_pole_radius(robot, gains, theta0, h_plant, delayed=True)
    try:
        reference, report = settings.plan_with_report(scenario.start_time)
    except ValueError as exc:              # the planner's own refusal: the scenario cannot run
        raise ScenarioError(f"{scenario.source}: [fmus.planner.parameters]: {exc}") from None
    peaks = report.peaks or measure_peaks(robot, reference, settings.sample_time)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"PID loop analysis at the start pose theta0 = {[round(float(v), 5) for v in theta0]} rad, "
          f"PID every {h_pid * 1e3:g} ms, plant every {h_plant * 1e3:g} ms")
    rows = []
    for lp in loops:
        print(f"joint {lp.joint}: J = {lp.inertia:.5f} kg*m^2, k = {lp.stiffness:.4f} N*m/rad | continuous: "
              f"poles {', '.join(f'{z.real:.4g}{z.imag:+.3g}j' for z in lp.poles)} 1/s, phase margin "
              f"{lp.phase_margin_deg:.1f} deg at {lp.crossover_rad_s:.1f} rad/s, bandwidth {lp.bandwidth_rad_s:.1f} "
              f"rad/s, gain margin {lp.gain_margin:.3g} | sampled: gain margin {lp.sampled_gain_margin:.2f}, phase margin "
              f"{lp.sampled_phase_margin_deg:.1f} deg | with one sample of delay (a Jacobi master): gain margin "
              f"{lp.delayed_gain_margin:.2f}, phase margin {lp.delayed_phase_margin_deg:.1f} deg")
        rows.append({"joint": lp.joint, "inertia_kg_m2": lp.inertia, "stiffness_Nm_per_rad": lp.stiffness,
                     "poles_per_s": [[z.real, z.imag] for z in lp.poles],
                     "gain_margin": lp.gain_margin if np.isfinite(lp.gain_margin) else None,
                     "phase_margin_deg": lp.phase_margin_deg, "crossover_rad_per_s": lp.crossover_rad_s,
                     "bandwidth_rad_per_s": lp.bandwidth_rad_s,
                     "sampled_poles_z": [[z.real, z.imag] for z in lp.sampled_poles],
                     "sampled_gain_margin": lp.sampled_gain_margin,
                     "sampled_phase_margin_deg": lp.sampled_phase_margin_deg,
                     "delayed_gain_margin": lp.delayed_gain_margin,
                     "delayed_phase_margin_deg": lp.delayed_phase_margin_deg})
    verdict = lambda r: "stable" if r < 1.0 else "UNSTABLE: the run will diverge"  # noqa: E731
    jacobi = scenario.scheme == "jacobi"
    applies = radius_delayed if jacobi else radius
    print(f"coupled 3x3 sampled loop: largest |closed-loop pole| {radius:.5f}; with one sample of delay "
          f"{radius_delayed:.5f}; this scenario's scheme ({scenario.scheme}) runs the loop "
          f"{'with' if jacobi else 'without'} the delay: {applies:.5f} ({verdict(applies)})")
    print(f"plan: {report.plan_duration_s:.4g} s, {report.samples_per_segment} samples per segment, path within "
          f"{report.path_deviation_m * 1e3:.3f} mm of the segments, time scale {report.time_scale:.4g}; "
          f"peaks per joint, sampled every {peaks.sample_time * 1e3:g} ms (time, segment):\n{peaks.summary()}")
    doc = {"pid_step_s": h_pid, "plant_step_s": h_plant, "joints": rows, "coupled_pole_radius": radius,
           "coupled_pole_radius_delayed": radius_delayed, "scheme": scenario.scheme,
           "coupled_pole_radius_of_scheme": applies,
           "plan": {"duration_s": report.plan_duration_s, "samples_per_segment": report.samples_per_segment,
                    "path_deviation_m": report.path_deviation_m, "time_scale": report.time_scale,
                    "peaks": {q: [{"value": p.value, "time_s": p.time, "segment": p.segment} for p in peaks.of(q)]
                              for q in ("velocity", "acceleration", "jerk", "torque")}}}
    write_file(out / "analysis.json", json.dumps(doc, indent=2) + "\n")
    bode_plot(loops, gains, out / "bode.png", h_plant)
    print(f"written to {out}/ (analysis.json, bode.png)")


def cmd_export_ssp(args):
    from .tools.ssp_export import export_ssp, fmpy_call

    scenario = _prepare(args)
    out = Path(args.out) if args.out else Path("out") / f"{Path(scenario.source).stem}.ssp"
    export = export_ssp(scenario, built_fmus(args.fmu_dir, scenario), out)
    names = ", ".join(f"{c.name} ({c.step * 1e3:g} ms)" for c in export.components)
    print(f"wrote {out}: {names}; {export.connections} connections ({export.transformations} with a linear "
          f"transformation); {export.start_time:g} to {export.stop_time:g} s at a base step of "
          f"{export.step_size * 1e3:g} ms")
    print(f"libcosim: CosimExecution.from_ssp_file({str(out)!r}), then step it "
          f"{round((export.stop_time - export.start_time) / export.step_size)} times")
    print(f"fmpy:     {fmpy_call(export)}")
    for limit in export.fmpy_limits:
        print(f"note: fmpy.ssp cannot run this archive as exported: {limit}")


_SSP_HELP = """\
The archive holds SystemStructure.ssd (components, connectors with units, connections with a
LinearTransformation where port maps or units differ, the master step as an OSP FixedStepAlgorithm
and each component's own step as an OSP StepSizeHint), the FMUs under resources/, and the values
our master sets (parameters, step_size_parameter, [[initial]] links) as resources/<instance>.ssv,
bound to each component. libcosim runs it as it is: CosimExecution.from_ssp_file("FILE.ssp").

fmpy 0.3.32 ignores the bindings and the DefaultExperiment; pass the times, the step and the
system's parameter set (printed with the actual values):
  from fmpy.ssp.simulation import simulate_ssp; from fmpy.ssp.ssd import read_ssv
  simulate_ssp("FILE.ssp", stop_time=10.0, step_size=0.0005,
               parameter_set=read_ssv("FILE.ssp", resource="resources/parameters.ssv"))
It applies no transformation and runs every FMU at one step: the command says when the archive
needs either. Model Exchange and FMI 3.0 FMUs are refused (libcosim runs FMI 2.0 co-simulation).

What SSP cannot say ([metrics], [[initial]], the scheme, each component's contract, port map,
step_size_parameter and which of our FMUs it is) goes into an annotation of type org.delta-cosim,
which other tools ignore: "delta-cosim run FILE.ssp" runs the archive as the scenario it came from."""


def cmd_sweep(args):
    """A parameter sweep on Dask (orchestrator.tools.sweep): exit 0 when every run is ok, 1 when any failed."""
    from .tools import sweep

    spec = sweep.SweepSpec.load(args.spec)
    if args.workers is not None and (args.workers < 1 or args.scheduler):
        raise ScenarioError(f"--workers {args.workers}: a number >= 1 of local workers, without --scheduler")
    try:
        import distributed  # noqa: F401  (the sweep extra)
    except ImportError:
        raise ScenarioError("delta-cosim sweep needs Dask: pip install 'delta-cosim[sweep]'") from None
    prepared = sweep.prepare(spec, args.fmu_dir)
    out = Path(args.out)
    where = args.scheduler or f"a local cluster of {args.workers or sweep.default_workers()} workers"
    print(f"sweep: {len(prepared.runs)} runs of {spec.scenario} on {where}", file=sys.stderr)
    table = sweep.run_sweep(prepared, out, args.workers, args.scheduler)
    failed = table.failed
    print(f"{len(table.rows)} runs: {len(table.rows) - len(failed)} ok, {len(failed)} failed; written to {out}/ "
          f"({sweep.CSV_NAME}, {sweep.PLOT_NAME}, {sweep.RUNS_DIR}/<run>.toml)")
    if failed:
        raise sweep.SweepFailed(f"{len(failed)} of {len(table.rows)} runs failed (runs "
                                f"{', '.join(str(r['run']) for r in sorted(failed, key=lambda r: r['run']))}); "
                                f"their errors are in {out / sweep.CSV_NAME}")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="delta-cosim", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="build every FMU of this project (one whose extra or compiler is missing "
                                     "is skipped, with a line saying why)")
    b.add_argument("--out", default="build/fmus", help="output folder (default build/fmus)")
    b.set_defaults(func=cmd_build)
    for name, func, help_ in (("run", cmd_run, "co-simulate one scenario (default: the paper's star)"),
                              ("compare", cmd_compare, "run the Cartesian-only and the combined method")):
        p = sub.add_parser(name, help=help_)
        p.add_argument("scenario", nargs="?", help="scenario TOML file (default: the paper's star), an SSP archive "
                                                   "(.ssp) or an OSP system structure (OspSystemStructure.xml or "
                                                   "its folder)" +
                       ("; or an FMU file, run alone on its DefaultExperiment" if name == "run" else ""))
        if name == "run":
            p.add_argument("--mode", choices=("cartesian", "combined"), help="planner mode (overrides the scenario)")
            p.add_argument("--realtime", action="store_true",
                           help="pace communication points to the wall clock (hardware in the loop); metrics.json "
                                "then reports missed deadlines and lateness under 'realtime'")
            p.add_argument("--realtime-factor", type=float, metavar="F",
                           help="with --realtime: simulated seconds per wall-clock second (default 1; 2 is twice "
                                "as fast)")
            p.add_argument("--interface", choices=("co_simulation", "model_exchange"),
                           help="with FILE.fmu: the interface to run (default: co-simulation if it has it)")
            p.add_argument("--step-size", type=float, metavar="S",
                           help="with FILE.fmu: the communication step in s (default: its DefaultExperiment "
                                "stepSize, else (stop - start) / 500)")
            p.add_argument("--tolerance", type=float, metavar="T",
                           help="with FILE.fmu: relative tolerance of a model-exchange integration (default 1e-8)")
            p.add_argument("--input", metavar="FILE.csv",
                           help="with FILE.fmu: feed its inputs from a CSV file (time in s, then input names)")
        p.add_argument("--plant", help="a plant FMU file that meets the plant contract, or the name of one of ours "
                                       "(DeltaPlantNative, DeltaPlantNative3, DeltaMultibody), in place of the scenario's")
        p.add_argument("--plant-interface", choices=("co_simulation", "model_exchange"),
                       help="the plant FMU's interface to use (default: co-simulation if it has it); the "
                            "master integrates a model-exchange FMU with CVode")
        p.add_argument("--out", default=f"out/{name}", help=f"output folder (default out/{name})")
        p.add_argument("--stop-time", type=float, help="simulated time in s (overrides the scenario)")
        p.add_argument("--output-interval", type=float, metavar="S",
                       help="write a row of results.csv every S seconds, a multiple of the master step "
                            "(default: every step); the metrics still use every step")
        p.add_argument("--fmu-dir", default="build/fmus", help="where our FMUs are built (default build/fmus)")
        p.set_defaults(func=func)
    a = sub.add_parser("analyze", help="python-control analysis of the scenario's PID at its start pose")
    a.add_argument("scenario", nargs="?", help="scenario TOML file (default: the paper's star), SSP archive or "
                                               "OSP system structure")
    a.add_argument("--out", default="out/analyze", help="output folder (default out/analyze)")
    a.add_argument("--fmu-dir", default="build/fmus", help="where our FMUs are built (default build/fmus)")
    a.set_defaults(func=cmd_analyze)
    x = sub.add_parser("export-ssp", help="write the scenario as an SSP 1.0 archive for libcosim and fmpy",
                       description=_SSP_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    x.add_argument("scenario", nargs="?", help="scenario TOML file (default: the paper's star), SSP archive or "
                                               "OSP system structure")
    x.add_argument("--out", metavar="FILE.ssp", help="the archive to write (default out/<scenario>.ssp)")
    x.add_argument("--stop-time", type=float, help="simulated time in s (overrides the scenario)")
    x.add_argument("--fmu-dir", default="build/fmus", help="where our FMUs are built (default build/fmus)")
    x.set_defaults(func=cmd_export_ssp)
    w = sub.add_parser("sweep", help="a parameter sweep, each run in its own process, on Dask (the sweep extra)")
    w.add_argument("spec", help="sweep spec TOML file: scenario, [grid], [random] (see orchestrator/tools/sweep.py)")
    w.add_argument("--out", default="out/sweep", help="output folder (default out/sweep)")
    w.add_argument("--workers", type=int, help="local workers, one run each at a time (default: the cores)")
    w.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster (tcp://host:8786); "
                                                          "its workers need delta-cosim installed")
    w.add_argument("--fmu-dir", default="build/fmus", help="where our FMUs are built (default build/fmus)")
    w.set_defaults(func=cmd_sweep)
    return ap


def _source(args) -> str:
    """The file the command reads (its scenario, or the sweep spec), as its messages name it."""
    if getattr(args, "spec", None):
        return str(Path(args.spec))
    if "scenario" in vars(args):
        return str(Path(args.scenario)) if args.scenario else str(DEFAULT_SCENARIO)
    return ""


_FILE_SUFFIXES = (".toml", ".fmu", ".ssp", ".xml", ".csv", ".png", ".json")


def _leads_with_a_file(text: str) -> bool:
    """Whether a message starts by naming a file ("<path>: ...") or an argument ("--plant ...")."""
    head = text.split(": ", 1)[0]
    return text.startswith("--") or Path(head).suffix.lower() in _FILE_SUFFIXES or head.endswith(" not found")


def _with_flag(text: str, exc: Exception) -> str:
    """A library message about a keyword argument (:attr:`ScenarioError.argument`, e.g. ``stop_time``) in the
    command line's terms: its first mention becomes the flag (``--stop-time``), or the flag is appended."""
    argument = getattr(exc, "argument", None)
    if not argument:
        return text
    flag = "--" + argument.replace("_", "-")
    head, sep, rest = text.partition(argument)
    return head + flag + rest if sep else f"{text} with {flag}"


def refusal(exc: Exception, source: str = "") -> str:
    """The line (and an FMU's log under it) that refuses bad input: the message, led by the file the command
    reads when the message names no file or argument of its own."""
    text = " ".join(str(exc).split()) if isinstance(exc, OSError) else _with_flag(str(exc), exc)
    if isinstance(exc, OSError) and exc.filename is not None:
        text = f"{exc.filename}: {exc.strerror or text}"
    names_one = isinstance(exc, (FmuFileError, OSError)) or _leads_with_a_file(text) or source in text
    return text if names_one or not source else f"{source}: {text}"


def _crash_folder(args):
    """Where crash.txt goes: the command's output folder (export-ssp writes a file: none)."""
    return None if args.command == "export-ssp" or not getattr(args, "out", None) else Path(args.out)


def _write_crash(text: str, folder):
    """crash.txt holding ``text`` in ``folder``, else in a new folder in the temporary directory; None if neither
    can be written."""
    import tempfile

    for where in ([folder] if folder is not None else []) + [None]:
        try:
            where = Path(where) if where is not None else Path(tempfile.mkdtemp(prefix="delta-cosim-crash-"))
            where.mkdir(parents=True, exist_ok=True)
            write_file(where / "crash.txt", text)
            return where / "crash.txt"
        except OSError:
            continue
    return None


def report_crash(exc: BaseException, folder=None, command: str = "") -> int:
    """An unexpected error (a bug, not bad input): its traceback into ``folder``/crash.txt (else a new folder in the
    temporary directory), one line on stderr saying where; exit status 1."""
    import traceback

    path = _write_crash(f"delta-cosim {command} stopped on an unexpected error: this is a bug in delta-cosim, not "
                        f"in its input. Please report it, with this file and the command that gave it.\n\n"
                        + "".join(traceback.format_exception(exc)), folder)
    said = " ".join(str(exc).split())[:300] or "(no message)"
    kept = f"the traceback is in {path}" if path else "the traceback could not be written"
    print(f"delta-cosim: unexpected error (a bug: please report it): {type(exc).__name__}: {said}; {kept}",
          file=sys.stderr)
    return 1


def main(argv=None) -> int:
    """The command line: 0 ok; 2 bad input (one line naming the file, the key or member and the reason; an FMU's
    log may follow); 1 an FMU or the master failed (error.txt), or an unexpected error (crash.txt); 130 Ctrl-C."""
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except (ScenarioError, FmuFileError, OSError) as exc:
        if isinstance(exc, OSError) and exc.filename is None:    # not a file the user named: unexpected
            return report_crash(exc, _crash_folder(args), args.command)
        print(f"delta-cosim: error: {refusal(exc, _source(args))}", file=sys.stderr)
        return 2
    except CosimError as exc:
        if exc.interrupted:
            print(f"delta-cosim: {exc}\n(partial results were written)", file=sys.stderr)
            return 130
        print(f"delta-cosim: the co-simulation failed: {exc}\n(partial results were written)", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("delta-cosim: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        return report_crash(exc, _crash_folder(args), args.command)
    return 0


def entry() -> None:
    """Console-script entry: run, then leave hard (:func:`orchestrator.common.process.leave`): every output is
    written and closed by then, and the interpreter's teardown (a few tenths of a second with numpy,
    scipy and the FMUs loaded) does nothing a finished command needs. After an interrupt it must not
    run at all (leave says why). Its figures are only written to files: matplotlib's backend is Agg, chosen
    here before anything imports pyplot (the library chooses none)."""
    os.environ["MPLBACKEND"] = "Agg"
    leave(main(), hard=True)


if __name__ == "__main__":
    entry()
