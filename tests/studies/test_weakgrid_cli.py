"""`pvhosting weakgrid --output DIR` end to end on a small option set (issue 11)."""

import pytest

import impedance as im
from studies.cli import main


def test_small_weakgrid_run_writes_its_files(tmp_path, capsys):
    out = tmp_path / "wg"
    rc = main(["weakgrid", "--output", str(out), "--ssc", "5MVA,20MVA", "--bandwidths", "5,50",
               "--delays", "75us", "--no-examples"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == \
        ["weakgrid.md", "weakgrid.nc", "weakgrid_limits.png"]
    assert f"wrote {out}/" in cap.out and "4 cases" in cap.out and "binding limit" in cap.out
    ds = im.open_archive(out / "weakgrid.nc")
    assert ds["pll_limit"].shape == (2, 1, 2)
    assert ds["pll_mode_frequency"].attrs["units"] == "Hz"
    text = (out / "weakgrid.md").read_text()
    assert "| 50 | 75 | 20 | 20 |" in text                 # power flow Ssc / 2 / 500 kW = 20
    # a second run into the same directory needs --overwrite
    assert main(["weakgrid", "--output", str(out), "--ssc", "5MVA", "--bandwidths", "5Hz",
                 "--delays", "75us", "--no-examples"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.parametrize("argv, words", [
    (["--ssc", "5,abc"], "--ssc"),
    (["--ssc", "-5"], "--ssc"),
    (["--bandwidths", "0"], "--bandwidths"),
    (["--delays", "nan"], "--delays"),
    # issue 15: bare numbers are SI (VA, s) as in every option; the old MVA and us are refused
    (["--ssc", "5,20"], "for 5 MVA write 5MVA"),
    (["--delays", "75"], "for 75 us write 75us"),
    (["--ssc", "5MW"], "has the unit of an active power (W); expected an apparent power"),
    (["--bandwidths", "5us"], "--bandwidths '5us' has the unit of a time"),
])
def test_bad_input_one_line_exit_2(tmp_path, capsys, argv, words):
    out = tmp_path / "bad"
    assert main(["weakgrid", "--output", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]
    assert not out.exists()


def test_report_section_names_the_binding_limits():
    """The reproduction's weak-grid section: power flow ends at 6.12 inverters on the
    calibrated grid (3 E^2 / (2 X) / 500 kW, hand arithmetic: 3 * 156^2 / (2 * 2 pi 50 *
    38e-6) / 5e5 = 6.116) and the PLL-driven modes lie at 250-400 Hz in the dq frame."""
    import numpy as np

    from studies.weakgrid import report_section, weakgrid_study
    r = weakgrid_study(ssc=[8e6], bandwidths=(5.0, 50.0), delays=(67.5e-6, 82.5e-6),
                       examples=False)
    f = r.mode_frequency[np.isfinite(r.mode_frequency)]
    assert f.size and np.all((250 < f) & (f < 400))
    text = "\n".join(report_section(r, im.Inverter.paper(), im.Grid(L=38e-6)))
    assert "## Weak grid: PLL and power-flow limits" in text
    assert "N = 6.12 inverters" in text and "not sub-synchronous" in text
