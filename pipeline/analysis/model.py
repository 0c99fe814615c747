"""The linear model of one case's closed loop at one airspeed (issue 18 §1).

The case is set up as the simulation sets it up (``pipeline.sim.simulate.prepare``: the
plant with the case's plant options, its truth the ``full`` thrust model by default, the
controller with its own model, allocation, observer, limits and actuators), flown at the
analysis speed V on the reference heading: ``reference_speed_m_s`` = V (the open loop:
``initial_speed_m_s`` = V), calm air, the reference the track (a guided case's command
equals the track once it has caught up). The LQR is designed at V (``lqr: redesign``,
what the design procedure achieves there), or keeps its configured gains
(``as_configured``: a single design is then only consistent at its own speed); a
guided case always keeps its gain schedule, interpolated at V: the schedule check.

The operating point is the plant's trim (pipeline.sim.trim) moved along the track,
refined into the equilibrium of the sampled closed loop nearest to it: the controller
does not in general command the trim thrust there (its model of the thrust is not the
plant's, a modal gain pulls the modes off their static deflection, the observer
estimates the fault), so a damped Newton iteration on the one-sample map of the loop
finds where the loop settles. When it does not converge (no equilibrium: a neutral
channel forced by the thrust-model fault, or one the saturated thrust cannot hold), the
best point found is kept and its residual reported (``equilibrium_converged`` 0): the
linear model then holds only while the loop stays near it.

At the operating point, by central differences (step ``fd_step`` times max(1, |value|)):

- the plant: z_dot = A z + B T + Bw w over z = [p, Theta, q, v, omega, q_dot] (Euler
  angles, :mod:`pipeline.sim.lqr`'s layout), T the applied T_xz, w the inertial wind;
  sampled with the zero-order hold at Ts (:func:`pipeline.analysis.linear.zoh`);
- the controller, one sample of ``pipeline.sim.control.control_step`` then the
  observer's update (``pipeline.sim.observer.observer_step``): u = Kx z + Kc c,
  c+ = Hx z + Hc c, with c the controller's states: the observer's (the paper's D
  estimate: 6 + nq; the ESO: 3 (6 + nq)), the LQR's integral of the position error (3),
  the actuators' thrust when the thrust lags (2 n_prop), the structural filters' states
  (2 per section and filtered rate). Saturation, the allocation
  (pseudo-inverse of the deformed B included) and the computed-torque law are
  differentiated as they run.

Positions are turned into the track frame (x along the track, y across it to starboard,
z down) so that the rigid-body labels are the vehicle's axes at the trim.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..core.codes import ESO, LQR, MODELLED, MPC, N_RIGID, PAPER_OBSERVER
from ..core.geometry import allocation_matrix
from ..core.layout import MODES, VEL
from ..core.parts import Controller, Plant, Wind
from ..core.rigid import euler_rate_matrix
from ..errors import NumericalError
from ..options import CaseOptions, GuidanceOptions, Initial, LawKind
from ..options import WindOptions as _Wind
from ..sim.build import build_controller
from ..sim.control import control_step
from ..sim.forces import generalized_forces
from ..sim.lqr import _z_to_x, state_of
from ..sim.observer import observer_init, observer_step
from ..sim.plant import rhs, rk4_step
from ..sim.scratch import alloc_scratch, control_scratch, controller_state
from ..sim.simulate import prepare
from ..sim.trim import trim as plant_trim
from .linear import SampledLoop, zoh

T_LIN = 1.0
"""Time (s) of the linearisation: a sample after the first (the actuators start at their
first command at t = 0); the loop is time-invariant about the moving trim."""

RIGID_LABELS = ["x", "y", "z", "phi", "theta", "psi"]
CONTROLLER_LABELS = ["observer", "integral", "actuator", "filter"]


def z_names(modes: list[str]) -> list[str]:
    """Names of the plant's linear states (track-frame positions)."""
    return [*RIGID_LABELS, *modes, "u", "v", "w", "p", "q", "r", *[f"{m}_dot" for m in modes]]


def labels_of(modes: list[str]) -> list[str]:
    """The labels an eigenvalue can carry: rigid axes, modes, controller states."""
    return [*RIGID_LABELS, *modes, *CONTROLLER_LABELS]


@dataclass(frozen=True)
class ControllerLayout:
    """Which of the controller's carried values are states of its linear model."""

    n_obs: int
    n_int: int
    n_act: int
    names: list[str]
    labels: list[str]
    n_filt: int = 0
    """the structural filters' states (pipeline.sim.filters), after the actuators'"""

    @property
    def nc(self) -> int:
        return self.n_obs + self.n_int + self.n_act + self.n_filt


def controller_layout(ctrl, modes: list[str]) -> ControllerLayout:
    """Which of the controller's carried values are states of its linear model, and their
    names and labels: the observer's, the LQR integral's, the lagging actuators', the
    structural filters'."""
    nq = len(modes)
    n = N_RIGID + nq
    n_prop = ctrl.model.mounts.r.shape[0]
    kind = ctrl.observer.kind
    rows = ["Fx", "Fy", "Fz", "L", "M", "N", *[f"Q{m}" for m in modes]]
    if kind == PAPER_OBSERVER:
        obs = [f"D_{r}" for r in rows]
    elif kind == ESO:
        obs = [f"{k}_{r}" for k in ("p_hat", "D_hat", "D_dot_hat") for r in rows]
    else:
        obs = []
    integ = ([f"int_{a}" for a in "xyz"] if ctrl.law.kind in (LQR, MPC)
             and float(np.max(ctrl.law.i_clip)) > 0 else [])
    act = ([f"Ta_T{i + 1}{a}" for a in "xz" for i in range(n_prop)]
           if ctrl.limits.tau_f > 0 else [])
    ns = ctrl.filter.sos.shape[0]
    filt = [f"filt_X{int(c)}_s{k}_{j}" for c in ctrl.filter.channels for k in range(ns)
            for j in range(2)]
    assert len(obs) in (0, n, 3 * n)
    return ControllerLayout(len(obs), len(integ), len(act), [*obs, *integ, *act, *filt],
                            ["observer"] * len(obs) + ["integral"] * len(integ)
                            + ["actuator"] * len(act) + ["filter"] * len(filt),
                            n_filt=len(filt))


@dataclass
class Operating:
    """A case flown at one speed, ready to be linearised (module docstring)."""

    speed: float
    plant: Plant
    ctrl: Controller
    law: str
    Ts: float
    n_sub: int
    psi: float
    v_ref: np.ndarray
    p0: np.ndarray
    x_trim: np.ndarray      # plant layout, position on the track at T_LIN
    T_trim: np.ndarray      # (2 n_prop,) T_xz
    T_act: np.ndarray       # (2 n_prop,) the actuators' thrust at the trim: T_trim plus the
    #                         law's thrust bias (the law holds it there; pipeline.sim.lqr)
    trim_residual: float
    layout: ControllerLayout
    modes: list[str]
    sat: np.ndarray = field(default_factory=lambda: np.zeros(0))  # entry flags (saturated)
    warm: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (n_prop, 2) warm start
    scratch: tuple | None = None  # (control, allocation) scratch, reused (reset per call)

    @property
    def nq(self) -> int:
        return len(self.modes)

    @property
    def n_prop(self) -> int:
        return self.plant.mounts.r.shape[0]

    def p_ref(self, t: float) -> np.ndarray:
        return self.p0 + self.v_ref * t


STRIP = ("initial", "duration_s", "initial_offset_m", "initial_rotation_rad",
         "on_divergence", "bounds", "wind")
"""Case options that do not change the linear model about the trim (the start, the run's
length and bounds, the wind: the nominal is calm air). The speeds stay: each case's own
speed is one of its analysis speeds."""


def analysis_key(case: dict) -> str:
    """The part of a case's configuration the linear analysis depends on: cases that
    differ only in their start (``ttc`` and ``ttc_rest``) share one analysis."""
    import json

    return json.dumps({k: v for k, v in case.items() if k not in STRIP}, sort_keys=True)


def case_at_speed(case: CaseOptions, speed: float) -> CaseOptions:
    """The case flown on the track at ``speed``, in calm air, without guidance."""
    # the analysis linearises over airspeed by design, below and above the table's speeds
    # too (the clamped coefficients are the model there): flagged, not refused
    changes = dict(initial=Initial.ON_TRACK, duration_s=2.0, wind=_Wind(),
                   initial_offset_m=(0.0, 0.0, 0.0), initial_rotation_rad=(0.0, 0.0, 0.0),
                   guidance=GuidanceOptions(), outside_table="flag")
    if str(case.controller) == "open_loop":
        changes["initial_speed_m_s"] = float(speed)
    else:
        changes["reference_speed_m_s"] = float(speed)
    return case.replace(**changes)


def schedule_of(vehicle, table, basis, case: CaseOptions, cache: dict) -> list | None:
    """The LQR designs of the case as configured (its gain schedule, or its one design at
    the reference speed), or None for another law."""
    if str(case.controller) != "lqr":
        return None
    key = ("schedule", analysis_key(case.to_dict()))
    if key not in cache:
        s0 = prepare(vehicle, table, basis, case.replace(duration_s=2.0,
                                                           initial=Initial.ON_TRACK), cache)
        cache[key] = s0.designs
    return cache[key]


def operating_point(vehicle, table, basis, case: CaseOptions, speed: float, lqr_mode: str,
                    cache: dict) -> Operating:
    """The case at ``speed`` (module docstring); NumericalError when its setup fails there
    (no trim, no LQR design)."""
    cv = case_at_speed(case, speed)
    guided = str(case.guidance.type) != "none"
    s = prepare(vehicle, table, basis, cv, cache)
    rc = s.resolved
    ctrl = s.ctrl
    if rc.law == LawKind.LQR and (guided or lqr_mode == "as_configured"):
        designs = schedule_of(vehicle, table, basis, case, cache)
        ctrl = build_controller(s.plant, vehicle, rc, ctrl.law.trim_T, lqr=designs,
                                guidance=None, model=ctrl.model)
    ref = ctrl.reference._replace(guided=0, G=np.zeros((1, 12)))
    ctrl = ctrl._replace(reference=ref)
    if rc.law == LawKind.MPC:  # the QP solved every sample, to rounding: at the trim no
        # constraint is active, the MPC is the LTI law u = K0 s (pipeline.sim.mpc), whose
        # central differences a loose solver tolerance would swamp (the hold over
        # mpc.sample_s, a periodic law, is not modelled: the analysis's law updates each Ts;
        # nor is the vectoring-rate sector, a limit as the actuators' rate limit is)
        ctrl = ctrl._replace(mpc=ctrl.mpc._replace(hold=1, tol=1e-11, max_iter=1000000,
                                                   half_step=np.inf))
    tr = plant_trim(s.plant, rc.speed_m_s, rc.psi_ref_rad)
    if not np.all(np.isfinite(tr.x)) or not np.all(np.isfinite(tr.Tv)):
        raise NumericalError(f"the trim at {speed:g} m/s is not finite")
    x = tr.x.copy()
    v_ref = np.asarray(rc.reference_velocity_m_s, float)
    p0 = np.asarray(cv.reference_start_m, float)
    x[:3] = p0 + v_ref * T_LIN
    modes = list(map(str, basis["mode"].values)) if s.plant.structure.K.shape[0] else []
    T_trim = np.concatenate([tr.Tv[:, 0], tr.Tv[:, 1]])
    bias = getattr(s.design, "bias", None)
    return Operating(speed=float(speed), plant=s.plant, ctrl=ctrl, law=str(rc.law),
                     Ts=float(cv.Ts_s), n_sub=int(cv.substeps), psi=float(rc.psi_ref_rad),
                     v_ref=v_ref, p0=p0, x_trim=x,
                     T_trim=T_trim, T_act=T_trim if bias is None else T_trim + bias,
                     trim_residual=tr.relative_residual(), layout=controller_layout(ctrl, modes),
                     modes=modes)


# --- the nonlinear maps ------------------------------------------------------------


def _unpack_c(op: Operating, c: np.ndarray):
    lay = op.layout
    n = N_RIGID + op.nq
    xi = np.zeros(3 * n)
    xi[:lay.n_obs] = c[:lay.n_obs]
    zi = c[lay.n_obs:lay.n_obs + lay.n_int]
    ta = c[lay.n_obs + lay.n_int:lay.n_obs + lay.n_int + lay.n_act]
    return xi, zi, ta, c[lay.nc - lay.n_filt:]


def controller_eval(op: Operating, x: np.ndarray, c: np.ndarray):
    """One controller sample and the observer's update at the plant state x with the
    controller states c: (u = the applied T_xz (2 n_prop), c+, the sample's outputs
    (Tcmd, Tv, sat, Fc, B, D, Xc, X), the allocation's status)."""
    nq, n_prop = op.nq, op.n_prop
    ctrl = op.ctrl
    xi, zi, ta, zf = _unpack_c(op, c)
    if op.scratch is None:
        op.scratch = (control_scratch(nq, n_prop), alloc_scratch(nq, n_prop))
    cs, als = op.scratch
    # the controller's state the sample starts from: the observer's, the integral, the
    # actuators', the previous sample's thrust and saturation flags, identity warm starts
    state = controller_state(xi, nq, n_prop, op.layout.n_filt // 2, ctrl.mpc.H.shape[1],
                             ctrl.mpc.F.shape[2])
    if op.layout.n_filt:
        state.filt[:] = zf.reshape(-1, 2)
    state.zi[:] = zi if zi.size else 0.0
    if ta.size:
        state.Ta[:, 0] = ta[:n_prop]
        state.Ta[:, 1] = ta[n_prop:]
    state.sat[:] = op.sat if op.sat.size else 0.0
    if op.warm.size:
        state.T[:] = op.warm
    else:
        state.T[:, 0] = op.T_act[:n_prop]
        state.T[:, 1] = op.T_act[n_prop:]
    out = control_step(ctrl, T_LIN, x, state, cs, als)
    Tv = out.Tv
    Fo = generalized_forces(ctrl.model, T_LIN, x, Tv, MODELLED)
    xin = observer_step(ctrl.observer, ctrl.model.inertia.M, x, xi, op.Ts, Fo, out.B, Tv)
    lay = op.layout
    cn = np.concatenate([xin[:lay.n_obs], state.zi[:lay.n_int],
                         state.Ta[:, 0] if lay.n_act else [],
                         state.Ta[:, 1] if lay.n_act else [],
                         state.filt.ravel() if lay.n_filt else []])
    return np.concatenate([Tv[:, 0], Tv[:, 1]]), cn, out, float(als.status[0])


def z_of(op: Operating, x: np.ndarray, t: float) -> np.ndarray:
    """The error state (inertial positions) of x against the moving trim at time t."""
    z = state_of(op.plant, x)
    z0 = state_of(op.plant, op.x_trim)
    z0[:3] = op.p_ref(t)
    e = z - z0
    e[5] = (e[5] + math.pi) % (2 * math.pi) - math.pi
    return e


def x_of(op: Operating, e: np.ndarray, t: float) -> np.ndarray:
    """The plant state of the error state e at time t."""
    z0 = state_of(op.plant, op.x_trim)
    z0[:3] = op.p_ref(t)
    return _z_to_x(op.nq, z0 + e, op.x_trim)


def loop_map(op: Operating, e: np.ndarray, c: np.ndarray):
    """One sample of the nonlinear sampled-data loop in error coordinates: the controller
    at T_LIN, the plant integrated over Ts under the held thrust as the loop integrates it
    (RK4, ``substeps``): (e+, c+)."""
    x = x_of(op, e, T_LIN)
    u, cn, _, _ = controller_eval(op, x, c)
    Tv = np.column_stack([u[:op.n_prop], u[op.n_prop:]])
    h = op.Ts / op.n_sub
    for j in range(op.n_sub):
        x = rk4_step(op.plant, T_LIN + j * h, x, Tv, h)
    return z_of(op, x, T_LIN + op.Ts), cn


def zdot(plant, nq: int, z: np.ndarray, u: np.ndarray, xt: np.ndarray,
         wind: np.ndarray | None = None) -> np.ndarray:
    """dz/dt of the plant at the state z (lqr layout), T_xz u, inertial wind ``wind``."""
    n_prop = plant.mounts.r.shape[0]
    if wind is not None:
        plant = plant._replace(wind=Wind(t=np.zeros(1), v=np.asarray(wind, float)[None, :]))
    x = _z_to_x(nq, z, xt)
    dx = rhs(plant, T_LIN, x, np.column_stack([u[:n_prop], u[n_prop:]]))
    n = N_RIGID + nq
    out = np.empty_like(z)
    out[:3] = dx[:3]
    out[3:6] = euler_rate_matrix(z[3], z[4]) @ z[n + 3:n + 6]
    out[N_RIGID:n] = z[n + N_RIGID:]
    out[n:n + N_RIGID] = dx[VEL:VEL + N_RIGID]
    out[n + N_RIGID:] = dx[MODES + nq:]
    return out


def _steps(v: np.ndarray, h: float) -> np.ndarray:
    return h * np.maximum(1.0, np.abs(v))


GUST_STEP_M_S = 0.05
"""The wind step of Bw's central differences (m/s): a small gust's scale. The plant's centre
of pressure x_cp = (-M Fz + N Fy) / (Fy^2 + Fz^2) is 0/0 at zero lift and side force (the
trim), so the modal aerodynamic force is not differentiable there: below about 1e-3 m/s of
wind its local slope differs from the one a gust sees (above about 0.01 m/s they agree).
The closed-loop eigenvalues do not depend on it (they move by less than 1e-4 relative for
steps of 1e-7 to 1e-4)."""


def plant_jacobians(op: Operating, x: np.ndarray, u: np.ndarray, h: float):
    """(A, B, Bw) of the plant at (x, u) by central differences (inertial positions; the
    wind over +-GUST_STEP_M_S)."""
    nq = op.nq
    z = state_of(op.plant, x)
    n = z.size
    A = np.empty((n, n))
    dz = _steps(z, h)
    for j in range(n):
        d = np.zeros(n)
        d[j] = dz[j]
        A[:, j] = (zdot(op.plant, nq, z + d, u, x) - zdot(op.plant, nq, z - d, u, x)) / (2 * dz[j])
    m = u.size
    B = np.empty((n, m))
    du = 1e-3 * np.maximum(1.0, np.abs(u))  # N: the thrust enters linearly
    for j in range(m):
        d = np.zeros(m)
        d[j] = du[j]
        B[:, j] = (zdot(op.plant, nq, z, u + d, x) - zdot(op.plant, nq, z, u - d, x)) / (2 * du[j])
    Bw = np.empty((n, 3))
    dw = GUST_STEP_M_S
    for j in range(3):
        w = np.zeros(3)
        w[j] = dw
        Bw[:, j] = (zdot(op.plant, nq, z, u, x, w) - zdot(op.plant, nq, z, u, x, -w)) / (2 * dw)
    return A, B, Bw


def controller_jacobians(op: Operating, e: np.ndarray, c: np.ndarray, h: float):
    """(Kx, Kc, Hx, Hc) of the controller sample at (e, c) by central differences."""
    n, nc = e.size, c.size
    m = 2 * op.n_prop
    Kx, Hx = np.empty((m, n)), np.empty((nc, n))
    Kc, Hc = np.empty((m, nc)), np.empty((nc, nc))
    de = _steps(e + _scale_ref(op), h)
    for j in range(n):
        d = np.zeros(n)
        d[j] = de[j]
        up, cp, _, _ = controller_eval(op, x_of(op, e + d, T_LIN), c)
        um, cm, _, _ = controller_eval(op, x_of(op, e - d, T_LIN), c)
        Kx[:, j] = (up - um) / (2 * de[j])
        Hx[:, j] = (cp - cm) / (2 * de[j])
    dc = _steps(c, h)
    x = x_of(op, e, T_LIN)
    for j in range(nc):
        d = np.zeros(nc)
        d[j] = dc[j]
        up, cp, _, _ = controller_eval(op, x, c + d)
        um, cm, _, _ = controller_eval(op, x, c - d)
        Kc[:, j] = (up - um) / (2 * dc[j])
        Hc[:, j] = (cp - cm) / (2 * dc[j])
    return Kx, Kc, Hx, Hc


def _scale_ref(op: Operating) -> np.ndarray:
    """The magnitudes of the operating state (the steps scale with them), positions left
    at 1 m (the loop does not depend on where the track is)."""
    z = state_of(op.plant, op.x_trim)
    z[:3] = 0.0
    return z


def map_jacobian(op: Operating, e: np.ndarray, c: np.ndarray, h: float) -> np.ndarray:
    """The Jacobian of the one-sample loop map (:func:`loop_map`) at (e, c): the monolithic
    discrete closed loop (RK4 plant), by central differences."""
    w = np.concatenate([e, c])
    n = e.size
    N = w.size
    J = np.empty((N, N))
    dw = _steps(w + np.concatenate([_scale_ref(op), np.zeros(c.size)]), h)
    for j in range(N):
        d = np.zeros(N)
        d[j] = dw[j]
        ep, cp = loop_map(op, (w + d)[:n], (w + d)[n:])
        em, cm = loop_map(op, (w - d)[:n], (w - d)[n:])
        J[:, j] = (np.concatenate([ep, cp]) - np.concatenate([em, cm])) / (2 * dw[j])
    return J


# --- the operating point -------------------------------------------------------------


@dataclass(frozen=True)
class Equilibrium:
    """The operating point the sampled closed loop settles at (:func:`equilibrium`)."""

    e: np.ndarray           # error state (inertial positions) of the operating point
    c: np.ndarray           # controller states there
    converged: bool
    residual: float         # the equilibrated residual in the non-neutral directions
    drift: np.ndarray       # (map(w) - w) / Ts: how fast the state moves there (per second)
    iterations: int
    u: np.ndarray           # the applied thrust there (2 n_prop)
    sat: np.ndarray         # saturation flags (n_prop)
    alloc_status: float
    J: np.ndarray           # the one-sample map's Jacobian there (inertial positions)


def _step_limits(op: Operating, nc: int) -> np.ndarray:
    """Largest Newton step per state: positions 20 m, angles 0.3 rad, modes 2 m kg^1/2,
    velocities 2 m/s, rates 0.2 rad/s, modal rates 5, controller states unlimited."""
    nq = op.nq
    lim = np.concatenate([[20.0] * 3, [0.3] * 3, [2.0] * nq, [2.0] * 3, [0.2] * 3, [5.0] * nq,
                          [np.inf] * nc])
    return lim


def _initial_c(op: Operating, e: np.ndarray) -> np.ndarray:
    """The controller states the simulation starts with at the plant state of e: the
    observer's with D = 0 (pipeline.sim.observer.observer_init), no integral, the
    actuators at the trim thrust (with the law's thrust bias, which it holds there: from
    the trim alone a rate-limited servo would be turning, and the rate limit's clip has
    no derivative). (Solving for the states' equilibrium with the plant held
    still is ill-posed: the observer and a rank-deficient allocation form a loop of unit
    gain in the range of B B^+; the joint iteration of :func:`equilibrium` settles them.)"""
    lay = op.layout
    x = x_of(op, e, T_LIN)
    xi = observer_init(op.ctrl.observer, op.ctrl.model.inertia.M, x)
    c = np.zeros(lay.nc)
    c[:lay.n_obs] = xi[:lay.n_obs]
    if lay.n_act:
        c[lay.n_obs + lay.n_int:] = op.T_act
    return c


NEWTON_RCOND = 1e-5
"""Directions of the equilibrated J - I whose singular value is below this fraction of the
largest are the loop's neutral or nearly neutral ones (a heading, a position, a slowly
drifting pitch): the equilibrium is not sought along them (a residual there is a slow
drift, reported), so that the iteration does not chase it hundreds of metres away."""


DRIFT_TOL = 1e-2
"""An operating point is an equilibrium when, besides the residual, no plant state moves
faster than this there (state units per second: m/s, rad/s, m/s^2, modal units/s^2);
a saturated loop can leave a large drift in the directions the iteration treats as
neutral (no authority left): that point is not an equilibrium."""


def _norms(J: np.ndarray, axis: int) -> np.ndarray:
    """Row or column norms of J for equilibration; those below 1e-9 of the largest (nothing
    but rounding) are set to 1 and marked by that value."""
    v = np.linalg.norm(J, axis=axis)
    return np.where(v > 1e-9 * max(float(v.max(initial=0.0)), 1e-300), v, 1.0)


def equilibrium(op: Operating, h: float, max_iter: int = 12, tol: float = 1e-9) -> Equilibrium:
    """The equilibrium of the sampled closed loop nearest the trim (module docstring): a
    damped Newton iteration on r(w) = map(w) - w, the Jacobian the monolithic one of
    :func:`map_jacobian`, rows and columns equilibrated, least squares (neutral directions
    keep their value), the step limited per state and halved until the residual falls."""
    n = 2 * (N_RIGID + op.nq)
    e = np.zeros(n)
    c = _initial_c(op, e)
    nc = c.size
    lim = _step_limits(op, nc)

    def resid(e, c):
        en, cn = loop_map(op, e, c)
        return np.concatenate([en - e, cn - c])

    w = np.concatenate([e, c])
    r = resid(e, c)

    def factor(J):
        """The solver of J dw = -r by the truncated SVD of the equilibrated J - I: r ->
        (step, |the residual in the directions it can remove|)."""
        rs = _norms(J, axis=1)
        cs = _norms(J, axis=0)
        Js = (J / rs[:, None]) / cs[None, :]
        Js[:, cs == 1.0] = 0.0  # columns that move nothing (positions of an open loop)
        U, sv, Vt = np.linalg.svd(Js)
        k = int(np.sum(sv > NEWTON_RCOND * sv[0])) if sv.size and sv[0] > 0 else 0
        Uk, sk, Vk = U[:, :k], sv[:k], Vt[:k].T

        def solve(r):
            b = Uk.T @ (-r / rs)
            return (Vk @ (b / sk)) / cs, float(np.linalg.norm(b))

        return solve

    J = map_jacobian(op, e, c, h) - np.eye(n + nc)
    solve = factor(J)
    dw, norm = solve(r)
    fresh = True
    best = (norm, w.copy(), J, fresh)
    it = 0
    while it < max_iter and norm >= tol:
        it += 1
        big = np.max(np.abs(dw) / lim)
        if big > 1:
            dw = dw / big
        a = 1.0
        improved = False
        for _ in range(8):
            wn = w + a * dw
            rn = resid(wn[:n], wn[n:])
            _, nn = solve(rn)
            if np.isfinite(nn) and nn < norm:
                improved = True
                break
            a /= 2
        if not improved:
            break
        w, r = wn, rn
        # chord steps while they converge fast; a fresh Jacobian when they do not
        fresh = a < 1 or nn > 0.25 * norm
        if fresh:
            J = map_jacobian(op, w[:n], w[n:], h) - np.eye(n + nc)
            solve = factor(J)
        dw, norm = solve(r)
        if norm < best[0]:
            best = (norm, w.copy(), J, fresh)
    norm, w, J, fresh = best
    if not fresh:
        J = map_jacobian(op, w[:n], w[n:], h) - np.eye(n + nc)
    e, c = w[:n], w[n:]
    u, _, out, status = controller_eval(op, x_of(op, e, T_LIN), c)
    drift = resid(e, c) / op.Ts
    still = float(np.max(np.abs(drift[:n]), initial=0.0)) < DRIFT_TOL
    return Equilibrium(e=e, c=c, converged=bool(norm < tol and still), residual=norm,
                       iterations=it, drift=drift, u=u, sat=out.sat, alloc_status=status,
                       J=J + np.eye(n + nc))


# --- the linear model at the operating point --------------------------------------------


@dataclass
class LinearModel:
    """The linear sampled loop of a case at one speed (track-frame positions)."""

    op: Operating
    eq: Equilibrium
    loop: SampledLoop
    A: np.ndarray
    B: np.ndarray
    Bw: np.ndarray
    Bwd: np.ndarray
    C_mount: np.ndarray     # (3 n_prop, n): mount displacements from the plant's states
    C_modes: np.ndarray     # (nq, n)
    J_map: np.ndarray       # the monolithic closed loop (track frame)
    B_alloc_0: np.ndarray   # the controller's B, undeformed, rows served
    B_alloc_eq: np.ndarray  # the B it allocates with at the operating point, rows served
    W_alloc: np.ndarray     # its row weights (rows served)
    fd_consistency: float   # |Acl(h) - Acl(10 h)| / |Acl(h)|


def track_rotation(op: Operating, n: int, nc: int = 0) -> np.ndarray:
    """P (n + nc): inertial positions into the track frame, identity elsewhere."""
    c, s = math.cos(op.psi), math.sin(op.psi)
    P = np.eye(n + nc)
    P[:2, :2] = [[c, s], [-s, c]]
    return P


def linearize(op: Operating, h: float = 1e-6) -> LinearModel:
    """The linear model of the case at its operating point (module docstring)."""
    eq = equilibrium(op, h)
    op.sat = np.asarray(eq.sat, float)
    op.warm = np.column_stack([eq.u[:op.n_prop], eq.u[op.n_prop:]])
    x = x_of(op, eq.e, T_LIN)
    A, B, Bw = plant_jacobians(op, x, eq.u, h)
    n = A.shape[0]
    nc = eq.c.size
    Ad, Bcat = zoh(A, np.hstack([B, Bw]), op.Ts)
    Bd, Bwd = Bcat[:, :B.shape[1]], Bcat[:, B.shape[1]:]
    Kx, Kc, Hx, Hc = controller_jacobians(op, eq.e, eq.c, h)
    P = track_rotation(op, n)
    Pt = P.T
    loop = SampledLoop(Ad=P @ Ad @ Pt, Bd=P @ Bd, Kx=Kx @ Pt, Kc=Kc, Hx=Hx @ Pt, Hc=Hc, Ts=op.Ts)
    Kx2, Kc2, Hx2, Hc2 = controller_jacobians(op, eq.e, eq.c, 10 * h)
    loop2 = SampledLoop(Ad=loop.Ad, Bd=loop.Bd, Kx=Kx2 @ Pt, Kc=Kc2, Hx=Hx2 @ Pt, Hc=Hc2,
                        Ts=op.Ts)
    A1, A2 = loop.closed_loop(), loop2.closed_loop()
    fd = float(np.linalg.norm(A1 - A2) / max(np.linalg.norm(A1), 1e-300))
    Pm = track_rotation(op, n, nc)
    J = Pm @ eq.J @ Pm.T
    nq, n_prop = op.nq, op.n_prop
    C_mount = np.zeros((3 * n_prop, n))
    for i in range(n_prop):
        C_mount[3 * i:3 * i + 3, N_RIGID:N_RIGID + nq] = op.plant.mounts.phi[i]
    C_modes = np.zeros((nq, n))
    C_modes[:, N_RIGID:N_RIGID + nq] = np.eye(nq)
    rows = int(op.ctrl.allocator.rows)
    B0 = allocation_matrix(op.ctrl.model.mounts, np.zeros(nq), 0)[:rows]
    _, _, out, _ = controller_eval(op, x, eq.c)
    Beq = np.asarray(out.B)[:rows]
    return LinearModel(op=op, eq=eq, loop=loop, A=P @ A @ Pt, B=P @ B, Bw=P @ Bw, Bwd=P @ Bwd,
                       C_mount=C_mount, C_modes=C_modes, J_map=J, B_alloc_0=B0,
                       B_alloc_eq=Beq, W_alloc=np.asarray(op.ctrl.allocator.W)[:rows],
                       fd_consistency=fd)


def allocation_conditioning(B: np.ndarray, W: np.ndarray | None = None) -> dict:
    """Singular values of B (largest first), its rank at MATLAB's pinv tolerance
    (max(m, n) eps sigma_max, what the loop's pseudo-inverse uses), the pseudo-inverse's
    gain |B^+|_2 = 1 / the smallest singular value above it, and the condition number of
    the row-weighted W B (the units made commensurate)."""
    s = np.linalg.svd(B, compute_uv=False)
    tol = max(B.shape) * np.finfo(float).eps * (s[0] if s.size else 0.0)
    kept = s[s > tol]
    out = {"sv": s, "rank": int(kept.size),
           "pinv_gain": float(1.0 / kept[-1]) if kept.size else math.nan}
    if W is not None:
        sw = np.linalg.svd(W[:, None] * B, compute_uv=False)
        tw = max(B.shape) * np.finfo(float).eps * (sw[0] if sw.size else 0.0)
        kw = sw[sw > tw]
        out["cond_weighted"] = float(kw[0] / kw[-1]) if kw.size else math.nan
    return out

