"""Continuous-time state-space models built from the circuit (Fig. 2, Fig. 3).

The models are built from the circuit equations, not from the transfer
functions of eqs. 8-9, so that they are an independent check of the Norton
model and give the closed-loop poles as eigenvalues.

Per inverter (one *class* of identical inverters):

* plant: ``L1 di1/dt = v - uc``, ``Cf duc/dt = i1 - i2``,
  ``(L2 + LT) di2/dt = uc - u_bus`` (``L2`` and the transformer leakage
  ``LT`` carry the same current, so they are one inductance ``L2' = L2 + LT``);
* PR controller, eq. 1, on the error ``e = i_ref - i2``: two states in a
  rotated controllable form ``p1' = w0 p2``, ``p2' = -w0 p1 - 2 wi p2 + e``,
  whose output ``p2 = s/(s^2 + 2 wi s + w0^2) e``;
* controller output ``w = kpwm (Gc e - kd (i1 - i2))`` (capacitor-current
  active damping), delayed by the Pade approximant of ``exp(-s Td)`` of order
  ``m``: ``m`` states of a balanced realization of the all-pass in
  ``x = s Td`` (:func:`pade_realization`), so that ``v = P(s Td) w``.

A population (eqs. 10, 14, 15) of classes ``k`` with counts ``N_k`` on one
common bus behind the grid ``u_bus = u_g + R i_g + L di_g/dt``: identical
inverters of a class move together in the modes that couple to the grid, so
each class is represented by one inverter whose current counts ``N_k`` times
at the bus, ``i_g = sum_k N_k i2_k``. The bus node joins only inductors (the
``L2'_k`` and ``L``): an inductor cutset, so ``i_g`` is not a state and
``u_bus`` is eliminated algebraically. With
``di2_k/dt = (uc_k - u_bus)/L2'_k``,

    u_bus = u_g + R sum_k N_k i2_k + L sum_k N_k (uc_k - u_bus)/L2'_k

    u_bus (1 + L sum_k N_k/L2'_k) = u_g + sum_k N_k (R i2_k + L uc_k/L2'_k)

The counts enter this bus row linearly, so the system matrix is a rank-one,
linear-fractional function of the counts::

    A(N) = A_open + b_bus (sum_k N_k h_k) / (1 + sum_k N_k a_k)

with ``A_open`` the block diagonal of the classes on a stiff bus, ``b_bus``
the bus-voltage column, ``h_k`` the bus row of class ``k`` and
``a_k = L/L2'_k``. :meth:`StateSpace.matrix` re-evaluates it for other
counts without rebuilding anything; :func:`count_family` isolates one
varying count for root loci. The differential modes inside a class (count
above one) see a stiff bus: they are the inverter alone,
:func:`inverter_statespace`.

Feeders. Class ``k`` may reach the bus through a feeder ``R_f,k + s L_f,k``
that its ``N_k`` inverters share (the convention of :mod:`criteria.nyquist`):
it carries ``N_k i2_k``. Its terminal node ``u_k`` joins only inductors too
(the ``L2'_k`` of its inverters and ``L_f,k``), so it is eliminated like the
bus: from ``u_k = u_bus + N_k (R_f,k i2_k + L_f,k di2_k/dt)``,

    (L2'_k + N_k L_f,k) di2_k/dt = uc_k - N_k R_f,k i2_k - u_bus

so the aggregated class sees ``N_k L_f,k`` and ``N_k R_f,k`` in series with
each of its inverters. With ``g_k = L2'_k/(L2'_k + N_k L_f,k)`` the ``i2_k``
row and the bus-voltage entry of class ``k`` are scaled by ``g_k`` (and gain
the resistive term), and so are ``a_k`` and the ``uc_k`` entry of ``h_k``
(``h_k`` gains ``-a_k g_k N_k R_f,k i2_k``). The counts then no longer enter
linearly; :meth:`StateSpace.matrix` and :meth:`CountFamily.matrix` apply
these factors for each set of counts. The differential modes of a class
still see a stiff node (their currents cancel in the feeder): they are the
inverter alone, without its feeder.

Scaling
-------
States are per unit and time is in units of ``1/omega_ref``: ``tau =
omega_ref t`` with ``omega_ref`` the highest LCL resonance
``sqrt((L1 + L2')/(L1 L2' Cf))`` of the classes; voltages per unit of
``V_b`` (the largest ``kpwm``), the currents of class ``k`` per unit of
``I_b,k = V_b/(omega_ref L1_k)``. Then the plant, controller and bus entries
are of order one whatever the SI magnitudes (``L ~ 1e-5`` H, ``Cf ~ 1e-4``
F, ``Td ~ 1e-4`` s), the delay entries are of order ``1/(omega_ref Td)``, and
the eigenvalues come out accurate; :meth:`StateSpace.eigenvalues` returns
them in rad/s. A delay of ``Td = 0`` has no delay states.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from math import isfinite, sqrt

import numpy as np

from .delay import DELAY_MODELS, check_delay_model, pade_coefficients, pade_order
from .checks import check_positive
from .parameters import Grid, Inverter, check_inverter, check_rl_grid, lcl_resonance
from .errors import PVHostingError

__all__ = ["StateSpace", "DQStateSpace", "CountFamily", "pade_realization", "rational_delay_order",
           "inverter_statespace", "population_statespace", "count_family", "class_block",
           "CLASS_STATES", "I1", "UC", "I2", "P1", "P2"]

_PADE_NAMES = tuple(name for name in DELAY_MODELS if name != "exact")

#: State offsets inside one class block (:func:`class_block`): the currents ``i1``,
#: ``i2``, the capacitor voltage ``uc``, the PR controller's ``p1``, ``p2``; the
#: delay states follow.
I1, UC, I2, P1, P2 = range(5)
CLASS_STATES = ("i1", "uc", "i2", "p1", "p2")     #: their names


def rational_delay_order(delay: str) -> int:
    """Pade order ``m`` of a rational delay model; ``ValueError`` for ``"exact"``.

    Parameters
    ----------
    delay : str
        A name from :data:`impedance.delay.DELAY_MODELS`.

    Returns
    -------
    int
        ``m`` of ``"pade<m>"``.
    """
    check_delay_model(delay)
    if delay == "exact":
        raise PVHostingError("delay 'exact' has no finite state-space realization: the pole "
                         "method needs a rational delay model, one of "
                         + ", ".join(_PADE_NAMES))
    return pade_order(delay)


@lru_cache(maxsize=None)
def _pade_realization(order: int):
    import scipy.linalg  # scipy where it is used: ``import impedance`` stays quick
    num, den = pade_coefficients(order)
    m = order
    # substitute x = c y so that the monic denominator in y has coefficients of order one
    c = (den[0] / den[m]) ** (1.0 / m)
    dy = den * c ** np.arange(m + 1)
    ny = num * c ** np.arange(m + 1)
    dy, ny = dy / dy[m], ny / dy[m]
    D = ny[m]                                   # (-1)^m, the all-pass feedthrough
    rem = ny[:m] - D * dy[:m]                   # strictly proper part, ascending
    # controllable companion form in y
    A = np.zeros((m, m))
    A[:-1, 1:] = np.eye(m - 1)
    A[-1, :] = -dy[:m]
    B = np.zeros(m)
    B[-1] = 1.0
    C = rem.copy()
    # square-root balancing: equal, diagonal Gramians (all ones for an all-pass)
    Wc = scipy.linalg.solve_continuous_lyapunov(A, -np.outer(B, B))
    Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -np.outer(C, C))
    Lc = np.linalg.cholesky((Wc + Wc.T) / 2)
    Lo = np.linalg.cholesky((Wo + Wo.T) / 2)
    U, sv, Vt = np.linalg.svd(Lo.T @ Lc)
    T = Lc @ Vt.T / np.sqrt(sv)
    Ti = (U / np.sqrt(sv)).T @ Lo.T
    Ab, Bb, Cb = Ti @ A @ T, Ti @ B, C @ T
    # back to x = c y: P = Cb (x/c - Ab)^-1 Bb; split c evenly between B and C (stays balanced)
    out = (c * Ab, sqrt(c) * Bb, sqrt(c) * Cb, float(D))
    for arr in out[:3]:
        arr[np.abs(arr) < 1e-13 * np.abs(arr).max()] = 0.0   # round-off of structural zeros
        arr.setflags(write=False)
    return out


def pade_realization(order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Balanced state-space realization of the ``(m, m)`` Pade approximant of ``exp(-x)``.

    ``P(x) = C (x I - A)^-1 B + D`` equals ``sum(num[k] x**k)/sum(den[k] x**k)``
    of :func:`impedance.delay.pade_coefficients` in the normalized variable
    ``x = s Td``. The realization is balanced (both Gramians are the
    identity, the Hankel singular values of an all-pass being all one), so its
    entries are of the order of the pole magnitudes (a few units) instead of
    the raw coefficients' spread of ``(2m)!/m!``.

    Parameters
    ----------
    order : int
        ``m``, 1 to 6.

    Returns
    -------
    A : ndarray, shape (m, m)
    B : ndarray, shape (m,)
    C : ndarray, shape (m,)
    D : float
        ``(-1)**m``.
        Read-only arrays (cached).
    """
    pade_coefficients(order)                    # validates order
    return _pade_realization(int(order))


@dataclass(frozen=True, eq=False)
class StateSpace:
    """A scaled continuous-time state-space model (see the module docstring).

    ``dx/dtau = A x + B u``, ``y = C x + D u`` in per-unit quantities with
    ``tau = omega_ref t``; the SI value of a state, input or output is its
    per-unit value times ``state_scale``, ``input_scale``, ``output_scale``.

    Attributes
    ----------
    A, B, C, D : ndarray
        Scaled system matrices for the counts :attr:`counts`.
    omega_ref : float
        Time scale [rad/s].
    state_names, input_names, output_names : tuple of str
        E.g. ``"i2[0]"`` (grid-side current of class 0), ``"z1[1]"`` (first
        delay state of class 1), ``"u_g"``, ``"i_ref[0]"``, ``"i_g"``,
        ``"u_bus"``.
    state_scale, input_scale, output_scale : ndarray
        SI value of one per-unit of each [A or V].
    delay : str
        Delay model.
    counts : tuple of float
        Counts of the classes (empty for an inverter on a stiff bus).
    A_open : ndarray
        ``A`` with the bus voltage as an input (all classes on a stiff bus).
    bus_column : ndarray, shape (n,)
        Effect of the per-unit bus voltage on ``dx/dtau``.
    bus_rows : ndarray, shape (classes, n)
        ``h_k``: per-unit bus voltage contribution of one inverter of class
        ``k`` (``R i2_k + L uc_k/L2'_k`` in per unit).
    bus_weights : ndarray, shape (classes,)
        ``a_k = L/L2'_k`` [-].
    feeder_ratio : ndarray, shape (classes,)
        ``L_f,k / L2'_k`` of each class's feeder [-] (zeros without feeders).
    feeder_resistance : ndarray, shape (classes,)
        ``R_f,k`` per unit of the class's impedance base ``V_b/I_b,k`` [-]
        (zeros without feeders).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    omega_ref: float
    state_names: tuple
    state_scale: np.ndarray
    input_names: tuple
    input_scale: np.ndarray
    output_names: tuple
    output_scale: np.ndarray
    delay: str
    counts: tuple
    A_open: np.ndarray
    bus_column: np.ndarray
    bus_rows: np.ndarray
    bus_weights: np.ndarray
    feeder_ratio: np.ndarray = None
    feeder_resistance: np.ndarray = None

    def __post_init__(self):
        for name in ("feeder_ratio", "feeder_resistance"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.zeros(len(self.counts)))

    @property
    def order(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    def _counts(self, counts) -> np.ndarray:
        if counts is None:
            return np.asarray(self.counts, dtype=float)
        N = np.asarray(counts, dtype=float).reshape(-1)
        if N.shape != (len(self.counts),):
            raise PVHostingError(f"counts must have {len(self.counts)} entries, got {N.shape[0]}")
        if not np.all(np.isfinite(N)) or np.any(N < 0):
            raise PVHostingError(f"counts must be finite and non-negative, got {N.tolist()}")
        return N

    def matrix(self, counts=None) -> np.ndarray:
        """Scaled ``A`` for other counts: ``A_open + b_bus (N.h)/(1 + N.a)``
        (with the feeder factors of the module docstring, if any).

        Parameters
        ----------
        counts : array_like, optional
            One count per class; default :attr:`counts`.
        """
        if not self.counts:
            return self.A
        N = self._counts(counts)
        A, b, H, a = _with_feeders(self.A_open, self.bus_column, self.bus_rows, self.bus_weights,
                                   _i2_rows(self.state_names, len(N)), N, self.feeder_ratio,
                                   self.feeder_resistance)
        return A + np.outer(b, N @ H) / (1.0 + N @ a)

    def eigenvalues(self, counts=None) -> np.ndarray:
        """Eigenvalues of the system (the closed-loop poles) [rad/s]."""
        import scipy.linalg
        return self.omega_ref * scipy.linalg.eigvals(self.matrix(counts))

    def transfer(self, s) -> np.ndarray:
        """SI transfer matrix from the inputs to the outputs at ``s`` [rad/s].

        Returns
        -------
        ndarray of complex, shape ``s.shape + (outputs, inputs)``
            Output [A or V] per input [V or A].
        """
        s = np.asarray(s, dtype=complex)
        sn = s.reshape(-1) / self.omega_ref
        eye = np.eye(self.order)
        G = np.empty((sn.size, len(self.output_names), len(self.input_names)), dtype=complex)
        for i, x in enumerate(sn):
            G[i] = self.C @ np.linalg.solve(x * eye - self.A, self.B) + self.D
        G *= self.output_scale[:, None] / self.input_scale[None, :]
        return G.reshape(s.shape + G.shape[1:])

    def si(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The model in SI units and seconds: ``dx/dt = A x + B u``, ``y = C x + D u``.

        Badly scaled by nature; for display and for other tools.
        """
        Ts, Tu, Ty = self.state_scale, self.input_scale, self.output_scale
        w = self.omega_ref
        # x = Ts x~, u = Tu u~, y = Ty y~, t = tau / omega_ref
        return (w * self.A * Ts[:, None] / Ts[None, :],
                w * self.B * Ts[:, None] / Tu[None, :],
                self.C * Ty[:, None] / Ts[None, :],
                self.D * Ty[:, None] / Tu[None, :])


def _i2_rows(state_names, classes: int) -> np.ndarray:
    """State index of ``i2[k]`` for each class ``k``."""
    where = {name: i for i, name in enumerate(state_names)}
    return np.array([where[f"i2[{k}]"] for k in range(classes)], dtype=int)


def _with_feeders(A, b, H, a, rows, N, ratio, resistance):
    """``(A, b, H, a)`` with the class feeders applied at counts ``N`` (module
    docstring): the ``i2_k`` row and bus entry scaled by ``g_k = 1/(1 + N_k
    L_f,k/L2'_k)`` plus the feeder resistance, and ``h_k``, ``a_k`` likewise.
    Returns the inputs themselves when there is no feeder."""
    ratio, resistance = np.asarray(ratio, dtype=float), np.asarray(resistance, dtype=float)
    if not (np.any(ratio) or np.any(resistance)):
        return A, b, H, a
    A, b, H, a = A.copy(), b.copy(), np.array(H, dtype=float), np.array(a, dtype=float)
    for k, i2 in enumerate(rows):
        if not (ratio[k] or resistance[k]):
            continue
        g = 1.0 / (1.0 + N[k] * ratio[k])
        uc = i2 + (UC - I2)
        A[i2] *= g                              # (L2' + N Lf) di2/dt = uc - N Rf i2 - u_bus
        A[i2, i2] += g * N[k] * resistance[k] * b[i2]      # b[i2] = -L1/L2'
        b[i2] *= g
        H[k, i2] -= a[k] * g * N[k] * resistance[k]
        H[k, uc] *= g
        a[k] *= g
    return A, b, H, a


@dataclass(frozen=True, eq=False)
class CountFamily:
    """``A(N) = A_fixed + b (h0 + N h1)/(d0 + N d1)``: one class's count ``N`` varies.

    With a feeder on the varying class, its ``i2`` row, its entry of ``b``,
    ``h1`` and ``d1`` carry the feeder factors of the module docstring at
    ``N`` (the fixed classes' feeders are in ``A_fixed``, ``b``, ``h0``,
    ``d0``).

    Attributes
    ----------
    A_fixed : ndarray
        ``A_open`` of the population [per unit].
    b : ndarray
        Bus-voltage column.
    h0, h1 : ndarray
        Bus row of the fixed classes (weighted by their counts) and of one
        inverter of the varying class.
    d0, d1 : float
        ``1 + sum_fixed N_k a_k`` and ``a_varying``.
    omega_ref : float
        Time scale [rad/s].
    index : int
        Position of the varying class in the population.
    feeder_ratio, feeder_resistance : float
        The varying class's feeder, as in :class:`StateSpace` [-].
    row : int
        State index of the varying class's ``i2``.
    """

    A_fixed: np.ndarray
    b: np.ndarray
    h0: np.ndarray
    h1: np.ndarray
    d0: float
    d1: float
    omega_ref: float
    index: int
    feeder_ratio: float = 0.0
    feeder_resistance: float = 0.0
    row: int = -1

    @staticmethod
    def _counts(counts) -> np.ndarray:
        """``counts`` as a flat float array, or an error naming the first one that is not
        a finite count >= 0."""
        N = np.asarray(counts, dtype=float).reshape(-1)
        bad = ~np.isfinite(N) | (N < 0)
        if np.any(bad):
            raise PVHostingError(f"count must be finite and non-negative, got "
                                 f"{float(N[np.argmax(bad)])!r}")
        return N

    def matrix(self, count: float) -> np.ndarray:
        """Scaled system matrix for the varying count ``count``."""
        N = float(self._counts(count)[0])
        A, b, h1, d1 = _with_feeders(self.A_fixed, self.b, self.h1[None, :], [self.d1], [self.row],
                                     [N], [self.feeder_ratio], [self.feeder_resistance])
        return A + np.outer(b, self.h0 + N * h1[0]) / (self.d0 + N * d1[0])

    def eigenvalues(self, count: float) -> np.ndarray:
        """Closed-loop poles for the varying count ``count`` [rad/s]."""
        import scipy.linalg
        return self.omega_ref * scipy.linalg.eigvals(self.matrix(count), check_finite=False)

    def matrices(self, counts) -> np.ndarray:
        """:meth:`matrix` of each of ``counts``, stacked (``len(counts), n, n``): the same
        operations, so the same values, built at once where the varying class has no
        feeder."""
        N = self._counts(counts)
        if self.feeder_ratio or self.feeder_resistance:
            return np.stack([self.matrix(c) for c in N])
        rows = self.h0[None, :] + N[:, None] * self.h1[None, :]
        return self.A_fixed[None] + self.b[None, :, None] * rows[:, None, :] \
            / (self.d0 + N * self.d1)[:, None, None]

    def eigenvalues_at(self, counts) -> np.ndarray:
        """Closed-loop poles for each of ``counts``, shape ``(len(counts), n)`` [rad/s]
        (one batched eigenvalue call; each row in LAPACK's order)."""
        return self.omega_ref * np.linalg.eigvals(self.matrices(counts))


def class_block(inv: Inverter, m: int, omega_ref: float, V_b: float) -> dict:
    """Per-unit model of one inverter with the bus voltage as an input (module docstring).

    Parameters
    ----------
    inv : Inverter
    m : int
        Pade order of the delay (``m`` delay states when ``Td > 0``, none at ``Td = 0``).
    omega_ref : float
        Time scale [rad/s].
    V_b : float
        Voltage base [V].

    Returns
    -------
    dict
        ``A`` (n, n), ``b_bus`` and ``b_ref`` (n,): the bus-voltage and current-reference
        columns; ``names``: the state names (:data:`CLASS_STATES`, then ``z1`` ...);
        ``scale``: the SI value of one per-unit of each state; ``I_b``: the current base
        [A]; ``L2p``: ``L2 + LT`` [H]; ``delay_rows``: ``(Ap, Bw)`` such that the delay
        rows of ``A`` are ``k Ap`` (on the delay columns) plus ``k Bw``, with
        ``k = 1/(omega_ref Td)`` (None when ``Td = 0``; :func:`delay_scan_eigenvalues`).
    """
    L2p = inv.L2 + inv.LT
    I_b = V_b / (omega_ref * inv.L1)
    g = inv.kpwm / (omega_ref * inv.L1)        # kpwm I_b / V_b
    w0, wi = inv.omega_0 / omega_ref, inv.omega_i / omega_ref
    nd = m if inv.Td > 0 else 0
    n = 5 + nd
    A = np.zeros((n, n))
    b_bus = np.zeros(n)
    b_ref = np.zeros(n)
    # controller output before the delay, per unit voltage: w = wx.x + wr i_ref
    wx = np.zeros(n)
    wx[I1] = -g * inv.kd
    wx[I2] = g * (inv.kd - inv.kp)
    wx[P2] = 2.0 * g * inv.kr * wi
    wr = g * inv.kp
    if nd:
        Ap, Bp, Cp, Dp = pade_realization(m)
        k = 1.0 / (omega_ref * inv.Td)        # x = s Td = (s/omega_ref) omega_ref Td
        Z = slice(5, 5 + nd)
        Bw = np.outer(Bp, wx)
        A[Z, Z] = k * Ap
        A[Z, :] += k * Bw
        b_ref[Z] = k * Bp * wr
        vx = Dp * wx
        vx[Z] += Cp
        vr = Dp * wr
    else:
        vx, vr, Ap, Bw = wx, wr, None, None
    A[I1] = vx                                 # L1 di1/dt = v - uc
    A[I1, UC] -= 1.0
    b_ref[I1] = vr
    kc = 1.0 / (omega_ref**2 * inv.L1 * inv.Cf)  # Cf duc/dt = i1 - i2
    A[UC, I1], A[UC, I2] = kc, -kc
    A[I2, UC] = inv.L1 / L2p                  # L2' di2/dt = uc - u_bus
    b_bus[I2] = -inv.L1 / L2p
    A[P1, P2] = w0                            # PR controller, eq. 1, on e = i_ref - i2
    A[P2, P1] = -w0
    A[P2, P2] = -2.0 * wi
    A[P2, I2] = -1.0
    b_ref[P2] = 1.0
    names = CLASS_STATES + tuple(f"z{j + 1}" for j in range(nd))
    scale = np.array([I_b, V_b, I_b, I_b, I_b] + [V_b] * nd)
    return {"A": A, "b_bus": b_bus, "b_ref": b_ref, "names": names, "scale": scale,
            "I_b": I_b, "L2p": L2p, "delay_rows": None if Ap is None else (Ap, Bw)}


def inverter_statespace(inverter: Inverter, delay: str = "pade2",
                        omega_ref: float | None = None) -> StateSpace:
    """One inverter alone on a stiff bus (``u_bus = u_g``), with ``LT``.

    Parameters
    ----------
    inverter : Inverter
        Inverter parameters.
    delay : str, default "pade2"
        Rational delay model ``"pade1"`` ... ``"pade6"``.
    omega_ref : float, optional
        Time scale [rad/s]; default the LCL resonance
        ``sqrt((L1 + L2')/(L1 L2' Cf))``.

    Returns
    -------
    StateSpace
        Inputs ``u_g`` (the bus voltage) [V], ``i_ref[0]`` [A]; output
        ``i2[0]`` [A]. Its transfer functions are ``-Y_pv`` and ``H_pv`` of
        eqs. 6-7; its eigenvalues are the zeros of
        :func:`impedance.norton_model.characteristic`.
    """
    inv = check_inverter(inverter)
    m = rational_delay_order(delay)
    w = lcl_resonance(inv) if omega_ref is None else check_positive("omega_ref", omega_ref, "rad/s")
    V_b = inv.kpwm
    blk = class_block(inv, m, w, V_b)
    n = blk["A"].shape[0]
    C = np.zeros((1, n))
    C[0, I2] = 1.0
    names = tuple(f"{x}[0]" for x in blk["names"])
    return StateSpace(A=blk["A"], B=np.column_stack([blk["b_bus"], blk["b_ref"]]), C=C,
                      D=np.zeros((1, 2)), omega_ref=w, state_names=names,
                      state_scale=blk["scale"], input_names=("u_g", "i_ref[0]"),
                      input_scale=np.array([V_b, blk["I_b"]]), output_names=("i2[0]",),
                      output_scale=np.array([blk["I_b"]]), delay=delay, counts=(),
                      A_open=blk["A"], bus_column=blk["b_bus"], bus_rows=np.zeros((0, n)),
                      bus_weights=np.zeros(0))


def delay_scan_eigenvalues(inverter: Inverter, delay: str, Td) -> np.ndarray:
    """Poles of one inverter alone on a stiff bus (:func:`inverter_statespace`, with
    ``LT``) for each delay of ``Td`` at once, shape ``(len(Td), 5 + m)`` [rad/s].

    The delay enters the system matrix only through ``k = 1/(omega_ref Td)`` times fixed
    rows (``delay_rows`` of :func:`class_block`), so the matrices of
    ``inverter_statespace(inverter.with_delay(Td_i), delay)`` are broadcast from one block
    (by the same operations) and their eigenvalues found in one batched call (each row in
    LAPACK's order).

    Parameters
    ----------
    inverter : Inverter
        Its own ``Td`` is ignored.
    delay : str
        Rational delay model ``"pade1"`` ... ``"pade6"``.
    Td : array_like
        Delays, each positive and finite [s].
    """
    inv = check_inverter(inverter)
    m = rational_delay_order(delay)
    Td = np.asarray(Td, dtype=float).reshape(-1)
    if Td.size == 0 or not np.all(np.isfinite(Td)) or np.any(Td <= 0):
        raise PVHostingError(f"Td must hold positive finite delays [s], got {Td.tolist()[:8]}")
    w = lcl_resonance(inv)
    blk = class_block(inv.with_delay(float(Td[0])), m, w, inv.kpwm)
    Ap, Bw = blk["delay_rows"]
    k = (1.0 / (w * Td))[:, None, None]
    A = np.broadcast_to(blk["A"], (Td.size,) + blk["A"].shape).copy()
    A[:, 5:, :] = k * Bw                     # as class_block: A[Z, Z] = k Ap; A[Z, :] += k Bw
    A[:, 5:, 5:] = k * Ap + k * Bw[:, 5:]
    return w * np.linalg.eigvals(A)


def _check_classes(population) -> tuple:
    try:
        items = tuple(population)
    except TypeError:
        raise PVHostingError("population must be a sequence of (Inverter, count) pairs") from None
    if not items:
        raise PVHostingError("population must hold at least one (Inverter, count) class")
    out = []
    for i, item in enumerate(items):
        try:
            inv, count = item
        except (TypeError, ValueError):
            raise PVHostingError(f"population[{i}] must be an (Inverter, count) pair, got {item!r}") from None
        check_inverter(inv, f"population[{i}][0]")
        try:
            N = float(count)
        except (TypeError, ValueError):
            raise PVHostingError(f"population[{i}] count must be a number, got {count!r}") from None
        if not isfinite(N) or N < 0:
            raise PVHostingError(f"population[{i}] count must be finite and non-negative, got {count!r}")
        out.append((inv, N))
    return tuple(out)


def _check_feeders(feeders, h: int) -> list:
    """``feeders``: None, or one Grid (or None, no feeder) per class."""
    if feeders is None:
        return [None] * h
    if isinstance(feeders, (str, bytes, Grid)):
        raise PVHostingError(f"feeders must be a sequence of Grid or None, one per class, "
                         f"got {type(feeders).__name__}")
    try:
        fd = list(feeders)
    except TypeError:
        raise PVHostingError(f"feeders must be a sequence of Grid or None, one per class, "
                         f"got {type(feeders).__name__}") from None
    if len(fd) != h:
        raise PVHostingError(f"feeders must give one Grid or None per class ({h}), got {len(fd)}")
    for i, f in enumerate(fd):
        if f is not None:
            check_rl_grid(f, name=f"feeders[{i}]")
    return fd


def population_statespace(population, grid: Grid, delay: str = "pade2",
                          omega_ref: float | None = None, feeders=None) -> StateSpace:
    """Aggregated model of a population on a common bus behind ``Grid(L, R)``.

    One representative inverter per class; its grid-side current counts
    ``N_k`` times in ``i_g``. The bus voltage is eliminated algebraically
    (module docstring). Its characteristic equation is eq. 13 / eq. 15's
    ``1 + Z_g(s) sum_k N_k Y_pv,k(s) = 0`` times the characteristic
    polynomials of the classes. Classes with count 0 are kept (their states
    see the bus but do not load it, so they contribute the poles of the
    inverter alone); drop them beforehand if they do not exist.

    Parameters
    ----------
    population : sequence of (Inverter, float)
        Classes and counts (see :func:`criteria.population.check_population`).
    grid : Grid
        Grid seen from the common bus.
    delay : str, default "pade2"
        Rational delay model ``"pade1"`` ... ``"pade6"``; every class uses its
        own ``Td``.
    omega_ref : float, optional
        Time scale [rad/s]; default the highest LCL resonance of the classes.
    feeders : sequence of (Grid or None), optional
        One per class, in population order: a series ``R + s L`` between the
        class and the bus, shared by that class's inverters (it carries
        ``N_k i2_k``; module docstring). Default none.

    Returns
    -------
    StateSpace
        Inputs ``u_g`` [V] and ``i_ref[k]`` [A]; outputs ``i2[k]`` [A],
        ``i_g`` [A] and ``u_bus`` [V].
    """
    classes = _check_classes(population)
    check_rl_grid(grid)
    fd = _check_feeders(feeders, len(classes))
    m = rational_delay_order(delay)
    w = (max(lcl_resonance(inv) for inv, _ in classes) if omega_ref is None
         else check_positive("omega_ref", omega_ref, "rad/s"))
    V_b = max(inv.kpwm for inv, _ in classes)
    blocks = [class_block(inv, m, w, V_b) for inv, _ in classes]
    sizes = [b["A"].shape[0] for b in blocks]
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    n, h = int(offsets[-1]), len(blocks)
    import scipy.linalg
    A_open = scipy.linalg.block_diag(*[b["A"] for b in blocks])
    b_bus = np.concatenate([b["b_bus"] for b in blocks])
    B_ref = np.zeros((n, h))
    H = np.zeros((h, n))
    a = np.zeros(h)
    C_i2 = np.zeros((h, n))
    for k, (blk, (inv, _)) in enumerate(zip(blocks, classes)):
        o = offsets[k]
        B_ref[o:o + sizes[k], k] = blk["b_ref"]
        a[k] = grid.L / blk["L2p"]
        H[k, o + UC] = a[k]                            # L uc_k / L2'_k
        H[k, o + I2] = grid.R / (w * inv.L1)           # R i2_k  (R I_b,k / V_b)
        C_i2[k, o + I2] = 1.0
    N = np.array([c for _, c in classes])
    ratio = np.array([f.L / blk["L2p"] if f is not None else 0.0 for f, blk in zip(fd, blocks)])
    resistance = np.array([f.R / (w * inv.L1) if f is not None else 0.0       # R_f I_b,k / V_b
                           for f, (inv, _) in zip(fd, classes)])
    rows = offsets[:-1] + I2
    A_f, b_f, H_f, a_f = _with_feeders(A_open, b_bus, H, a, rows, N, ratio, resistance)
    den = 1.0 + N @ a_f
    c_bus = (N @ H_f) / den                             # per-unit u_bus without u_g
    A = A_f + np.outer(b_f, c_bus)
    B = np.column_stack([b_f / den, B_ref])
    I_b = np.array([blk["I_b"] for blk in blocks])
    I_gb = I_b[0]
    C_ig = (N * I_b / I_gb) @ C_i2
    C = np.vstack([C_i2, C_ig, c_bus])
    D = np.zeros((h + 2, h + 1))
    D[-1, 0] = 1.0 / den
    state_names = tuple(f"{x}[{k}]" for k, blk in enumerate(blocks) for x in blk["names"])
    return StateSpace(A=A, B=B, C=C, D=D, omega_ref=w, state_names=state_names,
                      state_scale=np.concatenate([b["scale"] for b in blocks]),
                      input_names=("u_g",) + tuple(f"i_ref[{k}]" for k in range(h)),
                      input_scale=np.concatenate([[V_b], I_b]),
                      output_names=tuple(f"i2[{k}]" for k in range(h)) + ("i_g", "u_bus"),
                      output_scale=np.concatenate([I_b, [I_gb, V_b]]), delay=delay,
                      counts=tuple(N.tolist()), A_open=A_open, bus_column=b_bus,
                      bus_rows=H, bus_weights=a, feeder_ratio=ratio,
                      feeder_resistance=resistance)


def count_family(population, grid: Grid, delay: str = "pade2", index: int = -1,
                 omega_ref: float | None = None, feeders=None) -> CountFamily:
    """The aggregated model with the count of one class as a free parameter.

    ``A(N) = A_fixed + b (h0 + N h1)/(d0 + N d1)``: each evaluation costs one
    rank-one update, so a root locus over a continuous count is cheap.

    Parameters
    ----------
    population : sequence of (Inverter, float)
        Classes and counts; the count of class ``index`` is ignored.
    grid : Grid
        Grid seen from the common bus.
    delay : str, default "pade2"
        Rational delay model.
    index : int, default -1
        The class whose count varies.
    omega_ref : float, optional
        Time scale [rad/s].
    feeders : sequence of (Grid or None), optional
        One per class, as in :func:`population_statespace`.
    """
    ss = population_statespace(population, grid, delay, omega_ref, feeders)
    h = len(ss.counts)
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not -h <= index < h:
        raise PVHostingError(f"index must be an integer in [{-h}, {h - 1}], got {index!r}")
    k = int(index) % h
    N = np.array(ss.counts)
    N[k] = 0.0
    rows = _i2_rows(ss.state_names, h)
    A, b, H, a = _with_feeders(ss.A_open, ss.bus_column, ss.bus_rows, ss.bus_weights, rows, N,
                               ss.feeder_ratio, ss.feeder_resistance)
    return CountFamily(A_fixed=A, b=b, h0=N @ H, h1=ss.bus_rows[k].copy(), d0=float(1.0 + N @ a),
                       d1=float(ss.bus_weights[k]), omega_ref=ss.omega_ref, index=k,
                       feeder_ratio=float(ss.feeder_ratio[k]),
                       feeder_resistance=float(ss.feeder_resistance[k]), row=int(rows[k]))


@dataclass(frozen=True, eq=False)
class DQStateSpace:
    """Per-unit dq model of one class (with a PLL, :func:`impedance.dq_model.pll_statespace`,
    or grid-forming, :func:`impedance.gfm_model.gfm_statespace`): ``dx/dtau = A x + B v``,
    ``i = C x``.

    ``tau = omega_ref t``; ``v`` [per unit of ``V_b``] and ``i`` [per unit of
    ``I_b``] are real dq vectors in the bus frame. States: the circuit and PR
    states of :func:`impedance.statespace.inverter_statespace`, d then q, then
    ``dtheta`` [rad] and the PI integrator ``xi / omega_ref``, then with a dc
    link ``dVdc / V_b`` and the voltage PI's integral ``/ I_b``, then with a
    filtered feed-forward its two filter states ``/ V_b`` (d, q).
    """
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    omega_ref: float
    V_b: float
    I_b: float

    def admittance(self, s) -> np.ndarray:
        """``Y(s) = -di/dv`` [S], shape ``s.shape + (2, 2)``, at ``s`` [rad/s]."""
        s = np.asarray(s, dtype=complex)
        eye = np.eye(self.A.shape[0])
        out = np.empty((s.size, 2, 2), dtype=complex)
        for k, x in enumerate(s.reshape(-1) / self.omega_ref):
            out[k] = self.C @ np.linalg.solve(x * eye - self.A, self.B)
        return (-self.I_b / self.V_b * out).reshape(s.shape + (2, 2))

    def eigenvalues(self) -> np.ndarray:
        """Poles of the class alone on a stiff bus [rad/s]."""
        import scipy.linalg  # scipy where it is used: ``import impedance`` stays quick
        return self.omega_ref * scipy.linalg.eigvals(self.A)
