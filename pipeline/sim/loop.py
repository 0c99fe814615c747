"""The sampled-data loop (compiled): controller and observer at Ts, plant by RK4 between.

The one place the plant is integrated. Classical fixed-step RK4 with
``n_sub`` steps per sample under the zero-order-held thrust; its accuracy is
checked against a tight-tolerance ``scipy.integrate.solve_ivp`` solution of
the same loop in the tests. A run that produces a non-finite state, leaves the
stated physical bounds, or pitches to within 1 deg of +-90 deg (where the
Euler-angle control law is undefined) stops at that sample and reports why.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .control import control_step_warm, faults, observer_init, observer_update
from .plant import aero_loads, rk4_step
from .rigid import quat_to_R

# status codes
OK, NONFINITE, BOUNDS, GIMBAL = 0, 1, 2, 3


@numba.njit(cache=True)
def run_loop(P, C, x0, Ts, n_steps, n_sub, bounds):
    """Simulate n_steps samples from x0.

    Parameters
    ----------
    bounds : (4,) float
        Limits on |p - reference| (m), |v| (m/s), |omega| (rad/s), |q| (modal units).

    Returns
    -------
    tuple of arrays (length n_steps + 1 in time; rows after a stop are left zero)
    and (status, last_good_index).
    """
    nq = P.nq
    n = 6 + nq
    nx = x0.size
    N = n_steps + 1
    X = np.zeros((N, nx))
    Xref = np.zeros((N, n))
    Xm = np.zeros((N, n))
    Tcmd = np.zeros((N, 12))
    Tsat = np.zeros((N, 12))
    sat = np.zeros((N, 6))
    Fc = np.zeros((N, n))
    Dh = np.zeros((N, n))
    Ftf = np.zeros((N, n))
    Fse = np.zeros((N, n))
    Wap = np.zeros((N, n))
    eps = np.zeros((N, 6))
    air = np.zeros((N, 4))
    x = x0.copy()
    xi = observer_init(P, C, x0)  # started so that D(0) = 0
    V = np.eye(n)
    tv = np.zeros((6, 2))
    status = OK
    last = 0
    for k in range(N):
        t = k * Ts
        X[k] = x
        tc, tv, s, fc, B, D, xc, xm, V = control_step_warm(P, C, t, x, xi, V, tv)
        Tcmd[k] = tc
        Tsat[k, :6] = tv[:, 0]
        Tsat[k, 6:] = tv[:, 1]
        sat[k] = s
        Fc[k] = fc
        Dh[k] = D
        Xref[k] = xc
        Xm[k] = xm
        ftf, fse, act, e = faults(P, x, B, tv)
        Ftf[k] = ftf
        Fse[k] = fse
        Wap[k] = act
        eps[k] = e
        air[k] = aero_loads(P, x[7:10], quat_to_R(x[3:7]), t)[2]
        last = k
        if k == N - 1:
            break
        x, xi = advance(P, C, t, x, xi, B, tv, Ts, n_sub)
        status = check(P, C, x, t + Ts, bounds)
        if status != OK:
            break
    return (X, Xref, Xm, Tcmd, Tsat, sat, Fc, Dh, Ftf, Fse, Wap, eps, air, status, last, x)


@numba.njit(cache=True)
def advance(P, C, t, x, xi, B, tv, Ts, n_sub):
    """From sample t to t + Ts: the observer's update, then the plant under the held
    thrust tv by n_sub RK4 steps. The one step body of run_loop and pipeline.sim.batch."""
    xi = observer_update(P, C, t, x, xi, B, tv, Ts)
    h = Ts / n_sub
    for j in range(n_sub):
        x = rk4_step(P, t + j * h, x, tv, h)
    return x, xi


@numba.njit(cache=True)
def check(P, C, x, t, bounds):
    """Status of the state x at time t: OK, or why the run stops (module docstring)."""
    if not np.all(np.isfinite(x)):
        return NONFINITE
    dp = x[:3] - (C.p0 + C.v_ref * t)
    vmag = math.sqrt(x[7] ** 2 + x[8] ** 2 + x[9] ** 2)
    wmag = math.sqrt(x[10] ** 2 + x[11] ** 2 + x[12] ** 2)
    qmax = 0.0
    for j in range(P.nq):
        qmax = max(qmax, abs(x[13 + j]))
    if (math.sqrt(dp[0] ** 2 + dp[1] ** 2 + dp[2] ** 2) > bounds[0] or vmag > bounds[1]
            or wmag > bounds[2] or qmax > bounds[3]):
        return BOUNDS
    s2 = 2 * (x[3] * x[5] - x[6] * x[4])
    if abs(s2) > math.sin(math.radians(89.0)):
        return GIMBAL
    return OK
