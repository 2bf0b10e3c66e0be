"""Frequency grids and admittance sweeps into Datasets."""

import math

import numpy as np
import pytest

from impedance import Grid, Inverter, norton, sweep
from impedance.dataset import COMMENT, CONVENTIONS, REFERENCES, toolkit_version, validate_dataset
from impedance.delay import DELAY_MODELS
from impedance.sweeps import check_frequency, frequency_grid, inverters_from_sweep

US = 1e-6
RESPONSES = ("Y_pv", "Y_eq", "G", "H_pv")
FIELDS = ("L1", "L2", "Cf", "kp", "kr", "omega_i", "omega_0", "kd", "Vdc", "Td", "LT", "rating")


@pytest.fixture
def inverter():
    return Inverter(L1=90e-6, L2=18e-6, Cf=182e-6, kp=0.001, kr=1.0, omega_i=math.pi,
                    omega_0=100 * math.pi, kd=0.0017, Vdc=553.0, Td=75e-6)


@pytest.fixture
def mixed(inverter):
    """Classes that differ in several parameters (full broadcast path)."""
    return {"67.5us": inverter.with_delay(67.5 * US),
            "82.5us+LT": inverter.replace(Td=82.5 * US, LT=20.9e-6),
            "other": inverter.replace(L1=150e-6, Cf=100e-6, kd=0.003, Vdc=700.0, Td=0.0)}


@pytest.fixture
def grid():
    return Grid(L=38e-6, R=0.01)


@pytest.fixture
def frequency():
    return frequency_grid(1.0, 20e3, 400)


def test_dims_and_coordinates(mixed, grid, frequency):
    ds = sweep(mixed, grid, frequency, "pade2")
    assert dict(ds.sizes) == {"inverter": 3, "frequency": 400}
    for name in RESPONSES:
        assert ds[name].dims == ("inverter", "frequency")
        assert ds[name].dtype == np.complex128
    assert ds["Z_grid"].dims == ("frequency",)
    np.testing.assert_array_equal(ds["frequency"].values, frequency)
    assert list(ds["inverter"].values) == list(mixed)
    for field in FIELDS:
        assert ds[field].dims == ("inverter",)
        np.testing.assert_array_equal(ds[field].values, [getattr(i, field) for i in mixed.values()])
    assert ds["grid_L"].dims == () and float(ds["grid_L"]) == grid.L
    assert ds["grid_R"].dims == () and float(ds["grid_R"]) == grid.R


def test_units_and_long_names_everywhere(mixed, grid, frequency):
    ds = sweep(mixed, grid, frequency)
    validate_dataset(ds)
    for name, var in ds.variables.items():
        if var.dtype.kind == "O":                      # the labels: strings carry no units
            assert "units" not in var.attrs, name
        else:
            assert isinstance(var.attrs.get("units"), str) and var.attrs["units"], name
        assert isinstance(var.attrs.get("long_name"), str) and var.attrs["long_name"], name
    expected = {"frequency": "Hz", "Y_pv": "S", "Y_eq": "S", "G": "1", "H_pv": "1",
                "Z_grid": "Ohm", "L1": "H", "L2": "H", "Cf": "F", "Td": "s", "LT": "H",
                "Vdc": "V", "omega_0": "rad/s", "omega_i": "rad/s", "rating": "W",
                "grid_L": "H", "grid_R": "Ohm", "kp": "1/A", "kd": "1/A", "kr": "1/A"}
    for name, units in expected.items():
        assert ds[name].attrs["units"] == units, name


@pytest.mark.parametrize("delay", list(DELAY_MODELS))
def test_attributes(mixed, grid, frequency, delay):
    ds = sweep(mixed, grid, frequency, delay)
    assert ds.attrs["delay_model"] == delay
    assert ds.attrs["delay_model_description"] == DELAY_MODELS[delay]
    assert ds.attrs["toolkit"] == "pvhosting"
    assert ds.attrs["toolkit_version"] == toolkit_version()
    assert ds.attrs["Conventions"] == CONVENTIONS == "CF-1.9"
    assert ds.attrs["comment"] == COMMENT and ds.attrs["references"] == REFERENCES
    assert ds.attrs["source"] == f"pvhosting {toolkit_version()}"
    assert ds.attrs["pvhosting_kind"] == "admittance_sweep"


@pytest.mark.parametrize("delay", ["exact", "pade2", "pade6"])
@pytest.mark.parametrize("population", ["mixed", "delays_only", "identical"])
def test_values_equal_norton(request, inverter, grid, frequency, delay, population):
    if population == "mixed":
        inverters = request.getfixturevalue("mixed")
    elif population == "delays_only":      # only Td differs: shared factors on the f axis
        inverters = {f"{td}": inverter.with_delay(td * US) for td in np.linspace(60, 85, 8)}
    else:                                  # nothing differs: broadcast of one row
        inverters = {"a": inverter, "b": inverter}
    ds = sweep(inverters, grid, frequency, delay)
    s = 2j * np.pi * frequency
    for k, inv in enumerate(inverters.values()):
        ref = norton(inv, s, delay)
        for name in RESPONSES:
            np.testing.assert_allclose(ds[name].values[k], getattr(ref, name), rtol=1e-12,
                                       atol=0, err_msg=name)
    np.testing.assert_allclose(ds["Z_grid"].values, grid.R + s * grid.L, rtol=1e-15, atol=0)


@pytest.mark.parametrize("labels", [("a",), ("a", "b")])
def test_sweep_arrays_are_independent(inverter, grid, frequency, labels):
    """Each response is its own writable array (no shared or read-only buffers),
    also when every parameter is shared and the rows are broadcast."""
    ds = sweep({label: inverter for label in labels}, grid, frequency)
    arrays = [ds[name].values for name in RESPONSES]
    for i, a in enumerate(arrays):
        assert a.shape == (len(labels), frequency.size)
        assert a.flags.writeable and a.flags.c_contiguous and a.flags.owndata
        for b in arrays[i + 1:]:
            assert not np.shares_memory(a, b)


def test_inverters_from_sweep(mixed, grid, frequency):
    assert inverters_from_sweep(sweep(mixed, grid, frequency)) == mixed


# ---------------------------------------------------------------- frequency grids

def test_frequency_grid():
    f = frequency_grid(1.0, 20e3, 101)
    assert f.shape == (101,)
    assert f[0] == pytest.approx(1.0, rel=1e-15)
    assert f[-1] == pytest.approx(20e3, rel=1e-15)
    np.testing.assert_allclose(f[1:] / f[:-1], 20e3 ** (1 / 100), rtol=1e-12)
    assert np.all(np.diff(f) > 0)
    np.testing.assert_array_equal(check_frequency(f), f)


@pytest.mark.parametrize("args, name", [((0.0, 1e3, 10), "f_min"), ((-1.0, 1e3, 10), "f_min"),
                                        ((1.0, np.inf, 10), "f_max"), ((10.0, 10.0, 10), "f_max"),
                                        ((10.0, 1.0, 10), "f_max"), ((1.0, 1e3, 1), "points"),
                                        ((1.0, 1e3, 10.0), "points"), ((1.0, 1e3, True), "points")])
def test_bad_frequency_grid_arguments(args, name):
    with pytest.raises(ValueError, match=rf"^{name} must"):
        frequency_grid(*args)


BAD_FREQUENCY = {
    "empty": [],
    "not increasing": [1.0, 3.0, 2.0],
    "repeated": [1.0, 2.0, 2.0],
    "zero": [0.0, 1.0, 2.0],
    "negative": [-1.0, 1.0, 2.0],
    "nan": [1.0, np.nan, 3.0],
    "inf": [1.0, 2.0, np.inf],
    "2-D": [[1.0, 2.0], [3.0, 4.0]],
}


@pytest.mark.parametrize("case", list(BAD_FREQUENCY))
def test_bad_frequency(inverter, grid, case):
    f = BAD_FREQUENCY[case]
    with pytest.raises(ValueError, match=r"^frequency must .*\[Hz\]"):
        check_frequency(f)
    with pytest.raises(ValueError, match=r"^frequency must .*\[Hz\]"):
        sweep({"a": inverter}, grid, f)


# ---------------------------------------------------------------- other bad input

@pytest.mark.parametrize("delay", ["pade7", "PADE2", "exp"])
def test_unknown_delay(inverter, grid, frequency, delay):
    with pytest.raises(ValueError, match="^delay must be one of") as info:
        sweep({"a": inverter}, grid, frequency, delay)
    for name in DELAY_MODELS:
        assert name in str(info.value)


def test_bad_inverters_and_grid(inverter, grid, frequency):
    with pytest.raises(ValueError, match="^inverters must be a non-empty mapping"):
        sweep({}, grid, frequency)
    with pytest.raises(ValueError, match="^inverters must be a non-empty mapping"):
        sweep([inverter], grid, frequency)
    with pytest.raises(ValueError, match=r"^inverters\['b'\] must be an Inverter"):
        sweep({"a": inverter, "b": "inverter"}, grid, frequency)
    with pytest.raises(ValueError, match="^grid must be a Grid"):
        sweep({"a": inverter}, 38e-6, frequency)
    with pytest.raises(ValueError, match="^inverter labels must be unique"):
        sweep({1: inverter, "1": inverter}, grid, frequency)
