"""The paper's stability problems (Tables II-IV) and its published numbers.

The published values are read from ``data/paper_tables.csv`` (shipped with
the package) and are inputs of every comparison, never outputs.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from impedance import Inverter

from .populations import format_population, parse_population

__all__ = ["Problem", "paper_problems", "read_published"]


@dataclass(frozen=True)
class Problem:
    """One cell pair of Tables II-IV: a base plant and an added delay class.

    Attributes
    ----------
    table, case : str
        ``"II"``/``"III"``/``"IV"`` and the paper's case name.
    base : tuple of (Inverter, float)
        The original plant (empty for Table II).
    added : Inverter
        The added class.
    paper_lower, paper_upper : float
        The paper's printed boundaries ("N < lower, N > upper").
    """
    table: str
    case: str
    base: tuple
    added: Inverter
    paper_lower: float
    paper_upper: float

    @property
    def label(self) -> str:
        base = format_population(self.base) or "empty"
        return f"Table {self.table} {self.case}: base {base}, add {self.added.Td * 1e6:g} us"

    @property
    def base_spec(self) -> str:
        return format_population(self.base)


def read_published(path: str | Path | None = None) -> list[dict]:
    """Rows of the published-tables CSV (comment lines start with ``#``)."""
    if path is None:
        text = resources.files("studies").joinpath("paper_tables.csv").read_text()
    else:
        text = Path(path).read_text()
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    return list(csv.DictReader(lines))


def paper_problems(inverter: Inverter, include_zero_delay: bool = True, path=None) -> list[Problem]:
    """The problems of Tables II-IV built on ``inverter`` (its delay is replaced).

    Parameters
    ----------
    inverter : Inverter
        The plant's inverter; each class is a copy with the table's delay.
    include_zero_delay : bool, default True
        Keep Table II's ``Td = 0`` row (which no delay model reproduces, see
        the report).
    """
    out = []
    for row in read_published(path):
        added = inverter.with_delay(float(row["added_us"]) * 1e-6)
        if not include_zero_delay and added.Td == 0:
            continue
        base = tuple(parse_population(row["base"], inverter)) if row["base"] else ()
        out.append(Problem(table=row["table"], case=row["case"], base=base, added=added,
                           paper_lower=float(row["lower"]), paper_upper=float(row["upper"])))
    return out
