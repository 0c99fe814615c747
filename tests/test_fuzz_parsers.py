"""Property tests: mutated Fluent and Mechanical exports either parse or raise InputError.

Each example starts from a valid file (a slice of the reference dataset's
exports, kept small so that many examples run quickly) and applies random byte-
or text-level mutations: bytes replaced, inserted or deleted, the file cut,
lines dropped, duplicated or swapped, cells replaced by arbitrary text. The
parser must return a result or raise the project's own error
(``pipeline.errors.PipelineError``), never anything else (no IndexError,
UnicodeError, numpy or pandas errors, and no numpy RuntimeWarning such as an
overflowing cast, which would mean a silently wrong number). Derandomized, no example database: CI
runs the same examples every time.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.errors import PipelineError
from pipeline.ingest import fluent, mechanical

from conftest import REPO

REF = REPO / "data" / "raw" / "reference"
SETTINGS = settings(max_examples=200, derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


def _head(path: Path, n_lines: int) -> bytes:
    lines = path.read_bytes().splitlines(keepends=True)
    return b"".join(lines[:n_lines])


SEEDS = {
    "fluent": _head(REF / "fluent" / "v10_a+05_b+10.out", 30),
    "monitor": _head(REF / "monitors" / "v10_a+05_b+10.out", 30),
    # the older two-line monitor format, by hand
    "legacy": b'"Drag Convergence"\n"Flow Time" "cd"\n'
              + b"".join(f"{0.005 * k:.5e}     {0.07 + 0.01 / (k + 1):.5e}\n".encode()
                         for k in range(20)),
    "deformation": _head(REF / "mechanical" / "mode_02_z.txt", 30).replace(b"\n", b"\r\n"),
    "frequencies": (REF / "mechanical" / "frequencies.txt").read_bytes(),
    "participation": (REF / "mechanical" / "participation.txt").read_bytes(),
}
PARSERS = {
    "fluent": fluent.parse_report, "monitor": fluent.parse_report,
    "legacy": fluent.parse_report, "deformation": mechanical.parse_deformation,
    "frequencies": mechanical.parse_frequencies,
    "participation": mechanical.parse_participation,
}

# text an export could plausibly be corrupted with
NASTY = st.sampled_from(["", " ", "\t", ",", ";", "\r", "\n", "\r\n", '"', "(", ")", "nan",
                         "NaN", "inf", "-inf", "1e999", "-0", "1.#INF", "0x10", "1_000", "abc",
                         "\x00", "\ufeff", "µ", "\u00a0", "1e+000", "--1", "+", ".", "e5",
                         "[Hz]", "(mm)", "Node Number", '"Time Step"', "9" * 40,
                         "1e20", "-1"])


@st.composite
def byte_mutation(draw, data: bytes) -> bytes:
    kind = draw(st.sampled_from(["replace", "insert", "delete", "cut"]))
    i = draw(st.integers(0, len(data)))
    if kind == "cut":
        return data[:i]
    blob = draw(st.binary(min_size=1, max_size=8))
    if kind == "replace":
        return data[:i] + blob + data[i + len(blob):]
    if kind == "insert":
        return data[:i] + blob + data[i:]
    j = draw(st.integers(i, min(len(data), i + 40)))
    return data[:i] + data[j:]


@st.composite
def text_mutation(draw, data: bytes) -> bytes:
    lines = data.decode("utf-8").splitlines(keepends=True)
    kind = draw(st.sampled_from(["cell", "drop", "dup", "swap", "insert"]))
    k = draw(st.integers(0, len(lines) - 1))
    if kind == "cell":
        cells = lines[k].replace("\t", " ").split(" ")
        c = draw(st.integers(0, len(cells) - 1))
        cells[c] = draw(NASTY | st.text(max_size=6))
        sep = "\t" if "\t" in lines[k] else " "
        lines[k] = sep.join(cells)
    elif kind == "drop":
        del lines[k]
    elif kind == "dup":
        lines.insert(k, lines[k])
    elif kind == "swap":
        m = draw(st.integers(0, len(lines) - 1))
        lines[k], lines[m] = lines[m], lines[k]
    else:
        lines.insert(k, draw(NASTY | st.text(max_size=20)) + "\n")
    return "".join(lines).encode("utf-8", "surrogatepass")


@st.composite
def mutated(draw, kind: str) -> bytes:
    data = SEEDS[kind]
    for _ in range(draw(st.integers(1, 3))):
        data = draw(byte_mutation(data) if draw(st.booleans()) or not _is_utf8(data)
                    else text_mutation(data))
    return data


def _is_utf8(b: bytes) -> bool:
    try:
        b.decode("utf-8")
    except UnicodeDecodeError:
        return False
    return bool(b.strip())


def _check(kind: str, data: bytes, path: Path) -> None:
    path.write_bytes(data)
    try:
        with warnings.catch_warnings():
            # numpy's "invalid value in cast" etc. mean a silently wrong number
            warnings.simplefilter("error", RuntimeWarning)
            out = PARSERS[kind](path)
    except PipelineError as exc:
        assert str(path) in str(exc)  # every error names the file
        return
    # parsed: the result must be usable (finite numbers)
    if isinstance(out, fluent.ReportFile):
        assert np.isfinite(out.values).all() and out.values.shape[1] == len(out.columns)
    elif isinstance(out, mechanical.DeformationExport):
        assert np.isfinite(out.xyz).all() and np.isfinite(out.value).all()
        assert np.unique(out.node).size == out.node.size
    else:
        assert np.isfinite(out.drop(columns="mode").to_numpy(float)).all()


def test_seeds_parse():
    with tempfile.TemporaryDirectory() as d:
        for kind, data in SEEDS.items():
            p = Path(d) / f"seed_{kind}.txt"
            p.write_bytes(data)
            PARSERS[kind](p)


@pytest.mark.parametrize("kind", sorted(SEEDS))
def test_mutations_parse_or_raise_input_error(kind):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"{kind}.out"

        @SETTINGS
        @given(data=mutated(kind))
        def run(data):
            _check(kind, data, path)

        run()
