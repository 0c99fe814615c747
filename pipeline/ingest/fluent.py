"""Parser for Fluent report files (``*.out``) and the older monitor files.

Fluent's report-file format (one report definition, or several sharing one
file) is::

    "drag-rfile"
    "Time Step" "drag etc.."
    ("Time Step" "drag" "flow-time")
    20241 0.1576155897492945 20.24100076293945

The older monitor format has two header lines and no parenthesised line::

    "Drag Convergence"
    "Flow Time" "cd"
    5.00000e-03     7.61066e-02

Columns are found by name, never by position. The step column is
``Time Step`` or ``Iteration``; the time column ``flow-time`` or ``Flow Time``
(either may be missing). Rows may start mid-run, be written every N steps,
be separated by spaces, tabs or commas, and end in LF or CRLF. A restart that
rewinds the step counter is accepted: the rows written after the restart
replace the earlier ones from the step the restart went back to.

The flow time must agree: a restart rewinds it with the step (to within half a
time step of what the earlier rows had at that step), and the kept rows' flow
time increases with the step. A step counter that goes back while the flow time
runs on (a counter reset, or two runs pasted together) and a flow time that
goes backwards are errors naming the line.

The title and the quoted column lines are decoded leniently (UTF-8, else the
Windows code page, see ``text.py``): Fluent on Windows writes a ``°`` in a
report title as one Windows-1252 byte. The data lines must be plain numbers.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError, quote, quote_list
from .text import ExportBytes, numeric_rows, parse_float, read_export_bytes

STEP_NAMES = ("time step", "iteration", "iter", "timestep", "step")
TIME_NAMES = ("flow-time", "flow time", "flow_time", "time")
_QUOTED = re.compile(r'"([^"]*)"')
_SPLIT = re.compile(r"[,\s]+")
MIN_RESTART_ROWS = 5

WHAT = "Fluent report file"


@dataclass(frozen=True)
class ReportFile:
    """A parsed Fluent report (or monitor) file.

    Attributes
    ----------
    path : Path
        Source file.
    title : str
        The quoted first line ('' if absent).
    columns : list of str
        Column names in file order.
    values : (n_rows, n_columns) float ndarray
        The data, one row per kept report row, in step order.
    lines : (n_rows,) int ndarray
        1-based source line of each kept row.
    step_column, time_column : str or None
        Names of the step and time columns, when present.
    restarts : list of int
        Lines at which a restart rewound the step counter.
    legacy : bool
        True for the older two-line monitor format.
    header_encoding : str
        How the title and column lines were decoded: ``utf-8`` (or ASCII),
        ``cp1252`` or ``latin-1``.
    """

    path: Path
    title: str
    columns: list[str]
    values: np.ndarray
    lines: np.ndarray
    step_column: str | None
    time_column: str | None
    restarts: list[int] = field(default_factory=list)
    legacy: bool = False
    header_encoding: str = "utf-8"

    def column(self, name: str,
               hint: str = "fix the column name in the manifest's aero.coefficients"
               ) -> np.ndarray:
        """Values of the column ``name``; InputError naming the columns present if absent."""
        if name not in self.columns:
            raise InputError(f"no column {quote(name)}; columns present: "
                             f"{quote_list(self.columns, 40)}", self.path,
                             2 if self.legacy else 3, name, hint=hint)
        return self.values[:, self.columns.index(name)]

    @property
    def steps(self) -> np.ndarray | None:
        return None if self.step_column is None else self.column(self.step_column)

    @property
    def times(self) -> np.ndarray | None:
        return None if self.time_column is None else self.column(self.time_column)


def _find(columns: list[str], names: tuple[str, ...]) -> str | None:
    low = [c.strip().lower() for c in columns]
    for n in names:
        if n in low:
            return columns[low.index(n)]
    return None


def _is_numeric_row(line: str) -> bool:
    toks = [t for t in _SPLIT.split(line.strip()) if t]
    if not toks:
        return False
    try:
        float(toks[0])
    except ValueError:
        return False
    return True


def parse_report(path: str | Path) -> ReportFile:
    """Parse a Fluent report file or an older two-line monitor file.

    Parameters
    ----------
    path : str or Path
        The ``.out`` (or monitor history) file.

    Returns
    -------
    ReportFile

    Raises
    ------
    InputError
        Empty, binary or UTF-16 file; a data line that is not UTF-8; no header;
        a row with the wrong number of fields; a non-numeric, NaN or infinite
        cell; step numbers out of order that are not a restart; a flow time
        that does not increase with the step or a restart that does not rewind
        it; no data rows.
    """
    path = Path(path)
    text = read_export_bytes(path, WHAT, _header_length)
    header_end = None
    columns: list[str] | None = None
    legacy = False
    title = ""
    head = text.head
    for i, ln in enumerate(head):
        s = ln.strip()
        if s.startswith("("):
            if not s.endswith(")"):
                raise InputError("unterminated parenthesised column line; expected "
                                 '("Time Step" "name" ... "flow-time")', path, i + 1)
            columns = _QUOTED.findall(s)
            header_end = i + 1
    if columns is None:
        quoted = [(i, _QUOTED.findall(ln)) for i, ln in enumerate(head) if _QUOTED.findall(ln)]
        if len(quoted) >= 2:
            header_end = quoted[-1][0] + 1
            columns = quoted[-1][1]
            legacy = True
        elif len(quoted) == 1 and len(quoted[0][1]) >= 2:
            header_end = quoted[0][0] + 1
            columns = quoted[0][1]
            legacy = True
    if columns is None or not columns:
        raise InputError('no column header; expected a parenthesised line such as ("Time Step" '
                         '"cx" "flow-time"), or the older two-line monitor header', path, 1)
    if head and _QUOTED.findall(head[0]) and len(_QUOTED.findall(head[0])) == 1:
        title = _QUOTED.findall(head[0])[0]
    if len(set(columns)) != len(columns):
        seen: set[str] = set()
        dup = sorted({c for c in columns if c in seen or seen.add(c)})
        raise InputError(f"duplicate column names {quote_list(dup)}", path, header_end)
    values, src_lines = _data_block(text, header_end, columns, path)
    step_col = _find(columns, STEP_NAMES)
    time_col = _find(columns, TIME_NAMES)
    order_col = step_col or time_col
    restarts: list[int] = []
    if order_col is not None:
        t_idx = None if time_col is None or time_col == order_col else columns.index(time_col)
        values, src_lines, restarts = _resolve_restarts(values, src_lines,
                                                        columns.index(order_col), path,
                                                        columns, t_idx)
    return ReportFile(path=path, title=title, columns=columns, values=values, lines=src_lines,
                      step_column=step_col, time_column=time_col, restarts=restarts,
                      legacy=legacy, header_encoding=text.header_encoding)


def _header_length(lines: list[str]) -> int:
    """The header is the run of non-numeric lines before the first numeric row."""
    return next((i for i, ln in enumerate(lines) if _is_numeric_row(ln)), len(lines))


def _data_block(text: ExportBytes, start: int, columns: list[str],
                path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The numeric rows after the header line ``start`` (0-based), with their 1-based line
    numbers.

    Fast path: chunks of lines converted by pandas' C parser (`text.numeric_rows`); a
    chunk it refuses (a bad token, a row of another length) is scanned line by line,
    strictly, to name the place.
    """
    ncol = len(columns)
    names = _names(columns)

    def row(line: int, s: str) -> list[float] | None:
        toks = [t for t in _SPLIT.split(s.strip()) if t]
        if not toks:
            return None
        if len(toks) != ncol:
            raise InputError(f"{len(toks)} fields, expected {ncol} ({names})"
                             + ("; the file looks truncated" if line == text.n_lines else ""),
                             path, line)
        return [parse_float(t, path, line, columns[j]) for j, t in enumerate(toks)]

    for i, s in enumerate(text.head[start:], start=start + 1):
        row(i, s)  # a line between the column line and the rows: refused unless blank
    values, src = numeric_rows(text, ncol, row, commas=True)
    if values.shape[0] == 0:
        raise InputError("no data rows after the header", path, start + 1)
    return values, src


def _names(columns: list[str]) -> str:
    """The column names for a message: all of them when short, else the first few."""
    text = " ".join(columns)
    if len(text) <= 300:
        return text
    return " ".join(quote(c, 40) for c in columns[:12]) + f" ... ({len(columns)} columns)"


def _resolve_restarts(values: np.ndarray, src: np.ndarray, k: int, path: Path,
                      columns: list[str], t: int | None = None
                      ) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Keep rows in increasing order of column k, letting a restart overwrite earlier rows.

    With a time column ``t`` (besides the step column ``k``): a restart must rewind the
    flow time with the step, and the kept rows' flow time must increase.

    The kept rows form a stack sorted by step: a restart pops the rows at or after the
    step it resumes (a binary search) and the rows after it are pushed, so a file of a
    million rows and a restart every 5 rows takes seconds (dropping the overwritten rows
    by a scan of every earlier row took time quadratic in the rows: 7.6 s for 60,000,
    hours for a million; issue 19).
    """
    key = values[:, k]
    n = len(key)
    back = np.flatnonzero(np.diff(key) <= 0) + 1
    if not back.size:
        keep = np.arange(n)
    else:
        bounds = np.concatenate([[0], back, [n]])
        short = np.flatnonzero((np.diff(bounds) < MIN_RESTART_ROWS) & (bounds[1:] != n))
        if short.size:
            bad = int(bounds[short[0] + 1])
            raise InputError(f"step {key[bad]:g} follows step {key[bad - 1]:g}: rows out of "
                             "order (a restart must continue for at least "
                             f"{MIN_RESTART_ROWS} rows)", path, int(src[bad]),
                             hint="sort the rows or remove the stray ones")
        stack = np.empty(n, dtype=np.int64)     # kept rows (indexes), steps increasing
        skey = np.empty(n)                      # their steps
        stime = np.empty(n)                     # and flow times (if any)
        times = values[:, t] if t is not None else key
        top = 0
        for a, b in itertools.pairwise(bounds):
            a, b = int(a), int(b)
            if a:  # a restart at row a: pop the kept rows from its step on
                j = int(np.searchsorted(skey[:top], key[a], side="left"))
                if t is not None:
                    _check_restart_time(values, src, stack[:top], skey[:top], stime[:top], j,
                                        a, k, t, path, columns)
                top = j
            m = b - a
            stack[top:top + m] = np.arange(a, b)
            skey[top:top + m] = key[a:b]
            stime[top:top + m] = times[a:b]
            top += m
        keep = stack[:top]
    restarts = [int(src[a]) for a in back]
    values, src = values[keep], src[keep]
    if t is not None:
        dtime = np.diff(values[:, t])
        if (dtime <= 0).any():
            i = int(np.flatnonzero(dtime <= 0)[0]) + 1
            hint = ("rows from two runs, or an edited file? re-export the report file from the "
                    "run")
            if dtime[i - 1] == 0 and columns[k].strip().lower() in ("iteration", "iter"):
                hint = ("a report written every iteration? write the report file every time "
                        "step (one row per time step)")
            raise InputError(f"{columns[t]} {values[i, t]:.9g} at step {values[i, k]:g} is not "
                             f"after {values[i - 1, t]:.9g} at step {values[i - 1, k]:g} (line "
                             f"{src[i - 1]}); expected the flow time to increase with the step",
                             path, int(src[i]), columns[t], hint=hint)
    return values, src, restarts


STEP_DT_WINDOW = 1000
"""A restart's time step is the median over (at most) this many kept rows before it."""


def _step_dt(ps: np.ndarray, pt: np.ndarray) -> float:
    """The median time per step over the last `STEP_DT_WINDOW` kept rows (computed only
    when a restart's flow time is not the earlier one's: a restart every few rows of a
    long file then costs a binary search, not a median)."""
    w0 = max(0, len(ps) - STEP_DT_WINDOW - 1)
    dps, dpt = np.diff(ps[w0:]), np.diff(pt[w0:])
    fwd = (dps > 0) & (dpt > 0)
    return float(np.median(dpt[fwd] / dps[fwd])) if fwd.any() else 0.0


def _check_restart_time(values: np.ndarray, src: np.ndarray, prior: np.ndarray,
                        ps: np.ndarray, pt: np.ndarray, j: int, a: int, k: int, t: int,
                        path: Path, columns: list[str]) -> None:
    """A restart at row ``a`` resumes the run at an earlier step: its flow time must be the
    one the earlier rows had at that step (to within half a time step: adaptive time
    stepping may take another step after a restart), or lie between its neighbours'.

    ``prior``, ``ps``, ``pt``: the kept rows before ``a`` (indexes, steps increasing, flow
    times); ``j``: where ``a``'s step falls among them (``ps[j - 1] < s <= ps[j]``). The
    time step is the median over the `STEP_DT_WINDOW` kept rows nearest before the
    restart."""
    s, ta = values[a, k], values[a, t]
    bad = None
    if j < len(ps) and ps[j] == s:
        i = int(prior[j])
        off = abs(ta - values[i, t])
        if off > 2e-6 * abs(ta) and off > 0.5 * _step_dt(ps, pt) + 2e-6 * abs(ta):
            bad = (f"the restart at line {src[a]} resumes step {s:g} at {columns[t]} {ta:.9g}, "
                   f"but line {src[i]} has step {s:g} at {values[i, t]:.9g}")
    else:
        lo = pt[j - 1] if j > 0 else -np.inf
        hi = pt[j] if j < len(ps) else np.inf
        if ta <= lo or ta >= hi:
            bad = (f"the step counter goes back to {s:g} at line {src[a]} (from "
                   f"{values[a - 1, k]:g}), but {columns[t]} {ta:.9g} does not lie between the "
                   f"earlier rows' {lo:.9g} and {hi:.9g}")
    if bad:
        raise InputError(f"{bad}: not a restart (which rewinds the step and the flow time "
                         "together); expected one run's rows", path, int(src[a]), columns[t],
                         hint="a step counter reset, or two runs pasted together? keep one "
                              "run's rows, or re-export the report file")
