"""``pvhosting atlas`` with scanned classes and grids, and scan-file messages (issue 9)."""

import numpy as np

from studies.cli import main


def test_margins_names_the_option_of_a_missing_scan_file(tmp_path, capsys):
    missing = tmp_path / "nothere.csv"
    assert main(["margins", "--scan", f"{missing}:3"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.count("--scan") == 1 and "nothere.csv" in err
    assert main(["margins", "--add", "75us:3", "--grid-scan", str(missing)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--grid-scan" in err and "nothere.csv" in err
