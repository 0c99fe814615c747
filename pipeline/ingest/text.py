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
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError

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


def read_export(path: Path, what: str,
                header_end: Callable[[list[str]], int]) -> ExportText:
    """Read a text export, refusing empty, binary, UTF-16 and truncated files.

    Parameters
    ----------
    path : Path
        File to read.
    what : str
        What the file should be, for the messages ("Fluent report file").
    header_end : callable
        Given the file's lines (decoded byte for byte as Latin-1, so ASCII text is
        exact), returns how many lines at the top are header (free text).

    Returns
    -------
    ExportText
        The lines (CRLF and LF both accepted); the header decoded leniently, the
        data lines as strict UTF-8.

    Raises
    ------
    InputError
        Missing, empty, binary, UTF-16 or truncated file; a data line that is not
        UTF-8 text (naming the line and the byte).
    """
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{what} not found", path) from None
    except IsADirectoryError:
        raise InputError(f"expected a {what}, found a directory", path) from None
    if not raw.strip():
        raise InputError(f"empty file; expected a {what}", path, 1)
    utf16 = utf16_note(raw)
    if utf16:
        raise InputError(f"{utf16}; expected a {what} as UTF-8 or ASCII text", path, 1,
                         hint="export it as UTF-8 or ASCII text, not as a UTF-16 or binary file")
    if b"\x00" in raw[:65536]:
        line = raw[: raw.index(b"\x00")].count(b"\n") + 1
        raise InputError(f"binary content (NUL byte); expected a {what} as text", path, line,
                         hint="export it as text, not as a binary or UTF-16 file")
    if not raw.endswith(b"\n"):
        raise InputError("the last line has no line break: the file looks truncated (an export "
                         "that was cut off or is still being written)", path,
                         raw.count(b"\n") + 1,
                         hint="re-export the file; if it is complete, end it with a line break")
    if raw.isascii():  # the common case: one decode, nothing to choose
        lines = _split(raw.decode("ascii"))
        return ExportText(lines, min(header_end(lines), len(lines)), "utf-8")
    n = min(header_end(_split(raw.decode("latin-1"))), raw.count(b"\n"))
    cut = 0
    for _ in range(n):
        cut = raw.index(b"\n", cut) + 1
    head, enc = decode_header(raw[:cut])
    try:
        body = raw[cut:].decode("utf-8")
    except UnicodeDecodeError as exc:
        k = cut + exc.start
        raise InputError(f"not UTF-8 text (byte {k}: {raw[k:k + 1]!r}) in a data line; "
                         f"expected a {what} whose data lines hold numbers only", path,
                         raw[:k].count(b"\n") + 1,
                         hint="re-export the file; the title and column lines may be in the "
                              "Windows code page, the data lines must be plain numbers") from None
    return ExportText(_split(head) + _split(body), n, enc)


def utf16_note(raw: bytes) -> str | None:
    """'UTF-16 text (...)' if ``raw`` looks like UTF-16 or UTF-32 (a byte-order mark, or a
    NUL in every other byte of ASCII text), else None."""
    boms = ((b"\xff\xfe\x00\x00", "UTF-32"), (b"\x00\x00\xfe\xff", "UTF-32"),
            (b"\xff\xfe", "UTF-16"), (b"\xfe\xff", "UTF-16"))
    for bom, name in boms:
        if raw.startswith(bom):
            return f"{name} text (byte-order mark {bom.hex(' ')})"
    head = raw[:512]
    if len(head) >= 8 and (head[1::2].count(0) >= 0.9 * len(head[1::2])
                           or head[0::2].count(0) >= 0.9 * len(head[0::2])):
        return "UTF-16 text without a byte-order mark (every other byte is NUL)"
    return None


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
        raise InputError(f"non-numeric value {tok!r}; expected a number", path, line, column,
                         hint=hint)
    raise InputError(f"value {tok!r} is not finite; expected a finite number", path, line,
                     column)
