"""Added mass of the hull from its geometry at the flight density (MODEL.md §8).

The hull on the mesh (length, volume, section areas from the axis fit) is replaced by
the prolate spheroid of the same length and volume, and its added mass follows from
Lamb's inertia coefficients (H. Lamb, *Hydrodynamics*, 6th ed., Cambridge 1932, §373;
M. M. Munk, "The aerodynamic forces on airship hulls", NACA Report 184, 1924, who
applied them to airships):

- fineness a/b = L / D_eq with D_eq = sqrt(6 Vol / (pi L)) (the spheroid's volume is
  pi L D^2 / 6), eccentricity e = sqrt(1 - (b/a)^2);
- alpha_0 = 2 (1 - e^2) / e^3 (atanh(e) - e), beta_0 = 1 / e^2 - (1 - e^2) / (2 e^3)
  ln((1 + e) / (1 - e)) (Lamb §373, the potential of the spheroid);
- k1 = alpha_0 / (2 - alpha_0) (along the axis), k2 = beta_0 / (2 - beta_0) (across
  it), k' = e^4 (beta_0 - alpha_0) / ((2 - e^2) (2 e^2 - (2 - e^2)(beta_0 - alpha_0)))
  (rotation about a transverse axis). Lamb's table: a/b = 4.99 gives 0.059, 0.895,
  0.701 (tests/test_added_mass.py checks the table).

About the centre of volume c of the hull (on its axis):
m11 = k1 rho Vol, m22 = m33 = k2 rho Vol, m55 = m66 = k' I_f with
I_f = rho int A(x) ((x - x_c)^2 + r(x)^2 / 4) dx the moment of inertia of the displaced
air about a transverse axis through c (for the spheroid itself rho Vol (a^2 + b^2) / 5),
m44 = 0 (a body of revolution in inviscid flow; the fins' roll added mass is left out),
then moved to the body origin as a rigid-body matrix, M_o = T^T M_c T with
T = [[I, -S(c)], [0, I]] (the velocity at c is v + omega x c). With the body origin at
the centre of volume (MODEL.md §2) the transfer is nearly the identity. Units: kg,
kg m, kg m^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...core.codes import N_RIGID
from ...vehicle import skew
from .axis_fit import AxisFit
from .mass import MassModel

SOURCE = ("Lamb (1932) Hydrodynamics §373 / Munk (1924) NACA Rep. 184: prolate spheroid "
          "of the hull's length and volume at the flight density")


def lamb_k_factors(fineness: float) -> tuple[float, float, float]:
    """Lamb's inertia coefficients (k1, k2, k') of a prolate spheroid of fineness a/b > 1."""
    if not fineness > 1.0:
        raise ValueError(f"a prolate spheroid needs a / b > 1, got {fineness}")
    e = math.sqrt(1.0 - fineness**-2)
    ln = math.log((1.0 + e) / (1.0 - e))
    a0 = 2.0 * (1.0 - e * e) / e**3 * (0.5 * ln - e)
    b0 = 1.0 / (e * e) - (1.0 - e * e) / (2.0 * e**3) * ln
    k1 = a0 / (2.0 - a0)
    k2 = b0 / (2.0 - b0)
    kp = e**4 * (b0 - a0) / ((2.0 - e * e) * (2.0 * e * e - (2.0 - e * e) * (b0 - a0)))
    return k1, k2, kp


@dataclass(frozen=True)
class LambAddedMass:
    """The hull's added mass (module docstring).

    Attributes
    ----------
    matrix : (6, 6) float
        M_A about the body origin, kg, kg m, kg m^2, symmetric.
    k1, k2, k_prime : float
    fineness : float
        a/b of the equivalent spheroid.
    length_m, volume_m3, centre_x_m : float
        Hull length and volume of the mesh, centre of volume (body x).
    density_kg_m3 : float
        Flight density.
    fluid_inertia_kg_m2 : float
        I_f about a transverse axis through the centre of volume.
    """

    matrix: np.ndarray
    k1: float
    k2: float
    k_prime: float
    fineness: float
    length_m: float
    volume_m3: float
    centre_x_m: float
    density_kg_m3: float
    fluid_inertia_kg_m2: float

    def describe(self) -> str:
        return (f"{SOURCE}: L = {self.length_m:.4g} m, Vol = {self.volume_m3:.5g} m3, a/b = "
                f"{self.fineness:.4g}, k1 = {self.k1:.4f}, k2 = {self.k2:.4f}, k' = "
                f"{self.k_prime:.4f}, rho = {self.density_kg_m3:.5g} kg/m3, I_f = "
                f"{self.fluid_inertia_kg_m2:.5g} kg m2 about x_c = {self.centre_x_m:.4g} m")


def lamb_added_mass(fit: AxisFit, mm: MassModel, density_kg_m3: float) -> LambAddedMass:
    """Added mass of the hull of ``fit`` (the mesh) in air of ``density_kg_m3`` (kg/m^3).

    The length is the mesh's x-extent, the volume and the section areas those of the
    mass model's slices (``n_slices`` of the basis options; section radii from the
    axis fit).
    """
    length = float(fit.extent)
    dv = mm.slice_area * mm.slice_dx
    vol = float(dv.sum())
    xc = float((dv * mm.slice_x).sum() / vol)
    d_eq = math.sqrt(6.0 * vol / (math.pi * length))
    fineness = length / d_eq
    k1, k2, kp = lamb_k_factors(fineness)
    rho = float(density_kg_m3)
    i_f = rho * float((dv * ((mm.slice_x - xc) ** 2 + mm.slice_area / (4.0 * math.pi))).sum())
    mc = np.diag([k1 * rho * vol, k2 * rho * vol, k2 * rho * vol, 0.0, kp * i_f, kp * i_f])
    T = np.eye(N_RIGID)
    T[:3, 3:] = -skew(np.array([xc, 0.0, 0.0]))
    M = T.T @ mc @ T
    M = 0.5 * (M + M.T)
    return LambAddedMass(matrix=M, k1=k1, k2=k2, k_prime=kp, fineness=fineness, length_m=length,
                         volume_m3=vol, centre_x_m=xc, density_kg_m3=rho,
                         fluid_inertia_kg_m2=i_f)
