"""stability_map and hosting_map with scanned classes and grids (issue 9); the text
of a scanned class unstable alone."""

import numpy as np

from criteria.boundaries import stable_counts
from criteria.results import AloneInstability
from impedance.parameters import Grid, Inverter
from impedance.scan import Scan

GRID = Grid(L=38e-6, R=0)


def test_scanned_class_unstable_alone_is_named_not_nan_us():
    f = np.geomspace(1.0, 2e4, 400)
    scan = Scan.from_model(Inverter.paper().with_delay(75e-6), f, open_loop_rhp_poles=2)
    text = stable_counts([], scan, GRID).describe()
    assert "nan" not in text
    assert "unstable at every N >= 1: the added class (scanned class siso, 1..20000 Hz)" in text
    rec = AloneInstability(Td=float("nan"), frequency=float("nan"), criterion="given",
                           role="base", count=3.0, label="inverter.csv")
    assert rec.describe() == ("a base class (scanned class inverter.csv, 3 inverters) is "
                              "unstable alone (mode frequency unknown, given)")


import pytest
import xarray as xr

from criteria.hosting import hosting_map
from criteria.maps import stability_map
from impedance.sweeps import frequency_grid, sweep

INV = Inverter.paper()
BASE, ADDED = INV.with_delay(67.5e-6), INV.with_delay(75e-6)     # Table III, case I
# dense where the loci pass -1: the crossings near 209 Hz (lower boundary) and 64 Hz
# (upper), and the 50 Hz resonance they sweep past
F = np.unique(np.concatenate([np.geomspace(1.0, 2e4, 3000), np.linspace(45, 60, 1501),
                              np.linspace(60, 70, 10001), np.linspace(200, 220, 2001)]))
ADDED_COUNTS = np.array([1, 5, 10, 17, 18, 19, 20, 30, 100, 400, 699, 700, 701, 900])


@pytest.fixture(scope="module")
def scans():
    return Scan.from_model(BASE, F), Scan.from_model(ADDED, F)


def _rows(base_count=8.0):
    rows = np.stack([np.full(ADDED_COUNTS.size, base_count), ADDED_COUNTS], axis=1)
    return xr.DataArray(rows, dims=("n", "inverter"), coords={"inverter": ["base", "added"]})


def test_stability_map_of_scans_equals_the_model_sweep(scans):
    """The model path (a sweep, the winding of the whole contour) and the band-limited
    path on model scans give the same verdict for every population, decided. The model's
    boundaries are the paper's Table III, case I (printed 18 and 699) within one."""
    counts = _rows()
    ref = stability_map(sweep({"base": BASE, "added": ADDED}, GRID, frequency_grid(1, 1e4, 200)),
                        counts)
    want = ref["stable"].values.astype(bool)
    lower = ADDED_COUNTS[want & (ADDED_COUNTS < 400)].max()
    assert lower in (17, 18, 19) and ADDED_COUNTS[~want].max() in (698, 699, 700)
    assert want[-1] and not want[ADDED_COUNTS == 100][0]
    m = stability_map({"base": scans[0], "added": scans[1]}, counts, grid=GRID)
    assert m.attrs["method"] == "nyquist (band-limited)"
    assert (m.attrs["band_min"], m.attrs["band_max"]) == (1.0, 2e4)
    assert "P = 0 open-loop RHP poles, as given" in m.attrs["assumptions"]   # from_model counts P
    assert m["decided"].values.all()
    np.testing.assert_array_equal(m["stable"].values.astype(bool), want)
    np.testing.assert_array_equal(m["encirclements"].values, ref["encirclements"].values)
    # a model base, a scanned added class and the grid as an impedance scan: the same
    mixed = stability_map({"base": BASE, "added": scans[1]}, counts, grid=Scan.from_model(GRID, F))
    np.testing.assert_array_equal(mixed["stable"].values.astype(bool), want)
    # model classes in a mapping take the model path
    models = stability_map({"base": BASE, "added": ADDED}, counts, grid=GRID)
    assert "decided" not in models and models.attrs["method"] == "nyquist"
    np.testing.assert_array_equal(models["stable"].values.astype(bool), want)


def test_coarse_scan_is_undecided_never_wrong():
    """On a coarse scan the populations next to a boundary are undecided (stable = 0,
    decided = 0); every decided verdict is the model's."""
    f = np.geomspace(1.0, 2e4, 800)
    m = stability_map({"base": Scan.from_model(BASE, f), "added": Scan.from_model(ADDED, f)},
                      _rows(), grid=GRID)
    want = (ADDED_COUNTS <= 18) | (ADDED_COUNTS >= 700)     # the model's, test above
    decided = m["decided"].values.astype(bool)
    assert 0 < decided.sum() < decided.size
    np.testing.assert_array_equal(m["stable"].values.astype(bool)[decided], want[decided])
    assert not m["stable"].values[~decided].any()


def test_stability_map_bad_input(scans):
    counts = _rows()
    with pytest.raises(ValueError, match="grid= is required"):
        stability_map({"base": scans[0], "added": scans[1]}, counts)
    with pytest.raises(ValueError, match="not in the classes"):
        stability_map({"base": scans[0]}, counts, grid=GRID)
    with pytest.raises(ValueError, match="class 'added' must be an Inverter or a Port"):
        stability_map({"base": scans[0], "added": 3.0}, counts, grid=GRID)
    with pytest.raises(ValueError, match="mapping"):
        stability_map([scans[0]], counts, grid=GRID)


@pytest.mark.slow
def test_hosting_map_of_scans_equals_the_model_map(scans):
    """Base count and grid inductance axes: scanned classes give the model's critical
    counts (within 0.01 inverters) and the same hosting counts and stable bands."""
    axes = {"N_base0": [4.0, 8.0], "L": [30e-6, 38e-6]}
    ref = hosting_map(ADDED, GRID, axes, base=((BASE, 8.0),))
    m = hosting_map(scans[1], GRID, axes, base=((scans[0], 8.0),))
    # Table III, case I at (8, 38 uH): the paper prints 18 and 699 (data/paper_tables.csv)
    np.testing.assert_allclose(ref["critical_count"].values[1, 1], [18, 699], atol=1.0)
    np.testing.assert_allclose(m["critical_count"].values, ref["critical_count"].values, atol=0.01)
    np.testing.assert_array_equal(m["hosting_count"].values, ref["hosting_count"].values)
    np.testing.assert_array_equal(m["stable_low"].values, ref["stable_low"].values)
    np.testing.assert_array_equal(m["stable_high"].values, ref["stable_high"].values)
    assert np.isnan(m["hosting_power"].values).all()         # a scan states no rating
    assert m.attrs["method"] == "nyquist (band-limited)"


@pytest.mark.parametrize("kw, match", [
    (dict(axes={"Td": [75e-6]}), "axis 'Td' changes the added class, which is a Scan"),
    (dict(axes={"all_kd": [0.002]}), "axis 'all_kd' changes every class, but base class 0 is a Scan"),
    (dict(axes={"L": [30e-6]}, grid="scan"), "grid axes need grid= a Grid"),
    (dict(axes={"N_base0": [1.0]}, samples=3, spread={"kd": 0.1}), "give scanned classes no spread"),
    (dict(axes={"N_base0": [1.0]}, margin=0.1), "model problems"),
])
def test_hosting_map_refuses_axes_a_scan_does_not_have(scans, kw, match):
    grid = Scan.from_model(GRID, F[::10]) if kw.pop("grid", None) else GRID
    with pytest.raises(ValueError, match=match):
        hosting_map(scans[1], grid, base=((scans[0], 8.0),), **kw)
