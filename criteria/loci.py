"""What every Nyquist criterion here shares: the classes as ports, the loop
algebra of small matrices, continuous eigenloci and the rule that turns
encirclements into a verdict (``Z = N + P``).
"""

from __future__ import annotations

import numpy as np

from impedance import Inverter
from impedance.errors import PVHostingError
from impedance.ports import InverterPort, as_kind, as_port, asymptote_of, is_port

__all__ = ["weighted", "mm2", "merge_population", "class_features", "class_port",
           "is_band_limited", "stability_rule", "track", "track2", "pencil2", "eig2",
           "asymptote_coefficient", "mask_runs"]


def weighted(counts, Y) -> np.ndarray:
    """``sum_k counts[r, k] Y[k]``, shape ``(R,) + Y.shape[1:]``, for a few classes K:
    a loop over K, many times faster than numpy's matrix product of a float by a
    complex array (which takes a generic loop)."""
    counts = np.asarray(counts, dtype=float)
    shape = (-1,) + (1,) * (Y.ndim - 1)
    out = counts[:, 0].reshape(shape) * Y[0][None]
    for k in range(1, Y.shape[0]):
        out = out + counts[:, k].reshape(shape) * Y[k][None]
    return out


def mm2(A, B) -> np.ndarray:
    """Products of stacks of 2 x 2 matrices, written out (much faster than ``@`` on
    millions of tiny matrices)."""
    out = np.empty(np.broadcast_shapes(A.shape, B.shape), dtype=complex)
    a00, a01, a10, a11 = A[..., 0, 0], A[..., 0, 1], A[..., 1, 0], A[..., 1, 1]
    b00, b01, b10, b11 = B[..., 0, 0], B[..., 0, 1], B[..., 1, 0], B[..., 1, 1]
    out[..., 0, 0] = a00 * b00 + a01 * b10
    out[..., 0, 1] = a00 * b01 + a01 * b11
    out[..., 1, 0] = a10 * b00 + a11 * b10
    out[..., 1, 1] = a10 * b01 + a11 * b11
    return out


def merge_population(population) -> tuple[tuple[Inverter, float], ...]:
    """Drop zero counts and merge identical inverters (their poles are shared)."""
    merged: dict[Inverter, float] = {}
    for inv, n in population:
        if n > 0:
            merged[inv] = merged.get(inv, 0.0) + n
    return tuple(merged.items())


def class_features(classes) -> list[tuple[float, float]]:
    """Frequencies [Hz] where the loci turn fast, as ``(centre, half_width)`` pairs
    for :func:`criteria.winding.base_omega`: each port's ``features()`` (for an
    :class:`Inverter`, the PR and LCL resonances of :class:`InverterPort`)."""
    feats = []
    for c in classes:
        feats.extend(as_port(c).features())
    return feats


def class_port(obj, delay: str = "exact", name: str = "class"):
    """A population class as an admittance port: an :class:`Inverter` (with its
    delay model), an :class:`InverterPort`, or any :class:`impedance.ports.Port`
    (a Scan of kind impedance is inverted)."""
    if isinstance(obj, Inverter):
        return InverterPort(obj, delay)
    if isinstance(obj, InverterPort):
        return obj
    if not is_port(obj):
        raise PVHostingError(f"{name} must be an Inverter or a Port (e.g. an impedance.Scan), "
                         f"got {type(obj).__name__}")
    return as_kind(obj, "admittance", name, "a class")


def is_band_limited(port) -> bool:
    """A port known only on part of the imaginary axis (a Scan): no asymptote, or dq."""
    return port.frame != "siso" or asymptote_of(port) is None


def stability_rule(Z, alone_stable, counts, residual, converged):
    """The verdict of every Nyquist criterion here, for rows of counts.

    Stable when the aggregated loop has no RHP pole (``Z == 0``), the count of
    encirclements is a clean whole number, the locus was resolved, and no
    class with more than one inverter is unstable alone (its differential
    modes see a stiff bus).

    Parameters
    ----------
    Z : array_like of int, shape (n,)
    alone_stable : sequence of bool, one per class
    counts : array_like, shape (n, n_class)
    residual : array_like, shape (n,)
    converged : bool
    """
    counts = np.atleast_2d(counts)
    unstable_alone = ~np.asarray(alone_stable, dtype=bool)
    diff = np.any(unstable_alone[None, :] & (counts > 1), axis=1)
    return (np.asarray(Z) == 0) & ~diff & (np.asarray(residual) <= 0.1) & bool(converged)


def track(eigs):
    """Order eigenvalues so each column is continuous across frequency."""
    out = eigs.copy()
    K = eigs.shape[1]
    for i in range(1, eigs.shape[0]):
        prev, cur = out[i - 1], eigs[i]
        d = np.abs(prev[:, None] - cur[None, :])
        order = np.empty(K, dtype=int)
        free = list(range(K))
        for k in np.argsort(d.min(axis=1)):
            j = min(free, key=lambda c: d[k, c])
            order[k] = j
            free.remove(j)
        out[i] = cur[order]
    return out


def asymptote_coefficient(asymptote, power, what):
    """Coefficient of ``s**power`` in an asymptote that grows at most like it (0 if slower)."""
    if asymptote is None:
        raise PVHostingError(f"the {what} has no known behaviour at infinity (a band-limited scan?)")
    if asymptote.power > power:
        raise PVHostingError(f"the {what} grows like s**{asymptote.power} at infinity; "
                         f"expected at most s**{power}")
    if asymptote.power < power:
        return 0.0
    c = complex(asymptote.coefficient)
    return c.real if c.imag == 0 else c


def pencil2(M, A):
    """Roots ``q`` (S, 2) of ``det(M + q A) = 0`` for 2 x 2 matrices (S, 2, 2),
    closed form: ``det(A) q**2 + c q + det(M)`` with ``c = M00 A11 + M11 A00 -
    M01 A10 - M10 A01``. A singular ``A`` (e.g. an R-L grid's dq impedance at
    ``f = f1``) gives a root at infinity, not an error."""
    a = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
    c = M[:, 0, 0] * A[:, 1, 1] + M[:, 1, 1] * A[:, 0, 0] - M[:, 0, 1] * A[:, 1, 0] \
        - M[:, 1, 0] * A[:, 0, 1]
    d = M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] * M[:, 1, 0]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        disc = np.sqrt(c * c - 4 * a * d)
        big = np.where(np.abs(-c + disc) >= np.abs(-c - disc), -c + disc, -c - disc)
        q1 = big / (2 * a)                         # the root of larger modulus
        q2 = 2 * d / big                           # and the other, without cancellation
    q1 = np.where(a == 0, complex(np.inf), q1)
    return np.stack([q1, q2], axis=-1)


def eig2(M):
    """Eigenvalues ``(..., 2)`` and unit eigenvectors ``(..., 2, 2)`` (column ``k`` for
    eigenvalue ``k``) of 2 x 2 matrices ``M`` (..., 2, 2), closed form: what
    ``numpy.linalg.eig`` returns, without its per-matrix call into LAPACK (tens of times
    faster on thousands of matrices), up to the order of the pair and the phase of each
    vector. The eigenvalue of smaller modulus is ``det / lambda_1`` (no cancellation);
    each vector is the better conditioned of ``(b, lambda - a)`` and ``(lambda - d, c)``
    (``M = [[a, b], [c, d]]``), ``e_d`` and ``e_q`` for a multiple of the identity."""
    M = np.asarray(M, dtype=complex)
    a, b, c, d = M[..., 0, 0], M[..., 0, 1], M[..., 1, 0], M[..., 1, 1]
    half = 0.5 * (a + d)
    root = np.sqrt(0.25 * (a - d) ** 2 + b * c)
    l1 = np.where(np.abs(half + root) >= np.abs(half - root), half + root, half - root)
    with np.errstate(divide="ignore", invalid="ignore"):
        l2 = np.where(l1 != 0, (a * d - b * c) / l1, 0.0)
    lam = np.stack([l1, l2], axis=-1)
    vec = np.empty(M.shape, dtype=complex)
    for k, lk in enumerate((l1, l2)):
        u = np.stack([b, lk - a], axis=-1)
        v = np.stack([lk - d, c], axis=-1)
        nu, nv = np.linalg.norm(u, axis=-1), np.linalg.norm(v, axis=-1)
        x = np.where((nu >= nv)[..., None], u, v)
        n = np.maximum(nu, nv)
        flat = n == 0                                    # a multiple of the identity
        with np.errstate(divide="ignore", invalid="ignore"):
            x = x / n[..., None]
        x[flat] = (1.0, 0.0) if k == 0 else (0.0, 1.0)
        vec[..., :, k] = x
    return lam, vec


def track2(lam):
    """Order the two eigenvalue branches (S, 2) by continuity along the samples."""
    p, c = lam[:-1], lam[1:]
    swap = (np.abs(p[:, 0] - c[:, 1]) + np.abs(p[:, 1] - c[:, 0])
            < np.abs(p[:, 0] - c[:, 0]) + np.abs(p[:, 1] - c[:, 1]))
    parity = np.concatenate([[False], np.cumsum(swap) % 2 == 1])
    return np.where(parity[:, None], lam[:, ::-1], lam)


def mask_runs(mask) -> list:
    """``(first, last)`` index pairs of the runs of True in a 1-d boolean ``mask``."""
    idx = np.flatnonzero(mask)
    if not idx.size:
        return []
    cut = np.flatnonzero(np.diff(idx) > 1)
    return list(zip(np.concatenate([[idx[0]], idx[cut + 1]]).tolist(),
                    np.concatenate([idx[cut], [idx[-1]]]).tolist()))
