"""The project's error types.

Every problem with a user's input is raised as :class:`InputError` (a
``ValueError``) that names the file, the place in it (line and/or column) and
what was expected, so the message alone tells the user what to fix. The CLI
turns it into a one-paragraph message and exit status 2.
"""

from __future__ import annotations

from pathlib import Path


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
        self.message = message
        self.path = None if path is None else str(path)
        self.line = line
        self.column = column
        self.hint = hint
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = []
        if self.path is not None:
            where.append(self.path)
        if self.line is not None:
            where.append(f"line {self.line}")
        if self.column is not None:
            where.append(f"column {self.column!r}" if isinstance(self.column, str)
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
