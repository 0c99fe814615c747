"""The default physics keeps its behaviour across restructurings, on any CPU (issue 22).

``tests/data/behaviour_default.parquet`` (scripts/behaviour_reference.py) holds the
metrics of every case both shipped datasets run, 300 s each through the batch, with the
default physics, and each metric's measured sensitivity: the largest change it shows when
the start is moved at the rounding level (1e-9 m, 1e-9 rad) or the code runs under the
second rounding configuration (tests/other_cpu.py). It is a regression reference (what a
restructuring must keep), not an oracle of the physics: the physics is checked by the
tests that compare with closed forms, conservation and independent implementations.

Tolerance (docs/testing.md, the policy): 100 sensitivities, at least 1e-8 of the value
and 1e-12 absolute. The factor was measured: between an Intel Xeon and an AMD EPYC the
metrics of the previous physics differed by up to 35 sensitivities (skyship_b sec_lqr)
and 12.5 (open_loop_low). A case whose RMS position error has a relative sensitivity
above 1e-4 is chaotic (the saturated SEC presets, the tumbling sec_lqr_actuators): its
single trajectory is not a reproducible quantity and its statuses only are compared
(the ensembles judge it); so is, per metric, a metric as sensitive as that.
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

REFERENCE = pd.read_parquet(REPO / "tests" / "data" / "behaviour_default.parquet")
CFG = load_config(REPO / "config.yaml")
FACTOR = 100.0
REL_FLOOR = 1e-8
ABS_FLOOR = 1e-12
UNREPRODUCIBLE = 1e-4


def tolerance(value: np.ndarray, sensitivity: np.ndarray) -> np.ndarray:
    """The policy's tolerance of a stored metric (module docstring)."""
    return np.maximum(FACTOR * sensitivity, REL_FLOOR * np.abs(value)) + ABS_FLOOR


@pytest.mark.numeric
@pytest.mark.parametrize("dataset", sorted(REFERENCE.dataset.unique()))
def test_every_case_keeps_its_metrics(dataset, reference_data, skyship_b_data, record_property):
    vehicle, table, basis = {"reference": reference_data, "skyship_b": skyship_b_data}[dataset]
    ref = REFERENCE[REFERENCE.dataset == dataset]
    cases = dataset_config(CFG, dataset)["cases"]
    names = sorted(ref.case.unique())
    got = run_batch(vehicle, table, basis, [CaseOptions.from_dict(cases[n]) for n in names],
                    names, threads=2).set_index("case")
    bad, worst, compared = [], (0.0, ""), 0
    for n, g in ref.groupby("case"):
        assert got.loc[n, "status"] == g.status.iloc[0], n
        if g.chaotic.iloc[0]:
            continue
        rel = g.sensitivity / np.maximum(np.abs(g.value), 1e-300)
        keep = g[(rel <= UNREPRODUCIBLE) | (np.abs(g.value) <= ABS_FLOOR)]
        new = got.loc[n, keep.metric].to_numpy(float)
        old = keep.value.to_numpy(float)
        tol = tolerance(old, keep.sensitivity.to_numpy(float))
        with np.errstate(invalid="ignore"):
            ok = (np.abs(new - old) <= tol) | (np.isnan(new) & np.isnan(old))
        compared += len(keep)
        for m, a, b, t, y in zip(keep.metric, old, new, tol, ok):
            if not y:
                bad.append((n, m, a, b, t))
            elif np.isfinite(a) and abs(a) > ABS_FLOOR and abs(b - a) / abs(a) > worst[0]:
                worst = (abs(b - a) / abs(a), f"{n} {m}")
    print(f"{dataset}: {compared} metrics of {ref.case.nunique()} cases compared; largest "
          f"relative difference from the stored reference {worst[0]:.3g} ({worst[1]})")
    record_property("largest_relative_difference", float(worst[0]))
    assert compared >= 100, compared
    assert not bad, json.dumps(bad[:10])


def test_the_reference_names_every_case_the_datasets_run():
    """A case added to config.yaml's run lists is added to the reference (rerun the script)."""
    for ds in ("reference", "skyship_b"):
        c = dataset_config(CFG, ds)
        names = set(c.get("run_cases") or c["cases"])
        assert names == set(REFERENCE[REFERENCE.dataset == ds].case), (
            f"{ds}: run scripts/behaviour_reference.py after changing the cases")
