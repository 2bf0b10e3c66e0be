"""Plain ``python -m pytest`` (and ``python -m pytest -m slow``) runs the suite on every
core with pytest-xdist (in the test extra): the README's test command then takes about
half the time on a 2-core machine. A run that names its tests, gives ``-n`` itself or
``--pdb``, or has no pytest-xdist installed runs in one process, as it would without
this file (``-n 0`` forces one process)."""

import importlib.util

import pytest


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config):
    if importlib.util.find_spec("xdist") is None or hasattr(config, "workerinput"):
        return
    source = getattr(config, "args_source", None)
    if getattr(source, "name", "") != "TESTPATHS":          # tests named on the command line
        return
    opt = config.option
    if getattr(opt, "numprocesses", 0) is None and not getattr(opt, "usepdb", False):
        opt.numprocesses = "auto"
