"""Each package ships a ``py.typed`` marker (PEP 561), so type checkers read its hints."""

import tomllib
from importlib import resources
from pathlib import Path

import pytest

PACKAGES = ("impedance", "criteria", "studies")


@pytest.mark.parametrize("package", PACKAGES)
def test_package_has_a_py_typed_marker_that_is_shipped(package):
    assert resources.files(package).joinpath("py.typed").is_file()
    pyproject = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    assert "py.typed" in pyproject["tool"]["setuptools"]["package-data"][package]
