"""The five figures of a run (path, joint tracking, torque, tracking error, reference jerk), made in two steps.

Most of what a figure costs is matplotlib's own work that does not depend on the data: creating the figure
and its axes, the labels, titles and legend, the tick objects, the font and text-size caches and the
renderer. So a :class:`RunFigure` is first *made* from the plot spec alone, with empty lines, and may be
drawn once on stand-in data (:meth:`RunFigure.warm`) to fill those caches; after the run its lines get the
data and it is drawn to its file (:meth:`RunFigure.draw`). That file is the same image as one drawn at once
from the data (tests/orchestrator/test_figures.py compares them pixel by pixel): the lines are made in the
same order with the same styles, and the limits, ticks and legend place are computed from the data at the
draw, as a figure drawn at once computes them.

:class:`~orchestrator.outputs.plot_process.PlotProcess` makes and warms the figures while the run goes.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from . import plots

JOINTS = 3
"""Panels of a figure over the joints, and lines of the jerk figure as made ahead (one a joint)."""


class RunFigure:
    """One figure of a run, ``name`` in ``out_dir``: :meth:`make` lays it out from the spec, :meth:`draw` puts
    the data in and saves it. ``weight`` is about what its draw costs once made and warmed: CPU ms measured
    on the star (to share the figures out between two processes).

    ``title_placed``: the titles are put at the top of their axes (``y=1.0``), where matplotlib puts them
    too unless something drawn above the axes would overlap them; then matplotlib's search for a free
    place (a fifth of a figure's cost) is not needed. Of what these figures draw, only a y axis's offset
    text ("1e-5", data-dependent) can be there: a figure that gets one is drawn again the usual way."""

    name, weight = "", 0.0

    def __init__(self, spec: dict, label: str = "", waypoints=None):
        self.spec, self.label, self.waypoints = spec, label, waypoints
        self.fig, self.lines, self.made = None, [], None
        self.title_placed = True

    def title(self, ax, text: str) -> None:
        """Give ``ax`` its title, placed where matplotlib would put it (:attr:`title_placed`)."""
        ax.set_title(text, y=1.0 if self.title_placed else None)

    def prepare(self, count: int = JOINTS) -> None:
        """Make the figure (:meth:`make`) for ``count`` lines where their number depends on the data."""
        self.make(count)
        self.made = count

    def make(self, count: int = JOINTS) -> None:
        """Figure, axes, empty lines (``count`` where their number depends on the data), labels, titles."""
        raise NotImplementedError

    def series(self, data) -> list:
        """The data of every line made by :meth:`make`, in its order: [(x, y)]."""
        raise NotImplementedError

    def count(self, data) -> int:
        """How many lines :meth:`make` needs for ``data`` where that depends on it."""
        return JOINTS

    def _fill(self, series) -> None:
        for line, (x, y) in zip(self.lines, series):
            line.set_data(x, y)
        axes = self.fig.axes
        for ax in axes:
            ax.relim()
        for ax in axes:                  # after every relim: shared x limits span every panel's data
            ax.autoscale_view()

    def warm(self) -> None:
        """Draw the made figure once on stand-in data, at the file's DPI, into memory: the tick objects,
        the renderer and the text caches are then ready for :meth:`draw`, which sets all of it anew."""
        t = np.linspace(0.0, 10.0, 200)
        self._fill([(t, np.sin(t + k)) for k, _ in enumerate(self.lines)])
        plots.lay_out(self.fig)
        self.fig.savefig(io.BytesIO(), dpi=plots.DPI, format="rgba")

    def draw(self, data, out_dir) -> Path:
        """Put ``data`` (:class:`~orchestrator.outputs.plots.PlotData`) in and save the figure; made here if it
        was not (or with another number of lines than the data has)."""
        count = self.count(data)
        if self.fig is None or self.made != count:
            if self.fig is not None:
                plots.pyplot().close(self.fig)
            self.prepare(count)
        self._fill(self.series(data))
        fig, self.fig, self.lines, self.made = self.fig, None, [], None
        path = plots.save_figure(fig, Path(out_dir) / self.name)
        if self.title_placed and any(ax.yaxis.offsetText.get_visible() and ax.yaxis.offsetText.get_text()
                                     for ax in fig.axes if ax.get_title()):
            self.title_placed = False    # an offset text ("1e-5") above the axes: matplotlib places the title
            path = self.draw(data, out_dir)
        return path


class PathFigure(RunFigure):
    """The end effector's path in the x-y plane against the waypoints and the reference (Fig. 3)."""

    name, weight = "path.png", 33.0

    def make(self, count: int = JOINTS) -> None:
        fig, ax = plots.pyplot().subplots(figsize=(5.5, 5))
        self.lines = []
        if self.waypoints is not None:
            w = np.asarray(self.waypoints)
            ax.plot(w[:, 0] * 1e3, w[:, 1] * 1e3, "k--o", ms=3, lw=0.8, label="waypoints")
        if "reference_position" in self.spec:
            self.lines += ax.plot([], [], lw=1.0, label="reference")
        self.lines += ax.plot([], [], lw=1.0, label="platform")
        ax.set(xlabel="x [mm]", ylabel="y [mm]", aspect="equal")
        self.title(ax, f"End-effector path {self.label}")
        ax.legend(fontsize=8)
        self.fig = fig

    def series(self, data) -> list:
        out = []
        if "reference_position" in self.spec:
            r = data.sampled(self.spec["reference_position"])
            out.append((r[:, 0] * 1e3, r[:, 1] * 1e3))
        p = data.sampled(self.spec["position"])
        return out + [(p[:, 0] * 1e3, p[:, 1] * 1e3)]


class JointsFigure(RunFigure):
    """Signals over time, one panel a joint: tracking (Fig. 4), torque (Fig. 5), tracking error (Fig. 6)."""

    def __init__(self, spec, label, waypoints, name, signals, ylabel, heading, weight):
        super().__init__(spec, label, waypoints)
        self.name, self.signals, self.ylabel, self.heading, self.weight = name, signals, ylabel, heading, weight

    def make(self, count: int = JOINTS) -> None:
        fig, axes = plots.pyplot().subplots(JOINTS, 1, figsize=(plots.TIME_FIGURE_WIDTH, 7), sharex=True)
        self.lines = []
        for k, _ in enumerate(self.signals):
            for ax in axes:
                self.lines += ax.plot([], [], lw=0.9,
                                      label=["reference", "measured"][k] if len(self.signals) > 1 else None)
        for j, ax in enumerate(axes):
            ax.set_ylabel(f"joint {j + 1}\n{self.ylabel}")
            ax.grid(alpha=0.3)
        if len(self.signals) > 1:
            axes[0].legend(fontsize=8)
        self.title(axes[0], f"{self.heading} {self.label}")
        axes[-1].set_xlabel("t [s]")
        self.fig = fig

    def series(self, data) -> list:
        out = []
        for signal in self.signals:
            t, y = data.envelope(signal)
            y = y * plots.MRAD if signal == "error" else y
            out += [(t, y[:, j]) for j in range(JOINTS)]
        return out


class JerkFigure(RunFigure):
    """The reference jerk of every joint over time, one line a joint, in one panel."""

    name, weight = "reference_jerk.png", 33.0

    def make(self, count: int = JOINTS) -> None:
        fig, ax = plots.pyplot().subplots(figsize=(plots.TIME_FIGURE_WIDTH, 3.5))
        self.lines = []
        for j in range(count):
            self.lines += ax.plot([], [], lw=0.8, label=f"joint {j + 1}")
        ax.set(xlabel="t [s]", ylabel="jerk [rad/s^3]")
        self.title(ax, f"Reference jerk {self.label}")
        ax.legend(fontsize=8)
        self.fig = fig

    def count(self, data) -> int:
        return len(data.envelope("jerk")[1][0])

    def series(self, data) -> list:
        t, jerk = data.envelope("jerk")
        return [(t, jerk[:, j]) for j in range(jerk.shape[1])]


def run_figure_list(spec: dict, label: str = "", waypoints=None) -> list:
    """The :class:`RunFigure` objects of a run with plot spec ``spec`` (not made yet), in the files' order."""
    figures = [PathFigure(spec, label, waypoints)] if "position" in spec else []
    for name, signals, ylabel, title, weight in (
            ("tracking.png", (spec["reference"], spec["measured"]), "theta [rad]", "Joint tracking", 57.0),
            ("torque.png", (spec["torque"],), "tau [N*m]", "Joint torque", 57.0),
            ("tracking_error.png", ("error",), "error [mrad]", "Tracking error theta_ref - theta", 57.0)):
        figures.append(JointsFigure(spec, label, waypoints, name, signals, ylabel, title, weight))
    if "reference_acceleration" in spec:
        figures.append(JerkFigure(spec, label, waypoints))
    return figures


def run_figures(data, spec: dict, out_dir, waypoints=None, label: str = "") -> list:
    """The figures of :func:`run_plots` as [(weight, draw)]: ``draw()`` makes one figure, saves it and
    returns its path; ``weight`` is about what it costs, to share them out."""
    return [(f.weight, lambda f=f: f.draw(data, out_dir)) for f in run_figure_list(spec, label, waypoints)]


def run_plots(data, spec: dict, out_dir, waypoints=None, label: str = "") -> list:
    """Path against the waypoints (Fig. 3), joint tracking (Fig. 4), torques (Fig. 5),
    tracking error (Fig. 6) and reference jerk, from thinned data (:class:`~orchestrator.outputs.plots.PlotData`)."""
    return [draw() for _, draw in run_figures(data, spec, out_dir, waypoints, label)]


def file_names(spec: dict) -> list:
    """The files :func:`run_plots` writes for ``spec``, in order."""
    return [f.name for f in run_figure_list(spec)]
