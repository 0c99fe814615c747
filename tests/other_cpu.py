"""A second rounding configuration: this machine made to round the way another CPU does.

Floating-point results differ between CPUs because three layers pick their machine code
at run time: OpenBLAS its kernel family (LAPACK and BLAS: solves, SVDs, eigenvalues,
matrix products), numpy its SIMD paths (ufuncs such as tanh), numba the instructions
LLVM generates for the compiled loop. :func:`environment` changes all three:

- ``OPENBLAS_CORETYPE``: a kernel family other than the one OpenBLAS detects here
  (``Nehalem``, SSE only, unless that is the detected one, then ``Haswell``);
- ``NPY_DISABLE_CPU_FEATURES``: every SIMD extension numpy found beyond its baseline
  (numpy 2.4 names them ``X86_V3``, ``X86_V4``, ``AVX512_ICL`` ...; an unknown name such
  as ``AVX512F`` is silently ignored, so the names are read from numpy itself);
- ``NUMBA_CPU_NAME=generic`` with ``NUMBA_CPU_FEATURES`` empty: the compiled code for a
  baseline x86-64 (no FMA, no AVX), in its own cache folder.

docs/testing.md says how the tests use it (the tolerance policy); tests/test_other_cpu.py
runs the numeric tests under it inside the test command.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

MARK = "AIRSHIP_OTHER_CPU"
"""Set to 1 in the environment of a run under the second configuration."""


def _detected_openblas_core() -> str:
    """The kernel family OpenBLAS picks on this machine (``OPENBLAS_VERBOSE=2``)."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    env["OPENBLAS_VERBOSE"] = "2"
    out = subprocess.run([sys.executable, "-c", "import numpy; numpy.ones((2, 2)) @ "
                          "numpy.ones((2, 2))"], capture_output=True, text=True, env=env,
                         timeout=60)
    for line in (out.stdout + out.stderr).splitlines():
        if line.startswith("Core:"):
            return line.split(":", 1)[1].strip()
    return ""


def _numpy_dispatched() -> list[str]:
    """The SIMD extensions numpy dispatches to on this machine beyond its baseline."""
    code = ("import numpy._core._multiarray_umath as m; print(' '.join(k for k in "
            "m.__cpu_dispatch__ if m.__cpu_features__.get(k)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={k: v for k, v in os.environ.items()
                              if k != "NPY_DISABLE_CPU_FEATURES"}, timeout=60, check=True)
    return out.stdout.split()


def _cache_base(env: dict) -> Path:
    """The base folder of the pipeline's numba caches in ``env``: the one NUMBA_CACHE_DIR
    names (pipeline._numba_cache_dir keys a ``numba-<hash>`` folder inside it), else the
    pipeline's default (``~/.cache/airship-pipeline``)."""
    given = env.get("NUMBA_CACHE_DIR")
    if given:
        p = Path(given)
        return p.parent if p.name.startswith("numba-") else p
    return Path(env.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "airship-pipeline"


def environment(base: dict | None = None, cache_root: Path | None = None) -> dict:
    """The environment of the second configuration (module docstring), from ``base``
    (default: this process's). ``cache_root``: the base folder of its numba cache."""
    env = dict(os.environ if base is None else base)
    core = _detected_openblas_core()
    env["OPENBLAS_CORETYPE"] = "Haswell" if core.lower() == "nehalem" else "Nehalem"
    feats = _numpy_dispatched()
    if feats:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(feats)
    env["NUMBA_CPU_NAME"] = "generic"
    env["NUMBA_CPU_FEATURES"] = ""
    root = cache_root or _cache_base(env)
    env["NUMBA_CACHE_DIR"] = str(Path(root) / "other-cpu")
    env[MARK] = "1"
    return env


def describe(env: dict) -> str:
    """One line: what the configuration sets."""
    keys = ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", "NUMBA_CPU_NAME")
    return ", ".join(f"{k}={env.get(k, '')!r}" for k in keys)
