"""The figures' PNG writer (studies.figures.png) against Pillow's decoder and against
matplotlib's own PNG of the same figure."""

import io
import zlib

import matplotlib
import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from studies.figures.png import png_bytes, save_figure_png
from studies.figures.style import save_png


def _figure(size=(6.33, 4.17)):
    """An odd size (6.33 x 110 = 696.3 pixels: Agg truncates), lines, text, a fill."""
    fig = Figure(figsize=size)
    ax = fig.add_subplot(1, 1, 1)
    x = np.linspace(0, 10, 400)
    ax.plot(x, np.sin(x), lw=1.3, label="sin")
    ax.fill_between(x, -0.2, 0.2, alpha=0.3, color="tab:red")
    ax.set_xlabel("t [s]")
    ax.set_title("Ä test: µs")
    ax.legend()
    return fig


def test_png_bytes_decode_to_the_same_pixels():
    rng = np.random.default_rng(3)
    rgba = rng.integers(0, 256, size=(37, 53, 4), dtype=np.uint8)
    data = png_bytes(rgba, 110, {"Software": "x", "Comment": "µ"})
    im = Image.open(io.BytesIO(data))
    assert im.mode == "RGBA" and im.size == (53, 37)
    assert np.array_equal(np.asarray(im), rgba)
    assert im.info["Software"] == "x" and im.info["Comment"] == "µ"
    assert im.info["dpi"] == pytest.approx((110, 110), abs=0.01)
    Image.open(io.BytesIO(data)).verify()          # chunk CRCs


def test_png_bytes_rows_unfiltered():
    """Every row starts with filter type 0 (no per-row filter search)."""
    rgba = np.full((5, 3, 4), 200, dtype=np.uint8)
    data = png_bytes(rgba, 72)
    start = data.index(b"IDAT") + 4
    length = int.from_bytes(data[start - 8:start - 4], "big")
    rows = np.frombuffer(zlib.decompress(data[start:start + length]), np.uint8)
    assert np.array_equal(rows.reshape(5, 13)[:, 0], np.zeros(5))


@pytest.mark.parametrize("shape,dtype", [((4, 4, 3), np.uint8), ((4, 4, 4), np.float64),
                                         ((0, 4, 4), np.uint8)])
def test_png_bytes_rejects_other_arrays(shape, dtype):
    with pytest.raises(ValueError, match="rgba must be"):
        png_bytes(np.zeros(shape, dtype), 110)


@pytest.mark.parametrize("dpi", [110, 97])
def test_figure_png_equals_matplotlibs(tmp_path, dpi):
    fig = _figure()
    save_figure_png(fig, tmp_path / "ours.png", dpi)
    fig.savefig(tmp_path / "mpl.png", dpi=dpi)
    ours, theirs = Image.open(tmp_path / "ours.png"), Image.open(tmp_path / "mpl.png")
    assert ours.size == theirs.size == (int(6.33 * dpi), int(4.17 * dpi))
    assert np.array_equal(np.asarray(ours), np.asarray(theirs))
    assert ours.info["Software"] == theirs.info["Software"]
    assert ours.info["dpi"] == pytest.approx(theirs.info["dpi"])


def test_cropping_rc_left_to_matplotlib(tmp_path):
    """With rc savefig.bbox = tight the saved size is not the figure's: matplotlib
    writes the PNG, so the user's crop is kept."""
    fig = _figure()
    with matplotlib.rc_context({"savefig.bbox": "tight"}):
        save_png(fig, tmp_path / "ours.png", dpi=80)
        fig.savefig(tmp_path / "mpl.png", dpi=80)
    ours, theirs = Image.open(tmp_path / "ours.png"), Image.open(tmp_path / "mpl.png")
    assert ours.size == theirs.size != (int(6.33 * 80), int(4.17 * 80))
    assert np.array_equal(np.asarray(ours), np.asarray(theirs))
