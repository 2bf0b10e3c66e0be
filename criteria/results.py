"""What the questions about counts return: boundaries, stable ranges, classes
unstable alone and the delay limit, each carrying its evidence.

:func:`criteria.critical_counts` returns :class:`Boundaries`,
:func:`criteria.stable_counts` :class:`StableRanges`, :func:`criteria.delay_limit`
:class:`DelayLimit`; a class unstable alone on a stiff bus is an
:class:`AloneInstability` in ``Boundaries.unstable_alone``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Verdict", "AloneInstability", "Boundaries", "StableRanges", "DelayLimit", "MinimumCount",
           "reason_for"]


class Verdict:
    """The base of every verdict (``criteria.is_stable`` and the per-method functions).

    Every verdict has ``stable`` (bool; ``None`` when the data do not decide),
    ``decided`` (False only for a verdict from data that does not decide),
    ``method`` (how it was judged, e.g. ``"nyquist"``, ``"poles (dq)"``) and
    ``notes`` (plain-language remarks), beside the evidence of its method.
    """

    __slots__ = ()

    def headline(self) -> str:
        """``"stable"``, ``"unstable"`` or ``"undecided"``, with the method, e.g.
        ``"unstable (nyquist)"``."""
        word = "undecided" if not self.decided else ("stable" if self.stable else "unstable")
        return f"{word} ({self.method})"


@dataclass(frozen=True)
class AloneInstability:
    """A class that is unstable alone on a stiff bus (beyond eq. 11's delay limit).

    Attributes
    ----------
    Td : float
        Delay of that class [s].
    frequency : float
        Frequency of its unstable mode alone on a stiff bus [Hz] (``nan``
        only if it could not be located).
    criterion : str
        How it was judged, e.g. ``"nyquist (exact delay)"``, ``"poles (pade2)"``,
        ``"sampled (exact, Ts=50 us)"``.
    role : str
        ``"base"`` or ``"added"``.
    count : float or None
        The class's count in the base (``None`` for the added class).
    label : str or None
        What names a class without a delay (a scan): a file name or a label,
        e.g. ``"inverter.csv"``; ``None`` if there is none.
    """
    Td: float
    frequency: float
    criterion: str
    role: str
    count: float | None = None
    label: str | None = None

    def describe(self) -> str:
        """E.g. ``"the added class (90 us) is unstable alone (mode at 3297 Hz, nyquist
        (exact delay))"``; a class of unknown delay (a scan) is named ``"scanned class
        LABEL"``."""
        if np.isfinite(self.Td):
            td = f"{self.Td * 1e6:.4g} us"
        else:
            td = "scanned class" + (f" {self.label}" if self.label else "")
        if self.role == "added":
            who = f"the added class ({td})"
        else:
            who = f"a base class ({td}" + ("" if self.count is None else
                                          f", {self.count:g} inverters") + ")"
        mode = f"mode at {self.frequency:.0f} Hz, " if np.isfinite(self.frequency) else \
            "mode frequency unknown, "
        return f"{who} is unstable alone ({mode}{self.criterion})"


@dataclass(frozen=True)
class Boundaries:
    """Counts of the added class at which stability changes, with evidence.

    Behaves as the sorted tuple of counts (``list(b)``, ``b[0]``, ``len(b)``).

    Attributes
    ----------
    counts : tuple of float
        Critical counts, sorted.
    frequencies : tuple of float
        Frequency of the closed-loop pole pair on the imaginary axis at each
        boundary [Hz].
    stable_at_start : bool
        Verdict just above zero added inverters.
    candidates : tuple of float
        Every count where a pole touches the axis, including ones that do not
        change stability (a pole touching and leaving).
    method, delay : str
    n_max : float
    note : str
        Why the problem could not be judged, when it could not (then
        ``counts`` is empty and ``stable_at_start`` is meaningless).
    unstable_alone : tuple of AloneInstability
        The classes present that are unstable alone (base classes with a
        positive count, and the added class).
    unstable_above : float
        Count above which the plant is unstable whatever the aggregated loop
        does (differential modes of a class unstable alone): ``inf`` if none,
        1 (or less, if the base holds the same inverter) for an added class
        unstable alone, 0 when a base class of count above one is (then every
        count is unstable and ``stable_at_start`` is False). ``counts`` lie
        at or below it.
    band : tuple of float or None
        ``(f_min, f_max)`` [Hz] of the samples that judged a band-limited
        problem (a scanned class or grid); ``None`` for models (whole axis).
    assumptions : tuple of str
        What a band-limited result takes for granted (scanned classes stable on
        their own, ``P = 0``, unless given; no crossing outside the band; how
        the counts were found).
    channels : tuple of str
        Classes with a PLL (:func:`criteria.dq.dq_critical_counts`): the channel of
        the critical mode at each boundary, ``"d"``, ``"q"`` or ``"symmetric"``
        (then ``frequencies`` are in the dq frame); empty otherwise.
    feasible_up_to : float
        Largest count whose power flow exists (classes with a PLL); above it the
        set-points cannot be supplied and no count is stable. ``inf`` when every
        count up to ``n_max`` is feasible (and for the paper's model, which has
        no operating point).
    undecided : tuple of (float, float)
        Count intervals ``(lo, hi)`` where the data do not decide (a scan that
        does not resolve the loci near -1 there, an axis pole the data cannot
        pass, too few samples); every verdict of these counts is undecided,
        whatever side of a boundary they lie on. Empty for models.
    undecided_reasons : tuple of str
        Why, one per interval of ``undecided``, with the band to rescan.
    within_band : bool
        A verdict holds within ``band`` only: a locus ends outside the unit
        circle at a band edge where the data do not show it settling.
    assumes_P0 : bool
        A scanned class or grid of unknown open-loop RHP pole count was taken
        as stable on its own (``P = 0``).
    frame : str
        ``"dq"`` when the crossing ``frequencies`` are in the dq frame (dq
        scans: a stationary-frame crossing at ``f`` appears at ``|f - f1|``).
    """
    counts: tuple
    frequencies: tuple
    stable_at_start: bool
    candidates: tuple
    method: str
    delay: str
    n_max: float
    note: str = ""
    unstable_alone: tuple = ()
    unstable_above: float = float("inf")
    band: tuple | None = None
    assumptions: tuple = ()
    channels: tuple = ()
    feasible_up_to: float = float("inf")
    undecided: tuple = ()
    undecided_reasons: tuple = ()
    within_band: bool = False
    assumes_P0: bool = False
    frame: str = "siso"

    @property
    def decided(self) -> bool:
        """True when the data decide every count in ``0 < N <= n_max``."""
        return not self.undecided

    def __iter__(self):
        return iter(self.counts)

    def __len__(self):
        return len(self.counts)

    def __getitem__(self, i):
        return self.counts[i]


@dataclass(frozen=True)
class StableRanges:
    """Integer counts of the added class for which the plant is stable.

    Attributes
    ----------
    ranges : tuple of (int, int)
        Inclusive integer ranges of stable counts, within 0..n_max (never
        above ``boundaries.unstable_above``); with ``margin``, only those that
        also hold the modulus margin.
    boundaries : Boundaries
        The critical counts they come from.
    """
    ranges: tuple
    boundaries: Boundaries
    margin: float | None = None
    undecided: tuple = ()

    @property
    def decided(self) -> bool:
        """True when no integer count in ``0..n_max`` is undecided."""
        return not self.undecided

    def headline(self, symbol: str = "N") -> str:
        """One line for a report or the command line: ``"stable for N <= 18 or ..."``,
        ``"undecided for 19 <= N <= 700: ..."``, ``"stable within 300-20000 Hz for ..."``,
        with ``"(P = 0 assumed for a scan of unknown open-loop RHP poles)"`` when so."""
        b = self.boundaries
        trivial = all(r == (0, 0) for r in self.ranges) and self.undecided
        if trivial:                      # nothing decided but the plant without the class
            why = reason_for(b, self.undecided[0])
            text = "undecided for " + " or ".join(
                f"{symbol} = {lo}" if lo == hi else f"{lo} <= {symbol} <= {hi}"
                for lo, hi in self.undecided) + f": {why}"
        else:
            text = self.describe(symbol)
        if self.ranges and not trivial:
            lead = "stable"
            if b.within_band and b.band:
                lead += f" within {b.band[0]:.6g}-{b.band[1]:.6g} Hz"
            text = f"{lead} for {text}"
        elif b.within_band and b.band and not trivial:
            text += f" (within {b.band[0]:.6g}-{b.band[1]:.6g} Hz)"
        if b.assumes_P0:
            text += " (P = 0 assumed: a scan of unknown open-loop RHP poles is taken as stable alone)"
        return text

    def describe(self, symbol: str = "N") -> str:
        """Plain text, e.g. ``"N <= 18 or N >= 700 (boundaries 18.04 @ 209 Hz, ...)"``, or
        ``"N = 1; unstable at every N >= 2: the added class (90 us) is unstable alone
        (mode at 3297 Hz, nyquist (exact delay))"``."""
        b = self.boundaries
        n_max = int(np.floor(b.n_max))
        parts = []
        for lo, hi in self.ranges:
            if lo == hi:
                parts.append(f"{symbol} = {lo}")
            elif lo == 0 and hi == n_max:
                parts.append(f"all {symbol} <= {n_max}")
            elif lo == 0:
                parts.append(f"{symbol} <= {hi}")
            elif hi == n_max:
                parts.append(f"{symbol} >= {lo}")
            else:
                parts.append(f"{lo} <= {symbol} <= {hi}")
        fatal_base = [a for a in b.unstable_alone if a.role == "base" and a.count > 1]
        added = [a for a in b.unstable_alone if a.role == "added"]
        if fatal_base:
            why = "; ".join(a.describe() for a in fatal_base)
            return (f"unstable at every {symbol} in 0..{n_max}: {why}, and its differential "
                    "modes see a stiff bus")
        text = " or ".join(parts) if parts else None
        if added:
            first = max((hi for _, hi in self.ranges), default=-1) + 1
            if first <= n_max:
                text = (text + "; " if text else "") + \
                    f"unstable at every {symbol} >= {first}: {added[0].describe()}"
        if text is None:
            text = f"no stable {symbol} in 0..{n_max}"
        if b.feasible_up_to < b.n_max:
            text += (f"; infeasible above {symbol} = {b.feasible_up_to:.4g} (no power-flow "
                     "solution at the set-points)")
        if self.margin is not None:
            text += f" holding modulus margin >= {self.margin:g}"
        if self.undecided:
            why = reason_for(b, self.undecided[0])
            und = " or ".join(f"{symbol} = {lo}" if lo == hi else f"{lo} <= {symbol} <= {hi}"
                              for lo, hi in self.undecided)
            text = (f"undecided for {und}: {why}" if text.startswith("no stable")
                    else f"{text}; undecided for {und}: {why}")
        if b.counts and b.channels:                  # dq classes: dq-frame mode, channel
            text += " (boundaries " + ", ".join(
                f"{c:.2f} @ {f:.1f} Hz dq, {ch}" for c, f, ch in
                zip(b.counts, b.frequencies, b.channels)) + ")"
        elif b.counts:
            dq = " dq" if b.frame == "dq" else ""
            text += " (boundaries " + ", ".join(
                f"{c:.2f} @ {f:.1f} Hz{dq}" for c, f in zip(b.counts, b.frequencies)) + ")"
        return text


def reason_for(b: Boundaries, integers) -> str:
    """The reason of the undecided interval of ``b`` that holds the integer range."""
    lo, hi = integers
    for (a, c), why in zip(b.undecided, b.undecided_reasons):
        if a < hi and lo <= c:
            return why or "the data do not decide"
    return b.undecided_reasons[0] if b.undecided_reasons else "the data do not decide"


@dataclass(frozen=True)
class DelayLimit:
    """Largest total delay for which an inverter alone on a stiff bus stays stable.

    Attributes
    ----------
    Td : float
        The limit [s] (eq. 11 of the paper: 85.5 us).
    frequency : float
        Frequency of the pole pair crossing the axis there [Hz].
    method, delay : str
    """
    Td: float
    frequency: float
    method: str
    delay: str


@dataclass(frozen=True)
class MinimumCount:
    """The smallest count of a candidate class that makes a base population stable
    (:func:`criteria.minimum_count`), with its evidence.

    Attributes
    ----------
    count : int or None
        Smallest whole count of the candidate class with a stable plant (0: the base
        is stable without it); ``None`` when no count up to the search top is
        stable, or none is decided (``reason`` says which).
    reason : str
        Why this count, or why none, in words.
    boundary : float
        The critical count crossed just below ``count`` [inverters] (``nan`` when
        ``count`` is 0 or ``None``).
    frequency : float
        Frequency of the critical mode at ``boundary`` [Hz] (in the dq frame for
        classes with a PLL or a grid-forming control, ``channel`` then set).
    channel : str
        ``"d"``, ``"q"`` or ``"symmetric"`` for dq classes, else ``""``.
    stable_below, stable_at : bool or None
        Independent verdicts (:func:`criteria.is_stable`, the same method) at
        ``count - 1`` (the base alone when ``count`` is 1) and at ``count``;
        ``None`` where there is no such count.
    decided : bool
        False when counts below ``count`` are undecided (a scan that does not
        resolve them): ``count`` is then the smallest count *shown* stable, and a
        smaller one may be stable too (``undecided`` lists them).
    undecided : tuple of (int, int)
        Inclusive integer ranges of undecided counts.
    top : float
        The search top: ``min(n_max, feasible_up_to, unstable_above)`` [inverters].
    boundaries : Boundaries
        The search the answer comes from (:func:`criteria.critical_counts`).
    """
    count: int | None
    reason: str
    boundary: float = float("nan")
    frequency: float = float("nan")
    channel: str = ""
    stable_below: bool | None = None
    stable_at: bool | None = None
    decided: bool = True
    undecided: tuple = ()
    top: float = float("inf")
    boundaries: Boundaries | None = None
