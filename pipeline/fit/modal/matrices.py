"""Generalised matrices of the basis, gravity and buoyancy factors, trim (MODEL.md §3, §8).

For the selected coordinates: the generalised mass M_ee (identity for
mass-normalised full shapes; the nodal diagonal for the paper's split, whose
coordinates keep one component and so less than unit mass), K = omega^2 M_ee and
C = 2 zeta omega M_ee (:func:`modal_matrices`); the rigid-elastic coupling M_re
from the participation factors (q_jy couples through Y and ROTZ, q_jz through Z
and ROTY), with the nodal recomputation from the mass model beside it as a
check (MODEL.md §8: one mass model); and the generalised gravity and buoyancy
factors, Q_G following the mass and Q_B the displaced volume along the hull,
with the steady elastic offset of a trimmed level vehicle they imply
(:func:`gravity_buoyancy`, the paper's §4.1 offset). See ``docs/modal_basis.md``
§3-§5.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ...core.codes import N_RIGID
from ...vehicle import Vehicle
from .axis_fit import AxisFit
from .mass import MassModel, mass_carriers, nodal_gram, rigid_fields
from .selection import GAMMA_COLUMNS
from .shapes import Coordinate, NodalShapes
from .warning import ModalBasisWarning

DOFS = ("x", "y", "z", "rx", "ry", "rz")
#: participation rows a split coordinate couples through (MODEL.md §3)
SPLIT_DOFS = {"y": (1, 5), "z": (2, 4), "x": (0,)}


@dataclass(frozen=True)
class ModalMatrices:
    """Generalised matrices of the q coordinates.

    Attributes
    ----------
    omega : (q,) float
        Natural circular frequencies, rad/s.
    m_ee : (q, q) float
        Generalised mass used by the model; ``m_used`` says which.
    m_used : str
    m_nodal : (q, q) float
        Phi^T M Phi from the nodal shapes and the mass model.
    K, C : (q, q) float
        omega^2 M_ee (s^-2), 2 zeta omega M_ee (s^-1).
    mre : (6, q) float
        Rigid-elastic coupling about the body origin (kg^1/2, kg^1/2 m); ``mre_src``
        says where it came from.
    mre_src : str
    mre_nodal : (6, q) float
        Its nodal recomputation.
    rigid_nodal : (6, 6) float
        Rigid-body mass matrix of the nodal mass model about the body origin (M_RB of
        the ``fe`` mass source: mass, CG and inertia of the envelope, gas, internal
        structure and concentrated masses).
    K_fe, C_fe : (q, q) float
        omega^2 diag(M_ee,fe), 2 zeta omega diag(M_ee,fe) with M_ee,fe = ``m_nodal``:
        the stiffness and damping that keep each coordinate's frequency and damping
        ratio with the ``fe`` mass source.
    gamma_nodal : (m, 6) float
        phi_j^T M_nodal r_k of the full shape of every exported mode (the nodal
        recomputation of the participation factors).
    mass_exported : (m,) float
        phi_j^T M_nodal phi_j of every exported mode (1 for a mass-normalised shape the
        nodal model reproduces exactly).
    """

    omega: np.ndarray
    m_ee: np.ndarray
    m_used: str
    m_nodal: np.ndarray
    K: np.ndarray
    C: np.ndarray
    mre: np.ndarray
    mre_src: str
    mre_nodal: np.ndarray
    rigid_nodal: np.ndarray
    K_fe: np.ndarray
    C_fe: np.ndarray
    gamma_nodal: np.ndarray
    mass_exported: np.ndarray


def modal_matrices(fit: AxisFit, mm: MassModel, ns: NodalShapes, fields: np.ndarray,
                   coords: list[Coordinate], t: pd.DataFrame, zeta: float) -> ModalMatrices:
    """M_ee, K, C and M_re of the coordinates, with their nodal recomputations.

    Parameters
    ----------
    fit, mm, ns
        The axis fit, the mass model on the mesh, the nodal shapes.
    fields : (q, n, 3) float
        Nodal fields of the coordinates.
    coords : list of Coordinate
    t : DataFrame
        The modes table (omega_rad_s, gamma_*), in the order of ``ns.modes``.
    zeta : float
        Structural damping ratio.

    Warns
    -----
    ModalBasisWarning
        Participation factors missing: M_re uses the nodal recomputation.
    """
    nq = len(coords)
    comp = [c.component for c in coords]
    rig = rigid_fields(ns.xyz)
    ne = ns.u.shape[0]
    gram = nodal_gram(fit, mm, np.concatenate([fields, ns.u, rig]))
    r0 = nq + ne
    m_nodal = gram[:nq, :nq]
    mre_nodal = gram[r0:, :nq]
    rigid_nodal = gram[r0:, r0:]
    gamma_nodal = gram[nq:r0, r0:]
    mass_exported = np.diag(gram[nq:r0, nq:r0]).copy()
    split = all(c != "xyz" for c in comp)
    omega = t["omega_rad_s"].to_numpy(float)[[c.index for c in coords]]
    if split:
        m_ee = np.diag(np.diag(m_nodal))
        m_used = "nodal diagonal (split coordinates keep one component: mass < 1)"
    else:
        m_ee = np.eye(nq)
        m_used = "identity (mass-normalised shapes); nodal recomputation in generalized_mass_nodal"
        if any(c != "xyz" for c in comp):  # mixed (not produced by the selections)
            m_ee = np.diag([1.0 if c == "xyz" else m_nodal[j, j] for j, c in enumerate(comp)])
    K = np.diag(omega**2 * np.diag(m_ee))
    C = np.diag(2.0 * zeta * omega * np.diag(m_ee))
    K_fe = np.diag(omega**2 * np.diag(m_nodal))
    C_fe = np.diag(2.0 * zeta * omega * np.diag(m_nodal))
    gam = t[list(GAMMA_COLUMNS)].to_numpy(float)
    mre = np.zeros((N_RIGID, nq))
    mre_src = "participation factors (modes table)"
    for j, c in enumerate(coords):
        g = gam[c.index]
        rows_ = range(N_RIGID) if c.component == "xyz" else SPLIT_DOFS[c.component]
        for r_ in rows_:
            mre[r_, j] = g[r_]
    if not np.isfinite(mre).all():
        warnings.warn("participation factors are missing (no participation file): M_re and "
                      "gravity_factor use the nodal recomputation", ModalBasisWarning,
                      stacklevel=3)
        bad = ~np.isfinite(mre)
        mre[bad] = mre_nodal[bad]
        mre_src = "nodal recomputation (participation factors missing)"
    return ModalMatrices(omega=omega, m_ee=m_ee, m_used=m_used, m_nodal=m_nodal, K=K, C=C,
                         mre=mre, mre_src=mre_src, mre_nodal=mre_nodal,
                         rigid_nodal=rigid_nodal, K_fe=K_fe, C_fe=C_fe,
                         gamma_nodal=gamma_nodal, mass_exported=mass_exported)


@dataclass(frozen=True)
class GravityBuoyancy:
    """Generalised gravity and buoyancy factors and the trim offset.

    Attributes
    ----------
    gravity_factor : (3, q) float
        Mass-weighted shape sum (kg^1/2): Q_G = g_body . gravity_factor.
    buoyancy_factor : (3, q) float
        Volume-weighted mean axis shape (1/Vol) int A phi_axis dx (kg^-1/2):
        Q_B = -B e_body . buoyancy_factor.
    q_trim : (q,) float
        Steady elastic offset of a trimmed level vehicle (B = m g), kg^1/2 m.
    volume : float
        Hull volume of the mesh, m^3.
    """

    gravity_factor: np.ndarray
    buoyancy_factor: np.ndarray
    q_trim: np.ndarray
    volume: float


def gravity_buoyancy(fit: AxisFit, mm: MassModel, fields: np.ndarray, mat: ModalMatrices,
                     vehicle: Vehicle) -> GravityBuoyancy:
    """Q_G and Q_B factors and q_trim = (g gravity_z - m g buoyancy_z) / K_jj.

    Uses ``vehicle.mass_kg`` and ``vehicle.atmosphere.gravity_m_s2``; the level trim has
    g_body = e_body = [0, 0, 1] and B = m g (MODEL.md §1, statically trimmed vehicle).
    """
    grav = mat.mre[:3].copy()
    sec, _ = mass_carriers(fit, mm, fields)
    vol = mm.volume
    buoy = np.einsum("s,qsc->cq", mm.slice_area * mm.slice_dx, sec) / vol
    g0 = float(vehicle.atmosphere.gravity_m_s2)
    mass = float(vehicle.mass_kg)
    q_trim = (g0 * grav[2] - mass * g0 * buoy[2]) / np.diag(mat.K)
    return GravityBuoyancy(gravity_factor=grav, buoyancy_factor=buoy, q_trim=q_trim,
                           volume=vol)
