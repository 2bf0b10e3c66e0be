"""The public surface (issue 9): about a dozen names at package level, the rest in
submodules; and the README's python examples run as written."""

import importlib
import re
from pathlib import Path

import pytest

import criteria
import impedance

ROOT = Path(__file__).resolve().parents[1]

IMPEDANCE_ALL = ["Inverter", "Grid", "Network", "Scan", "PLL", "DCLink", "load_plant", "norton",
                 "sweep", "dq_admittance", "read_scan", "write_scan", "write_archive",
                 "open_archive", "as_port", "to_frd"]
CRITERIA_ALL = ["is_stable", "critical_counts", "stable_counts", "delay_limit", "generalized_nyquist",
                "stability_map", "hosting_map", "margins", "minimum_count", "Boundaries",
                "StableRanges", "METHODS"]


@pytest.mark.parametrize("package, names", [(impedance, IMPEDANCE_ALL), (criteria, CRITERIA_ALL)])
def test_package_level_names_are_pinned_and_resolve(package, names):
    assert sorted(package.__all__) == sorted(names)
    assert len(set(package.__all__)) == len(package.__all__)
    for name in package.__all__:
        obj = getattr(package, name)
        assert not isinstance(obj, type(impedance)), f"{package.__name__}.{name} is a module"
    namespace = {}
    exec(f"from {package.__name__} import *", namespace)
    assert set(namespace) - {"__builtins__"} == set(names)


def test_version_is_kept():
    assert isinstance(impedance.__version__, str) and impedance.__version__


@pytest.mark.parametrize("qualified", [
    "impedance.delay.DELAY_MODELS", "impedance.norton_model.characteristic",
    "impedance.statespace.inverter_statespace", "impedance.sampled.sampled_admittance",
    "impedance.sweeps.frequency_grid", "impedance.dq_model.dq_admittance",
    "impedance.powerflow.operating_point", "impedance.pll.DCLink", "impedance.ports.Port",
    "criteria.nyquist.nyquist_verdict", "criteria.alone.alone_verdict", "criteria.poles.root_locus",
    "criteria.sampled.sampled_verdict", "criteria.generalized.GeneralizedVerdict",
    "criteria.results.DelayLimit", "criteria.population.check_population",
    "criteria.hosting.short_circuit_power", "criteria.batch.solve_boundaries"])
def test_removed_names_stay_in_their_submodules(qualified):
    module, name = qualified.rsplit(".", 1)
    assert hasattr(importlib.import_module(module), name)


def _readme_examples():
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_has_python_examples():
    assert len(_readme_examples()) >= 2


@pytest.mark.parametrize("index", range(len(_readme_examples())))
def test_readme_python_example_runs(index, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)                 # an example may write a file (my_inverter.csv)
    exec(compile(_readme_examples()[index], f"README.md example {index + 1}", "exec"), {})
    assert capsys.readouterr().out.strip()     # every example prints something
