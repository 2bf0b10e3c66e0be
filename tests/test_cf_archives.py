"""Every kind of archive the toolkit writes is one that CF tools read (issue 15).

One small archive of each kind (admittance sweep, siso and dq scans, simulation,
stability map, hosting map with and without Monte-Carlo draws, the paper's
critical counts, the hosting chart's data, the weak-grid study) is written once
and checked two ways:

* structurally, without a checker (default suite): the CF-1.9 global
  attributes, no ``_FillValue`` on coordinates, numeric dimension coordinates
  (string labels as auxiliary coordinates), flags on the 0/1 and coded
  variables, SI units that udunits reads (cf-units when installed, else a
  whitelist), no units on strings, ``complex_encoding`` only beside complex
  pairs; and each archive reads back as it was built;
* by the IOOS compliance checker (``--test=cf:1.9``): no high- and no
  medium-priority failure and no check that crashes; skipped without the
  ``cf`` extra (``pip install -e ".[cf]"``).
"""

import warnings
from types import SimpleNamespace

import netCDF4
import numpy as np
import pytest
import xarray as xr

from criteria import critical_counts, hosting_map, stability_map
from impedance import Grid, Inverter, Scan, load_plant, open_archive, read_scan, sweep
from impedance import write_archive, write_scan
from impedance.dataset import decimal_axis
from impedance.timedomain.sampled import simulate
from impedance.sweeps import frequency_grid
from studies.atlas import hosting_data
from studies.paper import VARIANTS, Reproduction
from studies.problems import paper_problems
from studies.report import boundaries_dataset
from studies.gfm import gfm_study
from studies.weakgrid import weakgrid_study

#: the units the archives use: SI, as udunits reads them ("1": a count or a ratio)
UNITS = {"1", "s", "Hz", "S", "Ohm", "H", "F", "V", "A", "W", "VA", "rad/s", "1/A", "1/s"}
#: the global attributes CF-1.9 (section 2.6) asks for, and those the toolkit adds
GLOBALS = ("Conventions", "title", "history", "source", "references", "comment")


def _scan(inv, f, frame):
    return Scan.from_model(inv, f, frame=frame)


def _reproduction(inv, grid):
    """A reproduction of two Table II rows, enough for the archive boundaries.nc."""
    plant = load_plant()
    problems = [p for p in paper_problems(inv) if p.table == "II" and p.added.Td > 0][:2]
    key = VARIANTS[0].key
    cal = SimpleNamespace(grid=grid, rms_error=0.3, problems=("Table II",))
    return Reproduction(plant=plant, published_delay_limit=85.5e-6, delay_limits={},
                        grids={"calibrated": grid}, LT={"calibrated": 0.0}, calibration=cal,
                        calibration_R=cal, problems=problems, zero_delay={},
                        boundaries={key: [critical_counts(p.base, p.added, grid)
                                          for p in problems]})


def _build(kind, inv, grid):
    """The Dataset of archive ``kind`` (the scans: the Scan)."""
    f = frequency_grid(1.0, 1e4, 40)
    classes = {"67.5us": inv.with_delay(67.5e-6), "75us": inv}
    if kind == "admittance_sweep":
        return sweep(classes, grid, f)
    if kind in ("scan_siso", "scan_dq"):
        return _scan(inv, f, kind[5:])
    if kind == "simulation":
        return simulate([(inv, 20.0)], grid, 0.005)
    if kind == "stability_map":
        counts = xr.DataArray(np.array([[8, 10], [8, 700]]), dims=("population", "inverter"),
                              coords={"inverter": list(classes), "population": ["low", "high"]})
        return stability_map(sweep(classes, grid, f), counts)
    td = decimal_axis(np.linspace(60e-6, 82.5e-6, 2))
    if kind == "hosting_map":
        return hosting_map(inv, grid, {"Td": td, "Ssc": [4e6, 20e6]}, n_max=100)
    if kind == "hosting_map_draws":
        return hosting_map(inv, grid, {"Td": td}, n_max=50, samples=2, seed=1,
                           spread={"kd": 0.1})
    if kind == "critical_counts":
        return boundaries_dataset(_reproduction(inv, grid))
    if kind == "hosting_capacity":
        return hosting_data(inv, grid, td, n_max=100)
    if kind == "weak_grid_hosting":
        return weakgrid_study(inv.replace(LT=20.9e-6), ssc=[5e6, 20e6], bandwidths=(50.0,),
                              delays=(75e-6,), examples=False).to_dataset()
    if kind == "grid_forming_hosting":                # issue 16
        return gfm_study(inv.replace(LT=20.9e-6), ssc=[15e6], bandwidths=(100.0,),
                         counts=(0, 2), stiff_ssc=[4e6, 100e6], example=False).to_dataset()
    raise AssertionError(kind)


KINDS = ("admittance_sweep", "scan_siso", "scan_dq", "simulation", "stability_map",
         "hosting_map", "hosting_map_draws", "critical_counts", "hosting_capacity",
         "weak_grid_hosting", "grid_forming_hosting")


@pytest.fixture(scope="module")
def archives(tmp_path_factory):
    """kind -> (path, what was written: a Dataset or a Scan)."""
    out = tmp_path_factory.mktemp("archives")
    inv, grid = Inverter.paper(), Grid(L=38e-6)
    written = {}
    for kind in KINDS:
        obj = _build(kind, inv, grid)
        path = out / f"{kind}.nc"
        if isinstance(obj, Scan):
            write_scan(obj, path)
        else:
            write_archive(obj, path)
        written[kind] = (path, obj)
    return written


def _coordinate_names(nc) -> set:
    """Dimension coordinates and the auxiliary coordinates the variables name."""
    names = {d for d in nc.dimensions if d in nc.variables}
    for var in nc.variables.values():
        names |= set(getattr(var, "coordinates", "").split())
    names |= set(getattr(nc, "coordinates", "").split())
    return names & set(nc.variables)


def _is_text(var) -> bool:
    return var.dtype is str or np.dtype(var.dtype).kind in "OSU"


def _unit_problem(unit):
    if unit not in UNITS:
        return f"units {unit!r} not among the toolkit's SI units {sorted(UNITS)}"
    try:
        import cf_units
    except ImportError:
        return None
    try:
        cf_units.Unit(unit)
    except ValueError as exc:
        return f"units {unit!r} not read by udunits ({exc})"
    return None


@pytest.mark.parametrize("kind", KINDS)
def test_cf_essentials(archives, kind):
    path, _ = archives[kind]
    with netCDF4.Dataset(path) as nc:
        attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
        assert attrs.get("Conventions") == "CF-1.9"
        assert "conventions" not in attrs                # the free text is now 'comment'
        for key in GLOBALS:
            assert isinstance(attrs.get(key), str) and attrs[key].strip(), key
        assert "Molinas" in attrs["references"] and "Hosting Capacity" in attrs["references"]
        assert "pvhosting" in attrs["history"] and "pvhosting" in attrs["source"]
        coords = _coordinate_names(nc)
        pairs = set()
        for name, var in nc.variables.items():
            var_attrs = set(var.ncattrs())
            if name in coords:
                assert "_FillValue" not in var_attrs, f"coordinate {name} has a _FillValue"
            if var.dimensions == (name,):                # a dimension coordinate: numeric
                assert not _is_text(var), f"dimension coordinate {name} holds strings"
            if _is_text(var):
                assert "units" not in var_attrs, f"string variable {name} has units"
                assert var.dtype == "S1", f"{name}: strings stored as a character array"
                if "labels_of" in var_attrs:             # the labels of an index
                    dim = var.getncattr("labels_of")
                    assert var.dimensions[0] == dim and f"{dim}_label" == name
                    assert list(nc.variables[dim][:]) == list(range(len(nc.dimensions[dim])))
                continue
            assert "long_name" in var_attrs, name
            problem = _unit_problem(var.getncattr("units")) if "units" in var_attrs \
                else f"numeric variable {name} has no units"
            assert problem is None, f"{name}: {problem}"
            if np.dtype(var.dtype) == np.int8:           # the toolkit's flags
                assert {"flag_values", "flag_meanings"} <= var_attrs, f"{name} has no flags"
            if "flag_values" in var_attrs:
                values = np.atleast_1d(var.getncattr("flag_values"))
                meanings = var.getncattr("flag_meanings").split()
                assert values.dtype == np.dtype(var.dtype) and len(meanings) == values.size
                assert np.isin(np.asarray(var[:]), values).all(), f"{name}: a value not a flag"
            elif "(1/0)" in var.getncattr("long_name") or "(1)" in var.getncattr("long_name"):
                raise AssertionError(f"{name} is a 0/1 variable without flag attributes")
            if "complex_part" in var_attrs:
                pairs.add(var.getncattr("complex_variable"))
        assert ("complex_encoding" in attrs) == bool(pairs)
        for base in pairs:
            assert {f"{base}_real", f"{base}_imag"} <= set(nc.variables)


@pytest.mark.parametrize("kind", KINDS)
def test_archive_reads_back_as_built(archives, kind):
    path, built = archives[kind]
    if isinstance(built, Scan):
        back = read_scan(path)
        np.testing.assert_array_equal(back.frequency, built.frequency)
        np.testing.assert_array_equal(back.values, built.values)
        assert (back.kind, back.frame) == (built.kind, built.frame)
    else:
        xr.testing.assert_identical(open_archive(path), built)


def test_axis_values_select_exactly(archives):
    """``sel(Td=75e-6)`` finds the cell of an axis built by linspace."""
    path, _ = archives["hosting_map"]
    ds = open_archive(path)
    assert ds["Td"].values.tolist() == [60e-6, 82.5e-6]
    assert ds.sel(Td=82.5e-6, Ssc=20e6)["hosting_count"].size == 1


@pytest.fixture(scope="module")
def checker():
    """The compliance checker's suite with its checkers loaded (skip without the cf extra)."""
    pytest.importorskip("compliance_checker")
    from compliance_checker.runner import CheckSuite
    suite = CheckSuite()
    with warnings.catch_warnings():                   # its deprecated IOOS SOS checkers
        warnings.simplefilter("ignore", DeprecationWarning)
        suite.load_all_available_checkers()
    return suite


@pytest.mark.parametrize("kind", KINDS)
def test_compliance_checker_finds_no_high_or_medium_failure(archives, checker, kind):
    path, _ = archives[kind]
    suite = checker
    groups, errors = suite.run_all(suite.load_dataset(str(path)), ["cf:1.9"],
                                   skip_checks=[])["cf:1.9"]
    assert not errors, f"checks that crashed: {sorted(errors)}"
    report = suite.build_structure("cf:1.9", groups, str(path))
    failed = {level: [f"{r.name}: {m}" for r in report[f"{level}_priorities"]
                      if r.value[0] < r.value[1] for m in (r.msgs or ["(no message)"])]
              for level in ("high", "medium")}
    assert failed == {"high": [], "medium": []}
