"""Rigid-body kinematics helpers (numba): rotations, Euler angles, quaternions.

Body frame x forward, y starboard, z down; inertial x north, y east, z down.
Euler angles Z-Y-X (psi, theta, phi); R_BI rotates body vectors into the
inertial frame. Quaternions are [w, x, y, z], unit, R_BI(q).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .jit import JIT, kernel


@kernel
def quat_to_R_into(a, o, R):
    """R_BI (3, 3), into R, of the unit quaternion a[o:o + 4] = [w, x, y, z]."""
    w, x, y, z = a[o], a[o + 1], a[o + 2], a[o + 3]
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - w * z)
    R[0, 2] = 2 * (x * z + w * y)
    R[1, 0] = 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)


@numba.njit(**JIT)
def quat_to_R(q):
    """R_BI (3, 3) of a unit quaternion [w, x, y, z]."""
    R = np.empty((3, 3))
    quat_to_R_into(q, 0, R)
    return R


@numba.njit(**JIT)
def euler_to_quat(phi, theta, psi):
    """Unit quaternion of Z-Y-X Euler angles (rad)."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


@kernel
def quat_to_euler3(a, o):
    """Z-Y-X Euler angles (phi, theta, psi), rad, of the unit quaternion a[o:o + 4]."""
    w, x, y, z = a[o], a[o + 1], a[o + 2], a[o + 3]
    phi = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    s = 2 * (w * y - z * x)
    s = min(1.0, max(-1.0, s))
    theta = math.asin(s)
    psi = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return phi, theta, psi


@numba.njit(**JIT)
def quat_to_euler(q):
    """Z-Y-X Euler angles (phi, theta, psi), rad, of a unit quaternion."""
    phi, theta, psi = quat_to_euler3(q, 0)
    return np.array([phi, theta, psi])




@kernel
def euler_rate_matrix_into(phi, theta, T):
    """T(Theta) into T (3, 3): Euler-angle rates = T omega (singular at theta = +-90 deg)."""
    sp, cp = math.sin(phi), math.cos(phi)
    ct, tt = math.cos(theta), math.tan(theta)
    T[0, 0], T[0, 1], T[0, 2] = 1.0, sp * tt, cp * tt
    T[1, 0], T[1, 1], T[1, 2] = 0.0, cp, -sp
    T[2, 0], T[2, 1], T[2, 2] = 0.0, sp / ct, cp / ct


@numba.njit(**JIT)
def euler_rate_matrix(phi, theta):
    """T(Theta): Euler-angle rates = T omega (singular at theta = +-90 deg)."""
    T = np.empty((3, 3))
    euler_rate_matrix_into(phi, theta, T)
    return T


@kernel
def euler_rate_matrix_dot_into(phi, theta, dphi, dtheta, D):
    """dT/dt into D (3, 3) for Euler-angle rates (dphi, dtheta), rad/s."""
    sp, cp = math.sin(phi), math.cos(phi)
    ct, st, tt = math.cos(theta), math.sin(theta), math.tan(theta)
    sec2 = 1.0 / (ct * ct)
    for r in range(3):
        for c in range(3):
            D[r, c] = 0.0
    D[0, 1] = cp * tt * dphi + sp * sec2 * dtheta
    D[0, 2] = -sp * tt * dphi + cp * sec2 * dtheta
    D[1, 1] = -sp * dphi
    D[1, 2] = -cp * dphi
    D[2, 1] = cp / ct * dphi + sp * st / (ct * ct) * dtheta
    D[2, 2] = -sp / ct * dphi + cp * st / (ct * ct) * dtheta



