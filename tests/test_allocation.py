"""Allocation methods on the reference allocation matrices (MODEL.md §4, issue 5 tests)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.core.geometry import allocation_matrix
from pipeline.core.parts import Allocator, Limits, sizes
from pipeline.options import Allocation
from pipeline.sim.allocation import allocate
from pipeline.sim.build import allocation_weights, build_plant
from pipeline.sim.scratch import alloc_scratch, controller_state

FMAX = 500.0


@pytest.fixture(scope="module")
def artifacts(reference_data):
    return reference_data


@pytest.fixture(scope="module")
def matrices(artifacts):
    v, table, basis = artifacts
    P, _ = build_plant(v, table, basis)
    nq, _ = sizes(P)
    rng = np.random.default_rng(5)
    B0 = allocation_matrix(P.mounts, np.zeros(nq), 0)
    Bd = allocation_matrix(P.mounts, rng.normal(0, 0.1, nq), 1)
    return B0, Bd


def _limits(f_max=FMAX, f_min=0.0, mu=(-np.pi, np.pi)):
    full = mu[1] - mu[0] >= 2 * np.pi - 1e-12
    return Limits(f_min=f_min, f_max=f_max, mu_min=mu[0], mu_max=mu[1],
                        full_circle=1 if full else 0, mu_rate_max=np.inf, tau_f=0.0)


def _allocator(kind, B, W=None, qp_iter=3000, qp_tol=1e-10):
    return Allocator(kind=kind.code, deformed=1, rows=B.shape[0], B0_pinv=np.linalg.pinv(B),
                           W=allocation_weights(B) if W is None else W, qp_iter=qp_iter,
                           qp_tol=qp_tol, damping=0.0)


def _state(nq, n_prop):
    """A controller's state from rest (no previous thrust, identity warm starts)."""
    return controller_state(np.zeros(3 * (6 + nq)), nq, n_prop, 0)


def prioritized(B, F):
    """The prioritized allocation's command (before any limit)."""
    nq, n_prop = B.shape[0] - 6, B.shape[1] // 2
    Tcmd, _, _, status = allocate(_allocator(Allocation.PRIORITIZED, B), _limits(np.inf), B, F,
                                  _state(nq, n_prop), alloc_scratch(nq, n_prop),
                                  np.zeros(2 * n_prop))
    assert status == 0
    return Tcmd


def constrained(B, F, W, f_max, limits=None):
    """The constrained allocation's applied thrust T_xz and active set, from rest."""
    nq, n_prop = B.shape[0] - 6, B.shape[1] // 2
    _, Tv, sat, _ = allocate(_allocator(Allocation.CONSTRAINED, B, W),
                             limits or _limits(f_max), B, F, _state(nq, n_prop),
                             alloc_scratch(nq, n_prop), np.zeros(2 * n_prop))
    return np.r_[Tv[:, 0], Tv[:, 1]], sat


def test_prioritized_reproduces_any_achievable_rigid_wrench(matrices):
    rng = np.random.default_rng(0)
    for B in matrices:
        for _ in range(20):
            Fr = B[:6] @ rng.normal(0, 200, 12)  # achievable rigid wrench
            F = np.concatenate([Fr, rng.normal(0, 50, B.shape[0] - 6)])  # any modal demand
            T = prioritized(B, F)
            np.testing.assert_allclose(B[:6] @ T, Fr, atol=1e-8 * np.abs(Fr).max())
            # the modal part lives in the null space of the rigid rows
            Tr = np.linalg.pinv(B[:6]) @ Fr
            np.testing.assert_allclose(B[:6] @ (T - Tr), 0.0, atol=1e-8 * np.abs(Fr).max())


def test_prioritized_modal_rows_get_what_the_null_space_allows(matrices):
    B = matrices[1]
    rng = np.random.default_rng(1)
    F = np.concatenate([B[:6] @ rng.normal(0, 100, 12), rng.normal(0, 20, B.shape[0] - 6)])
    T = prioritized(B, F)
    N = np.eye(12) - np.linalg.pinv(B[:6]) @ B[:6]
    best = np.linalg.lstsq(B[6:] @ N, F[6:] - B[6:] @ (np.linalg.pinv(B[:6]) @ F[:6]),
                           rcond=None)[0]
    resid_best = np.linalg.norm(B[6:] @ (np.linalg.pinv(B[:6]) @ F[:6] + N @ best) - F[6:])
    assert np.linalg.norm(B[6:] @ T - F[6:]) <= resid_best * (1 + 1e-9) + 1e-9


def test_constrained_never_exceeds_the_limit_and_beats_clipping(matrices):
    rng = np.random.default_rng(2)
    for B in matrices:
        W = allocation_weights(matrices[0])
        for _ in range(10):
            F = B @ rng.normal(0, 600, 12)
            Tp = np.linalg.pinv(B) @ F
            F = F * 2.0 * FMAX / np.hypot(Tp[:6], Tp[6:]).max()  # pinv asks for 2 x 500 N
            T, act = constrained(B, F, W, FMAX)
            f = np.hypot(T[:6], T[6:])
            assert f.max() <= FMAX * (1 + 1e-9)
            assert set(np.flatnonzero(act)) == set(np.flatnonzero(f >= FMAX * (1 - 1e-9)))
            # clipping the pseudo-inverse (the paper) is a feasible point: no better
            Tp = np.linalg.pinv(B) @ F
            fp = np.hypot(Tp[:6], Tp[6:])
            scale = np.where(fp > FMAX, FMAX / fp, 1.0)
            Tc = Tp * np.concatenate([scale, scale])
            cost = np.linalg.norm(W * (B @ T - F))
            assert cost <= np.linalg.norm(W * (B @ Tc - F)) * (1 + 1e-6)
    # a demand twice what the six propellers can give at best: limits must bind
    B = matrices[0]
    F = np.zeros(B.shape[0])
    F[0] = 2 * 6 * FMAX
    T, act = constrained(B, F, allocation_weights(B), FMAX)
    assert act.all()
    np.testing.assert_allclose(T[:6], FMAX, rtol=1e-6)  # all forward, at the limit


def test_constrained_equals_pinv_when_nothing_saturates(artifacts):
    from pipeline.options import CaseOptions
    from pipeline.sim.simulate import simulate

    m, table, basis = artifacts
    opts = {"controller": "sec", "deformed_allocation": False, "duration_s": 3.0}
    a = simulate(m, table, basis, CaseOptions.from_dict({"allocation": "pinv", **opts}),
                 "a").to_xarray()
    b = simulate(m, table, basis, CaseOptions.from_dict({"allocation": "constrained", **opts}),
                 "b").to_xarray()
    unsat = a["saturated"].values.sum(axis=1) == 0
    assert unsat.sum() > 10  # the first samples do not saturate
    k = int(np.argmax(~unsat)) if (~unsat).any() else unsat.size
    np.testing.assert_allclose(a["f"].values[:k], b["f"].values[:k], rtol=1e-9, atol=1e-9)
