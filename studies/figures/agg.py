"""The figures' pixels from matplotlib's Agg renderer, with what repeats kept.

Text was a quarter of the figures' drawing: matplotlib 3.11 lays out every string and
renders every glyph afresh, and each figure gets a new renderer, so the text metrics
it caches per renderer start empty. :func:`figure_rgba` draws with

- one renderer per canvas size, kept for the next figure of that size (per thread;
  the renderer is cleared before each drawing, as Agg's own canvas does), so that
  the text metrics matplotlib caches per renderer serve every figure (a renderer is
  kept per value of the rc settings of text and fonts too: those metrics depend on
  them, and matplotlib's cache does not know it);
- the layout of each string kept (per font, size, resolution and hinting), and each
  font's line height (read from its tables for every text);
- each rendered glyph bitmap kept per font, size, rotation and position within the
  pixel (1/64 pixel, FreeType's 26.6 units): a glyph shifted by whole pixels
  rasterises to the same bitmap, shifted.

The pixels are those of matplotlib's own drawing: the figure tests compare each figure
they draw with it, and tests/studies/test_png.py a run of text-heavy figures (rotated,
mathtext, not antialiased, three hinting settings). The glyph and layout caches rely on Agg's per-glyph text drawing of
matplotlib 3.11 (:data:`GLYPH_CACHE`); with another version the stock text drawing is
used and only the renderer is kept.
"""

from __future__ import annotations

import io
import math
import threading

import matplotlib
import numpy as np
from matplotlib.backends import backend_agg
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg
from matplotlib.font_manager import fontManager as _fontManager
from matplotlib.font_manager import get_font

__all__ = ["GLYPH_CACHE", "figure_rgba"]

#: The glyph and layout caches are used (matplotlib 3.11's per-glyph Agg text drawing).
GLYPH_CACHE = (matplotlib.__version__.split(".")[:2] == ["3", "11"]
               and hasattr(RendererAgg, "_draw_text_glyphs_and_boxes")
               and all(hasattr(matplotlib.ft2font.FT2Font, name)
                       for name in ("_layout", "_set_transform", "_render_glyph")))

#: Entries kept before a cache starts again (glyph bitmaps are a few hundred bytes).
_CACHE_LIMIT = 50_000
#: Renderers kept per thread (one per canvas size; each holds its pixel buffer, 4 bytes
#: per pixel: 4-10 MB for these figures).
_RENDERERS_KEPT = 4

_local = threading.local()

#: The rc settings on which the text metrics depend (hinting, kerning, font families).
_TEXT_RC = tuple(k for k in matplotlib.rcParams if k.startswith(("text.", "font.", "mathtext.")))


def _renderers() -> dict:
    if not hasattr(_local, "renderers"):
        _local.renderers = {}
    return _local.renderers


def _limited(cache: dict) -> dict:
    if len(cache) > _CACHE_LIMIT:
        cache.clear()
    return cache


class _Renderer(RendererAgg):
    """Agg's renderer, with the layouts and glyph bitmaps it drew kept (module
    docstring)."""

    _layouts: dict = {}
    _glyphs: dict = {}
    _heights: dict = {}

    def _get_font_height_metrics(self, prop):
        """Line gap, ascent and descent of a font [pixels], as ``Text._get_layout``
        computes them from the font's OS/2 or hhea table, kept per font, size and
        resolution."""
        if not GLYPH_CACHE:
            return None, None, None
        font = get_font(_fontManager._find_fonts_by_props(prop))
        size = prop.get_size_in_points()
        key = (font, size, self.dpi)
        metrics = self._heights.get(key)
        if metrics is None:
            metrics = (None, None, None)
            for table_name, gap_key, ascent_key, descent_key in (
                    ("OS/2", "sTypoLineGap", "sTypoAscender", "sTypoDescender"),
                    ("hhea", "lineGap", "ascent", "descent")):
                table = font.get_sfnt_table(table_name)
                if table is None:
                    continue
                scale = 1 / font.get_sfnt_table("head")["unitsPerEm"] * size * self.dpi / 72
                metrics = (table[ascent_key] * scale, -table[descent_key] * scale,
                           table[gap_key] * scale)
                break
            _limited(self._heights)[key] = metrics
        return metrics

    def draw_text(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):
        features = mtext.get_fontfeatures() if mtext is not None else None
        language = mtext.get_language() if mtext is not None else None
        if ismath or not GLYPH_CACHE:
            return super().draw_text(gc, x, y, s, prop, angle, ismath, mtext)
        font = self._prepare_font(prop)
        flags = backend_agg.get_hinting_flag()
        size = prop.get_size_in_points()
        key = (font, s, flags, size, self.dpi, features, language)
        try:
            items = self._layouts.get(key)
        except TypeError:                         # unhashable features: not kept
            key, items = None, None
        if items is None:
            items = [(item.ft_object, item.glyph_index, item.x, item.y) for item in
                     font._layout(s, flags=flags, features=features, language=language)]
            if key is not None:
                _limited(self._layouts)[key] = items
        self._draw_text_glyphs_and_boxes(
            gc, x, y, angle, ((f, size, g, 0, 1, gx, gy) for f, g, gx, gy in items), [])

    def _draw_text_glyphs_and_boxes(self, gc, x, y, angle, glyphs, boxes):
        if boxes or not GLYPH_CACHE:              # mathtext: as matplotlib draws it
            return super()._draw_text_glyphs_and_boxes(gc, x, y, angle, glyphs, boxes)
        # as RendererAgg._draw_text_glyphs_and_boxes, each bitmap rendered once per
        # position within the pixel and shifted by the whole pixels
        cos, sin = math.cos(math.radians(angle)), math.sin(math.radians(angle))
        flags = backend_agg.get_hinting_flag()
        antialiased = gc.get_antialiased()
        mode = matplotlib.ft2font.RenderMode.NORMAL if antialiased else \
            matplotlib.ft2font.RenderMode.MONO
        glyph_cache = _limited(self._glyphs)
        draw = self._renderer.draw_text_image
        height = int(self.height)
        matrices, sized = {}, None
        for font, size, index, slant, extend, dx, dy in glyphs:     # dy is upwards
            px = round(0x40 * (x + dx * cos - dy * sin))
            py = round(0x40 * (self.height - y + dx * sin + dy * cos))   # FreeType's y is up
            key = (font, size, self.dpi, index, angle, slant, extend, px & 0x3F, py & 0x3F,
                   flags, antialiased)
            hit = glyph_cache.get(key)
            if hit is None:
                matrix = matrices.get((slant, extend))
                if matrix is None:
                    matrix = matrices[slant, extend] = (
                        0x10000 * np.array([[cos, -sin], [sin, cos]])
                        @ [[extend, extend * slant], [0, 1]]).round().astype(int)
                if sized != (font, size):
                    font.set_size(size, self.dpi)
                    sized = (font, size)
                font._set_transform(matrix, [px & 0x3F, py & 0x3F])
                bitmap = font._render_glyph(index, flags, mode)
                buffer = np.array(bitmap.buffer)
                if not antialiased:
                    buffer *= 0xFF
                hit = glyph_cache[key] = (buffer, bitmap.left, bitmap.top)
            buffer, left, top = hit
            # draw_text_image's y is downwards & the bitmap's bottom side
            draw(buffer, left + (px >> 6), height - (top + (py >> 6)) + buffer.shape[0], 0, gc)


class _Canvas(FigureCanvasAgg):
    """Agg's canvas, drawing with the thread's kept :class:`_Renderer` of its size."""

    def get_renderer(self):
        w, h = self.get_width_height(physical=True)
        rc = matplotlib.rcParams
        key = (w, h, self.figure.dpi, tuple(repr(rc[k]) for k in _TEXT_RC))
        kept = _renderers()
        renderer = kept.pop(key, None)
        if renderer is None:
            renderer = _Renderer(w, h, self.figure.dpi)
        kept[key] = renderer                      # the most recent last
        while len(kept) > _RENDERERS_KEPT:
            del kept[next(iter(kept))]
        self.renderer, self._lastKey = renderer, key
        return renderer


def figure_rgba(fig, dpi: float) -> np.ndarray:
    """The RGBA pixels [uint8, height x width x 4] that ``fig.savefig(..., dpi=dpi)``
    draws (with the rc ``savefig`` settings), drawn by :class:`_Canvas`; the figure's
    own canvas is restored afterwards."""
    own = fig.canvas
    canvas = _Canvas(fig)
    try:
        raw = io.BytesIO()
        fig.savefig(raw, format="rgba", dpi=dpi)
        w, h = canvas.renderer.width, canvas.renderer.height
    finally:
        fig.set_canvas(own)
    return np.frombuffer(raw.getbuffer(), dtype=np.uint8).reshape(int(h), int(w), 4)
