"""Grid-forming study: how many grid-following inverters a plant hosts beside
grid-forming units, where a grid-forming unit itself is unstable, and how many
grid-forming units a given grid-following plant needs.

The plant is the paper's inverter with its split-winding leakage ``LT``, on
purely inductive grids from the short-circuit power ``Ssc`` at the 270 V side
(:func:`criteria.hosting.grid_from_ssc`); the weak-grid variant is the low end
of the ``Ssc`` axis (the calibrated 38 uH grid of the reproduction is about
6.1 MVA). Every unit runs at rated power and unity power factor; a
grid-following inverter has an SRF-PLL (damping 0.707) measuring its own
terminal; a grid-forming unit is the same hardware with
:meth:`impedance.Inverter.with_gfm` (droop by default).

1. **Hosting map.** For each PLL bandwidth, grid-forming count ``M`` and
   ``Ssc``: :func:`criteria.critical_counts` of the grid-following class added
   to ``M`` grid-forming units (dq generalized Nyquist, exact delay, every
   whole count up to the power-flow limit), its first unstable whole count
   (:func:`criteria.dq.first_unstable_count`) and the power-flow limit
   ``feasible_up_to``. The hosting capacity is the largest whole count that is
   stable and feasible. The binding limit is

   * ``"power flow"``: the set-points cannot be supplied beyond it;
   * ``"grid-forming"``: the ``M`` grid-forming units alone are already
     unstable (their power loop; then the capacity is 0);
   * ``"harmonic"``: the same plant with the grid-following inverters
     *without* PLL loses stability at the same count (the delay-driven
     harmonic mode of the paper);
   * ``"pll"``: it loses stability earlier with the PLL than without;
   * ``"search limit"``: nothing binds up to ``n_max``.

2. **Stiff-grid limit of a grid-forming class.** For a few grid-forming
   designs, the closed-loop poles of one unit on each grid
   (:func:`impedance.dq_model.dq_population_poles`, Pade-6 delay): its
   power-loop pair (the least damped pair below 15 Hz), its frequency and
   damping ratio, and the ``Ssc`` where the class alone is unstable.

3. **Smallest grid-forming count.** For a given grid-following plant
   (``plant_count`` inverters), :func:`criteria.minimum_count` of the
   grid-forming class per PLL bandwidth and ``Ssc``.

4. **Example.** The eigenloci of the return ratio of a mixed plant rescued by
   grid-forming units, one unit below the smallest count and at it; and the time
   domain (:func:`impedance.timedomain.mixed.simulate_plant`: nonlinear, every
   controller sampled, the units of a class moving together) of the same two plants and
   of one grid-forming unit on the grid where its power loop is the most unstable
   (part 2), each after a kick of the grid-side currents. The simulation's verdict (the
   modes fitted to the deviation, :func:`impedance.timedomain.modes.fit_modes`) stands
   beside the dq model's (the poles of the aggregated plant).

5. **The literature's statements** (:func:`literature_evidence`), each with the
   rightmost closed-loop pole: a grid-forming class against the fast-PLL plant on the
   weakest grid that needs grid-forming units; the power loop's damping against grid
   strength (part 2); a high droop gain at part power on weak grids and on the
   stiffest grid.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from criteria import critical_counts, minimum_count
from criteria.dq import dq_return_ratio, dq_verdict, first_unstable_count
from criteria.hosting import grid_from_ssc
from impedance import load_plant, write_archive
from impedance.dataset import decimal_axis, make_dataset
from impedance.dq_model import dq_population_poles, dq_port
from impedance.errors import PVHostingError
from impedance.norton_model import grid_impedance
from impedance.ports import siso_to_dq
from impedance.powerflow import operating_point
from impedance.timedomain.mixed import simulate_plant

from .blas import single_threaded_blas
from . import figures
from .render import use_agg

__all__ = ["GFMResult", "gfm_study", "power_loop_mode", "write_study", "SSC", "BANDWIDTHS",
           "COUNTS", "DESIGNS", "STIFF_SSC", "BINDINGS", "WAVEFORM_DURATION", "KICK"]

SSC = (4e6, 8e6, 15e6, 30e6, 60e6)            #: default short-circuit powers [VA]
BANDWIDTHS = (50.0, 100.0)                    #: default PLL natural frequencies [Hz]
COUNTS = (0, 2, 5, 10, 20)                    #: default grid-forming counts
STIFF_SSC = decimal_axis(np.geomspace(1.5e6, 400e6, 13))   #: grids of the stiff-grid part [VA]
#: grid-forming designs of the stiff-grid part: (label, keyword arguments of with_gfm)
DESIGNS = (("droop mp 2%", {"control": "droop"}),
           ("droop mp 5%", {"control": "droop", "mp": 0.05}),
           ("droop mp 10%", {"control": "droop", "mp": 0.10}),
           ("vsm D 50", {"control": "vsm"}),
           ("vsm D 20", {"control": "vsm", "D": 20.0}))
BINDINGS = ("pll", "harmonic", "power flow", "grid-forming", "search limit")
POWER_LOOP_BAND = 15.0                        #: the power-loop pair lies below this [Hz]
#: simulated time of the waveforms [s]: the rescued plant (one unit below the smallest
#: count, at it), the grid-forming instability (a power loop of some 8 Hz: three periods)
WAVEFORM_DURATION = (0.25, 0.2, 0.4)
KICK = 1e-3                                   #: the current kick, a share of each class's current


def power_loop_mode(model, grid) -> tuple:
    """The power-loop pair of one grid-forming ``model`` on ``grid`` (module docstring,
    part 2): ``(pole [1/s], frequency [Hz], damping ratio, spectral abscissa [1/s])``."""
    op = operating_point([(model, 1)], grid)
    P = dq_population_poles([(model, 1)], grid, op, "pade6")
    pair = P[(P.imag > 0.5) & (P.imag < 2 * np.pi * POWER_LOOP_BAND)]
    if pair.size == 0:
        return complex("nan"), math.nan, math.nan, float(P.real.max())
    zeta = -pair.real / np.abs(pair)
    p = pair[np.argmin(zeta)]
    return complex(p), float(p.imag / (2 * np.pi)), float(zeta.min()), float(P.real.max())


#: The high-gain check of part 5: droop gain, share of rated power, SCRs of weak grids.
HIGH_GAIN = {"mp": 0.20, "share": 0.5, "scr": (0.8, 1.5)}


def _rightmost(pop, grid):
    """The rightmost closed-loop pole [1/s] of ``pop`` on ``grid`` (Pade-6), or None
    without a power flow."""
    try:
        op = operating_point(pop, grid)
    except PVHostingError as exc:
        if "infeasible" in str(exc):
            return None
        raise
    P = dq_population_poles(pop, grid, op, "pade6")
    return complex(P[np.argmax(P.real)])


def literature_evidence(inverter, gfm, ssc: float, bandwidth: float, plant_count: int,
                        stiff_ssc: float) -> dict:
    """What the literature states qualitatively, checked with the closed-loop poles
    (module docstring, part 5): ``"weak grid"``, the rightmost pole of ``plant_count``
    grid-following inverters (PLL ``bandwidth`` [Hz]) and of as many grid-forming units
    alone on ``ssc`` [VA]; ``"high gain"``, the rightmost pole of one grid-forming
    unit with the droop gain of :data:`HIGH_GAIN` at part power on weak grids (SCR) and
    on ``stiff_ssc`` [VA]. Poles in [1/s]; None where there is no power flow."""
    grid = grid_from_ssc(float(ssc))
    out = {"weak grid": {"ssc": float(ssc), "bandwidth": float(bandwidth), "count": plant_count,
                         "grid-following": _rightmost([(inverter.with_pll(bandwidth), plant_count)],
                                                      grid),
                         "grid-forming": _rightmost([(gfm, plant_count)], grid)}}
    hg = inverter.with_gfm("droop", mp=HIGH_GAIN["mp"]).replace(
        P=HIGH_GAIN["share"] * inverter.rating)
    cases = [(f"SCR {x:g}", grid_from_ssc(x * inverter.rating)) for x in HIGH_GAIN["scr"]]
    cases.append((f"{stiff_ssc / 1e6:.3g} MVA", grid_from_ssc(float(stiff_ssc))))
    out["high gain"] = {"mp": HIGH_GAIN["mp"], "share": HIGH_GAIN["share"],
                        "poles": [(name, _rightmost([(hg, 1)], g)) for name, g in cases]}
    return out


@dataclass
class GFMResult:
    """Hosting limits of mixed plants (module docstring).

    Attributes
    ----------
    ssc : ndarray
        Short-circuit powers [VA].
    bandwidths : ndarray
        PLL natural frequencies [Hz].
    counts : ndarray of int
        Grid-forming counts.
    hosting : ndarray of int, shape (bandwidth, count, ssc)
        Largest stable and feasible grid-following count [inverters].
    binding : ndarray of str, shape (bandwidth, count, ssc)
        One of :data:`BINDINGS`.
    unstable : ndarray, shape (bandwidth, count, ssc)
        First unstable whole grid-following count (NaN: none before the power-flow limit).
    mode_frequency : ndarray, shape (bandwidth, count, ssc)
        dq-frame frequency of the mode at that count [Hz] (NaN: none).
    power_flow : ndarray, shape (count, ssc)
        Largest grid-following count with a power flow (``feasible_up_to``) [inverters].
    minimum : ndarray, shape (bandwidth, ssc)
        Smallest grid-forming count that makes ``plant_count`` grid-following
        inverters stable (NaN: none, see ``minimum_reason``).
    minimum_reason : ndarray of str, shape (bandwidth, ssc)
    designs : tuple of str
        Labels of the grid-forming designs of the stiff-grid part.
    stiff_ssc : ndarray
        Grids of the stiff-grid part [VA].
    loop_frequency, loop_damping, abscissa : ndarray, shape (design, stiff_ssc)
        Power-loop pair [Hz, -] and largest real part of the poles [1/s].
    control : str
        The grid-forming design of the map and the minimum counts.
    plant_count : int
    rating : float  [W]
    n_max : float
    seconds : float
        CPU time of the computation [s].
    example : dict
        The eigenloci of the rescued plant (empty if none).
    literature : dict
        :func:`literature_evidence` of the weakest grid and the fastest PLL.
    waveforms : dict
        The time domain of the rescued plant (``"rescued"``) and of a grid-forming
        instability (``"instability"``), each with its runs, and ``"seconds"``, the CPU time
        of the simulations [s] (empty without the example).
    """
    ssc: np.ndarray
    bandwidths: np.ndarray
    counts: np.ndarray
    hosting: np.ndarray
    binding: np.ndarray
    unstable: np.ndarray
    mode_frequency: np.ndarray
    power_flow: np.ndarray
    minimum: np.ndarray
    minimum_reason: np.ndarray
    designs: tuple
    stiff_ssc: np.ndarray
    loop_frequency: np.ndarray
    loop_damping: np.ndarray
    abscissa: np.ndarray
    control: str
    plant_count: int
    rating: float
    n_max: float
    seconds: float = 0.0
    example: dict = field(default_factory=dict, repr=False)
    waveforms: dict = field(default_factory=dict, repr=False)
    literature: dict = field(default_factory=dict, repr=False)

    def unstable_ranges(self, d: int) -> list:
        """Contiguous ``(Ssc_low, Ssc_high)`` [VA] of the stiff-grid axis where design ``d``
        alone is unstable."""
        bad = self.abscissa[d] > 0
        out, start = [], None
        for k, b in enumerate(bad):
            if b and start is None:
                start = k
            if start is not None and (not b or k == bad.size - 1):
                end = k if b else k - 1
                out.append((float(self.stiff_ssc[start]), float(self.stiff_ssc[end])))
                start = None
        return out

    def to_dataset(self):
        """The result as a pvhosting Dataset (archived by the study)."""
        dims3 = ("bandwidth", "gfm_count", "Ssc")
        code = {b: i for i, b in enumerate(BINDINGS)}
        return make_dataset(
            "grid_forming_hosting",
            {"hosting_count": (dims3, self.hosting.astype(np.int64),
                               {"units": "1", "long_name": "largest stable feasible count of "
                                "grid-following inverters"}),
             "binding": (dims3, np.vectorize(code.get)(self.binding).astype(np.int8),
                         {"units": "1", "long_name": "binding limit",
                          "flag_values": np.arange(len(BINDINGS), dtype=np.int8),
                          "flag_meanings": " ".join(b.replace(" ", "_").replace("-", "_")
                                                    for b in BINDINGS)}),
             "first_unstable_count": (dims3, self.unstable,
                                      {"units": "1", "long_name": "first unstable whole count "
                                       "of grid-following inverters (dq model)"}),
             "mode_frequency": (dims3, self.mode_frequency,
                                {"units": "Hz", "long_name": "dq-frame frequency of the "
                                 "unstable mode at the first unstable count"}),
             "power_flow_limit": (("gfm_count", "Ssc"), self.power_flow,
                                  {"units": "1", "long_name": "largest grid-following count "
                                   "with a power-flow solution"}),
             "minimum_gfm_count": (("bandwidth", "Ssc"), self.minimum,
                                   {"units": "1", "long_name": "smallest grid-forming count "
                                    "that makes the grid-following plant stable"}),
             "power_loop_frequency": (("design", "stiff_Ssc"), self.loop_frequency,
                                      {"units": "Hz", "long_name": "frequency of the power-loop "
                                       "pole pair of one grid-forming unit"}),
             "power_loop_damping": (("design", "stiff_Ssc"), self.loop_damping,
                                    {"units": "1", "long_name": "damping ratio of the power-loop "
                                     "pole pair of one grid-forming unit"}),
             "spectral_abscissa": (("design", "stiff_Ssc"), self.abscissa,
                                   {"units": "1/s", "long_name": "largest real part of the "
                                    "closed-loop poles of one grid-forming unit"})},
            {"Ssc": ("Ssc", self.ssc, {"units": "VA", "long_name": "short-circuit power at the bus"}),
             "bandwidth": ("bandwidth", self.bandwidths,
                           {"units": "Hz", "long_name": "PLL natural frequency"}),
             "gfm_count": ("gfm_count", self.counts.astype(np.int64),
                           {"units": "1", "long_name": "number of grid-forming units"}),
             "stiff_Ssc": ("stiff_Ssc", self.stiff_ssc,
                           {"units": "VA", "long_name": "short-circuit power of the "
                            "stiff-grid part"}),
             "design": ("design", np.arange(len(self.designs), dtype=np.int64),
                        {"units": "1", "long_name": "grid-forming design index",
                         "comment": "; ".join(f"{i}: {d}" for i, d in enumerate(self.designs))})},
            {"rating": self.rating, "n_max": self.n_max, "plant_count": self.plant_count,
             "gfm_control": self.control, "set_point": "rated power, unity power factor",
             "grid": "purely inductive, from Ssc at 270 V", "pll_measure": "terminal",
             "method": "critical_counts: nyquist (dq, exact delay); poles: Pade-6 state space"},
            title="hosting capacity of grid-following PV inverters beside grid-forming units")

    def describe(self) -> list[str]:
        """Report lines: the hosting map, the smallest grid-forming counts and the
        stiff-grid limits."""
        lines = [f"Hosting capacity of grid-following inverters beside M grid-forming units "
                 f"({self.control}); binding limit in brackets:", "",
                 "| PLL [Hz] | Ssc [MVA] | " + " | ".join(f"M = {m}" for m in self.counts)
                 + " | smallest M for " + f"{self.plant_count} |",
                 "|---|---|" + "---|" * (self.counts.size + 1)]
        for b, bw in enumerate(self.bandwidths):
            for s, ssc in enumerate(self.ssc):
                cells = [f"{self.hosting[b, m, s]} ({self.binding[b, m, s]})"
                         for m in range(self.counts.size)]
                mn = self.minimum[b, s]
                lines.append(f"| {bw:g} | {ssc / 1e6:.3g} | " + " | ".join(cells) + " | "
                             + ("-" if np.isnan(mn) else f"{mn:.0f}") + " |")
        why = sorted({r for r, m in zip(self.minimum_reason.ravel(), self.minimum.ravel())
                      if np.isnan(m)})
        if why:
            lines += ["", "Where no smallest count is given: " + "; ".join(why) + "."]
        lines += ["", "One grid-forming unit alone: its power-loop pair (frequency, damping "
                  "ratio) at the weakest and the stiffest grid, and where it is unstable:", "",
                  f"| design | {self.stiff_ssc[0] / 1e6:.3g} MVA | "
                  f"{self.stiff_ssc[-1] / 1e6:.3g} MVA | unstable on |", "|---|---|---|---|"]
        for d, name in enumerate(self.designs):
            rng = self.unstable_ranges(d)
            where = ", ".join(f"{a / 1e6:.3g}-{c / 1e6:.3g} MVA" for a, c in rng) or "none"
            lines.append(f"| {name} | {self.loop_frequency[d, 0]:.2f} Hz, "
                         f"{self.loop_damping[d, 0]:.3f} | {self.loop_frequency[d, -1]:.2f} Hz, "
                         f"{self.loop_damping[d, -1]:.3f} | {where} |")
        return lines + self._literature_lines()

    def _literature_lines(self) -> list[str]:
        """The literature's three statements and what the poles of this model say."""
        ev = self.literature
        if not ev:
            return []
        w, h = ev["weak grid"], ev["high gain"]
        gfl, gfm = w["grid-following"], w["grid-forming"]
        holds = gfl is not None and gfm is not None and gfl.real > 0 > gfm.real
        lines = ["", "What the literature states, and what the closed-loop poles of this model "
                 "say (Pade-6 state space, rightmost pole):", "",
                 f"- *A grid-forming class is stable where a grid-following one with a fast PLL "
                 f"is not.* On {w['ssc'] / 1e6:.3g} MVA, {w['count']} grid-following inverters "
                 f"(PLL {w['bandwidth']:g} Hz): {_pole_text(gfl)}; {w['count']} grid-forming "
                 f"units ({self.control}): {_pole_text(gfm)}. "
                 + ("Holds." if holds else "Not shown on this grid.")]
        falls = [n for d, n in enumerate(self.designs)
                 if self.loop_damping[d, -1] < self.loop_damping[d, 0]]
        lines.append(f"- *With droop or VSM the power loop loses damping as the grid stiffens.* "
                     f"The damping ratio of the power-loop pair falls from the weakest to the "
                     f"stiffest grid for {len(falls)} of {len(self.designs)} designs"
                     + (f" ({', '.join(falls)})" if falls else "") + " (table above).")
        weak = [(n, p) for n, p in h["poles"][:-1]]
        stiff_name, stiff_p = h["poles"][-1]
        unstable_weak = [n for n, p in weak if p is not None and p.real > 0]
        lines.append(f"- *A high power-loop gain makes a grid-forming unit unstable on weak "
                     f"grids.* Droop gain {h['mp']:.0%} at {h['share']:.0%} power: "
                     + "; ".join(f"{n}: {_pole_text(p)}" for n, p in weak)
                     + f"; {stiff_name}: {_pole_text(stiff_p)}. "
                     + ("Holds." if unstable_weak else
                        "Not reproduced: in this model the high gain is unstable on the stiff "
                        "grid, not on the weak ones (there its rightmost pole stays left of "
                        "the axis)."
                        if stiff_p is not None and stiff_p.real > 0 else
                        "Not reproduced: stable on every grid checked."))
        return lines


def _binding(b_pll, b_plain, alone_unstable, n_max):
    """Hosting count, binding limit, first unstable count and mode frequency of one cell."""
    top = b_pll.feasible_up_to
    if alone_unstable:
        return 0, "grid-forming", math.nan, math.nan
    n, k = first_unstable_count(b_pll)
    fm = b_pll.frequencies[k] if k is not None else math.nan
    pf = math.floor(min(top, 1e9) + 1e-9)
    if n is None or n > top:
        if pf >= math.floor(n_max + 1e-9):
            return math.floor(n_max + 1e-9), "search limit", math.nan, math.nan
        return pf, "power flow", math.nan, math.nan
    n0, _ = first_unstable_count(b_plain)
    kind = "harmonic" if n0 is not None and n0 <= n else "pll"
    return n - 1, kind, float(n), float(fm)


def gfm_study(inverter=None, ssc=SSC, bandwidths=BANDWIDTHS, counts=COUNTS,
              control: str = "droop", plant_count: int = 5, stiff_ssc=STIFF_SSC,
              designs=DESIGNS, n_max: float = 200.0, example: bool = True,
              progress=None) -> GFMResult:
    """Compute the grid-forming study (module docstring).

    Parameters
    ----------
    inverter : Inverter, optional
        Without PLL; default the paper's with its split-winding leakage ``LT``.
    ssc : sequence of float
        Short-circuit powers of the map [VA].
    bandwidths : sequence of float
        PLL natural frequencies [Hz].
    counts : sequence of int
        Grid-forming counts of the map.
    control : {"droop", "vsm"}
        The grid-forming control of the map (default parameters).
    plant_count : int
        Grid-following inverters of the plant to be rescued (part 3).
    stiff_ssc : sequence of float
        Grids of the stiff-grid part [VA].
    designs : sequence of (label, dict)
        Grid-forming designs of the stiff-grid part.
    n_max : float
        Largest grid-following count searched.
    example : bool
        Also compute the examples: the eigenloci and waveforms of a rescued plant, the
        waveforms of a grid-forming instability.
    progress : callable, optional
        ``progress(text)`` after each part.
    """
    t0 = time.process_time()                     # CPU time of this process
    if inverter is None:
        plant = load_plant()
        inverter = plant["inverter"].replace(LT=plant["LT"])
    inverter = inverter.replace(pll=None, gfm=None)
    ssc = np.asarray(ssc, dtype=float)
    bws = np.asarray(bandwidths, dtype=float)
    cts = np.asarray(counts)
    for name, a in (("ssc", ssc), ("bandwidths", bws), ("stiff_ssc", np.asarray(stiff_ssc, float))):
        if a.ndim != 1 or a.size == 0 or np.any(~np.isfinite(a)) or np.any(a <= 0):
            raise PVHostingError(f"{name} must be a non-empty 1-D array of positive values, "
                                 f"got {a!r}")
    if cts.ndim != 1 or cts.size == 0 or np.any(cts < 0) or np.any(cts != np.round(cts)):
        raise PVHostingError(f"counts must be non-empty whole numbers >= 0, got {cts!r}")
    cts = cts.astype(int)
    if not (isinstance(plant_count, (int, np.integer)) and plant_count >= 1):
        raise PVHostingError(f"plant_count must be a whole number >= 1, got {plant_count!r}")
    gfm = inverter.with_gfm(control)
    plain = inverter
    grids = [grid_from_ssc(float(x)) for x in ssc]
    shape = (bws.size, cts.size, ssc.size)
    hosting = np.zeros(shape, dtype=int)
    binding = np.full(shape, "", dtype=object)
    unstable = np.full(shape, np.nan)
    fmode = np.full(shape, np.nan)
    pf = np.full((cts.size, ssc.size), np.nan)
    # the grid-forming units alone (no grid-following inverter), and the plant without PLL
    alone = np.zeros((cts.size, ssc.size), dtype=bool)
    plain_b = {}
    if progress:
        progress("grid-forming units alone, and the plant without PLL")
    for m, M in enumerate(cts):
        for s, g in enumerate(grids):
            if M > 0:
                try:
                    alone[m, s] = not dq_verdict([(gfm, int(M))], g).stable
                except PVHostingError as exc:          # no power flow for the units alone
                    if "infeasible" not in str(exc):
                        raise
            plain_b[m, s] = critical_counts([(gfm, int(M))], plain, g, n_max=n_max)
    for b, bw in enumerate(bws):
        if progress:
            progress(f"hosting map, PLL {bw:g} Hz")
        gfl = inverter.with_pll(float(bw))
        for m, M in enumerate(cts):
            for s, g in enumerate(grids):
                bb = critical_counts([(gfm, int(M))], gfl, g, n_max=n_max)
                pf[m, s] = min(bb.feasible_up_to, n_max)
                no_flow = bb.feasible_up_to < 1 and M > 0
                h, kind, n, fm = _binding(bb, plain_b[m, s], alone[m, s] and not no_flow, n_max)
                hosting[b, m, s], binding[b, m, s], unstable[b, m, s], fmode[b, m, s] = \
                    h, kind, n, fm
    if progress:
        progress(f"smallest grid-forming count for {plant_count} grid-following inverters")
    minimum = np.full((bws.size, ssc.size), np.nan)
    reason = np.full((bws.size, ssc.size), "", dtype=object)
    mins = {}
    for b, bw in enumerate(bws):
        gfl = inverter.with_pll(float(bw))
        for s, g in enumerate(grids):
            r = minimum_count([(gfl, plant_count)], gfm, g, n_max=max(cts.max(), 40))
            mins[b, s] = r
            reason[b, s] = r.reason
            if r.count is not None:
                minimum[b, s] = r.count
    if progress:
        progress("power loop of one grid-forming unit")
    st = np.asarray(stiff_ssc, dtype=float)
    labels = tuple(d[0] for d in designs)
    lf = np.full((len(designs), st.size), np.nan)
    lz = np.full_like(lf, np.nan)
    ab = np.full_like(lf, np.nan)
    for d, (_, kw) in enumerate(designs):
        model = inverter.with_gfm(**kw)
        for s, x in enumerate(st):
            _, lf[d, s], lz[d, s], ab[d, s] = power_loop_mode(model, grid_from_ssc(float(x)))
    res = GFMResult(ssc=ssc, bandwidths=bws, counts=cts, hosting=hosting, binding=binding,
                    unstable=unstable, mode_frequency=fmode, power_flow=pf, minimum=minimum,
                    minimum_reason=reason, designs=labels, stiff_ssc=st, loop_frequency=lf,
                    loop_damping=lz, abscissa=ab, control=control, plant_count=plant_count,
                    rating=inverter.rating, n_max=n_max)
    if progress:
        progress("the literature's statements, with the poles")
    # the weakest grid where the grid-following plant needs grid-forming units (fastest PLL)
    need = [k for k in range(ssc.size) if minimum[-1, k] >= 1] or [0]
    res.literature = literature_evidence(inverter, gfm, float(ssc[need[0]]), float(bws[-1]),
                                         plant_count, float(st[-1]))
    if example:
        res.example = _example(res, inverter, gfm, grids)
        if progress:
            progress("time-domain waveforms")
        res.waveforms = _waveforms(res, inverter, gfm, grids, designs)
    res.seconds = time.process_time() - t0
    return res


def _example(res, inverter, gfm, grids):
    """Eigenloci of the plant rescued by grid-forming units: the fastest PLL, the grid
    nearest 15 MVA with a smallest count of at least one; at it and one unit below it."""
    b = res.bandwidths.size - 1
    where = [s for s in range(res.ssc.size) if res.minimum[b, s] >= 1]
    if not where:
        return {}
    s = min(where, key=lambda k: abs(math.log(res.ssc[k] / 15e6)))
    M = int(res.minimum[b, s])
    grid = grids[s]
    gfl = inverter.with_pll(float(res.bandwidths[b]))
    f = np.geomspace(1.0, 5e3, 500)
    runs = []
    for m in (M, M - 1):                    # stable first, as the atlas colours them
        pop = [(gfl, res.plant_count)] + ([(gfm, m)] if m else [])
        op = operating_point(pop, grid)
        ports = [dq_port(c, op, index=k) for k, (c, _) in enumerate(pop)]
        R = dq_return_ratio(ports, [n for _, n in pop], grid, 2j * np.pi * f)
        v = dq_verdict(pop, grid, operating_point_=op)
        Y = [np.asarray(pt.response(2j * np.pi * f)) for pt in ports]     # (S, 2, 2) [S]
        runs.append({"count": m, "stable": v.stable, "loci": np.linalg.eigvals(R),
                     "classes": [("grid-following", res.plant_count, Y[0])]
                     + ([("grid-forming", m, Y[1])] if m else []),
                     "plant": sum(n * y for (_, n), y in zip(pop, Y))})
    zg = siso_to_dq(lambda x: grid_impedance(grid, x), 2j * np.pi * f, 2 * np.pi * op.f1)
    return {"ssc": float(res.ssc[s]), "bandwidth": float(res.bandwidths[b]),
            "frequency": f, "runs": runs, "grid_impedance": zg}


def _pole_text(p) -> str:
    """``-43.0 ± j 2π·297.2`` [1/s] (a real pole: ``-2.44 (real)``; None: no power flow)."""
    if p is None:
        return "no power flow"
    if abs(p.imag) < 1e-6 * max(abs(p), 1.0):
        return f"{p.real:.4g} (real)"
    return f"{p.real:.4g} ± j 2π·{abs(p.imag) / (2 * np.pi):.4g}"


def _simulated(sim, fit, pole):
    """The simulation's verdict in words: the envelope's sign, its dominant mode, and the
    fitted mode nearest the dq pole ``pole`` [1/s]."""
    rate = sim.growth()
    near = fit.nearest(pole)
    if rate > 0:
        return rate, near, (f"grows at {near.real:.4g} 1/s at {near.imag / (2 * np.pi):.4g} Hz")
    return rate, near, (f"decays (envelope {rate:.3g} 1/s); its mode near the dq pole: "
                        f"{near.real:.4g} 1/s at {near.imag / (2 * np.pi):.4g} Hz")


def _waveform_run(pop, grid, duration, start, rate, pick):
    """One simulated plant beside its dq verdict: ``pick(aggregated dq poles)`` is the pole
    it is compared with."""
    op = operating_point(pop, grid)
    verdict = dq_verdict(pop, grid, operating_point_=op)
    P = dq_population_poles(pop, grid, op, "pade6", differential=False)
    pole = complex(pick(P))
    least = complex(P[np.argmax(P.real)])
    kick = [KICK * op[k].current for k in range(len(pop))]
    sim = simulate_plant(pop, grid, duration, op, current_kick=kick)
    fit = sim.modes(start=start, rate=rate)
    growth, mode, text = _simulated(sim, fit, pole)
    same = abs(least - pole) <= 1e-9 * abs(pole)
    if verdict.stable:
        dq = f"stable, least-damped pole {_pole_text(least)}" + (
            "" if same else f"; that mode's pole {_pole_text(pole)}")
    else:
        dq = (f"unstable pole {_pole_text(pole)}" if pole.real > 0 else
              f"unstable; that mode's pole {_pole_text(pole)}") + (
            "" if same else f"; least-damped pole {_pole_text(least)}")
    return {"sim": sim, "stable": bool(verdict.stable), "pole": pole, "least": least,
            "mode": mode, "growth": growth,
            "text": f"simulation: {text}; dq: {dq}"}


def _waveforms(res, inverter, gfm, grids, designs):
    """The time domain of the example (module docstring, part 4), BLAS on one thread (the
    simulations multiply matrices of 3-6 rows some 20000 times: a spinning thread pool
    triples their CPU time on a busy machine)."""
    with single_threaded_blas():
        return _simulate_waveforms(res, inverter, gfm, grids, designs)


def _simulate_waveforms(res, inverter, gfm, grids, designs):
    t0 = time.process_time()
    out = {}
    ex = res.example
    if ex:
        s = int(np.argmin(np.abs(res.ssc - ex["ssc"])))
        M = max(r["count"] for r in ex["runs"])
        gfl = inverter.with_pll(ex["bandwidth"])
        runs, pole = [], None
        for m, duration in ((M - 1, WAVEFORM_DURATION[0]), (M, WAVEFORM_DURATION[1])):
            pop = [(gfl, res.plant_count)] + ([(gfm, m)] if m else [])
            if pole is None:            # the unstable plant: its least-damped pole
                pick = lambda P: P[np.argmax(P.real)]                       # noqa: E731
            else:                       # the rescued one: the same mode, moved
                pick = lambda P, p=pole: P[np.argmin(np.abs(P - p))]          # noqa: E731
            run = _waveform_run(pop, grids[s], duration, 0.02 if pole is None else 0.005,
                                2000.0, pick)
            run["count"] = m
            pole = run["pole"]
            runs.append(run)
        out["rescued"] = {"ssc": ex["ssc"], "bandwidth": ex["bandwidth"],
                          "plant_count": res.plant_count, "runs": runs}
    worst = np.where(np.isfinite(res.abscissa), res.abscissa, -np.inf)
    d, k = np.unravel_index(int(np.argmax(worst)), worst.shape)
    if worst[d, k] > 0:
        unit = inverter.with_gfm(**dict(designs)[res.designs[d]])
        band = 2 * np.pi * POWER_LOOP_BAND
        run = _waveform_run([(unit, 1)], grid_from_ssc(float(res.stiff_ssc[k])),
                            WAVEFORM_DURATION[2], 0.03, 1000.0,
                            lambda P: (lambda q: q[np.argmax(q.real)])(
                                P[(P.imag > 0.5) & (P.imag < band)]))
        run.update(design=res.designs[d], ssc=float(res.stiff_ssc[k]))
        out["instability"] = run
    out["seconds"] = time.process_time() - t0
    return out


def _waveform_lines(res) -> list[str]:
    w = res.waveforms
    if not w:
        return ["Time-domain waveforms are not shown: the examples were not computed.", ""]
    lines = ["Time-domain waveforms (nonlinear simulation, every controller sampled at "
             "Ts = Td / 1.5, the units of a class moving together; a kick of "
             f"{KICK:g} of each class's current at t = 0; deviations from an unperturbed run; "
             "the simulated modes fitted to the record, the dq poles those of the aggregated "
             f"plant; {w['seconds']:.1f} s of CPU):", ""]
    r = w.get("rescued")
    if r:
        for run in r["runs"]:
            lines.append(f"- {r['plant_count']} grid-following inverters (PLL "
                         f"{r['bandwidth']:g} Hz) and {run['count']} grid-forming units on "
                         f"{r['ssc'] / 1e6:.3g} MVA: {run['text']}.")
    else:
        lines.append("- No rescued plant: no grid at the fastest PLL needs grid-forming units.")
    g = w.get("instability")
    if g:
        lines.append(f"- One grid-forming unit ({g['design']}) on {g['ssc'] / 1e6:.3g} MVA: "
                     f"{g['text']}.")
    else:
        lines.append("- No grid-forming instability: every design is stable on every grid "
                     "of part 2.")
    return lines + [""]


def _report(res, figures) -> str:
    lines = ["# Grid-forming study: mixed plants of grid-forming and grid-following inverters",
             "", f"Rated power {res.rating / 1e3:g} kW per unit, unity power factor; grids from "
             f"Ssc at 270 V, purely inductive (the calibrated 38 uH grid is about 6.1 MVA, the "
             f"weak end of the axis); grid-following inverters with an SRF-PLL (damping 0.707) "
             f"measuring their own terminal; grid-forming units: the same hardware, "
             f"{res.control} control with its default design. Computed in {res.seconds:.1f} s "
             f"of CPU.", ""]
    lines += res.describe()
    lines += [""] + _waveform_lines(res)
    lines += [f"![{cap}]({name})\n\n*{cap}*\n" for name, cap in figures]
    return "\n".join(lines) + "\n"


def write_study(res, out: Path) -> list[str]:
    """Figures, report and archive of ``res`` into the directory ``out``."""
    use_agg()
    out = Path(out)
    names = [("gfm_hosting.png", "Hosting capacity of grid-following inverters against the "
              "number of grid-forming units (columns) and Ssc (rows), one panel per PLL "
              "bandwidth; the letter names the binding limit (P PLL, H harmonic, F power flow, "
              "G grid-forming, S search limit)."),
             ("gfm_power_loop.png", "One grid-forming unit alone: damping ratio of its "
              "power-loop pole pair against Ssc, per design; below zero it is unstable.")]
    close, dqfigures, gfmfigures = figures.style.close, figures.dq, figures.gfm
    close(gfmfigures.plot_hosting_map(res, out / "gfm_hosting.png"))
    close(gfmfigures.plot_power_loop(res, out / "gfm_power_loop.png"))
    c = res.example
    if c:
        label = (f"{res.plant_count} grid-following inverters (PLL {c['bandwidth']:g} Hz) and N "
                 f"grid-forming units, Ssc = {c['ssc'] / 1e6:.3g} MVA")
        close(dqfigures.plot_dq_nyquist(c, out / "gfm_eigenloci.png",
                                        title=f"Eigenloci of the return ratio, {label}"))
        names.append(("gfm_eigenloci.png", "Eigenloci of the mixed plant's dq return ratio, "
                      "at the smallest stabilising count of grid-forming units (stable) and "
                      "one unit below it (unstable); N counts the grid-forming units."))
        close(gfmfigures.plot_mixed_bode(c, out / "gfm_bode.png",
                                         title=f"dq admittances of the mixed plant, {label}"))
        names.append(("gfm_bode.png", "dq Bode atlas of the mixed plant: magnitude [S] and "
                      "phase [deg] of the four dq entries of one grid-following inverter and "
                      "one grid-forming unit at the smallest stabilising count; bottom, the "
                      "largest singular value of the grid's dq impedance [Ohm] against the "
                      "inverse of the smallest singular value of the plant's admittance "
                      "(sum of N Y over the classes) at that count and one unit below it."))
    if res.waveforms.get("rescued") or res.waveforms.get("instability"):
        close(gfmfigures.plot_waveforms(res.waveforms, out / "gfm_waveforms.png"))
        names.append(("gfm_waveforms.png", "Time-domain waveforms of the nonlinear sampled "
                      "simulation: deviation of one unit's d and q current [A] from the "
                      "unperturbed run against time [ms] after a kick of the grid-side "
                      "currents; (a) the rescued plant, one grid-forming unit below the "
                      "smallest count (grows) and at it (decays), the grid-following class; "
                      "(b) one grid-forming unit whose power loop is unstable, its current "
                      "[A] and its frequency deviation [mHz]; titles: the simulated mode "
                      "and the dq pole [1/s, Hz]."))
    write_archive(res.to_dataset(), out / "gfm.nc")
    (out / "gfm.md").write_text(_report(res, names))
    return [n for n, _ in names] + ["gfm.nc", "gfm.md"]
