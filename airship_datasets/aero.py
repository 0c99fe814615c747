"""Aerodynamic half of the reference FSI dataset generator (paper §2.3, Figs. 4-5).

The paper's Fluent/Mechanical FSI runs are private. This module is their
stand-in: a documented semi-empirical hull-plus-fins model gives the steady
aeroelastic coefficients (THE TRUTH the pipeline's fit stage must recover),
and synthetic FSI convergence histories around them are written in Fluent's
report-file format, one file per flight condition, together with the
monitor-point deformation histories. See docs/reference_aero.md for the
equations, parameter values and sources.

Model summary
-------------
- Hull: slender-body potential (Munk) normal force from the equivalent
  prolate spheroid's Lamb inertia coefficients (k2 - k1), integrated strip by
  strip from the nose to the fin leading edge (Jones & DeLaurier 1983; Li &
  Nahon 2007), plus Allen & Perkins viscous cross-flow (efficiency eta, cross-
  flow drag coefficient C_dc) over the whole hull, plus axial drag CD0
  (Hoerner). Combined incidence by the cross-flow-plane decomposition.
- Fins: cruciform (+) tail, four trapezoidal fins; each fin's normal force
  from its own incidence in its own normal plane (Helmbold lift slope, fin
  efficiency, Hoerner cross-flow term). The ventral fin is clipped (shorter
  span), the only up-down asymmetry and the source of the rolling moment.
- Deformation: static aeroelastic equilibrium. The distributed load bends
  the hull (a structural callable, default a cantilever clamped at the
  gondola); each strip and fin then sees its local incidence, rotated by the
  local bending slope. Solved by fixed-point iteration, so the coefficients
  depend on the dynamic pressure.

Frames and conventions (MODEL.md §2-3): body frame x forward, y starboard,
z down, origin at the centre of volume. Forces q S_ref [cx, cy, cz], moments
q S_ref l_ref [cl, cm, cn] about the origin, S_ref = Vol^(2/3),
l_ref = Vol^(1/3), Vol = 5219 m^3 (the paper's volume, not the hull
geometry's). alpha = atan2(w, u), beta = asin(v / V).
"""

from __future__ import annotations

import itertools
import math
import pathlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .hull import Hull

# --------------------------------------------------------------------------------------------
# Constants (MODEL.md §1, ISA at 20 km)
# --------------------------------------------------------------------------------------------

VOLUME_M3 = 5219.0
"""Paper's envelope volume, m^3 (MODEL.md §1); defines S_ref and l_ref only."""
S_REF_M2 = VOLUME_M3 ** (2.0 / 3.0)
"""Reference area Vol^(2/3), m^2 (about 300.9)."""
L_REF_M = VOLUME_M3 ** (1.0 / 3.0)
"""Reference length Vol^(1/3), m (about 17.35)."""
RHO_KG_M3 = 0.08891
"""ISA density at 20 km, kg/m^3."""
TEMPERATURE_K = 216.65
"""ISA temperature at 20 km, K."""
TIME_STEP_S = 0.02
"""FSI coupling step, s (paper §2.2)."""
N_STEPS = 120
"""Coupling steps per FSI run (paper §2.3); files hold steps 0..N_STEPS."""
COEFFICIENTS = ("cx", "cy", "cz", "cl", "cm", "cn")
"""Coefficient names, in file column order."""
ODD_IN_BETA = ("cy", "cl", "cn")
"""Coefficients that change sign with beta (lateral symmetry, MODEL.md §6)."""
MONITOR_COLUMNS = ("disp-nose", "disp-tail", "disp-maxdiam")
"""Default monitor columns of the deformation files."""

StaticDeflection = Callable[[np.ndarray, np.ndarray, float], np.ndarray]
"""``static_deflection(points_xyz (k, 3) m, force_body (3,) N, x_cp m) -> (k, 3) m``.

Static displacement (body frame) of the points under one force acting on the
hull axis at body x = ``x_cp``. Must be linear in ``force_body``: this module
superposes it over the distributed load.
"""


def sutherland_viscosity(temperature_K: float) -> float:
    """Dynamic viscosity of air by Sutherland's law, Pa s (about 1.4216e-5 at 216.65 K)."""
    return 1.458e-6 * temperature_K**1.5 / (temperature_K + 110.4)


def turbulent_skin_friction(reynolds: float | np.ndarray) -> float | np.ndarray:
    """Prandtl-Schlichting flat-plate turbulent skin friction, 0.455 / (log10 Re)^2.58."""
    return 0.455 / np.log10(reynolds) ** 2.58


def lamb_k_factors(fineness_ratio: float) -> tuple[float, float, float]:
    """Lamb's inertia coefficients of a prolate spheroid.

    Parameters
    ----------
    fineness_ratio : float
        Length over diameter a / b (> 1).

    Returns
    -------
    k1, k2, k_prime : float
        Axial, transverse and rotational added-mass coefficients (Lamb,
        Hydrodynamics §373; Munk 1924): added mass k1 rho Vol along the axis,
        k2 rho Vol across it, added inertia k' I_fluid about a transverse axis.
        For a / b = 5: 0.0591, 0.8943, 0.6999.
    """
    if fineness_ratio <= 1.0:
        raise ValueError(f"a prolate spheroid needs a / b > 1, got {fineness_ratio}")
    e = math.sqrt(1.0 - fineness_ratio**-2)
    log = math.log((1.0 + e) / (1.0 - e))
    a0 = 2.0 * (1.0 - e**2) / e**3 * (0.5 * log - e)
    b0 = 1.0 / e**2 - (1.0 - e**2) / (2.0 * e**3) * log
    k1 = a0 / (2.0 - a0)
    k2 = b0 / (2.0 - b0)
    kp = e**4 * (b0 - a0) / ((2.0 - e**2) * (2.0 * e**2 - (2.0 - e**2) * (b0 - a0)))
    return k1, k2, kp


# --------------------------------------------------------------------------------------------
# Geometry and parameters
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Fin:
    """One trapezoidal tail fin (flat plate), root on the hull surface.

    Attributes
    ----------
    name : str
        Label (upper, starboard, lower, port).
    span_direction : tuple of 3 float
        Unit vector (body frame, in the y-z plane) from the hull axis to the tip.
    root_chord_m, tip_chord_m : float
        Chords at the root and the tip, m.
    span_m : float
        Exposed span, root (hull surface) to tip, m.
    x_root_le_m : float
        Body x of the root leading edge, m.
    tip_le_offset_m : float
        Aft offset of the tip leading edge from the root leading edge, m.
    """

    name: str
    span_direction: tuple[float, float, float]
    root_chord_m: float = 6.0
    tip_chord_m: float = 3.0
    span_m: float = 4.0
    x_root_le_m: float = -16.5
    tip_le_offset_m: float = 2.0

    @property
    def area_m2(self) -> float:
        """Planform area, m^2."""
        return 0.5 * (self.root_chord_m + self.tip_chord_m) * self.span_m

    @property
    def aspect_ratio(self) -> float:
        """Aspect ratio of the fin joined to its mirror image, (2 b)^2 / (2 S)."""
        return 2.0 * self.span_m**2 / self.area_m2

    @property
    def taper(self) -> float:
        return self.tip_chord_m / self.root_chord_m

    @property
    def mac_m(self) -> float:
        """Mean aerodynamic chord, m."""
        lam = self.taper
        return 2.0 / 3.0 * self.root_chord_m * (1.0 + lam + lam**2) / (1.0 + lam)

    @property
    def mac_span_position_m(self) -> float:
        """Spanwise distance of the mean aerodynamic chord from the root, m."""
        lam = self.taper
        return self.span_m / 3.0 * (1.0 + 2.0 * lam) / (1.0 + lam)

    @property
    def x_ac_m(self) -> float:
        """Body x of the aerodynamic centre (quarter chord of the MAC), m."""
        x_le = self.x_root_le_m - self.tip_le_offset_m * self.mac_span_position_m / self.span_m
        return x_le - 0.25 * self.mac_m

    @property
    def half_chord_sweep_tan(self) -> float:
        """Tangent of the mid-chord sweep angle (positive swept back)."""
        return (self.tip_le_offset_m + 0.5 * (self.tip_chord_m - self.root_chord_m)) / self.span_m

    @property
    def lift_slope_per_rad(self) -> float:
        """Helmbold-DATCOM low-aspect-ratio lift slope, per rad (2-D slope 2 pi).

        a = 2 pi A / (2 + sqrt(A^2 (1 + tan^2 Lambda_c/2) + 4)).
        """
        ar = self.aspect_ratio
        return 2.0 * math.pi * ar / (2.0 + math.sqrt(ar**2 * (1.0 + self.half_chord_sweep_tan**2)
                                                      + 4.0))

    def normal(self) -> np.ndarray:
        """Unit normal of the fin plane, x_body cross span_direction."""
        return np.cross([1.0, 0.0, 0.0], np.asarray(self.span_direction, dtype=float))


def default_fins() -> tuple[Fin, ...]:
    """The reference cruciform (+) tail.

    Upper, starboard and port fins: root chord 6 m, tip chord 3 m, span 4 m,
    18 m^2, aspect ratio 1.78 (of a pair), root leading edge at x = -16.5 m,
    aerodynamic centre at x = -18.56 m. The ventral fin is clipped to a 3 m span
    (same leading and trailing edges; tip chord 3.75 m, 14.6 m^2) for ground
    clearance: the only up-down asymmetry of the vehicle, and the source of its
    rolling moment in sideslip.
    """
    return (
        Fin("upper", (0.0, 0.0, -1.0)),
        Fin("starboard", (0.0, 1.0, 0.0)),
        Fin("lower", (0.0, 0.0, 1.0), tip_chord_m=3.75, span_m=3.0, tip_le_offset_m=1.5),
        Fin("port", (0.0, -1.0, 0.0)),
    )


@dataclass(frozen=True)
class AeroParams:
    """Parameters of the semi-empirical steady model (docs/reference_aero.md).

    Attributes
    ----------
    hull : Hull
        Hull geometry (airship_datasets.hull).
    volume_m3 : float
        Volume defining S_ref = Vol^(2/3) and l_ref = Vol^(1/3), m^3.
    density_kg_m3, temperature_kelvin : float
        Atmosphere (ISA, 20 km).
    reynolds_speed_m_s : float or None
        Speed at which the Reynolds number for CD0 is evaluated, m/s; None: the
        flight speed (CD0 then falls with V as the skin friction does).
    min_reynolds : float
        Floor of the hull Reynolds number in the skin-friction law (keeps CD0
        finite as V -> 0).
    cd0 : float or None
        Axial (zero-lift) drag coefficient on S_ref; None: Hoerner's estimate
        for hull and fins (turbulent skin friction).
    hull_efficiency : float
        eta_k, factor on the hull's potential (Munk) normal force.
    potential_cutoff_x_m : float or None
        Body x where the hull's potential flow ends (Jones & DeLaurier's
        l_h0), m; None integrates the potential term over the whole hull.
    crossflow_cd : float
        Cross-flow drag coefficient of the hull sections, C_dc (subcritical
        circular cylinder).
    crossflow_efficiency : float
        Allen & Perkins cross-flow efficiency eta for a fineness ratio of 5.
    fins : tuple of Fin
        Tail fins; empty for the hull alone.
    fin_efficiency : float
        eta_f, effectiveness of the fins in the hull's flow field.
    fin_crossflow_cd : float
        Cross-flow (non-linear) normal-force coefficient of the fins.
    fin_thickness_ratio : float
        Fin section thickness/chord (profile drag only).
    n_strips : int
        Number of hull strips for the load integration.
    """

    hull: Hull = field(default_factory=Hull)
    volume_m3: float = VOLUME_M3
    density_kg_m3: float = RHO_KG_M3
    temperature_kelvin: float = TEMPERATURE_K
    reynolds_speed_m_s: float | None = None
    min_reynolds: float = 1.0e5
    cd0: float | None = None
    hull_efficiency: float = 1.0
    potential_cutoff_x_m: float | None = -16.5
    crossflow_cd: float = 1.2
    crossflow_efficiency: float = 0.63
    fins: tuple[Fin, ...] = field(default_factory=default_fins)
    fin_efficiency: float = 0.60
    fin_crossflow_cd: float = 1.2
    fin_thickness_ratio: float = 0.10
    n_strips: int = 48

    @property
    def s_ref_m2(self) -> float:
        return self.volume_m3 ** (2.0 / 3.0)

    @property
    def l_ref_m(self) -> float:
        return self.volume_m3 ** (1.0 / 3.0)

    @property
    def k_factors(self) -> tuple[float, float, float]:
        """Lamb's (k1, k2, k') of the spheroid with the hull's length and diameter."""
        return lamb_k_factors(self.hull.length_m / (2.0 * self.hull.radius_m))

    @property
    def viscosity_Pa_s(self) -> float:
        return sutherland_viscosity(self.temperature_kelvin)

    def cd0_breakdown(self, V: float | np.ndarray = 10.0) -> dict[str, float | np.ndarray]:
        """Hoerner's axial drag estimate on S_ref at airspeed V (m/s): hull, fins, total.

        Hull: C_f(Re_L) (1 + 1.5 (D/L)^1.5 + 7 (D/L)^3) S_wet / S_ref; fins:
        C_f(Re_mac) (1 + 2 t/c + 60 (t/c)^4) 2 S_f / S_ref (Hoerner, Fluid-Dynamic
        Drag, ch. 6), C_f the turbulent flat-plate law. Re at
        ``reynolds_speed_m_s`` if set, else at V. A given ``cd0`` is returned as is.
        """
        if self.cd0 is not None:
            c = np.full(np.shape(V), self.cd0) if np.ndim(V) else self.cd0
            return {"hull": c, "fins": 0.0 * c, "total": c}
        v = np.asarray(V if self.reynolds_speed_m_s is None else self.reynolds_speed_m_s,
                       dtype=float)
        v = np.broadcast_to(v, np.shape(V))
        rho, mu = self.density_kg_m3, self.viscosity_Pa_s
        h = self.hull
        d_l = 2.0 * h.radius_m / h.length_m
        re_per_m = np.maximum(rho * v / mu, self.min_reynolds / h.length_m)
        cf = turbulent_skin_friction
        s_wet = _hull_geometry(h, self.n_strips, self.potential_cutoff_x_m)["s_wet"].sum()
        cd_hull = (cf(re_per_m * h.length_m) * (1.0 + 1.5 * d_l**1.5 + 7.0 * d_l**3)
                   * s_wet / self.s_ref_m2)
        tc = self.fin_thickness_ratio
        cd_fins = sum(cf(re_per_m * f.mac_m) * (1.0 + 2.0 * tc + 60.0 * tc**4)
                      * 2.0 * f.area_m2 / self.s_ref_m2 for f in self.fins) + 0.0 * cd_hull
        out = {"hull": cd_hull, "fins": cd_fins, "total": cd_hull + cd_fins}
        if np.ndim(V) == 0:
            return {k: float(x) for k, x in out.items()}
        return out


@dataclass(frozen=True)
class CantileverDeflection:
    """Default static structure: a uniform Euler-Bernoulli beam on the hull axis.

    The beam is clamped at the gondola (body x = ``x_clamp_m``) through an
    elastic rotational support. A transverse force component P at signed
    distance d = x_cp - x_clamp from the clamp moves a point at signed distance
    s by (closed form, e.g. Roark, Table 8.1 case 1a)::

        w(s) = P d s / k_theta                                  (support rotation)
             + P s^2 (3|d| - |s|) / (6 EI)       if s d > 0 and |s| <= |d|
             + P d^2 (3|s| - |d|) / (6 EI)       if s d > 0 and |s| >  |d|

    (only the loaded side bends; the other side follows the support's rigid
    rotation). Off-axis points follow the section rotation (plane sections):
    u_x = theta_y z - theta_z y with theta_y = -dw_z/dx, theta_z = dw_y/dx. Axial
    force components cause no displacement.

    Attributes
    ----------
    x_clamp_m : float
        Body x of the clamp (gondola), m.
    bending_stiffness_nm2 : float
        Effective EI of the pressure-stabilised envelope beam, N m^2.
    support_stiffness_nm_per_rad : float
        Rotational stiffness of the gondola support, N m / rad.
    """

    x_clamp_m: float = 0.0
    bending_stiffness_nm2: float = 1.0e7
    support_stiffness_nm_per_rad: float = 1.5e8

    def _axis(self, s: np.ndarray, d: float, p: float) -> tuple[np.ndarray, np.ndarray]:
        """Transverse displacement and slope along the axis for force p at d."""
        ei, kt = self.bending_stiffness_nm2, self.support_stiffness_nm_per_rad
        w = p * d * s / kt
        dw = np.full_like(s, p * d / kt)
        a = abs(d)
        same = s * d > 0.0
        sig = np.abs(s)
        sgn = np.sign(s)
        inner = same & (sig <= a)
        outer = same & (sig > a)
        w = w + np.where(inner, p * sig**2 * (3.0 * a - sig) / (6.0 * ei), 0.0)
        w = w + np.where(outer, p * a**2 * (3.0 * sig - a) / (6.0 * ei), 0.0)
        dw = dw + np.where(inner, sgn * p * (2.0 * a * sig - sig**2) / (2.0 * ei), 0.0)
        dw = dw + np.where(outer, sgn * p * a**2 / (2.0 * ei), 0.0)
        return w, dw

    def __call__(self, points_xyz: np.ndarray, force_body: np.ndarray,
                 x_cp: float) -> np.ndarray:
        """Displacement (k, 3), m, of body-frame points (k, 3), m, under force (3,), N, at x_cp."""
        pts = np.atleast_2d(np.asarray(points_xyz, dtype=float))
        f = np.asarray(force_body, dtype=float)
        s = pts[:, 0] - self.x_clamp_m
        d = float(x_cp) - self.x_clamp_m
        wy, dwy = self._axis(s, d, f[1])
        wz, dwz = self._axis(s, d, f[2])
        theta_y, theta_z = -dwz, dwy
        ux = theta_y * pts[:, 2] - theta_z * pts[:, 1]
        return np.column_stack([ux, wy, wz])


def zero_deflection(points_xyz: np.ndarray, force_body: np.ndarray, x_cp: float) -> np.ndarray:
    """A rigid structure: zero displacement (k, 3) for any load (the rigid-hull model)."""
    return np.zeros_like(np.atleast_2d(np.asarray(points_xyz, dtype=float)))


# --------------------------------------------------------------------------------------------
# Hull strips
# --------------------------------------------------------------------------------------------

_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)


def _strip_edges(hull: Hull, n: int, cutoff: float | None) -> np.ndarray:
    """Strip edges from tail to nose, cosine-clustered, breaking at the max diameter and cutoff."""
    breaks = [hull.x_tail_m, hull.x_max_diameter_m, hull.x_nose_m]
    if cutoff is not None and hull.x_tail_m < cutoff < hull.x_nose_m:
        breaks.append(cutoff)
    breaks = sorted(set(breaks))
    edges = [breaks[0]]
    length = hull.x_nose_m - hull.x_tail_m
    for lo, hi in itertools.pairwise(breaks):
        m = max(2, int(round(n * (hi - lo) / length)))
        u = np.linspace(0.0, np.pi, m + 1)[1:]
        edges.extend(lo + (hi - lo) * 0.5 * (1.0 - np.cos(u)))
    return np.asarray(edges)


def _hull_geometry(hull: Hull, n: int, cutoff: float | None) -> dict[str, np.ndarray]:
    """Per-strip integrals of the hull (strips tail to nose).

    Returns dA (potential-force weight, A(x_lo) - A(x_hi) = int dA/dxi dxi with
    xi aft), W (int dA/dxi x dxi), J1 (int 2 r dx), J2 (int 2 r x dx), s_wet
    (int 2 pi r sqrt(1 + r'^2) dx), edges, mid and the potential mask.
    """
    edges = _strip_edges(hull, n, cutoff)
    lo, hi = edges[:-1], edges[1:]
    half = 0.5 * (hi - lo)
    xq = 0.5 * (hi + lo)[:, None] + half[:, None] * _GL_X[None, :]
    wq = half[:, None] * _GL_W[None, :]
    area = hull.section_area
    r = hull.radius(xq)
    s = xq - hull.x_max_diameter_m
    a = np.where(s >= 0.0, hull.nose_semi_axis_m, hull.tail_semi_axis_m)
    r_dr = -(hull.radius_m**2) * s / a**2  # r r', finite at the tips
    d_area = area(lo) - area(hi)
    # int_xi dA/dxi x dxi = -int_lo^hi A' x dx = -[A x]_lo^hi + int_lo^hi A dx
    w_mom = -(area(hi) * hi - area(lo) * lo) + (area(xq) * wq).sum(axis=1)
    j1 = (2.0 * r * wq).sum(axis=1)
    j2 = (2.0 * r * xq * wq).sum(axis=1)
    s_wet = (2.0 * np.pi * np.sqrt(r**2 + r_dr**2) * wq).sum(axis=1)
    mid = 0.5 * (lo + hi)
    potential = np.ones_like(mid, dtype=bool) if cutoff is None else mid > cutoff
    return {"edges": edges, "mid": mid, "dA": d_area, "W": w_mom, "J1": j1, "J2": j2,
            "s_wet": s_wet, "potential": potential}


# --------------------------------------------------------------------------------------------
# Rotations
# --------------------------------------------------------------------------------------------


def _rotate(vec: np.ndarray, rotvec: np.ndarray) -> np.ndarray:
    """Rotate vectors (..., 3) by rotation vectors (..., 3) (Rodrigues), exact at zero angle."""
    th2 = np.sum(rotvec * rotvec, axis=-1, keepdims=True)
    th = np.sqrt(th2)
    small = th < 1e-6
    safe = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(safe)) / np.where(small, 1.0, th2))
    c1 = np.cross(rotvec, vec)
    return vec + a * c1 + b * np.cross(rotvec, c1)


# --------------------------------------------------------------------------------------------
# Aeroelastic model
# --------------------------------------------------------------------------------------------

_PROBE_N = 1000.0
_SLOPE_STEP_M = 0.5


class AeroelasticModel:
    """Steady aeroelastic hull-plus-fins model for one structure.

    Builds the influence of unit loads at the strip edges on the hull's
    section displacements and rotations once (linear superposition of the
    structural callable), then solves the static aeroelastic equilibrium for
    any set of flight conditions.

    Parameters
    ----------
    static_deflection : callable or None
        ``(points (k, 3) m, force (3,) N, x_cp m) -> (k, 3) m``, body frame,
        linear in the force; None: ``CantileverDeflection()``.
    params : AeroParams or None
        Model parameters; None: ``AeroParams()``.
    monitor_points : mapping of str to 3-tuple, or None
        Body-frame points (m) whose displacement is also computed.
    """

    def __init__(self, static_deflection: StaticDeflection | None = None,
                 params: AeroParams | None = None,
                 monitor_points: Mapping[str, Sequence[float]] | None = None) -> None:
        self.params = params or AeroParams()
        self.static_deflection = static_deflection or CantileverDeflection()
        self.monitor_names = tuple(monitor_points or {})
        self.monitor_xyz = (np.asarray([monitor_points[k] for k in self.monitor_names],
                                       dtype=float).reshape(-1, 3)
                            if monitor_points else np.zeros((0, 3)))
        p = self.params
        self.geom = _hull_geometry(p.hull, p.n_strips, p.potential_cutoff_x_m)
        k1, k2, _ = p.k_factors
        self.k21 = k2 - k1
        self.wet_fraction = self.geom["s_wet"] / self.geom["s_wet"].sum()
        g = self.geom
        with np.errstate(invalid="ignore", divide="ignore"):
            self.x_pot = np.where(np.abs(g["dA"]) > 0.0, g["W"] / g["dA"], g["mid"])
            self.x_visc = np.where(g["J1"] > 0.0, g["J2"] / g["J1"], g["mid"])
        fins = p.fins
        self.fin_x = np.array([f.x_ac_m for f in fins], dtype=float)
        self.fin_span = np.array([f.span_direction for f in fins], dtype=float).reshape(-1, 3)
        self.fin_normal = np.array([f.normal() for f in fins], dtype=float).reshape(-1, 3)
        self.fin_arm = np.array([float(p.hull.radius(f.x_ac_m)) + f.mac_span_position_m
                                 for f in fins], dtype=float)
        self.fin_area = np.array([f.area_m2 for f in fins], dtype=float)
        self.fin_slope = np.array([f.lift_slope_per_rad for f in fins], dtype=float)
        self._build_influence()

    # ---- structure ------------------------------------------------------------------------

    def _stations(self) -> np.ndarray:
        """Stations (strip mids, then fins) whose displacement and rotation feed back."""
        return np.concatenate([self.geom["mid"], self.fin_x])

    def _build_influence(self) -> None:
        h = self.params.hull
        st = self._stations()
        lo = np.maximum(st - _SLOPE_STEP_M, h.x_tail_m)
        hi = np.minimum(st + _SLOPE_STEP_M, h.x_nose_m)
        xs = np.concatenate([st, lo, hi])
        r = h.radius(xs)
        # four surface points per station; their mean is the section (axis) displacement
        ring = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
        pts = (np.repeat(xs, 4)[:, None] * np.array([1.0, 0.0, 0.0])
               + np.tile(ring, (xs.size, 1)) * np.repeat(r, 4)[:, None])
        pts_all = np.vstack([pts, self.monitor_xyz])
        nodes = self.geom["edges"]
        n_st = st.size
        g_sec = np.zeros((nodes.size, 3, 3 * n_st, 3))
        g_mon = np.zeros((nodes.size, 3, self.monitor_xyz.shape[0], 3))
        for j, xj in enumerate(nodes):
            for d in range(3):
                f = np.zeros(3)
                f[d] = _PROBE_N
                u = np.asarray(self.static_deflection(pts_all.copy(), f, float(xj)),
                               dtype=float).reshape(-1, 3) / _PROBE_N
                if not np.all(np.isfinite(u)):
                    raise ValueError("static_deflection returned non-finite displacements "
                                     f"for a unit load at x = {xj:.3f} m")
                g_sec[j, d] = u[: 4 * 3 * n_st].reshape(3 * n_st, 4, 3).mean(axis=1)
                g_mon[j, d] = u[4 * 3 * n_st:]
        # lateral symmetry by contract: sections on the symmetry plane do not couple the
        # lateral (y) and longitudinal (x, z) problems
        g_sec[:, 1, :, 0] = 0.0
        g_sec[:, 1, :, 2] = 0.0
        g_sec[:, 0, :, 1] = 0.0
        g_sec[:, 2, :, 1] = 0.0
        self._g_sec = g_sec
        self._g_mon = g_mon
        self._dx = hi - lo
        self._n_st = n_st

    def _section_state(self, node_loads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Displacement (n, n_st, 3) m and rotation vector (n, n_st, 3) rad of the stations."""
        u = np.einsum("njd,jdsk->nsk", node_loads, self._g_sec)
        n = self._n_st
        disp, u_lo, u_hi = u[:, :n], u[:, n:2 * n], u[:, 2 * n:]
        slope = (u_hi - u_lo) / self._dx[None, :, None]
        rot = np.zeros_like(disp)
        rot[..., 1] = -slope[..., 2]
        rot[..., 2] = slope[..., 1]
        return disp, rot

    def divergence_q_pa(self, V: float = 10.0, n_iter: int = 200, rtol: float = 1e-6) -> float:
        """Static aeroelastic divergence pressure of this structure, Pa.

        The equilibrium :meth:`solve` iterates is x = q T(x) (x the stations'
        displacements and rotations, T the loads per unit q fed through the structure);
        it diverges where q times the spectral radius of T's linearisation about the
        undeformed hull at zero incidence reaches 1: q_D = 1 / rho(dT/dx), found by power
        iteration on a small finite-difference perturbation (the Munk moment is linear in
        the incidence there; the viscous cross-flow, quadratic, does not contribute). V
        only sets the axial drag's Reynolds number.
        """
        n = self._n_st
        direction = np.array([[1.0, 0.0, 0.0]])
        cd0 = np.asarray(self.params.cd0_breakdown(np.array([float(V)]))["total"],
                         dtype=float).reshape(1)
        zero = np.zeros((1, n, 3))

        def t(disp, rot):
            return self._section_state(self._loads(direction, cd0, disp, rot)[2])

        d0, r0 = t(zero, zero)
        rng = np.random.default_rng(0)
        x = rng.standard_normal((2, n, 3))
        x[:, :, 0] = 0.0  # axial: no aeroelastic feedback
        x /= np.linalg.norm(x)
        eps = 1e-5 / max(float(self.params.hull.length_m), 1.0)  # rotations of ~1e-5 rad
        lam = 0.0
        for _ in range(n_iter):
            d1, r1 = t(eps * x[0][None], eps * x[1][None])
            y = np.stack([(d1 - d0)[0], (r1 - r0)[0]]) / eps
            new = float(np.linalg.norm(y))
            if new == 0.0:
                return math.inf
            x = y / new
            if abs(new - lam) <= rtol * new:
                return 1.0 / new
            lam = new
        raise RuntimeError(f"divergence pressure: power iteration did not settle in {n_iter} "
                           f"iterations (last spectral radius {lam:.4g} 1/Pa)")

    # ---- aerodynamics ---------------------------------------------------------------------

    def _loads(self, direction: np.ndarray, cd0: np.ndarray, disp: np.ndarray,
               rot: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Loads per unit dynamic pressure for unit air-relative velocity directions.

        Parameters
        ----------
        direction : (n, 3)
            Air-relative velocity of the vehicle over V, body frame.
        cd0 : (n,)
            Axial drag coefficient on S_ref.
        disp, rot : (n, n_st, 3)
            Station displacements (m) and rotation vectors (rad).

        Returns
        -------
        force, moment : (n, 3)
            Resultant force (m^2) and moment about the origin (m^3), per unit q.
        node_loads : (n, n_nodes, 3)
            The same loads lumped onto the strip edges (m^2 per unit q).
        """
        p = self.params
        g = self.geom
        ns = g["mid"].size
        n = direction.shape[0]
        # --- hull strips, local section frames
        vloc = _rotate(np.broadcast_to(direction[:, None, :], (n, ns, 3)), -rot[:, :ns])
        ux = vloc[..., 0]  # cos(alpha_t) of the section
        cross = np.hypot(vloc[..., 1], vloc[..., 2])
        safe = np.where(cross > 0.0, cross, 1.0)
        ecy = np.where(cross > 0.0, vloc[..., 1] / safe, 0.0)
        ecz = np.where(cross > 0.0, vloc[..., 2] / safe, 0.0)
        sin2 = 2.0 * cross * ux  # sin(2 alpha_t), |vloc| = 1
        sinsq = cross * cross  # sin^2(alpha_t)
        n_pot = (p.hull_efficiency * self.k21 * sin2 * np.where(g["potential"], g["dA"], 0.0))
        n_vis = p.crossflow_efficiency * p.crossflow_cd * sinsq * g["J1"]
        # axial drag from the undeformed incidence: bending does not change the friction drag
        u0 = direction[:, 0:1]
        f_ax = -p.s_ref_m2 * cd0[:, None] * self.wet_fraction[None, :] * u0 * np.abs(u0)

        def lateral(nrm: np.ndarray) -> np.ndarray:
            return np.stack([np.zeros_like(nrm), -nrm * ecy, -nrm * ecz], axis=-1)

        # the local incidence sets the magnitude and cross-flow direction; the forces are not
        # tilted with the section (the tilt would give the potential forces a spurious axial
        # component, i.e. drag in potential flow)
        f_pot = lateral(n_pot)
        f_vis = lateral(n_vis)
        f_axv = np.stack([f_ax, np.zeros_like(f_ax), np.zeros_like(f_ax)], axis=-1)
        ex = np.array([1.0, 0.0, 0.0])
        d_st = disp[:, :ns]
        r_pot = self.x_pot[None, :, None] * ex + d_st
        r_vis = self.x_visc[None, :, None] * ex + d_st
        r_ax = g["mid"][None, :, None] * ex + d_st
        force = (f_pot + f_vis + f_axv).sum(axis=1)
        moment = (np.cross(r_pot, f_pot) + np.cross(r_vis, f_vis)
                  + np.cross(r_ax, f_axv)).sum(axis=1)
        edges = g["edges"]
        node_loads = np.zeros((n, edges.size, 3))
        k = np.arange(ns)
        for fk, xk in ((f_pot, self.x_pot), (f_vis, self.x_visc), (f_axv, g["mid"])):
            w_hi = (xk - edges[:-1]) / (edges[1:] - edges[:-1])
            np.add.at(node_loads, (slice(None), k), fk * (1.0 - w_hi)[None, :, None])
            np.add.at(node_loads, (slice(None), k + 1), fk * w_hi[None, :, None])
        # --- fins, each in its own section frame
        nf = self.fin_x.size
        if nf:
            rf = rot[:, ns:]
            vf = _rotate(np.broadcast_to(direction[:, None, :], (n, nf, 3)), -rf)
            u_f = vf[..., 0]
            w_n = np.einsum("nfk,fk->nf", vf, self.fin_normal)
            alpha_f = np.arctan2(w_n, u_f)
            q_ratio = u_f**2 + w_n**2
            cn = (self.fin_slope * np.sin(alpha_f) * np.cos(alpha_f)
                  + p.fin_crossflow_cd * np.sin(alpha_f) * np.abs(np.sin(alpha_f)))
            n_f = p.fin_efficiency * self.fin_area * q_ratio * cn
            f_fin = -n_f[..., None] * self.fin_normal[None]
            r_fin = (self.fin_x[:, None] * ex + self.fin_arm[:, None] * self.fin_span)[None] \
                + disp[:, ns:]
            force = force + f_fin.sum(axis=1)
            moment = moment + np.cross(r_fin, f_fin).sum(axis=1)
            j = np.clip(np.searchsorted(edges, self.fin_x) - 1, 0, edges.size - 2)
            w_hi = (self.fin_x - edges[j]) / (edges[j + 1] - edges[j])
            np.add.at(node_loads, (slice(None), j), f_fin * (1.0 - w_hi)[None, :, None])
            np.add.at(node_loads, (slice(None), j + 1), f_fin * w_hi[None, :, None])
        return force, moment, node_loads

    def solve(self, V: np.ndarray, alpha_deg: np.ndarray, beta_deg: np.ndarray,
              tol: float = 1e-13, max_iter: int = 200) -> SteadyState:
        """Static aeroelastic equilibrium at flight conditions (broadcast 1-D arrays).

        Parameters
        ----------
        V : array, m/s
            Airspeed (>= 0).
        alpha_deg, beta_deg : array, deg
            Angle of attack atan2(w, u) and sideslip asin(v / V).
        tol : float
            Convergence tolerance on the section rotations, rad.
        max_iter : int
            Iteration limit; exceeding it raises (static divergence).

        Returns
        -------
        SteadyState
        """
        V, a_deg, b_deg = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, dtype=float))
                                                for x in (V, alpha_deg, beta_deg)))
        if np.any(V < 0.0) or not np.all(np.isfinite(V)):
            raise ValueError("airspeed V must be finite and >= 0")
        mirror = b_deg < 0.0
        a = np.deg2rad(a_deg)
        b = np.deg2rad(np.abs(b_deg))
        direction = np.stack([np.cos(a) * np.cos(b), np.sin(b), np.sin(a) * np.cos(b)], axis=-1)
        q = 0.5 * self.params.density_kg_m3 * V**2
        cd0 = np.asarray(self.params.cd0_breakdown(V)["total"], dtype=float).reshape(V.shape)
        n = V.size
        disp = np.zeros((n, self._n_st, 3))
        rot = np.zeros((n, self._n_st, 3))
        active = np.ones(n, dtype=bool)
        iterations = 0
        change = np.zeros(n)
        while active.any():
            if iterations == max_iter:
                raise RuntimeError(
                    f"static aeroelastic iteration did not converge in {max_iter} iterations "
                    f"(largest rotation change {change.max():.3e} rad, at V = "
                    f"{V[np.argmax(change)]:.3g} m/s): the structure is too flexible for this "
                    "dynamic pressure (aeroelastic divergence)")
            iterations += 1
            _, _, node_loads = self._loads(direction, cd0, disp, rot)
            disp_new, rot_new = self._section_state(node_loads * q[:, None, None])
            change = np.max(np.abs(rot_new - rot), axis=(1, 2))
            # converged conditions are frozen, so each result is independent of the batch
            disp[active] = disp_new[active]
            rot[active] = rot_new[active]
            active &= change >= tol
        force, moment, node_loads = self._loads(direction, cd0, disp, rot)
        s_ref, l_ref = self.params.s_ref_m2, self.params.l_ref_m
        coef = {"cx": force[:, 0] / s_ref, "cy": force[:, 1] / s_ref, "cz": force[:, 2] / s_ref,
                "cl": moment[:, 0] / (s_ref * l_ref), "cm": moment[:, 1] / (s_ref * l_ref),
                "cn": moment[:, 2] / (s_ref * l_ref)}
        for c in ODD_IN_BETA:
            coef[c] = np.where(mirror, -coef[c], coef[c])
        mon = np.einsum("njd,jdsk->nsk", node_loads * q[:, None, None], self._g_mon)
        if np.any(mirror) and self.monitor_xyz.shape[0]:
            # mirrored condition: displacement of p at -beta is M u(M p) at +beta
            flip = np.array([1.0, -1.0, 1.0])
            mon_m = self._monitor_mirrored(node_loads * q[:, None, None]) * flip
            mon = np.where(mirror[:, None, None], mon_m, mon)
        return SteadyState(V=V, alpha_deg=a_deg, beta_deg=b_deg, coefficients=coef,
                           q_pa=q, iterations=iterations, section_displacement_m=disp,
                           section_rotation_rad=rot, stations_x_m=self._stations(),
                           monitor_names=self.monitor_names, monitor_displacement_m=mon,
                           force_n=force * q[:, None], moment_nm=moment * q[:, None])

    @cached_property
    def _g_mon_mirrored(self) -> np.ndarray:
        flip = np.array([1.0, -1.0, 1.0])
        pts = self.monitor_xyz * flip
        nodes = self.geom["edges"]
        g = np.zeros((nodes.size, 3, pts.shape[0], 3))
        for j, xj in enumerate(nodes):
            for d in range(3):
                f = np.zeros(3)
                f[d] = _PROBE_N
                g[j, d] = np.asarray(self.static_deflection(pts.copy(), f, float(xj)),
                                     dtype=float).reshape(-1, 3) / _PROBE_N
        return g

    def _monitor_mirrored(self, node_loads: np.ndarray) -> np.ndarray:
        return np.einsum("njd,jdsk->nsk", node_loads, self._g_mon_mirrored)


@dataclass(frozen=True)
class SteadyState:
    """Converged static aeroelastic state at n flight conditions.

    Attributes
    ----------
    V, alpha_deg, beta_deg : (n,) float
        Flight conditions, m/s and deg.
    coefficients : dict of str to (n,) float
        cx, cy, cz (forces / (q S_ref)) and cl, cm, cn (moments about the
        origin / (q S_ref l_ref)), body frame.
    q_pa : (n,) float
        Dynamic pressure, Pa.
    iterations : int
        Fixed-point iterations used (the most any condition needed).
    section_displacement_m, section_rotation_rad : (n, n_st, 3) float
        Displacement and rotation vector of the load stations (strip mids, then
        fins) at |beta| (mirrored conditions are solved at +|beta|).
    stations_x_m : (n_st,) float
        Body x of the stations, m.
    monitor_names : tuple of str
        Monitor columns.
    monitor_displacement_m : (n, n_mon, 3) float
        Static displacement of the monitor points, body frame, m.
    force_n, moment_nm : (n, 3) float
        Dimensional resultant force and moment about the origin (at |beta|).
    """

    V: np.ndarray
    alpha_deg: np.ndarray
    beta_deg: np.ndarray
    coefficients: dict[str, np.ndarray]
    q_pa: np.ndarray
    iterations: int
    section_displacement_m: np.ndarray
    section_rotation_rad: np.ndarray
    stations_x_m: np.ndarray
    monitor_names: tuple[str, ...]
    monitor_displacement_m: np.ndarray
    force_n: np.ndarray
    moment_nm: np.ndarray


_MODEL_CACHE: dict[tuple, AeroelasticModel] = {}


def _model(static_deflection: StaticDeflection | None, params: AeroParams | None,
           monitor_points: Mapping[str, Sequence[float]] | None = None) -> AeroelasticModel:
    """Build (or reuse) the model for a structure and parameter set."""
    mon = tuple((k, tuple(float(c) for c in v)) for k, v in (monitor_points or {}).items())
    try:
        key = (static_deflection, params, mon)
        hash(key)
    except TypeError:
        return AeroelasticModel(static_deflection, params, monitor_points)
    if key not in _MODEL_CACHE:
        if len(_MODEL_CACHE) > 16:
            _MODEL_CACHE.clear()
        _MODEL_CACHE[key] = AeroelasticModel(static_deflection, params, monitor_points)
    return _MODEL_CACHE[key]


def steady_coefficients(V: float, alpha_deg: float, beta_deg: float,
                        static_deflection: StaticDeflection | None = None, *,
                        params: AeroParams | None = None) -> dict[str, float]:
    """Steady aeroelastic body-axis coefficients: the truth of the reference dataset.

    Parameters
    ----------
    V : float or array, m/s
        Airspeed (>= 0); sets the dynamic pressure and so the deformation.
    alpha_deg : float or array, deg
        Angle of attack atan2(w, u) of the air-relative velocity.
    beta_deg : float or array, deg
        Sideslip asin(v / V).
    static_deflection : callable or None
        Structure ``(points (k, 3) m, force (3,) N, x_cp m) -> (k, 3) m``;
        None: the default ``CantileverDeflection()``; ``zero_deflection`` for a
        rigid hull.
    params : AeroParams or None
        Model parameters; None: the reference values.

    Returns
    -------
    dict of str to float (or arrays, for array input)
        cx, cy, cz: body-axis force / (q S_ref); cl, cm, cn: roll, pitch and
        yaw moment about the body origin / (q S_ref l_ref); x forward,
        y starboard, z down. cy, cl, cn are odd in beta, cx, cz, cm even.
    """
    scalar = all(np.ndim(x) == 0 for x in (V, alpha_deg, beta_deg))
    shape = np.broadcast_shapes(np.shape(V), np.shape(alpha_deg), np.shape(beta_deg))
    st = _model(static_deflection, params).solve(np.ravel(np.broadcast_to(V, shape)),
                                                 np.ravel(np.broadcast_to(alpha_deg, shape)),
                                                 np.ravel(np.broadcast_to(beta_deg, shape)))
    if scalar:
        return {k: float(v[0]) for k, v in st.coefficients.items()}
    return {k: v.reshape(shape) for k, v in st.coefficients.items()}


def steady_state(V: float | np.ndarray, alpha_deg: float | np.ndarray,
                 beta_deg: float | np.ndarray, static_deflection: StaticDeflection | None = None,
                 monitor_points: Mapping[str, Sequence[float]] | None = None, *,
                 params: AeroParams | None = None) -> SteadyState:
    """Converged aeroelastic state (coefficients, deformation, monitor displacements).

    Same arguments as ``steady_coefficients`` (1-D or scalar, broadcast), plus
    ``monitor_points``: mapping of column name to a body-frame point, m
    (default: ``default_monitor_points()``).
    """
    mp = default_monitor_points() if monitor_points is None else monitor_points
    return _model(static_deflection, params, mp).solve(V, alpha_deg, beta_deg)


def default_monitor_points(hull: Hull | None = None) -> dict[str, tuple[float, float, float]]:
    """Monitor points of paper Fig. 4, body frame, m: nose tip, tail tip, top of max diameter."""
    h = hull or Hull()
    return {"disp-nose": (h.x_nose_m, 0.0, 0.0),
            "disp-tail": (h.x_tail_m, 0.0, 0.0),
            "disp-maxdiam": (h.x_max_diameter_m, 0.0, -h.radius_m)}


# --------------------------------------------------------------------------------------------
# Transient FSI histories (paper Fig. 4 and 5)
# --------------------------------------------------------------------------------------------

FIRST_MODE_HZ = 1.30
"""Default in-vacuo frequency of the coupled first bending mode, Hz (MODEL.md §4:
omega_1^2 ~ 70). The reference dataset passes its structure's first vertical
bending frequency instead (generate.py), so the FSI transient and the modal
results describe one vehicle."""
DIVERGENCE_Q_PA = 120.0
"""Dynamic pressure at which the Munk aerodynamic stiffness would cancel the mode's, Pa."""
STRUCTURAL_DAMPING = 0.24
"""Damping ratio of the coupled mode in still air (structure plus coupling scheme)."""
AERO_DAMPING_PER_M_S = 0.005
"""Aerodynamic damping ratio added per m/s of airspeed."""
AMPLITUDE_FRACTION = 0.20
"""Initial oscillation amplitude as a fraction of |steady - zero-incidence value|."""
AMPLITUDE_FLOOR = 0.03
"""Amplitude floor as a fraction of the coefficient's envelope scale."""
STARTUP_FRACTION = 0.5
"""Start-up spike amplitude (fraction of the oscillation amplitude), time constant 0.04 s."""
STARTUP_TIME_S = 0.04
NOISE_FRACTION = 2.5e-4
"""Solver noise (AR(1), lag-1 correlation 0.6) standard deviation, fraction of the scale."""
NOISE_CORRELATION = 0.6
MONITOR_NOISE_FRACTION = 2e-3
MONITOR_NOISE_FLOOR_M = 2e-6


def transient_period_s(V: float | np.ndarray,
                       first_mode_hz: float = FIRST_MODE_HZ, *,
                       density_kg_m3: float = RHO_KG_M3,
                       divergence_q_pa: float = DIVERGENCE_Q_PA) -> float | np.ndarray:
    """Period of the decaying FSI oscillation, s: 2 pi / omega_d.

    omega_n = 2 pi f1 sqrt(1 - q / q_D) (the destabilising Munk aerodynamic
    stiffness lowers the frequency with the dynamic pressure q = rho V^2 / 2),
    omega_d = omega_n sqrt(1 - zeta^2). About 0.80 s at 5 m/s, 0.89 s at 20 m/s
    (the defaults: 20 km density, q_D = 120 Pa; a vehicle may pass its own density
    and divergence pressure, :meth:`AeroelasticModel.divergence_q_pa`).
    """
    V = np.asarray(V, dtype=float)
    q = 0.5 * density_kg_m3 * V**2
    if np.any(q >= divergence_q_pa):
        raise ValueError(f"dynamic pressure {float(np.max(q)):.4g} Pa reaches the divergence "
                         f"pressure q_D = {divergence_q_pa:.4g} Pa: no FSI oscillation")
    wn = 2.0 * np.pi * first_mode_hz * np.sqrt(1.0 - q / divergence_q_pa)
    wd = wn * np.sqrt(1.0 - transient_damping_ratio(V) ** 2)
    out = 2.0 * np.pi / wd
    return float(out) if out.ndim == 0 else out


def transient_damping_ratio(V: float | np.ndarray) -> float | np.ndarray:
    """Damping ratio of the FSI oscillation: 0.24 + 0.005 V (V in m/s)."""
    out = STRUCTURAL_DAMPING + AERO_DAMPING_PER_M_S * np.asarray(V, dtype=float)
    return float(out) if np.ndim(out) == 0 else out


def _mode(V: float, first_mode_hz: float = FIRST_MODE_HZ,
          **transient: float) -> tuple[float, float]:
    """(decay rate sigma 1/s, damped angular frequency omega_d rad/s) at airspeed V
    (``transient``: density_kg_m3, divergence_q_pa of :func:`transient_period_s`)."""
    zeta = transient_damping_ratio(V)
    wd = 2.0 * np.pi / transient_period_s(V, first_mode_hz, **transient)
    wn = wd / math.sqrt(1.0 - zeta**2)
    return zeta * wn, wd


def coefficient_history(steady: Mapping[str, float], scale: Mapping[str, float], V: float,
                        rng: np.random.Generator,
                        baseline: Mapping[str, float] | None = None, n_steps: int = N_STEPS,
                        dt: float = TIME_STEP_S,
                        first_mode_hz: float = FIRST_MODE_HZ,
                        **transient: float) -> dict[str, np.ndarray]:
    """Synthetic FSI convergence history of the coefficients (paper Fig. 5).

    c(t) = c_s + A e^(-sigma t) cos(omega_d t + phi) + B e^(-t / 0.04 s) + n(t),
    with A = 0.2 |c_s - c_0| + 0.03 scale (c_0 the unloaded, zero-incidence
    value: the oscillation comes from the load-dependent part; the floor keeps
    a transient on near-zero coefficients), a seeded phase phi, a start-up
    spike B (|B| <= 0.5 A) and AR(1) solver noise n of standard deviation
    2.5e-4 scale (lag-1 correlation 0.6).

    Parameters
    ----------
    steady : mapping of str to float
        Steady values c_s per coefficient.
    scale : mapping of str to float
        Envelope scale (range over the flight envelope) per coefficient.
    V : float
        Airspeed, m/s (sets the period and damping).
    rng : numpy Generator
        Seeded generator (phases, spikes, noise), consumed in coefficient order.
    baseline : mapping of str to float or None
        Zero-incidence values c_0 at the same V; None: zero.
    n_steps, dt : int, float
        Coupling steps (rows are 0..n_steps) and step, s.
    **transient : float
        ``density_kg_m3``, ``divergence_q_pa`` of :func:`transient_period_s`.

    Returns
    -------
    dict of str to (n_steps + 1,) float
    """
    t = np.arange(n_steps + 1) * dt
    sigma, wd = _mode(V, first_mode_hz, **transient)
    out = {}
    base = baseline or {}
    for c, cs in steady.items():
        s = float(scale[c])
        amp = AMPLITUDE_FRACTION * abs(cs - base.get(c, 0.0)) + AMPLITUDE_FLOOR * s
        phase = rng.uniform(0.0, 2.0 * np.pi)
        spike = STARTUP_FRACTION * amp * rng.uniform(-1.0, 1.0)
        white = rng.standard_normal(t.size) * NOISE_FRACTION * s
        noise = np.empty_like(white)
        noise[0] = white[0]
        k = math.sqrt(1.0 - NOISE_CORRELATION**2)
        for i in range(1, t.size):
            noise[i] = NOISE_CORRELATION * noise[i - 1] + k * white[i]
        out[c] = (cs + amp * np.exp(-sigma * t) * np.cos(wd * t + phase)
                  + spike * np.exp(-t / STARTUP_TIME_S) + noise)
    return out


def monitor_history(displacement: np.ndarray, V: float, rng: np.random.Generator,
                    n_steps: int = N_STEPS, dt: float = TIME_STEP_S,
                    first_mode_hz: float = FIRST_MODE_HZ,
                    **transient: float) -> np.ndarray:
    """Synthetic deformation-magnitude histories of the monitor points (paper Fig. 4).

    The structure starts undeformed and approaches its static displacement
    u_s as the step response of the coupled mode,
    u(t) = u_s [1 - e^(-sigma t) (cos omega_d t + sigma / omega_d sin omega_d t)],
    plus isotropic noise of standard deviation 0.2 % |u_s| + 2 micrometres per
    component; the file reports |u(t)|.

    Parameters
    ----------
    displacement : (n_mon, 3) float
        Static displacement u_s of each monitor point, body frame, m.
    V : float
        Airspeed, m/s.
    rng : numpy Generator
        Seeded generator.
    **transient : float
        ``density_kg_m3``, ``divergence_q_pa`` of :func:`transient_period_s`.

    Returns
    -------
    (n_steps + 1, n_mon) float
        Deformation magnitude, m.
    """
    t = np.arange(n_steps + 1) * dt
    sigma, wd = _mode(V, first_mode_hz, **transient)
    step = 1.0 - np.exp(-sigma * t) * (np.cos(wd * t) + sigma / wd * np.sin(wd * t))
    u_s = np.asarray(displacement, dtype=float).reshape(-1, 3)
    mag = np.linalg.norm(u_s, axis=1)
    sd = MONITOR_NOISE_FRACTION * mag + MONITOR_NOISE_FLOOR_M
    noise = rng.standard_normal((t.size, u_s.shape[0], 3)) * sd[None, :, None]
    u = step[:, None, None] * u_s[None] + noise
    return np.linalg.norm(u, axis=2)


def envelope_scale(params: AeroParams | None = None) -> dict[str, float]:
    """Per-coefficient scale: range of the rigid-hull coefficients over the envelope.

    The envelope is alpha in [-20, 20] deg, beta in [-30, 30] deg at 10 m/s,
    rigid (so independent of the structure). It sets the transient amplitude floor
    and the noise level, so a condition's file does not depend on which other
    conditions are generated.
    """
    a, b = np.meshgrid(np.linspace(-20.0, 20.0, 9), np.linspace(-30.0, 30.0, 7))
    c = steady_coefficients(np.full(a.size, 10.0), a.ravel(), b.ravel(), zero_deflection,
                            params=params)
    return {k: float(np.ptp(v)) for k, v in c.items()}


# --------------------------------------------------------------------------------------------
# Fluent report files
# --------------------------------------------------------------------------------------------


def _fmt(x: float) -> str:
    """Full-precision float as Fluent writes it (shortest round-trip repr; 0 as '0')."""
    s = repr(float(x))
    return s[:-2] if s[-2:] == ".0" else s


def write_report_file(path: pathlib.Path, title: str, columns: Sequence[str],
                      data: Mapping[str, np.ndarray], dt: float = TIME_STEP_S) -> None:
    """Write a Fluent report file (docs/dataset_format.md).

    Line 1 the quoted title, line 2 ``"Time Step" "<first> etc.."``, line 3 the
    parenthesised column line ``("Time Step" "c1" ... "flow-time")``, then one
    space-separated row per step (step, values, flow-time), LF line endings.

    Parameters
    ----------
    path : Path
        Output file.
    title : str
        Report name (without quotes).
    columns : sequence of str
        Value columns between "Time Step" and "flow-time".
    data : mapping of str to (n,) array
        Values per column; rows are steps 0..n-1.
    dt : float
        Time step, s (flow-time = step * dt).
    """
    cols = [np.asarray(data[c], dtype=float).tolist() for c in columns]
    if len({len(c) for c in cols}) != 1:
        raise ValueError("report-file columns differ in length")
    head = [f'"{title}"', f'"Time Step" "{columns[0]} etc.."',
            "(" + " ".join(f'"{c}"' for c in ("Time Step", *columns, "flow-time")) + ")"]
    rows = [f"{i} {' '.join(map(_fmt, vals))} {_fmt(round(i * dt, 12))}"
            for i, vals in enumerate(zip(*cols))]
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", encoding="ascii", newline="\n") as fh:
        fh.write("\n".join(head + rows) + "\n")


def _code(x: float, what: str) -> str:
    """Two-digit code of a condition value; non-integers as e.g. 07p5."""
    if float(x).is_integer():
        return f"{int(x):02d}" if what == "v" else f"{int(x):+03d}"
    s = f"{abs(x):04.1f}".replace(".", "p")
    return s if what == "v" else ("+" if x >= 0 else "-") + s


def condition_id(V: float, alpha_deg: float, beta_deg: float) -> str:
    """Condition id, e.g. ``v10_a+00_b+30`` (zero-padded V, signed 2-digit alpha, beta)."""
    return f"v{_code(V, 'v')}_a{_code(alpha_deg, 'a')}_b{_code(beta_deg, 'b')}"


def _condition_rng(seed: int, cid: str) -> np.random.Generator:
    """Generator seeded from the dataset seed and the condition id (order independent)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), *cid.encode("ascii")]))


def generate_fluent(out_dir: pathlib.Path, V_m_s=(5.0, 10.0, 15.0, 20.0),
                    alpha_deg=(-20.0, -10.0, -5.0, 0.0, 5.0, 10.0, 20.0),
                    beta_deg=(0.0, 10.0, 20.0, 30.0), static_deflection=None,
                    monitor_points: dict[str, tuple[float, float, float]] | None = None,
                    seed: int = 20260313, first_mode_hz: float = FIRST_MODE_HZ, *,
                    conditions: Sequence[tuple[float, float, float]] | None = None,
                    params: AeroParams | None = None, dt: float = TIME_STEP_S,
                    n_steps: int = N_STEPS, writer: Callable | None = None) -> dict:
    """Write the Fluent coefficient and monitor report files of every flight condition.

    Parameters
    ----------
    out_dir : Path
        Dataset folder; files go to ``out_dir/fluent/<id>.out`` and
        ``out_dir/monitors/<id>.out``.
    V_m_s, alpha_deg, beta_deg : sequences of float
        Grid of airspeeds (m/s), angles of attack and sideslip angles (deg);
        every combination is one FSI run.
    static_deflection : callable or None
        Structure ``(points (k, 3) m, force (3,) N, x_cp m) -> (k, 3) m``
        (body frame, linear in the force); None: ``CantileverDeflection()``.
    monitor_points : dict of str to 3-tuple, or None
        Monitor column name -> body-frame point, m; None:
        ``default_monitor_points()``.
    seed : int
        Dataset seed; each condition's generator derives from it and the id.
    first_mode_hz : float
        Frequency of the structure's first (vertical) bending mode, Hz: sets
        the period of the FSI transient.
    conditions : sequence of (V, alpha, beta), optional
        Explicit (scattered) flight conditions instead of the full grid of
        ``V_m_s x alpha_deg x beta_deg``.
    params : AeroParams, optional
        Vehicle aerodynamics (hull, fins, reference volume); default the
        reference vehicle's.
    dt, n_steps : float, int
        Coupling step (s) and steps per run (rows 0..n_steps).
    writer : callable, optional
        ``writer(kind, path, title, columns, data, dt)`` with kind ``"fluent"``
        or ``"monitor"`` writes a file instead of `write_report_file` (other
        export layouts: extra columns, restarts, the older monitor format).

    Returns
    -------
    dict
        Manifest fragment ``{"aero": {reference, coefficients, time_step_s,
        conditions}}`` of plain Python types (docs/dataset_format.md).
    """
    out_dir = pathlib.Path(out_dir)
    mp = default_monitor_points() if monitor_points is None else dict(monitor_points)
    if conditions is None:
        grid = [(float(v), float(a), float(b)) for v in V_m_s for a in alpha_deg
                for b in beta_deg]
    else:
        grid = [(float(v), float(a), float(b)) for v, a, b in conditions]
    ids = [condition_id(*g) for g in grid]
    if len(set(ids)) != len(ids):
        raise ValueError("flight-condition grid has duplicate condition ids")
    if any(v <= 0.0 for v, _, _ in grid):
        raise ValueError("airspeeds must be > 0 m/s")
    model = _model(static_deflection, params, mp)
    write = writer or (lambda kind, path, title, cols, data, step: write_report_file(
        path, title, cols, data, step))
    arr = np.asarray(grid, dtype=float).reshape(-1, 3)
    state = model.solve(arr[:, 0], arr[:, 1], arr[:, 2])
    speeds = sorted({v for v, _, _ in grid})
    zero = model.solve(np.asarray(speeds), np.zeros(len(speeds)), np.zeros(len(speeds)))
    baseline = {v: {c: float(zero.coefficients[c][k]) for c in COEFFICIENTS}
                for k, v in enumerate(speeds)}
    scale = envelope_scale(model.params)
    mon_cols = list(model.monitor_names)
    conditions = []
    for i, (cid, (v, a, b)) in enumerate(zip(ids, grid)):
        rng = _condition_rng(seed, cid)
        steady = {c: float(state.coefficients[c][i]) for c in COEFFICIENTS}
        hist = coefficient_history(steady, scale, v, rng, baseline[v], n_steps=n_steps, dt=dt,
                                   first_mode_hz=first_mode_hz)
        write("fluent", out_dir / "fluent" / f"{cid}.out", f"{cid}-rfile", COEFFICIENTS, hist,
              dt)
        entry = {"id": cid, "V_m_s": v, "alpha_deg": a, "beta_deg": b,
                 "file": f"fluent/{cid}.out"}
        if mon_cols:
            mags = monitor_history(state.monitor_displacement_m[i], v, rng, n_steps=n_steps,
                                   dt=dt, first_mode_hz=first_mode_hz)
            write("monitor", out_dir / "monitors" / f"{cid}.out", f"{cid}-disp-rfile",
                  mon_cols, {c: mags[:, k] for k, c in enumerate(mon_cols)}, dt)
            entry["monitor_file"] = f"monitors/{cid}.out"
        conditions.append(entry)
    p = model.params
    return {"aero": {
        "reference": {"area_m2": float(p.s_ref_m2), "length_m": float(p.l_ref_m),
                      "moment_center_m": [0.0, 0.0, 0.0]},
        "coefficients": {c: {"column": c, "scale": 1.0} for c in COEFFICIENTS},
        "time_step_s": float(dt),
        "conditions": conditions,
    }}


__all__ = [
    "COEFFICIENTS", "L_REF_M", "MONITOR_COLUMNS", "S_REF_M2", "TIME_STEP_S", "VOLUME_M3",
    "AeroParams", "AeroelasticModel", "CantileverDeflection", "Fin", "SteadyState",
    "coefficient_history", "condition_id", "default_fins", "default_monitor_points",
    "envelope_scale", "generate_fluent", "lamb_k_factors", "monitor_history",
    "steady_coefficients", "steady_state", "sutherland_viscosity", "transient_damping_ratio",
    "transient_period_s", "write_report_file", "zero_deflection",
]
