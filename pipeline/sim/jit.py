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
- ``inline``: a small helper inlined into its callers by numba, where a call would
  cost more than its few lines. The big functions stay calls: inlining everything
  made the first compile take 5 minutes. Passing the parts' named tuples to a call
  costs nothing measurable (LLVM drops the arguments a callee does not use).
- ``wrapper``: a function called from Python (tests, the LQR design, the fit): it
  may allocate (its scratch) and calls the kernels.
"""

from __future__ import annotations

import numba

JIT = {"cache": True, "error_model": "numpy"}
kernel = numba.njit(**JIT, _nrt=False)
inline = numba.njit(**JIT, inline="always")
wrapper = numba.njit(**JIT)
