"""Stability margins of a population on a grid, from models or scans.

All margins are read from the return ratio ``L`` that the Nyquist criteria
judge (:mod:`criteria.bandlimited`): the bus loop ``Z_g sum_k N_k Y_k``
(1 x 1 siso, 2 x 2 dq) without feeders, the ``K m x K m`` return ratio of
:mod:`criteria.generalized` with them.

- Modulus margin: ``min_f sigma_min(I + L(j 2 pi f))`` (``|1 + L|`` for one
  port), the smallest distance to instability in the sense of the small-gain
  theorem, with its frequency.
- Gain and phase margins of each characteristic locus ``lambda`` (the
  impedance ratio itself in siso): at a phase crossover (``lambda`` crosses
  the negative real axis at ``-r``) the gain margin is ``1 / r``; at a gain
  crossover (``|lambda| = 1``) the phase margin is ``180 deg + arg lambda``
  wrapped into (-180, 180]. Of several, the crossover closest to -1 is
  reported (smallest ``|log r|``, smallest ``|PM|``); none: ``nan`` with a note.
  With several crossovers (conditionally stable loops, common here) a margin's
  sign says on which side of -1 that crossover passes, not the verdict; read it
  with the Nyquist verdict.
- Passivity index of each port per frequency: ``nu(f) = lambda_min((Y + Y^H) / 2)
  / sigma_max(Y)`` for an admittance ``Y`` (``Re Y / |Y|``, the cosine of its
  phase, in siso), in [-1, 1]; likewise for the grid impedance. A port is not
  passive where ``nu < -1e-9`` (a lossless port sits at 0): there it can feed energy into a resonance, which is
  where an inverter can destabilize a grid. The bands where ``nu < 0`` are
  reported with edges interpolated linearly between samples.

Models are evaluated on the criterion's own grid (PR and LCL resonances,
1e-2 Hz to 100 kHz) and the modulus minimum is refined locally; scans on the
points of the band-limited verdict (their samples, midpoints and the
refinement near -1, all by the scans' stated interpolation), with the
uncertainty that verdict measures (:mod:`criteria.bandlimited`): the modulus
margin is reported where ``sigma_min - uncertainty`` is least, and is
undecided when the uncertainty reaches it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from impedance.scan import negative_bands, passivity_index

from .bandlimited import BandLoop, shared_loop
from .loci import class_port, is_band_limited
from .population import (Feeders, GridLike, Population, check_feeders, check_grid,
                         check_population, has_pll)
from .winding import base_omega
from impedance.errors import PVHostingError

__all__ = ["Margins", "PortPassivity", "margins"]

TWO_PI = 2 * np.pi


@dataclass(frozen=True)
class PortPassivity:
    """Passivity index of one port.

    Attributes
    ----------
    name : str
        ``"class i"`` or ``"grid"``.
    frequency : ndarray
        [Hz].
    index : ndarray
        ``nu(f)`` [-] in [-1, 1] (module docstring).
    bands : tuple of (float, float)
        Frequency bands [Hz] where ``nu < 0`` (not passive).
    minimum : float
        ``min nu`` [-].
    minimum_frequency : float
        Where it occurs [Hz].
    """
    name: str
    frequency: np.ndarray = field(repr=False)
    index: np.ndarray = field(repr=False)
    bands: tuple
    minimum: float
    minimum_frequency: float


@dataclass(frozen=True)
class Margins:
    """Margins of a population on a grid, with their evidence.

    Attributes
    ----------
    modulus_margin, modulus_frequency : float
        ``min sigma_min(I + L)`` [-] and where [Hz].
    gain_margin, gain_frequency : float
        ``1 / r`` [-] at the phase crossover closest to -1 and where [Hz]
        (``nan`` if no locus crosses the negative real axis).
    phase_margin, phase_frequency : float
        [deg] at the gain crossover closest to -1 and where [Hz] (``nan`` if no
        locus crosses the unit circle).
    passivity : tuple of PortPassivity
        Each class (one inverter, count 1) and the grid.
    frame : str
    band : tuple of float
        Frequencies covered [Hz].
    band_limited : bool
        True when a scan limits the band (margins outside it are unknown).
    frequency : ndarray
    notes : tuple of str
    modulus_uncertainty : float
        How far the data leave the modulus margin open [-]: the largest spread of
        the loci between readings of the scans at ``modulus_frequency``
        (:mod:`criteria.bandlimited`; 0 for models).
    decided : bool
        False when the data do not resolve the margins (``modulus_uncertainty``
        at least the margin, too few samples, an axis pole the data cannot
        pass): then the margins are no evidence of stability.
    undecided_reasons : tuple of str
    """
    modulus_margin: float
    modulus_frequency: float
    gain_margin: float
    gain_frequency: float
    phase_margin: float
    phase_frequency: float
    passivity: tuple
    frame: str
    band: tuple
    band_limited: bool
    frequency: np.ndarray = field(repr=False)
    notes: tuple = ()
    modulus_uncertainty: float = 0.0
    decided: bool = True
    undecided_reasons: tuple = ()

    def to_dict(self) -> dict:
        """Plain types for JSON (``nan`` where undefined; see ``notes``)."""
        return {
            "modulus_margin": self.modulus_margin, "modulus_frequency_Hz": self.modulus_frequency,
            "modulus_uncertainty": self.modulus_uncertainty, "decided": self.decided,
            "undecided_reasons": list(self.undecided_reasons),
            "gain_margin": self.gain_margin,
            "gain_margin_dB": float(20 * np.log10(self.gain_margin))
            if np.isfinite(self.gain_margin) and self.gain_margin > 0 else float("nan"),
            "gain_frequency_Hz": self.gain_frequency,
            "phase_margin_deg": self.phase_margin, "phase_frequency_Hz": self.phase_frequency,
            "passivity": [{"port": p.name, "minimum_index": p.minimum,
                           "minimum_frequency_Hz": p.minimum_frequency,
                           "nonpassive_bands_Hz": [list(b) for b in p.bands]} for p in self.passivity],
            "frame": self.frame, "band_Hz": list(self.band), "band_limited": self.band_limited,
            "points": int(self.frequency.size), "notes": list(self.notes)}


_NU_TOL = 1e-9          # |nu| below this is round-off of a lossless port (R = 0)



def _crossovers(f, lam):
    """Gain and phase margins of the loci ``lam`` (S, n) (module docstring)."""
    gm, gf, pm, pf = np.nan, np.nan, np.nan, np.nan
    best_g, best_p = np.inf, np.inf
    n_gain = n_phase = 0
    rising = False
    for k in range(lam.shape[1]):
        a, b = lam[:-1, k], lam[1:, k]
        sc = (np.sign(a.imag) != np.sign(b.imag)) & (a.imag != b.imag)
        for i in np.flatnonzero(sc):
            t = a[i].imag / (a[i].imag - b[i].imag)
            re = a[i].real + t * (b[i].real - a[i].real)
            n_gain += re < 0
            if re < 0 and abs(np.log(-re)) < best_g:
                best_g, gm, gf = abs(np.log(-re)), 1.0 / -re, f[i] + t * (f[i + 1] - f[i])
        ma, mb = np.abs(a), np.abs(b)
        for i in np.flatnonzero((ma - 1) * (mb - 1) < 0):
            n_phase += 1
            t = (1 - ma[i]) / (mb[i] - ma[i])
            z = a[i] + t * (b[i] - a[i])
            margin = (np.degrees(np.angle(z)) + 360.0) % 360.0 - 180.0      # 180 + arg, wrapped
            if abs(margin) < best_p:
                best_p, pm, pf = abs(margin), margin, f[i] + t * (f[i + 1] - f[i])
                rising = bool(mb[i] > ma[i])
    return float(gm), float(gf), float(pm), float(pf), int(n_gain), int(n_phase), rising


def margins(population: Population, grid: GridLike, delay: str = "exact",
            feeders: Feeders = None, frequency=None) -> Margins:
    """Modulus, gain and phase margins and passivity indices (module docstring).

    Parameters
    ----------
    population : sequence of (Inverter or Port, count)
    grid : Grid, Network or impedance Port
    delay : str, default "exact"
        Delay model of the model inverters.
    feeders : sequence of (Grid or None), optional
        One per class, in population order.
    frequency : array_like, optional
        Samples [Hz]; default the criterion's grid (models) or the scans' samples.

    Returns
    -------
    Margins
    """
    pop = check_population(population, ports=True)
    if has_pll(pop):
        raise PVHostingError("margins of a class with a PLL, a dc-link loop or voltage feed-forward "
                         "need its dq model at an operating point: pass "
                         "impedance.dq_model.dq_port(inverter, operating_point) as the class "
                         "(its siso admittance would silently drop the PLL)")
    fd = check_feeders(feeders, len(pop))
    keep = [k for k, (_, n) in enumerate(pop) if n > 0]
    classes = [pop[k][0] for k in keep]
    counts = np.array([[pop[k][1] for k in keep]])
    fdk = None if fd is None else [fd[k] for k in keep]
    ports = [class_port(c, delay) for c in classes]
    gp = check_grid(grid, ports=True)
    limited = is_band_limited(gp) or any(is_band_limited(p) for p in ports)
    notes = []
    if frequency is None and not limited:
        feats = [ft for p in ports + [gp] for ft in p.features()]
        frequency = base_omega(feats, 1e5)[1:] / TWO_PI
    loop = shared_loop(classes, grid, delay, fdk, frequency)
    f = loop.frequency
    L = loop.return_ratio(counts)[0]
    lam = loop.loci(counts)[0]
    spread, reasons = np.zeros(f.size), []
    if limited:                  # the verdict's own points, uncertainty and reasons
        r = loop.judge(counts, ratio=True)
        f, L, lam = r["frequency"], r["return_ratio"][0], r["loci"][0]
        spread = r["delta"][0].max(axis=-1)
        reasons = list(loop.static_reasons) + [
            f"axis pole at {fp:.6g} Hz: {why}" for _, fp, why in r["arc_bad"]]
    eye = np.eye(L.shape[-1])
    sig = np.linalg.svd(eye + L, compute_uv=False)[:, -1]
    i = int(np.argmin(sig - spread))
    mm, mf, mu = float(sig[i]), float(f[i]), float(spread[i])
    if not np.isfinite(mu) or mu >= mm:
        reasons.append(f"the modulus margin is not resolved by the data: {mm:.3g} at {mf:.6g} Hz "
                       f"against a spread of {mu:.3g} between readings of the scans; rescan "
                       "densely there")
    if not limited and 0 < i < f.size - 1:                     # refine the minimum of a model
        fine = BandLoop(classes, grid, delay, fdk, np.linspace(f[i - 1], f[i + 1], 401))
        s2 = np.linalg.svd(eye + fine.return_ratio(counts)[0], compute_uv=False)[:, -1]
        j = int(np.argmin(s2))
        if s2[j] < mm:
            mm, mf = float(s2[j]), float(fine.frequency[j])
    gm, gf, pm, pf, n_gain, n_phase, rising = _crossovers(f, lam)
    if rising:
        notes.append("phase_margin: |L| rises through 1 at the reported crossover (the locus "
                     "leaves the unit circle as frequency grows), so a negative value does not "
                     "mean instability there (the Nyquist verdict decides)")
    for what, n in (("gain_margin", n_gain), ("phase_margin", n_phase)):
        if n > 1:
            notes.append(f"{what}: {n} crossovers in the band (positive frequencies); the one "
                         "closest to -1 is reported, and with several its sign alone does not "
                         "decide stability (the Nyquist verdict does)")
    if not np.isfinite(gm):
        notes.append("gain_margin: no locus crosses the negative real axis in the band")
    if not np.isfinite(pm):
        notes.append("phase_margin: no locus crosses the unit circle in the band")
    pas = []
    names = [f"class {k}" for k in keep] + ["grid"]
    fp = loop.samples                     # the data's own samples (no interpolated point)
    at = np.searchsorted(loop.frequency, fp)
    for name, V in zip(names, list(loop.Y[:, at]) + [loop.Zg[at]]):
        nu = passivity_index(V)
        j = int(np.argmin(nu))
        bands = negative_bands(fp, nu, nu < -_NU_TOL, log_f=False)
        pas.append(PortPassivity(name, fp, nu, bands, float(nu[j]), float(fp[j])))
    if limited:
        notes.append(f"band-limited: margins hold on {loop.band[0]:.6g}..{loop.band[1]:.6g} Hz only")
    notes += ["undecided: " + x for x in reasons]
    return Margins(modulus_margin=mm, modulus_frequency=mf, gain_margin=gm, gain_frequency=gf,
                   phase_margin=pm, phase_frequency=pf, passivity=tuple(pas), frame=loop.frame,
                   band=loop.band, band_limited=bool(limited), frequency=f, notes=tuple(notes),
                   modulus_uncertainty=mu, decided=not reasons, undecided_reasons=tuple(reasons))
