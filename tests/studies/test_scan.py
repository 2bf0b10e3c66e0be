"""A scan of the digital loop on the time-domain circuit simulator, and the CLI that
takes scans (issue 9)."""

import json
import re

import numpy as np
import pytest

from criteria import critical_counts
from impedance import Grid, Inverter, norton, read_scan
from impedance.sampled import sampled_admittance
from studies.cli import main
from studies.scan import time_domain_scan

GRID = Grid(L=38e-6, R=0)
TS = 50e-6                                   # the paper's f_s = 20 kHz


@pytest.fixture(scope="module")
def inv75():
    return Inverter.paper().with_delay(75e-6)


def test_time_domain_scan_agrees_with_sampled_admittance_per_band(inv75):
    """Against the harmonic-balance formula of impedance.sampled.sampled_admittance (a different
    derivation: Van Loan integral and the steady state of the one-period map solved
    directly): 1e-8 relative in every band up to f_s/2 = 10 kHz. Against the
    continuous model (eqs. 7-9, ZOH and sampler replaced by exp(-s Td)) the scan
    differs by the sampling itself: < 0.2 % below 100 Hz, < 1.5 % below 500 Hz,
    < 5 % below 2 kHz, up to 37 % above (13 % measured at 3.2 kHz; the bound
    impedance.sampled.sampled_admittance documents)."""
    f = np.geomspace(5, 9900, 36)
    s = time_domain_scan(inv75, f, TS)
    ref = sampled_admittance(inv75, f, TS)
    cont = norton(inv75, 2j * np.pi * f).Y_pv
    for lo, hi in ((0, 100), (100, 1000), (1000, 5000), (5000, 1e4)):
        band = (f >= lo) & (f < hi)
        assert np.max(np.abs(s.values[band] - ref[band]) / np.abs(ref[band])) < 1e-8, (lo, hi)
    dev = np.abs(s.values - cont) / np.abs(cont)
    assert np.max(dev[f < 100]) < 2e-3
    assert np.max(dev[f < 500]) < 1.5e-2
    assert np.max(dev[f < 2000]) < 5e-2
    assert np.max(dev) < 0.37


@pytest.mark.slow
def test_counts_from_the_time_domain_scan_agree_with_method_sampled(inv75):
    """Table II, 75 us: the scan's counts differ from method='sampled' by less than half
    an inverter (measured 0.04 and 0.27): the sampled closed loop also couples the
    sidebands w + k 2 pi/Ts through the grid, which a scan at the perturbation frequency
    does not see."""
    s = time_domain_scan(inv75, np.geomspace(1, 9990, 1500), TS)
    b = critical_counts([], s, GRID)
    ref = critical_counts([], inv75, GRID, method="sampled", Ts=TS)
    assert len(b.counts) == len(ref.counts) == 2
    assert b.stable_at_start and ref.stable_at_start
    assert np.max(np.abs(np.subtract(b.counts, ref.counts))) < 0.5


def test_time_domain_scan_refuses_frequencies_above_half_the_sampling_rate(inv75):
    with pytest.raises(ValueError, match="f_s/2"):
        time_domain_scan(inv75, [100.0, 12e3], TS)


@pytest.mark.slow
def test_cli_scan_then_boundaries_from_the_file(tmp_path, capsys):
    out = tmp_path / "scan.csv"
    assert main(["scan", "--add", "75us", "--points", "400", "--output", str(out)]) == 0
    s = read_scan(out)
    assert s.kind == "admittance" and s.band == pytest.approx((1.0, 9990.0))
    assert s.open_loop_rhp_poles == 0            # the simulated loop settled: no growing mode
    err = capsys.readouterr().err                # issue 14: progress during the simulation
    lines = [ln for ln in err.splitlines() if "frequencies" in ln]
    assert len(lines) == 10 and "40 of 400 frequencies (10 %)" in lines[0]
    assert "400 of 400 frequencies (100 %)" in lines[-1]
    model = tmp_path / "model.csv"
    assert main(["scan", "--add", "75us", "--source", "model", "--f-max", "2e4", "--points",
                 "20000", "--output", str(model)]) == 0
    capsys.readouterr()
    assert main(["boundaries", "--add-scan", str(model), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # Table II 75 us (data/paper_tables.csv: N < 20, N > 708)
    assert doc["stable_ranges"] == [[0, 19], [709, 2000]]
    assert doc["band_Hz"] == [1.0, 20000.0]
    assert any("P = 0 open-loop RHP poles, as given" in a for a in doc["assumptions"])
    assert main(["boundaries", "--base-scan", f"{model}:8", "--add", "75us",
                 "--grid-scan", str(tmp_path / "g.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--grid-scan" in err


@pytest.mark.parametrize("argv, words", [
    (["boundaries"], "--add DELAY or --add-scan FILE"),
    (["boundaries", "--add", "75us", "--add-scan", "x.csv"], "one of them"),
    (["boundaries", "--add-scan", "missing.csv"], "--add-scan missing.csv"),
    (["boundaries", "--add", "75us", "--base-scan", "nocount.csv"], "lacks a count"),
    (["boundaries", "--add", "75us", "--margin", "-1"], "--margin"),
    (["scan", "--add", "75us", "--f-max", "2e4", "--output", "x.csv"], "f_s/2"),
    (["scan", "--add", "75us", "--output", "x.txt"], ".csv or .nc"),
])
def test_cli_bad_scan_input_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys, argv, words):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err


def test_cli_boundaries_margin(capsys):
    assert main(["boundaries", "--add", "75us", "--margin", "0.1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # by hand: min_f |1 + N Z_g Y_pv| is 0.120 at N = 3 and 0.079 at N = 4 (dense grid)
    f = np.geomspace(1, 2e4, 200_000)
    s = 2j * np.pi * f
    loop = s * GRID.L * norton(Inverter.paper().with_delay(75e-6), s).Y_pv
    margin = [np.abs(1 + n * loop).min() for n in range(10)]
    last = max(n for n in range(10) if margin[n] >= 0.1)
    assert last == 3 and margin[last + 1] < 0.1
    assert doc["stable_ranges"] == [[0, last]]


# -- a class unstable alone (issue 14) --------------------------------------------
ALONE_90US_HZ = 3.30e3     # eq. 11 is crossed near 86 us by a pair near 3.3 kHz (test_unstable_alone)


@pytest.mark.parametrize("frame, suffix, P", [("siso", ".csv", 2), ("dq", ".nc", 4)])
def test_cli_model_scan_of_a_class_unstable_alone_records_its_poles(tmp_path, capsys, frame,
                                                                    suffix, P):
    """90 us is past eq. 11's 85.9 us: Y_pv has one RHP pair (twice that in dq); the file
    must say so, never 'unknown' (which criteria read as P = 0)."""
    out = tmp_path / f"c{suffix}"
    assert main(["scan", "--add", "90us", "--source", "model", "--frame", frame,
                 "--points", "200", "--output", str(out)]) == 0
    err = capsys.readouterr().err
    assert "90 us class is unstable alone" in err and f"open_loop_rhp_poles = {P}" in err
    freq = float(re.search(r"mode near ([0-9.]+) Hz", err).group(1))
    assert freq == pytest.approx(ALONE_90US_HZ, rel=0.02)
    assert read_scan(out).open_loop_rhp_poles == P


def test_cli_simulation_scan_of_a_class_unstable_alone_says_so(tmp_path, capsys):
    out = tmp_path / "c.csv"
    assert main(["scan", "--add", "90us", "--points", "200", "--output", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "90 us inverter is unstable alone" in err
    assert "finite" not in err and "overflow" not in err
    freq = float(re.search(r"fastest near ([0-9.]+) Hz", err).group(1))
    assert freq == pytest.approx(ALONE_90US_HZ, rel=0.02)
    assert not out.exists()


def test_cli_notes_a_grid_scan_that_looks_like_an_inverter(tmp_path, capsys):
    """issue 14: an inverter's admittance given as --grid-scan is read (an active grid
    is legitimate) with one note naming its non-passive band; an R-L grid gets none."""
    inv = tmp_path / "inv.csv"
    assert main(["scan", "--add", "75us", "--source", "model", "--points", "300",
                 "--output", str(inv)]) == 0
    grid = tmp_path / "grid.csv"
    from impedance import Scan, write_scan
    write_scan(Scan.from_model(GRID, np.geomspace(1, 2e4, 3000)), grid)     # dense: decides
    capsys.readouterr()
    assert main(["boundaries", "--add", "75us", "--grid-scan", str(inv)]) == 0
    notes = [ln for ln in capsys.readouterr().err.splitlines() if "note:" in ln]
    assert len(notes) == 1
    assert "is an admittance" in notes[0] and "is not passive at" in notes[0]
    lo, hi = map(float, re.search(r"not passive at ([0-9.e+]+)\.\.([0-9.e+]+) Hz", notes[0]).groups())
    assert lo < 100 < hi                 # Re Y_pv < 0 between about 64 and 235 Hz (test_scan.py)
    assert main(["boundaries", "--add", "75us", "--grid-scan", str(grid)]) == 0
    assert "note:" not in capsys.readouterr().err
