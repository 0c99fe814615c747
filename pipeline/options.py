"""Every option of every stage, in one module: types, defaults, validation, resolution.

Each block of ``config.yaml`` becomes one frozen dataclass here, and the defaults live
in these dataclasses and nowhere else: ``workflow/schemas/config.schema.yaml`` checks
names, types and ranges but declares no default, so Snakemake's validation fills none
in and the workflow, the command line and the Python API resolve the same options
(tests/test_options_schema.py checks that the schema and the dataclasses agree, key
for key, and that the schema has no default). The sections below, by stage:

- fit: ``fit.steady`` :class:`SteadyOptions`, ``fit.aero`` :class:`AeroOptions`,
  ``fit.modal_basis`` :class:`ModalBasisOptions` (built by :func:`steady_options`,
  :func:`aero_options`, :func:`modal_basis_options`);
- sim: ``cases.<name>`` :class:`CaseOptions` with :class:`WindOptions`,
  :class:`LQRWeights`, :class:`GuidanceOptions` and :class:`ActuatorOptions`, and
  its resolution for a model (:func:`resolve`, :class:`ResolvedCase`);
- recordings: ``recordings`` :class:`RecordingOptions`;
- sweeps: ``sweeps.<name>`` :class:`SweepOptions`;
- claims and ensembles: ``claims`` :class:`ClaimsOptions`;
- the region of attraction: ``roa`` :class:`RoaOptions` with :class:`RoaBox`;
- the workflow's folders: ``raw_root``, ``processed_root``, ``log_root``
  :class:`PathOptions`.

A case option travels from ``config.yaml`` to the compiled kernel through one
step each way:

1. ``CaseOptions.from_dict(d)``: the dict (a ``cases.<name>`` entry, or the JSON a
   rule passes to ``python -m pipeline sim --options``) is validated once against
   the case schema of ``workflow/schemas/config.schema.yaml`` (unknown keys, types,
   ranges) and becomes frozen dataclasses whose fields are enums and tuples.
2. :func:`resolve`: the options of a case with the model's size become a
   :class:`ResolvedCase`: explicit gain vectors over the 6 + nq channels, every
   switch a boolean (elastic gains, deformed allocation, observer), the allocator,
   the observer type, the thrust model, the feedforward terms.
3. The enums the compiled kernels switch on (ThrustModel, Allocation, LawKind,
   ObserverKind) give their integer as ``code``: pipeline.core.codes's table entry for
   the member's value, so the numbering is written once, in the compiled floor, and no
   reordering of an enum can change it.

Units are in the field names; frames as in MODEL.md §2.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import MISSING, asdict, dataclass, field, fields, replace
from enum import StrEnum
from typing import Any

import numpy as np

from .core import codes
from .core.codes import N_RIGID
from .errors import ConfigError

# --------------------------------------------------------------------------------------------
# building options from configuration dicts
# --------------------------------------------------------------------------------------------


def _from_dict(cls, d: dict | None, block: str | None = None):
    """``cls`` from a configuration dict: NaN and infinities refused, unknown keys refused
    (naming the expected ones, and ``block``, the config.yaml section, as the column when
    given), lists made tuples; the omitted fields take their defaults."""
    from .config import check_finite

    d = dict(d or {})
    check_finite(d, f"{cls.__name__} (--options or config.yaml)")
    names = {f.name for f in fields(cls)}
    unknown = set(d) - names
    if unknown and block is not None:
        raise ConfigError(f"unknown {block} option(s) {sorted(unknown)}; expected "
                          f"{sorted(names)}", "config.yaml", column=block)
    if unknown:
        raise ConfigError(f"unknown option(s) {sorted(unknown)} for {cls.__name__}; expected "
                          f"{sorted(names)}", "config.yaml")
    for f in fields(cls):
        if f.name in d and isinstance(d[f.name], list):
            d[f.name] = tuple(d[f.name])
    return cls(**d)


def option_fields(cls) -> list[str]:
    """The field names of an options dataclass (for the schema agreement test)."""
    return [f.name for f in fields(cls)]


# --------------------------------------------------------------------------------------------
# fit: fit.steady, fit.aero, fit.modal_basis
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SteadyOptions:
    """fit.steady: how steady values are taken from the FSI histories."""

    method: str = "auto"
    tolerance: float = 0.01
    min_periods: float = 2.5
    non_converged: str = "exclude"


@dataclass(frozen=True)
class AeroOptions:
    """fit.aero: the aerodynamic table and its interpolant."""

    method: str = "cubic"
    symmetry: bool = True
    out_of_envelope: str = "clamp"
    cv_methods: tuple[str, ...] = ("linear", "cubic", "pchip", "rbf")


SELECTIONS = ("paper", "modes", "auto")
"""The modal basis's selections (ModalBasisOptions.selection)."""
ALLOCATION_SHAPES = ("axis", "arm", "section")
"""The shapes its allocation rows can use (ModalBasisOptions.allocation_shapes)."""


@dataclass(frozen=True)
class ModalBasisOptions:
    """Choices of the reduced modal basis (config.yaml ``fit.modal_basis``,
    :mod:`pipeline.fit.modal`; docs/modal_basis.md §1 and its option table).

    Which coordinates the basis keeps (MODEL.md §2: the paper's y/z split, listed modes,
    or modes found by the shape classification), their structural damping (MODEL.md §3),
    which shapes feed the allocation matrix (MODEL.md §4) and the hull stations; then the
    numerical knobs of the point fits and the rank analysis and the tolerances of the
    consistency checks, from ``window_nodes`` on (:data:`PYTHON_ONLY`: the Python API
    sets them, config.yaml cannot).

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
        participation factors and their nodal recomputation (:mod:`pipeline.fit.modal.consistency`;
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
    normalisation_rtol : float
        Largest |phi^T M_nodal phi - 1| of an exported mode (the shapes' mass
        normalisation; measured: 0.004 on the reference, 0.013 on drawn 566-node
        vehicle; a unit slip is a factor 1000, a shape normalised to a unit maximum
        orders of magnitude).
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
    normalisation_rtol: float = 0.3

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
                     "rigid_mass_rtol", "normalisation_rtol"):
            v = getattr(self, name)
            if not (0.0 < v < 1.0):
                raise ConfigError(f"{name} = {v}; expected 0 < value < 1")


PYTHON_ONLY: dict[type, tuple[str, ...]] = {
    ModalBasisOptions: ("window_nodes", "n_slices", "rank_rtol", "zero_row_rtol",
                        "participation_rtol", "origin_rtol", "rigid_mass_rtol",
                        "normalisation_rtol"),
}
"""Option fields the configuration schema does not list: the Python API sets them,
config.yaml cannot (the numerical knobs and tolerances of the modal basis)."""


def steady_options(d: dict | None) -> SteadyOptions:
    """config.yaml's ``fit.steady`` (or the rule's JSON of it) as a SteadyOptions."""
    return _from_dict(SteadyOptions, d)


def aero_options(d: dict | None) -> AeroOptions:
    """config.yaml's ``fit.aero`` as an AeroOptions."""
    return _from_dict(AeroOptions, d)


def modal_basis_options(d: dict | None) -> ModalBasisOptions:
    """config.yaml's ``fit.modal_basis`` as a ModalBasisOptions."""
    return _from_dict(ModalBasisOptions, d)


# --------------------------------------------------------------------------------------------
# sim: cases.<name>
# --------------------------------------------------------------------------------------------

class _Coded(StrEnum):
    @property
    def code(self) -> int:
        """The integer the compiled kernels use for this member: pipeline.core.codes's,
        looked up by the class's name and the member's value (never its position)."""
        return codes.code(type(self).__name__, str(self.value))


class Controller(StrEnum):
    """Control law of a case (MODEL.md §4, §7)."""

    OPEN_LOOP = "open_loop"
    TTC = "ttc"
    SEC = "sec"
    SEC_PITCH = "sec_pitch"
    LQR = "lqr"
    MPC = "mpc"


class Allocation(_Coded):
    """Thrust allocation (MODEL.md §4): the paper's pseudo-inverse then clipping, rigid
    rows first with the modes in their null space, or least squares inside the limits."""

    PINV = "pinv"
    PRIORITIZED = "prioritized"
    CONSTRAINED = "constrained"
    DIRECT = "direct"
    """the law's own thrust where feasible, else the nearest feasible (a law that commands
    thrust: lqr)"""


class Feedforward(StrEnum):
    """What the controller's model F_com holds (MODEL.md §4): all modelled forces
    (``paper``), or all but the structural and pendulum restoring terms."""

    PAPER = "paper"
    KEEP_RESTORING = "keep_restoring"


class ObserverType(StrEnum):
    """The disturbance observer: the paper's first-order one (Eq. 19-23) or a
    third-order extended-state observer on the generalised momentum."""

    PAPER = "paper"
    ESO = "eso"


class ThrustModel(_Coded):
    """How a mount's deformation turns the thrust (MODEL.md §3): ``paper`` (x scaled by
    cos eps, y dropped, Eq. 5-7) or ``full`` (the small rotation of both slopes)."""

    PAPER = "paper"
    FULL = "full"


class MassSource(StrEnum):
    """Where M_RB and M_re come from (MODEL.md §8): ``fe``, the nodal mass distribution of
    the FE model with the manifest's concentrated masses and the gas (one consistent
    model, pipeline.fit.modal); ``table1``, the manifest's vehicle mass, CG and inertia
    (the paper's Table 1) with M_re from the participation factors."""

    TABLE1 = "table1"
    FE = "fe"


class AddedMassSource(StrEnum):
    """The added mass M_A: ``manifest`` (the paper's Table 1 values), ``lamb`` (from the
    hull geometry at the flight density: Lamb's k-factors of the equivalent prolate
    spheroid, pipeline.fit.modal), or ``none``."""

    MANIFEST = "manifest"
    LAMB = "lamb"
    NONE = "none"


class MountShapes(StrEnum):
    """The mode shapes at the propeller mounts (pipeline.fit.modal): ``axis``, sampled on the
    hull axis at the mount's x (the paper's Phi_bar: no x component from lateral bending);
    ``arm``, the mount on a rigid outrigger from the hull section (the axis translation
    plus the slope rotation times the arm: a mount 8 m off the axis moves axially in
    lateral bending, u_x = -y w'); ``section``, the outrigger turned by the section
    rotation fitted from the nodes."""

    AXIS = "axis"
    ARM = "arm"
    SECTION = "section"


class AllocationRows(StrEnum):
    """Which rows of B an allocator serves: ``all`` (the rigid wrench and the modal rows,
    the literal reading of the paper's Eq. 16a) or ``rigid`` (the six rigid-body rows
    only: the modal demand is left to the structure)."""

    ALL = "all"
    RIGID = "rigid"


class Initial(StrEnum):
    """The start: on the track at t = 0, or at rest at the origin (``initial``)."""

    ON_TRACK = "on_track"
    REST = "rest"


class Deformation(StrEnum):
    """The modes at t = 0 (``initial_deformation``): undeformed, or the trim's static
    deflection."""

    UNDEFORMED = "undeformed"
    TRIM = "trim"


class OnDivergence(StrEnum):
    """What a diverging case does (``on_divergence``): truncate its artifact at the last
    good sample, or fail the job."""

    TRUNCATE = "truncate"
    FAIL = "fail"


class GuidanceType(StrEnum):
    """The guidance layer between the track and the law (``guidance.type``)."""

    NONE = "none"
    LINE_OF_SIGHT = "line_of_sight"


class WindType(StrEnum):
    """The wind model of a case (``wind.type``)."""

    NONE = "none"
    STEADY = "steady"
    GUST = "gust"
    TURBULENCE = "turbulence"


class LawKind(_Coded):
    """What the compiled controller runs (derived from the controller, not an option)."""

    OPEN_LOOP = "open_loop"
    COMPUTED_TORQUE = "computed_torque"
    LQR = "lqr"
    MPC = "mpc"


class ObserverKind(_Coded):
    """The observer the compiled loop runs (none, or an ObserverType)."""

    NONE = "none"
    PAPER = "paper"
    ESO = "eso"


GAINS: dict[Controller, tuple[tuple[float, ...], tuple[float, ...]]] = {
    Controller.TTC: ((0.2, 0.1, 6, 10, 0, 2, 0, 0, 0, 0), (4, 2, 1, 4, 0, 20, 0, 0, 0, 0)),
    Controller.SEC: ((0.2, 0.1, 6, 10, 0, 2, 0, 0, 70, 0), (4, 2, 1, 4, 0, 20, 0, 0, 5, 0)),
    Controller.SEC_PITCH: ((0.2, 0.1, 6, 10, 4, 2, 0, 0, 70, 0),
                           (4, 2, 1, 4, 5, 20, 0, 0, 5, 0)),
}
"""The paper's gains (MODEL.md §4) over the channels [x y z phi theta psi q1y q2y q1z q2z]:
K_P (1/s^2), K_D (1/s). The open loop and the LQR borrow TTC's and SEC-with-pitch's when
a PD law is asked of them (the LQR's state feedback is designed, pipeline.sim.lqr)."""
PRESET = {Controller.OPEN_LOOP: Controller.TTC, Controller.LQR: Controller.SEC_PITCH,
          Controller.MPC: Controller.SEC_PITCH}
SEC_FAMILY = (Controller.SEC, Controller.SEC_PITCH, Controller.LQR, Controller.MPC)
DESIGNED = (Controller.LQR, Controller.MPC)
"""Controllers designed on the linearised plant (pipeline.sim.lqr; the MPC on the LQR's
model, pipeline.sim.mpc)."""
"""Controllers whose defaults are the paper's SEC ingredients: elastic gains, deformed
allocation, observer."""

WIND_KEYS: dict[WindType, tuple[str, ...]] = {
    WindType.NONE: (),
    WindType.STEADY: ("speed_m_s", "from_deg"),
    WindType.GUST: ("amplitude_m_s", "length_m", "start_s", "azimuth_deg", "elevation_deg"),
    WindType.TURBULENCE: ("sigma_m_s", "length_m", "seed"),
}
"""The keys each wind type takes (pipeline.sim.wind)."""


@dataclass(frozen=True)
class WindOptions:
    """Wind of a case (pipeline.sim.wind): none; steady (``speed_m_s`` from ``from_deg``,
    meteorological); a (1 - cos) gust (``amplitude_m_s``, ``length_m``, ``start_s``,
    direction ``azimuth_deg``/``elevation_deg``, positive down); Dryden turbulence
    (``sigma_m_s``, scale ``length_m``, ``seed``). Only the type's keys may be given."""

    type: WindType = WindType.NONE
    speed_m_s: float = 0.0
    from_deg: float = 0.0
    amplitude_m_s: float = 2.0
    length_m: float | None = None
    """gust length (default 50 m) or turbulence scale length (default 200 m)"""
    start_s: float = 50.0
    azimuth_deg: float = 90.0
    elevation_deg: float = 0.0
    sigma_m_s: float | tuple[float, float, float] = 0.5
    seed: int = 0

    @property
    def gust_length_m(self) -> float:
        return 50.0 if self.length_m is None else self.length_m

    @property
    def turbulence_length_m(self) -> float:
        return 200.0 if self.length_m is None else self.length_m

    @classmethod
    def from_dict(cls, d: dict | None, where: str = "cases.wind") -> WindOptions:
        d = dict(d or {"type": "none"})
        kind = _enum(WindType, d.pop("type", "none"), f"{where}.type")
        unknown = sorted(set(d) - set(WIND_KEYS[kind]))
        if unknown:
            raise ConfigError(f"unknown wind option(s) {unknown} for type {kind}; expected "
                              f"{sorted(WIND_KEYS[kind])}", "config.yaml", column=where)
        if "sigma_m_s" in d and isinstance(d["sigma_m_s"], list):
            d["sigma_m_s"] = tuple(float(v) for v in d["sigma_m_s"])
        return cls(type=kind, **d)

    def to_dict(self) -> dict:
        """The options as config.yaml writes them (the type's keys only)."""
        out: dict[str, Any] = {"type": str(self.type)}
        for k in WIND_KEYS[self.type]:
            v = getattr(self, k)
            if v is not None:
                out[k] = list(v) if isinstance(v, tuple) else v
        return out


@dataclass(frozen=True)
class LQRWeights:
    """Largest acceptable excursions (Bryson's rule), pipeline.sim.lqr; units in the names."""

    position_m: float = 1.0
    angle_rad: float = 0.05
    modal: float = 0.2
    """m kg^1/2"""
    velocity_m_s: float = 0.5
    rate_rad_s: float = 0.05
    modal_rate: float = 1.0
    """m kg^1/2 / s"""
    thrust_N: float = 150.0
    clip: float = 3.0
    """errors beyond clip x the excursions above are limited before the gain (inf: off)"""
    clip_mode: str = "vector"
    """how: ``vector`` (the whole error vector scaled back so that its largest component is
    at its clip: the direction kept, every gain cut with it, the yaw axis's that the Munk
    moment makes open-loop unstable included) or ``channel`` (anti-windup per channel: each
    translational and modal error saturated at its own clip; the attitude and angular
    rate errors never limited, so the gain on an unstable axis is never cut)"""
    schedule_m_s: tuple[float, ...] = ()
    """design speeds of a gain schedule (m/s); empty: one design at the reference speed,
    or, with guidance, DEFAULT_SCHEDULE_M_S plus the reference speed"""
    modes_about: str = "trim"
    """what the modes are regulated about: ``undeformed`` (q = 0: the thrust also holds
    the static deflection the weight and buoyancy distributions would cause) or ``trim``
    (the static deflection q_trim: the modes are only damped about it)"""
    integral_time_s: float = 30.0
    """integral action on the position error (x, y, z): its weight is that of a position
    error held for this long (Bryson's rule on the integral); 0 or inf: off"""
    trim: str = "equilibrium"
    """the design point: ``equilibrium`` (pipeline.sim.trim: every force and moment
    balanced, the heaviness included) or ``drag`` (equal forward thrust balancing the
    drag, the modes at their static deflection: the earlier, not quite an equilibrium)"""
    integral_clip: float | None = None
    """the integral's clip in units of position_m x integral_time_s (None: ``clip``, the
    same as the position's); conditional integration (held while a propeller saturates) is
    the anti-windup, this only bounds it"""
    design_model: str = "full"
    """the model the gains are designed on: ``full`` (the rigid body and the modes together:
    the gains may use the rigid-elastic coupling of the attached axes, a stabilisation
    that holds only near the design point) or ``residualized`` (two time scales: the rigid
    loops designed on the modes' quasi-static residualisation, the modes' gains zero, so
    that no loop is closed at the elastic frequencies by design; pipeline.sim.lqr
    .residualize)"""
    thrust_bias: float = 0.0
    """thruster biasing: every propeller carries a thrust in the null space of the model's
    allocation (no net force, moment or modal load), the largest at this fraction of
    f_max, so that a correction changes the thrust vectors around it instead of turning
    them through zero (what a vectoring rate limit cannot do quickly); 0: none"""
    vectoring_horizon_s: float = 1.0
    """with a bias and a vectoring rate limit: the thrust square to each propeller's bias
    is weighted as an excursion of thrust_N times the fraction of f_max the biased
    propeller turns through in this time (mu_rate_max x horizon x its bias over f_max,
    at most 1)"""


DEFAULT_SCHEDULE_M_S = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
"""Gain-schedule speeds with guidance: from near hover (0.5 m/s; at 0 the lateral channel
loses its aerodynamic side force and the design its rank) to above the catch-up speed."""


@dataclass(frozen=True)
class MPCOptions:
    """The constrained MPC (pipeline.sim.mpc) on the LQR's linearised plant and weights
    (``lqr``): its horizon, sample time, mount-displacement weight and solver budget."""

    horizon: int = 10
    """prediction steps N (the terminal cost is the discrete Riccati matrix beyond them)"""
    sample_s: float = 0.1
    """the MPC's sample time (s): a whole number of the loop's Ts; the command is held"""
    mount_displacement_m: float | None = None
    """Bryson's excursion of the modal deformation at each mount (m); None: no such term
    (the LQR's modal weights alone)"""
    max_iterations: int = 200
    """the projected-gradient solver's iteration budget per solve"""
    tolerance_N: float = 1e-3
    """the solver stops when no thrust component of the plan moved more than this (N)"""
    prediction_lag: bool = True
    """the actuators' thrust lag in the prediction model (each propeller's thrust along its
    trim direction lagging its command, pipeline.sim.mpc.lag_projection); False leaves
    the lag to the loop, unmodelled, as the LQR does (docs/simulation.md, "MPC on the
    residualised model")"""
    blocks: tuple[int, ...] = ()
    """move blocking: how many MPC samples each move of the plan is held for (their count
    replaces ``horizon``, their sum the predicted steps); empty: ``horizon`` moves of one"""


@dataclass(frozen=True)
class GuidanceOptions:
    """Line-of-sight guidance of a virtual vehicle onto the track (pipeline.sim.guidance)."""

    type: GuidanceType = GuidanceType.NONE
    lookahead_m: float = 40.0
    along_track_gain_1_s: float = 0.05
    speed_gain_1_s: float = 0.2
    speed_margin_m_s: float = 1.0
    heading_bandwidth_rad_s: float = 0.15
    yaw_rate_max_rad_s: float = 0.05
    authority: float = 0.3
    """fraction of the propellers' surge / yaw acceleration the guidance may ask for"""
    heading_gate_deg: float = 20.0
    """turn, then go: the speed demand fades to zero as the heading error reaches this"""


@dataclass(frozen=True)
class ActuatorOptions:
    """The propellers' actuators (the paper assumes both instantaneous): the vectoring
    angle turns at most ``mu_rate_max_deg_s`` (deg/s), the thrust magnitude follows its
    command with a first-order lag of time constant ``thrust_time_constant_s`` (s).
    None: the vehicle's (manifest ``vehicle.thrust_limits``), instantaneous when it says
    nothing; 0 lag: instantaneous."""

    mu_rate_max_deg_s: float | None = None
    thrust_time_constant_s: float | None = None


@dataclass(frozen=True)
class FilterOptions:
    """Structural filters on the measured rates the computed-torque law feeds back
    (pipeline.sim.filters): one notch per elastic mode at the frequency the fit gives it
    (sqrt of the modal stiffness: never a typed number), and an optional low-pass
    roll-off. docs/simulation.md, "Structural filtering", states the frequency-separation
    rule."""

    notch: bool = False
    notch_q: float = 1.0
    """the notches' quality factor f_i / bandwidth (1: a notch as wide as its frequency,
    robust to a mode the fit places 30 % off)"""
    rolloff_hz: float | None = None
    """a second-order Butterworth low-pass at this frequency (Hz); None: none"""
    separation: float | None = None
    """the frequency-separation rule: every rigid-body rate gain K_D (1/s; the fast
    closed-loop pole of a computed-torque channel) capped at the first free-free elastic
    angular frequency over this factor; None: the gains as configured"""

    @property
    def active(self) -> bool:
        return self.notch or self.rolloff_hz is not None or self.separation is not None


@dataclass(frozen=True)
class AeroelasticOptions:
    """The quasi-steady aeroelastic coupling (issue 28 §3; pipeline.analysis.aeroelastic,
    docs/analysis.md): a slender-body strip model calibrated to the dataset's rigid
    coefficients gives the generalised aerodynamic forces of the deformation (aerodynamic
    stiffness and damping on the modes, their reaction on the rigid body), added to the
    plant's truth (the controller's model, design and trim do not know them). Off: today's
    plant, bit for bit."""

    coupling: bool = False


@dataclass(frozen=True)
class TruthOptions:
    """The plant's truth departing from the model the controller was designed on (the
    robustness studies, issue 24 §5): the controller, its design and its trim keep the
    nominal model; the plant gets these. ``mass_scale`` multiplies the structure's inertia
    (the rigid body's mass and moments, the rigid-elastic coupling and the modal mass, as
    inertia, the centre of gravity kept; the weight and the buoyancy stay: an error in what
    the model knows, not a heavier vehicle; pipeline.sim.build.with_truth),
    ``added_mass_scale`` the added mass, ``aero_scale`` every aerodynamic coefficient;
    ``side_force_N`` is a steady force along body y (N)."""

    mass_scale: float = 1.0
    added_mass_scale: float = 1.0
    aero_scale: float = 1.0
    side_force_N: float = 0.0

    @property
    def nominal(self) -> bool:
        return self == TruthOptions()


@dataclass(frozen=True)
class CaseOptions:
    """A simulation case (config.yaml ``cases.<name>``): every option and its default.

    The descriptions and ranges are in the schema (workflow/schemas/config.schema.yaml);
    ``None`` means "the controller's default" (elastic gains, deformed allocation and
    observer on for sec, sec_pitch and lqr; the preset gains; the basis's damping).
    """

    controller: Controller = Controller.SEC
    elastic_gains: bool | None = None
    deformed_allocation: bool | None = None
    observer: bool | None = None
    observer_gain: float = 1.0
    observer_type: ObserverType = ObserverType.PAPER
    observer_bandwidth_rad_s: float = 80.0
    feedforward: Feedforward = Feedforward.PAPER
    allocation: Allocation = Allocation.PINV
    KP: tuple[float, ...] | None = None
    KD: tuple[float, ...] | None = None
    initial: Initial = Initial.ON_TRACK
    initial_speed_m_s: float | None = None
    duration_s: float = 300.0
    Ts_s: float = 0.01
    substeps: int = 1
    thrust_model: ThrustModel = ThrustModel.FULL
    """the plant's truth (MODEL.md §8: the full mount rotation)"""
    mount_shapes: MountShapes = MountShapes.ARM
    """the plant's mode shapes at the mounts (its truth: the rigid outrigger)"""
    model_thrust_model: ThrustModel | None = None
    """the controller's model of the thrust; None: the paper's (Delta) for ttc and sec*,
    the plant's for the designed lqr (its design uses the best model there is)"""
    model_mount_shapes: MountShapes | None = None
    """the controller's model of the mount shapes; None: the paper's axis shapes for ttc
    and sec*, the plant's for lqr"""
    allocation_rows: AllocationRows = AllocationRows.ALL
    mass_model: MassSource = MassSource.FE
    added_mass: AddedMassSource = AddedMassSource.LAMB
    heaviness_N: float | None = None
    """weight minus buoyancy (N); None: the vehicle's (its manifest's buoyancy_source)"""
    zeta: float | None = None
    open_loop_thrust: str = "trim"
    """the open loop's constant thrust: ``trim`` (pipeline.sim.trim: every force and
    moment balanced at the static deflection, the heaviness included) or ``drag`` (equal
    forward thrust balancing the drag alone, the earlier reading)"""
    stiffness_scale: float = 1.0
    """the modal stiffness K times this (an envelope inflated harder or softer: the
    bending stiffness of a pressure-stabilised hull scales about with its pressure), the
    damping times its square root (the same damping ratios)"""
    reference_speed_m_s: float | None = None
    """the track's speed (m/s) along ``reference_velocity_m_s``'s direction; None: that
    vector's own magnitude"""
    wind: WindOptions = field(default_factory=WindOptions)
    reference_start_m: tuple[float, float, float] = (5.0, 7.0, 0.0)
    reference_velocity_m_s: tuple[float, float, float] = (3.0, 4.0, 0.0)
    initial_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """added to the initial position (m, inertial): the perturbed starts of an ensemble"""
    initial_rotation_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """added to the initial Euler angles (roll, pitch, yaw; rad)"""
    initial_sideslip_rad: float = 0.0
    """on the track: the initial sideslip (rad; the body velocity at the same speed turned
    to v = V sin beta)"""
    initial_speed_error_m_s: float = 0.0
    """on the track: added to the initial forward speed (m/s)"""
    initial_deformation: Deformation = Deformation.UNDEFORMED
    """the modes at t = 0: ``undeformed`` (q = 0: the weight, buoyancy and airload applied
    at once, a step the structure rings from) or ``trim`` (on the track: the static
    deflection of the plant's own trim at the track's speed, as a vehicle already flying
    it is deflected; at rest: undeformed)"""
    bounds: tuple[float, float, float, float] = (2000.0, 100.0, 10.0, 1e4)
    on_divergence: OnDivergence = OnDivergence.TRUNCATE
    lqr: LQRWeights = field(default_factory=LQRWeights)
    mpc: MPCOptions = field(default_factory=MPCOptions)
    guidance: GuidanceOptions = field(default_factory=GuidanceOptions)
    actuators: ActuatorOptions = field(default_factory=ActuatorOptions)
    truth: TruthOptions = field(default_factory=TruthOptions)
    structural_filter: FilterOptions = field(default_factory=FilterOptions)
    aeroelastic: AeroelasticOptions = field(default_factory=AeroelasticOptions)
    outside_table: str = "refuse"
    """a case commanded (or started above) outside its aerodynamic table's speeds:
    ``refuse`` at setup, or ``flag`` (run it, flagged; pipeline.sim.table_range)"""
    max_outside_fraction: float = 0.05
    """a run with more of its samples outside the table's (V, alpha, beta) range is
    flagged (``outside_table_flagged`` in its artifact, metrics and report)"""

    @classmethod
    def from_dict(cls, d: dict, where: str = "cases") -> CaseOptions:
        """Validate a case dict against the schema, then build the options.

        ``where`` names the case in messages (``cases.sec``, or the CLI's ``--options``).
        """
        validate_case(d, where)
        d = dict(d)
        enums = {"controller": Controller, "observer_type": ObserverType,
                 "feedforward": Feedforward, "allocation": Allocation, "initial": Initial,
                 "initial_deformation": Deformation,
                 "thrust_model": ThrustModel, "on_divergence": OnDivergence,
                 "mass_model": MassSource, "added_mass": AddedMassSource,
                 "mount_shapes": MountShapes, "model_mount_shapes": MountShapes,
                 "model_thrust_model": ThrustModel, "allocation_rows": AllocationRows}
        for k, e in enums.items():
            if k in d:
                d[k] = _enum(e, d[k], f"{where}.{k}")
        if "wind" in d:
            d["wind"] = WindOptions.from_dict(d["wind"], f"{where}.wind")
        if "lqr" in d:
            lq = {k: tuple(v) if isinstance(v, list) else v for k, v in d["lqr"].items()}
            d["lqr"] = LQRWeights(**lq)
        if "mpc" in d:
            mo = {k: tuple(v) if isinstance(v, list) else v for k, v in d["mpc"].items()}
            d["mpc"] = MPCOptions(**mo)
        if "actuators" in d:
            d["actuators"] = ActuatorOptions(**d["actuators"])
        if "truth" in d:
            d["truth"] = TruthOptions(**d["truth"])
        if "structural_filter" in d:
            d["structural_filter"] = FilterOptions(**d["structural_filter"])
        if "aeroelastic" in d:
            d["aeroelastic"] = _from_dict(AeroelasticOptions, d["aeroelastic"],
                                          f"{where}.aeroelastic")
        if "guidance" in d:
            g = dict(d["guidance"])
            if "type" in g:
                g["type"] = _enum(GuidanceType, g["type"], f"{where}.guidance.type")
            d["guidance"] = GuidanceOptions(**g)
        for k in ("KP", "KD", "reference_start_m", "reference_velocity_m_s", "bounds",
                  "initial_offset_m", "initial_rotation_rad"):
            if k in d and d[k] is not None:
                d[k] = tuple(float(v) for v in d[k])
        o = cls(**d)
        check_case(o, where)
        return o

    def to_dict(self) -> dict:
        """Plain JSON-able values (enums as their strings), as in config.yaml."""
        out = asdict(self)
        out["wind"] = self.wind.to_dict()
        return _plain(out)

    def replace(self, **changes) -> CaseOptions:
        return replace(self, **changes)


def _plain(v):
    if isinstance(v, StrEnum):
        return str(v)
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def _enum(e, value, where: str):
    try:
        return e(value)
    except ValueError:
        raise ConfigError(f"{value!r} is not one of {[str(m) for m in e]}", "config.yaml",
                          column=where) from None


def check_case(o: CaseOptions, where: str = "cases") -> None:
    """ConfigError for options that the schema's ranges let through but that cannot run,
    or that would be silently ignored (checked without the model, when the case is read:
    at planning, issue 26)."""
    if o.duration_s < o.Ts_s:
        raise ConfigError(f"{where}.duration_s = {o.duration_s:g} s is shorter than one "
                          f"controller sample (Ts_s = {o.Ts_s:g} s); expected at least one "
                          "sample", "config.yaml", column=f"{where}.duration_s")
    if o.initial_speed_m_s is not None and o.controller != Controller.OPEN_LOOP:
        raise ConfigError(f"{where}.initial_speed_m_s applies to the open loop only (its trim "
                          f"speed); controller {o.controller} tracks the reference",
                          "config.yaml", column=f"{where}.initial_speed_m_s",
                          hint="set the track's speed with reference_speed_m_s")
    if o.guidance.type != GuidanceType.NONE and o.controller == Controller.OPEN_LOOP:
        raise ConfigError("guidance needs a closed-loop controller (open_loop has none)",
                          "config.yaml", column=f"{where}.guidance")
    if o.reference_speed_m_s is not None and not any(o.reference_velocity_m_s):
        raise ConfigError("reference_speed_m_s needs a direction: reference_velocity_m_s "
                          "is zero", "config.yaml", column=f"{where}.reference_speed_m_s")


def case_schema() -> dict:
    """The JSON schema of one case (``cases.<name>`` of config.schema.yaml)."""
    from .config import schema

    return schema()["properties"]["cases"]["additionalProperties"]


@functools.lru_cache(maxsize=1)
def _case_validator():
    import jsonschema

    return jsonschema.Draft202012Validator(case_schema())


def validate_case(d: Any, where: str = "cases") -> None:
    """ConfigError naming the key when ``d`` is not a valid case (the schema's rules)."""
    _check_finite(d, where)
    v = _case_validator()
    errs = sorted(v.iter_errors(d), key=lambda e: list(map(str, e.absolute_path)))
    if errs:
        e = errs[0]
        key = ".".join([where, *map(str, e.absolute_path)])
        raise ConfigError(f"{key}: {e.message}", "config.yaml", column=key,
                          hint="see workflow/schemas/config.schema.yaml for the case options")


def _check_finite(v: Any, where: str) -> None:
    """ConfigError naming the key of the first NaN or infinite number in v (a JSON schema's
    ranges let them through; pipeline.config.check_finite's rules)."""
    from .config import check_finite

    check_finite({where: v}, [])


@dataclass(frozen=True)
class PlantOptions:
    """Physics switches of the plant (pipeline.sim.build.build_plant; defaults: the full
    model; the tests switch terms off). A case's are :attr:`ResolvedCase.plant`.

    heaviness_N: weight minus buoyancy (N); None: the vehicle's (Vehicle.buoyancy_N: the
    displaced air, or the weight for a manifest that says buoyancy_source: weight);
    thrust_model, mount_shapes: the plant's truth at the mounts; mass_model,
    added_mass_source: where M_RB, M_re and M_A come from (pipeline.options.MassSource,
    AddedMassSource); aero, added_mass, elastic, damping: terms on or off;
    added_mass_coriolis: include the added mass's Coriolis terms (the energy test);
    zeta: structural damping ratio override (None: the modal basis's);
    stiffness_scale: K times this, the damping times its square root (same ratios);
    fault, fault_omega_rad_s: an injected generalised force fault cos(w t).
    """

    heaviness_N: float | None = None
    thrust_model: ThrustModel = ThrustModel.FULL
    mount_shapes: MountShapes = MountShapes.ARM
    mass_model: MassSource = MassSource.FE
    added_mass_source: AddedMassSource = AddedMassSource.LAMB
    aero: bool = True
    added_mass: bool = True
    elastic: bool = True
    damping: bool = True
    added_mass_coriolis: bool = False
    fault: tuple[float, ...] | None = None
    fault_omega_rad_s: float = 0.0
    zeta: float | None = None
    stiffness_scale: float = 1.0


@dataclass(frozen=True)
class ResolvedCase:
    """A case with every default decided for a model with ``nq`` modal coordinates: all
    that the plant, the controller, the initial state and the loop are built from
    (pipeline.sim.build, pipeline.sim.simulate), and nothing is read from the options it
    came from (``given`` keeps them, for the record: a Dataset's ``case_options``)."""

    given: dict
    """the case's options as config.yaml writes them (CaseOptions.to_dict())"""
    nq: int
    controller: Controller
    law: LawKind
    KP: tuple[float, ...]
    """K_P over the 6 + nq channels (1/s^2); the modal entries zero without elastic gains"""
    KD: tuple[float, ...]
    """K_D over the 6 + nq channels (1/s)"""
    elastic_gains: bool
    deformed_allocation: bool
    observer: ObserverKind
    observer_gain: float
    """Lambda of the paper's observer (1/s on the diagonal)"""
    observer_bandwidth_rad_s: float
    """the extended-state observer's bandwidth (rad/s)"""
    feedforward: Feedforward
    allocation: Allocation
    allocation_rows: AllocationRows
    plant: PlantOptions
    """the plant's truth and physics switches"""
    model_thrust_model: ThrustModel
    """the controller's model of the thrust, decided"""
    model_mount_shapes: MountShapes
    """the controller's model of the mount shapes, decided"""
    initial: Initial
    initial_offset_m: tuple[float, float, float]
    initial_rotation_rad: tuple[float, float, float]
    initial_sideslip_rad: float
    initial_speed_error_m_s: float
    initial_deformation: Deformation
    reference_start_m: tuple[float, float, float]
    reference_velocity_m_s: tuple[float, float, float]
    """the track's velocity; for the open loop at ``initial_speed_m_s`` the speed scaled"""
    speed_m_s: float
    """the initial and trim airspeed"""
    psi_ref_rad: float
    duration_s: float
    Ts_s: float
    n_steps: int
    substeps: int
    open_loop_thrust: str
    wind: WindOptions
    lqr: LQRWeights
    mpc: MPCOptions
    guidance: GuidanceOptions
    guided: bool
    actuators: ActuatorOptions
    truth: TruthOptions
    structural_filter: FilterOptions
    """the plant's departures from the controller's model"""
    aeroelastic: AeroelasticOptions
    """the quasi-steady aeroelastic coupling in the plant's truth"""
    outside_table: str
    """``refuse`` or ``flag`` a case outside its aerodynamic table (pipeline.sim.table_range)"""
    max_outside_fraction: float
    bounds: tuple[float, float, float, float]
    on_divergence: OnDivergence

    @property
    def thrust_model(self) -> ThrustModel:
        """The plant's thrust model (its truth)."""
        return self.plant.thrust_model

    @property
    def sec(self) -> bool:
        return self.controller in SEC_FAMILY


def plant_options(case: CaseOptions) -> PlantOptions:
    """The plant's options of a case (what :func:`resolve` puts in ResolvedCase.plant)."""
    return PlantOptions(heaviness_N=case.heaviness_N, thrust_model=case.thrust_model,
                        mount_shapes=case.mount_shapes, zeta=case.zeta,
                        stiffness_scale=case.stiffness_scale,
                        mass_model=case.mass_model, added_mass_source=case.added_mass)


def gain_vector(values, nq: int, name: str) -> tuple[float, ...]:
    """Channel gains (6 + nq,): given as 6 + nq values, or as the paper's 10 over its basis
    [x y z phi theta psi q1y q2y q1z q2z] when the basis has those four coordinates."""
    v = tuple(float(x) for x in values)
    if len(v) == N_RIGID + nq:
        return v
    raise ConfigError(f"{name} has {len(v)} values; the modal basis has {nq} coordinates, so "
                      f"{N_RIGID + nq} are expected (x y z phi theta psi, then one per "
                      "coordinate)", "config.yaml", column=name)


def law_is_open_loop(c: Controller) -> bool:
    """True for the open-loop controller (no feedback: the trim thrust held)."""
    return c == Controller.OPEN_LOOP


def resolve(case: CaseOptions, nq: int) -> ResolvedCase:
    """Decide every default of ``case`` for a model with ``nq`` modal coordinates."""
    c = case.controller
    sec = c in SEC_FAMILY
    preset = PRESET.get(c, c)
    kp0, kd0 = GAINS[preset]
    elastic = sec if case.elastic_gains is None else case.elastic_gains
    if nq != len(kp0) - N_RIGID:
        # the paper's presets are over its basis [q1y q2y q1z q2z]; on another basis only
        # their rigid part means anything: it is kept when the modal gains are off anyway,
        # and otherwise the case must give its own (below, with the count expected)
        if not elastic or law_is_open_loop(c):
            kp0, kd0 = kp0[:N_RIGID] + (0.0,) * nq, kd0[:N_RIGID] + (0.0,) * nq
        elif case.KP is None or case.KD is None:
            raise ConfigError(f"controller {c}: the paper's elastic gains are over its four "
                              f"coordinates [q1y q2y q1z q2z]; this modal basis has {nq}: give "
                              f"KP and KD with {N_RIGID + nq} values each (or elastic_gains: "
                              "false)", "config.yaml", column="cases.KP")
    kp = list(gain_vector(case.KP if case.KP is not None else kp0, nq, "K_P"))
    kd = list(gain_vector(case.KD if case.KD is not None else kd0, nq, "K_D"))
    if not elastic:
        kp[N_RIGID:] = [0.0] * nq
        kd[N_RIGID:] = [0.0] * nq
    deformed = sec if case.deformed_allocation is None else case.deformed_allocation
    observer = sec if case.observer is None else case.observer
    v_ref = np.asarray(case.reference_velocity_m_s, float)
    psi_ref = math.atan2(v_ref[1], v_ref[0])
    speed = float(np.linalg.norm(v_ref))
    if case.reference_speed_m_s is not None:
        if not speed > 0:
            raise ConfigError("reference_speed_m_s needs a direction: reference_velocity_m_s "
                              "is zero", "config.yaml", column="cases.reference_speed_m_s")
        v_ref = v_ref * (float(case.reference_speed_m_s) / speed)
        speed = float(case.reference_speed_m_s)
    if c == Controller.OPEN_LOOP and case.initial_speed_m_s is not None:
        speed = float(case.initial_speed_m_s)
        v_ref = speed * np.array([math.cos(psi_ref), math.sin(psi_ref), 0.0])
    guided = case.guidance.type != GuidanceType.NONE
    if case.allocation == Allocation.DIRECT and c not in DESIGNED:
        raise ConfigError(f"allocation: direct applies a law's own thrust; controller {c} "
                          "commands a wrench (use pinv, prioritized or constrained, or the "
                          "lqr)", "config.yaml", column="cases.allocation")
    if guided and c == Controller.OPEN_LOOP:
        raise ConfigError("guidance needs a closed-loop controller (open_loop has none)",
                          "config.yaml", column="cases.guidance")
    law = {Controller.OPEN_LOOP: LawKind.OPEN_LOOP, Controller.LQR: LawKind.LQR,
           Controller.MPC: LawKind.MPC}.get(c, LawKind.COMPUTED_TORQUE)
    obs = ObserverKind.NONE if not observer else ObserverKind(str(case.observer_type))
    designed = c in DESIGNED
    if c == Controller.MPC:
        hold = case.mpc.sample_s / case.Ts_s
        if not (abs(hold - round(hold)) < 1e-9 and round(hold) >= 1):
            raise ConfigError(f"mpc.sample_s = {case.mpc.sample_s:g} s is not a whole number "
                              f"of the loop's Ts_s = {case.Ts_s:g} s", "config.yaml",
                              column="cases.mpc.sample_s",
                              hint="give a multiple of Ts_s (0.1 with the default 0.01)")
        if int(case.mpc.horizon) < 1 or int(case.mpc.max_iterations) < 1:
            raise ConfigError("mpc.horizon and mpc.max_iterations must be at least 1",
                              "config.yaml", column="cases.mpc")
    mtm = case.model_thrust_model or (case.thrust_model if designed else ThrustModel.PAPER)
    mms = case.model_mount_shapes or (case.mount_shapes if designed else MountShapes.AXIS)
    if case.lqr.design_model not in ("full", "residualized"):
        raise ConfigError(f"lqr.design_model = {case.lqr.design_model!r}; expected full or "
                          "residualized", "config.yaml", column="cases.lqr.design_model")
    if not 0.0 <= case.lqr.thrust_bias < 1.0:
        raise ConfigError(f"lqr.thrust_bias = {case.lqr.thrust_bias!r}; expected a fraction "
                          "of f_max in [0, 1)", "config.yaml", column="cases.lqr.thrust_bias")
    if (c == Controller.MPC and case.lqr.design_model == "residualized"
            and case.mpc.mount_displacement_m is not None):
        raise ConfigError("mpc.mount_displacement_m weights the modal states, which the "
                          "residualised prediction (lqr.design_model: residualized) does "
                          "not have", "config.yaml", column="cases.mpc.mount_displacement_m",
                          hint="drop it, or design on lqr.design_model: full")
    if case.lqr.integral_clip is not None and not case.lqr.integral_clip > 0.0:
        raise ConfigError(f"lqr.integral_clip = {case.lqr.integral_clip!r}; expected a "
                          "positive multiple of position_m x integral_time_s", "config.yaml",
                          column="cases.lqr.integral_clip")
    if not case.lqr.vectoring_horizon_s > 0.0:
        raise ConfigError(f"lqr.vectoring_horizon_s = {case.lqr.vectoring_horizon_s!r}; "
                          "expected a positive time (s)", "config.yaml",
                          column="cases.lqr.vectoring_horizon_s")
    if case.lqr.clip_mode not in ("vector", "channel"):
        raise ConfigError(f"lqr.clip_mode = {case.lqr.clip_mode!r}; expected vector or "
                          "channel", "config.yaml", column="cases.lqr.clip_mode")
    if case.lqr.modes_about not in ("undeformed", "trim"):
        raise ConfigError(f"lqr.modes_about = {case.lqr.modes_about!r}; expected undeformed or "
                          "trim", "config.yaml", column="cases.lqr.modes_about")
    return ResolvedCase(
        given=case.to_dict(), nq=nq, controller=c, law=law, KP=tuple(kp), KD=tuple(kd),
        elastic_gains=elastic, deformed_allocation=deformed, observer=obs,
        observer_gain=float(case.observer_gain),
        observer_bandwidth_rad_s=float(case.observer_bandwidth_rad_s),
        feedforward=case.feedforward, allocation=case.allocation,
        allocation_rows=case.allocation_rows, plant=plant_options(case),
        model_thrust_model=mtm, model_mount_shapes=mms, initial=case.initial,
        initial_offset_m=tuple(case.initial_offset_m),
        initial_rotation_rad=tuple(case.initial_rotation_rad),
        initial_sideslip_rad=float(case.initial_sideslip_rad),
        initial_speed_error_m_s=float(case.initial_speed_error_m_s),
        initial_deformation=case.initial_deformation,
        reference_start_m=tuple(case.reference_start_m),
        reference_velocity_m_s=tuple(float(x) for x in v_ref), speed_m_s=speed,
        psi_ref_rad=psi_ref, duration_s=float(case.duration_s), Ts_s=float(case.Ts_s),
        n_steps=int(round(case.duration_s / case.Ts_s)), substeps=int(case.substeps),
        open_loop_thrust=case.open_loop_thrust, wind=case.wind, lqr=case.lqr, mpc=case.mpc,
        guidance=case.guidance, guided=guided, actuators=case.actuators, truth=case.truth,
        structural_filter=case.structural_filter, aeroelastic=case.aeroelastic,
        outside_table=str(case.outside_table),
        max_outside_fraction=float(case.max_outside_fraction),
        bounds=tuple(case.bounds), on_divergence=case.on_divergence)


# --------------------------------------------------------------------------------------------
# recordings
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RecordingOptions:
    """Choices of a recording (config.yaml ``recordings:``; pipeline.recordings,
    docs/recordings.md).

    Attributes
    ----------
    exaggeration : float
        Factor on the elastic displacements drawn in 3-D (hull mesh, elastic
        axis, mount positions), > 0. Colours and time series are true values.
    mesh_rate_hz : float
        Rate of the 3-D scene (mesh, thrust arrows), Hz, > 0;
        capped at the simulation's sample rate.
    max_vertices : int
        Hull mesh vertices (surface nodes kept), >= 20.
    arrow_m_per_N : float
        Drawn arrow length per newton of thrust, m/N, > 0.
    trajectory_rate_hz : float
        Sample rate of the static trajectory polylines, Hz, > 0.
    series_rate_hz : float or None
        Bins per second of the time series' min-max decimation: each bin keeps its
        smallest and largest sample of every series, in the order they occurred (the
        envelope a plot draws, at two rows per bin), and the body pose goes at
        ``mesh_rate_hz``; None: every simulation sample of both (the full-rate file).
    quantize : bool
        Round the drawn vertex positions to a power-of-two grid of at most the hull length
        / 2048 and the time series to a power-of-two step of at most 2^-16 of each
        series' largest magnitude (the file compresses the zero bits); False: as computed.
    comparison : tuple of str
        The cases of the comparison recording (``recordings/comparison.rrd``), side by
        side in this order; each must be one of the dataset's cases (empty: none).
    """

    exaggeration: float = 20.0
    mesh_rate_hz: float = 10.0
    max_vertices: int = 300
    arrow_m_per_N: float = 0.02
    trajectory_rate_hz: float = 2.0
    series_rate_hz: float | None = 10.0
    quantize: bool = True
    comparison: tuple[str, ...] = ("ttc", "sec", "sec_lqr", "sec_robust", "sec_mpc")

    def __post_init__(self) -> None:
        for name in ("exaggeration", "mesh_rate_hz", "arrow_m_per_N", "trajectory_rate_hz",
                     "series_rate_hz"):
            v = getattr(self, name)
            if v is None and name == "series_rate_hz":
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"recordings.{name} = {v!r}; expected a finite number > 0"
                                  + (" or null (every sample)" if name == "series_rate_hz"
                                     else ""), column=f"recordings.{name}")
        if int(self.max_vertices) != self.max_vertices or self.max_vertices < 20:
            raise ConfigError(f"recordings.max_vertices = {self.max_vertices!r}; expected an "
                              "integer >= 20", column="recordings.max_vertices")
        if not isinstance(self.quantize, bool):
            raise ConfigError(f"recordings.quantize = {self.quantize!r}; expected true or "
                              "false", column="recordings.quantize")
        cmp = self.comparison
        if (isinstance(cmp, str) or not isinstance(cmp, (list, tuple))
                or not all(isinstance(c, str) and c for c in cmp) or len(set(cmp)) != len(cmp)):
            raise ConfigError(f"recordings.comparison = {cmp!r}; expected a list of distinct "
                              "case names (config.yaml cases; empty: no comparison)",
                              column="recordings.comparison")
        object.__setattr__(self, "comparison", tuple(cmp))

    @classmethod
    def from_dict(cls, d: dict | None) -> RecordingOptions:
        return _from_dict(cls, d, block="recordings")



@dataclass(frozen=True)
class SimOutputOptions:
    """How the sim stage stores a run (config.yaml ``sim_output:``; docs/simulation.md,
    "What a run writes").

    Attributes
    ----------
    precision : str
        ``single``: the histories other than the tracked positions stored as IEEE single
        at the full controller rate, their mantissas rounded to ``significant_bits`` (the
        netCDF-C BitRound quantisation, its attribute on each variable) so that they
        compress; ``position``, ``X`` and ``X_ref`` stay double (:data:`DOUBLE_VARIABLES`:
        single resolves a position of 3 km to 0.2 mm, coarser than a good law's tracking
        error). The metrics are computed in double before storing (pipeline.sim.summary).
        ``double``: every history as computed.
    complevel : int
        zlib level 0-9 of the HDF5 chunks (with the shuffle filter); 0 stores uncompressed.
    significant_bits : int
        Mantissa bits kept of the single histories, 1-23 (23: every bit of single); each
        stored value is within 2^-(significant_bits + 1) of the computed one, relatively
        (14: 3.1e-5, four and a half significant digits).
    """

    precision: str = "single"
    complevel: int = 4
    significant_bits: int = 14

    def __post_init__(self) -> None:
        if self.precision not in ("single", "double"):
            raise ConfigError(f"sim_output.precision = {self.precision!r}; expected 'single' "
                              "or 'double'", column="sim_output.precision")
        for name, lo, hi in (("complevel", 0, 9), ("significant_bits", 1, 23)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or int(v) != v \
                    or not lo <= v <= hi:
                raise ConfigError(f"sim_output.{name} = {v!r}; expected an integer {lo}-{hi}",
                                  column=f"sim_output.{name}")

    @classmethod
    def from_dict(cls, d: dict | None) -> SimOutputOptions:
        return _from_dict(cls, d, block="sim_output")

    def rounded(self, name: str, values) -> bool:
        """Whether the history ``name`` is stored in single with rounded mantissas."""
        return (self.precision == "single" and name not in DOUBLE_VARIABLES
                and getattr(values, "dtype", None) is not None and values.dtype.kind == "f")

    def encoding(self, ds) -> dict:
        """The NetCDF encoding of ``ds``'s data variables (xarray ``to_netcdf``)."""
        enc = {}
        for k, v in ds.data_vars.items():
            if v.dtype.kind not in "fiub":
                continue
            e = {"zlib": self.complevel > 0, "shuffle": self.complevel > 0}
            if self.complevel > 0:
                e["complevel"] = int(self.complevel)
            if self.rounded(k, v):
                e["dtype"] = "float32"
            enc[k] = e
        return enc


DOUBLE_VARIABLES = frozenset({"position", "X", "X_ref"})
"""The histories a single-precision file keeps in double: the positions whose difference
is the tracking error (SimOutputOptions); of X and X_ref, whose channels are also angles
and modal coordinates, the channels but x, y, z are rounded in double to the same
significant bits (:data:`POSITION_CHANNELS`)."""
POSITION_CHANNELS = ("x", "y", "z")


def bitround(values, significant_bits: int, dtype=None):
    """``values`` as float32 (or ``dtype``, float64 too) with their mantissas rounded to
    ``significant_bits`` bits (round half up on the bit pattern, as netCDF-C's BitRound:
    each finite value within 2^-(significant_bits + 1) of the cast value, relatively; inf
    and NaN unchanged; the largest finite values stay finite)."""
    import numpy as np

    dt = np.dtype(np.float32 if dtype is None else dtype)
    uint, mant = {4: (np.uint32, 23), 8: (np.uint64, 52)}[dt.itemsize]
    with np.errstate(over="ignore", invalid="ignore"):
        a = np.array(values, dtype=dt)
    drop = mant - int(significant_bits)
    if drop <= 0:
        return a
    bits = a.view(uint)
    fin = np.isfinite(a)
    full = (1 << (8 * dt.itemsize)) - 1
    half = uint(1 << (drop - 1))
    mask = uint((full << drop) & full)
    expo = uint(((1 << (8 * dt.itemsize - 1 - mant)) - 1) << mant)  # the exponent field
    rounded = (bits[fin] + half) & mask
    # a carry into an all-ones exponent would make a finite value inf: keep it finite
    ok = (rounded & expo) != expo
    bits[fin] = np.where(ok, rounded, bits[fin] & mask)
    return a


# --------------------------------------------------------------------------------------------
# sweeps.<name>
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepSummaryOptions:
    """A sweep's summary figure (config.yaml ``sweeps.<name>.summary``)."""

    x: str | None = None
    """the parameter on the figure's x axis; None: the first parameter"""
    hue: str | None = None
    """a parameter drawn as one line per value (with ``panels``)"""
    title: str | None = None
    """added to the figure's title"""
    panels: tuple[dict, ...] | None = None
    """a parameter study's panels instead of the default three (pipeline.sweeps.study_figure):
    each ``{metric, base}``, ``{metric, ratio: [numerator, denominator]}`` or ``{metric}``"""


@dataclass(frozen=True)
class SweepOptions:
    """A sweep (config.yaml ``sweeps.<name>``; pipeline.sweeps, docs/sweeps.md): the base
    cases, the overrides applied to them, the parameters that vary and how they are
    sampled, the chunks. ``bases`` and ``parameters`` have no default: the schema requires
    them. :func:`pipeline.sweeps.resolve` passes on every field (``to_dict``) with the
    sweep's ``name`` and its base ``cases``."""

    bases: tuple[str, ...]
    """base cases (names in ``cases``): every parameter point runs each, the first is the
    reference of the ratios"""
    parameters: dict[str, Any]
    """dotted case-option paths (``wind.amplitude_m_s``, ``heaviness_N``, ...) or
    ``KP_scale`` / ``KD_scale`` / ``gain_scale``, and their values: grid, a list; random, a
    list (choice), ``{uniform: [lo, hi]}`` or ``{integers: [lo, hi]}``"""
    enabled: bool = True
    """part of the default run"""
    overrides: dict[str, Any] = field(default_factory=dict)
    """case options applied to every base (e.g. duration_s, wind)"""
    sampling: str = "grid"
    """``grid`` (the cartesian product, in declared order) or ``random``"""
    samples: int | None = None
    """random: the number of points (required then)"""
    seed: int = 0
    """random: the numpy default_rng seed"""
    chunk_size: int = 50
    """cases per job"""
    datasets: tuple[str, ...] | None = None
    """the datasets the sweep runs on; None: every dataset"""
    summary: SweepSummaryOptions = field(default_factory=SweepSummaryOptions)

    @classmethod
    def from_dict(cls, d: Mapping, where: str = "sweeps") -> SweepOptions:
        """A ``sweeps.<name>`` entry (``where`` names it in messages)."""
        d = dict(d)
        missing = [f.name for f in fields(cls)
                   if f.default is MISSING and f.default_factory is MISSING and f.name not in d]
        if missing:
            raise ConfigError(f"{where}: {', '.join(missing)} missing (a sweep needs bases and "
                              "parameters)", "config.yaml", column=where)
        summary = d.pop("summary", None)
        o = _from_dict(cls, d)
        if summary is not None:
            o = replace(o, summary=_from_dict(SweepSummaryOptions, summary))
        return o

    def to_dict(self) -> dict:
        """Every field as plain JSON-able values (tuples as lists)."""
        return _plain(asdict(self))

# --------------------------------------------------------------------------------------------
# claims and ensembles
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ClaimsOptions:
    """config.yaml ``claims``: the ensembles and how their fractions become verdicts
    (pipeline.claims, pipeline.ensembles; docs/simulation.md, section Claims).

    The defaults are here and nowhere else (the schema declares none; a test checks that
    its keys are these fields).
    """

    ensemble_size: int = 32
    """perturbed starts per chaotic claim case"""
    offset_m: float = 1e-3
    """each start's position moved by exactly this (m), in a random direction"""
    rotation_rad: float = 1e-3
    """and its Euler angles by exactly this (rad), in another random direction"""
    seed: int = 20260317
    """numpy default_rng seed of the directions"""
    probe_m: float = 1e-6
    """the chaos probe: the start moved by this in position (m) ..."""
    probe_rad: float = 1e-6
    """... and in attitude (rad); also a thousandth of both (the linearity check)"""
    chaos_threshold: float = 0.01
    """a case is chaotic when the probe moves a metric by more than this fraction of its
    value (or of its floor, pipeline.ensembles.CHAOS_METRICS)"""
    holds_fraction: float = 0.8
    """an ensemble claim holds when it holds for at least this fraction of the starts
    whose precondition holds"""
    min_testable_fraction: float = 0.5
    """an ensemble claim is not testable when its precondition holds for fewer starts"""

    @classmethod
    def from_dict(cls, d: Mapping | None) -> ClaimsOptions:
        return _from_dict(cls, dict(d or {}))


# --------------------------------------------------------------------------------------------
# the region of attraction
# --------------------------------------------------------------------------------------------


ROA_BOX_UNITS = {"heading_deg": "deg", "lateral_m": "m", "vertical_m": "m",
                 "sideslip_deg": "deg", "speed_error_m_s": "m/s"}
"""The region of attraction's box: each perturbation and its unit (RoaBox's fields)."""


@dataclass(frozen=True)
class RoaBox:
    """config.yaml ``roa.box``: the range [lo, hi] of each perturbation of a start
    (pipeline.roa; docs/roa.md). lo = hi fixes a perturbation."""

    heading_deg: tuple[float, float] = (-5.0, 5.0)
    """heading offset (deg), added to the start's yaw"""
    lateral_m: tuple[float, float] = (-5.0, 5.0)
    """cross-track offset (m), horizontal and square to the track, left of it positive"""
    vertical_m: tuple[float, float] = (-2.0, 2.0)
    """vertical offset (m), down positive (the inertial z)"""
    sideslip_deg: tuple[float, float] = (-5.0, 5.0)
    """initial sideslip (deg; a start on the track only)"""
    speed_error_m_s: tuple[float, float] = (0.0, 0.0)
    """initial speed error (m/s; a start on the track only)"""


@dataclass(frozen=True)
class RoaOptions:
    """config.yaml ``roa:``: the region-of-attraction stage (pipeline.roa, docs/roa.md).

    The defaults are here and nowhere else (the schema declares none)."""

    enabled: bool = True
    """part of the default run"""
    cases: tuple[str, ...] | None = None
    """the cases to evaluate (among those the dataset runs); None: every one with a
    closed-loop controller"""
    n_starts: int = 64
    """seeded starts per case"""
    n_starts_by_case: dict[str, int] = field(default_factory=dict)
    """starts for the cases named here instead of n_starts"""
    seed: int = 20261224
    """seed of the Latin hypercube (scipy.stats.qmc)"""
    box: RoaBox = field(default_factory=RoaBox)
    duration_s: float = 300.0
    """each start's run (s), instead of the case's own duration"""
    duration_s_by_case: dict[str, float] = field(default_factory=dict)
    """the run of the cases named here instead of duration_s (s; a start from rest that
    has to reach the track first)"""
    last_s: float = 100.0
    """the RMS window at the end of a run (s): the loop's rms_position_error_last100s_m
    (pipeline.sim.run_metrics.LAST_S), so 100 s and nothing else"""
    threshold_m: float = 1.0
    """a start is tracked when its run completes with the RMS position error over the
    last last_s below this (m)"""

    @classmethod
    def from_dict(cls, d: Mapping | None, where: str = "roa") -> RoaOptions:
        """A ``roa`` section (``where`` names it in messages): ConfigError naming the key
        of a reversed range or a start count below one (the window ``last_s`` is checked
        against the loop's by pipeline.roa.roa_options)."""
        d = dict(d or {})
        box = d.pop("box", None)
        if "n_starts_by_case" in d:
            d["n_starts_by_case"] = dict(d["n_starts_by_case"] or {})
        if "duration_s_by_case" in d:
            d["duration_s_by_case"] = {str(k): float(v) for k, v in
                                       dict(d["duration_s_by_case"] or {}).items()}
        o = _from_dict(cls, d)
        if box is not None:
            if not isinstance(box, Mapping):
                raise ConfigError(f"{where}.box: {box!r}; expected a mapping of ranges",
                                  "config.yaml", column=f"{where}.box")
            b = _from_dict(RoaBox, dict(box))
            o = replace(o, box=b)
        for k in ROA_BOX_UNITS:
            rng = getattr(o.box, k)
            key = f"{where}.box.{k}"
            if not (isinstance(rng, (tuple, list)) and len(rng) == 2 and all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) for v in rng)):
                raise ConfigError(f"{key}: {rng!r}; expected [lo, hi], two numbers "
                                  f"({ROA_BOX_UNITS[k]})", "config.yaml", column=key)
            lo, hi = map(float, rng)
            if lo > hi:
                raise ConfigError(f"{key}: [{lo:g}, {hi:g}] is a reversed range; expected "
                                  "lo <= hi", "config.yaml", column=key,
                                  hint=f"write [{hi:g}, {lo:g}]")
            o = replace(o, box=replace(o.box, **{k: (lo, hi)}))
        for key, n in [("n_starts", o.n_starts), *[(f"n_starts_by_case.{c}", v)
                                                   for c, v in o.n_starts_by_case.items()]]:
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                raise ConfigError(f"{where}.{key} = {n!r}; expected a whole number of starts, "
                                  "at least 1", "config.yaml", column=f"{where}.{key}")
        for key, t in [("duration_s", o.duration_s), *[
                (f"duration_s_by_case.{c}", v) for c, v in o.duration_s_by_case.items()]]:
            if not t > 0:
                raise ConfigError(f"{where}.{key} = {t:g}; expected a positive duration (s)",
                                  "config.yaml", column=f"{where}.{key}")
        if not o.threshold_m > 0:
            raise ConfigError(f"{where}.threshold_m = {o.threshold_m:g}; expected a positive "
                              "distance (m)", "config.yaml", column=f"{where}.threshold_m")
        return o

    def starts_of(self, case: str) -> int:
        """The number of starts of ``case``."""
        return int(self.n_starts_by_case.get(case, self.n_starts))

    def duration_of(self, case: str) -> float:
        """The run of each start of ``case`` (s)."""
        return float(self.duration_s_by_case.get(case, self.duration_s))

    def to_dict(self) -> dict:
        """Every field as plain JSON-able values (tuples as lists)."""
        return _plain(asdict(self))


# --------------------------------------------------------------------------------------------
# the linear analysis
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AnalysisOptions:
    """config.yaml ``analysis:`` (workflow/schemas/config.schema.yaml; docs/analysis.md)."""

    speeds_m_s: tuple[float, ...] = (0.5, 2.0, 5.0, 8.0, 12.0)
    """airspeeds of the analysis (m/s); each case's own speed is added"""
    lqr: str = "redesign"
    """an unguided LQR at each speed: ``redesign`` (designed there) or ``as_configured``
    (its configured gains; a guided case always keeps its schedule)"""
    neutral_growth_1_s: float = 1e-3
    """|growth rate| below this (1/s) is neutral: neither stable nor unstable"""
    fd_step: float = 1e-6
    """central-difference step, relative to max(1, |value|)"""
    frequencies: int = 160
    """points of the stored frequency grid (log-spaced from f_min_hz to Nyquist)"""
    f_min_hz: float = 1e-3
    saturation_threshold: float = 0.25
    """predictions: a nonlinear run saturated for more than this fraction of its samples is
    outside the linear model"""
    key_cases: tuple[str, ...] = ("open_loop_low", "ttc", "sec", "sec_lqr")
    """the cases the Campbell and singular-value figures show"""
    aeroelastic_mach_max: float = 0.3
    """the divergence and flutter search (analysis/aeroelastic.parquet) up to the dynamic
    pressure of this Mach number at the dataset's temperature (the incompressible
    quasi-steady strip model's limit)"""
    aeroelastic_nonlinear_check: bool = True
    """fly each loop's predicted crossing just below and above it (two runs per crossing)"""

    @classmethod
    def from_dict(cls, d: dict | None) -> AnalysisOptions:
        d = dict(d or {})
        names = set(cls.__dataclass_fields__)
        unknown = sorted(set(d) - names)
        if unknown:
            raise ConfigError(f"unknown analysis option(s) {unknown}; expected {sorted(names)}",
                              "config.yaml", column="analysis")
        for k in ("speeds_m_s", "key_cases"):
            if k in d:
                d[k] = tuple(d[k])
        if d.get("lqr", "redesign") not in ("redesign", "as_configured"):
            raise ConfigError(f"analysis.lqr = {d['lqr']!r}; expected redesign or as_configured",
                              "config.yaml", column="analysis.lqr")
        return cls(**d)


# --------------------------------------------------------------------------------------------
# the workflow's folders: raw_root, processed_root, log_root
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PathOptions:
    """Where the workflow reads and writes (config.yaml's top-level ``raw_root``,
    ``processed_root``, ``log_root``; workflow/rules/common.smk)."""

    raw_root: str = "data/raw"
    """folder holding the dataset folders (``<raw_root>/<dataset>/``)"""
    processed_root: str = "data/processed"
    """folder for every stage's artifacts (regenerable, git-ignored)"""
    log_root: str = "logs"
    """folder for the per-rule logs"""

    @classmethod
    def from_config(cls, cfg: Mapping) -> PathOptions:
        """The folders of a whole configuration (its other keys are other options)."""
        return cls(**{f.name: cfg[f.name] for f in fields(cls) if f.name in cfg})
