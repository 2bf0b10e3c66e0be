"""The figures' PNG writer (studies.figures.png) against Pillow's decoder, and the
drawing with kept renderers, layouts and glyphs (studies.figures.agg) against
matplotlib's own drawing of the same figures."""

import io
import zlib

import matplotlib
import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from studies.figures import agg
from studies.figures.agg import figure_rgba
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


def test_cropping_rc_kept(tmp_path):
    """With rc savefig.bbox = tight the saved PNG is cropped as matplotlib crops it."""
    fig = _figure()
    with matplotlib.rc_context({"savefig.bbox": "tight"}):
        save_png(fig, tmp_path / "ours.png", dpi=80)
        fig.savefig(tmp_path / "mpl.png", dpi=80)
    ours, theirs = Image.open(tmp_path / "ours.png"), Image.open(tmp_path / "mpl.png")
    assert ours.size == theirs.size != (int(6.33 * 80), int(4.17 * 80))
    assert np.array_equal(np.asarray(ours), np.asarray(theirs))


def _stock_rgba(fig, dpi):
    raw = io.BytesIO()
    fig.savefig(raw, format="rgba", dpi=dpi)          # Agg's own canvas and renderer
    return raw.getvalue()


def _text_figure(seed, size=(5.0, 3.0)):
    """Texts at many positions within the pixel, rotated, mathtext, not antialiased,
    hinted or not (rc at drawing time), markers and a colour bar."""
    rng = np.random.default_rng(seed)
    fig = Figure(figsize=size)
    ax = fig.add_subplot(1, 1, 1)
    for k in range(12):
        ax.text(rng.uniform(0, 1), rng.uniform(0, 1), f"N = {rng.uniform(0, 900):.4g} µs −1",
                rotation=rng.choice([0, 90, 30, -15]), fontsize=rng.uniform(6, 14),
                antialiased=bool(k % 3), transform=ax.transAxes)
    ax.set_title(r"$\omega$ = 2$\pi$f, |1 + L|")
    m = ax.pcolormesh(rng.random((4, 5)))
    fig.colorbar(m, ax=ax, label="count [-]")
    ax.plot(rng.random(20), "o-", ms=3)
    return fig


@pytest.mark.parametrize("hinting", ["no_hinting", "auto", "default"])
def test_kept_renderer_layouts_and_glyphs_draw_matplotlibs_pixels(hinting):
    """One figure after another, three of one size (the renderer and every cache reused)
    and one of another, under three hinting settings (one renderer kept for each: the
    text metrics depend on it): each the same pixels as matplotlib's drawing."""
    with matplotlib.rc_context({"text.hinting": hinting}):
        for seed, size in ((1, (5.0, 3.0)), (2, (5.0, 3.0)), (1, (4.1, 3.3)), (3, (5.0, 3.0))):
            fig = _text_figure(seed, size)
            ours = figure_rgba(fig, 110)
            assert ours.shape[2] == 4 and ours.tobytes() == _stock_rgba(fig, 110)
            assert np.array_equal(figure_rgba(fig, 110), ours)     # drawn again, warm
    if agg.GLYPH_CACHE:
        assert agg._Renderer._glyphs and agg._Renderer._layouts


def test_figure_rgba_restores_the_figures_canvas():
    fig = _figure()
    canvas = fig.canvas
    figure_rgba(fig, 50)
    assert fig.canvas is canvas and canvas.figure is fig
