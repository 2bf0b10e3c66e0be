"""Parameter dataclasses: one inverter (Table I) and the grid (Table V).

All values are SI. The dataclasses are frozen and validate themselves; the
physics lives in module-level functions elsewhere (`impedance.norton_model`).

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

The accepted range of every field is in :mod:`impedance.checks`.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from .checks import (ANGULAR_FREQUENCY_MAX, CAPACITANCE_MAX, COUNT_MAX, F_S_MAX, FREQUENCY_MAX,
                     GAIN_MAX, INDUCTANCE_MAX, RATING_MAX, RESISTANCE_MAX, TD_MAX, VDC_MAX,
                     check_nonnegative, check_positive, check_range)
from .errors import PVHostingError
from .gfm import GFM_CONTROLS, GridForming
from .pll import PLL, DCLink, FeedForward

__all__ = ["Inverter", "Grid", "load_plant", "check_inverter", "check_rl_grid",
           "lcl_resonance", "transformer_inductance", "INVERTER_FIELDS", "PARAMETER_RANGES"]

#: The Inverter's Table I fields: name -> (unit, upper bound, lower bound excluded);
#: the lower bound is 0.
INVERTER_FIELDS = {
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
                    for name, (unit, high, strict) in INVERTER_FIELDS.items()}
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
    pll : PLL, optional
        Synchronization (:class:`impedance.PLL`); default ``None``: the
        paper's inverter, whose current reference does not depend on its
        terminal voltage.
    dc_link : DCLink, optional
        DC-link voltage loop (:class:`impedance.pll.DCLink`); default ``None``.
    P : float, optional
        Active-power set-point per inverter [W], in [-rating, rating]
        (positive: injected into the grid); default ``None``, the rated power
        ``rating``. Used only by the operating point.
    Q : float, default 0
        Reactive-power set-point per inverter [var] (positive: injected,
        capacitive), ``|Q| <= rating``; default 0, unity power factor.
    feedforward : FeedForward, optional
        PCC-voltage feed-forward (:class:`impedance.pll.FeedForward`); default
        ``None``: none, the paper's controller. Needs ``pll``: only the dq
        model (:mod:`impedance.dq_model`) represents it, and the criteria pick
        that model by the PLL.
    gfm : GridForming, optional
        Grid-forming control of the same hardware
        (:class:`impedance.gfm.GridForming`); default ``None``: grid-following.
        Excludes ``pll``, ``dc_link`` and ``feedforward``.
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
    pll: object = None
    dc_link: object = None
    P: float | None = None
    Q: float = 0.0
    feedforward: object = None
    gfm: object = None

    def __post_init__(self):
        for name, (unit, high, strict) in INVERTER_FIELDS.items():
            object.__setattr__(self, name, check_range(name, getattr(self, name), unit, high,
                                                       low_open=strict))
        if self.pll is not None and not isinstance(self.pll, PLL):
            raise PVHostingError(f"pll must be an impedance.PLL or None, got {type(self.pll).__name__}")
        if self.dc_link is not None and not isinstance(self.dc_link, DCLink):
            raise PVHostingError(f"dc_link must be an impedance.pll.DCLink or None, "
                             f"got {type(self.dc_link).__name__}")
        if self.feedforward is not None:
            if not isinstance(self.feedforward, FeedForward):
                raise PVHostingError(f"feedforward must be an impedance.pll.FeedForward or None, "
                                 f"got {type(self.feedforward).__name__}")
            if self.pll is None:
                raise PVHostingError("feedforward needs a pll: only the dq model represents the "
                                 "feed-forward (the siso models of eqs. 6-9 do not)")
        if self.gfm is not None:
            if not isinstance(self.gfm, GridForming):
                raise PVHostingError(f"gfm must be an impedance.gfm.GridForming or None, "
                                     f"got {type(self.gfm).__name__}")
            used = [n for n in ("pll", "dc_link", "feedforward") if getattr(self, n) is not None]
            if used:
                raise PVHostingError(f"a grid-forming inverter (gfm) has no {', '.join(used)}; "
                                     "got both")
        if self.P is not None:
            object.__setattr__(self, "P", check_range("P", self.P, "W", self.rating,
                                                      low=-self.rating))
        object.__setattr__(self, "Q", check_range("Q", self.Q, "var", self.rating,
                                                  low=-self.rating))

    @property
    def active_power(self) -> float:
        """Active-power set-point [W]: ``P``, or ``rating`` when ``P`` is None."""
        return self.rating if self.P is None else self.P

    def with_pll(self, bandwidth: float, damping: float = 0.707,
                 measure: str = "terminal") -> "Inverter":
        """A copy with an SRF-PLL of natural frequency ``bandwidth`` [Hz], damping
        ratio ``damping`` [-] and measurement point ``measure`` (``"terminal"``, the
        default, or ``"bus"``; :class:`impedance.PLL`)."""
        return dataclasses.replace(self, pll=PLL(bandwidth, damping, measure))

    def with_gfm(self, control="vsm", **params) -> "Inverter":
        """A copy of the same hardware with grid-forming control
        (:class:`impedance.gfm.GridForming`), without PLL, dc link or feed-forward.

        ``control``: ``"droop"`` or ``"vsm"`` with the parameters ``params`` (the rest
        at their defaults), or a :class:`impedance.gfm.GridForming` (e.g. a plant
        file's, ``load_plant()["gfm"]``) with ``params`` changed in it."""
        if isinstance(control, GridForming):
            gfm = dataclasses.replace(control, **params) if params else control
        else:
            gfm = GridForming(control, **params)
        return dataclasses.replace(self, gfm=gfm, pll=None, dc_link=None, feedforward=None)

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


def check_inverter(inv, name: str = "inverter") -> Inverter:
    """``inv`` if it is an :class:`Inverter`, else an error naming ``name``."""
    if not isinstance(inv, Inverter):
        raise PVHostingError(f"{name} must be an Inverter, got {type(inv).__name__}")
    return inv


def lcl_resonance(inv: Inverter) -> float:
    """LCL resonance of the inverter behind its transformer leakage,
    ``sqrt((L1 + L2') / (L1 L2' Cf))`` with ``L2' = L2 + LT`` [rad/s]: the
    ``omega_res`` of eqs. 8-9 with ``L2'`` in place of ``L2``."""
    L2p = inv.L2 + inv.LT
    return math.sqrt((inv.L1 + L2p) / (inv.L1 * L2p * inv.Cf))


def check_rl_grid(grid, name: str = "grid", purpose: str = "") -> Grid:
    """``grid`` if it is a :class:`Grid` (R + sL), as the state-space, sampled-data,
    time-domain and dq models and the power flow require, else an error naming
    ``name`` (the parameter) and ``purpose`` (appended to "must be a Grid", e.g.
    " for the power flow"). The grid check that also takes ports is
    :func:`impedance.ports.check_grid`."""
    if not isinstance(grid, Grid):
        raise PVHostingError(f"{name} must be a Grid{purpose}, got {type(grid).__name__}")
    return grid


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
# Every key a plant file may hold, per section; anything else is an error (a
# misspelt key would otherwise be ignored silently).
_KNOWN_KEYS = {
    "inverter": _TABLE1_KEYS + ("LT", "f_s", "f_sw", "u_pv_rms"),
    "network": _NETWORK_KEYS,
    "delays": ("values",),
    "published": ("delay_limit",),
    "grid": ("default",),
    "pll": ("bandwidth", "damping", "measure", "feedforward_gain", "feedforward_cutoff"),
    "dc_link": ("C", "kp", "ki", "source", "Vdc_ref"),
    "gfm": ("control", "mp", "H", "D", "nq", "filter_cutoff", "current_bandwidth",
            "voltage_bandwidth", "Rv", "Rv_cutoff", "V_ref"),
}
#: Grids of a plant file without ``[grid.NAME]`` tables: Table V's network only.
NETWORK_GRID = "table_v"


class _PlantError(PVHostingError):
    pass


def _number(source: str, where: str, value, *, positive: bool = False) -> float:
    """A finite real number from a plant file, or a ValueError naming file and key."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _PlantError(f"plant file {source}: {where} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0 or (positive and v == 0):
        kind = "positive" if positive else "non-negative"
        raise _PlantError(f"plant file {source}: {where} must be finite and {kind}, got {value!r}")
    return v


def _read_text(path) -> tuple[str, str]:
    if path is None:
        return resources.files("impedance").joinpath("paper.toml").read_text(), \
            "paper.toml (packaged)"
    p = Path(path)
    if p.is_dir():
        raise PVHostingError(f"plant file {str(p)!r} is a directory, not a TOML file")
    if not p.exists():
        raise PVHostingError(f"plant file {str(p)!r} does not exist")
    try:
        return p.read_text(encoding="utf-8"), str(p)
    except UnicodeDecodeError:
        raise PVHostingError(f"plant file {str(p)!r} is not a text file (binary content); "
                         "expected TOML") from None
    except OSError as exc:
        raise PVHostingError(f"plant file {str(p)!r} cannot be read ({exc.strerror})") from None


def _grids(raw: dict, source: str, network_grid: Grid) -> tuple[dict, str]:
    """The named grids of a plant file and the name of the default one."""
    table = raw.get("grid")
    if table is None:
        return {NETWORK_GRID: network_grid}, NETWORK_GRID
    if not isinstance(table, dict):
        raise _PlantError(f"plant file {source}: grid must be a table ([grid]), got {table!r}")
    grids = {}
    for name, spec in table.items():
        if name == "default":
            continue
        where = f"[grid.{name}]"
        if not isinstance(spec, dict):
            raise _PlantError(f"plant file {source}: grid.{name} must be a table {where} with "
                              f"L [H] and R [Ohm], or from_network = true; got {spec!r}")
        unknown = sorted(set(spec) - {"L", "R", "from_network"})
        if unknown:
            raise _PlantError(f"plant file {source}: {where} has unknown key(s) "
                              f"{', '.join(unknown)}; known: L, R, from_network")
        if "from_network" in spec:
            if spec["from_network"] is not True or set(spec) != {"from_network"}:
                raise _PlantError(f"plant file {source}: {where} from_network must be true "
                                  "and alone (L and R then come from [network])")
            grids[name] = network_grid
            continue
        if "L" not in spec:
            raise _PlantError(f"plant file {source}: {where} lacks L [H]")
        grids[name] = Grid(L=_number(source, f"{where} L", spec["L"]),
                           R=_number(source, f"{where} R", spec.get("R", 0.0)))
    if not grids:
        raise _PlantError(f"plant file {source}: [grid] names no grid; add e.g. [grid.mine] "
                          "with L = 38e-6")
    default = table.get("default", next(iter(grids)) if len(grids) == 1 else None)
    if default is None:
        raise _PlantError(f"plant file {source}: [grid] default must name the default grid, "
                          f"one of {', '.join(grids)}")
    if default not in grids:
        raise _PlantError(f"plant file {source}: [grid] default = {default!r} is not one of "
                          f"the grids {', '.join(grids)}")
    return grids, default


def load_plant(path: str | Path | None = None) -> dict:
    """Read a plant file (the format of the packaged paper plant; ``pvhosting
    plant --write FILE`` writes a copy to start from).

    Every key of the file must be known (see ``_KNOWN_KEYS``); every error is a
    ``ValueError`` naming the file and the key.

    Grids: ``[grid.NAME]`` tables hold ``L`` [H] and ``R`` [Ohm] (default 0),
    or ``from_network = true`` for the grid computed from ``[network]``
    (:meth:`Grid.from_network`); ``[grid] default = "NAME"`` names the default.
    A file without ``[grid]`` has the one grid ``"table_v"`` from its network.
    The paper's plant has ``table_v`` and ``calibrated`` (L = 38 uH, R = 0,
    the fit of Table II), and its default is ``calibrated``, the grid that
    reproduces Tables II-IV.

    Parameters
    ----------
    path : str or Path, optional
        TOML file; default the paper's plant shipped with the package.

    Returns
    -------
    dict
        ``inverter``: :class:`Inverter` (``LT = 0``, the transformer is kept
        separate); ``network``: the Table V values as a dict (SI);
        ``grids``: dict name -> :class:`Grid`; ``grid``: the default one;
        ``grid_name``: its name; ``network_grid``: :meth:`Grid.from_network`
        of the file's network; ``LT``: split-winding leakage per inverter from
        :func:`transformer_inductance` [H]; ``delays``: list of delay classes
        [s]; ``f_s``: sampling frequency [Hz], in (0, ``F_S_MAX``];
        ``u_pv_rms``: rated phase voltage [V rms] (default 156 V, Table I);
        ``source``: the file read; ``published``: the paper's published
        results in the file, if any; ``pll``: the :class:`impedance.PLL` of
        the file's ``[pll]`` table (``bandwidth`` [Hz], ``damping`` [-],
        default 0.707, ``measure``, ``"terminal"`` (default) or ``"bus"``), or
        ``None``. The inverter itself never gets it
        (``plant["inverter"].pll is None``: the paper's inverter); use
        ``inverter.replace(pll=plant["pll"])``; ``feedforward``: the
        :class:`impedance.pll.FeedForward` of ``[pll]`` ``feedforward_gain``
        [-] and ``feedforward_cutoff`` [Hz] (optional; no key: no filter), or
        ``None`` when the file has no ``feedforward_gain`` (the default: off);
        ``gfm``: the :class:`impedance.gfm.GridForming` of the file's ``[gfm]``
        table, or ``None`` without one (below).

    Grid-forming control (``[gfm]``): the control that the plant's grid-forming
    units use, held apart from the inverter as ``[pll]`` is (``plant["inverter"].gfm
    is None``); ``inverter.with_gfm(plant["gfm"])`` gives the same hardware with it,
    and keyword arguments change single parameters
    (``inverter.with_gfm(plant["gfm"], H=4.0)``). Keys: ``control``, ``"droop"``
    (default) or ``"vsm"``, and the parameters of :class:`impedance.gfm.GridForming` by
    name and in its units: ``mp`` [p.u.] (droop only), ``H`` [s] and ``D`` [p.u.] (vsm
    only), ``nq`` [p.u.], ``filter_cutoff``, ``current_bandwidth``,
    ``voltage_bandwidth`` [Hz], ``Rv`` [Ohm], ``Rv_cutoff`` [Hz] (``false``: a steady
    virtual resistance), ``V_ref`` [V rms]; an absent key keeps the dataclass
    default. An unknown key, a parameter of the other control or a value out of
    range is an error naming the file and the key.
    """
    text, source = _read_text(path)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise PVHostingError(f"plant file {source}: not valid TOML ({exc})") from None
    try:
        return _parse_plant(raw, source)
    except _PlantError:
        raise
    except ValueError as exc:                   # a dataclass check: add the file
        raise PVHostingError(f"plant file {source}: {exc}") from None


def _parse_plant(raw: dict, source: str) -> dict:
    for section, keys in (("inverter", _TABLE1_KEYS), ("network", _NETWORK_KEYS)):
        table = raw.get(section)
        if not isinstance(table, dict):
            raise _PlantError(f"plant file {source}: missing section [{section}]")
        missing = [k for k in keys if k not in table]
        if missing:
            raise _PlantError(f"plant file {source}: [{section}] lacks {', '.join(missing)}")
    unknown = sorted(set(raw) - set(_KNOWN_KEYS))
    if unknown:
        raise _PlantError(f"plant file {source}: unknown section(s) {', '.join(unknown)}; "
                          f"known: {', '.join(_KNOWN_KEYS)}")
    for section, keys in _KNOWN_KEYS.items():
        table = raw.get(section, {})
        if not isinstance(table, dict):
            raise _PlantError(f"plant file {source}: {section} must be a table [{section}]")
        extra = sorted(k for k in table if k not in keys
                       and not (section == "grid" and isinstance(table[k], dict)))
        if extra:
            raise _PlantError(f"plant file {source}: [{section}] has unknown key(s) "
                              f"{', '.join(extra)}; known: {', '.join(keys)}")
    inv_raw = raw["inverter"]
    for key in _KNOWN_KEYS["inverter"]:         # types first: the dataclass names no file
        if key in inv_raw:
            _number(source, f"[inverter] {key}", inv_raw[key])
    try:
        inverter = Inverter(**{k: inv_raw[k] for k in _TABLE1_KEYS}, LT=inv_raw.get("LT", 0.0))
    except ValueError as exc:
        raise _PlantError(f"plant file {source}: [inverter] {exc}") from None
    net = {k: _number(source, f"[network] {k}", raw["network"][k],
                      positive=not k.startswith("line_")) for k in _NETWORK_KEYS}
    network_grid = Grid.from_network(**net, U_ref=net["split_U_low"])
    grids, default = _grids(raw, source, network_grid)
    LT = transformer_inductance(net["split_uz"], net["split_S_low"], net["split_U_low"],
                                net["f_grid"])
    f_s = _number(source, "[inverter] f_s",
                  inv_raw.get("f_s", 1.5 / inverter.Td if inverter.Td else 20e3), positive=True)
    if f_s > F_S_MAX:
        raise _PlantError(f"plant file {source}: [inverter] f_s must be in (0, {F_S_MAX:g}] Hz, "
                          f"got {f_s:g}")
    values = raw.get("delays", {}).get("values", [inverter.Td])
    if not isinstance(values, list):
        raise _PlantError(f"plant file {source}: [delays] values must be a list of delays [s], "
                          f"got {values!r}")
    delays = [_number(source, "[delays] values", d) for d in values]
    published = dict(raw.get("published", {}))
    for key, value in published.items():
        _number(source, f"[published] {key}", value)
    u_pv = _number(source, "[inverter] u_pv_rms", inv_raw.get("u_pv_rms", 156.0), positive=True)
    pll = feedforward = None
    if "pll" in raw:                            # beyond the paper's inverter
        pll_raw = raw["pll"]
        for key in _KNOWN_KEYS["pll"]:
            if key in pll_raw and key != "measure":
                _number(source, f"[pll] {key}", pll_raw[key])
        if "bandwidth" not in pll_raw:
            raise _PlantError(f"plant file {source}: [pll] lacks bandwidth [Hz]")
        try:
            pll = PLL(pll_raw["bandwidth"], pll_raw.get("damping", 0.707),
                      pll_raw.get("measure", "terminal"))
        except ValueError as exc:
            raise _PlantError(f"plant file {source}: [pll] {exc}") from None
        if "feedforward_gain" in pll_raw:       # optional; absent: no feed-forward
            try:
                feedforward = FeedForward(pll_raw["feedforward_gain"],
                                          pll_raw.get("feedforward_cutoff"))
            except ValueError as exc:
                raise _PlantError(f"plant file {source}: [pll] {exc}") from None
        elif "feedforward_cutoff" in pll_raw:
            raise _PlantError(f"plant file {source}: [pll] feedforward_cutoff needs "
                              "feedforward_gain [-]")
    dc_link = None
    if "dc_link" in raw:                        # optional outer loop; absent: none (the paper's)
        dc_raw = raw["dc_link"]
        for key in ("C", "kp", "ki", "Vdc_ref"):
            if key in dc_raw:
                _number(source, f"[dc_link] {key}", dc_raw[key])
        missing = [k for k in ("C", "kp", "ki") if k not in dc_raw]
        if missing:
            raise _PlantError(f"plant file {source}: [dc_link] lacks {', '.join(missing)}")
        try:
            dc_link = DCLink(dc_raw["C"], dc_raw["kp"], dc_raw["ki"],
                             dc_raw.get("source", "power"), dc_raw.get("Vdc_ref"))
        except ValueError as exc:
            raise _PlantError(f"plant file {source}: [dc_link] {exc}") from None
    gfm = _gfm_table(raw, source)
    return {"pll": pll, "feedforward": feedforward, "dc_link": dc_link, "gfm": gfm,
            "inverter": inverter,
            "network": net,
            "grids": grids, "grid": grids[default],
            "grid_name": default, "network_grid": network_grid, "LT": LT,
            "delays": delays, "f_s": f_s, "u_pv_rms": u_pv, "source": source,
            "published": published}


def _gfm_table(raw: dict, source: str):
    """The :class:`impedance.gfm.GridForming` of the plant file's ``[gfm]`` table, or
    ``None`` without one (:func:`load_plant`)."""
    if "gfm" not in raw:
        return None
    table = raw["gfm"]
    control = table.get("control", "droop")
    if not isinstance(control, str):
        raise _PlantError(f"plant file {source}: [gfm] control must be one of "
                          f"{', '.join(GFM_CONTROLS)} (a string), got {control!r}")
    params = {}
    for key, value in table.items():
        if key == "control":
            continue
        if key == "Rv_cutoff" and value is False:   # a steady virtual resistance
            params[key] = None
            continue
        params[key] = _number(source, f"[gfm] {key}", value)
    try:
        return GridForming(control, **params)
    except ValueError as exc:
        raise _PlantError(f"plant file {source}: [gfm] {exc}") from None
