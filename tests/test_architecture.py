"""The house has no circle and no arrow back up (issue 23): docs/architecture.md is drawn
from the code's imports by scripts/architecture.py and up to date."""

from __future__ import annotations

import shutil
import subprocess
import sys

from conftest import REPO


def _check(root) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(root / "scripts" / "architecture.py"), "--check"],
                          capture_output=True, text=True, cwd=root)


def test_the_floors_are_sound_and_drawn():
    r = _check(REPO)
    assert r.returncode == 0, r.stderr


def test_an_import_from_fit_into_sim_is_found(tmp_path):
    for d in ("pipeline", "scripts", "docs"):
        shutil.copytree(REPO / d, tmp_path / d, ignore=shutil.ignore_patterns("__pycache__"))
    f = tmp_path / "pipeline" / "fit" / "steady.py"
    f.write_text(f.read_text() + "\n\ndef _late():\n    from ..sim import loop  # noqa\n")
    r = _check(tmp_path)
    assert r.returncode == 1 and "pipeline/fit imports pipeline/sim" in r.stderr
