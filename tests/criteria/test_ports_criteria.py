"""Criteria consume the Port protocol (issue 9): model classes as ports, Network grids."""

import numpy as np
import pytest

from criteria import generalized_nyquist, is_stable
from impedance import Grid, Inverter, Network
from impedance.ports import InverterPort


@pytest.fixture
def inv():
    return Inverter.paper().with_delay(75e-6)


def test_inverter_port_is_the_inverter(inv):
    grid = Grid(L=38e-6)
    for n in (10, 30):
        a = is_stable([(inv, n)], grid)
        b = is_stable([(InverterPort(inv), n)], grid)
        assert a.stable == b.stable
        assert a.encirclements == b.encirclements
        assert a.closest_approach == pytest.approx(b.closest_approach, rel=1e-12)


def test_network_of_a_grid_is_the_grid(inv):
    # one series R-L branch: the same impedance, hence the same verdict and count
    grid = Grid(L=38e-6, R=1e-3)
    net = Network.from_grid(grid)
    for n in (5, 18, 40):
        a, b = is_stable([(inv, n)], grid), is_stable([(inv, n)], net)
        assert (a.stable, a.encirclements) == (b.stable, b.encirclements)
        g = generalized_nyquist([(inv, n)], net)
        assert g.stable == a.stable


def test_poles_and_sampled_need_models(inv):
    net = Network.from_grid(Grid(L=38e-6))
    for method in ("poles", "sampled"):
        with pytest.raises(ValueError, match="needs model inverters .* on a Grid"):
            is_stable([(inv, 3)], net, method=method, delay="pade2" if method == "poles" else "exact")


def test_bad_class_and_grid(inv):
    with pytest.raises(ValueError, match="must be an Inverter or a Port"):
        is_stable([("75us", 3)], Grid(L=38e-6))
    with pytest.raises(ValueError, match="grid must be a Grid, a Network or a Port"):
        is_stable([(inv, 3)], 38e-6)


# -- validation (issue 9) ------------------------------------------------------
from criteria import critical_counts  # noqa: E402
from impedance import Scan  # noqa: E402
from impedance.ports import DQPort  # noqa: E402
from studies.problems import paper_problems  # noqa: E402
from tests.references import lcl as ref  # noqa: E402

CAL = Grid(L=38e-6, R=0.0)
# dense around the upper boundaries' crossing (60-70 Hz), log-spaced elsewhere
F_SCAN = np.unique(np.concatenate([np.geomspace(1, 1e4, 4000), np.linspace(60, 70, 8001)]))
F_DQ = np.unique(np.concatenate([np.geomspace(1, 1e4, 4000), np.linspace(10, 20, 8001),
                                 np.linspace(110, 120, 8001)]))
PROBLEMS = paper_problems(Inverter.paper(), include_zero_delay=False)[::5]   # II, III, IV cases


def _near(counts):
    return sorted({n for c in counts for n in range(int(np.floor(c)) - 1, int(np.ceil(c)) + 2)
                   if n >= 1})


@pytest.mark.parametrize("problem, frame", [
    pytest.param(p, frame, id=f"{p.table}-{p.case}-{p.added.Td * 1e6:g}us-{frame}",
                 marks=[pytest.mark.slow] if frame == "dq" and p.table != "II" else [])
    for p in PROBLEMS for frame in ("siso", "dq")])   # dq beyond Table II: ~4 s each, slow
def test_scanned_classes_give_the_model_verdicts_near_each_boundary(problem, frame):
    """Scan.from_model of every class: at each integer count within one of a boundary
    (boundaries of the model, criteria.critical_counts) the scan's verdict is the
    model's. The scan may say "undecided" (never the wrong verdict) only within
    0.05 inverters of a boundary, where the locus passes -1 closer than the samples
    resolve."""
    f = F_SCAN if frame == "siso" else F_DQ
    b = critical_counts(list(problem.base), problem.added, CAL)
    grid = CAL if frame == "siso" else Scan.from_model(CAL, f, frame="dq")
    scans = {}
    for n in _near(b.counts):
        pop = list(problem.base) + [(problem.added, n)]
        model = is_stable(pop, CAL)
        spop = [(scans.setdefault(inv, Scan.from_model(inv, f, frame=frame)), k) for inv, k in pop]
        v = is_stable(spop, grid)
        assert v.frame == frame
        if v.decided:
            assert v.stable == model.stable, (n, b.counts)
        else:
            assert min(abs(n - c) for c in b.counts) < 0.05, (n, b.counts, v.ambiguous)


def _reference_stable(inv, N, L, k, f1=50.0):
    """Closed-loop poles of N inverters on a series-compensated line L, C (Pade-2 delay),
    from the independent circuit model of tests/references/lcl.py: the common
    mode sees (L2 + LT + N L) di2/dt = uc - vc, C dvc/dt = N i2 (the differential modes
    are the inverter alone, stable here)."""
    TAU = ref.TAU
    A = ref.closed_loop_matrix(inv, "pade2")
    n = A.shape[0]
    B = np.zeros((n + 1, n + 1))
    B[:n, :n] = A
    Lt = inv.L2 + inv.LT + N * L
    C = 1.0 / (k * (2 * np.pi * f1) ** 2 * L)
    B[2, :] = 0.0
    B[2, 1], B[2, n], B[n, 2] = TAU / Lt, -TAU / Lt, TAU * N / C
    return bool(np.all(np.linalg.eigvals(B).real < 0))


@pytest.mark.parametrize("N", [20, 800])
def test_series_compensation_sweep_matches_closed_loop_poles(N):
    inv = Inverter.paper().with_delay(75e-6)
    ks = np.linspace(0.02, 0.5, 13)
    nyq = [is_stable([(inv, N)], Network(50.0).line(L=38e-6, compensation=k), delay="pade2").stable
           for k in ks]
    poles = [_reference_stable(inv, N, 38e-6, k) for k in ks]
    assert nyq == poles
    assert len(set(poles)) == 2          # the verdict does change inside the sweep


def test_bad_scan_input():
    inv = Inverter.paper().with_delay(75e-6)
    with pytest.raises(ValueError, match="strictly increasing"):
        Scan([1.0, 3.0, 2.0], [1, 1, 1], "admittance", "siso")
    with pytest.raises(ValueError, match="strictly increasing"):
        Scan([1.0, 2.0, 2.0], [1, 1, 1], "admittance", "siso")
    with pytest.raises(ValueError, match="finite"):
        Scan([1.0, 2.0], [1, np.nan], "admittance", "siso")
    with pytest.raises(ValueError, match=r"shape \(2, 2, 2\)"):
        Scan([1.0, 2.0], [1, 2], "admittance", "dq")
    with pytest.raises(ValueError, match="the grid must be an impedance"):
        is_stable([(inv, 1)], DQPort(InverterPort(inv)))
    scan = Scan.from_model(inv, np.geomspace(10, 1e3, 100))
    with pytest.raises(ValueError, match="not covered"):
        is_stable([(scan, 1)], CAL, frequency=[1.0, 100.0])
