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
from pipeline.options import DOUBLE_VARIABLES, SimOutputOptions, bitround
from pipeline.sim.stage import run_case

CASE = {"controller": "sec", "duration_s": 20.0}
SINGLE_EPS = 2.0 ** -24
"""IEEE single's unit roundoff: a stored value is within this of the double, relatively."""
BITS = SimOutputOptions().significant_bits
ROUND = 2.0 ** -(BITS + 1) + SINGLE_EPS
"""A rounded history's bound: BitRound to BITS bits after the cast to single."""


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
        assert s["f"].encoding["dtype"] == np.float32 and d["f"].dtype == np.float64
        assert s["X"].encoding["dtype"] == np.float64  # a tracked position: kept double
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
        # the tracked positions bit for bit (their difference is the tracking error), every
        # other history within its stated rounding of the double, and marked as rounded
        rounded = 0
        for v in d.data_vars:
            if d[v].dtype.kind != "f":
                continue
            a, b = s[v].values.astype(float), d[v].values
            fin = np.isfinite(b)
            assert np.array_equal(fin, np.isfinite(a)), v
            if v in DOUBLE_VARIABLES:
                assert s[v].encoding["dtype"] == np.float64, v
                if "channel" not in d[v].dims:
                    np.testing.assert_array_equal(a, b, err_msg=v)
                    continue
                pos = np.isin(d[v]["channel"].values.astype(str), ["x", "y", "z"])
                np.testing.assert_array_equal(a[:, pos], b[:, pos], err_msg=v)
                # its angles and modal channels rounded in double as the single ones are
                assert s[v].attrs["rounded_significant_bits"] == BITS
                x, y = a[:, ~pos], b[:, ~pos]
                ok = np.isfinite(y)
                assert np.all(np.abs(x[ok] - y[ok]) <= 2.0 ** -(BITS + 1) * np.abs(y[ok])), v
                assert np.any(x != y), v
                continue
            assert s[v].attrs["_QuantizeBitRoundNumberOfSignificantBits"] == BITS, v
            assert np.all(np.abs(a[fin] - b[fin]) <= ROUND * np.abs(b[fin]) + 1e-300), v
            rounded += 1
        assert rounded >= 15 and {"position", "X", "X_ref"} <= set(d.data_vars)
        np.testing.assert_array_equal(s["time"].values, d["time"].values)


def test_single_precision_is_what_makes_the_file_small(stored):
    n_single, n_double = stored["single"].stat().st_size, stored["double"].stat().st_size
    # 20 s at 100 Hz: the histories of double are about 2.4 MB, the default about 0.8 MB
    # (a 300 s case: 35 MB -> 3.6-8.6 MB, docs/benchmarks.md); half of the double is the
    # most single alone could give, the positions kept double take some of it back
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


@pytest.mark.parametrize("bits", [1, 7, 14, 22, 23])
def test_bitround_keeps_its_bound_at_every_scale(bits):
    """Within 2^-(bits + 1) of the single value, relatively, from 1e-30 to 1e30, both
    signs; fewer distinct mantissas (what makes it compress); inf, NaN and zero kept; the
    largest single stays finite (a carry into the exponent is not taken)."""
    d = bitround(np.array([np.pi, -1e300, 1e-300, np.inf]), bits, np.float64)
    assert d.dtype == np.float64 and d[3] == np.inf
    assert np.all(np.abs(d[:3] - [np.pi, -1e300, 1e-300]) <= 2.0 ** -(bits + 1)
                  * np.abs([np.pi, 1e300, 1e-300]))
    rng = np.random.default_rng(7)
    x = (rng.uniform(1, 2, 4000) * 10.0 ** rng.integers(-30, 30, 4000)
         * rng.choice([-1, 1], 4000)).astype(np.float32)
    y = bitround(x, bits)
    assert y.dtype == np.float32
    rel = np.abs(y.astype(float) - x.astype(float)) / np.abs(x.astype(float))
    assert rel.max() <= 2.0 ** -(bits + 1) * (1 + 1e-9)
    low = (y.view(np.uint32) & np.uint32((1 << (23 - bits)) - 1)) if bits < 23 else 0
    assert np.all(low == 0)
    if bits < 23:
        assert rel.max() > 2.0 ** -(bits + 3)  # it did round (the bound is reached closely)
    special = np.array([np.inf, -np.inf, np.nan, 0.0, -0.0, np.finfo(np.float32).max],
                       np.float32)
    z = bitround(special, bits)
    assert z[0] == np.inf and z[1] == -np.inf and np.isnan(z[2]) and z[3] == 0 and z[4] == 0
    top = float(np.finfo(np.float32).max)
    assert np.isfinite(z[5]) and z[5] >= top * (1 - 2.0 ** -(bits + 1))


@pytest.mark.parametrize("bad, column", [({"precision": "half"}, "sim_output.precision"),
                                         ({"complevel": 12}, "sim_output.complevel"),
                                         ({"complevel": True}, "sim_output.complevel"),
                                         ({"significant_bits": 0},
                                          "sim_output.significant_bits"),
                                         ({"significant_bits": 24},
                                          "sim_output.significant_bits"),
                                         ({"level": 4}, "sim_output")])
def test_bad_storage_options_name_the_key(bad, column):
    with pytest.raises(ConfigError) as e:
        SimOutputOptions.from_dict(bad)
    assert e.value.column == column
