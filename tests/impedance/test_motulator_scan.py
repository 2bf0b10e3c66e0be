"""External check (issue 16, Validation): motulator's grid-forming converter.

The data in ``tests/data/motulator/`` were generated once by ``generate.py``
beside them (motulator 0.18.0, motulator-impedance 0.1.3, Python 3.12; see its
header): the dq output admittance of motulator's reference-feedforward
power-synchronisation example (L filter, T_s = 500 us, R_a = 1.2 Z_b, zero
power) measured by motulator's own simulation, and one time-domain simulation
of the same nonlinear model per grid inductance. Nothing here was computed by
this toolkit. The converter is unstable on a stiff bus and stabilised by grid
inductance; the scan states its two open-loop RHP poles (one growing
oscillation on the stiff bus, ``truth.csv`` at L_g = 0).

One scan serves every grid inductance: at zero power and a voltage reference
equal to the grid voltage the equilibrium is i = 0 with the PCC voltage equal
to the grid voltage, whatever L_g (generate.py), so the operating point does
not move with the grid strength.
"""

import csv
from pathlib import Path

import numpy as np
import pytest

from criteria import is_stable
from impedance import Grid, read_scan

DATA = Path(__file__).resolve().parents[1] / "data" / "motulator"


def _truth():
    with open(DATA / "truth.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    return [dict(L=float(r["L_g [H]"]), R=float(r["R_g [Ohm]"]), L_pu=float(r["L_g_pu"]),
                 stable={"yes": True, "no": False}[r["stable"]],
                 growth=float(r["growth_rate [1/s]"]), f_dq=float(r["f_osc_dq [Hz]"])) for r in rows]


TRUTH = _truth()
SCAN = read_scan(DATA / "scan.csv")


def _verdict(L, R=0.0):
    return is_stable([(SCAN, 1)], Grid(L=L, R=R))


def test_stored_data_are_what_generate_says():
    assert SCAN.kind == "admittance" and SCAN.frame == "dq" and SCAN.f1 == 50.0
    assert SCAN.open_loop_rhp_poles == 2
    assert SCAN.operating_point["P"] == 0.0
    assert SCAN.operating_point["U"] == pytest.approx(400 / np.sqrt(3))
    lo, hi = SCAN.band
    assert lo == pytest.approx(2.0) and hi == pytest.approx(900.0)
    # the truth brackets a boundary: unstable on a stiff bus, stable on weak grids
    stiff = [c for c in TRUTH if c["L"] == 0.0]
    assert len(stiff) == 1 and not stiff[0]["stable"]
    assert stiff[0]["growth"] > 0 and 200 < stiff[0]["f_dq"] < 450      # one fast oscillation
    assert TRUTH[-1]["stable"]
    assert all(np.diff([c["L"] for c in TRUTH]) > 0)
    # a single boundary: stable from the first stable case on
    flags = [c["stable"] for c in TRUTH]
    first = flags.index(True)
    assert all(flags[first:]) and not any(flags[:first])
    assert sum(p.stat().st_size for p in DATA.iterdir()) < 1_000_000


def test_scan_does_not_depend_on_the_impedance_it_was_measured_behind():
    """The same converter measured behind 0.6 L_b instead of 0.3 L_b."""
    check = read_scan(DATA / "scan_check.csv")
    Y = SCAN.at(check.frequency)
    scale = np.max(np.abs(Y), axis=(1, 2))
    diff = np.max(np.abs(check.values - Y), axis=(1, 2))
    low = check.frequency < 200.0
    assert np.all(diff[low] <= 0.01 * scale[low])
    # near the converter's own mode (414 Hz) the two measurements differ by about 7 %: the
    # scan is not quite independent of the grid there (sampled-data frequency coupling?)
    assert np.all(diff[~low] <= 0.10 * scale[~low])


#: Found when this check was first run: the scan's verdict turns stable at about 0.0495 L_b,
#: the time-domain simulations between 0.06 L_b (growing, +24.5 1/s) and 0.07 L_b. The two
#: unstable cases in between are judged stable: a real disagreement, kept visible (strict).
DISAGREE = "scan boundary ~0.0495 L_b below the time-domain one (0.06..0.07 L_b)"


def _case_param(c):
    marks = [pytest.mark.xfail(strict=True, reason=DISAGREE)] if 0.049 < c["L_pu"] < 0.07 else []
    return pytest.param(c, id=f"Lg{c['L_pu']:g}pu", marks=marks)


@pytest.mark.parametrize("case", [_case_param(c) for c in TRUTH if c["L"] > 0])
def test_verdict_from_scan_never_contradicts_time_domain(case):
    v = _verdict(case["L"], case["R"])
    assert v.stable is None or v.stable == case["stable"], (case, v.stable)


def test_verdicts_decide_away_from_the_boundary():
    """Not vacuous: cases well clear of the boundary are decided (and right)."""
    last_unstable = max(c["L"] for c in TRUTH if not c["stable"])
    first_stable = min(c["L"] for c in TRUTH if c["stable"])
    clear = [c for c in TRUTH if c["L"] > 0 and (c["L"] < 0.6 * last_unstable or c["L"] > 1.5 * first_stable)]
    assert len(clear) >= 5
    for c in clear:
        assert _verdict(c["L"]).stable == c["stable"], c


def _critical_inductance(lo, hi, rel=1e-3):
    """Bisection for the grid inductance where the scan's verdict changes [H]."""
    v_lo, v_hi = _verdict(lo).stable, _verdict(hi).stable
    assert (v_lo, v_hi) == (False, True)
    undecided = []
    while hi - lo > rel * hi:
        mid = 0.5 * (lo + hi)
        s = _verdict(mid).stable
        if s is None:                       # shrink from the side nearer to a decided verdict
            undecided.append(mid)
            s_lo, s_hi = _verdict(0.5 * (lo + mid)).stable, _verdict(0.5 * (mid + hi)).stable
            if s_lo is False:
                lo = 0.5 * (lo + mid)
            elif s_hi is True:
                hi = 0.5 * (mid + hi)
            else:
                break
            continue
        lo, hi = (mid, hi) if s is False else (lo, mid)
    return lo, hi, undecided


@pytest.mark.xfail(strict=True, reason=DISAGREE)
def test_critical_grid_inductance_from_scan_lies_between_time_domain_cases():
    last_unstable = max(c["L"] for c in TRUTH if not c["stable"])
    first_stable = min(c["L"] for c in TRUTH if c["stable"])
    L_b = (400 / 18 / np.sqrt(3)) / (2 * np.pi * 50)
    lo, hi, undecided = _critical_inductance(0.2 * last_unstable, 3 * first_stable)
    print(f"time domain: unstable at {last_unstable * 1e3:.4g} mH ({last_unstable / L_b:.3g} p.u.), "
          f"stable at {first_stable * 1e3:.4g} mH ({first_stable / L_b:.3g} p.u.); "
          f"scan: boundary in [{lo * 1e3:.4g}, {hi * 1e3:.4g}] mH, undecided at "
          f"{[round(u * 1e3, 4) for u in undecided]} mH")
    assert last_unstable <= lo and hi <= first_stable
