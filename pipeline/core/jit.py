"""How the simulation's code is compiled (numba), in one place.

- ``JIT``: every compiled function is cached on disk and runs under numpy's error
  model, under which a float division by zero gives an infinity or a NaN instead of
  raising ``ZeroDivisionError`` (numba's default, Python's model). The loop never
  raises: a non-finite value ends the case as a flagged stop (pipeline.sim.loop),
  and the divisions are guarded where a zero denominator is possible (issue 14).
- ``kernel``: a function of the loop, compiled without numba's reference counting.
  It only reads and writes the arrays it is given (it cannot allocate); the counts it
  saves are atomic operations, which in the loop cost more than the arithmetic (an
  RK4 step 11.9 us with them, 2.9 us without, measured).
- ``helper``: a function the kernels call. It is compiled once and called (LLVM links
  it into each caller); numba's own inlining (``inline="always"``, which types and
  lowers the callee again inside every caller) is not used: it made the first compile
  take 299 s on an AMD EPYC against 59 s without it, for a loop 25 % faster per sample
  (7.2 against 9.0 us; docs/benchmarks.md, "Compile time").
- ``wrapper``: a function called from Python (tests, the LQR design, the fit): it
  may allocate (its scratch) and calls the kernels.

LLVM optimises at level ``NUMBA_OPT`` = 1 unless the environment says otherwise
(pipeline._numba_cache_dir sets it before numba is imported, and keys the cache by
it): level 3 compiled 1.5 times slower for no faster loop (measured, same minutes).
"""

from __future__ import annotations

import numba

JIT = {"cache": True, "error_model": "numpy"}
kernel = numba.njit(**JIT, _nrt=False)
helper = numba.njit(**JIT)
wrapper = numba.njit(**JIT)
