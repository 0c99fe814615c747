"""Options of the reduced modal basis and the warning it raises (MODEL.md §2, §4).

:class:`ModalBasisOptions` is what ``config.yaml``'s ``fit.modal_basis`` becomes
(``pipeline.config.modal_basis_options``): which coordinates the basis keeps
(MODEL.md §2: the paper's y/z split, listed modes, or modes found by the shape
classification), their structural damping (MODEL.md §3), which shapes feed the
allocation matrix (MODEL.md §4) and the numerical knobs of the point fits and the
rank analysis. :class:`ModalBasisWarning` flags what in the modal data is worth a
look. See ``docs/modal_basis.md`` §1 and the option table in its "API" section.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ConfigError

SELECTIONS = ("paper", "modes", "auto")
ALLOCATION_SHAPES = ("axis", "arm", "section")


class ModalBasisWarning(UserWarning):
    """Something about the modal data worth a look (label disagreements, fallbacks)."""


@dataclass(frozen=True)
class ModalBasisOptions:
    """Choices of the reduced modal basis.

    Attributes
    ----------
    selection : {"paper", "modes", "auto"}
        ``paper`` (MODEL.md §2): the bending mode of each order in `orders` and
        direction in `directions` (from the manifest's mode metadata), one
        coordinate per (order, direction) keeping only that direction's
        component of the shape, ordered all y first then z (q1y, q2y, q1z,
        q2z). ``modes``: the Mechanical mode numbers in `modes`, one coordinate
        each with the full 3-D shape, named ``m01`` etc. ``auto``: bending modes
        found by classifying every mode from its shapes, one full-shape
        coordinate per (order, direction).
    modes : tuple of int
        Mechanical mode numbers for ``selection="modes"``.
    orders : tuple of int
        Bending orders (1 = first) for ``paper`` and ``auto``.
    directions : tuple of str
        Bending directions ("y" lateral, "z" vertical) for ``paper`` and ``auto``.
    zeta : float
        Structural damping ratio of every coordinate (MODEL.md §3), >= 0.
    allocation_shapes : {"axis", "arm", "section"}
        Shapes used for the modal rows of the allocation matrix (MODEL.md §4).
        ``axis``: the axis displacement at the mount's x (the paper's Phi_bar;
        for the split basis no x row). ``arm``: rigid outrigger, axis
        translation plus the section rotation taken from the slopes
        (theta_z = d(uy)/dx, theta_y = -d(uz)/dx, theta_x = torsion) times the
        arm from the axis point to the mount. ``section``: the same with the
        section rotation fitted from the nodal x displacements (the true rigid
        rotation of a Timoshenko section, smaller than the slope by the shear
        angle; for a split coordinate only the kept component contributes).
    n_stations : int
        Hull-axis stations (uniform from the tail to the nose node), >= 2.
    window_nodes : int
        Nodes in the point-evaluation window (before the level rules), >= 12.
    n_slices : int
        Slices in x for the section masses and the buoyancy integral, >= 20.
    rank_rtol : float
        Singular values of B0 below ``rank_rtol * max`` count as zero.
    zero_row_rtol : float
        A row of B0 is uncontrollable when its norm is below ``zero_row_rtol``
        times its scale (P rows: the largest P row norm; modal rows:
        sqrt(n_propellers) times the coordinate's largest nodal displacement).
    participation_rtol : float
        Largest |Gamma_jk - Gamma_nodal,jk| / sqrt(M_RB,nodal,kk) accepted between the
        participation factors and their nodal recomputation (:mod:`.consistency`;
        measured: 0.0011 on the 1990-node reference, 0.017 on the 706-node skyship_b,
        0.13 on the 178-node example; a swapped, sign-flipped or mis-scaled factor of a
        dominant mode is >= 0.3).
    origin_rtol : float
        Largest distance of the point the rotational participation factors are about
        from the body origin, as a fraction of the hull length (measured: 1e-5 L on the
        reference, 6e-5 L on skyship_b, 4e-3 L on the example).
    rigid_mass_rtol : float
        Largest difference between the manifest's rigid-body mass matrix and the nodal
        model's, entry by entry relative to sqrt(M_ii M_jj) (measured: 1e-4 on the
        reference's mass and CG, 0.0023 on skyship_b, 0.0084 on the example).
    """

    selection: str = "paper"
    modes: tuple[int, ...] = ()
    orders: tuple[int, ...] = (1, 2)
    directions: tuple[str, ...] = ("y", "z")
    zeta: float = 0.02
    allocation_shapes: str = "axis"
    n_stations: int = 101
    window_nodes: int = 84
    n_slices: int = 400
    rank_rtol: float = 1e-6
    zero_row_rtol: float = 1e-4
    participation_rtol: float = 0.2
    origin_rtol: float = 0.01
    rigid_mass_rtol: float = 0.02

    def __post_init__(self) -> None:
        for name in ("modes", "orders", "directions"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if self.selection not in SELECTIONS:
            raise ConfigError(f"modal basis selection = {self.selection!r}; expected one of "
                              f"{', '.join(SELECTIONS)}")
        if self.allocation_shapes not in ALLOCATION_SHAPES:
            raise ConfigError(f"allocation_shapes = {self.allocation_shapes!r}; expected one "
                              f"of {', '.join(ALLOCATION_SHAPES)}")
        if self.selection == "modes":
            if not self.modes:
                raise ConfigError("selection = 'modes' needs a non-empty list of Mechanical "
                                  "mode numbers in `modes`")
            if len(set(self.modes)) != len(self.modes):
                raise ConfigError(f"modes = {list(self.modes)} lists a mode twice")
        else:
            if not self.orders or any(int(o) != o or o < 1 for o in self.orders):
                raise ConfigError(f"orders = {list(self.orders)}; expected positive integers")
            if len(set(self.orders)) != len(self.orders):
                raise ConfigError(f"orders = {list(self.orders)} lists an order twice")
            if not self.directions or any(d not in ("y", "z") for d in self.directions):
                raise ConfigError(f"directions = {list(self.directions)}; expected 'y' "
                                  "and/or 'z' (bending planes)")
            if len(set(self.directions)) != len(self.directions):
                raise ConfigError(f"directions = {list(self.directions)} lists one twice")
        if not (np.isfinite(self.zeta) and self.zeta >= 0.0):
            raise ConfigError(f"zeta = {self.zeta}; expected a finite ratio >= 0")
        if self.n_stations < 2:
            raise ConfigError(f"n_stations = {self.n_stations}; expected >= 2")
        if self.window_nodes < 12:
            raise ConfigError(f"window_nodes = {self.window_nodes}; expected >= 12")
        if self.n_slices < 20:
            raise ConfigError(f"n_slices = {self.n_slices}; expected >= 20")
        for name in ("rank_rtol", "zero_row_rtol", "participation_rtol", "origin_rtol",
                     "rigid_mass_rtol"):
            v = getattr(self, name)
            if not (0.0 < v < 1.0):
                raise ConfigError(f"{name} = {v}; expected 0 < value < 1")

