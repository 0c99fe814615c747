"""Preallocated scratch arrays of the compiled loop (one set per running case).

The right-hand side, the controller and the observer run some 150,000 times
per simulated minute; at these sizes (a 10 x 12 allocation matrix, 21 states)
a heap allocation costs more than the arithmetic it serves, and a BLAS call
more than the product it computes. Every compiled hot-path function therefore
writes into the arrays of one :data:`Work` made by :func:`workspace` at the
start of a run (``*_into`` functions), and the public functions of
:mod:`pipeline.sim.plant` and :mod:`pipeline.sim.control` are thin wrappers
that make a workspace and call them: one implementation for the single-case
loop, the batch and the tests.

Which function may use which array is fixed here, so a callee never
overwrites its caller's data:

- plant (``rhs_into`` and what it calls): R, c6, wind, wa, Qa, wt, Qt, eps, F, acc;
  ``rk4_body``: k (the four stages), xs; ``model_forces_into`` writes its result into the
  array it is given (F in the plant, Fo in the observer, Fcom in the controller);
- controller (``control_into``): Rc, Tm, Td, X, Xd, Xc, Xcd, Xca, D, B, Fc, Tcmd,
  Tv, sat, V, G, sig, act, qa (the QR), qp, qb, qy, nu, Mnu, z, zr, e, Tl, Tt, a, nud, U,
  Fcom, T0;
- observer (``observer_update_into``): Fo (the model forces at the sample, which
  the loop also hands to the first RK4 stage), Ft, nu, Mnu, s (nu and Mnu are
  scratch in both, never carried from one to the other);
- the sample's failure flag ``st`` (2,): st[0] the allocation's (0, or a negative
  status of pipeline.sim.linalg.jacobi_into), written by the controller, read by the
  loop's check (st[1] unused);
- the recorded diagnostics (``faults_into``, between samples): wt, Qt, eps, and zq
  (zeros, never written: the undeformed modal coordinates).
"""

from __future__ import annotations

from collections import namedtuple

import numba
import numpy as np

JIT = {"cache": True, "error_model": "numpy"}
"""Options of every compiled function of the simulation: cached, and numpy's error
model, under which a float division by zero gives an infinity or a NaN instead of
raising ``ZeroDivisionError`` (numba's default, Python's model). The loop never
raises: a non-finite value ends the case as a flagged stop (pipeline.sim.loop), and
the divisions are guarded where a zero denominator is possible (issue 14)."""

kernel = numba.njit(**JIT, _nrt=False)
"""Decorator of the loop's compiled functions: built without numba's reference
counting. Such a function only reads and writes the arrays it is given (it cannot
allocate); the counts it saves are atomic operations, which in the loop cost more
than the arithmetic (an RK4 step 11.9 us with them, 2.9 us without, measured)."""

inline = numba.njit(**JIT, inline="always")
"""Decorator of the small helpers, inlined by numba into their callers, where a
call would cost more than their few lines of arithmetic. The big functions stay
calls (inlining everything made the first compile take 5 minutes). Passing the
Plant and the workspace tuples costs nothing measurable: a call taking them took
as long as one taking three arrays (LLVM drops the arguments a callee does not use)."""

Work = namedtuple("Work", [
    "R", "c6", "wind", "wa", "Qa", "wt", "Qt", "eps", "F", "acc",
    "k", "xs",
    "Rc", "Tm", "X", "Xd", "Xc", "Xcd", "Xca", "D", "B", "Fc", "Tcmd", "Tv", "sat",
    "V", "G", "sig", "nu", "Mnu", "z", "zr", "e", "Tl", "Tt", "a", "nud", "U", "Fcom",
    "T0", "Fo", "s", "act", "Td", "zq", "Ft", "qp", "qb", "qy", "qa", "st",
])


@numba.njit(**JIT)
def workspace(nq):
    """A fresh :data:`Work` for a plant with nq modes (V starts as the identity:
    the first deformed pseudo-inverse is computed cold)."""
    n = 6 + nq
    nx = 13 + 2 * nq
    return Work(
        np.zeros((3, 3)), np.zeros(6), np.zeros(3), np.zeros(6), np.zeros(nq), np.zeros(6),
        np.zeros(nq), np.zeros(6), np.zeros(n), np.zeros(n),
        np.zeros((4, nx)), np.zeros(nx),
        np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
        np.zeros(n), np.zeros(n), np.zeros((n, 12)), np.zeros(n), np.zeros(12),
        np.zeros((6, 2)), np.zeros(6),
        np.eye(n), np.zeros((12, n)), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(2 * n),
        np.zeros(2 * n), np.zeros(2 * n), np.zeros(12), np.zeros(12), np.zeros(n), np.zeros(n),
        np.zeros(n), np.zeros(n), np.zeros(12), np.zeros(n), np.zeros(n), np.zeros(n),
        np.zeros((3, 3)), np.zeros(nq), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
        np.zeros(12 * n), np.zeros(2),
    )
