"""Decimation of drawn curves (error-bounded) and the parallel renderer."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from studies import render  # noqa: E402
from studies.render import FigureError, Renderer, decimate, decimate_lines, default_jobs, \
    thin_scatters  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _distance_to_polyline(points, poly):
    """Distance of each point to the nearest segment of ``poly`` (brute force)."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-300)
    d = points[:, None, :] - a[None, :, :]
    t = np.clip(np.sum(d * ab[None], axis=2) / L2, 0.0, 1.0)
    near = a[None] + t[..., None] * ab[None]
    return np.min(np.hypot(*(points[:, None, :] - near).transpose(2, 0, 1)), axis=1)


def test_a_straight_line_keeps_its_two_ends():
    t = np.linspace(0.0, 1.0, 1000)
    assert decimate(np.column_stack([3 * t, -2 * t + 1]), 1e-9).tolist() == [0, 999]
    assert decimate(np.zeros((5, 2)), 0.5).tolist() == [0, 4]          # a point repeated
    assert decimate(np.zeros((1, 2)), 0.5).tolist() == [0]


@pytest.mark.parametrize("tol", [0.1, 0.5, 2.0])
def test_the_decimated_polyline_stays_within_tolerance(tol):
    rng = np.random.default_rng(1)
    t = np.linspace(0, 1, 3000)
    curves = [np.column_stack([800 * t, 300 * np.sin(25 * t) + 20 * np.sin(400 * t)]),
              np.column_stack([300 * np.cos(9 * t) * t, 300 * np.sin(9 * t) * t]),   # spiral
              np.cumsum(rng.normal(size=(3000, 2)), axis=0)]                         # a walk
    for xy in curves:
        keep = decimate(xy, tol)
        assert keep[0] == 0 and keep[-1] == len(xy) - 1 and np.all(np.diff(keep) > 0)
        assert np.max(_distance_to_polyline(xy, xy[keep])) <= tol * (1 + 1e-9)
        assert keep.size < len(xy)
    # a zero tolerance keeps every vertex off the chords
    zig = np.column_stack([np.arange(6.0), [0, 1, 0, 1, 0, 1]])
    assert decimate(zig, 0.0).tolist() == list(range(6))


def test_decimate_rejects_bad_input():
    with pytest.raises(ValueError, match="shape"):
        decimate(np.zeros(5), 0.5)
    with pytest.raises(ValueError, match="finite"):
        decimate(np.array([[0, 0], [np.nan, 1], [2, 2]]), 0.5)
    with pytest.raises(ValueError, match="tolerance"):
        decimate(np.zeros((3, 2)), -1)


def test_lines_of_a_figure_are_decimated_in_pixels_and_keep_their_gaps():
    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    x = np.geomspace(1, 1e4, 4000)
    y = np.degrees(np.angle(np.exp(1j * x / 300)))
    y[1000:1010] = np.nan                                         # a gap
    line, = ax.semilogx(x, y)
    marked, = ax.plot(x[:100], y[:100], "o")                      # markers: every point stays
    decimate_lines(fig, 0.5)
    xd, yd = line.get_data()
    assert len(xd) < len(x) and np.isnan(xd).sum() == 1           # one NaN joins the two runs
    assert len(marked.get_xdata()) == 100
    ok = np.isfinite(y)
    pts = ax.transData.transform(np.column_stack([x[ok], y[ok]]))
    runs = np.split(np.column_stack([xd, yd]), np.nonzero(np.isnan(xd))[0])
    polys = [ax.transData.transform(r[np.isfinite(r[:, 0])]) for r in runs]
    d = np.minimum(*(_distance_to_polyline(pts, p) for p in polys))
    assert np.max(d) <= 0.5 + 1e-9


def _rgb(fig):
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)


def test_scatters_lose_only_hidden_markers():
    """Markers outside the axes and markers under a later one in the same half-pixel cell
    go; what stays is in the original order with its own colour value, every visible
    marker dropped lies within a pixel of a later one kept, and the image hardly changes."""
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.normal(0, 1, 3000), rng.normal(0, 1e-3, 3000), [50.0, -50.0]])
    y = np.concatenate([rng.normal(0, 1, 3000), rng.normal(0, 1e-3, 3000), [0.0, 0.0]])
    c = np.arange(x.size, dtype=float)

    def draw():
        fig, ax = plt.subplots(figsize=(4, 3), dpi=100)
        sc = ax.scatter(x, y, c=c, s=10, edgecolors="none")
        ax.set_xlim(-4, 4)
        ax.set_ylim(-4, 4)
        return fig, ax, sc

    fig0, _, _ = draw()
    before = _rgb(fig0)
    fig, ax, sc = draw()
    thin_scatters(fig, 0.5)
    kept_xy, kept_c = np.asarray(sc.get_offsets()), np.asarray(sc.get_array())
    assert 100 < kept_c.size < 3000                       # the tight cluster collapses
    idx = kept_c.astype(int)                              # c is each marker's own index
    assert np.all(np.diff(idx) > 0)                       # original order, no marker twice
    np.testing.assert_array_equal(kept_xy, np.column_stack([x, y])[idx])
    assert x.size - 2 not in idx and x.size - 1 not in idx        # outside the axes
    d = ax.transData.transform(np.column_stack([x, y]))
    for j in np.setdiff1d(np.arange(x.size - 2), idx)[::37]:
        later = idx[idx > j]
        assert later.size and np.min(np.hypot(*(d[later] - d[j]).T)) <= 0.5 * np.sqrt(2) + 1e-9
    after = _rgb(fig)
    assert np.mean(np.abs(after - before).max(axis=2) > 60) < 2e-3


def _square(path, size=2.0):
    fig = plt.figure(figsize=(size, size))
    fig.add_subplot().plot([0, 1], [0, 1])
    fig.savefig(path)
    return fig


def _broken(path):
    raise ValueError("no data for this panel")


@pytest.mark.parametrize("jobs", [1, 2])
def test_renderer_draws_every_figure(tmp_path, jobs):
    with Renderer(jobs) as r:
        for k in range(3):
            r.submit(f"f{k}.png", _square, path=tmp_path / f"f{k}.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f0.png", "f1.png", "f2.png"]
    assert r.names == ["f0.png", "f1.png", "f2.png"]


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_figure_is_named(tmp_path, jobs):
    with pytest.raises(FigureError, match="figure bad.png: ValueError: no data") as info:
        with Renderer(jobs) as r:
            r.submit("good.png", _square, path=tmp_path / "good.png")
            r.submit("bad.png", _broken, path=tmp_path / "bad.png")
    assert isinstance(info.value.__cause__, ValueError)


def test_renderer_rejects_bad_jobs():
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="jobs"):
            Renderer(bad)


def test_default_jobs_respects_affinity_and_thread_limits(monkeypatch):
    for k in render.THREAD_LIMITS:
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setattr(render.os, "sched_getaffinity", lambda pid: {0, 1, 2, 3}, raising=False)
    assert default_jobs() == 4
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    assert default_jobs() == 2
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    assert default_jobs() == 1
    monkeypatch.setenv("OMP_NUM_THREADS", "nonsense")               # ignored
    assert default_jobs() == 2


IMPORT_EVERY_STUDIES_MODULE = """
import importlib, pkgutil, sys
import matplotlib
calls = []
matplotlib.use = lambda *args, **kwargs: calls.append(args)
import studies
names = [m.name for m in pkgutil.walk_packages(studies.__path__, "studies.")
         if not m.name.endswith("__main__")]
for name in names:
    importlib.import_module(name)
assert "studies.figures.loci" in names and "studies.cli.commands" in names, names
assert not calls, calls
assert "matplotlib.pyplot" not in sys.modules
from studies.render import backend_chosen
assert not backend_chosen()
"""


def _fresh(code, **env):
    import os
    import subprocess
    import sys
    env = dict({k: v for k, v in os.environ.items() if k != "MPLBACKEND"}, **env)
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr


def test_importing_any_studies_module_selects_no_backend_and_loads_no_pyplot():
    """Issue 15: no module calls matplotlib.use or imports pyplot when it is imported;
    figures bring pyplot in when they are drawn."""
    _fresh(IMPORT_EVERY_STUDIES_MODULE)


def test_use_agg_keeps_the_users_backend():
    """Agg is selected only where no backend was chosen (MPLBACKEND, matplotlib.use)."""
    probe = ("import matplotlib\n{before}\nfrom studies.render import use_agg\nuse_agg()\n"
             "assert matplotlib.get_backend().lower() == {want!r}, matplotlib.get_backend()\n")
    _fresh(probe.format(before="", want="agg"))
    _fresh(probe.format(before="", want="svg"), MPLBACKEND="svg")
    _fresh(probe.format(before="matplotlib.use('pdf')", want="pdf"))


def test_decimate_equals_the_recursive_ramer_douglas_peucker():
    """The level-at-once decimation keeps exactly the vertices of the textbook recursion
    (each segment split at its first farthest vertex), on random walks with repeats."""
    def recursive(p, tol):
        keep = np.zeros(len(p), dtype=bool)
        keep[[0, -1]] = True

        def split(a, b):
            if b - a < 2:
                return
            q, ab = p[a + 1:b], p[b] - p[a]
            L2 = ab @ ab
            t = np.zeros(len(q)) if L2 == 0 else np.clip(((q - p[a]) @ ab) / L2, 0, 1)
            d = np.hypot(*(q - (p[a] + t[:, None] * ab)).T)
            k = int(np.argmax(d))
            if d[k] > tol:
                keep[a + 1 + k] = True
                split(a, a + 1 + k)
                split(a + 1 + k, b)
        split(0, len(p) - 1)
        return np.flatnonzero(keep)
    rng = np.random.default_rng(3)
    for trial in range(60):
        n = int(rng.integers(3, 800))
        p = np.column_stack([np.cumsum(rng.random(n)), np.cumsum(rng.normal(size=n))])
        if trial % 5 == 0:
            p[2:6] = p[2]
        tol = rng.uniform(0, 1.5)
        np.testing.assert_array_equal(decimate(p, tol), recursive(p, tol))
