"""Rendering figures: error-bounded decimation of drawn curves, and a renderer that
draws independent figures in parallel processes.

- :func:`decimate` -- the fewest vertices of a polyline that keep it within a
  tolerance of the original (Ramer-Douglas-Peucker), a pure function;
- :func:`default_jobs` -- how many processes may draw at once here;
- :class:`Renderer` -- ``submit(name, function, **data)`` draws one figure, in a
  worker process when ``jobs > 1``, serially otherwise; errors name the figure.

A figure function receives data that is already computed (picklable: arrays,
Datasets, verdicts) and a ``path``; it draws and saves a PNG there and never
computes. Workers are forked where the platform allows it (Linux): a forked
child inherits the imported modules and the parent's one-thread BLAS setting,
and the Agg backend has no event loop or thread that a fork could break;
elsewhere they are spawned. The Agg backend is selected in each worker, and by
the serial renderer where the user chose no backend (:func:`use_agg`); never at
import time.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import sys

import numpy as np
from impedance.errors import PVHostingError

from .blas import user_thread_limit

__all__ = ["decimate", "all_axes", "decimate_lines", "thin_scatters", "default_jobs",
           "process_context", "Renderer", "FigureError", "use_agg", "backend_chosen",
           "own_process_gc"]

#: Environment variables by which a user limits the threads (and so the cores) used.
THREAD_LIMITS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                 "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")


class FigureError(RuntimeError):
    """Drawing a figure failed; the message names the figure, the cause is chained."""


def use_agg():
    """Select matplotlib's non-interactive Agg backend (PNG files, no screen) unless the
    user chose a backend: ``MPLBACKEND``, a ``matplotlibrc``, :func:`matplotlib.use` or
    pyplot having settled one. Called where figures are about to be drawn (the command
    line, :class:`Renderer`), never at import."""
    import matplotlib
    if not backend_chosen():
        matplotlib.use("Agg")


def backend_chosen() -> bool:
    """Whether matplotlib's backend is settled (by the user, or by pyplot), rather than
    left to be picked automatically when the first figure is made."""
    import matplotlib
    try:
        return matplotlib.get_backend(auto_select=False) is not None     # matplotlib >= 3.10
    except TypeError:
        unset = getattr(matplotlib.rcParams, "_get_backend_or_none", None)
        return unset() is not None if unset else "MPLBACKEND" in os.environ


def _worker_agg():
    """A drawing worker (this toolkit's process, never the user's session) always draws
    with Agg: no event loop or thread for a fork to break."""
    import matplotlib
    matplotlib.use("Agg")


# --------------------------------------------------------------------------- decimation
def decimate(xy, tolerance: float) -> np.ndarray:
    """Indices of the vertices of a polyline that keep it within ``tolerance``.

    Ramer-Douglas-Peucker: the end points are kept; between two kept vertices
    the vertex farthest from the chord joining them is kept when it lies
    farther than ``tolerance``, and the halves are treated alike. Every vertex
    of the original therefore lies within ``tolerance`` of the segment of the
    decimated polyline that replaces it (distance to the segment, not to its
    line), and a straight line keeps only its two end points.

    Parameters
    ----------
    xy : array_like, shape (n, 2)
        Vertices in the coordinates in which ``tolerance`` is measured (e.g.
        display pixels); finite.
    tolerance : float
        Largest allowed distance [same unit as ``xy``], >= 0.

    Returns
    -------
    numpy.ndarray of int
        Increasing indices into ``xy``, first and last included.
    """
    p = np.asarray(xy, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise PVHostingError(f"xy must have shape (n, 2), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise PVHostingError("xy must be finite (split a curve at its gaps first)")
    tol = float(tolerance)
    if not tol >= 0:
        raise PVHostingError(f"tolerance must be >= 0, got {tolerance!r}")
    n = p.shape[0]
    if n <= 2:
        return np.arange(n)
    x, y = np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    # every open segment of a level at once (the result does not depend on the order in
    # which segments are split): the interior points of all segments, each measured to its
    # own segment, the first farthest point of each segment kept where it is too far
    a, b = np.array([0]), np.array([n - 1])
    while a.size:
        open_ = b - a >= 2
        a, b = a[open_], b[open_]
        if not a.size:
            break
        count = b - a - 1                                  # interior points per segment
        start = np.cumsum(count) - count
        owner = np.repeat(np.arange(a.size), count)
        idx = np.arange(owner.size) - start[owner] + a[owner] + 1
        d = _segment_distance(x[idx], y[idx], x[a][owner], y[a][owner], x[b][owner],
                              y[b][owner])
        far = np.maximum.reduceat(d, start)
        first = np.flatnonzero(d == far[owner])
        first = first[np.concatenate([[True], owner[first][1:] != owner[first][:-1]])]
        split = far > tol
        m = idx[first][split]
        keep[m] = True
        a, b = np.concatenate([a[split], m]), np.concatenate([m, b[split]])
    return np.nonzero(keep)[0]


def _segment_distance(qx, qy, ax, ay, bx, by):
    """Distances of the points ``(qx, qy)`` to the segments from ``(ax, ay)`` to
    ``(bx, by)`` (one segment per point; coordinates as separate arrays)."""
    abx, aby = bx - ax, by - ay
    qax, qay = qx - ax, qy - ay
    L2 = abx * abx + aby * aby
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.clip((qax * abx + qay * aby) / L2, 0.0, 1.0)
    t = np.where(L2 == 0.0, 0.0, t)
    return np.hypot(qax - t * abx, qay - t * aby)


def all_axes(fig):
    """Every axes of ``fig``, each followed by its insets."""
    return [a for top in fig.get_axes() for a in (top, *top.child_axes)]


def decimate_lines(fig, tolerance_px: float = 0.5, dpi: float | None = None,
                   min_points: int = 64):
    """Replace the data of every plain line (no markers) of ``fig`` and its axes'
    insets by the fewest vertices that keep it within ``tolerance_px`` pixels
    of the original, measured in the display coordinates of its axes at the
    final axis limits (call it after the limits are set). Gaps (NaN) are kept:
    each finite run is decimated alone. ``dpi``: resolution of the saved image
    (default the figure's)."""
    scale = 1.0 if dpi is None else fig.dpi / float(dpi)      # saved pixels -> display units
    tol = tolerance_px * scale
    for ax in all_axes(fig):
        ax.get_xlim(), ax.get_ylim()                          # settle autoscaled limits first
        for line in ax.get_lines():
            if line.get_marker() not in (None, "None", "none", "", " "):
                continue
            if line.get_transform() != ax.transData or line.get_drawstyle() != "default":
                continue
            x = np.asarray(line.get_xdata(orig=True), dtype=float)
            y = np.asarray(line.get_ydata(orig=True), dtype=float)
            if x.ndim != 1 or x.shape != y.shape or x.size < min_points:
                continue
            line.set_data(*_decimated(ax, x, y, tol))


def _decimated(ax, x, y, tol):
    """``(x, y)`` decimated in the display coordinates of ``ax``; finite runs are
    decimated alone and joined by one NaN each (leading and trailing gaps dropped)."""
    ok = np.isfinite(x) & np.isfinite(y)
    with np.errstate(all="ignore"):
        d = ax.transData.transform(np.column_stack([np.where(ok, x, 0.0), np.where(ok, y, 0.0)]))
    ok &= np.all(np.isfinite(d), axis=1)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
    parts = []
    for start, stop in zip(edges[::2], edges[1::2]):
        if parts:
            parts.append(np.array([-1]))                   # a gap
        parts.append(start + decimate(d[start:stop], tol))
    idx = np.concatenate(parts) if parts else np.zeros(0, dtype=int)
    gap = idx < 0
    return (np.where(gap, np.nan, x[np.maximum(idx, 0)]),
            np.where(gap, np.nan, y[np.maximum(idx, 0)]))


def thin_scatters(fig, tolerance_px: float = 0.5, dpi: float | None = None):
    """Drop the markers of every scatter (a collection of markers at data points) of
    ``fig`` that cannot be seen: those wholly outside their axes, and those whose
    centre falls in the same ``tolerance_px`` cell (pixels of the saved image) as a
    later marker of the same collection, which is drawn over it. Every marker drawn
    is one of the original's, in the original order; a dropped marker lies within
    ``tolerance_px * sqrt(2)`` of one drawn on top of it. Call it after the axis
    limits are set. ``dpi``: resolution of the saved image (default the figure's)."""
    from matplotlib.collections import PathCollection
    scale = 1.0 if dpi is None else fig.dpi / float(dpi)      # saved pixels -> display units
    cell = tolerance_px * scale
    for ax in all_axes(fig):
        ax.get_xlim(), ax.get_ylim()                          # settle autoscaled limits first
        for coll in ax.collections:
            if type(coll) is PathCollection and coll.get_offset_transform() == ax.transData:
                _thin(ax, coll, cell)


def _thin(ax, coll, cell):
    xy = np.asarray(coll.get_offsets(), dtype=float)
    n = xy.shape[0]
    sizes = np.asarray(coll.get_sizes(), dtype=float)
    if n < 64 or sizes.size > 1 or not cell > 0:
        return
    with np.errstate(all="ignore"):
        d = ax.transData.transform(xy)
    radius = (np.sqrt(sizes.max()) if sizes.size else 6.0) * ax.figure.dpi / 72.0   # generous
    box = ax.bbox
    seen = (np.all(np.isfinite(d), axis=1) & (d[:, 0] > box.x0 - radius)
            & (d[:, 0] < box.x1 + radius) & (d[:, 1] > box.y0 - radius)
            & (d[:, 1] < box.y1 + radius))
    idx = np.flatnonzero(seen)
    cells = np.floor(d[idx] / cell).astype(np.int64)
    # the last marker of each cell: first occurrence in the reversed order
    _, first = np.unique(cells[::-1], axis=0, return_index=True)
    keep = np.sort(idx[::-1][first])
    if keep.size == n:
        return
    per_point = {}
    for name in ("facecolors", "edgecolors", "linewidths"):
        v = np.asarray(getattr(coll, f"get_{name}")())
        if v.ndim >= 1 and len(v) == n:
            per_point[name] = v[keep]
    values = coll.get_array()
    coll.set_offsets(xy[keep])
    if values is not None and np.size(values) == n:
        coll.set_array(np.asarray(values)[keep])
    for name, v in per_point.items():
        getattr(coll, f"set_{name}")(v)


# --------------------------------------------------------------------------- processes
def _positive_env(name):
    try:
        v = int(user_thread_limit(name) or "")
    except ValueError:
        return None
    return v if v >= 1 else None


def default_jobs() -> int:
    """The cores this process may use: its CPU affinity (``os.sched_getaffinity``),
    at most the smallest thread limit the user set (``OMP_NUM_THREADS``,
    ``OPENBLAS_NUM_THREADS``, ...), at least 1."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    limits = [v for v in (_positive_env(k) for k in THREAD_LIMITS) if v is not None]
    return max(1, min([cores] + limits))


def process_context():
    """The multiprocessing context of the workers: fork on Linux (module docstring),
    spawn elsewhere."""
    methods = multiprocessing.get_all_start_methods()
    if sys.platform.startswith("linux") and "fork" in methods:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def _preload_pyplot(context):
    """Before forking the workers, load pyplot here once, where Agg is the backend (each
    worker would load it again, about 0.2 s of CPU each); never a GUI toolkit ahead of a
    fork."""
    import matplotlib
    if context.get_start_method() == "fork" and backend_chosen() \
            and matplotlib.get_backend().lower() == "agg":
        import matplotlib.pyplot  # noqa: F401 (inherited by the workers)


def own_process_gc():
    """Garbage collection for this toolkit's own processes (a command, its workers), never
    a user's session: what is loaded so far is frozen out of the collections and the
    youngest generation is collected every 20,000 allocations instead of 700. Drawing
    and the solvers allocate many short-lived objects; this saves about 6 % of their CPU."""
    import gc
    gc.freeze()
    gc.set_threshold(20000, 20, 100)


def _worker_init():
    _worker_agg()
    own_process_gc()


def _draw(function, data):
    """Draw one figure (in a worker or in this process) and release it."""
    import matplotlib.pyplot as plt
    fig = function(**data)
    if fig is not None:
        plt.close(fig)


class Renderer:
    """Draws figures, in ``jobs`` worker processes when ``jobs > 1``.

    ``submit(name, function, **data)`` calls ``function(**data)`` (which saves
    its PNG where ``data["path"]`` says and returns the Figure); in parallel
    mode it returns at once, so the caller computes the next figure's data
    while workers draw. :meth:`wait` (also on leaving a ``with`` block) waits
    for every figure and raises :class:`FigureError` naming the first that
    failed, with the worker's exception as its cause.
    """

    def __init__(self, jobs: int | None = None):
        if jobs is None:
            jobs = default_jobs()
        if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
            raise PVHostingError(f"jobs must be a whole number >= 1, got {jobs!r}")
        self.jobs = jobs
        self._pool = None
        self._pending = []
        self.names = []
        use_agg()

    def submit(self, name: str, function, **data):
        self.names.append(name)
        if self.jobs == 1:
            try:
                _draw(function, data)
            except Exception as exc:
                raise FigureError(f"figure {name}: {type(exc).__name__}: {exc}") from exc
            return
        if self._pool is None:
            context = process_context()
            _preload_pyplot(context)
            self._pool = concurrent.futures.ProcessPoolExecutor(
                max_workers=self.jobs, mp_context=context, initializer=_worker_init)
        self._pending.append((name, self._pool.submit(_draw, function, data)))

    def wait(self):
        """Wait for every submitted figure; shut the workers down."""
        pending, self._pending = self._pending, []
        try:
            for name, fut in pending:
                try:
                    fut.result()
                except Exception as exc:
                    raise FigureError(f"figure {name}: {type(exc).__name__}: {exc}") from exc
        finally:
            self.close()

    def close(self):
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.wait()
        else:
            self._pending = []
            self.close()
        return False
