"""Scan files: CSV and netCDF round trips and bad files (issue 9)."""

import numpy as np
import pytest

from impedance import Inverter, Scan, read_scan, write_scan


@pytest.fixture
def dq_scan():
    inv = Inverter.paper().replace(LT=23e-6)
    return Scan.from_model(inv, np.geomspace(1, 2e3, 57), frame="dq", open_loop_rhp_poles=0)


@pytest.mark.parametrize("suffix", [".csv", ".nc"])
@pytest.mark.parametrize("frame", ["siso", "dq"])
def test_round_trip_bit_for_bit(tmp_path, dq_scan, suffix, frame):
    scan = dq_scan if frame == "dq" else Scan(dq_scan.frequency, dq_scan.values[:, 0, 0],
                                              "impedance", "siso", f1=60.0, axis_poles=(0.0, 60.0))
    path = write_scan(scan, tmp_path / f"s{suffix}")
    back = read_scan(path)
    for name in ("kind", "frame", "f1", "axis_poles", "open_loop_rhp_poles"):
        assert getattr(back, name) == getattr(scan, name), name
    np.testing.assert_array_equal(back.frequency, scan.frequency)
    np.testing.assert_array_equal(back.values, scan.values)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]      # no temporary left


@pytest.mark.parametrize("suffix", [".csv", ".nc"])
def test_refuses_to_overwrite(tmp_path, dq_scan, suffix):
    path = tmp_path / f"s{suffix}"
    write_scan(dq_scan, path)
    with pytest.raises(ValueError, match="exists; pass overwrite=True"):
        write_scan(dq_scan, path)
    write_scan(dq_scan.to_kind("impedance"), path, overwrite=True)
    assert read_scan(path).kind == "impedance"


def test_write_bad_input(tmp_path, dq_scan):
    with pytest.raises(ValueError, match="unknown scan format '.txt'"):
        write_scan(dq_scan, tmp_path / "s.txt")
    with pytest.raises(ValueError, match="does not exist"):
        write_scan(dq_scan, tmp_path / "no" / "s.csv")
    with pytest.raises(ValueError, match="must be a Scan"):
        write_scan([1, 2], tmp_path / "s.csv")


def test_docstring_example_with_complex_columns(tmp_path):
    p = tmp_path / "dq.csv"
    p.write_text("# kind = admittance\n# frame = dq\n# f1_Hz = 50.0\n"
                 "frequency_Hz,Ydd_real [S],Ydd_imag [S],Ydq [S],Yqd [S],Yqq_real [S],Yqq_imag [S]\n"
                 "1.0,0.5,-0.1,0.02+0.01j,-0.02-0.01j,0.5,-0.1\n"
                 "2.0,0.49,-0.12,0.021+0.011j,-0.021-0.011j,0.49,-0.12\n")
    s = read_scan(p)
    assert s.frame == "dq" and s.kind == "admittance" and s.f1 == 50.0
    np.testing.assert_array_equal(s.values[1], [[0.49 - 0.12j, 0.021 + 0.011j],
                                                [-0.021 - 0.011j, 0.49 - 0.12j]])


def test_plain_file_needs_kind_and_infers_frame(tmp_path):
    p = tmp_path / "z.csv"
    p.write_text("frequency [Hz],Z\n10,1+2j\n20,1+4j\n")
    with pytest.raises(ValueError, match="kind not given and not in the file"):
        read_scan(p)
    s = read_scan(p, kind="impedance", f1=60.0)
    assert s.frame == "siso" and s.f1 == 60.0 and s.values[1] == 1 + 4j
    with pytest.raises(ValueError, match="frame 'dq' needs 4 matrix entries, the file has 1"):
        read_scan(p, kind="impedance", frame="dq")


@pytest.mark.parametrize("text, match", [
    ("freq,Y_real,Y_imag\n1,1,0\n2,1,0\n", "first column must be 'frequency_Hz'"),
    ("frequency,Y_real,Y_imag\n1,1,0\n2,1,0\n", "first column must be"),
    ("frequency [GHz],Y_real,Y_imag\n1,1,0\n2,1,0\n", "column 'frequency \\[GHz\\]' has units 'GHz'"),
    ("frequency_Hz\n1\n2\n", "no response columns"),
    ("frequency_Hz,Y_real\n1,1\n2,1\n", "needs a following 'Y_imag' column"),
    ("frequency_Hz,Y_imag\n1,1\n2,1\n", "no preceding '_real'"),
    ("frequency_Hz,Y_real,Y_imag\n1,1,0\n2,1\n", "line 3: 2 cells, the header has 3"),
    ("frequency_Hz,Y_real,Y_imag\n1,1,0\n2,abc,0\n", "line 3, column 'Y_real': cannot read 'abc'"),
    ("frequency_Hz,Y\n1,1+1j\n2,1+xj\n", "line 3, column 'Y': cannot read"),
    ("frequency_Hz,Y_real,Y_imag\n1,1,0\n2,nan,0\n", "line 3, column 'Y_real': 'nan' is not finite"),
    ("frequency_Hz,Y_real,Y_imag\n1,1,0\n1,1,0\n", "line 3: frequency 1.0 Hz does not exceed"),
    ("frequency_Hz,Y_real,Y_imag\n2,1,0\n1,1,0\n", "strictly increasing"),
    ("frequency_Hz,Y_real,Y_imag\n0,1,0\n1,1,0\n", r"finite and > 0"),
    ("frequency_Hz,Y_real,Y_imag\n", "no data rows"),
    ("", "no header row"),
    ("frequency_Hz,Y_real [A],Y_imag [A]\n1,1,0\n2,1,0\n", r"unit \[A\] is neither"),
    ("frequency_Hz,Y_real [S],Y_imag [Ohm]\n1,1,0\n2,1,0\n", "different units"),
    ("# kind = impedance\nfrequency_Hz,Y_real [S],Y_imag [S]\n1,1,0\n2,1,0\n", "contradicts kind"),
    ("# f1_Hz = fifty\nfrequency_Hz,Y\n1,1\n2,1\n", "f1_Hz = 'fifty' is not a number"),
    ("frequency_Hz,a,b\n1,1,1\n2,1,1\n", "frame not given"),
])
def test_bad_csv(tmp_path, text, match):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ValueError, match=match) as info:
        read_scan(p, kind=None if "kind" in text or "[" in text else "admittance")
    assert "bad.csv" in str(info.value)


def test_bad_paths(tmp_path, dq_scan):
    with pytest.raises(ValueError, match="does not exist"):
        read_scan(tmp_path / "missing.csv")
    (tmp_path / "x.txt").write_text("1")
    with pytest.raises(ValueError, match="unknown scan format"):
        read_scan(tmp_path / "x.txt")
    p = write_scan(dq_scan, tmp_path / "s.csv")
    with pytest.raises(ValueError, match="kind='impedance' contradicts the file's kind"):
        read_scan(p, kind="impedance")
    with pytest.raises(ValueError, match="f1=60.0 contradicts"):
        read_scan(p, f1=60.0)


# -- open-loop RHP poles travel with the data (issue 14) ------------------------------
@pytest.mark.parametrize("suffix", [".csv", ".nc"])
@pytest.mark.parametrize("frame, factor", [("siso", 1), ("dq", 2)])
def test_model_scan_of_a_class_unstable_alone_keeps_its_poles(tmp_path, suffix, frame, factor):
    """Td = 90 us is past eq. 11 (stable alone below about 86 us): Y_pv has one RHP
    pair, so P = 2 in siso and 4 in dq; it must survive the file, never read as 0."""
    f = np.geomspace(1, 2e4, 80)
    for Td, siso_P in ((75e-6, 0), (90e-6, 2)):
        scan = Scan.from_model(Inverter.paper().with_delay(Td), f, frame=frame)
        assert scan.open_loop_rhp_poles == factor * siso_P
        back = read_scan(write_scan(scan, tmp_path / f"{Td * 1e6:g}{suffix}"))
        assert back.open_loop_rhp_poles == factor * siso_P


def test_network_and_grid_scans_record_no_rhp_poles(tmp_path):
    """A passive ladder has its poles in the closed left half-plane: P = 0, known."""
    from impedance import Grid, Network
    f = np.geomspace(1, 2e4, 80)
    net = Network(f1=50.0).shunt_capacitor(C=20e-6).line(R=0.01, L=1e-4, compensation=0.3)
    for obj in (net, Grid(L=38e-6)):
        for frame in ("siso", "dq"):
            back = read_scan(write_scan(Scan.from_model(obj, f, frame=frame),
                                        tmp_path / f"{type(obj).__name__}{frame}.nc"))
            assert back.open_loop_rhp_poles == 0


# -- input that is not what it claims (issue 14) ---------------------------------------
def _paper_scan(kind):
    scan = Scan.from_model(Inverter.paper(), np.geomspace(1, 2e4, 40))
    return scan if kind == "admittance" else scan.to_kind("impedance")


def _restamp(path, scale, unit, f_scale=1.0, f_unit="Hz", imag_unit=None):
    import netCDF4
    with netCDF4.Dataset(path, "r+") as nc:
        for part in ("real", "imag"):
            var = nc.variables[f"response_{part}"]
            var[:] = var[:] * scale
            var.units = unit if part == "real" or imag_unit is None else imag_unit
        fv = nc.variables["frequency"]
        fv[:] = fv[:] * f_scale
        fv.units = f_unit


@pytest.mark.parametrize("kind, unit, per_si", [
    ("admittance", "S", 1.0), ("admittance", "mS", 1e3), ("admittance", "uS", 1e6),
    ("impedance", "Ohm", 1.0), ("impedance", "mOhm", 1e3), ("impedance", "kOhm", 1e-3)])
@pytest.mark.parametrize("f_unit, f_per_hz", [("Hz", 1.0), ("kHz", 1e-3)])
def test_netcdf_units_are_converted_to_si(tmp_path, kind, unit, per_si, f_unit, f_per_hz):
    """1 S = 1000 mS = 1e6 uS, 1 Ohm = 1000 mOhm = 1e-3 kOhm, 1 Hz = 1e-3 kHz: a file that
    says mS holds 1000 times the siemens; read back, the scan is the one in SI."""
    scan = _paper_scan(kind)
    path = write_scan(scan, tmp_path / "s.nc")
    _restamp(path, per_si, unit, f_per_hz, f_unit)
    back = read_scan(path)
    assert back.kind == kind
    np.testing.assert_allclose(back.frequency, scan.frequency, rtol=1e-15)
    np.testing.assert_allclose(back.values, scan.values, rtol=1e-15)


@pytest.mark.parametrize("stamp, match", [
    (dict(scale=1.0, unit="mho"), r"variable 'response_real' / 'response_imag' has units 'mho'"),
    (dict(scale=1.0, unit="S", f_unit="rad/s"), r"variable 'frequency' has units 'rad/s'"),
    (dict(scale=1.0, unit="S", imag_unit="mS"), r"response_real has units 'S' but response_imag"),
    (dict(scale=1.0, unit="Ohm"), r"units 'Ohm' contradict kind = admittance"),
])
def test_netcdf_unknown_or_contradictory_units_are_refused(tmp_path, stamp, match):
    path = write_scan(_paper_scan("admittance"), tmp_path / "s.nc")
    _restamp(path, **stamp)
    with pytest.raises(ValueError, match=match):
        read_scan(path)


def test_csv_units_are_converted_to_si_like_netcdf(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("frequency [kHz],Y_real [mS],Y_imag [mS]\n0.1,2.5,-1\n2.5,0.5,3\n")
    s = read_scan(p)
    assert s.kind == "admittance"
    np.testing.assert_allclose(s.frequency, [100.0, 2500.0], rtol=1e-15)
    np.testing.assert_allclose(s.values, [2.5e-3 - 1e-3j, 0.5e-3 + 3e-3j], rtol=1e-15)
    p.write_text("frequency_Hz,Z [kOhm]\n1,1+2j\n2,3-4j\n")
    np.testing.assert_allclose(read_scan(p).values, [1e3 + 2e3j, 3e3 - 4e3j], rtol=1e-15)


def test_csv_with_a_byte_order_mark_is_read(tmp_path):
    """Excel's 'CSV UTF-8' starts the file with EF BB BF."""
    p = tmp_path / "excel.csv"
    p.write_bytes(b"\xef\xbb\xbf" + b"frequency_Hz,Y_real [S],Y_imag [S]\r\n1,0.5,-0.1\r\n2,0.4,-0.2\r\n")
    s = read_scan(p)
    np.testing.assert_array_equal(s.values, [0.5 - 0.1j, 0.4 - 0.2j])
    p.write_bytes(b"\xef\xbb\xbf# kind = impedance\nfrequency_Hz,Z\n1,1\n2,1\n")
    assert read_scan(p).kind == "impedance"


@pytest.mark.parametrize("line, match", [
    ("open_loop_rhp_poles = two", r"header field open_loop_rhp_poles = 'two' is not a whole number >= 0"),
    ("open_loop_rhp_poles = -2", r"open_loop_rhp_poles = '-2' is not a whole number >= 0"),
    ("open_loop_rhp_poles = 1.5", r"open_loop_rhp_poles = '1.5' is not a whole number"),
    ("frame = abc", r"header field frame = 'abc' is not one of siso, dq"),
    ("kind = foo", r"header field kind = 'foo' is not one of admittance, impedance"),
    ("axis_poles_Hz = 50;x", r"header field axis_poles_Hz = '50;x' is not a ';'-separated list"),
    ("f1_Hz = inf", r"header field f1_Hz = 'inf' is not a number \[Hz\]"),
    ("U_V = 230V", r"header field U_V = '230V' is not a finite number \[V\]"),
])
def test_bad_header_values_name_field_value_and_expectation(tmp_path, line, match):
    p = tmp_path / "bad.csv"
    p.write_text(f"# {line}\nfrequency_Hz,Y_real [S],Y_imag [S]\n1,1,0\n2,1,0\n")
    with pytest.raises(ValueError, match=match) as info:
        read_scan(p)
    assert str(p) in str(info.value)


def test_bad_netcdf_attribute_names_field_and_value(tmp_path):
    import netCDF4
    path = write_scan(_paper_scan("admittance"), tmp_path / "s.nc")
    with netCDF4.Dataset(path, "r+") as nc:
        nc.open_loop_rhp_poles = "two"
    with pytest.raises(ValueError, match=r"attribute open_loop_rhp_poles = 'two' is not a whole"):
        read_scan(path)


# -- operating point metadata (issue 14) ------------------------------------------------
@pytest.mark.parametrize("suffix", [".csv", ".nc"])
@pytest.mark.parametrize("op", [{"P": 5e5, "Q": -1.2e4, "U": 156.0, "count": 20.0}, {"U": 230.0},
                                None])
def test_operating_point_round_trip(tmp_path, suffix, op):
    scan = Scan.from_model(Inverter.paper(), np.geomspace(1, 2e4, 40), operating_point=op)
    back = read_scan(write_scan(scan, tmp_path / f"s{suffix}"))
    assert (None if back.operating_point is None else dict(back.operating_point)) == op
    if op is not None:
        assert dict(back.to_kind("impedance").operating_point) == op
        assert dict(back.to_frame("dq").operating_point) == op


def test_operating_point_is_checked_and_read_only():
    f, v = [1.0, 2.0], [1.0, 1.0]
    with pytest.raises(ValueError, match=r"operating_point has an unknown key 'S'; known: P \[W\]"):
        Scan(f, v, "admittance", "siso", operating_point={"S": 1.0})
    with pytest.raises(TypeError, match=r"operating_point\['P'\] must be a real number \[W\]"):
        Scan(f, v, "admittance", "siso", operating_point={"P": "5e5"})
    with pytest.raises(ValueError, match=r"operating_point\['U'\] must be positive"):
        Scan(f, v, "admittance", "siso", operating_point={"U": 0.0})
    with pytest.raises(ValueError, match=r"operating_point\['count'\] must be a whole number"):
        Scan(f, v, "admittance", "siso", operating_point={"count": 2.5})
    op = {"P": 1.0}
    s = Scan(f, v, "admittance", "siso", operating_point=op)
    op["P"] = 2.0                                     # the caller's dict is copied
    assert s.operating_point["P"] == 1.0
    with pytest.raises(TypeError):
        s.operating_point["P"] = 3.0


def test_readme_section_on_scans_from_other_tools_runs(tmp_path, monkeypatch, capsys):
    """issue 14: the README's conversion snippets run as written and write files that
    read back (a magnitude/phase table of R = 10 mOhm, L = 38 uH; a motulator-style
    result of an R-L branch)."""
    import re
    from pathlib import Path
    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    section = text.split("## Bringing scans from other tools", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 2
    monkeypatch.chdir(tmp_path)
    for k, code in enumerate(blocks):
        exec(compile(code, f"README scans-from-other-tools {k + 1}", "exec"), {})
    grid = read_scan(tmp_path / "grid_scan.csv")
    np.testing.assert_allclose(grid.values.imag, 2 * np.pi * grid.frequency * 38e-6, rtol=0.01)
    assert grid.open_loop_rhp_poles == 0 and grid.operating_point["U"] == 230.0
    assert read_scan(tmp_path / "motulator_scan.nc").frame == "dq"
    assert "table: impedance" in capsys.readouterr().out
