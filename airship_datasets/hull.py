"""Hull geometry of the reference airship (MODEL.md §1).

The reference hull is a body of revolution made of two half-ellipsoids that
meet at the maximum-diameter station: a nose semi-axis of 20 m and a tail
semi-axis of 30 m, radius 5 m, so the stated length (50 m) and maximum
diameter (10 m) hold. Its volume (about 2618 m^3) is not the paper's 5219 m^3:
a 50 m x 10 m body of revolution cannot hold 5219 m^3 (MODEL.md §1 keeps the
paper's volume for S_ref, l_ref and buoyancy and the stated dimensions for the
geometry).

Body frame: x forward, y starboard, z down, origin at the centre of volume of
this hull, which lies 3/8 (a_tail - a_nose) = 3.75 m aft of the
maximum-diameter station.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Hull:
    """Two half-ellipsoids of revolution about the body x axis.

    Attributes
    ----------
    nose_semi_axis_m, tail_semi_axis_m : float
        Semi-axes along x of the fore and aft half-ellipsoids, m.
    radius_m : float
        Maximum radius, m.
    """

    nose_semi_axis_m: float = 20.0
    tail_semi_axis_m: float = 30.0
    radius_m: float = 5.0

    @property
    def length_m(self) -> float:
        return self.nose_semi_axis_m + self.tail_semi_axis_m

    @property
    def x_max_diameter_m(self) -> float:
        """Body x of the maximum-diameter station (centre of volume at 0), m."""
        return 0.375 * (self.tail_semi_axis_m - self.nose_semi_axis_m)

    @property
    def x_nose_m(self) -> float:
        return self.x_max_diameter_m + self.nose_semi_axis_m

    @property
    def x_tail_m(self) -> float:
        return self.x_max_diameter_m - self.tail_semi_axis_m

    @property
    def volume_m3(self) -> float:
        return 2.0 / 3.0 * np.pi * self.radius_m**2 * self.length_m

    def radius(self, x: np.ndarray | float) -> np.ndarray:
        """Section radius r(x), m, at body x (m); zero outside the hull."""
        x = np.asarray(x, dtype=float)
        s = x - self.x_max_diameter_m
        a = np.where(s >= 0.0, self.nose_semi_axis_m, self.tail_semi_axis_m)
        return self.radius_m * np.sqrt(np.clip(1.0 - (s / a) ** 2, 0.0, None))

    def section_area(self, x: np.ndarray | float) -> np.ndarray:
        """Cross-section area pi r(x)^2, m^2."""
        return np.pi * self.radius(x) ** 2

    def dradius_dx(self, x: np.ndarray | float) -> np.ndarray:
        """Slope dr/dx of the meridian (dimensionless); infinite at the tips."""
        x = np.asarray(x, dtype=float)
        s = x - self.x_max_diameter_m
        a = np.where(s >= 0.0, self.nose_semi_axis_m, self.tail_semi_axis_m)
        r = self.radius(x)
        with np.errstate(divide="ignore", invalid="ignore"):
            return -(self.radius_m**2) * s / (a**2 * r)


@dataclass(frozen=True)
class SurfaceMesh:
    """Surface nodes of the hull, ring by ring.

    Attributes
    ----------
    xyz : (n, 3) float
        Node positions in the body frame, m.
    ring : (n,) int
        Ring index of each node (0 = nose tip, last = tail tip).
    theta : (n,) float
        Circumferential angle, rad, measured from +y towards +z
        (y = r cos theta, z = r sin theta); 0 for the tips.
    x_rings : (n_rings,) float
        Body x of each ring (tips included), m.
    """

    xyz: np.ndarray
    ring: np.ndarray
    theta: np.ndarray
    x_rings: np.ndarray

    @property
    def n_nodes(self) -> int:
        return int(self.xyz.shape[0])


def ring_layout_for(n_nodes: int) -> tuple[int, int]:
    """Pick (interior rings, nodes per ring) so the node count is close to n_nodes.

    The mesh keeps an aspect ratio of about 2.5 rings per circumferential node
    (a 50 m x 10 m hull), with an even number of nodes per ring.
    """
    if n_nodes < 50:
        raise ValueError(f"a surface mesh needs at least 50 nodes, got {n_nodes}")
    n_around = max(8, int(round(np.sqrt((n_nodes - 2) / 2.5) / 2.0)) * 2)
    n_rings = max(3, int(round((n_nodes - 2) / n_around)))
    return n_rings, n_around


def surface_mesh(hull: Hull, n_rings: int, n_around: int) -> SurfaceMesh:
    """Structured surface mesh: n_rings interior rings of n_around nodes plus two tips.

    Rings are spaced by a cosine law in x so the nose and tail are resolved.
    Node order: nose tip, rings from nose to tail (theta increasing), tail tip.
    """
    u = np.linspace(0.0, np.pi, n_rings + 2)
    x_rings = hull.x_nose_m + (hull.x_tail_m - hull.x_nose_m) * 0.5 * (1.0 - np.cos(u))
    theta = 2.0 * np.pi * np.arange(n_around) / n_around
    xs, ths, rings = [hull.x_nose_m], [0.0], [0]
    for k, x in enumerate(x_rings[1:-1], start=1):
        xs.extend([x] * n_around)
        ths.extend(theta)
        rings.extend([k] * n_around)
    xs.append(hull.x_tail_m)
    ths.append(0.0)
    rings.append(n_rings + 1)
    xs = np.asarray(xs)
    ths = np.asarray(ths)
    r = hull.radius(xs)
    xyz = np.column_stack([xs, r * np.cos(ths), r * np.sin(ths)])
    return SurfaceMesh(xyz=xyz, ring=np.asarray(rings), theta=ths, x_rings=x_rings)


def surface_triangles(mesh: SurfaceMesh) -> np.ndarray:
    """Triangulation of a structured ring mesh made by `surface_mesh`.

    Each quad between two neighbouring rings is split into two triangles and
    the first and last rings are joined to the tips by fans. Orientation is
    consistent (normals all inward or all outward); areas do not depend on it.

    Parameters
    ----------
    mesh : SurfaceMesh
        Mesh in the node order of `surface_mesh` (nose tip, rings, tail tip).

    Returns
    -------
    (t, 3) int
        Node indices of the triangles, 0-based into ``mesh.xyz``.
    """
    n_rings = int(mesh.ring.max()) - 1
    n_around = (mesh.n_nodes - 2) // n_rings
    j = np.arange(n_around)
    jn = (j + 1) % n_around
    tris = [np.column_stack([np.zeros(n_around, dtype=int), 1 + jn, 1 + j])]
    for k in range(n_rings - 1):
        a = 1 + k * n_around
        b = a + n_around
        tris.append(np.column_stack([a + j, a + jn, b + j]))
        tris.append(np.column_stack([a + jn, b + jn, b + j]))
    last = 1 + (n_rings - 1) * n_around
    tail = mesh.n_nodes - 1
    tris.append(np.column_stack([last + j, last + jn, np.full(n_around, tail)]))
    return np.vstack(tris)
