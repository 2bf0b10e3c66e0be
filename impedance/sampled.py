"""Exact sampled-data model of a population of digitally controlled inverters
on a common bus (Sections II and V of the paper, without the ``exp(-s Td)``
approximation).

What is modelled
----------------
Per inverter class ``k`` (``N_k`` identical inverters, states aggregated: the
class behaves like one inverter whose current enters the bus ``N_k`` times):

* the LCL filter and the transformer leakage ``LT`` (Fig. 2, eqs. 6-7)::

      L1 di1/dt = v - uc,   Cf duc/dt = i1 - i2,   (L2 + LT) di2/dt = uc - u_bus;

* the common bus behind ``Grid(L, R)`` and the grid voltage ``u_g``:
  ``u_bus = u_g + R i_g + L di_g/dt`` with ``i_g = sum_k N_k i2_k``. The
  inductors ``L2'_k = L2_k + LT_k`` and ``L`` form a cutset, so ``u_bus`` is
  algebraic. Substituting ``di2_k/dt = (uc_k - u_bus)/L2'_k`` gives::

      u_bus (1 + L sum_k N_k/L2'_k) = L sum_k N_k uc_k/L2'_k + R sum_k N_k i2_k + u_g

  and the plant state per class is ``(i1, uc, i2)``, nothing for the grid.
  With ``L = R = 0`` (or all ``N_k = 0``) the bus is stiff, ``u_bus = u_g``:
  a class of count 0 is "the inverter alone";
* synchronous sampling of ``i2`` and of the capacitor current
  ``i_c = i1 - i2`` at ``t = k Ts``;
* the PR controller of eq. 1 discretized (:data:`DISCRETIZATIONS`), acting on
  ``i_ref - i2``, and capacitor-current active damping ``-kd i_c``; the
  command is ``c_k = kpwm (Gc(z)(i_ref - i2) - kd i_c)``, ``kpwm = Vdc/2``;
* the inverter voltage ``v`` held by a zero-order hold (the PWM average) and
  updated ``lambda Ts`` after each sample, ``lambda = Td/Ts - 0.5``: the
  total delay ``Td`` of the continuous model (eq. 4) is the computation delay
  ``lambda Ts`` plus the half period of the ZOH. Writing
  ``lambda = d + mu`` (integer ``d >= 0``, ``0 <= mu < 1``), the command
  computed at sample ``k`` applies on ``[(k + lambda) Ts, (k + 1 + lambda) Ts)``;
  within the period ``[k Ts, (k+1) Ts)`` the held voltage is ``c_{k-d-1}``
  until ``k Ts + mu Ts`` and ``c_{k-d}`` after. ``Td = 1.5 Ts`` (75 us at
  20 kHz) is ``lambda = 1``; 67.5 .. 82.5 us is ``lambda = 0.85 .. 1.15``.

Between samples the plant is integrated exactly with matrix exponentials of
the augmented matrices ``[[A, B], [0, 0]]`` over the pieces of the period
between the switching instants ``mu_k Ts`` of all classes (no ODE solver).
The result is the one-period closed-loop state-transition matrix ``Phi``
acting on (plant, controller, delay-line) states: the sampled closed loop is
stable iff its spectral radius is below 1 (``criteria.sampled``).

Differential modes
------------------
Inside a class with ``N_k > 1`` the differences between inverters see a stiff
bus: they are the dynamics of the inverter alone (with ``LT``), which the
aggregated ``Phi`` does not contain. :func:`alone_model` builds them.

State layout
------------
Plant states of all classes first (``i1, uc, i2`` per class), then the
controller states (two per class), then the delay line (the last ``m_k``
commands of class ``k``, newest first, ``m_k = d_k + (mu_k > 0)``).
:attr:`SampledModel.labels` names every state.
"""

from __future__ import annotations

import functools
import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .checks import check_positive
from .parameters import Grid, Inverter, check_inverter, check_rl_grid, load_plant
from .errors import PVHostingError

__all__ = ["DISCRETIZATIONS", "DelaySplit", "DiscretePR", "HeldMap", "SampledModel",
           "check_discretization", "sampling_period", "delay_split", "pr_discrete",
           "held_input_map", "expm_batch", "closed_loop_matrix", "ContinuousPlant",
           "plant_matrices", "sampled_model", "alone_model", "transition_family",
           "transition_map", "sampled_admittance", "check_classes", "rated_voltage"]

#: PR discretizations by name (the method parameter of the functions below).
#:
#: ``"tustin_prewarp"`` (default): bilinear transform
#: ``s = (omega_0 / tan(omega_0 Ts / 2)) (z - 1)/(z + 1)``; it maps
#: ``s = j omega_0`` exactly onto ``z = exp(j omega_0 Ts)``, so the discrete
#: resonant term equals ``kr`` (its peak) exactly at the fundamental and the
#: controller keeps zero steady-state error at 50 Hz.
#:
#: ``"tustin"``: plain bilinear transform ``s = (2/Ts)(z - 1)/(z + 1)``; the
#: resonance moves to ``omega = (2/Ts) atan(omega_0 Ts/2)``, at 20 kHz about
#: 1 mHz below 50 Hz (``omega_0 Ts/2 = 0.0079``, relative shift
#: ``(omega_0 Ts)^2/12 = 2e-5``), which with ``omega_i = pi`` lowers the gain
#: at 50 Hz by a few parts in 1e5 -- negligible here, but not at low ``f_s``.
DISCRETIZATIONS = {
    "tustin_prewarp": "bilinear transform pre-warped at omega_0 (resonance exactly at omega_0)",
    "tustin": "bilinear transform s = (2/Ts)(z-1)/(z+1) (resonance slightly below omega_0)",
}

#: Largest number of inverter classes the model accepts.
MAX_CLASSES = 64


def check_discretization(method: str) -> str:
    """Return ``method`` if it names a PR discretization, else raise ``ValueError``."""
    if not isinstance(method, str) or method not in DISCRETIZATIONS:
        raise PVHostingError(f"discretization must be one of {', '.join(DISCRETIZATIONS)}; "
                         f"got {method!r}")
    return method


@functools.lru_cache(maxsize=1)
def _plant_sampling_frequency() -> float:
    return float(load_plant()["f_s"])


def sampling_period(Ts: float | None = None) -> float:
    """The sampling period: ``Ts`` checked, or ``1/f_s`` of the paper's plant
    (``f_s = 20 kHz`` in ``data/paper.toml``, ``Ts = 50 us``) when ``None`` [s]."""
    if Ts is None:
        return 1.0 / _plant_sampling_frequency()
    return check_positive("Ts", Ts, "s")


@functools.lru_cache(maxsize=1)
def _packaged_rated_voltage() -> float:
    raw = tomllib.loads(resources.files("impedance").joinpath("paper.toml").read_text())
    return check_positive("u_pv_rms", raw["inverter"].get("u_pv_rms", 156.0), "V")


def rated_voltage(path=None) -> float:
    """Rated phase voltage ``u_pv(rms)`` [V rms] of a plant file's ``[inverter]``.

    Parameters
    ----------
    path : str or Path, optional
        Plant file (the format of ``data/paper.toml``); default the packaged
        paper plant (Table I: 156 V). A file without ``u_pv_rms`` gets the
        packaged value.
    """
    if path is None:
        return _packaged_rated_voltage()
    p = Path(path)
    if not p.is_file():
        raise PVHostingError(f"plant file {str(p)!r} does not exist")
    try:
        raw = tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise PVHostingError(f"plant file {str(p)}: not valid TOML ({exc})") from None
    inv = raw.get("inverter", {})
    if not isinstance(inv, dict) or "u_pv_rms" not in inv:
        return _packaged_rated_voltage()
    value = inv["u_pv_rms"]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PVHostingError(f"plant file {str(p)}: [inverter] u_pv_rms must be a number [V], "
                         f"got {value!r}")
    return check_positive("u_pv_rms", value, "V")


class DelaySplit(NamedTuple):
    """The computation delay ``lambda Ts = Td - Ts/2`` split as ``lambda = d + mu``."""
    lam: float   #: ``lambda = Td/Ts - 0.5`` [-]
    d: int       #: whole samples of delay [-]
    mu: float    #: fraction of a period, ``0 <= mu < 1`` [-]


def delay_split(Td: float, Ts: float) -> DelaySplit:
    """Split the total delay into whole and fractional sampling periods.

    Parameters
    ----------
    Td : float
        Total digital delay, computation plus ZOH (eq. 4) [s].
    Ts : float
        Sampling period [s].

    Returns
    -------
    DelaySplit
        ``lam = Td/Ts - 0.5``, ``d = floor(lam)``, ``mu = lam - d``; ``lam``
        within 1e-9 of an integer is taken as that integer.

    Raises
    ------
    ValueError
        If ``Td < Ts/2`` (``lambda < 0``: the command would act before the
        sample it is computed from).
    """
    Ts = check_positive("Ts", Ts, "s")
    try:
        Td = float(Td)
    except (TypeError, ValueError):
        raise PVHostingError(f"Td must be a real number [s], got {Td!r}") from None
    if not math.isfinite(Td):
        raise PVHostingError(f"Td must be finite [s], got {Td!r}")
    lam = Td / Ts - 0.5
    if abs(lam - round(lam)) < 1e-9:
        lam = float(round(lam))
    if lam < 0:
        raise PVHostingError(f"Td = {Td!r} s with Ts = {Ts!r} s gives lambda = Td/Ts - 0.5 = {lam:.6g} "
                         f"< 0; the sampled model needs Td >= Ts/2 = {Ts / 2!r} s")
    d = int(math.floor(lam))
    return DelaySplit(lam=lam, d=d, mu=lam - d)


class DiscretePR(NamedTuple):
    """State space of the discrete PR controller: ``xi+ = A xi + B e``,
    ``y = C xi + D e``, ``e = i_ref - i2`` [A], ``y`` in the units of eq. 1."""
    A: np.ndarray   #: (2, 2)
    B: np.ndarray   #: (2, 1)
    C: np.ndarray   #: (1, 2)
    D: np.ndarray   #: (1, 1)


def pr_discrete(inv: Inverter, Ts: float, method: str = "tustin_prewarp") -> DiscretePR:
    """The PR controller of eq. 1, discretized.

    ``Gc(s) = kp + 2 kr omega_i s / (s^2 + 2 omega_i s + omega_0^2)`` in
    controllable canonical form, mapped by the bilinear transform
    ``s = K (z - 1)/(z + 1)`` with ``K = omega_0 / tan(omega_0 Ts / 2)``
    (``"tustin_prewarp"``) or ``K = 2/Ts`` (``"tustin"``), see
    :data:`DISCRETIZATIONS`. (A bilinear transform with constant ``K`` is the
    Tustin rule of the fictitious period ``2/K``.)

    Parameters
    ----------
    inv : Inverter
    Ts : float
        Sampling period [s].
    method : str, default "tustin_prewarp"

    Returns
    -------
    DiscretePR
    """
    check_discretization(method)
    Ts = check_positive("Ts", Ts, "s")
    check_inverter(inv, "inv")
    return _pr_discrete(inv.kp, inv.kr, inv.omega_i, inv.omega_0, Ts, method)


@functools.lru_cache(maxsize=256)
def _pr_discrete(kp, kr, wi, w0, Ts, method) -> DiscretePR:
    if method == "tustin_prewarp":
        if not w0 * Ts < math.pi:
            raise PVHostingError(f"pre-warping needs omega_0 * Ts < pi, got omega_0 = {w0!r} rad/s, "
                             f"Ts = {Ts!r} s")
        K = w0 / math.tan(w0 * Ts / 2)
    else:
        K = 2.0 / Ts
    A = np.array([[0.0, 1.0], [-w0**2, -2 * wi]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[0.0, 2 * kr * wi]])
    D = np.array([[kp]])
    # bilinear transform of period T = 2/K (as scipy.signal.cont2discrete "bilinear"):
    # Ad = (I - A/K)^-1 (I + A/K), Bd = (I - A/K)^-1 B (2/K), Cd = C (I - A/K)^-1,
    # Dd = D + C Bd / 2
    inv_ima = np.linalg.inv(np.eye(2) - A / K)
    Bd = inv_ima @ B * (2.0 / K)
    out = DiscretePR(A=inv_ima @ (np.eye(2) + A / K), B=Bd, C=C @ inv_ima, D=D + 0.5 * (C @ Bd))
    for a in out:
        a.setflags(write=False)
    return out


class HeldMap(NamedTuple):
    """One period of a plant driven by delayed zero-order-held inputs.

    ``x_{k+1} = F x_k + sum_n G[n] u_{k-n}``, ``n = 0 .. len(G) - 1``.
    """
    F: np.ndarray          #: (..., nx, nx)
    G: tuple               #: of (..., nx, nu) arrays, one per lag n
    lags: tuple            #: per input j, the number of past commands it needs ``m_j``


def expm_batch(M) -> np.ndarray:
    """Matrix exponential of a stack of small real matrices, shape (..., n, n).

    Scaling and squaring with the degree-15 Taylor polynomial: ``X = M / 2^s``
    with ``||X||_1 <= 1/2``, truncation error below ``0.5^16/16! = 7e-19``
    relative; the polynomial by Paterson-Stockmeyer (``X^2, X^3, X^4``, then
    Horner in ``X^4`` with cubic coefficients: 6 products instead of 14); only
    matrix products, so it is vectorized over the stack by numpy.
    (``scipy.linalg.expm`` loops over the stack with threaded BLAS calls, which
    on a busy machine costs ten times more.) Agrees with ``scipy.linalg.expm``
    to ~1e-14 for the plant matrices here.
    """
    M = np.asarray(M, dtype=float)
    n = M.shape[-1]
    norm = np.max(np.sum(np.abs(M), axis=-2), axis=-1)
    s = int(max(0, math.ceil(math.log2(max(float(np.max(norm, initial=0.0)), 1e-300) / 0.5))))
    X = M / 2.0**s
    X2 = X @ X
    X3 = X2 @ X
    X4 = X2 @ X2
    eye = np.eye(n)
    c = [1.0 / math.factorial(k) for k in range(16)]

    def cubic(j):                                   # sum_i c[4j + i] X^i, i = 0..3
        return c[4 * j] * eye + c[4 * j + 1] * X + c[4 * j + 2] * X2 + c[4 * j + 3] * X3
    E = cubic(3)
    for j in (2, 1, 0):
        E = cubic(j) + E @ X4
    for _ in range(s):
        E = E @ E
    return E


def held_input_map(A, B, Ts: float, lam) -> HeldMap:
    """Exact one-period map of ``dx/dt = A x + B v`` with delayed ZOH inputs.

    Input ``j`` holds the command ``u_{k-d_j-1}`` on ``[k Ts, k Ts + mu_j Ts)``
    and ``u_{k-d_j}`` on ``[k Ts + mu_j Ts, (k+1) Ts)``, ``lam_j = d_j + mu_j``.
    The period is cut at every distinct ``mu_j Ts``; on each piece of length
    ``tau`` the plant moves by ``expm([[A, B], [0, 0]] tau) = [[E, Gamma], [0, I]]``.

    Parameters
    ----------
    A : array_like, shape (..., nx, nx)
        Continuous state matrix (leading dimensions are a batch) [1/s].
    B : array_like, shape (nx, nu) or (..., nx, nu)
        Input matrix.
    Ts : float
        Sampling period [s].
    lam : array_like, shape (nu,)
        Computation delay of each input in periods, ``>= 0`` [-].

    Returns
    -------
    HeldMap
    """
    A = np.asarray(A, dtype=float)
    nx = A.shape[-1]
    B = np.broadcast_to(np.asarray(B, dtype=float), A.shape[:-1] + (np.shape(B)[-1],))
    nu = B.shape[-1]
    lam = np.atleast_1d(np.asarray(lam, dtype=float))
    if lam.shape != (nu,):
        raise PVHostingError(f"lam must have one entry per input ({nu}), got shape {lam.shape}")
    if np.any(lam < 0) or not np.all(np.isfinite(lam)):
        raise PVHostingError(f"lam must be finite and >= 0 [-], got {lam.tolist()}")
    d = np.floor(lam).astype(int)
    mu = lam - d
    cuts = np.unique(np.concatenate([[0.0, 1.0], mu[mu > 0]]))
    batch = A.shape[:-2]
    M = np.zeros(batch + (nx + nu, nx + nu))
    M[..., :nx, :nx] = A
    M[..., :nx, nx:] = B
    F = np.broadcast_to(np.eye(nx), batch + (nx, nx)).copy()
    n_lags = int(np.max(d + (mu > 0))) + 1
    G = [np.zeros(batch + (nx, nu)) for _ in range(n_lags)]
    for a, b in zip(cuts[:-1], cuts[1:]):
        Phi = expm_batch(M * ((b - a) * Ts))
        E, Gam = Phi[..., :nx, :nx], Phi[..., :nx, nx:]
        F = E @ F
        for n in range(n_lags):
            G[n] = E @ G[n]
        lag = np.where(a < mu, d + 1, d)          # which command input j holds on [a, b)
        for j in range(nu):
            G[lag[j]][..., :, j] += Gam[..., :, j]
    return HeldMap(F=F, G=tuple(G), lags=tuple(int(x) for x in d + (mu > 0)))


def check_classes(population, name: str = "population") -> tuple[tuple[Inverter, float], ...]:
    """Minimal check of a population (``criteria.population.check_population`` does it fully):
    a non-empty sequence of ``(Inverter, count)`` with finite counts >= 0."""
    if isinstance(population, (str, bytes)) or not isinstance(population, Sequence):
        raise PVHostingError(f"{name} must be a sequence of (Inverter, count) pairs, "
                         f"got {type(population).__name__}")
    if len(population) == 0:
        raise PVHostingError(f"{name} is empty: at least one (Inverter, count) class is needed")
    if len(population) > MAX_CLASSES:
        raise PVHostingError(f"{name} has {len(population)} classes, at most {MAX_CLASSES} supported")
    out = []
    for i, item in enumerate(population):
        if not (isinstance(item, Sequence) and len(item) == 2 and isinstance(item[0], Inverter)):
            raise PVHostingError(f"{name}[{i}] must be an (Inverter, count) pair, got {item!r}")
        try:
            count = float(item[1])
        except (TypeError, ValueError):
            raise PVHostingError(f"{name}[{i}] count must be a number of inverters, "
                             f"got {item[1]!r}") from None
        if not math.isfinite(count) or count < 0:
            raise PVHostingError(f"{name}[{i}] count must be finite and >= 0, got {item[1]!r}")
        out.append((item[0], count))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class SampledModel:
    """The sampled closed loop of a population, one period at a time.

    Attributes
    ----------
    Phi : ndarray, shape (nz, nz)
        One-period state-transition matrix, ``z_{k+1} = Phi z_k`` (with the
        exogenous states, if any, evolving inside it).
    labels : tuple of str
        Name of each state, e.g. ``"i2[0]"``, ``"xi1[1]"``, ``"c[2](k-1)"``,
        ``"w_cos"``.
    bus : ndarray, shape (nz,)
        ``u_bus = bus @ z`` at the sample instants [V].
    i2 : ndarray of int
        Index of each class's ``i2`` in ``z``.
    n_plant : int
        Number of plant states (they come first; exogenous states last among them).
    Ts : float
        Sampling period [s].
    splits : tuple of DelaySplit
        Per class.
    classes : tuple of (Inverter, float)
    grid : Grid
    discretization : str
    """
    Phi: np.ndarray
    labels: tuple
    bus: np.ndarray
    i2: np.ndarray
    n_plant: int
    Ts: float
    splits: tuple
    classes: tuple
    grid: Grid
    discretization: str


class _Parts(NamedTuple):
    A0: np.ndarray        # plant without the bus coupling
    beta: np.ndarray      # i2 rows: 1/L2'
    B: np.ndarray         # inverter voltages
    gamma_unit: np.ndarray  # per class: d(bus numerator)/dN_k over states, (K, nx)
    dD: np.ndarray        # per class: dD/dN_k = L/L2'_k
    g_exo: np.ndarray     # bus numerator from exogenous states (u_g)
    Ac: np.ndarray        # controller
    Bx: np.ndarray
    Cx: np.ndarray
    Cxi: np.ndarray
    lam: np.ndarray
    labels: list
    i2: np.ndarray


def _parts(classes, grid: Grid, Ts: float, method: str, exo: tuple | None) -> _Parts:
    """Everything but the counts. ``exo = (omega_g, Ug, Iref per class)`` adds
    the states ``(cos omega_g t, sin omega_g t)``: ``u_g = Ug cos``, ``i_ref = Iref cos``."""
    K = len(classes)
    nx = 3 * K + (2 if exo else 0)
    A0 = np.zeros((nx, nx))
    B = np.zeros((nx, K))
    beta = np.zeros(nx)
    gamma_unit = np.zeros((K, nx))
    dD = np.zeros(K)
    g_exo = np.zeros(nx)
    labels = []
    for k, (inv, _) in enumerate(classes):
        i1, uc, i2 = 3 * k, 3 * k + 1, 3 * k + 2
        Lp = inv.L2 + inv.LT
        A0[i1, uc] = -1.0 / inv.L1
        A0[uc, i1], A0[uc, i2] = 1.0 / inv.Cf, -1.0 / inv.Cf
        A0[i2, uc] = 1.0 / Lp
        B[i1, k] = 1.0 / inv.L1
        beta[i2] = 1.0 / Lp
        gamma_unit[k, uc] = grid.L / Lp
        gamma_unit[k, i2] = grid.R
        dD[k] = grid.L / Lp
        labels += [f"i1[{k}]", f"uc[{k}]", f"i2[{k}]"]
    if exo:
        omega_g, Ug, _ = exo
        wc, ws = 3 * K, 3 * K + 1
        A0[wc, ws], A0[ws, wc] = -omega_g, omega_g
        g_exo[wc] = Ug
        labels += ["w_cos", "w_sin"]
    splits = [delay_split(inv.Td, Ts) for inv, _ in classes]
    Ac = np.zeros((2 * K, 2 * K))
    Bx = np.zeros((2 * K, nx))
    Cx = np.zeros((K, nx))
    Cxi = np.zeros((K, 2 * K))
    for k, (inv, _) in enumerate(classes):
        pr = pr_discrete(inv, Ts, method)
        e = np.zeros(nx)                      # e = i_ref - i2
        e[3 * k + 2] = -1.0
        if exo:
            e[3 * K] = exo[2][k]
        ic = np.zeros(nx)                     # i_c = i1 - i2
        ic[3 * k], ic[3 * k + 2] = 1.0, -1.0
        sl = slice(2 * k, 2 * k + 2)
        Ac[sl, sl] = pr.A
        Bx[sl] = pr.B @ e[None, :]
        Cx[k] = inv.kpwm * (pr.D[0, 0] * e - inv.kd * ic)
        Cxi[k, sl] = inv.kpwm * pr.C[0]
    labels += [f"xi{j + 1}[{k}]" for k in range(K) for j in range(2)]
    return _Parts(A0=A0, beta=beta, B=B, gamma_unit=gamma_unit, dD=dD, g_exo=g_exo, Ac=Ac,
                  Bx=Bx, Cx=Cx, Cxi=Cxi, lam=np.array([s.lam for s in splits]), labels=labels,
                  i2=np.array([3 * k + 2 for k in range(K)]))


def _bus_row(p: _Parts, counts) -> np.ndarray:
    """Coefficients of u_bus over the plant states, (..., nx)."""
    counts = np.asarray(counts, dtype=float)
    num = counts @ p.gamma_unit + p.g_exo          # (..., nx)
    D = 1.0 + counts @ p.dD                        # (...,)
    return num / D[..., None]


def closed_loop_matrix(held: HeldMap, Ac, Bx, Cx, Cxi) -> np.ndarray:
    """One-period transition matrix of a held plant under a discrete controller.

    The controller measures the plant state at the sample,
    ``xi_{k+1} = Ac xi_k + Bx x_k`` and commands ``u_k = Cx x_k + Cxi xi_k``;
    the plant moves by ``x_{k+1} = F x_k + sum_n G[n] u_{k-n}``
    (:func:`held_input_map`). The state is ``z = (x, xi, q)`` with the delay
    line ``q`` holding, for each input ``j``, ``u_{k-1} .. u_{k-m_j}``
    (``m_j = held.lags[j]``) in that order.

    Parameters
    ----------
    held : HeldMap
        Possibly batched over leading dimensions.
    Ac : array_like, shape (nxi, nxi)
    Bx : array_like, shape (nxi, nx)
    Cx : array_like, shape (nu, nx)
    Cxi : array_like, shape (nu, nxi)

    Returns
    -------
    ndarray, shape (..., nz, nz)
        ``nz = nx + nxi + sum(lags)``.
    """
    F = np.asarray(held.F)
    nx = F.shape[-1]
    Ac = np.asarray(Ac, dtype=float)
    Ac = Ac.reshape(0, 0) if Ac.size == 0 else np.atleast_2d(Ac)
    nxi = Ac.shape[0]
    if Ac.shape != (nxi, nxi):
        raise PVHostingError(f"Ac must be square, got shape {Ac.shape}")
    Cx = np.atleast_2d(np.asarray(Cx, dtype=float))
    nu = Cx.shape[0]
    Bx = np.asarray(Bx, dtype=float).reshape(nxi, nx)
    Cxi = np.asarray(Cxi, dtype=float).reshape(nu, nxi)
    batch = F.shape[:-2]
    lags = held.lags
    if len(lags) != nu:
        raise PVHostingError(f"the held map has {len(lags)} inputs, the controller {nu} commands")
    qoff = np.concatenate([[0], np.cumsum(lags)]).astype(int)
    nz = nx + nxi + int(qoff[-1])
    Phi = np.zeros(batch + (nz, nz))
    X, XI, Q = slice(0, nx), slice(nx, nx + nxi), nx + nxi
    G0 = held.G[0]
    Phi[..., X, X] = F + G0 @ Cx
    Phi[..., X, XI] = G0 @ Cxi
    Phi[..., XI, X] = Bx
    Phi[..., XI, XI] = Ac
    for j in range(nu):
        for n in range(1, lags[j] + 1):
            q = Q + qoff[j] + n - 1
            Phi[..., X, q] += held.G[n][..., :, j]
            if n == 1:
                Phi[..., q, X] = Cx[j]
                Phi[..., q, XI] = Cxi[j]
            else:
                Phi[..., q, q - 1] = 1.0
    return Phi


def _assemble(p: _Parts, counts, Ts: float) -> tuple[np.ndarray, np.ndarray, list]:
    """Batched Phi over the leading dimension of ``counts`` (..., K)."""
    bus = _bus_row(p, counts)
    A = p.A0 - p.beta[:, None] * bus[..., None, :]
    held = held_input_map(A, p.B, Ts, p.lam)
    Phi = closed_loop_matrix(held, p.Ac, p.Bx, p.Cx, p.Cxi)
    labels = list(p.labels) + [f"c[{j}](k-{n})" for j, m in enumerate(held.lags)
                               for n in range(1, m + 1)]
    bus_z = np.zeros(Phi.shape[:-1])
    bus_z[..., :A.shape[-1]] = bus
    return Phi, bus_z, labels


class ContinuousPlant(NamedTuple):
    """The continuous plant of a population with the bus eliminated.

    ``dx/dt = A x + B v + Bg u_g`` and ``u_bus = bus @ x + bus_g u_g`` with
    ``x = (i1, uc, i2)`` per class and ``v`` the inverter voltages.
    """
    A: np.ndarray      #: (3K, 3K) [1/s]
    B: np.ndarray      #: (3K, K) [A/(V s)]
    Bg: np.ndarray     #: (3K,) [A/(V s)]
    bus: np.ndarray    #: (3K,) [V per state unit]
    bus_g: float       #: [-]
    labels: tuple


def plant_matrices(population, grid: Grid) -> ContinuousPlant:
    """Continuous plant of a population on the common bus (module docstring):
    the LCL filters with ``L2 + LT``, and ``u_bus`` eliminated algebraically.

    Parameters
    ----------
    population : sequence of (Inverter, count)
    grid : Grid

    Returns
    -------
    ContinuousPlant
    """
    classes = check_classes(population)
    check_rl_grid(grid)
    Ts = sampling_period(None)
    p = _parts(tuple((inv.with_delay(max(inv.Td, Ts / 2)), n) for inv, n in classes), grid, Ts,
               "tustin", None)
    counts = np.array([n for _, n in classes])
    bus = _bus_row(p, counts)
    D = 1.0 + counts @ p.dD
    return ContinuousPlant(A=p.A0 - p.beta[:, None] * bus[None, :], B=p.B, Bg=-p.beta / D,
                           bus=bus, bus_g=1.0 / D, labels=tuple(p.labels))


def transition_map(classes, grid: Grid, Ts: float, discretization: str, counts,
                   exo: tuple | None = None) -> tuple[np.ndarray, np.ndarray, list]:
    """The one-period transition matrix of classes already checked (:func:`check_classes`).

    Parameters
    ----------
    classes : tuple of (Inverter, float)
    grid : Grid
    Ts : float
        Sampling period [s].
    discretization : str
        PR discretization, see :data:`DISCRETIZATIONS`.
    counts : array_like, shape (..., K)
        Counts of the ``K`` classes; leading axes are a batch.
    exo : (omega_g, Ug, Iref per class), optional
        Adds the exogenous states ``(cos omega_g t, sin omega_g t)`` with the grid
        voltage ``u_g = Ug cos`` [V] and the current references ``i_ref = Iref cos``
        [A] (the periodic steady state a simulation starts from); default none, the
        small-signal loop.

    Returns
    -------
    Phi : ndarray, shape (..., nz, nz)
    bus : ndarray, shape (..., nz)
        The bus voltage as a row over the states.
    labels : list of str
        The state names.
    """
    return _assemble(_parts(classes, grid, Ts, discretization, exo), counts, Ts)


def sampled_model(population, grid: Grid, Ts: float | None = None,
                  discretization: str = "tustin_prewarp") -> SampledModel:
    """The one-period closed-loop transition matrix of a population.

    Parameters
    ----------
    population : sequence of (Inverter, count)
        Classes on the common bus (already validated, e.g. by
        ``criteria.population.check_population``; checked here only minimally). A class
        of count 0 is kept: it does not load the bus and its states are those
        of the inverter alone on the bus.
    grid : Grid
        Grid behind the common bus.
    Ts : float, optional
        Sampling period [s]; default ``1/f_s`` of the plant file (50 us).
    discretization : str, default "tustin_prewarp"
        PR discretization, see :data:`DISCRETIZATIONS`.

    Returns
    -------
    SampledModel
        With ``u_g = 0`` and ``i_ref = 0`` (the small-signal loop); its
        eigenvalues are those of the aggregated closed loop (not the
        differential modes; see :func:`alone_model`).
    """
    classes = check_classes(population)
    check_rl_grid(grid)
    Ts = sampling_period(Ts)
    check_discretization(discretization)
    counts = np.array([c for _, c in classes])
    p = _parts(classes, grid, Ts, discretization, None)
    Phi, bus, labels = _assemble(p, counts, Ts)
    return SampledModel(Phi=Phi, labels=tuple(labels), bus=bus, i2=p.i2, n_plant=3 * len(classes),
                        Ts=Ts, splits=tuple(delay_split(inv.Td, Ts) for inv, _ in classes),
                        classes=classes, grid=grid, discretization=discretization)


def alone_model(inv: Inverter, Ts: float | None = None,
                discretization: str = "tustin_prewarp") -> SampledModel:
    """The sampled closed loop of one inverter alone on a stiff bus (with ``LT``).

    These are also the differential modes inside a class of ``N > 1``
    identical inverters on any grid.
    """
    check_inverter(inv, "inv")
    return sampled_model(((inv, 0.0),), Grid(L=0.0), Ts, discretization)


def transition_family(population, grid: Grid, index: int, counts, Ts: float | None = None,
                      discretization: str = "tustin_prewarp") -> np.ndarray:
    """``Phi`` for many counts of one class, the other counts fixed (vectorized).

    Parameters
    ----------
    population : sequence of (Inverter, count)
        The count of class ``index`` is ignored.
    grid : Grid
    index : int
        The class whose count varies.
    counts : array_like, shape (n,)
        Its counts, finite and >= 0.
    Ts, discretization
        As for :func:`sampled_model`.

    Returns
    -------
    ndarray, shape (n, nz, nz)
        ``Phi`` at each count, states as in :func:`sampled_model`.
    """
    classes = check_classes(population)
    check_rl_grid(grid)
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) \
            or not 0 <= index < len(classes):
        raise PVHostingError(f"index must be an integer from 0 to {len(classes) - 1}, got {index!r}")
    n = np.atleast_1d(np.asarray(counts, dtype=float))
    if n.ndim != 1 or not np.all(np.isfinite(n)) or np.any(n < 0):
        raise PVHostingError("counts must be a 1-D array of finite counts >= 0")
    Ts = sampling_period(Ts)
    check_discretization(discretization)
    C = np.tile(np.array([c for _, c in classes]), (n.size, 1))
    C[:, index] = n
    Phi, _, _ = transition_map(classes, grid, Ts, discretization, C)
    return Phi


def sampled_admittance(inv: Inverter, frequency, Ts: float | None = None,
                       discretization: str = "tustin_prewarp") -> np.ndarray:
    """Small-signal admittance of one inverter on a stiff bus from the exact
    sampled-data model: the fundamental-to-fundamental harmonic response.

    What is computed. The bus voltage is a continuous sinusoid
    ``u_bus = exp(j w t)``. In the periodic steady state of the sampled loop
    every signal is ``exp(j w t)`` times a ``Ts``-periodic function, i.e. a
    sum of harmonics at ``w + n 2 pi/Ts``. Exactly:

    1. Over one period the bus voltage moves the plant by
       ``W = int_0^Ts exp(A (Ts - t)) B_u exp(j w t) dt`` (Van Loan:
       top-right block of ``expm([[A, B_u], [0, j w]] Ts)``), so the sampled
       loop obeys ``z_{k+1} = Phi z_k + [W; 0] exp(j w k Ts)``, whose
       steady state is ``z_s = (exp(j w Ts) I - Phi)^{-1} [W; 0]``; this
       includes every alias the samples of ``i2`` and ``i_c`` pick up.
    2. The commands are ``c_k = c_s exp(j w k Ts)``; the delayed ZOH voltage
       has the fundamental component
       ``V_0 = c_s exp(-j w lambda Ts) (1 - exp(-j w Ts)) / (j w Ts)``.
    3. The plant is time-invariant, so the fundamental of its state is
       ``X_0 = (j w I - A)^{-1} (B_u + B_v V_0)``; the result is
       ``-i2`` component of ``X_0`` (currents out of the inverter).

    The continuous model of eqs. 7-9 replaces the ZOH and sampler by
    ``exp(-s Td)`` with ``Td = (lambda + 1/2) Ts``; the two differ by the
    factor ``sin(w Ts/2)/(w Ts/2)`` of the ZOH (1.6 % at 2 kHz, 6.5 % at
    4 kHz, at 20 kHz), the aliases the samples pick up, and the discrete PR.
    For the paper's inverter (Td = 67.5 .. 82.5 us, LT = 0 or 21 uH) the
    relative difference to ``norton(inv, s, "exact").Y_pv`` is below 1.2 %
    up to 300 Hz and below 4 % up to 2 kHz (largest near the closed-loop
    mode at ~700 Hz); it reaches 5 % at 3 kHz and 15 .. 37 % around the LCL
    resonance at 4-5 kHz. A brute-force time-domain simulation agrees with
    this function to 1e-6 (``tests/impedance/test_sampled.py``).

    Parameters
    ----------
    inv : Inverter
        ``LT`` included.
    frequency : array_like
        Frequencies [Hz], positive and below ``f_s/2``.
    Ts, discretization
        As for :func:`sampled_model`.

    Returns
    -------
    ndarray of complex
        Admittance [S], comparable to ``norton(inv, s).Y_pv``.
    """
    from scipy.linalg import expm  # scipy where it is used: ``import impedance`` stays quick
    model = alone_model(inv, Ts, discretization)
    Ts = model.Ts
    f = np.atleast_1d(np.asarray(frequency, dtype=float))
    if f.ndim != 1 or not np.all(np.isfinite(f)) or np.any(f <= 0) or np.any(f >= 0.5 / Ts):
        raise PVHostingError(f"frequency must be a 1-D array of frequencies in (0, f_s/2 = "
                         f"{0.5 / Ts:g}) [Hz]")
    p = _parts(model.classes, Grid(L=0.0), Ts, discretization, None)
    A = p.A0                                   # stiff bus: u_bus is the input
    Bu = -p.beta                               # di2/dt = (uc - u_bus)/L2'
    Bv = p.B[:, 0]
    nz = model.Phi.shape[0]
    lam = model.splits[0].lam
    # command row over z: c_k = Cx x + Cxi xi (the first delay state is c_{k-1})
    crow = np.zeros(nz)
    crow[:3], crow[3:5] = p.Cx[0], p.Cxi[0]
    out = np.empty(f.size, dtype=complex)
    M = np.zeros((4, 4), dtype=complex)
    M[:3, :3], M[:3, 3] = A * Ts, Bu * Ts
    for i, fi in enumerate(f):
        w = 2 * np.pi * fi
        M[3, 3] = 1j * w * Ts
        W = expm(M)[:3, 3]
        rhs = np.zeros(nz, dtype=complex)
        rhs[:3] = W
        zs = np.linalg.solve(np.exp(1j * w * Ts) * np.eye(nz) - model.Phi, rhs)
        cs = crow @ zs
        V0 = cs * np.exp(-1j * w * lam * Ts) * (1 - np.exp(-1j * w * Ts)) / (1j * w * Ts)
        X0 = np.linalg.solve(1j * w * np.eye(3) - A, Bu + Bv * V0)
        out[i] = -X0[2]
    return out
