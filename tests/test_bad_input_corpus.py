"""A corpus of malformed variants of the reference dataset (issue 8 §1).

Each case copies ``data/raw/reference`` (hard links to one private copy; a
mutated file is unlinked and rewritten, so the copy is never changed), breaks
one thing, and runs the stage that must reject it (ingest, or ingest then fit)
through the same ``run`` functions the CLI calls. Every case must

- raise the project's :class:`~pipeline.errors.InputError`,
- name the file (the export, or the manifest for manifest problems),
- name the place: the line and/or the column (the manifest key for manifest
  problems), computed here from the file independently of the parser, or for
  the few problems without a line (a history too short, a node missing from one
  export) the steps or the node concerned,
- leave nothing in the output folder (no artifact, no temporary file).

A few cases also go through the CLI (``python -m pipeline ingest``): exit
status 2, the message on stderr, no traceback.

Decisions recorded here (docs/errors.md):

- shuffled node rows of a Mechanical export are accepted: the exports are keyed
  by node number, so the result equals the unshuffled parse (tested);
- shuffled time steps of a Fluent history are an error (Fluent writes in step
  order; a backward jump is only accepted as a restart that continues for at
  least 5 rows), never silently sorted;
- a Fluent history written with tabs or commas instead of spaces is accepted
  (Fluent writes either), with identical values (tested);
- titles and headers in the Windows code page (cp1252, Latin-1) are accepted
  and give the clean tables (tested); data lines must be UTF-8 and their cells
  ASCII numbers (issue 16 §5);
- files legitimately shared (issue 16 §2): frequencies_file = participation_file,
  one condition's file = its monitor_file, all-zero mode exports for several
  components (tests/test_ingest.py); everything else that maps two entries to
  one file, or to two files with one SHA-256, is refused naming both entries.

Cases with ``stage="config"`` load a variant of the repository's config.yaml
(``pipeline.config.load_config``, what the CLI does).

``python scripts/error_catalogue.py`` runs the corpus and writes the table of
cases and messages in docs/errors.md.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml

from pipeline.errors import InputError, PipelineError
from pipeline.options import AeroOptions, SteadyOptions

REPO = Path(__file__).resolve().parents[1]
REF = REPO / "data" / "raw" / "reference"
F0 = "fluent/v05_a-20_b+00.out"      # the first condition: parsed first
M0 = "monitors/v05_a-20_b+00.out"
QUOTED = re.compile(r'"([^"]*)"')


# -- file helpers (every write unlinks first: the files are hard links) ----------------------

def put(p: Path, data: bytes | str) -> None:
    p.unlink(missing_ok=True)
    p.write_bytes(data.encode() if isinstance(data, str) else data)


def lines_of(p: Path) -> list[str]:
    return p.read_bytes().decode("utf-8").splitlines(keepends=True)


def first_data(lines: list[str]) -> int:
    """0-based index of the first numeric row of a Fluent file."""
    return next(i for i, ln in enumerate(lines) if ln[:1].isdigit())


def fluent_columns(lines: list[str]) -> list[str]:
    return QUOTED.findall(next(ln for ln in lines if ln.startswith("(")))


def fluent_cell(p: Path, row: int, col: str, value: str) -> int:
    """Replace one cell of data row ``row`` (0-based); return its 1-based line."""
    ls = lines_of(p)
    k = first_data(ls) + row
    cells = ls[k].split()
    cells[fluent_columns(ls).index(col)] = value
    ls[k] = " ".join(cells) + "\n"
    put(p, "".join(ls))
    return k + 1


def mech_cell(p: Path, row: int, col: str, value: str) -> int:
    """Replace one cell of data row ``row`` (0-based) of a tab-separated export."""
    ls = lines_of(p)
    names = [c.strip() for c in ls[0].rstrip("\r\n").split("\t")]
    k = 1 + row
    end = ls[k][len(ls[k].rstrip("\r\n")):]
    cells = ls[k].rstrip("\r\n").split("\t")
    cells[names.index(col)] = value
    ls[k] = "\t".join(cells) + end
    put(p, "".join(ls))
    return k + 1


def drop_column(p: Path, col: str, sep: str) -> None:
    ls = lines_of(p)
    names = QUOTED.findall(ls[2]) if sep == " " else ls[0].rstrip("\r\n").split("\t")
    j = names.index(col)
    out = []
    for ln in ls:
        end = ln[len(ln.rstrip("\r\n")):]
        if sep == " " and ln.startswith("("):
            out.append("(" + " ".join(f'"{c}"' for c in names if c != col) + ")" + end)
        elif (sep == " " and ln[:1].isdigit()) or (sep == "\t" and "\t" in ln):
            cells = ln.rstrip("\r\n").split(sep)
            del cells[j]
            out.append(sep.join(cells) + end)
        else:
            out.append(ln)
    put(p, "".join(out))


def manifest_line(root: Path, needle: str) -> int:
    """1-based line of the first manifest line containing ``needle``."""
    text = (root / "manifest.yaml").read_text()
    return next(i for i, ln in enumerate(text.splitlines(), 1) if needle in ln)


def edit_manifest(root: Path, old: str, new: str) -> int:
    """Replace the first line containing ``old`` (text edit; returns its line)."""
    p = root / "manifest.yaml"
    ls = lines_of(p)
    k = manifest_line(root, old) - 1
    ls[k] = ls[k].replace(old, new, 1)
    put(p, "".join(ls))
    return k + 1


def insert_manifest_line(root: Path, before: str, text: str) -> int:
    p = root / "manifest.yaml"
    ls = lines_of(p)
    k = manifest_line(root, before) - 1
    ls.insert(k, text + "\n")
    put(p, "".join(ls))
    return k + 1


def condition_index(root: Path, file: str) -> int:
    man = yaml.safe_load((root / "manifest.yaml").read_text())
    return next(i for i, c in enumerate(man["aero"]["conditions"]) if c["file"] == file)


# -- the cases -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """A malformed variant: ``mutate(root)`` breaks it and returns expectations it computed
    (``line``, ``where``) from the file; the rest are fixed here."""

    id: str
    what: str
    mutate: Callable[[Path], dict | None]
    file: str                      # relative path the message must name
    match: str                     # regex the message must match (what is wrong)
    line: int | None = None        # expected line (or computed by mutate)
    column: str | None = None      # expected column / manifest key
    stage: str = "ingest"          # ingest, fit (ingest succeeds, fit-aero fails), fit-modal


def _truncate_mid_row(rel: str, row_from_end: int, newline: bool):
    def f(root):
        p = root / rel
        ls = lines_of(p)
        k = len(ls) - row_from_end
        cut = ls[k][: len(ls[k]) // 2]
        put(p, "".join(ls[:k]) + cut + ("\n" if newline else ""))
        return {"line": k + 1}
    return f


def _fluent_cell(rel, row, col, value):
    return lambda root: {"line": fluent_cell(root / rel, row, col, value)}


def _mech_cell(rel, row, col, value):
    return lambda root: {"line": mech_cell(root / rel, row, col, value)}


def _fluent_semicolons(root):
    p = root / F0
    ls = lines_of(p)
    k = first_data(ls)
    put(p, "".join(ls[:k] + [";".join(ln.split()) + "\n" for ln in ls[k:]]))
    return {"line": k + 1}


def _fluent_shuffled(root):
    p = root / F0
    ls = lines_of(p)
    k = first_data(ls)
    rows = ls[k:]
    perm = np.random.default_rng(8).permutation(len(rows))
    rows = [rows[i] for i in perm]
    steps = [int(r.split()[0]) for r in rows]
    first_back = next(i for i in range(1, len(steps)) if steps[i] <= steps[i - 1])
    assert first_back < 5  # the run before the first backward step is no plausible restart
    put(p, "".join(ls[:k] + rows))
    return {"line": k + first_back + 1}


def _fluent_extra_field(root):
    p = root / F0
    ls = lines_of(p)
    k = first_data(ls) + 70
    ls[k] = ls[k].rstrip("\n") + " 0.5\n"
    put(p, "".join(ls))
    return {"line": k + 1}


def _binary(rel):
    def f(root):
        data = bytes(np.random.default_rng(1).integers(0, 256, 4000, dtype=np.uint8))
        data = b"\x89PNG\r\n\x1a\n" + data.replace(b"\x00", b"\x01")[:100] + b"\x00" + data
        put(root / rel, data)
        return {"line": data[: data.index(b"\x00")].count(b"\n") + 1}
    return f


def _utf16(rel):
    return lambda root: put(root / rel, (root / rel).read_bytes().decode().encode("utf-16"))


def _mech_spaces(root):
    p = root / "mechanical" / "mode_01_z.txt"
    put(p, p.read_bytes().replace(b"\t", b" "))


def _mech_semicolon_rows(root):
    p = root / "mechanical" / "mode_01_y.txt"
    ls = lines_of(p)
    put(p, "".join(ls[:1] + [ln.replace("\t", ";") for ln in ls[1:]]))


def _mech_duplicate_node(root):
    p = root / "mechanical" / "mode_01_y.txt"
    ls = lines_of(p)
    node = ls[10].split("\t")[0]
    mech_cell(p, 11, "Node Number", node)  # data row 11 is line 13; its twin is line 11
    return {"line": 13}


def _mech_drop_row(root):
    p = root / "mechanical" / "mode_02_z.txt"
    ls = lines_of(p)
    node = ls[500].split("\t")[0]
    del ls[500]
    put(p, "".join(ls))
    return {"match_node": node}


def _mech_renumber(root):
    p = root / "mechanical" / "mode_03_y.txt"
    return {"line": mech_cell(p, 41, "Node Number", "990001")}


def _mech_moved(root):
    p = root / "mechanical" / "mode_04_x.txt"
    ls = lines_of(p)
    x = float(ls[300].split("\t")[1])
    return {"line": mech_cell(p, 299, "X Location (m)", f"{x + 0.5:.4e}")}


def _freq_duplicate(root):
    p = root / "mechanical" / "frequencies.txt"
    ls = lines_of(p)
    ls[2] = "1" + ls[2][ls[2].index("\t"):]
    put(p, "".join(ls))
    return {"line": 3}


def _freq_missing_mode(root):
    p = root / "mechanical" / "frequencies.txt"
    ls = [ln for ln in lines_of(p) if not ln.startswith("26\t")]
    put(p, "".join(ls))
    man = yaml.safe_load((root / "manifest.yaml").read_text())
    i = next(i for i, m in enumerate(man["structure"]["modes"]) if m["mode"] == 26)
    return {"line": manifest_line(root, "- mode: 26"), "column": "structure.modes", "i": i}


def _manifest_missing_file(root):
    rel = "fluent/v10_a+05_b+10.out"
    (root / rel).unlink()
    i = condition_index(root, rel)
    return {"line": manifest_line(root, f"file: {rel}"),
            "column": f"aero.conditions[{i}].file"}


def _manifest_symlink(root):
    outside = root.parent / "outside.out"
    outside.write_bytes((root / F0).read_bytes())
    (root / F0).unlink()
    (root / F0).symlink_to(outside)
    return {"line": manifest_line(root, f"file: {F0}")}


def _manifest_dup_condition(root):
    return {"line": insert_manifest_line(
        root, "monitors:", "  - {id: dup, V_m_s: 5.0, alpha_deg: -20.0, beta_deg: 0.0, "
        f"file: {F0}}}")}


def _manifest_dup_id(root):
    return {"line": insert_manifest_line(
        root, "monitors:", "  - {id: v05_a-20_b+00, V_m_s: 30.0, alpha_deg: 0.0, beta_deg: 0.0, "
        f"file: {F0}}}")}


def _manifest_python_tag(root):
    marker = root.parent / "PWNED"
    return {"line": edit_manifest(root, "name: reference",
                                  f"name: !!python/object/apply:os.system ['touch {marker}']")}


def _manifest_latin1(root):
    p = root / "manifest.yaml"
    text = p.read_text().replace("hull, 2000-node", "hull, 2000-node µ", 1)
    data = text.encode("latin-1")
    put(p, data)
    return {"line": data[: data.index(b"\xb5")].count(b"\n") + 1}


def _too_short(root):
    p = root / F0
    ls = lines_of(p)
    put(p, "".join(ls[: first_data(ls) + 10]))
    return {"where": r"10 report rows \(steps 0 to 9\)"}


def _growing(root):
    p = root / F0
    ls = lines_of(p)
    k = first_data(ls)
    cols = fluent_columns(ls)
    out = ls[:k]
    for ln in ls[k:]:
        cells = ln.split()
        t = float(cells[cols.index("flow-time")])
        cells[cols.index("cx")] = repr(float(0.05 + 0.01 * np.exp(t / 0.5)
                                             * np.cos(2 * np.pi * t / 0.5)))
        out.append(" ".join(cells) + "\n")
    put(p, "".join(out))



# -- issue 16: result types, shared files, non-finite numbers, flow time, encodings ----------

def _mech_header(rel, new, absolute=False):
    """Rename the result column of a Mechanical export (``absolute``: and make the values
    non-negative, as a Total Deformation's are)."""
    def f(root):
        p = root / rel
        ls = lines_of(p)
        ls[0] = ls[0].replace("Directional Deformation (m)", new)
        if absolute:
            for k in range(1, len(ls)):
                ls[k] = ls[k].replace("\t-", "\t")
        put(p, "".join(ls).encode("utf-8"))
        return {"column": new}
    return f


def _swap_files(root):
    return {"line": edit_manifest(root, "files: {x: mechanical/mode_01_x.txt, y: mechanical/"
                                  "mode_01_y.txt", "files: {x: mechanical/mode_01_y.txt, y: "
                                  "mechanical/mode_01_x.txt")}


def _first(root, needle):
    """The message must name the other entry's line too."""
    return {} if needle is None else {"where": rf"\(line {manifest_line(root, needle)}[,;)]"}


def _same_file(key_text, old, new, column, first=None):
    """Point one manifest entry at another entry's file (a copy-paste slip)."""
    return lambda root: {**_first(root, first), "column": column,
                         "line": edit_manifest(root, f"{key_text}: {old}", f"{key_text}: {new}")}


def _copy_content(src, dst, line_needle, column, first=None):
    """Give ``dst`` the bytes of ``src`` (two names, one SHA-256)."""
    def f(root):
        put(root / dst, (root / src).read_bytes())
        return {"line": manifest_line(root, line_needle), "column": column,
                **_first(root, first)}
    return f


def _copy_mode(src, dst, line_needle, column, first):
    """Give every export of one mode the bytes of another's, direction by direction."""
    def f(root):
        for d in "xyz":
            put(root / dst.format(d=d), (root / src.format(d=d)).read_bytes())
        return {"line": manifest_line(root, line_needle), "column": column,
                **_first(root, first)}
    return f


def _mode_shares_file(root):
    return {"line": edit_manifest(root, "y: mechanical/mode_04_y.txt", "y: mechanical/"
                                  "mode_01_y.txt"),
            **_first(root, "y: mechanical/mode_01_y.txt")}


def _participation_is_mode(root):
    k = edit_manifest(root, "participation_file: mechanical/participation.txt",
                      "participation_file: mechanical/mode_02_z.txt")
    return {"line": manifest_line(root, "z: mechanical/mode_02_z.txt"),
            "where": rf"structure.participation_file = 'mechanical/mode_02_z.txt' \(line {k}\)"}


def _edit_first(old, new, column, first):
    return lambda root: {**_first(root, first), "column": column,
                         "line": edit_manifest(root, old, new)}


def _set_cell_all(rel, col, fn):
    """Apply ``fn(row_index, cells, columns)`` to every data row of a Fluent file."""
    def f(root):
        p = root / rel
        ls = lines_of(p)
        k = first_data(ls)
        cols = fluent_columns(ls)
        out = ls[:k]
        for i, ln in enumerate(ls[k:]):
            cells = ln.split()
            fn(i, cells, cols)
            out.append(" ".join(cells) + "\n")
        put(p, "".join(out))
        return {"line": k + 1, "k": k}
    return f


def _time_backwards(root):
    p = root / F0
    ls = lines_of(p)
    k = first_data(ls)
    cols = fluent_columns(ls)
    t38 = ls[k + 38].split()[cols.index("flow-time")]
    return {"line": fluent_cell(p, 40, "flow-time", t38)}


def _counter_reset(root):
    def fn(i, cells, cols):
        if i >= 60:
            cells[0] = str(i - 60)
    return {"line": _set_cell_all(F0, "Time Step", fn)(root)["k"] + 60 + 1}


def _insert_rows(root, after, rows_from, rows_to, dt_shift):
    p = root / F0
    ls = lines_of(p)
    k = first_data(ls)
    cols = fluent_columns(ls)
    extra = []
    for j in range(rows_from, rows_to + 1):
        cells = ls[k + j].split()
        cells[cols.index("flow-time")] = repr(float(cells[cols.index("flow-time")]) + dt_shift)
        extra.append(" ".join(cells) + "\n")
    put(p, "".join(ls[: k + after + 1] + extra + ls[k + after + 1:]))
    return {"line": k + after + 2}


def _half_time(root):
    def fn(i, cells, cols):
        j = cols.index("flow-time")
        cells[j] = repr(float(cells[j]) * 0.5)
    return {"line": _set_cell_all(F0, "flow-time", fn)(root)["line"] + 1}


def _monitor_shifted(root):
    p = root / M0
    ls = lines_of(p)
    k = first_data(ls)
    cols = fluent_columns(ls)
    j = cols.index("flow-time")
    out = ls[:k]
    for ln in ls[k:]:
        cells = ln.split()
        cells[j] = repr(float(cells[j]) + 0.5)
        out.append(" ".join(cells) + "\n")
    put(p, "".join(out))
    return {"line": k + 1}


def _legacy_monitor(root):
    """The monitor file in the older two-line format (time only), rows 0.01 s apart."""
    p = root / M0
    ls = lines_of(p)
    k = first_data(ls)
    cols = fluent_columns(ls)
    names = [c for c in cols if c not in ("Time Step", "flow-time")]
    body = ["\t".join([f"{0.01 * i:.5e}"] + [f"{float(ln.split()[cols.index(c)]):.5e}"
                                              for c in names]) + "\n"
            for i, ln in enumerate(ls[k:])]
    put(p, '"deformation convergence"\n"Flow Time" ' + " ".join(f'"{c}"' for c in names)
        + "\n" + "".join(body))
    return {"line": 4}


def _data_byte(rel, row, raw):
    """Append raw bytes to data row ``row`` (0-based) of a file (a code-page character)."""
    def f(root):
        p = root / rel
        ls = p.read_bytes().split(b"\n")
        k = (first_data(lines_of(p)) if rel.endswith(".out") else 1) + row
        ls[k] = ls[k].rstrip(b"\r") + raw + (b"\r" if ls[k].endswith(b"\r") else b"")
        put(p, b"\n".join(ls))
        return {"line": k + 1}
    return f


def _config(old, new):
    """config.yaml of the repository with one edit, in the variant's folder."""
    def f(root):
        text = (REPO / "config.yaml").read_text()
        assert old in text
        k = next(i for i, ln in enumerate(text.splitlines(), 1) if old in ln)
        put(root / "config.yaml", text.replace(old, new, 1))
        return {"line": k}
    return f


def _manifest_huge_integer(root):
    return {"line": edit_manifest(root, "  mass_kg: 2682.0", "  mass_kg: 1" + "0" * 400)}


def _edit(old, new, column=None):
    return lambda root: {"line": edit_manifest(root, old, new),
                         **({"column": column} if column else {})}


MODE = "mechanical/mode_01_x.txt"
DEF = "Directional Deformation (m)"
PART = "mechanical/participation.txt"


def _participation_rows(root, fn):
    """Apply ``fn(gamma (6,)) -> gamma`` to every row of the participation file."""
    p = root / PART
    ls = lines_of(p)
    out = [ls[0]]
    for ln in ls[1:]:
        c = ln.rstrip("\r\n").split("\t")
        g = fn(np.array([float(x) for x in c[2:]]))
        out.append("\t".join(c[:2] + [repr(float(x)) for x in g]) + "\r\n")
    put(p, "".join(out))


def _participation_about_nose(root):
    """MAPDL's factors of a model whose origin is the nose tip (23.75, 0, 0), the manifest's
    to_body left at the body origin: Gamma_r - o x Gamma_t."""
    o = np.array([23.75, 0.0, 0.0])
    _participation_rows(root, lambda g: np.concatenate([g[:3], g[3:] - np.cross(o, g[:3])]))


def _participation_scaled(root):
    _participation_rows(root, lambda g: g * np.sqrt(1000.0))


def _inertia_declared_fe(root):
    edit_manifest(root, "  mass_properties_source: independent",
                  "  mass_properties_source: mass_model")
    return {"line": manifest_line(root, "  inertia_kg_m2:")}
CASES = [
    # Fluent report files
    Case("fluent-truncated-mid-row", "last row cut in half, no line break", _truncate_mid_row(
        F0, 1, False), F0, "no line break.*truncated"),
    Case("fluent-truncated-mid-row-newline", "file cut mid-row after row 60", _truncate_mid_row(
        F0, 61, True), F0, r"fields, expected 8.*truncated"),
    Case("fluent-column-renamed", "column cm renamed cmx", lambda r: put(
        r / F0, (r / F0).read_text().replace('"cm"', '"cmx"')), F0, "no column 'cm'", 3, "cm"),
    Case("fluent-column-dropped", "column cm removed (header and rows)",
         lambda r: drop_column(r / F0, "cm", " "), F0, "no column 'cm'", 3, "cm"),
    Case("fluent-semicolons", "rows separated by ';'", _fluent_semicolons, F0,
         "1 fields, expected 8"),
    Case("fluent-text-in-number", "'abc' in column cm", _fluent_cell(F0, 10, "cm", "abc"),
         F0, "non-numeric value 'abc'", column="cm"),
    Case("fluent-nan", "NaN in column cx", _fluent_cell(F0, 20, "cx", "nan"), F0,
         "not finite", column="cx"),
    Case("fluent-inf", "-inf in column cz", _fluent_cell(F0, 30, "cz", "-inf"), F0,
         "not finite", column="cz"),
    Case("fluent-shuffled-steps", "time-step rows shuffled", _fluent_shuffled, F0,
         "out of order"),
    Case("fluent-step-overflow", "last step number 1e20 (would overflow an int64)", _fluent_cell(
        F0, 120, "Time Step", "1e20"), F0, "step 1e\\+20 is not a whole step number",
         column="Time Step"),
    Case("fluent-extra-field", "a row with 9 fields", _fluent_extra_field, F0,
         "9 fields, expected 8"),
    Case("fluent-no-header", "the three header lines removed", lambda r: put(
        r / F0, "".join(lines_of(r / F0)[3:])), F0, "no column header", 1),
    Case("fluent-empty", "empty file", lambda r: put(r / F0, b""), F0, "empty file", 1),
    Case("fluent-binary", "binary bytes", _binary(F0), F0, "binary content"),
    Case("fluent-utf16", "saved as UTF-16", _utf16(F0), F0, "UTF-16", 1),
    Case("monitor-column-renamed", "monitor column disp-tail renamed", lambda r: put(
        r / M0, (r / M0).read_text().replace('"disp-tail"', '"disp-tial"')), M0,
         "no column 'disp-tail'.*manifest's monitors", 3, "disp-tail"),
    Case("manifest-coefficient-column", "manifest maps cn to a column the file lacks",
         lambda r: {"x": edit_manifest(r, "cn: {column: cn", "cn: {column: CN")}, F0,
         "no column 'CN'", 3, "CN"),
    # Mechanical exports
    Case("mech-truncated-mid-row", "last row cut in half, no line break",
         _truncate_mid_row(MODE, 1, False), MODE, "no line break.*truncated"),
    Case("mech-column-renamed", "'Y Location' renamed 'Y Coordinate'", lambda r: put(
        r / MODE, (r / MODE).read_bytes().replace(b"Y Location", b"Y Coordinate", 1)), MODE,
         "no Y Location column", 1, "Y Location"),
    Case("mech-column-dropped", "'Z Location (m)' removed", lambda r: drop_column(
        r / "mechanical/mode_02_y.txt", "Z Location (m)", "\t"), "mechanical/mode_02_y.txt",
         "no Z Location column", 1, "Z Location"),
    Case("mech-spaces", "tabs replaced by spaces", _mech_spaces, "mechanical/mode_01_z.txt",
         "neither tab- nor comma-separated", 1),
    Case("mech-semicolon-rows", "rows separated by ';'", _mech_semicolon_rows,
         "mechanical/mode_01_y.txt", "1 fields, expected 5", 2),
    Case("mech-text-in-number", "'abc' in the deformation column", _mech_cell(
        MODE, 500, DEF, "abc"), MODE, "non-numeric value 'abc'", column=DEF),
    Case("mech-nan", "NaN in X Location", _mech_cell(MODE, 100, "X Location (m)", "nan"), MODE,
         "not finite", column="X Location (m)"),
    Case("mech-inf", "inf in the deformation", _mech_cell(MODE, 200, DEF, "inf"), MODE,
         "not finite", column=DEF),
    Case("mech-duplicate-node", "a node number twice", _mech_duplicate_node,
         "mechanical/mode_01_y.txt", "appears twice", column="Node Number"),
    Case("mech-missing-node-id", "empty node-number cell", _mech_cell(
        MODE, 200, "Node Number", ""), MODE, "non-numeric value ''", column="Node Number"),
    Case("mech-node-not-integer", "node number 13362.5", _mech_cell(
        MODE, 0, "Node Number", "13362.5"), MODE,
         "node number 13362.5 is not a non-negative integer", 2, "Node Number"),
    Case("mech-node-overflow", "node number 1e20 (would overflow an int64)", _mech_cell(
        MODE, 3, "Node Number", "100000000000000000000"), MODE,
         "node number 1e\\+20 is not a non-negative integer", column="Node Number"),
    Case("mech-node-set-missing", "a node missing from one export", _mech_drop_row,
         "mechanical/mode_02_z.txt", "node set differs from mode_01_x.txt",
         column="Node Number"),
    Case("mech-node-set-renumbered", "a node renumbered in one export", _mech_renumber,
         "mechanical/mode_03_y.txt", "node set differs.*990001", column="Node Number"),
    Case("mech-node-moved", "a node's location differs between exports", _mech_moved,
         "mechanical/mode_04_x.txt", "one mesh", column="Node Number"),
    Case("mech-wrong-unit", "deformation in (yd)", lambda r: put(r / MODE, (r / MODE).read_bytes(
    ).replace(b"Deformation (m)", b"Deformation (yd)", 1)), MODE, "unknown or missing length "
         "unit 'yd'", 1, "Directional Deformation (yd)"),
    Case("mech-empty", "empty export", lambda r: put(r / MODE, b""), MODE, "empty file", 1),
    Case("mech-utf16", "saved as UTF-16", _utf16("mechanical/mode_05_z.txt"),
         "mechanical/mode_05_z.txt", "UTF-16", 1),
    Case("freq-text-in-number", "frequency 'O.73204'", lambda r: {"line": mech_cell(
        r / "mechanical/frequencies.txt", 0, "Frequency [Hz]", "O.73204")},
         "mechanical/frequencies.txt", "non-numeric value 'O.73204'", column="Frequency [Hz]"),
    Case("freq-wrong-unit", "frequency in [rad/s]", lambda r: put(
        r / "mechanical/frequencies.txt", (r / "mechanical/frequencies.txt").read_bytes()
        .replace(b"[Hz]", b"[rad/s]")), "mechanical/frequencies.txt", "unknown frequency unit",
         1, "Frequency [rad/s]"),
    Case("freq-duplicate-mode", "mode 1 listed twice", _freq_duplicate,
         "mechanical/frequencies.txt", "mode 1 is listed twice", column="Mode"),
    Case("freq-missing-mode", "a manifest mode absent from the table", _freq_missing_mode,
         "manifest.yaml", "mode 26 is not in frequencies.txt"),
    Case("participation-column-dropped", "ROTZ removed", lambda r: drop_column(
        r / "mechanical/participation.txt", "ROTZ", "\t"), "mechanical/participation.txt",
         r"missing columns \['ROTZ'\]", 1, "ROTZ"),
    # the manifest
    Case("manifest-missing-file", "a referenced file deleted", _manifest_missing_file,
         "manifest.yaml", "file not found"),
    Case("manifest-wrong-unit", "structure.units.length: inch", lambda r: {"line": edit_manifest(
        r, "units: {length: m,", "units: {length: inch,")}, "manifest.yaml",
         "'inch' is not one of", column="structure.units.length"),
    Case("manifest-duplicate-condition", "a condition (V, alpha, beta) listed twice",
         _manifest_dup_condition, "manifest.yaml", r"\(5.0, -20.0, 0.0\) is listed twice",
         column="aero.conditions"),
    Case("manifest-duplicate-id", "a condition id listed twice", _manifest_dup_id,
         "manifest.yaml", "id 'v05_a-20_b\\+00' is listed twice", column="aero.conditions"),
    Case("manifest-unknown-key", "vehicle.mass_kgg", lambda r: {"line": insert_manifest_line(
        r, "  mass_kg: 2682.0", "  mass_kgg: 2682.0")}, "manifest.yaml", "unknown key",
         column="vehicle.mass_kgg"),
    Case("manifest-duplicate-key", "vehicle.mass_kg given twice (YAML would keep the last)",
         lambda r: {"line": insert_manifest_line(r, "  cg_m:", "  mass_kg: 1.0")},
         "manifest.yaml", "key 'mass_kg' appears twice", column="vehicle.mass_kg"),
    Case("manifest-negative-mass", "vehicle.mass_kg: -2682", lambda r: {"line": edit_manifest(
        r, "  mass_kg: 2682.0", "  mass_kg: -2682.0")}, "manifest.yaml", "less than or equal",
         column="vehicle.mass_kg"),
    Case("manifest-negative-point-mass", "gondola mass_kg: -848.406", lambda r: {
        "line": edit_manifest(r, "mass_kg: 848.406", "mass_kg: -848.406")}, "manifest.yaml",
         "less than or equal", column="structure.mass_model.concentrated_masses[0].mass_kg"),
    Case("manifest-wrong-type", "V_m_s: fast", lambda r: {"line": edit_manifest(
        r, "V_m_s: 5.0", "V_m_s: fast")}, "manifest.yaml", "'fast' is not of type 'number'",
         column="aero.conditions[0].V_m_s"),
    Case("manifest-path-dotdot", "file: ../reference/...", lambda r: {"line": edit_manifest(
        r, f"file: {F0}", f"file: ../reference/{F0}")}, "manifest.yaml", "stay inside",
         column="aero.conditions[0].file"),
    Case("manifest-path-absolute", "file: /etc/hostname", lambda r: {"line": edit_manifest(
        r, f"file: {F0}", "file: /etc/hostname")}, "manifest.yaml", "stay inside",
         column="aero.conditions[0].file"),
    Case("manifest-symlink-escape", "a data file is a symlink to outside the folder",
         _manifest_symlink, "manifest.yaml", "resolves outside the dataset folder",
         column="aero.conditions[0].file"),
    Case("manifest-python-tag", "!!python/object/apply:os.system (must not run)",
         _manifest_python_tag, "manifest.yaml",
         "could not determine a constructor.*python.*safe loader"),
    Case("manifest-tab-indent", "a tab used for indentation", lambda r: {"line": edit_manifest(
        r, "  mass_kg: 2682.0", "\tmass_kg: 2682.0")}, "manifest.yaml",
         "invalid YAML.*tab character"),
    Case("manifest-utf16", "saved as UTF-16", _utf16("manifest.yaml"), "manifest.yaml",
         "UTF-16", 1),
    Case("manifest-latin1", "a µ saved as Latin-1", _manifest_latin1, "manifest.yaml",
         "not UTF-8"),
    Case("manifest-empty", "empty manifest", lambda r: put(r / "manifest.yaml", b""),
         "manifest.yaml", "must be a YAML mapping", 1),
    # issue 16 §1: the result type of a Mechanical export
    Case("mech-total-deformation", "a Total Deformation export (the magnitude) for files.x",
         _mech_header(MODE, "Total Deformation (m)", absolute=True), MODE,
         r"is a Total Deformation.*expected a Directional Deformation along X \(the manifest's "
         r"structure.modes\[0\].files.x\)", 1),
    Case("mech-velocity", "a Directional Velocity export", _mech_header(
        "mechanical/mode_01_y.txt", "Directional Velocity (m/s)"), "mechanical/mode_01_y.txt",
         "is a velocity result, not a displacement", 1),
    Case("mech-acceleration", "a Directional Acceleration export", _mech_header(
        "mechanical/mode_02_z.txt", "Directional Acceleration (m/s²)"),
         "mechanical/mode_02_z.txt", "is an acceleration result", 1),
    Case("mech-stress", "an Equivalent Stress export", _mech_header(
        MODE, "Equivalent (von-Mises) Stress (Pa)"), MODE, "is a stress result", 1),
    Case("mech-strain", "an Equivalent Elastic Strain export", _mech_header(
        MODE, "Equivalent Elastic Strain (m/m)"), MODE, "is a strain result", 1),
    Case("mech-wrong-axis", "header names the X axis, manifest gives the file as files.y",
         _mech_header("mechanical/mode_01_y.txt", "Directional Deformation X Axis (m)"),
         "mechanical/mode_01_y.txt", "is the X component, but the manifest gives this file as "
         r"the Y component \(structure.modes\[0\].files.y\)", 1),
    Case("mech-local-coordinate-system", "header names a cylindrical coordinate system",
         _mech_header(MODE, "Directional Deformation (Cylindrical Coordinate System) (m)"),
         MODE, "names the coordinate system 'cylindrical'.*global coordinate system", 1),
    Case("manifest-mode-files-swapped", "files.x and files.y of mode 1 swapped", _swap_files,
         "manifest.yaml", "named as the Y component but given as X",
         column="structure.modes[0].files.x"),
    Case("mech-decimal-comma", "a decimal comma in the deformation column", _mech_cell(
        MODE, 700, DEF, "1,2345e-002"), MODE, "non-numeric value '1,2345e-002'.*decimal comma",
         column=DEF),
    # issue 16 §2: two entries, one file
    Case("manifest-same-report-file", "two conditions point to one report file", _same_file(
        "file", "fluent/v05_a-20_b+10.out", F0, "aero.conditions[1].file", f"file: {F0}"),
         "manifest.yaml", r"is the same file as aero.conditions\[0\].file = "
         r"'fluent/v05_a-20_b\+00.out' \(line \d+\): two flight conditions \('v05_a-20_b\+00' "
         r"and 'v05_a-20_b\+10'\) would get one history"),
    Case("manifest-copied-report-file", "one condition's report file is a copy of another's "
         "(same SHA-256)", _copy_content(F0, "fluent/v05_a-20_b+10.out",
                                          "file: fluent/v05_a-20_b+10.out",
                                          "aero.conditions[1].file", f"file: {F0}"),
         "manifest.yaml",
         r"has the same content as aero.conditions\[0\].file .*SHA-256 [0-9a-f]{12}"),
    Case("manifest-same-monitor-file", "two conditions point to one monitor file", _same_file(
        "monitor_file", "monitors/v05_a-20_b+10.out", M0, "aero.conditions[1].monitor_file",
        f"monitor_file: {M0}"),
         "manifest.yaml", r"same file as aero.conditions\[0\].monitor_file.*two flight "
         "conditions"),
    Case("manifest-monitor-is-other-report", "a condition's monitor file is another "
         "condition's report file", _same_file("monitor_file", "monitors/v05_a-20_b+10.out", F0,
                                               "aero.conditions[1].monitor_file",
                                               f"file: {F0}"),
         "manifest.yaml", r"same file as aero.conditions\[0\].file.*two flight conditions"),
    Case("manifest-mode-shared-file", "mode 4's files.y is mode 1's export", _mode_shares_file,
         "manifest.yaml", r"structure.modes\[3\].files.y = 'mechanical/mode_01_y.txt' is the "
         r"same file as structure.modes\[0\].files.y = 'mechanical/mode_01_y.txt' \(line \d+, "
         r"SHA-256 [0-9a-f]{12}\.\.\.\): two mode-shape components would be one export",
         column="structure.modes[3].files.y"),
    Case("manifest-mode-copied-file", "every export of mode 4 is a copy of mode 1's (one "
         "mode's files given for another; a single shared export is accepted, issue 26)",
         _copy_mode("mechanical/mode_01_{d}.txt", "mechanical/mode_04_{d}.txt",
                    "files: {x: mechanical/mode_04_x.txt", "structure.modes[3].files",
                    "files: {x: mechanical/mode_01_x.txt"),
         "manifest.yaml", r"every export of mode 4 \(x, y, z\) has the content of mode 1's "
                          r"\(line \d+, structure.modes\[0\].files\)"),
    Case("manifest-mode-file-is-report", "a mode-shape entry names a Fluent report file",
         _same_file("files", "{x: mechanical/mode_01_x.txt", f"{{x: {F0}",
                    "structure.modes[0].files.x", f"file: {F0}"), "manifest.yaml",
         "read as a condition's report file and as a mode-shape export"),
    Case("manifest-participation-is-mode-export", "participation_file names a mode export "
         "(the later entry is named, with the earlier one's line)", _participation_is_mode,
         "manifest.yaml", "read as the participation-factor table and as a mode-shape export",
         column="structure.modes[1].files.z"),
    Case("manifest-file-is-manifest", "a report file entry names the manifest", _same_file(
        "file", F0, "manifest.yaml", "aero.conditions[0].file"), "manifest.yaml",
         "is the manifest itself"),
    Case("manifest-two-coefficients-one-column", "cy mapped to column cx", _edit_first(
        "cy: {column: cy", "cy: {column: cx", "aero.coefficients.cy.column", "cx: {column: cx"),
         "manifest.yaml", r"aero.coefficients.cy.column = 'cx' is also "
         r"aero.coefficients.cx.column"),
    Case("manifest-coefficient-is-time", "cn mapped to the flow-time column", _edit(
        "cn: {column: cn", "cn: {column: flow-time", "aero.coefficients.cn.column"),
         "manifest.yaml", "is the step or time column of v05_a-20_b\\+00.out"),
    Case("manifest-two-monitors-one-column", "two monitors read column disp-nose", _edit_first(
        "  column: disp-tail", "  column: disp-nose", "monitors[1].column",
        "  column: disp-nose"), "manifest.yaml",
         r"monitors\[1\].column = 'disp-nose' is also monitors\[0\].column"),
    Case("manifest-monitor-name-twice", "two monitors named nose", _edit_first(
        "- name: tail", "- name: nose", "monitors[1].name", "- name: nose"), "manifest.yaml",
         "would share one history"),
    # issue 16 §3: non-finite numbers in the manifest and the configuration
    Case("manifest-nan-scale", "cx scale: .nan (every cx would be NaN)", _edit(
        "cx: {column: cx, scale: 1.0}", "cx: {column: cx, scale: .nan}",
        "aero.coefficients.cx.scale"), "manifest.yaml", r"\.nan is not a finite number \(NaN\)"),
    Case("manifest-nan-alpha", "alpha_deg: .NaN", _edit(
        "alpha_deg: -20.0", "alpha_deg: .NaN", "aero.conditions[0].alpha_deg"), "manifest.yaml",
         r"\.NaN is not a finite number"),
    Case("manifest-inf-mass", "vehicle.mass_kg: .inf", _edit(
        "  mass_kg: 2682.0", "  mass_kg: .inf", "vehicle.mass_kg"), "manifest.yaml",
         r"\.inf is not a finite number \(infinite\)"),
    Case("manifest-nan-point-mass", "gondola mass_kg: .nan", _edit(
        "mass_kg: 848.406", "mass_kg: .nan",
        "structure.mass_model.concentrated_masses[0].mass_kg"), "manifest.yaml",
         "not a finite number"),
    Case("manifest-overflow-number", "volume_m3: 1.0e+400 (YAML reads inf)", _edit(
        "  volume_m3: 5219.0", "  volume_m3: 1.0e+400", "vehicle.volume_m3"), "manifest.yaml",
         r"1\.0e\+400 is not a finite number \(infinite\)"),
    Case("manifest-minus-inf-in-vector", "cg_m: [0.0, 0.0, -.inf]", _edit(
        "cg_m: [0.0, 0.0, 1.898]", "cg_m: [0.0, 0.0, -.inf]", "vehicle.cg_m[2]"),
         "manifest.yaml", r"-\.inf is not a finite number"),
    Case("manifest-nan-free-form", "generator.seed: .nan (free-form section)", _edit(
        "  seed: 20260313", "  seed: .nan", "generator.seed"), "manifest.yaml",
         "not a finite number"),
    Case("manifest-huge-integer", "mass_kg: 1 followed by 400 zeros (float() overflows)",
         _manifest_huge_integer, "manifest.yaml", "too large for a floating-point number",
         column="vehicle.mass_kg"),
    Case("manifest-quoted-nan", 'V_m_s: "nan" (a string)', _edit(
        "V_m_s: 5.0", 'V_m_s: "nan"', "aero.conditions[0].V_m_s"), "manifest.yaml",
         "'nan' is not of type 'number'"),
    Case("config-nan", "fit.steady.tolerance: .nan in config.yaml", _config(
        "tolerance: 0.01", "tolerance: .nan"), "config.yaml", r"\.nan is not a finite number",
         column="fit.steady.tolerance", stage="config"),
    Case("config-overflow", "recordings.exaggeration: 1.0e+400 in config.yaml", _config(
        "exaggeration: 20.0", "exaggeration: 1.0e+400"), "config.yaml",
         r"1\.0e\+400 is not a finite number \(infinite\)", column="recordings.exaggeration",
         stage="config"),
    Case("config-minus-inf-case", "a case's initial_speed_m_s: -.inf", _config(
        "initial_speed_m_s: 5.0", "initial_speed_m_s: -.inf"), "config.yaml",
         "not a finite number", column="cases.open_loop_low.initial_speed_m_s", stage="config"),
    Case("config-quoted-nan-in-sweep", 'a sweep grid value "nan" (untyped: float() reads NaN)',
         _config("wind.amplitude_m_s: [0.5, 1.0, 2.0]", 'wind.amplitude_m_s: [0.5, "nan", 2.0]'),
         "config.yaml", "'nan' is not a finite number \\(a string that reads as NaN or "
         "infinity\\)", column="sweeps.robustness.parameters.wind.amplitude_m_s[1]",
         stage="config"),
    # issue 16 §4: the flow time
    Case("fluent-time-backwards", "flow-time goes back at one row while the step increases",
         _time_backwards, F0, r"flow-time 0.76 at step 40 is not after 0.78 at step 39",
         column="flow-time"),
    Case("fluent-step-counter-reset", "the step counter restarts at 0 mid-file, the time runs "
         "on", _counter_reset, F0, r"resumes step 0 at flow-time 1.2.*not a restart",
         column="flow-time"),
    Case("fluent-duplicate-step-other-time", "step 70 written twice, the second 0.3 s later",
         lambda r: _insert_rows(r, 70, 70, 70, 0.3), F0, r"resumes step 70 at flow-time 1.7, "
         r"but line \d+ has step 70 at 1.4", column="flow-time"),
    Case("fluent-restart-from-another-run", "a 'restart' block whose times are 1 s off",
         lambda r: _insert_rows(r, 90, 85, 90, 1.0), F0, "resumes step 85.*not a restart",
         column="flow-time"),
    Case("fluent-time-step-mismatch", "rows 0.01 s apart, aero.time_step_s 0.02", _half_time,
         F0, r"advances by 0.01 s from step 0 .*0.02 s at aero.time_step_s = 0.02 s "
         r"\(manifest.yaml line \d+\)", column="flow-time"),
    Case("monitor-from-another-run", "the monitor file's times are 0.5 s later than the "
         "report file's at the same steps", _monitor_shifted, M0,
         r"step 0 is at flow-time 0.5 here but at 0 in v05_a-20_b\+00.out \(line 4\)",
         column="flow-time"),
    Case("monitor-legacy-off-grid", "an older-format monitor file 0.01 s apart", _legacy_monitor,
         M0, "0.500 time steps after the first row", column="Flow Time"),
    Case("fluent-value-overflow", "1e400 in column cx (overflows to inf)", _fluent_cell(
        F0, 50, "cx", "1e400"), F0, "'1e400' is not finite", column="cx"),
    # issue 16 §5: encodings (a code page in the header is accepted; in the data it is not)
    Case("fluent-latin1-data-line", "a Windows-1252 '°' in a data line", _data_byte(
        F0, 12, b"\xb0"), F0, r"not UTF-8 text \(byte \d+: b'\\xb0'\) in a data line"),
    Case("fluent-unicode-digit", "an Arabic-Indic digit in column cl", _fluent_cell(
        F0, 14, "cl", "\u0663"), F0, "non-numeric value", column="cl"),
    Case("mech-latin1-data-line", "a Latin-1 'µ' in a data line", _data_byte(
        MODE, 40, b"\xb5"), MODE, "in a data line"),
    # the fit stage (ingest accepts these)
    Case("fit-history-too-short", "10 report rows only", _too_short, F0, "too short to average",
         stage="fit"),
    Case("fit-non-converged", "a growing oscillation in cx (non_converged: stop)", _growing, F0,
         "not converged.*v05_a-20_b\\+00.*cx", column="cx", stage="fit"),
    # fit-modal: the modal data against the nodal mass model (issue 16 §2)
    Case("fit-modal-participation-origin", "rotational participation factors about the nose "
         "tip, the manifest's model origin at the body origin", _participation_about_nose,
         PART, r"about the point \(23\.75, .*\) m of the body frame.*mode 2 ROTY is "
         r"-?\d.*after ingest, -?\d.* recomputed", column="ROTY", stage="fit-modal"),
    Case("fit-modal-participation-units", "participation factors in t^0.5 (a unit slip)",
         _participation_scaled, PART, r"mode 8 X: participation factor 988\.\d+ after ingest, "
         r"31\.\d+ recomputed.* of the rigid-body norm", stage="fit-modal", column="X"),
    Case("fit-modal-inertia", "Table 1's inertia declared as the FE structure's "
         "(mass_properties_source removed)", _inertia_declared_fe, "manifest.yaml",
         r"Izz: manifest 211000, nodal model 391\d+", column="vehicle.inertia_kg_m2",
         stage="fit-modal"),
]
BY_ID = {c.id: c for c in CASES}
assert len(BY_ID) == len(CASES) >= 30


KEEP_CONDITIONS = 4


def trimmed(case: Case) -> bool:
    """Cases whose broken file is read after every Fluent file (the modal exports) run on
    the reference with its manifest cut to the first KEEP_CONDITIONS conditions: the
    same files, 1 s less of parsing per case. (The fit cases keep every condition: the
    convergence test scales each coefficient by its range over the conditions.)"""
    return (case.file.startswith("mechanical/") or case.id == "freq-missing-mode"
            or case.id.startswith(("manifest-mode-", "mech-")))


def _trim_manifest(p: Path, keep: int) -> None:
    """Keep the first ``keep`` entries of aero.conditions (a text edit: the rest of the
    manifest keeps its layout)."""
    ls = lines_of(p)
    a = next(i for i, ln in enumerate(ls) if ln.startswith("  conditions:"))
    b = next(i for i, ln in enumerate(ls) if ln.startswith("monitors:"))
    starts = [i for i in range(a + 1, b) if ls[i].startswith("  - {")]
    put(p, "".join(ls[: starts[keep]] + ls[b:]))


def _private_copy(dst: Path, keep: int | None) -> Path:
    shutil.copytree(REF, dst)
    if keep is not None:
        _trim_manifest(dst / "manifest.yaml", keep)
    for p in dst.rglob("*"):
        if p.is_file():
            p.chmod(0o444)  # a write that forgot to unlink fails loudly instead of leaking
    return dst


@pytest.fixture(scope="module")
def bases(tmp_path_factory) -> dict[bool, Path]:
    """Private copies of the reference dataset (full, and trimmed); cases hard-link to them."""
    d = tmp_path_factory.mktemp("corpus")
    return {False: _private_copy(d / "full" / "reference", None),
            True: _private_copy(d / "trimmed" / "reference", KEEP_CONDITIONS)}


@pytest.fixture(scope="module")
def base(bases) -> Path:
    return bases[False]


def make_variant(case: Case, base: Path, work: Path) -> tuple[Path, dict]:
    root = work / "reference"
    shutil.copytree(base, root, copy_function=os.link)
    exp = case.mutate(root) or {}
    return root, exp


def run_stage(case: Case, root: Path, work: Path) -> tuple[InputError, list[Path]]:
    """Run the stage that must fail; return the error and the output folders."""
    from pipeline.fit.stage import run_aero
    from pipeline.ingest.stage import run as run_ingest

    ingest_out = work / "processed" / "ingest"
    if case.stage == "config":
        from pipeline.config import load_config

        with pytest.raises(PipelineError) as e:
            load_config(root / "config.yaml")
        return e.value, [ingest_out]
    if case.stage == "ingest":
        with pytest.raises(PipelineError) as e:
            run_ingest(root, ingest_out)
        return e.value, [ingest_out]
    fit_out = work / "processed" / "fit"
    if case.stage == "fit-modal":
        from pipeline.fit.stage import run_modal
        from pipeline.options import ModalBasisOptions

        run_ingest(root, ingest_out, ("vehicle", "structure"))
        with pytest.raises(PipelineError) as e:
            run_modal(ingest_out, fit_out, ModalBasisOptions())
        return e.value, [fit_out]
    run_ingest(root, ingest_out)
    with pytest.raises(PipelineError) as e:
        run_aero(ingest_out, fit_out, SteadyOptions(non_converged="stop"), AeroOptions(),
                 dataset_dir=root)
    return e.value, [fit_out]


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_is_named_and_leaves_nothing(case, bases, tmp_path):
    root, exp = make_variant(case, bases[trimmed(case)], tmp_path)
    err, outs = run_stage(case, root, tmp_path)
    msg = str(err)
    assert isinstance(err, InputError), msg
    # the file
    assert err.path is not None and Path(err.path) == root / case.file, msg
    assert case.file.split("/")[-1] in msg
    # the place
    line = exp.get("line", case.line)
    column = exp.get("column", case.column)
    assert line is not None or column is not None or "where" in exp or "match_node" in exp, \
        "every case names a place"
    if line is not None:
        assert err.line == line, msg
        assert f"line {line}" in msg
    if column is not None:
        assert err.column == column, msg
        assert repr(column) in msg
    if "where" in exp:
        assert re.search(exp["where"], msg), msg
    if "match_node" in exp:
        assert exp["match_node"] in msg, msg
    # what is wrong
    assert re.search(case.match, msg), msg
    # nothing written, not even a temporary file
    for out in outs:
        assert not out.exists() or not any(out.rglob("*")), sorted(out.rglob("*"))
    if case.id == "manifest-python-tag":
        assert not (root.parent / "PWNED").exists()


CLI_CASES = ["fluent-text-in-number", "mech-duplicate-node", "manifest-python-tag",
             "manifest-nan-scale", "fluent-time-backwards"]


@pytest.mark.parametrize("cid", CLI_CASES)
def test_cli_exit_2_message_and_no_artifact(cid, bases, tmp_path):
    case = BY_ID[cid]
    root, exp = make_variant(case, bases[trimmed(case)], tmp_path)
    out = tmp_path / "processed" / "ingest"
    r = subprocess.run([sys.executable, "-m", "pipeline", "ingest", "--dataset-dir", str(root),
                        "--out-dir", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert str(root / case.file) in r.stderr
    assert f"line {exp['line']}" in r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists() or not any(out.rglob("*"))
    assert not (root.parent / "PWNED").exists()


# -- behaviour decisions (accepted variants) -------------------------------------------------

def test_shuffled_node_rows_parse_equal(base, tmp_path):
    """Mechanical exports are keyed by node number: shuffled rows give the same shapes."""
    from pipeline.ingest.stage import read_modes
    from pipeline.manifest import load_manifest

    root = tmp_path / "reference"
    shutil.copytree(base, root, copy_function=os.link)
    ref_shapes, ref_modes, _, _ = read_modes(load_manifest(root))
    rng = np.random.default_rng(3)
    for d in "xyz":
        p = root / f"mechanical/mode_02_{d}.txt"
        ls = lines_of(p)
        rows = ls[1:]
        put(p, "".join([ls[0], *[rows[i] for i in rng.permutation(len(rows))]]))
    shapes, modes, _, _ = read_modes(load_manifest(root))
    np.testing.assert_array_equal(shapes.to_numpy(), ref_shapes.to_numpy())
    assert modes.equals(ref_modes)


@pytest.mark.parametrize("sep", ["\t", ","])
def test_fluent_tabs_or_commas_parse_equal(base, tmp_path, sep):
    from pipeline.ingest.fluent import parse_report

    src = base / F0
    p = tmp_path / "a.out"
    ls = lines_of(src)
    k = first_data(ls)
    p.write_text("".join(ls[:k] + [sep.join(ln.split()) + "\n" for ln in ls[k:]]))
    a, b = parse_report(src), parse_report(p)
    np.testing.assert_array_equal(a.values, b.values)
    assert a.columns == b.columns


def test_code_page_headers_ingest_like_utf8(bases, tmp_path):
    """Issue 16 §5: ANSYS on Windows writes titles and headers in the code page. A
    Windows-1252 en dash and degree sign in a Fluent title and in a Mechanical header give
    the clean tables (the title is kept, with its encoding); a Latin-1 'µm' header is read
    as micrometres."""
    from pipeline.ingest.stage import ingest

    root = tmp_path / "reference"
    shutil.copytree(bases[True], root, copy_function=os.link)
    clean = ingest(root)
    title = "v05 \u2013 V 5 m/s, alpha -20\u00b0, beta 0\u00b0"
    p = root / F0
    put(p, p.read_bytes().replace(b'"v05_a-20_b+00-rfile"', f'"{title}"'.encode("cp1252")))
    p = root / MODE
    put(p, p.read_bytes().replace(b"Directional Deformation (m)",
                                  "Directional Deformation \u2013 mode 1 (m)".encode("cp1252")))
    p = root / "mechanical" / "mode_01_y.txt"
    put(p, p.read_bytes().replace(b"Deformation (m)", "Deformation (\u00b5m)".encode("latin-1")))
    got = ingest(root)
    for t in ("coefficient_histories", "monitor_histories", "modes"):
        assert getattr(got, t).equals(getattr(clean, t)), t
    c = got.conditions.set_index("condition")
    assert c.loc["v05_a-20_b+00", "title"] == title
    assert c.loc["v05_a-20_b+00", "header_encoding"] == "cp1252"
    cols = [k for k in clean.conditions if k not in ("title", "header_encoding", "sha256")]
    assert got.conditions[cols].equals(clean.conditions[cols])
    a, b = clean.mode_shapes, got.mode_shapes
    np.testing.assert_array_equal(b[["node", "mode", "x", "y", "z", "ux", "uz"]].to_numpy(),
                                  a[["node", "mode", "x", "y", "z", "ux", "uz"]].to_numpy())
    one = (a["mode"] == 1).to_numpy()
    np.testing.assert_allclose(b["uy"].to_numpy()[one], 1e-6 * a["uy"].to_numpy()[one])
    np.testing.assert_array_equal(b["uy"].to_numpy()[~one], a["uy"].to_numpy()[~one])
    assert got.units["source"]["header_encodings"] == {MODE: "cp1252",
                                                       "mechanical/mode_01_y.txt": "cp1252"}


def test_docs_list_every_case():
    """docs/errors.md holds the table of every case (scripts/error_catalogue.py --write)."""
    doc = (REPO / "docs" / "errors.md").read_text()
    missing = [c.id for c in CASES if f"| `{c.id}` |" not in doc]
    assert not missing, f"rerun scripts/error_catalogue.py --write; missing {missing}"
