"""The sampled-data loop: observer convergence, agreement with solve_ivp, divergence handling."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pipeline.core.codes import MODELLED
from pipeline.core.parts import sizes
from pipeline.options import (
    AddedMassSource,
    CaseOptions,
    MassSource,
    MountShapes,
    PlantOptions,
    ThrustModel,
    resolve,
)
from pipeline.sim.build import build_controller, build_plant
from pipeline.sim.control import control_step, start_state
from pipeline.sim.loop import drive
from pipeline.sim.plant import rhs
from pipeline.sim.scratch import alloc_scratch, control_scratch, controller_state
from pipeline.sim.simulate import initial_state, prepare, simulate

BOUNDS = np.array([1e4, 1e3, 1e3, 1e6])


@pytest.fixture(scope="module")
def artifacts(reference_data):
    return reference_data


def _setup(vehicle, basis, plant, trim=None, **options):
    """(controller, x0) of a case's options on a given plant (which may carry a fault)."""
    rc = resolve(CaseOptions.from_dict(options), basis.sizes["mode"])
    n_prop = vehicle.n_propellers
    T = np.zeros((n_prop, 2)) if trim is None else trim
    return build_controller(plant, vehicle, rc, T), initial_state(rc, basis.sizes["mode"])


def _trim(vehicle):
    T = np.zeros((vehicle.n_propellers, 2))
    T[:, 0] = 10.0
    return T


@pytest.mark.parametrize("lam", [1.0, 3.0])
def test_observer_converges_to_a_constant_fault_at_the_rate_lambda(artifacts, lam):
    v, table, basis = artifacts
    fault = np.array([80.0, -40.0, 120.0, 300.0, -900.0, 500.0, 0.0, 0.0, 0.0, 0.0])
    P, _ = build_plant(v, table, basis, PlantOptions(fault=tuple(fault)))
    # open loop: the thrust does not react; the paper's observer on
    C, x0 = _setup(v, basis, P, _trim(v), controller="open_loop", observer=True,
                   observer_gain=lam)
    r = drive(P, C, x0, 0.01, 600, 1, BOUNDS, 1, 1)
    assert r.status == 0
    D = r.history.D
    for tk in (0.5, 1.0, 2.0, 5.0):
        k = int(round(tk / 0.01))
        want = fault * (1 - np.exp(-lam * tk))
        np.testing.assert_allclose(D[k, :6], want[:6], rtol=0.03, atol=1e-3 * np.abs(fault).max())


def test_eso_follows_a_fault_at_the_first_modal_frequency_the_paper_observer_does_not(
        artifacts):
    v, table, basis = artifacts
    w = float(basis["omega_rad_s"].values.min())  # first bending mode, rad/s
    fault = np.array([0.0, 0.0, 200.0, 0.0, 2000.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    P, _ = build_plant(v, table, basis, PlantOptions(fault=tuple(fault), fault_omega_rad_s=w))
    errs = {}
    for name in ("paper", "eso"):
        C, x0 = _setup(v, basis, P, _trim(v), controller="open_loop", observer=True,
                       observer_type=name, observer_bandwidth_rad_s=40.0)
        D = drive(P, C, x0, 0.01, 2000, 1, BOUNDS, 1, 1).history.D
        t = np.arange(2001) * 0.01
        true = fault[None, :] * np.cos(w * t)[:, None]
        late = t > 5.0
        errs[name] = np.sqrt(np.mean((D[late, 4] - true[late, 4]) ** 2)) / (fault[4] / np.sqrt(2))
    # first-order lag at omega = 4.6 rad/s with Lambda = 1: |error| ~ 0.98 of the fault RMS
    assert errs["paper"] > 0.5
    assert errs["eso"] < 0.06  # ramp-model ESO: error ~ 3 (omega / bandwidth)^2


@pytest.mark.parametrize("plant,rows", [
    ({"thrust_model": ThrustModel.PAPER, "mount_shapes": MountShapes.AXIS}, "all"),
    ({}, "rigid"),
], ids=["paper_plant_ttc", "full_plant_ttc_rigid"])
def test_sampled_loop_matches_tight_solve_ivp_of_the_same_loop(artifacts, plant, rows):
    """The RK4 loop against the same sampled controller with DOP853 between samples (TTC,
    5 s from the on-track start), and convergence of the error under refinement: on the
    paper's plant, and on the plant's truth (full thrust model, outrigger shapes) with the
    rigid-rows TTC."""
    v, table, basis = artifacts
    # the legacy mass model (Table 1's M_RB and M_A): with the FE + Lamb default the RK4
    # error after 5 s is already 25x smaller (1.4e-6) and a 4x refinement meets the floor of
    # this comparison (5e-7), so the convergence ratio below is measured where it can be
    P, _ = build_plant(v, table, basis, PlantOptions(
        mass_model=MassSource.TABLE1, added_mass_source=AddedMassSource.MANIFEST, **plant))
    C, x0 = _setup(v, basis, P, controller="ttc", allocation_rows=rows)
    nq, n_prop = sizes(P)
    n, Ts = 500, 0.01
    x, state = x0.copy(), controller_state(np.zeros(3 * (6 + nq)), nq, n_prop, 0)
    cs, als = control_scratch(nq, n_prop), alloc_scratch(nq, n_prop)
    for k in range(n):
        t = k * Ts
        tv = control_step(C, t, x, state, cs, als).Tv
        sol = solve_ivp(lambda tt, y, tv=tv: rhs(P, tt, y, tv), (t, t + Ts), x, method="DOP853",
                        rtol=1e-11, atol=1e-12)
        x = sol.y[:, -1]
        x[3:7] /= np.linalg.norm(x[3:7])
    ref = x
    errs = []
    for sub in (1, 4):
        got = drive(P, C, x0, Ts, n, sub, BOUNDS, 1, 1).history.X[n]
        errs.append(np.abs(got - ref).max())
        # stated tolerance: 50 um in position; velocities, rates, modal states and rates to
        # 1e-4 of the largest of them (the plant's truth rings its lateral modes under the
        # bang-bang yaw thrust: modal rates near 100 m kg^1/2 / s)
        np.testing.assert_allclose(got[:3], ref[:3], atol=5e-5)
        np.testing.assert_allclose(got[7:], ref[7:], atol=max(2e-4, 1e-4 * np.abs(ref[7:]).max()))
    assert errs[1] < errs[0] / 10  # RK4: refining the step 4x cuts the error 256x in theory


def test_diverging_case_is_cut_and_flagged_without_nan(artifacts):
    v, table, basis = artifacts
    # TTC from rest tumbles with the legacy mass model (Table 1's M_RB and M_A); with the FE
    # mass and Lamb's (24x smaller) added mass it completes the 200 s
    case = CaseOptions.from_dict({"controller": "ttc", "duration_s": 200.0, "initial": "rest",
                                  "mass_model": "table1", "added_mass": "manifest"})
    ds = simulate(v, table, basis, case, name="rest_ttc").to_xarray()
    assert ds.attrs["completed"] == 0
    assert "stopped_at_s" in ds.attrs and ds.attrs["stopped_at_s"] < 200.0
    assert "at t =" in ds.attrs["stop_reason"]
    for x in ds.data_vars.values():
        assert np.isfinite(x.values).all()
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
def test_compiled_loop_equals_the_public_steps(artifacts, opts):
    """The loop hands the observer's model forces to the first RK4 stage and shares the
    scratch of its parts between samples. Stepping the same case with the Python entry
    points (control_step, observer_step, rk4_step: each of its own scratch) gives the same
    trajectory and thrust: no scratch array is shared by mistake. Each step starts from
    the loop's own state, so the comparison holds sample by sample to rounding (1e-12
    relative) even for a saturated, chaotic case, and does not depend on two compiled
    functions giving the same last bits on this CPU (issue 14 §5)."""
    from pipeline.sim.forces import generalized_forces
    from pipeline.sim.observer import observer_step
    from pipeline.sim.plant import rk4_step

    v, table, basis = artifacts
    case = CaseOptions.from_dict({"duration_s": 2.0, **opts})
    s = prepare(v, table, basis, case, {})
    P, C, Ts = s.plant, s.ctrl, case.Ts_s
    nq, n_prop = sizes(P)
    r = drive(P, C, s.x0, Ts, s.resolved.n_steps, 1, s.bounds, 1, 1)
    X, Tsat = r.history.X, r.history.T_applied
    assert r.last == s.resolved.n_steps
    x, state = s.x0.copy(), start_state(C, s.x0)
    cs, als = control_scratch(nq, n_prop), alloc_scratch(nq, n_prop)
    saturated = 0
    for k in range(s.resolved.n_steps):
        t = k * Ts
        np.testing.assert_allclose(X[k], x, rtol=1e-12, atol=1e-12, err_msg=str(k))
        x = X[k].copy()  # the loop's state: one step's difference, never a chaotic growth
        out = control_step(C, t, x, state, cs, als)
        tv, sat, B = out.Tv, out.sat, out.B
        saturated += sat.any()
        np.testing.assert_allclose(Tsat[k], np.r_[tv[:, 0], tv[:, 1]], rtol=1e-9,
                                   atol=1e-9 * 500, err_msg=str(k))
        tv = Tsat[k].reshape(2, -1).T.copy()
        state.T[:] = tv
        Fo = generalized_forces(P, t, x, tv, MODELLED)
        state.xi[:] = observer_step(C.observer, P.inertia.M, x, state.xi, Ts, Fo, B, tv)
        x = rk4_step(P, t, x, tv, Ts)
    if opts["controller"] == "sec":
        assert saturated > 0  # the paper's SEC saturates: the clipping path is covered
