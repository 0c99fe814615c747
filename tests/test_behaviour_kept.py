"""The restructured core keeps the behaviour of the one it replaced (issue 15).

``tests/data/metrics_3313e02_nonchaotic.parquet`` holds the metrics of every configured
case of both shipped datasets, 300 s each, computed by the previous implementation of
the compiled core (commit 3313e02: flat positional tuples, the allocations outside the
kernel, metrics computed twice) on the same fit artifacts, for the cases that are not
chaotic: those whose metrics moved by less than 1e-3 relative when the start was moved
by 1 um (the ``chaos_rel`` column; the saturated SEC presets move by 2e-2 to 5e3 and
are left out, since their single trajectory is not a reproducible quantity,
docs/simulation.md). The new core must give the same numbers to 1e-9 (relative, or
absolute in SI units for quantities that are zero up to rounding, such as the
theoretical fault of the paper's thrust model).

The reference is another implementation's output, not this code's own: a regression
check of the restructuring. It runs every case with the previous core's mass model
(``mass_model: table1, added_mass: manifest``), which is no longer the default.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pipeline.config import dataset_config, load_config
from pipeline.options import CaseOptions
from pipeline.sim.batch import run_batch

from conftest import REPO

BEFORE = pd.read_parquet(REPO / "tests" / "data" / "metrics_3313e02_nonchaotic.parquet")
CFG = load_config(REPO / "config.yaml")
LEGACY = {"thrust_model": "paper", "mount_shapes": "axis", "open_loop_thrust": "drag",
          "mass_model": "table1", "added_mass": "manifest", "heaviness_N": 0.0}
"""The physics of the previous core, which issues 16 and 17 changed on purpose (the plant's
truth is the full thrust model on the outrigger shapes; one FE mass model with Lamb's
added mass; the open loop's thrust is the trim; the LQR has integral action; the buoyancy
is the manifest's, on skyship_b its displaced air, not the weight): still available, and
still the same."""


def legacy(case: dict) -> dict:
    """A configured case with the previous core's physics and laws."""
    out = {**LEGACY, **case}
    if case.get("controller") == "lqr":
        out["lqr"] = {**case.get("lqr", {}), "integral_time_s": 0.0, "trim": "drag"}
    return out
LOOP = ["simulated_s", "rms_position_error_m", "rms_position_error_last100s_m",
        "final_position_error_m", "max_position_error_m", "rms_yaw_error_rad",
        "final_yaw_error_rad", "final_pitch_rad", "max_abs_pitch_rad", "altitude_change_m",
        "max_altitude_change_m", "saturation_fraction", "saturation_fraction_per_propeller",
        "thrust_effort_N", "rms_disp_mean_m", "final_disp_mean_m"]


@pytest.mark.parametrize("dataset", sorted(BEFORE.dataset.unique()))
def test_non_chaotic_cases_keep_their_metrics(dataset, reference_data, skyship_b_data):
    vehicle, table, basis = {"reference": reference_data, "skyship_b": skyship_b_data}[dataset]
    before = BEFORE[BEFORE.dataset == dataset].set_index("case")
    cases = dataset_config(CFG, dataset)["cases"]
    names = list(before.index)
    opts = [CaseOptions.from_dict(legacy(cases[n])) for n in names]
    got = run_batch(vehicle, table, basis, opts, names, threads=2).set_index("case")
    cols = [c for c in LOOP if c in before.columns]  # (the old single case had no maxima)
    cols += [c for c in before.columns if c.startswith(("rms_disp_T", "rms_q"))]
    assert len(cols) >= 20
    bad = []
    for n in names:
        assert got.loc[n, "status"] == before.loc[n, "status"], n
        for c in cols:
            a, b = float(before.loc[n, c]), float(got.loc[n, c])
            if not abs(a - b) <= 1e-9 * abs(a) + 1e-9:
                bad.append((n, c, a, b))
    assert not bad, json.dumps(bad[:10])
    assert len(names) >= 10 and np.isfinite(got[cols].to_numpy(float)).all()
