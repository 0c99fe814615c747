"""Divergence and flutter of the hull's bending modes with the quasi-steady aeroelastic
coupling (issue 28 §4; docs/analysis.md, "Aeroelastic coupling, divergence and flutter").
The strip model and its calibration: pipeline.strip.

Divergence and flutter (open loop)
----------------------------------
The modes with the rigid body held (the restrained analysis; the free vehicle's closed
loops are the per-controller rows):

    M q_ddot + (C - (q / V) A_d) q_dot + (K - q A_s) q = 0,   V = sqrt(2 q / rho)

swept over q in [0, q_max] at the dataset's density: divergence where a real eigenvalue
crosses zero (also the smallest positive root of det(K - q A_s) = 0), flutter where a
complex pair crosses into the right half plane (its frequency reported).

Per controller, the representative case's sampled closed loop (pipeline.analysis.model)
with the coupling's change of the plant Jacobian added (the same matrices the plant
carries with the coupling on) is searched over speed for the first elastic eigenvalue
to leave the unit circle; the loop without the coupling beside it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import NumericalError
from ..strip import Generalized, model_of

REAL_TOL = 1e-7
"""An eigenvalue is real when |imag| <= REAL_TOL max(s, |lambda|), and grows when its real
part exceeds REAL_TOL s, s the largest structural |lambda| at q = 0 (1/s)."""
BISECT_REL = 1e-6
"""The crossing's bisection stops at this relative width of q."""


# --- the open-loop sweep --------------------------------------------------------------


def system_matrix(M, C, K, A_s, A_d, q: float, rho: float) -> np.ndarray:
    """The first-order matrix of M q'' + (C - (q/V) A_d) q' + (K - q A_s) q = 0 at dynamic
    pressure q (Pa) and density rho (kg/m^3); q/V = sqrt(rho q / 2)."""
    M = np.asarray(M, float)
    n = M.shape[0]
    qv = math.sqrt(max(rho * q / 2.0, 0.0))
    try:
        Ks = np.linalg.solve(M, np.asarray(K, float) - q * np.asarray(A_s, float))
        Cs = np.linalg.solve(M, np.asarray(C, float) - qv * np.asarray(A_d, float))
    except np.linalg.LinAlgError as exc:
        raise NumericalError(f"the modal mass matrix is singular ({exc}); expected a "
                             "positive definite generalized_mass") from exc
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Ks, -Cs]])


def _unstable(lam: np.ndarray, kind: str, scale: float) -> bool:
    real = np.abs(lam.imag) <= REAL_TOL * np.maximum(scale, np.abs(lam))
    sel = real if kind == "divergence" else ~real
    return bool(np.any(lam[sel].real > REAL_TOL * scale))


@dataclass(frozen=True)
class Crossing:
    """The first crossing of one kind below q_max (q NaN when none)."""

    kind: str
    q_Pa: float
    speed_m_s: float
    frequency_hz: float
    status: str


def sweep(M, C, K, A_s, A_d, rho: float, q_max: float, n_grid: int = 400
          ) -> dict[str, Crossing]:
    """The first divergence and the first flutter crossing over q in [0, q_max] (module
    docstring): a log-spaced grid, then bisection of "an eigenvalue of that kind has a
    positive real part" to BISECT_REL. Neither found: status "none below q_max"."""
    if not (rho > 0 and math.isfinite(rho)):
        raise ValueError(f"density {rho!r}: expected a finite density > 0 (kg/m^3)")
    if not (q_max > 0 and math.isfinite(q_max)):
        raise ValueError(f"q_max {q_max!r}: expected a finite dynamic pressure > 0 (Pa)")
    lam0 = np.linalg.eigvals(system_matrix(M, C, K, A_s, A_d, 0.0, rho))
    if not np.all(np.isfinite(lam0)):
        raise NumericalError("the structural eigenvalues are not finite; expected finite "
                             "generalized mass, stiffness and damping")
    scale = max(float(np.max(np.abs(lam0))), 1e-300)
    out = {}
    if np.any(lam0.real >= -REAL_TOL * scale):
        for kind in ("divergence", "flutter"):
            out[kind] = Crossing(kind, math.nan, math.nan, math.nan,
                                 "not stable at q = 0 (a mode without stiffness or "
                                 "damping): no crossing to find")
        return out
    grid = np.concatenate([[0.0], np.geomspace(q_max * 1e-6, q_max, n_grid)])

    def bad(q, kind):
        lam = np.linalg.eigvals(system_matrix(M, C, K, A_s, A_d, q, rho))
        return _unstable(lam, kind, scale), lam

    for kind in ("divergence", "flutter"):
        lo, hi = None, None
        for a, b in itertools.pairwise(grid):
            if bad(b, kind)[0]:
                lo, hi = a, b
                break
        if hi is None:
            out[kind] = Crossing(kind, math.nan, math.nan, math.nan, "none below q_max")
            continue
        while hi - lo > BISECT_REL * hi:
            mid = 0.5 * (lo + hi)
            if bad(mid, kind)[0]:
                hi = mid
            else:
                lo = mid
        lam = bad(hi, kind)[1]
        real = np.abs(lam.imag) <= REAL_TOL * np.maximum(scale, np.abs(lam))
        sel = real if kind == "divergence" else ~real
        k = int(np.argmax(np.where(sel, lam.real, -np.inf)))
        freq = 0.0 if kind == "divergence" else abs(float(lam[k].imag)) / (2 * math.pi)
        q = 0.5 * (lo + hi)
        out[kind] = Crossing(kind, q, math.sqrt(2 * q / rho), freq, "found")
    return out


def static_divergence(K, A_s) -> float:
    """The smallest positive real q with det(K - q A_s) = 0 (Pa), NaN when none."""
    import scipy.linalg as sla

    lam = sla.eigvals(np.asarray(K, float), np.asarray(A_s, float))
    ok = np.isfinite(lam) & (np.abs(lam.imag) <= 1e-9 * np.maximum(1.0, np.abs(lam)))
    ok &= lam.real > 0
    return float(np.min(lam.real[ok])) if np.any(ok) else math.nan


# --- the linearised loops of the cases (per controller) ---------------------------------


def coupling_matrix(op, gen: Generalized, rho: float, x: np.ndarray) -> np.ndarray:
    """dA: the coupling's change of the plant Jacobian (pipeline.analysis.model's z layout)
    about the plant state x (pipeline.core.layout; calm air): the generalised forces of the
    deformation, q A_s q_m + (q / V) A_d q_m_dot on the modes and R_s, R_d on the rigid body
    (the plant's ``aeroelastic: {coupling: true}``), through the inverse of the plant's
    mass matrix; their derivatives in the modal states and, through q = rho V^2 / 2 and
    V = |v|, in the body velocity (the trim's elastic offset makes those non-zero)."""
    from ..core.codes import N_RIGID
    from ..core.layout import MODES, VEL

    nq = op.nq
    n = N_RIGID + nq
    x = np.asarray(x, float)
    v = x[VEL:VEL + 3]
    V = float(np.linalg.norm(v))
    if not V > 0:
        return np.zeros((2 * n, 2 * n))
    qm, qr = x[MODES:MODES + nq], x[MODES + nq:MODES + 2 * nq]
    Msys = np.asarray(op.plant.inertia.M, float)
    Fs = np.vstack([gen.R_s, gen.A_s])
    Fd = np.vstack([gen.R_d, gen.A_d])
    dA = np.zeros((2 * n, 2 * n))
    dA[n:, N_RIGID:n] = np.linalg.solve(Msys, 0.5 * rho * V * V * Fs)
    dA[n:, n + N_RIGID:] = np.linalg.solve(Msys, 0.5 * rho * V * Fd)  # q / V
    for i in range(3):  # d(q)/dv_i = rho v_i, d(q / V)/dv_i = rho v_i / (2 V)
        dF = rho * v[i] * (Fs @ qm) + 0.5 * rho * v[i] / V * (Fd @ qr)
        dA[n:, n + i] += np.linalg.solve(Msys, dF)
    return dA


def elastic_growth(lm, dA: np.ndarray | None = None) -> tuple[float, complex]:
    """(the largest growth rate (1/s) of the sampled closed loop's elastic eigenvalues,
    that eigenvalue (discrete)) with the plant's Jacobian plus dA (None: as linearised).
    An eigenvalue is elastic when the modal states (coordinates and rates) carry more than
    half of its participation."""
    from ..core.codes import N_RIGID
    from .rigid_modes import participation

    loop = _coupled_loop(lm, dA)
    Acl = loop.closed_loop()
    nq = lm.op.nq
    n = N_RIGID + nq
    idx = [*range(N_RIGID, n), *range(n + N_RIGID, 2 * n)]
    try:
        lam, P = participation(Acl)
        share = P[idx].sum(axis=0)
    except NumericalError:
        lam = np.linalg.eigvals(Acl)
        share = np.ones(lam.size)
    el = share > 0.5
    if not np.any(el):
        return math.nan, complex(math.nan, math.nan)
    g = np.log(np.maximum(np.abs(lam), 1e-300)) / loop.Ts
    k = int(np.argmax(np.where(el, g, -np.inf)))
    return float(g[k]), complex(lam[k])


def _coupled_loop(lm, dA: np.ndarray | None):
    """The sampled loop of lm with the plant's Jacobian plus dA (None: lm's own)."""
    from .linear import SampledLoop, zoh

    loop = lm.loop
    if dA is None:
        return loop
    Ad, Bd = zoh(lm.A + dA, lm.B, loop.Ts)
    return SampledLoop(Ad=Ad, Bd=Bd, Kx=loop.Kx, Kc=loop.Kc, Hx=loop.Hx, Hc=loop.Hc,
                       Ts=loop.Ts)


def dominant_mode(lm, dA: np.ndarray | None = None) -> int:
    """The mode (index) whose coordinate and rate carry most of the participation of the
    loop's (plus dA) fastest-growing elastic eigenvalue."""
    from ..core.codes import N_RIGID
    from .rigid_modes import participation

    nq = lm.op.nq
    n = N_RIGID + nq
    lam, P = participation(_coupled_loop(lm, dA).closed_loop())
    idx = [*range(N_RIGID, n), *range(n + N_RIGID, 2 * n)]
    share = P[idx].sum(axis=0)
    g = np.where(share > 0.5, np.abs(lam), -np.inf)
    k = int(np.argmax(g))
    per_mode = P[idx[:nq], k] + P[idx[nq:], k]
    return int(np.argmax(per_mode))


# --- the table analysis/aeroelastic.parquet ---------------------------------------------

GAMMA_AIR = 1.4
R_AIR = 287.05
"""Air's ratio of specific heats and gas constant (J/(kg K)): the speed of sound."""
SPEED_POINTS = 16
"""Speeds of a loop's search grid (the analysis speeds and the case's own among them)."""
LOOP_BISECTIONS = 12
"""Bisection steps of a loop's crossing speed (a relative width of about 2e-4 and less)."""
COLUMNS = ["controller", "case", "analysis", "status",
           "divergence_q_Pa", "divergence_speed_m_s", "divergence_status",
           "divergence_q_static_Pa", "divergence_speed_static_m_s",
           "flutter_q_Pa", "flutter_speed_m_s", "flutter_frequency_hz", "flutter_status",
           "uncoupled_crossing_speed_m_s",
           "searched_q_max_Pa", "searched_speed_max_m_s", "mach_max", "altitude_m",
           "density_kg_m3",
           "case_speed_m_s", "elastic_growth_uncoupled_1_s", "elastic_growth_coupled_1_s",
           "elastic_growth_uncoupled_at_searched_max_1_s",
           "elastic_growth_coupled_at_searched_max_1_s", "elastic_growth_coupled_direct_1_s",
           "nonlinear_check", "nonlinear_growth_below_1_s", "nonlinear_growth_above_1_s",
           "nonlinear_agrees", "calibration_g_fore_z", "calibration_g_aft_z",
           "calibration_g_fore_y", "calibration_g_aft_y", "calibration_residual_z",
           "calibration_residual_y", "munk_k2_minus_k1", "crossflow_eta_cdc_z",
           "added_modal_mass_ratio_max", "note"]

NONLINEAR_NOT_RUN = "not run: no crossing below q_max to check"


def q_limit(vehicle, mach_max: float) -> tuple[float, float, float]:
    """(rho, q_max, V_max) of the search: the dataset's density and the dynamic pressure
    at Mach ``mach_max`` at its temperature (the incompressible quasi-steady model's limit;
    ISA 288.15 K when the dataset gives none)."""
    from ..errors import InputError

    atm = vehicle.atmosphere
    rho = float(atm.density_kg_m3)
    if not (rho > 0 and math.isfinite(rho)):
        raise InputError(f"density {rho!r}: expected a finite density > 0 (kg/m^3)",
                         "ingest/vehicle.json", column="atmosphere.density_kg_m3")
    T = float(atm.temperature_K) if atm.temperature_K else 288.15
    v_max = mach_max * math.sqrt(GAMMA_AIR * R_AIR * T)
    return rho, 0.5 * rho * v_max ** 2, v_max


def representative_cases(cases: dict[str, dict]) -> dict[str, str]:
    """controller -> the case analysed for it: among ``cases`` with that controller the one
    with the shortest name (then the first by name: ``ttc`` before ``ttc_rest``)."""
    from ..options import CaseOptions

    out: dict[str, str] = {}
    for name in sorted(cases, key=lambda c: (len(c), c)):
        c = str(CaseOptions.from_dict(cases[name], where=f"cases.{name}").controller)
        out.setdefault(c, name)
    return out


CHECK_BAND = 0.05
"""The nonlinear check flies the case at (1 -+ CHECK_BAND) times the predicted speed."""
CHECK_DURATION_S = 30.0
"""Length of each nonlinear check run (s)."""


def nonlinear_check(vehicle, table, basis, case, v_pred: float, mode: str,
                    freq_hz: float) -> dict:
    """Fly ``case`` (the coupling on) just below and just above the predicted crossing speed
    and fit the growth rate of the mode's envelope (pipeline.analysis.predictions'
    envelope_growth): the prediction holds when it is negative below and positive above.
    Returns the row's nonlinear_* entries."""
    from ..sim.simulate import simulate
    from . import model as mdl
    from .predictions import channel_signal, envelope_growth

    out, runs = {}, []
    for side, f in (("below", 1 - CHECK_BAND), ("above", 1 + CHECK_BAND)):
        c = mdl.case_at_speed(case, f * v_pred).replace(duration_s=CHECK_DURATION_S)
        ds = simulate(vehicle, table, basis, c, name=f"aeroelastic_check_{side}").to_xarray()
        t, y, _ = channel_signal(ds, mode)
        g, _ = envelope_growth(t, y, freq_hz, oscillatory=freq_hz > 0)
        st = str(ds.attrs.get("status", "ok"))
        out[f"nonlinear_growth_{side}_1_s"] = g
        runs.append(f"{f * v_pred:.4g} m/s: {mode} growth {g:.3g} 1/s"
                    + ("" if st == "ok" else f" (the run stopped: {st})"))
    gb, ga = out["nonlinear_growth_below_1_s"], out["nonlinear_growth_above_1_s"]
    ok = bool(gb < 0 < ga)
    out["nonlinear_agrees"] = ok
    out["nonlinear_check"] = (("agrees" if ok else "does not agree")
                              + f" (growth changes sign within {100 * CHECK_BAND:.0f} %: "
                              + ("yes" if ok else "no") + "): " + "; ".join(runs))
    return out


def _loop_row(vehicle, table, basis, name, case, gen, rho, v_max, neutral, cache, speeds,
              check=True):
    """The row of one case's linearised loop: the first speed up to v_max where an elastic
    eigenvalue of the coupled loop grows (module docstring)."""
    from ..options import AeroelasticOptions, CaseOptions
    from . import model as mdl
    from .case import case_speed

    co = CaseOptions.from_dict(case, where=f"cases.{name}")
    own = case_speed(co, int(basis.sizes.get("mode", 0)))
    grid = sorted({float(s) for s in speeds if 0 < s <= v_max} | {own}
                  | {float(s) for s in np.geomspace(max(own, 1.0), v_max, SPEED_POINTS)})
    evals: dict[float, tuple[float, float, complex]] = {}
    modes_at: dict[float, str] = {}

    co_on = co.replace(aeroelastic=AeroelasticOptions(coupling=True))

    def at(v):
        """(growth off, growth on, the eigenvalue on) at v: the loop linearised once, the
        coupling's dA (:func:`coupling_matrix`) added at the same equilibrium."""
        if v not in evals:
            op = mdl.operating_point(vehicle, table, basis, co, v, "redesign", cache)
            lm = mdl.linearize(op)
            g_off, _ = elastic_growth(lm)
            dA = coupling_matrix(op, gen, rho, mdl.x_of(op, lm.eq.e, mdl.T_LIN))
            g_on, lam = elastic_growth(lm, dA)
            evals[v] = (g_off, g_on, lam)
            modes_at[v] = op.modes[dominant_mode(lm, dA)] if op.nq else ""
        return evals[v]

    row = {"controller": str(co.controller), "case": name, "analysis": "linearised_loop",
           "case_speed_m_s": own, "nonlinear_check": NONLINEAR_NOT_RUN}
    searched, fail, done, notes = math.nan, "", [], []
    for v in grid:  # every speed (about 0.1 s each): the growths along the whole range
        try:
            at(v)
        except (NumericalError, np.linalg.LinAlgError, ValueError, ArithmeticError) as e:
            fail = f"the linearisation fails at {v:.4g} m/s ({e}); searched below it"
            break
        searched = v
        done.append(v)
    try:  # the coupled plant linearised directly at the case's own speed (its own trim)
        op = mdl.operating_point(vehicle, table, basis, co_on, own, "redesign", cache)
        row["elastic_growth_coupled_direct_1_s"] = elastic_growth(mdl.linearize(op))[0]
    except (NumericalError, np.linalg.LinAlgError, ValueError, ArithmeticError) as e:
        notes.append(f"the coupled plant's own linearisation fails at {own:.4g} m/s ({e})")
    for k, v in (("", own), ("_at_searched_max", searched)):
        if v in evals:
            row[f"elastic_growth_uncoupled{k}_1_s"] = evals[v][0]
            row[f"elastic_growth_coupled{k}_1_s"] = evals[v][1]
    row["searched_speed_max_m_s"] = searched
    row["searched_q_max_Pa"] = 0.5 * rho * searched ** 2 if searched == searched else math.nan
    notes += [fail] if fail else []

    def crossing(j):
        """The first speed where the loop's elastic growth (j = 0: coupling off, 1: on)
        rises above neutral from a neutral or stable speed, bisected; (speed, eigenvalue)
        or None; and whether it grows from the lowest speed."""
        on = [evals[v][j] > neutral for v in done]
        br = next(((done[i - 1], done[i]) for i in range(1, len(done))
                   if on[i] and not on[i - 1]), None)
        if br is None:
            return None, bool(on and on[0])
        lo, hi = br
        for _ in range(LOOP_BISECTIONS):
            mid = 0.5 * (lo + hi)
            try:
                g = at(mid)[j]
            except (NumericalError, np.linalg.LinAlgError, ValueError, ArithmeticError):
                break
            lo, hi = (mid, hi) if g <= neutral else (lo, mid)
        return (0.5 * (lo + hi), evals[hi][2], hi), bool(on and on[0])

    (c_on, low_on), (c_off, low_off) = crossing(1), crossing(0)
    row["uncoupled_crossing_speed_m_s"] = c_off[0] if c_off else math.nan
    for k in ("divergence", "flutter"):
        row[f"{k}_status"] = "none below q_max"
    if low_off:
        notes.append(f"with the coupling off an elastic eigenvalue grows already at "
                     f"{grid[0]:.4g} m/s")
    if c_on is not None:
        v, lam, v_hi = c_on
        kind = "divergence" if abs(np.angle(lam)) < 1e-6 else "flutter"
        row[f"{kind}_speed_m_s"] = v
        row[f"{kind}_q_Pa"] = 0.5 * rho * v * v
        row[f"{kind}_status"] = "found"
        if kind == "flutter":
            row["flutter_frequency_hz"] = abs(float(np.angle(lam))) / (2 * math.pi * co.Ts_s)
        if c_off is None:
            off = "the loop without the coupling does not cross: the coupling's crossing"
        else:
            d = v / c_off[0] - 1
            off = (f"the loop without the coupling crosses at {c_off[0]:.4g} m/s "
                   f"({100 * d:+.2g} %): the loop's own crossing, "
                   + ("moved by the coupling" if abs(d) > 1e-3 else "the coupling does not "
                      "move it"))
        row["status"] = f"{kind} at {v:.4g} m/s (q = {0.5 * rho * v * v:.4g} Pa); {off}"
        if check:
            try:
                row.update(nonlinear_check(vehicle, table, basis, co_on, v, modes_at[v_hi],
                                           row.get("flutter_frequency_hz", 0.0)))
            except (NumericalError, np.linalg.LinAlgError, ValueError, ArithmeticError) as e:
                row["nonlinear_check"] = f"failed: {e}"
    elif low_on:
        row["status"] = (f"an elastic eigenvalue grows from the lowest searched speed, "
                         f"{grid[0]:.4g} m/s ({'also' if low_off else 'not'} with the "
                         "coupling off): no crossing")
        for k in ("divergence", "flutter"):
            row[f"{k}_status"] = "unstable from the lowest searched speed"
    else:
        row["status"] = "none below q_max"
        if fail:
            row["status"] = f"none below {row['searched_q_max_Pa']:.4g} Pa (trim limit)"
        if c_off is not None:
            row["status"] += (f" (without the coupling the loop crosses at {c_off[0]:.4g} m/s:"
                              " the coupling removes that crossing)")
    row["note"] = "; ".join(notes)
    return row


def aeroelastic(vehicle, table, basis, cases: dict[str, dict], speeds, mach_max: float,
                neutral: float, check: bool = True) -> tuple[pd.DataFrame, dict]:
    """The table ``analysis/aeroelastic.parquet`` and a summary for the log: the restrained
    modes' divergence and flutter (row ``open_loop`` / ``restrained_modes``), then per
    controller of ``cases`` its representative case's linearised loop with the coupling
    (module docstring), its crossing flown just below and above (``check``: the nonlinear
    check). Every row carries the calibration."""

    rho, q_max, v_max = q_limit(vehicle, mach_max)
    _, cal, gen = model_of(basis, table)
    M = np.asarray(basis["generalized_mass"].values, float)
    K = np.asarray(basis["stiffness"].values, float)
    C = np.asarray(basis["damping"].values, float)
    alt = getattr(vehicle.atmosphere, "altitude_m", None)
    common = {"altitude_m": float(alt) if alt is not None else math.nan,
              "density_kg_m3": rho, "mach_max": mach_max, "calibration_g_fore_z": cal.g_fore["z"],
              "calibration_g_aft_z": cal.g_aft["z"], "calibration_g_fore_y": cal.g_fore["y"],
              "calibration_g_aft_y": cal.g_aft["y"], "calibration_residual_z": cal.residual["z"],
              "calibration_residual_y": cal.residual["y"], "munk_k2_minus_k1": cal.munk_k,
              "crossflow_eta_cdc_z": cal.crossflow_eta_cdc["z"],
              "added_modal_mass_ratio_max": float(np.max(
                  rho * np.diag(gen.added_mass_per_rho) / np.diag(M)))}
    res = sweep(M, C, K, gen.A_s, gen.A_d, rho, q_max)
    q_static = static_divergence(K, gen.A_s)
    row = {"controller": "open_loop", "case": "", "analysis": "restrained_modes",
           "searched_q_max_Pa": q_max, "searched_speed_max_m_s": v_max,
           "divergence_q_static_Pa": q_static,
           "divergence_speed_static_m_s": math.sqrt(2 * q_static / rho),
           "nonlinear_check": NONLINEAR_NOT_RUN}
    for k, c in res.items():
        row[f"{k}_q_Pa"], row[f"{k}_speed_m_s"] = c.q_Pa, c.speed_m_s
        row[f"{k}_status"] = c.status
    row["flutter_frequency_hz"] = res["flutter"].frequency_hz
    found = [k for k, c in res.items() if c.status == "found"]
    row["status"] = ("; ".join(f"{k} at {res[k].q_Pa:.4g} Pa" for k in found) if found
                     else res["divergence"].status)
    row["note"] = (f"det(K - q A_s) = 0 at q = {q_static:.4g} Pa "
                   f"({math.sqrt(2 * q_static / rho):.4g} m/s)"
                   + (" beyond q_max: outside the incompressible quasi-steady model"
                      if q_static > q_max else "") if q_static == q_static
                   else "det(K - q A_s) has no positive root")
    rows = [{**common, **row}]
    cache: dict = {}
    for ctrl, name in sorted(representative_cases(cases).items()):
        try:
            r = _loop_row(vehicle, table, basis, name, cases[name], gen, rho, v_max, neutral,
                          cache, speeds, check)
        except (NumericalError, np.linalg.LinAlgError, ValueError, ArithmeticError) as e:
            r = {"controller": ctrl, "case": name, "analysis": "linearised_loop",
                 "status": f"failed: {e}", "nonlinear_check": NONLINEAR_NOT_RUN}
        rows.append({**common, **r})
    df = pd.DataFrame(rows).reindex(columns=COLUMNS)
    summary = {"rho": rho, "q_max": q_max, "v_max": v_max, "calibration": cal,
               "q_static": q_static}
    return df, summary
