"""Figures only draw what they are given: synthetic results with known answers
(closed-form loci, magnitudes that meet at a known frequency) go in, and the
drawn data, labels, titles and PNGs are checked; a last test makes the model
and criteria functions raise and draws every figure."""

import io
import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.image as mimage  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import PathCollection, PolyCollection  # noqa: E402

from criteria import Boundaries  # noqa: E402
from criteria.results import DelayLimit  # noqa: E402
from criteria.nyquist import NyquistVerdict  # noqa: E402
from impedance import Grid, Inverter, sweep  # noqa: E402
from impedance.dataset import make_dataset  # noqa: E402
from impedance.sweeps import frequency_grid  # noqa: E402
from studies.figures import bode, hosting, loci, nyquist, style, waveforms  # noqa: E402

UNIT = re.compile(r"\[[^\]]+\]|\([^)]+\)")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


# ----------------------------------------------------------------- synthetic results
def _third_order_verdict(k, stable, encirclements, label_pop=()):
    """L(jw) = k / (1 + jw)^3: crosses the negative real axis at w = sqrt(3), Re L = -k/8."""
    f = np.geomspace(1e-3, 1e2, 400)
    w = 2 * np.pi * f
    L = k / (1 + 1j * w) ** 3
    i = int(np.argmin(np.abs(1 + L)))
    return NyquistVerdict(
        stable=stable, encirclements=encirclements, open_loop_rhp_poles=0,
        closed_loop_rhp_poles=encirclements, alone=(), closest_approach=float(np.abs(1 + L[i])),
        closest_frequency=float(f[i]), crossings=((np.sqrt(3) / (2 * np.pi), -k / 8),),
        count_residual=0.0, converged=True, population=tuple(label_pop), delay="exact",
        frequency=f, L=L)


def _count_poles():
    """Poles of (s^2 + a(n) s + w0^2)(s + 5e4) with a(n) = 20 (1 - n/10)(1 - n/100):
    the pair crosses the axis at n = 10 and n = 100, at s = +-j w0."""
    n = np.geomspace(0.5, 500, 300)
    w0 = 2 * np.pi * 235.0
    a = 20 * (1 - n / 10) * (1 - n / 100)
    disc = np.sqrt((a / 2) ** 2 - w0**2 + 0j)
    p = np.stack([-a / 2 + disc, -a / 2 - disc, np.full(n.shape, -5e4 + 0j)], axis=1)
    return n, p, w0


def _boundaries():
    return Boundaries(counts=(10.0, 100.0), frequencies=(235.0, 235.0), stable_at_start=True,
                      candidates=(10.0, 100.0), method="nyquist", delay="exact", n_max=500.0)


def _delay_poles():
    """Poles of s^2 - 2 c (Td - T0) s + w0^2 (crossing at Td = T0 = 85.9 us, 3.30 kHz) and
    a real pole -1/Td."""
    Td = np.linspace(20e-6, 100e-6, 81)
    T0, w0 = 85.9e-6, 2 * np.pi * 3300.0
    sigma = 2e7 * (Td - T0)
    disc = np.sqrt(sigma**2 - w0**2 + 0j)
    return Td, np.stack([sigma + disc, sigma - disc, -1 / Td + 0j], axis=1)


def _sweep():
    inv = Inverter.paper()
    return sweep({"67.5us": inv.with_delay(67.5e-6), "75us": inv}, Grid(L=38e-6),
                 frequency_grid(10.0, 1e4, 50))


def _waveform_ds(with_u=True, verdict="unstable (N5 > 10)"):
    t = np.linspace(0, 0.1, 501)
    i = np.stack([100 * np.sin(2 * np.pi * 50 * t), 120 * np.sin(2 * np.pi * 50 * t + 0.3)])
    data = {"i_s": (("class", "elapsed_time"), i, {"units": "A", "long_name": "grid-side current"})}
    if with_u:
        data["u_bus"] = (("elapsed_time",), 311 * np.sin(2 * np.pi * 50 * t),
                         {"units": "V", "long_name": "bus voltage"})
    coords = {"elapsed_time": ("elapsed_time", t, {"units": "s", "long_name": "time"}),
              "class": ("class", np.array(["67.5us", "75us"], dtype=object),
                        {"long_name": "inverter class"}),
              "Td": ("class", np.array([67.5e-6, 75e-6]), {"units": "s", "long_name": "delay"}),
              "count": ("class", np.array([8.0, 12.0]), {"units": "1", "long_name": "count"})}
    attrs = {"case": "Case I, N1 = 8"}
    if verdict:
        attrs["verdict"] = verdict
    return make_dataset("simulation", data, coords, attrs)


def _labelled(ax):
    for text in (ax.get_xlabel(), ax.get_ylabel()):
        assert text and UNIT.search(text), f"label {text!r} lacks a unit"


def _legends_clear_of_data(fig):
    """No legend box overlaps the drawn extent of any data line or filled band of any axes
    (a legend outside the axes can only be checked against the axes' area)."""
    fig.canvas.draw()
    legends = [lg for ax in fig.axes for lg in [ax.get_legend()] if lg] + list(fig.legends)
    assert legends
    for lg in legends:
        box = lg.get_window_extent()
        for ax in fig.axes:
            if not ax.get_visible():
                continue
            assert not box.overlaps(ax.get_window_extent()), \
                f"legend {[t.get_text() for t in lg.get_texts()][:2]} overlaps an axes"


def _drawn_from(line, x, y):
    """The line draws a subset of the points (x, y), in order, with both ends (curves are
    decimated to within half a pixel: studies.render.decimate)."""
    xd, yd = (np.asarray(a, dtype=float) for a in line.get_data())
    ok = np.isfinite(xd) & np.isfinite(yd)
    z, zd = np.asarray(x) + 1j * np.asarray(y), xd[ok] + 1j * yd[ok]
    assert zd.size >= 2 and np.all(np.isin(zd, z)), "a drawn point is not a data point"
    finite = z[np.isfinite(z)]
    assert zd[0] == finite[0] and zd[-1] == finite[-1]
    return zd


def _suptitle(fig):
    return fig._suptitle.get_text() if fig._suptitle is not None else ""


def _png_ok(path, fig):
    """A PNG of the figure's size, with the pixels of matplotlib's own PNG of it (the
    figures are saved by studies.figures.png, drawn with studies.figures.agg's caches)."""
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ours = mimage.imread(path)
    fw, fh = fig.get_size_inches()
    assert ours.shape[:2] == (round(fh * style.DPI), round(fw * style.DPI))
    theirs = io.BytesIO()
    style.styled(fig.savefig)(theirs, format="png", dpi=style.DPI)    # the same rc (hinting)
    assert np.array_equal(ours, mimage.imread(io.BytesIO(theirs.getvalue())))


# ----------------------------------------------------------------- colours
def test_delay_colors_are_fixed_and_distinct_for_the_paper_classes():
    paper = [0, 67.5e-6, 72e-6, 75e-6, 79.5e-6, 82.5e-6]
    colors = [matplotlib.colors.to_rgba(style.delay_color(td)) for td in paper]
    assert len(set(colors)) == len(paper)
    assert style.delay_color(75e-6) == style.delay_color(75.0e-6 + 1e-13)
    with pytest.raises(ValueError, match="Td"):
        style.delay_color(float("nan"))


# ----------------------------------------------------------------- Fig. 4
def test_delay_locus_marks_the_limit(tmp_path):
    Td, p = _delay_poles()
    lim = DelayLimit(Td=85.9e-6, frequency=3300.0, method="nyquist", delay="exact")
    path = tmp_path / "delay.png"
    fig = loci.plot_delay_locus(Td, p, lim, title="inverter alone, case A", path=path)
    assert isinstance(fig, matplotlib.figure.Figure)
    assert len(fig.axes) == 3                     # whole, zoom, colorbar
    ax_all, ax_zoom = fig.axes[:2]
    assert "case A" in _suptitle(fig)
    for ax in (ax_all, ax_zoom):
        _labelled(ax)
        assert any(isinstance(c, PathCollection) for c in ax.collections)
        assert any(np.allclose(ln.get_xdata(), 0) and len(ln.get_xdata()) == 2
                   for ln in ax.get_lines())      # the imaginary axis
    assert "[µs]" in fig.axes[2].get_ylabel()
    texts = [t.get_text() for t in ax_zoom.texts]
    assert "Td = 85.9 µs, 3.30 kHz" in texts
    # the limit is drawn at +-3.30 (kHz) on the axis
    star = [ln for ln in ax_zoom.get_lines() if ln.get_label().startswith("delay limit")]
    assert star and np.allclose(np.sort(star[0].get_ydata()), [-3.3, 3.3])
    # the zoom holds the crossing and the axis
    x0, x1 = ax_zoom.get_xlim()
    y0, y1 = ax_zoom.get_ylim()
    assert x0 < 0 < x1 and y0 < 3.3 < y1
    _png_ok(path, fig)


# ----------------------------------------------------------------- Figs. 5-10
def test_root_locus_zooms_on_the_crossing_pair_and_labels_boundaries(tmp_path):
    n, p, w0 = _count_poles()
    path = tmp_path / "locus.png"
    fig = loci.plot_root_locus(n, p, _boundaries(), title="Case I, N1 = 8", path=path,
                                  count_symbol="N5")
    assert len(fig.axes) == 3
    ax_all, ax_zoom = fig.axes[:2]
    assert "Case I, N1 = 8" in _suptitle(fig)
    for ax in (ax_all, ax_zoom):
        _labelled(ax)
    assert "N5" in fig.axes[2].get_ylabel()
    assert isinstance(fig.axes[2].collections[0].norm, matplotlib.colors.LogNorm) or \
        fig.axes[2].get_yscale() == "log"
    texts = [t.get_text() for t in ax_zoom.texts]
    assert "N5 = 10.00 @ 235 Hz" in texts and "N5 = 100.00 @ 235 Hz" in texts
    # zoom: the pair's excursion into the RHP is max(-a/2) over n, found independently
    a = 20 * (1 - n / 10) * (1 - n / 100)
    r = np.max(-a / 2)
    x0, x1 = ax_zoom.get_xlim()
    assert x0 < 0 < r < x1
    assert x1 < 2 * r                        # zoomed: far from the -5e4 pole
    y0, y1 = ax_zoom.get_ylim()
    assert y0 >= 0 and y0 < 235.0 < y1      # upper half-plane around 235 Hz
    # whole picture reaches the far pole (in 10^3/s)
    assert ax_all.get_xlim()[0] <= -50.0 and "10³" in ax_all.get_xlabel()
    # boundary markers on the axis at +- f in both panels
    marks = [ln for ln in ax_zoom.get_lines() if ln.get_label() == "stability boundary"]
    assert marks and np.allclose(np.sort(marks[0].get_ydata()), [-235.0, 235.0])
    _png_ok(path, fig)


def test_root_locus_notes_a_boundary_without_frequency():
    n, p, _ = _count_poles()
    b = Boundaries(counts=(1.0, 10.0), frequencies=(float("nan"), 235.0), stable_at_start=True,
                   candidates=(1.0, 10.0), method="nyquist", delay="exact", n_max=500.0)
    fig = loci.plot_root_locus(n, p, b, title="unstable alone")
    texts = " ".join(t.get_text() for t in fig.axes[1].texts)
    assert "unstable alone" in texts and "N = 10.00 @ 235 Hz" in texts


def test_root_locus_rejects_mismatched_shapes():
    n, p, _ = _count_poles()
    with pytest.raises(ValueError, match="poles"):
        loci.plot_root_locus(n[:-1], p)


# ----------------------------------------------------------------- impedance ratio
def test_bode_atlas_admittances_only():
    ds = _sweep()
    fig = bode.plot_bode_atlas(ds, title="Table I inverters")
    assert len(fig.axes) == 2
    assert "Table I inverters" in _suptitle(fig)
    mag, ph = fig.axes
    assert mag.get_xscale() == "log"
    assert "[dB S]" in mag.get_ylabel() and "[deg]" in ph.get_ylabel()
    assert "[Hz]" in ph.get_xlabel()
    curves = [ln for ln in mag.get_lines() if ln.get_label().startswith("Td = ")]
    assert [ln.get_label() for ln in curves] == ["Td = 67.5 µs", "Td = 75 µs"]
    # the drawn data are 20 log10 |Y_pv| of the Dataset, coloured by delay class
    _drawn_from(curves[1], ds["frequency"].values,
                20 * np.log10(np.abs(ds["Y_pv"].sel(inverter="75us").values)))
    assert matplotlib.colors.same_color(curves[1].get_color(), style.delay_color(75e-6))


def test_bode_atlas_marks_the_magnitude_crossing_and_phase_difference(tmp_path):
    ds = _sweep()
    f = ds["frequency"].values
    R0 = 0.5                                  # |j 2 pi f L| = R0 at f = R0 / (2 pi L)
    f_meet = R0 / (2 * np.pi * 38e-6)
    Y75 = ds["Y_pv"].sel(inverter="75us").values
    loads = [{"label": "resistor R0", "Z_load": np.full(f.shape, R0 + 0j), "frequency_cross": None},
             {"label": "N = 19.91", "Z_load": 1 / (19.91 * Y75), "frequency_cross": 235.0}]
    path = tmp_path / "bode.png"
    fig = bode.plot_bode_atlas(ds, loads, title="75 us boundaries", path=path)
    assert len(fig.axes) == 4
    for ax in fig.axes:
        assert ax.get_ylabel() and UNIT.search(ax.get_ylabel())
    ax_m, ax_p = fig.axes[2], fig.axes[3]
    vlines = sorted(ln.get_xdata()[0] for ln in ax_m.get_lines()
                    if len(ln.get_xdata()) == 2 and ln.get_xdata()[0] == ln.get_xdata()[1])
    assert len(vlines) == 2
    assert vlines[1] == pytest.approx(f_meet, rel=1e-9)      # log-linear: exact for these
    assert vlines[0] == pytest.approx(235.0)
    texts = [t for ln in ax_p.get_lines() for t in ln.get_label().split("\n")]
    # an inductor against a resistor: 90 deg apart (named in the phase panel's legend)
    assert f"{style.frequency_text(f_meet)}: Δφ = 90.00°" in texts
    _legends_clear_of_data(fig)
    labels = [ln.get_label() for ln in ax_m.get_lines()]
    assert "|Z_grid|" in labels and "|Z_load|, N = 19.91" in labels
    _png_ok(path, fig)


def test_bode_atlas_rejects_loads_on_another_grid():
    ds = _sweep()
    with pytest.raises(ValueError, match="Z_load"):
        bode.plot_bode_atlas(ds, [{"label": "x", "Z_load": np.ones(7), "frequency_cross": None}])


# ----------------------------------------------------------------- Nyquist
def test_nyquist_atlas_panels_titles_and_zoom(tmp_path):
    inv = Inverter.paper()
    entries = [("N = 4 (k = 4)", _third_order_verdict(4.0, True, 0, [(inv, 4)])),
               ("N = 12 (k = 12)", _third_order_verdict(12.0, False, 2)),
               ("N = 7.9 (k = 7.9)", _third_order_verdict(7.9, True, 0))]
    path = tmp_path / "nyq.png"
    fig = nyquist.plot_nyquist_atlas(entries, title="third-order loops", path=path)
    assert "third-order loops" in _suptitle(fig)
    grid = fig.axes
    assert len(grid) == 4 and [ax.get_visible() for ax in grid] == [True, True, True, False]
    for ax, (label, v) in zip(grid, entries):
        title = ax.get_title()
        assert label in title and ("unstable" if not v.stable else "stable") in title
        assert str(v.encirclements) in title
        _labelled(ax)
        # symmetric-log axes, linear around -1, holding the whole locus
        assert ax.get_xscale() == ax.get_yscale() == "symlog"
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        assert x0 == -x1 and y0 == -y1 and x1 == y1
        assert x1 >= np.max(np.abs(v.L.real)) and y1 >= np.max(np.abs(v.L.imag))
        assert ax.xaxis.get_transform().linthresh == 1.0
        assert f"{v.closest_approach:.3g}" in title
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        _drawn_from(lines["ω > 0"], v.L.real, v.L.imag)
        _drawn_from(lines["ω < 0 (mirror)"], v.L.real, -v.L.imag)
        assert len(lines["ω > 0"].get_xdata()) < v.L.size          # decimated
        assert lines["ω < 0 (mirror)"].get_linestyle() == "--"
        np.testing.assert_allclose(np.hypot(*lines["|L| = 1"].get_data()), 1.0)
        assert lines["critical point −1"].get_xdata()[0] == -1
        assert any(type(c).__name__ == "Annotation" and c.arrow_patch is not None
                   for c in ax.texts + ax.get_children())          # direction arrows
    # a locus grazing -1 (k = 7.9 crosses at -0.9875) gets a magnified inset; the others not
    assert len(grid[0].child_axes) == 0 and len(grid[1].child_axes) == 0
    (inset,) = grid[2].child_axes
    ix0, ix1 = inset.get_xlim()
    assert ix0 < -0.9875 < ix1 and ix1 - ix0 < 0.2
    # Z and L are defined under the title; the legend is outside every panel
    assert any("L = Z_g · Σ N_k Y_pv,k" in t.get_text() and "Z = E + P" in t.get_text()
               for t in fig.texts)
    _legends_clear_of_data(fig)
    # the inset sits beside its panel, not over the loci
    fig.canvas.draw()
    assert inset.get_window_extent().x0 > grid[2].get_window_extent().x1
    # a single-class population takes its delay class's colour
    assert matplotlib.colors.same_color(
        {ln.get_label(): ln for ln in grid[0].get_lines()}["ω > 0"].get_color(),
        style.delay_color(inv.Td))
    _png_ok(path, fig)


def test_nyquist_atlas_needs_entries():
    with pytest.raises(ValueError, match="entries"):
        nyquist.plot_nyquist_atlas([])


# ----------------------------------------------------------------- Table II chart
def test_hosting_chart_band_twin_axis_and_published_points(tmp_path):
    Td = np.array([40e-6, 67.5e-6, 75e-6, 82.5e-6])
    lower = np.array([np.nan, 47.3, 19.9, 9.1])
    upper = np.array([np.nan, 613.8, 708.8, 794.5])
    paper = [(67.5e-6, 48, 613), (75e-6, 20, 708), (82.5e-6, 9, 794)]
    path = tmp_path / "hosting.png"
    fig = hosting.plot_hosting_chart(Td, lower, upper, rating=500e3, paper=paper,
                                     title="Table II, L_g = 38 uH", path=path)
    (ax,) = fig.axes
    assert "Table II, L_g = 38 uH" in ax.get_title()
    _labelled(ax)
    assert "[µs]" in ax.get_xlabel() and ax.get_yscale() == "log"
    assert any(isinstance(c, PolyCollection) for c in ax.collections)     # the unstable band
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    np.testing.assert_allclose(lines["first critical count (stability lost)"].get_xdata(), Td * 1e6)
    np.testing.assert_allclose(lines["published, upper bound"].get_ydata(), [613, 708, 794])
    assert lines["published, lower bound"].get_marker() != lines["published, upper bound"].get_marker()
    (sec,) = ax.child_axes
    assert "[MW]" in sec.get_ylabel()
    fig.canvas.draw()
    _legends_clear_of_data(fig)
    assert not any("$" in t.get_text() for a in (ax, sec) for t in a.get_yticklabels())
    np.testing.assert_allclose(sec.get_ylim(), np.array(ax.get_ylim()) * 500e3 / 1e6)
    _png_ok(path, fig)


def test_hosting_chart_rejects_bad_input():
    with pytest.raises(ValueError, match="rating"):
        hosting.plot_hosting_chart([75e-6], [20.0], [700.0], rating=-1.0)
    with pytest.raises(ValueError, match="shape"):
        hosting.plot_hosting_chart([75e-6, 80e-6], [20.0], [700.0])


# ----------------------------------------------------------------- Figs. 11-16
def test_waveforms_per_class_panels_in_ms(tmp_path):
    ds = _waveform_ds()
    path = tmp_path / "wave.png"
    fig = waveforms.plot_waveforms(ds, path=path)
    assert len(fig.axes) == 3                  # two classes and the bus voltage
    head = _suptitle(fig)
    assert "Case I, N1 = 8" in head and "unstable (N5 > 10)" in head
    for ax in fig.axes:                        # shared time axis: labelled at the bottom
        assert UNIT.search(ax.get_ylabel())
    assert fig.axes[-1].get_xlabel() == "time [ms]"
    assert fig.axes[0].get_ylabel() == "grid-side current [A]"
    assert fig.axes[-1].get_ylabel() == "bus voltage [V]"
    (line,) = fig.axes[1].get_lines()
    np.testing.assert_allclose(line.get_xdata(), ds["elapsed_time"].values * 1e3)
    np.testing.assert_allclose(line.get_ydata(), ds["i_s"].values[1])
    assert line.get_label() == "Td = 75 µs, N = 12"
    assert matplotlib.colors.same_color(line.get_color(), style.delay_color(75e-6))
    _png_ok(path, fig)


def test_waveforms_without_bus_voltage_or_verdict_use_the_given_title():
    fig = waveforms.plot_waveforms(_waveform_ds(with_u=False, verdict=""), title="Fig. 12(a)")
    assert len(fig.axes) == 2 and _suptitle(fig) == "Fig. 12(a)"


def test_save_path_must_be_png(tmp_path):
    with pytest.raises(ValueError, match="png"):
        waveforms.plot_waveforms(_waveform_ds(), path=tmp_path / "wave.pdf")


def test_figures_draw_into_a_given_axes_or_figure():
    fig0, ax0 = plt.subplots()
    Td = np.array([67.5e-6, 75e-6])
    assert hosting.plot_hosting_chart(Td, [47.0, 20.0], [613.0, 708.0], ax=ax0) is fig0
    fig1 = plt.figure()
    assert waveforms.plot_waveforms(_waveform_ds(), fig=fig1) is fig1


# ----------------------------------------------------------------- nothing recomputed
def test_no_plot_function_calls_the_models_or_criteria(monkeypatch):
    n, p, _ = _count_poles()
    Td, pd = _delay_poles()
    ds = _sweep()
    f = ds["frequency"].values
    loads = [{"label": "N = 20", "Z_load": 1 / (20 * ds["Y_pv"].sel(inverter="75us").values),
              "frequency_cross": None}]
    entries = [("k = 4", _third_order_verdict(4.0, True, 0)),
               ("k = 7.9", _third_order_verdict(7.9, True, 0))]
    wave = _waveform_ds()
    lim = DelayLimit(Td=85.9e-6, frequency=3300.0, method="nyquist", delay="exact")

    def boom(*args, **kwargs):
        raise AssertionError("a plot function recomputed a result")

    import sys

    import criteria.boundaries  # noqa: F401
    import criteria.nyquist  # noqa: F401
    import impedance.norton_model  # noqa: F401
    mod = sys.modules
    targets = [(impedance, "norton"), (mod["impedance.norton_model"], "norton"),
               (mod["impedance.norton_model"], "norton_arrays"), (mod["impedance.sweeps"], "norton_arrays"),
               (mod["criteria.nyquist"], "norton"),
               (mod["impedance.norton_model"], "grid_impedance"), (mod["impedance.norton_model"], "characteristic"),
               (impedance, "sweep"), (mod["criteria.nyquist"], "nyquist_verdict"),
               (criteria, "critical_counts"), (mod["criteria.boundaries"], "critical_counts"),
               (criteria, "delay_limit"), (mod["criteria.boundaries"], "delay_limit"),
               (criteria, "is_stable"), (mod["criteria.nyquist"], "minor_loop_gain")]
    for module, name in targets:
        monkeypatch.setattr(module, name, boom)     # raises if the name went away
    families = (style, loci, bode, nyquist, hosting, waveforms)
    for module in families:
        for name in ("norton", "nyquist_verdict", "critical_counts", "delay_limit", "sweep",
                     "characteristic", "grid_impedance", "minor_loop_gain", "is_stable"):
            if hasattr(module, name):
                monkeypatch.setattr(module, name, boom)
        assert not {"impedance", "criteria"} & set(vars(module)), module

    figs = [loci.plot_delay_locus(Td, pd, lim),
            loci.plot_root_locus(n, p, _boundaries()),
            bode.plot_bode_atlas(ds, loads),
            nyquist.plot_nyquist_atlas(entries),
            hosting.plot_hosting_chart(np.array([67.5e-6, 75e-6]), [47.0, 20.0], [613.0, 708.0],
                                       paper=[(75e-6, 20, 708)]),
            waveforms.plot_waveforms(wave)]
    for fig in figs:
        fig.canvas.draw()                      # rendering must not recompute either
    # the atlas draws the frequencies it was given (and nothing it computed itself)
    drawn = [np.asarray(ln.get_xdata(), dtype=float) for ax in figs[2].axes for ln in ax.get_lines()
             if len(ln.get_xdata()) > 2]
    assert drawn and all(np.all(np.isin(x[np.isfinite(x)], f)) for x in drawn)


# ----------------------------------------------------------------- what a reader found
def test_bode_phases_never_jump_across_their_window():
    """A phase kept in a 360 deg window is broken where it wraps: no drawn segment
    joins the two edges (spikes to 360 deg near 3-4 kHz)."""
    ds = _sweep()
    Y75 = ds["Y_pv"].sel(inverter="75us").values
    loads = [{"label": "N = 19.91", "Z_load": 1 / (19.91 * Y75), "frequency_cross": 235.0},
             {"label": "wraps", "Z_load": np.exp(1j * np.linspace(0, 6 * np.pi, Y75.size)),
              "frequency_cross": None}]
    fig = bode.plot_bode_atlas(ds, loads)
    for ax in (fig.axes[1], fig.axes[3]):
        lo, hi = ax.get_ylim()
        for ln in ax.get_lines():
            y = np.asarray(ln.get_ydata(), dtype=float)
            if y.size > 2:
                assert np.all(np.abs(np.diff(y)[np.isfinite(np.diff(y))]) <= 180.0)
                assert np.nanmin(y) >= lo and np.nanmax(y) <= hi
    assert fig.axes[3].get_ylim() == bode.PHASE_WINDOW
    wraps = [ln for ln in fig.axes[3].get_lines() if ln.get_label().startswith("wraps")]
    assert np.isnan(np.asarray(wraps[0].get_ydata(), dtype=float)).sum() >= 2     # broken


def test_the_detail_near_minus_one_reads_as_offsets_from_it():
    assert nyquist._near_minus_one(-1.0) == "−1"
    assert nyquist._near_minus_one(-1.0 + 2e-4) == "−1+0.0002"
    assert nyquist._near_minus_one(-1.0 - 3e-6) == "−1−3e-06"
    fig = nyquist.plot_nyquist_atlas([("k = 7.9", _third_order_verdict(7.9, True, 0))])
    fig.canvas.draw()
    (inset,) = fig.axes[0].child_axes
    assert inset.xaxis.get_offset_text().get_text() == ""           # no "1e-4-1"
    labels = [t.get_text() for t in inset.get_xticklabels() if t.get_text()]
    assert labels and all(t.startswith("−1") for t in labels)


def test_encirclements_are_not_named_like_the_inverter_count():
    fig = nyquist.plot_nyquist_atlas([("N = 12", _third_order_verdict(12.0, False, 2))])
    title = fig.axes[0].get_title()
    assert "E = 2 clockwise encirclement" in title and "Z = 2" in title
    assert "N clockwise" not in nyquist.NYQUIST_DEFINITION


def test_kd_has_one_unit_everywhere():
    """kd turns a capacitor current [A] into a modulation index [-] (eqs. 8-9:
    kpwm kd s^2 sits beside kpwm wr^2 Gc, and Gc = kp + ... is in 1/A): [1/A]."""
    from pathlib import Path

    from studies.figures import maps as mapfigures
    text = (Path(__file__).resolve().parents[2] / "data" / "paper.toml").read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith("kd ="))
    assert "[1/A]" in line and "[-]" not in line
    for name in ("kp", "kr"):
        assert "[1/A]" in next(ln for ln in text.splitlines() if ln.startswith(f"{name} ="))
    assert "1/A" in mapfigures.axis_scale("kd")[1]
    with pytest.raises(ValueError, match=r"kd.*1/A"):
        Inverter.paper().replace(kd=-1.0)


def test_map_titles_give_values_with_units():
    from studies.figures import maps as mapfigures
    assert mapfigures.axis_value_text("Ssc", 14.67e6) == "Ssc = 14.67 MVA"
    assert mapfigures.axis_value_text("Td", 75e-6) == "Td = 75 us"
    assert mapfigures.axis_value_text("XR", 3.0) == "X/R = 3"


def test_heatmap_legend_is_off_the_map_and_contours_do_not_crowd():
    import xarray as xr

    from studies.figures import maps as mapfigures
    Td = np.linspace(50e-6, 85e-6, 36)
    Ssc = np.linspace(2e6, 40e6, 20)
    T, S = np.meshgrid(Td, Ssc, indexing="ij")
    h = np.floor(S / 1e6 * 30e-6 / (T - 49e-6))
    h[T < 51e-6] = 2000
    limit = (h >= 2000).astype(np.int8)
    ds = xr.Dataset({"hosting_count": (("Td", "Ssc"), h, {"units": "1"}),
                     "at_search_limit": (("Td", "Ssc"), limit)},
                    coords={"Td": ("Td", Td, {"units": "s"}), "Ssc": ("Ssc", Ssc, {"units": "VA"})},
                    attrs={"n_max": 2000.0})
    fig = mapfigures.plot_hosting_heatmap(ds, "Td", "Ssc", paper=[(75e-6, 6e6, "75 us")])
    _legends_clear_of_data(fig)
    assert "≥ 2000" in fig.axes[1].get_ylabel() or "search limit" in fig.axes[1].get_ylabel()
    fig.canvas.draw()
    ax = fig.axes[0]
    _labelled(ax)
    boxes = [t.get_window_extent() for t in ax.texts if t.get_text().replace(".", "").isdigit()]
    assert boxes
    assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
