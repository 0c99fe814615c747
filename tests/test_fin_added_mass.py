"""The fins' added mass (issue 28), pipeline.fit.modal.fin_added_mass, against closed forms.

Strip theory: a rectangular flat plate of chord c and span b, all strips at one x, has
m_n = rho pi c^2 b / 4 along its normal, m_n x^2 + rho pi c^4 b / 128 in the rotation
about its spanwise axis and -/+ m_n x in the coupling. Slender-body theory: a fin pair
with no hull (a -> 0) is a plate of span 2 s, rho pi s^2 per unit length; at s = a
(no fin exposed) it adds nothing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.fit.modal.fin_added_mass import (
    FinPlanform,
    fractions,
    slender_added_mass,
    strip_added_mass,
)

RHO = 1.2


def _rect(name, direction, c=2.0, b=3.0, x_le=-10.0):
    """Rectangular fin: no sweep, chord c, span b, mid-chord at x_le - c / 2."""
    return FinPlanform(name, direction, c, c, b, x_le, 0.0)


def test_strip_rectangular_horizontal_fin_matches_the_closed_form():
    f = _rect("starboard", (0.0, 1.0, 0.0))
    r0 = 1.5
    M = strip_added_mass([f], RHO, lambda x: r0)
    c, b, x = 2.0, 3.0, -11.0
    m = RHO * math.pi * c**2 * b / 4.0
    assert M[2, 2] == pytest.approx(m, rel=1e-12)
    assert M[1, 1] == 0.0 and M[0, 0] == 0.0  # edgewise and chordwise: nothing
    assert M[4, 4] == pytest.approx(m * x**2 + RHO * math.pi * c**4 * b / 128.0, rel=1e-12)
    assert M[2, 4] == pytest.approx(-m * x, rel=1e-12)  # the w-q coupling, m35
    # roll: the strips' radial arm y from r0 to r0 + b, int y^2 dy over the span
    y2 = ((r0 + b) ** 3 - r0**3) / 3.0 / b
    assert M[3, 3] == pytest.approx(m * y2, rel=1e-4)  # midpoint rule, 400 strips
    np.testing.assert_allclose(M, M.T, atol=0)


def test_strip_vertical_fin_couples_sway_and_yaw_with_the_opposite_sign():
    f = _rect("upper", (0.0, 0.0, -1.0))
    M = strip_added_mass([f], RHO, lambda x: 1.5)
    m = RHO * math.pi * 4.0 * 3.0 / 4.0
    assert M[1, 1] == pytest.approx(m, rel=1e-12) and M[2, 2] == 0.0
    assert M[1, 5] == pytest.approx(m * -11.0, rel=1e-12)  # m26 = + sum m' x


def test_cruciform_of_equal_fins_is_axisymmetric():
    fins = [_rect(n, d) for n, d in (("u", (0, 0, -1)), ("s", (0, 1, 0)), ("l", (0, 0, 1)),
                                     ("p", (0, -1, 0)))]
    for fn in (strip_added_mass, slender_added_mass):
        M = fn(fins, RHO, lambda x: 1.0)
        assert M[1, 1] == pytest.approx(M[2, 2], rel=1e-12)
        assert M[4, 4] == pytest.approx(M[5, 5], rel=1e-12)
        assert M[1, 5] == pytest.approx(-M[2, 4], rel=1e-12)
        # an up-down and left-right symmetric tail: no sway-roll or heave-roll coupling
        assert abs(M[1, 3]) < 1e-9 * M[1, 1] and abs(M[2, 3]) < 1e-9 * M[2, 2]


def test_slender_pair_without_hull_is_the_flat_plate_of_twice_the_span():
    pair = [_rect("s", (0.0, 1.0, 0.0)), _rect("p", (0.0, -1.0, 0.0))]
    M = slender_added_mass(pair, RHO, lambda x: 0.0)
    b, c = 3.0, 2.0
    assert M[2, 2] == pytest.approx(RHO * math.pi * b**2 * c, rel=5e-3)  # x grid: 400 steps
    # with the hull as wide as the fins' tip the fins add nothing; with a hull of radius a
    # the pair adds rho pi (s - a^2/s)^2 per unit length
    a = 1.0
    M = slender_added_mass(pair, RHO, lambda x: a)
    s = a + b
    assert M[2, 2] == pytest.approx(RHO * math.pi * (s - a * a / s) ** 2 * c, rel=5e-3)


def test_fractions_compare_with_the_hull():
    hull = np.diag([10.0, 100.0, 100.0, 0.0, 1000.0, 1000.0])
    fin = np.zeros((6, 6))
    fin[1, 1], fin[5, 5] = 5.0, 200.0
    fin[1, 5] = fin[5, 1] = -30.0
    fr = fractions(fin, hull)
    assert fr["m22"] == pytest.approx(0.05) and fr["m66"] == pytest.approx(0.2)
    assert fr["m26"] == pytest.approx(-30.0 / math.sqrt(100.0 * 1000.0))
    assert fr["m33"] == 0.0 and fr["m44_fins"] == 0.0
