"""Servo-elastic analysis pipeline for flexible airships with vectored propellers.

Turns ANSYS FSI exports (Fluent coefficient histories, Mechanical modal results)
into aerodynamic tables, a reduced modal basis, simulations, metrics, figures and
Rerun recordings. Implements Chen, Huang & Lin, "Servo-Elastic Control of a
Flexible Airship with Multiple Vectored Propellers", Aerospace 13(3) 275 (2026),
with the conventions of the project's modelling contract (MODEL.md).

Every stage is a plain function with typed inputs; Snakemake rules and the CLI
(``python -m pipeline <stage> ...``) call the same functions.
"""

__version__ = "0.1.0"


def _source_hash(compiled_only: bool = False) -> str:
    """SHA-256 (16 hex digits) of the package's sources (.py and .yaml); with
    ``compiled_only``, of the compiled code: every module of the compiled floor
    (pipeline/core: its kernel codes and constants are compiled in) and every other module
    that imports numba or the compilation decorators of ``pipeline.core.jit`` (a kernel's
    helpers live in modules that never name numba)."""
    import hashlib
    from pathlib import Path

    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for p in sorted([*root.rglob("*.py"), *root.rglob("*.yaml")]):
        data = p.read_bytes()
        compiled = (b"import numba" in data or b"jit import" in data
                    or (p.parent.name == "core" and p.parent.parent == root))
        if compiled_only and ((p.name == "__init__.py" and p.parent == root) or not compiled):
            continue
        h.update(p.relative_to(root).as_posix().encode())
        h.update(data)
    return h.hexdigest()[:16]


SOURCE_HASH = _source_hash()
"""Identifies the code: keys numba's cache, and is a parameter of every Snakemake rule
(a code change reruns the stages)."""


def _numba_cache_dir() -> None:
    """Key numba's on-disk cache by the package's source hash.

    numba invalidates a cached function when its own file changes, not when a
    function it calls (in another file) changes, so a stale compiled loop could
    run new code's callers. Keying the cache directory by a hash of every
    source file of the package makes any code change start a fresh cache.
    Must run before numba is imported (this module is imported first).
    """
    import os

    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "airship-pipeline")
    if os.path.basename(os.path.normpath(base)).startswith("numba-"):
        # inherited from a pipeline process (Snakemake -> its jobs): key its base, not a
        # nested folder per generation (which would compile again in every job tree)
        base = os.path.dirname(os.path.normpath(base))
    # LLVM's optimisation level (pipeline.sim.jit): 1 compiles 1.5 times faster than numba's
    # default 3 for an equally fast loop; a different level is other machine code, so it
    # keys the cache folder too
    opt = os.environ.setdefault("NUMBA_OPT", "1")
    os.environ["NUMBA_CACHE_DIR"] = os.path.join(
        base, f"numba-{_source_hash(compiled_only=True)}-o{opt}")


_numba_cache_dir()
