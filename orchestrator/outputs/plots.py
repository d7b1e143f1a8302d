"""PNG plots of a run and of a comparison (matplotlib, no screen needed).

No backend is chosen here: a figure is saved to a file whatever the backend, and a notebook's inline
backend stays as it is. The command line chooses Agg before anything imports pyplot
(:func:`orchestrator.cli.entry`), and so does :class:`~orchestrator.outputs.plot_process.PlotProcess` for its
own process. The five figures of a run are in :mod:`orchestrator.outputs.figures`."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..cosim.recording import signal_columns
from .png import write_png


def pyplot():
    """matplotlib.pyplot, imported on first use, on the backend the process has (never chosen here)."""
    import matplotlib.pyplot as plt

    return plt


DPI = 110
LEFT, RIGHT, BOTTOM, TOP = 1.2, 0.2, 0.6, 0.4
"""Margins of every figure, in inches: fixed (tight_layout costs a third of each figure's rendering time),
wide enough on the left for a two-line y label and negative tick labels (tests/orchestrator/test_figures.py)."""
MRAD = 1e3
"""mrad per rad: tracking errors are drawn in mrad, the unit the tables use."""
TIME_FIGURE_WIDTH = 8.0
"""Width (in) of the figures over time (tracking, torque, error, jerk)."""
TIME_AXES_PIXELS = round((TIME_FIGURE_WIDTH - LEFT - RIGHT) * DPI)
"""Pixel columns across the axes of a figure over time."""


def lay_out(fig):
    width, height = fig.get_size_inches()
    fig.subplots_adjust(left=LEFT / width, right=1 - RIGHT / width, bottom=BOTTOM / height, top=1 - TOP / height,
                        hspace=0.15)
    fig.align_ylabels()


def save_figure(fig, path):
    """Lay ``fig`` out, save it to ``path`` at :data:`DPI` and close it. A PNG is rendered by matplotlib as
    always and encoded by :func:`~orchestrator.outputs.png.write_png` (the same pixels, in less than half
    of Pillow's time); other formats are matplotlib's own. A write that fails leaves no part of the file,
    and its OSError names it."""
    import matplotlib

    lay_out(fig)
    path = Path(path)
    try:
        _save(fig, path, matplotlib)
    except OSError as exc:        # a full disk: no half-written figure left, and the error names the file
        path.unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    pyplot().close(fig)
    return path


def _save(fig, path: Path, matplotlib) -> None:
    import io

    if path.suffix.lower() == ".png":
        pixels = io.BytesIO()
        fig.savefig(pixels, dpi=DPI, format="rgba")
        drawn = getattr(fig.canvas, "renderer", None)   # the Agg renderer that drew them: their size
        size = (int(drawn.width), int(drawn.height)) if hasattr(drawn, "width") else (0, 0)
        if size[0] * size[1] * 4 == pixels.getbuffer().nbytes:
            write_png(path, pixels.getbuffer(), *size, DPI,
                      f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/")
        else:                                # a canvas that is not Agg's: matplotlib's own PNG
            fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": 1})
    else:
        fig.savefig(path, dpi=DPI)


MAX_BUCKETS = TIME_AXES_PIXELS
"""Time buckets a plot keeps per signal: one per pixel column across the axes (the data, inside
matplotlib's margins, spans fewer columns than that, so a bucket is narrower than a column). Each
bucket is drawn as its min and its max: every column shows the extremes of the rows it covers."""


def numeric_rows(rows) -> np.ndarray:
    """A chunk's ``rows`` as floats: typed columns (an object array) with their numbers as floats, text and bytes as
    NaN (not drawn)."""
    if rows.dtype != object:
        return np.asarray(rows, dtype=float)
    return np.array([[float(v) if isinstance(v, (int, float)) else np.nan for v in r] for r in rows],
                    dtype=float).reshape(rows.shape)


class PlotData:
    """What the plots need, thinned while the run goes: per time bucket, the min and max of
    every signal (so a spike inside a bucket still shows) and the bucket's first row (for
    the path). Also the tracking error and the reference jerk, computed at full rate
    before thinning. Memory does not grow with the run.
    """

    def __init__(self, spec: dict, step_size: float, max_buckets: int = MAX_BUCKETS):
        self.spec, self.step_size, self.max_buckets = spec, float(step_size), int(max_buckets)
        self.steps = {}

    def start(self, names, steps, fmu_steps=None):
        self.steps = dict(fmu_steps or {})
        tracked = "reference" in self.spec       # a run without [metrics] keeps only the recorded signals
        self.names = list(names) + (["error[1]", "error[2]", "error[3]"] if tracked else [])
        self._ref = signal_columns(names, self.spec["reference"]) if tracked else []
        self._meas = signal_columns(names, self.spec["measured"]) if tracked else []
        self._acc = (signal_columns(names, self.spec["reference_acceleration"])
                     if "reference_acceleration" in self.spec else [])
        if self._acc:
            self.names += [f"jerk[{j + 1}]" for j in range(len(self._acc))]
            planner = self.spec["reference_acceleration"].split(".", 1)[0]
            self._jerk_step = self.steps.get(planner, self.step_size)
        self.bucket = max(1, -(-(steps + 1) // self.max_buckets))
        # room for twice the buckets: a run that takes more steps than it said (ecco's vary) has its buckets
        # widened two-fold whenever they are full, and still keeps more than max_buckets of them
        count = 2 * self.max_buckets
        width = len(self.names)
        self.lo, self.hi = np.full((count, width), np.inf), np.full((count, width), -np.inf)
        self.first, self.time = np.full((count, width), np.nan), np.full(count, np.nan)
        self._previous_acc, self.used = None, 0

    def chunk(self, k, t, rows):
        rows = numeric_rows(rows)
        parts = [rows, rows[:, self._ref] - rows[:, self._meas]] if self._ref else [rows]
        if self._acc:
            acc = rows[:, self._acc]
            before = np.full((1, len(self._acc)), np.nan) if self._previous_acc is None else self._previous_acc
            parts.append(np.diff(np.vstack([before, acc]), axis=0) / self._jerk_step)
            self._previous_acc = acc[-1:]
        x = np.hstack(parts)
        while k[-1] // self.bucket >= len(self.time):     # more rows than laid out for (ecco's steps vary)
            self._coarsen()
        b = k // self.bucket
        edges = np.concatenate(([0], np.flatnonzero(np.diff(b)) + 1))
        ids = b[edges]
        self.lo[ids] = np.fmin(self.lo[ids], np.fmin.reduceat(x, edges, axis=0))
        self.hi[ids] = np.fmax(self.hi[ids], np.fmax.reduceat(x, edges, axis=0))
        starts = k[edges] % self.bucket == 0
        self.first[ids[starts]] = x[edges[starts]]
        self.time[ids[starts]] = t[edges[starts]]
        self.used = int(ids[-1]) + 1

    def _coarsen(self) -> None:
        """Twice the rows per bucket: buckets 2i and 2i + 1 become bucket i (their min, max and first row)."""
        self.bucket *= 2
        count = len(self.time)
        half = -(-count // 2)

        def halve(a, merge, fill):
            padded = np.concatenate([a, np.full((2 * half - count,) + a.shape[1:], fill)])
            out = np.full_like(a, fill)
            out[:half] = padded[0::2] if merge is None else merge(padded[0::2], padded[1::2])
            return out
        self.lo, self.hi = halve(self.lo, np.fmin, np.inf), halve(self.hi, np.fmax, -np.inf)
        self.first, self.time = halve(self.first, None, np.nan), halve(self.time, None, np.nan)
        self.used = -(-self.used // 2)

    def finish(self, complete):
        pass

    def envelope(self, name: str):
        """(t s, y (points, n)) of a signal: min and max of each bucket, in turn."""
        cols = signal_columns(self.names, name)
        n = self.used
        t, lo, hi = self.time[:n], self.lo[:n, cols], self.hi[:n, cols]
        lo, hi = np.where(np.isfinite(lo), lo, np.nan), np.where(np.isfinite(hi), hi, np.nan)  # empty: no point
        if self.bucket == 1:
            return t, lo
        return np.repeat(t, 2), np.stack([lo, hi], axis=1).reshape(2 * n, len(cols))

    def sampled(self, names) -> np.ndarray:
        """The first row of each bucket for the given signals, (buckets, len(names))."""
        return self.first[:self.used][:, [self.names.index(n) for n in names]]


def outputs_plot(data: PlotData, out_dir, label: str = "") -> Path:
    """``outputs.png``: every recorded numeric output against time, one panel per FMU instance (a run
    without [metrics]); Strings and Binary are not drawn."""
    plt = pyplot()
    groups = {}
    for name in data.names:
        if "." in name:          # recorded outputs, not the signals the plot data derives (error, jerk)
            groups.setdefault(name.split(".", 1)[0], []).append(name)
    fig, axes = plt.subplots(max(len(groups), 1), 1, figsize=(8, 2.2 + 2.0 * len(groups)), sharex=True,
                             squeeze=False)
    for ax, (instance, names) in zip(axes[:, 0], groups.items()):
        drawn = 0
        for name in names:
            t, y = data.envelope(name)
            if np.isfinite(y).any():
                ax.plot(t, y[:, 0], lw=0.9, label=name.split(".", 1)[1])
                drawn += 1
        ax.set_ylabel(instance)
        ax.grid(alpha=0.3)
        if 0 < drawn <= 12:
            ax.legend(fontsize=7, ncol=min(drawn, 4))
    axes[0, 0].set_title(f"Recorded outputs {label}".strip())
    axes[-1, 0].set_xlabel("t [s]")
    return save_figure(fig, Path(out_dir) / "outputs.png")


def comparison_plots(runs: dict, spec: dict, out_dir) -> list:
    """Overlay of the methods' tracking error and torque per joint ({mode: PlotData})."""
    plt = pyplot()
    files = []
    for name, signal, ylabel in (("compare_error.png", "error", "error [mrad]"),
                                 ("compare_torque.png", spec["torque"], "tau [N*m]")):
        fig, axes = plt.subplots(3, 1, figsize=(TIME_FIGURE_WIDTH, 7), sharex=True)
        for mode, data in runs.items():
            t, y = data.envelope(signal)
            y = y * MRAD if signal == "error" else y
            for j, ax in enumerate(axes):
                ax.plot(t, y[:, j], lw=0.8, label=mode)
                ax.set_ylabel(f"joint {j + 1}\n{ylabel}")
        axes[0].legend(fontsize=8)
        axes[0].set_title("Cartesian-only planning vs combined planning")
        axes[-1].set_xlabel("t [s]")
        files.append(save_figure(fig, Path(out_dir) / name))
    return files


def bode_plot(loops, gains, out_path, plant_step=None):
    """Bode plot of the joint loops L = C P: continuous (solid) and sampled with hold (dashed)."""
    import control as ct

    from components.analysis import pid_transfer_functions

    plt = pyplot()
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    h = max(gains.sample_time, plant_step or gains.sample_time)
    w = np.logspace(-1, np.log10(0.8 * np.pi / h), 600)   # up to 80 % of the Nyquist frequency
    for loop in loops:
        j = loop.joint - 1
        plant = ct.tf([1.0], [loop.inertia, 0.0, loop.stiffness])
        c_s, c_z = pid_transfer_functions(gains.Kp[j], gains.Ki[j], gains.Kd[j], gains.sample_time, plant_step)
        color = f"C{j}"
        for resp, style, label in (((c_s * plant)(1j * w), "-", f"joint {loop.joint}"),
                                   ((c_z * ct.sample_system(plant, h, method="zoh"))(np.exp(1j * w * h)), "--",
                                    f"joint {loop.joint}, sampled h = {h * 1e3:g} ms")):
            ax_m.semilogx(w, 20 * np.log10(np.abs(resp)), style, lw=1.0, color=color, label=label)
            ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(resp))), style, lw=1.0, color=color)
    ax_m.axhline(0, color="k", lw=0.5)
    ax_p.axhline(-180, color="k", lw=0.5)
    ax_m.set(ylabel="|L| [dB]", title="Open joint loops L = C P (linearised at the start pose)")
    ax_p.set(xlabel="omega [rad/s]", ylabel="phase [deg]")
    ax_m.legend(fontsize=7, ncol=2)
    return save_figure(fig, out_path)
