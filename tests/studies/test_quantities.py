"""One parser for every physical value of the command line (issue 15): a unit with an SI
prefix, or a bare number in SI units; a wrong unit names the option, the value and the
unit expected."""

import json
from pathlib import Path

import numpy as np
import pytest

from impedance.errors import PVHostingError
from studies.cli import main
from studies.cli.inputs import parse_axis, parse_spread
from studies.quantities import DIMENSIONS, parse_delay, parse_quantities, parse_quantity

STUDIES = Path(__file__).resolve().parents[2] / "studies"


@pytest.mark.parametrize("text, dimension, value", [
    ("75us", "time", 75e-6), ("75e-6", "time", 75e-6), ("75 us", "time", 75e-6),
    ("3µs", "time", 3e-6), ("0.5ms", "time", 5e-4), ("1", "time", 1.0),
    ("38uH", "inductance", 38e-6), ("38e-6", "inductance", 38e-6), ("5nH", "inductance", 5e-9),
    ("1mOhm", "resistance", 1e-3), ("25uohm", "resistance", 25e-6), ("2.5Ω", "resistance", 2.5),
    ("182uF", "capacitance", 182e-6), ("553V", "voltage", 553.0), ("1kV", "voltage", 1e3),
    ("1A", "current", 1.0), ("5kA", "current", 5e3), ("10kHz", "frequency", 1e4),
    ("20khz", "frequency", 2e4), ("100MW", "power", 1e8), ("4MVA", "apparent power", 4e6),
    ("4e6", "apparent power", 4e6), ("10%", "ratio", 0.1), ("0.1", "ratio", 0.1),
    ("1.7e-3", "number", 1.7e-3), ("-2uH", "inductance", -2e-6), (".5s", "time", 0.5),
])
def test_units_and_bare_si_numbers(text, dimension, value):
    assert parse_quantity(text, dimension, "--x") == pytest.approx(value, rel=1e-15)


def test_decimal_scaling_is_exact():
    assert parse_quantity("5uH", "inductance", "--x") == 5e-6
    assert parse_quantity("67.5us", "time", "--x") == 67.5e-6
    assert parse_quantity("82.5us", "time", "--x") == 82.5e-6
    assert parse_delay("75us") == 75e-6


@pytest.mark.parametrize("text, dimension, words", [
    ("75uH", "time", "--x '75uH' has the unit of an inductance (H); expected a time in s"),
    ("5MW", "apparent power", "has the unit of an active power (W); expected an apparent power"),
    ("38uF", "inductance", "expected an inductance in H (H, mH, uH, nH; a number without a "
                           "unit is in H), e.g. 38uH"),
    ("75x", "time", "--x '75x': unit 'x' not understood; expected a time in s"),
    ("5m", "inductance", "unit 'm' not understood"),
    ("abc", "frequency", "--x 'abc' is not a number; expected a frequency in Hz"),
    ("nanus", "time", "is not a number (it must be finite)"),
    ("inf", "resistance", "is not a number"),
    ("1us", "number", "has the unit of a time (s); expected a number without a unit"),
])
def test_a_wrong_unit_names_the_option_the_value_and_the_unit(text, dimension, words):
    with pytest.raises(PVHostingError) as exc:
        parse_quantity(text, dimension, "--x")
    assert words in str(exc.value)


def test_ranges_and_a_hint_for_a_bare_number_meant_in_another_unit():
    with pytest.raises(PVHostingError, match=r"--add delay '75' must be in \[0, 0.01\] s, got "
                                             r"75.0 \(a number without a unit is in s: for 75 us "
                                             r"write 75us\)"):
        parse_delay("75", "--add delay")
    with pytest.raises(PVHostingError, match="for 5 MVA write 5MVA"):
        parse_quantity("5", "apparent power", "--ssc", "short_circuit_power")
    with pytest.raises(PVHostingError) as exc:             # no unit would make it right
        parse_quantity("-1", "inductance", "--grid-l", "inductance")
    assert str(exc.value) == "--grid-l must be in [0, 1] H, got -1.0"
    with pytest.raises(PVHostingError, match=r"--grid-r must be in \[0, 1000\] Ohm, got inf"):
        parse_quantity("inf", "resistance", "--grid-r", "resistance")
    assert parse_quantity(38e-6, "inductance", "--grid-l", "inductance") == 38e-6   # a number


def test_lists():
    assert parse_quantities("5MVA,20e6", "apparent power", "--ssc") == [5e6, 2e7]
    with pytest.raises(PVHostingError, match="--ssc is empty"):
        parse_quantities(" , ", "apparent power", "--ssc")
    with pytest.raises(PVHostingError, match="--delays '1s' must be in"):
        parse_quantities("75us,1s", "time", "--delays", "delay")


def test_map_axes_and_spreads_take_the_same_units():
    assert parse_axis("Ssc=4MVA:20MVA:3")[1] == pytest.approx(parse_axis("Ssc=4e6:2e7:3")[1])
    name, v = parse_axis("Cf=150uF:200uF:3")
    assert name == "Cf" and v == pytest.approx([150e-6, 175e-6, 200e-6])
    assert parse_axis("all_L1=90uH")[1] == pytest.approx([90e-6])
    assert parse_spread("Td=2us") == ("Td", ("uniform", 2e-6))
    assert parse_spread("kd=10%") == ("kd", 0.1)
    with pytest.raises(PVHostingError, match="'2uH' has the unit of an inductance"):
        parse_spread("Td=2uH")


def test_every_dimension_has_its_words():
    for name, (si, words, units, example) in DIMENSIONS.items():
        assert words and example
        if si:
            assert parse_quantity(example, name, "--x") > 0


def test_the_quantity_parser_is_the_only_one():
    """No other studies module scales numbers by units or matches unit suffixes."""
    for path in STUDIES.rglob("*.py"):
        if path.name == "quantities.py":
            continue
        text = path.read_text()
        assert "Decimal" not in text and "scaleb" not in text, path
        assert "(us|ms|s)" not in text and "mOhm|uOhm" not in text and "H|mH" not in text, path


def _json(argv, capsys):
    assert main(argv + ["--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_the_command_line_reads_units_and_bare_si_alike(tmp_path, capsys):
    with_units = _json(["boundaries", "--add", "75us", "--grid-l", "38uH", "--grid-r", "0Ohm",
                        "--lt", "0uH", "--feeder", "75us=0.5uH,1mOhm"], capsys)
    bare = _json(["boundaries", "--add", "75e-6", "--grid-L", "38e-6", "--grid-R", "0",
                  "--LT", "0", "--feeder", "75e-6=0.5e-6,1e-3"], capsys)
    assert with_units == bare and with_units["grid"] == {"L_H": 38e-6, "R_Ohm": 0.0}
    a, b = tmp_path / "a.nc", tmp_path / "b.nc"
    assert main(["sweep", "--delays", "75us", "--f-min", "10Hz", "--f-max", "1kHz",
                 "--points", "20", "--output", str(a)]) == 0
    assert main(["sweep", "--delays", "75us", "--f-min", "10", "--f-max", "1e3",
                 "--points", "20", "--output", str(b)]) == 0
    import impedance
    fa, fb = (impedance.open_archive(p)["frequency"].values for p in (a, b))
    np.testing.assert_array_equal(fa, fb)
    assert fa[0] == 10.0 and fa[-1] == 1e3
