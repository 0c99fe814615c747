"""The project's error types.

Every problem with a user's input is raised as :class:`InputError` (a
``ValueError``) that names the file, the place in it (line and/or column) and
what was expected, so the message alone tells the user what to fix. The CLI
turns it into a one-paragraph message and exit status 2.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

QUOTE_CHARS = 80
"""An offending value is quoted to at most this many characters (:func:`quote`)."""
MESSAGE_CHARS = 4000
"""A message (and its hint) is cut to this many characters, whatever it quotes."""


def quote(value: Any, limit: int = QUOTE_CHARS) -> str:
    """``repr`` of a value from an input file, cut to ``limit`` characters.

    A longer value is shown by its first ``limit`` characters, an ellipsis and its length:
    ``'xxxxxxxx...' (10000000 characters)``; a message never carries a whole cell of an
    export or a whole manifest value, however long it is.
    """
    text = value if isinstance(value, str) else str(value)
    if len(text) <= limit:
        return repr(text) if isinstance(value, str) else text
    r = repr(text[:limit]) if isinstance(value, str) else text[:limit]
    if isinstance(value, str):
        return f"{r[:-1]}...{r[-1]} ({len(text)} characters)"
    return f"{r}... ({len(text)} characters)"


def quote_list(items: Any, limit: int = 12) -> str:
    """``['a', 'b', ...]`` of at most ``limit`` items, each :func:`quote`-d, with the count of
    the rest (``... and 140 more``)."""
    items = list(items)
    shown = ", ".join(quote(x) for x in items[:limit])
    more = f", ... and {len(items) - limit} more" if len(items) > limit else ""
    return f"[{shown}{more}]"


def _bounded(text: str | None, n: int) -> str | None:
    if text is None or len(text) <= n:
        return text
    return f"{text[: n - 60]} ... [{len(text) - n + 60} more characters cut]"


class PipelineError(Exception):
    """Base class of the errors this package raises on purpose."""


class InputError(PipelineError, ValueError):
    """Bad input data: a file that is missing, malformed or inconsistent.

    Parameters
    ----------
    message : str
        What is wrong and what was expected.
    path : str or Path, optional
        The file concerned.
    line : int, optional
        1-based line number in that file.
    column : str or int, optional
        Column name or 1-based column number.
    hint : str, optional
        What the user can do next.
    """

    def __init__(
        self,
        message: str,
        path: str | Path | None = None,
        line: int | None = None,
        column: str | int | None = None,
        hint: str | None = None,
    ) -> None:
        self.message = _bounded(message, MESSAGE_CHARS)
        self.path = None if path is None else _bounded(str(path), 1000)
        self.line = line
        self.column = column
        self.hint = _bounded(hint, 1000)
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = []
        if self.path is not None:
            where.append(self.path)
        if self.line is not None:
            where.append(f"line {self.line}")
        if self.column is not None:
            where.append(f"column {quote(self.column, 200)}" if isinstance(self.column, str)
                         else f"column {self.column}")
        text = (", ".join(where) + ": " if where else "") + self.message
        if self.hint:
            text += f" ({self.hint})"
        return text


class ConfigError(InputError):
    """A configuration value that is missing, misspelt or out of range."""


class NumericalError(PipelineError):
    """A numerical failure of one case's setup: a design that does not exist or is not
    stable (the LQR's Riccati equation, a gain schedule), an integration that fails.

    Not an input error: the configuration is valid, and the same options may work at
    another parameter point of a sweep. A job or a batch that meets it flags that
    case (status and reason in its artifact and metrics row) and goes on (issue 14).
    """
