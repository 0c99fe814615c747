"""The trim: the state and thrust of steady, level flight (an equilibrium of the plant).

At airspeed V along the heading psi, at the pitch attitude theta (default 0, level),
with no rotation: the flight path is level, so the body velocity is V (cos theta, 0,
sin theta) (the angle of attack is theta). The thrust T (n_prop, 2) and the static
deflection q solve

    F_r(x(q)) + B_r(q) T = 0        the six rigid-body rows: no acceleration
    F_q(x(q)) + B_q(q) T = 0        the modal rows: the static deflection (F_q holds -K q)

where F is every modelled force but the thrust (aerodynamics, weight and buoyancy with
the vehicle's heaviness, their loads on the deformed body, the structure) and B(q) the
plant's thrust map at the deflection q (linear in T for either thrust model, so its
columns are the wrenches of unit thrusts). T is the least-norm thrust of the rigid rows
(the moment rows over the vehicle's length, directions the thrust reaches with less than
RCOND of its best authority left out). The reached directions are those of the
undeformed map: a deflection tilts the mounts by a slope of 1e-3 and so gives the
thrust a sliver of authority in a direction it does not reach (a side force), which
a least-norm solve would buy with 1e5 N of opposed thrusts; the deformed map is
therefore solved in the undeformed map's reached directions. The deflection follows
from the modal rows, a Newton step with K as the Jacobian, iterated until neither
moves. What the thrust cannot balance (a row it does not reach, such as the side force
on a vehicle whose thrust has no y component) is left in :attr:`Trim.residual`, which
the callers report.

The thrust limits are not imposed here: :attr:`Trim.f_max_N` says whether the trim
needs more than a propeller gives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.codes import MODELLED, N_RIGID
from ..core.layout import MODES, QUAT, VEL, n_state
from ..core.parts import sizes
from ..core.rigid import euler_to_quat
from ..errors import NumericalError
from .forces import generalized_forces, thrust_wrench


@dataclass(frozen=True)
class Trim:
    """The trim of level flight: the state, the thrust and what is left unbalanced."""

    x: np.ndarray
    """the trimmed state (plant layout): attitude (0, theta, psi), body velocity, q"""
    Tv: np.ndarray
    """the trim thrust (n_prop, 2): [T_x, T_z] per propeller (N)"""
    residual: np.ndarray
    """the generalised force left at the trim (6 + nq): zero where the thrust reaches"""
    iterations: int
    converged: bool

    @property
    def f_max_N(self) -> float:
        """The largest propeller thrust the trim needs (N)."""
        return float(np.hypot(self.Tv[:, 0], self.Tv[:, 1]).max()) if self.Tv.size else 0.0

    def relative_residual(self) -> float:
        """|residual| of the rigid rows against the largest force the trim balances
        (forces in N, moments over the vehicle's 1 m; 0: an exact equilibrium)."""
        return float(np.abs(self.residual[:N_RIGID]).max() / max(self._scale, 1e-300))

    _scale: float = 1.0


def thrust_map(plant, q: np.ndarray) -> np.ndarray:
    """B(q) (6 + nq, 2 n_prop): the generalised force of the plant's thrust model per unit
    T_x (first n_prop columns) and T_z (last n_prop) at the deflection q."""
    nq, n_prop = sizes(plant)
    B = np.zeros((N_RIGID + nq, 2 * n_prop))
    for j in range(2 * n_prop):
        Tv = np.zeros((n_prop, 2))
        Tv[j % n_prop, j // n_prop] = 1.0
        w, Q, _ = thrust_wrench(plant, q, Tv)
        B[:N_RIGID, j] = w
        B[N_RIGID:, j] = Q
    return B


RCOND = 1e-8
"""Directions of the rigid wrench the thrust reaches with less than this fraction of its
best authority count as unreached (a side force through a slope of 1e-12 rad is not a
way to trim)."""


def _weights(length: float) -> np.ndarray:
    """Row weights of the rigid wrench: the moment rows over the vehicle's length, so that
    forces and moments weigh alike."""
    return np.array([1.0, 1.0, 1.0, 1.0 / length, 1.0 / length, 1.0 / length])


def reached_directions(Br0: np.ndarray, length: float) -> np.ndarray:
    """Orthonormal basis (6, r) of the weighted rigid wrenches the undeformed thrust map
    reaches with at least RCOND of its best authority."""
    U, s, _ = np.linalg.svd(_weights(length)[:, None] * Br0, full_matrices=False)
    r = int(np.sum(s > RCOND * s[0])) if s.size and s[0] > 0 else 0
    return U[:, :r]


def _least_norm(Br: np.ndarray, f: np.ndarray, length: float,
                reached: np.ndarray) -> np.ndarray:
    """The least-norm T with Br T = f in the directions ``reached`` (6, r; least squares
    in them), the rows weighted (:func:`_weights`)."""
    w = _weights(length)
    return np.linalg.lstsq(reached.T @ (w[:, None] * Br), reached.T @ (w * f),
                           rcond=RCOND)[0]


def level_state(plant, speed: float, psi: float, theta: float = 0.0) -> np.ndarray:
    """The state of level flight at ``speed`` on the heading psi, pitch theta, undeformed."""
    nq, _ = sizes(plant)
    x = np.zeros(n_state(nq))
    x[QUAT:QUAT + 4] = euler_to_quat(0.0, theta, psi)
    x[VEL] = speed * math.cos(theta)
    x[VEL + 2] = speed * math.sin(theta)
    return x


def trim(plant, speed: float, psi: float, theta: float = 0.0, max_iter: int = 50,
         tol: float = 1e-12) -> Trim:
    """The trim of level flight (module docstring)."""
    nq, n_prop = sizes(plant)
    x = level_state(plant, speed, psi, theta)
    zero = np.zeros((n_prop, 2))
    K = plant.structure.K
    q = np.zeros(nq)
    T = np.zeros(2 * n_prop)
    length = float(np.ptp(plant.aero.st_x)) if plant.aero.st_x.size else 1.0
    converged = False
    iterations = 0
    reached = reached_directions(thrust_map(plant, q)[:N_RIGID], length)
    for _ in range(max_iter):
        iterations += 1
        x[MODES:MODES + nq] = q
        F = generalized_forces(plant, 0.0, x, zero, MODELLED)
        B = thrust_map(plant, q)
        if not (np.isfinite(F).all() and np.isfinite(B).all()):
            raise NumericalError(
                f"the trim at {speed:g} m/s meets non-finite "
                f"{'forces' if not np.isfinite(F).all() else 'thrust directions'} at "
                f"iteration {iterations} (the aerodynamic table or the mode shapes hold NaN "
                "or infinities there)")
        try:
            T_new = _least_norm(B[:N_RIGID], -F[:N_RIGID], length, reached)
            dq = np.linalg.solve(K, F[N_RIGID:] + B[N_RIGID:] @ T_new) if nq else np.zeros(0)
        except np.linalg.LinAlgError as exc:
            raise NumericalError(f"the trim at {speed:g} m/s: {exc} (a singular modal "
                                 "stiffness or a thrust map without rank)") from None
        moved = max(np.abs(T_new - T).max(initial=0.0) / max(np.abs(T_new).max(initial=0.0), 1.0),
                    np.abs(dq).max(initial=0.0) / max(np.abs(q).max(initial=0.0), 1e-6))
        T, q = T_new, q + dq
        if moved < tol:
            converged = True
            break
    x[MODES:MODES + nq] = q
    Tv = np.column_stack([T[:n_prop], T[n_prop:]])
    F = generalized_forces(plant, 0.0, x, zero, MODELLED)  # every modelled force but thrust
    BT = thrust_map(plant, q) @ T
    scale = max(np.abs(F[:N_RIGID]).max(), np.abs(BT[:N_RIGID]).max(), 1.0)
    return Trim(x=x, Tv=Tv, residual=F + BT, iterations=iterations, converged=converged,
                _scale=scale)
