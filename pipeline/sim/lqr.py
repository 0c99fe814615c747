"""Designed gains: LQR on the plant linearised about the reference flight (MODEL.md §7).

The error state z = [p, Theta, q, v, omega, q_dot] (2 (6 + nq)) and the input T_xz
(2 n_prop) are linearised by central finite differences of the nonlinear plant
right-hand side (pipeline.sim.plant.rhs) about the trimmed reference flight: level,
at the reference heading and speed, thrust balancing the drag, modes at their static
deflection under weight, buoyancy and that thrust. The gains come from the
continuous algebraic Riccati equation (``scipy.linalg.solve_continuous_are``)
restricted to the controllable subspace (orthonormal basis of the controllability
matrix): uncontrollable directions (with the paper's basis: q_y and the lateral
channels' unreachable parts) get no gain and are reported. Weights by Bryson's rule:
Q = diag(1 / e_max^2), R = I / f_scale^2 (pipeline.options.LQRWeights).

Two options make the design robust to where the vehicle really starts and to the
actuators it really has (issue 24, docs/simulation.md "The robust servo-elastic law"):

- ``design_model: residualized`` (two time scales). In the attached axes of the modal
  basis the rigid-elastic coupling M_re is large (the reference vehicle's effective yaw
  inertia at the elastic frequencies is a sixth of its static one), and a design on the
  full model may stabilise the rigid body through it: its yaw-rate gain then has the
  destabilising sign and the modes' gains put it right, which holds within about a degree
  of heading of the design point. The residualised design (singular perturbation,
  Kokotovic, Khalil & O'Reilly 1986, ch. 2; the modes' fast subsystem set to its
  quasi-static solution, :func:`residualize`) designs the rigid loops on what the modes do
  below their frequencies, and gives the modes no gain: the frequency-separation rule of
  docs/simulation.md made a design step. What the modes do with those gains (spillover)
  is reported (``spillover_max_real``, instantaneous actuators) and analysed by the linear
  analysis stage with the real actuators.
- ``thrust_bias`` (thruster biasing, as dynamic positioning does for azimuth thrusters
  that turn slowly: Johansen & Fossen 2013, Automatica 49(5), section 2.4). At the trim
  every propeller of an airship in calm air gives a few newtons; a correction then turns
  its thrust vector through zero, which a 20 deg/s vectoring servo takes seconds for.
  With a bias every propeller carries a thrust in the null space of the model's
  allocation (:func:`null_space_bias`: no net force, moment or modal load in the model),
  and the thrust square to it, what needs the vectoring, is weighted by how fast the
  servo can give it (:func:`vectoring_weight`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..core.codes import N_RIGID
from ..core.layout import MODES, QUAT, RATE, VEL
from ..core.parts import sizes
from ..core.rigid import euler_rate_matrix, euler_to_quat, quat_to_euler
from ..options import LQRWeights
from .plant import rhs
from .trim import trim as trim_level

log = logging.getLogger(__name__)


def trim(plant, speed: float, psi: float, kind: str = "equilibrium"
         ) -> tuple[np.ndarray, np.ndarray]:
    """Trimmed state (plant layout) and thrust (n_prop, 2) of level flight at ``speed``:
    ``equilibrium`` (pipeline.sim.trim: every rigid-body acceleration zero where the thrust
    reaches, the vehicle's heaviness held by the thrust, the modes at their static
    deflection) or ``drag`` (equal forward thrust balancing the drag, the modes at the
    static deflection under it: what the design used before)."""
    if kind == "equilibrium":
        t = trim_level(plant, speed, psi)
        return t.x, t.Tv
    from ..core.codes import MODELLED
    from .build import trim_thrust
    from .forces import generalized_forces, thrust_wrench
    from .trim import level_state

    nq, _ = sizes(plant)
    x = level_state(plant, speed, psi)
    Tv = trim_thrust(plant, speed, psi, "drag")
    if nq:
        F = generalized_forces(plant, 0.0, x, np.zeros_like(Tv), MODELLED)
        _, Qt, _ = thrust_wrench(plant, np.zeros(nq), Tv)
        x[MODES:MODES + nq] = np.linalg.solve(plant.structure.K, F[N_RIGID:] + Qt)
    return x, Tv


def _z_to_x(nq, z, xt):
    x = xt.copy()
    x[:3] = z[:3]
    x[QUAT:QUAT + 4] = euler_to_quat(z[3], z[4], z[5])
    x[MODES:MODES + nq] = z[N_RIGID:N_RIGID + nq]
    x[VEL:VEL + N_RIGID] = z[N_RIGID + nq:2 * N_RIGID + nq]
    x[MODES + nq:] = z[2 * N_RIGID + nq:]
    return x


def _zdot(plant, z, T, xt):
    nq, n_prop = sizes(plant)
    x = _z_to_x(nq, z, xt)
    Tv = np.column_stack([T[:n_prop], T[n_prop:]])
    dx = rhs(plant, 0.0, x, Tv)
    n = N_RIGID + nq
    out = np.empty_like(z)
    out[:3] = dx[:3]
    out[3:6] = euler_rate_matrix(z[3], z[4]) @ z[n + 3:n + 6]
    out[N_RIGID:n] = z[n + N_RIGID:]
    out[n:n + N_RIGID] = dx[VEL:VEL + N_RIGID]
    out[n + N_RIGID:] = dx[MODES + nq:]
    return out


def state_of(plant, x) -> np.ndarray:
    """z of a plant state x."""
    nq, _ = sizes(plant)
    return np.concatenate([x[:3], quat_to_euler(x[QUAT:QUAT + 4]), x[MODES:MODES + nq],
                           x[VEL:RATE + 3], x[MODES + nq:]])


def linearize(plant, speed: float, psi: float, h: float = 1e-6, kind: str = "equilibrium"):
    """(A, B, z_trim, T_trim (2 n_prop,)): z_dot ~ A (z - z_t) + B (T - T_t) about the trim
    (:func:`trim` of ``kind``)."""
    xt, Tv = trim(plant, speed, psi, kind)
    zt = state_of(plant, xt)
    Tt = np.concatenate([Tv[:, 0], Tv[:, 1]])
    n = zt.size
    A = np.empty((n, n))
    for j in range(n):
        d = np.zeros(n)
        d[j] = h * max(1.0, abs(zt[j]))
        A[:, j] = (_zdot(plant, zt + d, Tt, xt) - _zdot(plant, zt - d, Tt, xt)) / (2 * d[j])
    m = Tt.size
    B = np.empty((n, m))
    for j in range(m):
        d = np.zeros(m)
        d[j] = 1e-3
        B[:, j] = (_zdot(plant, zt, Tt + d, xt) - _zdot(plant, zt, Tt - d, xt)) / 2e-3
    return A, B, zt, Tt


def controllable_basis(A, B, tol: float = 1e-9) -> np.ndarray:
    """Orthonormal basis (n, r) of the controllable subspace (scaled controllability matrix)."""
    n = A.shape[0]
    blocks = [B]
    for _ in range(n - 1):
        nxt = A @ blocks[-1]
        nrm = np.linalg.norm(nxt)
        blocks.append(nxt / nrm if nrm > 0 else nxt)
    Cm = np.hstack(blocks)
    U, s, _ = np.linalg.svd(Cm, full_matrices=False)
    r = int(np.sum(s > tol * s[0])) if s.size and s[0] > 0 else 0
    return U[:, :r]


def staircase_basis(A, B, tol: float = 1e-9) -> np.ndarray:
    """Orthonormal basis (n, r) of the controllable subspace by the orthogonal staircase
    (Van Dooren 1981): B's range, then A's image of each new block with what is already
    spanned projected out (twice, for orthogonality), until no direction above
    tol ||A|| is new. A-invariant to that tolerance, which the normalised Krylov matrix
    of :func:`controllable_basis` is not when its blocks are nearly dependent."""
    n = A.shape[0]
    scale = max(float(np.linalg.norm(A, 2)), np.finfo(float).tiny)
    U, s, _ = np.linalg.svd(B, full_matrices=False)
    r = int(np.sum(s > tol * s[0])) if s.size and s[0] > 0 else 0
    V = new = U[:, :r]
    while V.shape[1] < n and new.shape[1]:
        W = A @ new
        W = W - V @ (V.T @ W)
        W = W - V @ (V.T @ W)
        U, s, _ = np.linalg.svd(W, full_matrices=False)
        new = U[:, :int(np.sum(s > tol * scale))]
        V = np.hstack([V, new])
    return V


N_INTEGRAL = 3
"""Integrated channels of the LQR with integral action: the position error x, y, z."""


@dataclass(frozen=True)
class LQRDesign:
    """One LQR design at one speed: the gain, the trim it regulates about, the linear model
    it was designed on and what the design found."""

    K: np.ndarray          # (2 n_prop, n + N_INTEGRAL): T = T_trim + K [z_ref - z; integral]
    z_trim: np.ndarray     # (n,): the state regulated about (the modes: undeformed or trim)
    T_trim: np.ndarray     # (2 n_prop,): the thrust that holds it
    A: np.ndarray          # (n, n) the linearised plant (error state z)
    B: np.ndarray          # (n, 2 n_prop)
    rank: int              # of the controllable subspace of the design's (augmented) system
    closed_loop_eigs: np.ndarray
    uncontrollable_eigs: np.ndarray
    e_clip: np.ndarray     # (n,) error clip per state
    speed: float           # the design speed (m/s)
    integral: bool         # integral action on the position error
    modes_about: str       # "undeformed" or "trim"
    basis: np.ndarray | None = None  # (n + ni, rank) the controllable subspace designed on
    Q: np.ndarray | None = None      # (n + ni, n + ni) the state weight (Bryson's rule)
    R: np.ndarray | None = None      # (2 n_prop, 2 n_prop) the thrust weight
    design_model: str = "full"      # "full" or "residualized" (LQRWeights.design_model)
    spillover_max_real: float = math.nan  # residualized: max Re(eig) of the full model with
    #                                      its gains (instantaneous actuators; 1/s)
    bias: np.ndarray | None = None   # (2 n_prop,) the null-space thrust bias in T_trim (N)
    bias_ratio: float = math.nan     # its smallest propeller magnitude over its largest


DEFAULT_WEIGHTS = LQRWeights()


def hold_undeformed(plant, zt, Tt) -> tuple[np.ndarray, np.ndarray]:
    """(z, T): the trim moved to the undeformed shape (q = 0, q_dot = 0) with the thrust
    that holds it there: T + dT, dT the least-norm thrust in the null space of the rigid
    rows whose modal forces cancel K q_trim (what the weight, buoyancy and thrust
    distributions load the modes with at the trim); modes the thrust cannot reach (zero
    rows) keep what is left."""
    from ..core.geometry import allocation_matrix

    nq, _ = sizes(plant)
    if nq == 0:
        return zt, Tt
    q_trim = zt[N_RIGID:N_RIGID + nq]
    B0 = allocation_matrix(plant.mounts, np.zeros(nq), 0)
    Br, Bm = B0[:N_RIGID], B0[N_RIGID:]
    Nr = np.eye(B0.shape[1]) - np.linalg.pinv(Br) @ Br
    dT = Nr @ np.linalg.pinv(Bm @ Nr) @ (-(plant.structure.K @ q_trim))
    z = zt.copy()
    z[N_RIGID:N_RIGID + nq] = 0.0
    return z, Tt + dT


def design(plant, speed: float, psi: float, w: LQRWeights = DEFAULT_WEIGHTS,
           f_max: float | None = None, mu_rate_max: float = math.inf) -> LQRDesign:
    """LQR gains on the controllable subspace of the linearised plant, with integral action
    on the position error when ``w.integral_time_s`` > 0 (the state augmented with
    int (p_ref - p) dt, weighted by Bryson's rule as a position error of position_m held
    for integral_time_s). ``f_max`` (N) and ``mu_rate_max`` (rad/s), the propellers'
    limits, are used by ``w.thrust_bias`` alone (the module docstring)."""
    nq, _ = sizes(plant)
    A, B, zt, Tt = linearize(plant, speed, psi, kind=w.trim)
    n = A.shape[0]
    e = np.concatenate([[w.position_m] * 3, [w.angle_rad] * 3, [w.modal] * nq,
                        [w.velocity_m_s] * 3, [w.rate_rad_s] * 3, [w.modal_rate] * nq])
    integral = bool(np.isfinite(w.integral_time_s) and w.integral_time_s > 0)
    ni = N_INTEGRAL if integral else 0
    # the augmented system [dz; integral]: d/dt integral = p_ref - p = -(dz)[:3]
    Aa = np.zeros((n + ni, n + ni))
    Aa[:n, :n] = A
    for i in range(ni):
        Aa[n + i, i] = -1.0
    Ba = np.zeros((n + ni, B.shape[1]))
    Ba[:n] = B
    qd = 1.0 / e**2
    if ni:
        qd = np.concatenate([qd, [1.0 / (w.position_m * w.integral_time_s) ** 2] * ni])
    Q = np.diag(qd)
    R = np.eye(B.shape[1]) / w.thrust_N**2
    bias, ratio = None, math.nan
    if w.thrust_bias > 0:
        if f_max is None or not f_max > 0:
            raise ValueError("a thrust bias needs the propellers' f_max")
        try:  # no load on the modes either, where the null space allows it
            bias, ratio = null_space_bias(B[n - N_RIGID - nq:], w.thrust_bias * f_max)
        except ValueError:  # else the rigid body's alone (a static deflection it holds)
            try:
                bias, ratio = null_space_bias(B[n - N_RIGID - nq:n - nq],
                                              w.thrust_bias * f_max)
            except ValueError as exc:  # three propellers: no internal force exists
                log.warning("no thrust bias at %g m/s (%s): the design runs unbiased, its "
                            "corrections turn thrust vectors through zero", speed, exc)
                bias, ratio = None, 0.0
        if bias is not None:
            turn = min(1.0, mu_rate_max * w.vectoring_horizon_s * w.thrust_bias)
            R = vectoring_weight(bias, w.thrust_N, turn)
    if w.design_model == "residualized" and nq:
        return _residualized(plant, w, A, B, Aa, Ba, Q, R, zt, Tt, e, ni, integral, speed,
                             bias, ratio)
    V, Ka, cl, unc = _regulate_controllable(Aa, Ba, Q, R)
    K, zt, Tt = _law(plant, w, Ka, n, ni, zt, Tt, bias)
    return LQRDesign(K=K, z_trim=zt, T_trim=Tt, A=A, B=B, rank=V.shape[1],
                     closed_loop_eigs=cl, uncontrollable_eigs=unc, e_clip=w.clip * e,
                     speed=float(speed), integral=integral, modes_about=w.modes_about,
                     basis=V, Q=Q, R=R, bias=bias, bias_ratio=ratio)


def modal_states(nq: int) -> np.ndarray:
    """The indices of the modal displacements and rates in the error state z = [p, Theta,
    q, v, omega, q_dot] (2 (6 + nq)): the fast states of the residualised designs."""
    n = N_RIGID + nq
    return np.r_[N_RIGID:n, n + N_RIGID:2 * n]


def residualize(A: np.ndarray, B: np.ndarray, fast: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The slow subsystem of x' = A x + B u with the states ``fast`` at their quasi-static
    solution (singular perturbation: x_f' = 0, x_f = -A_ff^-1 (A_fs x_s + B_f u)):
    (A_s - A_sf A_ff^-1 A_fs, B_s - A_sf A_ff^-1 B_f, the slow indices). A_ff must be
    invertible (the modes' stiffness positive)."""
    slow = np.setdiff1d(np.arange(A.shape[0]), fast)
    Aff = A[np.ix_(fast, fast)]
    X = np.linalg.solve(Aff, np.hstack([A[np.ix_(fast, slow)], B[fast]]))
    Asf = A[np.ix_(slow, fast)]
    Ar = A[np.ix_(slow, slow)] - Asf @ X[:, :slow.size]
    Br = B[slow] - Asf @ X[:, slow.size:]
    return Ar, Br, slow


def _residualized(plant, w, A, B, Aa, Ba, Q, R, zt, Tt, e, ni, integral, speed, bias,
                  ratio) -> LQRDesign:
    """:func:`design`'s two-time-scale branch: the gains of the rigid states (and the
    integral) from the residualised model, zero on the modes."""
    nq, _ = sizes(plant)
    n = A.shape[0]
    Ar, Br, slow = residualize(Aa, Ba, modal_states(nq))
    V, Kr, cl, unc = _regulate_controllable(Ar, Br, Q[np.ix_(slow, slow)], R)
    Ka = np.zeros((B.shape[1], n + ni))
    Ka[:, slow] = Kr
    spill = float(np.max(np.linalg.eigvals(Aa - Ba @ Ka).real))
    K, zt, Tt = _law(plant, w, Ka, n, ni, zt, Tt, bias)
    return LQRDesign(K=K, z_trim=zt, T_trim=Tt, A=A, B=B, rank=V.shape[1],
                     closed_loop_eigs=cl, uncontrollable_eigs=unc, e_clip=w.clip * e,
                     speed=float(speed), integral=integral, modes_about=w.modes_about,
                     basis=controllable_basis(Aa, Ba), Q=Q, R=R,
                     design_model="residualized", spillover_max_real=spill, bias=bias,
                     bias_ratio=ratio)


AXIS_PATTERNS_MAX_PROP = 8
"""Up to this many propellers every axis pattern is tried (4^n), beyond a seeded sample."""


def null_space_bias(Bdyn: np.ndarray, largest_N: float) -> tuple[np.ndarray, float]:
    """A thrust pattern T (2 n_prop: the x components, then the z) with Bdyn T = 0 (Bdyn the
    rows the thrust drives: (6 + nq, 2 n_prop)) and every propeller's magnitude as even
    as the null space allows, scaled so that the largest is ``largest_N``; returns it and
    its smallest magnitude over its largest.

    Deterministic: every pattern of each propeller along +-x or +-z (a seeded sample of
    4096 beyond AXIS_PATTERNS_MAX_PROP propellers) projected onto the null space, the most
    even kept (ties to the first), then polished by SLSQP (maximise the smallest squared
    magnitude over the unit sphere of the null-space coordinates).

    Raises
    ------
    ValueError
        The null space is empty, or no pattern in it moves every propeller.
    """
    from scipy.optimize import minimize

    m = Bdyn.shape[1]
    n_prop = m // 2
    N = sla.null_space(Bdyn)
    if N.shape[1] == 0:
        raise ValueError("the allocation has no null space: no thrust bias exists "
                         "(set lqr.thrust_bias 0)")
    axes = np.zeros((4, 2))
    axes[0, 0], axes[1, 0], axes[2, 1], axes[3, 1] = 1.0, -1.0, 1.0, -1.0
    if n_prop <= AXIS_PATTERNS_MAX_PROP:
        idx = np.array(np.meshgrid(*[np.arange(4)] * n_prop, indexing="ij")).reshape(
            n_prop, -1).T
    else:
        idx = np.random.default_rng(0).integers(0, 4, size=(4096, n_prop))
    P = np.zeros((idx.shape[0], m))
    P[:, :n_prop] = axes[idx, 0]
    P[:, n_prop:] = axes[idx, 1]
    C = P @ N  # null-space coordinates of each projected pattern
    T = C @ N.T
    mag = np.hypot(T[:, :n_prop], T[:, n_prop:])
    score = np.min(mag, axis=1) / np.maximum(np.max(mag, axis=1), 1e-300)
    c0 = C[int(np.argmax(np.round(score, 9)))]
    c0 = c0 / max(np.linalg.norm(c0), 1e-300)

    def mags2(c):
        t = N @ c
        return t[:n_prop] ** 2 + t[n_prop:] ** 2

    res = minimize(lambda z: -z[-1], np.r_[c0, float(np.min(mags2(c0)))], method="SLSQP",
                   constraints=[{"type": "ineq", "fun": lambda z: mags2(z[:-1]) - z[-1]},
                                {"type": "eq", "fun": lambda z: z[:-1] @ z[:-1] - 1.0}],
                   options={"maxiter": 200, "ftol": 1e-12})
    c = res.x[:-1] if res.success and np.min(mags2(res.x[:-1])) >= np.min(mags2(c0)) else c0
    t = N @ c
    mag = np.hypot(t[:n_prop], t[n_prop:])
    if not np.min(mag) > 1e-6 * np.max(mag):
        raise ValueError("no thrust pattern in the allocation's null space moves every "
                         "propeller (set lqr.thrust_bias 0)")
    return t * (largest_N / np.max(mag)), float(np.min(mag) / np.max(mag))


def vectoring_weight(bias: np.ndarray, thrust_N: float, turn: float) -> np.ndarray:
    """The thrust weight R (2 n_prop square) of a biased design: per propeller, the thrust
    along its bias weighted by Bryson's rule as an excursion of ``thrust_N``, the thrust
    square to it (what the vectoring must turn) as one of ``turn`` x thrust_N (turn in
    (0, 1]: 1 is the unbiased R)."""
    m = bias.size
    n_prop = m // 2
    turn = min(1.0, max(float(turn), 1e-6))
    Rot = np.zeros((m, m))
    for i in range(n_prop):
        c, s = bias[i], bias[n_prop + i]
        h = math.hypot(c, s)
        c, s = c / h, s / h
        Rot[i, i], Rot[n_prop + i, i] = c, s
        Rot[i, n_prop + i], Rot[n_prop + i, n_prop + i] = -s, c
    r = np.r_[[1.0 / thrust_N**2] * n_prop, [1.0 / (turn * thrust_N) ** 2] * n_prop]
    return Rot @ np.diag(r) @ Rot.T


def _regulate_controllable(Aa, Ba, Q, R):
    """(V, Ka, closed-loop eigenvalues, uncontrollable ones) of the LQR on the controllable
    subspace V of (Aa, Ba). Translation is neutral (no restoring): it is controllable
    through the thrust. The Krylov basis first (it leaves the barely reached directions
    alone); when its closed loop is not stable, it missed a direction the instability
    lives in: the staircase basis, invariant by construction, then decides (3 propellers
    at 8 m/s)."""
    V = controllable_basis(Aa, Ba)
    Ka, cl, unc = _regulate(Aa, Ba, Q, R, V)
    if not np.max(cl.real) < 0:
        V = staircase_basis(Aa, Ba)
        Ka, cl, unc = _regulate(Aa, Ba, Q, R, V)
    return V, Ka, cl, unc


def _law(plant, w, Ka, n, ni, zt, Tt, bias):
    """(K, z_trim, T_trim) of the law from the regulator's gain Ka (u = -Ka [z; integral]):
    T = T_t - Ka [z - z_ref; integral] = T_t + K [z_ref - z; integral], K = [Ka_z, -Ka_i];
    the trim moved to the undeformed shape when the modes are regulated about it, and
    the thrust bias (None: none) added to its thrust."""
    K = np.zeros((Ka.shape[0], n + N_INTEGRAL))
    K[:, :n] = Ka[:, :n]
    if ni:
        K[:, n:] = -Ka[:, n:]
    if w.modes_about == "undeformed":
        zt, Tt = hold_undeformed(plant, zt, Tt)
    if bias is not None:
        Tt = Tt + bias
    return K, zt, Tt


def _regulate(Aa, Ba, Q, R, V):
    """The LQR gain (u = -Ka z) on the subspace V, the closed-loop eigenvalues and those
    of the complement (uncontrollable)."""
    Ar, Br, Qr = V.T @ Aa @ V, V.T @ Ba, V.T @ Q @ V
    X = sla.solve_continuous_are(Ar, Br, Qr, R)
    Kr = np.linalg.solve(R, Br.T @ X)
    Ka = Kr @ V.T
    cl = np.linalg.eigvals(Aa - Ba @ Ka)
    Wc = sla.null_space(V.T) if V.shape[1] < Aa.shape[0] else np.zeros((Aa.shape[0], 0))
    unc = np.linalg.eigvals(Wc.T @ Aa @ Wc) if Wc.shape[1] else np.zeros(0)
    return Ka, cl, unc


def design_schedule(plant, speeds, psi: float, w: LQRWeights = DEFAULT_WEIGHTS,
                    f_max: float | None = None, mu_rate_max: float = math.inf
                    ) -> list[LQRDesign]:
    """One design per speed (ascending): the gain schedule interpolated on the command speed.

    Raises :class:`pipeline.errors.NumericalError` when a design does not exist (the
    Riccati equation has no stabilising solution, a linearisation is not finite) or
    is not stable on the linearised plant (a residualised design: on the slow model it is
    designed on): the case is then flagged, not the run. A residualised design whose gains
    destabilise the full model's modes (``spillover_max_real`` >= 0) is left out of the
    schedule with a warning (the schedule holds its neighbours' gains there); none left
    raises.
    """
    from ..errors import NumericalError

    out = []
    for v in sorted(set(float(x) for x in speeds)):
        try:
            d = design(plant, v, psi, w, f_max, mu_rate_max)
        except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
            raise NumericalError(f"the LQR design at {v} m/s failed ({exc}); try other "
                                 "lqr weights (cases.<case>.lqr)") from None
        if not np.max(d.closed_loop_eigs.real) < 0:
            raise NumericalError(f"the LQR design at {v} m/s is not stable on the linearised "
                                 f"plant (max Re(eig) {np.max(d.closed_loop_eigs.real):.3g}); "
                                 "try other lqr weights (cases.<case>.lqr)")
        if d.design_model == "residualized" and not d.spillover_max_real < 0:
            log.warning("the residualised LQR design at %g m/s destabilises the modes "
                        "(spillover: max Re(eig) %.3g 1/s on the full model): the schedule "
                        "does not use it", v, d.spillover_max_real)
            continue
        out.append(d)
    if not out:
        raise NumericalError("every residualised LQR design of the schedule destabilises the "
                             "modes (spillover); try lqr.design_model full or other weights")
    return out


def wrap(a: float) -> float:
    """The angle a (rad) wrapped into [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi

