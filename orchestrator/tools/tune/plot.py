"""tune.png (:func:`tune_plot`): the objective against the trial number with the best feasible so far, and the
tracking error over time of the baseline against the tuned gains."""
from __future__ import annotations

import math
from pathlib import Path

from .study import Study


def study_figure(study: Study):
    """The figure of a study: left, each trial's objective (feasible dots, infeasible crosses, failed trials as
    red crosses along the bottom) and the best feasible so far; right, the largest |tracking error| of any joint
    over the tuned window for the baseline and the best trial (mrad)."""
    from matplotlib.transforms import blended_transform_factory

    from ...outputs.plots import pyplot
    from .spec import UNITS

    plt = pyplot()
    p = study.problem
    unit, shown, scale = UNITS[p.objective]
    fig, (ax, ax_t) = plt.subplots(1, 2, figsize=(12.0, 4.6))
    ok = [t for t in study.trials if t.outcome.feasible]
    bad = [t for t in study.trials if not t.outcome.feasible and t.outcome.objective is not None]
    failed = [t for t in study.trials if t.outcome.objective is None]
    if ok:
        ax.scatter([t.number for t in ok], [t.outcome.objective * scale for t in ok], s=20, label="feasible")
    if bad:
        ax.scatter([t.number for t in bad], [t.outcome.objective * scale for t in bad], marker="x", s=24,
                   color="tab:orange", label="infeasible (a constraint broken)")
    if failed:
        ax.scatter([t.number for t in failed], [0.03] * len(failed), marker="x", s=30, color="tab:red",
                   transform=blended_transform_factory(ax.transData, ax.transAxes), label="failed run")
    steps, best = [], math.inf
    for t in study.trials:
        if t.outcome.feasible:
            best = min(best, t.outcome.objective)
        steps.append(best * scale if math.isfinite(best) else math.nan)
    ax.step([t.number for t in study.trials], steps, where="post", color="k", lw=1.2, label="best feasible so far")
    values = [t.outcome.objective for t in ok + bad]
    if values and min(values) > 0 and max(values) > 30 * min(values):
        ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel(f"{p.objective} tracking error [{shown}]")
    ax.set_title(f"{p.path.name}, '{p.spec.controller}': {len(study.trials)} trials, {len(ok)} feasible")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    chosen = study.best
    for trial, label, colour in ((study.baseline, "baseline (trial 0)", "tab:gray"),
                                 (chosen, f"tuned (trial {chosen.number})" if chosen else "", "tab:blue")):
        trace = trial.outcome.trace if trial is not None else None
        if trace and trace["time_s"]:
            ax_t.plot(trace["time_s"], [e * 1e3 for e in trace["error_rad"]], color=colour, lw=1.0, label=label)
    ax_t.set_xlabel("time [s]")
    ax_t.set_ylabel("largest |tracking error| of any joint [mrad]")
    ax_t.set_title(f"tracking error over the tuned window ({p.window[0]:g}-{p.window[1]:g} s)")
    ax_t.grid(True, alpha=0.3)
    if ax_t.lines:
        ax_t.legend(fontsize=8)
    fig.subplots_adjust(wspace=0.3)
    return fig


def tune_plot(study: Study, path: Path) -> Path:
    """tune.png at ``path`` (:func:`study_figure`)."""
    from ...outputs.plots import save_figure

    return save_figure(study_figure(study), path)
