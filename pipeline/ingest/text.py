"""Shared text-file helpers for the ANSYS export parsers.

Encodings. ANSYS on Windows writes the free text of an export (a Fluent report's
title, its quoted column lines, a Mechanical header) in the machine's code page,
usually Windows-1252: a ``°`` or an en dash in a report title is one byte that
is not UTF-8. The header lines are therefore decoded leniently (UTF-8, else
Windows-1252, else Latin-1, which decodes any byte; the encoding used is kept
for provenance), the data lines strictly: numbers only, in ASCII, and a data
line that is not UTF-8 text is an error naming the line.

Lines are split at ``\\n`` only (a trailing ``\\r`` is dropped), so the line
numbers in messages are those an editor shows; ``str.splitlines`` would also
split at form feeds and other control characters.

Bounded memory (issue 19). An export is read once into memory as bytes (a regular
file within its size limit, pipeline.safety) and never split into a list of line
strings: the data lines are converted a chunk of lines at a time (2 MiB) by
pandas' C parser into one preallocated float array; a chunk that parser refuses,
or that holds any byte but those of numbers and separators, is scanned line by
line by the strict parser, which names the line and the column. Reading a file
takes about 2.5 times its size in memory at peak (the bytes, the array, one
chunk), and a refusal costs at most one chunk's line-by-line scan beyond the
C parser's pass.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, quote
from ..safety import limit, limit_hint, read_regular, utf16_note

HEADER_ENCODINGS = ("utf-8", "cp1252", "latin-1")
"""Tried in this order for header lines; Latin-1 decodes any byte sequence."""

# a number as ANSYS writes one: 20241, -3.1e+001, 0.e+000, 1., .5, 5.00000e-03
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
# what C runtimes print for non-finite values (nan, -inf, 1.#QNAN, -1.#IND, ...)
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity|1\.#(?:qnan|snan|ind|inf)\d*)(?:\([a-z]*\))?",
                         re.IGNORECASE)


@dataclass(frozen=True)
class ExportText:
    """A text export split into lines, with how its header was decoded.

    Attributes
    ----------
    lines : list of str
        Every line (header and data), without line terminators.
    n_header : int
        Number of header lines at the top (decoded leniently).
    header_encoding : str
        ``"utf-8"`` (also plain ASCII), ``"cp1252"`` or ``"latin-1"``.
    """

    lines: list[str]
    n_header: int
    header_encoding: str


def read_text(path: Path, what: str) -> list[str]:
    """Lines of a checked text export with a one-line header (see `read_export`)."""
    return read_export(path, what, lambda lines: 1).lines


def read_checked(path: Path, what: str) -> str:
    """The text of a checked export with a one-line header, lines joined by ``\\n``."""
    return "\n".join(read_export(path, what, lambda lines: 1).lines) + "\n"


def _split(text: str) -> list[str]:
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return [ln[:-1] if ln.endswith("\r") else ln for ln in lines]


def decode_header(raw: bytes) -> tuple[str, str]:
    """Header bytes as text: UTF-8 (a byte-order mark dropped), else Windows-1252, else
    Latin-1; returns the text and the encoding used."""
    for enc in HEADER_ENCODINGS:
        try:
            return raw.decode("utf-8-sig" if enc == "utf-8" else enc), enc
        except UnicodeDecodeError:
            continue
    raise AssertionError("latin-1 decodes every byte")  # pragma: no cover


MAX_HEADER_LINES = 1000
"""Header lines looked at (an export has one to three): a file with no data row among
its first 1000 lines is refused rather than read whole as a header."""
CHUNK_BYTES = 2 << 20
"""Data lines are converted this many bytes (whole lines) at a time: a chunk the C parser
refuses costs a line-by-line scan of at most this much."""


@dataclass(frozen=True)
class ExportBytes:
    """A checked text export in memory: its bytes and its decoded header lines.

    Attributes
    ----------
    path : Path
    raw : bytes
        The whole file.
    head : list of str
        The header lines (decoded leniently), without terminators.
    n_header : int
        Number of header lines.
    header_encoding : str
        ``"utf-8"`` (also plain ASCII), ``"cp1252"`` or ``"latin-1"``.
    body_start : int
        Byte offset of the first data line.
    n_lines : int
        Number of lines in the file.
    """

    path: Path
    raw: bytes
    head: list[str]
    n_header: int
    header_encoding: str
    body_start: int
    n_lines: int

    def chunks(self, size: int = CHUNK_BYTES) -> Iterator[tuple[int, int, int]]:
        """``(start, end, lines before)`` of consecutive runs of whole data lines."""
        raw, s, before = self.raw, self.body_start, self.n_header
        n = len(raw)
        while s < n:
            e = min(s + size, n)
            if e < n:
                k = raw.rfind(b"\n", s, e)
                e = k + 1 if k >= 0 else raw.index(b"\n", e) + 1
            yield s, e, before
            before += raw.count(b"\n", s, e)
            s = e

    def data_lines(self, start: int | None = None, end: int | None = None,
                   before: int | None = None) -> Iterator[tuple[int, str]]:
        """``(1-based line, text)`` of the data lines (of one chunk), one at a time."""
        raw = self.raw
        pos = self.body_start if start is None else start
        end = len(raw) if end is None else end
        line = self.n_header if before is None else before
        while pos < end:
            stop = raw.index(b"\n", pos)
            line += 1
            seg = raw[pos:stop]
            yield line, seg.decode("utf-8").removesuffix("\r")
            pos = stop + 1


def read_export_bytes(path: Path, what: str, header_end: Callable[[list[str]], int],
                      limit_name: str = "export_bytes") -> ExportBytes:
    """Read a text export, refusing what is not one (see `read_export`); the data lines
    stay bytes (`ExportBytes.chunks`, `numeric_rows`).

    ``header_end`` is given the first lines (at most `MAX_HEADER_LINES`, decoded byte for
    byte as Latin-1, so ASCII text is exact) and returns how many are header.
    """
    try:
        raw = read_regular(path, what, limit_name)
    except InputError as exc:
        if exc.message.startswith("not found"):
            raise InputError(f"{what} not found", path) from None
        if exc.message.startswith("a directory"):
            raise InputError(f"expected a {what}, found a directory", path) from None
        raise
    if not raw or raw.isspace():
        raise InputError(f"empty file; expected a {what}", path, 1)
    utf16 = utf16_note(raw)
    if utf16:
        raise InputError(f"{utf16}; expected a {what} as UTF-8 or ASCII text", path, 1,
                         hint="export it as UTF-8 or ASCII text, not as a UTF-16 or binary file")
    nul = raw.find(b"\x00", 0, 65536)
    if nul >= 0:
        raise InputError(f"binary content (NUL byte); expected a {what} as text", path,
                         raw.count(b"\n", 0, nul) + 1,
                         hint="export it as text, not as a binary or UTF-16 file")
    if not raw.endswith(b"\n"):
        raise InputError("the last line has no line break: the file looks truncated (an export "
                         "that was cut off or is still being written)", path,
                         raw.count(b"\n") + 1,
                         hint="re-export the file; if it is complete, end it with a line break")
    n_lines = _check_line_lengths(raw, path, what)
    cand, offsets, pos = [], [0], 0
    while len(cand) < MAX_HEADER_LINES and pos < len(raw):
        stop = raw.index(b"\n", pos)
        cand.append(raw[pos:stop].decode("latin-1").removesuffix("\r"))
        pos = stop + 1
        offsets.append(pos)
    n = min(header_end(cand), len(cand))
    if n == MAX_HEADER_LINES and n_lines > n:
        raise InputError(f"no data row among the first {n} lines; expected a {what}: a few "
                         "header lines, then the rows of numbers", path, n + 1)
    cut = offsets[n]
    if raw.isascii():  # the common case: nothing to choose
        return ExportBytes(path, raw, cand[:n], n, "utf-8", cut, n_lines)
    head, enc = decode_header(raw[:cut])
    ex = ExportBytes(path, raw, _split(head), n, enc, cut, n_lines)
    for s, e, _ in ex.chunks():  # the data lines must be UTF-8 (a chunk ends a line)
        try:
            raw[s:e].decode("utf-8")
        except UnicodeDecodeError as exc:
            k = s + exc.start
            raise InputError(f"not UTF-8 text (byte {k}: {raw[k:k + 1]!r}) in a data line; "
                             f"expected a {what} whose data lines hold numbers only", path,
                             raw.count(b"\n", 0, k) + 1,
                             hint="re-export the file; the title and column lines may be in "
                                  "the Windows code page, the data lines must be plain "
                                  "numbers") from None
    return ex


def _check_line_lengths(raw: bytes, path: Path, what: str) -> int:
    """The number of lines; refuses a line longer than the ``line_bytes`` limit, naming it
    (chunk by chunk: the newline positions of 2 MiB at a time)."""
    cap = limit("line_bytes")
    before, s, n = 0, 0, len(raw)
    buf = np.frombuffer(raw, dtype=np.uint8)
    while s < n:
        e = min(s + CHUNK_BYTES, n)
        nl = np.flatnonzero(buf[s:e] == 10)
        if nl.size == 0:  # no line ends within the chunk: one line longer than it
            k = raw.find(b"\n", e)
            if k - s > cap:
                raise _long_line(path, what, before + 1, k - s, cap)
            nl = np.array([k - s])
            e = k + 1
        else:
            e = s + int(nl[-1]) + 1
        lengths = np.diff(nl, prepend=-1) - 1
        if lengths.max() > cap:
            j = int(np.flatnonzero(lengths > cap)[0])
            raise _long_line(path, what, before + j + 1, int(lengths[j]), cap)
        before += nl.size
        s = e
    return before


def _long_line(path: Path, what: str, line: int, length: int, cap: int) -> InputError:
    return InputError(f"a line of {length} bytes, above the limit of {cap} bytes per line; "
                      f"expected a {what} (a few columns of numbers per line)", path, line,
                      hint=limit_hint("line_bytes"))


def read_export(path: Path, what: str, header_end: Callable[[list[str]], int],
                limit_name: str = "table_bytes") -> ExportText:
    """Read a (small) text export into lines, refusing empty, binary, UTF-16 and truncated
    files.

    Parameters
    ----------
    path : Path
        File to read.
    what : str
        What the file should be, for the messages ("Fluent report file").
    header_end : callable
        Given the file's first lines (decoded byte for byte as Latin-1, so ASCII text is
        exact), returns how many lines at the top are header (free text).
    limit_name : str
        The size limit (pipeline.safety.LIMITS) of this kind of file.

    Returns
    -------
    ExportText
        The lines (CRLF and LF both accepted); the header decoded leniently, the
        data lines as strict UTF-8.

    Raises
    ------
    InputError
        Missing, not a regular file, too large, empty, binary, UTF-16 or truncated file;
        a line too long; a data line that is not UTF-8 text (naming the line and the byte).
    """
    ex = read_export_bytes(path, what, header_end, limit_name)
    return ExportText(ex.head + [t for _, t in ex.data_lines()], ex.n_header,
                      ex.header_encoding)


_NUMBER_BYTES = b"0123456789eE+-. \t\r\n"


def numeric_rows(ex: ExportBytes, ncol: int, slow_row: Callable[[int, str], list | None],
                 sep: str | None = None, commas: bool = False, usecols: bool = False
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The rows of numbers of an export's data lines, and their 1-based lines.

    Each chunk of lines goes through pandas' C parser (``sep``; None: runs of blanks,
    after ``commas`` are made blanks) when it holds nothing but the bytes of numbers and
    separators; it is kept when it gives one finite row of ``ncol`` values per line.
    Otherwise the chunk is scanned line by line by ``slow_row(line, text)``, which returns
    the row's values (None for a blank line) or raises the InputError naming the place.
    """
    import pandas as pd

    raw = ex.raw
    # a row of ncol numbers takes at least 2 ncol bytes (a digit and a separator each):
    # blank lines cannot make the array larger than the bytes can fill (50 million blank
    # lines would otherwise reserve 3 GB for a 50 MB file)
    total = max(min(ex.n_lines - ex.n_header, (len(raw) - ex.body_start) // (2 * ncol) + 1), 0)
    values = np.empty((total, ncol))
    src = np.empty(total, dtype=np.int64)
    allowed = _NUMBER_BYTES + (b"," if commas or sep == "," else b"")
    to_blank = bytes.maketrans(b",", b" ") if commas else None
    opts = {"sep": r"\s+" if sep is None else sep, "header": None, "dtype": np.float64,
            "engine": "c", "quoting": csv.QUOTE_NONE}
    if usecols:
        opts["usecols"] = range(ncol)
    k = 0
    for s, e, before in ex.chunks():
        chunk = raw[s:e]
        nlines = chunk.count(b"\n")
        arr = None
        if not chunk.translate(None, allowed):  # digits, signs, points, exponents, blanks
            if to_blank is not None:
                chunk = chunk.translate(to_blank)
            try:
                arr = pd.read_csv(io.BytesIO(chunk), **opts).to_numpy(dtype=np.float64)
            except pd.errors.EmptyDataError:  # blank lines only
                arr = np.empty((0, ncol))
            except (ValueError, pd.errors.ParserError):
                arr = None
            if arr is not None and (arr.shape[1:] != (ncol,) or not np.isfinite(arr).all()):
                arr = None
            lines = None
            if arr is not None:  # the parser skips blank lines: which lines are the rows?
                lines = (np.arange(nlines) if arr.shape[0] == nlines
                         else _nonblank_lines(chunk))
                if lines.size != arr.shape[0] or k + lines.size > total:
                    arr = None
        del chunk
        if arr is not None:
            values[k:k + arr.shape[0]] = arr
            src[k:k + arr.shape[0]] = before + 1 + lines
            k += arr.shape[0]
            continue
        for line, text in ex.data_lines(s, e, before):
            row = slow_row(line, text)
            if row is not None:
                values[k] = row
                src[k] = line
                k += 1
    return values[:k], src[:k]


def _nonblank_lines(chunk: bytes) -> np.ndarray:
    """0-based indexes of the lines of ``chunk`` (whole lines, of number bytes and blanks
    only) that hold something besides blanks; vectorised, so that a file of millions of
    blank lines costs what its bytes cost, not a Python loop per line."""
    b = np.frombuffer(chunk, dtype=np.uint8)
    ends = np.flatnonzero(b == 10)
    solid = np.cumsum((b != 32) & (b != 9) & (b != 13) & (b != 10))
    starts = np.concatenate([[0], ends[:-1] + 1])
    before = np.where(starts > 0, solid[np.maximum(starts - 1, 0)], 0)
    return np.flatnonzero(solid[ends] - before > 0)


def parse_float(tok: str, path: Path, line: int, column: str) -> float:
    """One finite float from a numeric cell, or an InputError naming the cell.

    Strict: ASCII digits with an optional sign, point and exponent, as ANSYS
    writes them (``-3.1e+001``, ``0.e+000``, ``1.``). Python's ``float`` would
    also take ``1_000``, non-ASCII digits and surrounding blanks; none of them
    is an export's number.
    """
    if _NUMBER.fullmatch(tok):
        v = float(tok)
        if v - v == 0.0:  # finite (1e400 overflows to inf)
            return v
    elif not _NON_FINITE.fullmatch(tok):
        hint = None
        if "," in tok and _NUMBER.fullmatch(tok.replace(",", ".", 1)):
            hint = "a decimal comma? export with '.' as the decimal separator"
        raise InputError(f"non-numeric value {quote(tok)}; expected a number", path, line,
                         column, hint=hint)
    raise InputError(f"value {quote(tok)} is not finite; expected a finite number", path, line,
                     column)
