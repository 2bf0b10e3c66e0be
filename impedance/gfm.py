"""Grid-forming control of the paper's inverter hardware: parameters.

:class:`GridForming` is held by :class:`impedance.Inverter` (field ``gfm``,
default ``None``: grid-following). The same LCL hardware (``L1``, ``Cf``,
``L2``, ``LT``), the same ``kpwm = Vdc / 2``, the same total digital delay
``Td = 1.5 Ts`` and the same rating as the paper's inverter; the paper's PR
current loop and its capacitor-current damping (``kp``, ``kr``, ``kd``) are
replaced by the loops below, and a PLL is not used (the unit synchronises
through its power loop).

Control structure (all loops in the unit's own frame, angle ``theta``)
---------------------------------------------------------------------
The voltage is formed by cascaded capacitor-voltage and inverter-side
current loops (Pogaku, Prodanovic, Green, "Modeling, analysis and testing of
autonomous operation of an inverter-based microgrid", IEEE TPEL 22(2) 2007),
with a virtual resistance ``Rv``, transient (high-passed) by default; space vectors ``x^c = e^{-j theta}
x`` in the unit's frame, ``e_d = 1``::

    vc* = E e_d - Rv (i2^c - i2f),  i2f' = wr (i2^c - i2f)   (transient virtual resistance,
                                                             Rv s / (s + wr); steady: i2f = 0)
    i1* = kpv (vc* - vc^c) + kiv z + i2^c,   z' = vc* - vc^c   (voltage PI, i2 feed-forward)
    u   = kpc (i1* - i1^c) + vc^c                           (current P, vc feed-forward)
    v_bridge(t) = e^{j (theta + w0 Td)} u  applied after the delay Td

(the modulator divides by the measured ``Vdc``, so ``v_bridge = kpwm m``;
the inverse Park transform advances the angle by the nominal ``w0 Td``, the
usual compensation of the delay's rotation). Measured powers at the filter
capacitor with the grid-side current: ``p = 1.5 Re(vc conj(i2))``,
``q = 1.5 Im(vc conj(i2))`` (amplitude-invariant vectors, peak values).

Power loops:

* ``control="droop"``: ``w = w0 + mp_si (P* - p_f)``, ``E = E0 + nq_si (Q* - q_f)``,
  with first-order filters ``p_f' = wf (p - p_f)``, ``q_f' = wf (q - q_f)``;
* ``control="vsm"`` (virtual synchronous machine, swing equation):
  ``M w' = P* - p - Kd (w - w0)``, ``M = 2 H S / w0`` [W s^2/rad],
  ``Kd = D S / w0`` [W s/rad], the same Q-V droop with its filter;

and ``theta' = w``. ``E0 = sqrt(2) V_ref`` [V, peak]; ``mp_si = mp w0 / S``
[rad/s/W], ``nq_si = nq E0 / S`` [V/var], ``S`` the rating. The damping acts
against the nominal frequency ``w0`` (no PLL), so a VSM is also a P-f droop
of ``1 / D``; and a droop with its filter *is* a swing equation with
``M = 1 / (mp_si wf)``, ``Kd = 1 / mp_si`` (D'Arco, Suul, "Equivalence of
virtual synchronous machines and frequency-droops for converter-based
microgrids", IEEE Trans. Smart Grid 5(1) 2014). The two controls differ by
their parameters (a VSM's inertia ``H`` of seconds is far slower than a
droop's ``1 / (2 mp wf)`` of a third of a second), not by their structure;
the dq models implement each by its own equations, and a test checks the
equivalence.

Gains from bandwidths (:meth:`GridForming.gains`), each loop seen as an
integrator closed by its proportional gain:

* current loop ``kpc = 2 pi f_c L1`` [Ohm] (``L1 di1/dt ~ kpc (i1* - i1)``);
* voltage loop ``kpv = 2 pi f_v Cf`` [S], its PI zero a fifth of the
  crossover below it, ``kiv = kpv 2 pi f_v / 5`` [S/s].

Defaults, stated as assumptions (design rules)
----------------------------------------------
* ``mp = 0.02``: 2 % frequency per rated power (grid codes and the droop
  literature use 1-5 %; Rocabert, Luna, Blaabjerg, Rodriguez, "Control of
  power converters in AC microgrids", IEEE TPEL 27(11) 2012);
  ``nq = 0.05``: 5 % voltage per rated reactive power.
* ``filter_cutoff = 5 Hz``: a tenth of the grid frequency, so that the
  power loop is a decade below the fundamental (Pogaku et al. 2007 use
  ``wc = 31.4 rad/s``).
* ``H = 2 s``, ``D = 50`` (a 2 % droop): inertia of a few seconds, as a
  synchronous machine.
* ``current_bandwidth = 1 kHz`` (``f_s / 20`` at ``f_s = 20 kHz``: phase
  lag ``w Td`` of 27 deg at the crossover with ``Td = 75 us``) and
  ``voltage_bandwidth = 200 Hz``, five times below (the usual 5-10x
  separation of cascaded loops), both far below the sampling rate.
* ``Rv = 0.03 Ohm`` (0.21 p.u. of the 500 kVA, 270 V base ``0.146 Ohm``),
  high-passed at ``Rv_cutoff = 0.5 Hz``: a unit must be stable on a stiff bus
  through its own ``L2 + LT`` (N identical units in parallel have N - 1
  differential modes that see exactly that), and without virtual resistance
  the lossless LCL and the power loop are not: its poles on the paper's
  hardware with ``LT = 20.9 uH`` are at ``1.4 +- 26j`` 1/s (droop) and
  ``2.9 +- 20j`` (VSM); a transient resistance damps that mode without a
  steady voltage drop (X. Wang, Y. W. Li, F. Blaabjerg, P. C. Loh,
  "Virtual-impedance-based control for voltage-source and current-source
  converters", IEEE TPEL 30(12) 2015).
* ``V_ref = 156 V`` rms (Table I's 270 V line voltage).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import PVHostingError
from .checks import check_range

__all__ = ["GridForming", "GFM_CONTROLS", "GFMGains", "DROOP_MAX", "GFM_BANDWIDTH_MAX"]

GFM_CONTROLS = ("droop", "vsm")
DROOP_MAX = 1.0                 #: largest droop [p.u.]
GFM_BANDWIDTH_MAX = 1e5         #: largest loop bandwidth or filter cut-off [Hz]
INERTIA_MAX = 100.0             #: largest inertia constant H [s]
DAMPING_MAX = 1e4               #: largest VSM damping D [p.u.]
VIRTUAL_RESISTANCE_MAX = 1e3    #: largest virtual resistance [Ohm]
V_REF_MAX = 1e6                 #: largest voltage reference [V rms]

#: parameters each control takes beside the common ones (a name of the other control is refused)
_OWN = {"droop": ("mp",), "vsm": ("H", "D")}
_COMMON = ("nq", "filter_cutoff", "current_bandwidth", "voltage_bandwidth", "Rv", "Rv_cutoff", "V_ref")


@dataclass(frozen=True)
class GFMGains:
    """SI gains and power-loop constants of a grid-forming unit on its hardware.

    Attributes
    ----------
    kpc : float
        Current-loop proportional gain [Ohm].
    kpv : float
        Voltage-loop proportional gain [S].
    kiv : float
        Voltage-loop integral gain [S/s].
    M : float
        Power-loop inertia ``M`` of ``M w' = P* - p - Kd (w - w0)`` [W s^2/rad].
    Kd : float
        Power-loop damping (inverse frequency droop) [W s/rad].
    nq : float
        Q-V droop [V/var] (peak voltage per var).
    wf : float
        Power filter cut-off [rad/s] (droop: ``p`` and ``q``; VSM: ``q``).
    wr : float or None
        High-pass cut-off of the transient virtual resistance [rad/s]; ``None``: steady.
    E0 : float
        Voltage reference amplitude ``sqrt(2) V_ref`` [V, peak].
    w0 : float
        Nominal angular frequency [rad/s].
    """
    kpc: float
    kpv: float
    kiv: float
    M: float
    Kd: float
    nq: float
    wf: float
    wr: float | None
    E0: float
    w0: float


@dataclass(frozen=True)
class GridForming:
    """Grid-forming control (module docstring) for an :class:`impedance.Inverter`.

    Parameters
    ----------
    control : {"droop", "vsm"}, default "droop"
    mp : float, default 0.02
        P-f droop [p.u.]: frequency change per nominal frequency for the rated
        power, in (0, 1]. ``"droop"`` only.
    H : float, default 2
        Inertia constant [s], in (0, 100]. ``"vsm"`` only.
    D : float, default 50
        Damping against the nominal frequency [p.u. power per p.u. frequency],
        in (0, 1e4]. ``"vsm"`` only.
    nq : float, default 0.05
        Q-V droop [p.u.]: voltage change per reference voltage for the rated
        reactive power, in [0, 1]; 0 holds the voltage amplitude at ``V_ref``.
    filter_cutoff : float, default 5
        Power-filter cut-off [Hz], in (0, 1e5].
    current_bandwidth : float, default 1000
        Inverter-side current loop bandwidth [Hz], in (0, 1e5].
    voltage_bandwidth : float, default 200
        Capacitor-voltage loop crossover [Hz], in (0, 1e5], below the current loop's.
    Rv : float, default 0.03
        Virtual resistance [Ohm], in [0, 1e3].
    Rv_cutoff : float or None, default 0.5
        High-pass cut-off of the virtual resistance [Hz], in (0, 1e5]: a transient
        resistance ``Rv s / (s + 2 pi Rv_cutoff)``; ``None``: a steady one (then the
        internal voltage ``E`` carries the drop ``Rv i2``).
    V_ref : float, default 156
        Capacitor-voltage reference [V rms, phase], in (0, 1e6].
    """

    control: str = "droop"
    mp: float | None = None
    H: float | None = None
    D: float | None = None
    nq: float = 0.05
    filter_cutoff: float = 5.0
    current_bandwidth: float = 1000.0
    voltage_bandwidth: float = 200.0
    Rv: float = 0.03
    Rv_cutoff: float | None = 0.5
    V_ref: float = 156.0

    def __post_init__(self):
        if self.control not in GFM_CONTROLS:
            raise PVHostingError(f"gfm control must be one of {', '.join(GFM_CONTROLS)}, "
                                 f"got {self.control!r}")
        other = "vsm" if self.control == "droop" else "droop"
        for name in _OWN[other]:
            if getattr(self, name) is not None:
                raise PVHostingError(f"gfm {name} belongs to control {other!r}, not "
                                     f"{self.control!r}; got {name} = {getattr(self, name)!r}")
        defaults = {"mp": 0.02, "H": 2.0, "D": 50.0}
        for name in _OWN[self.control]:
            if getattr(self, name) is None:
                object.__setattr__(self, name, defaults[name])
        put = lambda name, value: object.__setattr__(self, name, value)   # noqa: E731
        if self.control == "droop":
            put("mp", check_range("gfm mp", self.mp, "p.u.", DROOP_MAX, low_open=True))
        else:
            put("H", check_range("gfm H", self.H, "s", INERTIA_MAX, low_open=True))
            put("D", check_range("gfm D", self.D, "p.u.", DAMPING_MAX, low_open=True))
        put("nq", check_range("gfm nq", self.nq, "p.u.", DROOP_MAX))
        for name in ("filter_cutoff", "current_bandwidth", "voltage_bandwidth"):
            put(name, check_range(f"gfm {name}", getattr(self, name), "Hz", GFM_BANDWIDTH_MAX,
                                  low_open=True))
        if self.voltage_bandwidth >= self.current_bandwidth:
            raise PVHostingError(f"gfm voltage_bandwidth must be below current_bandwidth "
                                 f"({self.current_bandwidth:g} Hz) for cascaded loops [Hz], "
                                 f"got {self.voltage_bandwidth!r}")
        put("Rv", check_range("gfm Rv", self.Rv, "Ohm", VIRTUAL_RESISTANCE_MAX))
        if self.Rv_cutoff is not None:
            put("Rv_cutoff", check_range("gfm Rv_cutoff", self.Rv_cutoff, "Hz",
                                         GFM_BANDWIDTH_MAX, low_open=True))
        put("V_ref", check_range("gfm V_ref", self.V_ref, "V", V_REF_MAX, low_open=True))

    def gains(self, inverter) -> GFMGains:
        """SI gains on the hardware of ``inverter`` (module docstring)."""
        S, w0 = inverter.rating, inverter.omega_0
        wv = 2 * math.pi * self.voltage_bandwidth
        kpv = wv * inverter.Cf
        wf = 2 * math.pi * self.filter_cutoff
        E0 = math.sqrt(2) * self.V_ref
        if self.control == "droop":
            mp_si = self.mp * w0 / S
            M, Kd = 1.0 / (mp_si * wf), 1.0 / mp_si
        else:
            M, Kd = 2 * self.H * S / w0, self.D * S / w0
        return GFMGains(kpc=2 * math.pi * self.current_bandwidth * inverter.L1, kpv=kpv,
                        kiv=kpv * wv / 5, M=M, Kd=Kd, nq=self.nq * E0 / S, wf=wf,
                        wr=None if self.Rv_cutoff is None else 2 * math.pi * self.Rv_cutoff, E0=E0, w0=w0)
