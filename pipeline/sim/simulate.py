"""One simulation case: options -> plant and controller -> compiled loop -> Dataset.

A case is declared in ``config.yaml`` under ``cases`` (see the schema); its
result is an xarray Dataset at the controller rate (100 Hz by default) with
every state, the reference, the thrust commanded and applied, saturation
flags, F_c, the applied wrench, the observer estimate D beside the theoretical
fault, the servo-elastic correction, and the mount displacements d_i and
slopes eps_i, with units and the case's parameters as attributes.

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
from dataclasses import asdict, dataclass, field

import numpy as np
import xarray as xr

from ..errors import ConfigError, NumericalError
from ..manifest import Manifest
from .loop import ALLOCATION, NUMERICAL, OK, STATUS, run_loop
from .model import GAINS, PlantOptions, build_controller, build_plant
from .rigid import euler_to_quat, quat_to_euler
from .wind import wind_series

log = logging.getLogger(__name__)
SETUP_FAILED = "numerical failure: the case's setup"
"""The status of a case whose setup raised :class:`pipeline.errors.NumericalError`."""
CONTROLLERS = ("open_loop", "ttc", "sec", "sec_pitch", "lqr")


@dataclass(frozen=True)
class CaseOptions:
    """A simulation case (config.yaml ``cases.<name>``; units in the names)."""

    controller: str = "sec"
    elastic_gains: bool | None = None
    deformed_allocation: bool | None = None
    observer: bool | None = None
    observer_gain: float = 1.0
    observer_type: str = "paper"
    observer_bandwidth_rad_s: float = 80.0
    feedforward: str = "paper"
    allocation: str = "pinv"
    KP: tuple[float, ...] | None = None
    KD: tuple[float, ...] | None = None
    initial: str = "on_track"
    initial_speed_m_s: float | None = None
    duration_s: float = 300.0
    Ts_s: float = 0.01
    substeps: int = 1
    thrust_model: str = "paper"
    heaviness_N: float = 0.0
    zeta: float | None = None
    wind: dict = field(default_factory=lambda: {"type": "none"})
    reference_start_m: tuple[float, float, float] = (5.0, 7.0, 0.0)
    reference_velocity_m_s: tuple[float, float, float] = (3.0, 4.0, 0.0)
    bounds: tuple[float, float, float, float] = (2000.0, 100.0, 10.0, 1e4)
    on_divergence: str = "truncate"
    lqr: dict = field(default_factory=dict)
    guidance: dict = field(default_factory=lambda: {"type": "none"})

    @classmethod
    def from_dict(cls, d: dict) -> CaseOptions:
        names = {f for f in cls.__dataclass_fields__}
        unknown = set(d) - names
        if unknown:
            raise ConfigError(f"unknown case option(s) {sorted(unknown)}; expected "
                              f"{sorted(names)}", "config.yaml", column="cases")
        d = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        c = cls(**d)
        if c.controller not in CONTROLLERS:
            raise ConfigError(f"unknown controller {c.controller!r}; expected {CONTROLLERS}",
                              "config.yaml", column="cases.controller")
        return c


def _trim_thrust(P, fast, V: float) -> np.ndarray:
    """Open-loop thrust: equal forward thrust on the six propellers balancing the drag at V."""
    c = fast(V, 0.0, 0.0)
    drag = -0.5 * P.rho * V * V * P.S * c[0]
    Tv = np.zeros((6, 2))
    Tv[:, 0] = max(drag, 0.0) / 6
    return Tv


def _initial_state(case: CaseOptions, nq: int, psi_ref: float, speed: float) -> np.ndarray:
    x = np.zeros(13 + 2 * nq)
    if case.initial == "on_track":
        x[:3] = case.reference_start_m
        x[3:7] = euler_to_quat(0.0, 0.0, psi_ref)
        x[7] = speed
    elif case.initial == "rest":
        x[3:7] = euler_to_quat(0.0, 0.0, 0.0)
    else:
        raise ConfigError(f"unknown initial state {case.initial!r}; expected on_track or rest",
                          "config.yaml", column="cases.initial")
    return x


def _guidance(case: CaseOptions, P, manifest: Manifest, x0, speed, psi_ref, v_ref):
    """The sampled guidance reference of a case (None: the paper's reference)."""
    from .control import allocation_matrix
    from .guidance import GuidanceOptions, limits, line_of_sight

    try:
        g = GuidanceOptions(**case.guidance)
    except TypeError as exc:
        raise ConfigError(f"bad guidance options {case.guidance}: {exc}", "config.yaml",
                          column="cases.guidance") from None
    if g.type == "none":
        return None, g
    if g.type != "line_of_sight":
        raise ConfigError(f"unknown guidance type {g.type!r}; expected none or line_of_sight",
                          "config.yaml", column="cases.guidance.type")
    if case.controller == "open_loop":
        raise ConfigError("guidance needs a closed-loop controller (open_loop has none)",
                          "config.yaml", column="cases.guidance")
    f_max = float(manifest.data["vehicle"]["thrust_limits"]["f_max_N"])
    a_max, r_dot_max = limits(P.M, allocation_matrix(P, np.zeros(P.nq), 0), f_max, g.authority)
    G = line_of_sight(x0, case.reference_start_m, v_ref, case.duration_s, case.Ts_s, g,
                      a_max, r_dot_max)
    return G, g


@dataclass
class CaseSetup:
    """What the compiled loop needs for one case, and what the Dataset records of it."""

    P: object
    C: object
    x0: np.ndarray
    bounds: np.ndarray
    n_steps: int
    kp: list
    kd: list
    elastic: bool
    deformed: bool
    observer: bool
    designs: list | None
    design: object
    G: np.ndarray | None
    gopts: object
    v_ref: np.ndarray
    psi_ref: float


def prepare(manifest: Manifest, table: xr.Dataset, basis: xr.Dataset, case: CaseOptions,
            cache: dict | None = None) -> CaseSetup:
    """Plant, controller, initial state and bounds of a case (what :func:`simulate` runs).

    ``cache`` (a dict the caller keeps) shares the plant of cases that differ only in
    their wind, and the LQR designs of cases whose plant and wind at t = 0 agree (the
    design linearises at t = 0): the same objects a fresh build gives, built once
    (pipeline.sim.batch runs many cases).
    """
    v_ref = np.asarray(case.reference_velocity_m_s, float)
    psi_ref = math.atan2(v_ref[1], v_ref[0])
    speed = float(np.linalg.norm(v_ref))
    if case.controller == "open_loop" and case.initial_speed_m_s is not None:
        speed = float(case.initial_speed_m_s)
        v_ref = speed * np.array([math.cos(psi_ref), math.sin(psi_ref), 0.0])
    n_steps = int(round(case.duration_s / case.Ts_s))
    wt, wv = wind_series(case.wind, case.duration_s, case.Ts_s, speed, psi_ref)
    popts = PlantOptions(heaviness_N=case.heaviness_N, thrust_model=case.thrust_model,
                         zeta=case.zeta)
    pkey = ("plant", case.heaviness_N, case.thrust_model, case.zeta)
    if cache is not None and pkey in cache:
        P, fast = cache[pkey]
        P = P._replace(wind_t=np.ascontiguousarray(wt, dtype=float),
                       wind_v=np.ascontiguousarray(wv, dtype=float))
    else:
        P, fast = build_plant(manifest, table, basis, popts, wt, wv)
        if cache is not None:
            cache[pkey] = (P, fast)
    preset = {"open_loop": "ttc", "lqr": "sec_pitch"}.get(case.controller, case.controller)
    kp, kd = GAINS[preset]
    kp = list(case.KP) if case.KP is not None else list(kp)
    kd = list(case.KD) if case.KD is not None else list(kd)
    sec = case.controller in ("sec", "sec_pitch", "lqr")
    elastic = sec if case.elastic_gains is None else case.elastic_gains
    if not elastic:
        kp[6:], kd[6:] = [0.0] * (len(kp) - 6), [0.0] * (len(kd) - 6)
    deformed = sec if case.deformed_allocation is None else case.deformed_allocation
    observer = sec if case.observer is None else case.observer
    if case.feedforward not in ("paper", "keep_restoring"):
        raise ConfigError(f"unknown feedforward {case.feedforward!r}", "config.yaml",
                          column="cases.feedforward")
    if case.observer_type not in ("paper", "eso"):
        raise ConfigError(f"unknown observer_type {case.observer_type!r}; expected paper or "
                          "eso", "config.yaml", column="cases.observer_type")
    trim = _trim_thrust(P, fast, speed)
    designs = None
    if case.controller == "lqr":
        from .lqr import DEFAULT_SCHEDULE_M_S, LQRWeights, design_schedule

        lq = {k: tuple(v) if isinstance(v, list) else v for k, v in case.lqr.items()}
        try:
            weights = LQRWeights(**lq)
        except TypeError as exc:
            raise ConfigError(f"bad lqr weights {case.lqr}: {exc}", "config.yaml",
                              column="cases.lqr") from None
        guided = case.guidance.get("type", "none") != "none"
        speeds = weights.schedule_m_s or (DEFAULT_SCHEDULE_M_S if guided else ())
        dkey = ("lqr", pkey, speed, psi_ref, repr(weights), tuple(speeds),
                tuple(wv[0]) if len(wv) else (0.0, 0.0, 0.0))
        if cache is not None and dkey in cache:
            designs = cache[dkey]
        else:
            designs = design_schedule(P, (*speeds, speed), psi_ref, weights)
            if cache is not None:
                cache[dkey] = designs
        design = next(d for d in designs if abs(d.z_trim[6 + P.nq] - speed) < 1e-12)
    mode = {"open_loop": 0, "lqr": 2}.get(case.controller, 1)
    x0 = _initial_state(case, P.nq, psi_ref, speed)
    G, gopts = _guidance(case, P, manifest, x0, speed, psi_ref, v_ref)
    C = build_controller(P, manifest, mode, kp, kd,
                         case.observer_gain, deformed, observer, case.feedforward,
                         case.reference_start_m, v_ref, psi_ref, trim,
                         allocation=case.allocation, eso=case.observer_type == "eso",
                         eso_bandwidth=case.observer_bandwidth_rad_s, lqr=designs,
                         guidance=G, Ts=case.Ts_s)
    bounds = np.asarray(case.bounds, float)
    if case.controller == "open_loop":
        bounds[0] = np.inf  # no feedback: drifting off the line is the result, not a failure
    return CaseSetup(P, C, x0, bounds, n_steps, kp, kd, elastic, deformed, observer, designs,
                     design if designs is not None else None, G, gopts, v_ref, psi_ref)


def stop_reason(status: int, t_stop: float, x: np.ndarray, case: CaseOptions) -> str:
    """Why a run stopped, for a person: the status, when, the state it stopped in, and
    for a numerical failure what to try (the ``stop_reason`` of a Dataset and of a
    metrics row, the same text for the single case and the batch)."""
    if status == OK:
        return "ok"
    msg = f"{STATUS[status]} at t = {t_stop:.2f} s"
    if np.all(np.isfinite(x[:13])):
        th = quat_to_euler(x[3:7] / max(float(np.linalg.norm(x[3:7])), 1e-300))
        msg += (f": position {np.round(x[:3], 2).tolist()} m, Euler "
                f"{np.round(np.degrees(th), 1).tolist()} deg, v {np.round(x[7:10], 2).tolist()}"
                f" m/s, omega {np.round(x[10:13], 3).tolist()} rad/s")
    if status in NUMERICAL:  # an observer that blows up shows first in any output
        if case.observer_type == "paper" and case.observer_gain * case.Ts_s >= 2.0:
            msg += (f"; the observer's explicit update is unstable for Lambda Ts = "
                    f"{case.observer_gain * case.Ts_s:.3g} >= 2: lower observer_gain or Ts_s")
        elif case.observer_type == "eso" and case.observer_bandwidth_rad_s * case.Ts_s / 4 >= 0.5:
            msg += (f"; the extended-state observer's update (4 Euler substeps) is unstable "
                    f"for bandwidth x Ts / 4 = {case.observer_bandwidth_rad_s * case.Ts_s / 4:.3g}"
                    ": lower observer_bandwidth_rad_s or Ts_s")
    if status == ALLOCATION:
        msg += ("; the deformed allocation matrix B could not be pseudo-inverted: check the "
                "modal amplitudes (q) and the modal basis (fit/modal_basis.nc)")
    return msg


def simulate(manifest: Manifest, table: xr.Dataset, basis: xr.Dataset, case: CaseOptions,
             name: str = "case") -> xr.Dataset:
    """Run one case and return its Dataset (see the module docstring)."""
    try:
        s = prepare(manifest, table, basis, case)
    except NumericalError as exc:
        return _setup_failure(manifest, table, basis, case, name, exc)
    P, C, x0, bounds, n_steps = s.P, s.C, s.x0, s.bounds, s.n_steps
    kp, kd, elastic, deformed, observer = s.kp, s.kd, s.elastic, s.deformed, s.observer
    designs, design, G, gopts = s.designs, s.design, s.G, s.gopts
    v_ref, psi_ref = s.v_ref, s.psi_ref
    t0 = time.perf_counter()
    out = run_loop(P, C, x0, case.Ts_s, n_steps, case.substeps, bounds)
    wall = time.perf_counter() - t0
    (X, Xref, Xm, Tcmd, Tsat, sat, Fc, Dh, Ftf, Fse, Wap, eps, air, status, last, xbad) = out
    k = max(last + 1, 1)  # a case that fails at its first sample keeps its initial state
    Xcmd = None
    if G is not None:  # X_ref is always the track; the guidance command is kept beside it
        Xcmd = Xref[:k].copy()
        Xref = Xref.copy()
        tt = np.arange(Xref.shape[0]) * case.Ts_s
        Xref[:, :3] = np.asarray(case.reference_start_m) + np.outer(tt, v_ref)
        Xref[:, 5] = psi_ref
    ds = _dataset(P, basis, manifest, X[:k], Xref[:k], Xm[:k], Tcmd[:k], Tsat[:k], sat[:k],
                  Fc[:k], Dh[:k], Ftf[:k], Fse[:k], Wap[:k], eps[:k], air[:k], case.Ts_s)
    ds.attrs.update(_case_attrs(case, name, kp, kd, elastic, deformed, observer, table))
    ds.attrs.update({
        "rhs_evaluations": int(4 * case.substeps * max(last, 0)), "wall_time_s": wall,
        "status": STATUS[status], "completed": int(status == OK), "guidance": gopts.type,
        "stop_reason": "ok",
    })
    if Xcmd is not None:
        ds["X_command"] = (("time", "channel"), Xcmd, {
            "units": "m, rad, m kg1/2", "long_name": "guidance command the controller tracks "
            "(virtual vehicle converging on X_ref, pipeline.sim.guidance)"})
        ds.attrs["guidance_options"] = json.dumps(asdict(gopts), sort_keys=True)
    if designs is not None:
        ds.attrs["lqr_schedule_m_s"] = json.dumps([float(d.z_trim[6 + P.nq]) for d in designs])
        ds.attrs.update({"lqr_controllable_rank": int(design.rank),
                         "lqr_state_dim": int(design.A.shape[0]),
                         "lqr_max_closed_loop_real": float(np.max(design.closed_loop_eigs.real)),
                         "lqr_uncontrollable_eigs": json.dumps(
                             [complex(e).real for e in design.uncontrollable_eigs])})
    if status != OK:
        _flag_stop(ds, case, name, (last + 1) * case.Ts_s,
                   stop_reason(status, (last + 1) * case.Ts_s, xbad, case))
    return ds


def _case_attrs(case: CaseOptions, name: str, kp, kd, elastic: bool, deformed: bool,
                observer: bool, table: xr.Dataset) -> dict:
    """The attributes that record what a case was."""
    return {
        "case": name, "case_options": json.dumps(asdict(case), sort_keys=True),
        "controller": case.controller, "elastic_gains": int(elastic),
        "deformed_allocation": int(deformed), "observer": int(observer),
        "feedforward": case.feedforward, "allocation": case.allocation,
        "thrust_model": case.thrust_model, "initial": case.initial,
        "K_P": json.dumps(list(kp)), "K_D": json.dumps(list(kd)),
        "Lambda": case.observer_gain, "observer_type": case.observer_type,
        "observer_bandwidth_rad_s": case.observer_bandwidth_rad_s,
        "Ts_s": case.Ts_s, "integrator": f"RK4, {case.substeps} step(s) per sample",
        "duration_requested_s": case.duration_s, "aero_method": table.attrs.get("method", ""),
    }


def _flag_stop(ds: xr.Dataset, case: CaseOptions, name: str, t_stop: float, reason: str):
    """Record a stop in the Dataset's attributes and the log; ``on_divergence: fail``
    turns it into an error instead."""
    ds.attrs.update({"stopped_at_s": t_stop, "stop_reason": reason})
    log.warning("case %s: %s; the artifact ends at the last good sample t = %.2f s", name,
                reason, float(ds["time"].values[-1]))
    if case.on_divergence == "fail":
        from ..errors import PipelineError

        raise PipelineError(f"case {name}: {reason}")


def _setup_failure(manifest: Manifest, table: xr.Dataset, basis: xr.Dataset,
                   case: CaseOptions, name: str, exc: NumericalError) -> xr.Dataset:
    """The Dataset of a case whose setup failed numerically: its initial state alone,
    no thrust, flagged with the reason (the job and the run go on)."""
    P, _ = build_plant(manifest, table, basis, PlantOptions(
        heaviness_N=case.heaviness_N, thrust_model=case.thrust_model, zeta=case.zeta))
    v_ref = np.asarray(case.reference_velocity_m_s, float)
    psi_ref = math.atan2(v_ref[1], v_ref[0])
    speed = float(np.linalg.norm(v_ref))
    x0 = _initial_state(case, P.nq, psi_ref, speed)
    n = 6 + P.nq
    Xm = np.zeros((1, n))
    Xm[0, :3] = x0[:3]
    Xm[0, 3:6] = quat_to_euler(x0[3:7])
    Xref = np.zeros((1, n))
    Xref[0, :3] = case.reference_start_m
    Xref[0, 5] = psi_ref
    z = np.zeros
    ds = _dataset(P, basis, manifest, x0[None, :], Xref, Xm, z((1, 12)), z((1, 12)), z((1, 6)),
                  z((1, n)), z((1, n)), z((1, n)), z((1, n)), z((1, n)), z((1, 6)), z((1, 4)),
                  case.Ts_s)
    kp, kd = GAINS[{"open_loop": "ttc", "lqr": "sec_pitch"}.get(case.controller,
                                                                   case.controller)]
    sec = case.controller in ("sec", "sec_pitch", "lqr")
    ds.attrs.update(_case_attrs(case, name, case.KP or kp, case.KD or kd,
                                sec if case.elastic_gains is None else case.elastic_gains,
                                sec if case.deformed_allocation is None
                                else case.deformed_allocation,
                                sec if case.observer is None else case.observer, table))
    ds.attrs.update({"rhs_evaluations": 0, "wall_time_s": 0.0, "status": SETUP_FAILED,
                     "completed": 0, "guidance": case.guidance.get("type", "none")})
    _flag_stop(ds, case, name, 0.0, f"{SETUP_FAILED}: {exc}")
    return ds


def _dataset(P, basis, manifest, X, Xref, Xm, Tcmd, Tsat, sat, Fc, Dh, Ftf, Fse, Wap, eps,
             aero, Ts) -> xr.Dataset:
    nq = P.nq
    t = np.arange(X.shape[0]) * Ts
    modes = [str(m) for m in basis["mode"].values][:nq]
    channels = ["x", "y", "z", "phi", "theta", "psi", *modes]
    rows = ["Fx", "Fy", "Fz", "L", "M", "N", *modes]
    props = [p["name"] for p in manifest.data["vehicle"]["propellers"]]
    q = X[:, 13:13 + nq]
    d = np.einsum("iam,km->kia", P.phi_m, q)
    f_cmd = np.hypot(Tcmd[:, :6], Tcmd[:, 6:])
    mu_cmd = np.arctan2(Tcmd[:, 6:], Tcmd[:, :6])
    f = np.hypot(Tsat[:, :6], Tsat[:, 6:])
    mu = np.arctan2(Tsat[:, 6:], Tsat[:, :6])

    def v(data, dims, units, long_name):
        return (dims, data, {"units": units, "long_name": long_name})

    qu = "m kg1/2"
    ds = xr.Dataset(
        {
            "position": v(X[:, :3], ("time", "axis"), "m", "position, inertial (north, east, "
                          "down)"),
            "quaternion": v(X[:, 3:7], ("time", "quat"), "1", "attitude quaternion [w x y z], "
                            "body to inertial"),
            "velocity": v(X[:, 7:10], ("time", "axis"), "m s-1", "body velocity [u v w]"),
            "angular_rate": v(X[:, 10:13], ("time", "axis"), "rad s-1", "body rates [p q r]"),
            "q": v(q, ("time", "mode"), qu, "modal coordinates"),
            "q_dot": v(X[:, 13 + nq:], ("time", "mode"), "m kg1/2 s-1", "modal velocities"),
            "X": v(Xm, ("time", "channel"), "m, rad, m kg1/2",
                   "tracked channels [x y z phi theta psi q...]"),
            "X_ref": v(Xref, ("time", "channel"), "m, rad, m kg1/2", "reference X_c"),
            "f_cmd": v(f_cmd, ("time", "propeller"), "N", "commanded thrust magnitude"),
            "mu_cmd": v(mu_cmd, ("time", "propeller"), "rad", "commanded vectoring angle"),
            "f": v(f, ("time", "propeller"), "N", "applied (saturated) thrust magnitude"),
            "mu": v(mu, ("time", "propeller"), "rad", "applied vectoring angle"),
            "saturated": v(sat.astype(np.int8), ("time", "propeller"), "1",
                           "thrust limit active (1)"),
            "F_c": v(Fc, ("time", "wrench"), "N, N m, N kg-1/2",
                     "control demand F_c = U - F_com - D"),
            "applied_wrench": v(Wap, ("time", "wrench"), "N, N m, N kg-1/2",
                                "thrust wrench and generalised force the plant receives"),
            "D": v(Dh, ("time", "wrench"), "N, N m, N kg-1/2", "disturbance-observer estimate"),
            "fault_theory": v(Ftf, ("time", "wrench"), "N, N m, N kg-1/2",
                              "theoretical thrust fault: actual - B T_sat"),
            "servo_elastic_correction": v(Fse, ("time", "wrench"), "N, N m, N kg-1/2",
                                          "thrust wrench without deformation minus with"),
            "mount_displacement": v(d, ("time", "propeller", "axis"), "m",
                                    "elastic displacement d_i at the mounts"),
            "mount_slope": v(eps, ("time", "propeller"), "rad",
                             "lateral bending slope eps_i at the mounts"),
            "airspeed": v(aero[:, 0], ("time",), "m s-1", "air-relative speed"),
            "alpha": v(aero[:, 1], ("time",), "rad", "angle of attack"),
            "beta": v(aero[:, 2], ("time",), "rad", "sideslip angle"),
            "x_cp": v(aero[:, 3], ("time",), "m", "centre of pressure on the hull axis"),
        },
        coords={"time": ("time", t, {"units": "s", "long_name": "simulation time"}),
                "axis": ["x", "y", "z"], "quat": ["w", "x", "y", "z"], "mode": modes,
                "channel": channels, "wrench": rows, "propeller": props},
    )
    return ds
