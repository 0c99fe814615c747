"""Compiled look-up in a rectilinear table: the aerodynamic coefficients in the loop.

:func:`trilinear6` evaluates all six coefficients of a table tabulated on a rectilinear
(V, alpha, beta) grid (the fit writes it: ``fit/aero_table.nc`` variable ``tabulated``,
pipeline.fit.aero_table.FastAero) by trilinear interpolation, clamped to the grid;
:func:`search_left` is numpy's ``searchsorted`` (side left) for the loop.
"""

from __future__ import annotations

import numpy as np

from .jit import kernel


@kernel
def search_left(ax, x):
    """``np.searchsorted(ax, x)`` (side left) for a sorted 1-d ``ax``, in compiled code."""
    lo, hi = 0, ax.size
    while lo < hi:
        mid = (lo + hi) >> 1
        if ax[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@kernel
def _locate(ax: np.ndarray, x: float) -> tuple[int, float, bool]:
    """(i, f, clamped): x between ax[i] and ax[i + 1] at fraction f (clamped to the
    axis; a NaN x gives the first cell, flagged). ax has at least two increasing values
    (FastAero's grid); a repeated value gives f = 0 rather than a division by zero."""
    n = ax.size
    if not x == x:  # NaN: the caller's state is not finite; the loop stops on it
        return 0, 0.0, True
    if x <= ax[0]:
        return 0, 0.0, x < ax[0]
    if x >= ax[n - 1]:
        return n - 2, 1.0, x > ax[n - 1]
    i = search_left(ax, x) - 1
    d = ax[i + 1] - ax[i]
    return i, (x - ax[i]) / d if d > 0.0 else 0.0, False


@kernel
def trilinear6(vax, aax, bax, table, V, alpha, beta, out):
    """All six coefficients by trilinear look-up on a rectilinear grid (clamped).

    ``table`` is (nV, nalpha, nbeta, 6); returns True when any axis was clamped.
    """
    i, fi, ci = _locate(vax, V)
    j, fj, cj = _locate(aax, alpha)
    k, fk, ck = _locate(bax, beta)
    for c in range(table.shape[3]):  # the six coefficients cx cy cz cl cm cn
        c00 = table[i, j, k, c] * (1 - fi) + table[i + 1, j, k, c] * fi
        c01 = table[i, j, k + 1, c] * (1 - fi) + table[i + 1, j, k + 1, c] * fi
        c10 = table[i, j + 1, k, c] * (1 - fi) + table[i + 1, j + 1, k, c] * fi
        c11 = table[i, j + 1, k + 1, c] * (1 - fi) + table[i + 1, j + 1, k + 1, c] * fi
        c0 = c00 * (1 - fj) + c10 * fj
        c1 = c01 * (1 - fj) + c11 * fj
        out[c] = c0 * (1 - fk) + c1 * fk
    return ci or cj or ck
