"""BLAS and LAPACK on one thread while a study solves many small problems.

The studies solve tens of thousands of small problems (matrices of 10-100
rows): threads cost more than they give, and on a shared machine a spinning
OpenBLAS thread pool triples the wall time.
"""

from __future__ import annotations

import contextlib
import ctypes
import os

__all__ = ["single_threaded_blas"]


def _openblas_thread_controls():
    """(get, set) functions of every OpenBLAS loaded in this process (numpy's and
    scipy's wheels each carry one, with prefixed names); empty off Linux."""
    try:
        with open("/proc/self/maps") as fh:
            libs = sorted({ln.split()[-1] for ln in fh if "openblas" in ln.lower()
                           and ln.split()[-1].startswith("/")})
    except OSError:
        return []
    out = []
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
                    out.append((get, put))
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
    """
    if "OPENBLAS_NUM_THREADS" in os.environ or "OMP_NUM_THREADS" in os.environ:
        yield
        return
    controls = _openblas_thread_controls()
    before = [get() for get, _ in controls]
    for _, put in controls:
        put(1)
    try:
        yield
    finally:
        for (_, put), n in zip(controls, before):
            put(n)
