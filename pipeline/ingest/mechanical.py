"""Parsers for ANSYS Mechanical text exports (modal results).

- "Export Text File" of a deformation result: one header line with units in
  parentheses, tab-separated (comma accepted), CRLF or LF::

      Node Number	X Location (m)	Y Location (m)	Z Location (m)	Directional Deformation (m)
      65881	2.8549e-002	3.4454e-002	4.9027e-002	1.2161e-005

  The direction is only in the file name; the manifest says which it is. The
  result column must be a Directional Deformation: a Total Deformation (the
  magnitude), another result type (velocity, acceleration, stress, strain,
  ...), a header that names another axis than the manifest's, or one that
  names a coordinate system other than the global one, is refused (line 1,
  the column). The header line is decoded leniently (UTF-8, else the Windows
  code page: a Latin-1 ``µm`` is read as ``µm``), the data lines strictly.
- The frequency table, ``Mode	Frequency [Hz]``, also as Mechanical's Tabular
  Data copy with a leading unnamed index column, ``1.`` mode numbers and a
  trailing tab.
- The participation-factor table, ``Mode	Frequency [Hz]	X	Y	Z	ROTX	ROTY	ROTZ``.

Large files take a fast path (pandas' C parser); only when it finds a
problem is the file scanned line by line, to name the line and the column.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError, quote, quote_list
from .text import numeric_rows, parse_float, read_export_bytes, read_text

LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6, "µm": 1e-6, "μm": 1e-6,
                "in": 0.0254, "ft": 0.3048}
FREQ_UNITS = {"hz": 1.0, "khz": 1e3}
_UNIT = re.compile(r"^(?P<name>.*?)\s*[\(\[](?P<unit>[^\)\]]*)[\)\]]\s*$")


def split_unit(header: str) -> tuple[str, str | None]:
    """``'X Location (m)'`` -> ``('X Location', 'm')``; no unit -> ``(header, None)``."""
    m = _UNIT.match(header.strip())
    if m is None:
        return header.strip(), None
    return m.group("name").strip(), m.group("unit").strip()


def _delimiter(header: str, path: Path) -> str:
    if "\t" in header:
        return "\t"
    if "," in header:
        return ","
    raise InputError("header is neither tab- nor comma-separated; expected Mechanical's "
                     "'Export Text File' layout (tab-separated columns)", path, 1)


def _cells(line: str, sep: str) -> list[str]:
    cells = [c.strip() for c in line.split(sep)]
    while cells and cells[-1] == "":  # trailing separator
        cells.pop()
    return cells


@dataclass(frozen=True)
class DeformationExport:
    """One parsed deformation export (a mode and a direction).

    Attributes
    ----------
    path : Path
    node : (n,) int64 ndarray
        Node numbers, in file order.
    xyz : (n, 3) float ndarray
        Node locations in the export's coordinate system, m.
    value : (n,) float ndarray
        The deformation, m (per unit modal coordinate for a modal result).
    quantity : str
        The result column's name, e.g. "Directional Deformation".
    source_units : dict
        Units as written in the header, by column.
    axis : str or None
        The axis the header names ("x", "y", "z"), None when it names none (the
        usual case: the direction is only in the file name and the manifest).
    header_encoding : str
        How the header line was decoded: ``utf-8`` (or ASCII), ``cp1252``, ``latin-1``.
    """

    path: Path
    node: np.ndarray
    xyz: np.ndarray
    value: np.ndarray
    quantity: str
    source_units: dict
    axis: str | None = None
    header_encoding: str = "utf-8"


# result types of a Mechanical text export that are not a displacement
_OTHER_RESULT = re.compile(
    r"\b(?:velocity|acceleration|stress|strain|force|reaction|pressure|temperature|heat|flux|"
    r"energy|error|moment|thickness|damage|safety|life|gradient|rotation|frequency|mass)\b")
_PRESTRESS = re.compile(r"\bpre[- ]?stress(?:ed)?\b")  # "prestressed modal": a deformation
_MAGNITUDE = re.compile(r"\b(?:total|magnitude|vector sum|usum|resultant)\b")
_DISPLACEMENT = re.compile(r"deformation|displacement|^u[xyz]$|^d[xyz]$")
# an axis named in the result column: 'X Axis', 'UX', '(Y)', 'Directional Deformation Z'
_AXIS = re.compile(r"(?:^|[\s_\-(,])(?:u|d)?([xyz])(?:[\s_\-]?(?:axis|direction|component|dir))?"
                   r"(?=$|[\s_\-),])")
# a coordinate system named in the result column (Mechanical's default is the global one)
_CSYS = re.compile(r"coordinate system(?: \d+)?|\bcsys\b(?: ?\d+)?|\bcs ?\d+|cylindrical|"
                   r"spherical|\blocal\b|\brotated\b|solution coordinates?|nodal coordinates?")


def check_result_column(name: str, path: Path, direction: str | None = None,
                        key: str | None = None) -> str | None:
    """Refuse a result column that is not a Directional Deformation along ``direction``.

    Parameters
    ----------
    name : str
        The result column's header as written (``"Directional Deformation (m)"``).
    path : Path
        The export, for the message.
    direction : {"x", "y", "z"}, optional
        The component the manifest expects (its ``files`` key).
    key : str, optional
        The manifest key that names the file (``structure.modes[0].files.y``).

    Returns
    -------
    str or None
        The axis the header names, if any.
    """
    base = split_unit(name)[0]
    low = _PRESTRESS.sub("", base.lower())
    shown = quote(name)
    want = ("a Directional Deformation" + (f" along {direction.upper()}" if direction else "")
            + (f" (the manifest's {key})" if key else ""))
    how = ("in Mechanical: Solution > Deformation > Directional, Orientation "
           f"{(direction or 'X').upper()} Axis, Coordinate System Global; solve, then "
           "right-click > Export > Export Text File")
    other = _OTHER_RESULT.search(low)
    if other:
        article = "an" if other.group(0)[0] in "aeiou" else "a"
        raise InputError(f"the result column {shown} is {article} {other.group(0)} result, not a "
                         f"displacement; expected {want}", path, 1, name, hint=how)
    if _MAGNITUDE.search(low):
        raise InputError(f"the result column {shown} is a Total Deformation: the magnitude of "
                         "the displacement (>= 0, no direction), not one component; expected "
                         f"{want}", path, 1, name, hint=how)
    if not _DISPLACEMENT.search(low):
        raise InputError(f"no Directional Deformation column: the result column is {shown}; "
                         f"expected {want}", path, 1, name, hint=how)
    cs = _CSYS.search(low)
    if cs and "global" not in low:
        raise InputError(f"the result column {shown} names the coordinate system "
                         f"{quote(cs.group(0))}; expected {want} in the global coordinate system "
                         "(the model frame that structure.to_body maps to the body frame)",
                         path, 1, name, hint=how)
    axes = {m.group(1) for m in _AXIS.finditer(low)}
    if len(axes) > 1:
        raise InputError(f"the result column {shown} names several axes {sorted(axes)}; "
                         f"expected {want}", path, 1, name, hint=how)
    axis = axes.pop() if axes else None
    if axis and direction and axis != direction:
        raise InputError(f"the result column {shown} is the {axis.upper()} component, but the "
                         f"manifest gives this file as the {direction.upper()} component"
                         + (f" ({key})" if key else "") + f"; expected {want}", path, 1, name,
                         hint="correct the manifest's files entry, or export the "
                              f"{direction.upper()} component")
    return axis


def parse_deformation(path: str | Path, direction: str | None = None,
                      key: str | None = None) -> DeformationExport:
    """Parse a Mechanical "Export Text File" of a directional deformation result.

    Parameters
    ----------
    path : str or Path
    direction : {"x", "y", "z"}, optional
        The component the manifest expects; a header naming another axis is refused.
    key : str, optional
        The manifest key naming the file, for the messages.

    Raises
    ------
    InputError
        Missing or renamed column, a result that is not a directional
        deformation (total deformation, velocity, stress, ...) or is along
        another axis or in another coordinate system, unknown unit, non-numeric
        or non-finite cell, short row, duplicate node number, empty or binary file.
    """
    path = Path(path)
    ex = read_export_bytes(path, "Mechanical text export", lambda lines: 1)
    header = ex.head[0]
    sep = _delimiter(header, path)
    names = _cells(header, sep)
    parsed = [split_unit(h) for h in names]
    low = [n.lower() for n, _ in parsed]

    def find(pred, what: str) -> int:
        idx = [i for i, n in enumerate(low) if pred(n)]
        if not idx:
            raise InputError(f"no {what} column; header has {quote_list(names)}", path, 1, what,
                             hint="export the result with Mechanical's 'Export Text File'")
        return idx[0]

    i_node = find(lambda n: n in ("node number", "node", "node id"), "Node Number")
    i_xyz = [find(lambda n, a=a: n in (f"{a} location", f"{a}"), f"{a.upper()} Location")
             for a in "xyz"]
    others = [i for i in range(len(names)) if i not in (i_node, *i_xyz)]
    if not others:
        raise InputError(f"no result column; header has {quote_list(names)}; expected a "
                         "Directional Deformation column", path, 1, "Directional Deformation",
                         hint="export the result with Mechanical's 'Export Text File'")
    if len(others) > 1:
        raise InputError(f"{len(others)} result columns {quote_list([names[i] for i in others])}"
                         "; expected one Directional Deformation column (one export per mode and "
                         "direction)", path, 1, names[others[1]])
    i_val = others[0]
    axis = check_result_column(names[i_val], path, direction, key)
    units = {}
    for i in [*i_xyz, i_val]:
        u = parsed[i][1]
        if u is None or u.lower().replace("μ", "µ") not in LENGTH_UNITS:
            raise InputError(f"unknown or missing length unit {quote(u)} in {quote(names[i])}; "
                             f"expected one of {sorted(set(LENGTH_UNITS))}", path, 1, names[i])
        units[names[i]] = u
    ncol = len(names)
    shown = ", ".join(names) if len(", ".join(names)) <= 300 else quote_list(names)

    def row(i: int, ln: str) -> list[float] | None:
        """One data line, strictly (the line-by-line scan names the line and column)."""
        if not ln.strip():
            return None
        cells = _cells(ln, sep)
        if len(cells) != ncol:
            raise InputError(f"{len(cells)} fields, expected {ncol} ({shown})"
                             + ("; the file looks truncated" if i == ex.n_lines else ""),
                             path, i)
        return [parse_float(c, path, i, names[j]) for j, c in enumerate(cells)]

    arr, _ = numeric_rows(ex, ncol, row, sep=sep, usecols=True)
    if arr.shape[0] == 0:
        raise InputError("no data rows after the header", path, 2)
    node_f = arr[:, i_node]
    wrong = (node_f != np.round(node_f)) | (node_f < 0) | (node_f > 2.0**53)
    if wrong.any():  # (beyond 2^53 a float no longer holds every integer: no silent overflow)
        bad = int(np.flatnonzero(wrong)[0])
        raise InputError(f"node number {node_f[bad]:g} is not a non-negative integer "
                         "(below 2^53)", path, bad + 2, names[i_node])
    node = node_f.astype(np.int64)
    uniq, _first, counts = np.unique(node, return_index=True, return_counts=True)
    if (counts > 1).any():
        dup = int(uniq[counts > 1][0])
        rows = np.flatnonzero(node == dup)[:2] + 2
        raise InputError(f"node {dup} appears twice (lines {rows[0]} and {rows[1]})", path,
                         int(rows[1]), names[i_node])
    f = [LENGTH_UNITS[units[names[i]].lower().replace("μ", "µ")] for i in i_xyz]
    xyz = arr[:, i_xyz] * np.asarray(f)
    value = arr[:, i_val] * LENGTH_UNITS[units[names[i_val]].lower().replace("μ", "µ")]
    return DeformationExport(path=path, node=node, xyz=xyz, value=value,
                             quantity=parsed[i_val][0], source_units=units, axis=axis,
                             header_encoding=ex.header_encoding)


def _table(path: Path, what: str) -> tuple[list[str], list[tuple[int, list[str]]], str]:
    lines = read_text(path, what)
    sep = _delimiter(lines[0], path)
    names = [c.strip() for c in lines[0].split(sep)]
    rows = []
    for i, ln in enumerate(lines[1:], start=2):
        if ln.strip():
            rows.append((i, [c.strip() for c in ln.split(sep)]))
    if not rows:
        raise InputError(f"no data rows; expected a {what}", path, 2)
    return names, rows, sep


def _mode_number(tok: str, path: Path, line: int) -> int:
    v = parse_float(tok, path, line, "Mode")
    if v != int(v) or v < 1:
        raise InputError(f"mode number {quote(tok)} is not a positive integer", path, line, "Mode")
    return int(v)


def _frequency_column(names: list[str], path: Path) -> tuple[int, float]:
    for i, n in enumerate(names):
        base, unit = split_unit(n)
        if base.lower() == "frequency":
            if unit is None or unit.lower() not in FREQ_UNITS:
                raise InputError(f"unknown frequency unit {quote(unit)}; expected [Hz]", path, 1, n)
            return i, FREQ_UNITS[unit.lower()]
    raise InputError(f"no 'Frequency [Hz]' column; header has {quote_list(names)}", path, 1,
                     "Frequency")


def _rows_aligned(names, rows, path):
    """Drop the leading unnamed index column and trailing empty cells of Tabular Data copies."""
    lead = 1 if names and names[0] == "" else 0
    names = names[lead:]
    while names and names[-1] == "":
        names = names[:-1]
    out = []
    for line, cells in rows:
        cells = cells[lead:]
        while len(cells) > len(names) and cells[-1] == "":
            cells = cells[:-1]
        if len(cells) != len(names):
            raise InputError(f"{len(cells)} fields, expected {len(names)} ({quote_list(names)})",
                             path, line)
        out.append((line, cells))
    return names, out


def parse_frequencies(path: str | Path) -> pd.DataFrame:
    """Parse the frequency table; returns columns mode (int), frequency_hz (float)."""
    path = Path(path)
    names, rows, _ = _table(path, "Mechanical frequency table")
    names, rows = _rows_aligned(names, rows, path)
    if "mode" not in [n.lower() for n in names]:
        raise InputError(f"no 'Mode' column; header has {quote_list(names)}", path, 1, "Mode")
    i_mode = [n.lower() for n in names].index("mode")
    i_f, fac = _frequency_column(names, path)
    modes, freqs = [], []
    for line, cells in rows:
        modes.append(_mode_number(cells[i_mode], path, line))
        f = parse_float(cells[i_f], path, line, names[i_f]) * fac
        if f < 0:
            raise InputError(f"negative frequency {f}", path, line, names[i_f])
        freqs.append(f)
    df = pd.DataFrame({"mode": modes, "frequency_hz": freqs, "line": [ln for ln, _ in rows]})
    df.attrs["frequency_column"] = names[i_f]
    _check_unique_modes(df, rows, path)
    return df


PARTICIPATION_COLUMNS = ("X", "Y", "Z", "ROTX", "ROTY", "ROTZ")


def parse_participation(path: str | Path) -> pd.DataFrame:
    """Parse the participation-factor table (file units; conversion happens at ingest).

    Returns columns mode, X, Y, Z, ROTX, ROTY, ROTZ, frequency_hz (when the table has a
    frequency column) and line (of each row).
    """
    path = Path(path)
    names, rows, _ = _table(path, "participation-factor table")
    names, rows = _rows_aligned(names, rows, path)
    up = [split_unit(n)[0].upper() for n in names]
    if "MODE" not in up:
        raise InputError(f"no 'Mode' column; header has {quote_list(names)}", path, 1, "Mode")
    missing = [c for c in PARTICIPATION_COLUMNS if c not in up]
    if missing:
        raise InputError(f"missing columns {missing}; expected Mode, X, Y, Z, ROTX, ROTY, ROTZ",
                         path, 1, missing[0])
    out: dict[str, list] = {"mode": []}
    for c in PARTICIPATION_COLUMNS:
        out[c] = []
    i_mode = up.index("MODE")
    freq = None
    if any(split_unit(n)[0].lower() == "frequency" for n in names):
        freq = _frequency_column(names, path)
    if freq is not None:
        out["frequency_hz"] = []
    for line, cells in rows:
        out["mode"].append(_mode_number(cells[i_mode], path, line))
        for c in PARTICIPATION_COLUMNS:
            j = up.index(c)
            out[c].append(parse_float(cells[j], path, line, names[j]))
        if freq is not None:
            out["frequency_hz"].append(parse_float(cells[freq[0]], path, line, names[freq[0]])
                                       * freq[1])
    out["line"] = [ln for ln, _ in rows]
    df = pd.DataFrame(out)
    if freq is not None:
        df.attrs["frequency_column"] = names[freq[0]]
    _check_unique_modes(df, rows, path)
    return df


def _check_unique_modes(df: pd.DataFrame, rows, path: Path) -> None:
    dup = df["mode"].duplicated()
    if dup.any():
        k = int(np.flatnonzero(dup.to_numpy())[0])
        raise InputError(f"mode {df['mode'].iloc[k]} is listed twice", path, rows[k][0], "Mode")
