"""Constrained linear model-predictive control on the LQR's linearised plant (issue 25).

The prediction model is the sampled plant of the LQR design (pipeline.sim.lqr): the
error state s = [z - z_ref (2 (6 + nq)); int (p_ref - p) dt (3)] restricted to the
design's controllable subspace V, extended by the actuators' thrust lag when the case
has one and ``mpc.prediction_lag`` is on (linearised about the trim: each propeller's
thrust along its trim direction follows its command with the time constant tau_f, what
pipeline.sim.limits.actuate_into does to the magnitude, the part square to it turned by
the vectoring at once: :func:`lag_projection`), sampled with a zero-order hold at the
MPC's sample time Tm (an integer number of loop samples: the command is held in
between). The observer's disturbance estimate D (a generalised force) enters the
prediction as a constant (offset-free MPC). On a residualised LQR design
(``lqr.design_model: residualized``) the prediction is the rigid body's, the modes at
their quasi-static solution (pipeline.sim.lqr.residualize): the plan has no modal
states and gives the modes no gain, as the residualised LQR does.

Cost (Bryson's rule, the LQR's weights): sum_k s_k' Q s_k + u_k' R u_k, Q and R the
LQR's times Tm (the sampled integral of the continuous cost, to first order), plus a
mount-displacement term sum_i |Phi_i q|^2 / d_max^2 when ``mount_displacement_m`` is
finite; the terminal cost is the discrete Riccati matrix P of the same problem, so that
with no constraint active the MPC's first move is the discrete LQR's feedback
(tests/test_mpc.py checks it), the continuous LQR's as Tm -> 0.

Condensed over the horizon N: U = [u_0 .. u_{N-1}] (u the thrust T_xz minus the trim;
with move blocking, ``blocks``, move k held over several MPC samples from sample start_k),
minimise 0.5 U' H U + f' U with f = F s + G D, subject to, for each step k and
propeller i, (T_trim + u_k)_i in the disc |T_i| <= f_max (the thrust magnitude, exact:
no polygon) and, with a vectoring-rate limit, in the sector of half-width
min((start_k + 1) mu_rate Tm, pi / 2) about the actuator's present angle (convex: a sector
no wider than a half-plane; exact for the first move, a relaxation later). f_min > 0
(an annulus, not convex) is not a constraint of the QP: the loop's saturation holds it.
The constraints are on the inputs only, so the QP is always feasible (u = the previous
command held is) and needs no slack.

Solver (:func:`solve_into`, compiled): accelerated projected gradient (FISTA with the
gradient restart of O'Donoghue and Candes 2015) on the primal, the projection onto each
(k, i)'s set exact and closed-form, step 1 / lambda_max(H), warm-started from the
previous solution shifted by one step. tests/test_mpc.py checks it against Clarabel on
problems of the real size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..core.codes import N_RIGID
from ..core.jit import helper, wrapper
from .lqr import controllable_basis, modal_states, residualize


@dataclass(frozen=True)
class MPCDesign:
    """The condensed QP of one schedule speed: 0.5 U' H U + (F s + G D)' U."""

    H: np.ndarray        # (N m, N m)
    F: np.ndarray        # (N m, ns): ns = 2 (6 + nq) + 3 (+ m with a thrust lag)
    G: np.ndarray        # (N m, 6 + nq)
    L: float             # lambda_max(H): the gradient step is 1 / L
    K0: np.ndarray       # (m, ns): the unconstrained first move u_0 = K0 s (D = 0)
    Kd: np.ndarray       # (m, nr): the discrete LQR's gain on the reduced state, u = -Kd w
    Ad: np.ndarray       # (nr, nr) the sampled reduced model
    Bd: np.ndarray       # (nr, m)
    Ed: np.ndarray       # (nr, 6 + nq)
    P: np.ndarray        # (nr, nr) the terminal cost (discrete Riccati)
    W: np.ndarray        # (ns, nr) reduced coordinates: w = W' s
    Qd: np.ndarray       # (nr, nr) the stage weights (sampled)
    Rd: np.ndarray       # (m, m)
    horizon: int         # moves of the plan
    sample_s: float
    speed: float
    start: np.ndarray    # (horizon,) the MPC sample each move starts at (move blocking)
    lag_s: float = 0.0   # the thrust lag of the prediction (s; 0: none, no lag states)


def _sampled(Ac, Bc, Ec, Tm):
    """Zero-order-hold sampling of x' = Ac x + Bc u + Ec d at Tm (one matrix exponential)."""
    n, m, p = Ac.shape[0], Bc.shape[1], Ec.shape[1]
    M = np.zeros((n + m + p, n + m + p))
    M[:n, :n] = Ac
    M[:n, n:n + m] = Bc
    M[:n, n + m:] = Ec
    E = sla.expm(M * Tm)
    return E[:n, :n], E[:n, n:n + m], E[:n, n + m:]


def mount_weight(phi: np.ndarray, n: int, d_max: float, ns: int) -> np.ndarray:
    """(ns, ns): sum_i |Phi_i q|^2 / d_max^2 on the modal coordinates of the error state
    (phi (n_prop, 3, nq) the controller's mount shapes, n = 6 + nq); zero when d_max is
    inf."""
    Qm = np.zeros((ns, ns))
    nq = phi.shape[2]
    if nq and np.isfinite(d_max):
        Phi = phi.reshape(-1, nq)
        Qm[6:n, 6:n] = Phi.T @ Phi / d_max**2
    return Qm


LAG_IDLE_N = 1e-3
"""A propeller whose trim thrust is below this (N) has no direction to lag along: both its
components are modelled as lagging (:func:`lag_projection`)."""


def lag_projection(T_trim: np.ndarray) -> np.ndarray:
    """(m, m), m = 2 n_prop: the part of a thrust change the actuators' lag acts on, linearised
    about the trim thrust T_trim (the x components, then the z). The lag acts on the
    magnitude (pipeline.sim.limits.actuate_into), so per propeller the projection onto
    its trim thrust's direction c c'; a propeller idle at the trim (below LAG_IDLE_N) lags
    in both components (the identity), as a thrust starting from zero does."""
    m = T_trim.size
    n_prop = m // 2
    P = np.zeros((m, m))
    for i in range(n_prop):
        ix, iz = i, n_prop + i
        f = math.hypot(T_trim[ix], T_trim[iz])
        if f < LAG_IDLE_N:
            P[ix, ix] = P[iz, iz] = 1.0
            continue
        c = np.array([T_trim[ix], T_trim[iz]]) / f
        P[np.ix_([ix, iz], [ix, iz])] = np.outer(c, c)
    return P


def design(lqr_design, Minv: np.ndarray, phi: np.ndarray, tau_f: float, horizon: int,
           sample_s: float, mount_displacement_m: float = math.inf,
           blocks: tuple[int, ...] = ()) -> MPCDesign:
    """The MPC's condensed QP on the LQR design ``lqr_design`` (pipeline.sim.lqr.LQRDesign:
    its A, B, Q, R and controllable basis); ``Minv`` the controller's model's M_sys^-1 (the
    disturbance's input), ``phi`` its mount shapes, ``tau_f`` the thrust lag (s; 0: none).
    ``blocks``: move blocking, the number of MPC samples each move of the plan is held
    for (its length the number of moves; the predicted horizon their sum); empty: horizon
    moves of one sample each."""
    d = lqr_design
    A, B, V = d.A, d.B, d.basis
    n2 = A.shape[0]
    n = n2 // 2
    m = B.shape[1]
    ni = V.shape[0] - n2
    Aa = np.zeros((n2 + ni, n2 + ni))
    Aa[:n2, :n2] = A
    for i in range(ni):
        Aa[n2 + i, i] = -1.0
    Ba = np.zeros((n2 + ni, m))
    Ba[:n2] = B
    Ea = np.zeros((n2 + ni, n))
    Ea[n:n2] = Minv
    Q = d.Q + mount_weight(phi, n, mount_displacement_m, n2 + ni)
    lag = tau_f > 0
    na = n2 + ni
    ns = na + (m if lag else 0)
    W = np.zeros((ns, V.shape[1] + (m if lag else 0)))
    W[:na, :V.shape[1]] = V
    if lag:
        W[na:, V.shape[1]:] = np.eye(m)
    nr = W.shape[1]
    Ac = np.zeros((ns, ns))
    Ac[:na, :na] = Aa
    Bc = np.zeros((ns, m))
    if lag:  # the actuators' thrust a, a' = (u - a) / tau, drives the plant along each
        # propeller's trim thrust; square to it the vectoring turns the thrust at once
        Pc = lag_projection(d.T_trim)
        Ac[:na, na:] = Ba @ Pc
        Ac[na:, na:] = -np.eye(m) / tau_f
        Bc[:na] = Ba @ (np.eye(m) - Pc)
        Bc[na:] = np.eye(m) / tau_f
    else:
        Bc[:na] = Ba
    Ec = np.zeros((ns, n))
    Ec[:na] = Ea
    nq = n - N_RIGID
    if d.design_model == "residualized" and nq:
        if np.isfinite(mount_displacement_m):
            raise ValueError("mpc.mount_displacement_m weights the modal states, which the "
                             "residualised prediction does not have (lqr.design_model full)")
        # two time scales, as the LQR's residualised design: the prediction on the modes'
        # quasi-static solution (pipeline.sim.lqr.residualize), the plan blind to the
        # modal states (their columns of F are zero)
        Ar, BEr, slow = residualize(Ac, np.hstack([Bc, Ec]), modal_states(nq))
        Vr = controllable_basis(Ar, BEr[:, :m])
        W = np.zeros((ns, Vr.shape[1]))
        W[slow] = Vr
        nr = W.shape[1]
        Ad, Bd, Ed = _sampled(Vr.T @ Ar @ Vr, Vr.T @ BEr[:, :m], Vr.T @ BEr[:, m:],
                              sample_s)
    else:
        Ad, Bd, Ed = _sampled(W.T @ Ac @ W, W.T @ Bc, W.T @ Ec, sample_s)
    Qf = np.zeros((ns, ns))
    Qf[:na, :na] = Q
    Qd = W.T @ Qf @ W * sample_s
    Qd = 0.5 * (Qd + Qd.T)
    Rd = d.R * sample_s
    P = sla.solve_discrete_are(Ad, Bd, Qd, Rd)
    P = 0.5 * (P + P.T)
    Kd = np.linalg.solve(Rd + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    blk = [int(b) for b in blocks] if len(blocks) else [1] * int(horizon)
    N = sum(blk)  # predicted steps
    nb = len(blk)  # moves
    move = np.repeat(np.arange(nb), blk)  # the move each step holds
    Sx = np.zeros((N * nr, nr))
    Su = np.zeros((N * nr, nb * m))
    Sd = np.zeros((N * nr, n))
    Ak = np.eye(nr)
    acc_d = np.zeros((nr, n))
    for k in range(N):  # x_{k+1} = Ad x_k + Bd u_move(k) + Ed D
        acc_d = Ad @ acc_d + Ed
        Ak = Ad @ Ak
        Sx[k * nr:(k + 1) * nr] = Ak
        Sd[k * nr:(k + 1) * nr] = acc_d
        if k:
            Su[k * nr:(k + 1) * nr] = Ad @ Su[(k - 1) * nr:k * nr]
        j = move[k]
        Su[k * nr:(k + 1) * nr, j * m:(j + 1) * m] += Bd
    Qb = np.zeros((N * nr, N * nr))
    for k in range(N - 1):
        Qb[k * nr:(k + 1) * nr, k * nr:(k + 1) * nr] = Qd
    Qb[(N - 1) * nr:, (N - 1) * nr:] = P
    H = 2 * (Su.T @ Qb @ Su + np.kron(np.diag(np.asarray(blk, float)), Rd))
    H = 0.5 * (H + H.T)
    F = 2 * Su.T @ Qb @ Sx @ W.T
    G = 2 * Su.T @ Qb @ Sd
    K0 = -np.linalg.solve(H, F)[:m]
    L = float(np.linalg.eigvalsh(H)[-1])
    start = np.concatenate([[0], np.cumsum(blk)[:-1]]).astype(float)
    return MPCDesign(H=H, F=F, G=G, L=L, K0=K0, Kd=Kd, Ad=Ad, Bd=Bd, Ed=Ed, P=P, W=W,
                     Qd=Qd, Rd=Rd, horizon=nb, sample_s=float(sample_s), speed=d.speed,
                     start=start, lag_s=float(tau_f) if lag else 0.0)


# --- the compiled solver -----------------------------------------------------------------

@helper
def _project_point(tx, tz, f_max, mu0, half):
    """The nearest point to (tx, tz) of the disc |T| <= f_max intersected, when half < pi,
    with the sector of half-width ``half`` (<= pi / 2: convex) about the angle mu0."""
    if half < math.pi:
        c0, s0 = math.cos(mu0), math.sin(mu0)
        # the point's angle from mu0, in (-pi, pi]
        along = tx * c0 + tz * s0
        across = -tx * s0 + tz * c0
        ang = math.atan2(across, along)
        if abs(ang) > half:  # outside the sector: the nearest of its two edge segments
            best = 1e300
            bx, bz = 0.0, 0.0
            for sgn in (-1.0, 1.0):
                c, s = math.cos(mu0 + sgn * half), math.sin(mu0 + sgn * half)
                rho = min(f_max, max(0.0, tx * c + tz * s))
                qx, qz = rho * c, rho * s
                dd = (tx - qx) ** 2 + (tz - qz) ** 2
                if dd < best:
                    best, bx, bz = dd, qx, qz
            return bx, bz
    f = math.hypot(tx, tz)
    if f > f_max:
        return tx * f_max / f, tz * f_max / f
    return tx, tz


@helper
def project_plan_into(U, Tt, f_max, mu0, half_step, start, n_prop):
    """Each move k's thrust T_trim + u_k of the plan U (N 2 n_prop, N = start.size), in
    place, onto its propellers' sets: the disc, and with a finite half_step (rad per MPC
    sample) the sector of half-width min((start[k] + 1) half_step, pi / 2) about mu0[i]
    (start[k]: the MPC sample the move begins at)."""
    m = 2 * n_prop
    N = start.size
    for k in range(N):
        half = (start[k] + 1) * half_step
        if half > 0.5 * math.pi:
            half = 0.5 * math.pi if half_step < 1e300 else math.pi
        if half_step >= 1e300:
            half = math.pi
        for i in range(n_prop):
            jx = k * m + i
            jz = k * m + n_prop + i
            px, pz = _project_point(Tt[i] + U[jx], Tt[n_prop + i] + U[jz], f_max, mu0[i],
                                    half)
            U[jx] = px - Tt[i]
            U[jz] = pz - Tt[n_prop + i]


@helper
def solve_into(H, j, L, U, w, Tt, f_max, mu0, half_step, start, n_prop, max_iter, tol):
    """Minimise 0.5 U' H[j] U + f' U over the plan's sets (:func:`project_plan_into`) by
    FISTA with gradient restart, from U (the warm start; projected first), in place; f is
    w[1], w[2:5] scratch (each row at least U.size long). Stops when no component moved
    more than tol (N) in an iteration, or after max_iter; returns the iterations done."""
    nv = U.size
    project_plan_into(U, Tt, f_max, mu0, half_step, start, n_prop)
    for c in range(nv):
        w[2, c] = U[c]  # Y, the extrapolated point
    t = 1.0
    step = 1.0 / L
    it = 0
    while it < max_iter:
        it += 1
        for r in range(nv):  # the gradient at Y, into w[4]
            acc = w[1, r]
            for c in range(nv):
                acc += H[j, r, c] * w[2, c]
            w[4, r] = acc
        for c in range(nv):
            w[3, c] = U[c]  # the previous iterate
            U[c] = w[2, c] - step * w[4, c]
        project_plan_into(U, Tt, f_max, mu0, half_step, start, n_prop)
        up = 0.0  # restart when the momentum points uphill: g(Y)' (U - U_prev) > 0
        dmax = 0.0
        for c in range(nv):
            dc = U[c] - w[3, c]
            up += w[4, c] * dc
            dmax = max(dmax, abs(dc))
        if up > 0.0:
            t = 1.0
            for c in range(nv):
                w[2, c] = U[c]
        else:
            tn = 0.5 * (1.0 + math.sqrt(1.0 + 4.0 * t * t))
            beta = (t - 1.0) / tn
            t = tn
            for c in range(nv):
                w[2, c] = U[c] + beta * (U[c] - w[3, c])
        if dmax < tol:
            break
    return it


@wrapper
def solve(H, f, L, U0, Tt, f_max, mu0, half_step, start, n_prop, max_iter, tol):
    """(U, iterations) of :func:`solve_into` on the QP (H (N m, N m), f) from the warm start
    U0, the moves starting at the MPC samples ``start`` (N,): for Python callers (tests,
    benchmarks)."""
    U = U0.copy()
    nv = U.size
    w = np.zeros((5, nv))
    w[1] = f
    H3 = np.zeros((1, nv, nv))
    H3[0] = H
    it = solve_into(H3, 0, L, U, w, Tt, f_max, mu0, half_step, start, n_prop, max_iter,
                    tol)
    return U, it


def sizes(horizon: int, n_prop: int, nq: int, lag: bool) -> tuple[int, int]:
    """(the plan's length N 2 n_prop, the error state's 2 (6 + nq) + 3 (+ 2 n_prop))."""
    m = 2 * n_prop
    return horizon * m, 2 * (6 + nq) + 3 + (m if lag else 0)
