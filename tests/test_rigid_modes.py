"""The bare airframe's rigid-body modes, named as the airship literature names them and
against its approximations (issue 28 §6; pipeline/analysis/rigid_modes.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.analysis.rigid_modes import NAMES, approximations, name_modes, rigid_modes

OPEN_LOOP = {"open_loop_low": {"controller": "open_loop", "initial_speed_m_s": 5.0}}
SPEEDS = [0.5, 2.0, 5.0, 12.0]


@pytest.fixture(scope="module", params=["reference", "skyship_b"])
def modes(request):
    data = request.getfixturevalue(f"{request.param}_data")
    return request.param, data, rigid_modes(*data, OPEN_LOOP, SPEEDS)


def test_six_named_modes_at_every_speed_each_within_ten_percent(modes):
    """The decoupled models of the literature reproduce the coupled plant's roots where
    the modes decouple: here at every speed of both vehicles."""
    name, _, df = modes
    assert sorted(df.speed_m_s.unique()) == SPEEDS
    for v, g in df.groupby("speed_m_s"):
        assert sorted(g.mode_name) == sorted(NAMES), (name, v)
        assert g.eigenvalue_real.notna().all(), (name, v)
    assert df.holds.all(), df[~df.holds][["speed_m_s", "mode_name", "relative_error"]]
    # the names say what the roots are: oscillations complex, subsidences real
    osc = df.kind == "oscillatory"
    assert set(df[osc].mode_name) == {"pitch_incidence", "roll_pendulum"}
    assert (df[osc].eigenvalue_imag > 0).all() and (df[~osc].eigenvalue_imag == 0).all()


def test_the_pendulums_follow_the_metacentric_moment(modes):
    """Roll and pitch pendulums: omega^2 = W z_G / I with I the inertia and its added
    part, computed here from the vehicle's own numbers (the plant's mass matrix about the
    origin, weight and CG), independent of the module; speed-independent at low speed."""
    name, (vehicle, table, basis), df = modes
    W = vehicle.weight_N
    z_G = vehicle.cg_m[2]
    g = df.set_index(["speed_m_s", "mode_name"])
    roll = g.loc[(0.5, "roll_pendulum")]
    pitch = g.loc[(0.5, "pitch_incidence")]
    from pipeline.analysis.model import operating_point
    from pipeline.options import CaseOptions

    op = operating_point(vehicle, table, basis, CaseOptions.from_dict(OPEN_LOOP["open_loop_low"]),
                         0.5, "redesign", {})
    M = np.asarray(op.plant.inertia.M)
    for row, k in ((roll, 3), (pitch, 4)):
        omega = math.sqrt(W * z_G / M[k, k])
        # the free translations make the effective inertia smaller: the root is above the
        # simple closed form, by at most 10 % (the sway-roll coupling m z_G)
        assert 1.0 <= row.eigenvalue_imag / omega <= 1.1, (name, k, row.eigenvalue_imag, omega)
    # a pendulum's frequency is set by gravity and inertia, not by the speed, at low speed
    assert g.loc[(2.0, "roll_pendulum")].eigenvalue_imag == pytest.approx(
        roll.eigenvalue_imag, rel=1e-3)


def test_aerodynamic_subsidences_scale_with_speed(modes):
    """Surge, heave and sideslip roots are aerodynamic: their derivatives scale with
    rho V S, so the root at 2 m/s is four times the root at 0.5 m/s (the limit V -> 0)."""
    name, _, df = modes
    g = df.set_index(["speed_m_s", "mode_name"]).eigenvalue_real
    for m in ("surge", "heave_pitch_subsidence", "sideslip_subsidence", "yaw_subsidence"):
        assert g[(2.0, m)] / g[(0.5, m)] == pytest.approx(4.0, rel=0.05), (name, m)
    assert g[(5.0, "surge")] < 0 and g[(5.0, "sideslip_subsidence")] < 0


def _synthetic() -> np.ndarray:
    """A 12-state plant (no modes) whose groups are decoupled with known roots."""
    A = np.zeros((12, 12))
    u, v, w, p, q, r = range(6, 12)
    phi, theta = 3, 4
    A[u, u] = -0.1
    # {w, q, theta}: heave -0.2 and a pitch pendulum -0.01 +- 0.5 i (decoupled blocks)
    A[w, w] = -0.2
    A[q, q], A[q, theta], A[theta, q] = -0.02, -(0.5 ** 2 + 0.01 ** 2), 1.0
    # {v, r}: sideslip -0.3, yaw +0.05 (a divergence)
    A[v, v], A[r, r] = -0.3, 0.05
    A[p, p], A[p, phi], A[phi, p] = -0.04, -(0.9 ** 2 + 0.02 ** 2), 1.0
    A[0, u] = A[1, v] = A[2, w] = A[5, r] = 1.0  # positions and heading integrate
    return A


def test_naming_on_a_plant_with_known_roots():
    found = name_modes(_synthetic(), 0)
    want = {"surge": -0.1, "heave_pitch_subsidence": -0.2,
            "pitch_incidence": complex(-0.01, 0.5), "sideslip_subsidence": -0.3,
            "yaw_subsidence": 0.05, "roll_pendulum": complex(-0.02, 0.9)}
    assert set(found) == set(want)
    for k, lam in want.items():
        assert found[k][0] == pytest.approx(lam, abs=1e-12), k
    # with a unit mass matrix the approximations are the same decoupled blocks
    M = np.eye(6)
    ap = approximations(_synthetic(), 0, M, W=0.9 ** 2 + 0.02 ** 2, z_G=1.0)
    for k in ("surge", "heave_pitch_subsidence", "pitch_incidence",
              "sideslip_subsidence", "yaw_subsidence", "roll_pendulum"):
        assert ap[k][0] == pytest.approx(want[k], abs=1e-9), k


def test_closed_loop_cases_give_an_empty_table(reference_data):
    df = rigid_modes(*reference_data, {"sec": {"controller": "sec"}}, SPEEDS)
    assert len(df) == 0 and "mode_name" in df.columns
