"""The constrained MPC (pipeline.sim.mpc): its unconstrained first move against the LQR,
its compiled QP solver against Clarabel on problems of the real size, the constraints on
a run's applied signals, and degenerate input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.config import load_config
from pipeline.options import CaseOptions
from pipeline.sim import mpc
from pipeline.sim.simulate import prepare, run

from conftest import REPO

SEC_MPC = load_config(REPO / "config.yaml")["cases"]["sec_mpc"]
"""config.yaml's sec_mpc (its actuators those of sec_lqr_actuators)."""


@pytest.fixture(scope="module")
def setup(reference_data):
    m, table, basis = reference_data
    s = prepare(m, table, basis, CaseOptions.from_dict({**SEC_MPC, "duration_s": 30.0}))
    return m, table, basis, s


def _design(s, tau, horizon, Tm):
    M = s.ctrl.model
    return mpc.design(s.design, M.inertia.Minv, M.mounts.phi, tau, horizon, Tm)


@pytest.mark.parametrize("tau", [0.0, 0.25])
def test_unconstrained_first_move_is_the_discrete_lqr(setup, tau):
    """With no constraint active the condensed QP's first move -(H^-1 F)_0 is the discrete
    LQR's feedback of the same sampled problem (the terminal cost is its Riccati matrix:
    dynamic programming, any horizon). Measured agreement 1e-12 relative; cond(H) < 50, so
    1e-8 leaves four orders for other CPUs' rounding."""
    s = setup[3]
    for N in (1, 10):
        d = _design(s, tau, N, 0.1)
        Kd = d.Kd @ d.W.T
        assert np.linalg.norm(d.K0 + Kd) < 1e-8 * np.linalg.norm(Kd)


def test_unconstrained_mpc_tends_to_the_continuous_lqr(setup):
    """Without an actuator lag, the sampled problem (cost Q Tm, R Tm, zero-order hold)
    tends to the continuous one the LQR solves as Tm -> 0, to first order in Tm: the gap
    halves with Tm (measured 0.28 Tm relative on sec_mpc's residualised design, whose
    closed loop's fastest eigenvalue is 1.2 rad/s; 10.2 Tm on the full design's 26 rad/s:
    Tm |lambda| sets the scale)."""
    s = setup[3]
    d = s.design
    K0c = np.concatenate([-d.K[:, :-3], d.K[:, -3:]], axis=1)  # u = K0c [z - z_ref; int]
    gap = {}
    for Tm in (0.002, 0.001):
        K0 = _design(s, 0.0, 3, Tm).K0
        gap[Tm] = np.linalg.norm(K0 - K0c) / np.linalg.norm(K0c)
        assert gap[Tm] < 1.0 * Tm
    assert 0.4 < gap[0.001] / gap[0.002] < 0.6


def test_the_solver_on_an_inactive_problem_gives_the_unconstrained_move(setup):
    """A small error: the plan stays inside the discs and the compiled solver returns the
    unconstrained minimiser (to its stopping tolerance, 1e-9 N per iteration's step)."""
    s = setup[3]
    d = _design(s, 0.25, 10, 0.1)
    Tt = s.design.T_trim
    n_prop = Tt.size // 2
    st = np.zeros(d.F.shape[1])
    st[5] = 0.002  # rad of heading
    st[0] = 0.05   # m along x
    f = d.F @ st
    U, it = mpc.solve(d.H, f, d.L, np.zeros(f.size), Tt, 500.0, np.zeros(n_prop), np.inf,
                      d.start, n_prop, 100000, 1e-9)
    U_free = -np.linalg.solve(d.H, f)
    Tk = Tt + U_free.reshape(10, 2 * n_prop)
    assert np.hypot(Tk[:, :n_prop], Tk[:, n_prop:]).max() < 400.0  # inside every disc
    assert np.abs(U - U_free).max() < 1e-5 * np.abs(U_free).max()
    assert it < 1000


def _clarabel(H, f, Tt, f_max, mu0, half_step, N, n_prop):
    """The same QP by Clarabel: each (k, i)'s disc a second-order cone, its sector two
    half-planes."""
    import clarabel
    from scipy import sparse

    nv = f.size
    m = 2 * n_prop
    rows, b, cones = [], [], []
    lin_rows, lin_b = [], []
    for k in range(N):
        half = min((k + 1) * half_step, math.pi / 2) if np.isfinite(half_step) else None
        for i in range(n_prop):
            jx, jz = k * m + i, k * m + n_prop + i
            if half is not None:
                for ang, sgn in ((mu0[i] - half, 1.0), (mu0[i] + half, -1.0)):
                    # sgn (-sin a, cos a) . T >= 0: on the sector's side of the edge at a
                    a = sgn * np.array([-math.sin(ang), math.cos(ang)])
                    r = np.zeros(nv)
                    r[jx], r[jz] = -a[0], -a[1]
                    lin_rows.append(r)
                    lin_b.append(a[0] * Tt[i] + a[1] * Tt[n_prop + i])
            blk = np.zeros((3, nv))
            blk[1, jx] = -1.0
            blk[2, jz] = -1.0
            rows.append(blk)
            b.extend([f_max, Tt[i], Tt[n_prop + i]])
            cones.append(clarabel.SecondOrderConeT(3))
    A = np.vstack(([np.array(lin_rows)] if lin_rows else []) + rows)
    bb = np.array(lin_b + b)
    if lin_rows:
        cones = [clarabel.NonnegativeConeT(len(lin_rows))] + cones
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = 1e-11
    sol = clarabel.DefaultSolver(sparse.csc_matrix(np.triu(H)), f, sparse.csc_matrix(A), bb,
                                 cones, st).solve()
    assert str(sol.status) in ("Solved", "AlmostSolved"), sol.status
    return np.array(sol.x)


def _violation(U, Tt, f_max, mu0, half_step, N, n_prop):
    """The largest constraint violation of a plan (N): beyond the disc, outside the
    sector (the distance across its edge)."""
    m = 2 * n_prop
    worst = 0.0
    for k in range(N):
        half = min((k + 1) * half_step, math.pi / 2) if np.isfinite(half_step) else None
        for i in range(n_prop):
            T = np.array([Tt[i] + U[k * m + i], Tt[n_prop + i] + U[k * m + n_prop + i]])
            worst = max(worst, np.hypot(*T) - f_max)
            if half is not None:
                for ang, sgn in ((mu0[i] - half, 1.0), (mu0[i] + half, -1.0)):
                    a = sgn * np.array([-math.sin(ang), math.cos(ang)])
                    worst = max(worst, -(a @ T))
    return worst


@pytest.mark.parametrize("rate", [False, True], ids=["discs", "discs+sectors"])
def test_compiled_solver_matches_clarabel_on_problems_of_the_real_size(setup, rate):
    """Random error states of sec_mpc's QP (horizon 10, 6 propellers: 120 variables,
    60 discs, with the vectoring-rate sectors 120 half-planes more), large enough that
    many constraints are active: the objective within 1e-6 relative of Clarabel's, the
    plan's constraints within 1e-8 N."""
    s = setup[3]
    d = _design(s, 0.25, 10, 0.1)
    Tt = s.design.T_trim
    n_prop = Tt.size // 2
    rng = np.random.default_rng(20261224)
    half_step = math.radians(20.0) * 0.1 if rate else np.inf
    active = 0
    for _ in range(6):
        st = np.zeros(d.F.shape[1])
        st[:3] = rng.uniform(-5.0, 5.0, 3)       # m
        st[3:6] = rng.uniform(-0.1, 0.1, 3)      # rad
        n = (st.size - 3 - 2 * n_prop) // 2
        st[n:n + 3] = rng.uniform(-0.5, 0.5, 3)  # m/s
        st[-2 * n_prop:] = rng.uniform(-200.0, 200.0, 2 * n_prop)  # the actuators' thrust
        f = d.F @ st
        mu0 = rng.uniform(-math.pi, math.pi, n_prop)
        U, _ = mpc.solve(d.H, f, d.L, np.zeros(f.size), Tt, 500.0, mu0, half_step, d.start,
                         n_prop, 200000, 1e-12)
        Uc = _clarabel(d.H, f, Tt, 500.0, mu0, half_step, 10, n_prop)

        J, Jc = (0.5 * u @ d.H @ u + f @ u for u in (U, Uc))
        assert abs(J - Jc) <= 1e-6 * abs(Jc)
        assert _violation(U, Tt, 500.0, mu0, half_step, 10, n_prop) < 1e-8
        assert _violation(Uc, Tt, 500.0, mu0, half_step, 10, n_prop) < 1e-6
        Tk = (Tt + U.reshape(10, 2 * n_prop)).reshape(10, 2, n_prop)
        active += int(np.sum(np.hypot(Tk[:, 0], Tk[:, 1]) > 500.0 * (1 - 1e-6)))
    assert active > 0  # the problems did reach the discs


def test_constraints_hold_on_the_applied_signals_of_a_run(setup):
    """sec_mpc for 30 s: every command inside its disc, every move of a commanded angle
    within the vectoring rate from the actuator's angle (the QP's sector), and the applied
    thrust (after the actuators) never beyond f_max nor turning faster than 20 deg/s."""
    s = setup[3]
    r = run(s, 1)
    assert r.status == 0
    H = r.history
    n_prop = H.T_cmd.shape[1] // 2
    k = np.arange(r.last + 1)
    Tc = H.T_cmd[k]
    Ta = H.T_applied[k]
    fc = np.hypot(Tc[:, :n_prop], Tc[:, n_prop:])
    fa = np.hypot(Ta[:, :n_prop], Ta[:, n_prop:])
    assert fc.max() <= 500.0 * (1 + 1e-12)
    assert fa.max() <= 500.0 * (1 + 1e-12)
    assert fc.max() > 100.0  # the start's transient does ask for thrust
    rate = math.radians(20.0)
    mu_a = np.arctan2(Ta[:, n_prop:], Ta[:, :n_prop])
    turn = np.abs((np.diff(mu_a, axis=0) + np.pi) % (2 * np.pi) - np.pi)
    both = (fa[1:] > 1e-3) & (fa[:-1] > 1e-3)
    both[0] = False  # t = 0: the actuators start at the first command
    assert turn[both].max() <= rate * 0.01 * (1 + 1e-9)
    # the MPC's own command at each new plan (every 10 samples) against the actuator's
    # angle the plan started from (the previous sample's applied thrust)
    mu_c = np.arctan2(Tc[:, n_prop:], Tc[:, :n_prop])
    for j in range(10, r.last + 1, 10):
        on = (fc[j] > 1.0) & (fa[j - 1] > 1e-3)
        d = np.abs((mu_c[j] - mu_a[j - 1] + np.pi) % (2 * np.pi) - np.pi)
        assert np.all(d[on] <= rate * 0.1 * (1 + 1e-9))
    assert H.saturated[k].max() == 0.0  # nothing for the saturation to clip


def test_zero_error_keeps_the_trim_and_a_degenerate_disc_does_not_crash(setup):
    """f = 0 (no error, no disturbance): the trim itself is the plan (u = 0 is feasible and
    the QP's minimiser). f_max = 0 (no thrust at all can be given): the only feasible plan,
    zero thrust, finite, no exception."""
    s = setup[3]
    d = _design(s, 0.25, 10, 0.1)
    Tt = s.design.T_trim
    n_prop = Tt.size // 2
    U, it = mpc.solve(d.H, np.zeros(d.H.shape[0]), d.L, np.zeros(d.H.shape[0]), Tt, 500.0,
                      np.zeros(n_prop), np.inf, d.start, n_prop, 1000, 1e-9)
    assert np.abs(U).max() == 0.0 and it == 1
    f = d.F @ np.ones(d.F.shape[1])
    U, _ = mpc.solve(d.H, f, d.L, np.zeros(f.size), Tt, 0.0, np.zeros(n_prop), np.inf,
                     d.start, n_prop, 1000, 1e-9)
    assert np.all(np.isfinite(U))
    assert np.abs(Tt + U.reshape(10, 2 * n_prop)).max() < 1e-12


def test_a_nan_state_stops_the_case_with_a_status(setup):
    """A NaN in the state the controller measures: the case ends flagged at its first
    sample (a numerical-failure status), nothing raises."""
    from pipeline.sim.loop import NUMERICAL

    s = setup[3]
    x0 = s.x0.copy()
    x0[8] = np.nan
    s2 = type(s)(**{**s.__dict__, "x0": x0})
    r = run(s2, 0)
    assert r.status in NUMERICAL and r.last == -1


def test_a_state_without_a_plan_gives_a_non_finite_command(setup):
    """The controller's state sized for another law (no plan): the MPC commands NaN, which
    the loop turns into a status (pipeline.sim.loop.control_failure), never a read out of
    bounds."""
    from pipeline.sim.control import control_step
    from pipeline.sim.scratch import alloc_scratch, control_scratch, controller_state

    s = setup[3]
    nq = s.plant.structure.K.shape[0]
    n_prop = s.plant.mounts.r.shape[0]
    state = controller_state(np.zeros(3 * (6 + nq)), nq, n_prop, 0)
    out = control_step(s.ctrl, 0.0, s.x0, state, control_scratch(nq, n_prop),
                       alloc_scratch(nq, n_prop))
    assert np.all(np.isnan(out.Tcmd))


def test_the_linear_analysis_sees_the_unconstrained_mpc_as_its_lti_law(reference_data):
    """At the trim no constraint is active: the analysis's central differences of one
    controller sample give the MPC's first-move gain K0 = -(H^-1 F)_0 of its own QP (the
    integral advanced by Ts e before the move, as in the loop: the position columns carry
    -Ts times the integral's). FD steps 1e-6 on a map linear to the solver's 1e-11 N:
    1e-5 relative leaves room for rounding."""
    from pipeline.analysis.model import _initial_c, controller_jacobians, operating_point

    m, table, basis = reference_data
    case = CaseOptions.from_dict({"controller": "mpc", "observer": False})
    op = operating_point(m, table, basis, case, 5.0, "redesign", {})
    n2 = 2 * (6 + op.nq)
    e = np.zeros(n2)
    c = _initial_c(op, e)
    assert c.size == 3  # the integral only (no observer, no lag)
    Kx, Kc, _, _ = controller_jacobians(op, e, c, 1e-6)
    P = op.ctrl.mpc
    K0 = -np.linalg.solve(P.H[0], P.F[0])[:2 * op.n_prop]
    Kx0 = K0[:, :n2].copy()
    Kx0[:, :3] -= op.Ts * K0[:, n2:n2 + 3]
    assert np.linalg.norm(Kx - Kx0) < 1e-5 * np.linalg.norm(Kx0)
    assert np.linalg.norm(Kc - K0[:, n2:n2 + 3]) < 1e-5 * np.linalg.norm(K0[:, n2:n2 + 3])


# ------------------------------------------------- the residualised prediction and the lag
@pytest.mark.parametrize("scale", [1.0, 1e-160, 1e160])
def test_the_lag_acts_along_each_propellers_trim_thrust(scale):
    """lag_projection: per propeller the orthogonal projection onto its trim thrust's
    direction (symmetric, idempotent, rank one, the trim passes, its square is
    annihilated); an idle propeller (below LAG_IDLE_N) lags in both components. Exact
    algebra at any scale a trim can have: the idle rule at 1e-160, no overflow at 1e160."""
    rng = np.random.default_rng(5)
    n_prop = 4
    Tt = rng.normal(size=2 * n_prop) * 200.0 * scale
    Tt[[1, n_prop + 1]] = 0.0  # propeller 1 idle at the trim
    P = mpc.lag_projection(Tt)
    assert np.all(np.isfinite(P))
    assert np.allclose(P, P.T, atol=1e-15) and np.allclose(P @ P, P, atol=1e-12)
    for i in range(n_prop):
        ix = [i, n_prop + i]
        block = P[np.ix_(ix, ix)]
        t = Tt[ix]
        if np.hypot(*t) < mpc.LAG_IDLE_N:
            assert np.array_equal(block, np.eye(2))
            continue
        assert np.linalg.matrix_rank(block) == 1
        c = t / np.hypot(*t)
        assert np.allclose(block @ c, c, atol=1e-12)
        assert np.allclose(block @ np.array([-c[1], c[0]]), 0.0, atol=1e-12)
    off = P.copy()  # no coupling between propellers
    for i in range(n_prop):
        ix = [i, n_prop + i]
        off[np.ix_(ix, ix)] = 0.0
    assert np.all(off == 0.0)


def test_the_residualized_prediction_gives_the_modes_no_gain(setup):
    """sec_mpc predicts on the residualised rigid model (config.yaml): the plan's gains on
    the modal displacements and rates are exactly zero, as the residualised LQR's are,
    and without the lag in the prediction the plan's state has no lag components."""
    s = setup[3]
    n = s.design.A.shape[0] // 2
    nq = n - 6
    assert s.design.design_model == "residualized" and nq > 0
    modal = np.r_[6:n, n + 6:2 * n]
    P = s.ctrl.mpc
    assert P.lag == 0 and P.F.shape[2] == 2 * n + 3
    K0 = -np.linalg.solve(P.H[0], P.F[0])[:s.design.T_trim.size]
    assert np.all(K0[:, modal] == 0.0) and np.abs(K0).max() > 0.0
    assert np.all(P.F[:, :, modal] == 0.0)
    # with the lag predicted (along the trim thrust), still blind to the modes
    d = _design(s, 0.25, 10, 0.1)
    assert d.lag_s == 0.25 and d.F.shape[1] == 2 * n + 3 + s.design.T_trim.size
    assert np.all(d.K0[:, modal] == 0.0)


def test_prediction_lag_is_the_option_that_adds_the_lag_states(reference_data):
    """mpc.prediction_lag true (the default) puts the actuators' lag in the plan's state
    (the loop feeds it the actuators' thrust: lag 1); false leaves it out."""
    m, table, basis = reference_data
    size = {}
    for lag in (True, False):
        case = {**SEC_MPC, "duration_s": 1.0, "mpc": {"prediction_lag": lag}}
        s = prepare(m, table, basis, CaseOptions.from_dict(case))
        size[lag] = (s.ctrl.mpc.lag, s.ctrl.mpc.F.shape[2])
    n_prop = s.design.T_trim.size // 2
    assert size[True][0] == 1 and size[False][0] == 0
    assert size[True][1] - size[False][1] == 2 * n_prop


def _assert_within_limits(r) -> float:
    """The applied thrust of a run (SimulationResult.inputs) in every sample inside the
    500 N disc and turning at most 20 deg/s (Ts 0.01 s); returns the largest turn per
    sample (rad)."""
    n_prop = r.inputs.shape[1] // 2
    f = np.hypot(r.inputs[:, :n_prop], r.inputs[:, n_prop:])
    assert f.max() <= 500.0 * (1 + 1e-12)
    mu = np.arctan2(r.inputs[:, n_prop:], r.inputs[:, :n_prop])
    turn = np.abs((np.diff(mu, axis=0) + np.pi) % (2 * np.pi) - np.pi)
    both = (f[1:] > 1e-3) & (f[:-1] > 1e-3)
    both[0] = False  # t = 0: the actuators start at the first command
    assert turn[both].max() <= math.radians(20.0) * 0.01 * (1 + 1e-9)
    return float(turn[both].max())


@pytest.mark.parametrize("start", [{"initial_rotation_rad": [0.0, 0.0, math.radians(2.0)]},
                                   {"initial_offset_m": [0.0, 1.0, 0.0]}],
                         ids=["heading 2 deg", "lateral 1 m"])
def test_sec_mpc_recovers_the_starts_that_lost_sec_lqr(reference_data, start):
    """The two starts of issue 24 from which sec_lqr loses the reference's track (500 m):
    sec_mpc, with the actuators' 20 deg/s and 0.25 s lag, is back on it, below the region
    of attraction's 1 m over the last 100 s, and never saturated (the plan keeps inside
    the discs)."""
    m, table, basis = reference_data
    from pipeline.sim.simulate import simulate

    r = simulate(m, table, basis, CaseOptions.from_dict({**SEC_MPC, "duration_s": 300.0,
                                                         **start}))
    assert r.status == "ok"
    assert r.metrics["rms_position_error_last100s_m"] < 1.0
    assert r.metrics["saturation_fraction"] == 0.0
    _assert_within_limits(r)


def test_the_limits_hold_in_every_sample_of_the_boxs_worst_starts(reference_data):
    """The region of attraction keeps no histories, so the limits are checked here on the
    box's starts (config.yaml's box and seed, the stage's draw) that ask the most of the
    actuators: the four with the largest heading and lateral offsets, 60 s each (the
    transient: the plan's work is done by then). Applied thrust inside the disc and
    turning at most 20 deg/s in every sample."""
    from pipeline.roa import draw_starts, roa_options, start_case
    from pipeline.sim.simulate import simulate

    m, table, basis = reference_data
    o = roa_options(load_config(REPO / "config.yaml")["roa"])
    starts = draw_starts(o.box, 64, o.seed)
    hard = (starts["heading_offset_deg"].abs() / 5.0 + starts["lateral_offset_m"].abs() / 5.0)
    for _, st in starts.loc[hard.nlargest(4).index].iterrows():
        r = simulate(m, table, basis, start_case(CaseOptions.from_dict(SEC_MPC), st, 60.0))
        assert r.status == "ok"
        assert _assert_within_limits(r) > 0.5 * math.radians(20.0) * 0.01  # servos worked
