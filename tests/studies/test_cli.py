"""The command line end to end, and its handling of bad input."""

import json

import numpy as np
import pytest
import xarray as xr

from impedance import open_archive
from studies.cli import main


def test_boundaries_json(capsys):
    assert main(["boundaries", "--base", "67.5us:8", "--add", "75us", "--grid-L", "38e-6",
                 "--grid-R", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "nyquist" and out["delay"] == "exact"
    lo, hi = out["critical_counts"]
    # Table III: N3 < 18, N3 > 699; 18.068 and 699.744 from the reference circuit
    # (tests/criteria/test_pins.py)
    assert lo == pytest.approx(18.068, abs=0.01) and hi == pytest.approx(699.744, abs=0.01)
    assert out["stable_ranges"] == [[0, 18], [700, 2000]]


def test_sweep_writes_archive(tmp_path, capsys):
    path = tmp_path / "s.nc"
    assert main(["sweep", "--delays", "67.5us,82.5us", "--points", "200", "--output", str(path)]) == 0
    ds = open_archive(path)
    assert list(ds.inverter.values) == ["67.5us", "82.5us"]
    np.testing.assert_allclose(ds.Td.values, [67.5e-6, 82.5e-6])
    raw = xr.open_dataset(path)                        # plain xarray, no pvhosting decoding
    assert "Y_pv_real" in raw and "Y_pv_imag" in raw
    raw.close()
    # refuses to overwrite
    assert main(["sweep", "--points", "200", "--output", str(path)]) == 2
    assert "exists" in capsys.readouterr().err


def test_reproduce_quick_end_to_end(tmp_path):
    out = tmp_path / "res"
    assert main(["reproduce", "--quick", "--output", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "Table III" in report and "eq. 11" in report
    ds = open_archive(out / "archives" / "boundaries.nc")
    assert ds.sizes["problem"] == 24 and ds.sizes["bound"] == 2
    csv_text = (out / "tables.csv").read_text().splitlines()
    assert len(csv_text) == 1 + 48
    # the archive holds what the CSV says
    first = csv_text[9].split(",")                      # Table III, case I, lower
    i = list(ds.variant.values).index("calibrated:nyquist:exact")
    assert float(ds.critical_count.values[4, 0, i]) == pytest.approx(float(first[6]))
    # rerun replaces the earlier output
    assert main(["reproduce", "--quick", "--output", str(out)]) == 0


@pytest.mark.parametrize("argv, message", [
    (["boundaries", "--add", "75"], "unit"),
    (["boundaries", "--add", "75us", "--base", "67.5us"], "count"),
    (["boundaries", "--add", "75us", "--base", "67.5us:x"], "count"),
    (["boundaries", "--add", "75us", "--base", "67.5us:-3"], "non-negative"),
    (["boundaries", "--add", "75us", "--method", "bode"], "method"),
    (["boundaries", "--add", "75us", "--n-max", "0"], "n_max"),
    (["boundaries", "--add", "75us", "--plant", "/nonexistent.toml"], "does not exist"),
    (["boundaries", "--add", "75us", "--grid-L", "-1"], "L must be non-negative"),
    (["sweep", "--delay", "pade9", "--output", "/tmp/never.nc"], "delay must be one of"),
    (["reproduce", "--output", "/proc/forbidden/res"], "output"),
    (["boundaries", "--add", "75us", "--bogus"], "unrecognized"),
    (["frobnicate"], "invalid choice"),
])
def test_bad_input_exit_2_one_line(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(argv))
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err


def test_bad_plant_file(tmp_path, capsys):
    bad = tmp_path / "plant.toml"
    bad.write_text("[inverter]\nL1 = -1\n")
    assert main(["boundaries", "--add", "75us", "--plant", str(bad)]) == 2
    assert "lacks" in capsys.readouterr().err


def test_reproduce_refuses_foreign_directory(tmp_path, capsys):
    (tmp_path / "mine.txt").write_text("precious")
    assert main(["reproduce", "--quick", "--output", str(tmp_path)]) == 2
    assert (tmp_path / "mine.txt").read_text() == "precious"


def test_simulate_end_to_end(tmp_path, capsys):
    out = tmp_path / "sim.nc"
    png = tmp_path / "sim.png"
    assert main(["simulate", "--population", "75us:60", "--grid-L", "38e-6", "--grid-R", "0",
                 "--duration", "0.5", "--output", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("unstable")
    ds = open_archive(out)
    assert ds["time"].attrs["units"] == "s" and ds["i_s"].attrs["units"] == "A"
    assert np.all(np.isfinite(ds["i_s"].values))
    assert abs(ds.attrs["growth_rate_estimate"] - ds.attrs["growth_rate_predicted"]) \
        < 0.05 * abs(ds.attrs["growth_rate_predicted"])
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--population", "", "--output", "/tmp/x.nc"], "empty"),
    (["simulate", "--population", "75us:10", "--duration", "-1", "--output", "/tmp/never1.nc"],
     "duration"),
    (["simulate", "--population", "75us:10", "--duration", "1e6", "--output", "/tmp/never2.nc"],
     "steps"),
    (["simulate", "--population", "10us:10", "--output", "/tmp/never3.nc"], "Td"),
    (["simulate", "--population", "75us:10", "--fs", "0", "--output", "/tmp/never4.nc"], "--fs"),
])
def test_simulate_bad_input(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_atlas_end_to_end(tmp_path, capsys):
    out = tmp_path / "atlas"
    assert main(["atlas", "--base", "67.5us:8", "--add", "75us", "--grid-L", "38e-6",
                 "--grid-R", "0", "--output", str(out)]) == 0
    for name in ("bode_atlas.png", "nyquist_atlas.png", "root_locus.png"):
        assert (out / name).stat().st_size > 10_000
    assert "18.0" in capsys.readouterr().out


def test_every_subcommand_has_help_with_example(capsys):
    for cmd in ("sweep", "boundaries", "reproduce", "atlas", "simulate"):
        with pytest.raises(SystemExit) as exc:
            main([cmd, "--help"])
        assert exc.value.code == 0
        assert "example" in capsys.readouterr().out
