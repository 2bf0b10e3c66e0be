"""Parameter dataclasses, the plant file (Tables I and V) and their checks."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from impedance import Grid, Inverter, load_plant
from impedance.parameters import transformer_inductance
from tests.references.lcl import closed_loop_poles

PAPER_TOML = Path(__file__).resolve().parents[2] / "data" / "paper.toml"
US = 1e-6


@pytest.fixture
def table1():
    """Table I as printed, with kp = 0.001 and kd = 0.0017 (see the module
    docstring of impedance.parameters), Td = 1.5 / 20 kHz."""
    return dict(L1=90e-6, L2=18e-6, Cf=182e-6, kp=0.001, kr=1.0, omega_i=math.pi,
                omega_0=100 * math.pi, kd=0.0017, Vdc=553.0, Td=75e-6)


@pytest.fixture
def plant():
    return load_plant(PAPER_TOML)


def stable(inv: Inverter) -> bool:
    """Inverter alone on a stiff bus: all poles of the state-space model with a
    6th-order Pade delay (built in the tests, see tests.references.lcl) in the LHP."""
    return bool(np.max(closed_loop_poles(inv, "pade6").real) < 0)


# ---------------------------------------------------------------- Table I

def test_plant_file_holds_table1(plant, table1):
    inv = plant["inverter"]
    for name, value in table1.items():
        assert getattr(inv, name) == pytest.approx(value, rel=1e-15), name
    assert inv.LT == 0.0
    assert inv.rating == 500e3
    assert inv.kpwm == pytest.approx(553.0 / 2, rel=1e-15)
    assert plant["f_s"] == 20e3
    assert inv.Td == pytest.approx(1.5 / plant["f_s"], rel=1e-15)     # eq. 4
    np.testing.assert_allclose(plant["delays"], [67.5 * US, 72 * US, 75 * US, 79.5 * US,
                                                 82.5 * US], rtol=1e-15)


def test_table1_kp_kd_assignment(table1):
    """Table I prints k_d twice (0.001, 0.0017). With kp = 0.001, kd = 0.0017
    the inverter alone is stable at Td = 0 and 75 us and unstable at 90 us,
    as eq. 11 (0 < Td < 85.5 us) says; swapped, it is unstable at Td = 0."""
    inv = Inverter(**table1)
    assert stable(inv.with_delay(0.0))
    assert stable(inv.with_delay(75 * US))
    assert not stable(inv.with_delay(90 * US))
    swapped = inv.replace(kp=table1["kd"], kd=table1["kp"])
    assert not stable(swapped.with_delay(0.0))


def test_table1_delay_margin_is_eq11(table1):
    """Bisection of the stability boundary in Td: 85.916 us (eq. 11 prints 85.5 us),
    the same as the root of the reference circuit's exact-delay admittance
    (tests/criteria/test_pins.py)."""
    inv = Inverter(**table1)
    lo, hi = 75 * US, 90 * US
    while hi - lo > 0.0005 * US:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(inv.with_delay(mid)) else (lo, mid)
    assert lo == pytest.approx(85.916 * US, abs=0.002 * US)


# ---------------------------------------------------------------- Table V

def test_grid_from_table5(plant):
    """Step-up transformer 10.5 %, 6.3 MVA, 110/10 kV; line 20 km of
    (0.21 + j0.34) Ohm/km; all referred to the inverters' 270 V side."""
    x_step = 0.105 * 10e3**2 / 6.3e6 * (270 / 10e3) ** 2          # Ohm at 270 V
    z_line = 20 * complex(0.21, 0.34) * (270 / 110e3) ** 2         # Ohm at 270 V
    L = (x_step + z_line.imag) / (2 * math.pi * 50)
    R = z_line.real
    grid = Grid.from_network(step_uk=0.105, step_S=6.3e6, step_U_low=10e3, step_U_high=110e3,
                             line_r=0.21e-3, line_x=0.34e-3, line_length=20e3, U_ref=270.0,
                             f_grid=50.0)
    assert grid.L == pytest.approx(L, rel=1e-14)
    assert grid.R == pytest.approx(R, rel=1e-14)
    table_v = plant["grids"]["table_v"]
    assert table_v.L == pytest.approx(L, rel=1e-14)
    assert table_v.R == pytest.approx(R, rel=1e-14)
    assert Grid.from_network(**plant["network"], U_ref=270.0) == table_v == plant["network_grid"]


def test_split_winding_leakage(plant):
    """Each 500 kVA, 270 V winding of the split-winding transformer, 4.5 %."""
    L = 0.045 * 270.0**2 / 500e3 / (2 * math.pi * 50)
    assert transformer_inductance(0.045, 500e3, 270.0) == pytest.approx(L, rel=1e-15)
    assert transformer_inductance(0.045, 500e3, 270.0, f_grid=60.0) == pytest.approx(
        L * 50 / 60, rel=1e-15)
    assert plant["LT"] == pytest.approx(L, rel=1e-15)


def test_plant_network_table5(plant):
    net = plant["network"]
    expected = dict(split_U_high=10e3, split_U_low=270.0, split_uz=0.045, split_S_high=1000e3,
                    split_S_low=500e3, step_uk=0.105, step_U_high=110e3, step_U_low=10e3,
                    step_S=6300e3, line_r=0.21e-3, line_x=0.34e-3, line_length=20e3,
                    f_grid=50.0)
    assert net == pytest.approx(expected, rel=1e-15)


# ---------------------------------------------------------------- load_plant

def test_packaged_plant_is_data_paper_toml():
    """load_plant() reads the copy shipped in the package: it must be the file
    in data/ (a drift guard for the two copies)."""
    packaged = Path(__file__).resolve().parents[2] / "impedance" / "paper.toml"
    assert packaged.read_text() == PAPER_TOML.read_text()
    default, explicit = load_plant(), load_plant(PAPER_TOML)
    for key in ("inverter", "network", "grid", "grids", "grid_name", "LT", "delays", "f_s",
                "u_pv_rms"):
        assert default[key] == explicit[key], key
    assert Inverter.paper() == explicit["inverter"]
    assert explicit["source"] == str(PAPER_TOML)


def _write(tmp_path, text):
    path = tmp_path / "plant.toml"
    path.write_text(text)
    return path


def _without_line(text, key):
    lines = [ln for ln in text.splitlines() if not ln.startswith(f"{key} ")]
    assert len(lines) == len(text.splitlines()) - 1, key
    return "\n".join(lines)


@pytest.mark.parametrize("key", ["L1", "kd", "Td", "rating", "line_length", "step_S", "f_grid"])
def test_load_plant_missing_key(tmp_path, key):
    path = _write(tmp_path, _without_line(PAPER_TOML.read_text(), key))
    with pytest.raises(ValueError, match=rf"lacks .*\b{key}\b"):
        load_plant(path)


@pytest.mark.parametrize("section", ["inverter", "network"])
def test_load_plant_missing_section(tmp_path, section):
    text = PAPER_TOML.read_text().replace(f"[{section}]", "[something_else]")
    with pytest.raises(ValueError, match=rf"missing section \[{section}\]"):
        load_plant(_write(tmp_path, text))


def test_load_plant_bad_toml(tmp_path):
    with pytest.raises(ValueError, match="not valid TOML"):
        load_plant(_write(tmp_path, "[inverter]\nL1 = = 3\n"))


def test_load_plant_missing_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_plant(tmp_path / "nowhere.toml")


@pytest.mark.parametrize("line, message", [("L1 = -90e-6", "L1 must be finite and non-negative"),
                                           ("L1 = 0.0", "L1 must be positive"),
                                           ("Td = 'soon'", "Td must be a number"),
                                           ("kd = nan", "kd must be finite")])
def test_load_plant_bad_value(tmp_path, line, message):
    key = line.split()[0]
    text = _without_line(PAPER_TOML.read_text(), key).replace("[inverter]", f"[inverter]\n{line}")
    with pytest.raises(ValueError, match=r"^plant file .*plant.toml: \[inverter\] " + message):
        load_plant(_write(tmp_path, text))


def test_load_plant_bad_delay_class(tmp_path):
    text = PAPER_TOML.read_text().replace("values = [67.5e-6", "values = [-67.5e-6")
    with pytest.raises(ValueError, match=r"^plant file .*: \[delays\] values must be finite and "
                       "non-negative, got -6.75e-05"):
        load_plant(_write(tmp_path, text))


def test_named_grids_of_the_paper_plant(plant):
    """[grid.table_v] is Table V's network (from_network), [grid.calibrated] is
    L = 38 uH, R = 0 (the fit of Table II); the default is 'calibrated'."""
    assert set(plant["grids"]) == {"table_v", "calibrated"}
    assert plant["grids"]["table_v"] == plant["network_grid"]
    assert plant["grids"]["calibrated"] == Grid(L=38e-6, R=0.0)
    assert plant["grid_name"] == "calibrated" and plant["grid"] == Grid(L=38e-6, R=0.0)
    assert plant["u_pv_rms"] == 156.0                   # Table I


def _without_section(text, header):
    """Drop the table ``header`` (and the lines up to the next table)."""
    out, skip = [], False
    for ln in text.splitlines():
        if ln.startswith("["):
            skip = ln.startswith(header)
        if not skip:
            out.append(ln)
    return "\n".join(out) + "\n"


def test_plant_without_grids_has_table_v_only(tmp_path):
    text = _without_section(PAPER_TOML.read_text(), "[grid")
    plant = load_plant(_write(tmp_path, text))
    assert list(plant["grids"]) == ["table_v"] and plant["grid_name"] == "table_v"
    assert plant["grid"] == plant["network_grid"]


def test_plant_with_own_grids(tmp_path):
    text = _without_section(PAPER_TOML.read_text(), "[grid")
    text += '[grid]\ndefault = "weak"\n[grid.weak]\nL = 1e-4\nR = 2e-3\n[grid.stiff]\nL = 1e-6\n'
    plant = load_plant(_write(tmp_path, text))
    assert plant["grids"] == {"weak": Grid(L=1e-4, R=2e-3), "stiff": Grid(L=1e-6, R=0.0)}
    assert plant["grid"] == Grid(L=1e-4, R=2e-3)


@pytest.mark.parametrize("grid_text, message", [
    ('[grid]\ndefault = "nope"\n[grid.a]\nL = 1e-5\n', r"default = 'nope' is not one of"),
    ('[grid]\n[grid.a]\nL = 1e-5\n[grid.b]\nL = 2e-5\n', r"\[grid\] default must name"),
    ('[grid.a]\nR = 1e-3\n', r"\[grid.a\] lacks L"),
    ('[grid.a]\nL = "big"\n', r"\[grid.a\] L must be a number, got 'big'"),
    ('[grid.a]\nL = -1e-6\n', r"\[grid.a\] L must be finite and non-negative"),
    ('[grid.a]\nL = 1e-5\nX = 3\n', r"\[grid.a\] has unknown key\(s\) X; known: L, R"),
    ('[grid.a]\nfrom_network = 1\n', r"\[grid.a\] from_network must be true"),
    ('[grid]\ndefault = "a"\n', r"\[grid\] names no grid"),
])
def test_bad_named_grid(tmp_path, grid_text, message):
    text = _without_section(PAPER_TOML.read_text(), "[grid") + grid_text
    with pytest.raises(ValueError, match=r"^plant file .*plant.toml: .*" + message):
        load_plant(_write(tmp_path, text))


@pytest.mark.parametrize("old, new, message", [
    ("step_S = 6300e3", "step_S = [1, 2]", r"\[network\] step_S must be a number, got \[1, 2\]"),
    ("values = [67.5e-6, 72e-6, 75e-6, 79.5e-6, 82.5e-6]", "values = 5",
     r"\[delays\] values must be a list of delays \[s\], got 5"),
    ("values = [67.5e-6,", "values = ['a',", r"\[delays\] values must be a number, got 'a'"),
    ("kp = 0.001 ", "kp = true ", r"\[inverter\] kp must be a number, got True"),
    ("f_s = 20e3 ", "f_s = 1e12 ", r"\[inverter\] f_s must be in \(0, 1e\+06\] Hz, got 1e\+12"),
    ("f_s = 20e3 ", "f_s = 0.0 ", r"\[inverter\] f_s must be finite and positive"),
    ("delay_limit = 85.5e-6", "delay_limit = 85.5e-6\ntables = 'x.csv'",
     r"\[published\] has unknown key\(s\) tables; known: delay_limit"),
    ("L1 = 90e-6 ", "L1_typo = 90e-6\nL1 = 90e-6 ", r"\[inverter\] has unknown key\(s\) L1_typo"),
    ("[delays]", "[delay]", r"unknown section\(s\) delay; known: inverter"),
    ("split_uz = 0.045", "split_uz = 0.0", r"\[network\] split_uz must be finite and positive"),
])
def test_plant_file_wrong_types_and_unknown_keys(tmp_path, old, new, message):
    """Wrong types are ValueErrors (not TypeErrors) naming the file and the key;
    unknown keys are rejected with the known ones."""
    text = PAPER_TOML.read_text()
    assert old in text, old
    path = _write(tmp_path, text.replace(old, new, 1))
    with pytest.raises(ValueError, match=r"^plant file .*plant.toml: " + message):
        load_plant(path)


def test_plant_file_binary_or_directory(tmp_path):
    binary = tmp_path / "plant.toml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe" * 10)
    with pytest.raises(ValueError, match=r"plant file '.*plant.toml' is not a text file"):
        load_plant(binary)
    with pytest.raises(ValueError, match=r"plant file '.*' is a directory"):
        load_plant(tmp_path)


# ---------------------------------------------------------------- dataclasses

def test_inverter_is_frozen_and_copies_validate(table1):
    inv = Inverter(**table1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        inv.Td = 0.0
    assert inv.with_delay(82.5 * US).Td == 82.5 * US
    assert inv.replace(LT=2e-5).LT == 2e-5
    with pytest.raises(ValueError, match="^Td must be non-negative"):
        inv.with_delay(-1e-6)
    with pytest.raises(ValueError, match="^L2 must be positive"):
        inv.replace(L2=0.0)


def test_values_are_stored_as_float(table1):
    inv = Inverter(**dict(table1, Vdc=np.int64(553), kr=1))
    assert type(inv.Vdc) is float and type(inv.kr) is float


BAD_INVERTER = (
    [(name, value, "must be positive") for name in ("L1", "L2", "Cf", "Vdc")
     for value in (0.0, -1e-6)]
    + [(name, -1e-9, "must be non-negative") for name in ("Td", "LT", "kd")]
    + [(name, value, "must be finite") for name in ("L1", "Cf", "kp", "kd", "Td", "LT", "Vdc")
       for value in (np.nan, np.inf, -np.inf)]
    + [(name, "1e-5", "must be a real number") for name in ("L1", "Td")]
    + [("kp", True, "must be a real number"), ("L2", None, "must be a real number")]
)


@pytest.mark.parametrize("name, value, message", BAD_INVERTER)
def test_bad_inverter_parameter(table1, name, value, message):
    with pytest.raises(ValueError, match=rf"^{name} {message} \[") as info:
        Inverter(**dict(table1, **{name: value}))
    assert repr(value) in str(info.value) or str(value) in str(info.value)


BAD_GRID = ([("L", -1e-6, "must be non-negative"), ("R", -0.1, "must be non-negative")]
            + [(name, value, "must be finite") for name in ("L", "R")
               for value in (np.nan, np.inf)])


@pytest.mark.parametrize("name, value, message", BAD_GRID)
def test_bad_grid_parameter(name, value, message):
    kwargs = dict(L=38e-6, R=0.0)
    kwargs[name] = value
    with pytest.raises(ValueError, match=rf"^{name} {message} \["):
        Grid(**kwargs)


@pytest.mark.parametrize("name, value", [("step_uk", 0.0), ("step_S", -1.0), ("U_ref", np.nan),
                                         ("line_length", -1.0), ("f_grid", 0.0)])
def test_bad_network_value(plant, name, value):
    kwargs = dict(plant["network"], U_ref=270.0)
    kwargs[name] = value
    with pytest.raises(ValueError, match=rf"^{name} must be"):
        Grid.from_network(**kwargs)


@pytest.mark.parametrize("name, args", [("uz", (0.0, 500e3, 270.0)), ("S", (0.045, -1.0, 270.0)),
                                        ("U", (0.045, 500e3, np.inf))])
def test_bad_transformer_value(name, args):
    with pytest.raises(ValueError, match=rf"^{name} must be"):
        transformer_inductance(*args)


def test_wrong_types_are_type_errors_that_old_callers_still_catch():
    """issue 14: a string where a number belongs is a TypeError, and still a ValueError."""
    from impedance.errors import ParameterTypeError
    for make in (lambda: Grid(L="38e-6"), lambda: Inverter.paper().replace(Td="75e-6")):
        with pytest.raises(ParameterTypeError, match=r"must be a real number \[(H|s)\], got '"):
            make()
    assert issubclass(ParameterTypeError, TypeError) and issubclass(ParameterTypeError, ValueError)
