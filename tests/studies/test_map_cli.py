"""``pvhosting map`` (issue 10): files, values against critical_counts, bad input."""

import math

import numpy as np
import pytest
import xarray as xr

from criteria import critical_counts
from criteria.population import N_MAX_DEFAULT
from impedance import Grid, Inverter
from studies.cli import main
from studies.cli.inputs import parse_axis, parse_spread


def test_small_map_writes_archive_and_figures(tmp_path, capsys):
    out = tmp_path / "m"
    rc = main(["map", "--axis", "Td=60us:82.5us:4", "--axis", "Ssc=4MVA:20MVA:3",
               "--output", str(out)])
    assert rc == 0, capsys.readouterr().err
    names = {p.name for p in out.iterdir()}
    assert {"map.nc", "hosting_inverters.png", "hosting_mw.png", "bands.png"} <= names
    ds = xr.open_dataset(out / "map.nc")
    # the axis values select as typed (issue 15: linspace gave 7.500000000000001e-05)
    assert ds["Td"].values.tolist() == [60e-6, 67.5e-6, 75e-6, 82.5e-6]
    assert ds["Ssc"].values.tolist() == [4e6, 12e6, 20e6]
    assert ds.sel(Td=75e-6, Ssc=12e6)["hosting_count"].size == 1
    assert ds.attrs["n_max"] == N_MAX_DEFAULT           # the CLI's default is the library's
    inv = Inverter.paper()
    L = 270.0 ** 2 / 20e6 / (2 * math.pi * 50)                # Ssc = U^2 / (w L), by hand
    ref = critical_counts((), inv.with_delay(75e-6), Grid(L=L))
    c = ds["critical_count"].sel(Td=75e-6, Ssc=20e6, method="nearest").values
    np.testing.assert_allclose(c[~np.isnan(c)], ref.counts, atol=1e-6)
    h = int(ds["hosting_count"].sel(Td=75e-6, Ssc=20e6, method="nearest"))
    assert h == math.ceil(ref.counts[0]) - 1
    assert float(ds["hosting_power"].sel(Td=75e-6, Ssc=20e6, method="nearest")) == h * 0.5e6
    assert ds["hosting_power"].attrs["units"] == "W"
    ds.close()
    # again without --overwrite: refused, with it: replaced
    assert main(["map", "--axis", "Td=75us", "--output", str(out)]) == 2
    assert main(["map", "--axis", "Td=75us", "--output", str(out), "--overwrite"]) == 0


def test_monte_carlo_map_draws_probability(tmp_path):
    out = tmp_path / "mc"
    assert main(["map", "--axis", "Td=72us:80us:2", "--samples", "4", "--spread", "kd=10%",
                 "--n-max", "300", "--output", str(out)]) == 0
    assert (out / "probability.png").exists()
    with xr.open_dataset(out / "map.nc") as ds:
        p = ds["probability_unstable"].values
        assert p.shape == (2, 301) and ((0 <= p) & (p <= 1)).all()
        assert ds["draw_kd"].shape == (4, 1)


@pytest.mark.parametrize("argv, words", [
    (["--axis", "Foo=1:2:3"], "unknown axis"),
    (["--axis", "Td=50us:85us:0"], "COUNT"),
    (["--axis", "Td=50us:40us:3"], "STOP"),
    (["--axis", "Td=nanus"], "not a number"),
    (["--axis", "Td=5MVA"], "unit"),
    (["--axis", "Ssc=0VA:1MVA:3"], "positive"),
    (["--axis", "Ssc=-1MVA"], "positive"),
    (["--axis", "Td=75us", "--spread", "kd=10%"], "--samples"),
    (["--axis", "Td=75us", "--samples", "3", "--spread", "kd=150%"], "relative"),
    (["--axis", "Td=75us", "--samples", "3", "--spread", "Td=1ms"], "non-physical"),
    (["--axis", "Td=75us", "--scheduler", "nowhere"], "scheduler"),
    (["--axis", "SCR=1:5:3"], "rating"),
])
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, capsys, argv, words):
    out = tmp_path / "bad"
    assert main(["map", *argv, "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and words in err, err
    assert not out.exists()


def test_unreachable_scheduler_exit_2(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr("criteria.hosting.CONNECT_TIMEOUT", "0.5s")
    out = tmp_path / "far"
    assert main(["map", "--axis", "Td=75us", "--scheduler", "tcp://127.0.0.1:1",
                 "--output", str(out)]) == 2
    assert "cannot be reached" in capsys.readouterr().err and not out.exists()


def test_parsers_by_hand():
    assert parse_axis("Ssc=2MVA:60MVA:3")[1].tolist() == [2e6, 31e6, 60e6]
    assert parse_axis("L=38uH")[1].tolist() == [38e-6]
    assert parse_axis("kd=1.7e-3")[1].tolist() == [1.7e-3]
    assert parse_spread("kd=10%") == ("kd", 0.1)
    assert parse_spread("Td=2us") == ("Td", ("uniform", 2e-6))


@pytest.mark.parametrize("command", ["map", "boundaries", "atlas"])
def test_n_max_help_states_the_library_default(command, capsys):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"(default: {N_MAX_DEFAULT:g}, the search limit" in text


def test_cells_at_the_search_limit_read_at_least(tmp_path, capsys):
    """Issue 14: a cell with no boundary up to n_max hosts at least n_max; the archive
    flags it, the summary and the colour bar say so, never a plain n_max."""
    from studies.figures import maps as mapfigures
    out = tmp_path / "lim"
    assert main(["map", "--axis", "Td=50us:75us:2", "--axis", "Ssc=4MVA:20MVA:2",
                 "--n-max", "300", "--output", str(out)]) == 0
    text = capsys.readouterr().out
    ds = xr.open_dataset(out / "map.nc")
    inv = Inverter.paper()
    want = np.zeros((2, 2), dtype=int)
    for i, td in enumerate([50e-6, 75e-6]):
        for j, ssc in enumerate([4e6, 20e6]):
            L = 270.0 ** 2 / ssc / (2 * math.pi * 50)
            b = critical_counts((), inv.with_delay(td), Grid(L=L), n_max=300)
            want[i, j] = b.stable_at_start and not b.counts      # stable all the way up
    assert want.any() and not want.all()
    assert ds["at_search_limit"].transpose("Td", "Ssc").values.tolist() == want.tolist()
    assert ds["at_search_limit"].attrs["flag_meanings"] == "below_search_limit at_least_search_limit"
    assert np.all(ds["hosting_count"].values[ds["at_search_limit"].values == 1] == 300)
    assert "to at least 300, the search limit" in text
    fig = mapfigures.plot_hosting_heatmap(ds, "Td", "Ssc")
    cbar = fig.axes[1]
    assert cbar.get_ylabel().endswith("top: ≥ 300 inverters (search limit)")
    assert cbar.get_yticklabels()[-1].get_text() == "≥ 300"
    assert "300" not in [t.get_text() for t in cbar.get_yticklabels()]
    fig_mw = mapfigures.plot_hosting_heatmap(ds, "Td", "Ssc", "hosting_power")     # W, in MW
    assert fig_mw.axes[1].get_ylabel().endswith("top: ≥ 150 MW (search limit)")
    ds.close()


def test_count_text_and_band_axis_name_the_search_limit():
    from studies.figures import maps as mapfigures
    from studies.populations import count_text
    assert count_text(19, 2000) == "19"
    assert count_text(2000, 2000) == "at least 2000, the search limit"
    assert count_text(1000, 1000.0) == "at least 1000, the search limit"
    ds = xr.Dataset({"stable_low": (("Td", "band"), [[0.0]]), "stable_high": (("Td", "band"), [[40.0]])},
                    coords={"Td": [75e-6]}, attrs={"n_max": 40.0})
    fig = mapfigures.plot_bands(ds, "Td")
    assert fig.axes[0].get_ylabel() == "added inverters N [-], searched up to 40 (search limit)"


@pytest.mark.slow
def test_two_map_runs_into_one_new_directory(tmp_path):
    """Issue 14: two ``pvhosting map`` processes started together into one new output
    directory: one writes it, the other exits 2 with one line naming the directory (it
    refuses at its commit, or, if the first has finished already, before computing)."""
    import subprocess
    import sys
    out = tmp_path / "m"
    cmd = [sys.executable, "-c", "import sys; from studies.cli import main; "
           "sys.exit(main(sys.argv[1:]))", "map", "--axis", "Td=60us:82.5us:3",
           "--axis", "Ssc=4MVA:20MVA:3", "--output", str(out)]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    res = [(p.wait(120), p.stdout.read(), p.stderr.read()) for p in procs]
    for p in procs:
        p.stdout.close()
        p.stderr.close()
    assert sorted(r[0] for r in res) == [0, 2], res
    err = next(e for rc, _, e in res if rc == 2).strip()
    assert len(err.splitlines()) == 1 and str(out) in err, err
    assert "another pvhosting run" in err or "earlier pvhosting output" in err
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted([".pvhosting-manifest.json", "bands.png", "hosting_inverters.png",
                            "hosting_mw.png", "map.nc"]), names
