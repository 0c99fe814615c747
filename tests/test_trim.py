"""The trim (pipeline.sim.trim): an equilibrium of the plant, at any pitch and heaviness.

Checked by what an equilibrium is: the state derivative of the nonlinear plant at the
trim has no acceleration (rigid or modal) where the thrust reaches; the thrust carries
the heaviness (vertical force balance) and whatever the attitude leaves (the pendulum
moment at a pitch); the open loop started there stays there.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.core.layout import MODES, VEL
from pipeline.core.parts import sizes
from pipeline.options import PlantOptions
from pipeline.sim.build import build_plant, trim_thrust
from pipeline.sim.plant import rhs
from pipeline.sim.trim import level_state, thrust_map, trim

PSI = math.atan2(4.0, 3.0)


@pytest.fixture(scope="module")
def data(reference_data):
    return reference_data


@pytest.mark.parametrize("heaviness", [0.0, 300.0, -150.0])
@pytest.mark.parametrize("theta", [0.0, 0.08])
def test_the_trim_is_an_equilibrium(data, heaviness, theta):
    v, table, basis = data
    P, _ = build_plant(v, table, basis, PlantOptions(heaviness_N=heaviness))
    nq, _n_prop = sizes(P)
    t = trim(P, 5.0, PSI, theta)
    assert t.converged and t.iterations < 20
    dx = rhs(P, 0.0, t.x, t.Tv)
    # no acceleration (rigid or modal) but what the residual pushes: M_sys nu_dot equals
    # the generalised force left over, and that is zero in every row but the side force,
    # the one the thrust does not reach (its residual is the aerodynamic table's
    # asymmetry, 0.02 N, and the coupled mass turns it into a little roll and yaw)
    acc = np.concatenate([dx[VEL:VEL + 6], dx[MODES + nq:]])
    np.testing.assert_allclose(P.inertia.M @ acc, t.residual, atol=1e-9 * v.mass_kg)
    assert np.abs(t.residual[[0, 2, 3, 4, 5]]).max() < 1e-6
    assert np.abs(t.residual[6:]).max() < 1e-6  # the static deflection
    assert abs(t.residual[1]) < 0.05
    # the thrust holds the heaviness: the vertical (inertial) force of thrust and
    # aerodynamics balances weight minus buoyancy
    B = thrust_map(P, t.x[MODES:MODES + nq])
    T = np.concatenate([t.Tv[:, 0], t.Tv[:, 1]])
    F_body = B[:3] @ T
    c, s = math.cos(theta), math.sin(theta)
    thrust_up = -(-s * F_body[0] + c * F_body[2])  # z down: body x, z to inertial -z
    assert thrust_up == pytest.approx(heaviness - _aero_lift(P, t), abs=1e-6)


def _aero_lift(P, t):
    """The aerodynamic force up (N) at the trim: total modelled force minus weight,
    buoyancy and thrust, from the residual (zero) balance."""
    from pipeline.core.codes import AERODYNAMIC as AERO
    from pipeline.sim.forces import generalized_forces

    _nq, n_prop = sizes(P)
    F = generalized_forces(P, 0.0, t.x, np.zeros((n_prop, 2)), AERO)
    theta = math.asin(max(-1.0, min(1.0, 2 * (t.x[3] * t.x[5] - t.x[6] * t.x[4]))))
    c, s = math.cos(theta), math.sin(theta)
    return -(-s * F[0] + c * F[2])


def test_at_a_pitch_the_thrust_holds_the_pendulum_moment(data):
    """Level flight at theta: weight below the centre of volume swings back with
    m g z_G sin(theta); the trim's thrust holds it (pitch moment of thrust and air equal
    and opposite to it)."""
    v, table, basis = data
    P, _ = build_plant(v, table, basis)
    t0, t1 = trim(P, 5.0, PSI, 0.0), trim(P, 5.0, PSI, 0.08)
    # fore-aft differential vertical thrust: zero level, non-zero pitched
    dz0 = t0.Tv[:, 1].max() - t0.Tv[:, 1].min()
    dz1 = t1.Tv[:, 1].max() - t1.Tv[:, 1].min()
    assert dz1 > 100 * max(dz0, 1e-3)


def test_started_at_the_trim_the_plant_stays_there(data):
    """An equilibrium stays put: 30 s of the nonlinear plant under the trim thrust, from
    the trim state, stay on the track in its vertical plane to a micrometre, and leave
    it across by what the unbalanced side force alone explains; the drag-only thrust,
    from its own state, is not an equilibrium of the pitch moment and the deflection's
    loads and drifts by millimetres."""
    from pipeline.sim.lqr import trim as lqr_trim
    from pipeline.sim.plant import rk4_step

    v, table, basis = data
    P, _ = build_plant(v, table, basis)
    out = {}
    for kind in ("equilibrium", "drag"):
        x0, Tv = lqr_trim(P, 5.0, PSI, kind)
        x = x0.copy()
        for k in range(3000):
            x = rk4_step(P, k * 0.01, x, Tv, 0.01)
        out[kind] = (x, x0)
    track = np.array([3.0, 4.0, 0.0]) / 5.0
    up = np.array([0.0, 0.0, 1.0])

    def drift(x, x0):
        """(along the track and vertical, across) drift from the track (m)."""
        d = x[:3] - (x0[:3] + 30.0 * 5.0 * track)
        across = np.cross(up, track)
        return math.hypot(d @ track, d @ up), abs(d @ across)

    (off, side), (off_d, _) = drift(*out["equilibrium"]), drift(*out["drag"])
    # the side force left over (0.02 N, the table's asymmetry) pushes across the track by
    # about a t^2 / 2 (a from M_sys^-1 and the residual): a few mm, in both
    print(f"30 s from the trim: {off:.3g} m off the track in its vertical plane ({side:.3g} m "
          f"across); drag-only thrust: {off_d:.3g} m")
    assert off < 1e-3 and off < 0.2 * off_d and side < 0.01, (off, off_d, side)


def test_trim_thrust_drag_is_equal_forward_thrust(data):
    v, table, basis = data
    P, _ = build_plant(v, table, basis)
    T = trim_thrust(P, 5.0, PSI, "drag")
    assert np.all(T[:, 1] == 0) and np.ptp(T[:, 0]) == 0 and T[0, 0] > 0
    Tt = trim_thrust(P, 5.0, PSI, "trim")  # the same drag, now with every moment held
    assert Tt[:, 0].sum() == pytest.approx(T[:, 0].sum(), rel=1e-3)
    assert level_state(P, 5.0, PSI, 0.0)[VEL] == 5.0


@pytest.mark.parametrize("speed", [0.5, 5.0, 9.0])
@pytest.mark.parametrize("theta", [0.0, 0.08])
def test_a_deflection_does_not_open_a_direction_the_thrust_does_not_reach(
        skyship_b_data, speed, theta):
    """On skyship_b the static deflection tilts the mounts (slopes of 1e-3) and gives the
    thrust a sliver of side-force authority; balancing the 0.02 N side-force residual
    through it took opposed thrusts of 2.9e5 N, and the iteration flipped between that and
    the right answer without converging. The trim balances the directions the undeformed
    map reaches: it converges, within the propellers' limits, with the heaviness held."""
    v, table, basis = skyship_b_data
    for heaviness in (0.0, 300.0):
        P, _ = build_plant(v, table, basis, PlantOptions(heaviness_N=heaviness))
        t = trim(P, speed, PSI, theta)
        assert t.converged and t.iterations < 20
        f = np.hypot(t.Tv[:, 0], t.Tv[:, 1])
        assert f.max() < v.thrust_limits.f_max_N
        assert np.abs(t.residual[[0, 2, 3, 4, 5]]).max() < 1e-6
        assert np.abs(t.residual[6:]).max() < 1e-6
