"""Issue 11: the inverter with a PLL as a dq model -- limits, derivations, physics, verdicts."""

import math
from pathlib import Path

import numpy as np
import pytest

import criteria
import impedance as im
from criteria.dq import dq_first_unstable, dq_pole_verdict, dq_verdict
from impedance.dq_model import (dq_admittance, dq_population_poles, dq_response, pll_statespace,
                                reference_current)
from impedance.powerflow import operating_point
from impedance.pll import DCLink
from impedance.ports import siso_to_dq

W1 = 2 * np.pi * 50


@pytest.fixture
def plant():
    return im.load_plant()


@pytest.fixture
def inv(plant):
    return im.Inverter.paper().replace(LT=plant["LT"])


# ---- parameters and validation -------------------------------------------------------------

def test_pll_gains_round_trip():
    pll = im.PLL(20.0, 0.8)
    kp, ki = pll.gains(311.0)
    wn = 2 * np.pi * 20
    assert kp == pytest.approx(2 * 0.8 * wn / 311.0) and ki == pytest.approx(wn**2 / 311.0)
    back = im.PLL.from_gains(kp, ki, 311.0)
    assert back.bandwidth == pytest.approx(20.0) and back.damping == pytest.approx(0.8)
    # G_pll: unity at DC, -> 0 at high frequency, |G| at wn = |2 zeta j + 1| / |2 zeta j|
    assert pll.response(0.0) == pytest.approx(1.0)
    assert abs(pll.response(1j * wn)) == pytest.approx(abs(1 + 1.6j) / 1.6)


@pytest.mark.parametrize("args", [(-1.0,), (0.0,), (float("nan"),), (float("inf"),), (10.0, -0.7),
                                  ("20",), (True,), (2e4,)])
def test_pll_rejects_bad_parameters(args):
    with pytest.raises(ValueError, match="PLL"):
        im.PLL(*args)


def test_dclink_and_inverter_validation(inv):
    with pytest.raises(ValueError, match="source"):
        DCLink(C=10e-3, kp=1.0, ki=10.0, source="battery")
    with pytest.raises(ValueError, match="DC-link C"):
        DCLink(C=-1.0, kp=1.0, ki=10.0)
    with pytest.raises(ValueError, match="pll must be"):
        inv.replace(pll=20.0)
    with pytest.raises(ValueError, match="P must be at most"):
        inv.replace(P=2 * inv.rating)
    with pytest.raises(ValueError, match="Q"):
        inv.replace(Q=float("nan"))
    # frozen and hashable, defaults: the paper's inverter, rated power at unity power factor
    a, b = inv.with_pll(20.0), inv.with_pll(20.0)
    assert hash(a) == hash(b) and a == b and a != inv
    assert inv.pll is None and inv.dc_link is None and inv.active_power == inv.rating and inv.Q == 0


def test_plant_file_pll_table(plant, tmp_path):
    assert plant["pll"] == im.PLL(20.0, 0.707) and plant["inverter"].pll is None
    from importlib import resources
    text = resources.files("impedance").joinpath("paper.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("damping = 0.707", "damping = 0.707\nbandwith = 3"))
    with pytest.raises(ValueError, match="unknown key"):
        im.load_plant(bad)
    bad.write_text(text.replace("bandwidth = 20.0", "bandwidth = -20.0"))
    with pytest.raises(ValueError, match=r"\[pll\]"):
        im.load_plant(bad)


# ---- operating point ----------------------------------------------------------------------

def test_operating_point_hand_arithmetic(inv):
    # R = 0, unity power factor: P_max = 3 E_rms^2 / (2 X) (textbook), E_rms = 156 V
    grid = im.Grid(L=10e-6)
    X = W1 * 10e-6
    p_max = 3 * 156.0**2 / (2 * X)                  # 11.62 MW = 23.2 inverters of 500 kW
    n_ok = math.floor(p_max / inv.rating)
    op = operating_point([(inv, n_ok)], grid)
    c = op[0]
    assert c.power == pytest.approx(inv.rating, rel=1e-12)
    # |E| from the bus voltage and the current: U - j X N I (I real, R = 0)
    E = abs(op.bus - 1j * X * n_ok * c.current)
    assert E == pytest.approx(math.sqrt(2) * 156.0, rel=1e-12)
    with pytest.raises(ValueError, match="infeasible.*at most 11.6"):
        operating_point([(inv, n_ok + 1)], grid)


def test_operating_point_with_feeders_satisfies_the_power_flow(inv):
    a, b = inv.replace(Q=100e3), inv.with_delay(67.5e-6).replace(P=250e3)
    grid = im.Grid(L=8e-6, R=1e-3)
    feeders = [im.Grid(L=2e-6, R=0.5e-3), None]
    op = operating_point([(a, 4), (b, 6)], grid, feeders)
    Zg = complex(grid.R, W1 * grid.L)
    Zf = complex(0.5e-3, W1 * 2e-6)
    i = [c.current * np.exp(1j * c.angle) for c in op.classes]      # bus frame
    v = [c.U * np.exp(1j * c.angle) for c in op.classes]
    assert abs(v[0] - (op.bus + Zf * 4 * i[0])) < 1e-9 * abs(op.bus)
    assert abs(v[1] - op.bus) < 1e-9 * abs(op.bus)
    assert op.classes[0].power == pytest.approx(500e3 + 100e3j, rel=1e-9)
    assert op.classes[1].power == pytest.approx(250e3, rel=1e-9)
    assert abs(op.source) == pytest.approx(math.sqrt(2) * 156.0, rel=1e-9)
    assert op.source == pytest.approx(op.bus - Zg * (4 * i[0] + 6 * i[1]), rel=1e-9)


# ---- (a) the paper is the limit -------------------------------------------------------------

def test_paper_limit_equals_frame_converted_eq7(inv):
    f = np.geomspace(0.1, 2e4, 400)
    s = 2j * np.pi * f
    ref = siso_to_dq(lambda x: im.norton(inv, x).Y_pv, s, W1)
    def err(model):
        Y = dq_admittance(model, f, operating_point([(model, 10)], im.Grid(L=10e-6)))
        return np.max(np.abs(Y - ref) / np.abs(ref).max(axis=(1, 2))[:, None, None])

    for model in (inv, inv.replace(P=0.0).with_pll(1e-12), inv.replace(P=1.0).with_pll(1e-12)):
        assert err(model) < 1e-9
    # a true limit: at zero power the PLL term shrinks with the bandwidth (G_pll ~ 2 zeta wn / s)
    e = [err(inv.replace(P=0.0).with_pll(bw)) for bw in (1e-3, 1e-5)]
    assert 1e-3 < e[0] and e[1] == pytest.approx(e[0] / 100, rel=0.05)


@pytest.mark.parametrize("base, td, counts", [
    ((), 75e-6, (19, 21, 707, 709)),          # Table II, Td = 75 us: 20, 708
    ((), 67.5e-6, (47, 49)),                  # Table II, Td = 67.5 us: 48
    ((("67.5", 8),), 82.5e-6, (9, 11)),       # Table III case I: 10
])
def test_paper_limit_keeps_table_verdicts(plant, base, td, counts):
    grid = plant["grid"]
    paper = im.Inverter.paper()
    for n in counts:
        pop = [(paper.with_delay(float(d) * 1e-6), c) for d, c in base] + [(paper.with_delay(td), n)]
        dq = [(i.replace(P=0.0).with_pll(1e-6), c) for i, c in pop]
        assert dq_verdict(dq, grid).stable == criteria.is_stable(pop, grid).stable
    # and they straddle the paper's boundary as printed
    lo, hi = counts[0], counts[1]
    v_lo = dq_verdict([(paper.with_delay(float(d) * 1e-6).replace(P=0.0).with_pll(1e-6), c)
                       for d, c in base] + [(paper.with_delay(td).replace(P=0.0).with_pll(1e-6), lo)],
                      grid)
    v_hi = dq_verdict([(paper.with_delay(float(d) * 1e-6).replace(P=0.0).with_pll(1e-6), c)
                       for d, c in base] + [(paper.with_delay(td).replace(P=0.0).with_pll(1e-6), hi)],
                      grid)
    assert v_lo.stable != v_hi.stable


# ---- (b) derivations agree ------------------------------------------------------------------

def test_analytic_equals_statespace_same_pade(inv):
    model = inv.with_pll(30.0, 0.9).replace(Q=-150e3)
    op = operating_point([(model, 8), (inv.with_pll(10.0), 3)], im.Grid(L=6e-6, R=1e-3),
                            [im.Grid(L=1e-6), None])
    f = np.geomspace(0.05, 2e4, 60)
    for k in (0, 1):
        m = model if k == 0 else inv.with_pll(10.0)
        for delay in ("pade2", "pade6"):
            Ya = dq_admittance(m, f, op, delay, index=k)
            Ys = pll_statespace(m, op, delay, index=k).admittance(2j * np.pi * f)
            err = np.abs(Ya - Ys) / np.abs(Ya).max(axis=(1, 2))[:, None, None]
            assert err.max() < 1e-9


def test_statespace_pade6_approaches_exact_delay(inv):
    model = inv.with_pll(20.0)
    op = operating_point([(model, 10)], im.Grid(L=10e-6))
    ss = pll_statespace(model, op, "pade6")
    for band, tol in (((0.05, 200.0), 1e-9), ((200.0, 2000.0), 1e-6)):
        f = np.geomspace(*band, 40)
        Ye = dq_admittance(model, f, op, "exact")
        err = np.abs(Ye - ss.admittance(2j * np.pi * f)) / np.abs(Ye).max(axis=(1, 2))[:, None, None]
        assert err.max() < tol


# ---- (c) physics ------------------------------------------------------------------------------

def test_q_axis_non_passive_below_pll_bandwidth(inv):
    model = inv.with_pll(20.0)
    op = operating_point([(model, 10)], im.Grid(L=10e-6))
    c = op[0]
    f = np.geomspace(0.01, 20.0, 200)
    Y = dq_admittance(model, f, op)
    assert np.all(Y[:, 1, 1].real < 0)
    assert np.all(Y[:, 0, 0].real > 0)
    # hand arithmetic at low frequency: -P / (1.5 U^2), P = 500 kW
    assert Y[0, 1, 1].real == pytest.approx(-500e3 / (1.5 * c.U**2), rel=2e-3)
    # without the PLL the q axis is the paper's, passive there
    assert np.all(dq_admittance(inv, f, op)[:, 1, 1].real > 0)


def test_higher_pll_bandwidth_lowers_subsynchronous_limit(inv):
    grid = im.Grid(L=10e-6)                       # S_sc = 3 E^2 / X = 23 MVA: weak
    limits = [dq_first_unstable(inv.with_pll(bw), grid, 60) for bw in (5.0, 20.0, 50.0, 100.0)]
    assert all(a >= b for a, b in zip(limits, limits[1:])) and limits[-1] < limits[0]
    # a slow PLL leaves the power-transfer limit: P_max = 3 156^2 / (2 w1 10 uH) = 23.2 inverters
    assert limits[0] == 24
    # a fast one binds first: a q-channel mode that the inverter without a PLL does not have
    v = dq_verdict([(inv.with_pll(100.0), limits[-1])], grid)
    assert not v.stable and v.channel == "q"
    assert dq_verdict([(inv, limits[-1])], grid).stable


def test_pll_limits_on_10_uH_bus_side_and_terminal(inv):
    """Issue 16: the published weak-grid figures, 22, 12 and 6 inverters at 20, 50 and 100 Hz
    on 10 uH, are those of the bus-side PLL, kept as an option; the default PLL at the
    inverter terminal gives 23, 11 and 5. Independent evidence for the terminal values: the
    closed-loop poles of the terminal model's state space (Pade-6, the PLL on the inductive
    divider (L2 v + LT uc) / (L2 + LT)) are stable one inverter below and unstable at it."""
    grid = im.Grid(L=10e-6)
    for measure, expected in (("bus", (22, 12, 6)), ("terminal", (23, 11, 5))):
        for bw, n in zip((20.0, 50.0, 100.0), expected):
            model = inv.with_pll(bw, measure=measure)
            assert dq_first_unstable(model, grid, 60) == n
            if measure == "terminal":
                assert [dq_pole_verdict([(model, k)], grid, "pade6").stable
                        for k in (n - 1, n)] == [True, False]


def test_stiff_grid_no_subsynchronous_instability(inv):
    grid = im.Grid(L=0.5e-6)                      # S_sc = 470 MVA
    for bw in (5.0, 100.0):
        for n in (1, 10, 40, 80):
            with_pll = dq_verdict([(inv.with_pll(bw), n)], grid).stable
            assert with_pll == dq_verdict([(inv, n)], grid).stable


# ---- (d) verdicts agree with closed-loop poles ---------------------------------------------

def test_dq_nyquist_equals_closed_loop_poles_on_random_plants(inv):
    rng = np.random.default_rng(11)
    verdicts = []
    for _ in range(12):
        model = inv.with_delay(rng.choice([0.0, 67.5e-6, 75e-6, 82.5e-6])).with_pll(
            rng.uniform(5, 100), rng.uniform(0.5, 1.2))
        grid = im.Grid(L=10 ** rng.uniform(-6.3, -4.6), R=rng.uniform(0, 2e-3))
        for n in (1, 4, 15, 40):
            try:
                op = operating_point([(model, n)], grid)
            except ValueError:
                continue
            v = dq_verdict([(model, n)], grid, "pade4", operating_point_=op)
            poles = dq_population_poles([(model, n)], grid, op, "pade4")
            assert v.stable == bool(np.all(poles.real < 0))
            verdicts.append(v.stable)
    assert any(verdicts) and not all(verdicts)


def test_reference_current_holds_the_set_point(inv):
    model = inv.with_pll(20.0).replace(Q=200e3)
    op = operating_point([(model, 5)], im.Grid(L=5e-6))
    c = op[0]
    nt = im.norton(model, np.array([1j * W1]))
    Istar = reference_current(model, c)
    assert nt.H_pv[0] * Istar - nt.Y_pv[0] * c.U == pytest.approx(c.current, rel=1e-12)
    # the PLL column vanishes at high frequency: dq_response -> the frame-converted eq. 7
    s = np.array([2j * np.pi * 5e4])
    ref = siso_to_dq(lambda x: im.norton(model, x).Y_pv, s, W1)
    assert np.allclose(dq_response(model, s, c), ref, rtol=1e-3, atol=0)


def test_is_stable_dispatches_pll_classes(inv):
    grid = im.Grid(L=10e-6)
    model = inv.with_pll(100.0)
    v = criteria.is_stable([(model, 10)], grid)
    assert v.method.startswith("nyquist (dq") and not v.stable
    p = criteria.is_stable([(model, 10)], grid, method="poles", delay="pade4")
    assert p.method == "poles (dq)" and p.stable == v.stable
    assert criteria.is_stable([(model, 2)], grid).stable
    with pytest.raises(ValueError, match="sampled"):
        criteria.is_stable([(model, 2)], grid, method="sampled")
    with pytest.raises(ValueError, match="infeasible"):
        criteria.is_stable([(model, 30)], grid)


def test_plant_file_dc_link_table(tmp_path):
    """[dc_link] is optional (the paper has none); given, it becomes a DCLink, and
    missing or wrong keys are errors naming the file and the key."""
    src = (Path(im.__file__).parent / "paper.toml").read_text()
    assert im.load_plant()["dc_link"] is None
    on = src.replace("# [dc_link]  ", "[dc_link]  ").replace("# C = 10e-3", "C = 10e-3") \
        .replace("# kp = 1.0 ", "kp = 1.0 ").replace("# ki = 10.0", "ki = 10.0")
    (tmp_path / "dc.toml").write_text(on)
    assert im.load_plant(tmp_path / "dc.toml")["dc_link"] == DCLink(C=10e-3, kp=1.0, ki=10.0)
    (tmp_path / "bad.toml").write_text(on.replace("ki = 10.0", "ki = -1.0"))
    with pytest.raises(ValueError, match=r"bad.toml: \[dc_link\]"):
        im.load_plant(tmp_path / "bad.toml")
    (tmp_path / "short.toml").write_text(on.replace("ki = 10.0", ""))
    with pytest.raises(ValueError, match=r"\[dc_link\] lacks ki"):
        im.load_plant(tmp_path / "short.toml")
