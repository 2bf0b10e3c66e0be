"""``pvhosting margins`` (issue 9): strict JSON, scans as classes and grid, errors."""

import json

import numpy as np

from impedance import Grid, Inverter, Scan, write_scan
from studies.cli import main


def test_margins_json_from_models(capsys):
    assert main(["margins", "--base", "67.5us:8", "--add", "75us:5", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["band_limited"] is False and doc["frame"] == "siso"
    assert [p["port"] for p in doc["passivity"]] == ["class 0", "class 1", "grid"]
    assert 0 < doc["modulus_margin"] < 1


def test_margins_from_scans_with_nulls(tmp_path, capsys):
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
    if doc["phase_margin_deg"] is None:
        assert any(n.startswith("phase_margin") for n in doc["notes"])


def test_margins_bad_input(tmp_path, capsys):
    assert main(["margins", "--scan", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert "lacks a count" in err and len(err.strip().splitlines()) == 1
    assert main(["margins"]) == 2
    assert "no class given" in capsys.readouterr().err
