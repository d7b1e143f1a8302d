"""identify.png and identify_validation.png (:func:`fit_plot`): per joint, the logged signals against the
simulated ones with the fitted parameters, and the residuals under each."""
from __future__ import annotations

from pathlib import Path


def fit_figure(problem, answer: dict, title: str):
    """Columns: the joints; rows: the measured angle (rad) logged and fitted, its residual (mrad), and for the
    closed-loop method the torque (N*m) and its residual (mN*m)."""
    from ...outputs.plots import pyplot
    from .signals import simulated

    plt = pyplot()
    groups = [("measured", problem.signals.measured, "angle [rad]", "residual [mrad]", 1e3),
              ("torque", problem.signals.torque, "torque [N*m]", "residual [mN*m]", 1e3)]
    groups = [g for g in groups if g[0] in dict(problem.groups())]
    sim = simulated(answer, [c for _, cols, *_ in groups for c in cols])
    rows = problem.rows()
    t = problem.log.time[rows]
    joints = max(len(cols) for _, cols, *_ in groups)
    fig, axes = plt.subplots(2 * len(groups), joints, figsize=(4.2 * joints + 0.8, 2.3 * 2 * len(groups)),
                             squeeze=False, sharex=True)
    for g, (_, cols, label, rlabel, scale) in enumerate(groups):
        for j, c in enumerate(cols):
            top, bottom = axes[2 * g][j], axes[2 * g + 1][j]
            logged = problem.log[c][rows]
            top.plot(t, logged, color="tab:gray", lw=2.2, alpha=0.6, label="log")
            top.plot(t, sim[c], color="tab:blue", lw=0.9, label="fit")
            bottom.plot(t, (sim[c] - logged) * scale, color="tab:red", lw=0.6)
            top.set_title(f"{title} ({problem.method}), {problem.log.path.name}: {c}" if g == j == 0 else c,
                          fontsize=9)
            top.grid(True, alpha=0.3)
            bottom.grid(True, alpha=0.3)
            if j == 0:
                top.set_ylabel(label)
                bottom.set_ylabel(rlabel)
            if g == 0 and j == 0:
                top.legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    return fig


def fit_plot(problem, answer: dict, path: Path, title: str) -> Path:
    """The figure of :func:`fit_figure` saved at ``path``."""
    from ...outputs.plots import save_figure

    fig = fit_figure(problem, answer, title)
    fig.subplots_adjust(wspace=0.3)
    return save_figure(fig, path)
