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
import math
import time
from dataclasses import asdict, dataclass

import numpy as np
import xarray as xr

from ..core.codes import N_RIGID
from ..core.geometry import allocation_matrix
from ..core.layout import MODES, POS, QUAT, RATE, VEL, n_state
from ..core.parts import Controller, Plant, Wind, sizes
from ..core.rigid import euler_to_quat, quat_to_euler
from ..errors import NumericalError, PipelineError
from ..options import (
    DEFAULT_SCHEDULE_M_S,
    CaseOptions,
    Deformation,
    Initial,
    LawKind,
    ObserverKind,
    OnDivergence,
    ResolvedCase,
    resolve,
)
from ..options import _plain as plain
from ..vehicle import Vehicle
from .build import (
    build_controller,
    build_plant,
    limits_part,
    model_of,
    shares_forces,
    trim_thrust,
    with_coupling,
    with_truth,
)
from .loop import ALLOCATION, NUMERICAL, OK, STATUS, History, drive, drive_segments
from .result import SimulationResult
from .run_metrics import names as metric_names
from .table_range import check_speeds, table_range
from .trim import trim as plant_trim
from .wind import wind_series

log = logging.getLogger(__name__)
SETUP_FAILED = "numerical failure: the case's setup"
"""The status of a case whose setup raised :class:`pipeline.errors.NumericalError`."""


def initial_state(rc: ResolvedCase, nq: int, q0: np.ndarray | None = None) -> np.ndarray:
    """x(0): on the track at t = 0 (position, heading, the track's speed forward, the
    modes at q0 (None: undeformed); moved by the case's initial offsets, rotation,
    sideslip and speed error), or at rest at the origin, undeformed (moved by the offsets
    and rotation)."""
    x = np.zeros(n_state(nq))
    d_phi, d_theta, d_psi = rc.initial_rotation_rad
    if rc.initial == Initial.ON_TRACK:
        x[POS:POS + 3] = rc.reference_start_m
        x[QUAT:QUAT + 4] = euler_to_quat(d_phi, d_theta, rc.psi_ref_rad + d_psi)
        V = rc.speed_m_s + rc.initial_speed_error_m_s
        x[VEL] = V * math.cos(rc.initial_sideslip_rad)
        x[VEL + 1] = V * math.sin(rc.initial_sideslip_rad)
        if q0 is not None:
            x[MODES:MODES + nq] = q0
    else:
        x[QUAT:QUAT + 4] = euler_to_quat(d_phi, d_theta, d_psi)
    x[POS:POS + 3] += np.asarray(rc.initial_offset_m, float)
    return x


@dataclass
class CaseSetup:
    """What the compiled loop needs for one case, and what the Dataset records of it."""

    resolved: ResolvedCase
    plant: Plant
    ctrl: Controller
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
    table_reason = check_speeds(table, rc.speed_m_s, rc.speed_m_s if rc.initial ==
                                Initial.ON_TRACK else 0.0, rc, name)
    wt, wv = wind_series(rc.wind, rc.duration_s, rc.Ts_s, rc.speed_m_s, rc.psi_ref_rad)
    popts = rc.plant
    pkey = ("plant", popts)
    if cache is not None and pkey in cache:
        plant, fast = cache[pkey]
        plant = plant._replace(wind=Wind(t=np.ascontiguousarray(wt, dtype=float),
                                           v=np.ascontiguousarray(wv, dtype=float)))
    else:
        plant, fast = build_plant(vehicle, table, basis, popts, wt, wv)
        if cache is not None:
            cache[pkey] = (plant, fast)
    trim = trim_thrust(plant, rc.speed_m_s, rc.psi_ref_rad, rc.open_loop_thrust)
    # the controller's model: the nominal plant as the controller knows it (its mounts); a
    # designed law is designed on it, not on the plant's truth (which may depart from the
    # nominal plant: rc.truth, the robustness studies)
    model = model_of(plant, vehicle, basis, rc.model_mount_shapes, rc.model_thrust_model)
    plant = with_truth(plant, basis, vehicle, rc.plant, rc.truth)
    if rc.aeroelastic.coupling:
        plant = with_coupling(plant, basis, table)
    designs = design = None
    nq = plant.structure.K.shape[0]
    mpcs = None
    if rc.law in (LawKind.LQR, LawKind.MPC):
        speeds = rc.lqr.schedule_m_s or (DEFAULT_SCHEDULE_M_S if rc.guided else ())
        lim = limits_part(vehicle, rc.actuators)
        dkey = ("lqr", pkey, rc.model_mount_shapes, rc.model_thrust_model, rc.speed_m_s,
                rc.psi_ref_rad, rc.lqr, tuple(speeds),
                tuple(wv[0]) if len(wv) else (0.0, 0.0, 0.0), lim.f_max, lim.mu_rate_max)
        if cache is not None and dkey in cache:
            designs = cache[dkey]
        else:
            designs = design_schedule(model, (*speeds, rc.speed_m_s), rc.psi_ref_rad,
                                      rc.lqr, lim.f_max, lim.mu_rate_max)
            if cache is not None:
                cache[dkey] = designs
        design = next((d for d in designs if abs(d.speed - rc.speed_m_s) < 1e-12), None)
        if design is None:
            raise NumericalError(f"no LQR design at the case's speed {rc.speed_m_s:g} m/s (a "
                                 "residualised design there destabilises the modes); try "
                                 "lqr.design_model full or other weights")
    if rc.law == LawKind.MPC:
        mkey = ("mpc", dkey, rc.mpc, rc.Ts_s, rc.actuators)
        if cache is not None and mkey in cache:
            mpcs = cache[mkey]
        else:
            mpcs = mpc_designs(model, vehicle, rc, designs)
            if cache is not None:
                cache[mkey] = mpcs
    q0 = None
    if rc.initial == Initial.ON_TRACK and rc.initial_deformation == Deformation.TRIM:
        q0 = plant_trim(plant, rc.speed_m_s, rc.psi_ref_rad).x[MODES:MODES + nq]
    x0 = initial_state(rc, nq, q0)
    G = None
    if rc.guided:
        B0 = allocation_matrix(model.mounts, np.zeros(nq), 0)  # what the controller knows
        a_max, r_dot_max = limits(model.inertia.M, B0, vehicle.thrust_limits.f_max_N,
                                  rc.guidance.authority)
        G = line_of_sight(x0, rc.reference_start_m, np.asarray(rc.reference_velocity_m_s),
                          rc.duration_s, rc.Ts_s, rc.guidance, a_max, r_dot_max)
    ctrl = build_controller(plant, vehicle, rc, trim, lqr=designs, guidance=G, model=model,
                            mpc=mpcs)
    bounds = np.asarray(rc.bounds, float)
    if rc.law == LawKind.OPEN_LOOP:
        bounds[0] = np.inf  # no feedback: drifting off the line is the result, not a failure
    return CaseSetup(rc, plant, ctrl, x0, bounds, designs, design, G, table_reason)


def mpc_designs(model: Plant, vehicle: Vehicle, rc: ResolvedCase, designs: list) -> list:
    """The MPC's QPs (pipeline.sim.mpc.design) on each LQR design of the schedule, with the
    case's actuators' thrust lag in the prediction; NumericalError when one does not exist
    (the discrete Riccati equation has no stabilising solution)."""
    from .mpc import design as mpc_design

    tau = limits_part(vehicle, rc.actuators).tau_f if rc.mpc.prediction_lag else 0.0
    o = rc.mpc
    d_max = math.inf if o.mount_displacement_m is None else float(o.mount_displacement_m)
    out = []
    for d in designs:
        try:
            out.append(mpc_design(d, model.inertia.Minv, model.mounts.phi, tau, int(o.horizon),
                                  float(o.sample_s), d_max, tuple(o.blocks)))
        except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
            raise NumericalError(f"the MPC design at {d.speed} m/s failed ({exc}); try other "
                                 "lqr weights or mpc.sample_s (cases.<case>.mpc)") from None
    return out


def run(s: CaseSetup, record: int = 1, on_segment=None, segment_s: float = 10.0):
    """The compiled loop of a prepared case (:func:`pipeline.sim.loop.drive`); with
    ``on_segment``, recorded in segments of ``segment_s`` simulated seconds, each handed to
    ``on_segment(H, k0, k1, status)`` when done (:func:`pipeline.sim.loop.drive_segments`:
    the same numbers)."""
    rc = s.resolved
    if on_segment is not None:
        return drive_segments(s.plant, s.ctrl, s.x0, rc.Ts_s, rc.n_steps, rc.substeps,
                              s.bounds, s.shared, max(1, int(round(segment_s / rc.Ts_s))),
                              on_segment)
    return drive(s.plant, s.ctrl, s.x0, rc.Ts_s, rc.n_steps, rc.substeps, s.bounds,
                 int(record), s.shared)


def stop_reason(status: int, t_stop: float, x: np.ndarray, rc: ResolvedCase) -> str:
    """Why a run stopped, for a person: the status, when, the state it stopped in, and
    for a numerical failure what to try (the ``stop_reason`` of a Dataset and of a
    metrics row, the same text for the single case and the batch)."""
    if status == OK:
        return "ok"
    msg = f"{STATUS[status]} at t = {t_stop:.2f} s"
    if np.all(np.isfinite(x[:MODES])):
        th = quat_to_euler(x[QUAT:QUAT + 4] / max(float(np.linalg.norm(x[3:7])), 1e-300))
        msg += (f": position {np.round(x[:3], 2).tolist()} m, Euler "
                f"{np.round(np.degrees(th), 1).tolist()} deg, v "
                f"{np.round(x[VEL:VEL + 3], 2).tolist()} m/s, omega "
                f"{np.round(x[RATE:RATE + 3], 3).tolist()} rad/s")
    if status in NUMERICAL:  # an observer that blows up shows first in any output
        lam_ts = rc.observer_gain * rc.Ts_s
        eso = rc.observer_bandwidth_rad_s * rc.Ts_s / 4
        if rc.observer == ObserverKind.PAPER and lam_ts >= 2.0:
            msg += (f"; the observer's explicit update is unstable for Lambda Ts = "
                    f"{lam_ts:.3g} >= 2: lower observer_gain or Ts_s")
        elif rc.observer == ObserverKind.ESO and eso >= 0.5:
            msg += (f"; the extended-state observer's update (4 Euler substeps) is unstable "
                    f"for bandwidth x Ts / 4 = {eso:.3g}: lower observer_bandwidth_rad_s or "
                    "Ts_s")
    if status == ALLOCATION:
        msg += ("; the deformed allocation matrix B could not be pseudo-inverted: check the "
                "modal amplitudes (q) and the modal basis (fit/modal_basis.nc)")
    return msg


def simulate(vehicle: Vehicle, table: xr.Dataset, basis: xr.Dataset, case: CaseOptions,
             name: str = "case", on_segment=None, segment_s: float = 10.0
             ) -> SimulationResult:
    """Run one case (the module docstring): its :class:`pipeline.sim.result
    .SimulationResult`, whose ``to_xarray()`` is the Dataset the ``sim`` stage writes.
    ``on_segment(H, k0, k1, status)``, when given, sees each ``segment_s`` of the run as it
    completes (the live view; the result is the same); its ``start(setup)``, if it has
    one, is called first with the prepared case (:class:`CaseSetup`)."""
    try:
        s = prepare(vehicle, table, basis, case, name=name)
    except NumericalError as exc:
        return _setup_failure(vehicle, table, basis, case, name, exc)
    if on_segment is not None and hasattr(on_segment, "start"):
        on_segment.start(s)  # e.g. pipeline.recordings.live.LiveView: the prepared case
    t0 = time.perf_counter()
    r = run(s, 1, on_segment, segment_s)
    wall = time.perf_counter() - t0
    rc = s.resolved
    H = r.history
    last = r.last
    k = max(last + 1, 1)  # a case that fails at its first sample keeps its initial state
    extra = {}
    attrs = {**_case_attrs(rc, name, table),
             "rhs_evaluations": int(4 * rc.substeps * max(last, 0)), "wall_time_s": wall,
             "status": STATUS[r.status], "completed": int(r.status == OK),
             "guidance": str(rc.guidance.type), "stop_reason": "ok",
             **plant_attrs(s.plant, vehicle)}
    air = H.air[:k]
    tvars, tattrs = table_range(air[:, 0], air[:, 1], air[:, 2], table,
                                rc.max_outside_fraction, s.table_reason)
    extra.update(tvars)
    attrs.update(tattrs)
    if attrs["outside_table_flagged"]:
        log.warning("case %s: outside its aerodynamic table: %s", name,
                    attrs["outside_table_reason"])
    if s.G is not None:  # X_ref is always the track; the guidance command is kept beside it
        extra["X_command"] = (("time", "channel"), H.X_ref[:k].copy(), {
            "component_units": "m (x, y, z); rad (phi, theta, psi); m (modal)",
            "long_name": "guidance command the controller tracks (virtual vehicle converging "
            "on X_ref, pipeline.sim.guidance)"})
        X_ref = H.X_ref.copy()
        tt = np.arange(X_ref.shape[0]) * rc.Ts_s
        X_ref[:, :3] = np.asarray(rc.reference_start_m) + np.outer(
            tt, rc.reference_velocity_m_s)
        X_ref[:, 5] = rc.psi_ref_rad
        H = H._replace(X_ref=X_ref)
        attrs["guidance_options"] = json.dumps(plain(asdict(rc.guidance)), sort_keys=True)
    if s.designs is not None:
        d = s.design
        attrs.update({"lqr_schedule_m_s": json.dumps([x.speed for x in s.designs]),
                      "lqr_controllable_rank": int(d.rank),
                      "lqr_state_dim": int(d.A.shape[0]),
                      "lqr_max_closed_loop_real": float(np.max(d.closed_loop_eigs.real)),
                      "lqr_uncontrollable_eigs": json.dumps(
                          [complex(e).real for e in d.uncontrollable_eigs]),
                      "lqr_design_model": d.design_model})
        if d.design_model == "residualized":
            attrs["lqr_spillover_max_real"] = float(d.spillover_max_real)
        if d.bias is not None:
            attrs["lqr_thrust_bias_N"] = json.dumps([round(float(b), 6) for b in d.bias])
            attrs["lqr_thrust_bias_ratio"] = float(d.bias_ratio)
        elif rc.lqr.thrust_bias > 0:  # asked for, but no null space (three propellers)
            attrs["lqr_thrust_bias_N"] = "[]"
            attrs["lqr_thrust_bias_ratio"] = 0.0
    if r.status != OK:
        t_stop = (last + 1) * rc.Ts_s
        _flag_stop(attrs, rc, name, t_stop, stop_reason(r.status, t_stop, r.x, rc),
                   (k - 1) * rc.Ts_s)
    return _result(name, attrs, H, k, s.plant, vehicle, basis, r.metrics, r.controller, extra)


def _result(name: str, attrs: dict, H, k: int, plant: Plant, vehicle: Vehicle,
            basis: xr.Dataset, metrics: np.ndarray | None, state, extra: dict
            ) -> SimulationResult:
    """The SimulationResult of the first k samples of the histories H."""
    nq, _ = sizes(plant)
    modes = [str(m) for m in basis["mode"].values][:nq]
    props = list(vehicle.propeller_names)
    named = ({} if metrics is None else
             dict(zip(metric_names(props, modes), map(float, metrics))))
    Ts = float(attrs["Ts_s"])
    return SimulationResult(
        name=name, success=attrs["status"] == STATUS[OK], status=attrs["status"],
        message=attrs["stop_reason"], time=np.arange(k) * Ts, states=H.X[:k],
        inputs=H.T_applied[:k], outputs=H.X_meas[:k], metrics=named, controller_state=state,
        attrs=attrs, history=H, mount_phi=plant.mounts.phi, modes=modes, propellers=props,
        extra=extra)


def plant_attrs(plant, vehicle: Vehicle) -> dict:
    """What a reader of a case needs to know about the plant's statics: weight, buoyancy
    and heaviness (N) with where the buoyancy came from."""
    W, B = float(plant.gravity.W), float(plant.gravity.B)
    return {"weight_N": W, "buoyancy_N": B, "heaviness_N": W - B,
            "buoyancy_source": vehicle.buoyancy_source}


def _case_attrs(rc: ResolvedCase, name: str, table: xr.Dataset) -> dict:
    """The attributes that record what a case was: its options and what they resolved to."""
    return {
        "case": name, "case_options": json.dumps(rc.given, sort_keys=True),
        "controller": str(rc.controller), "elastic_gains": int(rc.elastic_gains),
        "deformed_allocation": int(rc.deformed_allocation),
        "observer": int(rc.observer != ObserverKind.NONE),
        "feedforward": str(rc.feedforward), "allocation": str(rc.allocation),
        "thrust_model": str(rc.thrust_model), "mount_shapes": str(rc.plant.mount_shapes),
        "model_thrust_model": str(rc.model_thrust_model),
        "model_mount_shapes": str(rc.model_mount_shapes),
        "allocation_rows": str(rc.allocation_rows), "initial": str(rc.initial),
        "K_P": json.dumps(list(rc.KP)), "K_D": json.dumps(list(rc.KD)),
        "Lambda": rc.observer_gain,
        "observer_type": str(rc.given.get("observer_type", "paper")),
        "observer_bandwidth_rad_s": rc.observer_bandwidth_rad_s,
        "Ts_s": rc.Ts_s, "integrator": f"RK4, {rc.substeps} step(s) per sample",
        "duration_requested_s": rc.duration_s, "aero_method": table.attrs.get("method", ""),
    }


def _flag_stop(attrs: dict, rc: ResolvedCase, name: str, t_stop: float, reason: str,
               t_last: float) -> None:
    """Record a stop in the case's attributes and the log; ``on_divergence: fail`` turns
    it into an error instead."""
    attrs.update({"stopped_at_s": t_stop, "stop_reason": reason})
    log.warning("case %s: %s; the artifact ends at the last good sample t = %.2f s", name,
                reason, t_last)
    if rc.on_divergence == OnDivergence.FAIL:
        raise PipelineError(f"case {name}: {reason}")


def _setup_failure(vehicle: Vehicle, table: xr.Dataset, basis: xr.Dataset, case: CaseOptions,
                   name: str, exc: NumericalError) -> SimulationResult:
    """The result of a case whose setup failed numerically: its initial state alone,
    no thrust, no metrics, flagged with the reason (the job and the run go on)."""
    rc0 = resolve(case, basis.sizes["mode"])
    plant, _ = build_plant(vehicle, table, basis, rc0.plant)
    nq, n_prop = sizes(plant)
    rc = resolve(case, nq)
    x0 = initial_state(rc, nq)
    n = N_RIGID + nq
    z = np.zeros
    Xm = z((1, n))
    Xm[0, :3] = x0[:3]
    Xm[0, 3:6] = quat_to_euler(x0[QUAT:QUAT + 4])
    Xref = z((1, n))
    Xref[0, :3] = rc.reference_start_m
    Xref[0, 5] = rc.psi_ref_rad
    H = History(x0[None, :], Xm, Xref, z((1, 2 * n_prop)), z((1, 2 * n_prop)), z((1, n_prop)),
                z((1, n)), z((1, n)), z((1, n)), z((1, n)), z((1, n)), z((1, n_prop)),
                z((1, 4)))
    attrs = {**_case_attrs(rc, name, table), "rhs_evaluations": 0, "wall_time_s": 0.0,
             "status": SETUP_FAILED, "completed": 0, "guidance": str(rc.guidance.type)}
    _flag_stop(attrs, rc, name, 0.0, f"{SETUP_FAILED}: {exc}", 0.0)
    return _result(name, attrs, H, 1, plant, vehicle, basis, None, None, {})
