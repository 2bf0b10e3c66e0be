"""What an import or a quick command loads: ``import impedance`` and ``import criteria``
load no xarray, netCDF4, matplotlib or scipy (they are imported where archives are written,
Datasets built, figures drawn, scipy's routines called), and ``pvhosting --help``,
``pvhosting COMMAND --help`` and bad arguments load none of the scientific stack at all.
Each case runs in a fresh interpreter, so what the test session imported does not count."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "scipy", "xarray", "pandas", "matplotlib", "netCDF4", "dask", "control")


def _loaded(code: str) -> set[str]:
    """Top-level names of the modules loaded after running ``code`` in a fresh interpreter."""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    probe = code + "\nimport json as _j, sys as _s\nprint(_j.dumps(sorted(_s.modules)))\n"
    run = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    return {name.split(".")[0] for name in json.loads(run.stdout.splitlines()[-1])}


@pytest.mark.parametrize("package", ["impedance", "criteria"])
def test_package_import_loads_numpy_only(package):
    loaded = _loaded(f"import {package}")
    assert package in loaded and "numpy" in loaded          # the probe does see what is loaded
    assert loaded.isdisjoint({"scipy", "xarray", "pandas", "matplotlib", "netCDF4"}), \
        sorted(loaded & set(HEAVY))


def test_lazy_imports_still_load_what_the_work_needs():
    loaded = _loaded("import numpy as np\n"
                     "from impedance import Inverter, Grid, sweep\n"
                     "sweep({'a': Inverter.paper()}, Grid(L=38e-6), np.geomspace(1, 1e4, 20))")
    assert "xarray" in loaded


CLI_RUNS = """
import contextlib, io
from studies import cli
parser = cli.build_parser()
commands = sorted(next(a for a in parser._actions if a.dest == "command").choices)
assert {"sweep", "boundaries", "plant", "reproduce", "map", "weakgrid"} <= set(commands), commands
runs = [["--help"], ["--version"], ["no-such-command"], ["boundaries", "--n-max", "many"],
        ["map"], ["reproduce", "--no-such-option"], ["boundaries", "--method", "bode"],
        ["sweep", "--delay", "pade9"]] + [[c, "--help"] for c in commands]
for argv in runs:
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            code = cli.main(argv)
    except SystemExit as exc:
        code = exc.code
    said = "usage: pvhosting" if "--help" in argv else "pvhosting " if "--version" in argv \
        else "error:"
    ok = 0 if "--help" in argv or "--version" in argv else 2
    assert code == ok and said in out.getvalue(), (argv, code, out.getvalue())
"""


def test_version_is_the_toolkits_and_loads_no_scientific_stack():
    """Issue 15: ``pvhosting --version`` prints impedance.__version__ and loads nothing heavy."""
    run = subprocess.run([sys.executable, "-m", "studies.cli", "--version"], cwd=ROOT,
                         capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, PYTHONPATH=str(ROOT)))
    import impedance
    assert run.returncode == 0 and run.stdout == f"pvhosting {impedance.__version__}\n", run
    loaded = _loaded("import contextlib, io\nfrom studies import cli\n"
                     "with contextlib.redirect_stdout(io.StringIO()):\n"
                     "    try:\n        cli.main(['--version'])\n"
                     "    except SystemExit as exc:\n        assert exc.code == 0\n")
    assert "studies" in loaded and loaded.isdisjoint(HEAVY + ("impedance", "criteria")), \
        sorted(loaded & set(HEAVY + ("impedance", "criteria")))


def test_cli_help_and_argument_errors_load_no_scientific_stack():
    loaded = _loaded(CLI_RUNS)
    assert "studies" in loaded and "argparse" in loaded
    assert loaded.isdisjoint(HEAVY + ("impedance", "criteria")), \
        sorted(loaded & set(HEAVY + ("impedance", "criteria")))


def test_a_reproduction_without_figures_loads_no_matplotlib():
    """``reproduce --quick`` draws nothing: its modules load the figure modules (and
    matplotlib) only when a figure is drawn."""
    loaded = _loaded("import studies.paper, studies.report, studies.weakgrid, studies.maps, "
                     "studies.atlas, studies.gfm")
    assert "studies" in loaded and "matplotlib" not in loaded, sorted(loaded & set(HEAVY))
    drawn = _loaded("import studies.atlas as a\na.figures.style")
    assert "matplotlib" in drawn


def test_pole_and_sampled_boundaries_load_no_scipy_optimize():
    """Issue 17: the boundaries and eq. 11 by poles and by the sampled-data model find
    their roots and extrema with criteria.roots (scipy's loops, without the 0.2-0.35 s of
    importing scipy.optimize); scipy.linalg they do use."""
    probe = ("import json, sys\nfrom criteria import critical_counts, delay_limit\n"
             "from impedance import Grid, Inverter\n"
             "inv, grid = Inverter.paper().with_delay(75e-6), Grid(R=0.0, L=1.9e-5)\n"
             "for m, d, o in (('poles', 'pade2', {}), ('sampled', 'exact', {'Ts': 50e-6})):\n"
             "    assert len(critical_counts([], inv, grid, method=m, delay=d, **o).counts) == 2\n"
             "    delay_limit(inv, method=m, delay=d, **o)\n"
             "print(json.dumps(sorted(sys.modules)))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    run = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    loaded = set(json.loads(run.stdout.splitlines()[-1]))
    assert "scipy.linalg" in loaded and "scipy.optimize" not in loaded


def test_quick_reproduction_loads_no_archive_or_figure_modules_here(tmp_path):
    """Issue 17: with a second process the quick reproduction writes its archives there
    (xarray and netCDF4 loaded ahead in it) and needs no scipy.optimize (the calibration's
    minimizers are criteria.roots and studies.minimize) nor scipy.linalg; one process loads them itself."""
    probe = ("import contextlib, io, sys, json\nfrom studies import cli\n"
             "with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):\n"
             f"    code = cli.main(['reproduce', '--quick', '--output', {str(tmp_path / 'q')!r}, '--jobs', '%d'])\n"
             "assert code == 0, code\n"
             "print(json.dumps(sorted(sys.modules)))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    loaded = {}
    for jobs in (2, 1):
        run = subprocess.run([sys.executable, "-c", probe % jobs], cwd=ROOT, env=env,
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr
        loaded[jobs] = set(json.loads(run.stdout.splitlines()[-1]))
        assert (tmp_path / "q" / "archives" / "sweeps.nc").is_file()
        (tmp_path / "q").rename(tmp_path / f"q{jobs}")
    unwanted = {"xarray", "pandas", "netCDF4", "matplotlib", "scipy.optimize", "scipy.linalg"}
    assert not loaded[2] & unwanted, sorted(loaded[2] & unwanted)
    assert {"xarray", "netCDF4"} <= loaded[1]                 # the probe sees them when loaded
