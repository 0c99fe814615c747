"""Prepare what every test worker would otherwise build on its own (run as a script by
tests/conftest.py, before the workers start): the shipped datasets ingested and fitted,
and the simulation compiled into numba's on-disk cache.

    python tests/warm_numba.py OUT_DIR

Writes ``OUT_DIR/reference/{ingest,fit}`` (as the ``reference_processed`` fixture builds
it), ``OUT_DIR/skyship_b/{ingest,fit}`` (``skyship_b_processed``), ``OUT_DIR/lowalt_a/{ingest,fit}``
(``lowalt_a_processed``), compiles every path of
the loop (pipeline.warm, into the NUMBA_CACHE_DIR of this environment), then writes
``OUT_DIR/done.json`` (the seconds of each step). Run under the second rounding
configuration (tests/other_cpu.py), it fills that configuration's cache instead.
"""

from __future__ import annotations

import json
import logging
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from conftest import _load, _process, build_reference


def main(argv: list[str]) -> int:
    out = Path(argv[0])
    logging.basicConfig(level=logging.INFO, stream=sys.stdout, force=True,
                        format="%(asctime)s %(name)s: %(message)s")
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    build_reference(out / "reference")
    times["reference ingest + fit"] = time.perf_counter() - t0
    from pipeline.warm import warm

    t0 = time.perf_counter()
    warm(*_load(out / "reference", "reference"))
    times["compile"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    _process("skyship_b", out / "skyship_b")
    times["skyship_b ingest + fit"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    _process("lowalt_a", out / "lowalt_a")
    times["lowalt_a ingest + fit"] = time.perf_counter() - t0
    (out / "done.json").write_text(json.dumps(times, indent=1) + "\n")
    print("prepared:", ", ".join(f"{k} {v:.1f} s" for k, v in times.items()), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
