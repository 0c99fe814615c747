"""The paper's claims (MODEL.md §5), each judged against a stated tolerance and precondition.

Every claim is a row of ``metrics/claims.parquet`` (and ``claims.md``) holding:
the paper's value; the claimed ``quantity`` and its ``definition`` (how a ratio
is defined where its denominator can vanish); the ``tolerance`` band with a
one-line justification; the ``precondition`` (which runs must have completed
or tracked, with the threshold); the single run's value and verdict; and, for
claims about chaotic cases, the ensemble over perturbed starts
(pipeline.ensembles): the fraction of starts for which the claim holds and the
spread of the quantity. The ``verdict`` is one of ``holds``, ``fails`` and
``not testable`` (the precondition does not hold, a case was not run, or a
chaotic case's quantity has no ensemble); ``holds`` stays the boolean
``verdict == "holds"`` for older readers.

The claims are hypotheses tested on a stand-in dataset, not targets: the bands
are fixed here from the paper's statements and physics, never from this
pipeline's numbers, and a claim is never made to hold by choosing them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .options import ClaimsOptions

Run = Mapping[str, object]
"""One run's metrics: a metrics row (pipeline.metrics.case_metrics) or a batch row."""
Runs = Mapping[str, Run]

HOLDS, FAILS, NOT_TESTABLE = "holds", "fails", "not testable"
VERDICTS = (HOLDS, FAILS, NOT_TESTABLE)

TRACK_M = 5.0
"""A run tracked when it completed and its RMS position error over the last 100 s is at
most this (m): a tenth of the reference hull's 50 m length."""
FACTOR = 2.0
"""Band of a magnitude the paper states: within this factor either way (the dataset stands
in for the paper's private FSI data)."""
SATURATES = 0.25
"""A run saturates when some propeller is at its limit in at least this fraction of the
samples ("near or at maximum thrust capacity during maneuvering", paper §4.3); the few
per cent of a transient at the start do not count."""
PITCH_SIGN_RAD = 0.02
"""A pitch has a sign when |theta| is at least this (rad, about 1 deg)."""
DISP_FLOOR_M = 1e-6
"""A mount displacement below this (m) is zero for a ratio (the clamped span at the car)."""
DISP_FLOOR_REL = 0.01
"""Per-mount ratios leave out mounts whose reference displacement is below this fraction of
the largest mount's (besides DISP_FLOOR_M)."""
ERROR_FLOOR_M = 1e-6
"""A reference RMS position error below this (m) is zero for a relative improvement."""
FAULT_FLOOR_REL = 0.01
"""The theoretical fault must be at least this fraction of the applied thrust (RMS, force
plus moment over 10 m) for the observer to have something to estimate."""
OBSERVER_TOL = 0.2
"""The observer converged when its RMS error after the transient is at most this fraction
of the fault's RMS."""
CORRELATED = 0.5
"""|Pearson r| at which two signals correlate (a quarter of the variance shared)."""
YAW_DIVERGES_RAD = math.radians(5.0)
SETTLED_REL = 0.05
"""Pitch settled at a new equilibrium: its standard deviation over the last 50 s is at most
this fraction of its excursion |mean over the last 50 s - pitch at the start| (or
SETTLED_FLOOR_RAD, the larger): the +-5 % settling band of a step response, stated as a
standard deviation (a residual sinusoid of amplitude 7 % of the step, or a drift across 17 %
of it over the 50 s, meets it). Relative, because an absolute band wider than the whole
excursion (0.01 rad against a 0.004 rad step) cannot fail."""
SETTLED_FLOOR_RAD = 1e-4
"""The absolute floor of the settling band (rad, 0.006 deg): a nose moving 2.5 mm against
the tail of a 50 m hull, below what an attitude reference resolves (0.01-0.1 deg); a pitch
that barely moved is settled when it wanders less than this."""
OFFSET_SNR = 3.0
"""A steady offset: the mean over the last 50 s is at least this many standard deviations."""
OSCILLATION_FACTOR = 2.0
"""Pitch control "excites" an oscillation: its standard deviation over the last 50 s at
least doubles."""
LIMIT_CYCLE_M = 1e-3
"""A structural limit cycle: the mounts' displacement in the structural band (above half the
lowest elastic frequency, pipeline.metrics.structural_band) has an RMS of at least
this (m) over the last 50 s: 1 mm, 2e-5 of a 50 m hull and a tenth of its mounts'
centimetre-scale static sag, a vibration of the structure and not numerical residue."""
LIMIT_CYCLE_PERSISTS = 0.5
"""... and at least this fraction of its RMS over the 50 s before: a free oscillation at
0.5 Hz or above with 1 % structural damping or more decays to exp(-2 pi 0.5 Hz 0.01 50 s) =
0.21 or less in 50 s, so one that keeps half its amplitude is sustained by the loop."""

CLAIM_CASES = ("open_loop_low", "open_loop_high", "ttc", "ttc_rigid", "sec", "sec_pitch")
"""The cases the claims name (config.yaml ``cases``): the ensembles run for these."""
TTC_READINGS = {"ttc": "B0 with its modal rows", "ttc_rigid": "B0's rigid rows only"}
"""TTC's two readings of "the undeformed B" (MODEL.md §8). Claims against TTC are made
against each reading that was run; ``ttc`` always appears."""



@dataclass(frozen=True)
class Judgement:
    """A claim on one set of runs: testable (precondition met), holds, the claimed
    quantity's value (NaN when undefined), what was found, and why not testable."""

    testable: bool
    holds: bool
    value: float
    text: str
    why: str = ""
    note: str = ""
    """what the verdict does not say (a limit cycle beside a tracking verdict)"""


def _untestable(why: str, value: float = math.nan, text: str = "", note: str = ""
                ) -> Judgement:
    return Judgement(False, False, value, text or "-", why, note)


def _judged(holds: bool, value: float, text: str, why: str = "", note: str = ""
            ) -> Judgement:
    return Judgement(True, bool(holds), float(value), text, why, note)


@dataclass(frozen=True)
class Claim:
    """One claim of the paper: what it says, on which cases, and how it is judged."""

    claim: str
    paper: str
    cases: tuple[str, ...]
    quantity: str
    """the claimed quantity and its unit (the ensemble's spread is of this)"""
    definition: str
    """how the quantity is computed, ratios' zero-denominator rule included"""
    tolerance: str
    precondition: str
    judge: Callable[[Runs], Judgement]
    history: bool = False
    """the quantity needs the histories: no ensemble (the batch keeps none)"""
    source: str = "sim"
    """``fit``: a property of the fitted model, not of a run (never chaotic)"""


# --------------------------------------------------------------------------------------------
# helpers on one run's metrics
# --------------------------------------------------------------------------------------------


def _f(r: Run, key: str) -> float:
    v = r.get(key, math.nan)
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _completed(r: Run) -> bool:
    return bool(r.get("completed", False))


def _stopped(c: str, r: Run) -> str:
    t = _f(r, "stopped_at_s")
    t = _f(r, "simulated_s") if not math.isfinite(t) else t
    return f"{c} stopped at {t:.0f} s ({r.get('status', '?')})"


def tracked(r: Run) -> bool:
    """The run completed and its RMS position error over the last 100 s is <= TRACK_M."""
    return _completed(r) and _f(r, "rms_position_error_last100s_m") <= TRACK_M


def _not_tracked(runs: Runs, *cases: str) -> str:
    """Why the named runs did not track ('' when they all did)."""
    bad = []
    for c in cases:
        r = runs[c]
        if not _completed(r):
            bad.append(_stopped(c, r))
        elif not _f(r, "rms_position_error_last100s_m") <= TRACK_M:
            bad.append(f"{c} lost the track ({_f(r, 'rms_position_error_last100s_m'):.3g} m "
                       "RMS over the last 100 s)")
    return "; ".join(bad)


def _not_completed(runs: Runs, *cases: str) -> str:
    return "; ".join(_stopped(c, runs[c]) for c in cases if not _completed(runs[c]))


def limit_cycle(r: Run) -> tuple[bool | None, str]:
    """(whether the run ends in a structural limit cycle, what was found): the mounts'
    structural oscillation over the last 50 s at least LIMIT_CYCLE_M and at least
    LIMIT_CYCLE_PERSISTS of the 50 s before's. None when the metrics stage did not measure
    it (a batch row: the ensembles keep no histories)."""
    a, b = _f(r, "structural_osc_last50s_m"), _f(r, "structural_osc_prev50s_m")
    f = _f(r, "structural_osc_freq_Hz")
    if not (math.isfinite(a) and math.isfinite(b)):
        return None, "structural oscillation not measured (no histories)"
    yes = a >= LIMIT_CYCLE_M and a >= LIMIT_CYCLE_PERSISTS * b
    text = (f"mounts oscillate {1e3 * a:.3g} mm RMS at {f:.2f} Hz over the last 50 s "
            f"({1e3 * b:.3g} mm the 50 s before)")
    return yes, ("a structural limit cycle: " if yes else "no structural limit cycle: ") + text


def ratio(num: float, den: float, floor: float) -> float:
    """num / den, NaN when |den| < floor (or either is not finite): a ratio to a zero
    reference is undefined, not infinite."""
    if not (math.isfinite(num) and math.isfinite(den)) or abs(den) < floor:
        return math.nan
    return num / den


def in_factor(x: float, paper: float, factor: float = FACTOR) -> bool:
    """x within ``factor`` of ``paper`` either way, same sign."""
    if not math.isfinite(x) or x == 0.0 or np.sign(x) != np.sign(paper):
        return False
    return abs(paper) / factor <= abs(x) <= abs(paper) * factor


def _band(paper: float, unit: str, factor: float = FACTOR) -> str:
    lo, hi = sorted((paper / factor, paper * factor))
    return f"{lo:.3g} to {hi:.3g}{unit}"


TRACKED = (f"completed 300 s with RMS position error <= {TRACK_M:g} m over the last 100 s "
           "(a tenth of the hull length)")
MAGNITUDE = f"a factor {FACTOR:g} either way: a stand-in dataset, not the paper's FSI data"


# --------------------------------------------------------------------------------------------
# the claims
# --------------------------------------------------------------------------------------------


def _open_loop(case: str, modes: Sequence[str]) -> list[Claim]:
    ymodes = [m for m in modes if m.endswith("y")]
    zmodes = [m for m in modes if m.endswith("z")]
    done = f"{case} completed 300 s (the last 50 s exist)"

    def yaw(runs):
        r = runs[case]
        y = abs(_f(r, "final_yaw_error_rad"))
        text = f"final yaw error {math.degrees(y):.1f} deg" + (
            "" if _completed(r) else f"; {_stopped(case, r)}")
        return _judged(y >= YAW_DIVERGES_RAD and _completed(r), y, text)

    def settles(runs):
        r = runs[case]
        if not _completed(r):
            return _untestable(_stopped(case, r))
        sd, mean = _f(r, "pitch_std_last50s_rad"), _f(r, "steady_pitch_rad")
        th0 = _f(r, "initial_pitch_rad")
        text = f"{mean:+.4f} rad (std {sd:.2g} rad over the last 50 s)"
        if not math.isfinite(th0):
            return _untestable("no pitch at the start (the metrics stage reads it from the "
                               "histories)", math.nan, text)
        exc = abs(mean - th0)
        band = max(SETTLED_REL * exc, SETTLED_FLOOR_RAD)
        rel = sd / exc if exc > 0 else math.inf
        return _judged(sd <= band, rel, f"{th0:+.4f} -> {text}: {rel:.2g} of the excursion")

    def correlates(runs):
        r = runs[case]
        if not _completed(r):
            return _untestable(_stopped(case, r))
        cy = [abs(_f(r, f"corr_yaw_{m}")) for m in ymodes]
        cz = [abs(_f(r, f"corr_pitch_{m}")) for m in zmodes]
        cy = [c for c in cy if math.isfinite(c)]
        cz = [c for c in cz if math.isfinite(c)]
        if not cy or not cz:
            return _untestable("no lateral or vertical coordinate that varies (a correlation "
                               "with a constant signal is undefined)" if ymodes and zmodes
                               else "the modal basis has no y/z split")
        v = min(max(cy), max(cz))
        return _judged(v >= CORRELATED, v, f"|corr| yaw-q_y {max(cy):.2f}, pitch-q_z "
                       f"{max(cz):.2f}")

    def offset(runs):
        r = runs[case]
        if not _completed(r):
            return _untestable(_stopped(case, r))
        if not zmodes:
            return _untestable("the modal basis has no vertical (z) coordinate")
        snr = []
        for m in zmodes:
            mean, sd = _f(r, f"steady_{m}"), _f(r, f"std_last50s_{m}")
            snr.append((abs(mean) / sd if sd > 0 else (math.inf if abs(mean) > 1e-12 else 0.0),
                        m, mean, sd))
        v, m, mean, sd = max(snr)
        return _judged(v >= OFFSET_SNR, v, f"{m} {mean:+.4g} m kg1/2 (std {sd:.2g} over the "
                       "last 50 s)")

    name = f"Open loop ({case})"
    return [
        Claim(f"{name}: yaw diverges slowly", "diverges slowly", (case,),
              "|final yaw error| (rad)", "heading error against the track's at 300 s",
              f"|yaw error| >= {math.degrees(YAW_DIVERGES_RAD):g} deg at 300 s (it left the "
              "track's heading) and no stop (slowly: no tumble within 300 s)",
              f"{case} simulated (constant trim thrust, no feedback)", yaw),
        Claim(f"{name}: pitch settles at a new equilibrium", "settles", (case,),
              "std of pitch over the last 50 s / its excursion",
              "standard deviation of theta over t >= 250 s over |mean(theta, t >= 250 s) - "
              "theta(0)|; infinite when the pitch did not move",
              f"std <= {SETTLED_REL:g} x the excursion (the +-5 % settling band of a step) or "
              f"<= {SETTLED_FLOOR_RAD:g} rad (below an attitude reference's resolution)", done,
              settles, history=True),
        Claim(f"{name}: yaw correlates with q_y, pitch with q_z", "correlated", (case,),
              "min(max |r(yaw error, q_y)|, max |r(pitch, q_z)|)",
              "Pearson r over the run; undefined (not testable) when a signal is constant",
              f"|r| >= {CORRELATED:g} for both (a quarter of the variance shared)", done,
              correlates, history=True),
        Claim(f"{name}: steady q_z offset from gravity vs buoyancy distribution", "non-zero",
              (case,), "|mean q_z| / std q_z over the last 50 s (largest over the z coordinates)",
              "signal-to-noise ratio of the steady offset; a constant non-zero q_z counts as "
              "infinite", f">= {OFFSET_SNR:g}: an offset, not an oscillation about zero", done,
              offset, history=True),
    ]


def _ttc(ttc: str) -> list[Claim]:
    reading = TTC_READINGS.get(ttc, ttc)

    def tracks(runs):
        r = runs[ttc]
        e = _f(r, "rms_position_error_last100s_m")
        text = f"RMS position error {e:.3g} m over the last 100 s" + (
            "" if _completed(r) else f"; {_stopped(ttc, r)}")
        cycle, found = limit_cycle(r)
        note = (f"tracks in {found}, saturated {100 * _f(r, 'saturation_fraction'):.0f} % "
                "of the samples (see 'without a structural limit cycle')"
                if cycle and tracked(r) else "")
        return _judged(tracked(r), e, text, note=note)

    def smooth(runs):
        r = runs[ttc]
        cycle, found = limit_cycle(r)
        a = _f(r, "structural_osc_last50s_m")
        if not _completed(r):
            return _untestable(_stopped(ttc, r), a, found)
        if cycle is None:
            return _untestable(found, a, found)
        e = _f(r, "rms_position_error_last100s_m")
        text = f"RMS position error {e:.3g} m over the last 100 s; {found}"
        return _judged(tracked(r) and not cycle, a, text)

    def saturates(runs):
        why = _not_tracked(runs, ttc)
        s = _f(runs[ttc], "saturation_fraction")
        text = f"{100 * s:.0f} % of samples"
        cycle, found = limit_cycle(runs[ttc])
        if not why and cycle:
            why = (f"{ttc} saturates in {found}: the saturation is the limit cycle's, not the "
                   "manoeuvre's")
        note = "" if cycle is not None else f"{found}: saturation judged without it"
        return (_untestable(why, s, text, note) if why
                else _judged(s >= SATURATES, s, text, note=note))

    return [
        Claim(f"TTC tracks the trajectory ({ttc}: {reading})", "tracks", (ttc,),
              "RMS position error over the last 100 s (m)", "against the track p0 + v t",
              f"{TRACKED}; the paper: 'satisfactory trajectory tracking'",
              f"{ttc} simulated", tracks),
        Claim(f"TTC tracks without a structural limit cycle ({ttc})", "tracks", (ttc,),
              "RMS of the mounts' structural oscillation over the last 50 s (m)",
              "largest over the mounts of the RMS of the displacement above half the lowest "
              "elastic frequency (linearly detrended), t >= 250 s; the same over 200-250 s for "
              "persistence",
              f"tracked and no limit cycle: below {1e3 * LIMIT_CYCLE_M:g} mm RMS or decaying "
              f"(below {LIMIT_CYCLE_PERSISTS:g} x the 50 s before's); a vehicle that tracks "
              "while its structure rings at full thrust is not the paper's 'satisfactory "
              "trajectory tracking'",
              f"{ttc} completed 300 s; the oscillation measured from the histories", smooth,
              history=True),
        Claim(f"Thrust saturates in TTC ({ttc})", "saturates", (ttc,),
              "fraction of samples with a propeller at a limit",
              "any of the propellers at 0 or 500 N",
              f">= {SATURATES:g} (paper §4.3: 'near or at maximum thrust capacity during "
              "maneuvering'; a start-up transient is a few per cent)",
              f"{ttc} tracked: {TRACKED}, not in a structural limit cycle (a run that tumbles "
              "or rings saturates trivially)", saturates),
    ]


def _sec_vs_ttc(ttc: str) -> list[Claim]:
    both = f"{ttc} and sec tracked: {TRACKED}"

    def displacement(runs):
        why = _not_tracked(runs, ttc, "sec")
        a, b = _f(runs["sec"], "rms_disp_mean_m"), _f(runs[ttc], "rms_disp_mean_m")
        r = ratio(a, b, DISP_FLOOR_M)
        text = f"{r:.3f} (SEC {a:.3g} m, TTC {b:.3g} m)"
        if why:
            return _untestable(why, r, text)
        if not math.isfinite(r):
            return _untestable(f"{ttc}'s RMS mount displacement is below {DISP_FLOOR_M:g} m",
                               r, text)
        return _judged(in_factor(r, 0.10), r, text)

    def improvement(runs):
        why = _not_tracked(runs, ttc)
        a, b = _f(runs[ttc], "rms_position_error_m"), _f(runs["sec"], "rms_position_error_m")
        imp = ratio(a - b, a, ERROR_FLOOR_M)
        text = f"{100 * imp:+.1f} % (TTC {a:.3g} m, SEC {b:.3g} m)"
        if why:
            return _untestable(why, imp, text)
        if not _completed(runs["sec"]):  # diverged where TTC tracked: worse, whatever its RMS
            return _judged(False, math.nan, f"{_stopped('sec', runs['sec'])}; TTC {a:.3g} m")
        if not math.isfinite(imp):
            return _untestable(f"{ttc}'s RMS position error is below {ERROR_FLOOR_M:g} m", imp,
                               text)
        return _judged(in_factor(imp, 0.19), imp, text)

    def signs(runs):
        why = _not_tracked(runs, ttc, "sec")
        pt, ps = _f(runs[ttc], "final_pitch_rad"), _f(runs["sec"], "final_pitch_rad")
        text = f"TTC {pt:+.3f}, SEC {ps:+.3f} rad"
        if why:
            return _untestable(why, ps, text)
        ok = (min(abs(pt), abs(ps)) >= PITCH_SIGN_RAD and np.sign(pt) != np.sign(ps))
        return _judged(ok, ps, text)

    return [
        Claim(f"SEC reduces the mount displacement to about 10 % of TTC's (sec vs {ttc})",
              "0.10", ("sec", ttc), "RMS mount displacement of SEC / TTC's",
              "RMS over the mounts and time of |d_i|, SEC over TTC; undefined (not testable) "
              f"when TTC's is below {DISP_FLOOR_M:g} m",
              f"{_band(0.10, '')}: {MAGNITUDE}", both, displacement),
        Claim(f"SEC improves the RMS position error over TTC by 19 % (sec vs {ttc})", "+19 %",
              ("sec", ttc), "relative improvement (e_TTC - e_SEC) / e_TTC",
              "RMS position error over the 300 s; undefined (not testable) when TTC's is "
              f"below {ERROR_FLOOR_M:g} m",
              f"+9.5 % to +38 %: {MAGNITUDE}; SEC worse than TTC fails",
              f"{ttc} tracked: {TRACKED} (a sec run that stops before 300 s fails: it "
              "diverged where TTC tracked)",
              improvement),
        Claim(f"TTC and SEC end with pitch of opposite sign (sec vs {ttc})", "opposite",
              ("sec", ttc), "final pitch of SEC (rad)", "theta at 300 s of both runs",
              f"opposite signs, both |theta| >= {PITCH_SIGN_RAD:g} rad (a smaller pitch has no "
              "sign worth the name)", f"{both} (the paper's steady state)", signs),
    ]


def _sec() -> list[Claim]:
    sec_tracked = f"sec tracked: {TRACKED} (a claim about how a run ends needs a run that " \
                  "tracked)"
    sec_flies = f"sec tracked: {TRACKED} (a run that tumbles saturates trivially)"

    def tracks(runs):
        r = runs["sec"]
        e = _f(r, "rms_position_error_last100s_m")
        text = f"RMS position error {e:.3g} m over the last 100 s" + (
            "" if _completed(r) else f"; {_stopped('sec', r)}")
        return _judged(tracked(r), e, text)

    def on_track(quantity_of):
        def judge(runs):
            why = _not_tracked(runs, "sec")
            v, text, ok = quantity_of(runs["sec"])
            return _untestable(why, v, text) if why else _judged(ok, v, text)
        return judge

    def pitch(r):
        p = _f(r, "final_pitch_rad")
        return p, f"{p:+.3f} rad", in_factor(p, -0.58)

    def altitude(r):
        h = _f(r, "altitude_change_m")
        return h, f"{h:+.3g} m", in_factor(abs(h), 3.3)

    def saturates(r):
        s = _f(r, "saturation_fraction")
        return s, f"{100 * s:.0f} % of samples", s >= SATURATES

    def observer(runs):
        r = runs["sec"]
        e = _f(r, "observer_rms_error_force_N") + _f(r, "observer_rms_error_moment_N_m") / 10
        f = _f(r, "fault_rms_force_N") + _f(r, "fault_rms_moment_N_m") / 10
        a = _f(r, "applied_rms_force_N") + _f(r, "applied_rms_moment_N_m") / 10
        rel = ratio(e, f, FAULT_FLOOR_REL * a) if math.isfinite(a) else math.nan
        text = (f"RMS error {_f(r, 'observer_rms_error_force_N'):.3g} N, "
                f"{_f(r, 'observer_rms_error_moment_N_m'):.3g} N m; fault RMS "
                f"{_f(r, 'fault_rms_force_N'):.3g} N, {_f(r, 'fault_rms_moment_N_m'):.3g} N m; "
                f"applied {_f(r, 'applied_rms_force_N'):.3g} N, "
                f"{_f(r, 'applied_rms_moment_N_m'):.3g} N m")
        if not _completed(r):
            return _untestable(_stopped("sec", r), rel, text)
        if not math.isfinite(rel):
            return _untestable(f"no fault to estimate: the theoretical fault's RMS is below "
                               f"{100 * FAULT_FLOOR_REL:g} % of the applied thrust (with the "
                               "paper's thrust model SEC's deformed B describes the thrust "
                               "exactly)", rel, text)
        return _judged(rel <= OBSERVER_TOL, rel, text)

    return [
        Claim("SEC tracks the trajectory", "tracks", ("sec",),
              "RMS position error over the last 100 s (m)", "against the track p0 + v t",
              f"{TRACKED}; the paper: 'both control strategies achieve satisfactory "
              "trajectory tracking'", "sec simulated", tracks),
        Claim("SEC pitch settles about -0.58 rad", "-0.58 rad", ("sec",), "final pitch (rad)",
              "theta at 300 s", f"{_band(-0.58, ' rad')}: {MAGNITUDE}", sec_tracked,
              on_track(pitch)),
        Claim("SEC altitude change about 3.3 m", "3.3 m", ("sec",),
              "altitude change at 300 s (m, up positive)", "-(z(300 s) - z(0))",
              f"|change| {_band(3.3, ' m')}: {MAGNITUDE} (the paper gives no sign)",
              sec_tracked, on_track(altitude)),
        Claim("Thrust saturates in SEC", "saturates", ("sec",),
              "fraction of samples with a propeller at a limit",
              "any of the propellers at 0 or 500 N",
              f">= {SATURATES:g} (paper §4.3: 'near or at maximum thrust capacity')",
              sec_flies, on_track(saturates)),
        Claim("The observer estimate converges to the theoretical fault after the transient",
              "converges", ("sec",), "RMS(D - fault) / RMS(fault) after 20 s",
              "force plus moment over a 10 m arm; undefined (not testable) when the fault's "
              f"RMS is below {100 * FAULT_FLOOR_REL:g} % of the applied thrust's",
              f"<= {OBSERVER_TOL:g}: the estimate overlays the fault (paper Fig. 17); "
              "Lambda = I (1 rad/s) lags a fault varying at w by about w / (1 rad/s), so 20 % "
              "admits faults slower than 0.2 rad/s, not those at the modal frequencies",
              "sec completed 300 s; a theoretical fault of at least "
              f"{100 * FAULT_FLOOR_REL:g} % of the applied thrust", observer),
    ]


def _sec_pitch() -> list[Claim]:
    def tracks(runs):
        r = runs["sec_pitch"]
        e = _f(r, "rms_position_error_last100s_m")
        text = f"RMS position error {e:.3g} m over the last 100 s (SEC " \
               f"{_f(runs['sec'], 'rms_position_error_last100s_m'):.3g} m)" + (
                   "" if _completed(r) else f"; {_stopped('sec_pitch', r)}")
        return _judged(tracked(r), e, text)

    def ineffective(runs):
        why = [_not_tracked(runs, "sec_pitch", "sec")]
        s = _f(runs["sec_pitch"], "saturation_fraction")
        if not s >= SATURATES:
            why.append(f"sec_pitch does not saturate ({100 * s:.0f} % of samples)")
        pp, ps = _f(runs["sec_pitch"], "final_pitch_rad"), _f(runs["sec"], "final_pitch_rad")
        r = ratio(abs(pp), abs(ps), PITCH_SIGN_RAD)
        text = f"|theta| with pitch control / without {r:.2f} ({pp:+.3f} / {ps:+.3f} rad)"
        why = "; ".join(w for w in why if w)
        if why:
            return _untestable(why, r, text)
        if not math.isfinite(r):
            return _untestable(f"SEC's pitch is below {PITCH_SIGN_RAD:g} rad: no pitch for the "
                               "control to remove", r, text)
        return _judged(in_factor(r, 1.0), r, text)

    def oscillation(runs):
        why = _not_tracked(runs, "sec_pitch", "sec")
        a, b = runs["sec_pitch"], runs["sec"]
        sp, s0 = _f(a, "pitch_std_last50s_rad"), _f(b, "pitch_std_last50s_rad")
        qp, q0 = _f(a, "std_last50s_q1z"), _f(b, "std_last50s_q1z")
        text = (f"std over the last 50 s: pitch {sp:.2g} rad (SEC {s0:.2g}), q1z {qp:.2g} "
                f"(SEC {q0:.2g})")
        if why:
            return _untestable(why, sp, text)
        if not (math.isfinite(qp) and math.isfinite(q0)):
            return _untestable("the modal basis has no q1z", sp, text)
        ok = sp >= OSCILLATION_FACTOR * s0 and qp >= OSCILLATION_FACTOR * q0 and sp > 0
        return _judged(ok, sp, text)

    def altitude(runs):
        why = _not_tracked(runs, "sec_pitch")
        h = _f(runs["sec_pitch"], "max_altitude_change_m")
        text = f"max |altitude change| {h:.3g} m"
        return _untestable(why, h, text) if why else _judged(in_factor(h, 1.0), h, text)

    tr = f"sec_pitch tracked: {TRACKED}"
    both = f"sec_pitch and sec tracked: {TRACKED}"
    return [
        Claim("SEC with pitch control: tracking still fine", "fine", ("sec_pitch", "sec"),
              "RMS position error over the last 100 s (m)", "against the track p0 + v t",
              f"{TRACKED} (an absolute criterion: a comparison with a failed SEC run says "
              "nothing)", "sec_pitch simulated", tracks),
        Claim("SEC with pitch control: pitch control nearly ineffective under saturation",
              "nearly ineffective (about 0.59 rad in both)", ("sec_pitch", "sec"),
              "|final pitch| with pitch control / without",
              f"undefined (not testable) when SEC's |theta| is below {PITCH_SIGN_RAD:g} rad",
              f"{_band(1.0, '')}: pitch control changes the pitch by less than a factor "
              f"{FACTOR:g}", f"{both}; sec_pitch saturates (>= {SATURATES:g} of samples)",
              ineffective),
        Claim("SEC with pitch control: oscillation in q1z and pitch", "significant oscillations",
              ("sec_pitch", "sec"), "std of pitch over the last 50 s with pitch control (rad)",
              "standard deviations of theta and q1z over t >= 250 s, compared (no ratio)",
              f"both at least {OSCILLATION_FACTOR:g} x SEC's: pitch control excites them",
              both, oscillation, history=True),
        Claim("SEC with pitch control: altitude error about 1 m", "about 1 m", ("sec_pitch",),
              "max |altitude change| (m)", "largest |z(t) - z(0)| over the run",
              f"{_band(1.0, ' m')}: {MAGNITUDE}", tr, altitude),
    ]


PLANT_SHAPES_DEFAULT = "arm"
"""The plant's mount shapes when no run names them (pipeline.options.PlantOptions)."""


def zero_rows(basis, shapes: str) -> list[str] | None:
    """The rows of B0 built on the basis's ``shapes`` (axis, arm, section:
    pipeline.options.MountShapes) that are identically zero, by the fit's own rule (row norm
    at most ``uncontrollable_rtol`` times the row's scale, pipeline.fit.modal.wrench); None
    when the basis does not carry those shapes at the mounts."""
    from .fit.modal.wrench import allocation_matrix_of

    var = f"phi_{shapes}"
    need = (var, "point_position", "row_scale")
    if basis is None or any(k not in basis for k in need):
        return None
    pts = [str(p) for p in basis["point"].values]
    props = [p.strip() for p in str(basis.attrs.get("mount_points", "")).split(",") if p.strip()]
    if not props or any(p not in pts for p in props):
        return None
    idx = [pts.index(p) for p in props]
    phi = basis[var].transpose("point", "axis", "mode").values[idx]
    B = allocation_matrix_of(basis["point_position"].values[idx], phi)
    rtol = float(basis.attrs.get("uncontrollable_rtol", 1e-4))
    scale = np.asarray(basis["row_scale"].values, float)
    zero = np.linalg.norm(B, axis=1) <= rtol * np.maximum(scale, 1e-300)
    return [str(r) for r, z in zip(basis["row"].values, zero) if z]


def _fit(basis) -> Claim:
    unc = str(basis.attrs.get("uncontrollable_channels", "")) if basis is not None else ""
    model = str(basis.attrs.get("allocation_shapes", "axis")) if basis is not None else "axis"
    names = [s.strip() for s in unc.split(",") if s.strip()]
    paper = {"Fy", "q1y", "q2y"}

    def judge(runs):
        if basis is None:
            return _untestable("no modal basis")
        shapes = sorted({str(r.get("mount_shapes", "") or "") for c, r in runs.items()
                         if c in CLAIM_CASES} - {""}) or [PLANT_SHAPES_DEFAULT]
        found, ok, lost, counts = [], True, [], []
        for sh in shapes:
            z = zero_rows(basis, sh)
            if z is None:
                lost.append(sh)
                continue
            found.append(f"plant ({sh}): {', '.join(z) or 'none'}")
            ok = ok and set(z) == paper
            counts.append(len(z))
        text = "; ".join(found + [f"controllers' model ({model}): "
                                  f"{', '.join(names) or 'none'}"])
        if lost:
            return _untestable(f"the basis has no {', '.join(lost)} shapes at the mounts",
                               text=text)
        return _judged(ok, float(min(counts)), text, note="" if ok else (
            "the controllers' axis-sampled model has them, by construction (no x or z "
            "component of lateral bending on the axis); on the plant's outrigger mounts "
            "differential x-thrust bends the hull laterally (u_x = -y w'): the spillover"
            if model == "axis" else ""))

    rank = basis.attrs.get("B_rank") if basis is not None else "?"
    return Claim("Channels 2, 7, 8 (y, q1y, q2y) have no control authority (zero rows of B)",
                 "y, q1y, q2y", (), "the number of zero rows of the plant's B",
                 "rows of B built on the plant's mount shapes (the claim cases' "
                 "`mount_shapes`) with the fit's zero-row rule; the controllers' B0 "
                 f"(rank {rank}, {model} shapes) beside it",
                 "exactly Fy, q1y, q2y on the plant: on the model's axis-sampled shapes it "
                 "holds by construction",
                 "the modal basis was fitted with the plant's shapes at the mounts", judge,
                 source="fit")


def claims(present: Sequence[str], modes: Sequence[str], basis=None) -> list[Claim]:
    """Every claim, in the table's order: the paper's cases always (not testable when a
    case was not run), the TTC reading ``ttc_rigid`` when it was run."""
    ttcs = [t for t in TTC_READINGS if t == "ttc" or t in present]
    out: list[Claim] = []
    for case in ("open_loop_low", "open_loop_high"):
        out += _open_loop(case, modes)
    for t in ttcs:
        out += _ttc(t)
    sec = _sec()
    out += sec[:1]
    for t in ttcs:
        out += _sec_vs_ttc(t)
    out += sec[1:]
    out += _sec_pitch()
    out.append(_fit(basis))
    return out


# --------------------------------------------------------------------------------------------
# judging: single run, or an ensemble of perturbed starts for chaotic cases
# --------------------------------------------------------------------------------------------


def _percentiles(values: Sequence[float]) -> tuple[float, float, float]:
    v = np.asarray([x for x in values if math.isfinite(x)], float)
    if v.size == 0:
        return (math.nan,) * 3
    lo, mid, hi = np.percentile(v, [10, 50, 90])
    return float(lo), float(mid), float(hi)


def judge(claim: Claim, runs: Runs, members: Mapping[str, Sequence[Run]] | None = None,
          chaos: Mapping[str, Mapping] | None = None,
          options: ClaimsOptions | None = None) -> dict:
    """One row of the claims table.

    Parameters
    ----------
    claim : Claim
    runs : mapping case -> metrics
        The single runs (pipeline.metrics.case_metrics rows).
    members : mapping case -> list of metrics, optional
        The ensemble members of the chaotic cases (pipeline.ensembles, batch rows).
    chaos : mapping case -> {"chaotic": bool, "chaos_rel": float}, optional
        The chaos probe of each probed case; a case missing from it was not probed
        (judged on its single run, and the row says so).
    options : ClaimsOptions
    """
    o = options or ClaimsOptions()
    chaos = chaos or {}
    members = members or {}
    row = {"claim": claim.claim, "paper": claim.paper, "cases": ", ".join(claim.cases) or "fit",
           "quantity": claim.quantity, "definition": claim.definition,
           "tolerance": claim.tolerance, "precondition": claim.precondition,
           "precondition_met": "", "single_run_value": math.nan, "single_run_verdict": "",
           "chaotic": "", "chaos_rel": math.nan, "judged_by": "single run",
           "ensemble_size": 0, "ensemble_testable": 0, "ensemble_holds": 0,
           "ensemble_fraction": math.nan, "ensemble_p10": math.nan,
           "ensemble_median": math.nan, "ensemble_p90": math.nan, "ensemble_spread": ""}
    absent = [c for c in claim.cases if c not in runs]
    if absent:
        row.update(pipeline="-", verdict=NOT_TESTABLE, precondition_met="no",
                   single_run_verdict=NOT_TESTABLE, chaotic="-", judged_by="-",
                   note=f"not run on this dataset: {', '.join(absent)}")
        return _finish(row)
    j0 = claim.judge(runs)
    why0 = _join(j0.why, j0.note)
    v0 = NOT_TESTABLE if not j0.testable else (HOLDS if j0.holds else FAILS)
    row.update(pipeline=j0.text, single_run_value=j0.value, single_run_verdict=v0,
               precondition_met="yes" if j0.testable else "no")
    if claim.source == "fit":
        row.update(verdict=v0, chaotic="-", judged_by="the fitted model", note=why0)
        return _finish(row)
    probed = {c: chaos[c] for c in claim.cases if c in chaos}
    hot = [c for c in claim.cases if probed.get(c, {}).get("chaotic")]
    if probed:
        row["chaos_rel"] = max(float(p.get("chaos_rel", math.nan)) for p in probed.values())
    unprobed = [c for c in claim.cases if c not in probed]
    if not hot:
        row["chaotic"] = "no" if not unprobed else "not measured"
        note = why0
        if unprobed:
            note = _join(note, f"chaos not measured for {', '.join(unprobed)}: judged on the "
                               "single run")
        row.update(verdict=v0, note=note)
        return _finish(row)
    row["chaotic"] = "yes: " + ", ".join(hot)
    single = f"single run ({v0}): one trajectory of a chaotic case, not reproducible"
    if claim.history:
        row.update(verdict=NOT_TESTABLE, judged_by="-", note=_join(
            why0, single, "no ensemble: the quantity needs the histories, which the batch "
                            "does not keep"))
        return _finish(row)
    n = min((len(members.get(c, ())) for c in hot), default=0)
    if n == 0:
        row.update(verdict=NOT_TESTABLE, judged_by="-",
                   note=_join(why0, single, "no ensemble was run"))
        return _finish(row)
    js = [claim.judge({**runs, **{c: members[c][k] for c in hot}}) for k in range(n)]
    nt = sum(j.testable for j in js)
    nh = sum(j.testable and j.holds for j in js)
    lo, mid, hi = _percentiles([j.value for j in js])
    frac = nh / nt if nt else math.nan
    row.update(judged_by=f"ensemble of {n} starts", ensemble_size=n, ensemble_testable=nt,
               ensemble_holds=nh, ensemble_fraction=frac, ensemble_p10=lo,
               ensemble_median=mid, ensemble_p90=hi,
               ensemble_spread=f"{lo:.3g} .. {hi:.3g} (median {mid:.3g})"
               if math.isfinite(mid) else "")
    if nt < o.min_testable_fraction * n:
        row.update(verdict=NOT_TESTABLE, note=_join(
            f"precondition met in {nt} of {n} starts (fewer than "
            f"{100 * o.min_testable_fraction:.0f} %): " + _reasons(j.why for j in js
                                                                 if not j.testable), single))
        return _finish(row)
    verdict = HOLDS if frac >= o.holds_fraction else FAILS
    sd = math.sqrt(max(frac * (1 - frac), 0.25 / nt) / nt)
    marginal = abs(frac - o.holds_fraction) < 2 * sd
    row.update(verdict=verdict, note=_join(
        f"holds in {nh} of the {nt} starts whose precondition holds ({100 * frac:.0f} %; "
        f"the claim holds at >= {100 * o.holds_fraction:.0f} %)",
        "marginal: within two binomial standard errors of the threshold, another seed may "
        "give the other verdict" if marginal else "", single))
    return _finish(row)


def _reasons(whys) -> str:
    """Why members were not testable, each reason once with its count ("sec lost the track
    (30 starts)"); the numbers of a reason (a stop time, an error) are dropped."""
    import re

    count: dict[str, int] = {}
    for w in whys:
        for part in filter(None, (x.strip() for x in w.split("; "))):
            key = re.sub(r" at [-+0-9.e]+ s", "", part.split(" (")[0])
            count[key] = count.get(key, 0) + 1
    return ", ".join(f"{k} ({v} starts)"
                     for k, v in sorted(count.items(), key=lambda kv: -kv[1]))


def _join(*parts: str) -> str:
    return "; ".join(p for p in parts if p)


def _finish(row: dict) -> dict:
    row["holds"] = row["verdict"] == HOLDS
    return row


COLUMNS = ("claim", "paper", "pipeline", "holds", "note", "cases", "verdict", "quantity",
           "definition", "tolerance", "precondition", "precondition_met", "single_run_value",
           "single_run_verdict", "chaotic", "chaos_rel", "judged_by", "ensemble_size",
           "ensemble_testable", "ensemble_holds", "ensemble_fraction", "ensemble_p10",
           "ensemble_median", "ensemble_p90", "ensemble_spread")
"""The claims table's columns: the first six as before issue 17, then the new ones."""


def claims_table(m: pd.DataFrame, basis=None, ensembles: pd.DataFrame | None = None,
                 options: ClaimsOptions | None = None) -> pd.DataFrame:
    """The paper's claims (MODEL.md §5) judged on this dataset's runs.

    Parameters
    ----------
    m : DataFrame
        metrics.parquet: one row per case (pipeline.metrics.case_metrics).
    basis : xarray.Dataset, optional
        modal_basis.nc (the uncontrollable channels; the mode names).
    ensembles : DataFrame, optional
        ensembles.parquet (pipeline.ensembles.run_ensembles): the chaos probe of each claim
        case and the members of the chaotic ones. Without it no case counts as probed.
    options : ClaimsOptions
    """
    runs = {str(r["case"]): r for r in m.to_dict("records")}
    modes = [str(v) for v in basis["mode"].values] if basis is not None else sorted(
        c[len("rms_"):] for c in m.columns if c.startswith("rms_q"))
    chaos, members = split_ensembles(ensembles)
    rows = [judge(c, runs, members, chaos, options) for c in claims(list(runs), modes, basis)]
    return pd.DataFrame(rows, columns=list(COLUMNS))


def split_ensembles(ens: pd.DataFrame | None) -> tuple[dict, dict]:
    """(chaos per probed case, members per chaotic case in member order) of ensembles.parquet."""
    if ens is None or not len(ens):
        return {}, {}
    chaos, members = {}, {}
    for case, g in ens.groupby("case", sort=False):
        first = g.iloc[0]
        chaos[str(case)] = {"chaotic": bool(first["chaotic"]),
                            "chaos_rel": float(first["chaos_rel"])}
        mem = g[g["kind"] == "member"].sort_values("member")
        if len(mem):
            members[str(case)] = mem.to_dict("records")
    return chaos, members


def markdown_cell(v) -> str:
    """A value as one Markdown table cell: NaN and None empty, pipes escaped, one line."""
    s = "" if v is None or (isinstance(v, float) and math.isnan(v)) else str(v)
    return s.replace("|", "\\|").replace("\n", " ")


def claims_markdown_table(claims: pd.DataFrame) -> list[str]:
    """The claims as a markdown table (claims.md)."""
    lines = ["| claim | paper | tolerance | precondition | this pipeline (single run) | "
             "ensemble | verdict | note |", "|---|---|---|---|---|---|---|---|"]
    for r in claims.to_dict("records"):
        lines.append("| " + " | ".join(markdown_cell(x) for x in (
            r["claim"], r["paper"], r["tolerance"], r["precondition"], r["pipeline"],
            ensemble_text(r), r["verdict"], r["note"])) + " |")
    return lines


def ensemble_text(r: Mapping) -> str:
    """The ensemble's cell of claims.md: fraction and spread, or why there is none."""
    if not r.get("ensemble_size"):
        return {"no": "not chaotic", "-": "-", "not measured": "chaos not measured"}.get(
            r.get("chaotic", ""), "none")
    n, nt, nh = r["ensemble_size"], r["ensemble_testable"], r["ensemble_holds"]
    if nt == n:
        out = f"holds in {nh} of {n} starts ({100 * nh / n:.0f} %)"
    elif nt:
        out = f"holds in {nh} of the {nt} testable of {n} starts ({100 * nh / nt:.0f} %)"
    else:
        out = f"testable in none of {n} starts"
    if r.get("ensemble_spread"):
        out += f"; {r['quantity']} 10-90 %: {r['ensemble_spread']}"
    return out


def definitions_markdown(claims: pd.DataFrame) -> list[str]:
    """Each claimed quantity once with its definition (ratios' zero-denominator rule)."""
    seen: dict[str, str] = {}
    for q, d in zip(claims["quantity"], claims["definition"]):
        seen.setdefault(q, d)
    return [f"- {markdown_cell(q)}: {markdown_cell(d)}" for q, d in seen.items()]
