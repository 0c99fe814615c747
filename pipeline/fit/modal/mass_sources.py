"""The mass models of the plant side by side (MODEL.md §3, §8; issue 17 §1).

Two sources of M_RB, M_re and M_ee (``pipeline.options.MassSource``):

- ``table1``: the manifest's mass, CG and inertia (the paper's Table 1 on the reference
  dataset), M_re from the participation factors, M_ee the generalised mass the basis
  uses (identity for full shapes, the kept component's nodal mass for the paper's
  split);
- ``fe``: all three from one mass distribution, the nodal model of
  ``structure.mass_model`` on the mesh (envelope, gas, internal structure, concentrated
  masses): M_RB = R^T M R, M_re = R^T M Phi, M_ee = Phi^T M Phi with R the rigid fields
  about the body origin and Phi the coordinates' nodal fields. M_sys is then a Gram
  matrix of linearly independent fields, positive definite with or without added mass.

and three of the added mass M_A (``AddedMassSource``): ``manifest``, ``lamb``
(:mod:`.added_mass`), ``none``. :func:`comparison` tabulates every entry of each
source; :func:`system_eigenvalues` the eigenvalues of
M_sys = [[M_RB + M_A, M_re], [M_re^T, M_ee]] for every pair, as the plant would build it
(``pipeline.sim.build.mass_matrices``); :func:`coupled_modes` the free-free frequencies
of the reduced vehicle in vacuo (issue 17 §8). See ``docs/modal_basis.md`` §4b-§4c.
"""

from __future__ import annotations

import numpy as np

from ...core.codes import N_RIGID
from ...vehicle import Vehicle
from .consistency import rigid_parts

MASS_SOURCES = ("table1", "fe")
ADDED_MASS_SOURCES = ("none", "manifest", "lamb")
CASES = tuple(f"{m}+{a}" for m in MASS_SOURCES for a in ADDED_MASS_SOURCES)
"""The (mass source, added-mass source) pairs of ``M_sys_eigenvalues``."""

ENTRIES = (
    ("mass", "kg"), ("x_G", "m"), ("y_G", "m"), ("z_G", "m"), ("Ixx", "kg m2"),
    ("Iyy", "kg m2"), ("Izz", "kg m2"), ("Ixy", "kg m2"), ("Ixz", "kg m2"), ("Iyz", "kg m2"),
    ("m11", "kg"), ("m22", "kg"), ("m33", "kg"), ("m44", "kg m2"), ("m55", "kg m2"),
    ("m66", "kg m2"), ("m26", "kg m"), ("m35", "kg m"),
)
"""The rows of ``mass_comparison``: rigid-body properties about the body origin (products
of inertia as the manifest writes them, Ixz = -I_0[0, 2]), then the added-mass entries."""
COLUMNS = ("manifest", "fe", "lamb")
ADDED = {"m11": (0, 0), "m22": (1, 1), "m33": (2, 2), "m44": (3, 3), "m55": (4, 4),
         "m66": (5, 5), "m26": (1, 5), "m35": (2, 4)}


def _rigid_column(M: np.ndarray) -> list[float]:
    m, r, i0 = rigid_parts(M)
    return [m, *r, i0[0, 0], i0[1, 1], i0[2, 2], -i0[0, 1], -i0[0, 2], -i0[1, 2]]


def comparison(vehicle: Vehicle, rigid_fe: np.ndarray, added_lamb: np.ndarray) -> np.ndarray:
    """(len(ENTRIES), 3) table: the manifest (Table 1), the FE nodal model, Lamb; NaN where
    a source has no such entry (the FE model has no added mass, Lamb no rigid mass)."""
    out = np.full((len(ENTRIES), len(COLUMNS)), np.nan)
    n_rigid = 10
    out[:n_rigid, 0] = _rigid_column(vehicle.rigid_mass_matrix())
    out[:n_rigid, 1] = _rigid_column(rigid_fe)
    ma = vehicle.added_mass_matrix()
    for k, (name, _) in enumerate(ENTRIES[n_rigid:], start=n_rigid):
        i, j = ADDED[name]
        out[k, 0] = ma[i, j]
        out[k, 2] = added_lamb[i, j]
    return out


def system_matrix(rigid: np.ndarray, added: np.ndarray, mre: np.ndarray,
                  mee: np.ndarray) -> np.ndarray:
    """M_sys = [[M_RB + M_A, M_re], [M_re^T, M_ee]] (MODEL.md §3)."""
    nq = mee.shape[0]
    M = np.zeros((N_RIGID + nq, N_RIGID + nq))
    M[:N_RIGID, :N_RIGID] = rigid + added
    M[:N_RIGID, N_RIGID:] = mre
    M[N_RIGID:, :N_RIGID] = mre.T
    M[N_RIGID:, N_RIGID:] = mee
    return M


def system_eigenvalues(vehicle: Vehicle, fe: tuple[np.ndarray, np.ndarray, np.ndarray],
                       table1: tuple[np.ndarray, np.ndarray, np.ndarray],
                       added_lamb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues of M_sys for every pair of ``CASES``.

    Parameters
    ----------
    fe, table1 : (M_RB, M_re, M_ee)
        The two mass sources (module docstring).
    added_lamb : (6, 6)

    Returns
    -------
    eig : (len(CASES), 6 + q) float
        Ascending, in the matrix's mixed units (kg, kg m, kg m^2, kg^1/2 m, 1): only the
        sign of the smallest is unit-free.
    scaled_min : (len(CASES),) float
        Smallest eigenvalue of D^-1/2 M_sys D^-1/2, D = diag(M_sys): dimensionless, 0 for
        a singular and 1 for a diagonal matrix.
    """
    added = {"none": np.zeros((N_RIGID, N_RIGID)), "manifest": vehicle.added_mass_matrix(),
             "lamb": added_lamb}
    src = {"table1": table1, "fe": fe}
    eig, scaled = [], []
    for case in CASES:
        m, a = case.split("+")
        rb, mre, mee = src[m]
        M = system_matrix(rb, added[a], mre, mee)
        M = 0.5 * (M + M.T)
        eig.append(np.linalg.eigvalsh(M))
        d = 1.0 / np.sqrt(np.maximum(np.diag(M), 1e-300))
        scaled.append(float(np.linalg.eigvalsh(M * np.outer(d, d)).min()))
    return np.array(eig), np.array(scaled)


RIGID_FAMILY = (("axial", "x"), ("bending", "y"), ("bending", "z"), ("torsion", "x"),
                ("bending", "z"), ("bending", "y"))
"""The family each rigid-body direction (x, y, z, rx, ry, rz) belongs to: sway and yaw to
lateral bending, heave and pitch to vertical bending, surge to axial, roll to torsion."""


def coupled_modes(rigid: np.ndarray, mre: np.ndarray, mee: np.ndarray, K: np.ndarray,
                  families: list[tuple[str, str]]) -> tuple[np.ndarray, list[tuple[str, str]]]:
    """Free-free modes of the reduced vehicle in vacuo: K_sys x = w^2 M_sys x with
    M_sys = [[M_RB, M_re], [M_re^T, M_ee]], K_sys = diag(0, K) (MODEL.md §3 linearised
    about rest, no aerodynamics, gravity or added mass).

    The coordinates are modes clamped at the supports; the rigid-elastic coupling frees
    them, raising their frequencies towards the free-free ones of the structure (exactly
    to them, for a rigid support span, with every clamped mode: a Craig-Bampton reduction
    with a rigid interface). ``families``: each coordinate's (kind, direction).

    Returns
    -------
    freqs_hz : (q,) float
        The flexible frequencies, increasing (the six rigid-body modes removed).
    families : list of (kind, direction)
        Each mode's family, from its kinetic energy (rigid directions: RIGID_FAMILY).
    """
    import scipy.linalg as sla

    M = system_matrix(rigid, np.zeros((N_RIGID, N_RIGID)), mre, mee)
    Ks = np.zeros_like(M)
    nq = mee.shape[0]
    Ks[N_RIGID:, N_RIGID:] = K
    w2, vec = sla.eigh(0.5 * (Ks + Ks.T), 0.5 * (M + M.T))
    w2, vec = w2[N_RIGID:], vec[:, N_RIGID:]
    e = vec * (M @ vec)
    fam = list(RIGID_FAMILY) + list(families)
    keys = sorted(set(fam))
    share = np.array([[e[[i for i, f in enumerate(fam) if f == k], j].sum() for k in keys]
                      for j in range(nq)])
    return (np.sqrt(np.maximum(w2, 0.0)) / (2.0 * np.pi),
            [keys[int(i)] for i in share.argmax(axis=1)])
