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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..options import LQRWeights
from ..vehicle import N_RIGID
from .forces import generalized_forces, thrust_wrench
from .parts import MODELLED, MODES, QUAT, RATE, VEL, n_state, sizes
from .plant import rhs
from .rigid import euler_rate_matrix, euler_to_quat, quat_to_euler


def trim(plant, speed: float, psi: float) -> tuple[np.ndarray, np.ndarray]:
    """Trimmed state (plant layout) and thrust (n_prop, 2) for level flight at ``speed``."""
    nq, n_prop = sizes(plant)
    x = np.zeros(n_state(nq))
    x[QUAT:QUAT + 4] = euler_to_quat(0.0, 0.0, psi)
    x[VEL] = speed
    F = generalized_forces(plant, 0.0, x, np.zeros((n_prop, 2)), MODELLED)
    Tv = np.zeros((n_prop, 2))
    Tv[:, 0] = max(-F[0], 0.0) / n_prop
    if nq:
        _, Qt, _ = thrust_wrench(plant, np.zeros(nq), Tv)
        # static deflection under the modal loads (weight, buoyancy, thrust): K q = Q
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


def linearize(plant, speed: float, psi: float, h: float = 1e-6):
    """(A, B, z_trim, T_trim (2 n_prop,)): z_dot ~ A (z - z_t) + B (T - T_t) about the trim."""
    xt, Tv = trim(plant, speed, psi)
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


@dataclass(frozen=True)
class LQRDesign:
    K: np.ndarray          # (2 n_prop, n): T = T_trim + K (z_ref - z)
    z_trim: np.ndarray
    T_trim: np.ndarray
    A: np.ndarray
    B: np.ndarray
    rank: int
    closed_loop_eigs: np.ndarray
    uncontrollable_eigs: np.ndarray
    e_clip: np.ndarray     # (n,) error clip per state
    speed: float           # the design speed (m/s)


DEFAULT_WEIGHTS = LQRWeights()


def design(plant, speed: float, psi: float, w: LQRWeights = DEFAULT_WEIGHTS) -> LQRDesign:
    """LQR gains on the controllable subspace of the linearised plant."""
    nq, _ = sizes(plant)
    A, B, zt, Tt = linearize(plant, speed, psi)
    e = np.concatenate([[w.position_m] * 3, [w.angle_rad] * 3, [w.modal] * nq,
                        [w.velocity_m_s] * 3, [w.rate_rad_s] * 3, [w.modal_rate] * nq])
    Q = np.diag(1.0 / e**2)
    R = np.eye(B.shape[1]) / w.thrust_N**2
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
                     closed_loop_eigs=cl, uncontrollable_eigs=unc, e_clip=w.clip * e,
                     speed=float(speed))


def design_schedule(plant, speeds, psi: float,
                    w: LQRWeights = DEFAULT_WEIGHTS) -> list[LQRDesign]:
    """One design per speed (ascending): the gain schedule interpolated on the command speed.

    Raises :class:`pipeline.errors.NumericalError` when a design does not exist (the
    Riccati equation has no stabilising solution, a linearisation is not finite) or
    is not stable on the linearised plant: the case is then flagged, not the run.
    """
    from ..errors import NumericalError

    out = []
    for v in sorted(set(float(x) for x in speeds)):
        try:
            d = design(plant, v, psi, w)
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

