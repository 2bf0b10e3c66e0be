"""Issue 11: the weak-grid study, end to end (small) and its physics."""

import numpy as np
import pytest

import impedance as im
from criteria import critical_counts
from criteria.dq import dq_pole_verdict, dq_verdict
from criteria.hosting import grid_from_ssc
from studies import cli
from studies.weakgrid import pll_limit, power_flow_limit, weakgrid_study, write_study


@pytest.fixture(scope="module")
def small():
    return weakgrid_study(ssc=[5e6, 20e6], bandwidths=(5.0, 50.0), delays=(75e-6,))


def test_power_flow_limit_hand_arithmetic():
    # R = 0, unity power factor: P_max = 3 E^2 / (2 X) = Ssc / 2 at E = 156 V (270 V line)
    inv = im.Inverter.paper()
    for ssc in (5e6, 20e6):
        assert power_flow_limit(inv, grid_from_ssc(ssc)) == int(ssc / 2 / 500e3)


@pytest.mark.slow
def test_small_study_end_to_end(small, tmp_path):
    r = small
    assert r.pll.shape == r.hosting.shape == (2, 1, 2)
    assert list(r.power_flow) == [5, 20]
    # hosting = the smallest limit; PLL-driven where the dq model fails first
    for b in range(2):
        for s in range(2):
            lims = [r.power_flow[s], np.floor(r.harmonic[0, s]),
                    np.inf if np.isnan(r.pll[b, 0, s]) else r.pll[b, 0, s] - 1]
            assert r.hosting[b, 0, s] == min(lims)
    out = tmp_path / "wg"
    out.mkdir()
    names = write_study(r, out)
    for n in names:
        assert (out / n).stat().st_size > 0
    ds = im.open_archive(out / "weakgrid.nc")
    assert ds["pll_limit"].shape == (2, 1, 2) and ds.Ssc.attrs["units"] == "VA"
    # power flow at 20 MVA: Ssc / 2 / 500 kW = 20 inverters (hand arithmetic)
    assert "| 50 | 75 | 20 | 20 |" in (out / "weakgrid.md").read_text()


@pytest.mark.slow
def test_raising_pll_bandwidth_lowers_the_pll_limit_on_a_weak_grid(small):
    slow, fast = small.pll[0, 0], small.pll[1, 0]
    assert np.all(np.isnan(slow))                         # 5 Hz: none before the power flow
    assert np.all(fast < small.power_flow)                # 50 Hz: below it, PLL-driven
    assert list(small.binding[1, 0]) == ["pll", "pll"] and set(small.channel[1, 0]) == {"q"}


@pytest.mark.slow
def test_pll_limit_is_critical_counts_first_loss_of_stability(small):
    # one dq boundary search: the study's PLL limit, channel and mode frequency are those of
    # criteria.critical_counts on the class with its PLL (20 MVA, 75 us)
    plant = im.load_plant()
    inv = plant["inverter"].replace(LT=plant["LT"]).with_delay(75e-6)
    grid = grid_from_ssc(20e6)
    fast = critical_counts([], inv.with_pll(50.0), grid)        # 50 Hz: the PLL binds
    assert fast.stable_at_start and fast.counts[0] < fast.feasible_up_to
    assert small.pll[1, 0, 1] == np.floor(fast.counts[0]) + 1
    assert small.hosting[1, 0, 1] == np.floor(fast.counts[0]) and small.binding[1, 0, 1] == "pll"
    assert small.channel[1, 0, 1] == fast.channels[0]
    assert small.mode_frequency[1, 0, 1] == fast.frequencies[0]
    slow = critical_counts([], inv.with_pll(5.0), grid)         # 5 Hz: the power flow binds
    assert slow.stable_at_start and all(c > slow.feasible_up_to for c in slow.counts)
    assert np.isnan(small.pll[0, 0, 1]) and small.binding[0, 0, 1] == "power flow"
    # P_max = Ssc / 2 = 10 MW: 20 inverters of 500 kW
    assert small.hosting[0, 0, 1] == np.floor(slow.feasible_up_to) == 20


def test_stiff_grid_no_pll_driven_instability_before_the_harmonic_one():
    # A 20 MW plant (40 inverters) on 1 GVA (SCR 50): with any PLL bandwidth the dq verdict
    # equals the paper model's (without PLL) at 75 and 85 us. With R = 0 every limit scales
    # with Ssc (N L is what counts), so "stiff" is relative to the plant: the PLL-driven
    # limits of the study all lie at SCR = Ssc / (N rating) below 12 (below 10 on the bus side).
    grid = grid_from_ssc(1e9)
    inv = im.Inverter.paper()
    for td in (75e-6, 85e-6):
        paper = dq_verdict([(inv.with_delay(td), 40)], grid).stable
        for bw in (5.0, 50.0, 100.0):
            assert dq_verdict([(inv.with_delay(td).with_pll(bw), 40)], grid).stable == paper
    r = weakgrid_study(ssc=[10e6, 40e6], bandwidths=(20.0, 100.0), delays=(75e-6, 82.5e-6),
                       examples=False)
    scr = r.ssc[None, None, :] / (r.pll * r.rating)
    # Issue 16: with the PLL at the inverter terminal (the default) the fast PLL on 40 MVA
    # loses stability at 8 (75 us) and 7 (82.5 us) inverters, SCR 10 and 11.4; the bus-side
    # PLL of earlier results at 10 and 9 (SCR 8 and 8.9), below 10. Independently, the
    # closed-loop poles of the terminal model's state space (Pade-6) agree: stable one below
    assert r.measure == "terminal"
    assert np.all(scr[np.isfinite(scr)] < 12)
    assert list(r.pll[1, :, 1]) == [8, 7]
    g40 = grid_from_ssc(40e6)
    for td, n in ((75e-6, 8), (82.5e-6, 7)):
        model = inv.with_delay(td).replace(LT=im.load_plant()["LT"]).with_pll(100.0)
        assert [dq_pole_verdict([(model, k)], g40, "pade6").stable for k in (n - 1, n)] \
            == [True, False]
        assert pll_limit(model.with_pll(100.0, measure="bus"), g40)[0] == n + 2


def test_cli_weakgrid_is_registered(capsys):
    parser = cli.build_parser()
    args = parser.parse_args(["weakgrid", "--output", "x"])
    assert args.command == "weakgrid"


def test_search_limit_is_a_lower_bound_not_a_capacity(tmp_path):
    """Issue 14: where neither the PLL nor the harmonic search finds a boundary up to
    n_max and the power flow goes further, the hosting capacity is "at least n_max",
    not n_max."""
    plant = im.load_plant()
    inv = plant["inverter"].replace(LT=plant["LT"]).with_delay(75e-6)
    grid = grid_from_ssc(20e6)
    # independently: 20 inverters have a power flow (Ssc / 2 / 500 kW), and neither
    # model loses stability up to 5 inverters
    assert power_flow_limit(inv, grid) == 20
    assert len(critical_counts([], inv, grid, n_max=5)) == 0
    assert len(critical_counts([], inv.with_pll(5.0), grid, n_max=5)) == 0
    r = weakgrid_study(inv, ssc=[20e6], bandwidths=(5.0,), delays=(75e-6,), n_max=5,
                       examples=False)
    assert r.hosting[0, 0, 0] == 5 and r.binding[0, 0, 0] == "search limit"
    assert "| 5 | 75 | 20 | 20 | - | - | at least 5, the search limit | search limit |" \
        in r.describe()
    names = write_study(r, tmp_path)
    ds = im.open_archive(tmp_path / "weakgrid.nc")
    assert int(ds["at_search_limit"].values[0, 0, 0]) == 1
    assert ds["at_search_limit"].attrs["flag_meanings"] == "below_search_limit at_least_search_limit"
    assert ds["binding"].attrs["flag_meanings"].split()[3] == "search_limit"
    assert "weakgrid.md" in names
    assert "at least 5, the search limit" in (tmp_path / "weakgrid.md").read_text()
