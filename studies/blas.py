"""BLAS and LAPACK on one thread while a study solves many small problems.

The studies solve tens of thousands of small problems (matrices of 10-100
rows): threads cost more than they give, and on a shared machine a spinning
OpenBLAS thread pool triples the wall time.
"""

from __future__ import annotations

import contextlib
import ctypes
import os

__all__ = ["single_threaded_blas", "user_thread_limit"]

#: Environment variables set by :func:`single_threaded_blas` (not the user's).
_SET_HERE: set = set()


def user_thread_limit(name: str):
    """The value of the environment variable ``name`` as the user set it: None where unset
    or set only by :func:`single_threaded_blas` for its block."""
    return None if name in _SET_HERE else os.environ.get(name)


def _openblas_thread_controls():
    """``{library path: (get, set)}``: the thread-count functions of every OpenBLAS loaded
    in this process (numpy's and scipy's wheels each carry one, with prefixed names);
    empty off Linux."""
    try:
        with open("/proc/self/maps") as fh:
            libs = sorted({ln.split()[-1] for ln in fh if "openblas" in ln.lower()
                           and ln.split()[-1].startswith("/")})
    except OSError:
        return {}
    out = {}
    for lib in libs:
        try:
            dll = ctypes.CDLL(lib)
        except OSError:
            continue
        for suffix in ("", "64_", "_64_"):
            for prefix in ("openblas", "scipy_openblas"):
                get = getattr(dll, f"{prefix}_get_num_threads{suffix}", None)
                put = getattr(dll, f"{prefix}_set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    get.restype = ctypes.c_int
                    out[lib] = (get, put)
                    break
            else:
                continue
            break
    return out


@contextlib.contextmanager
def single_threaded_blas():
    """Run BLAS/LAPACK on one thread inside the block (restored after).

    The reproduction solves tens of thousands of small problems (matrices of
    10-100 rows): threads cost more than they give, and on a shared machine a
    spinning OpenBLAS thread pool triples the wall time. Left alone when the
    user set ``OPENBLAS_NUM_THREADS`` or ``OMP_NUM_THREADS``.

    An OpenBLAS first loaded inside the block (scipy's, where scipy is imported
    lazily) and every process started inside it read ``OPENBLAS_NUM_THREADS=1``,
    set for the block; after it, a library loaded meanwhile gets the thread count
    the others had (or the cores').
    """
    if "OPENBLAS_NUM_THREADS" in os.environ or "OMP_NUM_THREADS" in os.environ:
        yield
        return
    controls = _openblas_thread_controls()
    before = {lib: get() for lib, (get, _) in controls.items()}
    for _, put in controls.values():
        put(1)
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    _SET_HERE.add("OPENBLAS_NUM_THREADS")
    try:
        yield
    finally:
        _SET_HERE.discard("OPENBLAS_NUM_THREADS")
        del os.environ["OPENBLAS_NUM_THREADS"]
        default = max(before.values(), default=os.cpu_count() or 1)
        for lib, (_, put) in _openblas_thread_controls().items():
            put(before.get(lib, default))
