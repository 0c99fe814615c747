"""Mechanical text-export parsers: real sample, variants, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.ingest.mechanical import parse_deformation, parse_frequencies, parse_participation

from conftest import mech_num, real_exports_dir

HDR = ("Node Number\tX Location ({u})\tY Location ({u})\tZ Location ({u})\t"
       "Directional Deformation ({u})")


def _write(p, rows, unit="m", nl="\r\n", hdr=None, sep="\t"):
    lines = [(hdr or HDR.format(u=unit)).replace("\t", sep)]
    lines += [sep.join(r) for r in rows]
    p.write_bytes((nl.join(lines) + nl).encode())
    return p


def _rows(n=5):
    return [[str(10 + 3 * i), mech_num(0.5 * i), mech_num(-1.25e-2 * i), "0.e+000",
             mech_num(2.8549e-2 * (i + 1))] for i in range(n)]


def _outcome(path) -> str:
    """What ``real_exports_dir(path)`` does: "fail", "skip" or "ok" (caught here, so that
    a skip where a failure is expected fails this test instead of skipping it)."""
    try:
        real_exports_dir(path)
    except pytest.fail.Exception:
        return "fail"
    except pytest.skip.Exception:
        return "skip"
    return "ok"


def test_absent_real_exports_fail_on_ci_and_skip_elsewhere(tmp_path, monkeypatch):
    """The four real-export tests (here, test_fluent, test_mapdl) go through
    ``real_exports_dir``: on CI a missing ../shared is a failure, not a silent skip."""
    absent = tmp_path / "shared" / "real-exports"
    monkeypatch.setenv("CI", "1")
    assert _outcome(absent) == "fail"
    monkeypatch.delenv("CI")
    assert _outcome(absent) == "skip"
    absent.mkdir(parents=True)
    monkeypatch.setenv("CI", "1")
    assert _outcome(absent) == "ok"


def test_real_sample(real_exports):
    d = parse_deformation(real_exports / "mechanical" / "taxim_dome_node_x.txt.head")
    np.testing.assert_array_equal(d.node, [65881, 65882, 65886, 65887, 65893])
    np.testing.assert_allclose(d.xyz[0], [2.8549e-2, 3.4454e-2, 4.9027e-2])
    np.testing.assert_allclose(d.value[2], 1.3951e-5)
    assert d.quantity == "Directional Deformation"


@pytest.mark.parametrize("unit,factor", [("m", 1.0), ("mm", 1e-3)])
@pytest.mark.parametrize("nl", ["\r\n", "\n"])
def test_units_and_line_endings(tmp_path, unit, factor, nl):
    d = parse_deformation(_write(tmp_path / "m.txt", _rows(), unit=unit, nl=nl))
    np.testing.assert_allclose(d.value, 2.8549e-2 * np.arange(1, 6) * factor, rtol=1e-4)
    np.testing.assert_allclose(d.xyz[:, 0], 0.5 * np.arange(5) * factor)


def test_comma_separated(tmp_path):
    d = parse_deformation(_write(tmp_path / "m.txt", _rows(), sep=","))
    assert d.node.size == 5


def test_columns_by_name_not_position(tmp_path):
    hdr = ("Directional Deformation (m)\tNode Number\tZ Location (m)\tY Location (m)\t"
           "X Location (m)")
    rows = [["1.0", "7", "3.0", "2.0", "1.5"]]
    d = parse_deformation(_write(tmp_path / "m.txt", rows, hdr=hdr))
    np.testing.assert_allclose(d.xyz[0], [1.5, 2.0, 3.0])
    assert d.node[0] == 7 and d.value[0] == 1.0


@pytest.mark.parametrize("mutate,match,line", [
    (lambda r: r.__setitem__(2, r[2][:3]), "5 fields|fields, expected 5", 4),
    (lambda r: r[3].__setitem__(4, "abc"), "non-numeric", 5),
    (lambda r: r[1].__setitem__(1, "NaN"), "not finite", 3),
    (lambda r: r[4].__setitem__(0, r[0][0]), "appears twice", 6),
])
def test_bad_rows(tmp_path, mutate, match, line):
    rows = _rows()
    mutate(rows)
    with pytest.raises(InputError, match=match) as e:
        parse_deformation(_write(tmp_path / "m.txt", rows))
    assert e.value.line == line


def test_truncated_last_row(tmp_path):
    p = _write(tmp_path / "m.txt", _rows())
    p.write_bytes(p.read_bytes()[:-12])
    with pytest.raises(InputError, match="truncated") as e:
        parse_deformation(p)
    assert e.value.line == 6


def test_unknown_unit_and_missing_column(tmp_path):
    with pytest.raises(InputError, match="unknown or missing length unit 'furlong'"):
        parse_deformation(_write(tmp_path / "a.txt", _rows(), unit="furlong"))
    hdr = "Node Number\tX Location (m)\tY Location (m)\tDirectional Deformation (m)"
    with pytest.raises(InputError, match="no Z Location column"):
        parse_deformation(_write(tmp_path / "b.txt", [r[:3] + r[4:] for r in _rows()], hdr=hdr))
    with pytest.raises(InputError, match="neither tab- nor comma"):
        parse_deformation(_write(tmp_path / "c.txt", _rows(), sep=" ",
                                 hdr="NodeNumber X Y Z D"))


def test_frequency_tables(tmp_path):
    p = tmp_path / "f.txt"
    p.write_bytes(b"Mode\tFrequency [Hz]\r\n1\t1.25\r\n2\t2.5e+000\r\n")
    df = parse_frequencies(p)
    assert df["mode"].tolist() == [1, 2]
    np.testing.assert_allclose(df["frequency_hz"], [1.25, 2.5])
    # Mechanical's Tabular Data copy: unnamed index column, "1." modes, trailing tab
    p.write_bytes(b"\tMode\tFrequency [Hz]\t\r\n1\t1.\t1.25\t\r\n2\t2.\t2.5\t\r\n")
    df = parse_frequencies(p)
    assert df["mode"].tolist() == [1, 2]
    np.testing.assert_allclose(df["frequency_hz"], [1.25, 2.5])


@pytest.mark.parametrize("content,match", [
    (b"Mode\tFrequency [rad/s]\r\n1\t1.0\r\n", "unknown frequency unit"),
    (b"Mode\tFrequency [Hz]\r\n1\t1.0\r\n1\t2.0\r\n", "listed twice"),
    (b"Mode\tFrequency [Hz]\r\n1.5\t1.0\r\n", "not a positive integer"),
    (b"Mode\tFrequency [Hz]\r\n", "no data rows"),
])
def test_bad_frequency_tables(tmp_path, content, match):
    p = tmp_path / "f.txt"
    p.write_bytes(content)
    with pytest.raises(InputError, match=match):
        parse_frequencies(p)


def test_participation(tmp_path):
    p = tmp_path / "p.txt"
    p.write_bytes(b"Mode\tFrequency [Hz]\tX\tY\tZ\tROTX\tROTY\tROTZ\r\n"
                  b"1\t1.0\t0\t1.5\t0\t0\t0\t-2.5e+001\r\n")
    df = parse_participation(p)
    assert df.loc[0, "Y"] == 1.5 and df.loc[0, "ROTZ"] == -25.0
    p.write_bytes(b"Mode\tX\tY\tZ\r\n1\t0\t1\t2\r\n")
    with pytest.raises(InputError, match="missing columns"):
        parse_participation(p)


# -- the result type of a deformation export (issue 16 §1) ------------------------------------

def _hdr(result: str) -> str:
    return f"Node Number\tX Location (m)\tY Location (m)\tZ Location (m)\t{result}"


@pytest.mark.parametrize("result,what", [
    ("Total Deformation (m)", "is a Total Deformation"),
    ("Total Deformation 2 (mm)", "is a Total Deformation"),
    ("Directional Velocity (m/s)", "is a velocity result"),
    ("Total Velocity (m/s)", "is a velocity result"),
    ("Directional Acceleration (m/s\u00b2)", "is an acceleration result"),
    ("Equivalent (von-Mises) Stress (Pa)", "is a stress result"),
    ("Normal Stress (MPa)", "is a stress result"),
    ("Equivalent Elastic Strain (m/m)", "is a strain result"),
    ("Mode 3 (m)", "no Directional Deformation column"),
])
def test_other_results_than_a_directional_deformation_are_refused(tmp_path, result, what):
    """A Total Deformation (the magnitude) parsed silently before: fit-modal then built a
    different basis. Every result type other than a directional deformation is refused at
    line 1, naming the column and what was expected."""
    p = _write(tmp_path / "m.txt", _rows(), hdr=_hdr(result))
    with pytest.raises(InputError, match=what) as e:
        parse_deformation(p, "z", "structure.modes[0].files.z")
    assert e.value.line == 1 and e.value.column == result and e.value.path == str(p)
    assert "expected a Directional Deformation along Z (the manifest's structure.modes[0]" \
           ".files.z)" in str(e.value)


@pytest.mark.parametrize("result,axis", [
    ("Directional Deformation X Axis (m)", "x"),
    ("Directional Deformation - Y Axis (m)", "y"),
    ("UZ (m)", "z"),
    ("Directional Deformation (m)", None),
    ("Directional Deformation 2 (m)", None),
    ("Prestressed Directional Deformation (m)", None),
    ("Directional Deformation (Global Coordinate System) (m)", None),
])
def test_directional_deformations_are_read_with_their_axis(tmp_path, result, axis):
    p = _write(tmp_path / "m.txt", _rows(), hdr=_hdr(result))
    d = parse_deformation(p, axis or "y")
    assert d.axis == axis
    np.testing.assert_allclose(d.value, 2.8549e-2 * np.arange(1, 6), rtol=1e-4)


def test_an_export_of_another_axis_is_refused(tmp_path):
    p = _write(tmp_path / "mode_01_y.txt", _rows(), hdr=_hdr("Directional Deformation X Axis (m)"))
    with pytest.raises(InputError, match="is the X component, but the manifest gives this file "
                                         "as the Y component") as e:
        parse_deformation(p, "y")
    assert e.value.line == 1 and e.value.column == "Directional Deformation X Axis (m)"
    assert parse_deformation(p).axis == "x"  # without a manifest key: read, axis kept


@pytest.mark.parametrize("result", [
    "Directional Deformation (Cylindrical Coordinate System) (m)",
    "Directional Deformation (Coordinate System 2) (m)",
    "Directional Deformation Local CS (m)",
])
def test_a_result_in_another_coordinate_system_is_refused(tmp_path, result):
    p = _write(tmp_path / "m.txt", _rows(), hdr=_hdr(result))
    with pytest.raises(InputError, match="names the coordinate system") as e:
        parse_deformation(p, "x")
    assert e.value.line == 1 and e.value.column == result
    assert "structure.to_body" in str(e.value)


def test_two_result_columns_are_refused(tmp_path):
    hdr = _hdr("Directional Deformation (m)") + "\tTotal Deformation (m)"
    p = _write(tmp_path / "m.txt", [r + ["1.0"] for r in _rows()], hdr=hdr)
    with pytest.raises(InputError, match="2 result columns") as e:
        parse_deformation(p)
    assert e.value.line == 1 and e.value.column == "Total Deformation (m)"


# -- encodings (issue 16 §5) ------------------------------------------------------------------

@pytest.mark.parametrize("enc", ["latin-1", "cp1252"])
def test_a_code_page_header_reads_like_utf8(tmp_path, enc):
    """Mechanical on Windows writes the header in the code page: 'µm' as the byte 0xb5."""
    hdr = HDR.format(u="\u00b5m")
    a = parse_deformation(_write(tmp_path / "a.txt", _rows(), hdr=hdr))
    p = tmp_path / "b.txt"
    p.write_bytes(("\r\n".join([hdr, *["\t".join(r) for r in _rows()]]) + "\r\n").encode(enc))
    b = parse_deformation(p)
    assert b.header_encoding == "cp1252" and a.header_encoding == "utf-8"  # 0xb5 is µ in both
    np.testing.assert_array_equal(a.value, b.value)
    np.testing.assert_allclose(b.value, 2.8549e-8 * np.arange(1, 6), rtol=1e-4)  # um -> m
    assert b.source_units == a.source_units


def test_a_code_page_byte_in_a_data_line_is_refused(tmp_path):
    p = _write(tmp_path / "m.txt", _rows())
    lines = p.read_bytes().split(b"\r\n")
    lines[3] = lines[3] + b"\xb0"
    p.write_bytes(b"\r\n".join(lines))
    with pytest.raises(InputError, match=r"not UTF-8 text .* in a data line") as e:
        parse_deformation(p)
    assert e.value.line == 4


def test_a_decimal_comma_is_named(tmp_path):
    rows = _rows()
    rows[2][4] = rows[2][4].replace(".", ",")
    with pytest.raises(InputError, match="non-numeric value '8,5647e-002'") as e:
        parse_deformation(_write(tmp_path / "m.txt", rows))
    assert e.value.line == 4 and "decimal comma" in e.value.hint


def test_frequency_table_header_in_the_code_page(tmp_path):
    p = tmp_path / "f.txt"
    p.write_bytes("Mode\tFrequency [Hz]\tDescription \u2013 \u00b0\r\n1\t1.25\tx\r\n"
                  .encode("cp1252"))
    assert parse_frequencies(p)["frequency_hz"].tolist() == [1.25]
    p.write_bytes(b"Mode\tFrequency [Hz]\r\n1\t1.2\xb05\r\n")
    with pytest.raises(InputError, match="in a data line") as e:
        parse_frequencies(p)
    assert e.value.line == 2
