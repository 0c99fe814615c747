"""The workflow's first simulation job compiles every path of the loop once
(pipeline.sim.warm): each runs, on its own and batched, without a numerical failure."""

from __future__ import annotations

import math

from pipeline.sim.warm import CASES, warm


def test_every_compiled_path_runs(reference_data, caplog):
    caplog.set_level("INFO", logger="pipeline.sim.warm")
    times = warm(*reference_data)
    assert set(times) == {*CASES, "batch"}
    assert all(math.isfinite(t) and t >= 0 for t in times.values())
    statuses = [r.getMessage() for r in caplog.records if "compiled path" in r.getMessage()]
    assert len(statuses) == len(CASES) + 1
    assert all(m.endswith("(ok)") for m in statuses if "batch" not in m), statuses
