"""The plant: right-hand side, the RK4 step, the energy (MODEL.md §3, paper Eq. 8, 14).

    M_sys [nu_dot; q_ddot] = F_S + F_I + F_G + F_B + F_A + F_T

with the forces of pipeline.sim.forces, M_sys constant (its inverse precomputed,
pipeline.sim.build), and the kinematics: position rate R_BI v, the unit quaternion
driven by omega, q integrated from q_dot. The one place the plant is integrated is
the loop (pipeline.sim.loop): classical RK4, ``substeps`` steps per controller
sample, the quaternion renormalised after each step.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.codes import FAULT, N_RIGID, THRUST, TRUTH
from ..core.jit import helper, kernel, wrapper
from ..core.layout import MODES, POS, QUAT, RATE, VEL
from ..core.rigid import quat_to_R
from .forces import add_forces_into, generalized_forces_into
from .scratch import plant_scratch


@helper
def state_rate_into(plant, x, F, dx, ps):
    """dx/dt from the generalised force F (6 + nq) and the attitude ps.R of x:
    nu_dot = M_sys^-1 F; p_dot = R_BI v; quaternion rate 1/2 q (x) [0, omega];
    q_dot, q_ddot."""
    nq = plant.structure.K.shape[0]
    n = N_RIGID + nq
    Minv = plant.inertia.Minv
    acc = ps.acc
    R = ps.R
    for r in range(n):
        s = 0.0
        for c in range(n):
            s += Minv[r, c] * F[c]
        acc[r] = s
    v0, v1, v2 = x[VEL], x[VEL + 1], x[VEL + 2]
    for a in range(3):
        dx[POS + a] = R[a, 0] * v0 + R[a, 1] * v1 + R[a, 2] * v2
    q0, q1, q2, q3 = x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]
    w0, w1, w2 = x[RATE], x[RATE + 1], x[RATE + 2]
    dx[QUAT] = 0.5 * (-q1 * w0 - q2 * w1 - q3 * w2)
    dx[QUAT + 1] = 0.5 * (q0 * w0 + q2 * w2 - q3 * w1)
    dx[QUAT + 2] = 0.5 * (q0 * w1 - q1 * w2 + q3 * w0)
    dx[QUAT + 3] = 0.5 * (q0 * w2 + q1 * w1 - q2 * w0)
    for r in range(N_RIGID):
        dx[VEL + r] = acc[r]
    qd = MODES + nq
    for j in range(nq):
        dx[MODES + j] = x[qd + j]
        dx[qd + j] = acc[N_RIGID + j]


@kernel
def rk4_step_into(plant, t, x, Tv, h, ps, Fo, have_Fo):
    """One classical Runge-Kutta step of size h (s) of x in place under the held thrust Tv
    (n_prop, 2); the quaternion renormalised. ``have_Fo`` 1: Fo already holds the modelled
    forces at (t, x) (the loop computed them for the observer), and the first stage adds
    the thrust to them instead of computing them again (the same numbers)."""
    nx = x.size
    k = ps.k
    xs = ps.xs
    F = ps.F
    h2 = h / 2
    for i in range(nx):
        xs[i] = x[i]
    for st in range(4):
        ts = t + (0.0 if st == 0 else (h if st == 3 else h2))
        if st == 0 and have_Fo == 1:
            for r in range(F.size):
                F[r] = Fo[r]
            add_forces_into(plant, ts, xs, Tv, THRUST | FAULT, F, ps)
        else:
            generalized_forces_into(plant, ts, xs, Tv, TRUTH, F, ps)
        state_rate_into(plant, xs, F, k[st], ps)
        if st < 3:
            hs = h if st == 2 else h2
            for i in range(nx):
                xs[i] = x[i] + hs * k[st, i]
    h6 = h / 6
    for i in range(nx):
        x[i] = x[i] + h6 * (k[0, i] + 2 * k[1, i] + 2 * k[2, i] + k[3, i])
    qn = math.sqrt(x[QUAT] ** 2 + x[QUAT + 1] ** 2 + x[QUAT + 2] ** 2 + x[QUAT + 3] ** 2)
    if qn > 0.0:  # else the state is degenerate (zero or NaN): the loop's check stops it
        for i in range(QUAT, QUAT + 4):
            x[i] /= qn


@kernel
def _rhs_kernel(plant, t, x, Tv, dx, ps):
    generalized_forces_into(plant, t, x, Tv, TRUTH, ps.F, ps)
    state_rate_into(plant, x, ps.F, dx, ps)


@wrapper
def rhs(plant, t, x, Tv):
    """dx/dt of the plant at time t (s), state x, under the per-propeller thrust Tv
    (n_prop, 2; N): for Python callers (the LQR's linearisation, the tests)."""
    dx = np.empty_like(x)
    _rhs_kernel(plant, t, x, Tv, dx, plant_scratch(plant.structure.K.shape[0],
                                                    plant.mounts.r.shape[0]))
    return dx


@wrapper
def rk4_step(plant, t, x, Tv, h):
    """One RK4 step of size h (s) from x (a copy is stepped): for Python callers."""
    xn = x.copy()
    ps = plant_scratch(plant.structure.K.shape[0], plant.mounts.r.shape[0])
    rk4_step_into(plant, t, xn, Tv, h, ps, ps.F, 0)
    return xn


@wrapper
def energy(plant, x):
    """Kinetic (1/2 nu^T M_sys nu) + elastic + gravity and buoyancy potential energy, J.

    Conserved by the plant with thrust, aerodynamics and damping off when the
    added-mass Coriolis terms are included (``Ma_cor = M_A``): a physics check of the
    right-hand side (tests/test_plant.py).
    """
    nq = plant.structure.K.shape[0]
    n = N_RIGID + nq
    R = quat_to_R(x[QUAT:QUAT + 4])
    nu = np.empty(n)
    nu[:N_RIGID] = x[VEL:VEL + N_RIGID]
    nu[N_RIGID:] = x[MODES + nq:MODES + 2 * nq]
    T = 0.5 * nu @ (plant.inertia.M @ nu)
    q = x[MODES:MODES + nq]
    Ue = 0.5 * q @ (plant.structure.K @ q)
    g = plant.gravity
    a = plant.inertia.m * plant.inertia.rG + g.grav_f @ q
    b = g.buoy_f @ q
    zg = x[POS + 2] * plant.inertia.m + (R @ a)[2]
    zb = x[POS + 2] + (R @ b)[2]
    return T + Ue - g.g * zg + g.B * zb

