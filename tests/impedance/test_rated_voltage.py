"""The rated voltage of a user's plant file reaches the simulation (issue: it
used to be read from the packaged plant whatever file the user gave)."""

import math
from importlib import resources

import numpy as np
import pytest

from impedance import Grid, Inverter
from impedance.sampled import rated_voltage
from impedance.timedomain.sampled import simulate

PAPER = resources.files("impedance").joinpath("paper.toml").read_text()


def _plant(tmp_path, line):
    text = PAPER.replace("u_pv_rms = 156.0", line)
    assert text != PAPER
    p = tmp_path / "plant.toml"
    p.write_text(text)
    return p


def test_rated_voltage_of_a_plant_file(tmp_path):
    assert rated_voltage() == 156.0                          # Table I
    assert rated_voltage(_plant(tmp_path, "u_pv_rms = 230.0")) == 230.0
    assert rated_voltage(_plant(tmp_path, "# no rated voltage")) == 156.0


@pytest.mark.parametrize("line, match", [("u_pv_rms = -5.0", "u_pv_rms"),
                                         ('u_pv_rms = "230"', "u_pv_rms"),
                                         ("u_pv_rms = true", "u_pv_rms")])
def test_bad_rated_voltage_in_a_plant_file(tmp_path, line, match):
    with pytest.raises(ValueError, match=match):
        rated_voltage(_plant(tmp_path, line))


def test_missing_plant_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        rated_voltage(tmp_path / "nope.toml")


def test_simulation_uses_the_given_rated_voltage(tmp_path):
    U = rated_voltage(_plant(tmp_path, "u_pv_rms = 230.0"))
    inv = Inverter.paper()
    pop, grid = [(inv, 5)], Grid(L=38e-6)
    ds = simulate(pop, grid, 0.02, voltage=U)
    ref = simulate(pop, grid, 0.02)
    # rated current sqrt(2) P / (3 U): 1024.8 A at 230 V, 1511.1 A at 156 V
    assert float(ds["reference"].values[0]) == pytest.approx(math.sqrt(2) * 500e3 / (3 * 230.0))
    assert float(ref["reference"].values[0]) == pytest.approx(math.sqrt(2) * 500e3 / (3 * 156.0))
    assert np.max(np.abs(ds["u_g"].values)) == pytest.approx(math.sqrt(2) * 230.0, rel=1e-3)
    assert np.max(np.abs(ref["u_g"].values)) == pytest.approx(math.sqrt(2) * 156.0, rel=1e-3)
    with pytest.raises(ValueError, match="voltage"):
        simulate(pop, grid, 0.02, voltage=-1.0)
