"""How a run is stored (config.yaml ``sim_output``, issue 27 §3): single precision at the
full rate keeps every metric and every history to its rounding, and is small."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from pipeline.errors import ConfigError
from pipeline.io import write_netcdf
from pipeline.metrics import case_metrics
from pipeline.options import SimOutputOptions
from pipeline.sim.stage import run_case

CASE = {"controller": "sec", "duration_s": 20.0}
SINGLE_EPS = 2.0 ** -24
"""IEEE single's unit roundoff: a stored value is within this of the double, relatively."""


@pytest.fixture(scope="module")
def stored(reference_processed, tmp_path_factory):
    root = tmp_path_factory.mktemp("sim_output")
    ing, fit = reference_processed / "ingest", reference_processed / "fit"
    out = {}
    for label, opts in (("single", {}), ("double", {"precision": "double", "complevel": 0})):
        out[label] = run_case(ing, fit, "sec", CASE, root / f"{label}.nc", output=opts)
    return out


def test_single_precision_keeps_the_metrics_and_the_histories_to_their_rounding(stored):
    with xr.open_dataset(stored["single"]) as s, xr.open_dataset(stored["double"]) as d:
        s, d = s.load(), d.load()
        assert s.attrs["stored_precision"] == "single"
        assert s["X"].encoding["dtype"] == np.float32 and d["X"].dtype == np.float64
        # the metrics were computed before storing: the same numbers, bit for bit, as the
        # double file's and as recomputing them from the double histories
        ms, md = case_metrics(s), case_metrics(d)
        d_fresh = d.copy()
        del d_fresh.attrs["case_metrics"]
        recomputed = case_metrics(d_fresh)
        assert ms.keys() == md.keys() == recomputed.keys()
        for k in md:
            if k == "wall_time_s":
                continue
            a, b, c = ms[k], md[k], recomputed[k]
            if isinstance(b, float) and np.isnan(b):
                assert np.isnan(a) and np.isnan(c), k
            else:
                assert a == b == c, k
        # recomputed from single histories a history metric moves (the storage matters)
        s_fresh = s.copy()
        del s_fresh.attrs["case_metrics"]
        moved = case_metrics(s_fresh)
        assert any(moved[k] != md[k] for k in md if k.startswith("steady_")
                   and np.isfinite(md[k]) and md[k] != 0)
        # every history within single's rounding of the double
        for v in d.data_vars:
            if d[v].dtype.kind != "f":
                continue
            a, b = s[v].values.astype(float), d[v].values
            fin = np.isfinite(b)
            assert np.array_equal(fin, np.isfinite(a)), v
            assert np.all(np.abs(a[fin] - b[fin]) <= SINGLE_EPS * np.abs(b[fin]) + 1e-300), v
        np.testing.assert_array_equal(s["time"].values, d["time"].values)


def test_single_precision_is_what_makes_the_file_small(stored):
    n_single, n_double = stored["single"].stat().st_size, stored["double"].stat().st_size
    # 20 s at 100 Hz: the histories of double are about 2.4 MB, single + zlib 0.99 MB here
    # (a 300 s case compresses better: 35 MB -> 5.2 MB, docs/benchmarks.md); half of the
    # double is the most single alone could give
    assert n_single < 0.5 * n_double, (n_single, n_double)


def test_extreme_values_store_without_an_error(tmp_path):
    """A diverged run's 1e160 overflows single: stored as inf, not an exception; 1e-160
    underflows to 0; the metrics attribute (double) keeps them."""
    v = np.array([1e160, -1e160, 1e-160, 0.0, np.nan, 1.0])
    ds = xr.Dataset({"a": (("time",), v, {"units": "m"})},
                    coords={"time": ("time", np.arange(6.0), {"units": "s"})},
                    attrs={"case_metrics": json.dumps({"max": 1e160})})
    p = write_netcdf(ds, tmp_path / "x.nc", {"stage": "test"},
                     encoding=SimOutputOptions().encoding(ds))
    with xr.open_dataset(p) as r:
        got = r["a"].values
        assert json.loads(r.attrs["case_metrics"]) == {"max": 1e160}
    assert got[0] == np.inf and got[1] == -np.inf and got[2] == 0.0 and got[3] == 0.0
    assert np.isnan(got[4]) and got[5] == 1.0


@pytest.mark.parametrize("bad, column", [({"precision": "half"}, "sim_output.precision"),
                                         ({"complevel": 12}, "sim_output.complevel"),
                                         ({"complevel": True}, "sim_output.complevel"),
                                         ({"level": 4}, "sim_output")])
def test_bad_storage_options_name_the_key(bad, column):
    with pytest.raises(ConfigError) as e:
        SimOutputOptions.from_dict(bad)
    assert e.value.column == column
