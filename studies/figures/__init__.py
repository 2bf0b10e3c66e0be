"""Figures of the studies: matplotlib drawings of results computed elsewhere, one
module per family.

- :mod:`~studies.figures.loci` -- root loci: the inverter alone as ``Td`` grows
  (Fig. 4) and closed-loop poles as an added count grows (Figs. 5-10);
- :mod:`~studies.figures.bode` -- the Bode atlas and the impedance-ratio picture
  behind eqs. 12-15;
- :mod:`~studies.figures.nyquist` -- minor-loop gain loci and their verdicts;
- :mod:`~studies.figures.hosting` -- Table II as a chart of stable counts against ``Td``;
- :mod:`~studies.figures.waveforms` -- simulated grid-side currents (Figs. 11-16);
- :mod:`~studies.figures.maps` -- hosting-capacity maps against two parameters;
- :mod:`~studies.figures.dq` -- the weak-grid study: limits against grid strength,
  dq admittances, eigenloci and waveforms with a PLL;
- :mod:`~studies.figures.gfm` -- the grid-forming study: hosting map of mixed plants and
  the power loop of a grid-forming unit against grid strength;
- :mod:`~studies.figures.style` -- what they share: style, delay colours, margins, saving.

Every function only *draws*: it takes arrays, verdicts (:class:`criteria.NyquistVerdict`,
:class:`criteria.Boundaries`, :class:`criteria.DelayLimit`) or Datasets that a study
has already computed, and never calls back into :mod:`impedance` or :mod:`criteria`
(a test replaces those functions by ones that raise and draws every figure). The
functions of the paper's families take an optional ``ax`` (one panel) or ``fig``
(several panels) to draw into, return the :class:`matplotlib.figure.Figure`, and save a
PNG at :data:`studies.figures.style.DPI` (110) dpi when ``path`` is given, curves drawn
with the fewest points that keep them within half a pixel of the data
(:func:`studies.render.decimate`). Every delay class gets the same colour in every
figure (:func:`studies.figures.style.delay_color`).

Importing a figure module imports no pyplot and selects no backend: pyplot comes in
when a figure is created, and the command line and the renderer's workers select Agg
(:func:`studies.render.use_agg`) where the user chose no backend. Importing this package
imports no matplotlib at all: its modules load on first use (``figures.dq.plot_...``),
so that a study that draws nothing (``reproduce --quick``) never pays for it.
"""

import importlib

FAMILIES = ("bode", "dq", "gfm", "hosting", "loci", "maps", "nyquist", "style", "waveforms")


def __getattr__(name):
    if name in FAMILIES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
