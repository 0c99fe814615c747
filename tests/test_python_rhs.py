"""The plain-NumPy right-hand side equals the compiled plant's (an independent implementation).

:func:`oracle_rhs.rhs_python` (tests/oracle_rhs.py) is written again from MODEL.md §3
without numba; on random states (inside and outside the aerodynamic table,
deformed, spinning), both thrust models, with and without wind, it must give
the compiled :func:`pipeline.sim.plant.rhs` to round-off, and so must its
pieces (aerodynamic loads, thrust wrench, the forces without thrust).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from oracle_rhs import aero, generalised_force, rhs_python, thrust

from pipeline.core.codes import AERODYNAMIC, MODELLED
from pipeline.core.layout import n_state
from pipeline.core.parts import sizes
from pipeline.core.rigid import quat_to_R
from pipeline.options import PlantOptions, ThrustModel
from pipeline.sim.build import build_plant
from pipeline.sim.forces import generalized_forces, thrust_wrench
from pipeline.sim.plant import rhs

RTOL = 1e-10


@pytest.fixture(scope="module")
def artifacts(reference_data):
    return reference_data


def _wind(rng):
    """A gusty inertial wind sampled every 0.5 s over 10 s (m/s)."""
    t = np.arange(0.0, 10.0 + 1e-9, 0.5)
    w = np.array([2.0, -1.5, 0.3]) + rng.normal(0.0, 1.0, (t.size, 3))
    return t, w


def _states(P, rng, n=8):
    """Random states and held thrusts: in and out of the table's envelope, deformed."""
    out = []
    for k in range(n):
        nq, n_prop = sizes(P)
        x = np.zeros(n_state(nq))
        x[:3] = rng.normal(0.0, 200.0, 3)
        quat = rng.normal(size=4)
        x[3:7] = quat / np.linalg.norm(quat)
        if k == 0:
            x[7:10] = [0.0, 0.0, 0.0]                  # at rest: no aerodynamic load
        elif k == 1:
            x[7:10] = [30.0, 9.0, -12.0]               # far outside the table (clamped)
        else:
            x[7:10] = [rng.uniform(2.0, 22.0), rng.normal(0.0, 3.0), rng.normal(0.0, 3.0)]
        x[10:13] = rng.normal(0.0, 0.05, 3)
        x[13:13 + nq] = rng.normal(0.0, 0.3, nq)
        x[13 + nq:] = rng.normal(0.0, 1.0, nq)
        Tv = rng.uniform(-400.0, 400.0, (n_prop, 2))
        out.append((float(rng.uniform(-1.0, 11.0)), x, Tv))
    return out


def _close(a, b, what):
    np.testing.assert_allclose(a, b, rtol=RTOL, atol=RTOL * 1e-3 * max(np.abs(b).max(), 1e-300),
                               err_msg=what)


CASES = [("paper", False), ("paper", True), ("full", False), ("full", True)]


@pytest.mark.parametrize(("model", "wind"), CASES, ids=[f"{m}-{'wind' if w else 'calm'}"
                                                        for m, w in CASES])
def test_rhs_python_equals_the_compiled_rhs(artifacts, model, wind):
    m, table, basis = artifacts
    rng = np.random.default_rng(CASES.index((model, wind)))
    wt, wv = _wind(rng) if wind else (None, None)
    tm = ThrustModel(model)
    P, _ = build_plant(m, table, basis, PlantOptions(thrust_model=tm), wt, wv)
    assert P.mounts.model == tm.code
    assert P.wind.t.size == (21 if wind else 0)
    nq, n_prop = sizes(P)
    for t, x, Tv in _states(P, rng):
        R = quat_to_R(x[3:7])
        F_nb = generalized_forces(P, t, x, Tv, AERODYNAMIC)
        w_py, Q_py = aero(P, t, x[7:10], R)
        _close(w_py, F_nb[:6], "aerodynamic wrench")
        _close(Q_py, F_nb[6:], "Q_A")
        q = x[13:13 + nq]
        w_nb, Q_nb, _ = thrust_wrench(P, q, Tv)
        w_py, Q_py = thrust(P, q, Tv, P.mounts.model)
        _close(w_py, w_nb, "thrust wrench")
        _close(Q_py, Q_nb, "Q_T")
        zero = np.zeros((n_prop, 2))
        _close(generalised_force(P, t, x, zero),
               generalized_forces(P, t, x, zero, MODELLED), "F_S + F_I + F_G + F_B + F_A")
        _close(rhs_python(P, t, x, Tv), rhs(P, t, x, Tv), "dx/dt")


def test_rhs_python_sees_what_the_compiled_rhs_sees(artifacts):
    """The check can fail: wind, thrust model and the look-up all change the answer."""
    m, table, basis = artifacts
    rng = np.random.default_rng(7)
    wt, wv = _wind(rng)
    Pw, _ = build_plant(m, table, basis, PlantOptions(thrust_model=ThrustModel.FULL), wt, wv)
    P0, _ = build_plant(m, table, basis, PlantOptions(thrust_model=ThrustModel.PAPER))
    t, x, Tv = _states(P0, rng)[3]
    a, b = rhs(Pw, t, x, Tv), rhs_python(P0, t, x, Tv)
    assert np.abs(a - b).max() > 1e3 * RTOL * np.abs(a).max()


def test_rhs_python_with_options(artifacts):
    """Heaviness, no aerodynamics, Coriolis of M_A on, damping override, injected fault
    (constant and oscillating, where the plant has them)."""
    m, table, basis = artifacts
    rng = np.random.default_rng(3)
    fields = {f.name for f in dataclasses.fields(PlantOptions)}
    kw = dict(heaviness_N=150.0, aero=False, added_mass_coriolis=True, zeta=0.05)
    if "fault" in fields:
        kw["fault"] = tuple(rng.normal(0.0, 50.0, 6 + basis.sizes["mode"]))
    variants = [kw]
    if "fault_omega_rad_s" in fields:
        variants.append({**kw, "fault_omega_rad_s": 2.5})
    for opts in variants:
        P, _ = build_plant(m, table, basis, PlantOptions(**opts))
        for t, x, Tv in _states(P, rng, n=4):
            _close(rhs_python(P, t, x, Tv), rhs(P, t, x, Tv), "dx/dt")
