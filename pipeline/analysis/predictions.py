"""Linear predictions beside the nonlinear runs (issue 18 §3): ``analysis/predictions.parquet``.

For each case, at its own speed: what the linear model predicts (stable, neutral or
unstable; the worst eigenvalue's growth rate, label and frequency; the dominant
oscillation: the least damped oscillatory eigenvalue) beside what the simulation did
(status, saturation, chaos; the growth rate of the envelope and the dominant frequency
of the spectrum of the channel the linear model names).

Measured on the run (``sim/<case>.nc``), on the channel a linear label names: the error
against the track in the track frame for x, y, z (along, across, down), the attitude
error for phi, theta, psi, the modal coordinate for a mode, the position error's norm for
a controller state.

- growth rate, on the worst eigenvalue's channel: its envelope (the RMS about the window
  mean in windows of one linear period, 0.1 s to 10 s; for a real eigenvalue the largest
  departure from the start in 5 s windows), the least-squares slope of ln(envelope) from
  the first window to the first at half the peak (the growth phase; over the whole run
  when that is among the first two windows: a decay);
- dominant frequency, on the dominant oscillation's channel: the peak of the
  Hann-windowed spectrum of the detrended channel after the first second (above 2 /
  duration).

Verdict: a run saturated for more than ``saturation_threshold`` of its samples is
outside the linear model ("saturation makes the linear model meaningless"), and the
note says whether the linear instability is the one that drives it there (its
frequency matches the run's within 25 %); otherwise the linear and the nonlinear
stability agree or disagree.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from .model import RIGID_LABELS

FREQ_MATCH = 0.25
"""Relative difference within which a linear and a measured frequency match."""

COLUMNS = [
    "case", "speed_m_s", "linear_stability", "linear_growth_rate_1_s", "linear_worst_label",
    "linear_worst_frequency_hz", "linear_dominant_label", "linear_dominant_frequency_hz",
    "linear_dominant_damping", "linear_min_disk_margin", "linear_mimo_disk_margin",
    "crossing_speed_m_s", "equilibrium_converged", "saturated_at_equilibrium",
    "feedback_culprit", "growth_without_culprit_1_s", "fd_step_consistency",
    "initial", "sim_status", "sim_completed", "sim_stopped_at_s", "saturation_fraction", "chaotic",
    "sim_channel", "sim_growth_rate_1_s", "sim_growth_window", "sim_frequency_channel",
    "sim_dominant_frequency_hz",
    "frequency_match", "verdict", "note",
]


def linear_prediction(a: xr.Dataset) -> dict:
    """The prediction of an analysis Dataset at the case's own speed."""
    v = float(a.attrs["case_speed_m_s"])
    k = int(np.argmin(np.abs(a["speed"].values - v)))
    row = {"speed_m_s": float(a["speed"].values[k])}
    st = str(a["stability"].values[k])
    row["linear_stability"] = st
    if st == "failed":
        return row
    g = a["growth_rate"].values[k]
    fr = a["eigen_frequency"].values[k]
    lab = a["eigen_label"].values[k].astype(str)
    zeta = a["damping_ratio"].values[k]
    row.update(linear_growth_rate_1_s=float(g[0]), linear_worst_label=str(lab[0]),
               linear_worst_frequency_hz=float(fr[0]))
    nyq = 0.5 / float(a.attrs["Ts_s"])
    osc = np.nonzero((fr > 1e-3) & (fr < 0.45 * nyq))[0]  # oscillatory, not a sampling artefact
    if osc.size:
        j = osc[np.argmax(g[osc])]
        row.update(linear_dominant_label=str(lab[j]), linear_dominant_frequency_hz=float(fr[j]),
                   linear_dominant_damping=float(zeta[j]))
    gw = a["growth_without_feedback"].values[k]
    if st == "unstable" and np.isfinite(gw).any():
        j = int(np.nanargmin(gw))
        if gw[j] < 0.5 * g[0]:
            row.update(feedback_culprit=str(a["state"].values[j]),
                       growth_without_culprit_1_s=float(gw[j]))
    row["fd_step_consistency"] = float(a["fd_step_consistency"].values[k])
    row.update(linear_min_disk_margin=float(a["min_disk_margin"].values[k]),
               linear_mimo_disk_margin=float(a["mimo_disk_margin"].values[k]),
               crossing_speed_m_s=float(a.attrs["crossing_speed_m_s"]),
               equilibrium_converged=bool(a["equilibrium_converged"].values[k] == 1),
               saturated_at_equilibrium=int(np.nansum(a["saturated_at_equilibrium"].values[k])))
    return row


def channel_signal(sim: xr.Dataset, label: str) -> tuple[np.ndarray, np.ndarray, str]:
    """(t, signal, description) of the channel named by a linear label (module docstring)."""
    t = sim["time"].values
    X, R = sim["X"].values, sim["X_ref"].values
    psi = float(R[0, 5])
    c, s = math.cos(psi), math.sin(psi)
    ex, ey = X[:, 0] - R[:, 0], X[:, 1] - R[:, 1]
    if label == "x":
        return t, c * ex + s * ey, "along-track error (m)"
    if label == "y":
        return t, -s * ex + c * ey, "cross-track error (m)"
    if label == "z":
        return t, X[:, 2] - R[:, 2], "vertical error (m)"
    if label in RIGID_LABELS:
        j = RIGID_LABELS.index(label)
        d = X[:, j] - R[:, j]
        return t, (d + math.pi) % (2 * math.pi) - math.pi, f"{label} error (rad)"
    modes = list(map(str, sim["mode"].values))
    if label in modes:
        return t, sim["q"].values[:, modes.index(label)], f"{label} (m kg1/2)"
    e = np.sqrt(ex**2 + ey**2 + (X[:, 2] - R[:, 2]) ** 2)
    return t, e, "position error norm (m)"


def envelope_growth(t: np.ndarray, y: np.ndarray, f_hint: float,
                    oscillatory: bool = True) -> tuple[float, str]:
    """(growth rate 1/s, which part of the run it was fitted on): module docstring; a
    non-oscillatory channel's envelope is its largest departure from its start per window."""
    if t.size < 20:
        return math.nan, "too short"
    Ts = float(t[1] - t[0])
    W = 1.0 / f_hint if oscillatory and np.isfinite(f_hint) and f_hint > 0 else 5.0
    W = min(max(W, 0.1), 10.0)
    nw = max(int(round(W / Ts)), 2)
    k = y.size // nw
    if k < 3:
        return math.nan, "too short"
    blocks = y[:k * nw].reshape(k, nw)
    if oscillatory:
        env = np.sqrt(np.mean((blocks - blocks.mean(axis=1, keepdims=True)) ** 2, axis=1))
    else:
        env = np.abs(blocks - y[0]).max(axis=1)
    tc = t[:k * nw].reshape(k, nw).mean(axis=1)
    good = env > 0
    if good.sum() < 3:
        return math.nan, "no oscillation"
    peak = float(np.max(env[good]))
    k50 = int(np.argmax(env >= 0.5 * peak))  # the growth phase ends at half the peak
    if k50 >= 2:
        sel = slice(0, k50 + 1)
        what = f"growth phase, 0 to {tc[k50]:.2f} s"
    else:
        sel = slice(0, k)
        what = "over the run"
    ts, es = tc[sel][good[sel]], env[sel][good[sel]]
    if ts.size < 2:
        return math.nan, "no oscillation"
    return float(np.polyfit(ts, np.log(es), 1)[0]), what


def dominant_frequency(t: np.ndarray, y: np.ndarray) -> float:
    """The spectral peak (Hz) of the detrended signal after its first second."""
    sel = t >= min(1.0, t[-1] / 4)
    tt, yy = t[sel], y[sel]
    if tt.size < 16:
        return math.nan
    yy = yy - np.polyval(np.polyfit(tt - tt[0], yy, 1), tt - tt[0])
    P = np.abs(np.fft.rfft(yy * np.hanning(yy.size)))
    f = np.fft.rfftfreq(yy.size, float(tt[1] - tt[0]))
    ok = f > 2.0 / max(tt[-1] - tt[0], 1e-9)
    if not ok.any() or not np.any(P[ok] > 0):
        return math.nan
    return float(f[ok][np.argmax(P[ok])])


def measured(sim: xr.Dataset, row: dict) -> dict:
    """The run's growth rate on the channel of the worst eigenvalue (its envelope if that
    oscillates, else its departure), its dominant frequency on the channel of the
    dominant oscillation."""
    worst = row.get("linear_worst_label") or "x"
    fw = row.get("linear_worst_frequency_hz", math.nan)
    osc = bool(np.isfinite(fw) and fw > 1e-3)
    t, y, what = channel_signal(sim, worst)
    g, window = envelope_growth(t, y, fw, osc)
    dom = row.get("linear_dominant_label") or worst
    t2, y2, what2 = channel_signal(sim, dom)
    return {"sim_channel": what, "sim_growth_rate_1_s": g, "sim_growth_window": window,
            "sim_frequency_channel": what2, "sim_dominant_frequency_hz":
            dominant_frequency(t2, y2)}


def verdict(row: dict, threshold: float) -> tuple[str, str]:
    """(verdict, why) of one case's linear prediction against its nonlinear run (``row``:
    its predictions row, updated with ``frequency_match``); ``threshold``: the saturation
    fraction above which the linear model is not expected to hold."""
    lin = row.get("linear_stability", "failed")
    sat = row.get("saturation_fraction", math.nan)
    fl, fs = row.get("linear_dominant_frequency_hz", math.nan), row.get(
        "sim_dominant_frequency_hz", math.nan)
    match = bool(np.isfinite(fl) and np.isfinite(fs) and abs(fs - fl) <= FREQ_MATCH * fl)
    row["frequency_match"] = match
    if lin == "failed":
        return "no linear model", "the analysis failed at this speed"
    notes = []
    if row.get("feedback_culprit"):
        notes.append(f"the instability lives on the feedback of {row['feedback_culprit']} "
                     f"(without it the worst growth is {row['growth_without_culprit_1_s']:.3g} "
                     "1/s)")
    dm = row.get("linear_min_disk_margin", math.nan)
    if lin != "unstable" and np.isfinite(dm) and dm < 0.3:
        notes.append(f"stable with a small margin (disk margin {dm:.3g}): a small "
                     "nonlinearity can destabilise it")
    if row.get("fd_step_consistency", 0.0) > 1e-2:
        notes.append("the controller is not smooth at the linearisation scale (a rate limit "
                     "or an active constraint): the linear model holds only for tiny "
                     "perturbations")
    if row.get("initial") == "rest":
        notes.append("from rest: the start is far outside the linear neighbourhood")
    v, why = _verdict(row, lin, sat, threshold, match, fl, fs)
    return v, "; ".join([w for w in [why, *notes] if w])


def _verdict(row, lin, sat, threshold, match, fl, fs) -> tuple[str, str]:
    completed = bool(row.get("sim_completed", False))
    g = row.get("sim_growth_rate_1_s", math.nan)
    if np.isfinite(sat) and sat > threshold:
        if not row.get("equilibrium_converged", True) or row.get("saturated_at_equilibrium"):
            why = (f"the operating point itself is saturated ({row.get('saturated_at_equilibrium')}"
                   " propellers at a limit) or not an equilibrium: holding it takes more thrust "
                   "than the propellers give")
            if lin == "unstable":
                why += (f"; the saturated loop is unstable there too "
                        f"({row.get('linear_worst_label')})")
        elif lin == "unstable":
            why = (f"the linear instability ({row.get('linear_worst_label')}, growth "
                   f"{row.get('linear_growth_rate_1_s', math.nan):.3g} 1/s) drives the thrust "
                   "to its limits")
            why += (f"; the run oscillates at its frequency ({fs:.3g} Hz against "
                    f"{fl:.3g} Hz)" if match else "")
        else:
            why = ("the linear loop is stable: the saturation comes from the large initial "
                   "transient, outside the linear model")
        return ("saturation makes the linear model meaningless "
                f"(saturated {100 * sat:.0f} % of the samples)"), why
    diverged = not completed
    if lin == "unstable":
        if diverged or (np.isfinite(g) and g > 0):
            return "agree: unstable", ("frequency matches" if match else "")
        return "disagree: linear unstable, run bounded", ""
    if diverged:
        return "disagree: linear " + lin + ", run stopped", str(row.get("sim_status", ""))
    return "agree: " + lin, ("frequency matches" if match else "")


def predictions(analysis: dict[str, xr.Dataset], sims: dict[str, Path],
                metrics: pd.DataFrame, threshold: float) -> pd.DataFrame:
    """One row per analysed case (module docstring)."""
    m = metrics.set_index("case") if "case" in metrics.columns else metrics
    rows = []
    for name in sorted(analysis):
        a = analysis[name]
        row = {"case": name, **linear_prediction(a),
               "initial": json.loads(a.attrs.get("case_options", "{}")).get("initial")}
        if name in m.index:
            mr = m.loc[name]
            row.update(sim_status=str(mr.get("status", "")),
                       sim_completed=bool(mr.get("completed", False)),
                       sim_stopped_at_s=float(mr.get("stopped_at_s", math.nan)),
                       saturation_fraction=float(mr.get("saturation_fraction", math.nan)),
                       chaotic=str(mr.get("chaotic", "")))
        if name in sims and Path(sims[name]).is_file() and "linear_worst_label" in row:
            with xr.open_dataset(sims[name]) as sim:
                row.update(measured(sim[["X", "X_ref", "q"]].load(), row))
        row["verdict"], row["note"] = verdict(row, threshold)
        rows.append(row)
    df = pd.DataFrame(rows)
    for c in COLUMNS:
        if c not in df.columns:
            df[c] = np.nan
    return df[COLUMNS]
