"""Every configured case runs, on every shipped dataset, on whatever machine runs the
tests (issue 14 §3).

Each case of ``config.yaml`` (all of ``cases``, not only a dataset's ``run_cases``),
with the dataset's overrides merged in, is simulated for a few seconds through the
path a ``sim`` job takes; each sweep's base cases with the sweep's overrides and its
first and last parameter points go through the batch, as a chunk job runs them. A
crash anywhere (an exception, a NaN in the Dataset, a numerical-failure stop) shows
up here rather than in a user's run.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.config import dataset_config, load_config
from pipeline.options import CaseOptions
from pipeline.sim.loop import NUMERICAL, STATUS
from pipeline.sim.simulate import SETUP_FAILED, simulate

from conftest import REPO

CFG = load_config(REPO / "config.yaml")
SMOKE_S = 3.0
FAILED = {STATUS[s] for s in NUMERICAL} | {SETUP_FAILED}


@pytest.fixture(scope="module")
def datasets(reference_data, skyship_b_data, lowalt_a_data):
    out = {"reference": reference_data, "skyship_b": skyship_b_data, "lowalt_a": lowalt_a_data}
    assert set(CFG["datasets"]) <= set(out), "a dataset of config.yaml has no fixture here"
    return out


CASES = [(d, c) for d in CFG["datasets"] for c in sorted(dataset_config(CFG, d)["cases"])]


@pytest.mark.parametrize("dataset,case", CASES, ids=[f"{d}-{c}" for d, c in CASES])
def test_every_configured_case_runs(datasets, dataset, case):
    m, table, basis = datasets[dataset]
    opts = dict(dataset_config(CFG, dataset)["cases"][case])
    opts["duration_s"] = SMOKE_S
    ds = simulate(m, table, basis, CaseOptions.from_dict(opts), name=case).to_xarray()
    assert ds.attrs["status"] not in FAILED, ds.attrs["stop_reason"]
    for name, v in ds.data_vars.items():
        assert np.isfinite(v.values).all(), name
    assert ds.sizes["time"] >= 2


SWEEPS = [(d, s) for d in CFG["datasets"] for s in sorted(CFG.get("sweeps", {}))
          if d in CFG["sweeps"][s].get("datasets", [d])]


@pytest.mark.parametrize("dataset,sweep", SWEEPS, ids=[f"{d}-{s}" for d, s in SWEEPS])
def test_every_sweep_base_runs_in_the_batch(datasets, dataset, sweep):
    """Enabled or not: a sweep a user switches on must not crash on its first chunk."""
    from pipeline.sim.batch import run_batch
    from pipeline.sweeps import expand, resolve

    m, table, basis = datasets[dataset]
    spec = resolve(dataset_config(CFG, dataset), sweep)
    rows = expand(spec)
    ends = rows[rows.point.isin([rows.point.min(), rows.point.max()])]
    opts = []
    for o in ends.options:
        d = json.loads(o)
        d["duration_s"] = SMOKE_S
        opts.append(CaseOptions.from_dict(d))
    df = run_batch(m, table, basis, opts, list(ends.case), threads=2)
    assert len(df) == len(ends)
    bad = df[df.status.isin(FAILED)]
    assert bad.empty, bad[["case", "stop_reason"]].to_dict("records")
