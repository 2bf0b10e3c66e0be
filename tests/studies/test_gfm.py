"""`pvhosting gfm` and studies.gfm (issue 16): the CLI end to end on a tiny grid, every
number of the table against an independent verdict, bad options exit 2."""

import math

import numpy as np
import pytest

import criteria
import impedance as im
from criteria.dq import dq_pole_verdict
from criteria.hosting import grid_from_ssc
from impedance.errors import PVHostingError
from studies import gfm
from studies.cli import main


@pytest.fixture
def inv():
    return im.Inverter.paper().replace(LT=im.load_plant()["LT"])


@pytest.fixture(scope="module")
def small():
    plant = im.load_plant()
    return gfm.gfm_study(plant["inverter"].replace(LT=plant["LT"]), ssc=[8e6, 15e6],
                         bandwidths=(100.0,), counts=(0, 2, 5), stiff_ssc=[3e6, 30e6, 300e6],
                         example=True)


def _stable(pop, grid, **kw):
    """Verdict, an infeasible power flow counting as not stable."""
    try:
        return criteria.is_stable([(c, n) for c, n in pop if n > 0], grid, **kw).stable
    except PVHostingError as exc:
        if "infeasible" in str(exc):
            return False
        raise


def test_cli_end_to_end_on_a_tiny_grid(tmp_path, capsys):
    out = tmp_path / "g"
    argv = ["gfm", "--output", str(out), "--ssc", "15MVA", "--bandwidths", "100Hz",
            "--counts", "0,5", "--no-example"]
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == \
        ["gfm.md", "gfm.nc", "gfm_hosting.png", "gfm_power_loop.png"]
    assert "2 cases" in cap.out and "binding limit" in cap.out
    assert "hosting map, PLL 100 Hz" in cap.err                 # progress lines
    ds = im.open_archive(out / "gfm.nc")
    assert ds["hosting_count"].shape == (1, 2, 1)
    assert ds.attrs["pvhosting_kind"] == "grid_forming_hosting"
    text = (out / "gfm.md").read_text()
    assert "| 100 | 15 | 2 (pll) | 5 (pll) | 5 |" in text
    assert "s of CPU" in text
    assert "Time-domain waveforms are not shown: the examples were not computed." in text
    # a second run needs --overwrite, and then replaces the earlier output
    assert main(argv) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert main(argv + ["--overwrite"]) == 0


@pytest.mark.parametrize("argv, words", [
    (["--ssc", "5,abc"], "--ssc"),
    (["--ssc=-5MVA"], "--ssc"),
    (["--bandwidths", "0"], "--bandwidths"),
    (["--counts", "1,x"], "--counts"),
    (["--counts=-1"], "--counts"),
    (["--plant-count", "0"], "--plant-count"),
    (["--control", "pll"], "--control"),
])
def test_bad_options_one_line_exit_2(tmp_path, capsys, argv, words):
    out = tmp_path / "bad"
    try:
        rc = main(["gfm", "--output", str(out), *argv])
    except SystemExit as exc:                   # argparse's own refusals
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]
    assert not out.exists()


def test_help_examples_run_as_written(capsys):
    with pytest.raises(SystemExit):
        main(["gfm", "--help"])
    text = capsys.readouterr().out
    ex = [ln.strip() for ln in text.splitlines() if ln.strip().startswith("pvhosting gfm")]
    assert len(ex) == 2
    from studies.cli.parser import build_parser
    for line in ex:                             # each parses as written
        args = build_parser().parse_args(line.split()[1:])
        assert args.command == "gfm"


def test_hosting_counts_against_independent_verdicts(small, inv):
    """Each hosting count H: stable (and feasible) at H, not at H + 1."""
    gfm_unit = inv.with_gfm("droop")
    for b, bw in enumerate(small.bandwidths):
        gfl = inv.with_pll(float(bw))
        for m, M in enumerate(small.counts):
            for s, x in enumerate(small.ssc):
                g = grid_from_ssc(float(x))
                H = int(small.hosting[b, m, s])
                kind = small.binding[b, m, s]
                assert kind in gfm.BINDINGS
                if H >= 1:
                    assert _stable([(gfm_unit, M), (gfl, H)], g), (bw, M, x, H)
                assert not _stable([(gfm_unit, M), (gfl, H + 1)], g), (bw, M, x, H)
                if kind == "pll":                       # the PLL is what makes H + 1 unstable
                    assert _stable([(gfm_unit, M), (inv, H + 1)], g)


def test_minimum_counts_against_closed_loop_poles(small, inv):
    gfm_unit = inv.with_gfm("droop")
    for b, bw in enumerate(small.bandwidths):
        gfl = inv.with_pll(float(bw))
        for s, x in enumerate(small.ssc):
            n = small.minimum[b, s]
            if np.isnan(n):
                continue
            n = int(n)
            g = grid_from_ssc(float(x))
            kw = dict(method="poles", delay="pade6")
            assert _stable([(gfl, small.plant_count), (gfm_unit, n)], g, **kw)
            if n >= 1:
                assert not _stable([(gfl, small.plant_count), (gfm_unit, n - 1)], g, **kw)
    assert small.minimum[0, 1] >= 1                     # 15 MVA, 100 Hz: a rescue is needed


def test_power_loop_limits_against_the_class_verdict(small, inv):
    """The abscissa's sign is the Nyquist verdict of one unit alone; the 10 % droop is
    unstable on the stiff grids and its damping falls as the grid stiffens."""
    for d, (_, kw) in enumerate(gfm.DESIGNS):
        model = inv.with_gfm(**kw)
        for s, x in enumerate(small.stiff_ssc):
            g = grid_from_ssc(float(x))
            if abs(small.abscissa[d, s]) < 0.05:
                continue
            assert criteria.is_stable([(model, 1)], g).stable == (small.abscissa[d, s] < 0)
            assert dq_pole_verdict([(model, 1)], g, "pade6").stable == \
                (small.abscissa[d, s] < 0)
    d = [n for n, _ in gfm.DESIGNS].index("droop mp 10%")
    assert small.loop_damping[d, -1] < 0 < small.loop_damping[d, 0]
    assert np.all(np.diff(small.loop_damping[d]) < 0)
    assert small.unstable_ranges(d) == [(30e6, 300e6)]
    assert all(0 < f < 15 for f in small.loop_frequency.ravel() if math.isfinite(f))


def test_example_eigenloci_cross_from_unstable_to_stable(small):
    runs = small.example["runs"]
    assert [r["stable"] for r in runs] == [True, False]
    assert runs[0]["count"] == runs[1]["count"] + 1
    assert runs[0]["loci"].shape[1] == 2


def test_waveforms_beside_the_dq_verdicts(small):
    """The study's time domain (issue 16): the rescued plant grows one grid-forming unit
    below the smallest count and decays at it, and the most unstable grid-forming design
    of the stiff-grid part grows; each simulated mode within the tolerances of
    tests/impedance/test_mixed_simulation.py of its dq pole (6 1/s and 0.5 % for the
    PLL-driven mode, 0.1 1/s and 0.05 Hz for a power loop)."""
    w = small.waveforms
    runs = w["rescued"]["runs"]
    M = int(small.minimum[0, list(small.ssc).index(w["rescued"]["ssc"])])
    assert [r["count"] for r in runs] == [M - 1, M]
    assert [r["stable"] for r in runs] == [False, True]
    for r in runs:
        assert (r["growth"] > 0) is (not r["stable"])
        assert abs(r["mode"].real - r["pole"].real) < 6.0
        assert abs(r["mode"].imag - r["pole"].imag) < 0.005 * r["pole"].imag
    assert runs[0]["text"].startswith("simulation: grows at ")
    assert "; dq: unstable pole " in runs[0]["text"]
    assert runs[1]["text"].startswith("simulation: decays") and "dq: stable" in runs[1]["text"]
    g = w["instability"]
    assert g["design"] == "droop mp 10%" and not g["stable"] and g["growth"] > 0
    assert abs(g["mode"] - g["pole"]) < 0.1
    assert g["ssc"] == max(small.stiff_ssc)
    assert 0 < w["seconds"] < small.seconds


def test_describe_and_write(small, tmp_path):
    names = gfm.write_study(small, tmp_path)
    assert "gfm_eigenloci.png" in names and "gfm_waveforms.png" in names
    assert "gfm_bode.png" in names and (tmp_path / "gfm_bode.png").stat().st_size > 10_000
    text = (tmp_path / "gfm.md").read_text()
    assert "not shown" not in text
    assert text.count("simulation: grows at ") == 2 and text.count("simulation: decays") == 1
    lines = small.describe()
    assert any(ln.startswith("| droop mp 10% |") for ln in lines)


def test_the_literature_statements_are_judged_by_the_poles_and_nyquist_agrees():
    """Part 5 of the study: each rightmost pole it reports has the sign that the dq
    Nyquist verdict (an independent criterion) gives the same plant."""
    import impedance as im
    from criteria.dq import dq_verdict
    from criteria.hosting import grid_from_ssc
    from studies.gfm import HIGH_GAIN, literature_evidence
    inv = im.Inverter.paper().replace(LT=im.load_plant()["LT"])
    gfm = inv.with_gfm("droop")
    ev = literature_evidence(inv, gfm, 15e6, 100.0, 5, 400e6)
    w = ev["weak grid"]
    g = grid_from_ssc(15e6)
    assert dq_verdict([(inv.with_pll(100.0), 5)], g).stable is bool(w["grid-following"].real < 0)
    assert dq_verdict([(gfm, 5)], g).stable is bool(w["grid-forming"].real < 0)
    assert w["grid-following"].real > 0 > w["grid-forming"].real      # the statement holds
    hg = inv.with_gfm("droop", mp=HIGH_GAIN["mp"]).replace(P=HIGH_GAIN["share"] * inv.rating)
    grids = [grid_from_ssc(x * inv.rating) for x in HIGH_GAIN["scr"]] + [grid_from_ssc(400e6)]
    for (name, p), grid in zip(ev["high gain"]["poles"], grids):
        assert dq_verdict([(hg, 1)], grid).stable is bool(p.real < 0), name


def test_mixed_bode_data_are_the_ports_admittances(small):
    """The Bode atlas draws each class's dq admittance and the plant's sum N_k Y_k: the
    plant's at the stable run is the classes' weighted sum, and the grid's dq impedance
    of a pure inductance is j w L on the diagonal and -/+ w1 L off it."""
    c = small.example
    run = c["runs"][0]
    total = sum(n * y for _, n, y in run["classes"])
    np.testing.assert_allclose(run["plant"], total, rtol=1e-12)
    w = 2 * np.pi * c["frequency"]
    w1 = 2 * np.pi * 50.0
    L = (1 / (2 * np.pi * 50.0)) * (270.0 ** 2) / c["ssc"]     # grid_from_ssc, inductive
    zg = c["grid_impedance"]
    np.testing.assert_allclose(zg[:, 0, 0], 1j * w * L, rtol=1e-9)
    np.testing.assert_allclose(zg[:, 0, 1], -w1 * L, rtol=1e-9)
    np.testing.assert_allclose(zg[:, 1, 0], w1 * L, rtol=1e-9)
