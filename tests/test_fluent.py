"""Fluent report-file parser: real samples, format variants, bad input."""

from __future__ import annotations

import re

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.ingest.fluent import parse_report

from conftest import write_fluent


def test_real_samples_parse(real_exports):
    files = sorted((real_exports / "fluent").iterdir())
    assert len(files) >= 5
    got = {f.name: parse_report(f) for f in files}
    drag = got["drlfluent_drag-rfile.out.head"]
    assert drag.columns == ["Time Step", "drag", "flow-time"]
    assert drag.steps[0] == 20241  # starts mid-run after a restart
    np.testing.assert_allclose(drag.column("drag")[0], 0.1576155897492945, rtol=0, atol=0)
    sq = got["drlfluent_sqvelx.out.head"]
    assert len(sq.columns) == 153 and sq.time_column == "flow-time"
    assert sq.columns[-1] == "flow-time"
    gid = got["gideoliver_pressao-porta-rfile.out.head"]
    assert gid.steps[0] == 0 and gid.title == "pressao-porta-rfile"
    vk = got["vonkarman_report-file-0.out.head"]
    assert vk.columns == ["Time Step", "flow-time"]
    old = got["bjm07_cd-1-history.head"]
    assert old.legacy and old.step_column is None and old.time_column == "Flow Time"
    np.testing.assert_allclose(old.column("cd")[:2], [7.61066e-02, 2.74378e-03])


def _rows(n=10, every=1, start=0):
    return [[start + k * every, 0.1 * k, 0.2 * k, (start + k * every) * 0.02] for k in range(n)]


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
@pytest.mark.parametrize("sep", [" ", "\t", ",", "   "])
def test_delimiters_and_line_endings(tmp_path, newline, sep):
    p = tmp_path / "a.out"
    write_fluent(p, ["cx", "cy"], _rows(), newline=newline, sep=sep)
    r = parse_report(p)
    np.testing.assert_allclose(r.column("cy"), 0.2 * np.arange(10))


def test_iteration_column_extra_columns_and_reordering(tmp_path):
    p = tmp_path / "a.out"
    p.write_text('"r"\n"Iteration" "x etc.."\n("Iteration" "flow-time" "extra" "cx")\n'
                 "3 0.06 9 1.5\n6 0.12 9 2.5\n9 0.18 9 3.5\n")
    r = parse_report(p)
    assert r.step_column == "Iteration" and r.time_column == "flow-time"
    np.testing.assert_array_equal(r.steps, [3, 6, 9])  # reports every 3 steps
    np.testing.assert_allclose(r.column("cx"), [1.5, 2.5, 3.5])


def test_restart_rewind_is_resolved(tmp_path):
    rows = _rows(10) + _rows(8, start=6)  # restart from step 6
    p = tmp_path / "a.out"
    write_fluent(p, ["cx", "cy"], rows)
    r = parse_report(p)
    np.testing.assert_array_equal(r.steps, np.arange(14))
    assert len(r.restarts) == 1
    # the rows after the restart win
    assert r.lines[6] == 3 + 10 + 1


def test_shuffled_rows_rejected(tmp_path):
    rows = _rows(20)
    rng = np.random.default_rng(0)
    rows = [rows[i] for i in rng.permutation(20)]
    p = tmp_path / "a.out"
    write_fluent(p, ["cx", "cy"], rows)
    with pytest.raises(InputError, match="out of order") as e:
        parse_report(p)
    assert e.value.line is not None and e.value.path == str(p)


def test_three_digit_exponents(tmp_path):
    p = tmp_path / "a.out"
    p.write_text('"r"\n"Time Step" "cx etc.."\n("Time Step" "cx" "flow-time")\n'
                 "0 1.2500e-002 0.0\n1 -3.1e+001 0.02\n")
    np.testing.assert_allclose(parse_report(p).column("cx"), [0.0125, -31.0])


@pytest.mark.parametrize("body,match,line", [
    ("0 1.0 0.0\n1 abc 0.02\n", "non-numeric", 5),
    ("0 1.0 0.0\n1 nan 0.02\n", "not finite", 5),
    ("0 1.0 0.0\n1 inf 0.02\n", "not finite", 5),
    ("0 1.0 0.0\n1 2.0\n", "truncated", 5),
    ("0 1.0 0.0\n1 2.0 0.02 7\n", "4 fields, expected 3", 5),
])
def test_bad_rows_named(tmp_path, body, match, line):
    p = tmp_path / "a.out"
    p.write_text('"r"\n"Time Step" "cx etc.."\n("Time Step" "cx" "flow-time")\n' + body)
    with pytest.raises(InputError, match=match) as e:
        parse_report(p)
    assert e.value.line == line
    assert str(p) in str(e.value)


def test_bad_cell_names_column(tmp_path):
    p = tmp_path / "a.out"
    p.write_text('"r"\n"Time Step" "cx etc.."\n("Time Step" "cx" "flow-time")\n0 x 0\n')
    with pytest.raises(InputError) as e:
        parse_report(p)
    assert e.value.column == "cx"


@pytest.mark.parametrize("content,match", [
    (b"", "empty"),
    (b"\x00\x01\x02binary", "binary"),
    ('"t"\n"Time Step" "c"\n("Time Step" "c")\n0 1\n'.encode("utf-16"), "binary"),
    (b'"t"\n("Time Step" "c")\n0 1\n1 2\xb0\n',
     r"not UTF-8 text \(byte 29: b'\\xb0'\) in a data line"),
    (b"just some words\nmore words\n", "no column header"),
    (b'"t"\n"Time Step" "cx etc.."\n("Time Step" "cx" "flow-time")\n', "no data rows"),
])
def test_bad_files(tmp_path, content, match):
    p = tmp_path / "a.out"
    p.write_bytes(content)
    with pytest.raises(InputError, match=match):
        parse_report(p)


def test_missing_column_named(tmp_path):
    p = tmp_path / "a.out"
    write_fluent(p, ["cx", "cy"], _rows())
    with pytest.raises(InputError, match="no column 'cz'") as e:
        parse_report(p).column("cz")
    assert e.value.column == "cz"


# -- encodings: the header leniently, the data strictly (issue 16 §5) -------------------------

HEAD = '"{t}"\n"Time Step" "cx etc.."\n("Time Step" "cx" "flow-time")\n'
BODY = "0 1.5 0\n1 2.5 0.02\n2 3.5 0.04\n"


@pytest.mark.parametrize("title,enc", [
    ("v10 \u03b1=5\u00b0 \u03b2=0\u00b0", "utf-8"),      # UTF-8: Greek letters and degree
    ("v10 a=5\u00b0 \u2013 run 2", "cp1252"),            # Windows: degree 0xb0, en dash 0x96
    ("v10 a=5\u00b0 \u0081", "latin-1"),                 # 0x81 is undefined in cp1252
])
def test_non_utf8_title_is_read_and_kept(tmp_path, title, enc):
    """ANSYS on Windows writes report titles in the code page: the title decodes, the data
    are those of the clean file."""
    clean, p = tmp_path / "clean.out", tmp_path / "a.out"
    clean.write_text(HEAD.format(t="v10") + BODY)
    p.write_bytes(HEAD.format(t=title).encode(enc) + BODY.encode())
    a, b = parse_report(clean), parse_report(p)
    assert b.title == title and b.header_encoding == enc
    np.testing.assert_array_equal(a.values, b.values)
    assert a.columns == b.columns and list(a.lines) == list(b.lines)


def test_non_utf8_column_line_decodes_one_way(tmp_path):
    """A cp1252 byte in the quoted column line: the column is named as decoded."""
    p = tmp_path / "a.out"
    p.write_bytes('"t"\n("Time Step" "p-\u00b0" "flow-time")\n0 1.5 0\n1 2 0.02\n'
                  .encode("cp1252"))
    r = parse_report(p)
    assert r.columns == ["Time Step", "p-\u00b0", "flow-time"]
    np.testing.assert_allclose(r.column("p-\u00b0"), [1.5, 2.0])


@pytest.mark.parametrize("cell,match", [
    ("1_000", "non-numeric value '1_000'"),          # Python's float() would take it
    ("\u0663", "non-numeric value"),                  # an Arabic-Indic digit three
    ("\uff13", "non-numeric value"),                  # a fullwidth 3
    ("1.#QNAN", "'1.#QNAN' is not finite"),           # the Windows C runtime's NaN
    ("-nan(ind)", "is not finite"),
    ("1e400", "'1e400' is not finite"),               # overflows to inf
])
def test_data_cells_are_strict_numbers(tmp_path, cell, match):
    p = tmp_path / "a.out"
    p.write_bytes((HEAD.format(t="t") + f"0 1.5 0\n1 {cell} 0.02\n").encode())
    with pytest.raises(InputError, match=re.escape(match) if "(" in match else match) as e:
        parse_report(p)
    assert e.value.line == 5 and e.value.column == "cx"


# -- the flow time (issue 16 §4) --------------------------------------------------------------

def _write_rows(p, rows):
    write_fluent(p, ["cx"], [[s, 0.1 * s, t] for s, t in rows])
    return p


def test_flow_time_going_backwards_is_refused(tmp_path):
    rows = [(k, 0.02 * k) for k in range(10)]
    rows[6] = (6, 0.09)  # steps increase, the time goes back (0.10 -> 0.09)
    with pytest.raises(InputError, match=r"flow-time 0.09 at step 6 is not after 0.1 at step 5 "
                                         r"\(line 9\)") as e:
        parse_report(_write_rows(tmp_path / "a.out", rows))
    assert e.value.line == 3 + 6 + 1 and e.value.column == "flow-time"


def test_step_counter_reset_with_time_running_on_is_refused(tmp_path):
    """Steps 0..9 then 0..9 again while the time goes on: not a restart, which rewinds both
    (the rows before the 'restart' would be dropped silently)."""
    rows = [(k, 0.02 * k) for k in range(10)] + [(k, 0.2 + 0.02 * k) for k in range(10)]
    with pytest.raises(InputError, match="not a restart") as e:
        parse_report(_write_rows(tmp_path / "a.out", rows))
    assert e.value.line == 3 + 10 + 1 and e.value.column == "flow-time"


def test_repeated_step_with_another_time_is_refused(tmp_path):
    rows = [(k, 0.02 * k) for k in range(8)] + [(7, 0.3)] + [(k, 0.02 * k) for k in range(8, 14)]
    with pytest.raises(InputError, match=r"resumes step 7 at flow-time 0.3, but line 11 has "
                                         r"step 7 at 0.14") as e:
        parse_report(_write_rows(tmp_path / "a.out", rows))
    assert e.value.line == 12


def test_restart_that_rewinds_step_and_time_is_accepted(tmp_path):
    """A crash at step 12, a rerun from the save at step 8: the times agree at each step
    (within half a step: adaptive time stepping may choose another step)."""
    first = [(k, 0.02 * k) for k in range(13)]
    rerun = [(k, 0.02 * k + (0.004 if k == 9 else 0.0)) for k in range(9, 20)]
    r = parse_report(_write_rows(tmp_path / "a.out", first + rerun))
    np.testing.assert_array_equal(r.steps, np.arange(20))
    assert r.restarts == [3 + 13 + 1]
    assert r.times[9] == pytest.approx(0.184)  # the rerun's row wins


def test_restart_to_a_step_not_reported_needs_the_time_between(tmp_path):
    """Reports every 2 steps, restart from step 5 (not reported): its time must lie between
    those of steps 4 and 6."""
    first = [(k, 0.02 * k) for k in range(0, 14, 2)]
    ok = [(k, 0.02 * k) for k in range(5, 17, 2)]
    r = parse_report(_write_rows(tmp_path / "a.out", first + ok))
    assert list(r.steps) == [0, 2, 4, 5, 7, 9, 11, 13, 15]
    bad = [(k, 1.0 + 0.02 * k) for k in range(5, 17, 2)]
    with pytest.raises(InputError, match="does not lie between"):
        parse_report(_write_rows(tmp_path / "b.out", first + bad))


def test_iteration_rows_with_one_time_name_the_cause(tmp_path):
    p = tmp_path / "a.out"
    p.write_text('"r"\n"Iteration" "cx etc.."\n("Iteration" "cx" "flow-time")\n'
                 + "".join(f"{k} 0.5 {0.02 * (k // 3)}\n" for k in range(12)))
    with pytest.raises(InputError, match="not after") as e:
        parse_report(p)
    assert "every iteration" in e.value.hint
