"""Shared text-file helpers for the ANSYS export parsers."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError


def read_text(path: Path, what: str) -> list[str]:
    """Lines of a checked text export (see `read_checked`)."""
    return read_checked(path, what).splitlines()


def read_checked(path: Path, what: str) -> str:
    """Read a text export as lines, refusing empty, binary and non-UTF-8 files.

    Parameters
    ----------
    path : Path
        File to read.
    what : str
        What the file should be, for the messages ("Fluent report file").

    Returns
    -------
    str
        The text (CRLF and LF both accepted).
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
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise InputError(f"not UTF-8 text (byte {exc.start}: {raw[exc.start:exc.start + 1]!r}); "
                         f"expected a {what}", path, line,
                         hint="re-export the file as UTF-8 or ASCII") from None
    if not raw.endswith(b"\n"):
        raise InputError("the last line has no line break: the file looks truncated (an export "
                         "that was cut off or is still being written)", path,
                         raw.count(b"\n") + 1,
                         hint="re-export the file; if it is complete, end it with a line break")
    return text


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
    """One finite float from a numeric cell, or an InputError naming the cell."""
    try:
        v = float(tok)
    except ValueError:
        raise InputError(f"non-numeric value {tok!r}; expected a number", path, line,
                         column) from None
    if v != v or v in (float("inf"), float("-inf")):
        raise InputError(f"value {tok!r} is not finite; expected a finite number", path, line,
                         column)
    return v
