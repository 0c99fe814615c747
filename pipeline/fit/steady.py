"""Steady coefficients from FSI convergence histories (paper §2.3, Fig. 5).

Each Fluent history of a coefficient is a decaying oscillation about its
steady value plus solver noise. Per history this module

1. finds the oscillation period T from the dominant peak of the periodogram of
   the detrended history, refined by a least-squares fit of a damped sinusoid
   ``s + A exp(-lambda t) cos(omega t + phi)`` (``scipy.optimize.curve_fit``);
2. computes the paper's estimate, the time average over the last full period
   ``[t_end - T, t_end]`` (trapezoidal rule, window start interpolated), and
   the fitted asymptote ``s``;
3. measures convergence: the envelope left at the end ``|A| exp(-lambda t_end)``,
   the fit's RMS residual, the half peak-to-peak amplitude over the last period,
   the number of periods the record holds, and whether the envelope decays;
4. tests the history itself for a drift (:func:`drift_test`): the model with a linear
   trend added, ``s + b t + A exp(-lambda t) cos(omega t + phi)``, fitted to the whole
   record by least squares; ``drift`` = b times half the record is how far the mean
   still moves over the record's second half, ``drift_se`` its standard error (inflated
   for the residuals' lag-1 autocorrelation). The oscillation is a nuisance term of the
   test, so a decaying transient is not a trend, and the standard error carries the
   confounding of a trend with a transient on a short record. Measured beyond three
   standard errors: at most 0.0003 of a coefficient's range over the 672 reference
   histories (records of 1.4-1.9 periods), 0.0001 over skyship_b's 240 and the
   example's 18, none over two drawn vehicles' 216; a drift of 5 % of the range over
   the record added to them is found in 94.4 to 100 % of them, one of 10 % in all, one
   of 2 % (1 % over the second half: the tolerance) in at most 0.6 %.

A history is converged (``converged``) when its oscillation decays, the record holds at
least one period of it (a shorter one shows the start-up transient only), the drift over
the second half is within ``tolerance`` of the coefficient's range after three standard
errors, the oscillation left at the end is within 10 x ``tolerance``, and, where the
value is the fitted asymptote (an extrapolation), the fit is clean (RMS residual within
``tolerance``). ``why`` says which of these failed. The record's length alone decides
nothing.

Estimator choice (``method``): ``last_period`` (the paper's), ``damped_fit``
(the asymptote), or ``auto``: the paper's average when the record holds at
least ``min_periods`` periods, the oscillation left at the end is within
the tolerance and the drift test finds none, otherwise the asymptote (a record of
120 steps of 0.02 s holds only 1.6 periods of a 0.7 Hz first bending mode: the
last-period average then still carries part of the transient). The table records
which one each row used.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from scipy import optimize

from ..errors import InputError

MIN_SAMPLES = 16
METHODS = ("auto", "last_period", "damped_fit")


@dataclass(frozen=True)
class SteadyEstimate:
    """Steady value of one history and the evidence behind it.

    Attributes
    ----------
    last_period_mean : float
        Time average over the last full period (the paper's estimate).
    asymptote : float
        Fitted asymptote of the damped sinusoid (NaN if the fit failed).
    period_s : float
        Oscillation period, s (NaN if none was found).
    window_start_s, window_end_s : float
        The averaging window, s.
    n_periods : float
        Record length over the period.
    amplitude : float
        Half peak-to-peak over the last period (includes noise).
    envelope_end : float
        Fitted oscillation envelope left at the end of the record.
    decay_rate_s : float
        Fitted envelope decay rate lambda, 1/s (positive: decaying).
    fit_rms : float
        RMS residual of the damped-sinusoid fit (NaN if it failed).
    drift : float
        How far the history's mean moves over the second half of the record by the
        trend term of :func:`drift_test` (units of the coefficient).
    drift_se : float
        Its standard error.
    """

    last_period_mean: float
    asymptote: float
    period_s: float
    window_start_s: float
    window_end_s: float
    n_periods: float
    amplitude: float
    envelope_end: float
    decay_rate_s: float
    fit_rms: float
    drift: float = float("nan")
    drift_se: float = float("nan")


def _window_mean(t: np.ndarray, y: np.ndarray, t0: float, t1: float) -> float:
    """Trapezoidal time average of y over [t0, t1] (t0 interpolated)."""
    inside = (t > t0) & (t <= t1)
    tt = np.concatenate([[t0], t[inside]])
    yy = np.concatenate([[np.interp(t0, t, y)], y[inside]])
    return float(np.trapezoid(yy, tt) / (tt[-1] - tt[0]))


def _damped(t, s, a, lam, w, ph):
    return s + a * np.exp(-lam * t) * np.cos(w * t + ph)


@functools.lru_cache(maxsize=8)
def _basis(n: int, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Variable-projection basis for records of n samples spaced dt (cached).

    Returns the grid of (omega, lambda), the regressors (k, n, 3) and the
    inverses of their normal matrices (k, 3, 3).
    """
    t = np.arange(n) * dt
    span = t[-1]
    w = 2 * np.pi / np.geomspace(2.5 * dt, 2.0 * span, 60)
    lam = np.concatenate([[0.0], np.geomspace(0.05, 20.0, 24) / span])
    W, L = (a.ravel() for a in np.meshgrid(w, lam, indexing="ij"))
    env = np.exp(-L[:, None] * t)
    A = np.stack([np.ones_like(env), env * np.cos(W[:, None] * t),
                  env * np.sin(W[:, None] * t)], axis=-1)
    AtA = np.einsum("kni,knj->kij", A, A, optimize=True)
    inv = np.linalg.pinv(AtA)
    return np.column_stack([W, L]), np.ascontiguousarray(A.transpose(0, 2, 1)), inv, t


def _grid_start(t: np.ndarray, y: np.ndarray) -> tuple[float, float, float, float, float]:
    """Global start for the damped-sinusoid fit by variable projection.

    For fixed (lambda, omega) the model is linear in (s, a cos phi, a sin phi):
    solve that least-squares problem on a grid of decay rates and frequencies
    (periods from 2.5 samples to twice the record) and keep the best.
    """
    dt = float(np.median(np.diff(t)))
    uniform = np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-9)
    grid, At, inv, _ = _basis(t.size, round(dt, 12))
    if not uniform:  # rare: irregular report times; build the regressors for these times
        env = np.exp(-grid[:, 1:2] * t)
        At = np.stack([np.ones_like(env), env * np.cos(grid[:, :1] * t),
                       env * np.sin(grid[:, :1] * t)], axis=1)
        inv = np.linalg.pinv(At @ At.transpose(0, 2, 1))
    Aty = At @ y
    coef = np.einsum("kij,kj->ki", inv, Aty)
    res = float(y @ y) - np.einsum("ki,ki->k", coef, Aty)
    k = int(np.nanargmin(res))
    s0, ca, sa = coef[k]
    w, lam = grid[k]
    return float(s0), float(np.hypot(ca, sa)), float(lam), float(w), float(np.arctan2(-sa, ca))


@functools.lru_cache(maxsize=8)
def _trend_basis(n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The regressors of :func:`_basis` with a linear trend added, (k, 4, n): 1, the
    time centred and scaled to [-1/2, 1/2], the damped cosine and sine; and the inverses
    of their normal matrices (k, 4, 4) (cached)."""
    _, At, _, t = _basis(n, dt)
    tc = (t - 0.5 * t[-1]) / t[-1]
    A4 = np.concatenate([At[:, :1], np.broadcast_to(tc, (At.shape[0], 1, n)), At[:, 1:]],
                        axis=1)
    inv = np.linalg.pinv(np.einsum("kin,kjn->kij", A4, A4, optimize=True))
    return np.ascontiguousarray(A4), inv


DRIFT_K = 3.0
"""Standard errors a drift must exceed the tolerance by to count (``drift_test``)."""


def _trend_model(t, s, b, a, c, lam, w):
    """s + b (t / T - 1/2) + exp(-lam t) (a cos w t + c sin w t), T = t[-1] (t from 0)."""
    return s + b * (t / t[-1] - 0.5) + np.exp(-lam * t) * (a * np.cos(w * t) + c * np.sin(w * t))


def drift_test(t: np.ndarray, y: np.ndarray, start: tuple[float, float] | None = None
               ) -> tuple[float, float]:
    """The trend of a history with its decaying oscillation as a nuisance term.

    Fits ``s + b (t / T - 1/2) + A exp(-lambda t) cos(omega t + phi)`` to the whole record
    (T its length): started at the damped-sinusoid fit's (lambda, omega) (``start``) or,
    without one, at the best of the grid of :func:`_grid_start` with the trend among the
    linear terms, then refined by least squares (``scipy.optimize.curve_fit``). Returns
    the drift over the record's second half, b / 2, with its standard error: the fit's
    covariance of b (residual variance over n - 6), inflated by (1 + rho) / (1 - rho) for
    the residuals' lag-1 autocorrelation rho (an AR(1) correction of the effective sample
    size, e.g. Wilks, Statistical Methods in the Atmospheric Sciences, 3rd ed., 2011,
    section 5.2.4).

    Parameters
    ----------
    t : (n,) float
        Flow time, s, increasing.
    y : (n,) float
    start : (lambda 1/s, omega rad/s), optional

    Returns
    -------
    drift, drift_se : float
        Units of y.
    """
    t = t - t[0]
    n = t.size
    dt = float(np.median(np.diff(t)))
    if start is None:
        if np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-9):
            grid = _basis(n, round(dt, 12))[0]
            A4, inv = _trend_basis(n, round(dt, 12))
        else:  # irregular report times: the regressors for these times
            grid = _basis(n, round(dt, 12))[0]
            env = np.exp(-grid[:, 1:2] * t)
            tc = np.broadcast_to(t / t[-1] - 0.5, env.shape)
            A4 = np.stack([np.ones_like(env), tc, env * np.cos(grid[:, :1] * t),
                           env * np.sin(grid[:, :1] * t)], axis=1)
            inv = np.linalg.pinv(np.einsum("kin,kjn->kij", A4, A4))
        Aty = A4 @ y
        coef = np.einsum("kij,kj->ki", inv, Aty)
        k = int(np.nanargmin(float(y @ y) - np.einsum("ki,ki->k", coef, Aty)))
        w, lam = (float(v) for v in grid[k])
    else:
        lam, w = (float(v) for v in start)
    env = np.exp(-lam * t)
    A = np.column_stack([np.ones(n), t / t[-1] - 0.5, env * np.cos(w * t), env * np.sin(w * t)])
    lin, *_ = np.linalg.lstsq(A, y, rcond=None)
    p = np.array([*lin, lam, w])
    var_b = float("nan")
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", optimize.OptimizeWarning)
            q, cov = optimize.curve_fit(_trend_model, t, y, p0=p, maxfev=2000)
        if np.all(np.isfinite(q)) and np.isfinite(cov[1, 1]):
            p, var_b = q, float(cov[1, 1])
    except (RuntimeError, ValueError, np.linalg.LinAlgError):
        pass
    r = y - _trend_model(t, *p)
    if not np.isfinite(var_b):  # the linear fit at the start's (lambda, omega)
        s2 = float(r @ r) / max(n - 6, 1)
        var_b = s2 * float(np.linalg.pinv(A.T @ A)[1, 1])
    rho = 0.0
    if n > 3 and float(np.std(r)) > 0:
        rho = float(np.clip(np.corrcoef(r[:-1], r[1:])[0, 1], 0.0, 0.95))
    var_b *= (1.0 + rho) / (1.0 - rho)
    # b is the change of the mean over the record: half of it over the second half
    return 0.5 * float(p[1]), 0.5 * math.sqrt(max(var_b, 0.0))


def _fit(t: np.ndarray, y: np.ndarray) -> np.ndarray | None:
    """Damped-sinusoid fit (s, a, lambda, omega, phi) with t from 0, or None."""
    t = t - t[0]
    try:
        p0 = _grid_start(t, y)
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", optimize.OptimizeWarning)
            popt, _ = optimize.curve_fit(_damped, t, y, p0=p0, maxfev=4000)
    except (RuntimeError, ValueError, np.linalg.LinAlgError):
        return None
    popt[3] = abs(popt[3])
    if popt[1] < 0:
        popt[1], popt[4] = -popt[1], popt[4] + np.pi
    if not np.all(np.isfinite(popt)) or popt[3] < np.pi / t[-1] or popt[2] < -10.0 / t[-1]:
        return None
    return popt


def steady_value(t: np.ndarray, y: np.ndarray) -> SteadyEstimate:
    """Both steady estimates of one convergence history and its convergence evidence.

    Parameters
    ----------
    t : (n,) float
        Flow time, s, increasing.
    y : (n,) float
        Coefficient history.
    """
    if t.size < MIN_SAMPLES:
        raise ValueError(f"history of {t.size} samples; at least {MIN_SAMPLES} needed")
    popt = _fit(t, y)
    span = float(t[-1] - t[0])
    if popt is not None:
        period = 2 * np.pi / popt[3]
        resid = y - _damped(t - t[0], *popt)
        fit_rms = float(np.sqrt(np.mean(resid**2)))
        env_end = float(abs(popt[1]) * np.exp(-popt[2] * span))
        lam, asym = float(popt[2]), float(popt[0])
    else:
        period = fit_rms = env_end = lam = asym = float("nan")
    window = period if np.isfinite(period) and period <= span else span / 4
    t1 = float(t[-1])
    t0 = t1 - window
    last = y[t >= t0]
    drift, drift_se = drift_test(t, y, None if popt is None else (popt[2], popt[3]))
    return SteadyEstimate(
        last_period_mean=_window_mean(t, y, t0, t1), asymptote=asym, period_s=float(period),
        window_start_s=t0, window_end_s=t1,
        n_periods=span / period if np.isfinite(period) else float("nan"),
        amplitude=float(0.5 * (last.max() - last.min())), envelope_end=env_end,
        decay_rate_s=lam, fit_rms=fit_rms, drift=drift, drift_se=drift_se)


def steady_table(histories: pd.DataFrame, method: str = "auto", tolerance: float = 0.01,
                 min_periods: float = 2.5, scale_floor: float = 1e-3) -> pd.DataFrame:
    """Steady coefficients and convergence QC for every condition and coefficient.

    Parameters
    ----------
    histories : DataFrame
        The ingest table ``coefficient_histories`` (long form).
    method : {"auto", "last_period", "damped_fit"}
        Estimator (module docstring).
    tolerance : float
        Convergence tolerance, a fraction of each coefficient's scale.
    min_periods : float
        ``auto`` uses the paper's last-period average only for records holding
        at least this many periods.
    scale_floor : float
        Floor of the scale for coefficients that are near zero everywhere.

    Returns
    -------
    DataFrame
        One row per (condition, coefficient): condition, V, alpha, beta,
        coefficient, value, estimator, the SteadyEstimate fields, n_samples,
        scale (the coefficient's range over the conditions, floored),
        residual (envelope left at the end over scale; the last-period
        amplitude where no oscillation was fitted), converged and ``why`` (empty, or
        what failed: the module docstring's conditions).
    """
    if method not in METHODS:
        raise InputError(f"unknown steady-value method {method!r}; expected one of {METHODS}",
                         "config.yaml", column="fit.steady.method")
    rows = []
    for (cond, coef), g in histories.groupby(["condition", "coefficient"], observed=True,
                                             sort=True):
        g = g.sort_values("time")
        t = g["time"].to_numpy(float)
        y = g["value"].to_numpy(float)
        if t.size < MIN_SAMPLES:
            raise InputError(f"condition {cond!r}, {coef}: history of {t.size} samples is too "
                             f"short to average over a period (at least {MIN_SAMPLES} needed)",
                             f"condition {cond}")
        est = steady_value(t, y)
        rows.append({"condition": str(cond), "V": g["V"].iloc[0], "alpha": g["alpha"].iloc[0],
                     "beta": g["beta"].iloc[0], "coefficient": str(coef), **asdict(est),
                     "n_samples": int(t.size)})
    df = pd.DataFrame(rows)
    rng = df.groupby("coefficient")["last_period_mean"].agg(lambda v: v.max() - v.min())
    df["scale"] = df["coefficient"].map(rng).clip(lower=scale_floor)
    fitted = df["asymptote"].notna()
    drifting = (df["drift"].abs() - DRIFT_K * df["drift_se"]) > tolerance * df["scale"]
    settled = ((df["n_periods"] >= min_periods) & (df["envelope_end"] <= tolerance * df["scale"])
               & ~drifting)
    if method == "last_period":
        use_fit = pd.Series(False, index=df.index)
    elif method == "damped_fit":
        use_fit = fitted
    else:
        use_fit = fitted & ~settled
    df["estimator"] = np.where(use_fit, "damped_fit", "last_period")
    df["value"] = np.where(use_fit, df["asymptote"], df["last_period_mean"])
    df["residual"] = np.where(fitted, df["envelope_end"], df["amplitude"]) / df["scale"]
    # the extrapolation must rest on a clean fit (the paper's average does not extrapolate)
    fit_ok = ~(fitted & use_fit) | (df["fit_rms"] <= tolerance * df["scale"])
    decaying = ~(df["decay_rate_s"] < 0)
    short = fitted & (df["n_periods"] < 1.0)
    left = fitted & (df["residual"] > 10 * tolerance)
    df["why"] = [", ".join(w for w, bad in zip(
        (f"drift {abs(d) / sc:.3g} of the range over the record's second half "
         f"(+-{se / sc:.2g})", "growing oscillation",
         f"record of {n:.2g} periods of its oscillation (the start-up transient only)",
         f"oscillation left at the end {res:.3g} of the range",
         f"damped-sinusoid fit RMS {rms / sc:.3g} of the range"),
        (dr, not dc, sh, lf, not fo)) if bad)
        for d, se, sc, n, res, rms, dr, dc, sh, lf, fo in zip(
            df["drift"], df["drift_se"], df["scale"], df["n_periods"], df["residual"],
            df["fit_rms"], drifting, decaying, short, left, fit_ok)]
    df["converged"] = decaying & fit_ok & ~drifting & ~short & ~left
    cols = ["condition", "V", "alpha", "beta", "coefficient", "value", "estimator",
            "last_period_mean", "asymptote", "period_s", "window_start_s", "window_end_s",
            "n_periods", "amplitude", "envelope_end", "decay_rate_s", "fit_rms", "drift",
            "drift_se", "n_samples", "scale", "residual", "converged", "why"]
    return df[cols]
