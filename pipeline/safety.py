"""What a dataset folder may hold: the input-safety limits and the regular-file checks.

A dataset folder is untrusted input (issue 19): it travels between colleagues, from
suppliers and shared drives onto clusters. Whatever it holds, a stage must end with
one message and exit status 2 (or succeed) in bounded time and memory, and never
block. The contract is stated in docs/errors.md ("The input-safety contract"); this
module holds its limits and the checks every opened dataset file goes through:

- :func:`check_regular` stats a path (never opens it): it must be a regular file
  (not a directory, a named pipe, a device or a socket), not a symbolic link loop or
  a dangling link, and not larger than the size limit of its kind;
- :func:`read_regular` reads such a file, opening it non-blocking (a named pipe
  swapped in after the check cannot block) and checking the opened file is the one
  that was checked;
- :func:`limit` is a limit's value: the default here, or the environment variable
  ``PIPELINE_MAX_<NAME>`` (a positive whole number) for a study that needs more.
"""

from __future__ import annotations

import errno
import os
import stat
from dataclasses import dataclass
from pathlib import Path

from .errors import ConfigError, InputError

KIB, MIB, GIB = 1 << 10, 1 << 20, 1 << 30


@dataclass(frozen=True)
class Limit:
    """One limit of the contract: its default and what it bounds (for the messages)."""

    default: int
    what: str


LIMITS: dict[str, Limit] = {
    "manifest_bytes": Limit(16 * MIB, "size of manifest.yaml"),
    "manifest_nodes": Limit(250_000, "YAML values (scalars, lists and mappings) in the manifest"),
    "manifest_depth": Limit(32, "nesting depth of the manifest"),
    "manifest_scalar_chars": Limit(64 * KIB, "length of one manifest value or key"),
    "conditions": Limit(10_000, "flight conditions (aero.conditions)"),
    "modes": Limit(1_000, "modes (structure.modes)"),
    "export_bytes": Limit(1 * GIB, "size of a Fluent report or monitor file, or of a "
                                   "Mechanical deformation export"),
    "table_bytes": Limit(16 * MIB, "size of a Mechanical frequency or participation table"),
    "rst_bytes": Limit(16 * GIB, "size of a MAPDL result file (.rst)"),
    "line_bytes": Limit(1 * MIB, "length of one line of a text export, in bytes"),
}
"""The input limits, by name; ``PIPELINE_MAX_<NAME>`` overrides one (docs/errors.md)."""

def env_name(name: str) -> str:
    """The environment variable that raises the input-size limit ``name``."""
    return f"PIPELINE_MAX_{name.upper()}"


def limit(name: str) -> int:
    """The value of the limit ``name``: ``PIPELINE_MAX_<NAME>`` if set, else the default.

    Read at each call (not at import), so that a test or a job can set it for one run.
    """
    var = env_name(name)
    text = os.environ.get(var)
    if text is None or text.strip() == "":
        return LIMITS[name].default
    try:
        value = int(text.strip().replace("_", ""))
    except ValueError:
        value = 0
    if value <= 0:
        raise ConfigError(f"{var} = {text[:40]!r} is not a positive whole number; expected "
                          f"the {LIMITS[name].what} limit (default {LIMITS[name].default})",
                          "environment", column=var)
    return value


def size_text(n: int) -> str:
    """``1288490189`` -> ``'1.2 GiB (1288490189 bytes)'``."""
    for unit, f in (("GiB", GIB), ("MiB", MIB), ("KiB", KIB)):
        if n >= f:
            return f"{n / f:.3g} {unit} ({n} bytes)"
    return f"{n} bytes"


def limit_hint(name: str) -> str:
    """What to do when the input-size limit ``name`` refuses a real study's file."""
    return (f"if a real study needs more, set the environment variable {env_name(name)} "
            "(docs/errors.md, the input-safety contract)")


_KINDS = {stat.S_ISDIR: "a directory", stat.S_ISFIFO: "a named pipe (FIFO)",
          stat.S_ISCHR: "a character device", stat.S_ISBLK: "a block device",
          stat.S_ISSOCK: "a socket"}


def kind_of(mode: int) -> str:
    """The kind of file a stat ``mode`` is (a directory, a FIFO, ...), for a refusal."""
    for test, name in _KINDS.items():
        if test(mode):
            return name
    return "not a regular file"


def not_regular(path: Path) -> str | None:
    """Why ``path`` cannot be opened as a regular file (never opening it), or None.

    A symbolic link loop, a dangling link, a missing file, or something that is not a
    regular file (directory, named pipe, device, socket).
    """
    try:
        st = os.stat(path)
    except OSError as exc:
        return _stat_failure(path, exc)
    if not stat.S_ISREG(st.st_mode):
        return f"{kind_of(st.st_mode)}, not a regular file"
    return None


def _stat_failure(path: Path, exc: OSError) -> str:
    if exc.errno == errno.ELOOP:
        return "a symbolic link loop"
    if exc.errno in (errno.ENOENT, errno.ENOTDIR):
        if os.path.islink(path):
            try:
                target = os.readlink(path)
            except OSError:
                target = "?"
            return f"a dangling symbolic link (to {target[:200]!r}, which does not exist)"
        return "not found"
    return f"not readable ({os.strerror(exc.errno or 0) or type(exc).__name__})"


def check_regular(path: str | Path, what: str, limit_name: str) -> os.stat_result:
    """Stat ``path`` (without opening it) and refuse anything but a regular file within the
    size limit ``limit_name``.

    Raises
    ------
    InputError
        Naming the file: not found, a dangling link or a link loop, a directory, a named
        pipe, a device or a socket, or larger than the limit (the size and the limit).
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except OSError as exc:
        why = _stat_failure(path, exc)
        raise InputError(f"{why}; expected a {what} (a regular file)", path) from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{kind_of(st.st_mode)}, not a regular file; expected a {what}", path,
                         hint="a dataset folder holds regular files only: replace it by the "
                              "exported file")
    cap = limit(limit_name)
    if st.st_size > cap:
        raise InputError(f"{size_text(st.st_size)}, above the limit of {size_text(cap)} for a "
                         f"{what}; expected a smaller file", path, hint=limit_hint(limit_name))
    return st


def read_regular(path: str | Path, what: str, limit_name: str) -> bytes:
    """The bytes of a regular file within its size limit (see :func:`check_regular`).

    The file is opened non-blocking (a named pipe swapped in after the check returns at
    once instead of waiting for a writer) and the opened file must be the one checked.
    """
    path = Path(path)
    st = check_regular(path, what, limit_name)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise InputError(f"{_stat_failure(path, exc)}; expected a {what}", path) from None
    with os.fdopen(fd, "rb", buffering=0) as fh:
        now = os.fstat(fd)
        if not stat.S_ISREG(now.st_mode) or (now.st_dev, now.st_ino) != (st.st_dev, st.st_ino):
            raise InputError(f"the file was replaced while it was opened ({kind_of(now.st_mode)}"
                             f"); expected a {what}", path)
        data = fh.read(st.st_size + 1)  # one allocation of the file's size, not the limit's
        if len(data) < st.st_size:  # a read returns at most about 2 GiB: read the rest
            parts = [data]
            n = len(data)
            while n <= st.st_size and (block := fh.read(st.st_size + 1 - n)):
                parts.append(block)
                n += len(block)
            data = b"".join(parts)
    if len(data) != st.st_size:
        raise InputError(f"the file changed size while it was read ({st.st_size} bytes, then "
                         f"{'more' if len(data) > st.st_size else len(data)})", path,
                         hint="is it still being written? wait until the export is complete")
    return data


def sha256_regular(path: str | Path, chunk: int = 1 << 20) -> str:
    """SHA-256 of a regular file's bytes, read in blocks; opened non-blocking and refused
    (InputError) if it is not a regular file, so that hashing never waits on a pipe."""
    import hashlib

    path = Path(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise InputError(f"{_stat_failure(path, exc)}; expected a regular file", path) from None
    h = hashlib.sha256()
    with os.fdopen(fd, "rb", buffering=0) as fh:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise InputError(f"{kind_of(mode)}, not a regular file; expected a regular file",
                             path)
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


def inside(root: Path, path: Path, base: Path | None = None
           ) -> tuple[Path | None, str | None]:
    """``path`` resolved, and None; or None and why it cannot be resolved inside ``root``
    (a symbolic link loop, a link that leads outside the folder). ``base``: ``root``
    already resolved."""
    try:
        full = path.resolve()
        base = root.resolve() if base is None else base
    except (RuntimeError, OSError) as exc:  # Python 3.11: RuntimeError on a symlink loop
        if isinstance(exc, RuntimeError) or getattr(exc, "errno", None) == errno.ELOOP:
            return None, "is a symbolic link loop"
        return None, f"cannot be resolved ({type(exc).__name__})"
    if not full.is_relative_to(base):
        return None, "resolves outside the dataset folder"
    return full, None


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
