"""``delta-cosim analyze``: python-control analysis of the scenario's PID at its start pose, each joint's loop
and the coupled 3x3 sampled loop, with the plan's peaks (analysis.json, bode.png).

Light at import, as the command line needs: numpy, the components and the plots are imported when the
command runs.
"""
from __future__ import annotations

import json
from pathlib import Path

from ..common.errors import ScenarioError
from ..common.process import write_file
from .arguments import add_fmu_dir, add_scenario, add_scheme
from .prepare import built_fmus, with_choices


def add_parser(subparsers) -> None:
    """The ``analyze`` command and its arguments, in ``subparsers`` (of :func:`orchestrator.cli.build_parser`)."""
    a = subparsers.add_parser("analyze", help="python-control analysis of the scenario's PID at its start pose")
    add_scenario(a, "scenario TOML file (default: the paper's star), SSP archive or OSP system structure")
    a.add_argument("--out", default="out/analyze", help="output folder (default out/analyze)")
    add_scheme(a)
    add_fmu_dir(a)
    a.set_defaults(func=cmd_analyze)


def _own_steps(scenario, instances, fmu_dir) -> list:
    """The instances' communication steps (s) (:meth:`FmuSpec.step`); FMU files are read (and ours
    built) only for an instance whose step the scenario does not give."""
    from ..fmi.files import declared_fixed_step, read_fmu_file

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


OUR_PLANTS = ("DeltaPlant", "DeltaPlantNative", "DeltaPlantNative3", "DeltaMultibody")
"""The plants whose loop :func:`loop_at_start` models (the paper's lumped model, which each of them is or
approximates)."""


def loop_at_start(scenario, fmu_dir):
    """(planner settings, PIDGains, the start pose theta0 (rad), the PID's step and the plant's (s)) of a
    scenario with our planner and controller: what the loop analysis linearises."""
    from components.kinematics import inverse_kinematics
    from components.parameters import ParameterError
    from components.pid import PIDGains
    from components.planner import PlannerSettings

    c = scenario.fmu("controller").parameters
    h_pid, h_plant = _own_steps(scenario, ("controller", "plant"), fmu_dir)
    try:
        settings = PlannerSettings.from_parameters(scenario.fmu("planner").parameters)
        default = PIDGains()
        gains = PIDGains(*(tuple(c.get(f"{name}[{i}]", d) for i, d in zip((1, 2, 3), getattr(default, name)))
                           for name in ("Kp", "Ki", "Kd")), sample_time=h_pid)
    except ParameterError as exc:
        raise ScenarioError(f"{scenario.source}: {exc}") from None
    theta0 = inverse_kinematics(settings.robot, settings.waypoint_array()[0])
    return settings, gains, theta0, h_pid, h_plant


def predicted_margins(scenario, fmu_dir):
    """The margins ``analyze`` predicts for the scenario's gains on our model at the start pose, where the
    planner, the controller and the plant are ours (else None): per joint the sampled loop's gain margin and
    phase margin (deg), the same with one sample of delay, and the coupled 3x3 loop's largest |pole| without
    and with that delay (< 1: stable)."""
    import warnings

    from components.analysis import analyse_pid, coupled_pole_radius

    models = {s.name: s.model for s in scenario.fmus}
    if (models.get("planner"), models.get("controller")) != ("DeltaPlanner", "DeltaController") \
            or models.get("plant") not in OUR_PLANTS:
        return None
    settings, gains, theta0, _, h_plant = loop_at_start(scenario, fmu_dir)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        loops = analyse_pid(settings.robot, gains, theta0, h_plant)
        radius = coupled_pole_radius(settings.robot, gains, theta0, h_plant)
        delayed = coupled_pole_radius(settings.robot, gains, theta0, h_plant, delayed=True)
    return {"sampled_gain_margin": [lp.sampled_gain_margin for lp in loops],
            "sampled_phase_margin_deg": [lp.sampled_phase_margin_deg for lp in loops],
            "delayed_gain_margin": [lp.delayed_gain_margin for lp in loops],
            "delayed_phase_margin_deg": [lp.delayed_phase_margin_deg for lp in loops],
            "coupled_pole_radius": radius, "coupled_pole_radius_delayed": delayed}


def cmd_analyze(args) -> None:
    """Each joint's loop (continuous, sampled, and with the one sample of delay of a Jacobi master) and the
    coupled 3x3 sampled loop at the start pose, the plan and its peaks: printed, then analysis.json and
    bode.png in the output folder."""
    import warnings

    import numpy as np

    from components.analysis import analyse_pid, coupled_pole_radius
    from components.limits import measure_peaks

    from ..outputs.plots import bode_plot
    from ..system.load import load_scenario

    scenario = with_choices(load_scenario(args.scenario), scheme=args.scheme)
    settings, gains, theta0, h_pid, h_plant = loop_at_start(scenario, args.fmu_dir)
    robot = settings.robot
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
