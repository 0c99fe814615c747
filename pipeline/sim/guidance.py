"""Guidance: a feasible reference from the vehicle's initial state to the track.

The paper's reference is a point moving along a straight line at 5 m/s. From
rest at the origin, heading north, that point is 8.6 m ahead, 53 deg off the
heading and already moving: every error a controller sees at t = 0 is far
outside the envelope its gains were designed for (MODEL.md §7), and the linear
laws either saturate the propellers or, with the error scaled down as a whole,
oscillate in yaw without closing on the line (docs/simulation.md).

The guidance layer gives the controller a reference it can follow: a virtual
vehicle with the kinematics of an airship (it moves along its own heading, no
sideslip) that starts exactly at the real vehicle's initial state and steers
onto the track with line-of-sight guidance, its speed and heading changing no
faster than a stated fraction of the propellers' authority allows. Once the
virtual vehicle is on the track it *is* the paper's reference, so tracking
metrics are always taken against the track, and a vehicle that starts on the
track gets exactly the paper's reference (tested).

Virtual vehicle (horizontal plane; altitude held at the track's):

- along-track error e_a = (p_ref(t) - p) . t_hat (> 0: behind the target),
  cross-track error e_c = (p - p_ref(t)) . n_hat;
- desired heading psi_d = psi_ref - atan(e_c / lookahead) (line of sight);
- desired speed u_d = clip(U + k_a e_a, 0, U + margin), faded to zero as the
  heading error wrap(psi_d - psi) reaches ``heading_gate_deg`` (turn, then go);
- u_dot = clip(k_u (u_d - u), +-a_max); r_dot = clip(w^2 wrap(psi_d - psi) - 2 w r,
  +-r_dot_max), |r| <= r_max; p_dot = u [cos psi, sin psi].

The limits come from the plant: a_max is ``authority`` times the surge
acceleration of all the propellers at f_max, r_dot_max the same fraction of
the yaw acceleration their differential thrust gives. Integrated once before
the run with ``scipy.integrate.solve_ivp`` and sampled at Ts (the guidance
does not depend on the vehicle's state, so it is open-loop in the controller's
sense: a command generator).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from ..core.codes import N_RIGID
from ..options import GuidanceOptions

G_COLUMNS = ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "psi", "r", "r_dot")
"""Columns of the sampled guidance reference (inertial, m, m/s, m/s^2, rad, rad/s, rad/s^2)."""


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def limits(M: np.ndarray, B0: np.ndarray, f_max: float, authority: float) -> tuple[float, float]:
    """(a_max m/s^2, r_dot_max rad/s^2) from the mass matrix and the undeformed allocation
    B0 (6 + nq, 2 n_prop).

    Surge: every propeller forward at f_max over the surge mass (with added mass); yaw:
    the largest yaw moment of the x-thrusts (|B0[N, i]| f_max summed) over the yaw
    inertia.
    """
    n_prop = B0.shape[1] // 2
    a = n_prop * f_max / M[0, 0]
    yaw = float(np.sum(np.abs(B0[N_RIGID - 1, :n_prop]))) * f_max / M[N_RIGID - 1, N_RIGID - 1]
    return authority * a, authority * yaw


def line_of_sight(x0: np.ndarray, p0, v_ref, duration: float, Ts: float,
                  opts: GuidanceOptions, a_max: float, r_dot_max: float) -> np.ndarray:
    """Sampled reference (N, 12) with columns G_COLUMNS, N = duration / Ts + 1.

    ``x0`` is the plant's initial state (position, quaternion, body velocity,
    rates), ``p0``/``v_ref`` the track (m, m/s).
    """
    from ..core.rigid import quat_to_euler

    p0 = np.asarray(p0, float)
    v_ref = np.asarray(v_ref, float)
    U = float(np.hypot(v_ref[0], v_ref[1]))
    psi_ref = math.atan2(v_ref[1], v_ref[0])
    th_hat = np.array([math.cos(psi_ref), math.sin(psi_ref)])
    n_hat = np.array([-th_hat[1], th_hat[0]])
    psi0 = float(quat_to_euler(np.asarray(x0[3:7], float))[2])
    u0 = float(x0[7])  # body surge speed
    r0 = float(x0[12])
    k_a, k_u, w = opts.along_track_gain_1_s, opts.speed_gain_1_s, opts.heading_bandwidth_rad_s
    u_hi = U + opts.speed_margin_m_s
    cos_gate = math.cos(math.radians(opts.heading_gate_deg))

    def controls(t, s):
        px, py, psi, u, r = s
        d = p0[:2] + v_ref[:2] * t - np.array([px, py])
        e_a = float(d @ th_hat)
        e_c = -float(d @ n_hat)
        psi_d = psi_ref - math.atan(e_c / opts.lookahead_m)
        u_d = min(max(U + k_a * e_a, 0.0), u_hi)
        err = _wrap(psi_d - psi)
        u_d *= min(max((math.cos(err) - cos_gate) / (1.0 - cos_gate), 0.0), 1.0)
        u_dot = min(max(k_u * (u_d - u), -a_max), a_max)
        r_dot = min(max(w * w * _wrap(psi_d - psi) - 2 * w * r, -r_dot_max), r_dot_max)
        if (r >= opts.yaw_rate_max_rad_s and r_dot > 0) or \
                (r <= -opts.yaw_rate_max_rad_s and r_dot < 0):
            r_dot = 0.0
        return u_dot, r_dot

    def f(t, s):
        u_dot, r_dot = controls(t, s)
        return [s[3] * math.cos(s[2]), s[3] * math.sin(s[2]), s[4], u_dot, r_dot]

    n = int(round(duration / Ts)) + 1
    t_eval = np.arange(n) * Ts
    sol = solve_ivp(f, (0.0, t_eval[-1]), [x0[0], x0[1], psi0, u0, r0], t_eval=t_eval,
                    method="RK45", rtol=1e-9, atol=1e-9, max_step=0.5)
    if not sol.success:  # smooth bounded right-hand side: not expected, but flagged
        from ..errors import NumericalError

        raise NumericalError(f"the guidance integration failed: {sol.message}")
    px, py, psi, u, r = sol.y
    G = np.zeros((n, len(G_COLUMNS)))
    G[:, 0], G[:, 1] = px, py
    G[:, 2] = p0[2] + v_ref[2] * t_eval
    c, s = np.cos(psi), np.sin(psi)
    G[:, 3], G[:, 4] = u * c, u * s
    G[:, 5] = v_ref[2]
    acc = np.array([controls(t, sol.y[:, k]) for k, t in enumerate(t_eval)])
    G[:, 6] = acc[:, 0] * c - u * r * s
    G[:, 7] = acc[:, 0] * s + u * r * c
    G[:, 9] = np.unwrap(psi)
    G[:, 10] = r
    G[:, 11] = acc[:, 1]
    return G

