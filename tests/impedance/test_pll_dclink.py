"""Issue 11: the dc-link voltage loop in the dq model -- derivations agree, physics."""

import numpy as np
import pytest

import criteria
import impedance as im
from criteria.dq import dq_verdict
from impedance.dq_model import pll_statespace
from impedance.powerflow import operating_point
from impedance.timedomain.grid_following import dq_frequency_scan


@pytest.fixture
def inv():
    return im.Inverter.paper().replace(LT=im.load_plant()["LT"])


DC = dict(C=10e-3, kp=1.0, ki=20.0)       # about 13 Hz crossover: 1.5 U kp / (2 pi C V0)


@pytest.mark.parametrize("source", ["power", "current"])
def test_dclink_analytic_equals_statespace_same_pade(inv, source):
    for model in (inv.replace(dc_link=im.DCLink(**DC, source=source)),
                  inv.with_pll(20.0).replace(dc_link=im.DCLink(**DC, source=source), Q=-100e3)):
        op = operating_point([(model, 8), (inv.with_pll(10.0), 3)], im.Grid(L=6e-6, R=1e-3),
                                [im.Grid(L=1e-6), None])          # class 0 off the bus angle
        f = np.geomspace(0.01, 2e4, 60)
        for delay in ("pade2", "pade6"):
            Ya = im.dq_admittance(model, f, op, delay)
            Ys = pll_statespace(model, op, delay).admittance(2j * np.pi * f)
            err = np.abs(Ya - Ys) / np.abs(Ya).max(axis=(1, 2))[:, None, None]
            assert err.max() < 1e-9


def test_dclink_constant_power_below_its_bandwidth(inv):
    """With the dc loop the inverter holds its ac power at low frequency: Y -> the
    constant-power source's (P / 1.5 U^2) diag(1, -1) (d from the dc loop, q from the
    PLL); without it Y_dd is the current source's near-zero conductance. In this Norton
    sign (i out of the port) the constant-power d-axis is +P/(1.5 U^2) for an inverter
    feeding power -- the literature's negative incremental resistance dv/di_out < 0 --
    and itself negative in rectifier operation (P < 0)."""
    dc = im.DCLink(**DC)
    grid = im.Grid(L=10e-6)
    f = np.array([1e-3, 0.1])
    for P in (500e3, -300e3):
        model = inv.with_pll(20.0).replace(dc_link=dc, P=P)
        op = operating_point([(model, 10)], grid)
        g = P / (1.5 * op[0].U ** 2)          # hand arithmetic: 7.2 S at 500 kW, U = 216 V peak
        Y = im.dq_admittance(model, f, op)
        assert Y[0, 0, 0].real == pytest.approx(g, rel=1e-4)
        assert Y[0, 1, 1].real == pytest.approx(-g, rel=2e-3)
        no_dc = im.dq_admittance(model.replace(dc_link=None), f, op)
        assert abs(no_dc[0, 0, 0].real) < 0.01 * abs(g)
    # well above the dc-loop bandwidth the loop fades: the admittance without it
    model = inv.with_pll(20.0).replace(dc_link=dc)
    op = operating_point([(model, 10)], grid)
    hi = np.array([2000.0])
    Y, Y0 = im.dq_admittance(model, hi, op), im.dq_admittance(model.replace(dc_link=None), hi, op)
    assert np.abs(Y - Y0).max() < 0.02 * np.abs(Y0).max()


def test_constant_current_array_needs_enough_gain(inv):
    # C V0 s^2 + (1.5 U kp - P/V0) s + 1.5 U ki = 0 with an ideal current loop (H0_dd = 1)
    # and the port's power for the bridge's (the filter's stored energy adds
    # about 1.5 (L1 + L2 + LT) I0 ki = 6 W/V to the s coefficient, < 1 % of P / V0):
    # stable alone only if kp > P / (1.5 U V0) = 500e3 / (1.5 * 216 * 553) = 2.8 A/V (U the
    # bus voltage, a peak value, about 216 V here). The real loop (PR with finite resonant
    # gain) crosses near 2.7 A/V; 1.5 is below either bound, 6 well above.
    grid = im.Grid(L=2e-6)
    for kp, stable in ((1.5, False), (6.0, True)):
        model = inv.with_pll(20.0).replace(dc_link=im.DCLink(C=10e-3, kp=kp, ki=20.0,
                                                             source="current"))
        op = operating_point([(model, 1)], grid)
        ss = pll_statespace(model, op, "pade6")
        assert bool(np.all(ss.eigenvalues().real < 0)) == stable
        # the dq criterion counts those open-loop poles and agrees with the closed loop
        v = dq_verdict([(model, 1)], grid)
        p = criteria.is_stable([(model, 1)], grid, method="poles", delay="pade6")
        assert v.stable == p.stable == stable


def test_bridge_power_is_the_ports_and_the_filters_stored_energy(inv):
    """dP_b = dP_port + s dW (energy balance of the lossless filter), W = 0.75 (L1 |i1|^2
    + Cf |uc|^2 + L2' |i|^2), against the rows from the filter's voltage and current
    equations; at s = 0 the port's rows [U, 0] and I0."""
    from impedance.dq_model import bridge_power_rows, filter_steady_state
    model = inv.with_pll(20.0).replace(Q=-120e3)
    pt = operating_point([(model, 10)], im.Grid(L=10e-6))[0]
    s = 2j * np.pi * np.array([0.0, 3.0, 40.0, 700.0])
    a, b = bridge_power_rows(model, pt, s)
    assert np.allclose(a[0], [pt.U, 0.0], atol=1e-9 * pt.U)
    assert np.allclose(b[0], [pt.current.real, pt.current.imag], atol=1e-9 * abs(pt.current))
    uc0, i10, _ = filter_steady_state(model, pt)
    w1, L2p = 2 * np.pi * pt.f1, model.L2 + model.LT
    J = np.array([[0.0, -1.0], [1.0, 0.0]])
    vec = lambda z: np.array([z.real, z.imag])                            # noqa: E731
    rng = np.random.default_rng(16)
    for k, sk in enumerate(s):
        di, dv = rng.normal(size=2), rng.normal(size=2)
        duc = dv + L2p * (sk * np.eye(2) + w1 * J) @ di
        di1 = di + model.Cf * (sk * np.eye(2) + w1 * J) @ duc
        dW = 1.5 * (model.L1 * vec(i10) @ di1 + model.Cf * vec(uc0) @ duc
                    + L2p * vec(pt.current) @ di)
        port = pt.U * di[0] + vec(pt.current) @ dv
        assert a[k] @ di + b[k] @ dv == pytest.approx(port + sk * dW / 1.5, rel=1e-12)


def _linearised_simulator_equations(model, pt, f):
    """Y = -di/dv on a stiff bus from the equations of
    :mod:`impedance.timedomain.grid_following` (its module docstring) written out here
    in the frame rotating at w1, linearised by central differences about the
    simulator's own steady state, the delay exp(-s Td) closed exactly."""
    from impedance.timedomain.controllers import pll_error
    from impedance.timedomain.grid_following import steady_reference
    dc, pll = model.dc_link, model.pll
    w1, L2p = 2 * np.pi * pt.f1, model.L2 + model.LT
    U = complex(pt.U)
    Istar, X, W = steady_reference(model, complex(pt.current), U, f1=pt.f1)
    vt = (model.L2 * U + model.LT * X[1]) / L2p
    phi_pll = np.angle(vt) if pll.measure == "terminal" else 0.0
    Vref, a1, a2 = model.Vdc, 2 * pll.damping * pll.omega_n, pll.omega_n ** 2

    def rhs(z, u):                  # z: i1, uc, i2, p1, p2 (re, im), phi, xi, vdc, zeta
        i1, uc, i2, p1, p2 = z[0:10:2] + 1j * z[1:10:2]
        phi, xi, vdc, zeta = z[10:]
        vinv, v = u[0] + 1j * u[1], u[2] + 1j * u[3]
        istar = np.exp(1j * phi) * (Istar * np.exp(-1j * phi_pll) + dc.kp * (vdc - Vref) + zeta)
        e = istar - i2
        vm = (model.L2 * v + model.LT * uc) / L2p if pll.measure == "terminal" else v
        epll = pll_error(vm, 1.0, phi)
        d = np.array([(vinv - uc) / model.L1, (i1 - i2) / model.Cf, (uc - v) / L2p,
                      model.omega_0 * p2, -model.omega_0 * p1 - 2 * model.omega_i * p2 + e])
        d -= 1j * w1 * np.array([i1, uc, i2, p1, p2])
        cmd = model.kpwm * (model.kp * e + 2 * model.kr * model.omega_i * p2
                            - model.kd * (i1 - i2))
        ppv = pt.power.real * (1.0 if dc.source == "power" else vdc / Vref)
        dvdc = (ppv - 1.5 * (vinv * np.conj(i1)).real) / (dc.C * vdc)      # the bridge's power
        out = np.concatenate([np.column_stack([d.real, d.imag]).ravel(),
                              [a1 * epll + xi, a2 * epll, dvdc, dc.ki * (vdc - Vref)]])
        return out, np.array([cmd.real, cmd.imag, i2.real, i2.imag])

    z0 = np.concatenate([np.column_stack([X.real, X.imag]).ravel(), [phi_pll, 0.0, Vref, 0.0]])
    vinv0 = W * np.exp(-1j * w1 * model.Td)
    u0 = np.array([vinv0.real, vinv0.imag, U.real, U.imag])
    assert np.abs(rhs(z0, u0)[0][:10]).max() < 1e-9 * np.abs(W) / model.L1   # steady

    def jac(i):                     # d(rhs, outputs) / d(z or u), central differences
        x0 = (z0, u0)[i]
        cols = []
        for j in range(x0.size):
            step = 1e-6 * (abs(x0[j]) + 1.0)
            lo, hi = [z0.copy(), u0.copy()], [z0.copy(), u0.copy()]
            lo[i][j] -= step
            hi[i][j] += step
            cols.append((np.concatenate(rhs(*hi)) - np.concatenate(rhs(*lo))) / (2 * step))
        return np.array(cols).T

    nz = z0.size
    Jz, Ju = jac(0), jac(1)
    A, C = Jz[:nz], Jz[nz:]
    Bvinv, Bv, Dv = Ju[:nz, :2], Ju[:nz, 2:], Ju[nz:, 2:]
    c, s_ = np.cos(w1 * model.Td), np.sin(w1 * model.Td)
    R = np.array([[c, s_], [-s_, c]])                    # e^{-j w1 Td}: the stationary delay
    Y = []
    for fk in f:
        s = 2j * np.pi * fk
        Dl = np.exp(-s * model.Td) * R                   # vinv = Dl cmd
        M = s * np.eye(nz) - A - Bvinv @ Dl @ C[:2]
        dz = np.linalg.solve(M, Bvinv @ Dl @ Dv[:2] + Bv)
        Y.append(-(C[2:] @ dz + Dv[2:]))
    return np.array(Y)


@pytest.mark.parametrize("measure, source, Q", [("bus", "power", 0.0),
                                                ("terminal", "power", 0.0),
                                                ("terminal", "current", -100e3)])
def test_dclink_analytic_equals_linearised_simulator_equations(inv, measure, source, Q):
    """Issue 16: with the PLL at the terminal the dc loop's reference lies on the PLL's
    d-axis, turned by the terminal voltage's angle from the port voltage, and the dc
    link sees the power the bridge delivers, 1.5 Re(v_inv conj(i1)) (dq_model, step 7).
    With the reference on the port's d-axis the model differed from the simulation by
    1.7 % at 20 Hz (mostly Y_qd); this third derivation, fast, finds that too."""
    model = inv.with_pll(20.0, measure=measure).replace(
        dc_link=im.DCLink(**DC, source=source), Q=Q)
    pt = operating_point([(model, 10)], im.Grid(L=10e-6))[0]
    assert pt.angle == 0.0                       # the class frame is the helper's bus frame
    f = np.array([2.0, 20.0, 100.0, 300.0])
    Yl = _linearised_simulator_equations(model, pt, f)
    Ya = im.dq_admittance(model, f, pt)
    assert (np.abs(Yl - Ya).max(axis=(1, 2)) / np.abs(Ya).max(axis=(1, 2))).max() < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("measure", ["bus", "terminal"])
def test_dclink_simulation_matches_analytic(inv, measure):
    """Issue 16: the nonlinear simulation against the analytic model, the PLL on the port
    or at the terminal (3.0e-4 and 2.9e-4, measured; the terminal case was 1.7 % while
    the dc loop's reference sat on the port's d-axis in the model)."""
    model = inv.with_pll(20.0, measure=measure).replace(dc_link=im.DCLink(**DC))
    op = operating_point([(model, 10)], im.Grid(L=10e-6))
    f = np.array([20.0, 100.0, 300.0])
    Ys = dq_frequency_scan(model, op, f, settle=0.2)
    Ya = im.dq_admittance(model, f, op)
    assert (np.abs(Ys - Ya).max(axis=(1, 2)) / np.abs(Ya).max(axis=(1, 2))).max() < 1e-3
