"""What a propeller can give: saturation, the feasible set, the actuators (pipeline.sim.limits).

The Limits part owns the thrust and vectoring-angle limits for every allocator and for
the saturation; the actuators' rate limit and lag sit between the command and the plant.
Checked against brute force and closed forms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.core.parts import Limits
from pipeline.sim.limits import actuate, project, saturate


def limits(f_min=0.0, f_max=500.0, mu=(-math.pi, math.pi), rate=np.inf, tau=0.0):
    full = mu[1] - mu[0] >= 2 * math.pi - 1e-12
    return Limits(f_min=f_min, f_max=f_max, mu_min=mu[0], mu_max=mu[1],
                  full_circle=1 if full else 0, mu_rate_max=rate, tau_f=tau)


def _in(lim, tx, tz, tol=1e-9):
    f = math.hypot(tx, tz)
    ok = lim.f_min * (1 - tol) - tol <= f <= lim.f_max * (1 + tol) + tol
    if lim.full_circle == 0 and f > 1e3 * tol:  # tol = 0: strict, even next to 0
        mu = math.atan2(tz, tx)
        a_tol = max(tol, 1e-12)  # the kernel's own edge: a rounding-sized excess is on it
        ok &= lim.mu_min - a_tol <= mu <= lim.mu_max + a_tol
    return ok


SECTORS = [(-math.pi, math.pi), (-math.pi / 2, math.pi / 2), (0.0, math.pi / 3),
           (-2.5, 2.0)]


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.floats(-900, 900), st.floats(-900, 900), st.sampled_from(SECTORS),
       st.sampled_from([0.0, 50.0]))
def test_projection_is_the_nearest_feasible_point(tx, tz, mu, f_min):
    """Against brute force: the nearest of a fine polar grid of the annular sector."""
    lim = limits(f_min=f_min, mu=mu)
    T, act = project(lim, np.array([tx, tz]))
    assert _in(lim, T[0], T[1])
    rho = np.linspace(f_min, lim.f_max, 401)
    ang = np.linspace(mu[0], mu[1], 721)
    R, A = np.meshgrid(rho, ang)
    d = np.min(np.hypot(R * np.cos(A) - tx, R * np.sin(A) - tz))
    assert math.hypot(T[0] - tx, T[1] - tz) <= d + 1.5  # the grid's own spacing (N)
    assert bool(act[0]) == (not _in(lim, tx, tz, tol=0.0))


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.floats(-900, 900), st.floats(-900, 900), st.sampled_from(SECTORS),
       st.sampled_from([0.0, 50.0]))
def test_saturation_clips_angle_then_magnitude(tx, tz, mu, f_min):
    lim = limits(f_min=f_min, mu=mu)
    Tv, sat = saturate(lim, np.array([tx, tz]))
    assert _in(lim, Tv[0, 0], Tv[0, 1])
    f, f_out = math.hypot(tx, tz), math.hypot(*Tv[0])
    assert f_out == pytest.approx(min(lim.f_max, max(lim.f_min, f)), abs=1e-9)
    if _in(lim, tx, tz, tol=0.0):  # a feasible command passes untouched
        assert not sat[0] and Tv[0, 0] == tx and Tv[0, 1] == tz


def _several(n_prop, seed, lim):
    """A command T_xz (2 n_prop: all T_x, then all T_z) for n_prop propellers, each
    propeller's own (T_x, T_z) drawn inside or outside the feasible set, at least one of
    each, so that some but not all saturate."""
    rng = np.random.default_rng(seed)
    inside = rng.permutation(np.arange(n_prop) < rng.integers(1, n_prop))
    lo = max(lim.mu_min, -math.pi)
    T = np.zeros(2 * n_prop)
    for i in range(n_prop):
        while True:
            f = rng.uniform(0.0, 2.0 * lim.f_max)
            mu = rng.uniform(-math.pi, math.pi)
            if inside[i]:
                mu = rng.uniform(lo, lim.mu_max) if lim.full_circle == 0 else mu
                f = rng.uniform(lim.f_min, lim.f_max) * 0.999 + 1e-3 * lim.f_min
            tx, tz = f * math.cos(mu), f * math.sin(mu)
            if _in(lim, tx, tz, tol=0.0) == bool(inside[i]):
                break
        T[i], T[n_prop + i] = tx, tz
    return T, inside


@pytest.mark.parametrize("n_prop", [3, 4, 8])
@pytest.mark.parametrize("sector", SECTORS, ids=lambda m: f"mu{m[0]:.2f}_{m[1]:.2f}")
@pytest.mark.parametrize("f_min", [0.0, 50.0])
def test_several_propellers_each_against_its_own_set(n_prop, sector, f_min):
    """Saturation and projection of n_prop propellers at once, some saturating: each
    propeller's result is the one-propeller result of its own (T_x, T_z) (the brute-force
    and closed-form checks above), exactly (the same arithmetic on the same numbers,
    policy 1); each is in its set; the unsaturated ones pass untouched and unflagged, the
    saturated ones are flagged and moved. A mix-up of the T_x / T_z layout
    or of one propeller's index with another's shows here, never with one propeller."""
    lim = limits(f_min=f_min, mu=sector)
    for seed in range(10):
        T, inside = _several(n_prop, 1000 * n_prop + seed, lim)
        Tv, sat = saturate(lim, T)
        Tp, act = project(lim, T)
        assert Tv.shape == (n_prop, 2) and Tp.shape == (2 * n_prop,)
        for i in range(n_prop):
            own = np.array([T[i], T[n_prop + i]])
            Tv1, sat1 = saturate(lim, own)
            Tp1, act1 = project(lim, own)
            np.testing.assert_array_equal(Tv[i], Tv1[0])
            np.testing.assert_array_equal([Tp[i], Tp[n_prop + i]], Tp1)
            assert sat[i] == sat1[0] and act[i] == act1[0]
            assert _in(lim, *Tv[i]) and _in(lim, Tp[i], Tp[n_prop + i])
            if inside[i]:  # not clipped: bit for bit what was asked
                assert sat[i] == 0 and act[i] == 0
                np.testing.assert_array_equal(Tv[i], own)
                np.testing.assert_array_equal([Tp[i], Tp[n_prop + i]], own)
            else:
                assert sat[i] == 1 and act[i] == 1
                assert not _in(lim, *own, tol=0.0)
                assert math.hypot(Tp[i] - own[0], Tp[n_prop + i] - own[1]) > 0.0
        assert 0 < sat.sum() < n_prop


def test_actuator_lag_and_rate_limit_follow_their_closed_forms():
    Ts, tau, rate = 0.01, 0.25, math.radians(20.0)
    lim = limits(rate=rate, tau=tau)
    Ta = np.array([[0.0, 0.0]])
    out, Ta = actuate(lim, np.array([[1e-9, 0.0]]), Ta, Ts, 1)  # t = 0: the initial state
    cmd = np.array([[0.0, 100.0]])  # 100 N straight down the mount's z (mu = 90 deg)
    for k in range(1, 801):
        out, Ta = actuate(lim, cmd, Ta, Ts, 0)
        f = math.hypot(*out[0])
        assert f == pytest.approx(100.0 * (1 - math.exp(-k * Ts / tau)), rel=1e-9, abs=1e-12)
        mu = math.atan2(out[0, 1], out[0, 0])
        assert mu == pytest.approx(min(math.pi / 2, k * rate * Ts), abs=1e-12)
    # without dynamics the command passes at once
    out, _ = actuate(limits(), cmd, np.zeros((1, 2)), Ts, 0)
    np.testing.assert_array_equal(out, cmd)


def test_actuators_in_the_loop_bound_the_angle_rate(reference_data):
    from pipeline.options import CaseOptions
    from pipeline.sim.simulate import simulate

    v, table, basis = reference_data
    base = {"controller": "lqr", "allocation": "constrained", "feedforward": "keep_restoring",
            "duration_s": 20.0, "initial": "rest", "guidance": {"type": "line_of_sight"}}
    fast = simulate(v, table, basis, CaseOptions.from_dict(base), "fast").to_xarray()
    slow = simulate(v, table, basis, CaseOptions.from_dict(
        {**base, "actuators": {"mu_rate_max_deg_s": 5.0, "thrust_time_constant_s": 1.0}}),
        "slow").to_xarray()
    dmu = np.angle(np.exp(1j * np.diff(slow["mu"].values, axis=0)))
    on = (slow["f"].values[1:] > 1.0) & (slow["f"].values[:-1] > 1.0)
    assert np.abs(dmu[on]).max() <= math.radians(5.0) * 0.01 * (1 + 1e-9)
    dmu_fast = np.angle(np.exp(1j * np.diff(fast["mu"].values, axis=0)))
    assert np.abs(dmu_fast[on]).max() > math.radians(5.0) * 0.01 * 2  # it did bind
    assert slow.attrs["completed"] == 1


def test_the_rate_limited_angle_stays_in_its_sector():
    """A sector wider than pi: from -2.4 to 1.9 rad the shorter way round crosses +-pi,
    outside the sector (-2.5, 2.0); the servo goes the long way, inside it."""
    Ts, rate = 0.01, math.radians(30.0)
    lim = limits(mu=(-2.5, 2.0), rate=rate)
    Ta = np.array([[100 * math.cos(-2.4), 100 * math.sin(-2.4)]])
    cmd = np.array([[100 * math.cos(1.9), 100 * math.sin(1.9)]])
    angles = []
    for _ in range(2000):
        out, Ta = actuate(lim, cmd.copy(), Ta, Ts, 0)
        angles.append(math.atan2(out[0, 1], out[0, 0]))
    angles = np.array(angles)
    assert np.all((angles >= -2.5 - 1e-12) & (angles <= 2.0 + 1e-12))
    assert np.all(np.diff(angles) >= 0)  # monotone, through 0
    assert angles[-1] == pytest.approx(1.9, abs=1e-12)
    k = int(np.argmax(angles >= 1.9 - 1e-12))  # reached after 4.3 rad at 30 deg/s
    assert k + 1 == math.ceil(4.3 / (rate * Ts) - 1e-9)


def test_the_vehicle_gives_the_actuators_and_a_case_overrides_them(reference_data):
    """Manifest vehicle.thrust_limits.mu_rate_max_deg_s / thrust_time_constant_s are the
    vehicle's actuators; a case's actuators override them entry by entry; neither:
    instantaneous (the paper)."""
    import dataclasses

    from pipeline.options import ActuatorOptions
    from pipeline.sim.build import limits_part

    v = reference_data[0]
    lim = limits_part(v, ActuatorOptions())
    assert lim.mu_rate_max == np.inf and lim.tau_f == 0.0
    vv = dataclasses.replace(v, thrust_limits=dataclasses.replace(
        v.thrust_limits, mu_rate_max_rad_s=math.radians(30.0), thrust_time_constant_s=0.4))
    lim = limits_part(vv, ActuatorOptions())
    assert lim.mu_rate_max == pytest.approx(math.radians(30.0)) and lim.tau_f == 0.4
    lim = limits_part(vv, ActuatorOptions(mu_rate_max_deg_s=90.0))
    assert lim.mu_rate_max == pytest.approx(math.radians(90.0)) and lim.tau_f == 0.4
    lim = limits_part(vv, ActuatorOptions(thrust_time_constant_s=0.0))
    assert lim.tau_f == 0.0 and lim.mu_rate_max == pytest.approx(math.radians(30.0))


def test_the_manifest_actuators_reach_the_vehicle(tmp_path):
    import shutil

    from pipeline.manifest import load_manifest
    from pipeline.vehicle import vehicle_from_manifest

    from conftest import REPO

    dst = tmp_path / "ref"
    shutil.copytree(REPO / "data" / "raw" / "reference", dst)
    text = (dst / "manifest.yaml").read_text()
    old = "mu_max_deg: 180.0"
    assert text.count(old) == 1
    (dst / "manifest.yaml").write_text(text.replace(
        old, old + ", mu_rate_max_deg_s: 45.0, thrust_time_constant_s: 0.25"))
    lim = vehicle_from_manifest(load_manifest(dst)).thrust_limits
    assert lim.mu_rate_max_rad_s == pytest.approx(math.radians(45.0))
    assert lim.thrust_time_constant_s == 0.25
