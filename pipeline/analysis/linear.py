"""The linear sampled-data loop, whatever the vehicle: assembly, modes, frequency responses,
margins (issue 18).

A continuous plant sampled with a zero-order hold at Ts and a discrete controller:

    plant       x_dot = A x + B u + Bw w          ->  x+ = Ad x + Bd u + Bwd w   (ZOH)
    controller  u  = Kx x + Kc c
                c+ = Hx x + Hc c                  (observer, integral, actuator states)

(deviations about an operating point). The closed loop is x+ = Acl [x; c] with
Acl = [[Ad + Bd Kx, Bd Kc], [Hx, Hc]]. The loop broken at the plant input (the plant
gets u_p, the controller's states see its own output) is

    [x; c]+ = [[Ad, 0], [Hx, Hc]] [x; c] + [Bd; 0] u_p,      u_c = [Kx, Kc] [x; c]

and closes with u_p = u_c; with the sign convention of a negative-feedback loop its
return ratio is L(z) = -[Kx, Kc] (z I - A_ol)^-1 [Bd; 0], the input sensitivity
S = (I + L)^-1.

Margins (all at the plant input, computed on a frequency grid up to the Nyquist
frequency, densified at the frequencies of the loop's poles):

- loop at a time: channel i broken, the others closed, L_i = 1 / S_ii - 1 (the Schur
  complement of I + L); its classical gain margins (the factor, above and below 1, that
  takes L_i through -1 at a phase crossover, linear interpolation between grid points),
  phase margin (180 deg minus |arg L_i| at a gain crossover) and the balanced (skew 0)
  disk margin alpha_i = 1 / max_w |S_ii - 1/2|, with its gain margin (2 + a) / (2 - a)
  and phase margin 2 atan(a / 2) (Seiler, Packard & Gahinet 2020);
- MIMO: alpha = 1 / max_w sigma_max(S - I/2), the disk margin against one full complex
  perturbation of all the channels at once. It is a lower bound of the multi-loop disk
  margin of independent per-channel perturbations (python-control's ``disk_margins``
  needs slycot's mu upper bound for that, which is not installed): conservative.

Margins are NaN when the nominal closed loop is unstable (then they mean nothing).

These are computed here, not by python-control's ``stability_margins``/``disk_margins``:
the loop-at-a-time channels are frequency responses (L_i = 1 / S_ii - 1), not systems it
could take, and its ``stability_margins`` misses a -180 deg crossing at the Nyquist
frequency (where a PD loop behind a zero-order hold has its gain margin). On loops that
both can take they agree (tests/test_margins.py: gain and phase margins within the grid's
interpolation error, disk margins to rounding).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla


def zoh(A: np.ndarray, B: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """(Ad, Bd): the zero-order-hold discretisation of (A, B) at Ts (python-control's
    ``sample_system``, the exact matrix exponential of the augmented system)."""
    n = A.shape[0]
    sys = control.ss(A, B, np.eye(n), np.zeros((n, B.shape[1])))
    d = control.sample_system(sys, Ts, method="zoh")
    return np.asarray(d.A), np.asarray(d.B)


@dataclass(frozen=True)
class SampledLoop:
    """The discrete loop of the module docstring (deviation variables)."""

    Ad: np.ndarray
    Bd: np.ndarray
    Kx: np.ndarray
    Kc: np.ndarray
    Hx: np.ndarray
    Hc: np.ndarray
    Ts: float

    @property
    def n(self) -> int:
        return self.Ad.shape[0]

    @property
    def nc(self) -> int:
        return self.Hc.shape[0]

    @property
    def m(self) -> int:
        return self.Bd.shape[1]

    def open_loop(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A_ol, B_ol, C_ol) of the loop broken at the plant input: u_c = C_ol x_ol."""
        n, nc, m = self.n, self.nc, self.m
        A = np.zeros((n + nc, n + nc))
        A[:n, :n] = self.Ad
        A[n:, :n] = self.Hx
        A[n:, n:] = self.Hc
        B = np.zeros((n + nc, m))
        B[:n] = self.Bd
        C = np.hstack([self.Kx, self.Kc])
        return A, B, C

    def closed_loop(self) -> np.ndarray:
        """Acl = A_ol + B_ol C_ol."""
        A, B, C = self.open_loop()
        return A + B @ C

    def plant_input(self) -> np.ndarray:
        """The closed loop's input matrix of a disturbance added at the plant input."""
        return np.vstack([self.Bd, np.zeros((self.nc, self.m))])

    def plant_states(self, C: np.ndarray) -> np.ndarray:
        """An output map of the plant's states, padded with zeros for the controller's."""
        return np.hstack([C, np.zeros((C.shape[0], self.nc))])

    def control_ss(self) -> control.StateSpace:
        """The loop return ratio L(z) as a python-control discrete StateSpace."""
        A, B, C = self.open_loop()
        return control.ss(A, B, -C, np.zeros((self.m, self.m)), self.Ts)


@dataclass(frozen=True)
class Modes:
    """Eigenvalues of a discrete closed loop, worst first (largest growth rate)."""

    eig: np.ndarray          # (N,) complex, discrete
    s: np.ndarray            # (N,) complex continuous equivalent ln(eig) / Ts (1/s)
    frequency_hz: np.ndarray
    damping: np.ndarray      # zeta = -Re s / |s| (1 for |s| = 0: a neutral real pole)
    participation: np.ndarray  # (N, n_labels): |w_k v_k| summed per label, rows sum to 1
    label: np.ndarray        # (N,) str: the label with the largest participation

    @property
    def growth(self) -> np.ndarray:
        return self.s.real


EIG_FLOOR = 1e-300
"""A discrete eigenvalue at zero (a deadbeat state) has ln|eig| = -inf; its magnitude is
floored here, so its growth rate is a very negative finite number."""


def discrete_modes(Acl: np.ndarray, Ts: float, state_label: np.ndarray,
                   labels: list[str]) -> Modes:
    """Eigenvalues, continuous equivalents, frequencies, damping ratios and participation
    factors (p_ki = |w_ik v_ki| / sum_k |w_ik v_ki|, w the left eigenvectors) of the
    discrete closed loop, each labelled with the label (state_label[k] indexes ``labels``)
    of the states it moves most."""
    lam, W, V = sla.eig(Acl, left=True, right=True)
    mag = np.maximum(np.abs(lam), EIG_FLOOR)
    s = (np.log(mag) + 1j * np.angle(lam)) / Ts
    order = np.lexsort((-np.abs(s.imag), -s.real))  # worst growth first, then frequency
    lam, s, W, V = lam[order], s[order], W[:, order], V[:, order]
    P = np.abs(np.conj(W) * V)  # (state, mode)
    P = P / np.maximum(P.sum(axis=0, keepdims=True), 1e-300)
    n_lab = len(labels)
    part = np.zeros((lam.size, n_lab))
    for k, li in enumerate(state_label):
        part[:, li] += P[k]
    label = np.array([labels[i] for i in np.argmax(part, axis=1)], dtype=object)
    with np.errstate(invalid="ignore", divide="ignore"):
        am = np.abs(s)
        damping = np.where(am > 0, -s.real / np.where(am > 0, am, 1.0), 1.0)
    return Modes(eig=lam, s=s, frequency_hz=np.abs(s.imag) / (2 * math.pi), damping=damping,
                 participation=part, label=label)


def classify(growth_max: float, neutral: float) -> str:
    """'unstable' above +neutral (1/s), 'neutral' within it, 'stable' below -neutral."""
    if not np.isfinite(growth_max):
        return "unknown"
    if growth_max > neutral:
        return "unstable"
    return "neutral" if growth_max > -neutral else "stable"


COND_MAX = 1e8
"""Largest condition number of A's eigenvector matrix for the modal evaluation of a
frequency response; above it (nearly defective A: rigid-body integrators at hover) each
frequency is solved directly."""


def frequency_response(A, B, C, z: np.ndarray) -> np.ndarray:
    """C (z I - A)^-1 B at each complex z: (len(z), p, m). Through A's eigenvectors
    (C V diag(1 / (z - lambda)) V^-1 B: one small product per frequency) when they are
    well conditioned, else one batched linear solve."""
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) < COND_MAX:
        CV = C @ V
        VB = np.linalg.solve(V, B.astype(complex))
        R = 1.0 / (z[:, None] - lam[None, :])  # (F, N)
        return np.einsum("pk,fk,km->fpm", CV, R, VB, optimize=True)
    n = A.shape[0]
    M = z[:, None, None] * np.eye(n)[None] - A[None]
    X = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (z.size, *B.shape)))
    return C[None] @ X


def unit_circle(omega: np.ndarray, Ts: float) -> np.ndarray:
    """z = exp(j omega Ts) on the unit circle for the angular frequencies omega (rad/s) at the
    sample time Ts (s)."""
    return np.exp(1j * omega * Ts)


def margin_grid(Ts: float, pole_s: np.ndarray, n: int = 800, f_min_hz: float = 1e-4
                ) -> np.ndarray:
    """Angular frequencies (rad/s) for the margins: log-spaced from f_min to Nyquist, plus
    each lightly damped pole's frequency and its neighbours at +-(zeta w) (where |S| peaks)."""
    w_nyq = math.pi / Ts
    w = list(np.geomspace(2 * math.pi * f_min_hz, w_nyq, n))
    for sk in pole_s:
        wk, sig = abs(sk.imag), abs(sk.real)
        if 2 * math.pi * f_min_hz < wk < w_nyq and sig < 0.5 * wk:
            w += [wk, max(wk - sig, 1e-9), min(wk + sig, w_nyq), max(wk - 3 * sig, 1e-9),
                  min(wk + 3 * sig, w_nyq)]
    return np.unique(np.asarray(w))


UNBOUNDED_DB = 60.0
"""A gain margin beyond this (dB, a factor of 1000 on the loop gain) is reported as
unbounded (+-inf): so far out, whether a -180 deg crossing is found at all depends on the
rounding of a response that is 1e-3 of unity (a PD loop sampled at 1 ms gave 62.5 dB on
one CPU and no crossing, inf, on another; docs/testing.md, tolerance policy)."""


def siso_margins(L: np.ndarray, omega: np.ndarray) -> dict:
    """Classical and disk margins of a SISO loop from its response L(omega) (omega ascending,
    rad/s): gm_upper_db (>= 0, the loop gain may grow this much), gm_lower_db (<= 0, may
    shrink this much; -inf when it may shrink to zero), pm_deg, the crossover frequencies,
    disk_alpha, disk_gm_db, disk_pm_deg (module docstring). Infinite when there is no
    crossover, and a gain margin beyond :data:`UNBOUNDED_DB` is infinite too."""
    re, im = L.real, L.imag.copy()
    # a response that is real to rounding is real: at the Nyquist frequency a sampled loop's
    # L(e^{j pi}) = L(-1) is real, and its imaginary part's sign there is rounding noise
    # (the gain margin of a PD loop with a zero-order hold is often exactly there)
    im[np.abs(im) <= 1e-12 * np.abs(L)] = 0.0
    up, low, w_pc = math.inf, -math.inf, math.nan
    sgn = np.sign(im)
    idx = np.nonzero(sgn[:-1] * sgn[1:] <= 0)[0]
    for i in idx:
        if im[i] == im[i + 1]:
            t = 0.0
        else:
            t = im[i] / (im[i] - im[i + 1])
        r = re[i] + t * (re[i + 1] - re[i])
        if r >= 0 or not np.isfinite(r):
            continue
        g = -20 * math.log10(-r)  # dB the gain may change by before L reaches -1
        if g >= 0 and g < up:
            up, w_pc = g, omega[i] + t * (omega[i + 1] - omega[i])
        elif g < 0 and g > low:
            low = g
    mag = np.abs(L)
    lm = np.log(np.maximum(mag, 1e-300))
    pm, w_gc = math.inf, math.nan
    idx = np.nonzero(np.sign(lm[:-1]) * np.sign(lm[1:]) <= 0)[0]
    for i in idx:
        t = 0.0 if lm[i] == lm[i + 1] else lm[i] / (lm[i] - lm[i + 1])
        ph0 = np.angle(L[i])
        dph = np.angle(L[i + 1] / L[i]) if L[i] != 0 else 0.0
        ph = ph0 + t * dph
        p = 180.0 - abs(math.degrees(math.atan2(math.sin(ph), math.cos(ph))))
        if p < pm:
            pm, w_gc = p, omega[i] + t * (omega[i + 1] - omega[i])
    with np.errstate(divide="ignore", invalid="ignore"):
        S = 1.0 / (1.0 + L)
    peak = float(np.nanmax(np.abs(S - 0.5))) if S.size else math.nan
    if up > UNBOUNDED_DB:
        up, w_pc = math.inf, math.nan
    if low < -UNBOUNDED_DB:
        low = -math.inf
    return {"gm_upper_db": up, "gm_lower_db": low, "pm_deg": pm, "w_pc": w_pc, "w_gc": w_gc,
            **disk(1.0 / peak if peak > 0 else math.inf)}


def disk(alpha: float) -> dict:
    """The gain (dB) and phase (deg) margins a balanced disk margin alpha guarantees."""
    if not np.isfinite(alpha) or alpha >= 2:
        gm = math.inf
    else:
        gm = 20 * math.log10((2 + alpha) / (2 - alpha))
    pm = math.degrees(2 * math.atan(alpha / 2)) if np.isfinite(alpha) else 180.0
    return {"disk_alpha": alpha, "disk_gm_db": gm, "disk_pm_deg": pm}


@dataclass(frozen=True)
class LoopMargins:
    """Margins at the plant input (module docstring), one entry per input channel."""

    channel: list[dict]
    mimo_alpha: float
    mimo_gm_db: float
    mimo_pm_deg: float
    omega: np.ndarray            # the grid they were computed on (rad/s)
    sensitivity_sv_max: np.ndarray  # sigma_max(S) on that grid

    def worst(self, key: str) -> float:
        """The smallest |value| of a margin over the channels (the limiting loop)."""
        vals = [abs(c[key]) for c in self.channel if not math.isnan(c[key])]
        return float(min(vals)) if vals else math.nan


def loop_margins(loop: SampledLoop, Acl: np.ndarray, stable: bool,
                 omega: np.ndarray | None = None) -> LoopMargins:
    """Loop-at-a-time and MIMO margins at the plant input. NaN when ``stable`` is False."""
    m = loop.m
    lam = np.linalg.eigvals(Acl)
    if omega is None:
        s = np.log(np.maximum(np.abs(lam), EIG_FLOOR)) / loop.Ts + 1j * np.angle(lam) / loop.Ts
        omega = margin_grid(loop.Ts, s)
    A, B, C = loop.open_loop()
    G = frequency_response(A, B, C, unit_circle(omega, loop.Ts))  # u_c / u_p
    Lw = -G
    eye = np.eye(m)
    S = np.linalg.inv(eye[None] + Lw)
    sv = np.linalg.svd(S - 0.5 * eye[None], compute_uv=False)
    svS = np.linalg.svd(S, compute_uv=False)[:, 0]
    nan = {k: math.nan for k in ("gm_upper_db", "gm_lower_db", "pm_deg", "w_pc", "w_gc",
                                 "disk_alpha", "disk_gm_db", "disk_pm_deg")}
    if not stable:
        return LoopMargins([dict(nan) for _ in range(m)], math.nan, math.nan, math.nan,
                           omega, svS)
    chans = []
    for i in range(m):
        Sii = S[:, i, i]
        with np.errstate(divide="ignore", invalid="ignore"):
            Li = 1.0 / Sii - 1.0
        if not np.all(np.isfinite(Li)) or np.allclose(Li, 0.0, atol=1e-12):
            chans.append({**{k: math.inf for k in nan}, "w_pc": math.nan, "w_gc": math.nan,
                          "gm_lower_db": -math.inf, "disk_alpha": math.inf})
            continue
        chans.append(siso_margins(Li, omega))
    peak = float(sv[:, 0].max())
    d = disk(1.0 / peak if peak > 0 else math.inf)
    return LoopMargins(chans, d["disk_alpha"], d["disk_gm_db"], d["disk_pm_deg"], omega, svS)


def sigma_response(A, B, C, omega: np.ndarray, Ts: float, k: int | None = None) -> np.ndarray:
    """Singular values (len(omega), k) of C (e^{jwTs} I - A)^-1 B, largest first."""
    H = frequency_response(A, B, C, unit_circle(omega, Ts))
    sv = np.linalg.svd(H, compute_uv=False)
    return sv if k is None else sv[:, :k]


def feedback_attribution(loop: SampledLoop) -> np.ndarray:
    """(n,): the largest closed-loop growth rate (1/s) when the controller ignores one plant
    state (its columns of Kx and Hx zeroed): which measured state's feedback an instability
    lives on (the growth falls when it is removed) or which one holds the loop stable."""
    out = np.empty(loop.n)
    for j in range(loop.n):
        Kx, Hx = loop.Kx.copy(), loop.Hx.copy()
        Kx[:, j] = 0.0
        Hx[:, j] = 0.0
        cut = SampledLoop(loop.Ad, loop.Bd, Kx, loop.Kc, Hx, loop.Hc, loop.Ts)
        lam = np.linalg.eigvals(cut.closed_loop())
        out[j] = float(np.max(np.log(np.maximum(np.abs(lam), EIG_FLOOR)))) / loop.Ts
    return out
