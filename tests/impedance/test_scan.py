"""Scans as ports: validation, interpolation, frames, kinds, python-control (issue 9)."""

import sys

import numpy as np
import pytest

from impedance import Grid, Inverter, Scan, norton, to_frd

TWO_PI = 2 * np.pi
W1 = TWO_PI * 50.0


@pytest.fixture
def inv():
    return Inverter.paper().replace(LT=23e-6)


def rl_scan(f, R=0.05, L=2e-4):
    return Scan(f, R + 1j * TWO_PI * np.asarray(f) * L, "impedance", "siso")


@pytest.mark.parametrize("frequency, values, frame, match", [
    ([1.0, 2.0, 2.0], [1, 2, 3], "siso", r"strictly increasing.*frequency\[2\] = 2.0"),
    ([1.0, 3.0, 2.0], [1, 2, 3], "siso", "strictly increasing"),
    ([0.0, 1.0], [1, 2], "siso", r"finite and > 0.*frequency\[0\]"),
    ([-1.0, 1.0], [1, 2], "siso", "> 0"),
    ([1.0, np.nan], [1, 2], "siso", "finite"),
    ([1.0, np.inf], [1, 2], "siso", "finite"),
    ([1.0], [1], "siso", "at least 2 points"),
    ([1.0, 2.0], [1, np.nan], "siso", r"values must be finite; values\[1\]"),
    ([1.0, 2.0], [1, np.inf * 1j], "siso", "values must be finite"),
    ([1.0, 2.0], [1, 2, 3], "siso", r"shape \(2,\)"),
    ([1.0, 2.0], np.ones((2, 2)), "siso", r"shape \(2,\)"),
    ([1.0, 2.0], [1, 2], "dq", r"shape \(2, 2, 2\)"),
    ([1.0, 2.0], np.ones((2, 3, 3)), "dq", r"shape \(2, 2, 2\)"),
])
def test_bad_scans(frequency, values, frame, match):
    with pytest.raises(ValueError, match=match):
        Scan(frequency, values, "admittance", frame)


def test_bad_names_and_fields():
    f, v = [1.0, 2.0], [1.0, 2.0]
    with pytest.raises(ValueError, match="kind must be one of admittance, impedance; got 'Y'"):
        Scan(f, v, "Y", "siso")
    with pytest.raises(ValueError, match="frame must be one of siso, dq; got 'abc'"):
        Scan(f, v, "admittance", "abc")
    with pytest.raises(ValueError, match="f1 must be positive"):
        Scan(f, v, "admittance", "siso", f1=-50)
    with pytest.raises(ValueError, match="axis_poles"):
        Scan(f, v, "admittance", "siso", axis_poles=(-1.0,))
    for P in (-1, 1.5, True):
        with pytest.raises(ValueError, match="open_loop_rhp_poles"):
            Scan(f, v, "admittance", "siso", open_loop_rhp_poles=P)


def test_arrays_are_read_only_copies():
    f = np.array([1.0, 2.0])
    v = np.array([1.0 + 1j, 2.0])
    scan = Scan(f, v, "admittance", "siso")
    f[0] = 0.5
    assert scan.frequency[0] == 1.0
    with pytest.raises(ValueError):
        scan.values[0] = 3.0
    with pytest.raises(ValueError):
        scan.frequency[0] = 3.0


def test_response_at_samples_is_exact_and_conjugate_symmetric():
    f = np.geomspace(1, 1e3, 31)
    scan = rl_scan(f)
    np.testing.assert_array_equal(scan.at(f), scan.values)
    np.testing.assert_array_equal(scan.at(-f), np.conj(scan.values))
    s = np.array([[1j * TWO_PI * 10.0, -1j * TWO_PI * 10.0]])
    out = scan.response(s)
    assert out.shape == (1, 2) and out[0, 1] == np.conj(out[0, 0])


def test_interpolation_is_exact_for_a_pure_inductor():
    # |Z| = w L is linear in log f and the phase is constant: the method is exact
    scan = Scan(np.geomspace(1, 1e4, 9), 1j * TWO_PI * np.geomspace(1, 1e4, 9) * 1e-3,
                "impedance", "siso")
    fq = np.geomspace(1.3, 9e3, 200)
    np.testing.assert_allclose(scan.at(fq), 1j * TWO_PI * fq * 1e-3, rtol=1e-13)


def test_out_of_band_and_off_axis():
    scan = rl_scan(np.geomspace(1, 1e3, 11))
    with pytest.raises(ValueError, match=r"scan covers 1..1000 Hz, asked for 2000 Hz"):
        scan.at([5.0, 2000.0])
    with pytest.raises(ValueError, match=r"asked for 0 Hz"):
        scan.response(0j)
    with pytest.raises(ValueError, match="imaginary axis"):
        scan.response(1.0 + 1j * TWO_PI * 10)
    # a band edge reached through 2 pi rounding is inside
    assert np.isfinite(scan.response(1j * (TWO_PI * 1e3) * (1 + 1e-15)))


def test_interpolation_accuracy_on_the_paper_inverter(inv):
    """Sparse scan (100 points per decade, 1 Hz..10 kHz) against the model.

    Stated error of ``|Y_scan - Y| / |Y|`` per band (measured 1.95e-3,
    1.09e-2, 1.66e-2): below 3e-3 for 1-40 Hz, 1.5e-2 for 60-1000 Hz, 2.5e-2
    for 1-10 kHz; the method is second order (halving the spacing divides the
    error by about 4). The PR resonance (50 Hz, 0.5 Hz wide) needs a linear
    cluster: with 0.02 Hz steps over 45-55 Hz the error there is below 1e-3.
    """
    fd = np.geomspace(1, 1e4, 6001)
    y = norton(inv, 1j * TWO_PI * fd).Y_pv
    errors = {}
    for ppd in (100, 200):
        scan = Scan.from_model(inv, np.geomspace(1, 1e4, 3 * ppd + 1))
        e = np.abs(scan.at(fd) - y) / np.abs(y)
        errors[ppd] = [e[(fd >= a) & (fd <= b)].max() for a, b in ((1, 40), (60, 1e3), (1e3, 1e4))]
    assert np.all(np.array(errors[100]) < [3e-3, 1.5e-2, 2.5e-2])
    ratio = np.array(errors[100]) / np.array(errors[200])
    assert np.all((ratio > 3.0) & (ratio < 5.0)), ratio
    cluster = np.unique(np.concatenate([np.geomspace(1, 1e4, 301), np.arange(45, 55.01, 0.02)]))
    scan = Scan.from_model(inv, cluster)
    fq = np.linspace(45, 55, 2001)
    yq = norton(inv, 1j * TWO_PI * fq).Y_pv
    assert np.max(np.abs(scan.at(fq) - yq) / np.abs(yq)) < 1e-3


def test_zero_entries_interpolate_linearly():
    v = np.zeros((3, 2, 2), dtype=complex)
    v[:, 0, 0] = v[:, 1, 1] = [1.0, 2.0, 4.0]
    v[1, 0, 1] = 1j                               # zero at both neighbours
    scan = Scan([1.0, 2.0, 4.0], v, "admittance", "dq")
    out = scan.at(np.sqrt(2.0))                  # halfway in log f
    assert out[0, 0] == pytest.approx(np.sqrt(2.0)) and out[1, 0] == 0
    assert out[0, 1] == pytest.approx(0.5j)


def test_from_model_grid_and_inverter(inv):
    f = np.geomspace(1, 1e4, 40)
    g = Scan.from_model(Grid(L=38e-6, R=0.01), f)
    assert g.kind == "impedance" and g.frame == "siso"
    np.testing.assert_array_equal(g.values, 0.01 + 1j * TWO_PI * f * 38e-6)
    y = Scan.from_model(inv, f, delay="pade2", open_loop_rhp_poles=0)
    assert y.kind == "admittance" and y.open_loop_rhp_poles == 0
    np.testing.assert_array_equal(y.values, norton(inv, 1j * TWO_PI * f, "pade2").Y_pv)


def test_grid_in_dq_is_the_hand_matrix():
    f = np.array([3.0, 30.0, 300.0])
    R, L = 0.05, 2e-4
    dq = Scan.from_model(Grid(L=L, R=R), f, frame="dq")
    s = 1j * TWO_PI * f
    np.testing.assert_allclose(dq.values[:, 0, 0], R + s * L, rtol=1e-14)
    np.testing.assert_allclose(dq.values[:, 0, 1], -W1 * L, rtol=1e-12)
    np.testing.assert_allclose(dq.values[:, 1, 0], W1 * L, rtol=1e-12)
    # the scan's own conversion gives the same matrices
    siso = rl_scan(np.arange(1.0, 401.0), R, L)
    np.testing.assert_allclose(siso.to_frame("dq", f).values, dq.values, rtol=1e-12)


def close(a, b, tol):
    """``max |a - b|`` per frequency within ``tol`` of the largest entry of ``b`` there."""
    a, b = np.asarray(a), np.asarray(b)
    err = np.abs(a - b).reshape(len(b), -1).max(axis=1) / np.abs(b).reshape(len(b), -1).max(axis=1)
    assert err.max() <= tol, err.max()


def test_siso_dq_siso_round_trip(inv):
    # on a 1 Hz grid every f +- f1 is a sample: no interpolation anywhere
    f = np.arange(1.0, 2001.0)
    siso = Scan.from_model(inv, f)
    dq = siso.to_frame("dq")
    assert dq.frame == "dq" and dq.band == (1.0, 1950.0) and 50.0 not in dq.frequency
    # the model's own dq matrices, at s +- j w1 rounded otherwise: 1e-12 of the matrix
    close(dq.values, Scan.from_model(inv, dq.frequency, frame="dq").values, 1e-12)
    back = dq.to_frame("siso")
    assert back.frequency[0] == 1.0 and back.frequency[-1] == 2000.0 and 50.0 not in back.frequency
    ref = norton(inv, 1j * TWO_PI * back.frequency).Y_pv
    close(back.values, ref, 1e-12)
    # from the scan's samples alone the round trip is exact to rounding of
    # (Y+ + Y-)/2 +- j (Y+ - Y-)/2, i.e. eps |Y(f -+ 2 f1)| / |Y(f)|
    close(back.values, siso.at(back.frequency), 1e-13)
    # back to dq: at 150 Hz it needs siso at 100 Hz, i.e. dq at 50 Hz, which
    # needs siso at 0 Hz: absent, so that one point is interpolated (99..101 Hz)
    again = back.to_frame("dq")
    keep = again.frequency != 150.0
    close(again.values[keep], dq.at(again.frequency[keep]), 1e-13)


def test_dq_frames_map_axis_poles():
    f = np.arange(1.0, 301.0)
    s = Scan(f, 1 / (1j * TWO_PI * f * 1e-3), "impedance", "siso", axis_poles=(0.0,))
    assert s.to_frame("dq").axis_poles == (50.0,)


def test_dq_to_siso_refuses_asymmetric_and_narrow(inv):
    f = np.arange(1.0, 200.0)
    dq = Scan.from_model(inv, f, frame="dq")
    v = np.array(dq.values)
    v[10, 1, 1] *= 1.01                                    # a PLL-like asymmetry
    with pytest.raises(ValueError, match="not frame-symmetric at 11 Hz"):
        Scan(f, v, "admittance", "dq").to_frame("siso")
    with pytest.raises(ValueError, match="asked for 0 Hz"):
        dq.to_frame("siso", [50.0])
    with pytest.raises(ValueError, match="too narrow"):
        Scan.from_model(inv, [40.0, 60.0]).to_frame("dq")
    with pytest.raises(ValueError, match="scan covers"):
        Scan.from_model(inv, f).to_frame("dq", [190.0])


def test_to_kind(inv):
    f = np.geomspace(1, 1e3, 20)
    R, L = 0.05, 2e-4
    Z = rl_scan(f, R, L)
    Y = Z.to_kind("admittance")
    assert Y.kind == "admittance"
    np.testing.assert_allclose(Y.values, 1 / (R + 1j * TWO_PI * f * L), rtol=1e-15)
    np.testing.assert_allclose(Y.to_kind("impedance").values, Z.values, rtol=1e-15)
    dq = Scan.from_model(Grid(L=L, R=R), f, frame="dq").to_kind("admittance")
    a, b = R + 1j * TWO_PI * f * L, W1 * L              # [[a, -b], [b, a]]^-1 = [[a, b], [-b, a]]/(a^2+b^2)
    np.testing.assert_allclose(dq.values[:, 0, 0], a / (a**2 + b**2), rtol=1e-12)
    np.testing.assert_allclose(dq.values[:, 0, 1], b / (a**2 + b**2), rtol=1e-12)
    with pytest.raises(ValueError, match="singular at 2 Hz"):
        Scan([1.0, 2.0], [1.0, 0.0], "impedance", "siso").to_kind("admittance")
    with pytest.raises(ValueError, match="kind must be one of"):
        Z.to_kind("Y")


def test_features_mark_fast_turns(inv):
    scan = Scan.from_model(inv, np.geomspace(1, 1e4, 301))
    centres = [fc for fc, _ in scan.features()]
    assert any(abs(fc - 50) < 1 for fc in centres)             # the PR resonance
    assert rl_scan(np.geomspace(1, 1e3, 31)).features() == ()
    assert scan.limit_at_infinity() is None and scan.statespace() is None


def test_to_frd(inv):
    control = pytest.importorskip("control")
    f = np.geomspace(1, 1e3, 7)
    frd = to_frd(Scan.from_model(inv, f))
    assert isinstance(frd, control.FRD)
    np.testing.assert_allclose(frd.omega, TWO_PI * f)
    np.testing.assert_allclose(frd.frdata[0, 0], norton(inv, 1j * TWO_PI * f).Y_pv, rtol=1e-15)
    dq = to_frd(Scan.from_model(inv, f, frame="dq"))
    assert dq.ninputs == 2 and dq.noutputs == 2
    g = to_frd(Grid(L=1e-4), f)
    np.testing.assert_allclose(g.frdata[0, 0], 1j * TWO_PI * f * 1e-4)
    with pytest.raises(ValueError, match="frequency"):
        to_frd(inv)


def test_to_frd_without_control(monkeypatch, inv):
    monkeypatch.setitem(sys.modules, "control", None)
    with pytest.raises(ValueError, match="pip install"):
        to_frd(inv, [1.0, 2.0])


# -- strings where numbers belong (issue 14) ----------------------------------------
@pytest.mark.parametrize("kwargs, name", [
    (dict(axis_poles="50"), "axis_poles"),
    (dict(axis_poles=["50"]), "axis_poles"),
    (dict(f1="50"), "f1"),
    (dict(f1=True), "f1"),
    (dict(open_loop_rhp_poles="2"), "open_loop_rhp_poles"),
    (dict(open_loop_rhp_poles=2.0), "open_loop_rhp_poles"),
    (dict(frequency="1,2"), "frequency"),
    (dict(frequency=["1", "2"]), "frequency"),
    (dict(frequency=[1.0, 2.0 + 1j]), "frequency"),
    (dict(values=["1", "2j"]), "values"),
])
def test_strings_are_refused_as_type_errors(kwargs, name):
    args = dict(frequency=[1.0, 2.0], values=[1.0, 2.0], kind="admittance", frame="siso")
    args.update(kwargs)
    with pytest.raises(TypeError, match=rf"^{name} must be .*got") as err:
        Scan(**args)
    assert isinstance(err.value, ValueError)         # callers catching ValueError still do
    (value,) = kwargs.values()
    assert repr(value)[:10] in str(err.value)


def test_from_model_and_norton_refuse_strings(inv):
    with pytest.raises(TypeError, match=r"^frequency must be real numbers \[Hz\], got '1,2'"):
        Scan.from_model(inv, "1,2")
    with pytest.raises(TypeError, match=r"^f1 must be a real number \[Hz\], got '50'"):
        Scan.from_model(inv, [1.0, 2.0], frame="dq", f1="50")
    with pytest.raises(TypeError, match=r"^s must be complex numbers \[rad/s\], got '1j'"):
        norton(inv, "1j")
    # numbers of any numeric type are still numbers
    np.testing.assert_allclose(norton(inv, [1j * W1]).Y_pv, norton(inv, np.array([1j * W1])).Y_pv)


# -- passivity (issue 14) ---------------------------------------------------------------
def test_rl_and_network_scans_are_passive():
    from impedance import Network
    f = np.geomspace(1, 2e4, 500)
    net = Network(f1=50.0).shunt_capacitor(C=20e-6).line(R=0.01, L=1e-4, compensation=0.3)
    for obj in (Grid(L=38e-6), Grid(L=38e-6, R=0.01), net):   # R = 0: Re Z = 0 exactly
        for frame in ("siso", "dq"):
            scan = Scan.from_model(obj, f, frame=frame)
            assert scan.non_passive_bands() == ()
            assert scan.to_kind("admittance").non_passive_bands() == ()


def test_round_off_is_not_activity():
    f = np.geomspace(1, 1e3, 50)
    Z = (-1e-15 + 1j) * TWO_PI * f * 1e-4                    # an inductor, Re Z at round-off
    assert Scan(f, Z, "impedance", "siso").non_passive_bands() == ()
    assert Scan(f, -1e-6 + 1j * Z.imag, "impedance", "siso").non_passive_bands() == ((1.0, 1e3),)


def test_dq_passivity_uses_the_smallest_eigenvalue():
    """Hermitian part diag(1, -0.5): a q-axis excitation draws power out of the element,
    so it is not passive although the largest eigenvalue (and the trace) is positive."""
    f = np.geomspace(1, 1e3, 20)
    V = np.broadcast_to(np.array([[1.0, 0.3j], [0.3j, -0.5]]), (f.size, 2, 2))
    assert Scan(f, V, "admittance", "dq").non_passive_bands() == ((1.0, 1e3),)
    W = np.broadcast_to(np.array([[1.0, 2.0], [-2.0, 0.5]]), (f.size, 2, 2))   # skew part only
    assert Scan(f, W, "admittance", "dq").non_passive_bands() == ()


def test_the_paper_inverter_is_not_passive_where_the_circuit_says(inv):
    """Bands where Re Y_pv < 0, checked against the independent circuit solution
    (tests.references.lcl: Y_pv = -i2 / u with i2 the current out of the inverter)."""
    from tests.references.lcl import circuit_current
    f = np.geomspace(1, 2e4, 3000)
    bands = Scan.from_model(inv, f).non_passive_bands()
    assert len(bands) >= 1
    for lo, hi in bands:
        mid = np.sqrt(lo * hi)
        Y = -circuit_current(inv, 1j * TWO_PI * np.array([mid]), "exact", 0.0, 1.0, False)[0]
        assert Y.real < 0, (lo, hi)
        for edge, inside in ((lo, 1.001), (hi, 0.999)):         # the edges are the sign changes
            if 1.0 < edge < 2e4:
                s = 1j * TWO_PI * np.array([edge / 1.01, edge * 1.01])
                y = -circuit_current(inv, s, "exact", 0.0, 1.0, False)
                assert y[0].real * y[1].real < 0, edge
    passive = [x for x in (10.0, 1e3) if not any(lo <= x <= hi for lo, hi in bands)]
    assert passive                                           # and passive elsewhere
    for x in passive:
        Y = -circuit_current(inv, 1j * TWO_PI * np.array([x]), "exact", 0.0, 1.0, False)[0]
        assert Y.real > 0


def test_admittance_convention_is_current_into_the_element(inv):
    """Y = i / v with i the current from the bus into the element: the scan of an
    inverter is minus the current the independent circuit delivers per volt at the bus,
    and dq rows are responses, columns excitations (Z_dq of R-L: dv_d/di_q = -w1 L)."""
    from tests.references.lcl import circuit_current
    f = np.geomspace(1, 2e4, 30)
    delivered = circuit_current(inv, 1j * TWO_PI * f, "exact", 0.0, 1.0, False)
    np.testing.assert_allclose(Scan.from_model(inv, f).values, -delivered, rtol=1e-9)
    R, L = 0.01, 1e-4
    Z = Scan.from_model(Grid(L=L, R=R), f, frame="dq").values
    np.testing.assert_allclose(Z[:, 0, 1], -W1 * L, rtol=1e-12)
    np.testing.assert_allclose(Z[:, 1, 0], W1 * L, rtol=1e-12)


def test_take_is_a_new_scan_of_the_samples_kept():
    """``Scan.take`` (the decimated reading's constructor) gives what a new Scan of the
    same samples gives: its phase unwrapped anew where the kept samples skip a turn."""
    from impedance import Inverter
    f = np.geomspace(1, 2e4, 301)
    s = Scan.from_model(Inverter.paper(), f)
    keep = np.arange(0, f.size, 3)
    a, b = s.take(keep), Scan(f[keep], s.values[keep], s.kind, s.frame)
    q = np.geomspace(1, f[keep][-1], 997)
    np.testing.assert_allclose(a.interpolants(q), b.interpolants(q), rtol=1e-12, atol=0)
    np.testing.assert_allclose(a._phase, b._phase, atol=1e-12)
    with pytest.raises(ValueError, match="index"):
        s.take([3, 2])
