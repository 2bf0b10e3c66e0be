"""``pvhosting margins`` (issue 9): strict JSON, scans as classes and grid, errors."""

import json

import numpy as np
import pytest

from impedance import Grid, Inverter, Scan, norton, write_scan
from studies.cli import main


def _return_ratio(population, f, L=38e-6):
    """Z_g sum_k n_k Y_k(j 2 pi f) of the siso model, from impedance.norton by hand."""
    s = 2j * np.pi * np.asarray(f)
    return s * L * sum(n * norton(inv, s).Y_pv for inv, n in population)


def test_margins_json_from_models(capsys):
    assert main(["margins", "--base", "67.5us:8", "--add", "75us:5", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["band_limited"] is False and doc["frame"] == "siso"
    assert [p["port"] for p in doc["passivity"]] == ["class 0", "class 1", "grid"]
    # modulus margin min_f |1 + L(j w)| by hand on a dense grid: 0.017721 at 282.6 Hz
    inv = Inverter.paper()
    f = np.geomspace(0.01, 1e5, 400_000)
    hand = np.abs(1 + _return_ratio([(inv.with_delay(67.5e-6), 8),
                                     (inv.with_delay(75e-6), 5)], f))
    assert doc["modulus_margin"] == pytest.approx(hand.min(), rel=1e-4)
    assert doc["modulus_frequency_Hz"] == pytest.approx(f[hand.argmin()], rel=1e-3)


def test_margins_from_scans_strict_json(tmp_path, capsys):
    f = np.geomspace(1, 2e4, 500)
    inv = Inverter.paper().with_delay(75e-6)
    cls = write_scan(Scan.from_model(inv, f, frame="dq"), tmp_path / "inv.csv")
    grid = write_scan(Scan.from_model(Grid(L=38e-6), f, frame="dq"), tmp_path / "grid.nc")
    assert main(["margins", "--scan", f"{cls}:3", "--grid-scan", str(grid), "--json"]) == 0
    out = capsys.readouterr().out
    doc = json.loads(out)                      # strict: no NaN tokens
    assert "NaN" not in out
    assert doc["band_limited"] is True and doc["frame"] == "dq"
    assert doc["band_Hz"] == [1.0, 2e4]
    # a balanced inverter and grid in dq: sigma_min(I + L) is the smaller of |1 + L| at
    # f + 50 Hz and |f - 50 Hz| (positive and negative sequence), by hand on the scan's points
    siso = [np.abs(1 + _return_ratio([(inv, 3)], g)).min() for g in (f + 50.0, np.abs(f - 50.0))]
    assert doc["modulus_margin"] == pytest.approx(min(siso), rel=1e-9)
    assert doc["phase_margin_deg"] is not None


def test_margins_bad_input(tmp_path, capsys):
    assert main(["margins", "--scan", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert "lacks a count" in err and len(err.strip().splitlines()) == 1
    assert main(["margins"]) == 2
    assert "no class given" in capsys.readouterr().err
