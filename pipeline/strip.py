"""The quasi-steady aeroelastic strip model of the hull (issue 28 §3): the generalised
aerodynamic forces of the bending modes' deformation, calibrated to the fitted table
(pipeline.analysis.aeroelastic analyses them; pipeline.sim.build adds them to a plant
with ``aeroelastic: {coupling: true}``; docs/analysis.md).

The strip model
---------------
Slender-body theory (Munk 1924, NACA TR 184; its use along a body whose incidence varies:
Allen & Perkins 1951, NACA TR 1048; Hopkins 1951) gives the crossflow force per unit
length of a body of revolution of section area S(x) whose axis is displaced z(x, t)
(body z down, x forward, the air passing from the nose at x_nose to the tail at speed V):

    f_z(x) = -rho (k2 - k1) (d/dt - V d/dx) [S (z_t - V z_x)]

(the section's crossflow velocity relative to the air is z_t - V z_x: its heave rate,
and the incidence -z_x of the locally sloped axis). Quasi-steady (the S z_tt term, the
fluid's added modal mass, left out: the plant's modal mass is the structural one; its
size is reported as ``added_modal_mass_ratio``) and with q = rho V^2 / 2:

    f_z = -2 q g(x) (S z_x)_x + (2 q / V) g(x) [S z_xt + (S z_t)_x]

and the same for y. For a rigid body at incidence alpha (z_t = V alpha) it reduces to
Munk's f_z = 2 q alpha g S_x: lift on the expanding nose, an equal download on the
contracting tail, and the destabilising Munk moment 2 q alpha (k2 - k1) Vol.

The factor g(x) is calibrated (Hopkins 1951; Jorgensen 1977, NASA TR R-474: the potential
crossflow lift acts on the nose up to the maximum section x0 and is lost, in part, aft of
it where the crossflow separates; fins add lift there): g = g_fore for x >= x0, g = g_aft
aft of it. The two factors of each plane are fitted (least squares over the table's
speeds) so that the undeformed hull reproduces the dataset's rigid force and moment slopes
at small incidence (cz_alpha, cm_alpha; cy_beta, cn_beta), the slopes taken from the
fitted table's FSI grid as the linear term of c = a alpha + b alpha |alpha| (the second
term: Allen & Perkins' viscous crossflow, 2 r eta C_dc alpha |alpha| per unit length, whose
slope at zero incidence is zero: it does not change the linear stiffness, only its size is
reported, ``crossflow_eta_cdc``). g_fore / (k2 - k1) near 1 and g_aft between 0 and 1 is
the slender-body picture; g_aft < 0 means the tail (its fins) lifts.

Generalised forces
------------------
With z = Phi_z q_m and y = Phi_y q_m along the stations, the generalised aerodynamic force
on the modes is Q = q A_s q_m + (q / V) A_d q_m_dot (A_s: the aerodynamic stiffness with
the sign of a load, positive = destabilising; A_d: the aerodynamic damping's matrix), and
on the rigid body the reaction R_s, R_d (Fy, Fz, L = 0, M, N about the body origin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError

BASIS = "fit/modal_basis.nc"
TABLE = "fit/aero_table.nc"

PLANES = ("y", "z")
"""The crossflow planes: lateral (side force, yaw) and vertical (lift, pitch)."""
SMALL_INCIDENCE_RAD = 0.53
"""The table's incidences used for the slopes: |alpha| (|beta|) up to this (rad): every
shipped table's grid to 30 deg (skyship_b's scattered grid needs its wider points)."""


@dataclass(frozen=True)
class Hull:
    """The hull along its axis: stations x (m, ascending: tail to nose), section areas S
    (m^2), and per mode the axis displacement and slope on the y and z axes
    (phi[plane] (n_station, n_mode), kg^-1/2 m; slope[plane] the x-derivative)."""

    x: np.ndarray
    S: np.ndarray
    phi: dict[str, np.ndarray]
    slope: dict[str, np.ndarray]

    def __post_init__(self):
        x, S = np.asarray(self.x, float), np.asarray(self.S, float)
        if x.ndim != 1 or x.size < 3 or S.shape != x.shape:
            raise InputError(f"hull stations: x {x.shape} and S {S.shape} must be equal "
                             "1-D arrays of at least 3 stations", BASIS, column="station_x")
        if not np.all(np.diff(x) > 0):
            raise InputError("hull stations: station_x must increase strictly (tail to nose)",
                             BASIS, column="station_x")
        if not (np.all(np.isfinite(S)) and np.all(S >= 0) and S.max() > 0):
            raise InputError("hull stations: section_area must be finite, >= 0 and not all 0",
                             BASIS, column="section_area")
        for p in PLANES:
            for name, a in (("phi", self.phi[p]), ("slope", self.slope[p])):
                a = np.asarray(a, float)
                if a.ndim != 2 or a.shape[0] != x.size or not np.all(np.isfinite(a)):
                    raise InputError(f"hull stations: {name}_{p} must be finite "
                                     f"(n_station={x.size}, n_mode), got {a.shape}", BASIS,
                                     column=f"{name}_station")

    @property
    def n_modes(self) -> int:
        return int(np.asarray(self.phi["z"]).shape[1])

    @property
    def weights(self) -> np.ndarray:
        """Trapezoid quadrature weights on the stations (m)."""
        x = np.asarray(self.x, float)
        w = np.zeros_like(x)
        dx = np.diff(x)
        w[:-1] += dx / 2
        w[1:] += dx / 2
        return w

    @property
    def x0(self) -> float:
        """The station of the largest section (m): fore of it the potential crossflow."""
        return float(np.asarray(self.x)[int(np.argmax(self.S))])

    def volume(self) -> float:
        return float(self.weights @ np.asarray(self.S, float))


def hull_of(basis) -> Hull:
    """The :class:`Hull` of a modal basis (fit/modal_basis.nc: station_x, section_area,
    phi_station, slope_station)."""
    for v in ("station_x", "section_area", "phi_station", "slope_station"):
        if v not in basis:
            raise InputError(f"no {v}; expected the hull stations the fit writes", BASIS,
                             column=v, hint="rerun the fit stage")
    x = np.asarray(basis["station_x"].values, float)
    order = np.argsort(x)
    ph = basis["phi_station"].transpose("station", "axis", "mode")
    sl = basis["slope_station"].transpose("station", "axis", "mode")
    return Hull(x=x[order], S=np.asarray(basis["section_area"].values, float)[order],
                phi={p: np.asarray(ph.sel(axis=p).values, float)[order] for p in PLANES},
                slope={p: np.asarray(sl.sel(axis=p).values, float)[order] for p in PLANES})


def factor_profile(hull: Hull, g_fore: float, g_aft: float) -> np.ndarray:
    """g(x) on the stations: g_fore at and fore of the largest section, g_aft aft of it."""
    return np.where(np.asarray(hull.x) >= hull.x0, float(g_fore), float(g_aft))


def _ddx(hull: Hull, f: np.ndarray) -> np.ndarray:
    return np.gradient(f, np.asarray(hull.x, float), axis=0, edge_order=2)


def rigid_slopes(hull: Hull, g: np.ndarray) -> tuple[float, float]:
    """(dF/dalpha, dM/dalpha) / q of the undeformed hull (m^2, m^3): the normal force along
    body z per radian of incidence and its pitching moment about the body origin (nose up
    positive), from f_z = 2 q alpha g S_x. The lateral plane's (dFy/dbeta, dN/dbeta) / q are
    the same integrals with the yaw moment's sign flipped (N = x Fy)."""
    w = hull.weights
    fz = 2.0 * g * _ddx(hull, np.asarray(hull.S, float))
    return float(w @ fz), float(-(w @ (np.asarray(hull.x) * fz)))


@dataclass(frozen=True)
class Calibration:
    """The factors of each plane and how well they reproduce the table."""

    g_fore: dict[str, float]
    g_aft: dict[str, float]
    munk_k: float               # k2 - k1 of the hull's prolate spheroid (Lamb)
    targets: dict[str, np.ndarray]    # per plane (n_speed, 2): force and moment slope / q
    model: dict[str, np.ndarray]      # the calibrated strip model's, same layout
    residual: dict[str, float]        # max relative error over speeds and both slopes
    crossflow_eta_cdc: dict[str, float]  # eta C_dc from the alpha |alpha| term
    speeds: np.ndarray


def table_slopes(table, plane: str, max_incidence: float = SMALL_INCIDENCE_RAD):
    """Per tabulated speed, the linear and the alpha|alpha| terms of the force and moment
    coefficients of ``plane`` (z: cz, cm against alpha at beta = 0; y: cy, cn against beta
    at alpha = 0) fitted over |incidence| <= max_incidence, the FSI grid's finite entries.
    Returns (speeds, lin (n, 2), quad (n, 2)); a speed with fewer than 2 non-zero incidences
    is left out."""
    if plane == "z":
        inc, other, names = "alpha", "beta", ("cz", "cm")
    else:
        inc, other, names = "beta", "alpha", ("cy", "cn")
    for n in (*names, "V", inc, other):
        if n not in table:
            raise InputError(f"no {n}; expected the fitted table's", TABLE, column=n,
                             hint="rerun the fit stage")
    a = np.asarray(table[inc].values, float)
    o = np.asarray(table[other].values, float)
    j0 = int(np.argmin(np.abs(o)))
    if abs(o[j0]) > 1e-9:
        raise InputError(f"no {other} = 0 in its grid; expected one (the strip model's "
                         "slopes are taken there)", TABLE, column=other)
    speeds, lin, quad = [], [], []
    for iv, v in enumerate(np.asarray(table["V"].values, float)):
        row_l, row_q, ok = [], [], True
        for n in names:
            c = np.asarray(table[n].transpose("V", inc, other).values, float)[iv, :, j0]
            m = np.isfinite(c) & (np.abs(a) <= max_incidence) & (np.abs(a) > 0)
            if np.unique(np.abs(a[m])).size < 2:
                ok = False
                break
            X = np.column_stack([a[m], a[m] * np.abs(a[m]), np.ones(m.sum())])
            coef = np.linalg.lstsq(X, c[m], rcond=None)[0]
            row_l.append(coef[0])
            row_q.append(coef[1])
        if ok:
            speeds.append(v)
            lin.append(row_l)
            quad.append(row_q)
    if not speeds:
        raise InputError(f"no speed with two incidences within "
                         f"{max_incidence} rad for the {plane} plane's slopes; expected the "
                         "FSI grid at two non-zero incidences at least", TABLE, column=inc)
    return np.asarray(speeds), np.asarray(lin), np.asarray(quad)


def calibrate(hull: Hull, table, munk_k: float) -> Calibration:
    """Fit (g_fore, g_aft) of each plane to the table's slopes (module docstring)."""
    S_ref = float(table.attrs["reference_area_m2"])
    l_ref = float(table.attrs["reference_length_m"])
    g_f, g_a, tg, md, res, cdc = {}, {}, {}, {}, {}, {}
    fore = factor_profile(hull, 1.0, 0.0)
    aft = factor_profile(hull, 0.0, 1.0)
    Ff, Mf = rigid_slopes(hull, fore)
    Fa, Ma = rigid_slopes(hull, aft)
    speeds = None
    for p in PLANES:
        v, lin, quad = table_slopes(table, p)
        speeds = v if speeds is None else speeds
        # target per q: force slope = c_F S_ref, moment = c_M S_ref l_ref; the lateral
        # plane's yaw moment N = x Fy has the opposite sign of M = -x Fz
        sgn = 1.0 if p == "z" else -1.0
        T = np.column_stack([lin[:, 0] * S_ref, sgn * lin[:, 1] * S_ref * l_ref])
        G = np.array([[Ff, Fa], [Mf, Ma]])
        scale = np.array([1.0, 1.0 / l_ref])  # the moment row in force units
        A = np.vstack([G * scale[:, None]] * len(v))
        b = (T * scale).ravel()
        sol = np.linalg.lstsq(A, b, rcond=None)[0]
        g_f[p], g_a[p] = float(sol[0]), float(sol[1])
        model = np.tile(G @ sol, (len(v), 1))
        tg[p], md[p] = T * np.array([1.0, sgn]), model * np.array([1.0, sgn])
        res[p] = float(np.max(np.abs(model - T) / np.maximum(np.abs(T), 1e-300)))
        # viscous crossflow: force term 2 eta C_dc int r dx alpha|alpha| (opposing the
        # incidence: the sign of the linear term's Munk-fore lift)
        r_int = float(hull.weights @ np.sqrt(np.asarray(hull.S) / math.pi))
        cdc[p] = float(np.mean(quad[:, 0]) * S_ref / (-2.0 * r_int)) if r_int > 0 else np.nan
    return Calibration(g_fore=g_f, g_aft=g_a, munk_k=float(munk_k), targets=tg, model=md,
                       residual=res, crossflow_eta_cdc=cdc, speeds=np.asarray(speeds))


@dataclass(frozen=True)
class Generalized:
    """The generalised aerodynamic forces per unit q (module docstring): Q = q A_s q_m +
    (q / V) A_d q_m_dot on the modes, R_s, R_d (6, n_mode) on the rigid body
    [Fx, Fy, Fz, L, M, N] about the body origin; added_mass the fluid's modal added mass
    per unit density (rho (k2 - k1) int S phi phi dx / rho)."""

    A_s: np.ndarray
    A_d: np.ndarray
    R_s: np.ndarray
    R_d: np.ndarray
    added_mass_per_rho: np.ndarray


def generalized_forces(hull: Hull, g: dict[str, np.ndarray], munk_k: float = 0.0
                       ) -> Generalized:
    """The generalised aerodynamic matrices of the strip model with factor g[plane](x)."""
    w = hull.weights
    x = np.asarray(hull.x, float)
    S = np.asarray(hull.S, float)[:, None]
    n = hull.n_modes
    A_s, A_d = np.zeros((n, n)), np.zeros((n, n))
    R_s, R_d = np.zeros((6, n)), np.zeros((6, n))
    Ma = np.zeros((n, n))
    for p in PLANES:
        phi = np.asarray(hull.phi[p], float)
        slope = np.asarray(hull.slope[p], float)
        gp = np.asarray(g[p], float)[:, None]
        fs = -2.0 * gp * _ddx(hull, S * slope)           # per q, per unit q_m (N/m / Pa)
        fd = 2.0 * gp * (S * slope + _ddx(hull, S * phi))  # per q / V, per unit q_m_dot
        A_s += phi.T @ (w[:, None] * fs)
        A_d += phi.T @ (w[:, None] * fd)
        Ma += munk_k * phi.T @ (w[:, None] * S * phi)
        k = 1 if p == "y" else 2
        R_s[k] += w @ fs
        R_d[k] += w @ fd
        arm = x if p == "y" else -x  # N = x Fy, M = -x Fz
        R_s[5 if p == "y" else 4] += (w * arm) @ fs
        R_d[5 if p == "y" else 4] += (w * arm) @ fd
    return Generalized(A_s=A_s, A_d=A_d, R_s=R_s, R_d=R_d, added_mass_per_rho=Ma)


def model_of(basis, table) -> tuple[Hull, Calibration, Generalized]:
    """The dataset's strip model: its hull, calibration and generalised forces."""
    hull = hull_of(basis)
    k = float(basis.attrs.get("lamb_k2", math.nan)) - float(basis.attrs.get("lamb_k1", 0.0))
    cal = calibrate(hull, table, k)
    g = {p: factor_profile(hull, cal.g_fore[p], cal.g_aft[p]) for p in PLANES}
    return hull, cal, generalized_forces(hull, g, k if math.isfinite(k) else 0.0)
