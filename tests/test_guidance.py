"""Guidance (a feasible reference from the initial state onto the track) and the LQR schedule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.core.codes import LQR
from pipeline.core.geometry import allocation_matrix
from pipeline.core.parts import Law, sizes
from pipeline.core.rigid import euler_to_quat
from pipeline.metrics import case_metrics
from pipeline.options import CaseOptions, GuidanceOptions
from pipeline.sim import lqr
from pipeline.sim.build import build_plant
from pipeline.sim.control import scheduled_gains
from pipeline.sim.guidance import limits, line_of_sight
from pipeline.sim.simulate import simulate


@pytest.fixture(scope="module")
def artifacts(reference_data):
    return reference_data

P0 = np.array([5.0, 7.0, 0.0])
V_REF = np.array([3.0, 4.0, 0.0])
PSI = math.atan2(4.0, 3.0)


def _x0(p, psi, u):
    x = np.zeros(13)
    x[:3] = p
    x[3:7] = euler_to_quat(0.0, 0.0, psi)
    x[7] = u
    return x


def test_from_the_track_start_the_guidance_is_the_track():
    G = line_of_sight(_x0(P0, PSI, 5.0), P0, V_REF, 60.0, 0.01, GuidanceOptions(), 0.3, 0.005)
    t = np.arange(G.shape[0]) * 0.01
    np.testing.assert_allclose(G[:, :3], P0 + np.outer(t, V_REF), atol=1e-6)
    np.testing.assert_allclose(G[:, 3:6], np.tile(V_REF, (t.size, 1)), atol=1e-8)
    np.testing.assert_allclose(G[:, 9], PSI, atol=1e-9)
    np.testing.assert_allclose(G[:, 6:9], 0.0, atol=1e-9)


def test_from_rest_the_virtual_vehicle_is_feasible_and_reaches_the_track():
    o = GuidanceOptions()
    a_max, rd_max = 0.28, 0.006
    G = line_of_sight(_x0(np.zeros(3), 0.0, 0.0), P0, V_REF, 300.0, 0.01, o, a_max, rd_max)
    t = np.arange(G.shape[0]) * 0.01
    speed = np.hypot(G[:, 3], G[:, 4])
    # kinematics of an airship: it moves along its heading, no sideslip
    np.testing.assert_allclose(np.arctan2(G[speed > 0.05, 4], G[speed > 0.05, 3]),
                               np.angle(np.exp(1j * G[speed > 0.05, 9])), atol=1e-9)
    # velocity is the derivative of position, yaw rate that of heading
    np.testing.assert_allclose(np.gradient(G[:, 0], t)[1:-1], G[1:-1, 3], atol=2e-3)
    np.testing.assert_allclose(np.gradient(G[:, 9], t)[1:-1], G[1:-1, 10], atol=2e-4)
    # within the stated limits
    assert speed.max() <= 5.0 + o.speed_margin_m_s + 1e-9
    assert np.abs(np.gradient(speed, t)[1:-1]).max() <= a_max * 1.02
    assert np.abs(G[:, 10]).max() <= o.yaw_rate_max_rad_s + 1e-6
    assert np.abs(G[:, 11]).max() <= rd_max + 1e-12
    # turn, then go: no speed while the heading is far from the line of sight
    assert speed[t < 5.0].max() < 0.05
    # on the track at the end: position, heading and speed of the paper's reference
    ref_end = P0 + V_REF * t[-1]
    assert np.linalg.norm(G[-1, :3] - ref_end) < 0.05
    assert abs(G[-1, 9] - PSI) < 1e-3
    assert abs(speed[-1] - 5.0) < 1e-3


def test_guidance_limits_scale_with_the_propellers(artifacts):
    m, table, basis = artifacts
    P, _ = build_plant(m, table, basis)
    nq, n_prop = sizes(P)
    B0 = allocation_matrix(P.mounts, np.zeros(nq), 0)
    M = P.inertia.M
    a1, r1 = limits(M, B0, 500.0, 0.3)
    a2, r2 = limits(M, B0, 250.0, 0.3)
    assert math.isclose(a1, 2 * a2) and math.isclose(r1, 2 * r2)
    # all propellers forward over the surge mass (with the added mass)
    assert math.isclose(a1, 0.3 * n_prop * 500.0 / M[0, 0])


def test_gain_schedule_interpolates_between_designs(artifacts):
    m, table, basis = artifacts
    P, _ = build_plant(m, table, basis)
    nq, _ = sizes(P)
    designs = lqr.design_schedule(P, (2.0, 5.0, 3.0), PSI)
    speeds = [float(d.z_trim[6 + nq]) for d in designs]  # the trim's surge speed
    assert speeds == [2.0, 3.0, 5.0] == [d.speed for d in designs]
    for d in designs:  # every design of the schedule is stable on its linearisation
        assert np.max(d.closed_loop_eigs.real) < 0
    K = np.stack([d.K for d in designs])
    Z = np.stack([d.z_trim for d in designs])
    T = np.stack([d.T_trim for d in designs])
    C = Law(kind=LQR, KP=np.zeros(1), KD=np.zeros(1), feedforward=0,
                  trim_T=np.zeros((1, 2)), K=K, z_trim=Z, T_trim=T, e_clip=np.zeros(1),
                  speeds=np.array(speeds), i_clip=np.zeros(3), clip_channel=0)
    k, z, tt = scheduled_gains(C, 3.0)
    np.testing.assert_array_equal(k, K[1])
    np.testing.assert_array_equal(z, Z[1])
    k, z, tt = scheduled_gains(C, 4.0)
    np.testing.assert_allclose(z, 0.5 * (Z[1] + Z[2]))
    np.testing.assert_allclose(k, 0.5 * (K[1] + K[2]))
    np.testing.assert_allclose(tt, 0.5 * (T[1] + T[2]))
    k, _, _ = scheduled_gains(C, 9.0)  # clamped outside the schedule
    np.testing.assert_array_equal(k, K[2])


def test_guided_lqr_from_rest_regains_the_track(artifacts):
    """Issue 5's stress case: from rest at the origin, back on the track within 200 s.

    With the legacy mass model (Table 1's M_RB and M_A) the case was designed on: with the
    FE mass and Lamb's added mass (24x smaller than Table 1's) the same case saturates
    77 % of the time and ends 436 m RMS off the track over the last 100 s, and without
    added mass its LQR design at 2 m/s is not stable (a finding for the guidance, not a
    property of the guidance code this test checks)."""
    m, table, basis = artifacts
    opts = dict(controller="lqr", allocation="constrained", feedforward="keep_restoring",
                initial="rest", mass_model="table1", added_mass="manifest")
    guided = simulate(m, table, basis,
                      CaseOptions.from_dict({**opts, "guidance": {"type": "line_of_sight"}}),
                      name="guided").to_xarray()
    assert guided.attrs["completed"] == 1
    r = case_metrics(guided)
    assert r["rms_position_error_last100s_m"] < 1.0
    # metrics are against the track, not the guidance command (which starts at the vehicle)
    t = guided["time"].values
    np.testing.assert_allclose(guided["X_ref"].sel(channel="x").values, 5.0 + 3.0 * t)
    assert np.linalg.norm(guided["X_command"].values[0, :3]) < 1e-9
    # the same controller without guidance does not regain the track
    plain = simulate(m, table, basis, CaseOptions.from_dict({**opts, "duration_s": 150.0}),
                     name="plain").to_xarray()
    tp = plain["time"].values
    err = np.linalg.norm((plain["X_ref"] - plain["X"]).values[:, :3], axis=1)
    assert err[tp >= 100].mean() > 10.0
