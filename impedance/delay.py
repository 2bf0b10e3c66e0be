"""Digital delay models, chosen by name (eqs. 2-5).

``"exact"`` is ``exp(-s Td)``; ``"pade1"`` ... ``"pade6"`` are the diagonal
Pade approximants of that exponential (``"pade2"`` is eq. 5). The approximants
are also available as polynomial coefficients in the normalized variable
``x = s * Td``, where every coefficient is of order one whatever ``Td`` is;
that is how a pole-based criterion should use them (scale, then solve).
"""

from __future__ import annotations

from math import factorial

import numpy as np

from .checks import check_nonnegative
from .errors import PVHostingError

__all__ = ["DELAY_MODELS", "check_delay_model", "pade_order", "pade_coefficients",
           "delay_response", "delay_arrays"]

#: Known delay models and what they are.
DELAY_MODELS = {"exact": "exp(-s*Td)"}
DELAY_MODELS.update({f"pade{m}": f"Pade approximant of order ({m},{m}) of exp(-s*Td)"
                     for m in range(1, 7)})


def check_delay_model(delay: str) -> str:
    """Return ``delay`` if it names a known model, else raise ``ValueError``."""
    if not isinstance(delay, str) or delay not in DELAY_MODELS:
        raise PVHostingError(f"delay must be one of {', '.join(DELAY_MODELS)}; got {delay!r}")
    return delay


def pade_order(delay: str) -> int:
    """Order ``m`` of a Pade model name (``"pade2"`` -> 2); 0 for ``"exact"``."""
    check_delay_model(delay)
    return 0 if delay == "exact" else int(delay[4:])


def pade_coefficients(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients of the (m, m) Pade approximant of ``exp(-x)``.

    Parameters
    ----------
    order : int
        ``m``, 1 to 6.

    Returns
    -------
    num, den : ndarray
        Ascending powers of ``x = s Td``, ``den[0] = num[0] = 1``:
        ``exp(-x) ~ sum(num[k] x**k) / sum(den[k] x**k)``, with
        ``den[k] = (2m-k)! m! / ((2m)! k! (m-k)!)`` and
        ``num[k] = (-1)**k den[k]``. For ``m = 2`` multiplied by 12 this is
        ``(x**2 - 6x + 12) / (x**2 + 6x + 12)``, eq. 5 with ``x = 1.5 s Ts``.
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 1 <= order <= 6:
        raise PVHostingError(f"order must be an integer from 1 to 6, got {order!r}")
    m = int(order)
    den = np.array([factorial(2 * m - k) * factorial(m)
                    / (factorial(2 * m) * factorial(k) * factorial(m - k))
                    for k in range(m + 1)])
    num = den * (-1.0) ** np.arange(m + 1)
    return num, den


def _horner(c: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``sum(c[k] y**k)`` as a fresh array of the shape of ``y``."""
    if len(c) == 1:
        return np.full(y.shape, c[0], dtype=y.dtype)
    acc = c[-1] * y
    acc += c[-2]
    for ck in c[-3::-1]:
        acc *= y
        acc += ck
    return acc


def delay_arrays(s: np.ndarray, Td, delay: str) -> np.ndarray:
    """Delay model at ``s`` for ``Td`` broadcastable against ``s`` (no checks;
    :func:`delay_response` is the checked entry).

    Returns a fresh complex array of the broadcast shape (callers may update it
    in place). The Pade approximant is evaluated through the even and odd parts
    ``E, O`` of its denominator in ``x = s Td``: ``den(x) = E + O`` and
    ``num(x) = den(-x) = E - O``, with ``E``, ``O`` polynomials in ``x**2``.
    """
    if delay == "exact":
        x = s * np.negative(Td)
        return np.exp(x, out=x)
    x = s * Td
    _, den = pade_coefficients(pade_order(delay))
    x2 = x * x
    E = _horner(den[0::2], x2)
    O = _horner(den[1::2], x2)
    O *= x
    num = E - O
    E += O
    num /= E
    return num


def delay_response(s, Td: float, delay: str = "exact") -> np.ndarray:
    """Response of the delay model at complex frequencies ``s``.

    Parameters
    ----------
    s : array_like of complex
        Laplace variable [rad/s].
    Td : float
        Total delay [s].
    delay : str
        A name from :data:`DELAY_MODELS`.

    Returns
    -------
    ndarray of complex
        ``exp(-s Td)`` or its Pade approximant, shape of ``s``.
    """
    check_delay_model(delay)
    Td = check_nonnegative("Td", Td, "s")
    s = np.asarray(s, dtype=complex)
    if s.ndim == 0:
        return delay_arrays(s.reshape(1), Td, delay)[0]
    return delay_arrays(s, Td, delay)
