"""Every claim can fail (issue 28 §2): for each claim that ``pipeline.claims.claims`` makes, a
synthetic world in which the effect the claim is about is present (the verdict holds) and
the same world with that effect removed and every precondition kept (the verdict fails).

The world is a vehicle that behaves as the paper says, stated in physical terms (an open
loop whose yaw diverges through the Munk moment and whose pitch settles on a new trim, a
TTC that tracks to a metre, a SEC 19 % better with a tenth of TTC's mount displacement,
...), not numbers any run of this code produced. :data:`REMOVED` maps every claim to the
one change that removes its effect; a claim added to ``claims()`` without an entry fails
:func:`test_every_claim_has_a_turning_case`. The structural-oscillation metric the limit
cycle claims read is checked against closed forms on synthetic histories.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import xarray as xr

from pipeline import claims as cl
from pipeline.claims import FAILS, HOLDS, claims, judge, limit_cycle
from pipeline.metrics import STAGE_COLUMNS, STRUCTURAL_CUT, stage_metrics

MODES = ("q1y", "q2y", "q1z", "q2z")
PROPS = ("T1", "T2", "T3", "T4", "T5", "T6")
CASES = ("open_loop_low", "open_loop_high", "ttc", "ttc_rigid", "sec", "sec_pitch")
ROWS = ("Fx", "Fy", "Fz", "L", "M", "N", *MODES)


# --------------------------------------------------------------------------------------------
# a synthetic modal basis: a 50 m hull, six mounts on 8 m outriggers, free-free bending
# --------------------------------------------------------------------------------------------


def synthetic_basis(arm_y: float = 8.0) -> xr.Dataset:
    """Mounts at x = +-10, 0 m, y = +-``arm_y``, z = 3 m (body frame, z down); two lateral and
    two vertical bending modes w1 = cos(2 pi x / L), w2 = sin(3 pi x / L), mass-normalised
    with 1e4 kg. On the axis the lateral shapes have only a y component (no work of T_x or
    T_z: zero rows); on a rigid outrigger the section's rotation w' adds u_x = -y w'
    (lateral) and u_x = -z w' (vertical)."""
    L, a = 50.0, 1.0 / math.sqrt(1e4)
    x = np.array([10.0, 10.0, 0.0, 0.0, -10.0, -10.0])
    y = np.array([arm_y, -arm_y] * 3)
    z = np.full(6, 3.0)
    k1, k2 = 2 * np.pi / L, 3 * np.pi / L
    w = [a * np.cos(k1 * x), a * np.sin(k2 * x)]
    dw = [-a * k1 * np.sin(k1 * x), a * k2 * np.cos(k2 * x)]
    axis = np.zeros((6, 3, 4))
    arm = np.zeros((6, 3, 4))
    for j in range(2):
        axis[:, 1, j] = w[j]              # lateral: y only on the axis
        axis[:, 2, 2 + j] = w[j]          # vertical: z only on the axis
        arm[:, :, j] = axis[:, :, j]
        arm[:, 0, j] = -y * dw[j]         # rotation w' about z, times the arm (0, y, z)
        arm[:, :, 2 + j] = axis[:, :, 2 + j]
        arm[:, 0, 2 + j] = -z * dw[j]     # rotation -w' about y
    # row scales as the fit defines them: the largest wrench-row norm of P, sqrt(p) u_max
    p = len(x)
    wrench = max(math.sqrt(p), math.sqrt(np.sum(y**2)),
                 math.sqrt(np.sum(z**2) + np.sum(x**2)))
    scale = np.array([wrench] * 6 + [math.sqrt(p) * a] * 4)
    return xr.Dataset(
        {"point_position": (("point", "axis"), np.column_stack([x, y, z])),
         "phi_axis": (("point", "axis", "mode"), axis),
         "phi_arm": (("point", "axis", "mode"), arm),
         "row_scale": (("row",), scale),
         "frequency_hz": (("mode",), np.array([0.7, 2.4, 0.75, 2.6]))},
        coords={"point": list(PROPS), "axis": ["x", "y", "z"], "mode": list(MODES),
                "row": list(ROWS)},
        attrs={"mount_points": ",".join(PROPS), "uncontrollable_channels": "Fy,q1y,q2y",
               "allocation_shapes": "axis", "uncontrollable_rtol": 1e-4, "B_rank": 6})


BASIS = synthetic_basis()


# --------------------------------------------------------------------------------------------
# the paper's world
# --------------------------------------------------------------------------------------------


def _run(case: str, **over) -> dict:
    """A run that completed 300 s, nothing oscillating, nothing saturated; the plant's mount
    shapes the paper's (thrust on the axis)."""
    r = {"case": case, "status": "ok", "completed": True, "simulated_s": 300.0,
         "stopped_at_s": math.nan, "rms_position_error_m": 1.2,
         "rms_position_error_last100s_m": 1.0, "final_yaw_error_rad": 0.0,
         "final_pitch_rad": 0.0, "initial_pitch_rad": 0.0, "steady_pitch_rad": 0.0,
         "pitch_std_last50s_rad": 0.0, "altitude_change_m": 0.0, "max_altitude_change_m": 0.0,
         "saturation_fraction": 0.0, "rms_disp_mean_m": 0.05,
         "observer_rms_error_force_N": math.nan, "observer_rms_error_moment_N_m": math.nan,
         "fault_rms_force_N": math.nan, "fault_rms_moment_N_m": math.nan,
         "applied_rms_force_N": math.nan, "applied_rms_moment_N_m": math.nan,
         # a decaying residue of the start: 10 um, half of the 50 s before's
         "structural_osc_last50s_m": 1e-5, "structural_osc_prev50s_m": 2e-5,
         "structural_osc_freq_Hz": 2.4, "mount_shapes": "axis", "model_mount_shapes": "axis"}
    for m in MODES:
        r.update({f"rms_{m}": 0.1, f"steady_{m}": 0.0, f"std_last50s_{m}": 0.0,
                  f"corr_yaw_{m}": 0.0, f"corr_pitch_{m}": 0.0})
    r.update(over)
    return r


def _open_loop(case: str) -> dict:
    # the Munk moment turns the heading 30 deg off the track; the pitch trims 0.02 rad nose
    # up and its pendulum has damped to 1 % of that; the hull sags under its weight
    # (q1z 0.5 m kg^1/2, wandering 0.01); yaw and lateral bending move together
    return _run(case, rms_position_error_m=150.0, rms_position_error_last100s_m=200.0,
                final_yaw_error_rad=math.radians(30.0), steady_pitch_rad=0.02,
                final_pitch_rad=0.02, pitch_std_last50s_rad=2e-4, corr_yaw_q1y=0.8,
                corr_pitch_q1z=0.7, steady_q1z=0.5, std_last50s_q1z=0.01)


def _ttc(case: str) -> dict:
    # tracks to a metre, half the samples at a thrust limit while manoeuvring, pitch +0.05
    return _run(case, saturation_fraction=0.5, final_pitch_rad=0.05, rms_disp_mean_m=0.10)


WORLD = {
    "open_loop_low": _open_loop("open_loop_low"),
    "open_loop_high": _open_loop("open_loop_high"),
    "ttc": _ttc("ttc"),
    "ttc_rigid": _ttc("ttc_rigid"),
    # 19 % better than TTC's 1.2 m, a tenth of its mount displacement, pitch -0.58 rad,
    # 3.3 m higher, saturated half the time; the fault 10 % of the applied thrust and the
    # observer's error 10 % of the fault
    "sec": _run("sec", rms_position_error_m=1.2 * (1 - 0.19),
                rms_position_error_last100s_m=0.8, rms_disp_mean_m=0.010,
                final_pitch_rad=-0.58, altitude_change_m=3.3, saturation_fraction=0.5,
                pitch_std_last50s_rad=0.01, std_last50s_q1z=0.05,
                applied_rms_force_N=500.0, applied_rms_moment_N_m=5000.0,
                fault_rms_force_N=50.0, fault_rms_moment_N_m=500.0,
                observer_rms_error_force_N=5.0, observer_rms_error_moment_N_m=50.0),
    # pitch control leaves the pitch where it was (-0.59), saturated, and triples the pitch
    # and q1z oscillation; the altitude wanders by a metre
    "sec_pitch": _run("sec_pitch", final_pitch_rad=-0.59, saturation_fraction=0.6,
                      pitch_std_last50s_rad=0.03, std_last50s_q1z=0.15,
                      max_altitude_change_m=1.0),
}

LOST = 50.0
"""An RMS position error over the last 100 s (m) of a run that completed but lost the track:
ten times TRACK_M."""


def _removed_by_reading(ttc: str) -> dict:
    reading = cl.TTC_READINGS[ttc]
    return {
        f"TTC tracks the trajectory ({ttc}: {reading})":
            {ttc: {"rms_position_error_last100s_m": LOST}},
        # the structure rings: 10 cm RMS at 3.6 Hz, as large as 50 s before
        f"TTC tracks without a structural limit cycle ({ttc})":
            {ttc: {"structural_osc_last50s_m": 0.1, "structural_osc_prev50s_m": 0.1,
                   "structural_osc_freq_Hz": 3.6}},
        # only the start-up transient at a limit
        f"Thrust saturates in TTC ({ttc})": {ttc: {"saturation_fraction": 0.02}},
        # SEC as displaced as TTC; as accurate as TTC; pitching the same way as TTC
        f"SEC reduces the mount displacement to about 10 % of TTC's (sec vs {ttc})":
            {"sec": {"rms_disp_mean_m": 0.10}},
        f"SEC improves the RMS position error over TTC by 19 % (sec vs {ttc})":
            {"sec": {"rms_position_error_m": 1.2}},
        f"TTC and SEC end with pitch of opposite sign (sec vs {ttc})":
            {"sec": {"final_pitch_rad": 0.05}},
    }


def _removed_open_loop(case: str) -> dict:
    name = f"Open loop ({case})"
    return {
        # the heading held within a degree
        f"{name}: yaw diverges slowly": {case: {"final_yaw_error_rad": math.radians(1.0)}},
        # an undamped pendulum swinging about the new trim: std 30 % of the excursion
        f"{name}: pitch settles at a new equilibrium": {case: {"pitch_std_last50s_rad": 0.006}},
        f"{name}: yaw correlates with q_y, pitch with q_z":
            {case: {"corr_yaw_q1y": 0.1, "corr_pitch_q1z": 0.1}},
        # q1z oscillating about zero: no offset
        f"{name}: steady q_z offset from gravity vs buoyancy distribution":
            {case: {"steady_q1z": 0.0}},
    }


REMOVED: dict[str, dict[str, dict]] = {
    **_removed_open_loop("open_loop_low"), **_removed_open_loop("open_loop_high"),
    **_removed_by_reading("ttc"), **_removed_by_reading("ttc_rigid"),
    "SEC tracks the trajectory": {"sec": {"rms_position_error_last100s_m": LOST}},
    "SEC pitch settles about -0.58 rad": {"sec": {"final_pitch_rad": -0.05}},
    "SEC altitude change about 3.3 m": {"sec": {"altitude_change_m": 0.3}},
    "Thrust saturates in SEC": {"sec": {"saturation_fraction": 0.02}},
    # the observer's error as large as the fault: it estimates nothing
    "The observer estimate converges to the theoretical fault after the transient":
        {"sec": {"observer_rms_error_force_N": 50.0, "observer_rms_error_moment_N_m": 500.0}},
    "SEC with pitch control: tracking still fine":
        {"sec_pitch": {"rms_position_error_last100s_m": LOST}},
    # pitch control takes the pitch from -0.58 to -0.1 rad: effective after all
    "SEC with pitch control: pitch control nearly ineffective under saturation":
        {"sec_pitch": {"final_pitch_rad": -0.1}},
    "SEC with pitch control: oscillation in q1z and pitch":
        {"sec_pitch": {"pitch_std_last50s_rad": 0.01, "std_last50s_q1z": 0.05}},
    "SEC with pitch control: altitude error about 1 m":
        {"sec_pitch": {"max_altitude_change_m": 5.0}},
    # the plant's thrust acts on outriggers, not on the axis
    "Channels 2, 7, 8 (y, q1y, q2y) have no control authority (zero rows of B)":
        {c: {"mount_shapes": "arm"} for c in CASES},
}
"""Claim -> case -> the metrics that remove the claim's effect, preconditions kept."""

CLAIMS = {c.claim: c for c in claims(list(CASES), list(MODES), BASIS)}


def _world(changes: dict | None = None) -> dict:
    w = copy.deepcopy(WORLD)
    for case, over in (changes or {}).items():
        w[case].update(over)
    return w


def test_every_claim_has_a_turning_case():
    assert sorted(CLAIMS) == sorted(REMOVED), (
        "claims without a turning case: "
        f"{sorted(set(CLAIMS) - set(REMOVED))}; stale entries: "
        f"{sorted(set(REMOVED) - set(CLAIMS))}")


@pytest.mark.parametrize("name", sorted(CLAIMS))
def test_the_verdict_turns_when_the_effect_is_removed(name):
    claim = CLAIMS[name]
    present = judge(claim, _world())
    assert present["verdict"] == HOLDS, (present["pipeline"], present["note"])
    removed = judge(claim, _world(REMOVED.get(name)))
    assert removed["verdict"] == FAILS, (removed["pipeline"], removed["note"])
    assert removed["precondition_met"] == "yes"


def test_outriggers_on_the_axis_have_no_lateral_authority_again():
    """The zero rows come from the arm: the same outrigger shapes with the mounts on the axis
    (y = 0, and so no u_x = -y w') leave the lateral rows empty."""
    on_axis = synthetic_basis(arm_y=0.0)
    assert set(cl.zero_rows(on_axis, "arm")) >= {"q1y", "q2y"}
    assert not {"q1y", "q2y"} & set(cl.zero_rows(BASIS, "arm"))
    assert set(cl.zero_rows(BASIS, "axis")) == {"Fy", "q1y", "q2y"}


def test_tracking_in_a_limit_cycle_is_said_and_its_saturation_is_not_the_manoeuvres():
    ring = {"ttc": {"structural_osc_last50s_m": 0.15, "structural_osc_prev50s_m": 0.15,
                    "structural_osc_freq_Hz": 3.6, "saturation_fraction": 0.99}}
    w = _world(ring)
    tracks = judge(CLAIMS["TTC tracks the trajectory (ttc: B0 with its modal rows)"], w)
    assert tracks["verdict"] == HOLDS and "structural limit cycle" in tracks["note"]
    sat = judge(CLAIMS["Thrust saturates in TTC (ttc)"], w)
    assert sat["verdict"] == cl.NOT_TESTABLE and "limit cycle" in sat["note"]
    # a large oscillation that is dying out (a third of the 50 s before's) is no limit cycle
    dying = _world({"ttc": {"structural_osc_last50s_m": 0.05, "structural_osc_prev50s_m": 0.15}})
    assert limit_cycle(dying["ttc"])[0] is False
    assert judge(CLAIMS["TTC tracks without a structural limit cycle (ttc)"], dying)[
        "verdict"] == HOLDS
    # not measured (a batch row keeps no histories): not testable, not passed
    bare = _world({"ttc": {"structural_osc_last50s_m": math.nan}})
    assert judge(CLAIMS["TTC tracks without a structural limit cycle (ttc)"], bare)[
        "verdict"] == cl.NOT_TESTABLE


# --------------------------------------------------------------------------------------------
# the structural oscillation, on synthetic histories against closed forms
# --------------------------------------------------------------------------------------------


def _history(structural) -> xr.Dataset:
    """300 s at 100 Hz; every mount sways with the rigid-body pendulum (1 cm at 0.05 Hz) and
    sags along a 2 cm drift, plus ``structural(t)`` (m) in y on mount T3."""
    t = np.arange(0.0, 300.0 + 1e-9, 0.01)
    d = np.zeros((t.size, len(PROPS), 3))
    d[:, :, 2] = (0.01 * np.sin(2 * np.pi * 0.05 * t) + 0.02 * t / 300.0)[:, None]
    d[:, 2, 1] += structural(t)
    x = np.zeros((t.size, 10))
    x[:, 4] = 0.003
    return xr.Dataset({"mount_displacement": (("time", "propeller", "axis"), d),
                       "X": (("time", "channel"), x)},
                      coords={"time": t, "propeller": list(PROPS), "axis": ["x", "y", "z"],
                              "channel": ["x", "y", "z", "phi", "theta", "psi", *MODES]},
                      attrs={"mount_shapes": "arm", "model_mount_shapes": "axis"})


def test_a_persistent_oscillation_is_measured_and_a_decaying_one_is_not():
    amp, f = 5e-3, 3.0
    ring = stage_metrics(_history(lambda t: amp * np.sin(2 * np.pi * f * t)), BASIS)
    # a sinusoid's RMS is its amplitude over sqrt 2; 50 s hold 150 periods (leakage small)
    assert ring["structural_osc_last50s_m"] == pytest.approx(amp / math.sqrt(2), rel=0.02)
    assert ring["structural_osc_prev50s_m"] == pytest.approx(amp / math.sqrt(2), rel=0.02)
    assert ring["structural_osc_freq_Hz"] == pytest.approx(f, abs=0.05)
    assert ring["initial_pitch_rad"] == pytest.approx(0.003)
    assert ring["mount_shapes"] == "arm" and set(ring) == set(STAGE_COLUMNS)
    assert limit_cycle(ring)[0] is True
    # the same mode ringing down with 2 % damping from 5 cm: after 200 s nothing is left
    zeta = 0.02
    dying = stage_metrics(_history(lambda t: 0.05 * np.exp(-zeta * 2 * np.pi * f * t)
                                   * np.sin(2 * np.pi * f * t)), BASIS)
    assert dying["structural_osc_last50s_m"] < cl.LIMIT_CYCLE_M
    assert limit_cycle(dying)[0] is False
    # the rigid-body sway and the drift alone, 1-2 cm, lie below the structural band
    # (STRUCTURAL_CUT x 0.7 Hz): what leaks in is far below a millimetre
    assert STRUCTURAL_CUT * 0.7 > 0.05
    calm = stage_metrics(_history(lambda t: 0.0 * t), BASIS)
    assert calm["structural_osc_last50s_m"] < 0.05 * cl.LIMIT_CYCLE_M
    assert limit_cycle(calm)[0] is False
