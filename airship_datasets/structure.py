"""Structural half of the reference-dataset generator (paper §2.1, Fig. 2; MODEL.md §1, §6).

A documented, deterministic stand-in for the paper's private ANSYS Mechanical
pre-stressed modal analysis of the inflated envelope. Nothing here is a
hand-typed mode number: frequencies and shapes come from two eigen-analyses.

Global modes
    A 3-D Timoshenko beam finite-element model of the inflated membrane hull
    along the body x axis (6 DOF per node: u_x, u_y, u_z, theta_x, theta_y,
    theta_z). Section: thin-walled circular tube of radius r(x) (`hull.Hull`)
    and wall thickness t = areal density / laminate density, A = 2 pi r t,
    I = pi r^3 t, J = 2 pi r^3 t. The inflation pressure enters as Fichter's
    shear stiffening: effective shear stiffness kappa G A + P, P = dp pi r^2
    (Fichter 1966, NASA TN D-3466; Le van & Wielgosz 2005, Thin-Walled Struct.
    43, 1166). Distributed mass: envelope, helium and an internal-structure
    "section mass"; concentrated masses (gondola, four tail fins, six propulsion
    units at MODEL.md T1..T6) rigidly attached to their hull section. The
    gondola is the support (MODEL.md §6, "four fixed supports"): every beam node
    in the gondola span [x_g - a, x_g + a] is fixed in all six DOF.

Local (breathing) modes
    A 1-D Hermite finite-element model along the hull axis of the radial
    envelope displacement w(x) f_n(psi), f_n = cos(n psi) or sin(n psi), psi the
    angle from the bottom (+z). Membrane prestress N_theta = dp r,
    N_x = dp r / 2; for n >= 2 the inextensional-hoop (semi-membrane) axial
    stretching energy and the pressurised-ring stiffness N_theta (n^2 - 1) / r^2;
    for n = 0 the hoop stiffness E t / r^2 and the adiabatic compressibility of
    the enclosed helium. In vacuo by default (as a Mechanical modal analysis);
    the potential-flow fluid added mass rho r / n is an option.

Frames: body frame (x forward, y starboard, z down, origin at the centre of
volume); Mechanical coordinates are the body frame (identity `to_body`).
Units: SI throughout. The physics, sources, assumptions and the numbers this
module produces are in ``docs/reference_structure.md``.
"""

from __future__ import annotations

import functools
import itertools
import math
import pathlib
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from .hull import (
    Hull,
    SurfaceMesh,
    ring_layout_for,
    surface_mesh,
    surface_triangles,
)

# --- constants (sources in docs/reference_structure.md) ---------------------------------
R_UNIVERSAL_J_MOL_K = 8.314462618  # CODATA 2018
M_HELIUM_KG_MOL = 4.002602e-3  # IUPAC standard atomic weight of He
R_AIR_J_KG_K = 287.05287  # ISA / ISO 2533 specific gas constant of dry air

DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")
PARTICIPATION_COLUMNS = ("X", "Y", "Z", "ROTX", "ROTY", "ROTZ")
MODE_FILE_HEADER = (
    "Node Number\tX Location (m)\tY Location (m)\tZ Location (m)\tDirectional Deformation (m)"
)
# sign vector mapping the x-z bending DOFs (u_z, theta_y) onto the x-y convention (v, theta_z)
_XZ_SIGN = np.array([1.0, -1.0, 1.0, -1.0])
_GAUSS_XI, _GAUSS_W = np.polynomial.legendre.leggauss(4)
_GAUSS_XI = 0.5 * (_GAUSS_XI + 1.0)
_GAUSS_W = 0.5 * _GAUSS_W


@dataclass(frozen=True)
class StructureParameters:
    """Physical inputs and modelling assumptions of the reference structure (SI units).

    Attributes
    ----------
    youngs_modulus_pa, poisson_ratio : float
        Envelope laminate E (Pa) and nu (paper §2.1.2, Table 1).
    areal_density_kg_m2 : float
        Envelope areal density, kg/m^2 (90 g/m^2, paper §2.1.2).
    laminate_density_kg_m3 : float
        Material density of the laminate, kg/m^3; sets the membrane thickness
        t = areal_density / laminate_density (assumption: PET/PVF/Vectran-class
        laminates are 1380-1450 kg/m^3).
    pressure_differential_pa : float
        Internal over-pressure dp, Pa (paper §2.1.1).
    air_density_kg_m3, temperature_k : float
        Ambient ISA state at 20 km (MODEL.md §1); the ambient pressure is
        rho R_air T.
    helium_gamma : float
        Ratio of specific heats of helium (monatomic ideal gas, 5/3).
    total_mass_kg : float
        Vehicle mass m0, kg (Table 1). The budget closes on it.
    cg_m : tuple of 3 float
        Centre of gravity in the body frame, m (MODEL.md §1).
    propeller_positions_m : tuple of (x, y, z)
        Propeller mounts T1..T6 in the body frame, m (MODEL.md §1).
    propulsion_unit_mass_kg : float
        Mass of one propulsion unit (motor, propeller, vectoring drive,
        outrigger), kg (assumption).
    fin_mass_kg : float
        Mass of one of the four tail fins (cruciform, +), kg (assumption).
    fin_x_from_tail_m : float
        Distance of the fin centroid forward of the tail tip, m (assumption).
    fin_offset_m : float
        Radial distance of the fin centroid outside the envelope, m (assumption).
    gondola_z_m : float
        Body z of the gondola centroid (below the envelope), m (assumption);
        the gondola mass follows from the CG height, its x from the CG x.
    gondola_support_half_length_m, gondola_support_half_width_m : float
        The four fixed supports sit at (x_g +- a, +-b) on the envelope bottom;
        a and b here, m (assumption).
    beam_element_length_m : float
        Target beam (and breathing) element length, m.
    breathing_harmonics : tuple of int
        Circumferential harmonics n of the breathing analysis (n = 1 is the beam).
    breathing_modes_per_family : int
        Axial orders kept per (n, orientation).
    pressure_shear_stiffening : bool
        Include Fichter's pressure term P = dp pi r^2 in the beam shear stiffness
        (on by default; off only for sensitivity studies).
    shear_deformation : bool
        Timoshenko beam (default); False gives the Euler-Bernoulli limit
        (shear stiffness multiplied by 1e8), for sensitivity studies.
    breathing_fluid_added_mass : bool
        Add the potential-flow added mass (rho_gas + rho_air) r / n of the
        internal helium and external air (n >= 2) to the breathing modes. Off by
        default: a Mechanical modal analysis of the membrane is in vacuo, and
        the nodal mass model of the manifest cannot represent it.
    gas_on_envelope : bool
        Carry the lifting gas and the internal structure as non-structural mass
        spread uniformly over the envelope (a common FE modelling choice: a
        shell's "nonstructural mass per area") instead of as section masses in
        the volume. The section then gets their mass per length in proportion to
        the envelope area per length and the rotary inertia of a thin ring; the
        manifest says so with ``structure.mass_model.gas_location: envelope``.
        The breathing modes keep the envelope's own mass.
    lateral_asymmetry : bool
        Allow concentrated masses that are not symmetric in y (an odd propeller
        count with a unit off the centreline, pairs at different stations): the
        CG then leaves the x-z plane by what the masses give.
    """

    youngs_modulus_pa: float = 3.1e9
    poisson_ratio: float = 0.42
    areal_density_kg_m2: float = 0.09
    laminate_density_kg_m3: float = 1400.0
    pressure_differential_pa: float = 500.0
    air_density_kg_m3: float = 0.08891
    temperature_k: float = 216.65
    helium_gamma: float = 5.0 / 3.0
    total_mass_kg: float = 2682.0
    cg_m: tuple[float, float, float] = (0.0, 0.0, 1.898)
    propeller_positions_m: tuple[tuple[float, float, float], ...] = (
        (17.0, 8.0, 0.0),
        (-4.0, 9.0, 0.0),
        (-15.0, 7.0, 0.0),
        (17.0, -8.0, 0.0),
        (-4.0, -9.0, 0.0),
        (-15.0, -7.0, 0.0),
    )
    propulsion_unit_mass_kg: float = 75.0
    fin_mass_kg: float = 55.0
    fin_x_from_tail_m: float = 5.0
    fin_offset_m: float = 1.5
    gondola_z_m: float = 6.0
    gondola_support_half_length_m: float = 2.0
    gondola_support_half_width_m: float = 1.0
    beam_element_length_m: float = 0.25
    breathing_harmonics: tuple[int, ...] = (0, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12)
    breathing_modes_per_family: int = 8
    pressure_shear_stiffening: bool = True
    shear_deformation: bool = True
    breathing_fluid_added_mass: bool = False
    gas_on_envelope: bool = False
    lateral_asymmetry: bool = False

    @property
    def thickness_m(self) -> float:
        """Membrane thickness t, m."""
        return self.areal_density_kg_m2 / self.laminate_density_kg_m3

    @property
    def shear_modulus_pa(self) -> float:
        """G = E / (2 (1 + nu)), Pa (isotropic, paper §2.1.2)."""
        return self.youngs_modulus_pa / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def shear_coefficient(self) -> float:
        """Cowper (1966) shear coefficient of a thin-walled circular tube, 2(1+nu)/(4+3nu)."""
        nu = self.poisson_ratio
        return 2.0 * (1.0 + nu) / (4.0 + 3.0 * nu)

    @property
    def ambient_pressure_pa(self) -> float:
        """Ambient static pressure rho R_air T, Pa (ISA, about 5529 Pa at 20 km)."""
        return self.air_density_kg_m3 * R_AIR_J_KG_K * self.temperature_k

    @property
    def internal_pressure_pa(self) -> float:
        """Absolute helium pressure, ambient + dp, Pa."""
        return self.ambient_pressure_pa + self.pressure_differential_pa

    @property
    def gas_density_kg_m3(self) -> float:
        """Helium density at ambient + dp and the ambient temperature, kg/m^3 (ideal gas)."""
        r_he = R_UNIVERSAL_J_MOL_K / M_HELIUM_KG_MOL
        return self.internal_pressure_pa / (r_he * self.temperature_k)


@dataclass(frozen=True)
class ConcentratedMass:
    """A point mass rigidly attached to the hull section at x = position_m[0].

    Attributes
    ----------
    name : str
        Identifier (``gondola``, ``fin_top``, ``T1``...).
    mass_kg : float
        Mass, kg.
    position_m : (3,) tuple of float
        Position in the body frame, m.
    """

    name: str
    mass_kg: float
    position_m: tuple[float, float, float]


@dataclass(frozen=True)
class SectionProperties:
    """Beam section properties at a set of stations (arrays of one shape).

    Attributes
    ----------
    ea : N; ei_y, ei_z : N m^2 (bending about y, i.e. in the x-z plane, and about z);
    gj : N m^2; gas_y, gas_z : N (effective shear stiffness for shear along y and z);
    mu : kg/m (translational mass per length); rho_iy, rho_iz, rho_j : kg m
    (rotary inertia per length about the section's y, z and x axes).
    """

    ea: np.ndarray
    ei_y: np.ndarray
    ei_z: np.ndarray
    gj: np.ndarray
    gas_y: np.ndarray
    gas_z: np.ndarray
    mu: np.ndarray
    rho_iy: np.ndarray
    rho_iz: np.ndarray
    rho_j: np.ndarray


# --- hull geometry helpers -----------------------------------------------------------------


def envelope_area_per_length(hull: Hull, x: np.ndarray | float) -> np.ndarray:
    """Envelope surface area per unit body-x length, 2 pi r sqrt(1 + r'^2), m^2/m.

    Written as 2 pi sqrt(r^2 + (r r')^2), which stays finite at the tips.

    Parameters
    ----------
    hull : Hull
    x : array_like
        Body x, m.

    Returns
    -------
    ndarray, same shape as x
    """
    x = np.asarray(x, dtype=float)
    s = x - hull.x_max_diameter_m
    a = np.where(s >= 0.0, hull.nose_semi_axis_m, hull.tail_semi_axis_m)
    inside = np.abs(s) <= a
    r2 = np.where(inside, hull.radius_m**2 * (1.0 - (s / a) ** 2), 0.0)
    rr = hull.radius_m**2 * s / a**2
    return np.where(inside, 2.0 * np.pi * np.sqrt(np.clip(r2, 0.0, None) + rr**2), 0.0)


@functools.lru_cache(maxsize=4)
def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1] (cached: their eigen-solve costs more
    than the integrals)."""
    return np.polynomial.legendre.leggauss(n)


def _hull_integrals(hull: Hull, n_gauss: int = 96) -> dict[str, float]:
    """Envelope area, its x-moment and the hull volume, by Gauss quadrature per half."""
    xi, w = _gauss(n_gauss)
    out = {"area": 0.0, "area_x": 0.0, "volume": 0.0, "volume_x": 0.0}
    for lo, hi in ((hull.x_tail_m, hull.x_max_diameter_m), (hull.x_max_diameter_m, hull.x_nose_m)):
        x = 0.5 * (hi - lo) * xi + 0.5 * (hi + lo)
        ww = 0.5 * (hi - lo) * w
        a = envelope_area_per_length(hull, x)
        s = hull.section_area(x)
        out["area"] += float(ww @ a)
        out["area_x"] += float(ww @ (a * x))
        out["volume"] += float(ww @ s)
        out["volume_x"] += float(ww @ (s * x))
    return out


# --- mass budget ---------------------------------------------------------------------------


@dataclass(frozen=True)
class MassBudget:
    """Closed mass budget of the reference vehicle (body frame, SI).

    Attributes
    ----------
    envelope_kg, gas_kg, internal_structure_kg : float
        Distributed masses, kg.
    internal_structure_density_kg_m3 : float
        Internal-structure mass per hull volume, kg/m^3 (distributed like the gas).
    masses : tuple of ConcentratedMass
        Gondola, fins, propulsion units.
    gondola_x_m : float
        Gondola x from the CG-x closure, m.
    envelope_area_m2, hull_volume_m3 : float
        Geometry integrals of the generated hull.
    """

    envelope_kg: float
    gas_kg: float
    internal_structure_kg: float
    internal_structure_density_kg_m3: float
    masses: tuple[ConcentratedMass, ...]
    gondola_x_m: float
    envelope_area_m2: float
    hull_volume_m3: float

    @property
    def total_kg(self) -> float:
        return (
            self.envelope_kg
            + self.gas_kg
            + self.internal_structure_kg
            + sum(m.mass_kg for m in self.masses)
        )

    def as_rows(self) -> list[tuple[str, float]]:
        """(item, kg) rows, for documentation."""
        rows = [
            ("envelope", self.envelope_kg),
            ("helium", self.gas_kg),
            ("internal structure", self.internal_structure_kg),
        ]
        rows += [(m.name, m.mass_kg) for m in self.masses]
        return rows


def mass_budget(hull: Hull, params: StructureParameters) -> MassBudget:
    """Close the mass budget on m0 and the CG of MODEL.md §1.

    Envelope and helium follow from the geometry; propulsion units and fins are
    assumptions (`StructureParameters`); the gondola mass follows from the CG
    height (it is the only item below the axis: the envelope, gas, internal
    structure and cruciform fins are symmetric about the axis and the
    propellers are at z = 0), its x from the CG x; the internal structure is the
    remainder, distributed along the hull like the gas (centroid at the centre
    of volume, the body origin).

    Parameters
    ----------
    hull : Hull
    params : StructureParameters

    Returns
    -------
    MassBudget

    Raises
    ------
    ValueError
        If the assumed items exceed m0 (negative internal structure) or the CG
        is off the x-z plane.
    """
    geo = _hull_integrals(hull)
    m0 = params.total_mass_kg
    xg_cg, yg_cg, zg_cg = params.cg_m
    m_env = params.areal_density_kg_m2 * geo["area"]
    m_gas = params.gas_density_kg_m3 * geo["volume"]
    props = [
        ConcentratedMass(f"T{i + 1}", params.propulsion_unit_mass_kg, tuple(map(float, p)))
        for i, p in enumerate(params.propeller_positions_m)
    ]
    x_f = hull.x_tail_m + params.fin_x_from_tail_m
    r_f = float(hull.radius(x_f)) + params.fin_offset_m
    fins = [
        ConcentratedMass("fin_top", params.fin_mass_kg, (x_f, 0.0, -r_f)),
        ConcentratedMass("fin_bottom", params.fin_mass_kg, (x_f, 0.0, r_f)),
        ConcentratedMass("fin_port", params.fin_mass_kg, (x_f, -r_f, 0.0)),
        ConcentratedMass("fin_starboard", params.fin_mass_kg, (x_f, r_f, 0.0)),
    ]
    others = props + fins
    mz_others = sum(m.mass_kg * m.position_m[2] for m in others)
    my_others = sum(m.mass_kg * m.position_m[1] for m in others)
    if abs(yg_cg) > 1e-12 or (abs(my_others) > 1e-9 and not params.lateral_asymmetry):
        raise ValueError("the reference structure assumes a CG and masses symmetric in y "
                         "(set lateral_asymmetry for masses that are not)")
    m_g = (m0 * zg_cg - mz_others) / params.gondola_z_m
    mx_known = params.areal_density_kg_m2 * geo["area_x"] + sum(
        m.mass_kg * m.position_m[0] for m in others
    )
    m_int = m0 - m_env - m_gas - m_g - sum(m.mass_kg for m in others)
    if m_int < 0.0:
        raise ValueError(f"mass budget does not close: internal structure {m_int:.1f} kg < 0")
    rho_int = m_int / geo["volume"]
    if params.gas_on_envelope:  # spread over the envelope: x-moment = m * area_x / area
        mx_known += (m_gas + m_int) * geo["area_x"] / geo["area"]
    else:  # distributed like the volume: x-moment = rho * volume_x (~0)
        mx_known += (params.gas_density_kg_m3 + rho_int) * geo["volume_x"]
    x_g = (m0 * xg_cg - mx_known) / m_g
    gondola = ConcentratedMass("gondola", m_g, (x_g, 0.0, params.gondola_z_m))
    return MassBudget(
        envelope_kg=m_env,
        gas_kg=m_gas,
        internal_structure_kg=m_int,
        internal_structure_density_kg_m3=rho_int,
        masses=tuple([gondola] + props + fins),
        gondola_x_m=x_g,
        envelope_area_m2=geo["area"],
        hull_volume_m3=geo["volume"],
    )


def hull_sections(
    hull: Hull, params: StructureParameters, budget: MassBudget
) -> Callable[[np.ndarray], SectionProperties]:
    """Section-property function of the inflated envelope for `assemble_beam`.

    Parameters
    ----------
    hull : Hull
    params : StructureParameters
    budget : MassBudget
        Supplies the internal-structure density.

    Returns
    -------
    callable
        ``f(x (k,)) -> SectionProperties`` at body x (m).
    """
    e, g, t = params.youngs_modulus_pa, params.shear_modulus_pa, params.thickness_m
    kappa, dp = params.shear_coefficient, params.pressure_differential_pa
    rho_sec = params.gas_density_kg_m3 + budget.internal_structure_density_kg_m3
    rho_a = params.areal_density_kg_m2
    if params.gas_on_envelope:  # non-structural mass per envelope area
        rho_a = rho_a + rho_sec * budget.hull_volume_m3 / budget.envelope_area_m2
        rho_sec = 0.0

    def f(x: np.ndarray) -> SectionProperties:
        x = np.asarray(x, dtype=float)
        r = hull.radius(x)
        a_wall = 2.0 * np.pi * r * t
        inertia = np.pi * r**3 * t
        shear = kappa * g * a_wall  # Fichter (1966): kGA + P, P = dp pi r^2
        if params.pressure_shear_stiffening:
            shear = shear + dp * np.pi * r**2
        if not params.shear_deformation:
            shear = shear * 1e8
        m_env = rho_a * envelope_area_per_length(hull, x)
        return SectionProperties(
            ea=e * a_wall,
            ei_y=e * inertia,
            ei_z=e * inertia,
            gj=g * 2.0 * inertia,
            gas_y=shear,
            gas_z=shear,
            mu=m_env + rho_sec * np.pi * r**2,
            rho_iy=0.5 * m_env * r**2,
            rho_iz=0.5 * m_env * r**2,
            rho_j=m_env * r**2,
        )

    return f


# --- Timoshenko beam finite element ----------------------------------------------------------


def timoshenko_shapes(
    xi: np.ndarray, phi: np.ndarray, length: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Interdependent-interpolation shape functions of the 2-node Timoshenko element.

    For the x-y plane with nodal DOFs (v1, theta1, v2, theta2), theta the section
    rotation about z. Exact for a uniform element without span load
    (Reddy 1997, Comput. Methods Appl. Mech. Eng. 149; Luo 2008).

    Parameters
    ----------
    xi : (k,) float
        Local coordinate in [0, 1].
    phi : (k,) float
        Shear parameter 12 EI / (kGA_eff L^2) of the element.
    length : (k,) float
        Element length L, m.

    Returns
    -------
    n, dn, g : (k, 4) float
        Displacement shape functions, their x derivative (1/m for the v DOFs,
        dimensionless for the theta DOFs) and the rotation shape functions.
    """
    xi, phi, length = np.broadcast_arrays(
        np.asarray(xi, float), np.asarray(phi, float), np.asarray(length, float)
    )
    c = 1.0 / (1.0 + phi)
    x2, x3 = xi**2, xi**3
    n = np.stack(
        [
            c * (2 * x3 - 3 * x2 - phi * xi + 1 + phi),
            c * length * (x3 - (2 + phi / 2) * x2 + (1 + phi / 2) * xi),
            c * (-2 * x3 + 3 * x2 + phi * xi),
            c * length * (x3 - (1 - phi / 2) * x2 - (phi / 2) * xi),
        ],
        axis=-1,
    )
    dn = np.stack(
        [
            c * (6 * x2 - 6 * xi - phi) / length,
            c * (3 * x2 - (4 + phi) * xi + 1 + phi / 2),
            c * (-6 * x2 + 6 * xi + phi) / length,
            c * (3 * x2 - (2 - phi) * xi - phi / 2),
        ],
        axis=-1,
    )
    g = np.stack(
        [
            c * 6 * (x2 - xi) / length,
            c * (3 * x2 - (4 + phi) * xi + 1 + phi),
            -c * 6 * (x2 - xi) / length,
            c * (3 * x2 - (2 - phi) * xi),
        ],
        axis=-1,
    )
    return n, dn, g


def _bending_stiffness(ei: np.ndarray, phi: np.ndarray, length: np.ndarray) -> np.ndarray:
    """(ne, 4, 4) Timoshenko bending stiffness, DOFs (v1, theta1, v2, theta2) (Przemieniecki)."""
    L = length
    c = ei / (L**3 * (1 + phi))
    k = np.empty((len(L), 4, 4))
    k[:, 0] = np.stack([12 + 0 * L, 6 * L, -12 + 0 * L, 6 * L], axis=-1)
    k[:, 1] = np.stack([6 * L, (4 + phi) * L**2, -6 * L, (2 - phi) * L**2], axis=-1)
    k[:, 2] = -k[:, 0]
    k[:, 3] = np.stack([6 * L, (2 - phi) * L**2, -6 * L, (4 + phi) * L**2], axis=-1)
    return k * c[:, None, None]


# local DOF indices (in the 12-vector of an element) of each sub-problem
_AX = np.array([0, 6])
_TOR = np.array([3, 9])
_XY = np.array([1, 5, 7, 11])  # v, theta_z
_XZ = np.array([2, 4, 8, 10])  # w, theta_y


def assemble(ke: np.ndarray, me: np.ndarray, dof_per_node: int,
             n_nodes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Global stiffness and mass of a chain of two-node elements.

    ke, me : (ne, 2 d, 2 d) element matrices, element e joining nodes e and e + 1,
    d = dof_per_node. Returns K, M (n_nodes d, n_nodes d) and the element DOF
    indices (ne, 2 d).
    """
    ne, m = ke.shape[0], 2 * dof_per_node
    ndof = dof_per_node * n_nodes
    dofs = (dof_per_node * np.arange(ne))[:, None] + np.arange(m)[None, :]
    rows = np.broadcast_to(dofs[:, :, None], (ne, m, m))
    cols = np.broadcast_to(dofs[:, None, :], (ne, m, m))
    K = np.zeros((ndof, ndof))
    M = np.zeros((ndof, ndof))
    np.add.at(K, (rows, cols), ke)
    np.add.at(M, (rows, cols), me)
    return K, M, dofs


def assemble_beam(
    x_nodes: np.ndarray, section: Callable[[np.ndarray], SectionProperties]
) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and consistent mass matrices of a 3-D Timoshenko beam along x.

    Stiffness uses the section properties at each element's midpoint; the mass
    matrix integrates the properties at 4 Gauss points per element against the
    same interdependent shape functions (`timoshenko_shapes`), so the total
    mass equals the quadrature of mu(x).

    Parameters
    ----------
    x_nodes : (N,) float
        Increasing node stations on the x axis, m.
    section : callable
        ``section(x (k,)) -> SectionProperties``.

    Returns
    -------
    K, M : (6N, 6N) float
        DOF order per node: u_x, u_y, u_z, theta_x, theta_y, theta_z (body axes).
    """
    x_nodes = np.asarray(x_nodes, dtype=float)
    ne = len(x_nodes) - 1
    L = np.diff(x_nodes)
    if np.any(L <= 0):
        raise ValueError("beam nodes must be strictly increasing")
    mid = section(0.5 * (x_nodes[:-1] + x_nodes[1:]))
    phi_y = 12.0 * mid.ei_z / (mid.gas_y * L**2)  # x-y plane: bending about z, shear along y
    phi_z = 12.0 * mid.ei_y / (mid.gas_z * L**2)
    ke = np.zeros((ne, 12, 12))
    me = np.zeros((ne, 12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    ke[:, _AX[:, None], _AX[None, :]] = (mid.ea / L)[:, None, None] * bar
    ke[:, _TOR[:, None], _TOR[None, :]] = (mid.gj / L)[:, None, None] * bar
    ke[:, _XY[:, None], _XY[None, :]] = _bending_stiffness(mid.ei_z, phi_y, L)
    kxz = _bending_stiffness(mid.ei_y, phi_z, L)
    ke[:, _XZ[:, None], _XZ[None, :]] = kxz * np.outer(_XZ_SIGN, _XZ_SIGN)
    for xi, w in zip(_GAUSS_XI, _GAUSS_W, strict=True):
        xg = x_nodes[:-1] + xi * L
        sp = section(xg)
        wl = w * L
        lin = np.stack([1.0 - xi + 0 * L, xi + 0 * L], axis=-1)
        me[:, _AX[:, None], _AX[None, :]] += (wl * sp.mu)[:, None, None] * (
            lin[:, :, None] * lin[:, None, :]
        )
        me[:, _TOR[:, None], _TOR[None, :]] += (wl * sp.rho_j)[:, None, None] * (
            lin[:, :, None] * lin[:, None, :]
        )
        for idx, phi, rho_i, sign in (
            (_XY, phi_y, sp.rho_iz, np.ones(4)),
            (_XZ, phi_z, sp.rho_iy, _XZ_SIGN),
        ):
            n, _, g = timoshenko_shapes(np.full(ne, xi), phi, L)
            n = n * sign
            g = g * sign
            me[:, idx[:, None], idx[None, :]] += (wl * sp.mu)[:, None, None] * (
                n[:, :, None] * n[:, None, :]
            ) + (wl * rho_i)[:, None, None] * (g[:, :, None] * g[:, None, :])
    K, M, _ = assemble(ke, me, 6, len(x_nodes))
    return 0.5 * (K + K.T), 0.5 * (M + M.T)


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix S(a), S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def add_point_mass(M: np.ndarray, node: int, mass: float, arm: np.ndarray) -> None:
    """Add a point mass rigidly attached to a beam node (in place).

    The mass moves with u = U + Theta x arm = [I, -S(arm)] [U; Theta], so it adds
    m T^T T to the node's 6 x 6 block (translation, coupling and rotary inertia).

    Parameters
    ----------
    M : (6N, 6N) float
        Global mass matrix, modified in place.
    node : int
        Beam node index.
    mass : float
        kg.
    arm : (3,) float
        Position of the mass relative to the node's axis point, m (body axes).
    """
    t = np.hstack([np.eye(3), -skew(np.asarray(arm, float))])
    sl = slice(6 * node, 6 * node + 6)
    M[sl, sl] += mass * (t.T @ t)


def rigid_body_field(x_nodes: np.ndarray) -> np.ndarray:
    """(6N, 6) beam DOF fields of unit rigid motions about the body origin.

    Columns X, Y, Z (translations) and ROTX, ROTY, ROTZ (rotations about the
    body axes through the origin): u = e_k x (x, 0, 0), theta = e_k.
    """
    n = len(x_nodes)
    r = np.zeros((6 * n, 6))
    for k in range(3):
        r[k::6, k] = 1.0
        r[3 + k :: 6, 3 + k] = 1.0
    r[2::6, 4] = -np.asarray(x_nodes)  # rotation about y: u_z = -x
    r[1::6, 5] = np.asarray(x_nodes)  # rotation about z: u_y = +x
    return r


def beam_interpolation(
    x_nodes: np.ndarray, phi_y: np.ndarray, phi_z: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Operators from element DOFs to axis displacement, its slope and the section rotation.

    Parameters
    ----------
    x_nodes : (N,) float
        Beam node stations, m.
    phi_y, phi_z : (N-1,) float
        Element shear parameters of the x-y and x-z bending planes.
    x : (k,) float
        Query stations, m, within [x_nodes[0], x_nodes[-1]].

    Returns
    -------
    dofs : (k, 12) int
        Global DOF indices of the element containing each station.
    c_disp : (k, 6, 12) float
        Rows: u_x, u_y, u_z (m per DOF unit) and theta_x, theta_y, theta_z of the
        section at x.
    c_slope : (k, 3, 12) float
        Rows: d u_x/dx, d u_y/dx, d u_z/dx.
    """
    x = np.atleast_1d(np.asarray(x, dtype=float))
    lo, hi = x_nodes[0], x_nodes[-1]
    if np.any(x < lo - 1e-9) or np.any(x > hi + 1e-9):
        raise ValueError(f"stations must lie on the hull axis, {lo:.3f} <= x <= {hi:.3f} m")
    e = np.clip(np.searchsorted(x_nodes, x, side="right") - 1, 0, len(x_nodes) - 2)
    L = x_nodes[e + 1] - x_nodes[e]
    xi = np.clip((x - x_nodes[e]) / L, 0.0, 1.0)
    k = len(x)
    c_disp = np.zeros((k, 6, 12))
    c_slope = np.zeros((k, 3, 12))
    c_disp[:, 0, _AX] = np.stack([1 - xi, xi], axis=-1)
    c_slope[:, 0, _AX] = np.stack([-1 / L, 1 / L], axis=-1)
    c_disp[:, 3, _TOR] = np.stack([1 - xi, xi], axis=-1)
    n, dn, g = timoshenko_shapes(xi, phi_y[e], L)
    c_disp[:, 1, _XY] = n
    c_slope[:, 1, _XY] = dn
    c_disp[:, 5, _XY] = g
    n, dn, g = timoshenko_shapes(xi, phi_z[e], L)
    c_disp[:, 2, _XZ] = n * _XZ_SIGN
    c_slope[:, 2, _XZ] = dn * _XZ_SIGN
    c_disp[:, 4, _XZ] = -g * _XZ_SIGN
    dofs = (6 * e)[:, None] + np.arange(12)[None, :]
    return dofs, c_disp, c_slope


# --- breathing (local) modes ---------------------------------------------------------------


def _hermite(xi: float, length: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cubic Hermite shape functions (w1, w1', w2, w2') and their x derivatives."""
    L = length
    one = np.ones_like(L)
    h = np.stack(
        [
            one * (1 - 3 * xi**2 + 2 * xi**3),
            L * (xi - 2 * xi**2 + xi**3),
            one * (3 * xi**2 - 2 * xi**3),
            L * (-(xi**2) + xi**3),
        ],
        axis=-1,
    )
    dh = np.stack(
        [
            one * (-6 * xi + 6 * xi**2) / L,
            one * (1 - 4 * xi + 3 * xi**2),
            one * (6 * xi - 6 * xi**2) / L,
            one * (-2 * xi + 3 * xi**2),
        ],
        axis=-1,
    )
    d2h = np.stack(
        [
            (-6 + 12 * xi) / L**2,
            (-4 + 6 * xi) / L,
            (6 - 12 * xi) / L**2,
            (-2 + 6 * xi) / L,
        ],
        axis=-1,
    )
    return h, dh, d2h


def breathing_matrices(
    radius: Callable[[np.ndarray], np.ndarray],
    area_per_length: Callable[[np.ndarray], np.ndarray],
    params: StructureParameters,
    x_nodes: np.ndarray,
    n: int,
    volume_m3: float,
) -> tuple[np.ndarray, np.ndarray]:
    """FE matrices of the radial envelope motion w(x) f_n(psi) (Hermite cubic in x).

    Energy per unit envelope area (local-cylinder approximation, radius r(x)):
    n >= 2: E t/(1-nu^2) (r/n^2)^2 w''^2 + N_x w'^2 + N_theta (n^2-1)/r^2 w^2;
    n = 0: E t/r^2 w^2 + N_x w'^2, plus the helium compressibility
    (gamma p_i / V) (integral of w dA)^2. N_theta = dp r, N_x = dp r / 2. The
    kinetic energy is the envelope's (radial motion only). Circumferential
    averages: 1/2 of f_n^2 for n >= 1, 1 for n = 0.

    Parameters
    ----------
    radius : callable
        r(x), m, of the surface of revolution (e.g. ``Hull.radius``).
    area_per_length : callable
        Envelope area per unit x, m^2/m (e.g. `envelope_area_per_length`).
    params : StructureParameters
    x_nodes : (N,) float
        Stations, m.
    n : int
        Circumferential harmonic (0 or >= 2).
    volume_m3 : float
        Enclosed volume for the gas stiffness, m^3.

    Returns
    -------
    K, M : (2N, 2N) float
        DOFs (w, dw/dx) per node; M in kg (per unit of the normalised
        circumferential shape f_n).
    """
    if n == 1:
        raise ValueError("n = 1 is the beam bending of the hull, not a breathing mode")
    x_nodes = np.asarray(x_nodes, dtype=float)
    ne = len(x_nodes) - 1
    L = np.diff(x_nodes)
    et = params.youngs_modulus_pa * params.thickness_m
    dp = params.pressure_differential_pa
    c_n = 1.0 if n == 0 else 0.5
    ke = np.zeros((ne, 4, 4))
    me = np.zeros((ne, 4, 4))
    gvec = np.zeros((ne, 4))
    for xi, w in zip(_GAUSS_XI, _GAUSS_W, strict=True):
        xg = x_nodes[:-1] + xi * L
        r = np.maximum(radius(xg), 1e-9)
        area = area_per_length(xg)
        h, dh, d2h = _hermite(xi, L)
        wl = w * L * area * c_n
        n_x = 0.5 * dp * r
        if n == 0:
            d_coef = np.zeros_like(r)
            k0 = et / r**2
        else:
            d_coef = et / (1.0 - params.poisson_ratio**2) * r**2 / n**4
            k0 = dp * (n**2 - 1) / r
        ke += (wl * d_coef)[:, None, None] * d2h[:, :, None] * d2h[:, None, :]
        ke += (wl * n_x)[:, None, None] * dh[:, :, None] * dh[:, None, :]
        ke += (wl * k0)[:, None, None] * h[:, :, None] * h[:, None, :]
        mass = np.full_like(r, params.areal_density_kg_m2)
        if params.breathing_fluid_added_mass and n >= 2:
            mass = mass + (params.gas_density_kg_m3 + params.air_density_kg_m3) * r / n
        me += (wl * mass)[:, None, None] * h[:, :, None] * h[:, None, :]
        gvec += (w * L * area)[:, None] * h
    K, M, dofs = assemble(ke, me, 2, len(x_nodes))
    ndof = K.shape[0]
    if n == 0:
        g = np.zeros(ndof)
        np.add.at(g, dofs, gvec)
        K += params.helium_gamma * params.internal_pressure_pa / volume_m3 * np.outer(g, g)
    return 0.5 * (K + K.T), 0.5 * (M + M.T)


def hermite_interpolation(x_nodes: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """DOF indices (k, 4) and Hermite values (k, 4) of w at stations x (m)."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    e = np.clip(np.searchsorted(x_nodes, x, side="right") - 1, 0, len(x_nodes) - 2)
    L = x_nodes[e + 1] - x_nodes[e]
    xi = np.clip((x - x_nodes[e]) / L, 0.0, 1.0)
    h = np.stack(
        [1 - 3 * xi**2 + 2 * xi**3, L * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3,
         L * (-(xi**2) + xi**3)],
        axis=-1,
    )
    return (2 * e)[:, None] + np.arange(4)[None, :], h


# --- the model -----------------------------------------------------------------------------


@dataclass(frozen=True)
class ModeInfo:
    """Description of one exported mode.

    Attributes
    ----------
    label : str
        Human-readable label.
    kind : str
        ``bending``, ``torsion``, ``axial`` or ``breathing``.
    order : int
        Rank of the mode within (kind, direction) by frequency (1, 2, ...) for
        beam modes; the circumferential harmonic n for breathing modes.
    direction : str
        ``y``, ``z`` (bending plane), ``x`` (torsion, axial) or ``none``.
    body : str
        ``fore``/``aft`` (the part of the hull forward/aft of the gondola clamp)
        for beam modes, ``envelope`` for breathing modes.
    source : str
        ``beam`` or ``breathing``.
    harmonic : int
        Circumferential harmonic n (1 for beam modes).
    axial_order : int
        Axial order within its family (1 = lowest) by frequency.
    orientation : str
        ``cos``/``sin`` (f_n = cos n psi / sin n psi, psi from the bottom) for
        breathing modes, ``axisymmetric`` for n = 0, ``-`` for beam modes.
    """

    label: str
    kind: str
    order: int
    direction: str
    body: str
    source: str
    harmonic: int
    axial_order: int
    orientation: str


@dataclass(frozen=True)
class FreeFree:
    """Flexible modes of the free-free beam (:meth:`ReferenceStructure.free_free`).

    Attributes
    ----------
    freqs_hz : (f,) float
        Increasing; the six rigid-body modes removed.
    kinds : tuple of (kind, direction)
        ``("bending", "y")``, ``("bending", "z")``, ``("torsion", "x")``, ``("axial", "x")``.
    rigid_gondola : bool
        Whether the gondola span moved as one rigid body.
    """

    freqs_hz: np.ndarray
    kinds: tuple[tuple[str, str], ...]
    rigid_gondola: bool

    def family(self, kind: str, direction: str) -> np.ndarray:
        """Frequencies (Hz) of one family, increasing."""
        return self.freqs_hz[[k == (kind, direction) for k in self.kinds]]


@dataclass(frozen=True, eq=False)
class ReferenceStructure:
    """Reference structural model: FE data, exported modes and truth accessors.

    Shapes are mass-normalised (phi^T M phi = 1 with the FE mass matrix) and
    expressed in the body frame. Mode indices in the accessors are 0-based
    positions in `freqs_hz` (Mechanical mode number - 1).

    Attributes
    ----------
    params : StructureParameters
    hull : Hull
    budget : MassBudget
    mesh : SurfaceMesh
        Surface mesh the shapes are sampled on.
    node_numbers : (n,) int
        Mechanical-like node numbers of the mesh nodes (mesh order).
    freqs_hz : (m,) float
        Natural frequencies, Hz, increasing.
    shapes : (m, n, 3) float
        Nodal mode shapes, m per unit modal coordinate (kg^-0.5), body frame.
    participation : (m, 6) float
        Gamma_jk = phi_j^T M r_k, columns X, Y, Z (kg^0.5), ROTX, ROTY, ROTZ
        (kg^0.5 m), about the body origin.
    modes : tuple of ModeInfo
    x_beam : (N,) float
        Beam (and breathing) FE stations, m.
    clamped_nodes : (c,) int
        Beam nodes fixed by the gondola supports.
    k_beam, m_beam : (6N, 6N) float
        Unconstrained beam stiffness and mass (point masses included).
    free_dofs : (f,) int
        Beam DOFs left free by the clamp.
    phi_y, phi_z : (N-1,) float
        Element shear parameters of the two bending planes.
    beam_vectors : (6N, m) float
        Beam DOF vectors of the exported modes (zero columns for breathing modes).
    breathing_vectors : (2N, m) float
        Hermite DOFs (w, w') of the exported breathing modes (zero for beam modes).
    all_beam_omega2 : (f,) float
        Every eigenvalue of the clamped beam, rad^2/s^2.
    all_beam_participation : (f, 6) float
        Participation factors of every beam mode.
    rigid_mass_free : (6,) float
        r_k^T M_ff r_k, the upper bound of sum_j Gamma_jk^2 (kg, kg m^2).
    generalised_mass_fe : (m, m) float
        Phi^T M Phi of the exported modes with the FE mass matrices (identity).
    stiffness_factor : tuple
        Cholesky factor of the clamped stiffness (`scipy.linalg.cho_factor`).
    """

    params: StructureParameters
    hull: Hull
    budget: MassBudget
    mesh: SurfaceMesh
    node_numbers: np.ndarray
    freqs_hz: np.ndarray
    shapes: np.ndarray
    participation: np.ndarray
    modes: tuple[ModeInfo, ...]
    x_beam: np.ndarray
    clamped_nodes: np.ndarray
    k_beam: np.ndarray = field(repr=False)
    m_beam: np.ndarray = field(repr=False)
    free_dofs: np.ndarray = field(repr=False)
    phi_y: np.ndarray = field(repr=False)
    phi_z: np.ndarray = field(repr=False)
    beam_vectors: np.ndarray = field(repr=False)
    breathing_vectors: np.ndarray = field(repr=False)
    all_beam_omega2: np.ndarray = field(repr=False)
    all_beam_participation: np.ndarray = field(repr=False)
    rigid_mass_free: np.ndarray = field(repr=False)
    generalised_mass_fe: np.ndarray = field(repr=False)
    stiffness_factor: tuple = field(repr=False)

    # -- basic properties --
    @property
    def n_modes(self) -> int:
        return int(len(self.freqs_hz))

    @property
    def omega(self) -> np.ndarray:
        """Circular frequencies, rad/s."""
        return 2.0 * np.pi * self.freqs_hz

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(m.label for m in self.modes)

    def rigid_body_mass_matrix(self) -> np.ndarray:
        """(6, 6) rigid-body mass matrix of the unconstrained FE model about the body origin.

        [[m I, -m S(r_G)], [m S(r_G), I_O]] with I_O the inertia tensor about the
        origin (products of inertia with a minus sign), kg, kg m, kg m^2.
        """
        r = rigid_body_field(self.x_beam)
        return r.T @ self.m_beam @ r

    # -- truth accessors --
    def axis_shape(
        self, mode_index: int, x: np.ndarray | float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Displacement of the hull axis and its x-slope in one mode.

        Parameters
        ----------
        mode_index : int
            0-based mode index.
        x : float or (k,) array
            Body x of the axis point(s), m.

        Returns
        -------
        disp, slope : (3,) or (k, 3) float
            Axis displacement [u_x, u_y, u_z] (m per unit modal coordinate) and
            its derivative d/dx (1/m per unit modal coordinate). The slope is the
            centreline slope (it includes the shear angle; the section rotation
            is `section_rotation`). Zero for breathing modes.
        """
        scalar = np.ndim(x) == 0
        dofs, c_disp, c_slope = beam_interpolation(self.x_beam, self.phi_y, self.phi_z, x)
        q = self.beam_vectors[:, mode_index][dofs]  # (k, 12)
        disp = np.einsum("kri,ki->kr", c_disp[:, :3], q)
        slope = np.einsum("kri,ki->kr", c_slope, q)
        return (disp[0], slope[0]) if scalar else (disp, slope)

    def section_rotation(self, mode_index: int, x: np.ndarray | float) -> np.ndarray:
        """Rotation [theta_x, theta_y, theta_z] of the hull section at x (rad per unit q).

        Parameters
        ----------
        mode_index : int
            0-based mode index.
        x : float or (k,) array
            Body x, m.

        Returns
        -------
        (3,) or (k, 3) float
        """
        scalar = np.ndim(x) == 0
        dofs, c_disp, _ = beam_interpolation(self.x_beam, self.phi_y, self.phi_z, x)
        q = self.beam_vectors[:, mode_index][dofs]
        rot = np.einsum("kri,ki->kr", c_disp[:, 3:], q)
        return rot[0] if scalar else rot

    def _section_motion(self, x: np.ndarray, vectors: np.ndarray) -> np.ndarray:
        """(k, m, 6) section translation and rotation at stations x for DOF vectors (6N, m)."""
        dofs, c_disp, _ = beam_interpolation(self.x_beam, self.phi_y, self.phi_z, x)
        return np.einsum("kri,kim->kmr", c_disp, vectors[dofs])

    def point_shapes(self, points_xyz: np.ndarray) -> np.ndarray:
        """Mode shapes of points rigidly attached to their hull section (mounts, monitors).

        u = U(x) + Theta(x) x (p - (x, 0, 0)) for beam modes; breathing modes do
        not move a point attached rigidly to the section (zero).

        Parameters
        ----------
        points_xyz : (k, 3) float
            Body-frame points, m; x within the hull.

        Returns
        -------
        (m, k, 3) float
        """
        p = np.atleast_2d(np.asarray(points_xyz, dtype=float))
        s = self._section_motion(p[:, 0], self.beam_vectors)  # (k, m, 6)
        arm = p.copy()
        arm[:, 0] = 0.0
        u = s[:, :, :3] + np.cross(s[:, :, 3:], arm[:, None, :])
        return np.transpose(u, (1, 0, 2))

    def static_deflection(
        self,
        points_xyz: np.ndarray,
        force_body: np.ndarray,
        x_cp: float | np.ndarray,
        *,
        modes: list[int] | None = None,
    ) -> np.ndarray:
        """Quasi-steady elastic displacement of points under a force at the hull axis.

        Default: a direct static solve K_ff u = f of the clamped FE beam (equal to
        modal superposition over all of its modes), with the force applied at
        the axis point (x_cp, 0, 0) through the element shape functions; the
        gondola clamp reacts it. With ``modes`` given: superposition over those
        exported modes only, q_j = phi_j(x_cp) . F / omega_j^2. Breathing modes
        are not excited by a force on the axis.

        Parameters
        ----------
        points_xyz : (k, 3) float
            Body-frame points rigidly attached to their hull section, m.
        force_body : (3,) or (s, 3) float
            Force in body axes, N.
        x_cp : float or (s,) float
            Body x of the centre of pressure on the hull axis, m.
        modes : list of int, optional
            0-based indices of exported modes to superpose instead of the direct solve.

        Returns
        -------
        (k, 3) float, or (s, k, 3) for a batch of forces
            Displacement in body axes, m.
        """
        f = np.asarray(force_body, dtype=float)
        batch = f.ndim == 2
        f = np.atleast_2d(f)
        xs = np.broadcast_to(np.atleast_1d(np.asarray(x_cp, dtype=float)), (len(f),))
        p = np.atleast_2d(np.asarray(points_xyz, dtype=float))
        dofs, c_disp, _ = beam_interpolation(self.x_beam, self.phi_y, self.phi_z, xs)
        if modes is None:
            ndof = self.k_beam.shape[0]
            load = np.zeros((ndof, len(f)))
            for s in range(len(f)):
                np.add.at(load[:, s], dofs[s], c_disp[s, :3].T @ f[s])
            u = np.zeros((ndof, len(f)))
            u[self.free_dofs] = sla.cho_solve(self.stiffness_factor, load[self.free_dofs])
        else:
            sel = list(modes)
            vec = self.beam_vectors[:, sel]  # (6N, j)
            phi_cp = np.einsum("sri,sij->sjr", c_disp[:, :3], vec[dofs])  # (s, j, 3)
            q = np.einsum("sjr,sr->js", phi_cp, f) / (self.omega[sel] ** 2)[:, None]
            u = vec @ q
        s6 = self._section_motion(p[:, 0], u)  # (k, s, 6)
        arm = p.copy()
        arm[:, 0] = 0.0
        d = s6[:, :, :3] + np.cross(s6[:, :, 3:], arm[:, None, :])
        d = np.transpose(d, (1, 0, 2))
        return d if batch else d[0]

    def breathing_radial(self, mode_index: int, x: np.ndarray | float) -> np.ndarray:
        """Radial amplitude w(x) of a breathing mode (m per unit q), zero for beam modes."""
        dofs, h = hermite_interpolation(self.x_beam, x)
        w = np.einsum("ki,ki->k", h, self.breathing_vectors[:, mode_index][dofs])
        return w[0] if np.ndim(x) == 0 else w

    def free_free(self, rigid_gondola: bool = True) -> FreeFree:
        """Free-free eigen-analysis of the same beam FE model (MODEL.md §8 check, issue 17 §8).

        The unconstrained K and M of the beam (point masses included), without the
        gondola supports. With ``rigid_gondola`` (default) the span the supports clamp
        in the exported modes moves as one rigid body, as the gondola's rigid frame holds
        it (the modal analysis's assumption, section 4): every node of the span is tied
        to the node at the gondola's x, u_s = u_g + theta_g x (x_s - x_g) e_x,
        theta_s = theta_g. Without it the span is the bare elastic beam. The six zero
        eigenvalues of the rigid-body motions are removed (checked: they are the six
        smallest, below 1e-6 of the first flexible one).

        Returns
        -------
        FreeFree
            Flexible frequencies (Hz, increasing) and each mode's family
            (``axial``/``torsion`` x, ``bending`` y/z) from its kinetic energy.
        """
        K, M = self.k_beam, self.m_beam
        nn = len(self.x_beam)
        keep = np.arange(nn)
        T = np.eye(6 * nn)
        if rigid_gondola:
            cl = self.clamped_nodes
            g = int(cl[np.argmin(np.abs(self.x_beam[cl] - self.budget.gondola_x_m))])
            keep = np.array([i for i in range(nn) if i == g or i not in set(cl.tolist())])
            T = np.zeros((6 * nn, 6 * len(keep)))
            col = {int(i): k for k, i in enumerate(keep)}
            for i in range(nn):
                if i in col:
                    k = col[i]
                    T[6 * i:6 * i + 6, 6 * k:6 * k + 6] = np.eye(6)
            kg = col[g]
            for i in cl:
                arm = np.array([self.x_beam[i] - self.x_beam[g], 0.0, 0.0])
                T[6 * i:6 * i + 3, 6 * kg:6 * kg + 3] = np.eye(3)
                T[6 * i:6 * i + 3, 6 * kg + 3:6 * kg + 6] = -skew(arm)
                T[6 * i + 3:6 * i + 6, 6 * kg + 3:6 * kg + 6] = np.eye(3)
        k_r, m_r = T.T @ K @ T, T.T @ M @ T
        w2, vec = sla.eigh(0.5 * (k_r + k_r.T), 0.5 * (m_r + m_r.T))
        if not (np.abs(w2[:6]).max() < 1e-6 * w2[6]):
            raise RuntimeError(f"the free-free beam has no six rigid-body modes: {w2[:7]}")
        w2, vec = w2[6:], vec[:, 6:]
        dof_type = np.tile(np.arange(6), len(keep))
        e = vec * (m_r @ vec)
        masks = [dof_type == 0, dof_type == 3, (dof_type == 1) | (dof_type == 5),
                 (dof_type == 2) | (dof_type == 4)]
        keys = [("axial", "x"), ("torsion", "x"), ("bending", "y"), ("bending", "z")]
        kind = np.argmax(np.stack([e[mk].sum(axis=0) for mk in masks]), axis=0)
        return FreeFree(freqs_hz=np.sqrt(w2) / (2.0 * np.pi),
                        kinds=tuple(keys[int(k)] for k in kind), rigid_gondola=rigid_gondola)

    def effective_mass_fraction(self) -> np.ndarray:
        """(6,) sum over exported modes of Gamma^2 divided by r^T M_ff r of the clamped model."""
        return (self.participation**2).sum(axis=0) / self.rigid_mass_free


def _ordinal(k: int) -> str:
    suffix = "th" if 10 <= k % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(k % 10, "th")
    return f"{k}{suffix}"


def _beam_stations(hull: Hull, params: StructureParameters, budget: MassBudget) -> np.ndarray:
    """Beam FE stations: breakpoints (tips, max diameter, supports, masses) subdivided."""
    xg, a = budget.gondola_x_m, params.gondola_support_half_length_m
    brk = [hull.x_tail_m, hull.x_nose_m, hull.x_max_diameter_m, xg - a, xg, xg + a]
    brk += [m.position_m[0] for m in budget.masses]
    brk = np.unique(np.round(np.asarray(brk, dtype=float), 9))
    merged = [brk[0]]
    for b in brk[1:]:
        if b - merged[-1] > 1e-3:
            merged.append(b)
    pts = [np.array([merged[0]])]
    for lo, hi in itertools.pairwise(merged):
        ne = max(1, int(math.ceil((hi - lo) / params.beam_element_length_m - 1e-9)))
        pts.append(np.linspace(lo, hi, ne + 1)[1:])
    return np.concatenate(pts)


def _node_at(x_nodes: np.ndarray, x: float) -> int:
    i = int(np.argmin(np.abs(x_nodes - x)))
    if abs(x_nodes[i] - x) > 1e-6:
        raise RuntimeError(f"no beam node at x = {x}")
    return i


def _solve_beam(k_ff: np.ndarray, m_ff: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All eigenpairs of the constrained beam, solved per decoupled block.

    The symmetric mass layout decouples axial, torsion and the two bending
    planes, and the clamp decouples the fore and aft bodies; solving each
    connected block separately keeps near-degenerate modes of different blocks
    from mixing.
    """
    scale = max(np.abs(np.diag(k_ff)).max(), 1.0), max(np.abs(np.diag(m_ff)).max(), 1.0)
    pattern = (np.abs(k_ff) > 1e-13 * scale[0]) | (np.abs(m_ff) > 1e-13 * scale[1])
    n_comp, comp = connected_components(csr_matrix(pattern), directed=False)
    w2_all, vec_all = [], []
    for c in range(n_comp):
        idx = np.flatnonzero(comp == c)
        w2, v = sla.eigh(k_ff[np.ix_(idx, idx)], m_ff[np.ix_(idx, idx)])
        full = np.zeros((k_ff.shape[0], len(w2)))
        full[idx] = v
        w2_all.append(w2)
        vec_all.append(full)
    w2 = np.concatenate(w2_all)
    vec = np.hstack(vec_all)
    order = np.argsort(w2, kind="stable")
    return w2[order], vec[:, order]


def _classify_beam(vec: np.ndarray, m_ff: np.ndarray, x_free: np.ndarray,
                   dof_type: np.ndarray, x_clamp: float) -> list[tuple[str, str, str]]:
    """(kind, direction, body) of each beam mode (columns of vec) from its kinetic energy."""
    e = vec * (m_ff @ vec)  # (dof, modes), columns sum to 1
    keys = [("axial", "x"), ("torsion", "x"), ("bending", "y"), ("bending", "z")]
    masks = [dof_type == 0, dof_type == 3, (dof_type == 1) | (dof_type == 5),
             (dof_type == 2) | (dof_type == 4)]
    share = np.stack([e[mk].sum(axis=0) for mk in masks])  # (4, modes)
    fore = e[x_free > x_clamp].sum(axis=0) >= 0.5 * e.sum(axis=0)
    return [(*keys[int(k)], "fore" if f else "aft")
            for k, f in zip(np.argmax(share, axis=0), fore, strict=True)]


def build_model(
    n_nodes: int = 2000,
    n_modes: int | None = None,
    *,
    seed: int = 20260313,
    params: StructureParameters | None = None,
    hull: Hull | None = None,
    layout: tuple[int, int] | None = None,
) -> ReferenceStructure:
    """Build the reference structural model and sample its modes on the surface mesh.

    Parameters
    ----------
    n_nodes : int
        Target number of surface-mesh nodes (`hull.ring_layout_for`).
    n_modes : int, optional
        Number of modes to keep (lowest frequencies). Default: the smallest
        count, at least 8, whose set contains the 1st and 2nd bending modes in
        y and in z, a torsion, an axial and a breathing mode.
    seed : int
        Seed of the Mechanical-like node numbering (the physics is seed-free).
    params : StructureParameters, optional
    hull : Hull, optional
    layout : (interior rings, nodes per ring), optional
        The surface mesh's layout instead of `hull.ring_layout_for` (n_nodes).

    Returns
    -------
    ReferenceStructure
    """
    params = params or StructureParameters()
    hull = hull or Hull()
    budget = mass_budget(hull, params)
    x_nodes = _beam_stations(hull, params, budget)
    nn = len(x_nodes)
    section = hull_sections(hull, params, budget)
    K, M = assemble_beam(x_nodes, section)
    for m in budget.masses:
        node = _node_at(x_nodes, m.position_m[0])
        add_point_mass(M, node, m.mass_kg, np.array([0.0, m.position_m[1], m.position_m[2]]))
    xg, a = budget.gondola_x_m, params.gondola_support_half_length_m
    clamped = np.flatnonzero((x_nodes >= xg - a - 1e-9) & (x_nodes <= xg + a + 1e-9))
    fixed = np.zeros(6 * nn, dtype=bool)
    for c in clamped:
        fixed[6 * c : 6 * c + 6] = True
    free = np.flatnonzero(~fixed)
    k_ff = K[np.ix_(free, free)]
    m_ff = M[np.ix_(free, free)]
    w2_beam, v_free = _solve_beam(k_ff, m_ff)
    r_free = rigid_body_field(x_nodes)[free]
    gamma_all = v_free.T @ (m_ff @ r_free)
    rigid_free = np.einsum("ik,ij,jk->k", r_free, m_ff, r_free)
    dof_type = np.tile(np.arange(6), nn)[free]
    x_free = np.repeat(x_nodes, 6)[free]

    # candidate beam modes (all of them are kept for completeness; the prefix is exported)
    classes = _classify_beam(v_free, m_ff, x_free, dof_type, xg)
    cands: list[dict] = []
    for j in range(len(w2_beam)):
        kind, direction, body = classes[j]
        cands.append(dict(w2=w2_beam[j], src="beam", j=j, kind=kind, direction=direction,
                          body=body, harmonic=1, orientation="-"))
    # breathing modes
    support_nodes = [_node_at(x_nodes, xg - a), _node_at(x_nodes, xg + a)]
    breath_max: dict[tuple[int, str], float] = {}
    breath_mass: dict[int, np.ndarray] = {}

    def area_fn(xx: np.ndarray) -> np.ndarray:
        return envelope_area_per_length(hull, xx)

    bvecs: list[np.ndarray] = []
    for n in params.breathing_harmonics:
        kb, mb = breathing_matrices(hull.radius, area_fn, params, x_nodes, n,
                                    budget.hull_volume_m3)
        bfixed = np.zeros(2 * nn, dtype=bool)
        bfixed[[0, 2 * (nn - 1)]] = True  # w = 0 at the tips
        bfixed[[2 * s for s in support_nodes]] = True  # w = 0 at the gondola supports
        bfree = np.flatnonzero(~bfixed)
        breath_mass[n] = mb
        kk = params.breathing_modes_per_family
        w2, v = sla.eigh(kb[np.ix_(bfree, bfree)], mb[np.ix_(bfree, bfree)],
                         subset_by_index=[0, kk - 1])
        for orient in (("axisymmetric",) if n == 0 else ("cos", "sin")):
            breath_max[(n, orient)] = float(w2[-1])
            for m_ax in range(kk):
                full = np.zeros(2 * nn)
                full[bfree] = v[:, m_ax]
                bvecs.append(full)
                cands.append(dict(w2=w2[m_ax], src="breathing", j=len(bvecs) - 1,
                                  kind="breathing", direction="none", body="envelope",
                                  harmonic=n, orientation=orient, axial_order=m_ax + 1))
    order = sorted(range(len(cands)),
                   key=lambda i: (round(float(cands[i]["w2"]), 9), cands[i]["src"], i))
    cands = [cands[i] for i in order]

    # ranks within families, over the whole sorted candidate list
    counters: dict[tuple, int] = {}
    for c in cands:
        if c["src"] == "beam":
            key = (c["kind"], c["direction"])
            counters[key] = counters.get(key, 0) + 1
            c["order"] = counters[key]
            bkey = (c["kind"], c["direction"], c["body"])
            counters[bkey] = counters.get(bkey, 0) + 1
            c["axial_order"] = counters[bkey]
        else:
            c["order"] = c["harmonic"]

    if n_modes is None:
        need = {("bending", "y", 1), ("bending", "y", 2), ("bending", "z", 1),
                ("bending", "z", 2), ("torsion",), ("axial",), ("breathing",)}
        have: set = set()
        n_modes = 0
        for c in cands:
            n_modes += 1
            have.add((c["kind"],))
            have.add((c["kind"], c["direction"], c["order"]))
            if need <= have and n_modes >= 8:
                break
        # do not split a degenerate pair (cos/sin breathing orientations)
        while n_modes < len(cands) and math.isclose(
            float(cands[n_modes]["w2"]), float(cands[n_modes - 1]["w2"]), rel_tol=1e-9
        ):
            n_modes += 1
    if n_modes < 1 or n_modes > len(cands):
        raise ValueError(f"n_modes must be in 1..{len(cands)}, got {n_modes}")
    sel = cands[:n_modes]
    w2_cut = float(sel[-1]["w2"])
    for (n, orient), w2max in breath_max.items():
        if w2max <= w2_cut:
            raise RuntimeError(
                f"breathing family n={n} {orient}: raise breathing_modes_per_family "
                f"(its highest computed mode is below the cut-off)"
            )
    n_top = max(params.breathing_harmonics, default=None)
    if breath_max and min(c["w2"] for c in cands if c["harmonic"] == n_top) <= w2_cut:
        raise RuntimeError("raise the highest breathing harmonic: it is below the cut-off")

    # mode vectors
    ndof_b = 6 * nn
    beam_vec = np.zeros((ndof_b, n_modes))
    br_vec = np.zeros((2 * nn, n_modes))
    gamma = np.zeros((n_modes, 6))
    for i, c in enumerate(sel):
        if c["src"] == "beam":
            beam_vec[free, i] = v_free[:, c["j"]]
            gamma[i] = gamma_all[c["j"]]
        else:
            br_vec[:, i] = bvecs[c["j"]]

    # FE generalised mass of the exported set (beam block, breathing blocks; cross terms
    # vanish by circumferential orthogonality: n = 1 vs n != 1, different n, cos vs sin)
    gen_fe = beam_vec[free].T @ m_ff @ beam_vec[free]
    groups: dict[tuple[int, str], list[int]] = {}
    for i, c in enumerate(sel):
        if c["src"] == "breathing":
            groups.setdefault((c["harmonic"], c["orientation"]), []).append(i)
    for (n, _), idx in groups.items():
        gen_fe[np.ix_(idx, idx)] = br_vec[:, idx].T @ breath_mass[n] @ br_vec[:, idx]

    # surface sampling
    n_rings, n_around = layout or ring_layout_for(n_nodes)
    mesh = surface_mesh(hull, n_rings, n_around)
    phi_y, phi_z = _element_phis(x_nodes, section)
    shapes = _sample_on_mesh(mesh, x_nodes, phi_y, phi_z, beam_vec, br_vec, sel)

    # deterministic sign: largest nodal component positive
    flat = shapes.reshape(n_modes, -1)
    imax = np.argmax(np.abs(flat), axis=1)
    sign = np.sign(flat[np.arange(n_modes), imax])
    sign[sign == 0] = 1.0
    shapes *= sign[:, None, None]
    beam_vec *= sign[None, :]
    br_vec *= sign[None, :]
    gamma *= sign[:, None]
    gen_fe *= np.outer(sign, sign)

    infos = tuple(_mode_info(c) for c in sel)
    return ReferenceStructure(
        params=params,
        hull=hull,
        budget=budget,
        mesh=mesh,
        node_numbers=mechanical_node_numbers(mesh, seed),
        freqs_hz=np.sqrt(np.maximum([c["w2"] for c in sel], 0.0)) / (2.0 * np.pi),
        shapes=shapes,
        participation=gamma,
        modes=infos,
        x_beam=x_nodes,
        clamped_nodes=clamped,
        k_beam=K,
        m_beam=M,
        free_dofs=free,
        phi_y=phi_y,
        phi_z=phi_z,
        beam_vectors=beam_vec,
        breathing_vectors=br_vec,
        all_beam_omega2=w2_beam,
        all_beam_participation=gamma_all,
        rigid_mass_free=rigid_free,
        generalised_mass_fe=gen_fe,
        stiffness_factor=sla.cho_factor(k_ff),
    )


def _element_phis(
    x_nodes: np.ndarray, section: Callable[[np.ndarray], SectionProperties]
) -> tuple[np.ndarray, np.ndarray]:
    """Element shear parameters (phi_y, phi_z), as `assemble_beam` uses them."""
    L = np.diff(x_nodes)
    mid = section(0.5 * (x_nodes[:-1] + x_nodes[1:]))
    return 12.0 * mid.ei_z / (mid.gas_y * L**2), 12.0 * mid.ei_y / (mid.gas_z * L**2)


def _mode_info(c: dict) -> ModeInfo:
    kind, order = c["kind"], c["order"]
    if kind == "bending":
        plane = "lateral" if c["direction"] == "y" else "vertical"
        label = (f"{_ordinal(order)} bending, {plane} ({c['body']} body, "
                 f"{_ordinal(c['axial_order'])} cantilever mode)")
    elif kind in ("torsion", "axial"):
        label = f"{_ordinal(order)} {kind} ({c['body']} body)"
    else:
        n, m = c["harmonic"], c["axial_order"]
        if n == 0:
            label = ("breathing, n = 0, axial order 1" if m == 1
                     else f"multi-phase breathing, n = 0, axial order {m}")
        else:
            label = f"multi-sided breathing, n = {n} lobes, axial order {m}, {c['orientation']}"
    return ModeInfo(label=label, kind=kind, order=int(order), direction=c["direction"],
                    body=c["body"], source=c["src"], harmonic=int(c["harmonic"]),
                    axial_order=int(c["axial_order"]), orientation=c["orientation"])


def _sample_on_mesh(mesh: SurfaceMesh, x_nodes: np.ndarray, phi_y: np.ndarray,
                    phi_z: np.ndarray, beam_vec: np.ndarray, br_vec: np.ndarray,
                    sel: list[dict]) -> np.ndarray:
    """(m, n, 3) nodal shapes: rigid sections for beam modes, radial field for breathing."""
    xyz = mesh.xyz
    x = np.clip(xyz[:, 0], x_nodes[0], x_nodes[-1])
    dofs, c_disp, _ = beam_interpolation(x_nodes, phi_y, phi_z, x)
    s6 = np.einsum("kri,kim->mkr", c_disp, beam_vec[dofs])  # (m, n, 6)
    arm = xyz.copy()
    arm[:, 0] = 0.0
    u = s6[:, :, :3] + np.cross(s6[:, :, 3:], arm[None, :, :])
    hd, h = hermite_interpolation(x_nodes, x)
    w = np.einsum("ki,kim->mk", h, br_vec[hd])  # (m, n)
    psi = mesh.theta - 0.5 * np.pi
    radial = np.column_stack([np.zeros_like(psi), np.cos(mesh.theta), np.sin(mesh.theta)])
    for i, c in enumerate(sel):
        if c["src"] != "breathing":
            continue
        n = c["harmonic"]
        f = np.ones_like(psi) if n == 0 else (
            np.cos(n * psi) if c["orientation"] == "cos" else np.sin(n * psi))
        u[i] = (w[i] * f)[:, None] * radial
    return u


# --- nodal mass model (what the pipeline can recompute from the manifest) -----------------


def node_areas(mesh: SurfaceMesh) -> np.ndarray:
    """(n,) tributary envelope area of each node (one third of each adjacent triangle), m^2."""
    tri = surface_triangles(mesh)
    p = mesh.xyz[tri]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    out = np.zeros(mesh.n_nodes)
    np.add.at(out, tri.ravel(), np.repeat(area / 3.0, 3))
    return out


def _ring_rigid_fit(mesh: SurfaceMesh, shapes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares rigid motion (U, Theta) of every interior ring: (m, n_rings, 6), ring x."""
    rings = np.arange(1, int(mesh.ring.max()))
    out = np.zeros((shapes.shape[0], len(rings), 6))
    xr = np.zeros(len(rings))
    for i, k in enumerate(rings):
        idx = np.flatnonzero(mesh.ring == k)
        arm = mesh.xyz[idx].copy()
        xr[i] = arm[0, 0]
        arm[:, 0] = 0.0
        a = np.concatenate([np.hstack([np.eye(3), -skew(ai)]) for ai in arm])  # (3k, 6)
        b = shapes[:, idx, :].reshape(shapes.shape[0], -1).T  # (3k, m)
        out[:, i, :] = np.linalg.lstsq(a, b, rcond=None)[0].T
    return out, xr


def nodal_rigid_fields(mesh: SurfaceMesh) -> np.ndarray:
    """(6, n, 3) nodal fields of unit rigid motions about the body origin (X..ROTZ)."""
    out = np.zeros((6, mesh.n_nodes, 3))
    for k in range(3):
        out[k, :, k] = 1.0
        e = np.zeros(3)
        e[k] = 1.0
        out[3 + k] = np.cross(e, mesh.xyz)
    return out


def nodal_inner(
    model: ReferenceStructure,
    a: np.ndarray,
    b: np.ndarray,
    mass_model: dict | None = None,
    *,
    gas_on_nodes: bool = False,
) -> np.ndarray:
    """a^T M_nodal b for nodal fields, with the mass model of the manifest.

    The reference of what the pipeline can do without the FE model:

    - envelope: areal density lumped to the nodes by tributary area (one third
      of each adjacent triangle of `hull.surface_triangles`);
    - section masses (gas + internal structure): density times the ring's
      polygon area times its tributary length (half the distance to each
      neighbouring ring), lumped at the ring centre and moving with the mean
      displacement of the ring's nodes (no rotary inertia, no breathing);
    - concentrated masses: rigid with their hull section at ``attach_x_m``
      (default ``position_m[0]``), the section motion being the least-squares
      rigid motion of the rings (`section_motion_at`).

    Parameters
    ----------
    model : ReferenceStructure
        Supplies the mesh (and, by default, the mass model).
    a, b : (p, n, 3), (q, n, 3) float
        Nodal fields in the body frame (e.g. `ReferenceStructure.shapes`,
        `nodal_rigid_fields`).
    mass_model : dict, optional
        The manifest's ``structure.mass_model``; default `mass_model_dict(model)`.
    gas_on_nodes : bool
        Lump the section masses equally to the ring's nodes instead (the variant
        that gives the gas and internal structure a rotary and a breathing inertia).

    Returns
    -------
    (p, q) float
    """
    mm = mass_model or mass_model_dict(model)
    mesh = model.mesh
    m_env = mm["envelope_areal_density_kg_m2"] * node_areas(mesh)
    out = np.einsum("n,ina,jna->ij", m_env, a, b)
    rho_sec = mm.get("gas_density_kg_m3", 0.0) + mm.get("internal_structure_density_kg_m3", 0.0)
    xr_all = mesh.x_rings
    for k in range(1, len(xr_all) - 1):
        idx = np.flatnonzero(mesh.ring == k)
        yz = mesh.xyz[idx, 1:]
        area = 0.5 * abs(np.dot(yz[:, 0], np.roll(yz[:, 1], -1))
                         - np.dot(yz[:, 1], np.roll(yz[:, 0], -1)))
        ms = rho_sec * area * 0.5 * (xr_all[k - 1] - xr_all[k + 1])
        if gas_on_nodes:
            out += np.einsum("ina,jna->ij", a[:, idx], b[:, idx]) * ms / len(idx)
        else:
            out += ms * a[:, idx].mean(axis=1) @ b[:, idx].mean(axis=1).T
    fit_a, xr = _ring_rigid_fit(mesh, a)
    fit_b, _ = _ring_rigid_fit(mesh, b)
    for c in mm.get("concentrated_masses", []):
        p = np.asarray(c["position_m"], dtype=float)
        xa = float(c.get("attach_x_m", p[0]))
        arm = np.array([p[0] - xa, p[1], p[2]])
        ua, ub = (
            s6[:, :3] + np.cross(s6[:, 3:], arm)
            for s6 in (section_motion_at(fit_a, xr, xa), section_motion_at(fit_b, xr, xa))
        )
        out += c["mass_kg"] * ua @ ub.T
    return out


def nodal_generalised_mass(
    model: ReferenceStructure, mass_model: dict | None = None, *, gas_on_nodes: bool = False
) -> np.ndarray:
    """(m, m) Phi^T M_nodal Phi from the nodal shapes (see `nodal_inner`); ideally the identity."""
    return nodal_inner(model, model.shapes, model.shapes, mass_model, gas_on_nodes=gas_on_nodes)


def nodal_participation(
    model: ReferenceStructure, mass_model: dict | None = None, *, gas_on_nodes: bool = False
) -> np.ndarray:
    """(m, 6) participation factors recomputed from the nodal shapes (see `nodal_inner`)."""
    return nodal_inner(model, model.shapes, nodal_rigid_fields(model.mesh), mass_model,
                       gas_on_nodes=gas_on_nodes)


def section_motion_at(fit: np.ndarray, x_rings: np.ndarray, x: float) -> np.ndarray:
    """Rigid section motion at x from ring fits, robust to the kink a point mass makes.

    A concentrated mass puts a slope discontinuity into the mode shape at its
    own station, so plain linear interpolation between the two bracketing rings
    has an O(h) error. The mean of the two one-sided linear extrapolations (from
    the two rings on each side) is O(h^2) on either side of the kink; at the
    ends of the ring list plain interpolation is used.

    Parameters
    ----------
    fit : (m, r, 6) float
        Rigid motions (U, Theta) of the rings (`_ring_rigid_fit`).
    x_rings : (r,) float
        Ring stations, m, decreasing (nose to tail).
    x : float
        Station, m.

    Returns
    -------
    (m, 6) float
    """
    i = int(np.clip(np.searchsorted(-x_rings, -x) - 1, 0, len(x_rings) - 2))

    def line(a: int, b: int) -> np.ndarray:
        t = (x - x_rings[a]) / (x_rings[b] - x_rings[a])
        return (1 - t) * fit[:, a] + t * fit[:, b]

    est = []
    if i - 1 >= 0:
        est.append(line(i - 1, i))
    if i + 2 < len(x_rings):
        est.append(line(i + 1, i + 2))
    if len(est) < 2:
        return line(i, i + 1)
    return 0.5 * (est[0] + est[1])


# --- Mechanical-like text export -----------------------------------------------------------

def format_mechanical(values: np.ndarray) -> list[str]:
    """Format numbers as Mechanical's text export does.

    Up to 5 significant digits (correctly rounded), trailing zeros stripped
    (the point kept), a signed 3-digit exponent: 2.8549e-002, 3.44e-002,
    -1.2e+001, 1.e+000, 0.e+000. Magnitudes below 1e-99 are written as zero.

    Parameters
    ----------
    values : array_like of float

    Returns
    -------
    list of str
    """
    v = np.asarray(values, dtype=float).ravel()
    if not np.all(np.isfinite(v)):
        raise ValueError("cannot export non-finite values")
    v = np.where(np.abs(v) < 1e-99, 0.0, v)  # also removes negative zero
    if np.any(np.abs(v) >= 1e100):
        raise ValueError("values of 1e100 or more are not supported")
    text = "\n".join([f"{x:.4e}" for x in v.tolist()])
    # '%.4e' mantissas are d.dddd: remove trailing zeros, longest run first
    for run in ("0000e", "000e", "00e", "0e"):
        text = text.replace(run, "e")
    text = text.replace("e+", "e+0").replace("e-", "e-0")  # 2-digit -> 3-digit exponent
    return text.split("\n") if len(v) else []


def format_frequency(f: float) -> str:
    """Frequency as in Mechanical's tabular data (5 significant digits, plain decimal)."""
    return f"{float(f):.5g}" if 1e-4 <= abs(f) < 1e5 else format_mechanical([f])[0]


def mechanical_node_numbers(mesh: SurfaceMesh, seed: int) -> np.ndarray:
    """Seeded Mechanical-like node numbers for the mesh nodes (mesh order).

    Numbers start at an offset, increase with small gaps (nodes of other bodies
    interleaved) and follow a mesher-like order: the rings are grouped into a
    few faces visited in shuffled order, each ring from a random start angle and
    direction. Rows sorted by node number are therefore not in geometric order.

    Parameters
    ----------
    mesh : SurfaceMesh
    seed : int

    Returns
    -------
    (n,) int
        Unique positive node numbers.
    """
    rng = np.random.default_rng(seed)
    n_ring = int(mesh.ring.max()) + 1
    cuts = np.sort(rng.choice(np.arange(1, n_ring), size=min(5, n_ring - 1), replace=False))
    faces = np.split(np.arange(n_ring), cuts)
    rng.shuffle(faces)
    visit: list[int] = []
    for face in faces:
        rings = face if rng.random() < 0.5 else face[::-1]
        for k in rings:
            idx = np.flatnonzero(mesh.ring == k)
            idx = np.roll(idx, -int(rng.integers(len(idx))))
            visit.extend(idx if rng.random() < 0.5 else idx[::-1])
    gaps = np.where(rng.random(mesh.n_nodes) < 0.8, 1, rng.integers(2, 7, mesh.n_nodes))
    big = rng.random(mesh.n_nodes) < 0.002
    gaps = gaps + big * rng.integers(50, 900, mesh.n_nodes)
    numbers = int(rng.integers(1000, 60000)) + np.cumsum(gaps)
    out = np.empty(mesh.n_nodes, dtype=np.int64)
    out[np.asarray(visit)] = numbers
    return out


def _write_crlf(path: pathlib.Path, lines: list[str]) -> None:
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode("ascii"))


def mode_file_name(mode_number: int, direction: str) -> str:
    """Relative path of a mode's directional export, e.g. ``mechanical/mode_01_x.txt``."""
    return f"mechanical/mode_{mode_number:02d}_{direction}.txt"


def default_shape_modes(model: ReferenceStructure) -> list[int]:
    """0-based modes whose deformation is exported by default.

    The first eight modes (both bending planes, torsion, axial) plus the
    lowest breathing mode and any mode degenerate with it, as a Mechanical
    user exports the results of the modes they want to look at; the frequency
    and participation tables list every computed mode.
    """
    sel = list(range(min(8, model.n_modes)))
    br = [i for i, m in enumerate(model.modes) if m.kind == "breathing"]
    if br:
        f0 = model.freqs_hz[br[0]]
        sel += [i for i in br if math.isclose(model.freqs_hz[i], f0, rel_tol=1e-9)]
    return sorted(set(sel))


def write_mechanical(model: ReferenceStructure, out_dir: pathlib.Path,
                     shape_modes: list[int] | None = None) -> list[pathlib.Path]:
    """Write frequencies, participation factors and per-direction mode files.

    Parameters
    ----------
    model : ReferenceStructure
    out_dir : pathlib.Path
        Dataset folder; files go to ``out_dir / "mechanical"``.
    shape_modes : list of int, optional
        0-based modes whose deformation files are written (default
        `default_shape_modes`); frequencies and participation list all modes.

    Returns
    -------
    list of pathlib.Path
        The written files.
    """
    mech = pathlib.Path(out_dir) / "mechanical"
    mech.mkdir(parents=True, exist_ok=True)
    written = []
    order = np.argsort(model.node_numbers, kind="stable")
    nums = model.node_numbers[order]
    xyz = model.mesh.xyz[order]
    xyz = np.where(np.abs(xyz) < 1e-9 * np.abs(xyz).max(), 0.0, xyz)  # cos(pi/2) round-off
    coords = [format_mechanical(xyz[:, k]) for k in range(3)]
    prefix = [f"{n}\t{x}\t{y}\t{z}\t" for n, x, y, z in zip(nums.tolist(), *coords, strict=True)]
    if shape_modes is None:
        shape_modes = default_shape_modes(model)
    for i in shape_modes:
        for k, d in enumerate("xyz"):
            vals = format_mechanical(model.shapes[i, order, k])
            path = pathlib.Path(out_dir) / mode_file_name(i + 1, d)
            _write_crlf(path, [MODE_FILE_HEADER] + [p + v for p, v in zip(prefix, vals,
                                                                          strict=True)])
            written.append(path)
    freq_lines = ["Mode\tFrequency [Hz]"] + [
        f"{i + 1}\t{format_frequency(f)}" for i, f in enumerate(model.freqs_hz)
    ]
    _write_crlf(mech / "frequencies.txt", freq_lines)
    written.append(mech / "frequencies.txt")
    part = format_mechanical(model.participation)
    part_lines = ["Mode\tFrequency [Hz]\t" + "\t".join(PARTICIPATION_COLUMNS)]
    for i, f in enumerate(model.freqs_hz):
        part_lines.append("\t".join([str(i + 1), format_frequency(f)] + part[6 * i : 6 * i + 6]))
    _write_crlf(mech / "participation.txt", part_lines)
    written.append(mech / "participation.txt")
    return written


def mass_model_dict(model: ReferenceStructure) -> dict:
    """The manifest's ``structure.mass_model`` for this model (plain, YAML-safe)."""
    b = model.budget
    return {
        "envelope_areal_density_kg_m2": float(model.params.areal_density_kg_m2),
        "gas_density_kg_m3": float(model.params.gas_density_kg_m3),
        "internal_structure_density_kg_m3": float(b.internal_structure_density_kg_m3),
        "concentrated_masses": [
            {"name": m.name, "mass_kg": float(m.mass_kg),
             "position_m": [float(v) for v in m.position_m],
             "attach_x_m": float(m.position_m[0])}
            for m in b.masses
        ],
    }


def monitor_points(hull: Hull) -> list[dict]:
    """Monitor points: nose tip, tail tip and the top of the maximum-diameter section (m)."""
    return [
        {"name": "nose", "column": "disp-nose", "position_m": [float(hull.x_nose_m), 0.0, 0.0]},
        {"name": "tail", "column": "disp-tail", "position_m": [float(hull.x_tail_m), 0.0, 0.0]},
        {"name": "max_diameter", "column": "disp-maxdiam",
         "position_m": [float(hull.x_max_diameter_m), 0.0, -float(hull.radius_m)]},
    ]


def manifest_fragment(model: ReferenceStructure, shape_modes: list[int] | None = None) -> dict:
    """``{"structure": ..., "monitors": ...}`` of the manifest (docs/dataset_format.md).

    Only the modes with exported deformation files (``shape_modes``, 0-based,
    default `default_shape_modes`) are listed under ``modes``.
    """
    if shape_modes is None:
        shape_modes = default_shape_modes(model)
    modes = []
    for i in shape_modes:
        info = model.modes[i]
        modes.append({
            "mode": i + 1,
            "label": info.label,
            "kind": info.kind,
            "order": int(info.order),
            "direction": info.direction,
            "files": {d: mode_file_name(i + 1, d) for d in "xyz"},
        })
    structure = {
        "to_body": {"rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                    "origin_m": [0.0, 0.0, 0.0]},
        "frequencies_file": "mechanical/frequencies.txt",
        "participation_file": "mechanical/participation.txt",
        "units": {"length": "m", "mass": "kg"},
        "mass_model": mass_model_dict(model),
        "modes": modes,
    }
    return {"structure": structure, "monitors": monitor_points(model.hull)}


def generate_structure(
    out_dir: pathlib.Path, n_nodes: int = 2000, n_modes: int | None = None, seed: int = 20260313,
    shape_modes: list[int] | None = None,
) -> dict:
    """Generate the structural files of the reference dataset.

    Parameters
    ----------
    out_dir : pathlib.Path
        Dataset folder (``data/raw/<dataset>``); writes ``out_dir/mechanical/*``.
    n_nodes : int
        Target surface-mesh node count (31664 is the paper's mesh size).
    n_modes : int, optional
        Modes to export; default as in `build_model`.
    seed : int
        Seed of the node numbering.
    shape_modes : list of int, optional
        0-based modes whose deformation files are written.

    Returns
    -------
    dict
        Manifest fragment with keys ``structure`` and ``monitors`` (plain
        str/int/float/list/dict).
    """
    model = build_model(n_nodes=n_nodes, n_modes=n_modes, seed=seed)
    write_mechanical(model, pathlib.Path(out_dir), shape_modes)
    return manifest_fragment(model, shape_modes)
