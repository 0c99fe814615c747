"""The committed reference dataset equals what the generator writes today."""

from __future__ import annotations

import pytest

from airship_datasets.generate import generate
from pipeline.ingest.stage import ingest

from conftest import REPO, assert_same_dataset

REF = REPO / "data" / "raw" / "reference"
@pytest.mark.slow
def test_regenerated_dataset_equals_committed(tmp_path):
    if not REF.is_dir():
        pytest.fail("data/raw/reference is missing: run python -m airship_datasets reference")
    assert_same_dataset(REF, generate(tmp_path / "reference"))


def test_reference_dataset_contents():
    res = ingest(REF)
    c = res.conditions
    assert c.V.nunique() >= 3 and c.V.between(5, 20).all()
    assert c.alpha_deg.nunique() >= 5 and c.alpha_deg.min() <= -20 and c.alpha_deg.max() >= 20
    assert c.beta_deg.nunique() >= 4 and c.beta_deg.min() == 0 and c.beta_deg.max() >= 30
    h = res.coefficient_histories
    assert (h.groupby(["condition", "coefficient"], observed=True).size() == 121).all()
    m = res.modes
    kinds = set(zip(m.kind, m.order, m.direction))
    for want in [("bending", 1, "y"), ("bending", 1, "z"), ("bending", 2, "y"),
                 ("bending", 2, "z")]:
        assert want in kinds
    assert {"torsion", "axial", "breathing"} <= set(m.kind)
    assert len(m) >= 8 and m.frequency_hz.is_monotonic_increasing
    assert res.mode_shapes.node.nunique() >= 1000
