"""Every bad option value of every sub-command (issue 15): exit status 2 and one line on
stderr that names the option, the value where there is one, and what was expected; the
toolkit's own error (PVHostingError) or a usage error, never a bare ValueError from
float(); nothing is written."""

import pytest

from studies.cli import main

BAD = [
    (["boundaries", "--add", "75uH"], "--add"),
    (["boundaries", "--add", "75"], "--add"),
    (["boundaries", "--add", "75us", "--base", "67.5us:x"], "--base"),
    (["boundaries", "--add", "75us", "--base", "1e9us:8"], "--base"),
    (["boundaries", "--add", "75us", "--base", "67.5us"], "--base"),
    (["boundaries", "--add", "75us", "--grid-l", "38uF"], "--grid-l"),
    (["boundaries", "--add", "75us", "--grid-L", "38uF"], "--grid-l"),
    (["boundaries", "--add", "75us", "--grid-r", "abc"], "--grid-r"),
    (["boundaries", "--add", "75us", "--lt", "-1"], "--lt"),
    (["boundaries", "--add", "75us", "--feeder", "75us=5uF"], "--feeder"),
    (["boundaries", "--add", "75us", "--feeder", "75us"], "--feeder"),
    (["boundaries", "--add", "75us", "--feeder", "80us=5uH"], "--feeder"),
    (["boundaries", "--add", "75us", "--feeder", "75us=1uH", "--feeder", "75us=2uH"], "--feeder"),
    (["boundaries", "--add", "75us", "--margin", "0"], "--margin"),
    (["boundaries", "--add", "75us", "--margin", "x"], "--margin"),
    (["boundaries", "--add", "75us", "--n-max", "0"], "--n-max"),
    (["boundaries", "--add", "75us", "--method", "bode"], "--method"),
    (["boundaries", "--add", "75us", "--delay", "pade9"], "--delay"),
    (["boundaries", "--add-scan", "/nonexistent.csv"], "--add-scan"),
    (["boundaries", "--add", "75us", "--base-scan", "x.csv"], "--base-scan"),
    (["boundaries"], "--add"),
    (["boundaries", "--add", "75us", "--grid", "weak"], "--grid"),
    (["boundaries", "--add", "75us", "--plant", "/nonexistent.toml"], "--plant"),
    (["sweep", "--delays", ",", "--output", "s.nc"], "--delays"),
    (["sweep", "--delays", "75uH", "--output", "s.nc"], "--delays"),
    (["sweep", "--f-min", "1kH", "--output", "s.nc"], "--f-min"),
    (["sweep", "--f-max", "0", "--output", "s.nc"], "--f-max"),
    (["sweep", "--f-min", "2kHz", "--f-max", "1kHz", "--output", "s.nc"], "--f-min"),
    (["sweep", "--points", "1", "--output", "s.nc"], "--points"),
    (["sweep", "--points", "many", "--output", "s.nc"], "--points"),
    (["sweep", "--output", "missing/s.nc"], "--output"),
    (["simulate", "--population", "75us"], "--population"),
    (["simulate", "--population", ""], "--population"),
    (["simulate", "--population", "75us:10", "--duration", "20s"], "--duration"),
    (["simulate", "--population", "75us:10", "--disturbance", "1V"], "--disturbance"),
    (["simulate", "--population", "75us:10", "--bound", "-1"], "--bound"),
    (["simulate", "--population", "75us:10", "--fs", "20kHzz"], "--fs"),
    (["simulate", "--population", "75us:10", "--plot", "x.jpg"], "--plot"),
    (["simulate", "--population", "75us:10", "--plot", "x.pdf"], "--plot"),   # png only
    (["map", "--axis", "Td=5MVA", "--output", "m"], "--axis"),
    (["map", "--axis", "Ssc=1MVA:2MVA:x", "--output", "m"], "--axis"),
    (["map", "--axis", "Td=75us", "--axis", "Td=80us", "--output", "m"], "--axis"),
    (["map", "--axis", "Td=75us", "--rating", "100MVA", "--output", "m"], "--rating"),
    (["map", "--axis", "Td=75us", "--samples", "3", "--spread", "kd=150%", "--output", "m"],
     "--spread"),
    (["map", "--axis", "Td=75us", "--spread", "kd=10%", "--output", "m"], "--spread"),
    (["map", "--axis", "Td=75us", "--samples", "-3", "--output", "m"], "--samples"),
    (["map", "--axis", "Td=75us", "--scheduler", "nowhere", "--output", "m"], "--scheduler"),
    (["map", "--axis", "Td=75us", "--add", "75uH", "--output", "m"], "--add"),
    (["margins", "--add", "75us"], "--add"),
    (["margins", "--scan", "x.csv"], "--scan"),
    (["margins"], "--base"),
    (["scan", "--add", "75us", "--output", "x.txt"], "--output"),
    (["scan", "--add", "75us", "--points", "200000", "--output", "x.csv"], "--points"),
    (["scan", "--add", "75us", "--f-max", "30kHz", "--output", "x.csv"], "--f-max"),
    (["scan", "--add", "75us", "--frame", "dq", "--output", "x.csv"], "--frame"),
    (["scan", "--add", "75 s", "--output", "x.csv"], "--add"),
    (["weakgrid", "--ssc", "5", "--output", "w"], "--ssc"),
    (["weakgrid", "--bandwidths", "0", "--output", "w"], "--bandwidths"),
    (["weakgrid", "--delays", "75uH", "--output", "w"], "--delays"),
    (["weakgrid", "--delays", "-75us", "--output", "w"], "--delays"),
    (["atlas", "--add", "75us", "--add-scan", "x.csv", "--output", "a"], "--add"),
    (["atlas", "--add", "75us", "--n-max", "1e9", "--output", "a"], "--n-max"),
    (["reproduce", "--jobs", "0"], "--jobs"),
    (["plant", "--write", "/nonexistent/dir/x.toml"], "--write"),
    (["plant", "--plant", "/nonexistent.toml"], "--plant"),
]


@pytest.mark.parametrize("argv, option", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_a_bad_option_exits_2_with_one_line_naming_it(argv, option, tmp_path, monkeypatch,
                                                      capsys):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(argv)
    except SystemExit as exc:                  # argparse's usage errors
        code = exc.code
    err = capsys.readouterr().err.strip()
    assert code == 2, (code, err)
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith(f"pvhosting {argv[0]}: error: ") and option in err, err
    assert list(tmp_path.iterdir()) == []      # checked before anything was written


@pytest.mark.parametrize("argv, words", [
    (["boundaries", "--add", "75uH"], "'75uH' has the unit of an inductance (H); expected a time"),
    (["boundaries", "--add", "75us", "--grid-l", "38uF"], "'38uF'"),
    (["sweep", "--f-min", "1kH", "--output", "s.nc"], "expected a frequency in Hz"),
    (["simulate", "--population", "75us:10", "--disturbance", "1V"], "expected a current in A"),
    (["map", "--axis", "Td=75us", "--rating", "100MVA", "--output", "m"],
     "expected an active power in W"),
    (["weakgrid", "--ssc", "5", "--output", "w"], "got 5.0 (a number without a unit is in VA"),
])
def test_the_message_names_the_value_and_the_unit_expected(argv, words, tmp_path, monkeypatch,
                                                          capsys):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert words in capsys.readouterr().err
