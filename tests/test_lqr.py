"""Designed gains: the linearisation against the nonlinear plant, stability, controllability."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pipeline.core.parts import sizes
from pipeline.options import AddedMassSource, MassSource, PlantOptions
from pipeline.sim import lqr
from pipeline.sim.build import build_plant

PSI = np.arctan2(4.0, 3.0)


@pytest.fixture(scope="module")
def artifacts(reference_data):
    return reference_data


def test_linear_model_predicts_the_nonlinear_response(artifacts):
    m, table, basis = artifacts
    P, _ = build_plant(m, table, basis)
    A, B, zt, Tt = lqr.linearize(P, 5.0, PSI)
    xt, _ = lqr.trim(P, 5.0, PSI)
    dz = np.zeros_like(zt)
    dz[4] = 0.01    # 0.01 rad of pitch
    nq, n_prop = sizes(P)
    dz[9 + nq] = 0.002  # roll rate
    dz[6] = 0.02    # q1y
    dT = np.zeros(2 * n_prop)
    dT[n_prop:] = np.resize([30.0, -20.0, 10.0], n_prop)
    drift = lqr._zdot(P, zt, Tt, xt)  # the trim is not an exact equilibrium (small)

    T_end = 2.0
    out = {}
    for s in (1.0, 0.5):
        sol = solve_ivp(lambda t, z, s=s: lqr._zdot(P, z, Tt + s * dT, xt), (0, T_end),
                        zt + s * dz, rtol=1e-10, atol=1e-12)
        lin = solve_ivp(lambda t, y, s=s: A @ y + B @ (s * dT) + drift, (0, T_end), s * dz,
                        rtol=1e-10, atol=1e-12)
        out[s] = np.abs((sol.y[:, -1] - zt) - lin.y[:, -1]).max() / np.abs(lin.y[:, -1]).max()
    # first-order agreement: the relative mismatch shrinks with the perturbation size
    assert out[1.0] < 0.05
    assert out[0.5] < 0.6 * out[1.0]


@pytest.mark.parametrize("legacy", [False, True], ids=["fe", "table1"])
def test_lqr_closed_loop_of_the_linear_model_is_stable(artifacts, legacy):
    m, table, basis = artifacts
    opts = PlantOptions(mass_model=MassSource.TABLE1, added_mass_source=AddedMassSource.MANIFEST
                        ) if legacy else PlantOptions()
    P, _ = build_plant(m, table, basis, opts)
    d = lqr.design(P, 5.0, PSI)
    assert np.max(d.closed_loop_eigs.real) < 0
    n = d.A.shape[0]
    assert d.integral and d.rank <= n + lqr.N_INTEGRAL  # (the integrators are controllable)
    # the open loop is not asymptotically stable (translation and heading are neutral)
    assert np.max(np.linalg.eigvals(d.A).real) > -1e-6


INVARIANCE = 1e-6
"""Relative residual (of max |B|, max |A|) allowed for a controllable-subspace basis V:
V V^T B = B and V V^T A V = A V. Measured on the reference plant at 5 m/s: the staircase
basis to 1.5e-15 (a few ulp, rank 20 of 20), the Krylov basis of the legacy mass model to
1.4e-7 (rank 19); 1e-6 is 7 times the Krylov's and a truncated staircase misses it by
orders (policy 2: the same subspace by two constructions)."""


def _invariance_residuals(d, V):
    Pv = V @ V.T
    return (np.abs(Pv @ d.B - d.B).max() / np.abs(d.B).max(),
            np.abs(Pv @ d.A @ V - d.A @ V).max() / np.abs(d.A).max())


def _design(artifacts, legacy):
    m, table, basis = artifacts
    opts = PlantOptions(mass_model=MassSource.TABLE1, added_mass_source=AddedMassSource.MANIFEST
                        ) if legacy else PlantOptions()
    P, _ = build_plant(m, table, basis, opts)
    return lqr.design(P, 5.0, PSI)


@pytest.mark.parametrize("legacy", [False, True], ids=["fe", "table1"])
@pytest.mark.parametrize("method", [
    pytest.param("krylov", id="krylov"), pytest.param("staircase", id="staircase")])
def test_controllable_basis_is_invariant_and_contains_B(artifacts, legacy, method, request):
    """A controllable-subspace basis is invariant under A and contains B."""
    if method == "krylov" and not legacy:
        # measured 2026-12-24: the normalised Krylov matrix of the FE + Lamb plant drops a
        # direction at its 1e-9 rank cut (rank 19; the staircase finds 20), and the
        # 19-dimensional span is A-invariant only to 5.9e-6 of max |A| (B to 3.9e-9):
        # nearly dependent Krylov blocks, the reason lqr.design falls back to the
        # staircase basis when the Krylov closed loop is unstable
        request.applymarker(pytest.mark.xfail(
            strict=True, reason="Krylov basis of the FE plant: rank 19 of 20, "
                                "A-invariant to 5.9e-6 of max |A| only (measured)"))
    d = _design(artifacts, legacy)
    basis = lqr.controllable_basis if method == "krylov" else lqr.staircase_basis
    V = basis(d.A, d.B)
    rb, ra = _invariance_residuals(d, V)
    assert rb < INVARIANCE and ra < INVARIANCE, (V.shape, rb, ra)


def test_staircase_basis_finds_a_proper_controllable_subspace():
    """On the reference plant the staircase basis is the whole space (rank 20), so its
    invariance there says little. A system with a known proper controllable subspace: a
    controllable (A11, B1) of 12 states and 3 inputs, 6 states (A22) that B never reaches
    though they drive the first 12 (A12), the whole rotated at random. The staircase finds
    exactly the rotated first 12 coordinates: the rank, the span (the sines of the
    principal angles) and invariance.

    Not the FE plant's (A, B) embedded the same way: its staircase reaches its last two
    directions at 6e-5 and 2.6e-7 of ||A||, so rotated, its controllable subspace is
    determined only to about 1e-9 / 2.6e-7 and A12 carries that error out of it (a 21st
    direction at 3.5e-5 of ||A||, measured): the rank of that plant is a tolerance's
    call, which is what the Krylov xfail above records."""
    rng = np.random.default_rng(22)
    n1, n2, m = 12, 6, 3
    Ab = np.block([[rng.normal(size=(n1, n1)), rng.normal(size=(n1, n2))],
                   [np.zeros((n2, n1)), rng.normal(size=(n2, n2))]])
    Bb = np.vstack([rng.normal(size=(n1, m)), np.zeros((n2, m))])
    Qr, _ = np.linalg.qr(rng.normal(size=(n1 + n2, n1 + n2)))
    A, B = Qr @ Ab @ Qr.T, Qr @ Bb
    V = lqr.staircase_basis(A, B)
    assert V.shape[1] == n1
    # the span is Qr's first n1 columns: no component along the other n2
    assert np.abs(Qr[:, n1:].T @ V).max() < INVARIANCE
    Pv = V @ V.T
    assert np.abs(Pv @ B - B).max() < INVARIANCE * np.abs(B).max()
    assert np.abs(Pv @ A @ V - A @ V).max() < INVARIANCE * np.abs(A).max()


def _steady_error(m, table, basis, integral_time_s: float) -> float:
    """Mean altitude error over the last 30 s of 150 s of the LQR on track, the plant
    pushed by a constant 60 N downward force the controller knows nothing of (an
    injected fault: not in its model, its trim or its design)."""
    from pipeline.options import CaseOptions, PlantOptions
    from pipeline.sim.loop import drive
    from pipeline.sim.simulate import prepare

    case = CaseOptions.from_dict({"controller": "lqr", "allocation": "constrained",
                                  "feedforward": "keep_restoring", "duration_s": 150.0,
                                  "observer": False,
                                  "lqr": {"integral_time_s": integral_time_s}})
    s = prepare(m, table, basis, case)
    fault = np.zeros(6 + basis.sizes["mode"])
    fault[2] = 60.0  # N, body z (down)
    P, _ = build_plant(m, table, basis, PlantOptions(fault=tuple(fault)))
    r = drive(P, s.ctrl._replace(model=s.ctrl.model), s.x0, 0.01, s.resolved.n_steps, 1,
              s.bounds, 1, 0)
    assert r.status == 0
    t = np.arange(r.last + 1) * 0.01
    dz = r.history.X_ref[:, 2] - r.history.X_meas[:, 2]
    return float(np.mean(dz[t >= t[-1] - 30.0]))


def test_integral_action_removes_a_steady_offset(artifacts):
    """A steady disturbance the design does not know: without integral action the LQR
    holds it with a steady altitude offset (the proportional gain needs an error to
    push); with it the offset decays (a type-1 loop)."""
    m, table, basis = artifacts
    p_only = _steady_error(m, table, basis, 0.0)
    pi = _steady_error(m, table, basis, 30.0)
    assert abs(p_only) > 0.05  # metres: a real offset without it
    assert abs(pi) < 0.05 * abs(p_only)
