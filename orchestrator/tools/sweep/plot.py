"""sweep.png: the metrics of a sweep's runs against each swept parameter (:func:`sweep_plot`)."""
from __future__ import annotations

from pathlib import Path

from .table import SweepTable, cell

PLOTTED = (("peak_tracking_error_rad", "peak tracking error [mrad]", 1e3),
           ("peak_torque_rate_Nm_per_s", "peak torque rate [N*m/s]", 1.0))
"""The metrics plotted against each swept parameter: (metric, axis label, scale); the largest joint's value."""


def sweep_plot(table: SweepTable, kinds: dict, path: Path) -> Path:
    """Peak tracking error and peak torque rate (largest joint) of the runs that ended ok, against each swept
    parameter: numeric parameters as a scatter (log scale when they span more than two decades), the others
    as categories. Failed runs are red crosses along the bottom, at their parameter value."""
    from matplotlib.transforms import blended_transform_factory

    from ...outputs.plots import pyplot, save_figure

    plt = pyplot()
    names = list(table.names)
    rows_all = [r for _, r in sorted(table.rows.items())]
    fig, axes = plt.subplots(len(PLOTTED), len(names), figsize=(3.6 * len(names) + 0.6, 6.0), squeeze=False)
    for col, name in enumerate(names):
        numeric = kinds.get(name) in ("Real", "Integer", "Enumeration")
        rows = [r for r in rows_all if r.get(name) is not None]
        labels = list(dict.fromkeys(cell(r[name]) for r in rows))
        x_of = (lambda r: float(r[name])) if numeric else (lambda r: labels.index(cell(r[name])))
        ok, bad = [r for r in rows if r["status"] == "ok"], [r for r in rows if r["status"] != "ok"]
        xs = [x_of(r) for r in rows]
        log = numeric and xs and min(xs) > 0 and max(xs) > 100 * min(xs)
        for row, (metric, label, scale) in enumerate(PLOTTED):
            ax = axes[row][col]
            y = [max(r[k] for k in r if k.startswith(metric + "[")) * scale for r in ok]
            if ok:
                ax.scatter([x_of(r) for r in ok], y, s=18, alpha=0.8, label="ok")
            if bad:
                ax.scatter([x_of(r) for r in bad], [0.03] * len(bad), marker="x", color="tab:red", s=30,
                           transform=blended_transform_factory(ax.transData, ax.transAxes), label="failed")
            if log:
                ax.set_xscale("log")
                ax.set_xlim(min(xs) / 1.6, max(xs) * 1.6)
            elif numeric and xs:   # by hand: the crosses are not in the data limits
                lo, hi = min(xs), max(xs)
                pad = 0.08 * (hi - lo) or 0.1 * abs(lo) or 1.0
                ax.set_xlim(lo - pad, hi + pad)
            if not numeric:
                ax.set_xticks(range(len(labels)), labels)
                ax.set_xlim(-0.5, max(len(labels), 1) - 0.5)
            ax.grid(True, alpha=0.3)
            if col == 0:
                ax.set_ylabel(label)
            if row == len(PLOTTED) - 1:
                ax.set_xlabel(name)
    failed = len(table.failed)
    fig.suptitle(f"Sweep: {len(rows_all) - failed} runs ok" +
                 (f", {failed} failed (red crosses)" if failed else ""))
    return save_figure(fig, path)
