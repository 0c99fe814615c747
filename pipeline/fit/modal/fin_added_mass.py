"""The tail fins' added mass, the term Lamb's hull added mass leaves out (issue 28).

:mod:`.added_mass` gives the bare hull's added mass (Lamb's prolate spheroid); the fins
carry none in the model. This module sizes what is left out, two ways, for fins given
as trapezoidal flat plates (:class:`FinPlanform`, the planform of the generator's
``airship_datasets.aero.Fin``):

- **strip theory** (:func:`strip_added_mass`), the fin cut into spanwise strips, each a
  2-D flat plate of chord c moving normal to itself: rho pi c^2 / 4 per unit span
  (J. N. Newman, *Marine Hydrodynamics*, MIT Press 1977, §4.13 table 4.3: the plate
  of half-width a, rho pi a^2), plus the plate's rotation about its own mid-chord
  line, rho pi c^4 / 128 per unit span (same table, rho pi a^4 / 8). A strip at p
  with fin normal n moves normal to itself at n . (v + omega x p) = [n; p x n] . nu,
  so it adds m' [n; p x n] [n; p x n]^T to the 6 x 6 matrix about the body origin:
  m33 (or m22), m55 = sum m' x^2 (m66), m35 = -sum m' x (m26 = +sum m' x) and m44 from
  the strips' radial arms. The fins' own 3-D flow (aspect ratio 1.2 to 1.8 of a
  pair) makes this an overestimate of an isolated plate; the hull next to the root
  makes it an underestimate.
- **slender-body theory** (:func:`slender_added_mass`, M. M. Munk 1924; the wing-body
  cross-flow of J. N. Nielsen, *Missile Aerodynamics*, McGraw-Hill 1960, ch. 5): a
  cross-section at x of a circular hull of radius a with a fin pair reaching s from
  the axis has the apparent mass rho pi (s^2 - a^2 + a^4 / s^2) normal to the pair,
  rho pi a^2 of it the hull's; the fins add rho pi (s - a^2 / s)^2 per unit length,
  each fin of a pair taken with half of it at its own local tip radius s(x) (the
  clipped ventral fin is not the upper fin's mirror image: an approximation). Fins in
  the plane of the motion add nothing. This includes the hull's image of the fins,
  the dominant effect for fins as long as they are wide; Jones & DeLaurier (1983,
  J. Aircraft 20(2) 120) model airship fins' unsteady loads this way.

Neither is in the simulation's added mass (``added_mass: lamb`` is the hull's alone,
MODEL.md §3): :func:`fractions` compares them with the hull's m22 / m33, m55 / m66 and
m26 / m35 (docs/modal_basis.md §5, the table per dataset). The manifest format carries
the fins as concentrated masses only (``structure.mass_model.concentrated_masses``),
not their planform, so the pipeline cannot build them for a user's dataset; the
shipped datasets' planforms are the generator's (``scripts/fin_added_mass.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from ...core.codes import N_RIGID

STRIP_SOURCE = ("strip theory: flat plate rho pi c^2 / 4 per unit span (Newman 1977, "
                "Marine Hydrodynamics §4.13) and rho pi c^4 / 128 about mid-chord")
SLENDER_SOURCE = ("slender-body wing-body cross-flow: rho pi (s - a^2 / s)^2 per unit length "
                  "per fin pair (Munk 1924; Nielsen 1960, Missile Aerodynamics ch. 5)")


@dataclass(frozen=True)
class FinPlanform:
    """One trapezoidal flat-plate fin, its root on the hull surface (body frame, m).

    ``span_direction`` is the unit vector from the hull axis to the tip (y-z plane);
    ``x_root_le_m`` the body x of the root leading edge; ``tip_le_offset_m`` the aft
    offset of the tip leading edge from the root's (the fields of the generator's
    ``airship_datasets.aero.Fin``).
    """

    name: str
    span_direction: tuple[float, float, float]
    root_chord_m: float
    tip_chord_m: float
    span_m: float
    x_root_le_m: float
    tip_le_offset_m: float

    @classmethod
    def of(cls, fin) -> FinPlanform:
        """The planform of any object with the same attributes (the generator's Fin)."""
        return cls(str(fin.name), tuple(float(v) for v in fin.span_direction),
                   float(fin.root_chord_m), float(fin.tip_chord_m), float(fin.span_m),
                   float(fin.x_root_le_m), float(fin.tip_le_offset_m))

    def direction(self) -> np.ndarray:
        d = np.asarray(self.span_direction, float)
        return d / np.linalg.norm(d)

    def normal(self) -> np.ndarray:
        """Unit normal of the fin plane, e_x x span_direction."""
        return np.cross([1.0, 0.0, 0.0], self.direction())

    def chord(self, s: np.ndarray) -> np.ndarray:
        """Chord at spanwise distance s from the root, m."""
        return self.root_chord_m + (self.tip_chord_m - self.root_chord_m) * s / self.span_m

    def x_le(self, s: np.ndarray) -> np.ndarray:
        return self.x_root_le_m - self.tip_le_offset_m * s / self.span_m


def _rigid_vector(n: np.ndarray, p: np.ndarray) -> np.ndarray:
    """[n; p x n]: nu . this is the velocity along n of a point at p."""
    return np.concatenate([n, np.cross(p, n)])


def strip_added_mass(fins: Iterable[FinPlanform], density_kg_m3: float,
                     radius_at: Callable[[float], float], n_strips: int = 400) -> np.ndarray:
    """The fins' 6 x 6 added mass about the body origin by strip theory (module docstring).

    ``radius_at(x)``: the hull radius (m) at body x, where each fin's root sits (taken at
    the root's mid-chord). Midpoint rule in the span, ``n_strips`` strips a fin.
    """
    rho = float(density_kg_m3)
    M = np.zeros((N_RIGID, N_RIGID))
    for f in fins:
        d, n = f.direction(), f.normal()
        ds = f.span_m / n_strips
        s = (np.arange(n_strips) + 0.5) * ds
        c = f.chord(s)
        xm = f.x_le(s) - 0.5 * c
        r0 = float(radius_at(f.x_root_le_m - 0.5 * f.root_chord_m))
        for si, ci, xi in zip(s, c, xm):
            g = _rigid_vector(n, np.array([xi, 0.0, 0.0]) + (r0 + si) * d)
            M += rho * math.pi * ci**2 / 4.0 * ds * np.outer(g, g)
            M[3:, 3:] += rho * math.pi * ci**4 / 128.0 * ds * np.outer(d, d)
    return 0.5 * (M + M.T)


def _local_tip(f: FinPlanform, x: float, n_span: int = 400) -> float:
    """The fin's largest span s (m from the root) whose chord holds station x; 0 if none."""
    s = np.linspace(0.0, f.span_m, n_span + 1)
    le = f.x_le(s)
    te = le - f.chord(s)
    inside = (x <= le) & (x >= te)
    return float(s[inside].max()) if inside.any() else 0.0


def slender_added_mass(fins: Iterable[FinPlanform], density_kg_m3: float,
                       radius_at: Callable[[float], float], n_stations: int = 400
                       ) -> np.ndarray:
    """The fins' 6 x 6 added mass about the body origin by slender-body theory (module
    docstring): at each station x, each fin adds half of rho pi (s - a^2 / s)^2 with a the
    hull radius and s = a + its local exposed span, acting at the section's centre
    (x, 0, 0) along the fin's normal; midpoint rule over the fins' x-range."""
    rho = float(density_kg_m3)
    M = np.zeros((N_RIGID, N_RIGID))
    for f in fins:
        n = f.normal()
        s_all = np.linspace(0.0, f.span_m, 401)
        x_hi = float(f.x_le(s_all).max())
        x_lo = float((f.x_le(s_all) - f.chord(s_all)).min())
        dx = (x_hi - x_lo) / n_stations
        for x in x_lo + (np.arange(n_stations) + 0.5) * dx:
            b = _local_tip(f, x)
            if b <= 0.0:
                continue
            a = float(radius_at(x))
            tip = a + b
            m = 0.5 * rho * math.pi * (tip - a * a / tip) ** 2 * dx
            g = _rigid_vector(n, np.array([x, 0.0, 0.0]))
            M += m * np.outer(g, g)
    return 0.5 * (M + M.T)


ENTRIES = (("m22", 1, 1), ("m33", 2, 2), ("m55", 4, 4), ("m66", 5, 5), ("m26", 1, 5),
           ("m35", 2, 4))
"""The entries compared (name, row, column of the 6 x 6 matrix)."""


def fractions(fin_matrix: np.ndarray, hull_matrix: np.ndarray) -> dict[str, float]:
    """The fins' entries against the hull's: m22, m33, m55, m66 as fin / hull; the
    couplings m26, m35 as fin / sqrt(hull m22 m66) (resp. m33 m55), since the hull's own
    coupling vanishes with its centre of volume at the origin; and the fins' m44 (kg m^2,
    the hull's is 0)."""
    out = {}
    for name, i, j in ENTRIES:
        if i == j:
            out[name] = float(fin_matrix[i, j]) / float(hull_matrix[i, i])
        else:
            out[name] = float(fin_matrix[i, j]) / math.sqrt(float(hull_matrix[i, i])
                                                            * float(hull_matrix[j, j]))
    out["m44_fins"] = float(fin_matrix[3, 3])
    return out
