"""Quasi-steady aeroelastic coupling of the hull's bending modes, divergence and flutter
(issue 28 §3-4; docs/analysis.md, "Aeroelastic coupling, divergence and flutter").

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

Divergence and flutter (open loop)
----------------------------------
The modes with the rigid body held (the restrained analysis; the free vehicle's closed
loops are the per-controller rows):

    M q_ddot + (C - (q / V) A_d) q_dot + (K - q A_s) q = 0,   V = sqrt(2 q / rho)

swept over q in [0, q_max] at the dataset's density: divergence where a real eigenvalue
crosses zero (also the smallest positive root of det(K - q A_s) = 0), flutter where a
complex pair crosses into the right half plane (its frequency reported).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import NumericalError

PLANES = ("y", "z")
"""The crossflow planes: lateral (side force, yaw) and vertical (lift, pitch)."""
SMALL_INCIDENCE_RAD = 0.53
"""The table's incidences used for the slopes: |alpha| (|beta|) up to this (rad): every
shipped table's grid to 30 deg (skyship_b's scattered grid needs its wider points)."""
REAL_TOL = 1e-7
"""An eigenvalue is real when |imag| <= REAL_TOL max(1, |lambda|) (1/s)."""
BISECT_REL = 1e-6
"""The crossing's bisection stops at this relative width of q."""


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
            raise ValueError(f"hull stations: x {x.shape} and S {S.shape} must be equal "
                             "1-D arrays of at least 3 stations")
        if not np.all(np.diff(x) > 0):
            raise ValueError("hull stations: station_x must increase strictly (tail to nose)")
        if not (np.all(np.isfinite(S)) and np.all(S >= 0) and S.max() > 0):
            raise ValueError("hull stations: section_area must be finite, >= 0 and not all 0")
        for p in PLANES:
            for name, a in (("phi", self.phi[p]), ("slope", self.slope[p])):
                a = np.asarray(a, float)
                if a.ndim != 2 or a.shape[0] != x.size or not np.all(np.isfinite(a)):
                    raise ValueError(f"hull stations: {name}_{p} must be finite "
                                     f"(n_station={x.size}, n_mode), got {a.shape}")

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
            raise ValueError(f"fit/modal_basis.nc has no {v}; expected the hull stations "
                             "written by the fit (rerun the fit stage)")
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
            raise ValueError(f"fit/aero_table.nc has no {n}; expected the fitted table")
    a = np.asarray(table[inc].values, float)
    o = np.asarray(table[other].values, float)
    j0 = int(np.argmin(np.abs(o)))
    if abs(o[j0]) > 1e-9:
        raise ValueError(f"fit/aero_table.nc: no {other} = 0 in its grid; expected one")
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
        raise ValueError(f"fit/aero_table.nc: no speed with two incidences within "
                         f"{max_incidence} rad for the {plane} plane's slopes")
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


# --- the open-loop sweep --------------------------------------------------------------


def system_matrix(M, C, K, A_s, A_d, q: float, rho: float) -> np.ndarray:
    """The first-order matrix of M q'' + (C - (q/V) A_d) q' + (K - q A_s) q = 0 at dynamic
    pressure q (Pa) and density rho (kg/m^3); q/V = sqrt(rho q / 2)."""
    M = np.asarray(M, float)
    n = M.shape[0]
    qv = math.sqrt(max(rho * q / 2.0, 0.0))
    try:
        Ks = np.linalg.solve(M, np.asarray(K, float) - q * np.asarray(A_s, float))
        Cs = np.linalg.solve(M, np.asarray(C, float) - qv * np.asarray(A_d, float))
    except np.linalg.LinAlgError as exc:
        raise NumericalError(f"the modal mass matrix is singular ({exc}); expected a "
                             "positive definite generalized_mass") from exc
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Ks, -Cs]])


def _unstable(lam: np.ndarray, kind: str, scale: float) -> bool:
    real = np.abs(lam.imag) <= REAL_TOL * np.maximum(scale, np.abs(lam))
    sel = real if kind == "divergence" else ~real
    return bool(np.any(lam[sel].real > REAL_TOL * scale))


@dataclass(frozen=True)
class Crossing:
    """The first crossing of one kind below q_max (q NaN when none)."""

    kind: str
    q_Pa: float
    speed_m_s: float
    frequency_hz: float
    status: str


def sweep(M, C, K, A_s, A_d, rho: float, q_max: float, n_grid: int = 400
          ) -> dict[str, Crossing]:
    """The first divergence and the first flutter crossing over q in [0, q_max] (module
    docstring): a log-spaced grid, then bisection of "an eigenvalue of that kind has a
    positive real part" to BISECT_REL. Neither found: status "none below q_max"."""
    if not (rho > 0 and math.isfinite(rho)):
        raise ValueError(f"density {rho!r}: expected a finite density > 0 (kg/m^3)")
    if not (q_max > 0 and math.isfinite(q_max)):
        raise ValueError(f"q_max {q_max!r}: expected a finite dynamic pressure > 0 (Pa)")
    lam0 = np.linalg.eigvals(system_matrix(M, C, K, A_s, A_d, 0.0, rho))
    if not np.all(np.isfinite(lam0)):
        raise NumericalError("the structural eigenvalues are not finite; expected finite "
                             "generalized mass, stiffness and damping")
    scale = max(float(np.max(np.abs(lam0))), 1e-300)
    out = {}
    if np.any(lam0.real >= -REAL_TOL * scale):
        for kind in ("divergence", "flutter"):
            out[kind] = Crossing(kind, math.nan, math.nan, math.nan,
                                 "not stable at q = 0 (a mode without stiffness or "
                                 "damping): no crossing to find")
        return out
    grid = np.concatenate([[0.0], np.geomspace(q_max * 1e-6, q_max, n_grid)])

    def bad(q, kind):
        lam = np.linalg.eigvals(system_matrix(M, C, K, A_s, A_d, q, rho))
        return _unstable(lam, kind, scale), lam

    for kind in ("divergence", "flutter"):
        lo, hi = None, None
        for a, b in itertools.pairwise(grid):
            if bad(b, kind)[0]:
                lo, hi = a, b
                break
        if hi is None:
            out[kind] = Crossing(kind, math.nan, math.nan, math.nan, "none below q_max")
            continue
        while hi - lo > BISECT_REL * hi:
            mid = 0.5 * (lo + hi)
            if bad(mid, kind)[0]:
                hi = mid
            else:
                lo = mid
        lam = bad(hi, kind)[1]
        real = np.abs(lam.imag) <= REAL_TOL * np.maximum(scale, np.abs(lam))
        sel = real if kind == "divergence" else ~real
        k = int(np.argmax(np.where(sel, lam.real, -np.inf)))
        freq = 0.0 if kind == "divergence" else abs(float(lam[k].imag)) / (2 * math.pi)
        q = 0.5 * (lo + hi)
        out[kind] = Crossing(kind, q, math.sqrt(2 * q / rho), freq, "found")
    return out


def static_divergence(K, A_s) -> float:
    """The smallest positive real q with det(K - q A_s) = 0 (Pa), NaN when none."""
    import scipy.linalg as sla

    lam = sla.eigvals(np.asarray(K, float), np.asarray(A_s, float))
    ok = np.isfinite(lam) & (np.abs(lam.imag) <= 1e-9 * np.maximum(1.0, np.abs(lam)))
    ok &= lam.real > 0
    return float(np.min(lam.real[ok])) if np.any(ok) else math.nan


# --- the linearised loops of the cases (per controller) ---------------------------------


def coupling_matrix(op, gen: Generalized, rho: float) -> np.ndarray:
    """dA: the coupling's change of the plant Jacobian (pipeline.analysis.model's z layout)
    at the operating point's speed: the generalised forces of the deformation (q A_s,
    (q / V) A_d on the modes; R_s, R_d on the rigid body) through the inverse of the plant's
    mass matrix."""
    from ..core.codes import N_RIGID

    nq = op.nq
    n = N_RIGID + nq
    V = float(op.speed)
    qd = 0.5 * rho * V * V
    Msys = np.asarray(op.plant.inertia.M, float)
    Fs = np.vstack([gen.R_s, gen.A_s]) * qd
    Fd = np.vstack([gen.R_d, gen.A_d]) * (0.5 * rho * V)  # q / V
    dA = np.zeros((2 * n, 2 * n))
    dA[n:, N_RIGID:n] = np.linalg.solve(Msys, Fs)
    dA[n:, n + N_RIGID:] = np.linalg.solve(Msys, Fd)
    return dA


def elastic_growth(lm, dA: np.ndarray | None) -> tuple[float, complex]:
    """(the largest growth rate (1/s) of the sampled closed loop's elastic eigenvalues,
    that eigenvalue (discrete)) with the plant's Jacobian plus dA (None: as linearised).
    An eigenvalue is elastic when the modal states (coordinates and rates) carry more than
    half of its participation."""
    from ..core.codes import N_RIGID
    from .linear import SampledLoop, zoh
    from .rigid_modes import participation

    loop = lm.loop
    if dA is not None:
        Ad, Bd = zoh(lm.A + dA, lm.B, loop.Ts)
        loop = SampledLoop(Ad=Ad, Bd=Bd, Kx=loop.Kx, Kc=loop.Kc, Hx=loop.Hx, Hc=loop.Hc,
                           Ts=loop.Ts)
    Acl = loop.closed_loop()
    nq = lm.op.nq
    n = N_RIGID + nq
    idx = [*range(N_RIGID, n), *range(n + N_RIGID, 2 * n)]
    try:
        lam, P = participation(Acl)
        share = P[idx].sum(axis=0)
    except NumericalError:
        lam = np.linalg.eigvals(Acl)
        share = np.ones(lam.size)
    el = share > 0.5
    if not np.any(el):
        return math.nan, complex(math.nan, math.nan)
    g = np.log(np.maximum(np.abs(lam), 1e-300)) / loop.Ts
    k = int(np.argmax(np.where(el, g, -np.inf)))
    return float(g[k]), complex(lam[k])


# --- the table analysis/aeroelastic.parquet ---------------------------------------------

GAMMA_AIR = 1.4
R_AIR = 287.05
"""Air's ratio of specific heats and gas constant (J/(kg K)): the speed of sound."""
SPEED_POINTS = 16
"""Speeds of a loop's search grid (the analysis speeds and the case's own among them)."""
LOOP_BISECTIONS = 12
"""Bisection steps of a loop's crossing speed (a relative width of about 2e-4 and less)."""
COLUMNS = ["controller", "case", "analysis", "status",
           "divergence_q_Pa", "divergence_speed_m_s", "divergence_status",
           "divergence_q_static_Pa", "divergence_speed_static_m_s",
           "flutter_q_Pa", "flutter_speed_m_s", "flutter_frequency_hz", "flutter_status",
           "uncoupled_crossing_speed_m_s",
           "searched_q_max_Pa", "searched_speed_max_m_s", "mach_max",
           "case_speed_m_s", "elastic_growth_uncoupled_1_s", "elastic_growth_coupled_1_s",
           "elastic_growth_uncoupled_at_searched_max_1_s",
           "elastic_growth_coupled_at_searched_max_1_s",
           "nonlinear_check", "calibration_g_fore_z", "calibration_g_aft_z",
           "calibration_g_fore_y", "calibration_g_aft_y", "calibration_residual_z",
           "calibration_residual_y", "munk_k2_minus_k1", "crossflow_eta_cdc_z",
           "added_modal_mass_ratio_max", "note"]

NONLINEAR_NOT_RUN = ("not run: the coupling is in the linear model only (the simulated "
                     "plant, pipeline.sim.forces, does not carry it)")


def q_limit(vehicle, mach_max: float) -> tuple[float, float, float]:
    """(rho, q_max, V_max) of the search: the dataset's density and the dynamic pressure
    at Mach ``mach_max`` at its temperature (the incompressible quasi-steady model's limit;
    ISA 288.15 K when the dataset gives none)."""
    atm = vehicle.atmosphere
    rho = float(atm.density_kg_m3)
    T = float(atm.temperature_K) if atm.temperature_K else 288.15
    v_max = mach_max * math.sqrt(GAMMA_AIR * R_AIR * T)
    return rho, 0.5 * rho * v_max ** 2, v_max


def model_of(basis, table) -> tuple[Hull, Calibration, Generalized]:
    """The dataset's strip model: its hull, calibration and generalised forces."""
    hull = hull_of(basis)
    k = float(basis.attrs.get("lamb_k2", math.nan)) - float(basis.attrs.get("lamb_k1", 0.0))
    cal = calibrate(hull, table, k)
    g = {p: factor_profile(hull, cal.g_fore[p], cal.g_aft[p]) for p in PLANES}
    return hull, cal, generalized_forces(hull, g, k if math.isfinite(k) else 0.0)


def representative_cases(cases: dict[str, dict]) -> dict[str, str]:
    """controller -> the case analysed for it: among ``cases`` with that controller the one
    with the shortest name (then the first by name: ``ttc`` before ``ttc_rest``)."""
    from ..options import CaseOptions

    out: dict[str, str] = {}
    for name in sorted(cases, key=lambda c: (len(c), c)):
        c = str(CaseOptions.from_dict(cases[name], where=f"cases.{name}").controller)
        out.setdefault(c, name)
    return out


def _loop_row(vehicle, table, basis, name, case, gen, rho, v_max, neutral, cache, speeds):
    """The row of one case's linearised loop: the first speed up to v_max where an elastic
    eigenvalue of the coupled loop grows (module docstring)."""
    from ..options import CaseOptions
    from . import model as mdl
    from .case import case_speed

    co = CaseOptions.from_dict(case, where=f"cases.{name}")
    own = case_speed(co, int(basis.sizes.get("mode", 0)))
    grid = sorted({float(s) for s in speeds if 0 < s <= v_max} | {own}
                  | {float(s) for s in np.geomspace(max(own, 1.0), v_max, SPEED_POINTS)})
    evals: dict[float, tuple[float, float, complex]] = {}

    def at(v):
        if v not in evals:
            op = mdl.operating_point(vehicle, table, basis, co, v, "redesign", cache)
            lm = mdl.linearize(op)
            g_off, _ = elastic_growth(lm, None)
            g_on, lam = elastic_growth(lm, coupling_matrix(op, gen, rho))
            evals[v] = (g_off, g_on, lam)
        return evals[v]

    row = {"controller": str(co.controller), "case": name, "analysis": "linearised_loop",
           "case_speed_m_s": own, "nonlinear_check": NONLINEAR_NOT_RUN}
    searched, fail, done = math.nan, "", []
    for v in grid:  # every speed (about 0.1 s each): the growths along the whole range
        try:
            at(v)
        except (NumericalError, np.linalg.LinAlgError, ValueError, ArithmeticError) as e:
            fail = f"the linearisation fails at {v:.4g} m/s ({e}); searched below it"
            break
        searched = v
        done.append(v)
    for k, v in (("", own), ("_at_searched_max", searched)):
        if v in evals:
            row[f"elastic_growth_uncoupled{k}_1_s"] = evals[v][0]
            row[f"elastic_growth_coupled{k}_1_s"] = evals[v][1]
    row["searched_speed_max_m_s"] = searched
    row["searched_q_max_Pa"] = 0.5 * rho * searched ** 2 if searched == searched else math.nan
    notes = [fail] if fail else []

    def crossing(j):
        """The first speed where the loop's elastic growth (j = 0: coupling off, 1: on)
        rises above neutral from a neutral or stable speed, bisected; (speed, eigenvalue)
        or None; and whether it grows from the lowest speed."""
        on = [evals[v][j] > neutral for v in done]
        br = next(((done[i - 1], done[i]) for i in range(1, len(done))
                   if on[i] and not on[i - 1]), None)
        if br is None:
            return None, bool(on and on[0])
        lo, hi = br
        for _ in range(LOOP_BISECTIONS):
            mid = 0.5 * (lo + hi)
            try:
                g = at(mid)[j]
            except (NumericalError, np.linalg.LinAlgError, ValueError, ArithmeticError):
                break
            lo, hi = (mid, hi) if g <= neutral else (lo, mid)
        return (0.5 * (lo + hi), evals[hi][2] if j else None), bool(on and on[0])

    (c_on, low_on), (c_off, low_off) = crossing(1), crossing(0)
    row["uncoupled_crossing_speed_m_s"] = c_off[0] if c_off else math.nan
    for k in ("divergence", "flutter"):
        row[f"{k}_status"] = "none below q_max"
    if low_off:
        notes.append(f"with the coupling off an elastic eigenvalue grows already at "
                     f"{grid[0]:.4g} m/s")
    if c_on is not None:
        v, lam = c_on
        kind = "divergence" if abs(np.angle(lam)) < 1e-6 else "flutter"
        row[f"{kind}_speed_m_s"] = v
        row[f"{kind}_q_Pa"] = 0.5 * rho * v * v
        row[f"{kind}_status"] = "found"
        if kind == "flutter":
            row["flutter_frequency_hz"] = abs(float(np.angle(lam))) / (2 * math.pi * co.Ts_s)
        off = (f"the loop without the coupling crosses at {c_off[0]:.4g} m/s"
               f" ({100 * (v / c_off[0] - 1):+.2g} %): the loop's own crossing, moved by "
               "the coupling" if c_off else "the loop without the coupling does not cross:"
               " the coupling's")
        row["status"] = f"{kind} at {v:.4g} m/s (q = {0.5 * rho * v * v:.4g} Pa); {off}"
    elif low_on:
        row["status"] = (f"an elastic eigenvalue grows from the lowest searched speed, "
                         f"{grid[0]:.4g} m/s ({'also' if low_off else 'not'} with the "
                         "coupling off): no crossing")
        for k in ("divergence", "flutter"):
            row[f"{k}_status"] = "unstable from the lowest searched speed"
    else:
        row["status"] = "none below q_max"
        if fail:
            row["status"] = f"none below {row['searched_q_max_Pa']:.4g} Pa (trim limit)"
    row["note"] = "; ".join(notes)
    return row


def aeroelastic(vehicle, table, basis, cases: dict[str, dict], speeds, mach_max: float,
                neutral: float) -> tuple[pd.DataFrame, dict]:
    """The table ``analysis/aeroelastic.parquet`` and a summary for the log: the restrained
    modes' divergence and flutter (row ``open_loop`` / ``restrained_modes``), then per
    controller of ``cases`` its representative case's linearised loop with the coupling
    (module docstring). Every row carries the calibration."""

    rho, q_max, v_max = q_limit(vehicle, mach_max)
    _, cal, gen = model_of(basis, table)
    M = np.asarray(basis["generalized_mass"].values, float)
    K = np.asarray(basis["stiffness"].values, float)
    C = np.asarray(basis["damping"].values, float)
    common = {"mach_max": mach_max, "calibration_g_fore_z": cal.g_fore["z"],
              "calibration_g_aft_z": cal.g_aft["z"], "calibration_g_fore_y": cal.g_fore["y"],
              "calibration_g_aft_y": cal.g_aft["y"], "calibration_residual_z": cal.residual["z"],
              "calibration_residual_y": cal.residual["y"], "munk_k2_minus_k1": cal.munk_k,
              "crossflow_eta_cdc_z": cal.crossflow_eta_cdc["z"],
              "added_modal_mass_ratio_max": float(np.max(
                  rho * np.diag(gen.added_mass_per_rho) / np.diag(M)))}
    res = sweep(M, C, K, gen.A_s, gen.A_d, rho, q_max)
    q_static = static_divergence(K, gen.A_s)
    row = {"controller": "open_loop", "case": "", "analysis": "restrained_modes",
           "searched_q_max_Pa": q_max, "searched_speed_max_m_s": v_max,
           "divergence_q_static_Pa": q_static,
           "divergence_speed_static_m_s": math.sqrt(2 * q_static / rho),
           "nonlinear_check": NONLINEAR_NOT_RUN}
    for k, c in res.items():
        row[f"{k}_q_Pa"], row[f"{k}_speed_m_s"] = c.q_Pa, c.speed_m_s
        row[f"{k}_status"] = c.status
    row["flutter_frequency_hz"] = res["flutter"].frequency_hz
    found = [k for k, c in res.items() if c.status == "found"]
    row["status"] = ("; ".join(f"{k} at {res[k].q_Pa:.4g} Pa" for k in found) if found
                     else res["divergence"].status)
    row["note"] = (f"det(K - q A_s) = 0 at q = {q_static:.4g} Pa "
                   f"({math.sqrt(2 * q_static / rho):.4g} m/s)"
                   + (" beyond q_max: outside the incompressible quasi-steady model"
                      if q_static > q_max else "") if q_static == q_static
                   else "det(K - q A_s) has no positive root")
    rows = [{**common, **row}]
    cache: dict = {}
    for ctrl, name in sorted(representative_cases(cases).items()):
        try:
            r = _loop_row(vehicle, table, basis, name, cases[name], gen, rho, v_max, neutral,
                          cache, speeds)
        except (NumericalError, np.linalg.LinAlgError, ValueError, ArithmeticError) as e:
            r = {"controller": ctrl, "case": name, "analysis": "linearised_loop",
                 "status": f"failed: {e}", "nonlinear_check": NONLINEAR_NOT_RUN}
        rows.append({**common, **r})
    df = pd.DataFrame(rows).reindex(columns=COLUMNS)
    summary = {"rho": rho, "q_max": q_max, "v_max": v_max, "calibration": cal,
               "q_static": q_static}
    return df, summary
