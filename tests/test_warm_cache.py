"""The workflow's first simulation job compiles every path of the loop once
(pipeline.warm): each runs, on its own and batched, without a numerical failure, and
so does the analysis stage's linearisation; what numba compiles is logged as it finishes."""

from __future__ import annotations

import math

from pipeline.warm import ANALYSIS, CASES, warm


def test_every_compiled_path_runs(reference_data, caplog):
    caplog.set_level("INFO", logger="pipeline.warm")
    times = warm(*reference_data)
    assert set(times) == {*CASES, "batch", ANALYSIS}
    assert all(math.isfinite(t) and t >= 0 for t in times.values())
    statuses = [r.getMessage() for r in caplog.records if "compiled path" in r.getMessage()]
    assert len(statuses) == len(CASES) + 2
    assert all(m.endswith("(ok)") for m in statuses if m.split()[2].rstrip(":") in CASES), \
        statuses
    assert any(m.startswith(f"compiled path {ANALYSIS}:") and m.endswith(" states)")
               for m in statuses), statuses
    summary = [r.getMessage() for r in caplog.records if "functions compiled" in r.getMessage()]
    assert len(summary) == 1, summary
