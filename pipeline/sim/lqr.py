"""Designed gains: LQR on the plant linearised about the reference flight (MODEL.md §7).

The error state z = [p, Theta, q, v, omega, q_dot] (2 (6 + nq)) and the input
T_xz (12) are linearised by central finite differences of the nonlinear plant
right-hand side about the trimmed reference flight: level, at the reference
heading and speed, thrust balancing the drag, modes at their static deflection
under weight, buoyancy and that thrust. The gains come from the continuous
algebraic Riccati equation (``scipy.linalg.solve_continuous_are``) restricted
to the controllable subspace (orthonormal basis of the controllability
matrix): uncontrollable directions (with the paper's basis: q_y and the
lateral channels' unreachable parts) get no gain and are reported. Weights by
Bryson's rule: Q = diag(1 / e_max^2), R = I / f_scale^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .plant import model_forces, rhs, thrust_wrench
from .rigid import euler_rate_matrix, euler_to_quat


@dataclass(frozen=True)
class LQRWeights:
    """Largest acceptable excursions (Bryson's rule); units in the names."""

    position_m: float = 1.0
    angle_rad: float = 0.05
    modal: float = 0.2
    velocity_m_s: float = 0.5
    rate_rad_s: float = 0.05
    modal_rate: float = 1.0
    thrust_N: float = 150.0
    clip: float = 3.0
    """errors beyond clip x the excursions above are clipped before the gain (inf: off)"""
    schedule_m_s: tuple[float, ...] = ()
    """design speeds of a gain schedule (m/s); empty: one design at the reference speed,
    or, with guidance, DEFAULT_SCHEDULE_M_S plus the reference speed"""


DEFAULT_SCHEDULE_M_S = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
"""Gain-schedule speeds with guidance: from near hover (0.5 m/s; at 0 the lateral channel
loses its aerodynamic side force and the design its rank) to above the catch-up speed."""


def trim(P, speed: float, psi: float) -> tuple[np.ndarray, np.ndarray]:
    """Trimmed state (plant layout) and thrust (6, 2) for level flight at ``speed``."""
    nq = P.nq
    x = np.zeros(13 + 2 * nq)
    x[3:7] = euler_to_quat(0.0, 0.0, psi)
    x[7] = speed
    F = model_forces(P, 0.0, x, 1)
    Tv = np.zeros((6, 2))
    Tv[:, 0] = max(-F[0], 0.0) / 6.0
    if nq:
        _, Qt, _ = thrust_wrench(P, np.zeros(nq), Tv, P.thrust_model)
        # static deflection under the modal loads (weight, buoyancy, thrust): K q = Q
        load = F[6:] + Qt
        q = np.linalg.solve(P.K, load + P.K @ np.zeros(nq))
        x[13:13 + nq] = q
    return x, Tv


def _z_to_x(P, z, xt):
    nq = P.nq
    x = xt.copy()
    x[:3] = z[:3]
    x[3:7] = euler_to_quat(z[3], z[4], z[5])
    x[13:13 + nq] = z[6:6 + nq]
    x[7:13] = z[6 + nq:12 + nq]
    x[13 + nq:] = z[12 + nq:]
    return x


def _zdot(P, z, T12, xt):
    nq = P.nq
    x = _z_to_x(P, z, xt)
    Tv = np.column_stack([T12[:6], T12[6:]])
    dx = rhs(P, 0.0, x, Tv)
    out = np.empty_like(z)
    out[:3] = dx[:3]
    out[3:6] = euler_rate_matrix(z[3], z[4]) @ z[9 + nq:12 + nq]
    out[6:6 + nq] = z[12 + nq:]
    out[6 + nq:12 + nq] = dx[7:13]
    out[12 + nq:] = dx[13 + nq:]
    return out


def state_of(P, x) -> np.ndarray:
    """z of a plant state x."""
    from .rigid import quat_to_euler

    nq = P.nq
    return np.concatenate([x[:3], quat_to_euler(x[3:7]), x[13:13 + nq], x[7:13],
                           x[13 + nq:]])


def linearize(P, speed: float, psi: float, h: float = 1e-6):
    """(A, B, z_trim, T_trim (12,)): z_dot ~ A (z - z_t) + B (T - T_t) about the trim."""
    xt, Tv = trim(P, speed, psi)
    zt = state_of(P, xt)
    Tt = np.concatenate([Tv[:, 0], Tv[:, 1]])
    n = zt.size
    A = np.empty((n, n))
    for j in range(n):
        d = np.zeros(n)
        d[j] = h * max(1.0, abs(zt[j]))
        A[:, j] = (_zdot(P, zt + d, Tt, xt) - _zdot(P, zt - d, Tt, xt)) / (2 * d[j])
    B = np.empty((n, 12))
    for j in range(12):
        d = np.zeros(12)
        d[j] = 1e-3
        B[:, j] = (_zdot(P, zt, Tt + d, xt) - _zdot(P, zt, Tt - d, xt)) / 2e-3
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
    r = int(np.sum(s > tol * s[0]))
    return U[:, :r]


@dataclass(frozen=True)
class LQRDesign:
    K: np.ndarray          # (12, n): T = T_trim + K (z_ref - z)
    z_trim: np.ndarray
    T_trim: np.ndarray
    A: np.ndarray
    B: np.ndarray
    rank: int
    closed_loop_eigs: np.ndarray
    uncontrollable_eigs: np.ndarray
    e_clip: np.ndarray     # (n,) error clip per state


def design(P, speed: float, psi: float, w: LQRWeights = LQRWeights()) -> LQRDesign:
    """LQR gains on the controllable subspace of the linearised plant."""
    nq = P.nq
    A, B, zt, Tt = linearize(P, speed, psi)
    e = np.concatenate([[w.position_m] * 3, [w.angle_rad] * 3, [w.modal] * nq,
                        [w.velocity_m_s] * 3, [w.rate_rad_s] * 3, [w.modal_rate] * nq])
    Q = np.diag(1.0 / e**2)
    R = np.eye(12) / w.thrust_N**2
    # translation is neutral (no restoring): it is controllable through the thrust
    V = controllable_basis(A, B)
    Ar, Br, Qr = V.T @ A @ V, V.T @ B, V.T @ Q @ V
    X = sla.solve_continuous_are(Ar, Br, Qr, R)
    Kr = np.linalg.solve(R, Br.T @ X)
    K = Kr @ V.T
    cl = np.linalg.eigvals(A - B @ K)
    # eigenvalues of A in the uncontrollable complement
    Wc = sla.null_space(V.T) if V.shape[1] < A.shape[0] else np.zeros((A.shape[0], 0))
    unc = np.linalg.eigvals(Wc.T @ A @ Wc) if Wc.shape[1] else np.zeros(0)
    return LQRDesign(K=K, z_trim=zt, T_trim=Tt, A=A, B=B, rank=V.shape[1],
                     closed_loop_eigs=cl, uncontrollable_eigs=unc, e_clip=w.clip * e)


def design_schedule(P, speeds, psi: float, w: LQRWeights = LQRWeights()) -> list[LQRDesign]:
    """One design per speed (ascending): the gain schedule interpolated on the command speed.

    Raises :class:`pipeline.errors.NumericalError` when a design does not exist (the
    Riccati equation has no stabilising solution, a linearisation is not finite) or
    is not stable on the linearised plant: the case is then flagged, not the run.
    """
    from ..errors import NumericalError

    out = []
    for v in sorted(set(float(x) for x in speeds)):
        try:
            d = design(P, v, psi, w)
        except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
            raise NumericalError(f"the LQR design at {v} m/s failed ({exc}); try other "
                                 "lqr weights (cases.<case>.lqr)") from None
        if not np.max(d.closed_loop_eigs.real) < 0:
            raise NumericalError(f"the LQR design at {v} m/s is not stable on the linearised "
                                 f"plant (max Re(eig) {np.max(d.closed_loop_eigs.real):.3g}); "
                                 "try other lqr weights (cases.<case>.lqr)")
        out.append(d)
    return out


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi
