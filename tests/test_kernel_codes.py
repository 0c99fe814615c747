"""The compiled code's integers cannot depend on the order of a Python enum (issue 23 §1).

The kernels switch on integers (a law's kind, an allocator, an observer, a thrust model).
pipeline.core.codes writes each once, by name, in the compiled floor (whose every file
keys numba's cache); the option enums map their members to them by value. So an enum
reordered, or a member inserted, leaves every code as it was, and a code changed in
core/codes.py compiles anew.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline import options
from pipeline.core import codes

from conftest import REPO

CODED = (options.ThrustModel, options.Allocation, options.LawKind, options.ObserverKind)


@pytest.mark.parametrize("enum", CODED, ids=lambda e: e.__name__)
def test_a_reordered_enum_keeps_every_code(enum):
    members = [(m.name, m.value) for m in enum]
    for order in (members[::-1], members[1:] + members[:1]):
        # the same class, declared in another order and with a member inserted first
        shuffled = options._Coded(enum.__name__, [("INSERTED", "inserted_first"), *order])
        for name, value in members:
            assert shuffled[name].code == enum[name].code == codes.CODES[enum.__name__][value]
        with pytest.raises(KeyError, match="no kernel code"):
            _ = shuffled["INSERTED"].code
    assert sorted(m.code for m in enum) == list(range(len(enum)))  # one integer each


def test_the_loop_constants_are_the_tables(  # the names the kernels read
):
    assert (codes.PINV, codes.PRIORITIZED, codes.CONSTRAINED) == tuple(
        options.Allocation(v).code for v in ("pinv", "prioritized", "constrained"))
    assert (codes.OPEN_LOOP, codes.COMPUTED_TORQUE, codes.LQR) == tuple(
        options.LawKind(v).code for v in ("open_loop", "computed_torque", "lqr"))
    assert codes.FEEDFORWARD.keys() == {str(f) for f in options.Feedforward}


def _hash(root: Path) -> str:
    out = subprocess.run([sys.executable, "-c", "import pipeline; print(pipeline._source_hash"
                          "(compiled_only=True))"], cwd=root, capture_output=True, text=True,
                         check=True, env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"})
    return out.stdout.strip()


def test_a_changed_code_keys_a_new_cache(tmp_path):
    shutil.copytree(REPO / "pipeline", tmp_path / "pipeline",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    h0 = _hash(tmp_path)
    f = tmp_path / "pipeline" / "core" / "codes.py"
    assert b"import numba" not in f.read_bytes() and b"jit import" not in f.read_bytes()
    f.write_text(f.read_text().replace('"pinv": 0, "prioritized": 1',
                                       '"pinv": 1, "prioritized": 0'))
    assert _hash(tmp_path) != h0
