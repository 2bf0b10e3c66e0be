"""Weak-grid study: hosting capacity against the short-circuit power at
the bus, with and without the PLL, and which limit binds.

The PLL measures the voltage at the inverter's own terminal (between ``L2`` and
the transformer leakage ``LT``, :class:`impedance.PLL` ``measure="terminal"``,
as a real inverter does) unless ``measure="bus"`` is asked for. For each
short-circuit power ``Ssc`` (:func:`criteria.hosting.grid_from_ssc`,
purely inductive, referred to the 270 V side), PLL bandwidth and delay:

* **power flow**: the largest whole count whose operating point exists at
  rated power and unity power factor (:func:`impedance.operating_point`;
  ``P_max = 3 E^2 / (2 X) = Ssc / 2`` for ``R = 0``);
* **harmonic**: the paper's model without PLL, the first critical count of
  :func:`criteria.critical_counts` (Nyquist, exact delay);
* **PLL**: the smallest whole count, among the feasible ones, at which the dq
  model with the PLL is unstable: :func:`criteria.critical_counts` on the class
  with its PLL (:func:`criteria.dq.dq_critical_counts`: dq generalized Nyquist
  verdicts, exact delay, at every whole count up to the power-flow limit, each
  change bisected in N), its first boundary where stability is lost rounded
  down to the last stable count, plus one (:func:`criteria.dq.first_unstable_count`);
  the channel and dq-frame frequency of the mode are that boundary's.

The hosting capacity is the smallest of (power flow), (harmonic boundary,
rounded down), (PLL count - 1); ``binding`` names it: ``"pll"`` when the dq
model loses stability below the harmonic boundary (a PLL-driven mode),
``"harmonic"`` when the harmonic boundary comes first, ``"power flow"`` when
neither happens before the power can no longer be transferred.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from criteria import critical_counts
from criteria.batch import BoundaryProblem, solve_boundaries
from criteria.dq import dq_verdict, feasible_count, first_unstable_count, has_pll
from criteria.hosting import grid_from_ssc
from criteria.population import N_MAX_DEFAULT
from impedance import dq_admittance, load_plant, write_archive
from impedance.dataset import decimal_axis, make_dataset
from impedance.dq_model import dq_population_poles
from impedance.errors import PVHostingError
from impedance.norton_model import grid_impedance
from impedance.ports import siso_to_dq
from impedance.powerflow import operating_point
from impedance.timedomain.grid_following import simulate_pll

from . import figures
from .populations import count_text
from .render import use_agg

__all__ = ["WeakGridResult", "weakgrid_study", "power_flow_limit", "pll_limit",
           "report_section", "write_study", "SSC", "BANDWIDTHS", "DELAYS"]

SSC = decimal_axis(np.geomspace(2e6, 60e6, 10))          #: default short-circuit powers [VA]
BANDWIDTHS = (5.0, 20.0, 50.0)              #: default PLL natural frequencies [Hz]
DELAYS = (67.5e-6, 75e-6, 82.5e-6)          #: the paper's delays [s]


def power_flow_limit(inv, grid, n_max: int = 100_000) -> int:
    """Largest whole count whose power flow exists (0 if not even one)."""
    def ok(n):
        try:
            operating_point([(inv, n)], grid)
            return True
        except ValueError as exc:
            if "infeasible" in str(exc):
                return False
            raise
    if not ok(1):
        return 0
    lo, hi = 1, 2
    while hi <= n_max and ok(hi):
        lo, hi = hi, 2 * hi
    if hi > n_max:
        return n_max
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def pll_limit(inv, grid, n_max: float = N_MAX_DEFAULT) -> tuple:
    """First unstable whole count of ``inv`` (with its PLL) up to its power-flow limit
    (and ``n_max``), the channel of its mode and its frequency in the dq frame [Hz]
    (module docstring: :func:`criteria.critical_counts`), or ``(None, "", nan)``."""
    b = critical_counts([], inv, grid, n_max=n_max)
    n, k = first_unstable_count(b)
    if n is None or n > b.feasible_up_to:
        return None, "", math.nan
    if k is None:                           # unstable from the start: no boundary
        return n, "", math.nan
    return n, b.channels[k], b.frequencies[k]


@dataclass
class WeakGridResult:
    """Hosting limits against grid strength (module docstring).

    Attributes
    ----------
    ssc : ndarray
        Short-circuit powers [VA].
    bandwidths : ndarray
        PLL natural frequencies [Hz].
    delays : ndarray
        Total digital delays [s].
    power_flow : ndarray, shape (ssc,)
        Largest feasible count [inverters].
    harmonic : ndarray, shape (delay, ssc)
        First critical count of the paper's model without PLL (NaN: none up to n_max).
    pll : ndarray, shape (bandwidth, delay, ssc)
        First unstable whole count with the PLL (NaN: none before the power-flow limit).
    channel : ndarray of str, shape (bandwidth, delay, ssc)
        ``"d"``, ``"q"`` or ``"symmetric"``: the unstable mode's channel.
    hosting : ndarray, shape (bandwidth, delay, ssc)
        Hosting capacity [inverters]; ``n_max`` where binding is ``"search
        limit"`` (then at least ``n_max``).
    binding : ndarray of str, shape (bandwidth, delay, ssc)
        ``"pll"``, ``"harmonic"``, ``"power flow"`` or ``"search limit"`` (no
        limit found up to ``n_max``).
    rating : float
        [W]
    seconds : float
        Computing time [s].
    mode_frequency : ndarray, shape (bandwidth, delay, ssc)
        Frequency of the unstable mode at the PLL limit, in the dq frame [Hz]
        (NaN where there is none).
    cases : dict
        Stable and unstable example cases for the atlases.
    measure : str
        Where the PLL measures the voltage: ``"terminal"`` or ``"bus"``.
    """
    ssc: np.ndarray
    bandwidths: np.ndarray
    delays: np.ndarray
    power_flow: np.ndarray
    harmonic: np.ndarray
    pll: np.ndarray
    channel: np.ndarray
    hosting: np.ndarray
    binding: np.ndarray
    rating: float
    n_max: float
    seconds: float = 0.0
    mode_frequency: np.ndarray = None
    cases: dict = field(default_factory=dict, repr=False)
    measure: str = "terminal"

    def to_dataset(self):
        """The result as a pvhosting Dataset (archived by the study)."""
        dims3 = ("bandwidth", "Td", "Ssc")
        code = {"pll": 0, "harmonic": 1, "power flow": 2, "search limit": 3}
        return make_dataset(
            "weak_grid_hosting",
            {"power_flow_limit": (("Ssc",), self.power_flow.astype(float),
                                  {"units": "1", "long_name": "largest count with a power-flow solution"}),
             "harmonic_limit": (("Td", "Ssc"), self.harmonic,
                                {"units": "1", "long_name": "first critical count without PLL (paper's model)"}),
             "pll_limit": (dims3, self.pll,
                           {"units": "1", "long_name": "first unstable count with the PLL (dq model)"}),
             "pll_mode_frequency": (dims3, np.full(self.pll.shape, np.nan)
                                    if self.mode_frequency is None else self.mode_frequency,
                                    {"units": "Hz", "long_name": "dq-frame frequency of the "
                                                                 "unstable mode at the PLL limit"}),
             "hosting_count": (dims3, self.hosting.astype(np.int64),
                               {"units": "1", "long_name": "largest stable feasible count",
                                "comment": "where at_search_limit is 1 the value is the search "
                                           "limit n_max: at least that, not a capacity"}),
             "binding": (dims3, np.vectorize(code.get)(self.binding).astype(np.int8),
                         {"units": "1", "long_name": "binding limit: 0 pll, 1 harmonic, 2 power "
                          "flow, 3 none up to the search limit n_max",
                          "flag_values": np.arange(4, dtype=np.int8),
                          "flag_meanings": "pll harmonic power_flow search_limit"}),
             "at_search_limit": (dims3, (self.binding == "search limit").astype(np.int8),
                                 {"units": "1", "long_name": "no limit found up to the search "
                                  "limit n_max (hosting_count is a lower bound)",
                                  "flag_values": np.array([0, 1], dtype=np.int8),
                                  "flag_meanings": "below_search_limit at_least_search_limit"})},
            {"Ssc": ("Ssc", self.ssc, {"units": "VA", "long_name": "short-circuit power at the bus"}),
             "Td": ("Td", self.delays, {"units": "s", "long_name": "total digital delay"}),
             "bandwidth": ("bandwidth", self.bandwidths,
                           {"units": "Hz", "long_name": "PLL natural frequency"})},
            {"rating": self.rating, "n_max": self.n_max, "set_point": "rated power, unity power factor",
             "grid": "purely inductive, from Ssc at 270 V", "pll_measure": self.measure,
             "method": "critical_counts: nyquist (dq, exact delay)"},
            title="hosting capacity of PV inverters with a PLL against short-circuit power")

    def describe(self) -> list[str]:
        """Report lines: the limits per case and which binds."""
        lines = ["| PLL [Hz] | Td [us] | Ssc [MVA] | power flow | harmonic | PLL | hosting | binds |",
                 "|---|---|---|---|---|---|---|---|"]
        for b, bw in enumerate(self.bandwidths):
            for d, td in enumerate(self.delays):
                for s, ssc in enumerate(self.ssc):
                    h = self.harmonic[d, s]
                    p = self.pll[b, d, s]
                    lines.append(
                        f"| {bw:g} | {td * 1e6:g} | {ssc / 1e6:.3g} | {self.power_flow[s]} | "
                        f"{'-' if np.isnan(h) else f'{h:.2f}'} | "
                        f"{'-' if np.isnan(p) else f'{p:.0f} ({self.channel[b, d, s]})'} | "
                        f"{count_text(self.hosting[b, d, s], self.n_max)} | "
                        f"{self.binding[b, d, s]} |")
        return lines


def weakgrid_study(inverter=None, ssc=SSC, bandwidths=BANDWIDTHS, delays=DELAYS,
                   n_max: float = N_MAX_DEFAULT, examples: bool = True, progress=None,
                   measure: str = "terminal") -> WeakGridResult:
    """Compute the weak-grid hosting limits (module docstring).

    Parameters
    ----------
    inverter : Inverter, optional
        Without PLL (the study adds one); default the paper's with its
        split-winding leakage ``LT`` from Table V.
    ssc : array_like
        Short-circuit powers [VA].
    bandwidths : sequence of float
        PLL natural frequencies [Hz] (damping 0.707).
    delays : sequence of float
        [s]
    n_max : float
        Largest count for the harmonic and PLL searches.
    examples : bool
        Also pick the stable and unstable example cases (and their data) for
        the atlases.
    measure : {"terminal", "bus"}, default "terminal"
        Where the PLL measures the voltage (:class:`impedance.PLL`).
    """
    t0 = time.perf_counter()
    if inverter is None:
        plant = load_plant()
        inverter = plant["inverter"].replace(LT=plant["LT"])
    inverter = inverter.replace(pll=None)
    ssc = np.asarray(ssc, dtype=float)
    bws = np.asarray(bandwidths, dtype=float)
    tds = np.asarray(delays, dtype=float)
    if ssc.ndim != 1 or ssc.size == 0 or np.any(~np.isfinite(ssc)) or np.any(ssc <= 0):
        raise PVHostingError(f"ssc must be a non-empty 1-D array of positive powers [VA], got {ssc!r}")
    if bws.ndim != 1 or bws.size == 0 or tds.ndim != 1 or tds.size == 0:
        raise PVHostingError("bandwidths and delays must be non-empty sequences [Hz, s]")
    grids = [grid_from_ssc(float(x)) for x in ssc]
    pf = np.array([power_flow_limit(inverter, g) for g in grids])
    harm = np.full((tds.size, ssc.size), np.nan)
    if progress:
        progress("harmonic limits, Td = " + ", ".join(f"{td * 1e6:g}" for td in tds) + " us")
    models = [inverter.with_delay(float(td)) for td in tds]
    if has_pll([(m, 1.0) for m in models]):           # a dc link or feed-forward: dq path
        found = [critical_counts([], m, g, n_max=n_max) for m in models for g in grids]
    else:                                             # every delay and grid as one batch
        batch = solve_boundaries([BoundaryProblem((), m, g, None, n_max) for m in models
                                  for g in grids])
        found = [batch.boundaries(i) for i in range(len(batch))]
    for k, b in enumerate(found):
        if len(b):
            harm[k // ssc.size, k % ssc.size] = b.counts[0]
    shape = (bws.size, tds.size, ssc.size)
    pll = np.full(shape, np.nan)
    chan = np.full(shape, "", dtype=object)
    fmode = np.full(shape, np.nan)
    for b, bw in enumerate(bws):
        if progress:
            progress(f"PLL limits, {bw:g} Hz")
        for d, td in enumerate(tds):
            model = inverter.with_delay(float(td)).with_pll(float(bw), measure=measure)
            for s, g in enumerate(grids):
                n, c, fm = pll_limit(model, g, n_max)
                if n is not None:
                    pll[b, d, s], chan[b, d, s], fmode[b, d, s] = n, c, fm
    h_harm = np.where(np.isnan(harm), np.inf, np.floor(harm))[None]
    h_pll = np.where(np.isnan(pll), np.inf, pll - 1)
    lowest = np.minimum(np.minimum(h_pll, h_harm), pf[None, None, :])
    binding = np.where(h_pll < np.minimum(h_harm, pf), "pll",
                       np.where(h_harm <= pf, "harmonic", "power flow")).astype(object)
    # nothing binds below the search limit: at least n_max, never a capacity of n_max
    at_limit = lowest >= math.floor(n_max + 1e-9)
    hosting = np.where(at_limit, math.floor(n_max + 1e-9), lowest).astype(int)
    binding[at_limit] = "search limit"
    res = WeakGridResult(ssc=ssc, bandwidths=bws, delays=tds, power_flow=pf, harmonic=harm,
                         pll=pll, channel=chan, hosting=hosting, binding=binding,
                         rating=inverter.rating, n_max=n_max, mode_frequency=fmode,
                         measure=measure)
    if examples:
        res.cases = _example_cases(res, inverter, grids)
    res.seconds = time.perf_counter() - t0
    return res


def _example_cases(res, inverter, grids):
    """A PLL-driven instability (the fastest PLL, the middle delay, the grid nearest
    20 MVA where the PLL binds): the largest stable count and a count 20 % beyond the
    limit (a clear growth rate): dq admittances, eigenloci, simulated waveforms."""
    d = res.delays.size // 2
    b = res.bandwidths.size - 1
    where = [s for s in range(res.ssc.size) if res.binding[b, d, s] == "pll"]
    if not where:
        return {}
    s = min(where, key=lambda k: abs(math.log(res.ssc[k] / 20e6)))
    n_bad = int(res.pll[b, d, s])
    grid = grids[s]
    model = inverter.with_delay(float(res.delays[d])).with_pll(float(res.bandwidths[b]),
                                                               measure=res.measure)
    f = np.geomspace(1.0, 5e3, 600)
    cases = {"ssc": float(res.ssc[s]), "grid": grid, "bandwidth": float(res.bandwidths[b]),
             "Td": float(res.delays[d]), "frequency": f, "runs": []}
    w1 = 2 * np.pi * 50.0
    Zg = siso_to_dq(lambda x: grid_impedance(grid, x), 2j * np.pi * f, w1)
    n_far = min(n_bad + max(1, math.ceil(0.2 * n_bad)), int(res.power_flow[s]))
    for n in (n_bad - 1, n_far):
        if n < 1:
            continue
        op = operating_point([(model, n)], grid)
        Y = dq_admittance(model, f, op)
        lam = np.linalg.eigvals(Zg @ (n * Y))
        v = dq_verdict([(model, n)], grid)
        poles = dq_population_poles([(model, n)], grid, op, "pade6")
        p = poles[np.argmax(poles.real)]
        rate = max(abs(p.real), 5.0)
        dur = float(min(0.25, 7.0 / rate))
        sim = simulate_pll(model, op, dur, count=n, grid=grid, kick=1e-3 if p.real < 0 else 1e-5,
                           decimate=4)
        cases["runs"].append({"count": n, "stable": v.stable, "Y": Y, "loci": lam, "pole": p,
                              "verdict": v, "sim": sim})
    return cases


def report_section(res, inverter, grid) -> list[str]:
    """Lines of the reproduction report's section "Weak grid: PLL and power-flow limits"
    from a (small) study ``res`` and the power-flow limit of ``inverter`` on ``grid``
    (the calibrated grid of the reproduction)."""
    binds = {k: int(np.sum(res.binding == k))
             for k in ("pll", "harmonic", "power flow", "search limit")}
    n_pf = feasible_count([], inverter.replace(pll=None), grid, 1e6)
    f = res.mode_frequency
    f = f[np.isfinite(f)] if f is not None else np.array([])
    lines = ["## Weak grid: PLL and power-flow limits", "",
             f"Beyond the paper: the same inverter with an SRF-PLL (damping 0.707, measuring "
             f"{_measured(res.measure)}) at rated "
             f"power ({res.rating / 1e3:g} kW, unity power factor), on purely inductive grids of "
             f"{res.ssc.min() / 1e6:.3g}-{res.ssc.max() / 1e6:.3g} MVA at 270 V, PLL "
             + ", ".join(f"{b:g}" for b in res.bandwidths) + " Hz, delays "
             + ", ".join(f"{d * 1e6:g}" for d in res.delays) + " us "
             f"({res.binding.size} cases, {res.seconds:.1f} s; `pvhosting weakgrid` computes "
             "the full study with figures). Which limit binds: "
             + ", ".join(f"{k} {v}" for k, v in binds.items()) + ".", ""]
    lines.append(f"- **Power flow.** The paper's counts (tens to hundreds of inverters on one "
                 f"bus) cannot be supplied at rated power: on the calibrated grid "
                 f"(L = {grid.L * 1e6:.3g} uH) the power flow has no solution above "
                 f"N = {n_pf:.3g} inverters (P_max = 3 E^2 / (2 X)), far below Table II's "
                 "boundaries. The paper's model has no operating point (its admittance does not "
                 "depend on the set-point), so its boundaries say nothing about whether the grid "
                 "can carry the power.")
    if f.size:
        lines.append(f"- **PLL.** Where the PLL binds, the critical mode lies at "
                     f"{f.min():.0f}-{f.max():.0f} Hz in the dq frame (channel "
                     + ", ".join(sorted({c for c in res.channel.ravel() if c})) + "), "
                     "not sub-synchronous: with the paper's inverter the PLL destabilizes a mode "
                     "in the band of the delay-driven harmonic modes at lower counts, rather than "
                     "a slow mode; a faster PLL binds earlier, and a 5 Hz PLL not before the "
                     "power-flow limit.")
    lines += ["", "| PLL [Hz] | Td [us] | Ssc [MVA] | hosting | binds |", "|---|---|---|---|---|"]
    for b, bw in enumerate(res.bandwidths):
        for d, td in enumerate(res.delays):
            for s, ssc in enumerate(res.ssc):
                lines.append(f"| {bw:g} | {td * 1e6:g} | {ssc / 1e6:.3g} | "
                             f"{count_text(res.hosting[b, d, s], res.n_max)} | "
                             f"{res.binding[b, d, s]} |")
    return lines + [""]


def _measured(measure: str) -> str:
    """Where the PLL measures, in words."""
    return ("the inverter's own terminal voltage (between L2 and the transformer leakage LT)"
            if measure == "terminal" else "the bus voltage (the bus side of the transformer "
            "leakage LT)")


def _report(res, figures) -> str:
    lines = ["# Weak-grid study: hosting capacity against short-circuit power", "",
             f"Rated power {res.rating / 1e3:g} kW per inverter, unity power factor; grids from "
             f"Ssc at 270 V, purely inductive; PLL damping 0.707, measuring {_measured(res.measure)}. "
             f"Computed in {res.seconds:.1f} s.",
             "", "Limits in inverters (first unstable count; harmonic: the paper's boundary):", ""]
    lines += res.describe()
    lines += [""] + [f"![{cap}]({name})\n\n*{cap}*\n" for name, cap in figures]
    return "\n".join(lines) + "\n"


def write_study(res, out: Path) -> list[str]:
    """Figures, report and archive of ``res`` into the directory ``out``."""
    use_agg()
    names = []
    close, dq = figures.style.close, figures.dq
    close(dq.plot_weakgrid_limits(res, out / "weakgrid_limits.png"))
    names.append(("weakgrid_limits.png",
                  "Hosting limits against short-circuit power, one panel per delay: power-flow "
                  "limit (black dashed), the paper's harmonic boundary without PLL (grey), and the "
                  "first unstable count with a PLL of each bandwidth (coloured); the hosting "
                  "capacity is the lowest curve."))
    c = res.cases
    if c:
        label = (f"Ssc = {c['ssc'] / 1e6:.3g} MVA, PLL {c['bandwidth']:g} Hz, "
                 f"Td = {c['Td'] * 1e6:g} us")
        close(dq.plot_dq_bode(c, out / "dq_bode.png", title=f"dq admittance, {label}"))
        close(dq.plot_dq_nyquist(c, out / "dq_nyquist.png", title=f"Eigenloci of Z_g N Y, {label}"))
        close(dq.plot_dq_waveforms(c, out / "dq_waveforms.png",
                                   title=f"Simulated nonlinear model, {label}"))
        names += [("dq_bode.png", "dq Bode atlas: magnitude and phase of the four entries of "
                   "one inverter's dq admittance at the stable and the unstable count, and the "
                   "grid's |Z_g| against |1/(N Y_qq)|."),
                  ("dq_nyquist.png", "dq Nyquist atlas: both eigenloci of the return ratio "
                   "Z_g N Y(jw) for w from -5 kHz to 5 kHz, at the stable and the unstable "
                   "count; the unstable one encircles -1."),
                  ("dq_waveforms.png", "Time-domain waveforms of the nonlinear simulation "
                   "(continuous exact delay, SRF-PLL): deviation of one inverter's d and q "
                   "current from the steady state, and the PLL angle error.")]
    write_archive(res.to_dataset(), out / "weakgrid.nc")
    (out / "weakgrid.md").write_text(_report(res, names))
    return [n for n, _ in names] + ["weakgrid.nc", "weakgrid.md"]
