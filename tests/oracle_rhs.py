"""The plant's right-hand side in plain NumPy (no numba), written from MODEL.md §3.

A test oracle: an independent implementation of :func:`pipeline.sim.plant.rhs` (the
compiled plant of pipeline.sim.forces and pipeline.sim.plant): the same
state layout and the same physics, written again from the equations with
array operations instead of loops, and calling nothing compiled. It serves
two purposes:

- a cross-check of the compiled plant (``tests/test_python_rhs.py``: the two
  agree to round-off on random states, both thrust models, with and without
  wind);
- the plain-Python baseline of ``benchmarks/bench_sim.py`` (the same case
  through ``scipy.integrate.solve_ivp``).

State x = [p (3, inertial, m), quat (4, [w x y z]), nu = [v, omega] (6, body),
q (nq), q_dot (nq)]; Tv (n_prop, 2) the held thrust [T_x, T_z] of each propeller in
its vectoring plane, N. Equations (MODEL.md §3):

    M_sys [nu_dot; q_ddot] = F_S + F_I + F_G + F_B + F_A + F_T
    p_dot = R_BI v,   quat_dot = 1/2 quat (x) [0, omega],   d(q)/dt = q_dot

- F_I (Kirchhoff): with the momenta [P_lin; H] = [M_RB + M_A,cor, M_re] [nu; q_dot],
  F_I = [-omega x P_lin; -omega x H - v x P_lin; 0];
- F_G + F_B: net (W - B) e_b, e_b = R_BI^T e_z; moments of the weight on the
  deformed mass distribution, (m r_G + Gamma q) x (g e_b), and of the buoyancy
  on the deformed volume distribution, -(phi_vol q) x (B e_b); modal loads
  Q_G + Q_B = g e_b . Gamma - B e_b . phi_vol;
- F_S = [0; -K q - C q_dot];
- F_A: coefficients by trilinear look-up (clamped) at the air-relative
  (V, alpha, beta), forces q S c_F, moments q S l c_M about the body origin;
  Q_A = (shape at the centre of pressure on the hull axis) . force, the centre
  of pressure the point x on the axis whose moment x e_x x F best matches
  the aerodynamic moment (least squares), clamped to the hull;
- F_T: per propeller the thrust rotated by the mount's bending slopes
  (``paper``: x component scaled by cos eps_i, y dropped; ``full``: the
  rotation by [0, -dz/dx, dy/dx]), applied at the deformed mount r_i + d_i;
  Q_T = sum Phi_i^T F_i;
- plus the plant's injected generalised force ``P.fault.F cos(P.fault.w t)``, if any.
"""

from __future__ import annotations

import math

import numpy as np

PAPER, FULL = 0, 1


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors (np.cross is slow on single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _R_of_quat(qt: np.ndarray) -> np.ndarray:
    """R_BI of a unit quaternion [w, x, y, z] (body -> inertial)."""
    w, x, y, z = qt
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _quat_dot(qt: np.ndarray, om: np.ndarray) -> np.ndarray:
    """1/2 quat (x) [0, omega] (Hamilton product, body rates)."""
    w, x, y, z = qt
    Om = np.array([[-x, -y, -z], [w, -z, y], [z, w, -x], [-y, x, w]])
    return 0.5 * Om @ om


def _locate(ax: np.ndarray, val: float) -> tuple[int, float]:
    """Cell index and fraction of val on a sorted axis, clamped to the axis ends."""
    n = ax.size
    if val <= ax[0]:
        return 0, 0.0
    if val >= ax[-1]:
        return n - 2, 1.0
    i = int(np.searchsorted(ax, val)) - 1
    return i, (val - ax[i]) / (ax[i + 1] - ax[i])


def trilinear(Vax, Aax, Bax, table, V: float, alpha: float, beta: float) -> np.ndarray:
    """The six coefficients at (V, alpha, beta) by trilinear interpolation (clamped)."""
    i, fi = _locate(Vax, V)
    j, fj = _locate(Aax, alpha)
    k, fk = _locate(Bax, beta)
    cube = table[i:i + 2, j:j + 2, k:k + 2]  # (2, 2, 2, 6)
    c = cube[0] * (1 - fi) + cube[1] * fi
    c = c[0] * (1 - fj) + c[1] * fj
    return c[0] * (1 - fk) + c[1] * fk


def nq_of(P) -> int:
    return P.structure.K.shape[0]


def wind(P, t: float) -> np.ndarray:
    """Inertial wind (3,), m/s: linear between the samples, held outside them."""
    if P.wind.t.size == 0:
        return np.zeros(3)
    return np.array([np.interp(t, P.wind.t, P.wind.v[:, a]) for a in range(3)])


def aero(P, t: float, v: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Aerodynamic body wrench (6,) and generalised force Q_A (nq,)."""
    A = P.aero
    w = np.zeros(6)
    Q = np.zeros(nq_of(P))
    if not A.on:
        return w, Q
    vr = v - R.T @ wind(P, t) if P.wind.t.size else v
    u, vv, ww = float(vr[0]), float(vr[1]), float(vr[2])
    V = math.sqrt(u * u + vv * vv + ww * ww)
    if V < 1e-6:
        return w, Q
    alpha = math.atan2(ww, u)
    beta = math.asin(min(1.0, max(-1.0, vv / V)))
    c = trilinear(A.V, A.alpha, A.beta, A.table, V, alpha, beta)
    qS = 0.5 * A.rho * V * V * A.S
    w[:3] = qS * c[:3]
    w[3:] = qS * A.l * c[3:]
    # centre of pressure: x minimising |M - x e_x x F|, on the hull axis
    Fy, Fz = w[1], w[2]
    den = Fy * Fy + Fz * Fz
    xcp = (w[5] * Fy - w[4] * Fz) / den if den > 1e-12 else 0.0
    st = A.st_x
    xcp = min(st[-1], max(st[0], xcp))
    k = min(st.size - 2, max(0, int(np.searchsorted(st, xcp)) - 1))
    f = (xcp - st[k]) / (st[k + 1] - st[k])
    phi = A.phi_st[k] * (1 - f) + A.phi_st[k + 1] * f  # (3, nq)
    Q = w[:3] @ phi
    return w, Q


def _rotation(theta: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (Rodrigues)."""
    a = float(np.sqrt(theta @ theta))
    S = np.array([[0.0, -theta[2], theta[1]], [theta[2], 0.0, -theta[0]],
                  [-theta[1], theta[0], 0.0]])
    if a < 1e-12:
        return np.eye(3) + S
    S = S / a
    return np.eye(3) + np.sin(a) * S + (1 - np.cos(a)) * (S @ S)


def thrust(P, q: np.ndarray, Tv: np.ndarray, model: int) -> tuple[np.ndarray, np.ndarray]:
    """Thrust body wrench (6,) and generalised force Q_T (nq,)."""
    mt = P.mounts
    n_prop = mt.r.shape[0]
    d = mt.phi @ q      # (n_prop, 3) mount displacements
    s = mt.slope @ q    # (n_prop, 3) x-slopes of the displacement at the mounts
    tx, tz = Tv[:, 0], Tv[:, 1]
    if model == PAPER:
        F = np.stack([np.cos(s[:, 1]) * tx, np.zeros(n_prop), tz], axis=1)
    else:
        F = np.empty((n_prop, 3))
        for i in range(n_prop):
            Ri = _rotation(np.array([0.0, -s[i, 2], s[i, 1]]))
            F[i] = Ri[:, 0] * tx[i] + Ri[:, 2] * tz[i]
    r = mt.r + d
    w = np.empty(6)
    w[:3] = F.sum(axis=0)
    w[3] = (r[:, 1] * F[:, 2] - r[:, 2] * F[:, 1]).sum()  # sum of (r_i + d_i) x F_i
    w[4] = (r[:, 2] * F[:, 0] - r[:, 0] * F[:, 2]).sum()
    w[5] = (r[:, 0] * F[:, 1] - r[:, 1] * F[:, 0]).sum()
    Q = F.reshape(3 * n_prop) @ mt.phi.reshape(3 * n_prop, -1)
    return w, Q


def generalised_force(P, t: float, x: np.ndarray, Tv: np.ndarray) -> np.ndarray:
    """F_S + F_I + F_G + F_B + F_A + F_T (+ F_fault) (6 + nq,) at the state x."""
    nq = nq_of(P)
    v, om = x[7:10], x[10:13]
    q, qd = x[13:13 + nq], x[13 + nq:13 + 2 * nq]
    R = _R_of_quat(x[3:7])
    eb = R[2]  # R^T e_z: the inertial down direction in body axes
    In, G, S = P.inertia, P.gravity, P.structure
    m, rG = In.m, In.rG
    F = np.zeros(6 + nq)
    # F_I: Kirchhoff's equations with the momenta of M_RB, M_re (and M_A,cor)
    Plin = m * (v + _cross(om, rG)) + In.Mre[:3] @ qd + In.Ma_cor[:3] @ x[7:13]
    H = m * _cross(rG, v) + In.I0 @ om + In.Mre[3:] @ qd + In.Ma_cor[3:] @ x[7:13]
    F[:3] -= _cross(om, Plin)
    F[3:6] -= _cross(om, H) + _cross(v, Plin)
    # F_G + F_B on the deformed distributions
    F[:3] += (G.W - G.B) * eb
    F[3:6] += _cross(m * rG + G.grav_f @ q, G.g * eb) - _cross(G.buoy_f @ q, G.B * eb)
    F[6:] += G.g * (eb @ G.grav_f) - G.B * (eb @ G.buoy_f)
    # F_S
    F[6:] -= S.K @ q + S.C @ qd
    # F_A and F_T
    wa, Qa = aero(P, t, v, R)
    wt, Qt = thrust(P, q, Tv, int(P.mounts.model))
    F[:6] += wa + wt
    F[6:] += Qa + Qt
    # an injected generalised force F cos(w t) (actuator-fault studies; zero by default,
    # constant when w = 0)
    w = float(P.fault.w)
    F += P.fault.F if w == 0.0 else P.fault.F * math.cos(w * t)
    return F


def rhs_python(P, t: float, x: np.ndarray, Tv: np.ndarray) -> np.ndarray:
    """dx/dt of the plant under the held thrust Tv (n_prop, 2); plain NumPy."""
    nq = nq_of(P)
    R = _R_of_quat(x[3:7])
    acc = P.inertia.Minv @ generalised_force(P, t, x, Tv)
    return np.concatenate([R @ x[7:10], _quat_dot(x[3:7], x[10:13]), acc[:6],
                           x[13 + nq:13 + 2 * nq], acc[6:]])
