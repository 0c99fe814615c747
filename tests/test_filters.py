"""Structural filters (pipeline.sim.filters): placed at the fitted modal frequencies,
run by the compiled controller exactly as scipy runs the same sections."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from pipeline.options import FilterOptions
from pipeline.sim.control import filter_into
from pipeline.sim.filters import (
    coupled_frequencies,
    design,
    n_filter_states,
    separated_rate_gains,
)

pytestmark = pytest.mark.numeric

TS = 0.01
K = np.diag([(2 * math.pi * 1.2) ** 2, (2 * math.pi * 3.45) ** 2, 0.0, (2 * math.pi * 60) ** 2])
"""Mass-normalised modal stiffness: modes at 1.2 and 3.45 Hz, one without stiffness, one
above the 50 Hz Nyquist frequency of Ts = 0.01 s."""
M = np.eye(10)
"""Uncoupled and mass-normalised: the free-free frequencies are the in-vacuo ones."""


def test_notches_sit_at_the_modal_frequencies_and_pass_the_rigid_band():
    """One notch per mode below the Nyquist frequency (not for the zero-stiffness mode, not
    for the 60 Hz one): zero gain at 1.2 and 3.45 Hz, unit gain at DC, and a roll-off of
    -3 dB at its corner."""
    np.testing.assert_allclose(coupled_frequencies(M, K)[0], [0.0, 1.2, 3.45, 60.0],
                               atol=1e-9)
    f = design(M, K, TS, FilterOptions(notch=True))
    assert f.sos.shape == (2, 6) and n_filter_states(f) == 6 * 2
    _, h = signal.sosfreqz(f.sos, worN=[0.0, 1.2, 3.45, 0.05], fs=1 / TS)
    assert abs(h[0] - 1) < 1e-12 and abs(h[1]) < 1e-9 and abs(h[2]) < 1e-9
    assert abs(abs(h[3]) - 1) < 0.01  # the rigid loops' band (0.05 Hz) barely touched
    r = design(M, K, TS, FilterOptions(rolloff_hz=2.0))
    _, h = signal.sosfreqz(r.sos, worN=[2.0], fs=1 / TS)
    assert abs(20 * np.log10(abs(h[0])) + 3.01) < 0.01
    assert design(M, K, TS, FilterOptions()).sos.shape == (0, 6)


def test_the_compiled_filter_runs_the_sections_as_scipy_does():
    """filter_into over a random signal on each rigid rate equals scipy.signal.sosfilt of
    the same sections (the same arithmetic in another order: 1e-12 of the signal)."""
    f = design(M, K, TS, FilterOptions(notch=True, rolloff_hz=2.0))
    ns = f.sos.shape[0]
    rng = np.random.default_rng(3)
    u = rng.standard_normal((500, 10))
    zf = np.zeros((n_filter_states(f), 2))
    y = np.empty_like(u)
    for k in range(u.shape[0]):
        xd = u[k].copy()
        filter_into(f, zf, xd)
        y[k] = xd
    for c in range(10):
        if c in f.channels:
            np.testing.assert_allclose(y[:, c], signal.sosfilt(f.sos, u[:, c]), rtol=0,
                                       atol=1e-12 * np.abs(u).max())
        else:  # the modal rates are not filtered
            np.testing.assert_array_equal(y[:, c], u[:, c])
    assert ns == 3


def test_coupling_raises_the_free_free_frequency_and_the_rule_caps_the_rate_gains():
    """A mode coupled to the rigid body (M_re != 0) rings faster free-free than in vacuo
    (the rigid body moves against it: the effective modal mass is M_ee - M_er M_rr^-1 M_re,
    smaller): for one mode of unit mass coupled by c to a unit rigid mass, omega^2 = k /
    (1 - c^2). The separation rule caps the rigid rate gains at omega_1 / separation and
    leaves the modal ones and the smaller gains alone."""
    k, c = (2 * math.pi * 2.0) ** 2, 0.6
    Mc = np.eye(7)
    Mc[0, 6] = Mc[6, 0] = c
    f, _ = coupled_frequencies(Mc, np.array([[k]]))
    np.testing.assert_allclose(f, [math.sqrt(k / (1 - c * c)) / (2 * math.pi)], rtol=1e-12)
    KD = np.array([4.0, 2.0, 1.0, 4.0, 0.0, 20.0, 7.0])
    out = separated_rate_gains(KD, Mc, np.array([[k]]), FilterOptions(separation=2.0))
    cap = 2 * math.pi * f[0] / 2.0
    np.testing.assert_allclose(out, [4.0, 2.0, 1.0, 4.0, 0.0, cap, 7.0])
    assert cap < 20.0
    np.testing.assert_array_equal(separated_rate_gains(KD, Mc, np.array([[k]]),
                                                       FilterOptions(notch=True)), KD)
