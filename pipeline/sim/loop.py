"""The sampled-data loop (compiled): the one place the plant is integrated (MODEL.md §4).

One sample k (t = k Ts) of :func:`run_samples`, in order:

1. control step (pipeline.sim.control): measure, reference, law, allocation, limits;
2. check: a numerical failure of the controller stops the case at k - 1;
3. record (histories, when kept) and metrics update (pipeline.sim.run_metrics);
4. observer step (pipeline.sim.observer) with the modelled forces at (t, x), which
   the first RK4 stage reuses;
5. plant step: ``n_sub`` classical RK4 steps under the zero-order-held thrust
   (pipeline.sim.plant), then the check of the new state.

:func:`drive` runs it for one case, every history kept (``record`` 1, the single
case) or none (the batch): the same compiled function either way, so a batch case is
the single case, bit for bit. Its result is a :data:`Run`.

A run that produces a non-finite state, leaves the stated physical bounds, or
pitches to within 1 deg of +-90 deg (where the Euler-angle control law is
undefined) stops at that sample and reports why (``STATUS``). So does a numerical
failure inside a sample (issue 14): a non-finite observer estimate, control demand
or thrust command, or an allocation whose pseudo-inverse did not converge. The loop
never raises (numpy's error model, divisions guarded, pipeline.sim.jit): a failing
case ends as a flagged stop at its last good sample, and a job or a batch goes on.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np

from ..core.codes import MODELLED, N_RIGID, PAPER_THRUST
from ..core.jit import JIT, helper, kernel
from ..core.layout import MODES, QUAT, RATE, VEL
from ..core.rigid import quat_to_R_into
from .control import control_step_into
from .forces import aerodynamic_into, generalized_forces_into, thrust_into
from .observer import observer_init, observer_step_into
from .plant import rk4_step_into
from .run_metrics import (
    A_LAST,
    A_STATUS,
    metrics_final,
    metrics_start,
    metrics_update,
    n_accumulators,
    n_metrics,
    ring_size,
)
from .scratch import (
    alloc_scratch,
    control_scratch,
    controller_state,
    observer_scratch,
    plant_scratch,
)

# status codes: why a run stopped (OK: it ran to the end)
(OK, NONFINITE, BOUNDS, GIMBAL, ALLOCATION, NONFINITE_D, NONFINITE_FC, NONFINITE_T,
 NONFINITE_TV, OBSERVER) = range(10)
STATUS = {OK: "ok", NONFINITE: "non-finite state", BOUNDS: "state beyond the stated bounds",
          GIMBAL: "pitch within 1 deg of +-90 deg (Euler-angle control undefined)",
          ALLOCATION: "numerical failure: the allocation's pseudo-inverse did not converge "
                      "or B is not finite",
          NONFINITE_D: "numerical failure: non-finite observer estimate D",
          NONFINITE_FC: "numerical failure: non-finite control demand F_c",
          NONFINITE_T: "numerical failure: non-finite thrust command T_xz",
          NONFINITE_TV: "numerical failure: non-finite applied thrust",
          OBSERVER: "numerical failure: non-finite observer state"}
"""What each status code means (the ``status`` of a Dataset and of a metrics row)."""
NUMERICAL = (ALLOCATION, NONFINITE_D, NONFINITE_FC, NONFINITE_T, NONFINITE_TV, OBSERVER)
"""The statuses of a numerical failure inside the loop (as opposed to a run that left
its physical bounds): the case stops there, flagged, and nothing raises."""

History = namedtuple("History", ["X", "X_meas", "X_ref", "T_cmd", "T_applied", "saturated",
                                 "F_c", "D", "fault", "servo_elastic_correction",
                                 "applied_wrench", "mount_slope", "air"])
"""The histories of a recorded run, one row per sample (n_steps + 1; the rows after a stop
left zero): plant state x (nx); measured channels, reference X_c (6 + nq); commanded and
applied T_xz (2 n_prop); saturation flags (n_prop); F_c, D, the theoretical fault
(actual thrust wrench minus B T_sat with the B allocated with), the servo-elastic
correction (thrust wrench without deformation minus with), the applied thrust wrench
(6 + nq); the lateral mount slopes (n_prop); (V, alpha, beta, x_cp) of the air."""

Run = namedtuple("Run", ["history", "metrics", "status", "last", "x", "controller"])
"""What :func:`drive` returns: the History (one row each when not recorded), the metrics
array (pipeline.sim.run_metrics), the status code, the last good sample, the plant state
the run stopped in (the rejected one after a stop) and the controller's state then
(pipeline.sim.scratch.ControllerState)."""


@helper
def _all_finite(a):
    """Whether every entry of the 1-d array a is finite."""
    for i in range(a.size):
        if not math.isfinite(a[i]):
            return False
    return True


@helper
def _all_finite2(a):
    """Whether every entry of the 2-d array a is finite."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[i, j]):
                return False
    return True


@helper
def control_failure(cs, als):
    """OK, or why the sample's controller output cannot be applied: the allocation
    reported a failure (als.status[0] < 0), or D, F_c, T_xz or the applied thrust is not
    finite (checked in that order: the first non-finite one names the cause)."""
    if als.status[0] < 0:
        return ALLOCATION
    if not _all_finite(cs.D):
        return NONFINITE_D
    if not _all_finite(cs.Fc):
        return NONFINITE_FC
    if not _all_finite(cs.Tcmd):
        return NONFINITE_T
    if not _all_finite2(cs.Tv):
        return NONFINITE_TV
    return OK


@helper
def check(reference, x, t, bounds, nq):
    """Status of the state x at time t: OK, or why the run stops (module docstring).
    bounds: |p - track| (m), |v| (m/s), |omega| (rad/s), |q| (modal units)."""
    if not _all_finite(x):
        return NONFINITE
    p0 = reference.p0
    v = reference.v
    d0 = x[0] - (p0[0] + v[0] * t)
    d1 = x[1] - (p0[1] + v[1] * t)
    d2 = x[2] - (p0[2] + v[2] * t)
    vmag = math.sqrt(x[VEL] ** 2 + x[VEL + 1] ** 2 + x[VEL + 2] ** 2)
    wmag = math.sqrt(x[RATE] ** 2 + x[RATE + 1] ** 2 + x[RATE + 2] ** 2)
    qmax = 0.0
    for j in range(nq):
        qmax = max(qmax, abs(x[MODES + j]))
    if (math.sqrt(d0 ** 2 + d1 ** 2 + d2 ** 2) > bounds[0] or vmag > bounds[1]
            or wmag > bounds[2] or qmax > bounds[3]):
        return BOUNDS
    s2 = 2 * (x[QUAT] * x[QUAT + 2] - x[QUAT + 3] * x[QUAT + 1])
    if abs(s2) > math.sin(math.radians(89.0)):
        return GIMBAL
    return OK


@helper
def thrust_diagnostics_into(plant, x, cs, ps, zq, W, slopes):
    """The thrust's wrenches at a sample, from the plant's truth, into W (3, 6 + nq): the
    applied wrench, the theoretical fault (applied minus B T_sat with the B allocated
    with: what the controller's model of the thrust misses) and the servo-elastic
    correction (the wrench the thrust would give the undeformed hull under the paper's
    model, minus the applied one); the lateral mount slopes into slopes (n_prop). Uses
    ps.wt, ps.Qt, ps.eps (free between samples); zq (nq) zeros."""
    nq = zq.size
    n = N_RIGID + nq
    n_prop = cs.Tv.shape[0]
    thrust_into(plant.mounts, plant.mounts.model, x, MODES, cs.Tv, nq, ps.wt, ps.Qt, ps.eps)
    for a in range(N_RIGID):
        W[0, a] = ps.wt[a]
    for j in range(nq):
        W[0, N_RIGID + j] = ps.Qt[j]
    for i in range(n_prop):
        slopes[i] = ps.eps[i]
    # undeformed (q = 0), the paper's model: the wrench the thrust would give a rigid hull
    thrust_into(plant.mounts, PAPER_THRUST, zq, 0, cs.Tv, nq, ps.wt, ps.Qt, ps.eps)
    B = cs.B
    for r in range(n):
        u = ps.wt[r] if r < N_RIGID else ps.Qt[r - N_RIGID]
        acc = 0.0
        for i in range(n_prop):
            acc += B[r, i] * cs.Tv[i, 0] + B[r, n_prop + i] * cs.Tv[i, 1]
        W[1, r] = W[0, r] - acc
        W[2, r] = u - W[0, r]


@helper
def record_into(H, k, plant, x, cs, ps, W, slopes, t):
    """Sample k into the histories: state, controller outputs, and the diagnostics of
    :func:`thrust_diagnostics_into` (W, slopes: this sample's), the air data. Uses ps.R,
    ps.F (free between samples)."""
    nq = plant.structure.K.shape[0]
    n = N_RIGID + nq
    n_prop = cs.Tv.shape[0]
    for i in range(x.size):
        H.X[k, i] = x[i]
    for i in range(2 * n_prop):
        H.T_cmd[k, i] = cs.Tcmd[i]
    for i in range(n_prop):
        H.T_applied[k, i] = cs.Tv[i, 0]
        H.T_applied[k, n_prop + i] = cs.Tv[i, 1]
        H.saturated[k, i] = cs.sat[i]
        H.mount_slope[k, i] = slopes[i]
    for r in range(n):
        H.F_c[k, r] = cs.Fc[r]
        H.D[k, r] = cs.D[r]
        H.X_ref[k, r] = cs.Xc[r]
        H.X_meas[k, r] = cs.X[r]
        H.applied_wrench[k, r] = W[0, r]
        H.fault[k, r] = W[1, r]
        H.servo_elastic_correction[k, r] = W[2, r]
    quat_to_R_into(x, QUAT, ps.R)
    V, alpha, beta, xcp = aerodynamic_into(plant.aero, plant.wind, x, ps.R, t, nq, ps, ps.F)
    H.air[k, 0], H.air[k, 1], H.air[k, 2], H.air[k, 3] = V, alpha, beta, xcp


@kernel
def run_samples(plant, ctrl, Ts, k0, k1, N, n_sub, bounds, record, shared, x, state, H, acc,
                ring, ps, cs, als, os, zq, W, slopes):
    """Samples k0 .. k1 - 1 of the N of the loop (module docstring), in place in x, the
    controller's state (pipeline.sim.scratch.ControllerState), the histories
    H (when ``record``) and the metric accumulators acc, ring; ``shared`` 1: the
    controller's model is the plant, so the modelled forces at the sample serve both the
    observer and the first RK4 stage. Everything a sample carries to the next is in those
    arguments (the scratch is written before it is read), so samples 0 .. N - 1 in one call
    and in consecutive segments are the same operations: the same numbers."""
    nq = plant.structure.K.shape[0]
    n = N_RIGID + nq
    phi = plant.mounts.phi
    h = Ts / n_sub
    for k in range(k0, k1):
        t = k * Ts
        als.status[0] = 0.0
        control_step_into(ctrl, t, x, state, cs, als)
        status = control_failure(cs, als)
        if status != OK:  # the thrust of sample k cannot be applied: the run ends at k - 1
            acc[A_STATUS] = status
            acc[A_LAST] = k - 1  # -1 at k = 0: no sample was completed
            if k == 0 and record == 1:  # the Dataset keeps the initial state as its sample
                for i in range(x.size):
                    H.X[0, i] = x[i]
                for r in range(n):
                    H.X_ref[0, r] = cs.Xc[r]
                    H.X_meas[0, r] = cs.X[r]
            break
        thrust_diagnostics_into(plant, x, cs, ps, zq, W, slopes)
        if record == 1:
            record_into(H, k, plant, x, cs, ps, W, slopes, t)
        metrics_update(acc, ring, k, t, ctrl.reference, cs.X, x, cs.Tv, cs.sat, phi, nq, W,
                       cs.D)
        if k == N - 1:
            break
        Fo = os.Fo
        generalized_forces_into(plant, t, x, cs.Tv, MODELLED, Fo, ps)
        if shared == 1:
            observer_step_into(ctrl.observer, ctrl.model.inertia.M, x, state.xi, Ts, Fo, cs.B,
                               cs.Tv, os)
        else:  # the observer's model forces are the controller's model's
            generalized_forces_into(ctrl.model, t, x, cs.Tv, MODELLED, os.Fm, cs.ps)
            observer_step_into(ctrl.observer, ctrl.model.inertia.M, x, state.xi, Ts, os.Fm, cs.B,
                               cs.Tv, os)
        if not _all_finite(state.xi):
            acc[A_STATUS] = OBSERVER
            break
        for j in range(n_sub):
            rk4_step_into(plant, t + j * h, x, cs.Tv, h, ps, Fo, 1 if j == 0 else 0)
        status = check(ctrl.reference, x, t + Ts, bounds, nq)
        if status != OK:
            acc[A_STATUS] = status
            break


@numba.njit(**JIT, nogil=True)
def drive(plant, ctrl, x0, Ts, n_steps, n_sub, bounds, record, shared):
    """Simulate n_steps samples from x0; ``record`` 1 keeps every history, 0 none;
    ``shared`` 1 when the controller's model is the plant (module docstring). Returns a
    :data:`Run`. Releases the GIL: the batch runs cases on threads."""
    L = loop_start(plant, ctrl, x0, Ts, n_steps, record)
    N = n_steps + 1
    run_samples(plant, ctrl, Ts, 0, N, N, n_sub, bounds, record, shared, L.x, L.state, L.H,
                L.acc, L.ring, L.ps, L.cs, L.als, L.os, L.zq, L.W, L.slopes)
    return loop_end(plant, L, Ts)


LoopState = namedtuple("LoopState", ["H", "x", "state", "acc", "ring", "ps", "cs", "als", "os",
                                     "zq", "W", "slopes"])
"""Everything :func:`run_samples` reads and writes, between two of its calls: the
histories, the plant state, the controller's state, the metric accumulators, the
scratch."""


@numba.njit(**JIT)
def loop_start(plant, ctrl, x0, Ts, n_steps, record):
    """The :data:`LoopState` of a run from x0 (histories kept when ``record`` is 1)."""
    nq = plant.structure.K.shape[0]
    n_prop = plant.mounts.r.shape[0]
    n = N_RIGID + nq
    nx = x0.size
    N = n_steps + 1
    Hn = N if record == 1 else 1
    H = History(np.zeros((Hn, nx)), np.zeros((Hn, n)), np.zeros((Hn, n)),
                np.zeros((Hn, 2 * n_prop)), np.zeros((Hn, 2 * n_prop)), np.zeros((Hn, n_prop)),
                np.zeros((Hn, n)), np.zeros((Hn, n)), np.zeros((Hn, n)), np.zeros((Hn, n)),
                np.zeros((Hn, n)), np.zeros((Hn, n_prop)), np.zeros((Hn, 4)))
    x = x0.copy()
    xi = observer_init(ctrl.observer, ctrl.model.inertia.M, x0)  # D(0) = 0
    state = controller_state(xi, nq, n_prop,
                             ctrl.filter.sos.shape[0] * ctrl.filter.channels.size,
                             ctrl.mpc.H.shape[1], ctrl.mpc.F.shape[2])
    acc = np.zeros(n_accumulators(n_prop, nq))
    metrics_start(acc, x0[2], n_steps * Ts)
    ring = np.zeros(ring_size(Ts))
    return LoopState(H, x, state, acc, ring, plant_scratch(nq, n_prop),
                     control_scratch(nq, n_prop), alloc_scratch(nq, n_prop),
                     observer_scratch(nq), np.zeros(nq), np.zeros((3, n)), np.zeros(n_prop))


@numba.njit(**JIT)
def loop_end(plant, L, Ts):
    """The :data:`Run` of a finished (or stopped) loop."""
    nq = plant.structure.K.shape[0]
    n_prop = plant.mounts.r.shape[0]
    out = np.zeros(n_metrics(n_prop, nq))
    metrics_final(L.acc, L.ring, Ts, n_prop, nq, out)
    return Run(L.H, out, int(L.acc[A_STATUS]), int(L.acc[A_LAST]), L.x, L.state)


@numba.njit(**JIT, nogil=True)
def drive_segment(plant, ctrl, L, Ts, k0, k1, N, n_sub, bounds, shared):
    """Samples k0 .. k1 - 1 of a recorded run's N into its :data:`LoopState` L; returns
    the status so far (OK: go on)."""
    run_samples(plant, ctrl, Ts, k0, k1, N, n_sub, bounds, 1, shared, L.x, L.state, L.H,
                L.acc, L.ring, L.ps, L.cs, L.als, L.os, L.zq, L.W, L.slopes)
    return int(L.acc[A_STATUS])


def drive_segments(plant, ctrl, x0, Ts, n_steps, n_sub, bounds, shared, segment_steps: int,
                   on_segment=None):
    """:func:`drive` with every history kept, in segments of ``segment_steps`` samples:
    after each, ``on_segment(H, k0, k1, status)`` sees the histories of samples k0 .. k1 - 1
    (the live view, pipeline.recordings.live). The same :data:`Run`, number for number,
    as one call of :func:`drive` (one loop, cut between samples)."""
    L = loop_start(plant, ctrl, x0, Ts, n_steps, 1)
    N = n_steps + 1
    step = max(1, int(segment_steps))
    for k0 in range(0, N, step):
        k1 = min(N, k0 + step)
        status = drive_segment(plant, ctrl, L, Ts, k0, k1, N, n_sub, bounds, shared)
        if on_segment is not None:
            last = int(L.acc[A_LAST]) if status != OK else k1 - 1
            on_segment(L.H, k0, min(k1, last + 1), status)
        if status != OK:
            break
    return loop_end(plant, L, Ts)

