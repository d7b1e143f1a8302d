"""``delta-cosim compare``: the paper's two methods on one scenario, Cartesian-only and combined Cartesian +
joint-space planning, each run into its own folder, and the table of their metrics beside the paper's
reductions (:func:`comparison_table`).

Light at import, as the command line needs: the metrics and the plots are imported when the command runs.
"""
from __future__ import annotations

import json
from pathlib import Path

from ..common.process import write_file
from .arguments import SCENARIO_FILES, add_run_options, add_scenario, scenario_from_args
from .prepare import built_fmus
from .run_folder import run_into_folder

COMPARED = (("peak_tracking_error_rad", "peak tracking error", "mrad", 1e3),
            ("rms_tracking_error_rad", "RMS tracking error", "mrad", 1e3),
            ("peak_torque_Nm", "peak torque", "N*m", 1.0), ("rms_torque_Nm", "RMS torque", "N*m", 1.0),
            ("peak_torque_rate_Nm_per_s", "peak torque rate", "N*m/s", 1.0),
            ("peak_ref_jerk_rad_per_s3", "peak reference jerk", "rad/s^3", 1.0))
"""The table's rows: (metric, label, unit, scale from the metric's SI unit), one row per joint."""


def add_parser(subparsers) -> None:
    """The ``compare`` command and its arguments, in ``subparsers`` (of :func:`orchestrator.cli.build_parser`)."""
    p = subparsers.add_parser("compare", help="run the Cartesian-only and the combined method")
    add_scenario(p, SCENARIO_FILES)
    add_run_options(p, "compare")
    p.set_defaults(func=cmd_compare)


def cmd_compare(args) -> None:
    """Both methods, into the output folder's cartesian/ and combined/, then comparison.json, comparison.md (the
    table, also printed) and the comparison figures."""
    from ..outputs.metrics import PAPER_REDUCTION_PERCENT, reduction_percent
    from ..outputs.plots import comparison_plots

    out = Path(args.out)
    runs, metrics = {}, {}
    for mode in ("cartesian", "combined"):
        scenario = scenario_from_args(args, mode)
        paths = built_fmus(args.fmu_dir, scenario)
        metrics[mode], runs[mode] = run_into_folder(scenario, paths, out / mode, mode, args.output_interval,
                                                     fmt=args.format)
    reduction = reduction_percent(metrics["cartesian"], metrics["combined"])
    doc = {"cartesian": metrics["cartesian"], "combined": metrics["combined"], "reduction_percent": reduction,
           "paper": {"reduction_percent": PAPER_REDUCTION_PERCENT}}
    write_file(out / "comparison.json", json.dumps(doc, indent=2) + "\n")
    table = comparison_table(metrics, reduction)
    write_file(out / "comparison.md", table)
    comparison_plots(runs, scenario.metrics, out)
    print(table)
    print(f"written to {out}/ (comparison.json, comparison.md, compare_*.png, cartesian/, combined/)")


def comparison_table(metrics: dict, reduction: dict) -> str:
    """comparison.md: each metric of :data:`COMPARED` that the runs have, per joint, for both methods, with the
    reduction (%) and the paper's."""
    from ..outputs.metrics import PAPER_REDUCTION_PERCENT

    lines = ["# Cartesian-only planning vs combined Cartesian + joint-space planning", "",
             "| metric | joint | cartesian | combined | reduction % | paper reduction % |",
             "|---|---|---|---|---|---|"]
    for key, label, unit, scale in COMPARED:
        if key not in metrics["cartesian"]:
            continue
        for j in range(3):
            paper = PAPER_REDUCTION_PERCENT.get(key)
            lines.append(f"| {label} [{unit}] | {j + 1} | {metrics['cartesian'][key][j] * scale:.4g} | "
                         f"{metrics['combined'][key][j] * scale:.4g} | {reduction[key][j]:.1f} | "
                         f"{'' if paper is None else paper[j]} |")
    return "\n".join(lines) + "\n"
