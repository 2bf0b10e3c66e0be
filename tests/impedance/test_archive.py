"""netCDF-4 archives: round trip, portability, atomic writes, refusals."""

import math
import os
import re
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr

from impedance import Grid, Inverter, Scan, open_archive, read_scan, sweep, write_archive
from impedance.dataset import make_dataset
from impedance.sweeps import frequency_grid
from impedance.archive import COMPLEX_ENCODING

US = 1e-6


@pytest.fixture
def ds():
    inv = Inverter(L1=90e-6, L2=18e-6, Cf=182e-6, kp=0.001, kr=1.0, omega_i=math.pi,
                   omega_0=100 * math.pi, kd=0.0017, Vdc=553.0, Td=75e-6)
    inverters = {"67.5us": inv.with_delay(67.5 * US),
                 "82.5us+LT": inv.replace(Td=82.5 * US, LT=20.9e-6)}
    return sweep(inverters, Grid(L=38e-6, R=0.01), frequency_grid(1.0, 20e3, 300), "pade2")


def bits(a):
    """The bit patterns of a float or complex array (NaN-safe exact comparison)."""
    a = np.ascontiguousarray(a)
    return a.view(np.uint64) if a.dtype.kind in "fc" else a


def test_round_trip_is_identical(ds, tmp_path):
    path = write_archive(ds, tmp_path / "sweep.nc")
    assert path == tmp_path / "sweep.nc"
    back = open_archive(path)
    xr.testing.assert_identical(back, ds)
    for name, var in ds.variables.items():
        if var.dtype.kind in "fc":
            assert back[name].dtype == var.dtype, name
        np.testing.assert_array_equal(bits(back[name].values), bits(var.values), err_msg=name)
    assert "complex_encoding" not in back.attrs


def test_round_trip_of_special_values(tmp_path):
    """Complex values with NaN, inf, signed zeros and subnormals, bit for bit;
    a complex coordinate too."""
    values = np.array([[complex(np.nan, 1.0), complex(-0.0, np.inf), 5e-324 - 0.0j],
                       [complex(1.0, -np.inf), 1e308 + 1e-308j, 0j]])
    ds = make_dataset("test",
                      {"X": (("a", "b"), values, {"units": "S", "long_name": "special"}),
                       "r": (("b",), np.array([np.nan, -0.0, 1.5]), {"units": "1", "long_name": "r"})},
                      {"b": ("b", np.array([1j, 2j, 3 + 3j]), {"units": "rad/s", "long_name": "s"})},
                      {"note": "special values"})
    back = open_archive(write_archive(ds, tmp_path / "special.nc"))
    xr.testing.assert_identical(back, ds)
    for name in ("X", "r", "b"):
        np.testing.assert_array_equal(bits(back[name].values), bits(ds[name].values))


def test_portable_with_plain_netcdf4(ds, tmp_path):
    """Any netCDF reader can rebuild X = X_real + 1j X_imag from the file."""
    path = write_archive(ds, tmp_path / "sweep.nc")
    with netCDF4.Dataset(path) as nc:
        assert nc.data_model == "NETCDF4"
        assert nc.getncattr("complex_encoding") == COMPLEX_ENCODING
        assert nc.getncattr("delay_model") == "pade2"
        for name in ("Y_pv", "Y_eq", "G", "H_pv", "Z_grid"):
            assert name not in nc.variables
            re, im = nc.variables[f"{name}_real"], nc.variables[f"{name}_imag"]
            assert re.dtype == im.dtype == np.float64
            assert re.dimensions == ds[name].dims
            assert re.getncattr("complex_variable") == name
            assert re.getncattr("complex_part") == "real"
            assert im.getncattr("complex_part") == "imag"
            assert re.getncattr("units") == ds[name].attrs["units"]
            np.testing.assert_array_equal(re[:] + 1j * im[:], ds[name].values)
        np.testing.assert_array_equal(nc.variables["frequency"][:], ds["frequency"].values)
        assert nc.variables["frequency"].getncattr("units") == "Hz"


def test_file_mode_follows_umask(ds, tmp_path):
    old = os.umask(0o027)
    try:
        path = write_archive(ds, tmp_path / "sweep.nc")
    finally:
        os.umask(old)
    assert os.stat(path).st_mode & 0o777 == 0o640


def _failing_to_netcdf(self, path, *args, **kwargs):
    with open(path, "wb") as fh:          # leave something half-written
        fh.write(b"CDF\x01 partial")
    raise OSError("disk full (simulated)")


def test_failed_write_leaves_nothing(ds, tmp_path, monkeypatch):
    monkeypatch.setattr(xr.Dataset, "to_netcdf", _failing_to_netcdf)
    with pytest.raises(ValueError, match="sweep.nc': writing failed .*simulated"):
        write_archive(ds, tmp_path / "sweep.nc")
    assert list(tmp_path.iterdir()) == []


def test_failed_overwrite_keeps_the_old_file(ds, tmp_path, monkeypatch):
    path = write_archive(ds, tmp_path / "sweep.nc")
    before = path.read_bytes()
    monkeypatch.setattr(xr.Dataset, "to_netcdf", _failing_to_netcdf)
    with pytest.raises(ValueError, match="simulated"):
        write_archive(ds.isel(frequency=slice(0, 10)), path, overwrite=True)
    assert path.read_bytes() == before
    assert list(tmp_path.iterdir()) == [path]


def test_interrupted_write_leaves_nothing(ds, tmp_path, monkeypatch):
    def interrupted(self, path, *args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(xr.Dataset, "to_netcdf", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_archive(ds, tmp_path / "sweep.nc")
    assert list(tmp_path.iterdir()) == []


def test_refuses_to_overwrite(ds, tmp_path):
    path = write_archive(ds, tmp_path / "sweep.nc")
    before = path.read_bytes()
    with pytest.raises(ValueError, match="^path .* exists; pass overwrite=True"):
        write_archive(ds.isel(frequency=slice(0, 10)), path)
    assert path.read_bytes() == before
    assert list(tmp_path.iterdir()) == [path]


def test_overwrite(ds, tmp_path):
    path = write_archive(ds, tmp_path / "sweep.nc")
    smaller = ds.isel(frequency=slice(0, 10))
    write_archive(smaller, path, overwrite=True)
    xr.testing.assert_identical(open_archive(path), smaller)
    assert list(tmp_path.iterdir()) == [path]


def test_file_appearing_during_the_write_is_not_clobbered(ds, tmp_path, monkeypatch):
    path = tmp_path / "sweep.nc"
    real = xr.Dataset.to_netcdf

    def racing(self, tmp, *args, **kwargs):
        path.write_text("someone else's file")
        return real(self, tmp, *args, **kwargs)
    monkeypatch.setattr(xr.Dataset, "to_netcdf", racing)
    with pytest.raises(ValueError, match="exists"):
        write_archive(ds, path)
    assert path.read_text() == "someone else's file"
    assert list(tmp_path.iterdir()) == [path]


FOREIGN = {
    "plain Dataset": lambda ds: xr.Dataset({"x": ("f", np.arange(3.0))}),
    "toolkit attr removed": lambda ds: ds.drop_attrs(deep=False),
    "units removed": lambda ds: ds.assign(Y_pv=ds["Y_pv"].drop_attrs()),
    "DataArray": lambda ds: ds["Y_pv"],
    "dict": lambda ds: {"Y_pv": ds["Y_pv"].values},
}


@pytest.mark.parametrize("case", list(FOREIGN))
def test_refuses_foreign_dataset(ds, tmp_path, case):
    with pytest.raises(ValueError, match="^ds: "):
        write_archive(FOREIGN[case](ds), tmp_path / "foreign.nc")
    assert list(tmp_path.iterdir()) == []


def test_missing_directory_and_file(ds, tmp_path):
    with pytest.raises(ValueError, match="^path .* does not exist"):
        write_archive(ds, tmp_path / "no" / "such" / "dir.nc")
    with pytest.raises(ValueError, match="^archive .* does not exist"):
        open_archive(tmp_path / "none.nc")


def test_open_refuses_a_foreign_netcdf_file(tmp_path):
    path = tmp_path / "foreign.nc"
    xr.Dataset({"x": ("f", np.arange(3.0))}).to_netcdf(path)
    with pytest.raises(ValueError, match="not a pvhosting Dataset"):
        open_archive(path)


# ---------------------------------------------------------------- broken files

def _broken(ds, tmp_path, kind):
    path = tmp_path / f"{kind}.nc"
    if kind == "empty":
        path.write_bytes(b"")
    elif kind == "text":
        path.write_text("frequency,Y\n1,2\n")
    else:
        good = write_archive(ds, tmp_path / "good.nc").read_bytes()
        if kind == "truncated":
            path.write_bytes(good[: len(good) // 2])
        else:                                          # HDF5 signature, garbage after it
            path.write_bytes(good[:8] + bytes(range(256)) * 64)
    return path


@pytest.mark.parametrize("kind, message", [
    ("empty", "is empty"), ("text", "is not a netCDF file"),
    ("truncated", "is truncated or corrupt"), ("corrupt", "is truncated or corrupt")])
def test_open_broken_file_is_a_value_error_naming_it(ds, tmp_path, kind, message):
    path = _broken(ds, tmp_path, kind)
    with pytest.raises(ValueError, match=rf"^archive '.*{kind}.nc' {message}") as info:
        open_archive(path)
    assert len(str(info.value).splitlines()) == 1


def test_open_directory(tmp_path):
    with pytest.raises(ValueError, match="is a directory, not a netCDF file"):
        open_archive(tmp_path)


def test_write_through_a_symlink_keeps_the_link(ds, tmp_path):
    target = write_archive(ds, tmp_path / "real.nc")
    link = tmp_path / "link.nc"
    link.symlink_to(target)
    write_archive(ds.isel(frequency=slice(0, 10)), link, overwrite=True)
    assert link.is_symlink()
    assert open_archive(target).sizes["frequency"] == 10
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.nc", "real.nc"]


# ---------------------------------------------------------------- CF layout (issue 15)

def test_file_carries_the_cf_global_attributes(ds, tmp_path):
    path = write_archive(ds, tmp_path / "sweep.nc")
    with netCDF4.Dataset(path) as nc:
        attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
    assert attrs["Conventions"] == "CF-1.9"
    assert "conventions" not in attrs
    for key in ("title", "history", "source", "references", "comment"):
        assert isinstance(attrs[key], str) and attrs[key].strip(), key
    assert "Molinas" in attrs["references"]
    assert attrs["source"].startswith("pvhosting ")
    assert re.match(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ .+ \(pvhosting .+\)$", attrs["history"])


def test_coordinates_have_no_fill_value(ds, tmp_path):
    path = write_archive(ds, tmp_path / "sweep.nc")
    with netCDF4.Dataset(path) as nc:
        coords = set(nc.dimensions) | {c for v in nc.variables.values()
                                       for c in getattr(v, "coordinates", "").split()}
        for name in coords & set(nc.variables):
            assert "_FillValue" not in nc.variables[name].ncattrs(), name
        assert "_FillValue" in nc.variables["Y_pv_real"].ncattrs()    # data keep theirs (NaN)


def test_string_dimension_is_stored_as_an_index_with_labels(ds, tmp_path):
    path = write_archive(ds, tmp_path / "sweep.nc")
    with netCDF4.Dataset(path) as nc:
        index, labels = nc.variables["inverter"], nc.variables["inverter_label"]
        assert index.dtype.kind == "i" and list(index[:]) == [0, 1]
        assert list(labels[:]) == ["67.5us", "82.5us+LT"]
        assert labels.getncattr("labels_of") == "inverter"
        assert "units" not in labels.ncattrs()
        assert "inverter_label" in nc.variables["Y_pv_real"].getncattr("coordinates").split()
    back = open_archive(path)
    assert list(back["inverter"].values) == ["67.5us", "82.5us+LT"]
    assert "inverter_label" not in back.variables
    assert back.sel(inverter="67.5us")["Td"].item() == 67.5 * US


def test_a_label_variable_of_that_name_is_refused(ds, tmp_path):
    taken = ds.assign_coords(inverter_label=("inverter", np.array(["a", "b"], dtype=object),
                                             {"long_name": "taken"}))
    with pytest.raises(ValueError, match="inverter_label"):
        write_archive(taken, tmp_path / "sweep.nc")
    assert list(tmp_path.iterdir()) == []


def test_complex_encoding_only_where_complex_pairs_exist(tmp_path):
    real = make_dataset("test", {"x": (("f",), np.arange(3.0), {"units": "1", "long_name": "x"})},
                        {"f": ("f", [1.0, 2.0, 3.0], {"units": "Hz", "long_name": "f"})})
    with netCDF4.Dataset(write_archive(real, tmp_path / "real.nc")) as nc:
        assert "complex_encoding" not in nc.ncattrs()
    xr.testing.assert_identical(open_archive(tmp_path / "real.nc"), real)


#: archives written by the layout before CF (commit 9bc36c0): write_scan of Scan.from_model
#: (Inverter.paper(), f) and of its dq counterpart, a sweep of the 67.5 and 75 us classes on
#: Grid(L=38e-6), a hosting map over Td = linspace(60e-6, 82.5e-6, 4), all at f = 10, 100,
#: 1000, 5000 Hz
PREVIOUS = Path(__file__).parent / "data" / "previous_format"


@pytest.mark.parametrize("name", ["sweep.nc", "hosting_map.nc", "scan_siso.nc", "scan_dq.nc"])
def test_archives_of_the_previous_layout_are_read(name):
    """Files written by pvhosting 0.1.0 before the CF layout (lowercase ``conventions``,
    string dimension coordinates, units on strings) open and validate."""
    back = open_archive(PREVIOUS / name)
    assert back.attrs["Conventions"] == "CF-1.9" and "conventions" not in back.attrs
    assert back.attrs["comment"].startswith("frequency coordinate in Hz")
    assert "before the CF-1.9 layout" in back.attrs["history"]
    for var in back.variables.values():
        assert not (var.dtype.kind in "OSU" and "units" in var.attrs)


def test_sweep_of_the_previous_layout_keeps_its_labels_and_values():
    back = open_archive(PREVIOUS / "sweep.nc")
    assert list(back["inverter"].values) == ["67.5us", "75us"]
    assert back.sizes["frequency"] == 4
    fresh = sweep({"67.5us": Inverter.paper().with_delay(67.5 * US), "75us": Inverter.paper()},
                  Grid(L=38e-6), back["frequency"].values)
    np.testing.assert_array_equal(back["Y_pv"].values, fresh["Y_pv"].values)


@pytest.mark.parametrize("frame", ["siso", "dq"])
def test_scans_of_the_previous_layout_are_read_by_read_scan(frame):
    back = read_scan(PREVIOUS / f"scan_{frame}.nc")
    f = np.array([10.0, 100.0, 1000.0, 5000.0])
    siso = Scan.from_model(Inverter.paper(), f).values
    assert back.frame == frame and back.kind == "admittance" and back.open_loop_rhp_poles == 0
    np.testing.assert_array_equal(back.frequency, f)
    np.testing.assert_array_equal(back.values if frame == "siso" else back.values[:, 0, 0], siso)
