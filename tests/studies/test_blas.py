"""single_threaded_blas: every OpenBLAS on one thread inside the block, also one loaded
there for the first time (scipy's, imported lazily) and in processes started there; the
thread counts restored after it; the renderer's default job count unaffected by it."""

import os
import subprocess
import sys

import pytest

PROBE = """
import os
import numpy
from studies.blas import _openblas_thread_controls, single_threaded_blas
from studies.render import default_jobs
jobs = default_jobs()
with single_threaded_blas():
    import scipy.linalg                      # its OpenBLAS is loaded inside the block
    inside = {lib: get() for lib, (get, _) in _openblas_thread_controls().items()}
    assert default_jobs() == jobs, (default_jobs(), jobs)
    pid = os.fork()
    if pid == 0:
        import scipy.sparse.linalg
        os._exit(0 if all(g() == 1 for g, _ in _openblas_thread_controls().values()) else 3)
    assert os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]) == 0
after = {lib: get() for lib, (get, _) in _openblas_thread_controls().items()}
assert len(inside) >= 2, inside               # numpy's and scipy's
assert set(inside.values()) == {1}, inside
assert min(after.values()) > 1, after
assert "OPENBLAS_NUM_THREADS" not in os.environ
"""


@pytest.mark.skipif(not sys.platform.startswith("linux") or (os.cpu_count() or 1) < 2,
                    reason="OpenBLAS threads are found through /proc; one core has one thread")
def test_every_openblas_is_single_threaded_in_the_block_and_restored_after():
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    run = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
