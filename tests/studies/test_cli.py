"""The command line end to end, and its handling of bad input."""

import json
import math
import re
import resource
import shlex
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import studies.atlas
import studies.cli
import studies.cli.parser
from impedance import Grid, load_plant, open_archive
from studies.cli import main
from studies.cli.inputs import parse_feeders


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


@pytest.mark.slow
def test_reproduce_quick_end_to_end(tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["reproduce", "--quick", "--output", str(out)]) == 0
    # its progress names the sections it computes, and no grid-forming one
    err = capsys.readouterr().err
    assert "weak grid" in err and "grid-forming" not in err
    report = (out / "report.md").read_text()
    assert "Table III" in report and "eq. 11" in report
    # issue 16: the quick reproduction leaves the grid-forming section out, and says so
    assert "Not part of this (quick) reproduction" in report and "`pvhosting gfm`" in report
    # issue 15: the report's headings and text speak of the physics, not of the process
    assert not re.search(r"\bissues? #?\d+\b|\bas before\b", report, re.IGNORECASE)
    ds = open_archive(out / "archives" / "boundaries.nc")
    assert ds.sizes["problem"] == 24 and ds.sizes["boundary"] == 2
    csv_text = (out / "tables.csv").read_text().splitlines()
    assert len(csv_text) == 1 + 48
    # the archive holds what the CSV says
    first = csv_text[9].split(",")                      # Table III, case I, lower
    i = list(ds.variant.values).index("calibrated:nyquist:exact")
    assert float(ds.critical_count.values[4, 0, i]) == pytest.approx(float(first[6]))
    # a rerun refuses without --overwrite, and replaces the earlier output with it
    assert main(["reproduce", "--quick", "--output", str(out)]) == 2
    assert main(["reproduce", "--quick", "--output", str(out), "--overwrite"]) == 0
    names = sorted(p.relative_to(out).as_posix() for p in out.rglob("*"))
    assert names == [".pvhosting-manifest.json", "archives", "archives/boundaries.nc",
                     "archives/sweeps.nc", "report.md", "tables.csv"]


@pytest.mark.parametrize("argv, message", [
    (["boundaries", "--add", "75"], "unit"),
    (["boundaries", "--add", "75us", "--base", "67.5us"], "count"),
    (["boundaries", "--add", "75us", "--base", "67.5us:x"], "count"),
    (["boundaries", "--add", "75us", "--base", "67.5us:-3"], "non-negative"),
    (["boundaries", "--add", "75us", "--method", "bode"], "method"),
    (["boundaries", "--add", "75us", "--n-max", "0"], "--n-max must be in (0, 100000]"),
    (["boundaries", "--add", "75us", "--plant", "/nonexistent.toml"], "does not exist"),
    (["boundaries", "--add", "75us", "--grid-L", "-1"], "--grid-l must be in [0, 1] H"),
    (["sweep", "--delay", "pade9", "--output", "/tmp/never.nc"],
     "argument --delay: invalid choice: 'pade9'"),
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
    assert text.startswith("unstable\n")
    assert "the deviation of i_s grows at" in text and "predicts it grows at" in text
    assert "decays" not in text and not re.search(r"\bnan\b", text)
    ds = open_archive(out)
    assert ds["elapsed_time"].attrs["units"] == "s" and ds["i_s"].attrs["units"] == "A"
    assert np.all(np.isfinite(ds["i_s"].values))
    assert abs(ds.attrs["growth_rate_estimate"] - ds.attrs["growth_rate_predicted"]) \
        < 0.05 * abs(ds.attrs["growth_rate_predicted"])
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--population", "", "--output", "/tmp/x.nc"], "empty"),
    (["simulate", "--population", "75us:10", "--duration", "-1", "--output", "/tmp/never1.nc"],
     "duration"),
    (["simulate", "--population", "75us:10", "--duration", "1e6", "--output", "/tmp/never2.nc"],
     "--duration must be in (0, 10] s"),
    (["simulate", "--population", "75us:10", "--duration", "0", "--output", "/tmp/never2.nc"],
     "--duration must be in (0, 10] s"),
    (["simulate", "--population", "75us:10", "--disturbance", "0", "--output", "/tmp/never5.nc"],
     "--disturbance must be in (0, 10000] A, got 0.0"),
    (["simulate", "--population", "75us:10", "--disturbance", "-1", "--output", "/tmp/never5.nc"],
     "--disturbance must be in"),
    (["simulate", "--population", "10us:10", "--output", "/tmp/never3.nc"], "Td"),
    (["simulate", "--population", "75us:10", "--fs", "0", "--output", "/tmp/never4.nc"], "--fs"),
])
def test_simulate_bad_input(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


@pytest.mark.slow
def test_atlas_end_to_end(tmp_path, capsys):
    out = tmp_path / "atlas"
    assert main(["atlas", "--base", "67.5us:8", "--add", "75us", "--output", str(out)]) == 0
    for name in ("bode_atlas.png", "nyquist_atlas.png", "root_locus.png"):
        assert (out / name).stat().st_size > 10_000
    assert "18.07, 699.74" in capsys.readouterr().out      # the help's example; paper 18, 699


def test_every_subcommand_has_help_with_example(capsys):
    for cmd in ("sweep", "boundaries", "reproduce", "atlas", "simulate", "plant"):
        with pytest.raises(SystemExit) as exc:
            main([cmd, "--help"])
        assert exc.value.code == 0
        assert "example" in capsys.readouterr().out


# ---------------------------------------------------------------- hardening (issue 8)

ROOT = Path(__file__).resolve().parents[2]


def _strict(text):
    """json.loads that refuses NaN and Infinity."""
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


def _help(cmd):
    with pytest.raises(SystemExit):
        main([cmd, "--help"] if cmd else ["--help"])


@pytest.mark.parametrize("cmd", [None, "sweep", "boundaries", "reproduce", "atlas", "simulate",
                                 "plant"])
def test_help_names_no_repository_path(cmd, capsys):
    _help(cmd)
    out = capsys.readouterr().out
    assert "data/" not in out and "paper.toml" not in out and "--grid-R 0" not in out \
        and "--grid-r 0" not in out


def _examples(epilog):
    """(argv, description) of each 'pvhosting boundaries ...' example of the epilog."""
    lines = epilog.splitlines()
    return [(shlex.split(ln.strip())[1:], lines[i + 1].strip())
            for i, ln in enumerate(lines) if ln.strip().startswith("pvhosting boundaries")]


@pytest.mark.parametrize("argv, says", _examples(studies.cli.parser.EPILOG_BOUNDARIES))
def test_boundaries_help_examples_produce_what_they_say(argv, says, capsys):
    assert main(argv) == 0
    out = capsys.readouterr().out
    counts = _strict(out)["critical_counts"] if "--json" in argv else \
        [float(x) for x in re.findall(r"([0-9.]+) @", out)]
    stated = [float(x) for x in re.findall(r"\b\d+\.\d\d\b", says.split("[")[0])]
    assert [round(c, 2) for c in counts] == stated or not stated
    paper = [float(x) for x in re.findall(r"> (\d+)|< (\d+)", says) for x in x if x]
    if paper:                                # the paper's tables, within one inverter
        assert len(counts) == 2 and all(abs(c - p) < 1.0 for c, p in zip(counts, paper))


def test_named_grids_on_the_command_line(capsys):
    main(["boundaries", "--add", "75us", "--json"])
    default = _strict(capsys.readouterr().out)
    main(["boundaries", "--add", "75us", "--grid", "calibrated", "--grid-L", "38e-6",
          "--grid-R", "0", "--json"])
    assert _strict(capsys.readouterr().out) == default
    assert default["grid"] == {"L_H": 38e-6, "R_Ohm": 0.0}
    main(["boundaries", "--add", "75us", "--grid", "table_v", "--json"])
    table_v = _strict(capsys.readouterr().out)
    assert table_v["grid"]["L_H"] == pytest.approx(load_plant()["network_grid"].L, rel=1e-12)
    assert main(["boundaries", "--add", "75us", "--grid", "weak"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("known: table_v, calibrated") and len(err.splitlines()) == 1


@pytest.mark.parametrize("method", ["nyquist", "poles", "sampled"])
def test_class_unstable_alone_is_never_reported_stable(method, capsys):
    """90 us is past the eq. 11 limit (85.9 us). One such inverter behind the calibrated grid
    sees L2 + 38 uH and is stable (the independent circuit model in tests/criteria agrees);
    from two on, the differential modes between them see a stiff bus and are unstable."""
    assert main(["boundaries", "--add", "90us", "--method", method]) == 0
    out = capsys.readouterr().out
    assert "stable for N >= 1" not in out and not re.search(r"\bnan\b", out.lower())
    assert "N <= 1; unstable at every N >= 2: the added class (90 us) is unstable alone" in out
    assert re.search(r"mode at 3[23]\d\d Hz", out)
    assert main(["boundaries", "--add", "90us", "--method", method, "--json"]) == 0
    doc = _strict(capsys.readouterr().out)
    assert [a["role"] for a in doc["unstable_alone"]] == ["added"]
    assert doc["unstable_alone"][0]["Td_s"] == pytest.approx(90e-6)
    assert doc["stable_ranges"] == [[0, 1]] and doc["unstable_above"] == 1
    assert doc["notes"]


def test_json_is_strict(capsys):
    assert main(["boundaries", "--base", "67.5us:8", "--add", "90us", "--json"]) == 0
    text = capsys.readouterr().out
    assert "NaN" not in text and "Infinity" not in text
    doc = _strict(text)
    assert None not in doc["crossing_frequencies_Hz"] or doc["notes"]


ABSURD = [
    (["boundaries", "--add", "1e9us"], "delay '1e9us' must be in [0, 0.01] s"),
    (["boundaries", "--add", "5s"], "delay '5s' must be in [0, 0.01] s"),
    (["boundaries", "--add", "75us", "--base", "67.5us:1e300"], "must be in [0, 1e+06] inverters"),
    (["boundaries", "--add", "75us", "--base", "75us:2.5"], "must be a whole number"),
    (["boundaries", "--add", "75us", "--n-max", "1e300"], "--n-max must be in (0, 100000]"),
    (["boundaries", "--add", "75us", "--n-max", "nan"], "--n-max must be in"),
    (["boundaries", "--add", "75us", "--grid-l", "1e300"], "--grid-l must be in [0, 1] H"),
    (["boundaries", "--add", "75us", "--grid-R", "inf"], "--grid-r must be in [0, 1000] Ohm"),
    (["boundaries", "--add", "75us", "--feeder", "75us=1e300H"], "must be in [0, 1] H"),
    (["boundaries", "--add", "75us", "--feeder", "75us=5"],          # bare: 5 H (issue 15)
     "inductance must be in [0, 1] H, got 5.0 (a number without a unit is in H: for 5 uH"),
    (["sweep", "--points", "10000000000", "--output", "/tmp/never.nc"],
     "--points must be in [2, 1e+06]"),
    (["sweep", "--f-max", "1e12", "--output", "/tmp/never.nc"], "--f-max must be in [0.001, 1e+06]"),
    (["sweep", "--f-min", "100", "--f-max", "10", "--output", "/tmp/never.nc"], "must be below"),
    (["simulate", "--population", "75us:1e300", "--output", "/tmp/never.nc"], "1e+06"),
    (["simulate", "--population", "75us:10", "--fs", "1e12", "--output", "/tmp/never.nc"],
     "--fs must be in (0, 1e+06] Hz"),
    (["atlas", "--add", "75us", "--n-max", "1e300", "--output", "/tmp/never"], "--n-max"),
]


@pytest.mark.parametrize("argv, message", ABSURD)
def test_absurd_values_rejected_fast_in_bounded_memory(argv, message, capsys):
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss     # [KiB] on Linux
    start = time.perf_counter()
    assert main(argv) == 2
    assert time.perf_counter() - start < 2.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 500_000
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_plant_file_with_f_s_absurd(tmp_path, capsys):
    text = (ROOT / "data" / "paper.toml").read_text().replace("f_s = 20e3 ", "f_s = 1e12 ")
    (tmp_path / "p.toml").write_text(text)
    start = time.perf_counter()
    assert main(["boundaries", "--add", "75us", "--method", "sampled",
                 "--plant", str(tmp_path / "p.toml")]) == 2
    assert time.perf_counter() - start < 2.0
    assert "f_s must be in (0, 1e+06] Hz" in capsys.readouterr().err


def test_plant_command_summary_and_template(tmp_path, capsys):
    assert main(["plant"]) == 0
    out = capsys.readouterr().out
    assert "L1 = 90 uH" in out and "f_s = 20 kHz" in out
    assert re.search(r"calibrated +L = 38 uH, R = 0 uOhm +\(default\)", out)
    # Table V by hand: X = 0.105 * (10 kV)^2 / 6.3 MVA + 20 km * 0.34 Ohm/km * (10/110)^2
    # = 1.7229 Ohm at 10 kV, times (270 V / 10 kV)^2, over 2 pi 50 Hz: L = 3.998 uH
    assert re.search(r"table_v +L = 3.998 uH", out)
    path = tmp_path / "mine.toml"
    assert main(["plant", "--write", str(path)]) == 0
    assert path.read_text() == (ROOT / "data" / "paper.toml").read_text()
    assert main(["plant", "--write", str(path)]) == 2
    assert "exists; pass --overwrite" in capsys.readouterr().err
    assert main(["plant", "--write", str(path), "--overwrite"]) == 0
    assert main(["plant", "--plant", str(path)]) == 0
    assert main(["plant", "--write", str(tmp_path / "no" / "x.toml")]) == 2


def test_outputs_checked_before_computing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "project.py").write_text("mine")
    cases = [["reproduce", "--output", "."], ["reproduce", "--output", ".", "--overwrite"],
             ["atlas", "--add", "75us", "--output", "."],
             ["sweep", "--output", "missing/s.nc"],
             ["simulate", "--population", "75us:60", "--output", "s.nc", "--plot",
              "missing/s.png"],
             ["simulate", "--population", "75us:60", "--output", "missing/s.nc"],
             ["simulate", "--population", "75us:60", "--output", "s.nc", "--plot", "s.jpgx"]]
    for argv in cases:
        start = time.perf_counter()
        assert main(argv) == 2, argv
        assert time.perf_counter() - start < 1.0, argv
        err = capsys.readouterr().err
        assert ".tmp" not in err and "staging" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["project.py"]


def test_ctrl_c_exit_130_and_nothing_written(tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(studies.atlas, "sweep", interrupted)
    assert main(["atlas", "--add", "75us", "--output", str(tmp_path / "atlas")]) == 130
    monkeypatch.setattr("impedance.sweep", interrupted)
    assert main(["sweep", "--points", "100", "--output", str(tmp_path / "s.nc")]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_simulate_uses_the_plants_rated_voltage(tmp_path, capsys):
    """u_pv_rms = 312 V in the user's plant: the grid voltage peak is
    sqrt(2) * 312 = 441.2 V, not the paper's 220.6 V."""
    text = (ROOT / "data" / "paper.toml").read_text().replace("u_pv_rms = 156.0", "u_pv_rms = 312.0")
    plant = tmp_path / "p.toml"
    plant.write_text(text)
    out = tmp_path / "sim.nc"
    assert main(["simulate", "--population", "75us:10", "--duration", "0.04", "--plant",
                 str(plant), "--output", str(out)]) == 0
    ds = open_archive(out)
    assert float(np.max(np.abs(ds["u_g"].values))) == pytest.approx(math.sqrt(2) * 312.0, rel=1e-3)
    assert "decays at" in capsys.readouterr().out            # 10 < 19.91: stable


def test_feeder_specs():
    assert parse_feeders(["75us=5uH,1mOhm", "82.5us=2e-6H"]) == {
        75e-6: Grid(L=5e-6, R=1e-3), 82.5e-6: Grid(L=2e-6, R=0.0)}
    # bare numbers are in SI units (issue 15): 75e-6=5e-6,1 is 75 us, 5 uH, 1 Ohm
    assert parse_feeders(["75e-6=5e-6,1"]) == {75e-6: Grid(L=5e-6, R=1.0)}
    for bad, message in (("75us", "not understood"), ("75us=5uH,1uF", "unit of a capacitance"),
                         ("7x=5uH", "delay '7x'"), ("75us=5uOhm", "unit of a resistance")):
        with pytest.raises(ValueError, match=message):
            parse_feeders([bad])
    with pytest.raises(ValueError, match="given twice"):
        parse_feeders(["75us=1uH", "75us=2uH"])


def test_feeder_of_zero_changes_nothing_and_unknown_class_is_refused(capsys):
    main(["boundaries", "--base", "67.5us:8", "--add", "75us", "--json"])
    plain = _strict(capsys.readouterr().out)
    main(["boundaries", "--base", "67.5us:8", "--add", "75us", "--feeder", "75us=0uH", "--json"])
    zero = _strict(capsys.readouterr().out)
    assert zero["critical_counts"] == pytest.approx(plain["critical_counts"], abs=1e-6)
    assert main(["boundaries", "--add", "75us", "--feeder", "80us=5uH"]) == 2
    assert "names no class" in capsys.readouterr().err


def test_boundaries_with_a_feeder_by_poles_equal_nyquist(capsys):
    """Issue 14: --method poles represents a shared feeder (5 uH in front of the 75 us
    class moves Table III's lower boundary from 18.07 to 16.26); sampled refuses it."""
    args = ["boundaries", "--base", "67.5us:8", "--add", "75us", "--feeder", "75us=5uH",
            "--delay", "pade2", "--n-max", "100", "--json"]
    assert main(args + ["--method", "poles"]) == 0
    poles = _strict(capsys.readouterr().out)
    assert main(args + ["--method", "nyquist"]) == 0
    ny = _strict(capsys.readouterr().out)
    assert poles["method"] == "poles" and len(poles["critical_counts"]) == 1
    assert poles["critical_counts"] == pytest.approx(ny["critical_counts"], abs=0.01)
    assert 16 < poles["critical_counts"][0] < 17.5 and poles["stable_ranges"] == [[0, 16]]
    assert main(["boundaries", "--base", "67.5us:8", "--add", "75us", "--feeder",
                 "75us=5uH,1mOhm", "--method", "poles", "--delay", "pade2"]) == 0
    assert "stable for all N <= 2000" in capsys.readouterr().out
    assert main(["boundaries", "--add", "75us", "--feeder", "75us=5uH", "--method",
                 "sampled"]) == 2
    err = capsys.readouterr().err
    assert "sampled" in err and "cannot represent class feeders" in err and len(err.splitlines()) == 1


def test_ci_runs_the_readme_commands():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    install = next(ln.strip() for ln in readme.splitlines() if "pip install" in ln and "[test]" in ln)
    assert install in ci
    assert "python -m pytest" in readme and "python -m pytest" in ci


def test_wheel_carries_the_license():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert meta["license"] == "BSD-3-Clause" and meta["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert "pvhosting developers" in text and "2026" in text and "Redistribution" in text


def test_choices_are_the_librarys_methods_and_delay_models():
    """Issue 15: --method and --delay list the library's tables (kept in the parser so
    that --help imports nothing heavy)."""
    import criteria
    from impedance.delay import DELAY_MODELS
    from studies.cli import parser
    assert parser.METHODS == tuple(criteria.METHODS)
    assert parser.DELAY_MODELS == tuple(DELAY_MODELS)
    choices = {a.dest: a.choices for a in _subcommand("boundaries")._actions if a.choices}
    assert tuple(choices["method"]) == parser.METHODS
    assert tuple(choices["delay"]) == parser.DELAY_MODELS
    assert tuple(next(a.choices for a in _subcommand("sweep")._actions
                      if a.dest == "delay")) == parser.DELAY_MODELS


def test_option_names_are_lower_case_with_the_mixed_case_ones_as_aliases():
    """Issue 15: --grid-l, --grid-r, --lt; --grid-L, --grid-R, --LT still work."""
    parser = studies.cli.build_parser()
    for name, sub in next(a for a in parser._actions if a.dest == "command").choices.items():
        for action in sub._actions:
            upper = [o for o in action.option_strings if o != o.lower()]
            assert not upper or action.option_strings[0] == action.option_strings[0].lower() \
                and {o.lower() for o in upper} <= set(action.option_strings), (name, action)
    pairs = [("--grid-l", "--grid-L", "38uH", "grid_L"), ("--grid-r", "--grid-R", "1mOhm", "grid_R"),
             ("--lt", "--LT", "5uH", "LT")]
    for cmd in ("boundaries", "sweep", "atlas", "simulate", "map", "margins", "scan", "weakgrid"):
        for lower, mixed, value, dest in pairs:
            base = {"boundaries": [], "sweep": [], "atlas": [], "simulate": ["--population", "x"],
                    "map": ["--axis", "Td=75us", "--output", "x"], "margins": [],
                    "scan": ["--add", "75us", "--output", "x.csv"], "weakgrid": []}[cmd]
            a = parser.parse_args([cmd, *base, lower, value])
            b = parser.parse_args([cmd, *base, mixed, value])
            assert getattr(a, dest) == getattr(b, dest) == value


def _subcommand(name):
    parser = studies.cli.build_parser()
    return next(a for a in parser._actions if a.dest == "command").choices[name]


def test_only_the_toolkits_own_errors_become_one_line(monkeypatch, capsys):
    """Bad input (PVHostingError) is one line and status 2; any other ValueError
    is a bug and keeps its traceback."""
    import studies.cli as cli
    from impedance.errors import ParameterTypeError, PVHostingError

    assert issubclass(PVHostingError, ValueError)
    assert issubclass(ParameterTypeError, TypeError) and issubclass(ParameterTypeError, PVHostingError)

    def bad_input(args):
        raise PVHostingError("Td must be >= 0 [s], got -1")

    def bug(args):
        raise ValueError("operands could not be broadcast together")

    parser = cli.build_parser
    monkeypatch.setattr(cli, "build_parser", lambda: _with_func(parser(), bad_input))
    assert cli.main(["plant"]) == 2
    assert "Td must be >= 0" in capsys.readouterr().err
    monkeypatch.setattr(cli, "build_parser", lambda: _with_func(parser(), bug))
    with pytest.raises(ValueError, match="broadcast"):
        cli.main(["plant"])


def _with_func(parser, func):
    for action in parser._subparsers._group_actions:
        action.choices["plant"].set_defaults(func=func)
    return parser


def test_quick_archives_failing_in_the_second_process_leave_nothing(tmp_path, monkeypatch,
                                                                     capsys):
    """The quick reproduction writes its archives in the second process: when that fails
    the command fails with one line naming the cause, and the output directory it was to
    create does not exist."""
    from studies import report
    monkeypatch.setattr(report, "write_paper_archives", _no_space)   # inherited by the fork
    out = tmp_path / "res"
    assert main(["reproduce", "--quick", "--output", str(out), "--jobs", "2"]) == 2
    assert "No space left on device" in capsys.readouterr().err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def _no_space(rep, directory, sw=None):
    raise OSError(28, "No space left on device (simulated)")


def test_the_console_command_flushes_its_answer_before_its_fast_exit(capsys):
    """``run`` (the ``pvhosting`` script and ``python -m studies.cli``) ends a successful
    command without the interpreter's teardown: what it printed into a pipe must arrive
    whole, the same as the command run in this process; errors keep their status and
    message."""
    import subprocess
    import sys
    assert main(["boundaries", "--add", "75us"]) == 0
    here = capsys.readouterr().out
    ok = subprocess.run([sys.executable, "-m", "studies.cli", "boundaries", "--add", "75us"],
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0 and ok.stdout == here and here.count("\n") == 2, ok
    bad = subprocess.run([sys.executable, "-m", "studies.cli", "boundaries", "--add", "75"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "--add" in bad.stderr and bad.stdout == ""
