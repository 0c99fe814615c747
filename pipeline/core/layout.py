"""The layout of the plant state x, named once (MODEL.md §2).

x = [p (3, inertial, m), quaternion [w x y z] (4, body to inertial), v (3, body, m/s),
omega (3, body, rad/s), q (nq, modal coordinates, m kg^1/2), q_dot (nq)]. The generalised
velocity is nu = [v, omega, q_dot] (6 + nq). Thrust is a vector T_xz (2 n_prop): the
n_prop x components, then the n_prop z components (MODEL.md §4), or per propeller
[T_x, T_z] rows (n_prop, 2).
"""

from __future__ import annotations

POS, QUAT, VEL, RATE, MODES = 0, 3, 7, 10, 13
"""Offsets into the plant state x."""
N_KINEMATIC = 13
"""Entries of x before the modal coordinates: p (3), quaternion (4), v (3), omega (3)."""


def n_state(nq: int) -> int:
    """Length of the plant state x with ``nq`` modal coordinates: 13 + 2 nq."""
    return N_KINEMATIC + 2 * nq


def mode_rates(nq: int) -> int:
    """Offset of q_dot in x with ``nq`` modal coordinates."""
    return MODES + nq
