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
- :func:`within_limits`: whether a command is feasible as it is.

With the paper's limits (0 <= f <= 500 N, any angle) the set is the disk, the
saturation the radial clip.
"""

from __future__ import annotations

import math

from .jit import inline

TWO_PI = 2.0 * math.pi


@inline
def _wrap(a):
    """a wrapped to [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


@inline
def _angle_outside(limits, mu):
    """0 when mu is inside [mu_min, mu_max] (angles compared on the circle), else the
    bound nearer to mu."""
    lo, hi = limits.mu_min, limits.mu_max
    if limits.full_circle == 1:
        return 0, mu
    d = _wrap(mu - lo)
    width = hi - lo
    if 0.0 <= d <= width:
        return 0, mu
    # outside: the nearer bound, measured around the circle
    to_lo = abs(_wrap(mu - lo))
    to_hi = abs(_wrap(mu - hi))
    return 1, (lo if to_lo <= to_hi else hi)


@inline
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


@inline
def _ray_point(px, pz, mu, f_min, f_max):
    """The point of the ray segment {rho (cos mu, sin mu): f_min <= rho <= f_max} nearest
    to (px, pz), and its squared distance."""
    c, s = math.cos(mu), math.sin(mu)
    rho = min(f_max, max(f_min, px * c + pz * s))
    qx, qz = rho * c, rho * s
    return qx, qz, (px - qx) ** 2 + (pz - qz) ** 2


@inline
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


@inline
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
