"""Parameter dataclasses: one inverter (Table I) and the grid (Table V).

All values are SI. The dataclasses are frozen and validate themselves; the
physics lives in module-level functions elsewhere (`impedance.inverter`).

Which Table I "k_d" is k_p?
---------------------------
Table I of the paper prints ``k_d`` twice, 0.001 and 0.0017; one of them is
the proportional gain ``k_p``. Eq. 11 decides: with ``kp=0.001, kd=0.0017``
the inverter alone on a stiff bus is stable at ``Td = 0`` and loses stability
at ``Td`` of about 86 us (the paper: ``0 < Td < 85.5 us``). With the values
swapped it is already unstable at ``Td = 0`` (a ``kd`` of 0.001 cannot damp
the LCL resonance at 3 kHz against a 0.0017 proportional gain) and regains
stability only above ``Td`` of about 58 us, contradicting eq. 11. The test
``tests/impedance/test_parameters.py::test_table1_kp_kd_assignment`` checks
both assignments.

Accepted ranges
---------------
The constants below (``TD_MAX``, ``INDUCTANCE_MAX``, ...)
are generous -- orders of magnitude beyond any real inverter or grid --
and exist so that an absurd value is refused at once, with the range, before
any array is sized from it:

==================  ===================  ===========================================
quantity            accepted range       why this bound
==================  ===================  ===========================================
Td                  [0, 10 ms]           1.5 Ts at f_s = 150 Hz; the paper: 75 us.
                    and <= 10 Ts         where Ts is known (sampled model), since a
                                         delay of d samples costs d states
L1, L2, LT, grid L  [0, 1 H]             (L1, L2 > 0); the paper: 18-90 uH
feeder L            [0, 1 H]             a feeder is a Grid
R (grid, feeder)    [0, 1 kOhm]          the paper: 25 uOhm
Cf                  (0, 1 F]             the paper: 182 uF
kp, kr, kd          [0, 1e3] [1/A]       the paper: 1e-3, 1, 1.7e-3
omega_i, omega_0    (0, 2 pi 1 MHz]      the paper: pi, 100 pi rad/s
Vdc                 (0, 100 kV]          the paper: 553 V
rating              (0, 1 GW]            the paper: 500 kW
f_s                 (0, 1 MHz]           Ts >= 1 us; the paper: 20 kHz
inverter counts     [0, 1e6]             real numbers, not bool or str
frequency points    <= 1e7 per grid      80 MB of float64
frequencies         (0, 1e8 Hz]          the models settle far below
==================  ===================  ===========================================
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

__all__ = ["Inverter", "Grid", "load_plant", "check_positive", "check_nonnegative",
           "check_range", "transformer_inductance", "PARAMETER_RANGES"]

TD_MAX = 10e-3                      #: largest total digital delay [s]
TD_MAX_PERIODS = 10.0               #: largest delay in sampling periods where Ts is known [-]
INDUCTANCE_MAX = 1.0                #: largest inductance [H]
RESISTANCE_MAX = 1e3                #: largest resistance [Ohm]
CAPACITANCE_MAX = 1.0               #: largest capacitance [F]
GAIN_MAX = 1e3                      #: largest controller gain kp, kr, kd [1/A]
ANGULAR_FREQUENCY_MAX = 2 * math.pi * 1e6   #: largest omega_i, omega_0 [rad/s]
VDC_MAX = 1e5                       #: largest dc-link voltage [V]
RATING_MAX = 1e9                    #: largest rated power [W]
F_S_MAX = 1e6                       #: largest sampling frequency [Hz]
COUNT_MAX = 1e6                     #: largest inverter count [-]
FREQUENCY_POINTS_MAX = 10_000_000   #: most points of one frequency grid [-]
FREQUENCY_MAX = 1e8                 #: highest frequency of a grid [Hz]


def _check_finite(name: str, value: float, unit: str) -> float:
    if isinstance(value, (str, bytes, bool)):      # float("1e-5") and float(True) would pass
        raise ValueError(f"{name} must be a real number [{unit}], got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number [{unit}], got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite [{unit}], got {value!r}")
    return v


def check_positive(name: str, value: float, unit: str) -> float:
    """Return ``value`` as float, or raise ``ValueError`` unless finite and > 0."""
    v = _check_finite(name, value, unit)
    if v <= 0:
        raise ValueError(f"{name} must be positive [{unit}], got {value!r}")
    return v


def check_nonnegative(name: str, value: float, unit: str) -> float:
    """Return ``value`` as float, or raise ``ValueError`` unless finite and >= 0."""
    v = _check_finite(name, value, unit)
    if v < 0:
        raise ValueError(f"{name} must be non-negative [{unit}], got {value!r}")
    return v


def check_range(name: str, value: float, unit: str, high: float, low: float = 0.0,
                low_open: bool = False) -> float:
    """Return ``value`` as float, or raise ``ValueError`` unless it is a real number
    in ``[low, high]`` (``(low, high]`` if ``low_open``), naming the range."""
    v = _check_finite(name, value, unit)
    span = f"{'(' if low_open else '['}{low:g}, {high:g}]"
    if v < low or (low_open and v == low):
        kind = ("positive" if low_open else "non-negative") if low == 0 else f"above {low:g}"
        raise ValueError(f"{name} must be {kind} [{unit}], accepted range {span}, got {value!r}")
    if v > high:
        raise ValueError(f"{name} must be at most {high:g} [{unit}], accepted range {span}, "
                         f"got {value!r}")
    return v


# field -> (unit, upper bound, lower bound excluded); the lower bound is 0
_INVERTER_FIELDS = {
    "L1": ("H", INDUCTANCE_MAX, True), "L2": ("H", INDUCTANCE_MAX, True),
    "Cf": ("F", CAPACITANCE_MAX, True),
    "kp": ("1/A", GAIN_MAX, False), "kr": ("1/A", GAIN_MAX, False),
    "omega_i": ("rad/s", ANGULAR_FREQUENCY_MAX, True),
    "omega_0": ("rad/s", ANGULAR_FREQUENCY_MAX, True),
    "kd": ("1/A", GAIN_MAX, False), "Vdc": ("V", VDC_MAX, True), "Td": ("s", TD_MAX, False),
    "LT": ("H", INDUCTANCE_MAX, False), "rating": ("W", RATING_MAX, True),
}

#: name -> (low, high, unit, low excluded) for every range above.
PARAMETER_RANGES = {name: (0.0, high, unit, strict)
                    for name, (unit, high, strict) in _INVERTER_FIELDS.items()}
PARAMETER_RANGES.update({
    "grid L": (0.0, INDUCTANCE_MAX, "H", False), "grid R": (0.0, RESISTANCE_MAX, "Ohm", False),
    "f_s": (0.0, F_S_MAX, "Hz", True), "count": (0.0, COUNT_MAX, "1", False),
    "frequency": (0.0, FREQUENCY_MAX, "Hz", True),
})


@dataclass(frozen=True)
class Inverter:
    """One digitally controlled grid-following PV inverter (Fig. 2, Table I).

    Parameters
    ----------
    L1 : float
        Inverter-side filter inductance [H].
    L2 : float
        Grid-side filter inductance [H].
    Cf : float
        Filter capacitance [F].
    kp : float
        Proportional gain of the PR current controller, eq. 1 [1/A]: it maps
        a current error [A] to a modulation index [-], which ``kpwm`` [V]
        turns into a voltage.
    kr : float
        Resonant gain of the PR controller, eq. 1 [1/A].
    omega_i : float
        Resonant cut-off angular frequency, eq. 1 [rad/s].
    omega_0 : float
        Fundamental angular frequency, eq. 1 [rad/s].
    kd : float
        Capacitor-current active-damping gain [1/A] (capacitor current to
        modulation index).
    Vdc : float
        DC-link voltage [V]; the PWM gain is ``kpwm = Vdc/2``.
    Td : float
        Total digital delay (computation plus PWM, 1.5 Ts for synchronous
        sampling, eq. 4) [s].
    LT : float, default 0
        Leakage inductance of the inverter's transformer winding, eqs. 6-7 [H].
    rating : float, default 500e3
        Rated power [W], used to express hosting capacity in W.
    """

    L1: float
    L2: float
    Cf: float
    kp: float
    kr: float
    omega_i: float
    omega_0: float
    kd: float
    Vdc: float
    Td: float
    LT: float = 0.0
    rating: float = 500e3

    def __post_init__(self):
        for name, (unit, high, strict) in _INVERTER_FIELDS.items():
            object.__setattr__(self, name, check_range(name, getattr(self, name), unit, high,
                                                       low_open=strict))

    @property
    def kpwm(self) -> float:
        """PWM gain ``Vdc/2`` of sinusoidal PWM [V per unit modulation]."""
        return self.Vdc / 2.0

    @classmethod
    def paper(cls, path: str | Path | None = None) -> "Inverter":
        """The paper's 500 kW inverter (Table I) with ``Td = 75e-6`` s.

        Parameters
        ----------
        path : str or Path, optional
            A plant file in the format of ``data/paper.toml``; default the
            paper's own.
        """
        return load_plant(path)["inverter"]

    def with_delay(self, Td: float) -> "Inverter":
        """A copy with another total digital delay ``Td`` [s]."""
        return dataclasses.replace(self, Td=Td)

    def replace(self, **changes) -> "Inverter":
        """A validated copy with some fields changed."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Grid:
    """The grid seen from the inverters' common bus, referred to the inverters'
    low-voltage side: an ideal source behind ``R + s L``.

    Parameters
    ----------
    L : float
        Grid inductance [H].
    R : float, default 0
        Grid resistance [Ohm].
    """

    L: float
    R: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "L", check_range("L", self.L, "H", INDUCTANCE_MAX))
        object.__setattr__(self, "R", check_range("R", self.R, "Ohm", RESISTANCE_MAX))

    @classmethod
    def from_network(cls, *, step_uk: float, step_S: float, step_U_low: float,
                     step_U_high: float, line_r: float, line_x: float,
                     line_length: float, U_ref: float, f_grid: float = 50.0,
                     **_ignored) -> "Grid":
        """Grid impedance from step-up transformer and line data (Table V).

        Per-unit referral, step by step (the common bus of Fig. 3 is the
        medium-voltage side of the split-winding transformers, which is the
        low side of the step-up transformer; the model is referred to the
        inverters' side at ``U_ref``):

        1. Step-up transformer reactance on its own low side:
           ``X_T = uk * U_low**2 / S`` [Ohm]; treated as purely inductive.
        2. Line impedance on the transformer's high side:
           ``Z_line = (r + j x) * length`` [Ohm].
        3. Refer to the step-up transformer's low side with the square of the
           turns ratio: ``Z_line * (U_low / U_high)**2``.
        4. Refer everything from ``U_low`` to the inverter side ``U_ref``:
           multiply by ``(U_ref / U_low)**2``.
        5. ``L = X / (2 pi f_grid)``, ``R = Re(Z)``.

        Parameters
        ----------
        step_uk : float
            Short-circuit voltage of the step-up transformer [p.u.].
        step_S : float
            Rated power of the step-up transformer [VA].
        step_U_low, step_U_high : float
            Rated voltages of the step-up transformer [V].
        line_r, line_x : float
            Line resistance and reactance per metre [Ohm/m].
        line_length : float
            Line length [m].
        U_ref : float
            Voltage level the grid is referred to, the inverters' side of the
            split-winding transformers [V].
        f_grid : float, default 50
            Frequency at which ``line_x`` is given [Hz].
        """
        uk = check_positive("step_uk", step_uk, "p.u.")
        S = check_positive("step_S", step_S, "VA")
        U_lo = check_positive("step_U_low", step_U_low, "V")
        U_hi = check_positive("step_U_high", step_U_high, "V")
        r = check_nonnegative("line_r", line_r, "Ohm/m")
        x = check_nonnegative("line_x", line_x, "Ohm/m")
        length = check_nonnegative("line_length", line_length, "m")
        U_ref = check_positive("U_ref", U_ref, "V")
        f = check_positive("f_grid", f_grid, "Hz")
        X_T = uk * U_lo**2 / S                        # step 1, at U_lo
        Z_line = complex(r, x) * length               # step 2, at U_hi
        Z_lo = 1j * X_T + Z_line * (U_lo / U_hi)**2   # step 3, at U_lo
        Z_ref = Z_lo * (U_ref / U_lo)**2              # step 4, at U_ref
        return cls(L=Z_ref.imag / (2 * math.pi * f), R=Z_ref.real)


def transformer_inductance(uz: float, S: float, U: float, f_grid: float = 50.0) -> float:
    """Leakage inductance of a transformer winding from its impedance voltage.

    ``L = uz * U**2 / S / (2 pi f_grid)``: the winding's share of the
    short-circuit reactance on its own rating and voltage. For the paper's
    double split-winding transformer each low-voltage winding (500 kVA,
    270 V) is one of the "two equal inductances" ``L_Tm1 = L_Tm2`` of
    Section II-B.

    Parameters
    ----------
    uz : float
        Impedance voltage [p.u.].
    S : float
        Rated power of the winding [VA].
    U : float
        Rated voltage of the winding [V].
    f_grid : float, default 50
        Grid frequency [Hz].

    Returns
    -------
    float
        Leakage inductance referred to ``U`` [H].
    """
    uz = check_positive("uz", uz, "p.u.")
    S = check_positive("S", S, "VA")
    U = check_positive("U", U, "V")
    f = check_positive("f_grid", f_grid, "Hz")
    return uz * U**2 / S / (2 * math.pi * f)


_TABLE1_KEYS = ("L1", "L2", "Cf", "kp", "kr", "omega_i", "omega_0", "kd", "Vdc", "Td", "rating")
_NETWORK_KEYS = ("split_U_high", "split_U_low", "split_uz", "split_S_high", "split_S_low",
                 "step_uk", "step_U_high", "step_U_low", "step_S",
                 "line_r", "line_x", "line_length", "f_grid")


def load_plant(path: str | Path | None = None) -> dict:
    """Read a plant file (the format of ``data/paper.toml``).

    Parameters
    ----------
    path : str or Path, optional
        TOML file; default the paper's plant shipped with the package.

    Returns
    -------
    dict
        ``inverter``: :class:`Inverter` (``LT = 0``, the transformer is kept
        separate); ``network``: the Table V values as a dict (SI);
        ``grid``: :class:`Grid` from :meth:`Grid.from_network`;
        ``LT``: split-winding leakage per inverter from
        :func:`transformer_inductance` [H]; ``delays``: list of delay classes
        [s]; ``f_s``: sampling frequency [Hz]; ``source``: the file read;
        ``published``: the paper's published results in the file, if any.
    """
    if path is None:
        text = resources.files("impedance").joinpath("paper.toml").read_text()
        source = "paper.toml (packaged)"
    else:
        p = Path(path)
        if not p.is_file():
            raise ValueError(f"plant file {str(p)!r} does not exist")
        text = p.read_text()
        source = str(p)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"plant file {source}: not valid TOML ({exc})") from None
    for section, keys in (("inverter", _TABLE1_KEYS), ("network", _NETWORK_KEYS)):
        table = raw.get(section)
        if not isinstance(table, dict):
            raise ValueError(f"plant file {source}: missing section [{section}]")
        missing = [k for k in keys if k not in table]
        if missing:
            raise ValueError(f"plant file {source}: [{section}] lacks {', '.join(missing)}")
    inv_raw = raw["inverter"]
    inverter = Inverter(**{k: inv_raw[k] for k in _TABLE1_KEYS}, LT=inv_raw.get("LT", 0.0))
    net = {k: float(raw["network"][k]) for k in _NETWORK_KEYS}
    grid = Grid.from_network(**net, U_ref=net["split_U_low"])
    LT = transformer_inductance(net["split_uz"], net["split_S_low"], net["split_U_low"],
                                net["f_grid"])
    f_s = check_positive("f_s", inv_raw.get("f_s", 1.5 / inverter.Td if inverter.Td else 20e3), "Hz")
    delays = [check_nonnegative("delays.values", d, "s")
              for d in raw.get("delays", {}).get("values", [inverter.Td])]
    return {"inverter": inverter, "network": net, "grid": grid, "LT": LT,
            "delays": delays, "f_s": f_s, "source": source,
            "published": dict(raw.get("published", {}))}
