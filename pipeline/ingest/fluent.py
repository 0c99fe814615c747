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
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from .text import parse_float, read_text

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

    def column(self, name: str,
               hint: str = "fix the column name in the manifest's aero.coefficients"
               ) -> np.ndarray:
        """Values of the column ``name``; InputError naming the columns present if absent."""
        if name not in self.columns:
            raise InputError(f"no column {name!r}; columns present: {self.columns}", self.path,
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
        Empty, binary or non-UTF-8 file; no header; a row with the wrong number
        of fields; a non-numeric, NaN or infinite cell; step numbers out of
        order that are not a restart; no data rows.
    """
    path = Path(path)
    lines = read_text(path, WHAT)
    header_end = None
    columns: list[str] | None = None
    legacy = False
    title = ""
    # the header is the run of non-numeric lines before the first numeric row
    first_data = next((i for i, ln in enumerate(lines) if _is_numeric_row(ln)), None)
    head = lines[: len(lines) if first_data is None else first_data]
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
        dup = sorted({c for c in columns if columns.count(c) > 1})
        raise InputError(f"duplicate column names {dup}", path, header_end)
    values, src_lines = _data_block(lines, header_end, columns, path)
    step_col = _find(columns, STEP_NAMES)
    time_col = _find(columns, TIME_NAMES)
    order_col = step_col or time_col
    restarts: list[int] = []
    if order_col is not None:
        values, src_lines, restarts = _resolve_restarts(values, src_lines,
                                                        columns.index(order_col), path)
    return ReportFile(path=path, title=title, columns=columns, values=values, lines=src_lines,
                      step_column=step_col, time_column=time_col, restarts=restarts,
                      legacy=legacy)


def _data_block(lines: list[str], start: int, columns: list[str],
                path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The numeric rows after the header, with their 1-based line numbers.

    Fast path: every token converted at once by numpy; when the counts do not
    line up or a token is bad, a line-by-line scan names the place.
    """
    ncol = len(columns)
    body = [(i + 1, s) for i, s in enumerate(lines[start:], start=start) if s.strip()]
    if not body:
        raise InputError("no data rows after the header", path, start + 1)
    src = np.fromiter((i for i, _ in body), dtype=np.int64, count=len(body))
    try:  # ragged rows or a bad token raise ValueError
        values = np.array([_SPLIT.split(s.strip()) for _, s in body], dtype=float)
        if values.ndim == 2 and values.shape[1] == ncol and np.isfinite(values).all():
            return values, src
    except ValueError:
        pass
    rows = []
    for line, s in body:
        toks = [t for t in _SPLIT.split(s.strip()) if t]
        if len(toks) != ncol:
            raise InputError(f"{len(toks)} fields, expected {ncol} ({' '.join(columns)})"
                             + ("; the file looks truncated" if line == len(lines) else ""),
                             path, line)
        rows.append([parse_float(t, path, line, columns[j]) for j, t in enumerate(toks)])
    return np.asarray(rows, dtype=float), src


def _resolve_restarts(values: np.ndarray, src: np.ndarray, k: int,
                      path: Path) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Keep rows in increasing order of column k, letting a restart overwrite earlier rows."""
    key = values[:, k]
    back = np.flatnonzero(np.diff(key) <= 0) + 1
    if back.size == 0:
        return values, src, []
    bounds = np.concatenate([[0], back, [len(key)]])
    for a, b in itertools.pairwise(bounds):
        if b - a < MIN_RESTART_ROWS and b != len(key):
            bad = b if b < len(key) else a
            raise InputError(f"step {key[bad]:g} follows step {key[bad - 1]:g}: rows out of "
                             "order (a restart must continue for at least "
                             f"{MIN_RESTART_ROWS} rows)", path, int(src[bad]),
                             hint="sort the rows or remove the stray ones")
    keep = np.ones(len(key), dtype=bool)
    for a in back:
        earlier = np.arange(a)
        keep[earlier[key[:a] >= key[a]]] = False
    return values[keep], src[keep], [int(src[a]) for a in back]
