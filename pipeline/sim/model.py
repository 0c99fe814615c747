"""Assemble the plant and controller parameters from a dataset's artifacts.

Inputs: the manifest (vehicle data, paper Table 1; atmosphere), the fitted
aerodynamic table (``fit/aero_table.nc``) and the reduced modal basis
(``fit/modal_basis.nc``). Outputs: the :class:`pipeline.sim.plant.Plant` and
:class:`pipeline.sim.control.Ctrl` tuples the compiled loop takes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from ..errors import ConfigError
from ..fit.aero_table import AeroInterpolant, FastAero
from ..manifest import Manifest
from .control import Ctrl, allocation_matrix
from .plant import FULL, PAPER, Plant

# MODEL.md §4 gains over [x y z phi theta psi q1y q2y q1z q2z]
GAINS = {
    "ttc": ([0.2, 0.1, 6, 10, 0, 2, 0, 0, 0, 0], [4, 2, 1, 4, 0, 20, 0, 0, 0, 0]),
    "sec": ([0.2, 0.1, 6, 10, 0, 2, 0, 0, 70, 0], [4, 2, 1, 4, 0, 20, 0, 0, 5, 0]),
    "sec_pitch": ([0.2, 0.1, 6, 10, 4, 2, 0, 0, 70, 0], [4, 2, 1, 4, 5, 20, 0, 0, 5, 0]),
}


@dataclass(frozen=True)
class PlantOptions:
    """Plant configuration of a case.

    heaviness_N: weight minus buoyancy (N; buoyancy = weight by default, MODEL.md §1);
    thrust_model: "paper" | "full"; aero, added_mass, elastic: switches (physics tests);
    zeta: structural damping ratio override (None: the modal basis's);
    wind: {"type": none|steady|gust|turbulence, ...} (pipeline.sim.wind).
    """

    heaviness_N: float = 0.0
    thrust_model: str = "paper"
    aero: bool = True
    added_mass: bool = True
    elastic: bool = True
    damping: bool = True
    added_mass_coriolis: bool = False
    fault: tuple[float, ...] | None = None
    fault_omega_rad_s: float = 0.0
    zeta: float | None = None
    wind: dict = field(default_factory=lambda: {"type": "none"})


def inertia_matrix(inertia: dict) -> np.ndarray:
    """I_0 about the body origin; products of inertia enter with a minus sign (MODEL.md §3)."""
    ixx, iyy, izz = inertia["Ixx"], inertia["Iyy"], inertia["Izz"]
    ixy, ixz, iyz = inertia.get("Ixy", 0.0), inertia.get("Ixz", 0.0), inertia.get("Iyz", 0.0)
    return np.array([[ixx, -ixy, -ixz], [-ixy, iyy, -iyz], [-ixz, -iyz, izz]], dtype=float)


def skew(a: np.ndarray) -> np.ndarray:
    """S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def rigid_mass_matrix(vehicle: dict) -> np.ndarray:
    """M_RB (6 x 6) about the body origin with the CG offset (MODEL.md §3)."""
    m = float(vehicle["mass_kg"])
    rG = np.asarray(vehicle["cg_m"], float)
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * skew(rG)
    M[3:, :3] = m * skew(rG)
    M[3:, 3:] = inertia_matrix(vehicle["inertia_kg_m2"])
    return M


def added_mass_matrix(am: dict) -> np.ndarray:
    """M_A (6 x 6), symmetric: the diagonal and the m26 (v-r), m35 (w-q) couplings."""
    M = np.diag([am[f"m{i}{i}"] for i in range(1, 7)]).astype(float)
    M[1, 5] = M[5, 1] = am.get("m26", 0.0)
    M[2, 4] = M[4, 2] = am.get("m35", 0.0)
    return M


def build_plant(manifest: Manifest, table: xr.Dataset, basis: xr.Dataset,
                opts: PlantOptions, wind_t: np.ndarray | None = None,
                wind_v: np.ndarray | None = None) -> tuple[Plant, FastAero]:
    """The Plant tuple of a case, and the fast aero path it uses."""
    veh = manifest.data["vehicle"]
    atm = manifest.data["atmosphere"]
    ref = manifest.data["aero"]["reference"]
    nq = basis.sizes["mode"] if opts.elastic else 0
    g = float(atm["gravity_m_s2"])
    m = float(veh["mass_kg"])
    W = m * g
    Bf = W - float(opts.heaviness_N)
    Mrb = rigid_mass_matrix(veh)
    Ma = added_mass_matrix(veh["added_mass"]) if opts.added_mass else np.zeros((6, 6))
    M = np.zeros((6 + nq, 6 + nq))
    M[:6, :6] = Mrb + Ma
    if nq:
        Mre = basis["M_re"].transpose("dof", "mode").values.astype(float)
        Mee = basis["generalized_mass"].values.astype(float)
        M[:6, 6:] = Mre
        M[6:, :6] = Mre.T
        M[6:, 6:] = Mee
        K = basis["stiffness"].values.astype(float)
        Cm = basis["damping"].values.astype(float)
        if opts.zeta is not None:
            w = basis["omega_rad_s"].values
            Cm = np.diag(2 * opts.zeta * w * np.diag(Mee))
        if not opts.damping:
            Cm = np.zeros_like(Cm)
        grav = basis["gravity_factor"].transpose("axis", "mode").values.astype(float)
        buoy = basis["buoyancy_factor"].transpose("axis", "mode").values.astype(float)
        pts = list(map(str, basis["point"].values))
        props = [p["name"] for p in veh["propellers"]]
        idx = [pts.index(p) for p in props]
        phi_m = basis["phi_alloc"].transpose("point", "axis", "mode").values[idx].astype(float)
        slope_m = basis["slope_axis"].transpose("point", "axis", "mode").values[idx].astype(float)
        st_x = basis["station_x"].values.astype(float)
        phi_st = basis["phi_station"].transpose("station", "axis", "mode").values.astype(float)
    else:
        Mre = np.zeros((6, 0))
        K = Cm = np.zeros((0, 0))
        grav = buoy = np.zeros((3, 0))
        phi_m = slope_m = np.zeros((6, 3, 0))
        st_x = np.linspace(-veh["length_m"] / 2, veh["length_m"] / 2, 11)
        phi_st = np.zeros((11, 3, 0))
    method = table.attrs.get("method", "cubic")
    fast = FastAero.from_interpolant(AeroInterpolant(table, method=method))
    if wind_t is None:
        wind_t, wind_v = np.zeros(0), np.zeros((0, 3))
    if opts.thrust_model not in ("paper", "full"):
        raise ConfigError(f"unknown thrust model {opts.thrust_model!r}; expected paper or full",
                          "config.yaml", column="thrust_model")
    eig = np.linalg.eigvalsh(0.5 * (M + M.T))
    if eig.min() <= 0:
        raise ConfigError(
            f"the system mass matrix is not positive definite (smallest eigenvalue "
            f"{eig.min():.3g}): the rigid-elastic coupling from the participation factors "
            "exceeds what the vehicle's rigid inertia can carry (the modal mass model and "
            "the inertia of the manifest disagree)", manifest.path,
            hint="check vehicle.inertia_kg_m2 against the modal model, or keep added mass on")
    P = Plant(
        nq=nq, M=M, Minv=np.linalg.inv(M), m=m, rG=np.asarray(veh["cg_m"], float),
        I0=inertia_matrix(veh["inertia_kg_m2"]), Mre=np.ascontiguousarray(Mre),
        Ma_cor=Ma.copy() if opts.added_mass_coriolis else np.zeros((6, 6)), W=W, Bf=Bf, g=g,
        K=np.ascontiguousarray(K), C=np.ascontiguousarray(Cm),
        grav_f=np.ascontiguousarray(grav), buoy_f=np.ascontiguousarray(buoy),
        aero_on=1 if opts.aero else 0, rho=float(atm["density_kg_m3"]),
        S=float(ref["area_m2"]), l=float(ref["length_m"]),
        Vax=fast.V, Aax=fast.alpha, Bax=fast.beta, table=fast.values,
        st_x=np.ascontiguousarray(st_x), phi_st=np.ascontiguousarray(phi_st),
        r_m=np.array([p["position_m"] for p in veh["propellers"]], float),
        phi_m=np.ascontiguousarray(phi_m), slope_m=np.ascontiguousarray(slope_m),
        thrust_model=PAPER if opts.thrust_model == "paper" else FULL,
        wind_t=np.ascontiguousarray(wind_t, dtype=float),
        wind_v=np.ascontiguousarray(wind_v, dtype=float),
        F_fault=np.zeros(6 + nq) if opts.fault is None else np.asarray(opts.fault, float),
        fault_w=float(opts.fault_omega_rad_s),
    )
    return P, fast


def gains_vector(values, nq: int, name: str) -> np.ndarray:
    """Channel gains (6 + nq,): a 10-vector for the paper's basis, or 6 + nq values."""
    v = np.asarray(values, float)
    if v.size == 6 + nq:
        return v
    if v.size == 10 and nq != 4:
        # rigid channels as given; the paper's q1z/q2z gains to every z coordinate... keep simple:
        raise ConfigError(f"{name} has 10 values but the modal basis has {nq} coordinates; "
                          f"give {6 + nq} values", "config.yaml", column=name)
    raise ConfigError(f"{name} has {v.size} values; expected {6 + nq}", "config.yaml",
                      column=name)


ALLOCATIONS = {"pinv": 0, "prioritized": 1, "constrained": 2}


def allocation_weights(B0: np.ndarray) -> np.ndarray:
    """Row weights 1 / |row| of B0 (zero rows weigh 1): B's mixed units made commensurate."""
    norms = np.linalg.norm(B0, axis=1)
    return np.where(norms > 1e-12 * norms.max(), 1.0 / np.where(norms > 0, norms, 1.0), 1.0)


def build_controller(P: Plant, manifest: Manifest, mode: int, KP, KD, Lam: float,
                     deformed: bool, observer: bool, restoring: str, p0, v_ref, psi_ref: float,
                     trim_Tv: np.ndarray, allocation: str = "pinv", eso: bool = False,
                     eso_bandwidth: float = 20.0, qp_iter: int = 300,
                     qp_tol: float = 1e-7, lqr: list | None = None,
                     guidance: np.ndarray | None = None, Ts: float = 0.01) -> Ctrl:
    """The Ctrl tuple of a case (see pipeline.sim.control.Ctrl); ``lqr``: the LQR designs
    of the gain schedule in ascending speed (pipeline.sim.lqr.design_schedule)."""
    n = 6 + P.nq
    lim = manifest.data["vehicle"]["thrust_limits"]
    if allocation not in ALLOCATIONS:
        raise ConfigError(f"unknown allocation {allocation!r}; expected {sorted(ALLOCATIONS)}",
                          "config.yaml", column="cases.allocation")
    B0 = allocation_matrix(P, np.zeros(P.nq), 0)
    w = float(eso_bandwidth)
    return Ctrl(
        mode=int(mode), KP=gains_vector(KP, P.nq, "K_P"), KD=gains_vector(KD, P.nq, "K_D"),
        Lam=float(Lam) * np.eye(n), deformed=int(deformed), observer=int(observer),
        restoring=1 if restoring == "paper" else 0, f_min=float(lim["f_min_N"]),
        f_max=float(lim["f_max_N"]), p0=np.asarray(p0, float), v_ref=np.asarray(v_ref, float),
        psi_ref=float(psi_ref), trim_Tv=np.ascontiguousarray(trim_Tv, dtype=float),
        B0_pinv=np.ascontiguousarray(np.linalg.pinv(B0)), alloc=ALLOCATIONS[allocation],
        W=allocation_weights(B0), qp_iter=int(qp_iter), qp_tol=float(qp_tol),
        eso=int(bool(eso)), eso_L=np.array([3 * w, 3 * w * w, w**3]),
        Klqr=np.zeros((1, 12, 2 * n)) if not lqr else np.ascontiguousarray(
            np.stack([d.K for d in lqr])),
        z_trim=np.zeros((1, 2 * n)) if not lqr else np.ascontiguousarray(
            np.stack([d.z_trim for d in lqr])),
        T_trim=np.zeros((1, 12)) if not lqr else np.ascontiguousarray(
            np.stack([d.T_trim for d in lqr])),
        e_clip=np.full(2 * n, np.inf) if not lqr else np.ascontiguousarray(lqr[0].e_clip),
        lqr_speeds=np.zeros(1) if not lqr else np.array(
            [float(np.linalg.norm(d.z_trim[6 + P.nq:9 + P.nq])) for d in lqr]),
        guided=int(guidance is not None),
        G=np.zeros((1, 12)) if guidance is None else np.ascontiguousarray(guidance, dtype=float),
        g_Ts=float(Ts))
