"""The allocation matrix and what it can reach (MODEL.md §4).

P (6 x 2p) maps the thrust components T_xz = [T1x..Tpx, T1z..Tpz] of the p
propellers to the body wrench [Fx, Fy, Fz, L, M, N]; the modal rows are the
generalised forces of T_xz (Q_T of MODEL.md §3); B0 = [P; modal rows] is the
undeformed allocation matrix of the paper's Eq. 16a, built by the simulation's own
function (:func:`allocation_matrix_of`; P is checked against explicit cross products,
:func:`wrench_matrix_cross`). Its rows mix units, and with the paper's basis rank(B0) = 6
although 7 rows are non-zero, so :func:`allocation_rank` reports the singular
values, the numerical rank (also of the row-scaled matrix), the rows that are
identically zero (channels without control authority, which the pipeline
detects rather than assumes) and an orthonormal basis of the unreachable
directions (:func:`left_null_space`). See ``docs/modal_basis.md`` §6.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.codes import N_RIGID

WRENCH = ("Fx", "Fy", "Fz", "L", "M", "N")


def allocation_matrix_of(positions: np.ndarray, phi_mounts: np.ndarray) -> np.ndarray:
    """B0 (6 + q, 2p) = [P; modal rows] of T_xz at the mounts ``positions`` (p, 3, m, body
    frame) with the mount shapes ``phi_mounts`` (p, 3, q, kg^-1/2): built by the one
    function the simulation builds B with (pipeline.core.geometry.allocation_matrix),
    undeformed. P: Fx = [1..1 | 0], Fy = 0, Fz = [0 | 1..1], L = [0 | y_i],
    M = [z_i | -x_i], N = [-y_i | 0] (MODEL.md §4); the modal rows are the generalised
    forces Q_j = sum_i phi_j(mount_i) . [T_ix, 0, T_iz]."""
    from ...core.geometry import allocation_matrix
    from ...core.parts import Mounts

    r = np.ascontiguousarray(positions, dtype=float).reshape(-1, 3)
    phi = np.ascontiguousarray(phi_mounts, dtype=float).reshape(len(r), 3, -1)
    mounts = Mounts(r=r, phi=phi, slope=np.zeros_like(phi), model=0)
    return allocation_matrix(mounts, np.zeros(phi.shape[2]), 0)


def wrench_matrix_cross(positions: np.ndarray) -> np.ndarray:
    """P by explicit cross products, column by column (the check of B0's first rows)."""
    r = np.asarray(positions, dtype=float)
    n = len(r)
    P = np.zeros((N_RIGID, 2 * n))
    for i in range(n):
        for col, t in ((i, np.array([1.0, 0.0, 0.0])), (n + i, np.array([0.0, 0.0, 1.0]))):
            P[:3, col] = t
            P[3:, col] = np.cross(r[i], t)
    return P


def left_null_space(B: np.ndarray, zero_rows: np.ndarray, rank: int) -> np.ndarray:
    """Orthonormal basis of the directions no column combination of B reaches.

    Readable form: first the unit vectors of the zero rows, then the left null
    space of the remaining rows (from their SVD), padded with zeros.

    Parameters
    ----------
    B : (r, c) float
    zero_rows : (r,) bool
        Rows treated as identically zero.
    rank : int
        Numerical rank of B.

    Returns
    -------
    (r, r - rank) float
    """
    r = B.shape[0]
    cols = [np.eye(r)[:, i] for i in np.flatnonzero(zero_rows)]
    keep = np.flatnonzero(~zero_rows)
    rest = r - rank - len(cols)
    if rest > 0 and keep.size:
        U, _, _ = np.linalg.svd(B[keep], full_matrices=True)
        for k in range(keep.size - rest, keep.size):
            v = np.zeros(r)
            v[keep] = U[:, k]
            cols.append(v)
    out = np.column_stack(cols) if cols else np.zeros((r, 0))
    return out[:, : max(r - rank, 0)]


@dataclass(frozen=True)
class AllocationRank:
    """B0 and its rank analysis.

    Attributes
    ----------
    P : (6, 2p) float
        Body wrench of T_xz (the first six rows of B0).
    P_check : float
        Largest |P - P by cross products| (:func:`wrench_matrix_cross`).
    B0 : (6 + q, 2p) float
        [P; modal rows].
    rows : tuple of str
        Row names: the wrench, then the coordinates.
    singular_values : (min(6 + q, 2p),) float
    rank : int
        Singular values above ``rank_rtol`` times the largest.
    rank_row_scaled : int
        The same for B0 with each row divided by its scale.
    row_norm, row_scale : (6 + q,) float
        Norm of each row and the scale it is compared with.
    uncontrollable : (6 + q,) bool
        Rows identically zero: norm <= ``zero_row_rtol`` times the scale.
    left_null : (6 + q, 6 + q - rank) float
        Orthonormal basis of the directions no T_xz reaches.
    """

    P: np.ndarray
    P_check: float
    B0: np.ndarray
    rows: tuple[str, ...]
    singular_values: np.ndarray
    rank: int
    rank_row_scaled: int
    row_norm: np.ndarray
    row_scale: np.ndarray
    uncontrollable: np.ndarray
    left_null: np.ndarray

    @property
    def uncontrollable_rows(self) -> list[str]:
        """Names of the uncontrollable rows."""
        return [r for r, u_ in zip(self.rows, self.uncontrollable) if u_]


def allocation_rank(mounts: np.ndarray, phi_mounts: np.ndarray, u_max: np.ndarray,
                    coordinates: list[str], rank_rtol: float, zero_row_rtol: float
                    ) -> AllocationRank:
    """B0 = [P; modal rows] of the mounts and its rank, zero rows and unreachable directions.

    Parameters
    ----------
    mounts : (p, 3) float
        Propeller mount positions, body frame, m.
    phi_mounts : (p, 3, q) float
        Shapes at the mounts used for the modal rows, kg^-1/2.
    u_max : (q,) float
        Each coordinate's largest nodal displacement, kg^-1/2 (a modal row's scale is
        sqrt(p) times it; a wrench row's the largest P row norm).
    coordinates : list of str
        Coordinate names (the modal rows).
    rank_rtol, zero_row_rtol : float
        ``ModalBasisOptions.rank_rtol`` and ``zero_row_rtol``.

    Raises
    ------
    RuntimeError
        P disagrees with the explicit cross products (a programming error).
    """
    B0 = allocation_matrix_of(mounts, phi_mounts)
    P = B0[:N_RIGID]
    P_check = float(np.max(np.abs(P - wrench_matrix_cross(mounts))))
    if P_check > 1e-12 * max(1.0, float(np.abs(P).max())):
        raise RuntimeError(f"the allocation matrix disagrees with the cross product by "
                           f"{P_check}")
    s = np.linalg.svd(B0, compute_uv=False)
    rank = int(np.sum(s > rank_rtol * s[0])) if s.size and s[0] > 0 else 0
    row_norm = np.linalg.norm(B0, axis=1)
    scale = np.concatenate([np.full(N_RIGID, np.linalg.norm(P, axis=1).max()),
                            np.sqrt(len(mounts)) * u_max])
    unc = row_norm <= zero_row_rtol * np.maximum(scale, 1e-300)
    null = left_null_space(B0, unc, rank)
    scaled = B0 / np.where(scale > 0, scale, 1.0)[:, None]
    s_scaled = np.linalg.svd(scaled, compute_uv=False)
    rank_scaled = int(np.sum(s_scaled > rank_rtol * s_scaled[0]))
    return AllocationRank(P=P, P_check=P_check, B0=B0, rows=(*WRENCH, *coordinates),
                          singular_values=s, rank=rank, rank_row_scaled=rank_scaled,
                          row_norm=row_norm, row_scale=scale, uncontrollable=unc,
                          left_null=null)
