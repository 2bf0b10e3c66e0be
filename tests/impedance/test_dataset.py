"""The builder and the validator of pvhosting Datasets: the CF essentials (issue 15)."""

import sys

import numpy as np
import pytest

from impedance.dataset import (CONVENTIONS, REFERENCES, decimal_axis, history_line,
                               make_dataset, validate_dataset)


def _ds(**coord_attrs):
    return make_dataset("test", {"x": (("k",), np.arange(2.0), {"units": "A", "long_name": "x"})},
                        {"k": ("k", np.array(["a", "b"], dtype=object),
                               dict({"long_name": "label"}, **coord_attrs))}, title="a test")


def test_builder_sets_the_cf_global_attributes():
    ds = _ds()
    assert ds.attrs["Conventions"] == CONVENTIONS == "CF-1.9"
    assert ds.attrs["title"] == "a test" and ds.attrs["references"] == REFERENCES
    assert ds.attrs["source"].startswith("pvhosting ") and ds.attrs["history"]
    assert "conventions" not in ds.attrs
    assert make_dataset("hosting_map", {}, {}).attrs["title"] == "pvhosting hosting map"


@pytest.mark.parametrize("key", ["Conventions", "title", "history", "source", "references"])
def test_validator_requires_each_cf_global_attribute(key):
    ds = _ds()
    del ds.attrs[key]
    with pytest.raises(ValueError, match=f"global attribute '{key}'"):
        validate_dataset(ds)


def test_validator_requires_a_cf_version():
    ds = _ds()
    ds.attrs["Conventions"] = "pvhosting"
    with pytest.raises(ValueError, match="CF version"):
        validate_dataset(ds)


def test_strings_carry_no_units_and_numbers_do():
    with pytest.raises(ValueError, match="'k' holds strings and has units '1'"):
        _ds(units="1")
    with pytest.raises(ValueError, match="'x' lacks the attribute 'units'"):
        make_dataset("test", {"x": (("k",), np.arange(2.0), {"long_name": "x"})}, {})


def test_history_names_the_command_line(monkeypatch):
    monkeypatch.setattr(sys, "argv", ["/venv/bin/pvhosting", "sweep", "--output", "my sweep.nc"])
    line = history_line()
    assert line.endswith(" pvhosting sweep --output 'my sweep.nc' (pvhosting "
                         + line.rsplit("(pvhosting ", 1)[1])
    assert line[:20].endswith("Z") and line[4] == "-" and line[10] == "T"
    monkeypatch.setattr(sys, "argv", ["study.py", "-v"])
    assert " python study.py -v (pvhosting " in history_line()
    monkeypatch.setattr(sys, "argv", [""])
    assert " python (pvhosting " in history_line()


@pytest.mark.parametrize("attrs, message", [
    ({"flag_values": np.array([0, 1], dtype=np.int8)}, "must name each flag once"),
    ({"flag_values": np.array([0, 1], dtype=np.int8), "flag_meanings": "no"}, "each flag once"),
    ({"flag_values": np.array([0, 1]), "flag_meanings": "no yes"}, "must have its type int8"),
])
def test_flags_name_each_value_in_the_variable_type(attrs, message):
    with pytest.raises(ValueError, match=message):
        make_dataset("test", {"ok": (("k",), np.array([0, 1], dtype=np.int8),
                                     dict({"units": "1", "long_name": "ok"}, **attrs))}, {})


def test_decimal_axis_holds_the_values_a_user_types():
    td = np.linspace(60e-6, 82.5e-6, 4)
    assert td[2] != 75e-6                                     # what linspace gives
    assert decimal_axis(td).tolist() == [60e-6, 67.5e-6, 75e-6, 82.5e-6]
    assert decimal_axis(5e-5 * np.arange(4)).tolist() == [0.0, 5e-5, 1e-4, 1.5e-4]
    special = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 1e-300, -3e250])
    np.testing.assert_array_equal(decimal_axis(special), special)
    rng = np.random.default_rng(15)
    x = rng.uniform(-1, 1, 2000) * 10.0 ** rng.integers(-15, 15, 2000)
    got = decimal_axis(x)
    np.testing.assert_allclose(got, x, rtol=5e-12, atol=0)
    assert all(float(f"{g:.12g}") == g for g in got)          # 12 significant digits
