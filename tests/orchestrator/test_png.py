"""Our PNG writer (orchestrator.outputs.png) keeps every pixel: what it writes reads back as what it was
given, and a figure saved through plots.save_figure has the pixels of matplotlib's own PNG of it."""
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from orchestrator.outputs import plots, png


def test_a_written_png_reads_back_as_the_pixels_given(tmp_path):
    rgba = np.random.default_rng(5).integers(0, 256, (37, 53, 4), dtype=np.uint8)
    path = png.write_png(tmp_path / "x.png", rgba.tobytes(), 53, 37, 110, "me")
    with Image.open(path) as image:
        assert image.mode == "RGBA" and image.size == (53, 37)
        np.testing.assert_array_equal(np.asarray(image), rgba)
        assert image.info["Software"] == "me"
        assert image.info["dpi"] == pytest.approx((110, 110), abs=0.01)
    with pytest.raises(ValueError, match="not 53 x 36"):
        png.png_bytes(rgba.tobytes(), 53, 36, 110)


@pytest.mark.parametrize("size", [(8.0, 7.0), (5.5, 5.0), (8.0, 3.5)])
def test_save_figure_writes_the_pixels_of_matplotlibs_own_png(tmp_path, size, monkeypatch):
    written, ours_writer = [], plots.write_png
    monkeypatch.setattr(plots, "write_png", lambda *args, **kwargs: (written.append(args[0]),
                                                                      ours_writer(*args, **kwargs))[1])
    plt = plots.pyplot()
    drawn = []
    for _ in range(2):
        fig, ax = plt.subplots(figsize=size)
        t = np.linspace(0, 3, 500)
        ax.plot(t, np.sin(7 * t), lw=0.9, label="a")
        ax.set(xlabel="t [s]", ylabel="joint 1\ny", title="Title (combined)")
        ax.legend(fontsize=8)
        drawn.append(fig)
    ours = plots.save_figure(drawn[0], tmp_path / "ours.png")
    assert [Path(w) for w in written] == [tmp_path / "ours.png"]       # our writer wrote it, not Pillow
    plots.lay_out(drawn[1])
    drawn[1].savefig(tmp_path / "theirs.png", dpi=plots.DPI)
    plt.close(drawn[1])
    with Image.open(ours) as a, Image.open(tmp_path / "theirs.png") as b:
        assert a.size == b.size == (round(size[0] * plots.DPI), round(size[1] * plots.DPI))
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
        assert a.info["dpi"] == pytest.approx(b.info["dpi"], abs=0.01) and a.info["Software"] == b.info["Software"]
