"""A run's figures made and warmed before the data exists, then filled (orchestrator.outputs.figures, as the
drawing process does), are the same images, pixel for pixel, as figures drawn at once from the data the
way matplotlib is usually called (the reference drawing below: plot the data, then label, lay out, save)."""
import numpy as np
import pytest

from orchestrator.outputs import figures, plot_process, plots

SPEC = {"position": ["p.x", "p.y", "p.z"], "reference_position": ["p.xr", "p.yr", "p.zr"], "reference": "a.r", "measured": "a.m", "torque": "a.u",
        "reference_acceleration": "a.acc"}
WAYPOINTS = np.array([[0.0, 0.0, -0.2], [0.05, 0.02, -0.2], [0.02, 0.06, -0.2], [0.0, 0.0, -0.2]])
LABEL = "(combined)"


def _data(steps=4000, offset=0.0, joints=3, seed=3):
    """PlotData of random walks fed as a run feeds it; ``offset`` is added to the reference and measured angles
    (a large one with a small spread gives their axes an offset text), ``joints`` is the number of
    acceleration columns."""
    names = (SPEC["position"] + SPEC["reference_position"] + [f"a.{s}[{j}]" for s in "rmu" for j in (1, 2, 3)]
             + [f"a.acc[{j}]" for j in range(1, joints + 1)])
    rng = np.random.default_rng(seed)
    rows = np.cumsum(rng.normal(0, 1e-3, (steps + 1, len(names))), axis=0)
    rows[:, 9:12] = rows[:, 6:9] + rows[:, 9:12] * 1e-2      # measured: near the reference
    rows[:, 6:12] += offset
    data = plots.PlotData(SPEC, 5e-4)
    data.start(names, steps)
    for k0 in range(0, steps + 1, 512):
        k = np.arange(k0, min(k0 + 512, steps + 1))
        data.chunk(k, k * 5e-4, rows[k])
    return data


def _drawn_at_once(data, out_dir):
    """The five figures drawn in one go from the data: {file name: path}."""
    plt, files = plots.pyplot(), {}
    fig, ax = plt.subplots(figsize=(5.5, 5))
    ax.plot(WAYPOINTS[:, 0] * 1e3, WAYPOINTS[:, 1] * 1e3, "k--o", ms=3, lw=0.8, label="waypoints")
    for signal, label in ((SPEC["reference_position"], "reference"), (SPEC["position"], "platform")):
        p = data.sampled(signal)
        ax.plot(p[:, 0] * 1e3, p[:, 1] * 1e3, lw=1.0, label=label)
    ax.set(xlabel="x [mm]", ylabel="y [mm]", title=f"End-effector path {LABEL}", aspect="equal")
    ax.legend(fontsize=8)
    files["path.png"] = plots.save_figure(fig, out_dir / "path.png")
    for name, signals, ylabel, title in (("tracking.png", ("a.r", "a.m"), "theta [rad]", "Joint tracking"),
                                         ("torque.png", ("a.u",), "tau [N*m]", "Joint torque"),
                                         ("tracking_error.png", ("error",), "error [mrad]",
                                          "Tracking error theta_ref - theta")):
        fig, axes = plt.subplots(3, 1, figsize=(plots.TIME_FIGURE_WIDTH, 7), sharex=True)
        for k, signal in enumerate(signals):
            t, y = data.envelope(signal)
            y = y * plots.MRAD if signal == "error" else y
            for j, ax in enumerate(axes):
                ax.plot(t, y[:, j], lw=0.9, label=["reference", "measured"][k] if len(signals) > 1 else None)
        for j, ax in enumerate(axes):
            ax.set_ylabel(f"joint {j + 1}\n{ylabel}")
            ax.grid(alpha=0.3)
        if len(signals) > 1:
            axes[0].legend(fontsize=8)
        axes[0].set_title(f"{title} {LABEL}")
        axes[-1].set_xlabel("t [s]")
        files[name] = plots.save_figure(fig, out_dir / name)
    t, jerk = data.envelope("jerk")
    fig, ax = plt.subplots(figsize=(plots.TIME_FIGURE_WIDTH, 3.5))
    for j in range(jerk.shape[1]):
        ax.plot(t, jerk[:, j], lw=0.8, label=f"joint {j + 1}")
    ax.set(xlabel="t [s]", ylabel="jerk [rad/s^3]", title=f"Reference jerk {LABEL}")
    ax.legend(fontsize=8)
    files["reference_jerk.png"] = plots.save_figure(fig, out_dir / "reference_jerk.png")
    return files


def _pixels(path):
    return plots.pyplot().imread(path)


def _assert_same_images(reference: dict, drawn: dict):
    assert sorted(reference) == sorted(drawn)
    for name, path in reference.items():
        a, b = _pixels(path), _pixels(drawn[name])
        assert a.shape == b.shape, name
        assert np.array_equal(a, b), f"{name}: {np.any(a != b, axis=-1).sum()} pixels differ"


@pytest.mark.parametrize("offset, joints", [(0.0, 3), (1000.0, 3), (0.0, 2)],
                         ids=["star-like", "offset-text-above-a-titled-axes", "two-jerk-columns"])
def test_figures_made_and_warmed_ahead_are_the_images_drawn_at_once(tmp_path, offset, joints):
    data = _data(offset=offset, joints=joints)
    (tmp_path / "once").mkdir()
    (tmp_path / "ahead").mkdir()
    reference = _drawn_at_once(data, tmp_path / "once")
    made = figures.run_figure_list(SPEC, LABEL, WAYPOINTS)
    for figure in made:                       # as the drawing process does while the run goes
        figure.prepare()
        figure.warm()
    drawn = {f.name: f.draw(data, tmp_path / "ahead") for f in made}
    _assert_same_images(reference, drawn)
    tracking = next(f for f in made if f.name == "tracking.png")
    assert tracking.title_placed == (offset == 0.0)   # the offset text made it draw the title the usual way
    assert [f.name for f in made] == figures.file_names(SPEC)


def test_the_plot_process_prepared_ahead_writes_the_images_drawn_at_once(tmp_path):
    data = _data()
    (tmp_path / "once").mkdir()
    (tmp_path / "proc").mkdir()
    reference = _drawn_at_once(data, tmp_path / "once")
    process = plot_process.PlotProcess()
    process.prepare(SPEC, tmp_path / "proc", WAYPOINTS, LABEL)
    files = process.run_plots(data, SPEC, tmp_path / "proc", WAYPOINTS, LABEL)
    _assert_same_images(reference, {f.name: f for f in files})
    again = plot_process.PlotProcess()      # prepared for other figures than it is asked to draw: made anew
    again.prepare(dict(SPEC, position=SPEC["reference_position"]), tmp_path / "proc", None, "(other)")
    files = again.run_plots(data, SPEC, tmp_path / "proc", WAYPOINTS, LABEL)
    _assert_same_images(reference, {f.name: f for f in files})


def _group(pgid: int) -> list:
    """The live processes of process group ``pgid`` (from /proc: field 5 of each stat, zombies left out)."""
    import os

    members = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                fields = open(f"/proc/{entry}/stat", "rb").read().rsplit(b")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != b"Z":
                members.append(int(entry))
    return members


def _until(condition, seconds: float) -> bool:
    """Whether ``condition()`` came true within ``seconds`` (polled)."""
    import time

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.02)
    return condition()


def test_a_prepared_plot_process_that_is_closed_leaves(tmp_path):
    """Closed before the data comes (the run did not get to its plots): it and its forked half leave and
    write nothing."""
    process = plot_process.PlotProcess()
    process.prepare(SPEC, tmp_path, WAYPOINTS, LABEL)
    pgid = process.pid                       # its own process group (start_new_session)
    assert _until(lambda: len(_group(pgid)) == 2, 120), "the drawing process never forked its half"
    process.close()
    assert _until(lambda: not _group(pgid), 60), f"left running after close: {_group(pgid)}"
    assert list(tmp_path.iterdir()) == []


def test_a_plot_process_forked_while_kept_off_the_run_s_core_writes_the_images_drawn_at_once(tmp_path):
    """Prepared, so forked, while it is kept on one CPU (orchestrator.common.process.other_cpu), then given
    every CPU back with the data: both halves draw, and the images are the same."""
    import os

    mine = os.sched_getaffinity(0)
    if len(mine) < 2:
        pytest.skip("this machine has one CPU: no other to keep the drawing process on")
    data = _data()
    (tmp_path / "once").mkdir()
    (tmp_path / "proc").mkdir()
    reference = _drawn_at_once(data, tmp_path / "once")
    two = set(sorted(mine)[:2])
    try:
        os.sched_setaffinity(0, two)
        process = plot_process.PlotProcess()
        kept = os.sched_getaffinity(process.pid)
        process.prepare(SPEC, tmp_path / "proc", WAYPOINTS, LABEL)
        pgid = process.pid
        assert _until(lambda: len(_group(pgid)) == 2, 120), "the drawing process never forked its half"
        half = next(p for p in _group(pgid) if p != pgid)
        half_kept = os.sched_getaffinity(half)
        files = process.run_plots(data, SPEC, tmp_path / "proc", WAYPOINTS, LABEL)
    finally:
        os.sched_setaffinity(0, mine)
    assert len(kept) == 1 and kept <= two
    assert half_kept == kept                 # forked while kept there
    _assert_same_images(reference, {f.name: f for f in files})
