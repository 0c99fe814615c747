"""Physics checks of the closed loop (issue 17 §8).

1. Port/starboard mirror symmetry of the whole closed loop (plant, controller, allocation,
   limits) on the reference vehicle: exact with mirror-symmetric inputs, and with the shipped
   aerodynamic table broken only by that table's own asymmetry.
2. Convergence of the sampled-data loop: in the RK4 substeps at fixed Ts (fourth order), and
   in the sampling period Ts (first order: the zero-order hold).
3. A rigid plant under computed torque with the controller's model equal to the plant: each
   channel the thrust reaches follows e'' + K_D e' + K_P e = 0, to within the sampling error.

The cases fly a straight track along the inertial x axis (heading 0) at 5 m/s, so that the
mirror of the body about its x-z plane is also the mirror of the track about the inertial
x-z plane (y -> -y, roll -> -roll, yaw -> -yaw). Nothing here compares against numbers taken
from an earlier run: every expectation is a symmetry, an order of convergence or an analytic
solution.
"""

from __future__ import annotations

from dataclasses import replace
from itertools import pairwise

import numpy as np
import pytest
from scipy.linalg import expm

from pipeline.core.rigid import euler_rate_matrix, quat_to_R
from pipeline.fit.aero_table import (
    COEFFICIENTS,
    ODD_IN_BETA,
    AeroInterpolant,
    FastAero,
    with_tabulation,
)
from pipeline.options import (
    GAINS,
    CaseOptions,
    Controller,
    MountShapes,
    PlantOptions,
    ThrustModel,
    resolve,
)
from pipeline.sim.build import build_controller, build_plant
from pipeline.sim.loop import drive
from pipeline.sim.simulate import initial_state, simulate

TRACK = {"reference_start_m": [0.0, 0.0, 0.0], "reference_velocity_m_s": [5.0, 0.0, 0.0],
         "duration_s": 20.0}
"""A straight track along the inertial x axis (heading 0), 20 s."""

TTC_PAPER_PLANT = {"controller": "ttc", "allocation_rows": "rigid", "thrust_model": "paper",
                   "mount_shapes": "axis"}
"""Computed torque (TTC, rigid rows of B0, pinv) on the paper's plant (thrust model Eq. 5-7,
axis shapes). On the plant's truth (full thrust model, outrigger shapes) the computed-torque
presets (ttc, ttc_rigid, sec, sec_undeformed_allocation, sec_constrained) hold a propeller at
the 500 N limit in 88-99 % of the propeller-samples on this track, even from an exact start
(differential x thrust rings the lateral modes, u_x = -y w'): not well-behaved cases. On the
paper's plant this one stays well inside the limits."""

SEC_LQR = {"controller": "lqr", "allocation": "constrained", "feedforward": "keep_restoring"}
"""config.yaml's sec_lqr: designed gains, observer, deformed B, constrained allocation, on the
plant's truth (full thrust model, outrigger shapes)."""


def _start(s: float, side: int) -> dict:
    """A start off the track: the same longitudinal offset (x, z, pitch) on both sides, the
    lateral one (y, roll, yaw) with the sign ``side``; ``s`` scales it."""
    return {"initial_offset_m": [0.3 * s, side * 0.5 * s, -0.2 * s],
            "initial_rotation_rad": [side * 0.02 * s, 0.01 * s, side * 0.03 * s]}


CASES = {"ttc_paper_plant": (TTC_PAPER_PLANT, 0.3), "sec_lqr": (SEC_LQR, 0.1)}
"""Case and start scale (0.15 m, 9 mrad of yaw for TTC; 0.05 m, 3 mrad for the LQR): starts
at which no run touches a thrust limit (TTC at scale 1 and sec_lqr at 0.3 already do)."""


@pytest.fixture(scope="module")
def data(reference_data):
    """(Vehicle, aero table, modal basis) of the reference dataset."""
    return reference_data


# ---------------------------------------------------------------------------------------
# 1. mirror symmetry
# ---------------------------------------------------------------------------------------

def _mirror_maps(vehicle, basis):
    """(perm, sq): the propeller each one mirrors onto (from the mount positions) and the
    sign of each modal coordinate under the mirror y -> -y (from the basis's own labels,
    checked against its shapes: a lateral mode flips, a vertical one does not)."""
    r = vehicle.propeller_positions()
    perm = [int(np.argmin(np.linalg.norm(r - ri * [1, -1, 1], axis=1))) for ri in r]
    np.testing.assert_array_equal(r[perm], r * [1, -1, 1])
    names = vehicle.propeller_names
    pairs = {(names[i], names[perm[i]]) for i in range(len(names))}
    assert pairs == {("T1", "T4"), ("T2", "T5"), ("T3", "T6"),
                     ("T4", "T1"), ("T5", "T2"), ("T6", "T3")}
    comp = [str(c) for c in basis["component"].values]
    assert set(comp) <= {"y", "z"}, comp
    sq = np.array([-1.0 if c == "y" else 1.0 for c in comp])
    # the shapes agree: mirror(phi at mount i) with the signs sq is phi at mount perm[i]
    # (axis, outrigger and section shapes, slopes), and on the hull axis
    pts = [str(p) for p in basis["point"].values]
    idx = [pts.index(n) for n in names]
    S = np.array([1.0, -1.0, 1.0])
    for var in ("phi_axis", "phi_arm", "phi_section", "slope_axis"):
        phi = basis[var].transpose("point", "axis", "mode").values[idx]
        mirrored = S[None, :, None] * phi * sq[None, None, :]
        np.testing.assert_allclose(mirrored, phi[perm], rtol=0,
                                   atol=1e-12 * np.abs(phi).max(), err_msg=var)
    st = basis["phi_station"].transpose("station", "axis", "mode").values
    np.testing.assert_allclose(S[None, :, None] * st * sq[None, None, :], st, rtol=0,
                               atol=1e-12 * np.abs(st).max())
    return perm, sq


def _symmetric_table(table, asymmetry: float = 0.0):
    """The table with its mirror-breaking part (cy, cl, cn not odd in beta; cx, cz, cm not
    even) times ``asymmetry``: 0 removes it, 1 is the table, 2 doubles it."""
    out = table.copy(deep=True)
    for c in COEFFICIENTS:
        a = table[c].values
        m = a[..., ::-1]  # beta mirrored (the grid is symmetric: checked below)
        sym = 0.5 * (a - m) if c in ODD_IN_BETA else 0.5 * (a + m)
        out[c].values[...] = sym + asymmetry * (a - sym)
    # the simulation reads the table's tabulated look-up grid: tabulate the new table
    fast = FastAero.from_interpolant(AeroInterpolant(out, method=out.attrs["method"]))
    return with_tabulation(out, fast)


def _symmetric_basis(basis, sq):
    """The basis with the FE mass model (M_RB_fe, M_re_fe: the gravity factor is its first
    rows) made exactly mirror-symmetric. What this removes is the mesh's asymmetry (2.5e-8
    of M_RB_fe, 7e-7 of M_re_fe on the reference), checked here to be below 1e-6."""
    out = basis.copy(deep=True)
    sr = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # u v w p q r under y -> -y
    M = basis["M_RB_fe"].transpose("dof", "dof_b").values
    Ms = 0.5 * (M + sr[:, None] * M * sr[None, :])
    Mre = basis["M_re_fe"].transpose("dof", "mode").values
    Mres = 0.5 * (Mre + sr[:, None] * Mre * sq[None, :])
    assert np.abs(M - Ms).max() < 1e-6 * np.abs(M).max()
    assert np.abs(Mre - Mres).max() < 1e-6 * np.abs(Mre).max()
    out["M_RB_fe"] = (("dof", "dof_b"), Ms)
    out["M_re_fe"] = (("dof", "mode"), Mres)
    return out


def _thrust(ds):
    """(T_x, T_z) per propeller, (time, 2 n_prop): the applied thrust (mu is undefined where
    f vanishes, its components are not)."""
    f, mu = ds["f"].values, ds["mu"].values
    return np.hstack([f * np.cos(mu), f * np.sin(mu)])


def _mirror_residuals(a, b, perm, sq):
    """{group: (max |a - mirror(b)| per component, max |a| per component)} over the run:
    the tracked channels X, body velocity, body rates, modal rates and the thrust
    (propeller i of a against propeller perm[i] of b)."""
    sx = np.r_[1.0, -1.0, 1.0, -1.0, 1.0, -1.0, sq]  # x y z phi theta psi q...
    pairs = {
        "X": (a["X"].values, b["X"].values * sx),
        "velocity": (a["velocity"].values, b["velocity"].values * [1, -1, 1]),
        "angular_rate": (a["angular_rate"].values, b["angular_rate"].values * [-1, 1, -1]),
        "q_dot": (a["q_dot"].values, b["q_dot"].values * sq),
    }
    pt = np.r_[perm, np.asarray(perm) + len(perm)]
    pairs["thrust"] = (_thrust(a), _thrust(b)[:, pt])
    return {k: (np.abs(u - w).max(axis=0), np.abs(u).max(axis=0)) for k, (u, w) in pairs.items()}


def _mirrored_pair(vehicle, table, basis, opts, s):
    runs = [simulate(vehicle, table, basis, CaseOptions.from_dict({**TRACK, **opts,
                                                                   **_start(s, side)})).to_xarray()
            for side in (1, -1)]
    for ds in runs:
        assert ds.attrs["status"] == "ok"
        assert not ds["saturated"].values.any()  # well inside the limits throughout
    return runs


@pytest.mark.parametrize("case", list(CASES))
def test_mirrored_starts_give_mirrored_runs_with_symmetric_inputs(data, case):
    """With the table's and the mesh's asymmetries removed, a start at (+dy, +roll, +yaw) and
    its mirror (-dy, -roll, -yaw) give mirror-image runs: y, roll, yaw, v, p, r and the
    lateral modes q_y flip sign, x, z, pitch, u, w, q and the vertical modes q_z agree, the
    thrust of T1..T3 is that of T4..T6. Exact but for rounding amplified by the loop (2e-9
    of a quantity's range at most, sec_lqr): to 1e-7 of each quantity's range (at least
    0.01 of its unit); the thrust to 1e-4 N (the constrained allocation's QP, active for
    sec_lqr's first 1.4 s, stops at a step of 1e-7 (1 + f_max) = 5e-5 N). Any term, kernel
    or index that breaks the mirror (a sign of y, a mount of one side used for the other,
    a cross product, the wrap of a yaw error) shows at the size of the perturbation: a
    0.1 % error in one outrigger shape entry of T1 gives 7e-4 here."""
    vehicle, table, basis = data
    perm, sq = _mirror_maps(vehicle, basis)
    beta = table["beta"].values
    np.testing.assert_allclose(beta, -beta[::-1], atol=1e-15)
    opts, s = CASES[case]
    a, b = _mirrored_pair(vehicle, _symmetric_table(table), _symmetric_basis(basis, sq),
                          opts, s)
    res = _mirror_residuals(a, b, perm, sq)
    # the lateral response is not trivial: y and yaw move, and the two runs differ there
    Xa, Xb = a["X"].values, b["X"].values
    assert np.abs(Xa[:, 1] - Xb[:, 1]).max() > 0.5 * s
    assert np.abs(Xa[:, 5] - Xb[:, 5]).max() > 0.03 * s
    for k, (r, scale) in res.items():
        if k == "thrust":
            assert r.max() < 1e-4, (k, r)
        else:
            assert np.all(r <= 1e-7 * np.maximum(scale, 1e-2)), (k, r, scale)


def test_mirror_symmetry_is_broken_only_by_the_aero_table(data):
    """The shipped table breaks the mirror: its sideslip-mirrored points are filled by
    symmetry, but the beta = 0 slice holds the FSI runs' own side force, roll and yaw
    coefficients (up to |cy| = 2.3e-4, |cn| = 6e-5, |cl| = 3e-6: the noise of a
    time-averaged transient, against |cy| up to 0.46 at 30 deg). The mirror residual of TTC
    on the x track is then

    - caused by that asymmetry alone: doubling it doubles every residual (2 +- 5 %), as a
      linear response to it must (the symmetric inputs give rounding, the test above);
    - bounded by it: no thrust acts along y (the Fy row of B is zero), and the sideslip's
      side force opposes a lateral drift, so the y residual is at most twice the drift of
      a free body under the largest asymmetric side force q S max|cy(beta = 0)| for the
      whole run, q S max|cy0| T^2 / m_yy (1.1 cm for 20 s at 5 m/s; the roll and yaw
      moments are cancelled by the feedforward, whose model has the same table).
    """
    vehicle, table, basis = data
    perm, sq = _mirror_maps(vehicle, basis)
    odd0 = {c: float(np.abs(table[c].sel(beta=0.0).values).max()) for c in ODD_IN_BETA}
    # the asymmetry lives on the beta = 0 slice: elsewhere the table is exactly mirrored
    nz = table["beta"].values != 0
    for c in COEFFICIENTS:
        a = table[c].values
        m = a[..., ::-1] * (-1 if c in ODD_IN_BETA else 1)
        np.testing.assert_array_equal(a[..., nz], m[..., nz])
    assert 0 < odd0["cy"] < 1e-3 * float(np.abs(table["cy"]).max())
    opts, s = CASES["ttc_paper_plant"]
    pairs = {1.0: _mirrored_pair(vehicle, table, basis, opts, s),
             2.0: _mirrored_pair(vehicle, _symmetric_table(table, 2.0), basis, opts, s)}
    res = {k: _mirror_residuals(*runs, perm, sq) for k, runs in pairs.items()}
    # linear in the asymmetry: component by component, the residual doubles
    for g in res[1.0]:
        r1, r2 = res[1.0][g][0], res[2.0][g][0]
        for i in np.flatnonzero(r1 > 1e-3 * r1.max()):
            assert 1.9 < r2[i] / r1[i] < 2.1, (g, i, r1[i], r2[i])
    # bounded by a free body under the asymmetric side force
    V = max(float(ds["airspeed"].max()) for ds in pairs[1.0])
    qS = 0.5 * vehicle.atmosphere.density_kg_m3 * V**2 * vehicle.aero_reference.area_m2
    P, _ = build_plant(vehicle, table, basis, PlantOptions(thrust_model=ThrustModel.PAPER,
                                                           mount_shapes=MountShapes.AXIS))
    bound = qS * odd0["cy"] * TRACK["duration_s"] ** 2 / P.inertia.M[1, 1]
    r_y = res[1.0]["X"][0][1]
    assert r_y <= bound, (r_y, bound)
    # and it is the table's: far above the rounding the symmetric inputs give
    assert r_y > 1e-6 * bound


# ---------------------------------------------------------------------------------------
# 2. convergence in the substeps and in Ts
# ---------------------------------------------------------------------------------------

def _groups(ds, every: int = 1) -> dict[str, np.ndarray]:
    """The quantities compared between refinements, at every ``every``-th sample."""
    X = ds["X"].values[::every]
    return {"position": X[:, :3], "euler": X[:, 3:6], "q": X[:, 6:],
            "thrust": _thrust(ds)[::every]}


@pytest.mark.parametrize("case,subs", [("ttc_paper_plant", (1, 2, 4, 8)),
                                       ("sec_lqr", (1, 2, 4))])
def test_substeps_converge_at_fourth_order(data, case, subs):
    """At a fixed Ts = 0.01 s the controller samples the same instants whatever the number of
    RK4 steps between them, so the differences between 1, 2, 4 and 8 substeps are the
    integrator's alone, and fall 2^4 = 16-fold per halving of the step (the thrust is held
    within a sample: the right-hand side is smooth there). Band 10-40: fourth order (a
    second-order error would fall 4-fold), with room for error cancellation in x, which
    the track's motion dominates. sec_lqr stops at 4 substeps: its constrained allocation's
    QP, active for the first 1.4 s, stops at a step of 5e-5 N, which 8 substeps' thrust
    differences would reach."""
    vehicle, table, basis = data
    opts, s = CASES[case]
    g = {n: _groups(simulate(vehicle, table, basis, CaseOptions.from_dict(
        {**TRACK, **opts, **_start(s, 1), "substeps": n})).to_xarray()) for n in subs}
    for key in g[1]:
        d = np.array([np.abs(g[m][key] - g[n][key]).max() for m, n in pairwise(subs)])
        scale = np.abs(g[subs[-1]][key]).max()
        assert d[-1] > 1e3 * np.finfo(float).eps * scale, (key, d)  # above rounding
        ratios = d[:-1] / d[1:]
        assert np.all((ratios > 10) & (ratios < 40)), (key, d, ratios)


def test_sampling_period_converges_at_first_order(data):
    """Halving Ts (0.01, 0.005, 0.0025 s) moves the sampled-data loop towards the continuous
    one at first order: a zero-order hold delays the control by Ts / 2 on average, so the
    differences between successive halvings, compared at the common instants, halve (band
    1.7-2.4) in position, attitude and the modes. The thrust's difference falls too, but is
    not yet asymptotic at Ts = 0.01 s: the yaw loop's K_D Ts = 0.2 is not small, and its fast
    start-up transient differs by more."""
    vehicle, table, basis = data
    opts, s = CASES["ttc_paper_plant"]
    Tss = (0.01, 0.005, 0.0025)
    g = {}
    for Ts in Tss:
        ds = simulate(vehicle, table, basis, CaseOptions.from_dict(
            {**TRACK, **opts, **_start(s, 1), "Ts_s": Ts})).to_xarray()
        assert ds.attrs["status"] == "ok" and not ds["saturated"].values.any()
        g[Ts] = _groups(ds, int(round(Tss[0] / Ts)))
    for key in g[Tss[0]]:
        d = np.array([np.abs(g[a][key] - g[b][key]).max() for a, b in pairwise(Tss)])
        ratio = d[0] / d[1]
        if key == "thrust":
            assert ratio > 1.7, (key, d)
        else:
            assert 1.7 < ratio < 2.4, (key, d, ratio)


@pytest.mark.xfail(strict=True, reason="sec_lqr's thrust does not converge in Ts: the "
                   "paper observer's modal estimate D is an O(Ts) artefact of its Euler step, "
                   "the pseudo-inverse of the deformed B amplifies it into kN, the constrained "
                   "allocation's QP takes over for a Ts-dependent time and hands back to the "
                   "pseudo-inverse with a jump of about 250 N in one sample")
def test_sampling_period_converges_with_the_constrained_allocation(data):
    """sec_lqr on the x track (no thrust at a limit) should converge in Ts like any sampled-
    data loop whose parts are continuous. Its states do (position, attitude and modes
    halve), its thrust does not: the differences between Ts = 0.01, 0.005, 0.0025 s are 259
    and 275 N. While the modes ring after the undeformed start, the observer's explicit
    Euler step leaves an O(Ts) estimate in D's modal rows (|D_q| = 0.41, 0.20, 0.10 at
    t = 0.1 s); F_c = B T - D then has a component outside the range of the deformed B,
    which its pseudo-inverse turns into 3.9, 2.2, 1.2 kN at t = 0.01 s (B's singular values
    span three decades), so the QP (row-weighted, warm-started) allocates instead, for
    1.42, 0.80, 0.21 s. When the pseudo-inverse is feasible again (f_cmd 503.5 -> 498.3 N)
    the applied thrust jumps to it by 242 N in one sample: the QP's solution at the
    boundary is not the pseudo-inverse's (weighted and unweighted least squares differ
    where F_c is outside the range of B)."""
    vehicle, table, basis = data
    opts, s = CASES["sec_lqr"]
    Tss = (0.01, 0.005, 0.0025)
    g = {Ts: _groups(simulate(vehicle, table, basis, CaseOptions.from_dict(
        {**TRACK, **opts, **_start(s, 1), "Ts_s": Ts})).to_xarray(), int(round(Tss[0] / Ts)))
        for Ts in Tss}
    d = [np.abs(g[a]["thrust"] - g[b]["thrust"]).max() for a, b in pairwise(Tss)]
    assert d[0] / d[1] > 1.5, d


# ---------------------------------------------------------------------------------------
# 3. computed torque on a rigid plant
# ---------------------------------------------------------------------------------------

LONGITUDINAL = (0, 2, 4)
"""The channels x, z, theta: what the thrust reaches without a side force."""


def _rigid_run(vehicle, table, basis, Ts: float):
    """Computed torque (SEC-with-pitch's rigid gains, so that every longitudinal channel has
    a gain) on the rigid plant (no modes; aerodynamics, gravity and buoyancy on), its model
    the plant itself (same object: the same mass, the same table, thrust model full), the
    paper's feedforward (every modelled force), no observer, pinv allocation, thrust limits
    out of the way (f_max 1 MN). Start on the x track, off it by 0.5 m ahead, 0.3 m up and
    20 mrad of pitch. Returns (time, error X_c - X, e_dot(0), K_P, K_D, saturated)."""
    P, _ = build_plant(vehicle, table, basis, PlantOptions(elastic=False))
    kp, kd = (g[:6] for g in GAINS[Controller.SEC_PITCH])
    case = CaseOptions.from_dict({**TRACK, "controller": "ttc", "KP": list(kp), "KD": list(kd),
                                  "model_thrust_model": "full", "Ts_s": Ts,
                                  "initial_offset_m": [0.5, 0.0, -0.3],
                                  "initial_rotation_rad": [0.0, 0.02, 0.0]})
    rc = resolve(case, 0)
    assert not rc.elastic_gains and str(rc.observer) == "none"
    strong = replace(vehicle, thrust_limits=replace(vehicle.thrust_limits, f_max_N=1e6))
    C = build_controller(P, strong, rc, np.zeros((vehicle.n_propellers, 2)))
    x0 = initial_state(rc, 0)
    r = drive(P, C, x0, Ts, rc.n_steps, 1, np.array([1e4, 1e3, 1e3, 1e6]), 1, 1)
    assert r.status == 0
    H = r.history
    e = H.X_ref - H.X_meas
    # X_dot(0) = [R v, T(Theta) omega]; the reference moves at 5 m/s along x
    Xd0 = np.r_[quat_to_R(x0[3:7]) @ x0[7:10], euler_rate_matrix(*H.X_meas[0, 3:5]) @ x0[10:13]]
    ed0 = np.r_[rc.reference_velocity_m_s, 0.0, 0.0, 0.0] - Xd0
    return (np.arange(e.shape[0]) * Ts, e, ed0, np.array(rc.KP), np.array(rc.KD),
            H.saturated)


def _continuous(e0, ed0, kp, kd, Ts, n):
    """e(k Ts) of e'' + kd e' + kp e = 0: the exact flow, matrix exponential per sample."""
    Phi = expm(np.array([[0.0, 1.0], [-kp, -kd]]) * Ts)
    s, out = np.array([e0, ed0]), np.empty(n)
    for k in range(n):
        out[k] = s[0]
        s = Phi @ s
    return out


def _sampled(e0, ed0, kp, kd, Ts, n):
    """e(k Ts) of the same PD law sampled with a zero-order hold: the acceleration
    -(kp e_k + kd e'_k) held over each sample."""
    e, ed, out = e0, ed0, np.empty(n)
    for k in range(n):
        out[k] = e
        a = -(kp * e + kd * ed)
        e, ed = e + Ts * ed + 0.5 * Ts**2 * a, ed + Ts * a
    return out


def test_rigid_plant_under_computed_torque_follows_the_error_dynamics(data):
    """On a rigid plant whose model the controller holds exactly, computed torque makes
    X'' = a_d, so each channel's error obeys e'' + K_D e' + K_P e = 0 with the case's own
    gains (the resolved K_P, K_D).

    Only x, z and theta are checked: B's Fy row is zero, so a demand with a side force is
    not realised, and roll and yaw need one (the centre of gravity is 1.9 m below the
    origin, so rolling about it moves the origin sideways; turning at 5 m/s needs a
    centripetal force): there the loop departs from the error dynamics by about 20 % (roll)
    and 4 % (yaw), independently of Ts. The start has no lateral error.

    The sampled loop differs from the continuous error dynamics by the hold: the measured
    errors are within 20 % of that difference from the sampled PD law (the forces the
    feedforward cancelled at the sample drift within it), the continuous solution is met
    to within 1.2 x the hold's own effect (at most 2 % of the largest error at Ts = 0.01 s),
    and the departure from it halves with Ts (band 1.8-2.2)."""
    vehicle, table, basis = data
    dev = {}
    for Ts in (0.01, 0.005, 0.0025):
        t, e, ed0, kp, kd, sat = _rigid_run(vehicle, table, basis, Ts)
        assert not sat.any()
        n = t.size
        for c in LONGITUDINAL:
            assert kp[c] > 0 and kd[c] > 0
            ec = _continuous(e[0, c], ed0[c], kp[c], kd[c], Ts, n)
            ez = _sampled(e[0, c], ed0[c], kp[c], kd[c], Ts, n)
            hold = np.abs(ez - ec).max()
            dev[Ts, c] = np.abs(e[:, c] - ec).max()
            assert np.abs(e[:, c] - ez).max() <= 0.2 * hold, (Ts, c)
            assert dev[Ts, c] <= 1.2 * hold, (Ts, c)
            assert dev[Ts, c] <= 0.02 * np.abs(e[:, c]).max(), (Ts, c)
    for c in LONGITUDINAL:
        for a, b in ((0.01, 0.005), (0.005, 0.0025)):
            assert 1.8 < dev[a, c] / dev[b, c] < 2.2, (c, dev[a, c], dev[b, c])
