"""One simulation case: options -> resolved case -> plant and controller -> loop -> Dataset.

A case is declared in ``config.yaml`` under ``cases`` (pipeline.options.CaseOptions
and the schema); its result is an xarray Dataset at the controller rate (100 Hz by
default) with every state, the reference, the thrust commanded and applied,
saturation flags, F_c, the applied wrench, the observer estimate D beside the
theoretical fault, the servo-elastic correction, and the mount displacements d_i
and slopes eps_i, with units and the case's parameters as attributes; the loop's
metrics (pipeline.sim.run_metrics) ride along as the variable ``loop_metrics``.

A run that diverges, or meets a numerical failure in its controller, observer
or allocation, is cut at its last good sample and flagged (``status``,
``stopped_at_s``, ``stop_reason``); so is a case whose setup fails numerically
(an LQR design that does not exist, :class:`pipeline.errors.NumericalError`):
its Dataset holds the initial state alone. Nothing NaN is written, and one
failing case never takes a job or a batch down (issue 14).
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict, dataclass

import numpy as np
import xarray as xr

from ..errors import NumericalError, PipelineError
from ..options import (
    DEFAULT_SCHEDULE_M_S,
    CaseOptions,
    Initial,
    LawKind,
    ObserverKind,
    OnDivergence,
    ResolvedCase,
    resolve,
)
from ..options import _plain as plain
from ..vehicle import N_RIGID, Vehicle
from . import parts as p
from .allocation import allocation_matrix
from .build import (
    PlantOptions,
    build_controller,
    build_plant,
    model_of,
    shares_forces,
    trim_thrust,
)
from .loop import ALLOCATION, NUMERICAL, OK, STATUS, drive
from .rigid import euler_to_quat, quat_to_euler
from .run_metrics import names as metric_names
from .table_range import check_speeds, table_range_variables
from .wind import wind_series

log = logging.getLogger(__name__)
SETUP_FAILED = "numerical failure: the case's setup"
"""The status of a case whose setup raised :class:`pipeline.errors.NumericalError`."""


def initial_state(rc: ResolvedCase, nq: int) -> np.ndarray:
    """x(0): on the track at t = 0 (position, heading, the track's speed forward,
    undeformed), or at rest at the origin."""
    o = rc.options
    x = np.zeros(p.n_state(nq))
    d_phi, d_theta, d_psi = o.initial_rotation_rad
    if o.initial == Initial.ON_TRACK:
        x[p.POS:p.POS + 3] = o.reference_start_m
        x[p.QUAT:p.QUAT + 4] = euler_to_quat(d_phi, d_theta, rc.psi_ref_rad + d_psi)
        x[p.VEL] = rc.speed_m_s
    else:
        x[p.QUAT:p.QUAT + 4] = euler_to_quat(d_phi, d_theta, d_psi)
    x[p.POS:p.POS + 3] += np.asarray(o.initial_offset_m, float)
    return x


@dataclass
class CaseSetup:
    """What the compiled loop needs for one case, and what the Dataset records of it."""

    resolved: ResolvedCase
    plant: p.Plant
    ctrl: p.Controller
    x0: np.ndarray
    bounds: np.ndarray
    designs: list | None
    design: object
    G: np.ndarray | None
    table_reason: str = ""
    """why the case flies outside its aerodynamic table's speeds, when ``outside_table:
    flag`` let it run (pipeline.sim.table_range)"""

    @property
    def shared(self) -> int:
        """1 when the controller's model differs from the plant at most in its mounts (their
        modelled forces are then the same numbers, computed once by the loop)."""
        return shares_forces(self.ctrl.model, self.plant)


def plant_options(case: CaseOptions) -> PlantOptions:
    return PlantOptions(heaviness_N=case.heaviness_N, thrust_model=case.thrust_model,
                        mount_shapes=case.mount_shapes, zeta=case.zeta,
                        stiffness_scale=case.stiffness_scale,
                        mass_model=case.mass_model, added_mass_source=case.added_mass)


def prepare(vehicle: Vehicle, table: xr.Dataset, basis: xr.Dataset, case: CaseOptions,
            cache: dict | None = None, name: str = "case") -> CaseSetup:
    """Plant, controller, initial state and bounds of a case (what :func:`simulate` runs).

    ``cache`` (a dict the caller keeps) shares the plant of cases that differ only in
    their wind, and the LQR designs of cases whose plant and wind at t = 0 agree (the
    design linearises at t = 0): the same objects a fresh build gives, built once
    (pipeline.sim.batch runs many cases).
    """
    from .guidance import limits, line_of_sight
    from .lqr import design_schedule

    rc = resolve(case, basis.sizes["mode"])
    table_reason = check_speeds(table, rc.speed_m_s, rc.speed_m_s if case.initial ==
                                Initial.ON_TRACK else 0.0, case, name)
    wt, wv = wind_series(case.wind, case.duration_s, case.Ts_s, rc.speed_m_s, rc.psi_ref_rad)
    popts = plant_options(case)
    pkey = ("plant", popts)
    if cache is not None and pkey in cache:
        plant, fast = cache[pkey]
        plant = plant._replace(wind=p.Wind(t=np.ascontiguousarray(wt, dtype=float),
                                           v=np.ascontiguousarray(wv, dtype=float)))
    else:
        plant, fast = build_plant(vehicle, table, basis, popts, wt, wv)
        if cache is not None:
            cache[pkey] = (plant, fast)
    trim = trim_thrust(plant, rc.speed_m_s, rc.psi_ref_rad, case.open_loop_thrust)
    # the controller's model: the plant as the controller knows it (its mounts); a designed
    # law is designed on it, not on the plant's truth
    model = model_of(plant, vehicle, basis, rc.model_mount_shapes, rc.model_thrust_model)
    designs = design = None
    nq = plant.structure.K.shape[0]
    if rc.law == LawKind.LQR:
        speeds = case.lqr.schedule_m_s or (DEFAULT_SCHEDULE_M_S if rc.guided else ())
        dkey = ("lqr", pkey, rc.model_mount_shapes, rc.model_thrust_model, rc.speed_m_s,
                rc.psi_ref_rad, case.lqr, tuple(speeds),
                tuple(wv[0]) if len(wv) else (0.0, 0.0, 0.0))
        if cache is not None and dkey in cache:
            designs = cache[dkey]
        else:
            designs = design_schedule(model, (*speeds, rc.speed_m_s), rc.psi_ref_rad,
                                      case.lqr)
            if cache is not None:
                cache[dkey] = designs
        design = next(d for d in designs if abs(d.speed - rc.speed_m_s) < 1e-12)
    x0 = initial_state(rc, nq)
    G = None
    if rc.guided:
        B0 = allocation_matrix(plant.mounts, np.zeros(nq), 0)
        a_max, r_dot_max = limits(plant.inertia.M, B0, vehicle.thrust_limits.f_max_N,
                                  case.guidance.authority)
        G = line_of_sight(x0, case.reference_start_m, np.asarray(rc.reference_velocity_m_s),
                          case.duration_s, case.Ts_s, case.guidance, a_max, r_dot_max)
    ctrl = build_controller(plant, vehicle, rc, trim, lqr=designs, guidance=G, model=model)
    bounds = np.asarray(case.bounds, float)
    if rc.law == LawKind.OPEN_LOOP:
        bounds[0] = np.inf  # no feedback: drifting off the line is the result, not a failure
    return CaseSetup(rc, plant, ctrl, x0, bounds, designs, design, G, table_reason)


def run(s: CaseSetup, record: int = 1):
    """The compiled loop of a prepared case (:func:`pipeline.sim.loop.drive`)."""
    o = s.resolved.options
    return drive(s.plant, s.ctrl, s.x0, float(o.Ts_s), int(s.resolved.n_steps),
                 int(o.substeps), s.bounds, int(record), s.shared)


def stop_reason(status: int, t_stop: float, x: np.ndarray, case: CaseOptions) -> str:
    """Why a run stopped, for a person: the status, when, the state it stopped in, and
    for a numerical failure what to try (the ``stop_reason`` of a Dataset and of a
    metrics row, the same text for the single case and the batch)."""
    if status == OK:
        return "ok"
    msg = f"{STATUS[status]} at t = {t_stop:.2f} s"
    if np.all(np.isfinite(x[:p.MODES])):
        th = quat_to_euler(x[p.QUAT:p.QUAT + 4] / max(float(np.linalg.norm(x[3:7])), 1e-300))
        msg += (f": position {np.round(x[:3], 2).tolist()} m, Euler "
                f"{np.round(np.degrees(th), 1).tolist()} deg, v "
                f"{np.round(x[p.VEL:p.VEL + 3], 2).tolist()} m/s, omega "
                f"{np.round(x[p.RATE:p.RATE + 3], 3).tolist()} rad/s")
    if status in NUMERICAL:  # an observer that blows up shows first in any output
        lam_ts = case.observer_gain * case.Ts_s
        eso = case.observer_bandwidth_rad_s * case.Ts_s / 4
        if str(case.observer_type) == "paper" and lam_ts >= 2.0:
            msg += (f"; the observer's explicit update is unstable for Lambda Ts = "
                    f"{lam_ts:.3g} >= 2: lower observer_gain or Ts_s")
        elif str(case.observer_type) == "eso" and eso >= 0.5:
            msg += (f"; the extended-state observer's update (4 Euler substeps) is unstable "
                    f"for bandwidth x Ts / 4 = {eso:.3g}: lower observer_bandwidth_rad_s or "
                    "Ts_s")
    if status == ALLOCATION:
        msg += ("; the deformed allocation matrix B could not be pseudo-inverted: check the "
                "modal amplitudes (q) and the modal basis (fit/modal_basis.nc)")
    return msg


def simulate(vehicle: Vehicle, table: xr.Dataset, basis: xr.Dataset, case: CaseOptions,
             name: str = "case") -> xr.Dataset:
    """Run one case and return its Dataset (see the module docstring)."""
    try:
        s = prepare(vehicle, table, basis, case, name=name)
    except NumericalError as exc:
        return _setup_failure(vehicle, table, basis, case, name, exc)
    t0 = time.perf_counter()
    r = run(s, 1)
    wall = time.perf_counter() - t0
    rc = s.resolved
    H = r.history
    last = r.last
    k = max(last + 1, 1)  # a case that fails at its first sample keeps its initial state
    X_ref, X_cmd = H.X_ref, None
    if s.G is not None:  # X_ref is always the track; the guidance command is kept beside it
        X_cmd = X_ref[:k].copy()
        X_ref = X_ref.copy()
        tt = np.arange(X_ref.shape[0]) * case.Ts_s
        X_ref[:, :3] = np.asarray(case.reference_start_m) + np.outer(
            tt, rc.reference_velocity_m_s)
        X_ref[:, 5] = rc.psi_ref_rad
    ds = _dataset(s.plant, vehicle, basis, H._replace(X_ref=X_ref), k, case.Ts_s)
    ds.attrs.update(_case_attrs(rc, name, table))
    ds.attrs.update({
        "rhs_evaluations": int(4 * case.substeps * max(last, 0)), "wall_time_s": wall,
        "status": STATUS[r.status], "completed": int(r.status == OK),
        "guidance": str(case.guidance.type), "stop_reason": "ok",
        **plant_attrs(s.plant, vehicle),
    })
    _add_metrics(ds, r.metrics, vehicle)
    table_range_variables(ds, table, case, s.table_reason)
    if ds.attrs["outside_table_flagged"]:
        log.warning("case %s: outside its aerodynamic table: %s", name,
                    ds.attrs["outside_table_reason"])
    if X_cmd is not None:
        ds["X_command"] = (("time", "channel"), X_cmd, {
            "units": "m, rad, m kg1/2", "long_name": "guidance command the controller tracks "
            "(virtual vehicle converging on X_ref, pipeline.sim.guidance)"})
        ds.attrs["guidance_options"] = json.dumps(plain(asdict(case.guidance)), sort_keys=True)
    if s.designs is not None:
        d = s.design
        ds.attrs["lqr_schedule_m_s"] = json.dumps([x.speed for x in s.designs])
        ds.attrs.update({"lqr_controllable_rank": int(d.rank),
                         "lqr_state_dim": int(d.A.shape[0]),
                         "lqr_max_closed_loop_real": float(np.max(d.closed_loop_eigs.real)),
                         "lqr_uncontrollable_eigs": json.dumps(
                             [complex(e).real for e in d.uncontrollable_eigs])})
    if r.status != OK:
        t_stop = (last + 1) * case.Ts_s
        _flag_stop(ds, case, name, t_stop, stop_reason(r.status, t_stop, r.x, case))
    return ds


def plant_attrs(plant, vehicle: Vehicle) -> dict:
    """What a reader of a case needs to know about the plant's statics: weight, buoyancy
    and heaviness (N) with where the buoyancy came from."""
    W, B = float(plant.gravity.W), float(plant.gravity.B)
    return {"weight_N": W, "buoyancy_N": B, "heaviness_N": W - B,
            "buoyancy_source": vehicle.buoyancy_source}


def _add_metrics(ds: xr.Dataset, values: np.ndarray, vehicle: Vehicle) -> None:
    """The loop's metrics array (pipeline.sim.run_metrics) as the variable loop_metrics."""
    ds["loop_metrics"] = (("metric",), np.asarray(values, float), {
        "units": "mixed (in the names)", "long_name": "metrics the compiled loop accumulated "
        "at every sample (pipeline.sim.run_metrics; the batch computes the same)"})
    ds.coords["metric"] = metric_names(vehicle.propeller_names, list(map(str, ds["mode"].values)))


def _case_attrs(rc: ResolvedCase, name: str, table: xr.Dataset) -> dict:
    """The attributes that record what a case was: its options and what they resolved to."""
    o = rc.options
    return {
        "case": name, "case_options": json.dumps(o.to_dict(), sort_keys=True),
        "controller": str(o.controller), "elastic_gains": int(rc.elastic_gains),
        "deformed_allocation": int(rc.deformed_allocation),
        "observer": int(rc.observer != ObserverKind.NONE),
        "feedforward": str(rc.feedforward), "allocation": str(rc.allocation),
        "thrust_model": str(rc.thrust_model), "mount_shapes": str(o.mount_shapes),
        "model_thrust_model": str(rc.model_thrust_model),
        "model_mount_shapes": str(rc.model_mount_shapes),
        "allocation_rows": str(o.allocation_rows), "initial": str(o.initial),
        "K_P": json.dumps(list(rc.KP)), "K_D": json.dumps(list(rc.KD)),
        "Lambda": o.observer_gain, "observer_type": str(o.observer_type),
        "observer_bandwidth_rad_s": o.observer_bandwidth_rad_s,
        "Ts_s": o.Ts_s, "integrator": f"RK4, {o.substeps} step(s) per sample",
        "duration_requested_s": o.duration_s, "aero_method": table.attrs.get("method", ""),
    }


def _flag_stop(ds: xr.Dataset, case: CaseOptions, name: str, t_stop: float, reason: str):
    """Record a stop in the Dataset's attributes and the log; ``on_divergence: fail``
    turns it into an error instead."""
    ds.attrs.update({"stopped_at_s": t_stop, "stop_reason": reason})
    log.warning("case %s: %s; the artifact ends at the last good sample t = %.2f s", name,
                reason, float(ds["time"].values[-1]))
    if case.on_divergence == OnDivergence.FAIL:
        raise PipelineError(f"case {name}: {reason}")


def _setup_failure(vehicle: Vehicle, table: xr.Dataset, basis: xr.Dataset, case: CaseOptions,
                   name: str, exc: NumericalError) -> xr.Dataset:
    """The Dataset of a case whose setup failed numerically: its initial state alone,
    no thrust, flagged with the reason (the job and the run go on)."""
    plant, _ = build_plant(vehicle, table, basis, plant_options(case))
    nq, n_prop = p.sizes(plant)
    rc = resolve(case, nq)
    x0 = initial_state(rc, nq)
    n = N_RIGID + nq
    z = np.zeros
    Xm = z((1, n))
    Xm[0, :3] = x0[:3]
    Xm[0, 3:6] = quat_to_euler(x0[p.QUAT:p.QUAT + 4])
    Xref = z((1, n))
    Xref[0, :3] = case.reference_start_m
    Xref[0, 5] = rc.psi_ref_rad
    from .loop import History

    H = History(x0[None, :], Xm, Xref, z((1, 2 * n_prop)), z((1, 2 * n_prop)), z((1, n_prop)),
                z((1, n)), z((1, n)), z((1, n)), z((1, n)), z((1, n)), z((1, n_prop)),
                z((1, 4)))
    ds = _dataset(plant, vehicle, basis, H, 1, case.Ts_s)
    ds.attrs.update(_case_attrs(rc, name, table))
    ds.attrs.update({"rhs_evaluations": 0, "wall_time_s": 0.0, "status": SETUP_FAILED,
                     "completed": 0, "guidance": str(case.guidance.type)})
    _flag_stop(ds, case, name, 0.0, f"{SETUP_FAILED}: {exc}")
    return ds


def _dataset(plant: p.Plant, vehicle: Vehicle, basis: xr.Dataset, H, k: int,
             Ts: float) -> xr.Dataset:
    """The Dataset of the first k samples of the histories H (pipeline.sim.loop.History)."""
    nq, n_prop = p.sizes(plant)
    X = H.X[:k]
    t = np.arange(k) * Ts
    modes = [str(m) for m in basis["mode"].values][:nq]
    channels = ["x", "y", "z", "phi", "theta", "psi", *modes]
    rows = ["Fx", "Fy", "Fz", "L", "M", "N", *modes]
    q = X[:, p.MODES:p.MODES + nq]
    d = np.einsum("iam,km->kia", plant.mounts.phi, q)
    Tcmd, Tsat = H.T_cmd[:k], H.T_applied[:k]
    f_cmd = np.hypot(Tcmd[:, :n_prop], Tcmd[:, n_prop:])
    mu_cmd = np.arctan2(Tcmd[:, n_prop:], Tcmd[:, :n_prop])
    f = np.hypot(Tsat[:, :n_prop], Tsat[:, n_prop:])
    mu = np.arctan2(Tsat[:, n_prop:], Tsat[:, :n_prop])
    aero = H.air[:k]

    def v(data, dims, units, long_name):
        return (dims, data, {"units": units, "long_name": long_name})

    qu = "m kg1/2"
    wr = "N, N m, N kg-1/2"
    return xr.Dataset(
        {
            "position": v(X[:, :3], ("time", "axis"), "m", "position, inertial (north, east, "
                          "down)"),
            "quaternion": v(X[:, p.QUAT:p.QUAT + 4], ("time", "quat"), "1",
                            "attitude quaternion [w x y z], body to inertial"),
            "velocity": v(X[:, p.VEL:p.VEL + 3], ("time", "axis"), "m s-1",
                          "body velocity [u v w]"),
            "angular_rate": v(X[:, p.RATE:p.RATE + 3], ("time", "axis"), "rad s-1",
                              "body rates [p q r]"),
            "q": v(q, ("time", "mode"), qu, "modal coordinates"),
            "q_dot": v(X[:, p.MODES + nq:], ("time", "mode"), "m kg1/2 s-1",
                       "modal velocities"),
            "X": v(H.X_meas[:k], ("time", "channel"), "m, rad, m kg1/2",
                   "tracked channels [x y z phi theta psi q...]"),
            "X_ref": v(H.X_ref[:k], ("time", "channel"), "m, rad, m kg1/2", "reference X_c"),
            "f_cmd": v(f_cmd, ("time", "propeller"), "N", "commanded thrust magnitude"),
            "mu_cmd": v(mu_cmd, ("time", "propeller"), "rad", "commanded vectoring angle"),
            "f": v(f, ("time", "propeller"), "N", "applied (saturated) thrust magnitude"),
            "mu": v(mu, ("time", "propeller"), "rad", "applied vectoring angle"),
            "saturated": v(H.saturated[:k].astype(np.int8), ("time", "propeller"), "1",
                           "thrust limit active (1)"),
            "F_c": v(H.F_c[:k], ("time", "wrench"), wr, "control demand F_c = U - F_com - D"),
            "applied_wrench": v(H.applied_wrench[:k], ("time", "wrench"), wr,
                                "thrust wrench and generalised force the plant receives"),
            "D": v(H.D[:k], ("time", "wrench"), wr, "disturbance-observer estimate"),
            "fault_theory": v(H.fault[:k], ("time", "wrench"), wr,
                              "theoretical thrust fault: actual - B T_sat"),
            "servo_elastic_correction": v(H.servo_elastic_correction[:k], ("time", "wrench"),
                                          wr, "thrust wrench without deformation minus with"),
            "mount_displacement": v(d, ("time", "propeller", "axis"), "m",
                                    "elastic displacement d_i at the mounts"),
            "mount_slope": v(H.mount_slope[:k], ("time", "propeller"), "rad",
                             "lateral bending slope eps_i at the mounts"),
            "airspeed": v(aero[:, 0], ("time",), "m s-1", "air-relative speed"),
            "alpha": v(aero[:, 1], ("time",), "rad", "angle of attack"),
            "beta": v(aero[:, 2], ("time",), "rad", "sideslip angle"),
            "x_cp": v(aero[:, 3], ("time",), "m", "centre of pressure on the hull axis"),
        },
        coords={"time": ("time", t, {"units": "s", "long_name": "simulation time"}),
                "axis": ["x", "y", "z"], "quat": ["w", "x", "y", "z"], "mode": modes,
                "channel": channels, "wrench": rows, "propeller": vehicle.propeller_names},
    )

