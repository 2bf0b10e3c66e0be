"""The reproduction against the paper's published numbers (data/paper_tables.csv)."""

import math

import numpy as np
import pytest

from studies.paper import Variant, comparison_rows, run_reproduction
from studies.problems import paper_problems, read_published
from impedance import Inverter

REF = Variant("calibrated", "nyquist", "exact")

# Cells that do not reproduce, with the reason (checked below, never skipped):
NOT_REPRODUCED = {
    ("II", "Td=0"): "no delay model is unstable at Td = 0 for any grid inductance "
                    "(see studies.paper.zero_delay_evidence)",
}


@pytest.fixture(scope="module")
def rep():
    return run_reproduction(variants=[REF, Variant("calibrated", "nyquist", "pade2")],
                            grid_forming=False)


def test_published_table_is_complete():
    rows = read_published()
    assert len(rows) == 24
    assert sum(r["table"] == "II" for r in rows) == 4
    assert len(paper_problems(Inverter.paper(), include_zero_delay=False)) == 23


@pytest.mark.slow                     # the module's reproduction takes ~9 s
def test_every_cell_within_one_inverter_except_listed(rep):
    for row in comparison_rows(rep):
        key = (row["table"], row["case"])
        if key in NOT_REPRODUCED:
            assert math.isnan(row[REF.key]), f"{key} now reproduces: update NOT_REPRODUCED"
            continue
        assert abs(row[REF.key] - row["paper"]) <= 1.0, row


@pytest.mark.slow                     # the module's reproduction takes ~9 s
def test_calibration_uses_table_ii_only_and_is_physical(rep):
    cal = rep.calibration
    assert all("Table II" in label for label in cal.problems)
    assert 20e-6 < cal.grid.L < 60e-6 and cal.grid.R == 0
    assert cal.rms_error < 0.5
    # the resistance the data supports is negligible against the 50 Hz reactance
    assert rep.calibration_R.grid.R < 1e-3 * 2 * np.pi * 50 * rep.calibration_R.grid.L


@pytest.mark.slow                     # the module's reproduction takes ~9 s
def test_delay_limit_near_eq11(rep):
    exact = rep.delay_limits["nyquist:exact"]
    # eq. 11 prints 85.5 us; the reference circuit gives 85.916 us at 3304.2 Hz
    # (tests/criteria/test_pins.py)
    assert exact.Td == pytest.approx(85.916e-6, abs=0.01e-6)
    assert exact.frequency == pytest.approx(3304.2, abs=1.0)


@pytest.mark.slow                     # the module's reproduction takes ~9 s
def test_zero_delay_row_has_no_instability(rep):
    z = rep.zero_delay
    assert np.all(z["boundaries_found"] == 0)
    assert np.all(z["mid_band_stable"])


@pytest.mark.slow                     # the module's reproduction takes ~9 s
def test_pade2_and_exact_agree_on_the_tables(rep):
    for row in comparison_rows(rep):
        if not math.isnan(row[REF.key]):
            assert abs(row[REF.key] - row["calibrated:nyquist:pade2"]) < 0.01


def test_second_process_results_travel_as_bytes():
    """What the second process computes comes back pickled and is unpickled in the
    calling thread: unpickled in the pool's own thread, a Dataset imported xarray there
    while the main thread imported it to write the archives (a _DeadlockError: five
    reproductions in six failed so once eq. 11 by poles took 0.03 s instead of 0.4)."""
    import concurrent.futures
    from studies.paper import _pickled, _unpickled
    from studies.render import process_context
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=process_context()) as pool:
        fut = pool.submit(_pickled, dict, a=np.arange(3.0), b="x")
        assert isinstance(fut.result(), bytes)
        out = _unpickled(fut)
    assert out["b"] == "x" and np.array_equal(out["a"], [0.0, 1.0, 2.0])


def test_settle_puts_the_deferred_validation_in_place_and_shuts_the_process_down(rep):
    """run_reproduction(defer=True) leaves the validation runs to the second process;
    settle() returns the reproduction with them, and shuts that process down (after an
    error, discard drops them without waiting)."""
    import concurrent.futures
    import dataclasses
    import pickle

    class Pool:
        down = None

        def shutdown(self, wait=True, cancel_futures=False):
            Pool.down = wait

    done = concurrent.futures.Future()
    done.set_result(pickle.dumps((["row"], 1.5)))        # as studies.paper._pickled sends it
    deferred = dataclasses.replace(rep, validation=[], pending={"validation": done, "pool": Pool()},
                                   timings=dict(rep.timings))
    settled = deferred.settle()
    assert settled.validation == ["row"] and settled.timings["validation"] == 1.5
    assert not settled.pending and not deferred.pending and Pool.down is True
    assert settled.settle() is settled                  # nothing pending: itself
    dropped = dataclasses.replace(rep, validation=[], pending={"validation": concurrent.futures.Future(),
                                                                "pool": Pool()}).settle(discard=True)
    assert dropped.validation == [] and Pool.down is False


def test_prepare_names_what_the_second_process_prepares():
    from studies.paper import run_reproduction
    with pytest.raises(ValueError, match="prepare must be None, 'archives' or 'figures'"):
        run_reproduction(prepare="everything")


def test_figure_data_holds_a_locus_per_drawn_case_and_the_curves_and_maps():
    """What a second process prepares for the figures (studies.atlas.figure_data): a root
    locus for every Table II delay and every case of Tables III and IV, the delay locus,
    the hosting curve and the design maps."""
    import numpy as np
    from impedance import Grid, Inverter
    from studies.atlas import figure_data, locus_problems
    from studies.problems import paper_problems
    inv, grid = Inverter.paper(), Grid(L=38.5e-6)
    problems = paper_problems(inv)
    data = figure_data(inv, grid, problems)
    shown = locus_problems(problems)
    assert sorted(data["loci"]) == shown and len(shown) == 8
    assert {(problems[i].table, problems[i].case) for i in shown} == \
        {(p.table, p.case) for p in problems if p.added.Td > 0}
    assert data["delay_locus"].shape[0] == 201 and data["hosting"].sizes["Td"] == 36
    assert set(data["design"]) == {"td_ssc", "kd", "seconds", "axes"}
    assert np.isfinite(data["loci"][shown[0]].poles).all()
    ahead = figure_data(inv, grid, problems, datasets=False)      # as the second process
    assert set(ahead) == {"delay_locus", "loci"}
    np.testing.assert_array_equal(ahead["delay_locus"], data["delay_locus"])
