"""Wind models (inertial frame, m/s), sampled once before a run.

- ``none``;
- ``steady``: a constant wind of ``speed_m_s`` from azimuth ``from_deg``
  (meteorological: the direction it blows FROM, clockwise from north);
- ``gust``: the discrete (1 - cos) gust of MIL-F-8785C / CS-25.341:
  w(t) = A/2 (1 - cos(2 pi (t - t0) V / L)) for t0 <= t <= t0 + L / V,
  amplitude ``amplitude_m_s`` along the unit vector given by ``azimuth_deg``
  and ``elevation_deg`` (positive down), gust length ``length_m``;
- ``turbulence``: Dryden spectra (MIL-F-8785C) for the longitudinal, lateral
  and vertical components along the flight direction, intensities
  ``sigma_m_s``, scale lengths ``length_m`` (default 200 m, low altitude
  form; the reference flies at 20 km where real turbulence is weaker), a
  seeded white-noise input shaped by the exact discretisation of the
  filters (scipy.signal).
"""

from __future__ import annotations

import numpy as np

from ..options import WindOptions, WindType


def _unit(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    a, e = np.deg2rad(azimuth_deg), np.deg2rad(elevation_deg)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def wind_series(w: WindOptions, duration_s: float, dt: float, airspeed_m_s: float,
                heading_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample the wind ``w`` on [0, duration] every dt: (t (n,), w (n, 3)), inertial, m/s."""
    if w.type == WindType.NONE:
        return np.zeros(0), np.zeros((0, 3))
    t = np.arange(0.0, duration_s + dt / 2, dt)
    if w.type == WindType.STEADY:
        frm = np.deg2rad(w.from_deg)
        v = -w.speed_m_s * np.array([np.cos(frm), np.sin(frm), 0.0])
        return t, np.tile(v, (t.size, 1))
    V = max(airspeed_m_s, 0.5)
    if w.type == WindType.GUST:
        A = w.amplitude_m_s
        L = w.gust_length_m
        u = _unit(w.azimuth_deg, w.elevation_deg)
        tau = (t - w.start_s) * V / L
        mag = np.where((tau >= 0) & (tau <= 1), 0.5 * A * (1 - np.cos(2 * np.pi * tau)), 0.0)
        return t, mag[:, None] * u[None, :]
    sig = np.broadcast_to(np.asarray(w.sigma_m_s, float), (3,))
    from scipy import signal  # here: 0.6 s of import every simulation job paid for nothing

    L = np.broadcast_to(np.asarray(w.turbulence_length_m, float), (3,))
    rng = np.random.default_rng(int(w.seed))
    comps = []
    for k in range(3):
        tau = L[k] / V
        if k == 0:
            num, den = [sig[k] * np.sqrt(2 * L[k] / (np.pi * V))], [tau, 1.0]
        else:
            num = [sig[k] * np.sqrt(L[k] / (np.pi * V)) * np.sqrt(3) * tau,
                   sig[k] * np.sqrt(L[k] / (np.pi * V))]
            den = [tau**2, 2 * tau, 1.0]
        b, a, _ = signal.cont2discrete((num, den), dt, method="zoh")
        # the MIL-F-8785C forms are one-sided PSDs in rad/s: unit-intensity white noise
        # through them has variance sigma^2 / pi, hence the sqrt(pi)
        white = rng.standard_normal(t.size) * np.sqrt(np.pi / dt)
        comps.append(signal.lfilter(np.ravel(b), np.ravel(a), white))
    along = np.array([np.cos(heading_rad), np.sin(heading_rad), 0.0])
    lateral = np.array([-np.sin(heading_rad), np.cos(heading_rad), 0.0])
    v = (comps[0][:, None] * along + comps[1][:, None] * lateral
         + comps[2][:, None] * np.array([0.0, 0.0, 1.0]))
    return t, v
