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
    ("frequency [kHz],Y_real,Y_imag\n1,1,0\n2,1,0\n", "first column must be"),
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
