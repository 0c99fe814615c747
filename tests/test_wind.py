"""Wind models: the (1 - cos) gust shape, Dryden intensities, steady direction, bad options."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.errors import ConfigError
from pipeline.options import WindOptions
from pipeline.sim.wind import wind_series as _series


def wind_series(spec, *a):
    return _series(WindOptions.from_dict(spec), *a)


def test_gust_shape_and_timing():
    t, w = wind_series({"type": "gust", "amplitude_m_s": 3.0, "length_m": 50.0,
                        "start_s": 10.0, "azimuth_deg": 90.0, "elevation_deg": 0.0},
                       60.0, 0.01, 5.0, 0.0)
    mag = np.linalg.norm(w, axis=1)
    assert mag[t < 10.0].max() == 0.0 and mag[t > 20.0 + 1e-9].max() == 0.0  # L / V = 10 s
    k = np.argmax(mag)
    assert t[k] == pytest.approx(15.0, abs=0.011) and mag[k] == pytest.approx(3.0, rel=1e-6)
    np.testing.assert_allclose(w[k] / mag[k], [0.0, 1.0, 0.0], atol=1e-12)  # towards east


def test_steady_wind_blows_from_its_azimuth():
    _, w = wind_series({"type": "steady", "speed_m_s": 4.0, "from_deg": 90.0}, 1.0, 0.1,
                       5.0, 0.0)
    np.testing.assert_allclose(w[0], [0.0, -4.0, 0.0], atol=1e-12)  # from the east: westward


def test_dryden_intensity_and_seed():
    spec = {"type": "turbulence", "sigma_m_s": 1.0, "length_m": 50.0, "seed": 3}
    t, w = wind_series(spec, 4000.0, 0.05, 5.0, 0.3)
    std = w[t > 100].std(axis=0)
    # horizontal components mix along-track and lateral, each of unit intensity
    assert np.hypot(std[0], std[1]) == pytest.approx(np.sqrt(2), rel=0.15)
    assert std[2] == pytest.approx(1.0, rel=0.15)
    _, w2 = wind_series(spec, 4000.0, 0.05, 5.0, 0.3)
    np.testing.assert_array_equal(w, w2)
    _, w3 = wind_series(dict(spec, seed=4), 4000.0, 0.05, 5.0, 0.3)
    assert not np.allclose(w, w3)


def test_bad_wind_options():
    with pytest.raises(ConfigError, match="'hurricane' is not one of"):
        wind_series({"type": "hurricane"}, 1.0, 0.1, 5.0, 0.0)
    with pytest.raises(ConfigError, match="amplitud"):
        wind_series({"type": "gust", "amplitud_m_s": 1.0}, 1.0, 0.1, 5.0, 0.0)
