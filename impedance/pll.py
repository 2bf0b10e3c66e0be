"""Synchronization and outer-loop parameters of a grid-following inverter.

:class:`PLL`: a synchronous-reference-frame PLL (SRF-PLL) with a PI loop
filter. :class:`DCLink`: the dc-link voltage controller with its capacitor and
the PV array as a source. Both are frozen dataclasses held by
:class:`impedance.Inverter` (fields ``pll`` and ``dc_link``, default ``None``:
the paper's inverter, which has neither).

Bandwidth and gains
-------------------
The SRF-PLL measures the port voltage in its own frame, ``v_q^pll``, and
drives it to zero: ``d theta/dt = w1 + (kp + ki/s) v_q^pll``. Linearized
about a port voltage of amplitude ``U1`` aligned on the d-axis,
``v_q^pll = v_q - U1 dtheta`` (e.g. Wen, Boroyevich, Burgos, Mattavelli,
Shen, "Analysis of D-Q small-signal impedance of grid-tied inverters",
IEEE TPEL 31(1), 2016, eq. 12), so that

    dtheta = G_pll(s) v_q / U1,
    G_pll(s) = (2 zeta wn s + wn^2) / (s^2 + 2 zeta wn s + wn^2),

with ``kp = 2 zeta wn / U1`` and ``ki = wn^2 / U1`` [rad/s/V, rad/s^2/V].
``bandwidth`` here is the natural frequency ``fn = wn / (2 pi)`` [Hz] of
this second-order loop (for ``zeta = 0.707`` the -3 dB frequency of
``G_pll`` is about ``2.06 fn``). The model takes the PI to act on
``v_q^pll / |v|`` (amplitude normalisation, common practice), so the loop
keeps ``wn`` and ``zeta`` at every operating voltage;
:meth:`PLL.from_gains` converts the gains of an un-normalised PLL tuned at
the amplitude ``U1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .checks import CAPACITANCE_MAX, VDC_MAX, check_range
from .errors import PVHostingError

__all__ = ["PLL", "DCLink", "FeedForward", "PLL_BANDWIDTH_MAX", "PLL_DAMPING_MAX",
           "DC_SOURCES", "PLL_MEASURES", "FEEDFORWARD_GAIN_MAX", "FEEDFORWARD_CUTOFF_MAX"]

PLL_BANDWIDTH_MAX = 1e4     #: largest PLL natural frequency [Hz]
PLL_DAMPING_MAX = 100.0     #: largest PLL damping ratio [-]
DC_SOURCES = ("power", "current")
PLL_MEASURES = ("terminal", "bus")
FEEDFORWARD_GAIN_MAX = 10.0     #: largest feed-forward gain [-]
FEEDFORWARD_CUTOFF_MAX = 1e6    #: largest feed-forward low-pass cut-off [Hz]


@dataclass(frozen=True)
class PLL:
    """SRF-PLL with a PI loop filter (module docstring).

    Parameters
    ----------
    bandwidth : float
        Natural frequency ``fn = wn / (2 pi)`` of the linearized PLL loop
        [Hz], in (0, 1e4].
    damping : float, default 0.707
        Damping ratio ``zeta`` [-], in (0, 100].
    measure : {"terminal", "bus"}, default "terminal"
        Where the PLL measures the voltage: ``"terminal"``, the inverter's own
        terminal (between ``L2`` and ``LT``), ``v + LT di/dt``, as a real
        inverter does (:mod:`impedance.dq_model`); ``"bus"``, the port (the bus
        side of the transformer leakage ``LT``), the model of earlier results,
        optimistic for fast PLLs. The same when ``LT = 0``.
    """

    bandwidth: float
    damping: float = 0.707
    measure: str = "terminal"

    def __post_init__(self):
        if self.measure not in PLL_MEASURES:
            raise PVHostingError(f"PLL measure must be one of {', '.join(PLL_MEASURES)}, "
                                 f"got {self.measure!r}")
        object.__setattr__(self, "bandwidth", check_range(
            "PLL bandwidth", self.bandwidth, "Hz", PLL_BANDWIDTH_MAX, low_open=True))
        object.__setattr__(self, "damping", check_range(
            "PLL damping", self.damping, "-", PLL_DAMPING_MAX, low_open=True))

    @property
    def omega_n(self) -> float:
        """Natural angular frequency ``wn`` [rad/s]."""
        return 2 * math.pi * self.bandwidth

    def gains(self, U1: float) -> tuple[float, float]:
        """PI gains ``(kp, ki)`` of an un-normalised PLL at the amplitude ``U1`` [V]:
        ``kp = 2 zeta wn / U1`` [rad/s/V], ``ki = wn^2 / U1`` [rad/s^2/V]."""
        U1 = check_range("U1", U1, "V", 1e6, low_open=True)
        return 2 * self.damping * self.omega_n / U1, self.omega_n**2 / U1

    @classmethod
    def from_gains(cls, kp: float, ki: float, U1: float) -> "PLL":
        """The PLL of PI gains ``kp`` [rad/s/V], ``ki`` [rad/s^2/V] at the voltage
        amplitude ``U1`` [V]: ``wn = sqrt(ki U1)``, ``zeta = kp U1 / (2 wn)``."""
        kp = check_range("PLL kp", kp, "rad/s/V", 1e9, low_open=True)
        ki = check_range("PLL ki", ki, "rad/s^2/V", 1e12, low_open=True)
        U1 = check_range("U1", U1, "V", 1e6, low_open=True)
        wn = math.sqrt(ki * U1)
        return cls(bandwidth=wn / (2 * math.pi), damping=kp * U1 / (2 * wn))

    def response(self, s):
        """``G_pll(s) = dtheta U1 / v_q`` [-] at complex ``s`` [rad/s]."""
        s = np.asarray(s, dtype=complex)
        wn, z = self.omega_n, self.damping
        return (2 * z * wn * s + wn**2) / (s * s + 2 * z * wn * s + wn**2)


@dataclass(frozen=True)
class DCLink:
    """DC-link voltage controller, capacitor and PV source.

    Parameters
    ----------
    C : float
        DC-link capacitance [F], in (0, 1].
    kp : float
        Proportional gain of the PI voltage controller [A/V], in [0, 1e6].
    ki : float
        Integral gain [A/(V s)], in [0, 1e9].
    source : {"power", "current"}, default "power"
        The PV array as a constant-power or a constant-current source.
    Vdc_ref : float, optional
        DC voltage reference [V]; default the inverter's ``Vdc``.

    Notes
    -----
    Modelled by :func:`impedance.dq_admittance` and
    :func:`impedance.dq_model.pll_statespace` (linearized power balance
    ``C V0 dVdc/dt = P_pv - P_b``, ``P_b`` the power the bridge delivers: the
    port's and the rate of the energy the filter stores; the PI's output adds to
    the d-axis current reference in the PLL frame, which with the PLL at the
    terminal is turned from the port voltage by the terminal voltage's angle; the
    modulator compensates the dc voltage) and by the nonlinear simulator
    :mod:`impedance.timedomain.grid_following`. The dc-loop crossover is about
    ``1.5 U kp / (2 pi C V0)`` [Hz]; with a constant-current array the loop alone
    is stable only if ``1.5 U kp > P / V0``.
    """

    C: float
    kp: float
    ki: float
    source: str = "power"
    Vdc_ref: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "C", check_range("DC-link C", self.C, "F", CAPACITANCE_MAX,
                                                  low_open=True))
        object.__setattr__(self, "kp", check_range("DC-link kp", self.kp, "A/V", 1e6))
        object.__setattr__(self, "ki", check_range("DC-link ki", self.ki, "A/(V s)", 1e9))
        if self.source not in DC_SOURCES:
            raise PVHostingError(f"DC-link source must be one of {', '.join(DC_SOURCES)}, "
                             f"got {self.source!r}")
        if self.Vdc_ref is not None:
            object.__setattr__(self, "Vdc_ref", check_range("DC-link Vdc_ref", self.Vdc_ref, "V",
                                                            VDC_MAX, low_open=True))


@dataclass(frozen=True)
class FeedForward:
    """PCC-voltage feed-forward of the current controller.

    The measured port (PCC) voltage ``v``, optionally low-pass filtered, is
    added to the modulator command in the stationary frame, as the rest of the
    paper's controller (Fig. 2): ``m += gain H_ff(s) v / kpwm``, so that the
    bridge voltage gets ``+ gain G_d(s) H_ff(s) v`` (``G_d`` the digital
    delay). ``gain = 1`` cancels the grid voltage at the bridge but for the
    delay and the filter. The effect on the admittance: :mod:`impedance.dq_model`.

    Parameters
    ----------
    gain : float, default 1
        Feed-forward gain [-] per unit of ``kpwm``, in [0, 10].
    cutoff : float, optional
        Cut-off frequency of a first-order low-pass ``H_ff = 1 / (1 + s / wc)``,
        ``wc = 2 pi cutoff`` [Hz], in (0, 1e6]; default ``None``: no filter,
        ``H_ff = 1``.
    """

    gain: float = 1.0
    cutoff: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "gain", check_range(
            "feed-forward gain", self.gain, "-", FEEDFORWARD_GAIN_MAX))
        if self.cutoff is not None:
            object.__setattr__(self, "cutoff", check_range(
                "feed-forward cutoff", self.cutoff, "Hz", FEEDFORWARD_CUTOFF_MAX,
                low_open=True))

    @property
    def omega_c(self) -> float | None:
        """Cut-off angular frequency ``wc`` [rad/s], or ``None`` without a filter."""
        return None if self.cutoff is None else 2 * math.pi * self.cutoff

    def response(self, s):
        """``gain H_ff(s)`` [-] at complex ``s`` [rad/s] (without the delay)."""
        s = np.asarray(s, dtype=complex)
        if self.cutoff is None:
            return np.full(s.shape, complex(self.gain))
        return self.gain / (1.0 + s / self.omega_c)
