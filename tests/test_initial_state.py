"""The initial state's deformation (``initial_deformation``): a vehicle already flying the
track is statically deflected; started undeformed, its loads are a step the structure
rings from."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.core.layout import MODES
from pipeline.options import CaseOptions
from pipeline.sim.simulate import prepare, simulate
from pipeline.sim.trim import trim

pytestmark = pytest.mark.numeric

CASE = {"controller": "lqr", "allocation": "constrained", "feedforward": "keep_restoring",
        "duration_s": 2.0}


def _modes(reference_data, deformation: str) -> tuple[np.ndarray, np.ndarray]:
    vehicle, table, basis = reference_data
    case = CaseOptions.from_dict({**CASE, "initial_deformation": deformation})
    s = prepare(vehicle, table, basis, case)
    nq = basis.sizes["mode"]
    q = simulate(vehicle, table, basis, case).to_xarray()["X"].values[:, 6:6 + nq]
    return s.x0[MODES:MODES + nq], q


def test_a_trimmed_start_is_at_the_static_deflection_and_stays(reference_data):
    """x(0)'s modes are those of the plant's own trim at the track's speed (independently
    trimmed here), and under the LQR, whose design point is that trim, they stay there
    (a static equilibrium: no ringing), where an undeformed start rings by the deflection's
    own size."""
    vehicle, table, basis = reference_data
    s = prepare(vehicle, table, basis, CaseOptions.from_dict(CASE))
    nq = basis.sizes["mode"]
    rc = s.resolved
    q_trim = trim(s.plant, rc.speed_m_s, rc.psi_ref_rad).x[MODES:MODES + nq]
    assert np.abs(q_trim).max() > 0.1  # the hull is deflected at trim (m kg^1/2)
    q0, q = _modes(reference_data, "trim")
    np.testing.assert_allclose(q0, q_trim, rtol=1e-9, atol=1e-12)
    scale = np.abs(q_trim).max()
    assert np.abs(q - q_trim).max() < 1e-3 * scale
    q0_u, q_u = _modes(reference_data, "undeformed")
    assert np.all(q0_u == 0.0)
    assert np.abs(q_u - q_trim).max() > 0.1 * scale  # the step's transient


def test_from_rest_the_start_stays_undeformed(reference_data):
    """At rest there is no airload to be deflected by: the option leaves it undeformed."""
    vehicle, table, basis = reference_data
    case = CaseOptions.from_dict({**CASE, "initial": "rest", "initial_deformation": "trim",
                                  "outside_table": "flag"})
    s = prepare(vehicle, table, basis, case)
    assert np.all(s.x0[MODES:] == 0.0)
