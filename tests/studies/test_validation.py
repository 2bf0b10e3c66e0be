"""Time-domain validation next to the sampled boundaries, and the full
reproduction with its figures."""

import numpy as np
import pytest

import criteria.sampled
import impedance.sampled

from criteria import critical_counts
from impedance import Grid, Inverter, open_archive
from studies.cli import main
from studies.problems import paper_problems
from studies.simulate import boundary_neighbours, validation_study

GRID = Grid(L=38e-6)


def test_validation_rows_match_eigenvalues_at_the_lower_boundary():
    p = [q for q in paper_problems(Inverter.paper()) if q.table == "II" and q.added.Td == 75e-6][0]
    b = critical_counts(p.base, p.added, GRID, method="sampled")
    rows, kept = validation_study([p], [b], GRID, Ts=50e-6, duration=2.0, keep={0})
    assert [r.count for r in rows][:2] == [int(np.floor(b[0])), int(np.ceil(b[0]))]
    lower = [r for r in rows if r.bound == "lower"]
    assert [r.sampled_stable for r in lower] == [True, False]
    for r in lower:
        assert r.rate_error < 0.05                       # simulated vs ln|z|/Ts
        assert r.simulated_stable == r.sampled_stable
    assert all(r.map_agrees for r in rows)               # independent map vs verdict
    far = [r for r in rows if r.offset != "±1"]
    assert len(far) == 2 and [r.simulated_stable for r in far] == [False, True]
    assert len(kept) == len(rows)


@pytest.fixture
def kd_off_by_3_percent_in_the_sampled_model(monkeypatch):
    """kd 3 % too large inside impedance.sampled only (the verdict path)."""
    original = impedance.sampled._parts

    def parts(classes, grid, Ts, method, exo):
        wrong = tuple((inv.replace(kd=1.03 * inv.kd), n) for inv, n in classes)
        return original(wrong, grid, Ts, method, exo)
    criteria.sampled._alone_cached.cache_clear()
    monkeypatch.setattr(impedance.sampled, "_parts", parts)
    yield
    criteria.sampled._alone_cached.cache_clear()


def _rows_near_the_lower_boundary():
    p = [q for q in paper_problems(Inverter.paper()) if q.table == "II" and q.added.Td == 75e-6][0]
    b = critical_counts(p.base, p.added, GRID, method="nyquist")   # not the sampled model
    rows, _ = validation_study([p], [b], GRID, Ts=50e-6, duration=0.5)
    return [r for r in rows if r.bound == "lower"]


def test_validation_is_independent_of_the_sampled_model():
    rows = _rows_near_the_lower_boundary()
    assert rows and all(r.map_agrees for r in rows)
    assert all(r.rate_error < 0.05 for r in rows)


def test_validation_fails_when_the_sampled_model_has_a_wrong_kd(
        kd_off_by_3_percent_in_the_sampled_model):
    rows = _rows_near_the_lower_boundary()
    assert rows and not any(r.map_agrees for r in rows)
    assert not all(r.rate_error < 0.05 for r in rows)


def test_boundary_neighbours():
    from criteria import Boundaries
    b = Boundaries(counts=(19.9, 700.0), frequencies=(235.0, 64.0), stable_at_start=True,
                   candidates=(19.9, 700.0), method="sampled", delay="exact", n_max=2000)
    got = [(name, n, off) for name, _, n, off in boundary_neighbours(b)]
    assert got == [("lower", 19, "±1"), ("lower", 20, "±1"), ("upper", 700, "±1"),
                   ("upper", 701, "±1"), ("upper", 644, "±8%"), ("upper", 756, "±8%")]


@pytest.mark.slow
def test_full_reproduction_writes_figures_and_archives(tmp_path):
    out = tmp_path / "results"
    assert main(["reproduce", "--output", str(out)]) == 0
    figs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert "fig04_delay_locus.png" in figs and "hosting_chart.png" in figs
    assert sum(f.startswith("locus_") for f in figs) >= 8
    assert sum(f.startswith("waveforms_") for f in figs) >= 8
    report = (out / "report.md").read_text()
    for f in figs:
        assert f"figures/{f}" in report
    ds = open_archive(out / "archives" / "boundaries.nc")
    assert "calibrated:sampled:exact" in list(ds.variant.values)
    h = open_archive(out / "archives" / "hosting.nc")
    assert h["Td"].attrs["units"] == "s"
