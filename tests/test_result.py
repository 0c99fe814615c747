"""The result objects (issue 23 §3): a simulated case is a SimulationResult with named
fields and ``to_xarray()``; the metrics are defined once (pipeline.sim.run_metrics.METRICS)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.core.layout import MODES, POS
from pipeline.metrics import LOOP_METRICS, WRENCH_METRICS
from pipeline.options import CaseOptions
from pipeline.sim import run_metrics as rm
from pipeline.sim.simulate import simulate


def test_the_metrics_are_defined_once_in_array_order():
    assert [i for i, *_ in rm.METRICS] == list(range(rm.NF))
    assert rm.FIXED[rm.M_RMS_POS_LAST] == "rms_position_error_last100s_m"
    assert rm.FIXED[rm.M_MAX_DISP] == "max_disp_m"
    assert LOOP_METRICS == rm.FIXED[rm.M_RMS_POS:rm.M_WRENCH]
    assert WRENCH_METRICS == rm.FIXED[rm.M_WRENCH:] and len(WRENCH_METRICS) == 9
    assert all(unit and meaning for _, _, unit, meaning in rm.METRICS)


def test_a_run_is_a_result_with_named_fields(reference_data):
    vehicle, table, basis = reference_data
    r = simulate(vehicle, table, basis, CaseOptions.from_dict(
        {"controller": "ttc", "duration_s": 2.0}), name="ttc")
    assert r.success and r.status == "ok" and r.message == "ok" and r.name == "ttc"
    nq = basis.sizes["mode"]
    n_prop = vehicle.n_propellers
    assert r.time.shape == (201,) and r.time[-1] == pytest.approx(2.0)
    assert r.states.shape == (201, 13 + 2 * nq)
    assert r.inputs.shape == (201, 2 * n_prop) and r.outputs.shape == (201, 6 + nq)
    ds = r.to_xarray()
    np.testing.assert_array_equal(ds["position"].values, r.states[:, POS:POS + 3])
    np.testing.assert_array_equal(ds["q"].values, r.states[:, MODES:MODES + nq])
    f = np.hypot(r.inputs[:, :n_prop], r.inputs[:, n_prop:])
    np.testing.assert_allclose(ds["f"].values, f, rtol=1e-15)
    np.testing.assert_array_equal(ds["X"].values, r.outputs)
    assert dict(zip(ds["metric"].values, ds["loop_metrics"].values)) == r.metrics
    assert r.metrics["rms_position_error_m"] > 0 and ds.attrs["status"] == "ok"
    # the controller's state the run ended in: the actuators hold the last applied thrust
    np.testing.assert_array_equal(r.controller_state.T[:, 0], r.inputs[-1, :n_prop])


def test_a_failed_run_says_so_in_its_fields(reference_data):
    vehicle, table, basis = reference_data
    r = simulate(vehicle, table, basis, CaseOptions.from_dict(
        {"controller": "sec", "observer_gain": 1000.0, "duration_s": 6.0}), name="bad")
    assert not r.success and r.status.startswith("numerical failure")
    assert "Lambda Ts = 10" in r.message
    assert r.time[-1] < 6.0 and np.isfinite(r.states).all()
    assert r.to_xarray().attrs["stop_reason"] == r.message
