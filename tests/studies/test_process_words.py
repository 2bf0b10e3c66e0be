"""Issue 15: the product speaks of the physics. No "issue N" or "as before" in the
studies' code, docstrings, comments, help texts, progress lines or the reports they
write (tests and commit messages may name the issue they guard)."""

import contextlib
import io
import re
from pathlib import Path

import pytest

from studies.cli import build_parser, main

STUDIES = Path(__file__).resolve().parents[2] / "studies"
PROCESS = re.compile(r"\bissues? \d+\b|\bas before\b|\bissue #?\d+", re.IGNORECASE)


def process_words(text: str) -> list[str]:
    return [m.group(0) for m in PROCESS.finditer(text)]


def test_the_pattern_finds_what_it_should():
    assert process_words("Weak grid: limits (issue 11)") == ["issue 11"]
    assert process_words("the same as before") == ["as before"]
    assert process_words("Weak grid: PLL and power-flow limits") == []


@pytest.mark.parametrize("path", sorted(STUDIES.rglob("*.py")), ids=lambda p: str(p.relative_to(STUDIES)))
def test_no_process_words_in_the_studies_source(path):
    found = [(i, w) for i, line in enumerate(path.read_text().splitlines(), 1)
             for w in process_words(line)]
    assert not found, found


def test_no_process_words_in_any_help():
    parser = build_parser()
    commands = sorted(next(a for a in parser._actions if a.dest == "command").choices)
    for argv in [["--help"]] + [[c, "--help"] for c in commands]:
        out = io.StringIO()
        with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
            main(argv)
        assert not process_words(out.getvalue()), (argv, process_words(out.getvalue()))


def test_no_process_words_in_the_weak_grid_report(tmp_path, capsys):
    out = tmp_path / "wg"
    assert main(["weakgrid", "--output", str(out), "--ssc", "20MVA", "--bandwidths", "50Hz",
                 "--delays", "75us", "--no-examples"]) == 0
    said = capsys.readouterr()
    assert not process_words(said.out + said.err)
    assert not process_words((out / "weakgrid.md").read_text())
