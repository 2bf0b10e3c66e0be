"""Issue 16: the grid-forming unit (droop, VSM) on the paper's hardware: parameters, the
analytic dq admittance against the linearized nonlinear state space and against the
sampled time-domain simulation, the operating point of mixed plants."""

import math
from pathlib import Path

import numpy as np
import pytest

import impedance as im
from impedance.errors import PVHostingError
from impedance.gfm import GridForming
from impedance.gfm_model import (GFMPort, gfm_equations, gfm_response, gfm_statespace,
                                 gfm_steady_state)
from impedance.timedomain.grid_forming import gfm_frequency_scan, simulate_gfm
from impedance.powerflow import ClassPoint, operating_point


@pytest.fixture
def inv():
    return im.Inverter.paper().replace(LT=im.load_plant()["LT"])


def _point(angle=0.3, q=150.0):
    return ClassPoint(U=math.sqrt(2) * 156, current=500e3 / (1.5 * math.sqrt(2) * 156) + 1j * q,
                      angle=angle)


def _rel(a, b):
    return np.abs(a - b).max(axis=(-2, -1)) / np.abs(b).max(axis=(-2, -1))


# ---- parameters ---------------------------------------------------------------------------

@pytest.mark.parametrize("kw, word", [
    ({"control": "psc"}, "control"), ({"control": "vsm", "mp": 0.02}, "mp"),
    ({"control": "droop", "H": 2.0}, "H"), ({"mp": 0.0}, "mp"), ({"mp": 2.0}, "mp"),
    ({"control": "vsm", "H": -1.0}, "H"), ({"control": "vsm", "D": 0.0}, "D"),
    ({"nq": -0.1}, "nq"), ({"filter_cutoff": 0.0}, "filter_cutoff"),
    ({"voltage_bandwidth": 2000.0}, "voltage_bandwidth"), ({"Rv": -1.0}, "Rv"),
    ({"Rv_cutoff": 0.0}, "Rv_cutoff"), ({"V_ref": 0.0}, "V_ref"), ({"mp": "0.02"}, "mp")])
def test_grid_forming_validates_each_parameter(kw, word):
    with pytest.raises(PVHostingError, match=word):
        GridForming(**kw)


def test_inverter_gfm_field_and_with_gfm(inv):
    assert inv.gfm is None
    g = inv.with_pll(20.0).with_gfm("vsm", H=3.0)
    assert g.pll is None and g.gfm == GridForming("vsm", H=3.0) and g.L1 == inv.L1
    assert g.gfm.D == 50.0 and GridForming().mp == 0.02
    with pytest.raises(PVHostingError, match="gfm must be"):
        inv.replace(gfm="vsm")
    with pytest.raises(PVHostingError, match="has no pll"):
        g.replace(pll=im.PLL(20.0))


def test_gains_follow_the_stated_design_rules(inv):
    g = GridForming().gains(inv)
    assert g.kpc == pytest.approx(2 * math.pi * 1000 * inv.L1)
    assert g.kpv == pytest.approx(2 * math.pi * 200 * inv.Cf)
    # droop 2 % per rated power: 500 kW moves the frequency by 1 Hz
    assert inv.rating / g.Kd / (2 * math.pi) == pytest.approx(1.0)
    v = GridForming("vsm").gains(inv)
    assert v.M == pytest.approx(2 * 2.0 * inv.rating / inv.omega_0)


# ---- analytic against the linearized nonlinear equations --------------------------------

@pytest.mark.parametrize("kw", [{"control": "droop"}, {"control": "vsm"},
                                {"control": "droop", "Rv_cutoff": None, "Rv": 0.01},
                                {"control": "vsm", "nq": 0.0}, {"control": "droop", "Rv": 0.0}])
@pytest.mark.parametrize("delay", ["pade2", "pade6"])
def test_analytic_equals_statespace_same_pade(inv, kw, delay):
    g = inv.with_gfm(**kw)
    pt = _point()
    s = 2j * np.pi * np.array([0.1, 1.0, 4.0, 20.0, 49.0, 51.0, 120.0, 700.0, 3000.0])
    err = _rel(gfm_response(g, s, pt, delay), gfm_statespace(g, pt, delay).admittance(s))
    assert err.max() < 1e-9


def test_equilibrium_of_the_nonlinear_equations(inv):
    for ctl in ("droop", "vsm"):
        f, x0, v0, _ = gfm_equations(inv.with_gfm(ctl), _point(), 4)
        r = f(x0, v0)
        assert np.abs(r).max() < 1e-7 * np.abs(x0).max() * 1e4   # [A/s, V/s]: all but zero


def test_droop_with_filter_is_a_vsm(inv):
    """D'Arco and Suul's equivalence: M = 1 / (mp wf), Kd = 1 / mp (SI); two codes."""
    d = inv.with_gfm("droop", mp=0.03, filter_cutoff=4.0)
    g = d.gfm.gains(d)
    w0, S = inv.omega_0, inv.rating
    v = inv.with_gfm("vsm", H=g.M * w0 / (2 * S), D=g.Kd * w0 / S, filter_cutoff=4.0)
    s = 2j * np.pi * np.array([0.5, 3.0, 30.0, 300.0])
    assert _rel(gfm_response(d, s, _point()), gfm_response(v, s, _point())).max() < 1e-12
    ed = np.sort_complex(gfm_statespace(d, _point(), "pade4").eigenvalues())
    ev = np.sort_complex(gfm_statespace(v, _point(), "pade4").eigenvalues())
    assert np.allclose(ed, ev, rtol=1e-7, atol=1e-6)


def test_pade6_approaches_the_exact_delay_and_the_asymptote(inv):
    g = inv.with_gfm("droop")
    s = 2j * np.pi * np.array([1.0, 10.0, 100.0, 1000.0])
    assert _rel(gfm_response(g, s, _point(), "pade6"), gfm_response(g, s, _point())).max() < 1e-9
    w = 2 * np.pi * 5e4
    Y = gfm_response(g, np.array([1j * w]), _point())[0]
    assert np.allclose(Y * 1j * w * (inv.L2 + inv.LT), np.eye(2), atol=0.02)


def test_dq_admittance_and_port_take_a_grid_forming_class(inv):
    g = inv.with_gfm("vsm")
    op = operating_point([(g, 3)], im.Grid(L=30e-6))
    f = np.array([2.0, 50.0, 400.0])
    Y = im.dq_admittance(g, f, op)
    assert np.allclose(Y, gfm_response(g, 2j * np.pi * f, op[0]), rtol=1e-14)
    port = im.dq_model.dq_port(g, op)
    assert isinstance(port, GFMPort) and port.open_loop_rhp_poles == 0
    assert port.statespace() is None and port.frame == "dq" and port.kind == "admittance"
    assert im.dq_admittance(g, f).shape == (3, 2, 2)        # no operating point: no current


def test_open_loop_rhp_poles_come_from_the_state_space(inv):
    """Without virtual resistance the unit is unstable alone on a stiff bus through its own
    L2 + LT: its power-loop pair near 4 Hz and, barely, the pair at +-w1 in dq (a dc current
    in the stationary frame, which the lossless LCL does not damp): the port says 4, it is
    not assumed 0."""
    g = inv.with_gfm("droop", Rv=0.0)
    port = im.dq_model.dq_port(g, _point(angle=0.0))
    assert port.open_loop_rhp_poles == 4
    ev = gfm_statespace(g, _point(angle=0.0), "pade6").eigenvalues()
    p = ev[np.argmax(ev.real)]
    assert p.real > 0 and 2 < abs(p.imag) / (2 * np.pi) < 6


# ---- third derivation: the sampled nonlinear simulation ---------------------------------

@pytest.mark.slow
def test_time_domain_scan_matches_analytic_admittance(inv):
    """The sampled controller (Ts = Td / 1.5, zero-order hold, one period of computation,
    trapezoidal integrators) against the continuous exp(-s Td) model, 1 % of U perturbation.
    Measured: 1.1e-3 at 5 Hz, 1.3e-3 at 20 Hz, 3.8e-3 at 100 Hz, 6.5e-3 at 300 Hz; the rise
    with frequency is the sampling (the hold's sinc and the discrete integrators), the floor
    the slow power-loop transients (-2.2 1/s) left after 1 s and the amplitude."""
    g = inv.with_gfm("droop")
    op = operating_point([(g, 4)], im.Grid(L=20e-6))
    f = np.array([5.0, 20.0, 100.0, 300.0])
    err = _rel(gfm_frequency_scan(g, op, f, settle=1.0), gfm_response(g, 2j * np.pi * f, op[0]))
    assert np.all(err < np.array([3e-3, 3e-3, 6e-3, 1e-2]))



def test_simulation_without_perturbation_runs_one_unperturbed_run(inv):
    # issue 16 regression: the default perturbation had shape (n, 1, 1) and broke the run
    g = inv.with_gfm("droop")
    sim = simulate_gfm(g, operating_point([(g, 1)], im.Grid(L=0.0)), 0.002)
    assert sim.current.shape == (1, 81) and sim.frequency.shape == (1, 40)      # 2 ms at 50 us

@pytest.mark.slow
def test_time_domain_scan_vsm_to_1khz(inv):
    g = inv.with_gfm("vsm")
    op = operating_point([(g, 2), (inv.with_pll(20.0), 4)], im.Grid(L=40e-6))
    f = np.array([2.0, 10.0, 50.0, 250.0, 1000.0])
    err = _rel(gfm_frequency_scan(g, op, f, settle=2.5), gfm_response(g, 2j * np.pi * f, op[0]))
    assert err.max() < 1.5e-2 and err[:3].max() < 5e-3


# ---- the operating point of mixed plants --------------------------------------------------

def test_operating_point_of_a_mixed_plant_satisfies_the_droops(inv):
    g, f = inv.with_gfm("droop"), inv.with_pll(20.0)
    grid = im.Grid(L=20e-6)
    op = operating_point([(g, 4), (f, 10)], grid)
    assert op.sharing == ("droop", "set-point")
    gains = g.gfm.gains(g)
    c = op[0]
    ss = gfm_steady_state(g, c)
    assert c.power.real == pytest.approx(g.active_power, rel=1e-9)          # P at nominal f
    assert ss.E == pytest.approx(gains.E0 + gains.nq * (g.Q - ss.q), rel=1e-9)   # Q-V droop
    assert op[1].power == pytest.approx(f.active_power, rel=1e-9)
    # the grid-forming units' reactive power holds the bus above the all-following plant's
    assert abs(op.bus) > abs(operating_point([(f, 14)], grid).bus) if _feasible(f, 14, grid) \
        else True
    # without Q-V droop: the voltage is held at V_ref
    h = inv.with_gfm("vsm", nq=0.0)
    op2 = operating_point([(h, 4), (f, 10)], grid, feeders=[im.Grid(L=5e-6), None])
    assert op2.sharing == ("voltage", "set-point")
    assert gfm_steady_state(h, op2[0]).E == pytest.approx(math.sqrt(2) * 156.0, rel=1e-9)


def _feasible(inv, n, grid):
    try:
        operating_point([(inv, n)], grid)
        return True
    except PVHostingError:
        return False


def test_infeasible_mixed_plant_names_the_limit(inv):
    with pytest.raises(PVHostingError, match="infeasible.*grid-forming"):
        operating_point([(inv.with_gfm("droop"), 1), (inv.with_pll(20.0), 30)], im.Grid(L=20e-6))


def test_voltages_are_peak_values(inv):
    op = operating_point([(inv, 10)], im.Grid(L=10e-6))
    assert abs(op.source) == pytest.approx(math.sqrt(2) * 156.0, rel=1e-12)
    assert "peak" in type(op).__doc__ and "peak" in ClassPoint.__doc__


# ---- where the PLL measures (grid-following classes) -------------------------------------

def test_pll_measure_validated():
    with pytest.raises(PVHostingError, match="measure"):
        im.PLL(20.0, measure="pcc")


def test_pll_measures_at_the_terminal_by_default(inv):
    """Issue 16: a real inverter's PLL measures its own terminal; that is the default, the
    bus side an option (also through with_pll and a plant file's [pll] measure)."""
    assert im.PLL(20.0).measure == "terminal"
    assert inv.with_pll(20.0).pll.measure == "terminal"
    assert inv.with_pll(20.0, measure="bus").pll == im.PLL(20.0, measure="bus")
    assert im.load_plant()["pll"].measure == "terminal"


@pytest.mark.parametrize("dc", [False, True])
def test_terminal_pll_analytic_equals_statespace(inv, dc):
    from impedance.dq_model import dq_response, pll_statespace
    from impedance.pll import DCLink
    model = inv.replace(pll=im.PLL(60.0, measure="terminal"), Q=80e3,
                        dc_link=DCLink(C=10e-3, kp=2.0, ki=50.0) if dc else None)
    op = operating_point([(model, 5)], im.Grid(L=20e-6))
    s = 2j * np.pi * np.array([1.0, 10.0, 60.0, 300.0, 2000.0])
    Ya = dq_response(model, s, op, "pade4")
    assert _rel(Ya, pll_statespace(model, op, "pade4").admittance(s)).max() < 1e-9
    bus = dq_response(model.replace(pll=im.PLL(60.0, measure="bus")), s, op, "pade4")
    assert _rel(Ya, bus).min() > 0.01                       # the measurement point matters


def test_terminal_pll_critical_count_of_the_independent_derivation(inv):
    """An independent derivation found, for an 8 MVA grid, Td = 75 us, LT = 20.9 uH and a
    100 Hz PLL, 1.891 inverters (bus side) against 1.438 (terminal): both reproduced."""
    import criteria
    from criteria.hosting import grid_from_ssc
    grid = grid_from_ssc(8e6)
    for measure, expected in (("bus", 1.891), ("terminal", 1.438)):
        b = criteria.critical_counts([], inv.replace(pll=im.PLL(100.0, measure=measure)), grid,
                                     n_max=50)
        assert b.counts[0] == pytest.approx(expected, abs=2e-3)


@pytest.mark.slow
def test_terminal_pll_frequency_scan_matches_analytic(inv):
    """The nonlinear simulation with the PLL on (L2 v + LT uc) / (L2 + LT): 2-3e-4 from the
    terminal model, 3-4e-2 from the bus-side one (measured)."""
    from impedance.timedomain.grid_following import dq_frequency_scan
    model = inv.replace(pll=im.PLL(20.0, measure="terminal"), Q=100e3)
    op = operating_point([(model, 10)], im.Grid(L=10e-6))
    f = np.array([20.0, 100.0, 300.0])
    Ys = dq_frequency_scan(model, op, f, amplitude=0.01, settle=0.2)
    assert _rel(Ys, im.dq_admittance(model, f, op)).max() < 1e-3
    assert _rel(Ys, im.dq_admittance(model.replace(pll=im.PLL(20.0, measure="bus")), f,
                                     op)).min() > 1e-2


# ---- the plant file's [gfm] table ------------------------------------------------------

def _plant_with(tmp_path, table: str, name="gfm.toml"):
    src = (Path(im.__file__).parent / "paper.toml").read_text()
    path = tmp_path / name
    path.write_text(src + "\n" + table + "\n")
    return path


def test_plant_file_gfm_table(tmp_path, inv):
    """Issue 16: [gfm] gives plant["gfm"], the plant's grid-forming control, kept apart from
    the inverter as [pll] is; inverter.with_gfm(plant["gfm"]) applies it."""
    from impedance.gfm import GridForming
    assert im.load_plant()["gfm"] is None
    plant = im.load_plant(_plant_with(tmp_path, '[gfm]\ncontrol = "vsm"\nH = 4.0\nD = 30\n'
                                                'Rv = 0.05\nRv_cutoff = false'))
    assert plant["gfm"] == GridForming("vsm", H=4.0, D=30.0, Rv=0.05, Rv_cutoff=None)
    assert plant["inverter"].gfm is None
    model = plant["inverter"].with_gfm(plant["gfm"])
    assert model.gfm is plant["gfm"] and model.pll is None
    assert model.with_gfm(plant["gfm"], H=1.0).gfm == GridForming("vsm", H=1.0, D=30.0, Rv=0.05,
                                                                  Rv_cutoff=None)
    droop = im.load_plant(_plant_with(tmp_path, "[gfm]\nmp = 0.05", "d.toml"))["gfm"]
    assert droop == GridForming("droop", mp=0.05)            # control defaults to droop


@pytest.mark.parametrize("table, match", [
    ("[gfm]\ncontrol = \"vsm\"\ninertia = 2.0", r"\[gfm\] has unknown key\(s\) inertia"),
    ("[gfm]\ncontrol = \"psc\"", r"\[gfm\].*control must be one of droop, vsm.*'psc'"),
    ("[gfm]\ncontrol = 3", r"\[gfm\] control must be one of droop, vsm"),
    ("[gfm]\ncontrol = \"vsm\"\nmp = 0.02", r"\[gfm\].*mp belongs to control 'droop'"),
    ("[gfm]\nH = 2.0", r"\[gfm\].*H belongs to control 'vsm'"),
    ("[gfm]\ncontrol = \"vsm\"\nH = -1.0", r"\[gfm\] H must be finite and non-negative"),
    ("[gfm]\nmp = \"2 %\"", r"\[gfm\] mp must be a number"),
    ("[gfm]\nvoltage_bandwidth = 2000.0", r"\[gfm\].*voltage_bandwidth must be below"),
])
def test_plant_file_gfm_table_errors(tmp_path, table, match):
    with pytest.raises(PVHostingError, match=match) as err:
        im.load_plant(_plant_with(tmp_path, table, "bad.toml"))
    assert "bad.toml" in str(err.value)


def test_plant_file_pll_measure(tmp_path):
    src = (Path(im.__file__).parent / "paper.toml").read_text()
    path = tmp_path / "bus.toml"
    path.write_text(src.replace('measure = "terminal"', 'measure = "bus"'))
    assert im.load_plant(path)["pll"] == im.PLL(20.0, measure="bus")
    path.write_text(src.replace('measure = "terminal"', 'measure = "pcc"'))
    with pytest.raises(PVHostingError, match=r"\[pll\].*measure must be one of terminal, bus"):
        im.load_plant(path)
