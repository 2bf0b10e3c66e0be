"""``pvhosting atlas`` with scanned classes and grids, and scan-file messages (issue 9)."""

import numpy as np

from studies.cli import main


def test_margins_names_the_option_of_a_missing_scan_file(tmp_path, capsys):
    missing = tmp_path / "nothere.csv"
    assert main(["margins", "--scan", f"{missing}:3"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.count("--scan") == 1 and "nothere.csv" in err
    assert main(["margins", "--add", "75us:3", "--grid-scan", str(missing)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--grid-scan" in err and "nothere.csv" in err


import pytest

from criteria.boundaries import critical_counts
from impedance.parameters import Grid, Inverter
from impedance.scan import Scan
from impedance.scanfile import write_scan
from studies.atlas import atlas_responses, nyquist_entries
from studies.figures import bode, nyquist

GRID = Grid(L=38e-6, R=0)
BASE, ADDED = Inverter.paper().with_delay(67.5e-6), Inverter.paper().with_delay(75e-6)
F = np.geomspace(2.0, 5e3, 1500)


@pytest.fixture(scope="module")
def scanned():
    """Table III, case I with the added class scanned over 2 Hz .. 5 kHz."""
    added = Scan.from_model(ADDED, F)
    b = critical_counts([(BASE, 8.0)], added, GRID)
    return added, b, nyquist_entries([(BASE, 8.0)], added, GRID, b)


def _legends_clear(fig):
    fig.canvas.draw()
    legends = [lg for ax in fig.axes for lg in [ax.get_legend()] if lg] + list(fig.legends)
    assert legends
    for lg in legends:
        for ax in fig.axes:
            if ax.get_visible():
                assert not lg.get_window_extent().overlaps(ax.get_window_extent())


def test_atlas_responses_scan_inside_its_band_only(scanned):
    added = scanned[0]
    ds, band = atlas_responses({"base0": BASE, "added": added}, GRID)
    assert band == (2.0, 5e3)
    f = ds["frequency"].values
    assert f[0] == 1.0 and f[-1] == 1e4                   # the model range, the band inside
    y = ds["Y_pv"].sel(inverter="added").values
    inside = (f >= 2.0) & (f <= 5e3)
    assert np.isnan(y[~inside]).all() and np.isfinite(y[inside]).all()
    # at the scan's own samples, the model's admittance exactly
    at = np.isin(f, F)
    assert at.sum() == F.size
    model = Scan.from_model(ADDED, f[at]).values
    np.testing.assert_allclose(y[at], model, rtol=1e-12)
    assert np.isfinite(ds["Y_pv"].sel(inverter="base0").values).all()
    assert np.isnan(ds["Td"].sel(inverter="added").values)


def test_bode_atlas_marks_the_scan_band(scanned, tmp_path):
    added, b, _ = scanned
    ds, band = atlas_responses({"base0": BASE, "added": added}, GRID)
    from studies.atlas import boundary_loads
    loads = boundary_loads(ds, "add scan", {"base0": 8.0}, "added", b)
    fig = bode.plot_bode_atlas(ds, loads, band=band, path=tmp_path / "bode.png")
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert len(panels) == 4
    for ax in panels:
        spans = [p for p in ax.patches if type(p).__name__ in ("Rectangle", "Polygon")]
        assert len(spans) == 2                            # 1..2 Hz and 5..10 kHz shaded
        edges = [ln.get_xdata()[0] for ln in ax.get_lines() if ln.get_linestyle() == "--"
                 and ln.get_xdata()[0] == ln.get_xdata()[-1]]
        assert {2.0, 5e3} <= set(np.round(edges, 9))
    texts = [t.get_text() for t in panels[0].get_legend().get_texts()]
    assert "scan band 2..5000 Hz" in texts and "Td = 67.5 µs" in texts
    _legends_clear(fig)
    with pytest.raises(ValueError, match="band"):
        bode.plot_bode_atlas(ds, band=(5e3, 2.0))


@pytest.mark.slow
def test_nyquist_atlas_of_band_limited_verdicts(scanned, tmp_path, monkeypatch):
    _, b, entries = scanned
    assert [label for label, _ in entries] == ["N = 18", "N = 19", "N = 699", "N = 700"]
    # on 1500 raw samples some verdicts next to a boundary are undecided, some decided
    assert {v.stable is None for _, v in entries} == {True, False}
    # drawing recomputes nothing: the scan's interpolation and the criteria are gone
    import criteria
    import criteria.bandlimited

    def boom(*args, **kwargs):
        raise AssertionError("a plot function recomputed a result")
    monkeypatch.setattr(Scan, "at", boom)
    monkeypatch.setattr(criteria.bandlimited, "bandlimited_verdict", boom)
    monkeypatch.setattr(criteria, "is_stable", boom)
    fig = nyquist.plot_nyquist_atlas(entries, title="scan", path=tmp_path / "nyq.png")
    fig.canvas.draw()
    panels = [ax for ax in fig.axes if ax.get_visible() and ax.get_title()]
    assert len(panels) == len(entries)
    for ax, (label, v) in zip(panels, entries):
        title = ax.get_title()
        assert "band-limited, 2..5000 Hz" in title
        word = {True: "stable", False: "unstable", None: "undecided"}[v.stable]
        assert f"{label}: {word} " in title
        if v.stable is None:
            assert "ambiguous" in title
        else:
            assert f"Z = {v.closed_loop_rhp_poles}" in title
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        # the locus over the band only, its ends marked
        # (decimated to within half a pixel: a subset of the data, both ends kept)
        x = np.asarray(lines["ω > 0"].get_xdata(), dtype=float)
        assert np.all(np.isin(x, v.eigenloci[:, 0].real))
        assert x[0] == v.eigenloci[0, 0].real and x[-1] == v.eigenloci[-1, 0].real
        start, end = lines["locus at 2 Hz (band start)"], lines["locus at 5.00 kHz (band end)"]
        assert start.get_xdata()[0] == v.eigenloci[0, 0].real
        assert end.get_ydata()[0] == v.eigenloci[-1, 0].imag
    assert any("Band-limited (scans)" in t.get_text() for t in fig.texts)
    _legends_clear(fig)


@pytest.mark.slow
def test_atlas_cli_with_scans(tmp_path, capsys):
    scan = write_scan(Scan.from_model(ADDED, np.geomspace(1.0, 2e4, 3000)), tmp_path / "add.csv")
    out = tmp_path / "atlas"
    # 3,000 samples leave N = 700 (0.3 from the upper boundary) undecided: exit status 3
    assert main(["atlas", "--base", "67.5us:8", "--add-scan", str(scan), "--output", str(out)]) == 3
    text = capsys.readouterr().out
    assert sorted(p.name for p in out.glob("*.png")) == ["bode_atlas.png", "nyquist_atlas.png"]
    assert "scan band 1..20000 Hz, band-limited verdicts" in text and "no root locus" in text
    # the model path's boundaries (the help's example: 18.07 and 699.74) within 0.05
    counts = [float(x) for x in text.split("boundaries ")[1].split(";")[0].split(", ")]
    np.testing.assert_allclose(counts, [18.07, 699.74], atol=0.05)
    assert "note: undecided for 699" in text


def test_atlas_cli_scan_errors(tmp_path, capsys):
    out = tmp_path / "atlas"
    assert main(["atlas", "--add-scan", str(tmp_path / "none.csv"), "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--add-scan" in err and "none.csv" in err
    assert main(["atlas", "--add", "75us", "--add-scan", "x.csv", "--output", str(out)]) == 2
    assert "one of them" in capsys.readouterr().err
    a = write_scan(Scan.from_model(ADDED, np.geomspace(1.0, 10.0, 50)), tmp_path / "a.csv")
    g = write_scan(Scan.from_model(GRID, np.geomspace(100.0, 1e3, 50)), tmp_path / "g.csv")
    assert main(["atlas", "--add-scan", str(a), "--grid-scan", str(g), "--output", str(out)]) == 2
    assert "do not overlap" in capsys.readouterr().err
    assert not out.exists()
