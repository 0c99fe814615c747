"""The bare airframe's rigid-body modes, named as the airship literature names them and
checked against its closed-form approximations (issue 28 §6).

Cook, Lipscombe & Goineau (Aeronautical Journal, 2000) describe a conventional airship's
small-perturbation modes about steady level flight: *surge* (a subsidence),
*heave-pitch subsidence*, the *oscillatory pitch-incidence* mode (the pitch pendulum of
the CG hung below the centre of buoyancy, with the aerodynamic pitch stiffness and
damping), *sideslip subsidence*, *yaw subsidence* (a divergence when the hull's Munk
moment beats the fins' directional stability) and the *oscillatory roll pendulum*.

Here the plant (its rigid and added mass, buoyancy and weight, aerodynamic table, modes)
is linearised about its trim at each speed (``pipeline.analysis.model``: the state
z = [p, Theta, q, v, omega, q_dot], Euler angles), open loop. The position and heading
states feed nothing back in calm air and are left out (their eigenvalues are zero).
Each eigenvalue is named by its participation factors |l_i r_i| (left and right
eigenvectors: independent of the states' units) summed over the state groups:

- ``surge``: real, u dominant; ``heave_pitch_subsidence``: real, {w, q, theta} dominant;
- ``pitch_incidence`` (the oscillatory pitch-incidence mode): complex, {w, q, theta}
  dominant;
- ``sideslip_subsidence``, ``yaw_subsidence``: the two real roots of {v, r} dominance,
  named by their r share (the larger: yaw);
- ``roll_pendulum`` (the oscillatory roll pendulum): complex, {p, phi} dominant;

over the rigid-body states only (an elastic mode's own roots, dominated by its q and
q_dot, are not rigid modes; a rigid root may carry some elastic participation).

The approximations (each from the same model's numbers, the literature's forms):

- surge: lambda = X_u / (m + m11), the u row's own derivative A[u, u];
- heave-pitch subsidence and pitch-incidence oscillation: the roots of the longitudinal
  short model {w, q, theta} (A restricted to those states: Z_w, Z_q, M_w, M_q and the
  pendulum stiffness M_theta);
- the pitch pendulum's frequency also in closed form, omega^2 = W z_G / (I_yy + m55)
  (the metacentric moment over the pitch inertia with its added part), reported in the
  note; sideslip and yaw subsidences: the roots of {v, r} (Y_v, Y_r, N_v, N_r, the
  sway-yaw coupling of the added mass included);
- roll pendulum: omega^2 = W z_G / (I_xx + m44) with the damping A[p, p] / 2, both
  the model's: lambda = A[p,p]/2 +- i sqrt(omega^2 - (A[p,p]/2)^2).

The approximations hold where the modes decouple; ``holds`` says where the approximation
is within ``AGREEMENT`` (10 %) of the eigenvalue (relative to its modulus).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd

from ..core.codes import N_RIGID
from ..errors import NumericalError
from ..options import CaseOptions
from . import model as mdl

log = logging.getLogger(__name__)

NAMES = ("surge", "heave_pitch_subsidence", "pitch_incidence",
         "sideslip_subsidence", "yaw_subsidence", "roll_pendulum")
"""The six rigid-body modes, as the literature names them (module docstring)."""
AGREEMENT = 0.10
"""An approximation holds within this fraction of the eigenvalue's modulus."""
KIND = {"surge": "subsidence", "heave_pitch_subsidence": "subsidence",
        "pitch_incidence": "oscillatory", "sideslip_subsidence": "subsidence",
        "yaw_subsidence": "subsidence", "roll_pendulum": "oscillatory"}
"""What the literature expects of each mode: a real root or an oscillatory pair."""
COLUMNS = ["case", "speed_m_s", "mode_name", "kind", "eigenvalue_real", "eigenvalue_imag",
           "approximation_real", "approximation_imag", "relative_error", "holds",
           "approximation", "rigid_participation", "note"]


def _groups(nq: int) -> dict[str, list[int]]:
    """State indices of z (module docstring) by group; positions and heading excluded."""
    n0 = N_RIGID + nq
    return {"u": [n0], "lon": [n0 + 2, n0 + 4, 4], "lat": [n0 + 1, n0 + 5],
            "roll": [n0 + 3, 3], "elastic": [*range(N_RIGID, n0), *range(n0 + 6, 2 * n0)]}


def _kept(nq: int) -> list[int]:
    """The states the modes are computed over: all but the positions and the heading."""
    return [i for i in range(2 * (N_RIGID + nq)) if i not in (0, 1, 2, 5)]


def participation(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(eigenvalues, participation factors (n states, n modes)) of A, each mode's factors
    normalised to sum 1 (|l_ik r_ik| with l the rows of inv(R))."""
    lam, R = np.linalg.eig(A)
    try:
        L = np.linalg.inv(R)
    except np.linalg.LinAlgError as exc:  # defective: no eigenbasis
        raise NumericalError(f"the open-loop plant has no eigenbasis ({exc})") from exc
    P = np.abs(R * L.T)
    P /= np.maximum(P.sum(axis=0, keepdims=True), 1e-300)
    return lam, P


def name_modes(A: np.ndarray, nq: int) -> dict[str, tuple[complex, float]]:
    """The six modes of the plant Jacobian A (z layout): name -> (eigenvalue with
    imag >= 0, its rigid-body participation). A mode not found is absent."""
    keep = _kept(nq)
    pos = {s: k for k, s in enumerate(keep)}
    lam, P = participation(A[np.ix_(keep, keep)])
    g = {k: [pos[i] for i in v] for k, v in _groups(nq).items()}
    share = {k: P[v].sum(axis=0) for k, v in g.items()}
    rigid = share["u"] + share["lon"] + share["lat"] + share["roll"]
    cand = [k for k in range(lam.size) if lam[k].imag >= -1e-12 and rigid[k] > 0.5
            and abs(lam[k]) > 1e-9]
    out: dict[str, tuple[complex, float]] = {}

    def dominant(k):
        return max(("u", "lon", "lat", "roll"), key=lambda s: share[s][k])

    def take(name, ks, key):
        if ks:
            k = max(ks, key=key)
            out[name] = (complex(lam[k]), float(rigid[k]))
            cand.remove(k)

    real = [k for k in cand if abs(lam[k].imag) <= 1e-9 * max(1.0, abs(lam[k]))]
    cplx = [k for k in cand if k not in real]
    take("surge", [k for k in real if dominant(k) == "u"], lambda k: share["u"][k])
    take("heave_pitch_subsidence", [k for k in real if dominant(k) == "lon"],
         lambda k: share["lon"][k])
    take("pitch_incidence", [k for k in cplx if dominant(k) == "lon"],
         lambda k: share["lon"][k])
    take("roll_pendulum", [k for k in cplx if dominant(k) == "roll"],
         lambda k: share["roll"][k])
    lat = [k for k in real if dominant(k) == "lat"]
    r_share = P[pos[N_RIGID + nq + 5]]
    take("yaw_subsidence", lat, lambda k: r_share[k])
    take("sideslip_subsidence", [k for k in real if dominant(k) == "lat" and k in cand],
         lambda k: share["lat"][k])
    return out


def approximations(A: np.ndarray, nq: int, M: np.ndarray, W: float, z_G: float
                   ) -> dict[str, tuple[complex, str]]:
    """The literature's approximations of the six modes: each a decoupled small model,
    its mass sub-matrix (rigid with added mass) against its stability derivatives.

    A: the plant Jacobian (z layout); M: the plant's whole mass matrix (rigid, added and
    elastic, 6 + nq square), so that the generalised-force derivatives are F = M A over
    the acceleration rows; W the weight (N), z_G the CG's height below the centre of
    buoyancy (m). Returns name -> (eigenvalue with imag >= 0, the formula)."""
    n0 = N_RIGID + nq
    iu, iv, iw, ip, iq, ir = n0, n0 + 1, n0 + 2, n0 + 3, n0 + 4, n0 + 5
    F = M @ A[n0:2 * n0, :]  # generalised forces' derivatives (rows u v w p q r, modes)
    u, v, w, p, q, r = range(N_RIGID)  # the rigid rows of F, M

    def small(dofs, states, angle_rates=()):
        """Roots of M[dofs, dofs] x_dot = F[dofs, states] x over ``states`` (the dofs'
        velocities first, then angles), with a kinematic row angle_dot = rate per angle:
        ``angle_rates`` the column of each angle's rate among ``states``."""
        n = len(states)
        Ms = np.eye(n)
        Fs = np.zeros((n, n))
        Ms[:len(dofs), :len(dofs)] = M[np.ix_(dofs, dofs)]
        Fs[:len(dofs), :] = F[np.ix_(dofs, states)]
        for k, col in enumerate(angle_rates):
            Fs[len(dofs) + k, col] = 1.0
        return np.linalg.eigvals(np.linalg.solve(Ms, Fs))

    out: dict[str, tuple[complex, str]] = {
        "surge": (complex(F[u, iu] / M[u, u]), "X_u / (m + m11)"),
    }
    lon = small([w, q], [iw, iq, 4], angle_rates=[1])  # theta_dot = q
    real = lon[np.abs(lon.imag) <= 1e-12 * np.maximum(1.0, np.abs(lon))]
    cplx = lon[lon.imag > 1e-12]
    formula = "{w, q, theta}: (m + m33, I_yy + m55) against Z_w, Z_q, M_w, M_q, M_theta"
    if real.size:
        out["heave_pitch_subsidence"] = (complex(real[np.argmin(np.abs(real))]), formula)
    if cplx.size:
        out["pitch_incidence"] = (complex(cplx[0]), formula)
    lat_M = M[np.ix_([v, r], [v, r])]
    lat = np.linalg.solve(lat_M, F[np.ix_([v, r], [iv, ir])])
    if np.all(np.abs(np.linalg.eigvals(lat).imag) <= 1e-12):
        lam2, P2 = participation(lat)
        k_yaw = int(np.argmax(P2[1]))  # the larger r participation: the yaw mode
        formula = "{v, r}: (m + m22, I_zz + m66, m26) against Y_v, Y_r, N_v, N_r"
        out["yaw_subsidence"] = (complex(lam2[k_yaw]), formula)
        out["sideslip_subsidence"] = (complex(lam2[1 - k_yaw]), formula)
    Ixx = M[p, p]
    w2 = W * z_G / Ixx if Ixx > 0 else float("nan")
    s = 0.5 * F[p, ip] / Ixx if Ixx > 0 else float("nan")
    im = math.sqrt(w2 - s * s) if w2 == w2 and w2 > s * s else 0.0
    out["roll_pendulum"] = (complex(s, im), "L_p / 2 (I_xx + m44) +- i sqrt("
                                        "W z_G / (I_xx + m44) - damping^2)")
    return out


def pitch_pendulum_hz(M: np.ndarray, W: float, z_G: float) -> float:
    """The metacentric pitch pendulum's frequency, sqrt(W z_G / (I_yy + m55)) / 2 pi (Hz)."""
    return math.sqrt(max(W * z_G / M[4, 4], 0.0)) / (2 * math.pi) if M[4, 4] > 0 else np.nan


def rigid_modes(vehicle, table, basis, cases: dict[str, dict], speeds) -> pd.DataFrame:
    """The table ``analysis/rigid_modes.parquet``: for every open-loop case of ``cases``
    (the bare airframe; a closed loop's modes are the analysis's), at each of ``speeds``
    and the case's own, the six modes (module docstring). A speed whose trim fails gives
    a row per mode with NaN and the reason."""
    rows = []
    cache: dict = {}
    for name in sorted(cases):
        co = CaseOptions.from_dict(cases[name], where=f"cases.{name}")
        if str(co.controller) != "open_loop":
            continue
        own = float(co.initial_speed_m_s)
        for v in sorted({float(s) for s in speeds} | {own}):
            try:
                op = mdl.operating_point(vehicle, table, basis, co, v, "redesign", cache)
                A = mdl.linearize(op).A
                M = np.asarray(op.plant.inertia.M, float)
                W = float(op.plant.gravity.W)
                z_G = float(op.plant.inertia.rG[2])
                found = name_modes(A, op.nq)
                approx = approximations(A, op.nq, M, W, z_G)
                note0 = (f"metacentric pitch pendulum sqrt(W z_G / (I_yy + m55)) = "
                         f"{pitch_pendulum_hz(M, W, z_G):.4g} Hz")
            except (NumericalError, np.linalg.LinAlgError, ValueError, ArithmeticError) as e:
                log.warning("rigid modes of %s at %g m/s: %s", name, v, e)
                found, approx, note0 = {}, {}, f"failed: {e}"
            for mode in NAMES:
                lam, share = found.get(mode, (complex(np.nan, np.nan), np.nan))
                ap, formula = approx.get(mode, (complex(np.nan, np.nan), ""))
                err = abs(lam - ap) / abs(lam) if abs(lam) > 0 else np.nan
                note = note0 if mode == "pitch_incidence" or note0.startswith(
                    "failed") else ""
                if mode not in found and not note0.startswith("failed"):
                    note = "not found among the rigid-body roots at this speed"
                rows.append({"case": name, "speed_m_s": v, "mode_name": mode, "kind": KIND[mode],
                             "eigenvalue_real": lam.real, "eigenvalue_imag": lam.imag,
                             "approximation_real": ap.real, "approximation_imag": ap.imag,
                             "relative_error": float(err),
                             "holds": bool(np.isfinite(err) and err <= AGREEMENT),
                             "approximation": formula, "rigid_participation": share,
                             "note": note})
    return pd.DataFrame(rows, columns=COLUMNS)
