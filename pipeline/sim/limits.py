"""What a propeller can give: saturation and the constraint set (paper Eq. 18, MODEL.md §4).

The ``Limits`` part (pipeline.sim.parts, from the vehicle's ThrustLimits) owns both:

- :func:`saturate_into`: thrust synthesis then saturation, f_i = hypot(T_ix, T_iz),
  mu_i = atan2(T_iz, T_ix) (the paper's "tan^-1(T_ix / T_iz)" contradicts its own
  T_ix = f cos mu), the angle clipped to [mu_min, mu_max] keeping f, then f clipped to
  [f_min, f_max] keeping mu: what the pseudo-inverse and prioritized allocations
  apply;
- :func:`project_into`: the Euclidean projection of each propeller's (T_x, T_z) onto
  its set {f_min <= f <= f_max, mu_min <= mu <= mu_max} (a disk, an annulus, or an
  annular sector), the constrained allocation's feasible set;
- :func:`within_limits`: whether a command is feasible as it is;
- :func:`actuate_into`: the actuators between the command and the plant (the paper
  assumes both instantaneous): the vectoring angle turns at most mu_rate_max, the thrust
  magnitude follows a first-order lag tau_f, both sampled at Ts (zero-order hold).

With the paper's limits (0 <= f <= 500 N, any angle) the set is the disk, the
saturation the radial clip.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.jit import helper, kernel, wrapper

TWO_PI = 2.0 * math.pi


@helper
def _wrap(a):
    """a wrapped to [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


@helper
def _angle_outside(limits, mu):
    """0 when mu is inside [mu_min, mu_max] (angles compared on the circle), else the
    bound nearer to mu."""
    lo, hi = limits.mu_min, limits.mu_max
    if limits.full_circle == 1:
        return 0, mu
    # the angle past the lower bound in [0, 2 pi): a sector of width pi keeps both of
    # its edges (a wrap to [-pi, pi) would put the upper edge at -pi, outside); a
    # rounding-sized excess over the upper edge counts as on it
    d = (mu - lo) % TWO_PI
    width = hi - lo
    if d <= width + 1e-12 or d >= TWO_PI - 1e-12:
        return 0, mu
    # outside: the nearer bound, measured around the circle
    to_lo = abs(_wrap(mu - lo))
    to_hi = abs(_wrap(mu - hi))
    return 1, (lo if to_lo <= to_hi else hi)


@helper
def saturate_into(limits, T, Tv, sat):
    """Tv (n_prop, 2) [T_x, T_z] and flags sat (n_prop) from the command T_xz (2 n_prop):
    the angle clipped to its range keeping f, then f to [f_min, f_max] keeping mu."""
    n_prop = Tv.shape[0]
    f_max = limits.f_max
    f_min = limits.f_min
    for i in range(n_prop):
        tx, tz = T[i], T[n_prop + i]
        sat[i] = 0.0
        f = math.hypot(tx, tz)
        if limits.full_circle == 0 and f > 0.0:
            out, mu = _angle_outside(limits, math.atan2(tz, tx))
            if out:
                tx, tz = f * math.cos(mu), f * math.sin(mu)
                sat[i] = 1.0
        Tv[i, 0], Tv[i, 1] = tx, tz
        if f > f_max:  # f > 0 here: the division is safe
            Tv[i, 0], Tv[i, 1] = tx * f_max / f, tz * f_max / f
            sat[i] = 1.0
        elif f < f_min:
            mu = math.atan2(tz, tx) if f > 0.0 else (
                0.0 if limits.full_circle == 1 else _angle_outside(limits, 0.0)[1])
            Tv[i, 0], Tv[i, 1] = f_min * math.cos(mu), f_min * math.sin(mu)
            sat[i] = 1.0


@helper
def _ray_point(px, pz, mu, f_min, f_max):
    """The point of the ray segment {rho (cos mu, sin mu): f_min <= rho <= f_max} nearest
    to (px, pz), and its squared distance."""
    c, s = math.cos(mu), math.sin(mu)
    rho = min(f_max, max(f_min, px * c + pz * s))
    qx, qz = rho * c, rho * s
    return qx, qz, (px - qx) ** 2 + (pz - qz) ** 2


@helper
def project_into(limits, T, active):
    """Each propeller's (T_x, T_z) of T_xz (2 n_prop), in place, onto its feasible set (the
    nearest point); active (n_prop) 1 where it moved. Exact: inside the angular range the
    nearest point is radial; outside it, on one of the two bounding ray segments."""
    n_prop = active.size
    f_max = limits.f_max
    f_min = limits.f_min
    for i in range(n_prop):
        px, pz = T[i], T[n_prop + i]
        active[i] = 0.0
        f2 = px * px + pz * pz
        if limits.full_circle == 0:
            out, _ = _angle_outside(limits, math.atan2(pz, px)) if f2 > 0.0 else (0, 0.0)
            if out:
                ax, az, da = _ray_point(px, pz, limits.mu_min, f_min, f_max)
                bx, bz, db = _ray_point(px, pz, limits.mu_max, f_min, f_max)
                T[i], T[n_prop + i] = (ax, az) if da <= db else (bx, bz)
                active[i] = 1.0
                continue
        if f2 > f_max * f_max:
            s = f_max / math.sqrt(f2)
            T[i] *= s
            T[n_prop + i] *= s
            active[i] = 1.0
        elif f2 < f_min * f_min:
            if f2 > 0.0:
                s = f_min / math.sqrt(f2)
                T[i] *= s
                T[n_prop + i] *= s
            else:  # the origin: every direction is as near; take the range's middle
                mu = 0.0 if limits.full_circle == 1 else 0.5 * (limits.mu_min + limits.mu_max)
                T[i], T[n_prop + i] = f_min * math.cos(mu), f_min * math.sin(mu)
            active[i] = 1.0


@helper
def within_limits(limits, T):
    """Whether every propeller's (T_x, T_z) of T_xz (2 n_prop) is feasible (to 1e-12)."""
    n_prop = T.size // 2
    hi = limits.f_max * limits.f_max * (1 + 1e-12)
    lo = limits.f_min * limits.f_min * (1 - 1e-12)
    for i in range(n_prop):
        f2 = T[i] * T[i] + T[n_prop + i] * T[n_prop + i]
        if f2 > hi or f2 < lo:
            return False
        if limits.full_circle == 0 and f2 > 0.0:
            out, _ = _angle_outside(limits, math.atan2(T[n_prop + i], T[i]))
            if out:
                return False
    return True


@helper
def actuate_into(limits, Tv, Ta, Ts, first):
    """The actuators' response, in place in Tv (n_prop, 2: [T_x, T_z], the commanded and
    limited thrust on entry, what the plant gets on exit), from their previous state Ta
    (updated to the new one). The angle moves towards its command by at most
    mu_rate_max Ts (the shorter way round); the magnitude by the exact zero-order-hold
    step of f_dot = (f_cmd - f) / tau_f, f += (1 - exp(-Ts / tau_f)) (f_cmd - f).
    ``first`` 1: the initial state is the first command (no lag at t = 0)."""
    n_prop = Tv.shape[0]
    rate = limits.mu_rate_max
    tau = limits.tau_f
    dyn = tau > 0.0 or rate < 1e300
    if first == 1 or not dyn:
        for i in range(n_prop):
            Ta[i, 0], Ta[i, 1] = Tv[i, 0], Tv[i, 1]
        return
    a = 1.0 - math.exp(-Ts / tau) if tau > 0.0 else 1.0
    dmu = rate * Ts
    for i in range(n_prop):
        f_c = math.hypot(Tv[i, 0], Tv[i, 1])
        f_p = math.hypot(Ta[i, 0], Ta[i, 1])
        mu_p = math.atan2(Ta[i, 1], Ta[i, 0])
        mu_c = math.atan2(Tv[i, 1], Tv[i, 0]) if f_c > 0.0 else mu_p
        if limits.full_circle == 1:
            d = _wrap(mu_c - mu_p)  # the shorter way round
        else:  # inside the sector: the way that stays in it
            d = (mu_c - limits.mu_min) % TWO_PI - (mu_p - limits.mu_min) % TWO_PI
        mu = mu_p + min(dmu, max(-dmu, d))
        f = f_p + a * (f_c - f_p)
        Tv[i, 0], Tv[i, 1] = f * math.cos(mu), f * math.sin(mu)
        Ta[i, 0], Ta[i, 1] = Tv[i, 0], Tv[i, 1]


@kernel
def _saturate_kernel(limits, T, Tv, sat):
    saturate_into(limits, T, Tv, sat)


@wrapper
def saturate(limits, T):
    """(Tv (n_prop, 2), sat (n_prop)) of the command T_xz (2 n_prop): for Python callers."""
    n_prop = T.size // 2
    Tv = np.zeros((n_prop, 2))
    sat = np.zeros(n_prop)
    _saturate_kernel(limits, T, Tv, sat)
    return Tv, sat


@kernel
def _project_kernel(limits, T, active):
    project_into(limits, T, active)


@wrapper
def project(limits, T):
    """(the projection of T_xz (2 n_prop) onto the feasible sets, active flags): for Python
    callers."""
    out = T.copy()
    active = np.zeros(T.size // 2)
    _project_kernel(limits, out, active)
    return out, active


@kernel
def _actuate_kernel(limits, Tv, Ta, Ts, first):
    actuate_into(limits, Tv, Ta, Ts, first)


@wrapper
def actuate(limits, Tv, Ta, Ts, first):
    """(the thrust the plant gets (n_prop, 2), the actuators' new state) for the command Tv
    and the previous state Ta: for Python callers."""
    out = Tv.copy()
    state = Ta.copy()
    _actuate_kernel(limits, out, state, Ts, first)
    return out, state
