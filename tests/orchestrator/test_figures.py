"""Every figure the command line writes is laid out so that no text is cut: each title, label, tick
label and legend entry lies inside the figure (the y labels of joints 1 and 3, with negative tick
labels beside them, used to stick out at the left edge). Real figures of a real short run."""
import pytest

from orchestrator.outputs import figures, plots
from orchestrator.cli import main
from orchestrator.tools.run_folder import recording_observers
from orchestrator.cosim.master import run
from orchestrator.system.load import load_scenario


def _outside(fig) -> list:
    """How far (in) the drawn texts and artists of ``fig`` reach past each edge of the figure (matplotlib's
    tight bounding box of everything drawn: titles, labels, tick labels, legends); [] when nothing does."""
    fig.canvas.draw()
    box = fig.get_tightbbox(fig.canvas.get_renderer())
    width, height = fig.get_size_inches()
    reach = {"left": -box.x0, "bottom": -box.y0, "right": box.x1 - width, "top": box.y1 - height}
    return [(edge, round(float(v), 3)) for edge, v in reach.items() if v > 0.01]


@pytest.fixture
def checked(monkeypatch):
    """Every figure saved through plots.save_figure is first checked (after the same layout); returns the names."""
    seen, save = {}, plots.save_figure

    def check_then_save(fig, path):
        plots.lay_out(fig)
        seen[path.name] = _outside(fig)
        return save(fig, path)
    monkeypatch.setattr(plots, "save_figure", check_then_save)
    return seen


def test_the_run_figures_and_the_outputs_figure_keep_every_text_inside(fmu_paths, tmp_path, checked):
    scenario = load_scenario().with_times(stop_time=0.3)
    observers, mode, waypoints = recording_observers(scenario, tmp_path / "results.csv")
    run(scenario, fmu_paths, observers=observers)
    data = observers[2]
    for _, draw in figures.run_figures(data, scenario.metrics, tmp_path, waypoints, f"({mode})"):
        draw()
    plots.outputs_plot(data, tmp_path, "(star)")
    assert set(checked) == {"path.png", "tracking.png", "torque.png", "tracking_error.png", "reference_jerk.png",
                            "outputs.png"}
    assert {name: cut for name, cut in checked.items() if cut} == {}


def test_the_comparison_and_bode_figures_keep_every_text_inside(fmu_paths, tmp_path, checked):
    fmu_dir = str(next(iter(fmu_paths.values())).parent)
    assert main(["compare", "--stop-time", "0.3", "--out", str(tmp_path / "c"), "--fmu-dir", fmu_dir]) == 0
    assert main(["analyze", "--out", str(tmp_path / "a"), "--fmu-dir", fmu_dir]) == 0
    assert {"compare_error.png", "compare_torque.png", "bode.png"} <= set(checked)
    assert {name: cut for name, cut in checked.items() if cut} == {}


def test_tracking_errors_are_drawn_in_mrad(fmu_paths, tmp_path, checked, monkeypatch):
    """The error panels carry the unit the tables use, and their data is the error times 1e3."""
    drawn = {}
    save = plots.save_figure

    def keep(fig, path):
        drawn[path.name] = [(ax.get_ylabel(), [line.get_ydata() for line in ax.get_lines()]) for ax in fig.axes]
        return save(fig, path)
    monkeypatch.setattr(plots, "save_figure", keep)
    scenario = load_scenario().with_times(stop_time=0.3)
    observers, mode, waypoints = recording_observers(scenario, tmp_path / "results.csv")
    run(scenario, fmu_paths, observers=observers)
    data = observers[2]
    for _, draw in figures.run_figures(data, scenario.metrics, tmp_path, waypoints, ""):
        draw()
    t, error = data.envelope("error")
    for j, (label, lines) in enumerate(drawn["tracking_error.png"]):
        assert label == f"joint {j + 1}\nerror [mrad]"
        assert list(lines[0]) == pytest.approx(list(error[:, j] * 1e3), rel=1e-12, nan_ok=True)
