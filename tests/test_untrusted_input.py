"""A dataset folder is untrusted input (issue 19): the input-safety contract of
docs/errors.md.

Each case builds a variant of the reference dataset the way the bad-input corpus does
(``tests/test_bad_input_corpus.py``: hard links to a private copy, a changed file
unlinked and rewritten), then runs ``python -m pipeline ingest`` on it in a subprocess
under an address-space limit (``RLIMIT_AS``) and a wall-clock timeout, so that a
regression shows as a failed assertion and never as a hung or killed test run. Every
refusal must

- exit with status 2, one message naming the file (and the line or key where known)
  and what was expected, no traceback, and a bounded stderr;
- leave the output folder empty;
- stay within the contract's budget, measured here: the wall-clock time, and the
  child's peak resident memory (``ru_maxrss`` of that child alone, from a small launcher).

The measurements are printed (``pytest -s``) and written to
``test-artifacts/refusal_budget.json``.
"""

from __future__ import annotations

import json
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml
from test_bad_input_corpus import (
    F0,
    KEEP_CONDITIONS,
    REPO,
    _private_copy,
    fluent_cell,
    insert_manifest_line,
    lines_of,
    manifest_line,
    put,
)

BUDGET_S = 10.0
"""The contract's time budget for any refusal (docs/errors.md)."""
BUDGET_BYTES = 1 << 30
"""The contract's memory budget for any refusal: peak resident memory."""
ADDRESS_SPACE = 3 << 29
"""RLIMIT_AS of the child, 1.5 GiB: a runaway allocation fails at once instead of
swapping or taking the machine (the pipeline's imports reserve about 0.4 GiB)."""
TIMEOUT_S = 60.0
"""The child is killed after this long: a blocked read (a named pipe) fails the test."""
MANIFEST = "manifest.yaml"
MEASURED: dict[str, dict] = {}


@dataclass(frozen=True)
class Refusal:
    """A hostile or careless variant: ``build(root)`` makes it and returns what it computed
    (``line``); ``file`` is the file the message must name (relative to the folder)."""

    id: str
    what: str
    build: Callable[[Path], dict | None]
    file: str
    match: str
    line_of: str | None = None     # the message names the manifest line holding this
    env: dict = field(default_factory=dict)


# -- builders ---------------------------------------------------------------------------------

def _generator(text: str) -> Callable[[Path], dict]:
    """Insert ``text`` (lines, two-space indented) at the top of the free-form generator:
    section; the expected line is that of the line holding ``*`` (an alias), or the first."""
    def f(root: Path) -> dict:
        k = insert_manifest_line(root, "  program: airship_datasets.generate", text)
        rows = text.split("\n")
        alias = next((i for i, r in enumerate(rows) if "*" in r), 0)
        return {"line": k + alias}
    return f


LAUGHS = "\n".join(["  laughs:", "    a: &a [" + ", ".join(["lol"] * 9) + "]"]
                   + [f"    {b}: &{b} [" + ", ".join([f"*{a}"] * 9) + "]"
                      for a, b in zip("abcdefgh", "bcdefghi")])
"""The "billion laughs": 9 levels of 9 aliases, 9^9 = 3.9e8 values from 1 KB."""


def _fifo(rel: str) -> Callable[[Path], None]:
    def f(root: Path) -> None:
        (root / rel).unlink()
        os.mkfifo(root / rel)
    return f


def _link(rel: str, target: str) -> Callable[[Path], None]:
    def f(root: Path) -> None:
        (root / rel).unlink()
        (root / rel).symlink_to(target)
    return f


def _loop(rel: str) -> Callable[[Path], None]:
    """``rel`` -> ``rel.loop`` -> ``rel``: a symbolic link loop."""
    def f(root: Path) -> None:
        p = root / rel
        p.unlink()
        p.symlink_to(p.name + ".loop")
        (p.parent / (p.name + ".loop")).symlink_to(p.name)
    return f


def _directory(rel: str) -> Callable[[Path], None]:
    def f(root: Path) -> None:
        (root / rel).unlink()
        (root / rel).mkdir()
    return f


def _cell(rel: str, row: int, col: str, value: str) -> Callable[[Path], dict]:
    """Replace one cell of data row ``row`` of a Fluent file (the corpus's fluent_cell)."""
    return lambda root: {"line": fluent_cell(root / rel, row, col, value)}


def _nth_mode(n: int) -> Callable[[Path], dict]:
    """Nothing changed; the expected line is that of the n-th entry of structure.modes."""
    def f(root: Path) -> dict:
        ls = lines_of(root / MANIFEST)
        return {"line": [i for i, ln in enumerate(ls, 1) if ln.startswith("  - mode:")][n - 1]}
    return f


def _conditions(n: int) -> Callable[[Path], dict]:
    """A manifest listing ``n`` conditions (about 90 bytes each), all on one report file."""
    def f(root: Path) -> dict:
        p = root / MANIFEST
        ls = lines_of(p)
        a = next(i for i, ln in enumerate(ls) if ln.startswith("  conditions:"))
        b = next(i for i, ln in enumerate(ls) if ln.startswith("monitors:"))
        rows = [f"  - {{id: c{i:06d}, V_m_s: 5.0, alpha_deg: {i * 1e-3:.3f}, beta_deg: 0.0, "
                f"file: {F0}}}\n" for i in range(n)]
        put(p, "".join(ls[: a + 1] + rows + ls[b:]))
        return {"line": a + 1 + 10_001}
    return f


def _oversized_manifest(root: Path) -> None:
    p = root / MANIFEST
    pad = ("# " + "x" * 98 + "\n") * (17 * 1024 * 1024 // 100)
    put(p, p.read_bytes() + pad.encode())


def _sparse_beyond_limit(rel: str, size: int) -> Callable[[Path], None]:
    """The export's own bytes, then a hole up to ``size`` bytes: a file beyond the limit
    that takes no disk space and is never read."""
    def f(root: Path) -> None:
        p = root / rel
        data = p.read_bytes()
        put(p, data)
        with open(p, "r+b") as fh:
            fh.truncate(size)
    return f


GIB = 1 << 30
CASES = [
    Refusal("billion-laughs", "9 levels of 9 aliases under generator: (3.9e8 values from "
            "1 KB)", _generator(LAUGHS), MANIFEST, r"YAML alias \*a \(anchored at line \d+\): "
            "anchors and aliases are refused"),
    Refusal("self-alias", "a self-referencing alias under generator: (&s [*s])",
            _generator("  self: &s [*s]"), MANIFEST, r"YAML alias \*s .*refer to themselves"),
    Refusal("duplicate-anchor", "one anchor twice (the loader's explanation has two parts)",
            _generator("  one: &x 1\n  two: &x 2"), MANIFEST,
            r"invalid YAML: found duplicate anchor.*first occurrence at line \d+, column \d+; "
            r"second occurrence"),
    Refusal("yaml-context", "an unclosed flow list (the loader's context and problem)",
            _generator("  open: [1, 2"), MANIFEST,
            r"invalid YAML: while parsing a flow sequence at line \d+, column \d+; did not find "
            r"expected ',' or '\]' \(line \d+, column \d+\)"),
    Refusal("manifest-fifo", "manifest.yaml is a named pipe (blocked ingest for ever)",
            _fifo(MANIFEST), MANIFEST, r"a named pipe \(FIFO\), not a regular file"),
    Refusal("manifest-symlink-loop", "manifest.yaml is a symbolic link loop",
            _loop(MANIFEST), MANIFEST, "symbolic link loop"),
    Refusal("data-fifo", "a Fluent report file is a named pipe", _fifo(F0), MANIFEST,
            r"aero.conditions\[0\].file = 'fluent/v05_a-20_b\+00.out' is a named pipe \(FIFO\)"
            ", not a regular file", line_of=f"file: {F0}"),
    Refusal("data-symlink-loop", "a Fluent report file is a symbolic link loop (was a "
            "RuntimeError traceback, exit 1)", _loop(F0), MANIFEST,
            r"aero.conditions\[0\].file = .* is a symbolic link loop", line_of=f"file: {F0}"),
    Refusal("data-dangling-link", "a Fluent report file is a link to a missing file",
            _link(F0, "gone.out"), MANIFEST,
            r"is a dangling symbolic link \(to 'gone.out', which does not exist\)",
            line_of=f"file: {F0}"),
    Refusal("data-directory", "a Fluent report file is a directory", _directory(F0), MANIFEST,
            r"is a directory, not a regular file", line_of=f"file: {F0}"),
    Refusal("data-device-link", "a Fluent report file links to /dev/zero", _link(
        F0, "/dev/zero"), MANIFEST, "resolves outside the dataset folder", line_of=f"file: {F0}"),
    Refusal("cell-10M-chars", "a 10-million-character cell (was a 10 MB message)",
            _cell(F0, 10, "cm", "x" * 10_000_000), F0,
            r"a line of 1000\d{4} bytes, above the limit of 1048576 bytes per line"),
    Refusal("cell-500k-chars", "a 500,000-character non-numeric cell: quoted to 80 "
            "characters", _cell(F0, 10, "cm", "y" * 500_000), F0,
            r"non-numeric value 'y{80}\.\.\.' \(500000 characters\)"),
    Refusal("manifest-10M-value", "a 10-million-character value under generator:",
            _generator("  note: " + "z" * 10_000_000), MANIFEST,
            r"generator.note: the value 'z{40}\.\.\.' \(10000000 characters\) is too long; "
            r"expected at most 65536 characters"),
    Refusal("conditions-100k", "a manifest of 100,000 conditions, 9 MB (was 30 s and 1.1 GB)",
            _conditions(100_000), MANIFEST, r"aero.conditions: more than 10000 entries "
            r"\(entry 10001 is at line \d+\); expected at most 10000 conditions"),
    Refusal("manifest-17MiB", "manifest.yaml padded to 17 MiB", _oversized_manifest,
            MANIFEST, r"MiB \(\d+ bytes\), above the limit of 16 MiB \(16777216 bytes\)"),
    Refusal("manifest-deep", "a list nested 40 deep under generator:",
            _generator("  deep: " + "[" * 40 + "]" * 40), MANIFEST,
            "nested more than 32 levels deep"),
    Refusal("manifest-many-values", "300,000 values in one list under generator:",
            _generator("  many: [" + "0, " * 300_000 + "]"), MANIFEST,
            "more than 250000 YAML values"),
    Refusal("fluent-beyond-1GiB", "a Fluent history of 1 GiB + 1 byte (sparse: never "
            "written, never read)", _sparse_beyond_limit(F0, GIB + 1), F0,
            r"1 GiB \(1073741825 bytes\), above the limit of 1 GiB \(1073741824 bytes\) for a "
            r"Fluent report file; expected a smaller file \(aero.conditions\[0\].file, "
            r"manifest.yaml line \d+\)"),
    Refusal("fluent-beyond-env-limit", "PIPELINE_MAX_EXPORT_BYTES=4096 (how a test or a small "
            "node lowers the limit)", lambda root: None, F0,
            r"KiB \(\d+ bytes\), above the limit of 4 KiB \(4096 bytes\) for a Fluent report "
            r"file.*PIPELINE_MAX_EXPORT_BYTES", env={"PIPELINE_MAX_EXPORT_BYTES": "4096"}),
    Refusal("modes-beyond-env-limit", "PIPELINE_MAX_MODES=5 with 10 modes listed",
            _nth_mode(6), MANIFEST,
            r"structure.modes: more than 5 entries \(entry 6 is at line \d+\); expected at most "
            "5 modes", env={"PIPELINE_MAX_MODES": "5"}),
]
BY_ID = {c.id: c for c in CASES}
assert len(BY_ID) == len(CASES)


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    """A private copy of the reference dataset, cut to its first conditions."""
    return _private_copy(tmp_path_factory.mktemp("untrusted") / "reference", KEEP_CONDITIONS)


LAUNCHER = """
import json, os, sys
pid = os.fork()
if pid == 0:
    os.execv(sys.executable, [sys.executable, "-m", "pipeline", *sys.argv[2:]])
_, status, usage = os.wait4(pid, 0)
code = os.waitstatus_to_exitcode(status)
with open(sys.argv[1], "w") as f:
    json.dump({"maxrss_kib": usage.ru_maxrss, "rc": code}, f)
sys.exit(code if code >= 0 else 128 - code)
"""
"""A small process that runs the pipeline as its own child and reports that child's
rusage: forked from this small launcher, the child's peak is its own (a child forked from
the test process itself would count this process's copy before its exec)."""


def run_limited(args: list[str], env: dict, cwd: Path) -> dict:
    """Run ``python -m pipeline <args>`` under RLIMIT_AS and a timeout; the child's own
    wall time and peak resident memory (the rusage of that child alone, through
    :data:`LAUNCHER`)."""
    def limit_memory() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))

    full_env = {**os.environ, **env,
                "PYTHONPATH": os.pathsep.join(filter(None, [str(REPO),
                                                            os.environ.get("PYTHONPATH")]))}
    err_path = cwd / "stderr.txt"
    usage_path = cwd / "usage.json"
    usage_path.unlink(missing_ok=True)
    with open(err_path, "wb") as err:
        t0 = time.perf_counter()
        p = subprocess.Popen([sys.executable, "-c", LAUNCHER, str(usage_path), *args],
                             stdout=err, stderr=err, env=full_env, cwd=cwd,
                             preexec_fn=limit_memory, start_new_session=True)
        timed_out = False
        try:
            p.wait(timeout=TIMEOUT_S)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            timed_out = True
        seconds = time.perf_counter() - t0
    rec = json.loads(usage_path.read_text()) if usage_path.is_file() else {}
    return {"rc": rec.get("rc", p.returncode), "stderr": err_path.read_text(errors="replace"),
            "seconds": seconds, "peak_bytes": rec.get("maxrss_kib", 0) * 1024,
            "timed_out": timed_out}


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_refused_within_budget(case, base, tmp_path, record_property):
    root = tmp_path / "reference"
    shutil.copytree(base, root, copy_function=os.link, symlinks=True)
    exp = case.build(root) or {}
    if case.line_of is not None:
        exp["line"] = manifest_line(root, case.line_of)
    out = tmp_path / "processed" / "ingest"
    r = run_limited(["ingest", "--dataset-dir", str(root), "--out-dir", str(out)],
                    case.env, tmp_path)
    MEASURED[case.id] = {"what": case.what, "seconds": round(r["seconds"], 2),
                         "peak_MiB": round(r["peak_bytes"] / 2**20), "rc": r["rc"]}
    record_property("seconds", r["seconds"])
    record_property("peak_bytes", r["peak_bytes"])
    print(f"\n{case.id}: {r['seconds']:.2f} s, {r['peak_bytes'] / 2**20:.0f} MiB peak")
    err = r["stderr"]
    assert not r["timed_out"], f"no answer within {TIMEOUT_S} s (blocked?)"
    assert r["rc"] == 2, err[-3000:]
    assert "Traceback" not in err, err[-3000:]
    errors = [ln for ln in err.splitlines() if " ERROR pipeline: " in ln]
    assert len(errors) == 1, err[-3000:]
    msg = errors[0].split(" ERROR pipeline: ", 1)[1]
    MEASURED[case.id]["message"] = msg.replace(f"{root.resolve()}/", "").replace(
        f"{root}/", "").replace(str(root), "<dataset>")
    assert len(err) < 3000 and len(msg) < 1500, f"{len(err)} characters on stderr"
    assert msg.startswith(f"{root / case.file}") or msg.startswith(
        f"{(root / case.file).resolve()}"), msg
    line = exp.get("line")
    if line is not None:
        assert f"line {line}:" in msg or f"line {line}," in msg, msg
    assert re.search(case.match, msg), msg
    assert not out.exists() or not any(out.rglob("*")), sorted(out.rglob("*"))
    assert r["seconds"] < BUDGET_S, f"{r['seconds']:.1f} s"
    assert r["peak_bytes"] < BUDGET_BYTES, f"{r['peak_bytes'] / 2**20:.0f} MiB"


def _blank_lines(rel: str, n: int) -> Callable[[Path], None]:
    """``n`` blank lines after the first data row (skipped, as before issue 19; they must
    cost what their bytes cost: a preallocation per line took 3 GB for 50 MB, a Python
    loop per line 45 s)."""
    def f(root: Path) -> None:
        p = root / rel
        ls = lines_of(p)
        put(p, "".join(ls[:4]) + "\n" * n + "".join(ls[4:]))
    return f


def _long_history(rel: str, rows: int) -> Callable[[Path], None]:
    """The report file continued to ``rows`` steps (the same columns, time step 0.02 s)."""
    def f(root: Path) -> None:
        import numpy as np

        p = root / rel
        ls = lines_of(p)
        k = np.arange(rows)
        v = np.sin(np.outer(k, np.arange(1, 7)) * 1e-3) * 0.1
        body = "\n".join(f"{i} " + " ".join(map(repr, r.tolist())) + f" {0.02 * i!r}"
                         for i, r in zip(k.tolist(), v))
        put(p, "".join(ls[:3]) + body + "\n")
    return f


def _restart_every_5_rows(rel: str, rows: int) -> Callable[[Path], None]:
    """A history that restarts from its last step every 5 rows (the fewest a restart may
    have): valid, and resolved in linear time (it was quadratic: 84 s for 200,000 rows)."""
    def f(root: Path) -> None:
        p = root / rel
        ls = lines_of(p)
        out, step = [], 0
        while len(out) < rows:
            for _ in range(5):
                out.append(f"{step} 0.1 0.1 0.1 0.1 0.1 0.1 {0.02 * step!r}\n")
                step += 1
            step -= 1
        put(p, "".join(ls[:3] + out))
    return f


ACCEPTED = [
    ("blank-lines-50M", "50 million blank lines (50 MB) in a Fluent history",
     _blank_lines(F0, 50_000_000), 1 << 30),
    ("history-250k-rows", "a Fluent history of 250,000 rows (36 MB)",
     _long_history(F0, 250_000), 500 << 20),
    ("restart-every-5-rows", "200,000 rows restarting every 5 rows (40,000 restarts)",
     _restart_every_5_rows(F0, 200_000), 500 << 20),
]


@pytest.mark.parametrize("cid, what, build, peak", ACCEPTED, ids=[a[0] for a in ACCEPTED])
def test_accepted_in_bounded_memory(cid, what, build, peak, base, tmp_path):
    """What is valid stays accepted, in memory bounded by its size (ingest of the
    aerodynamic part): about 3.5 times the history plus the interpreter."""
    root = tmp_path / "reference"
    shutil.copytree(base, root, copy_function=os.link)
    build(root)
    out = tmp_path / "processed" / "ingest"
    r = run_limited(["ingest", "--dataset-dir", str(root), "--out-dir", str(out),
                     "--part", "aero"], {}, tmp_path)
    print(f"\n{cid}: {r['seconds']:.2f} s, {r['peak_bytes'] / 2**20:.0f} MiB peak (accepted)")
    assert r["rc"] == 0, r["stderr"][-3000:]
    assert (out / "coefficient_histories.parquet").is_file()
    assert r["seconds"] < BUDGET_S, f"{r['seconds']:.1f} s"
    assert r["peak_bytes"] < peak, f"{r['peak_bytes'] / 2**20:.0f} MiB"


def test_write_measurements():
    """The measurements of this run, for the docs (``scripts/error_catalogue.py --safety``)
    and the issue (run after the cases)."""
    if len(MEASURED) < len(CASES):
        pytest.skip("not every refusal ran")
    out = REPO / "test-artifacts" / "refusal_budget.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(MEASURED, indent=1) + "\n")


def test_docs_list_every_refusal():
    """docs/errors.md holds the table of every case (scripts/error_catalogue.py --safety)."""
    doc = (REPO / "docs" / "errors.md").read_text()
    missing = [c.id for c in CASES if f"| `{c.id}` |" not in doc]
    assert not missing, f"rerun scripts/error_catalogue.py --safety; missing {missing}"


# -- what stays accepted, and the pieces ------------------------------------------------------

def test_json_manifest_on_one_line_is_accepted(base, tmp_path):
    """A manifest written by json.dump (valid YAML, one line) is accepted: the manifest has
    no line-length limit of its own, only its size and its values' lengths."""
    from pipeline.manifest import load_manifest

    root = tmp_path / "reference"
    shutil.copytree(base, root, copy_function=os.link)
    doc = yaml.safe_load((root / MANIFEST).read_text())
    put(root / MANIFEST, json.dumps(doc))
    assert (root / MANIFEST).read_text().count("\n") == 0
    assert load_manifest(root).data == doc


def test_bounded_json_stops_at_the_cut():
    """The report's manifest page: 10^8 shared values serialise to the cut, at once."""
    from pipeline.report import MANIFEST_CHARS, bounded_json

    row = ["lol"] * 10_000
    huge = {"generator": {"laughs": [row] * 10_000}}  # 10^8 strings, 80 KB of memory
    t0 = time.perf_counter()
    text = bounded_json(huge, MANIFEST_CHARS)
    assert time.perf_counter() - t0 < 1.0
    assert MANIFEST_CHARS < len(text) < MANIFEST_CHARS + 100
    assert text.endswith("(cut at 20000 characters; the whole is in manifest.yaml)")
    loop: list = []
    loop.append(loop)
    assert "not shown in full" in bounded_json(loop, 100)
    assert bounded_json({"a": [1, 2]}, 100) == json.dumps({"a": [1, 2]}, indent=1)


def test_quote_says_how_long():
    from pipeline.errors import InputError, quote

    assert quote("abc") == "'abc'"
    q = quote("x" * 10_000_000)
    assert q == "'" + "x" * 80 + "...' (10000000 characters)"
    e = InputError("m" * 100_000, "f.txt", 3, hint="h" * 5000)
    assert len(str(e)) < 5200 and "more characters cut" in str(e)


def test_limits_are_read_from_the_environment(monkeypatch):
    from pipeline.errors import ConfigError
    from pipeline.safety import LIMITS, limit

    assert limit("export_bytes") == LIMITS["export_bytes"].default == 1 << 30
    monkeypatch.setenv("PIPELINE_MAX_EXPORT_BYTES", "2_000")
    assert limit("export_bytes") == 2000
    monkeypatch.setenv("PIPELINE_MAX_EXPORT_BYTES", "lots")
    with pytest.raises(ConfigError, match="PIPELINE_MAX_EXPORT_BYTES = 'lots' is not a "
                                          "positive whole number"):
        limit("export_bytes")


SHIPPED = ("reference", "skyship_b", "lowalt_a")


def test_real_exports_and_shipped_datasets_are_far_within_the_limits():
    """The limits are generous: every shipped and real export is at least 100 times below
    its limit, and the shipped manifests below theirs."""
    from pipeline.safety import LIMITS

    files = [p for d in SHIPPED for p in (REPO / "data" / "raw" / d).rglob("*")
             if p.is_file() and p.name != MANIFEST]
    real = REPO / ".." / "shared" / "real-exports"
    files += [p for p in real.rglob("*") if p.is_file() and p.suffix != ".md"]
    for p in files:
        cap = LIMITS["rst_bytes" if p.suffix == ".rst" else "export_bytes"].default
        assert p.stat().st_size * 100 < cap, p
        longest = max(map(len, p.read_bytes().split(b"\n")))
        assert longest * 100 < LIMITS["line_bytes"].default or p.suffix == ".rst", p
    for d in SHIPPED:
        doc = yaml.safe_load((REPO / "data" / "raw" / d / MANIFEST).read_text())
        assert len(doc["aero"]["conditions"]) * 10 < LIMITS["conditions"].default
        assert len(doc["structure"].get("modes", [])) * 10 < LIMITS["modes"].default
