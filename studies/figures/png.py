"""PNG files of drawn figures, written without the per-row filter search.

matplotlib saves a PNG through Pillow, whose encoder tries the five PNG filters on every
row and keeps the one of least absolute sum; for these figures (flat colours, thin
lines) that search took two thirds of the encoding, and unfiltered rows compress
smaller with zlib (3.3 MB instead of 3.6 MB for the reproduction's 26 figures, in a
third of the time). :func:`save_figure_png` therefore takes the RGBA pixels of the
drawing (:func:`studies.figures.agg.figure_rgba`) and writes them here: the same
pixels, the same ``Software`` text and resolution as matplotlib's own PNG.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import matplotlib
import numpy as np

from impedance.errors import PVHostingError

from .agg import figure_rgba

__all__ = ["ZLIB_LEVEL", "png_bytes", "save_figure_png"]

#: zlib level of the image data: 2 compresses these figures to within 3 % of level 6 in
#: half its time.
ZLIB_LEVEL = 2

_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + \
        struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png_bytes(rgba, dpi: float, text: dict[str, str] | None = None,
              level: int = ZLIB_LEVEL) -> bytes:
    """A PNG file of the 8-bit RGBA pixels ``rgba`` (height x width x 4), every row
    unfiltered (PNG filter type 0), with its resolution ``dpi`` [dots per inch] (chunk
    pHYs, rounded to whole dots per metre as Pillow does) and ``text`` (tEXt chunks,
    Latin-1)."""
    rgba = np.asarray(rgba)
    if rgba.dtype != np.uint8 or rgba.ndim != 3 or rgba.shape[2] != 4 or 0 in rgba.shape:
        raise PVHostingError(f"rgba must be a non-empty height x width x 4 array of uint8, got "
                         f"shape {rgba.shape} of {rgba.dtype}")
    height, width = rgba.shape[:2]
    rows = np.zeros((height, 1 + 4 * width), dtype=np.uint8)     # first byte: filter 0
    rows[:, 1:] = rgba.reshape(height, 4 * width)
    per_metre = int(dpi / 0.0254 + 0.5)
    out = [_SIGNATURE,
           _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)),
           _chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1))]
    for key, value in (text or {}).items():
        out.append(_chunk(b"tEXt", key.encode("latin-1") + b"\0" + value.encode("latin-1")))
    out += [_chunk(b"IDAT", zlib.compress(rows.data, level)), _chunk(b"IEND", b"")]
    return b"".join(out)


def save_figure_png(fig, path, dpi: float) -> None:
    """Draw ``fig`` at ``dpi`` [dots per inch] and write it as a PNG at ``path``: the
    pixels matplotlib's ``savefig`` would write (:func:`studies.figures.agg.figure_rgba`),
    encoded by :func:`png_bytes` with matplotlib's ``Software`` text."""
    rgba = figure_rgba(fig, dpi)
    software = f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/"
    Path(path).write_bytes(png_bytes(rgba, dpi, {"Software": software}))
