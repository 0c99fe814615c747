"""The sampled-data loop: observer convergence, agreement with solve_ivp, divergence handling."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_plant import artifacts  # noqa: F401  (module fixture)

from pipeline.sim.control import control_step
from pipeline.sim.loop import run_loop
from pipeline.sim.model import GAINS, PlantOptions, build_controller, build_plant
from pipeline.sim.plant import rhs
from pipeline.sim.rigid import euler_to_quat
from pipeline.sim.simulate import CaseOptions, simulate

PSI = np.arctan2(4.0, 3.0)


def _x0(P):
    x = np.zeros(13 + 2 * P.nq)
    x[:3] = (5.0, 7.0, 0.0)
    x[3:7] = euler_to_quat(0.0, 0.0, PSI)
    x[7] = 5.0
    return x


def _ctrl(P, m, mode=1, preset="sec", lam=1.0, observer=True, trim=None, deformed=True):
    kp, kd = GAINS[preset]
    return build_controller(P, m, mode, kp, kd, lam, deformed, observer, "paper", (5, 7, 0),
                            (3, 4, 0), PSI, np.zeros((6, 2)) if trim is None else trim)


@pytest.mark.parametrize("lam", [1.0, 3.0])
def test_observer_converges_to_a_constant_fault_at_the_rate_lambda(artifacts, lam):  # noqa: F811
    m, table, basis = artifacts
    fault = np.array([80.0, -40.0, 120.0, 300.0, -900.0, 500.0, 0.0, 0.0, 0.0, 0.0])
    P, _ = build_plant(m, table, basis, PlantOptions(fault=tuple(fault)))
    trim = np.zeros((6, 2))
    trim[:, 0] = 10.0
    C = _ctrl(P, m, mode=0, lam=lam, trim=trim)  # open loop: the thrust does not react
    out = run_loop(P, C, _x0(P), 0.01, 600, 1, np.array([1e4, 1e3, 1e3, 1e6]))
    D, status = out[7], out[13]
    assert status == 0
    t = np.arange(601) * 0.01
    for tk in (0.5, 1.0, 2.0, 5.0):
        k = int(round(tk / 0.01))
        want = fault * (1 - np.exp(-lam * tk))
        np.testing.assert_allclose(D[k, :6], want[:6], rtol=0.03, atol=1e-3 * np.abs(fault).max())
    assert t[-1] == pytest.approx(6.0)


def test_eso_follows_a_fault_at_the_first_modal_frequency_the_paper_observer_does_not(
        artifacts):  # noqa: F811
    m, table, basis = artifacts
    w = float(basis["omega_rad_s"].values.min())  # first bending mode, rad/s
    fault = np.array([0.0, 0.0, 200.0, 0.0, 2000.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    P, _ = build_plant(m, table, basis, PlantOptions(fault=tuple(fault), fault_omega_rad_s=w))
    trim = np.zeros((6, 2))
    trim[:, 0] = 10.0
    kp, kd = GAINS["sec"]
    errs = {}
    for name, eso in (("paper", False), ("eso", True)):
        C = build_controller(P, m, 0, kp, kd, 1.0, True, True, "paper", (5, 7, 0), (3, 4, 0),
                             PSI, trim, eso=eso, eso_bandwidth=40.0)
        D = run_loop(P, C, _x0(P), 0.01, 2000, 1, np.array([1e4, 1e3, 1e3, 1e6]))[7]
        t = np.arange(2001) * 0.01
        true = fault[None, :] * np.cos(w * t)[:, None]
        late = t > 5.0
        errs[name] = np.sqrt(np.mean((D[late, 4] - true[late, 4]) ** 2)) / (fault[4] / np.sqrt(2))
    # first-order lag at omega = 4.6 rad/s with Lambda = 1: |error| ~ 0.98 of the fault RMS
    assert errs["paper"] > 0.5
    assert errs["eso"] < 0.06  # ramp-model ESO: error ~ 3 (omega / bandwidth)^2


def test_sampled_loop_matches_tight_solve_ivp_of_the_same_loop(artifacts):  # noqa: F811
    """The RK4 loop against the same sampled controller with DOP853 between samples (TTC,
    5 s from the on-track start), and convergence of the error under refinement."""
    m, table, basis = artifacts
    P, _ = build_plant(m, table, basis, PlantOptions())
    C = _ctrl(P, m, preset="ttc", observer=False, deformed=False)
    x0 = _x0(P)
    n, Ts = 500, 0.01
    bounds = np.array([1e4, 1e3, 1e3, 1e6])
    x, xi = x0.copy(), np.zeros(6 + P.nq)
    for k in range(n):
        t = k * Ts
        tv = control_step(P, C, t, x, xi)[1]
        sol = solve_ivp(lambda tt, y, tv=tv: rhs(P, tt, y, tv), (t, t + Ts), x, method="DOP853",
                        rtol=1e-11, atol=1e-12)
        x = sol.y[:, -1]
        x[3:7] /= np.linalg.norm(x[3:7])
    ref = x
    errs = []
    for sub in (1, 4):
        got = run_loop(P, C, x0, Ts, n, sub, bounds)[0][n]
        errs.append(np.abs(got - ref).max())
        # stated tolerance: 10 um in position, 2e-4 in velocities, rates and modal states
        np.testing.assert_allclose(got[:3], ref[:3], atol=1e-5)
        np.testing.assert_allclose(got[7:], ref[7:], atol=2e-4)
    assert errs[1] < errs[0] / 10  # RK4: refining the step 4x cuts the error 256x in theory


def test_diverging_case_is_cut_and_flagged_without_nan(artifacts):  # noqa: F811
    m, table, basis = artifacts
    case = CaseOptions(controller="ttc", duration_s=200.0, initial="rest")
    ds = simulate(m, table, basis, case, name="rest_ttc")
    assert ds.attrs["completed"] == 0
    assert "stopped_at_s" in ds.attrs and ds.attrs["stopped_at_s"] < 200.0
    assert "at t =" in ds.attrs["stop_reason"]
    for v in ds.data_vars.values():
        assert np.isfinite(v.values).all()
    assert float(ds.time[-1]) < 200.0


GUST = {"type": "gust", "start_s": 0.5, "amplitude_m_s": 2.0, "azimuth_deg": 60.0,
        "length_m": 20.0}


@pytest.mark.parametrize("opts", [
    {"controller": "lqr", "allocation": "constrained", "feedforward": "keep_restoring",
     "wind": GUST},
    {"controller": "sec_pitch", "allocation": "constrained", "feedforward": "keep_restoring",
     "observer_type": "eso", "thrust_model": "full", "wind": GUST},
    {"controller": "sec"},
    {"controller": "ttc", "allocation": "prioritized"},
    {"controller": "lqr", "allocation": "constrained", "feedforward": "keep_restoring",
     "initial": "rest", "guidance": {"type": "line_of_sight"}},
], ids=["lqr_gust", "sec_pitch_eso_full", "sec", "ttc_prioritized", "lqr_guided_rest"])
def test_compiled_loop_equals_the_public_steps(artifacts, opts):  # noqa: F811
    """The loop's kernel reuses one workspace for everything, hands the observer's model
    forces to the first RK4 stage and leaves the allocations that allocate to its caller
    (resuming the sample after them). Stepping the same case with the public functions,
    each on a fresh workspace (control_step_warm, observer_update, rk4_step), gives the
    same trajectory and thrust: no scratch array is shared by mistake. Each step starts
    from the loop's own state, so the comparison holds sample by sample to rounding
    (1e-12 relative) even for a saturated, chaotic case, and does not depend on two
    compiled functions giving the same last bits on this CPU (issue 14 §5)."""
    from pipeline.sim.control import control_step_warm, observer_init, observer_update
    from pipeline.sim.plant import rk4_step
    from pipeline.sim.simulate import prepare

    m, table, basis = artifacts
    case = CaseOptions.from_dict({"duration_s": 2.0, **opts})
    s = prepare(m, table, basis, case, {})
    P, C, Ts = s.P, s.C, case.Ts_s
    out = run_loop(P, C, s.x0, Ts, s.n_steps, 1, s.bounds)
    X, Tsat, last = out[0], out[4], out[14]
    assert last == s.n_steps
    x, xi = s.x0.copy(), observer_init(P, C, s.x0)
    V, tv = np.eye(6 + P.nq), np.zeros((6, 2))
    saturated = 0
    for k in range(s.n_steps):
        t = k * Ts
        np.testing.assert_allclose(X[k], x, rtol=1e-12, atol=1e-12, err_msg=str(k))
        x = X[k].copy()  # the loop's state: one step's difference, never a chaotic growth
        _, tv, sat, _, B, _, _, _, V = control_step_warm(P, C, t, x, xi, V, tv)
        saturated += sat.any()
        np.testing.assert_allclose(Tsat[k], np.r_[tv[:, 0], tv[:, 1]], rtol=1e-9,
                                   atol=1e-9 * 500, err_msg=str(k))
        tv = Tsat[k].reshape(2, -1).T.copy()
        xi = observer_update(P, C, t, x, xi, B, tv, Ts)
        x = rk4_step(P, t, x, tv, Ts)
    if opts["controller"] == "sec":
        assert saturated > 0  # the paper's SEC saturates: the clipping path is covered
