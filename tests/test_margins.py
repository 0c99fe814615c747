"""The analysis's margins (pipeline.analysis.linear: our own crossing search on a frequency
grid, the disk margin from |S - 1/2|) against python-control's ``stability_margins`` (the
crossings as roots of a polynomial) and ``disk_margins`` on several sampled loops, and
against the definition: a loop gain raised by its gain margin puts a closed-loop pole on
the unit circle.

Ours stay: the loops of the analysis are frequency responses of loop-at-a-time channels
(L_i = 1 / S_ii - 1 of a MIMO loop), not transfer functions python-control could take; and
on a zero-order-hold loop whose response reaches -180 deg exactly at the Nyquist frequency,
python-control's ``stability_margins`` finds no crossing where there is one (``lag_pi``
below: its closed loop goes unstable 0.1 % beyond our margin).

Tolerances (docs/testing.md): the crossings are interpolated linearly between grid points,
a method whose error falls with the square of the spacing (measured on these loops: 1.6e-4
dB and 4e-4 deg at 2000 points, 2e-6 dB and 3e-6 deg at 20 000, class 3): 1e-4 at 20 000
points. The disk margins are one formula on one grid in two implementations (class 2,
measured 2e-14 relative): 1e-11.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from pipeline.analysis import linear as lin

pytestmark = [pytest.mark.numeric,
              pytest.mark.filterwarnings("ignore:stability_margins:UserWarning")]

TS = 0.05  # s: a slow sample rate, so that the zero-order hold matters
N_GRID = 20_000


def _loops() -> dict[str, control.TransferFunction]:
    """Sampled loops (plant behind a zero-order hold, times a discrete controller), each
    with a stable closed loop and a different kind of crossing."""
    s = control.tf("s")
    return {
        # a double integrator (a hull's rigid mode) under a lead: gain margin at 31 rad/s
        "pd_double_integrator": control.sample_system(1 / (50 * s**2), TS, "zoh")
        * control.tf([400 + 1000 / TS, -1000 / TS], [1, 0], TS),
        # a first-order lag under PI: its gain margin is at the Nyquist frequency
        "lag_pi": control.sample_system(2 / (s + 1), TS, "zoh")
        * control.tf([1.5, -1.4], [1, -1], TS),
        # a lightly damped mode (an elastic mode) under P: two gain crossovers
        "mode_p": control.sample_system(5 / (s**2 + 0.2 * s + 4), TS, "zoh")
        * control.tf([0.6], [1], TS),
        # a lag behind two samples of delay
        "delay_lag": control.sample_system(3 / (0.5 * s + 1), TS, "zoh")
        * control.tf([1], [1, 0, 0], TS),
    }


LOOPS = _loops()


def _ours(L: control.TransferFunction, n: int = N_GRID) -> tuple[dict, np.ndarray]:
    w = np.geomspace(1e-3, math.pi / TS, n)
    return lin.siso_margins(L(lin.unit_circle(w, TS)), w), w


def _closed_loop_radius(L: control.TransferFunction, gain: float) -> float:
    return float(np.max(np.abs(control.feedback(gain * L, 1).poles())))


@pytest.mark.parametrize("name", sorted(LOOPS))
def test_gain_and_phase_margins_equal_python_controls(name):
    L = LOOPS[name]
    assert _closed_loop_radius(L, 1.0) < 1  # margins of a stable loop
    ours, _ = _ours(L)
    gm, pm, _, _, _, _ = control.stability_margins(L, returnall=True)
    gm_db = 20 * np.log10(np.asarray(gm, dtype=float))
    upper = gm_db[(gm_db >= 0) & (gm_db <= lin.UNBOUNDED_DB)]
    lower = gm_db[(gm_db < 0) & (gm_db >= -lin.UNBOUNDED_DB)]
    # the lower margin: none within UNBOUNDED_DB on these loops (the double integrator's
    # -176 dB near 1e-4 rad/s is unbounded by the tolerance policy)
    assert lower.size == 0 and ours["gm_lower_db"] == -math.inf
    if name == "lag_pi":  # python-control misses the crossing at Nyquist (next test)
        assert upper.size == 0 and math.isfinite(ours["gm_upper_db"])
    else:
        assert ours["gm_upper_db"] == pytest.approx(upper.min(), abs=1e-4)
    # the phase margin: the smallest over the gain crossovers (mode_p has two)
    assert ours["pm_deg"] == pytest.approx(np.min(np.abs(pm)), abs=1e-4)


@pytest.mark.parametrize("name", sorted(LOOPS))
def test_the_gain_margin_brings_a_closed_loop_pole_to_the_unit_circle(name):
    """The definition, independent of both implementations: 0.1 % below the loop gain
    factor the gain margin allows the closed loop is stable, 0.1 % above it is not."""
    L = LOOPS[name]
    ours, _ = _ours(L)
    k = 10 ** (ours["gm_upper_db"] / 20)
    assert _closed_loop_radius(L, 0.999 * k) < 1 < _closed_loop_radius(L, 1.001 * k)


def test_a_crossing_at_the_nyquist_frequency_is_found():
    """lag_pi's response is real and negative at z = -1 (the Nyquist frequency, the grid's
    last point): its gain margin is -20 log10(-L(-1)) to rounding (class 2), where
    python-control's stability_margins reports no gain margin at all."""
    L = LOOPS["lag_pi"]
    ours, w = _ours(L)
    exact = -20 * math.log10(-complex(L(-1.0)).real)
    assert ours["gm_upper_db"] == pytest.approx(exact, rel=1e-11)
    assert ours["w_pc"] == pytest.approx(w[-1], rel=1e-12)
    gm, _, _, _, _, _ = control.stability_margins(L, returnall=True)
    assert len(gm) == 0


@pytest.mark.parametrize("name", sorted(LOOPS))
def test_disk_margins_equal_python_controls(name):
    """Balanced (skew 0) disk margin alpha and the gain and phase margins it guarantees,
    on the same grid."""
    L = LOOPS[name]
    ours, w = _ours(L)
    dm, dgm, dpm = control.disk_margins(L, w, skew=0.0)
    assert ours["disk_alpha"] == pytest.approx(dm, rel=1e-11)
    assert ours["disk_gm_db"] == pytest.approx(dgm, rel=1e-11)
    assert ours["disk_pm_deg"] == pytest.approx(dpm, rel=1e-11)


def _pd(A: np.ndarray, B: np.ndarray, K: np.ndarray, Ts: float) -> lin.SampledLoop:
    """A plant (A, B) behind a zero-order hold under state feedback u = K x."""
    Ad, Bd = lin.zoh(A, B, Ts)
    n, m = B.shape
    return lin.SampledLoop(Ad=Ad, Bd=Bd, Kx=K, Kc=np.zeros((m, 0)), Hx=np.zeros((0, n)),
                           Hc=np.zeros((0, 0)), Ts=Ts)


def test_loop_at_a_time_margins_of_a_decoupled_mimo_loop_are_its_channels():
    """Two mass-spring-damper loops under PD in one MIMO loop (the pipeline's path: the
    loop broken at the plant input, L_i = 1 / S_ii - 1): each channel's margins are its own
    SISO loop's as python-control computes them, and the MIMO disk margin (sigma_max of
    S - I/2) is the smaller channel's (decoupled: a full-block perturbation meets one
    channel at a time)."""
    Ts = 0.02
    blocks = [(2.0, 8.0, 0.4, 10.0, 3.0), (1.0, 3.0, 0.1, 4.0, 0.5)]  # m, k, c, kp, kd
    A, B, K = np.zeros((4, 4)), np.zeros((4, 2)), np.zeros((2, 4))
    singles = []
    for i, (m, k, c, kp, kd) in enumerate(blocks):
        a = np.array([[0.0, 1.0], [-k / m, -c / m]])
        b = np.array([[0.0], [1.0 / m]])
        g = np.array([[-kp, -kd]])
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2], B[2 * i:2 * i + 2, i:i + 1] = a, b
        K[i:i + 1, 2 * i:2 * i + 2] = g
        singles.append(_pd(a, b, g, Ts).control_ss())
    loop = _pd(A, B, K, Ts)
    w = np.geomspace(1e-3, math.pi / Ts, N_GRID)
    mg = lin.loop_margins(loop, loop.closed_loop(), True, omega=w)
    alphas = []
    for ch, L in zip(mg.channel, singles):
        gm, pm, _, _, _, _ = control.stability_margins(L, returnall=True)
        # a PD loop behind a zero-order hold: its gain margin is at the Nyquist frequency
        # (36.5 and 46.0 dB here), -20 log10(-L(-1)), which python-control's
        # stability_margins does not report (it may find none or the same)
        nyquist = -20 * math.log10(-complex(control.evalfr(L, -1.0)).real)
        assert ch["gm_upper_db"] == pytest.approx(nyquist, rel=1e-11)
        upper = [x for x in 20 * np.log10(np.asarray(gm, dtype=float))
                 if 0 <= x <= lin.UNBOUNDED_DB]
        assert all(x == pytest.approx(nyquist, abs=1e-4) for x in upper)
        assert ch["pm_deg"] == pytest.approx(np.min(np.abs(pm)), abs=1e-4)
        dm, _, _ = control.disk_margins(L, w, skew=0.0)
        assert ch["disk_alpha"] == pytest.approx(dm, rel=1e-11)  # measured 1.2e-14
        alphas.append(dm)
    assert mg.mimo_alpha == pytest.approx(min(alphas), rel=1e-11)
