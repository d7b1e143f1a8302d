"""The page of ``serve``: choose what to run, Run / Pause / Resume / Stop, live plots, the robot, gains changed while
it runs, and at the end the metrics, the run's files and an overlay of every run since the server started.

One :class:`Page` per browser session (a Bokeh document). The runs are the server's (:class:`~.runs.Runs`); each
page reads them every :data:`REFRESH_MS` and streams what is new to its plots (``ColumnDataSource.stream`` over
Bokeh's websocket), every signal thinned to the screen (:mod:`.traces`).
"""
from __future__ import annotations

import html
import math
import time
from pathlib import Path

import numpy as np

from ...cosim.recording import signal_columns
from . import robot_view
from .choices import built_in_scenarios, files_under, plants
from .gate import under
from .worker import GAINS

REFRESH_MS = 400
"""How often a page takes what is new from the run: its state line, its buttons and gains, and (paced) its plots."""
FAST_PLOT_S = 1.5
"""The plots of a run that goes as fast as it can are redrawn at most this often (s): each redraw of the five live
plots costs the browser about a third of a second of CPU here (Bokeh's layout and paint, software-rendered), and
on two cores that time comes off the run (benchmarks/serve_speed.py)."""
MODES = [("", "the scenario's"), ("combined", "combined"), ("cartesian", "cartesian")]
PACES = [("", "as fast as it can"), ("0.5", "0.5x real time"), ("1", "real time"), ("2", "2x real time"),
         ("5", "5x real time")]
STATE_WORDS = {"starting": "starting (loading the FMUs)", "running": "running", "paused": "paused",
               "done": "finished", "stopped": "stopped", "failed": "failed"}


def robot_columns(spec: dict, names) -> dict:
    """{role: column indices} of the robot's signals in a trace's ``names``, from the scenario's [metrics] spec:
    ``reference``, ``measured``, ``torque`` (3 each), ``position``, ``reference_position`` (x, y, z); {} when the
    system is not the robot."""
    found = {}
    try:
        for role in ("reference", "measured", "torque"):
            found[role] = signal_columns(names, spec[role])
        for role in ("position", "reference_position"):
            if role in spec:
                found[role] = [signal_columns(names, n)[0] for n in spec[role]]
    except KeyError:
        return {}
    return found if all(len(found[r]) == 3 for r in ("reference", "measured", "torque")) else {}


def metrics_table(metrics: dict) -> str:
    """The metrics, every number of metrics.json as it holds it (6 significant digits), as an HTML table."""
    rows = []
    for key, value in metrics.items():
        values = value if isinstance(value, list) else [value]
        if values and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            cells = "".join(f"<td>{v:.6g}</td>" for v in values)
            rows.append(f'<tr data-key="{html.escape(key)}"><th>{html.escape(key)}</th>{cells}</tr>')
    return '<table class="metrics">' + "".join(rows) + "</table>"


class Page:
    """One session's page (see the module docstring)."""

    def __init__(self, runs, root: Path):
        self.runs, self.root = runs, Path(root).resolve()
        self._run, self._generation, self._read, self._syncing = None, -1, 0, False
        self._plotted = 0.0         # when the plots last took rows (time.monotonic, s), or the run began
        self._overlaid = set()
        self._build()

    # --- the choices ---------------------------------------------------------------------------
    def _options(self):
        systems, fmus = files_under(self.root)
        self.builtin = built_in_scenarios()
        what = [(path, label) for label, path in self.builtin.items()] + [(s, s) for s in systems]
        plant = [("", "the scenario's")] + [(p, p) for p in plants()] + [(f, f) for f in fmus]
        return what, plant

    def request(self) -> dict:
        """The run the choices ask for; ValueError (:class:`~.gate.OutsideFolder`: a path not under the folder) naming
        the value."""
        what, plant = self.what.value, self.plant.value
        if what not in self._offered["what"]:       # the server's own copy: the browser's options can be rewritten
            raise ValueError(f"{what!r} is not one of the systems offered")
        if plant not in self._offered["plant"]:
            raise ValueError(f"{plant!r} is not one of the plants offered")
        for choice, allowed in ((self.mode, MODES), (self.pace, PACES)):
            if choice.value not in dict(allowed):
                raise ValueError(f"{choice.title.lower()} {choice.value!r} is not one of {[v for v, _ in allowed]}")
        scenario = what if what in self.builtin.values() else str(under(self.root, what))
        if plant and plant not in plants():
            plant = str(under(self.root, plant))
        text = self.stop.value.strip()
        stop_time = None
        if text:
            try:
                stop_time = float(text)
            except ValueError:
                raise ValueError(f"stop time {text!r} is not a number of seconds") from None
            if not (math.isfinite(stop_time) and stop_time > 0.0):
                raise ValueError(f"stop time {text!r} must be a number of seconds > 0")
        return {"scenario": scenario, "plant": plant or None, "mode": self.mode.value or None,
                "stop_time": stop_time, "realtime": float(self.pace.value) if self.pace.value else None}

    # --- building -----------------------------------------------------------------------------
    def _build(self):
        from bokeh.core.validation import silence
        from bokeh.core.validation.warnings import MISSING_RENDERERS
        from bokeh.layouts import column, row
        from bokeh.models import Button, ColumnDataSource, Div, MultiSelect, Select, Spinner, TextInput

        what, plant = self._options()
        self.what = Select(title="System", options=what, value=what[0][0], width=330, name="what")
        self.plant = Select(title="Plant", options=plant, value="", width=220, name="plant")
        self._offered = {"what": {v for v, _ in what}, "plant": {v for v, _ in plant}}
        self.mode = Select(title="Planner mode", value="", width=150, name="mode", options=MODES)
        self.stop = TextInput(title="Stop time [s]", value="", placeholder="the scenario's", width=110, name="stop")
        self.pace = Select(title="Pace", options=PACES, value="", width=150, name="pace")
        self.buttons = {label: Button(label=label, width=80, button_type=kind) for label, kind in
                        (("Run", "success"), ("Pause", "default"), ("Resume", "default"), ("Stop", "danger"))}
        self.buttons["Run"].on_click(self._on_run)
        self.buttons["Pause"].on_click(lambda: self.runs.command("pause"))
        self.buttons["Resume"].on_click(lambda: self.runs.command("resume"))
        self.buttons["Stop"].on_click(lambda: self.runs.command("stop"))
        self.status = Div(text="", width=900, height=48, css_classes=["status"], name="status")
        self.gains = {}
        for g in GAINS:
            for j in (1, 2, 3):
                name = f"{g}[{j}]"
                spinner = Spinner(title=name, low=0.0, step=1.0, value=0.0, width=95, disabled=True, name=name,
                                  css_classes=[f"gain-{g}-{j}"])
                spinner.on_change("value", lambda attr, old, new, name=name: self._on_gain(name, new))
                self.gains[name] = spinner
        self.live = ColumnDataSource(self._empty(), name="live")
        self.signals_source = ColumnDataSource({"t": []}, name="signals")
        self.signal_pick = MultiSelect(title="Signals (any recorded variable)", options=[], size=8, width=260)
        self.signal_pick.on_change("value", lambda attr, old, new: self._resend_signals())
        plots = self._plots()
        self.top, self.view, self.robot = robot_view.figures(self.live)
        self.metrics = Div(text="", width=700, css_classes=["metrics"], name="metrics")
        self.links = Div(text="", width=700, css_classes=["links"])
        self.events = Div(text="", width=700, css_classes=["events"])
        gains = column(Div(text="<b>PID gains</b> (set while running or paused; the next communication point uses "
                                "them)"), *[row(*[self.gains[f"{g}[{j}]"] for j in (1, 2, 3)]) for g in GAINS])
        self.layout = column(
            row(self.what, self.plant, self.mode, self.stop, self.pace),
            row(*self.buttons.values()), self.status,
            row(column(*plots[:3]), column(self.top, self.view)),
            row(column(self.signal_pick, gains), plots[3]),
            row(column(self.metrics, self.links, self.events), self.overlay))
        self._sync_buttons(None)
        silence(MISSING_RENDERERS, True)     # the chosen signals' and the runs' plots, empty until there are some

    @staticmethod
    def _empty() -> dict:
        columns = ["t"] + [f"{k}{j}" for k in ("ref", "meas", "err", "tau") for j in (1, 2, 3)]
        return {c: [] for c in columns + ["x_ref", "y_ref", "x", "y", "u", "v"]}

    def _plots(self):
        from bokeh.plotting import figure

        colours = robot_view.COLOURS
        kw = dict(width=640, height=220, tools="pan,xwheel_zoom,box_zoom,reset", x_axis_label="t [s]")
        kw.update(min_border_left=60, min_border_right=20)   # the plot frames do not move as tick labels change
        angles = figure(title="Joint angles (rad): measured, reference dashed; joint 1 blue, 2 orange, 3 green", **kw)
        error = figure(title="Tracking error theta_ref - theta (mrad)", x_range=angles.x_range, **kw)
        torque = figure(title="Torques (N*m)", x_range=angles.x_range, **kw)
        for j, c in zip((1, 2, 3), colours):
            angles.line("t", f"meas{j}", source=self.live, color=c)
            angles.line("t", f"ref{j}", source=self.live, color=c, line_dash="dashed")
            error.line("t", f"err{j}", source=self.live, color=c)
            torque.line("t", f"tau{j}", source=self.live, color=c)
        self.signals_plot = figure(title="Chosen signals (their own units)", width=640, height=260,
                                   tools="pan,xwheel_zoom,box_zoom,reset", x_axis_label="t [s]")
        self.overlay = figure(title="Runs since serve started: peak |tracking error| over the joints (mrad)",
                              width=640, height=260, x_axis_label="t [s]", tools="pan,xwheel_zoom,reset")
        return [angles, error, torque, self.signals_plot]

    # --- commands -----------------------------------------------------------------------------------
    def _on_run(self):
        try:
            request = self.request()
            self.runs.start(request)
        except (ValueError, RuntimeError) as exc:
            self.status.text = f'<span class="refused">{html.escape(str(exc))}</span>'
            return
        self.refresh()

    def _on_gain(self, name: str, value):
        run = self.runs.current
        if self._syncing or run is None or not run.active or run.gains_instance is None:
            return
        if value is None or not math.isfinite(value) or value < 0.0:
            self.status.text = f'<span class="refused">{name} = {value!r} must be a number >= 0</span>'
            return
        if run.gains.get(name) != value:
            self.runs.command("set", run.gains_instance, name, float(value))

    # --- refreshing ---------------------------------------------------------------------------------
    def refresh(self):
        """Take what is new from the current run into the page."""
        self.runs.poll()
        run = self.runs.current
        if run is None:
            return
        if run is not self._run:
            self._run, self._generation, self._read, self._plotted = run, -1, 0, time.monotonic()
            self.live.data, self.signals_source.data = self._empty(), {"t": []}
            self.metrics.text = self.links.text = self.events.text = ""
            self.signal_pick.options, self.signal_pick.value = [], []
            self._columns = None
        if run.trace is not None and self._plot_due(run):
            self._stream(run)
        self._sync_gains(run)
        self._sync_buttons(run)
        self.status.text = self._status(run)
        if run.events:
            rows = "".join(f"<tr><td>{t:.6g}</td><td>{html.escape(n)}</td><td>{o:.6g}</td><td>{v:.6g}</td></tr>"
                           for t, n, o, v in run.events)
            self.events.text = f'<table class="events"><tr><th>time [s]</th><th>variable</th><th>old</th>' \
                               f'<th>new</th></tr>{rows}</table>'
        if not run.active:
            self._finish(run)

    def _plot_due(self, run) -> bool:
        """Whether the plots take the new rows now: at every refresh for a paced run; for one that goes as fast as it
        can, every :data:`FAST_PLOT_S` from its start (its state line moves at every refresh), and once more when it
        has ended."""
        now = time.monotonic()
        if run.request.get("realtime") is not None or not run.active or now - self._plotted >= FAST_PLOT_S:
            self._plotted = now
            return True
        return False

    def _status(self, run) -> str:
        t = "" if run.time is None else f" at t = {run.time:.3f} s of {run.stop:g} s"
        text = f'run {run.number} ({html.escape(run.label)}): <span class="state">{STATE_WORDS[run.state]}</span>{t}'
        if run.error:
            text += f'<br><span class="error">{html.escape(run.error)}</span>'
        for notice in run.notices[-3:]:
            text += f"<br>{html.escape(notice)}"
        return text

    def _sync_buttons(self, run):
        active = run is not None and run.active
        self.buttons["Run"].disabled = active
        self.buttons["Pause"].disabled = not (active and run.state == "running")
        self.buttons["Resume"].disabled = not (active and run.state == "paused")
        self.buttons["Stop"].disabled = not active

    def _sync_gains(self, run):
        self._syncing = True
        try:
            for name, spinner in self.gains.items():
                spinner.disabled = not (run.active and name in run.gains)
                if name in run.gains and spinner.value != run.gains[name]:
                    spinner.value = run.gains[name]
        finally:
            self._syncing = False

    def _stream(self, run):
        trace = run.trace
        if self._columns is None:
            self._columns = robot_columns(run.spec, trace.names)
            self.signal_pick.options = list(trace.names)
            if not self._columns and not self.signal_pick.value:
                self.signal_pick.value = list(trace.names[:3])
        replace, start = trace.since(self._generation, self._read)
        if not len(trace) or (not replace and start == len(trace)):
            return
        self._generation, self._read = trace.generation, len(trace)
        t, rows = trace.time[start:], trace.rows[start:]
        new = self._robot_data(t, rows)
        if replace:
            self.live.data = new
        else:
            self.live.stream(new)
        self._send_signals(t, rows, replace)
        self._draw_pose(rows[-1])

    def _robot_data(self, t, rows) -> dict:
        data = self._empty()
        data["t"] = t
        cols = self._columns
        if cols:
            for j in range(3):
                ref, meas = rows[:, cols["reference"][j]], rows[:, cols["measured"][j]]
                data[f"ref{j + 1}"], data[f"meas{j + 1}"] = ref, meas
                data[f"err{j + 1}"] = (ref - meas) * 1e3
                data[f"tau{j + 1}"] = rows[:, cols["torque"][j]]
            for key, role in ((("x", "y"), "position"), (("x_ref", "y_ref"), "reference_position")):
                if role in cols:
                    data[key[0]], data[key[1]] = rows[:, cols[role][0]], rows[:, cols[role][1]]
            if "position" in cols:
                data["u"], data["v"] = robot_view.project(rows[:, cols["position"]])
        n = len(t)
        return {k: (v if len(v) == n else np.full(n, np.nan)) for k, v in data.items()}

    def _draw_pose(self, last):
        cols = self._columns
        if not cols or "position" not in cols:
            return
        theta, p = last[cols["measured"]], last[cols["position"]]
        self.robot["pose"].data = robot_view.pose_lines(theta, p)
        self.robot["now"].data = {"x": [p[0]], "y": [p[1]]}

    def _send_signals(self, t, rows, replace):
        names = [n for n in self.signal_pick.value if n in self._run.trace.names]
        data = {"t": t, **{n: rows[:, self._run.trace.names.index(n)] for n in names}}
        if replace or set(data) != set(self.signals_source.data):
            self._resend_signals()
        else:
            self.signals_source.stream(data)

    def _resend_signals(self):
        """The chosen signals, every row held, in a new set of lines."""
        run = self._run
        if run is None or run.trace is None:
            return
        names = [n for n in self.signal_pick.value if n in run.trace.names]
        self.signals_source.data = {"t": run.trace.time, **{n: run.trace.column(n) for n in names}}
        self.signals_plot.renderers = []
        for i, n in enumerate(names):
            self.signals_plot.line("t", n, source=self.signals_source, legend_label=n,
                                   color=robot_view.PALETTE[i % len(robot_view.PALETTE)])

    def _finish(self, run):
        if run.metrics is not None and not self.metrics.text:
            self.metrics.text = f"<pre>{html.escape(run.summary)}</pre>" + metrics_table(run.metrics)
        if not self.links.text:
            folder = run.folder.relative_to(self.root)
            self.links.text = "run folder " + html.escape(str(folder)) + ": " + " ".join(
                f'<a href="/files/{html.escape(str(folder / name))}" target="_blank">{html.escape(name)}</a>'
                for name in run.files)
        self._overlay_runs()

    def _overlay_runs(self):
        for run in self.runs.runs:
            if run.number in self._overlaid or run.active or run.trace is None or not len(run.trace):
                continue
            cols = robot_columns(run.spec, run.trace.names)
            if not cols:
                continue
            rows = run.trace.rows
            error = np.max(np.abs(rows[:, cols["reference"]] - rows[:, cols["measured"]]), axis=1) * 1e3
            mode = run.request.get("mode") or ""
            colour = robot_view.PALETTE[len(self._overlaid) % len(robot_view.PALETTE)]
            self.overlay.line(run.trace.time, error, color=colour,
                              legend_label=f"{run.number}-{run.label}{' ' + mode if mode else ''}")
            self._overlaid.add(run.number)
