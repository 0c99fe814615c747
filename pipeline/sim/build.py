"""The plant and the controller of a case, from the vehicle and the fit artifacts.

Inputs: the :class:`pipeline.vehicle.Vehicle` (ingest/vehicle.json: mass,
inertia, added mass, propellers, limits, atmosphere, aerodynamic reference), the
aerodynamic table (fit/aero_table.nc), the reduced modal basis
(fit/modal_basis.nc) and the case resolved once (pipeline.options.resolve).
Outputs: the named parts of pipeline.sim.parts the compiled loop takes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..core.codes import FEEDFORWARD, MODELLED, N_RIGID
from ..core.geometry import allocation_matrix
from ..core.parts import (
    MPC,
    Aero,
    Allocator,
    Controller,
    Fault,
    Gravity,
    Inertia,
    Law,
    Limits,
    Mounts,
    Observer,
    Plant,
    Reference,
    Structure,
    Wind,
)
from ..errors import ConfigError, InputError
from ..options import (
    AddedMassSource,
    AllocationRows,
    MassSource,
    MountShapes,
    PlantOptions,
    ResolvedCase,
    ThrustModel,
    TruthOptions,
)
from ..vehicle import Vehicle
from .filters import design as design_filter
from .filters import separated_rate_gains


def _e_clip(e_clip: np.ndarray, n: int, w) -> np.ndarray:
    """The LQR's error limits as the law reads them: the design's (``clip`` times Bryson's
    excursions) with ``clip_mode: vector``; with ``channel`` those of the translational
    and modal errors (position 0-2, modes 6..n-1, their rates), the attitude and angular
    rate errors unlimited (inf: the gains on the axes the Munk moment destabilises never
    cut)."""
    out = np.array(e_clip, float)
    if w.clip_mode == "channel":
        out[3:N_RIGID] = np.inf
        out[n + 3:n + N_RIGID] = np.inf
    return out


def _c(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


@dataclass(frozen=True)
class TabulatedAero:
    """The aerodynamic look-up grid of ``fit/aero_table.nc`` (pipeline.fit.aero_table
    .with_tabulation): axes V (m/s), alpha, beta (rad) and values (nV, na, nb, 6), the
    fit's interpolant sampled where the loop interpolates trilinearly, with its
    tabulation error (relative to each coefficient's range)."""

    V: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    values: np.ndarray
    tabulation_error: float


def tabulated_aero(table: xr.Dataset) -> TabulatedAero:
    """The look-up grid of an aerodynamic table artifact (InputError naming it when the
    artifact predates it)."""
    if "tabulated" not in table:
        raise InputError("the aerodynamic table has no tabulated look-up grid (written by an "
                         "older version)", table.encoding.get("source", "fit/aero_table.nc"),
                         hint="rerun fit-aero")
    v = table["tabulated"].transpose("V_tab", "alpha_tab", "beta_tab", "coefficient")
    return TabulatedAero(V=_c(table["V_tab"].values), alpha=_c(table["alpha_tab"].values),
                         beta=_c(table["beta_tab"].values), values=_c(v.values),
                         tabulation_error=float(v.attrs.get("tabulation_error", np.nan)))


SHAPE_VARIABLES = {MountShapes.AXIS: "phi_axis", MountShapes.ARM: "phi_arm",
                   MountShapes.SECTION: "phi_section"}
"""The basis variable of each choice of mount shapes (pipeline.fit.modal)."""


def mount_shapes(vehicle: Vehicle, basis: xr.Dataset,
                 shapes: MountShapes = MountShapes.AXIS) -> tuple[np.ndarray, np.ndarray]:
    """(phi, slope) at the propellers (n_prop, 3, nq), in the vehicle's propeller order,
    from the basis's point shapes (``shapes``: axis, arm or section, see
    pipeline.options.MountShapes) and the hull-axis slopes there (``slope_axis``, whose
    rotation turns the thrust). InputError naming the artifact when a propeller is
    missing."""
    pts = list(map(str, basis["point"].values))
    missing = [n for n in vehicle.propeller_names if n not in pts]
    if missing:
        raise InputError(f"propeller(s) {missing} of the vehicle have no shapes in the modal "
                         f"basis (points {pts})", basis.encoding.get("source", "modal_basis.nc"),
                         hint="rerun fit-modal: the basis was fitted for another vehicle")
    idx = [pts.index(n) for n in vehicle.propeller_names]
    phi = basis[SHAPE_VARIABLES[MountShapes(shapes)]].transpose("point", "axis",
                                                                "mode").values[idx]
    slope = basis["slope_axis"].transpose("point", "axis", "mode").values[idx]
    return _c(phi), _c(slope)


DEFAULT_PLANT = PlantOptions()

FE_VARIABLES = ("M_RB_fe", "M_re_fe", "M_ee_fe", "stiffness_fe", "damping_fe")
"""The basis variables of ``mass_model: fe`` (pipeline.fit.modal.mass_sources)."""


@dataclass(frozen=True)
class MassMatrices:
    """The mass model of a plant (MODEL.md §3, §8), about the body origin.

    ``M_RB`` (6 x 6; kg, kg m, kg m^2) and its parts ``m`` (kg), ``r_G`` (m), ``I_0``
    (kg m^2); ``M_A`` (6 x 6); ``M_re`` (6 x nq; kg^1/2, kg^1/2 m); ``M_ee``, ``K``, ``C``
    (nq x nq; 1, s^-2, s^-1: K and C keep each coordinate's frequency and damping ratio
    with this M_ee); ``gravity_factor`` (3 x nq, kg^1/2: the mass-weighted shape sum the
    weight acts through, the translational rows of the M_re of the same distribution).
    """

    M_RB: np.ndarray
    M_A: np.ndarray
    M_re: np.ndarray
    M_ee: np.ndarray
    K: np.ndarray
    C: np.ndarray
    gravity_factor: np.ndarray
    m: float
    r_G: np.ndarray
    I_0: np.ndarray


def _basis_var(basis: xr.Dataset, name: str, dims: tuple[str, ...], why: str) -> np.ndarray:
    if name not in basis:
        raise InputError(f"the modal basis has no {name} ({why})",
                         basis.encoding.get("source", "modal_basis.nc"),
                         hint="rerun fit-modal: the basis was written by an older version")
    return basis[name].transpose(*dims).values.astype(float)


def mass_matrices(vehicle: Vehicle, basis: xr.Dataset, opts: PlantOptions) -> MassMatrices:
    """The plant's mass model from the sources ``opts`` names (MODEL.md §3, §8).

    ``mass_model``: ``table1``, the vehicle's mass, CG and inertia (the manifest; the
    paper's Table 1 on the reference), M_re from the participation factors, M_ee, K, C
    the basis's ``generalized_mass``, ``stiffness``, ``damping``, the weight on the
    gravity factor of the participation factors; ``fe``, all of them from the nodal mass
    distribution of the FE model with the concentrated masses and the gas (the basis's
    ``M_RB_fe``, ``M_re_fe``, ``M_ee_fe``, ``stiffness_fe``, ``damping_fe``; the gravity
    factor the translational rows of ``M_re_fe``): one mass model, M_sys positive
    definite without added mass. ``added_mass_source``: ``manifest`` (the vehicle's
    M_A), ``lamb`` (the basis's ``added_mass_lamb``: Lamb's k-factors of the hull at the
    flight density), ``none``; ``opts.added_mass = False`` also gives zero.
    """
    nq = basis.sizes["mode"] if opts.elastic else 0
    dims = (("dof", "mode"), ("mode", "mode_b"), ("axis", "mode"))
    if opts.mass_model == MassSource.FE:
        why = "mass_model: fe"
        Mrb = _basis_var(basis, "M_RB_fe", ("dof", "dof_b"), why)
        m = float(Mrb[0, 0])
        S = Mrb[3:, :3] / m
        rG = np.array([S[2, 1], S[0, 2], S[1, 0]])
        I0 = Mrb[3:, 3:].copy()
        if nq:
            Mre = _basis_var(basis, "M_re_fe", dims[0], why)
            Mee = _basis_var(basis, "M_ee_fe", dims[1], why)
            K = _basis_var(basis, "stiffness_fe", dims[1], why)
            C = _basis_var(basis, "damping_fe", dims[1], why)
            grav = Mre[:3].copy()
    elif opts.mass_model == MassSource.TABLE1:
        Mrb = vehicle.rigid_mass_matrix()
        m, rG, I0 = float(vehicle.mass_kg), np.asarray(vehicle.cg_m, float), \
            vehicle.inertia_matrix()
        if nq:
            Mre = basis["M_re"].transpose(*dims[0]).values.astype(float)
            Mee = basis["generalized_mass"].transpose(*dims[1]).values.astype(float)
            K = basis["stiffness"].transpose(*dims[1]).values.astype(float)
            C = basis["damping"].transpose(*dims[1]).values.astype(float)
            grav = basis["gravity_factor"].transpose(*dims[2]).values.astype(float)
    else:
        raise ConfigError(f"mass_model {opts.mass_model} is not available", "config.yaml",
                          column="cases.mass_model")
    if not nq:
        Mre, Mee, K, C = np.zeros((N_RIGID, 0)), np.zeros((0, 0)), np.zeros((0, 0)), \
            np.zeros((0, 0))
        grav = np.zeros((3, 0))
    src = opts.added_mass_source
    if not opts.added_mass or src == AddedMassSource.NONE:
        Ma = np.zeros((N_RIGID, N_RIGID))
    elif src == AddedMassSource.MANIFEST:
        Ma = vehicle.added_mass_matrix()
    elif src == AddedMassSource.LAMB:
        Ma = _basis_var(basis, "added_mass_lamb", ("dof", "dof_b"), "added_mass: lamb")
    else:
        raise ConfigError(f"added_mass {src} is not available", "config.yaml",
                          column="cases.added_mass")
    return MassMatrices(M_RB=Mrb, M_A=Ma, M_re=Mre, M_ee=Mee, K=K, C=C, gravity_factor=grav,
                        m=m, r_G=rG, I_0=I0)


def build_plant(vehicle: Vehicle, table: xr.Dataset, basis: xr.Dataset,
                opts: PlantOptions = DEFAULT_PLANT, wind_t: np.ndarray | None = None,
                wind_v: np.ndarray | None = None) -> tuple[Plant, TabulatedAero]:
    """The Plant of a case, and the tabulated aerodynamic look-up it uses."""
    nq = basis.sizes["mode"] if opts.elastic else 0
    n = N_RIGID + nq
    g = vehicle.atmosphere.gravity_m_s2
    mass = mass_matrices(vehicle, basis, opts)
    m = mass.m  # the weight is the inertial mass's (both from the mass source)
    W = m * g
    Bf = (vehicle.buoyancy_N(W) if opts.heaviness_N is None
          else W - float(opts.heaviness_N))
    Ma = mass.M_A
    M = np.zeros((n, n))
    M[:N_RIGID, :N_RIGID] = mass.M_RB + Ma
    n_prop = vehicle.n_propellers
    if nq:
        Mre, Mee = mass.M_re, mass.M_ee
        M[:N_RIGID, N_RIGID:] = Mre
        M[N_RIGID:, :N_RIGID] = Mre.T
        M[N_RIGID:, N_RIGID:] = Mee
        s = float(opts.stiffness_scale)  # the envelope-pressure study: K s, C sqrt(s)
        K = s * mass.K
        Cm = np.sqrt(s) * mass.C
        if opts.zeta is not None:
            w = np.sqrt(s) * basis["omega_rad_s"].values
            Cm = np.diag(2 * opts.zeta * w * np.diag(Mee))
        if not opts.damping:
            Cm = np.zeros_like(Cm)
        grav = mass.gravity_factor
        buoy = basis["buoyancy_factor"].transpose("axis", "mode").values.astype(float)
        phi, slope = mount_shapes(vehicle, basis, opts.mount_shapes)
        st_x = basis["station_x"].values.astype(float)
        phi_st = basis["phi_station"].transpose("station", "axis", "mode").values.astype(float)
    else:
        Mre = np.zeros((N_RIGID, 0))
        K = Cm = np.zeros((0, 0))
        grav = buoy = np.zeros((3, 0))
        phi = slope = np.zeros((n_prop, 3, 0))
        st_x = np.linspace(-vehicle.length_m / 2, vehicle.length_m / 2, 11)
        phi_st = np.zeros((11, 3, 0))
    eig = np.linalg.eigvalsh(0.5 * (M + M.T))
    if not eig.min() > 0:
        path, line = vehicle.where("vehicle.inertia_kg_m2")
        raise ConfigError(
            f"the system mass matrix is not positive definite (smallest eigenvalue "
            f"{eig.min():.3g}, mass_model {opts.mass_model}, added mass "
            f"{opts.added_mass_source if opts.added_mass else 'off'}): the rigid-elastic "
            "coupling from the participation factors exceeds what the vehicle's rigid "
            "inertia can carry (the modal mass model and the inertia of the manifest "
            "disagree; fit/modal_basis.nc's mass_comparison and M_sys_eigenvalues show "
            "them side by side)", path, line, "vehicle.inertia_kg_m2",
            hint="use mass_model: fe (one mass model, positive definite by construction), "
                 "or check vehicle.inertia_kg_m2 against the modal model")
    fast = tabulated_aero(table)
    if wind_t is None:
        wind_t, wind_v = np.zeros(0), np.zeros((0, 3))
    atm = vehicle.atmosphere
    ref = vehicle.aero_reference
    plant = Plant(
        inertia=Inertia(M=_c(M), Minv=_c(np.linalg.inv(M)), m=float(m),
                          rG=_c(mass.r_G), I0=_c(mass.I_0), Mre=_c(Mre),
                          Ma_cor=_c(Ma) if opts.added_mass_coriolis
                          else np.zeros((N_RIGID, N_RIGID))),
        gravity=Gravity(W=float(W), B=float(Bf), g=float(g), grav_f=_c(grav),
                          buoy_f=_c(buoy)),
        structure=Structure(K=_c(K), C=_c(Cm)),
        aero=Aero(on=1 if opts.aero else 0, rho=float(atm.density_kg_m3),
                    S=float(ref.area_m2), l=float(ref.length_m), V=fast.V, alpha=fast.alpha,
                    beta=fast.beta, table=fast.values, st_x=_c(st_x), phi_st=_c(phi_st),
                    ae_on=0, ae_Fs=np.zeros((n, nq)), ae_Fd=np.zeros((n, nq))),
        mounts=Mounts(r=_c(vehicle.propeller_positions()), phi=phi, slope=slope,
                        model=int(opts.thrust_model.code)),
        wind=Wind(t=_c(wind_t), v=_c(np.asarray(wind_v).reshape(-1, 3))),
        fault=Fault(F=np.zeros(n) if opts.fault is None else _c(opts.fault),
                      w=float(opts.fault_omega_rad_s)),
    )
    return plant, fast


def with_truth(plant: Plant, basis: xr.Dataset, vehicle: Vehicle, opts: PlantOptions,
               truth: TruthOptions) -> Plant:
    """The plant's truth departing from the nominal plant (pipeline.options.TruthOptions):
    the structure's whole inertia times ``mass_scale`` (the rigid body's mass and moments,
    the rigid-elastic coupling M_re and the modes' own mass alike, as inertia; the weight,
    the buoyancy, the centre of gravity and the stiffness kept, so the modes ring at
    1/sqrt(mass_scale) of their frequencies), the added mass times ``added_mass_scale``,
    the aerodynamic table times ``aero_scale``, a steady force ``side_force_N`` along body
    y. The nominal plant when ``truth`` is nominal.

    The coupling scales with the rigid body: in the attached axes of the modal basis M_re
    carries most of the hull's yaw inertia (84 % on the reference vehicle), so a rigid
    block scaled alone by 0.8 leaves M_sys indefinite, a plant that cannot exist."""
    if truth.nominal:
        return plant
    mass = mass_matrices(vehicle, basis, opts)
    n = plant.inertia.M.shape[0]
    M = plant.inertia.M.copy()
    M[:N_RIGID, :N_RIGID] = (truth.mass_scale * mass.M_RB
                             + truth.added_mass_scale * mass.M_A)
    M[:N_RIGID, N_RIGID:] *= truth.mass_scale
    M[N_RIGID:, :N_RIGID] *= truth.mass_scale
    M[N_RIGID:, N_RIGID:] *= truth.mass_scale
    inertia = plant.inertia._replace(M=_c(M), Minv=_c(np.linalg.inv(M)),
                                     m=float(truth.mass_scale * plant.inertia.m),
                                     I0=_c(truth.mass_scale * plant.inertia.I0),
                                     Mre=_c(truth.mass_scale * plant.inertia.Mre))
    aero = plant.aero._replace(table=_c(truth.aero_scale * plant.aero.table))
    F = plant.fault.F.copy() if plant.fault.F.size == n else np.zeros(n)
    F[1] += float(truth.side_force_N)
    return plant._replace(inertia=inertia, aero=aero,
                          fault=plant.fault._replace(F=_c(F)))


def with_coupling(plant: Plant, basis: xr.Dataset, table: xr.Dataset) -> Plant:
    """The plant with the quasi-steady aeroelastic coupling (case option ``aeroelastic:
    {coupling: true}``; pipeline.analysis.aeroelastic, docs/analysis.md): the generalised
    aerodynamic forces of the deformation on the modes and the rigid body, added to the
    plant's truth only (the controller's model, its design and its trim do not know them).
    A rigid plant (no modes) is returned as it is."""
    from ..strip import model_of as strip_model

    nq = plant.structure.K.shape[0]
    if not nq:
        return plant
    _, _, gen = strip_model(basis, table)
    Fs = np.vstack([gen.R_s, gen.A_s])
    Fd = np.vstack([gen.R_d, gen.A_d])
    return plant._replace(aero=plant.aero._replace(ae_on=1, ae_Fs=_c(Fs), ae_Fd=_c(Fd)))


def model_of(plant: Plant, vehicle: Vehicle, basis: xr.Dataset, shapes: MountShapes,
             thrust_model: ThrustModel) -> Plant:
    """The controller's model of the plant: the plant with the mounts as the controller
    models them (its shapes and thrust model); every other part is the plant's own
    object, so its modelled forces equal the plant's (the loop computes them once)."""
    nq = plant.structure.K.shape[0]
    if nq:
        phi, slope = mount_shapes(vehicle, basis, shapes)
    else:
        phi, slope = plant.mounts.phi, plant.mounts.slope
    same = (np.array_equal(phi, plant.mounts.phi) and np.array_equal(slope, plant.mounts.slope)
            and int(thrust_model.code) == plant.mounts.model)
    if same:
        return plant
    return plant._replace(mounts=Mounts(r=plant.mounts.r, phi=phi, slope=slope,
                                          model=int(thrust_model.code)))


def shares_forces(model: Plant, plant: Plant) -> int:
    """1 when the controller's model and the plant differ at most in their mounts, so that
    their modelled forces (no thrust) are the same numbers."""
    return int(all(getattr(model, f) is getattr(plant, f) for f in Plant._fields
                   if f != "mounts"))


def allocation_weights(B0: np.ndarray) -> np.ndarray:
    """Row weights 1 / |row| of B0 (zero rows weigh 1): B's mixed units made commensurate."""
    norms = np.linalg.norm(B0, axis=1)
    return np.where(norms > 1e-12 * norms.max(), 1.0 / np.where(norms > 0, norms, 1.0), 1.0)


def limits_part(vehicle: Vehicle, actuators=None) -> Limits:
    """The Limits part: the vehicle's thrust limits and its actuators' dynamics, which the
    case's (pipeline.options.ActuatorOptions) override entry by entry; neither saying:
    instantaneous."""
    lim = vehicle.thrust_limits
    rate = np.inf if lim.mu_rate_max_rad_s is None else float(lim.mu_rate_max_rad_s)
    tau = 0.0 if lim.thrust_time_constant_s is None else float(lim.thrust_time_constant_s)
    if actuators is not None:
        if actuators.mu_rate_max_deg_s is not None:
            rate = np.radians(actuators.mu_rate_max_deg_s)
        if actuators.thrust_time_constant_s is not None:
            tau = float(actuators.thrust_time_constant_s)
    return Limits(f_min=float(lim.f_min_N), f_max=float(lim.f_max_N),
                    mu_min=float(lim.mu_min_rad), mu_max=float(lim.mu_max_rad),
                    full_circle=1 if lim.full_circle else 0, mu_rate_max=float(rate),
                    tau_f=tau)


def trim_thrust(plant: Plant, V: float, psi: float, kind: str = "trim") -> np.ndarray:
    """Open-loop thrust (n_prop, 2) at V (m/s) on the heading psi: ``trim``, the trim of
    level flight (pipeline.sim.trim: the least-norm thrust balancing the drag, the
    heaviness and every moment at the static deflection; for a neutral, symmetric vehicle
    about equal forward thrust on every propeller); ``drag``, equal forward thrust
    balancing the drag alone."""
    from .forces import generalized_forces
    from .trim import level_state, trim

    if kind == "trim":
        return trim(plant, V, psi).Tv
    n_prop = plant.mounts.r.shape[0]
    F = generalized_forces(plant, 0.0, level_state(plant, V, psi), np.zeros((n_prop, 2)),
                           MODELLED)
    T = np.zeros((n_prop, 2))
    T[:, 0] = max(-F[0], 0.0) / n_prop
    return T


DIRECT_DAMPING = 0.1
"""The direct allocation's damping (pipeline.sim.allocation.direct_into): a thrust pattern
the weighted wrench does not see costs 0.1^2 = 1 % of one it sees fully, so the nearest
feasible thrust stays near the law's where the wrench cannot tell them apart."""


def build_controller(plant: Plant, vehicle: Vehicle, rc: ResolvedCase, trim_T: np.ndarray,
                     lqr: list | None = None, guidance: np.ndarray | None = None,
                     qp_iter: int = 300, qp_tol: float = 1e-7,
                     model: Plant | None = None, mpc: list | None = None) -> Controller:
    """The Controller of a resolved case. ``model``: the controller's model of the plant
    (default the plant itself); ``lqr``: the gain schedule's designs in ascending speed
    (pipeline.sim.lqr.design_schedule); ``guidance``: the sampled command (N, 12); ``mpc``:
    the MPC's QPs of the same speeds (pipeline.sim.mpc.design), for controller: mpc."""
    model = plant if model is None else model
    nq = model.structure.K.shape[0]
    n = N_RIGID + nq
    n_prop = model.mounts.r.shape[0]
    B0 = allocation_matrix(model.mounts, np.zeros(nq), 0)
    rows = N_RIGID if rc.allocation_rows == AllocationRows.RIGID else n
    B0r = B0.copy()
    B0r[rows:] = 0.0  # the rows not served (none, or the modal rows)
    w = rc.observer_bandwidth_rad_s
    law = Law(
        kind=rc.law.code, KP=_c(rc.KP),
        KD=_c(separated_rate_gains(rc.KD, model.inertia.M, model.structure.K,
                                   rc.structural_filter)),
        feedforward=int(FEEDFORWARD[str(rc.feedforward)]), trim_T=_c(trim_T),
        K=np.zeros((1, 2 * n_prop, 2 * n + 3)) if not lqr
        else _c(np.stack([d.K for d in lqr])),
        z_trim=np.zeros((1, 2 * n)) if not lqr else _c(np.stack([d.z_trim for d in lqr])),
        T_trim=np.zeros((1, 2 * n_prop)) if not lqr else _c(np.stack([d.T_trim for d in lqr])),
        e_clip=np.full(2 * n, np.inf) if not lqr else _c(_e_clip(lqr[0].e_clip, n, rc.lqr)),
        speeds=np.zeros(1) if not lqr else np.array([d.speed for d in lqr], float),
        i_clip=np.zeros(3) if not lqr or not lqr[0].integral else np.full(
            3, (rc.lqr.clip if rc.lqr.integral_clip is None else rc.lqr.integral_clip)
            * rc.lqr.position_m * rc.lqr.integral_time_s),
        clip_channel=int(rc.lqr.clip_mode == "channel"))
    return Controller(
        model=model,
        reference=Reference(p0=_c(rc.reference_start_m), v=_c(rc.reference_velocity_m_s),
                              psi=float(rc.psi_ref_rad), guided=int(guidance is not None),
                              G=np.zeros((1, 12)) if guidance is None else _c(guidance),
                              Ts=rc.Ts_s),
        law=law,
        allocator=Allocator(kind=rc.allocation.code, deformed=int(rc.deformed_allocation),
                              rows=int(rows), B0_pinv=_c(np.linalg.pinv(B0r)),
                              W=_c(allocation_weights(B0)),
                              qp_iter=int(qp_iter), qp_tol=float(qp_tol),
                              damping=DIRECT_DAMPING),
        observer=Observer(kind=rc.observer.code, Lam=rc.observer_gain * np.eye(n),
                            L=np.array([3 * w, 3 * w * w, w**3])),
        limits=limits_part(vehicle, rc.actuators),
        filter=design_filter(model.inertia.M, model.structure.K, rc.Ts_s,
                             rc.structural_filter),
        mpc=mpc_part(mpc, rc, limits_part(vehicle, rc.actuators)),
    )


def mpc_part(designs: list | None, rc: ResolvedCase, limits: Limits) -> MPC:
    """The MPC part of the designs (pipeline.sim.mpc.MPCDesign, one per schedule speed), or
    the empty one (size 0) for another law."""
    if not designs:
        return MPC(H=np.zeros((1, 0, 0)), F=np.zeros((1, 0, 0)), G=np.zeros((1, 0, 0)),
                   L=np.ones(1), horizon=0, hold=1, max_iter=0, tol=1.0, lag=0,
                   half_step=np.inf, start=np.zeros(0), shift=1)
    d0 = designs[0]
    hold = int(round(d0.sample_s / rc.Ts_s))
    return MPC(H=_c(np.stack([d.H for d in designs])), F=_c(np.stack([d.F for d in designs])),
               G=_c(np.stack([d.G for d in designs])), L=_c([d.L for d in designs]),
               horizon=int(d0.horizon), hold=hold, max_iter=int(rc.mpc.max_iterations),
               tol=float(rc.mpc.tolerance_N), lag=int(d0.lag_s > 0),
               half_step=float(limits.mu_rate_max * d0.sample_s), start=_c(d0.start),
               shift=int(np.all(np.diff(d0.start) == 1)))
