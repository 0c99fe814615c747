"""numba's cache is keyed by the compiled code's sources (pipeline._numba_cache_dir).

numba invalidates a cached function only when its own file changes; a kernel inlines
helpers from other modules (pipeline.sim.run_metrics names no numba, only the decorators
of pipeline.sim.jit). An edit there must key a new cache, an edit to a module the
compiled code never sees must not (the warm cache survives a change to a figure).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from conftest import REPO


def _hash(root: Path) -> str:
    out = subprocess.run([sys.executable, "-c", "import pipeline; print(pipeline._source_hash"
                          "(compiled_only=True))"], cwd=root, capture_output=True, text=True,
                         check=True, env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"})
    return out.stdout.strip()


def test_an_edit_to_an_inlined_helper_keys_a_new_cache(tmp_path):
    shutil.copytree(REPO / "pipeline", tmp_path / "pipeline",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    h0 = _hash(tmp_path)
    with open(tmp_path / "pipeline" / "report.py", "a") as f:
        f.write("\n# an edit outside the compiled code\n")
    assert _hash(tmp_path) == h0
    helper = tmp_path / "pipeline" / "sim" / "run_metrics.py"
    assert b"import numba" not in helper.read_bytes()  # what made it invisible before
    with open(helper, "a") as f:
        f.write("\n# an edit to a helper the loop inlines\n")
    assert _hash(tmp_path) != h0
