"""The linear closed-loop analysis (issue 18): the linearisation against the nonlinear plant
and loop, a textbook loop through the same code path, the LQR's stability at its design
speeds, the artifact and the prediction measures."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from pipeline.analysis import linear as lin
from pipeline.analysis import model as mdl
from pipeline.analysis.case import analyse_case
from pipeline.analysis.predictions import dominant_frequency, envelope_growth, linear_prediction
from pipeline.options import AnalysisOptions, CaseOptions
from pipeline.sim import lqr
from pipeline.sim.loop import drive
from pipeline.sim.observer import observer_init

SEC_LQR = {"controller": "lqr", "allocation": "constrained", "feedforward": "keep_restoring"}


@pytest.fixture(scope="module")
def data(reference_data):
    return reference_data


@pytest.fixture(scope="module")
def sec_lqr(data):
    """The designed-gains case at 5 m/s, linearised."""
    vehicle, table, basis = data
    op = mdl.operating_point(vehicle, table, basis, CaseOptions.from_dict(SEC_LQR), 5.0,
                             "redesign", {})
    return op, mdl.linearize(op)


def test_plant_jacobians_match_the_nonlinear_rhs(sec_lqr):
    """A and B predict the change of the right-hand side to second order (one-sided: the
    mismatch halves with the step; symmetric: it is at rounding), Bw the change under a
    small gust, and A, B agree with the LQR design's own linearisation (pipeline.sim.lqr).
    The random direction leaves out the sway and heave velocities: the plant's centre of
    pressure is 0/0 at zero lift and side force (pipeline.analysis.model.GUST_STEP_M_S), a
    cone in (v, w) that no linear map follows in every direction at once."""
    op, lm = sec_lqr
    x = op.x_trim
    u = op.T_trim
    A, B, Bw = mdl.plant_jacobians(op, x, u, 1e-6)
    z = lqr.state_of(op.plant, x)
    rng = np.random.default_rng(1)
    n, nq = z.size, op.nq
    scale = np.concatenate([[1e-2] * 3, [1e-3] * 3, [1e-3] * nq, [1e-3] * 6, [1e-3] * nq])
    dz = rng.standard_normal(n) * scale
    dz[6 + nq + 1:6 + nq + 3] = 0.0
    du = rng.standard_normal(u.size) * 1.0
    f0 = mdl.zdot(op.plant, nq, z, u, x)
    one, sym = {}, {}
    for s in (1.0, 0.5, 0.25):
        lin_ = s * (A @ dz + B @ du)
        fp = mdl.zdot(op.plant, nq, z + s * dz, u + s * du, x)
        fm = mdl.zdot(op.plant, nq, z - s * dz, u - s * du, x)
        one[s] = np.linalg.norm(fp - f0 - lin_) / np.linalg.norm(lin_)
        sym[s] = np.linalg.norm((fp - fm) / 2 - lin_) / np.linalg.norm(lin_)
    assert one[1.0] < 1e-2
    assert one[0.5] < 0.6 * one[1.0] and one[0.25] < 0.6 * one[0.5]
    assert max(sym.values()) < 1e-4
    for j in range(3):  # a 0.02 m/s gust along each inertial axis
        w = np.zeros(3)
        w[j] = 0.02
        d = (mdl.zdot(op.plant, nq, z, u, x, w) - mdl.zdot(op.plant, nq, z, u, x, -w)) / 2
        assert np.linalg.norm(d - Bw @ w) < 0.05 * np.linalg.norm(d)
    A2, B2, _, _ = lqr.linearize(op.plant, 5.0, op.psi)
    assert np.linalg.norm(A - A2) <= 1e-5 * np.linalg.norm(A)
    assert np.linalg.norm(B - B2) <= 1e-5 * np.linalg.norm(B)
    # the assembled loop (ZOH plant) against the Jacobian of the nonlinear one-sample map
    Acl = lm.loop.closed_loop()
    assert np.linalg.norm(lm.J_map - Acl) <= 1e-4 * np.linalg.norm(Acl)


GROUPS = {"position": slice(0, 3), "attitude": slice(3, 6), "modes": slice(6, 10),
          "velocity": slice(10, 13), "rates": slice(13, 16), "modal rates": slice(16, 20)}


def _perturbation(op, lm, scale, steps, simulate):
    """(nonlinear, linear) evolution of a start moved by scale x (1 mm in position, 1 mrad
    in attitude, 1e-3 m kg^1/2 in q1z) from the operating point: the difference between the
    perturbed and the unperturbed nonlinear runs, and the discrete linear closed loop."""
    n = 2 * (6 + op.nq)
    dz = np.zeros(n)
    dz[:3] = 1e-3 * scale
    dz[3:6] = 1e-3 * scale
    dz[6 + op.modes.index("q1z")] = 1e-3 * scale
    P = mdl.track_rotation(op, n)
    runs = [simulate(d) for d in (np.zeros(n), dz)]
    d_nl = (runs[1] - runs[0]) @ P.T
    d_nl[:, 5] = (d_nl[:, 5] + math.pi) % (2 * math.pi) - math.pi
    Acl = lm.loop.closed_loop()
    w = np.concatenate([P @ dz, np.zeros(lm.loop.nc)])
    d_lin = np.empty_like(d_nl)
    for k in range(steps + 1):
        d_lin[k] = w[:n]
        w = Acl @ w
    return d_nl, d_lin


def _group_errors(d_nl, d_lin) -> dict:
    """max over time of |nonlinear - linear| over each group of states, relative to the
    group's peak linear response."""
    return {g: float(np.abs(d_nl[:, s] - d_lin[:, s]).max() / np.abs(d_lin[:, s]).max())
            for g, s in GROUPS.items()}


def test_small_perturbation_evolves_as_the_linear_model_predicts(sec_lqr):
    """sec_lqr at 5 m/s, the start moved by 1 mm, 1 mrad and 1e-3 m kg^1/2 of q1z: over 20 s
    the difference between the perturbed and the unperturbed runs of the simulation's
    compiled loop (pipeline.sim.loop.drive, observer and integral starting from zero)
    follows the discrete linear closed loop to within 10 % of each group's peak response
    (positions, attitude, modes, velocities, rates, modal rates)."""
    op, lm = sec_lqr
    steps = 2000
    z_eq = lqr.state_of(op.plant, op.x_trim) + lm.eq.e
    z_eq[:3] = op.p0 + lm.eq.e[:3]  # the operating point at t = 0
    bounds = np.array([2000.0, 100.0, 10.0, 1e4])
    M = op.ctrl.model.inertia.M
    xi0 = observer_init(op.ctrl.observer, M, lqr._z_to_x(op.nq, z_eq, op.x_trim))

    def simulate(dz):
        x0 = lqr._z_to_x(op.nq, z_eq + dz, op.x_trim)
        # only displacements are perturbed: the observer starts the same (D = 0)
        assert np.allclose(observer_init(op.ctrl.observer, M, x0), xi0)
        r = drive(op.plant, op.ctrl, x0, op.Ts, steps, op.n_sub, bounds, 1, 1)
        assert r.status == 0
        return np.array([lqr.state_of(op.plant, xk) for xk in r.history.X])

    err = _group_errors(*_perturbation(op, lm, 1.0, steps, simulate))
    assert max(err.values()) < 0.10, err


def test_without_aerodynamics_the_perturbation_converges_to_the_linear_model(data):
    """The same loop with the aerodynamics off, from the exact operating point (the loop's
    one-sample map, pipeline.analysis.model.loop_map: the simulation's compiled controller,
    observer and RK4 step): within 3 % in every group but the along-track position and
    speed, whose small linear response meets the second-order geometry of the lateral
    motion, and the mismatch falls tenfold with the perturbation (a smooth system). With
    the aerodynamics on it does not (previous test): the plant's centre of pressure is 0/0
    at zero lift and side force and the fitted table has a cusp at zero sideslip, so part
    of the mismatch is of first order at any amplitude."""
    vehicle, table, basis = data
    op = mdl.operating_point(vehicle, table, basis, CaseOptions.from_dict(SEC_LQR), 5.0,
                             "redesign", {})
    plant = op.plant._replace(aero=op.plant.aero._replace(on=0))
    op.plant = plant
    op.ctrl = op.ctrl._replace(model=plant)
    lm = mdl.linearize(op)
    steps = 1500

    def simulate(dz):
        e, c = lm.eq.e + dz, lm.eq.c.copy()
        out = []
        for _ in range(steps + 1):
            out.append(e.copy())
            e, c = mdl.loop_map(op, e, c)
        return np.array(out)

    err = {s: _group_errors(*_perturbation(op, lm, s, steps, simulate)) for s in (1.0, 0.1)}
    assert max(v for g, v in err[1.0].items() if g not in ("position", "velocity")) < 0.03
    assert max(err[0.1].values()) < 0.2 * max(err[1.0].values())


def _prony(y: np.ndarray, Ts: float) -> complex:
    """The continuous eigenvalue s (1/s) of a sampled damped oscillation y_k: the
    least-squares y_{k+2} = a1 y_{k+1} + a2 y_k, whose roots are exp(s Ts) (exact for one
    mode; no initial guess, so nothing of the prediction enters the fit)."""
    a = np.linalg.lstsq(np.column_stack([y[1:-1], y[:-2]]), y[2:], rcond=None)[0]
    z = np.roots([1.0, -a[0], -a[1]]).astype(complex)
    sz = np.log(z) / Ts
    return complex(sz[np.argmax(sz.imag)])


# (label, channel (track-frame error state), duration s, relative tolerance of the decay
# rate, of the frequency). Measured 2026-12-24 at a start amplitude of 1e-4 (the fit of
# the simulated response against the analysis): q2z 3.4e-5 and 3.5e-5, all of it the
# RK4 step against the linear model's exact ZOH (|s Ts|^4 / 120 = 4.6e-5 at
# |s| = 27.3 1/s, Ts = 0.01 s, one substep: policy 3); y (the dominant oscillation,
# 25 s period) 1.4e-4 and 1.1e-3, the nonlinearity (first order in the amplitude: 2.1e-3
# and 2.7e-3 at 1e-3). Each tolerance is about three times its measured value (rounding
# differences between CPUs are ~1e-12 of these, far below).
MODE_CHECKS = {"q2z": (9, 0.6, 1.5e-4, 1.5e-4), "y": (1, 50.0, 5e-4, 4e-3)}


def test_the_analysis_predicts_the_simulated_decay_and_frequency(data, sec_lqr):
    """The analysis stage's predictions (analyse_case, linear_prediction: what
    predictions.parquet reports) against the nonlinear simulation of the same case:
    sec_lqr at 5 m/s started from its operating point moved by 1e-4 along the real part
    of one closed-loop mode (plant and controller states), run through the loop's
    one-sample map (the compiled controller and RK4 step, pipeline.analysis.model
    .loop_map), less the unperturbed run. The decay rate and frequency fitted to that
    response's channel (:func:`_prony`) are those the analysis predicts: the dominant
    oscillation (linear_dominant_frequency_hz, linear_dominant_damping: the cross-track
    mode) and the second vertical bending mode (its growth_rate and eigen_frequency)."""
    vehicle, table, basis = data
    op, lm = sec_lqr
    a = analyse_case(vehicle, table, basis, "sec_lqr", SEC_LQR,
                     AnalysisOptions(speeds_m_s=(5.0,), frequencies=20))
    row = linear_prediction(a)
    k = list(a["speed"].values).index(5.0)
    labels = a["eigen_label"].values[k].astype(str)
    assert row["linear_dominant_label"] == "y"
    f, zeta = row["linear_dominant_frequency_hz"], row["linear_dominant_damping"]
    w_n = 2 * math.pi * f / math.sqrt(1.0 - zeta**2)
    j2 = int(np.flatnonzero(labels == "q2z")[0])
    predicted = {"y": complex(-zeta * w_n, 2 * math.pi * f),
                 "q2z": complex(a["growth_rate"].values[k][j2],
                                2 * math.pi * a["eigen_frequency"].values[k][j2])}
    Acl = lm.loop.closed_loop()
    lam, V = np.linalg.eig(Acl)
    s_all = np.log(lam) / op.Ts
    n = lm.eq.e.size
    P = mdl.track_rotation(op, n)

    def response(d0, steps, ch):
        e, c = lm.eq.e + P.T @ d0[:n], lm.eq.c + d0[n:]
        y = np.empty(steps)
        for i in range(steps):
            y[i] = (P @ (e - lm.eq.e))[ch]
            e, c = mdl.loop_map(op, e, c)
        return y

    for label, (ch, duration, tol_decay, tol_freq) in MODE_CHECKS.items():
        s_pred = predicted[label]
        j = int(np.argmin(np.abs(s_all - s_pred)))  # its eigenvector: the start only
        steps = int(round(duration / op.Ts))
        d0 = np.real(V[:, j] / V[ch, j] * 1e-4)
        y = response(d0, steps, ch) - response(np.zeros_like(d0), steps, ch)
        s_sim = _prony(y, op.Ts)
        assert s_sim.real == pytest.approx(s_pred.real, rel=tol_decay), (label, s_sim, s_pred)
        assert s_sim.imag == pytest.approx(s_pred.imag, rel=tol_freq), (label, s_sim, s_pred)


def _msd_loop(m, k, c, kp, kd, Ts):
    A = np.array([[0.0, 1.0], [-k / m, -c / m]])
    B = np.array([[0.0], [1.0 / m]])
    Ad, Bd = lin.zoh(A, B, Ts)
    return lin.SampledLoop(Ad=Ad, Bd=Bd, Kx=np.array([[-kp, -kd]]), Kc=np.zeros((1, 0)),
                           Hx=np.zeros((0, 2)), Hc=np.zeros((0, 0)), Ts=Ts)


@pytest.mark.filterwarnings("ignore:stability_margins:UserWarning")
def test_mass_spring_damper_under_pd_control():
    """m x'' + c x' + k x = u, u = -kp x - kd x', sampled at 1 ms: the closed loop's
    frequency and damping are the analytic ones (to the O(w Ts) of the sampling); the phase
    margin is the continuous loop's less the zero-order hold's half-sample delay w_c Ts / 2;
    gain, phase and disk margins agree with python-control's on the same discrete loop."""
    m, k, c, kp, kd, Ts = 2.0, 8.0, 0.4, 10.0, 3.0, 1e-3
    loop = _msd_loop(m, k, c, kp, kd, Ts)
    Acl = loop.closed_loop()
    modes = lin.discrete_modes(Acl, Ts, np.array([0, 0]), ["x"])
    wn = math.sqrt((k + kp) / m)
    zeta = (c + kd) / (2 * math.sqrt((k + kp) * m))
    f_exp = wn * math.sqrt(1 - zeta**2) / (2 * math.pi)
    assert np.allclose(modes.frequency_hz, f_exp, rtol=5 * wn * Ts)
    assert np.allclose(modes.damping, zeta, rtol=5 * wn * Ts)
    assert list(modes.label) == ["x", "x"]
    assert lin.classify(float(modes.growth[0]), 1e-3) == "stable"

    mg = lin.loop_margins(loop, Acl, True)
    ch = mg.channel[0]
    # continuous loop L(s) = (kd s + kp) / (m s^2 + c s + k): its gain crossover and margin
    Lc = control.tf([kd, kp], [m, c, k])
    _, pm_c, _, _, wgc_c, _ = control.stability_margins(Lc)
    assert ch["pm_deg"] == pytest.approx(pm_c - math.degrees(wgc_c * Ts / 2), abs=0.3)
    # the same discrete loop through python-control
    _, pm_pc, _, _, _, _ = control.stability_margins(loop.control_ss())
    assert ch["pm_deg"] == pytest.approx(pm_pc, abs=0.2)
    # the gain margin of a PD loop behind a zero-order hold sits at the Nyquist frequency,
    # where L(e^{j pi}) = L(-1) is real: the analytic margin is -20 log10(-L(-1)), and a
    # closed-loop pole reaches z = -1 when the gain grows by it. Here it is 62.5 dB: beyond
    # UNBOUNDED_DB, so unbounded (python-control's stability_margins finds this crossing on
    # one CPU and not on another, and at Ts = 20 ms, 36.5 dB, on none)
    assert -20 * math.log10(-control.evalfr(loop.control_ss(), -1.0).real) > lin.UNBOUNDED_DB
    assert ch["gm_upper_db"] == math.inf
    for ts in (0.02, 0.05):
        slow = _msd_loop(m, k, c, kp, kd, ts)
        exact = -20 * math.log10(-control.evalfr(slow.control_ss(), -1.0).real)
        got = lin.loop_margins(slow, slow.closed_loop(), True).channel[0]["gm_upper_db"]
        # the crossing is a grid point (Nyquist): only rounding separates the two
        assert got == pytest.approx(exact, rel=1e-9), ts
        poles = np.linalg.eigvals(slow.Ad + slow.Bd @ slow.Kx * 10 ** (exact / 20))
        assert np.min(np.abs(poles + 1)) < 1e-9  # a pole at z = -1: the margin is real
    dm, _, _ = control.disk_margins(loop.control_ss(), mg.omega)
    assert ch["disk_alpha"] == pytest.approx(dm, rel=0.01)
    assert mg.mimo_alpha == pytest.approx(dm, rel=0.01)  # SISO: the two coincide
    # an unstable closed loop has no margins
    bad = _msd_loop(m, k, c, -20.0, 0.0, Ts)
    assert math.isnan(lin.loop_margins(bad, bad.closed_loop(), False).channel[0]["pm_deg"])


def test_lqr_closed_loop_is_stable_at_its_design_speeds(data):
    """The LQR designed at each of its schedule's speeds gives a stable sampled closed loop
    (plant with the full thrust model, ZOH, allocation, observer, integral) with margins."""
    vehicle, table, basis = data
    opts = AnalysisOptions(speeds_m_s=(0.5, 2.0, 8.0), frequencies=20)
    a = analyse_case(vehicle, table, basis, "sec_lqr", SEC_LQR, opts)
    assert list(a["speed"].values) == [0.5, 2.0, 5.0, 8.0]
    assert (a["stability"].values.astype(str) == "stable").all()
    assert (a["max_growth_rate"].values < 0).all()
    assert (a["equilibrium_converged"].values == 1).all()
    assert (a["min_disk_margin"].values > 0.5).all()
    assert (a["min_phase_margin_deg"].values > 45).all()
    # the artifact's shape and CF attributes
    assert {"speed", "eigenvalue", "frequency"} <= set(a.dims)
    for name, v in {**a.data_vars, **a.coords}.items():
        if name in ("speed", "frequency") or name in a.data_vars:
            assert {"units", "component_units", "units_note"} & set(v.attrs), name
            assert "long_name" in v.attrs, name
    assert math.isnan(a.attrs["crossing_speed_m_s"])


def test_envelope_growth_and_dominant_frequency_of_a_growing_oscillation():
    t = np.arange(0, 60, 0.01)
    y = 1e-3 * np.exp(0.05 * t) * np.sin(2 * math.pi * 0.8 * t) + 0.2  # offset removed
    g, what = envelope_growth(t, y, 0.8)
    assert g == pytest.approx(0.05, rel=0.05) and "growth" in what
    assert dominant_frequency(t, y) == pytest.approx(0.8, rel=0.03)
    g, what = envelope_growth(t, 1e-3 * np.exp(-0.1 * t) * np.sin(2 * math.pi * 0.8 * t), 0.8)
    assert g == pytest.approx(-0.1, rel=0.05) and what == "over the run"
