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
    assert main(["reproduce", "--output", str(out), "--jobs", "2"]) == 0   # drawn in workers
    figs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert "fig04_delay_locus.png" in figs and "hosting_chart.png" in figs
    assert sum(f.startswith("locus_") for f in figs) >= 8
    assert sum(f.startswith("waveforms_") for f in figs) >= 8
    report = (out / "report.md").read_text()
    for f in figs:
        assert f"figures/{f}" in report
    # each figure's text is said once: a short alt text, then the caption
    import re
    for alt, name in re.findall(r"!\[([^\]]*)\]\(figures/([^)]+)\)", report):
        i = report.index(f"](figures/{name})")
        caption = report[i:].split("\n\n")[1]
        assert caption.startswith("*") and caption.strip("*") != alt
        assert report.count(caption.strip("*")) == 1, name
    # the note on dashes once, before the three tables
    assert report.count("A dash (—) means no value") == 1
    # the upper-boundary fit: the reason before the count
    upper = next(ln for ln in report.splitlines() if ln.startswith("- upper boundaries, ±1:"))
    assert upper.index("second slow mode") < upper.index("within 5 %")
    timings = next(ln for ln in report.splitlines() if ln.startswith("Timings [s]:"))
    assert "figures " in timings and "figures_cpu " in timings
    # the design map has no cell unstable from one inverter on: its caption speaks of no hatching
    assert "hatched" not in report.split("design_td_ssc.png)")[1].split("\n\n")[1]
    ds = open_archive(out / "archives" / "boundaries.nc")
    assert "calibrated:sampled:exact" in list(ds.variant.values)
    h = open_archive(out / "archives" / "hosting.nc")
    assert h["Td"].attrs["units"] == "s"
    # issue 16: a short grid-forming section, its two figures, its archive, and the pointer
    # to the whole study
    section = report.split("## Grid-forming units beside the grid-following plant")[1]
    section = section.split("\n## ")[0]
    assert "`pvhosting gfm`" in section and "smallest M for 5" in section
    assert "figures/gfm_hosting.png" in section and "figures/gfm_power_loop.png" in section
    assert "| 100 | 15 |" in section and "unstable on" in section
    assert "gfm " in timings
    g = open_archive(out / "archives" / "gfm.nc")
    assert g.attrs["pvhosting_kind"] == "grid_forming_hosting"
    assert g["hosting_count"].shape == (1, 2, 3) and g["Ssc"].attrs["units"] == "VA"
    assert "`archives/gfm.nc`" in report


def test_nyquist_verdicts_read_from_boundaries_equal_judged_ones():
    from criteria import is_stable
    from studies.simulate import _stable_by_boundaries
    grid = Grid(L=38e-6)
    for p in paper_problems(Inverter.paper(), include_zero_delay=False)[::4]:
        b = critical_counts(p.base, p.added, grid)
        for n in sorted({1, 2, 5} | {int(c) + d for c in b.counts for d in (0, 1)}):
            got = _stable_by_boundaries(b, float(n))
            if got is not None:
                assert got == is_stable(list(p.base) + [(p.added, float(n))], grid).stable, (p, n)
