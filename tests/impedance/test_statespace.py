"""The circuit state space (impedance.statespace) against independent derivations:
closed-form Pade approximants, the characteristic polynomial and the equation matrix
of the circuit written out here, and the Norton model of eqs. 6-9."""

from math import factorial

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from impedance import Grid, Inverter, norton
from impedance.norton_model import characteristic, grid_impedance
from impedance.statespace import (count_family, delay_scan_eigenvalues, inverter_statespace,
                                  pade_realization, population_statespace, rational_delay_order)


@pytest.fixture
def paper():
    return Inverter.paper()


def _pade_closed_form(x, m):
    """(m, m) Pade approximant of exp(-x) from its textbook closed form."""
    num = sum(factorial(2 * m - k) * factorial(m) / (factorial(k) * factorial(m - k))
              * (-x) ** k for k in range(m + 1))
    den = sum(factorial(2 * m - k) * factorial(m) / (factorial(k) * factorial(m - k))
              * x ** k for k in range(m + 1))
    return num / den


def _match_error(a, b):
    """Largest relative distance after optimally pairing two sets of complex numbers."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    cost = np.abs(a[:, None] - b[None, :]) / np.maximum(np.abs(a[:, None]), 1.0)
    r, c = scipy.optimize.linear_sum_assignment(cost)
    return cost[r, c].max()


@pytest.mark.parametrize("m", range(1, 7))
def test_pade_realization_is_the_pade_approximant_and_balanced(m):
    A, B, C, D = pade_realization(m)
    x = np.array([0.1j, 1j, 3j, 10j, 50j, 0.5 + 2j, -1 + 0.3j])
    P = np.array([C @ np.linalg.solve(xi * np.eye(m) - A, B) + D for xi in x])
    np.testing.assert_allclose(P, _pade_closed_form(x, m), rtol=1e-12, atol=1e-13)
    Wc = scipy.linalg.solve_continuous_lyapunov(A, -np.outer(B, B))
    Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -np.outer(C, C))
    np.testing.assert_allclose(Wc, np.eye(m), atol=1e-10)   # all-pass: Hankel values 1
    np.testing.assert_allclose(Wo, np.eye(m), atol=1e-10)
    assert np.abs(A).max() < 30                               # sane numbers


def test_pade_realization_rejects_bad_order():
    with pytest.raises(ValueError, match="order"):
        pade_realization(7)


def _char_poly_scaled(inv, w):
    """Characteristic polynomial of the inverter alone, pade2, in x = s/w (ascending).

    From the circuit: L1 s i1 = v - uc, Cf s uc = i1 - i2, L2' s i2 = uc (stiff bus),
    v = kpwm P(s Td) (Gc (0 - i2) - kd Cf s uc), Gc = kp + 2 kr wi s / r(s),
    r = s^2 + 2 wi s + w0^2, P = (12 - 6 y + y^2)/(12 + 6 y + y^2), y = s Td.
    Eliminating i1 = Cf s uc + i2 and uc = L2' s i2:
    den_P r [L1 L2' Cf s^3 + (L1 + L2') s] + kpwm num_P [kd L2' Cf s^2 r + kp r + 2 kr wi s] = 0.
    """
    P = np.polynomial.Polynomial
    s = P([0, w])
    L2 = inv.L2 + inv.LT
    y = inv.Td * s
    numP, denP = 12 - 6 * y + y**2, 12 + 6 * y + y**2
    r = s**2 + 2 * inv.omega_i * s + inv.omega_0**2
    q = denP * r * (inv.L1 * L2 * inv.Cf * s**3 + (inv.L1 + L2) * s) \
        + inv.kpwm * numP * (inv.kd * L2 * inv.Cf * s**2 * r + inv.kp * r
                             + 2 * inv.kr * inv.omega_i * s)
    return q


@pytest.mark.parametrize("LT", [0.0, 20e-6])
def test_inverter_eigenvalues_are_the_characteristic_roots(paper, LT):
    inv = paper.replace(LT=LT)
    ss = inverter_statespace(inv, "pade2")
    ev = ss.eigenvalues()
    assert ev.size == 7
    w = 2 * np.pi * 3e3
    roots = w * _char_poly_scaled(inv, w).roots()
    assert _match_error(ev, roots) < 1e-9
    # and impedance.norton_model.characteristic vanishes there: its Newton step is a tiny fraction of |p|
    h = 1e-6 * np.abs(ev)
    c0 = characteristic(inv, ev, "pade2")
    dc = (characteristic(inv, ev + h, "pade2") - characteristic(inv, ev - h, "pade2")) / (2 * h)
    assert np.max(np.abs(c0 / dc) / np.abs(ev)) < 1e-10


def test_inverter_eigenvalues_make_the_circuit_singular(paper):
    """At each eigenvalue the circuit's own equation matrix is singular."""
    inv = paper.replace(LT=10e-6, Td=80e-6)
    L2 = inv.L2 + inv.LT
    for lam in inverter_statespace(inv, "pade2").eigenvalues():
        s, y = lam, lam * inv.Td
        r = s**2 + 2 * inv.omega_i * s + inv.omega_0**2
        # unknowns I1, Uc, I2, W, V (stiff bus, no reference)
        M = np.array([
            [inv.L1 * s, 1, 0, 0, -1],                               # L1 s I1 = V - Uc
            [-1, inv.Cf * s, 1, 0, 0],                               # Cf s Uc = I1 - I2
            [0, -1, L2 * s, 0, 0],                                   # L2' s I2 = Uc
            [inv.kpwm * inv.kd * r, 0,                               # r W = kpwm(-(kp r + 2kr wi s) I2
             inv.kpwm * (inv.kp * r + 2 * inv.kr * inv.omega_i * s - inv.kd * r), r, 0],
            [0, 0, 0, -(12 - 6 * y + y**2), 12 + 6 * y + y**2],      # den_P V = num_P W
        ], dtype=complex)                                            #   - kd r (I1 - I2))
        M /= np.linalg.norm(M, axis=1, keepdims=True)
        M /= np.linalg.norm(M, axis=0, keepdims=True)
        sv = np.linalg.svd(M, compute_uv=False)
        assert sv[-1] / sv[0] < 1e-9, lam


@pytest.mark.parametrize("delay", ["pade1", "pade2", "pade4", "pade6"])
@pytest.mark.parametrize("Td", [0.0, 75e-6])
def test_inverter_transfer_is_the_norton_model(paper, delay, Td):
    inv = paper.replace(LT=15e-6, Td=Td)
    ss = inverter_statespace(inv, delay)
    assert ss.order == 5 + (int(delay[4:]) if Td > 0 else 0)
    s = 2j * np.pi * np.array([10.0, 50.0, 200.0, 1e3, 3e3, 1e4, 5e4])
    G = ss.transfer(s)
    nt = norton(inv, s, delay)
    np.testing.assert_allclose(G[:, 0, 0], -nt.Y_pv, rtol=1e-9)   # i2 = -Y_pv u_bus
    np.testing.assert_allclose(G[:, 0, 1], nt.H_pv, rtol=1e-9)    # i2 = H_pv i_ref


def test_population_transfer_verifies_the_bus_elimination(paper):
    """u_bus (1 + L sum N/L2') = u_g + sum N (R i2 + L uc/L2'), checked against
    i2_k = H_k i_ref_k - Y_k u_bus, u_bus = u_g + Z_g i_g, i_g = sum N_k i2_k."""
    pop = [(paper.replace(LT=20e-6), 7.0), (paper.replace(Td=60e-6, L1=120e-6, kd=0.002), 3.5)]
    grid = Grid(L=30e-6, R=0.01)
    ss = population_statespace(pop, grid, "pade3")
    s = 2j * np.pi * np.array([20.0, 50.0, 300.0, 2e3, 8e3])
    G = ss.transfer(s)
    nt = [norton(inv, s, "pade3") for inv, _ in pop]
    Zg = grid_impedance(grid, s)
    Ysum = sum(N * n.Y_pv for (_, N), n in zip(pop, nt))
    den = 1 + Zg * Ysum
    assert ss.input_names == ("u_g", "i_ref[0]", "i_ref[1]")
    assert ss.output_names == ("i2[0]", "i2[1]", "i_g", "u_bus")
    for k in range(2):
        np.testing.assert_allclose(G[:, k, 0], -nt[k].Y_pv / den, rtol=1e-9)
        for j in range(2):
            u_bus = Zg * pop[j][1] * nt[j].H_pv / den
            expect = (k == j) * nt[j].H_pv - nt[k].Y_pv * u_bus
            np.testing.assert_allclose(G[:, k, 1 + j], expect, rtol=1e-9)
    np.testing.assert_allclose(G[:, 3, 0], 1 / den, rtol=1e-9)
    np.testing.assert_allclose(G[:, 2, 0], -Ysum / den, rtol=1e-9)


def test_population_transfer_with_feeders_verifies_the_terminal_elimination(paper):
    """Class k behind a shared feeder Z_f,k: N_k i2_k = -N_k Y_k/(1 + N_k Y_k Z_f,k) u_bus
    (Norton model, the feeder carrying the class's summed current), u_bus = u_g + Z_g i_g."""
    pop = [(paper.replace(LT=20e-6), 7.0), (paper.replace(Td=60e-6, L1=120e-6, kd=0.002), 3.5)]
    grid = Grid(L=30e-6, R=0.01)
    fd = [Grid(L=8e-6, R=2e-3), None]
    ss = population_statespace(pop, grid, "pade3", feeders=fd)
    s = 2j * np.pi * np.array([20.0, 50.0, 300.0, 2e3, 8e3])
    G = ss.transfer(s)
    Y = [norton(inv, s, "pade3").Y_pv for inv, _ in pop]
    Zf = [grid_impedance(f, s) if f else 0.0 for f in fd]
    Zg = grid_impedance(grid, s)
    load = [N * y / (1 + N * y * z) for (_, N), y, z in zip(pop, Y, Zf)]   # per class at the bus
    den = 1 + Zg * sum(load)
    np.testing.assert_allclose(G[:, 3, 0], 1 / den, rtol=1e-9)              # u_bus / u_g
    np.testing.assert_allclose(G[:, 2, 0], -sum(load) / den, rtol=1e-9)     # i_g / u_g
    for k, (_, N) in enumerate(pop):
        np.testing.assert_allclose(G[:, k, 0], -load[k] / N / den, rtol=1e-9)
    # other counts: matrix() and count_family() apply the feeders as a rebuild does
    fam = count_family(pop, grid, "pade3", index=0, feeders=fd)
    for N in [0.0, 0.4, 7.0, 300.0]:
        want = population_statespace([(pop[0][0], N), pop[1]], grid, "pade3", feeders=fd).A
        np.testing.assert_allclose(ss.matrix([N, 3.5]), want, atol=1e-14)
        np.testing.assert_allclose(fam.matrix(N), want, atol=1e-14)
    # a zero feeder is no feeder
    np.testing.assert_allclose(population_statespace(pop, grid, "pade3", feeders=[None, Grid(L=0.0)]).A,
                               population_statespace(pop, grid, "pade3").A, atol=0)
    with pytest.raises(ValueError, match="one Grid or None per class"):
        population_statespace(pop, grid, feeders=[None])
    with pytest.raises(ValueError, match=r"feeders\[1\] must be a Grid"):
        population_statespace(pop, grid, feeders=[None, 1e-6])


def test_si_model_is_the_same_system(paper):
    ss = population_statespace([(paper, 5.0), (paper.with_delay(60e-6), 2.0)],
                               Grid(38e-6, 0.005), "pade2")
    A, B, C, D = ss.si()
    ev = np.linalg.eigvals(A)
    assert _match_error(ev, ss.eigenvalues()) < 1e-8
    s = 2j * np.pi * 700.0
    G = C @ np.linalg.solve(s * np.eye(ss.order) - A, B) + D
    np.testing.assert_allclose(G, ss.transfer(s), rtol=1e-8)


def test_matrix_for_other_counts_and_count_family(paper):
    pop = [(paper, 4.0), (paper.with_delay(82.5e-6), 0.0)]
    grid = Grid(38e-6, 0.002)
    ss = population_statespace(pop, grid)
    fam = count_family(pop, grid, index=1)
    for N in [0.0, 0.3, 17.0, 900.0]:
        ref = population_statespace([(paper, 4.0), (paper.with_delay(82.5e-6), N)], grid)
        np.testing.assert_allclose(ss.matrix([4.0, N]), ref.A, atol=1e-14)
        np.testing.assert_allclose(fam.matrix(N), ref.A, atol=1e-14)
    with pytest.raises(ValueError, match="count"):
        fam.matrix(-1.0)
    with pytest.raises(ValueError, match="counts"):
        ss.matrix([1.0])
    # matrices() builds the same matrices at once (to the bit), with a feeder too
    counts = [0.0, 0.3, 17.0, 900.0, 1e-3]
    feeder = count_family(pop, grid, index=1, feeders=[None, Grid(L=8e-6, R=2e-3)])
    for f in (fam, feeder):
        assert np.array_equal(f.matrices(counts), np.stack([f.matrix(N) for N in counts]))
    for bad in ([1.0, -1.0], [np.nan]):
        with pytest.raises(ValueError, match="count must be finite and non-negative"):
            fam.matrices(bad)
    with pytest.raises(ValueError, match="index"):
        count_family(pop, grid, index=2)


def test_scaled_matrix_is_well_conditioned(paper):
    """Per-unit scaling keeps the entries of order one even at 1000 inverters."""
    ss = population_statespace([(paper, 1000.0)], Grid(38e-6))
    assert np.abs(ss.A).max() < 20
    assert np.abs(ss.A[ss.A != 0]).min() > 1e-5


def test_exact_delay_is_refused_with_the_pade_names(paper):
    with pytest.raises(ValueError, match="pade1.*pade6"):
        inverter_statespace(paper, "exact")
    with pytest.raises(ValueError, match="rational"):
        population_statespace([(paper, 1.0)], Grid(38e-6), "exact")
    with pytest.raises(ValueError, match="delay"):
        rational_delay_order("pade9")


@pytest.mark.parametrize("bad", [[(None, 1)], [(Inverter.paper(), -1)],
                                 [(Inverter.paper(), float("nan"))], [], [(Inverter.paper(),)]])
def test_population_statespace_rejects_bad_populations(bad):
    with pytest.raises(ValueError, match="population"):
        population_statespace(bad, Grid(38e-6))


def test_population_statespace_rejects_bad_grid(paper):
    with pytest.raises(ValueError, match="grid"):
        population_statespace([(paper, 1.0)], 38e-6)


@pytest.mark.parametrize("delay", ["pade1", "pade2", "pade4"])
def test_delay_scan_equals_one_model_per_delay(paper, delay):
    """The batched scan over Td (one block, broadcast) gives the poles of the model built
    for each delay alone, and refuses a delay that is not positive, naming it."""
    Td = np.array([1e-6, 30e-6, 86e-6, 150e-6, 1e-3])
    P = delay_scan_eigenvalues(paper.replace(LT=5e-6), delay, Td)
    assert P.shape == (Td.size, 5 + rational_delay_order(delay))
    for T, p in zip(Td, P):
        ss = inverter_statespace(paper.replace(LT=5e-6).with_delay(T), delay)
        ref = ss.omega_ref * scipy.linalg.eigvals(ss.A)
        assert _match_error(p, ref) < 1e-10
    with pytest.raises(ValueError, match=r"Td must hold positive finite delays \[s\], got \[0.0"):
        delay_scan_eigenvalues(paper, delay, [0.0, 1e-4])
