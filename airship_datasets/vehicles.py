"""Plausible random vehicles in real ANSYS export formats: ``draw(seed)``, ``write(spec, dir)``.

A seeded draw of an airship other than the shipped two, written as a dataset folder
(manifest, Fluent report and monitor files, Mechanical text exports) with the physics of
the reference generator (:mod:`.hull`, :mod:`.structure`, :mod:`.aero`) and the export
variants real users' files show. What a draw varies (docs/generated_vehicles.md):

- the hull: length 30-150 m, fineness 3.5-5.5, nose 36-45 % of the length;
- the operating point: an ISA altitude the vehicle can float at (the lift must carry
  the envelope, the gas, the gondola, the propulsion units and the fins);
- the mass: neutrally buoyant within -1 % to +1 % (heaviness carried by the thrust),
  the CG 5-15 % of the diameter below the centre of volume (a pendulum-stable vehicle),
  the gondola below the hull closing the budget;
- 3 to 8 vectored propellers on outriggers 20-60 % of the hull's radius outside the
  envelope, in pairs (an odd count adds a keel unit under the hull); symmetric in y, or
  not (pairs staggered in x, a keel unit off the centreline);
- the structure: the clamped Timoshenko beam of the inflated envelope
  (:func:`.structure.build_model`), the gas (and internal structure) carried in the
  volume or as non-structural mass on the envelope; planar modes whose off-plane
  exports are all zero when the structure is symmetric;
- the exports: participation factors about the model's origin (the model's origin at
  the body origin, the nose or the tail) or already about the body origin; the
  solution in (m, kg) or (mm, t), the deformation exports in m or mm; the frequency
  table as a plain export or Mechanical's Tabular Data copy, or the participation table
  serving as both; Fluent columns under the canonical or the team's own names
  (``cfz-up`` with scale -1), CRLF or LF, the moment centre at the body origin or the
  nose; a grid of FSI conditions (3-4 speeds, 3-4 angles of attack, 2-3 sideslips,
  mirrored by symmetry).

Every number a draw takes is in its :class:`VehicleSpec`, written into the manifest's
``generator`` section, so a dataset says how it was made. Deterministic for a seed.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .aero import (
    COEFFICIENTS,
    AeroParams,
    Fin,
    _model,
    coefficient_history,
    condition_id,
    envelope_scale,
    lamb_k_factors,
    monitor_history,
    transient_period_s,
)
from .generate import staged_folder, write_manifest
from .hull import Hull, surface_mesh
from .structure import (
    R_AIR_J_KG_K,
    StructureParameters,
    _hull_integrals,
    build_model,
    format_frequency,
    format_mechanical,
    mass_budget,
    node_areas,
    rigid_body_field,
)

G0 = 9.80665
"""Standard gravity, m/s^2 (ISO 2533)."""
LENGTHS = {"m": 1.0, "mm": 1e-3}
MASSES = {"kg": 1.0, "t": 1e3}
OWN_COLUMNS = {"cx": ("cfx", 1.0), "cy": ("cfy", 1.0), "cz": ("cfz-up", -1.0),
               "cl": ("cmx", 1.0), "cm": ("cmy", 1.0), "cn": ("cmz", 1.0)}
"""A team's own Fluent report names; ``cfz-up`` is positive up (manifest scale -1)."""
MONITORS = ("disp-nose", "disp-tail", "disp-top")


def isa(altitude_m: float) -> tuple[float, float, float]:
    """ISA temperature (K), pressure (Pa) and density (kg/m^3) at a geopotential altitude.

    ISO 2533:1975: troposphere to 11 km (lapse 6.5 K/km from 288.15 K, 101325 Pa), the
    isothermal layer at 216.65 K above it (to 20 km).
    """
    h = float(altitude_m)
    if not 0.0 <= h <= 20000.0:
        raise ValueError(f"altitude {h} m outside 0..20000 m")
    if h <= 11000.0:
        t = 288.15 - 0.0065 * h
        p = 101325.0 * (t / 288.15) ** (G0 / (0.0065 * R_AIR_J_KG_K))
    else:
        t = 216.65
        p11 = 101325.0 * (t / 288.15) ** (G0 / (0.0065 * R_AIR_J_KG_K))
        p = p11 * math.exp(-G0 * (h - 11000.0) / (R_AIR_J_KG_K * t))
    return t, p, p / (R_AIR_J_KG_K * t)


@dataclass(frozen=True)
class VehicleSpec:
    """Everything a drawn vehicle is made of (SI; body frame x forward, y starboard, z down,
    origin at the centre of volume). :func:`draw` fills it; :func:`write` writes it."""

    seed: int
    name: str
    nose_semi_axis_m: float
    tail_semi_axis_m: float
    radius_m: float
    altitude_m: float
    heaviness_fraction: float
    """(weight - rho g Vol) / (rho g Vol) of the vehicle (positive heavy)"""
    cg_depth_m: float
    """CG below the centre of volume (body z), m"""
    propellers: tuple[tuple[float, float, float], ...]
    symmetric: bool
    """masses symmetric in y (planar bending modes, all-zero off-plane exports)"""
    f_max_N: float
    unit_mass_kg: float
    fin_mass_kg: float
    gondola_depth_m: float
    """gondola centroid below the axis, m"""
    areal_density_kg_m2: float
    youngs_modulus_Pa: float
    pressure_differential_Pa: float
    gas_location: str
    """``volume`` or ``envelope`` (non-structural mass on the envelope in the FE model)"""
    participation_about: str
    """``model_origin`` or ``body_origin``"""
    model_origin_m: tuple[float, float, float]
    """body coordinates of the Mechanical model's origin (structure.to_body.origin_m)"""
    solver_units: tuple[str, str]
    """(length, mass) of the modal solution: (m, kg) or (mm, t)"""
    export_length: str
    """length unit of the deformation exports' headers: m or mm"""
    frequency_table: str
    """``plain``, ``tabular`` (Mechanical's Tabular Data copy) or ``participation``
    (the participation table serves as the frequency table)"""
    own_columns: bool
    crlf: bool
    moment_center_m: tuple[float, float, float]
    v_levels: tuple[float, ...]
    alpha_levels: tuple[float, ...]
    beta_levels: tuple[float, ...]
    time_step_s: float
    """the coupling step at most (s); a shorter one where the FSI oscillation needs it"""
    record_periods: float
    """each run lasts this many periods of its FSI oscillation (the first bending mode's)"""
    n_around: int
    """surface-mesh nodes per ring (the rings follow: at least three in the gondola's
    clamped span, whose shapes must show it at rest)"""
    n_extra_modes: int
    """exported modes beyond the first and second bending pairs"""

    @property
    def hull(self) -> Hull:
        return Hull(nose_semi_axis_m=self.nose_semi_axis_m,
                    tail_semi_axis_m=self.tail_semi_axis_m, radius_m=self.radius_m)

    @property
    def atmosphere(self) -> dict[str, float]:
        t, _, rho = isa(self.altitude_m)
        return {"altitude_m": self.altitude_m, "temperature_K": round(t, 4),
                "density_kg_m3": round(rho, 6), "gravity_m_s2": G0}

    @property
    def mass_kg(self) -> float:
        """Total mass: the displaced air times (1 + heaviness fraction), kg."""
        return (self.atmosphere["density_kg_m3"] * self.hull.volume_m3
                * (1.0 + self.heaviness_fraction))

    @property
    def fit_method(self) -> str:
        """The aerodynamic interpolant its conditions support: cubic needs 4 levels per
        axis (sideslip mirrored), linear 2."""
        n_beta = 2 * len(self.beta_levels) - 1
        return ("cubic" if min(len(self.v_levels), len(self.alpha_levels), n_beta) >= 4
                else "linear")


def _fins(hull: Hull) -> tuple[Fin, ...]:
    """The reference cruciform tail scaled by the length ratio (ventral fin clipped)."""
    k = hull.length_m / Hull().length_m
    x_le = hull.x_tail_m + k * (-16.5 - Hull().x_tail_m)
    kw = {"root_chord_m": 6.0 * k, "x_root_le_m": x_le}
    return tuple(
        Fin(name, d, tip_chord_m=tc * k, span_m=s * k, tip_le_offset_m=o * k, **kw)
        for name, d, tc, s, o in (("upper", (0.0, 0.0, -1.0), 3.0, 4.0, 2.0),
                                  ("starboard", (0.0, 1.0, 0.0), 3.0, 4.0, 2.0),
                                  ("lower", (0.0, 0.0, 1.0), 3.75, 3.0, 1.5),
                                  ("port", (0.0, -1.0, 0.0), 3.0, 4.0, 2.0)))


SUPPORT_HALF_LENGTH = 0.05
"""Half the gondola's clamped span as a fraction of the hull length (the reference: 2 m
of 50 m, 0.04)."""


def layout(spec: VehicleSpec) -> tuple[int, int]:
    """(interior rings, nodes per ring) of the surface mesh: the rings are spaced by a
    cosine law (:func:`.hull.surface_mesh`), about pi L / (2 (n + 1)) apart mid-hull, and
    three of them lie in the clamped span 2 a: n + 1 >= 3 pi L / (4 a)."""
    n = int(math.ceil(3.0 * math.pi / (4.0 * SUPPORT_HALF_LENGTH))) - 1
    return n, spec.n_around


def meshed_area_ratio(spec: VehicleSpec) -> float:
    """The surface mesh's area (its flat triangles) over the smooth hull's: an FE model's
    envelope carries its areal density over its elements, so its mass is the mesh's
    (1 to 2 % below the smooth surface's for 12 to 20 nodes a ring)."""
    mesh = surface_mesh(spec.hull, *layout(spec))
    return float(node_areas(mesh).sum() / _hull_integrals(spec.hull)["area"])


def structure_params(spec: VehicleSpec) -> StructureParameters:
    """The FE model's inputs for a spec (the budget closes on its mass and CG). The beam's
    envelope mass is the meshed envelope's (:func:`meshed_area_ratio`; the laminate's
    thickness, hence the stiffness, unchanged)."""
    hull = spec.hull
    atm = spec.atmosphere
    f = _fins(hull)[0]
    x_centroid = (f.x_root_le_m - f.tip_le_offset_m * f.mac_span_position_m / f.span_m
                  - 0.5 * f.mac_m)
    k = meshed_area_ratio(spec)
    return StructureParameters(
        youngs_modulus_pa=spec.youngs_modulus_Pa,
        areal_density_kg_m2=spec.areal_density_kg_m2 * k, laminate_density_kg_m3=1400.0 * k,
        pressure_differential_pa=spec.pressure_differential_Pa,
        air_density_kg_m3=atm["density_kg_m3"], temperature_k=atm["temperature_K"],
        total_mass_kg=spec.mass_kg, cg_m=(0.0, 0.0, spec.cg_depth_m),
        propeller_positions_m=spec.propellers, propulsion_unit_mass_kg=spec.unit_mass_kg,
        fin_mass_kg=spec.fin_mass_kg, fin_x_from_tail_m=x_centroid - hull.x_tail_m,
        fin_offset_m=f.mac_span_position_m, gondola_z_m=spec.gondola_depth_m,
        gondola_support_half_length_m=SUPPORT_HALF_LENGTH * hull.length_m,
        gondola_support_half_width_m=0.02 * hull.length_m,
        beam_element_length_m=hull.length_m / 90.0, breathing_harmonics=(),
        gas_on_envelope=spec.gas_location == "envelope",
        lateral_asymmetry=not spec.symmetric)


def _propellers(rng: np.random.Generator, hull: Hull, n: int, symmetric: bool
                ) -> tuple[tuple[float, float, float], ...]:
    """Mounts on outriggers: pairs at stations spread along the hull, a keel unit for an
    odd count; an asymmetric layout staggers the pairs and moves the keel unit off the
    centreline."""
    L, R = hull.length_m, hull.radius_m
    n_pairs = n // 2
    lo, hi = hull.x_tail_m + 0.22 * L, hull.x_nose_m - 0.18 * L
    xs = np.linspace(hi, lo, n_pairs) if n_pairs > 1 else np.array([0.5 * (lo + hi)])
    xs = xs + rng.uniform(-0.03, 0.03, n_pairs) * L
    out = []
    z = float(rng.uniform(-0.1, 0.15)) * R
    for k, x in enumerate(xs):
        arm = float(rng.uniform(0.2, 0.6)) * R
        stagger = 0.0 if symmetric else float(rng.uniform(0.03, 0.07)) * L * (-1) ** k
        for side, dx in ((1.0, 0.0), (-1.0, stagger)):
            xx = float(x + dx)
            out.append((xx, side * (float(hull.radius(xx)) + arm), z))
    if n % 2:
        x = float(hull.x_tail_m + rng.uniform(0.12, 0.2) * L)
        y = 0.0 if symmetric else float(rng.uniform(0.2, 0.5)) * R
        r = float(hull.radius(x))
        depth = math.sqrt(max(r**2 - y**2, 0.0)) + float(rng.uniform(0.2, 0.5)) * R
        out.append((x, y, depth))
    return tuple((round(x, 3) + 0.0, round(y, 3) + 0.0, round(zz, 3) + 0.0)
                 for x, y, zz in out)


def _drag_N(spec: VehicleSpec, V: float) -> float:
    """Zero-lift drag at V, N: 0.03 on S_ref = Vol^(2/3) (a bare hull with fins)."""
    rho = spec.atmosphere["density_kg_m3"]
    return 0.5 * rho * V**2 * spec.hull.volume_m3 ** (2.0 / 3.0) * 0.03


def _closes(spec: VehicleSpec) -> bool:
    """Whether the mass budget closes with at least 5 % of the mass left to internal
    structure (a vehicle that can float at its altitude)."""
    try:
        b = mass_budget(spec.hull, structure_params(spec))
    except ValueError:
        return False
    return b.internal_structure_kg >= 0.05 * spec.mass_kg


def draw(seed: int, *, small: bool = False) -> VehicleSpec:
    """A plausible random vehicle (module docstring), deterministic for ``seed``.

    Parameters
    ----------
    seed : int
        numpy ``default_rng`` seed.
    small : bool
        A cheap variant of the same vehicle for tests: a coarser mesh (about 220 nodes),
        3 x 3 x 2 FSI conditions of 120 steps, one extra mode. The physics and the export
        variants are drawn the same.
    """
    rng = np.random.default_rng(seed)
    L = float(rng.uniform(30.0, 150.0))
    fineness = float(rng.uniform(3.5, 5.5))
    nose = float(rng.uniform(0.36, 0.45)) * L
    R = L / (2.0 * fineness)
    hull = Hull(nose_semi_axis_m=round(nose, 3), tail_semi_axis_m=round(L - nose, 3),
                radius_m=round(R, 3))
    n_prop = int(rng.integers(3, 9))
    symmetric = bool(rng.random() < 0.5)
    props = _propellers(rng, hull, n_prop, symmetric)
    heaviness = float(rng.uniform(-0.01, 0.01))
    cg_depth = float(rng.uniform(0.05, 0.15)) * 2 * R
    altitudes = np.arange(0.0, 20000.1, 500.0)
    start = dict(
        seed=int(seed), name=f"vehicle_{int(seed)}", nose_semi_axis_m=hull.nose_semi_axis_m,
        tail_semi_axis_m=hull.tail_semi_axis_m, radius_m=hull.radius_m, altitude_m=0.0,
        heaviness_fraction=round(heaviness, 5), cg_depth_m=round(cg_depth, 3),
        propellers=props, symmetric=symmetric, f_max_N=100.0, unit_mass_kg=10.0,
        fin_mass_kg=1.0, gondola_depth_m=round(R + float(rng.uniform(0.05, 0.2)) * R, 3),
        areal_density_kg_m2=round(float(rng.uniform(0.1, 0.3)), 4),
        youngs_modulus_Pa=round(float(rng.uniform(1.0e9, 4.0e9)), -6),
        pressure_differential_Pa=round(float(rng.uniform(250.0, 600.0)), 1),
        gas_location=str(rng.choice(["volume", "envelope"])),
        participation_about=str(rng.choice(["model_origin", "body_origin"])),
        model_origin_m=(0.0, 0.0, 0.0), solver_units=("m", "kg"), export_length="m",
        frequency_table="plain", own_columns=False, crlf=True,
        moment_center_m=(0.0, 0.0, 0.0), v_levels=(2.5, 5.0, 8.0),
        alpha_levels=(-8.0, 0.0, 8.0), beta_levels=(0.0, 8.0), time_step_s=0.05,
        record_periods=5.0, n_around=12, n_extra_modes=2)
    # quirks of the exports
    origin = str(rng.choice(["body", "nose", "tail"]))
    start["model_origin_m"] = {"body": (0.0, 0.0, 0.0), "nose": (hull.x_nose_m, 0.0, 0.0),
                               "tail": (hull.x_tail_m, 0.0, 0.0)}[origin]
    start["solver_units"] = (("m", "kg"), ("mm", "t"))[int(rng.integers(2))]
    start["export_length"] = str(rng.choice(["m", "mm"]))
    start["frequency_table"] = str(rng.choice(["plain", "tabular", "participation"]))
    start["own_columns"] = bool(rng.random() < 0.5)
    start["crlf"] = bool(rng.random() < 0.5)
    if rng.random() < 0.3:
        start["moment_center_m"] = (round(hull.x_nose_m, 3), 0.0, 0.0)
    n_v, n_a, n_b = int(rng.integers(3, 5)), int(rng.integers(3, 5)), int(rng.integers(2, 4))
    v_max = float(rng.uniform(9.0, 14.0))
    a_max = float(rng.integers(8, 16))
    b_max = float(rng.integers(8, 21))
    start["v_levels"] = tuple(round(v, 2) for v in np.linspace(2.0, v_max, n_v))
    start["alpha_levels"] = tuple(round(a, 2) for a in np.linspace(-a_max, a_max, n_a))
    start["beta_levels"] = tuple(round(b, 2) for b in np.linspace(0.0, b_max, n_b))
    start["time_step_s"] = float(rng.choice([0.02, 0.05]))
    start["record_periods"] = round(float(rng.uniform(4.0, 6.0)), 2)
    start["n_around"] = int(rng.integers(7, 11)) * 2
    start["n_extra_modes"] = int(rng.integers(1, 4))
    spec = VehicleSpec(**start)
    # the highest altitude the vehicle floats at (its lift carries its structure), drawn
    # between sea level and there
    def floats(a: float) -> bool:
        return _closes(_sized(dataclasses.replace(spec, altitude_m=float(a)), rng=None))

    if not floats(altitudes[0]):
        raise RuntimeError(f"seed {seed}: the mass budget closes at no altitude")
    lo, hi = 0, len(altitudes)  # the lift falls with the altitude: bisect the highest
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if floats(altitudes[mid]) else (lo, mid)
    alt = float(rng.choice(altitudes[: lo + 1]))
    spec = _sized(dataclasses.replace(spec, altitude_m=alt), rng)
    if small:
        spec = dataclasses.replace(spec, n_around=12, n_extra_modes=1, record_periods=4.0,
                                   v_levels=(2.0, 5.5, 9.0), beta_levels=(0.0, 8.0),
                                   alpha_levels=(-8.0, 0.0, 8.0), time_step_s=0.05)
    return spec


def _sized(spec: VehicleSpec, rng: np.random.Generator | None) -> VehicleSpec:
    """Thrust and masses that follow from the vehicle's size and operating point: each
    propeller 3 x its share of the drag at the top speed and the heaviness, a propulsion
    unit 0.1 kg per newton, each fin 1 % of the mass."""
    m = spec.mass_kg
    weight_share = abs(spec.heaviness_fraction) * m * G0 / (1.0 + spec.heaviness_fraction)
    need = 3.0 * (_drag_N(spec, max(spec.v_levels)) + weight_share) / len(spec.propellers)
    f_max = float(max(50.0, float(f"{need:.2g}")))
    fin = 0.01 * m if rng is None else float(rng.uniform(0.008, 0.015)) * m
    return dataclasses.replace(spec, f_max_N=f_max, unit_mass_kg=round(0.1 * f_max, 2),
                               fin_mass_kg=round(fin, 2))


# -- writing ---------------------------------------------------------------------------------

def _lines(path: Path, lines: list[str], crlf: bool, encoding: str = "ascii") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    nl = "\r\n" if crlf else "\n"
    path.write_bytes((nl.join(lines) + nl).encode(encoding))


def _fmt(x: float) -> str:
    s = repr(float(x))
    return s[:-2] if s.endswith(".0") else s


def _bending_modes(model, extra: int) -> list[int]:
    """0-based modes to export: up to the 1st and 2nd bending modes in y and in z, then
    ``extra`` more (the tables list every computed mode)."""
    need = {("y", 1), ("y", 2), ("z", 1), ("z", 2)}
    sel = []
    for i, m in enumerate(model.modes):
        sel.append(i)
        if m.kind == "bending":
            need.discard((m.direction, m.order))
        if not need:
            break
    if need:
        raise RuntimeError(f"no {sorted(need)} bending modes among {model.n_modes} modes")
    return list(range(min(model.n_modes, len(sel) + extra)))


def _write_mechanical(spec: VehicleSpec, model, out: Path, shapes: list[int]) -> dict:
    """The Mechanical exports of the spec's unit system, model origin and table style;
    returns the manifest's ``structure`` section without the mass model."""
    ls, ms = LENGTHS[spec.solver_units[0]], MASSES[spec.solver_units[1]]
    lh = LENGTHS[spec.export_length]
    o = np.asarray(spec.model_origin_m, float)
    order = np.argsort(model.node_numbers, kind="stable")
    nums = model.node_numbers[order]
    xyz = (model.mesh.xyz[order] - o) / lh  # the model frame, in the header's unit
    xyz = np.where(np.abs(xyz) < 1e-9 * np.abs(xyz).max(), 0.0, xyz)
    coords = [format_mechanical(xyz[:, k]) for k in range(3)]
    u = spec.export_length
    head = (f"Node Number\tX Location ({u})\tY Location ({u})\tZ Location ({u})\t"
            f"Directional Deformation ({u})")
    # phi_SI = value * L(header) / L(solver) / sqrt(M(solver))
    to_value = math.sqrt(ms) * ls / lh
    modes = []
    for i in shapes:
        files = {}
        for k, d in enumerate("xyz"):
            rel = f"mechanical/mode_{i + 1:02d}_{d}.txt"
            vals = format_mechanical(model.shapes[i, order, k] * to_value)
            _lines(out / rel, [head] + ["\t".join(r) for r in zip(map(str, nums), *coords,
                                                                   vals)], True)
            files[d] = rel
        info = model.modes[i]
        modes.append({"mode": i + 1, "label": info.label, "kind": info.kind,
                      "order": int(info.order), "direction": info.direction, "files": files})
    gam = model.participation.copy()  # about the body origin, SI
    if spec.participation_about == "model_origin":
        gam[:, 3:] -= np.cross(o, gam[:, :3])  # Gamma_r,o = Gamma_r,body - o x Gamma_t
    gam[:, :3] /= math.sqrt(ms)
    gam[:, 3:] /= math.sqrt(ms) * ls
    part = format_mechanical(gam)
    _lines(out / "mechanical" / "participation.txt",
           ["Mode\tFrequency [Hz]\tX\tY\tZ\tROTX\tROTY\tROTZ"]
           + ["\t".join([str(i + 1), format_frequency(f), *part[6 * i: 6 * i + 6]])
              for i, f in enumerate(model.freqs_hz)], True)
    freq = "mechanical/frequencies.txt"
    if spec.frequency_table == "participation":
        freq = "mechanical/participation.txt"
    elif spec.frequency_table == "tabular":
        _lines(out / freq, ["\tMode\tFrequency [Hz]\t"] + [
            f"{i + 1}\t{i + 1}.\t{format_frequency(f)}\t" for i, f in enumerate(model.freqs_hz)],
               True)
    else:
        _lines(out / freq, ["Mode\tFrequency [Hz]"] + [
            f"{i + 1}\t{format_frequency(f)}" for i, f in enumerate(model.freqs_hz)], True)
    return {
        "to_body": {"rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                    "origin_m": [float(v) for v in o]},
        "frequencies_file": freq,
        "participation_file": "mechanical/participation.txt",
        "participation_about": spec.participation_about,
        "units": {"length": spec.solver_units[0], "mass": spec.solver_units[1]},
        "modes": modes,
    }


def _mass_model(spec: VehicleSpec, model) -> dict:
    b = model.budget
    return {
        "envelope_areal_density_kg_m2": float(spec.areal_density_kg_m2),
        "gas_density_kg_m3": round(float(model.params.gas_density_kg_m3), 7),
        "internal_structure_density_kg_m3": round(float(b.internal_structure_density_kg_m3),
                                                  7),
        "gas_location": spec.gas_location,
        "concentrated_masses": [
            {"name": m.name, "mass_kg": round(float(m.mass_kg), 3),
             "position_m": [round(float(v), 4) + 0.0 for v in m.position_m],
             "attach_x_m": round(float(m.position_m[0]), 4) + 0.0} for m in b.masses],
    }


def added_mass(hull: Hull, rho: float) -> dict[str, float]:
    """Added mass by strip theory with Lamb's k-factors of the equivalent spheroid
    (as :func:`.second.added_mass`, for any hull): m11 = k1 rho Vol, m22 = m33 = k2 rho
    int A dx, m55 = m66 = k' rho int A x^2 dx, m26 = -m35 = k2 rho int A x dx, m44 = 0."""
    k1, k2, kp = lamb_k_factors(hull.length_m / (2.0 * hull.radius_m))
    x = np.linspace(hull.x_tail_m, hull.x_nose_m, 4001)
    a = hull.section_area(x)
    vol, vx, vxx = (np.trapezoid(a * x**p, x) for p in (0, 1, 2))
    return {k: round(float(v), 3) + 0.0 for k, v in {
        "m11": k1 * rho * vol, "m22": k2 * rho * vol, "m33": k2 * rho * vol, "m44": 0.0,
        "m55": kp * rho * vxx, "m66": kp * rho * vxx, "m26": k2 * rho * vx,
        "m35": -k2 * rho * vx}.items()}


def _vehicle(spec: VehicleSpec, model) -> dict:
    """The manifest's vehicle: mass, CG and inertia of the FE model (one mass model)."""
    r = rigid_body_field(model.x_beam)
    m_rb = r.T @ model.m_beam @ r
    m = float(m_rb[0, 0])
    s = m_rb[3:, :3] / m
    cg = [float(s[2, 1]), float(s[0, 2]), float(s[1, 0])]
    i0 = m_rb[3:, 3:]
    hull = spec.hull
    return {
        "length_m": hull.length_m, "max_diameter_m": 2.0 * hull.radius_m,
        "volume_m3": round(hull.volume_m3, 3), "mass_kg": round(m, 3),
        "cg_m": [round(c, 5) + 0.0 for c in cg],
        "inertia_kg_m2": {"Ixx": round(float(i0[0, 0]), 1), "Iyy": round(float(i0[1, 1]), 1),
                          "Izz": round(float(i0[2, 2]), 1),
                          "Ixz": round(float(-i0[0, 2]), 1) + 0.0,
                          "Ixy": round(float(-i0[0, 1]), 1) + 0.0,
                          "Iyz": round(float(-i0[1, 2]), 1) + 0.0},
        "mass_properties_source": "mass_model",
        "buoyancy_source": "volume",
        "added_mass": added_mass(hull, spec.atmosphere["density_kg_m3"]),
        "propellers": [{"name": f"T{i + 1}", "position_m": list(p)}
                       for i, p in enumerate(spec.propellers)],
        "thrust_limits": {"f_min_N": 0.0, "f_max_N": spec.f_max_N, "mu_min_deg": -180.0,
                          "mu_max_deg": 180.0},
        "envelope": {"youngs_modulus_Pa": spec.youngs_modulus_Pa, "poisson_ratio": 0.42,
                     "areal_density_kg_m2": spec.areal_density_kg_m2,
                     "pressure_differential_Pa": spec.pressure_differential_Pa},
    }


STEPS = (0.005, 0.01, 0.02, 0.05)
"""Coupling steps (s) a run may use: the largest within the spec's that resolves the
oscillation with at least 25 steps per period."""


def record(spec: VehicleSpec, first_mode_hz: float, **transient: float) -> tuple[float, int]:
    """(coupling step s, steps) of every run: ``record_periods`` periods of the slowest
    FSI oscillation (:func:`.aero.transient_period_s`, ``transient`` its density and
    divergence pressure), 25 steps per period at least."""
    v = np.asarray(spec.v_levels)
    period = float(np.max(transient_period_s(v, first_mode_hz, **transient)))
    fast = float(np.min(transient_period_s(v, first_mode_hz, **transient)))
    dt = max([s for s in STEPS if s <= min(spec.time_step_s, fast / 25.0)] or [STEPS[0]])
    return dt, int(math.ceil(spec.record_periods * period / dt))


def _write_fluent(spec: VehicleSpec, model, out: Path, own_transient: bool = False
                  ) -> tuple[dict, dict, dict]:
    """The Fluent report and monitor files of the condition grid; the manifest's aero,
    the monitors and the FSI transient's parameters.

    ``own_transient``: the transient's q = rho V^2 / 2 at the spec's density and q_D its
    structure's static divergence pressure (:meth:`.aero.AeroelasticModel.divergence_q_pa`)
    instead of the module's 20 km constants (the drawn vehicles' default)."""
    hull = spec.hull
    atm = spec.atmosphere
    fins = _fins(hull)
    params = AeroParams(hull=hull, volume_m3=hull.volume_m3, density_kg_m3=atm["density_kg_m3"],
                        temperature_kelvin=atm["temperature_K"], fins=fins,
                        potential_cutoff_x_m=fins[0].x_root_le_m)
    points = {"disp-nose": (hull.x_nose_m, 0.0, 0.0), "disp-tail": (hull.x_tail_m, 0.0, 0.0),
              "disp-top": (hull.x_max_diameter_m, 0.0, -hull.radius_m)}
    aero = _model(model.static_deflection, params, points)
    grid = [(v, a, b) for v in spec.v_levels for a in spec.alpha_levels
            for b in spec.beta_levels]
    arr = np.asarray(grid, float)
    state = aero.solve(arr[:, 0], arr[:, 1], arr[:, 2])
    speeds = sorted(set(spec.v_levels))
    zero = aero.solve(np.asarray(speeds), np.zeros(len(speeds)), np.zeros(len(speeds)))
    scale = envelope_scale(aero.params)
    f1 = min(f for f, m in zip(model.freqs_hz, model.modes)
             if m.kind == "bending" and m.direction == "z")
    cols = {c: (OWN_COLUMNS[c] if spec.own_columns else (c, 1.0)) for c in COEFFICIENTS}
    c_mom = np.asarray(spec.moment_center_m, float)
    l_ref = params.l_ref_m
    transient = ({"density_kg_m3": float(atm["density_kg_m3"]),
                  "divergence_q_pa": float(aero.divergence_q_pa())} if own_transient else {})
    dt, n_steps = record(spec, float(f1), **transient)
    conds = []
    for i, (v, a, b) in enumerate(grid):
        cid = condition_id(v, a, b)
        rng = np.random.default_rng(np.random.SeedSequence([spec.seed, *cid.encode("ascii")]))
        steady = {c: float(state.coefficients[c][i]) for c in COEFFICIENTS}
        base = {c: float(zero.coefficients[c][speeds.index(v)]) for c in COEFFICIENTS}
        h = coefficient_history(steady, scale, v, rng, base, n_steps=n_steps, dt=dt,
                                first_mode_hz=float(f1), **transient)
        force = np.stack([h["cx"], h["cy"], h["cz"]])
        mom = np.stack([h["cl"], h["cm"], h["cn"]]) - np.cross(c_mom[:, None], force,
                                                               axis=0) / l_ref
        data = dict(zip(COEFFICIENTS, [*force, *mom]))
        names = [cols[c][0] for c in COEFFICIENTS]
        head = [f'"{spec.name}-{cid}-rfile"', f'"Time Step" "{names[0]} etc.."',
                "(" + " ".join(f'"{c}"' for c in ("Time Step", *names, "flow-time")) + ")"]
        rows = [" ".join([str(k), *(_fmt(data[c][k] * cols[c][1]) for c in COEFFICIENTS),
                          _fmt(round(k * dt, 12))]) for k in range(n_steps + 1)]
        _lines(out / "fluent" / f"{cid}.out", head + rows, spec.crlf)
        mags = monitor_history(state.monitor_displacement_m[i], v, rng, n_steps=n_steps,
                               dt=dt, first_mode_hz=float(f1), **transient)
        order = [list(aero.monitor_names).index(c) for c in ("disp-nose", "disp-tail",
                                                             "disp-top")]
        mhead = [f'"{spec.name}-{cid}-disp-rfile"', '"Time Step" "disp-nose etc.."',
                 "(" + " ".join(f'"{c}"' for c in ("Time Step", *MONITORS, "flow-time")) + ")"]
        mrows = [" ".join([str(k), *(_fmt(mags[k, j]) for j in order), _fmt(round(k * dt, 12))])
                 for k in range(n_steps + 1)]
        _lines(out / "monitors" / f"{cid}.out", mhead + mrows, spec.crlf)
        conds.append({"id": cid, "V_m_s": v, "alpha_deg": a, "beta_deg": b,
                      "file": f"fluent/{cid}.out", "monitor_file": f"monitors/{cid}.out"})
    return {
        "reference": {"area_m2": round(params.s_ref_m2, 4), "length_m": round(l_ref, 5),
                      "moment_center_m": [float(x) for x in c_mom]},
        "coefficients": {c: {"column": cols[c][0], "scale": cols[c][1]} for c in COEFFICIENTS},
        "time_step_s": dt,
        "conditions": conds,
    }, {n: [float(x) for x in points[c]] for n, c in (("nose", "disp-nose"),
                                                         ("tail", "disp-tail"),
                                                         ("top", "disp-top"))}, transient


HEADER = """\
# FSI dataset manifest (docs/dataset_format.md) of a drawn vehicle. Generated by
# `python -m airship_datasets vehicle --seed {seed}` (docs/generated_vehicles.md);
# the generator section holds every number of the draw.
"""


def describe(spec: VehicleSpec) -> str:
    """One line about a drawn vehicle (for the command line and test messages)."""
    h = spec.hull
    return (f"seed {spec.seed}: {h.length_m:.1f} m x {2 * h.radius_m:.1f} m at "
            f"{spec.altitude_m:.0f} m, {spec.mass_kg:.0f} kg (heaviness "
            f"{100 * spec.heaviness_fraction:+.2f} %), {len(spec.propellers)} propellers of "
            f"{spec.f_max_N:g} N, {'symmetric' if spec.symmetric else 'asymmetric'}, gas in "
            f"the {spec.gas_location}, factors about the {spec.participation_about} "
            f"(model origin {list(spec.model_origin_m)}), solution in {spec.solver_units}, "
            f"exports in {spec.export_length}, frequency table {spec.frequency_table}, "
            f"{'own' if spec.own_columns else 'canonical'} Fluent columns, "
            f"{len(spec.v_levels)} x {len(spec.alpha_levels)} x {len(spec.beta_levels)} "
            f"conditions ({spec.fit_method})")


def spec_dict(spec: VehicleSpec) -> dict:
    """The spec as plain YAML-safe values (the manifest's generator.spec)."""
    d = dataclasses.asdict(spec)
    return {k: (list(map(list, v)) if k == "propellers" else list(v) if isinstance(v, tuple)
                else v) for k, v in d.items()}


def build(spec: VehicleSpec):
    """The FE model of a spec (:class:`.structure.ReferenceStructure`), every computed
    mode (the exported ones and a few above)."""
    extra = 4 + spec.n_extra_modes
    return build_model(n_modes=8 + extra, seed=spec.seed, params=structure_params(spec),
                       hull=spec.hull, layout=layout(spec))


def write(spec: VehicleSpec, folder: str | Path) -> Path:
    """Write the dataset of ``spec`` into ``folder`` (replaced atomically when complete).

    Returns
    -------
    Path
        ``folder``.
    """
    folder = Path(folder)
    with staged_folder(folder) as tmp:
        model = build(spec)
        shapes = _bending_modes(model, spec.n_extra_modes)
        structure = _write_mechanical(spec, model, tmp, shapes)
        structure["mass_model"] = _mass_model(spec, model)
        aero, monitors, _ = _write_fluent(spec, model, tmp)
        hull = spec.hull
        gas = ("volume" if spec.gas_location == "volume"
               else "envelope (FE non-structural mass)")
        manifest = {
            "schema_version": 1,
            "name": spec.name,
            "description": (
                f"Drawn vehicle (seed {spec.seed}): a {hull.length_m:.1f} m x "
                f"{2 * hull.radius_m:.1f} m airship at {spec.altitude_m:.0f} m, "
                f"{len(spec.propellers)} propellers, gas in the {gas}, "
                f"{'symmetric' if spec.symmetric else 'asymmetric'} in y. "
                "See docs/generated_vehicles.md."),
            "generator": {"program": "airship_datasets.vehicles", "version": __version__,
                          "fit_method": spec.fit_method, "spec": spec_dict(spec)},
            "frame": "body: x forward, y starboard, z down; origin at the centre of volume",
            "vehicle": _vehicle(spec, model),
            "atmosphere": spec.atmosphere,
            "aero": aero,
            "monitors": [{"name": n, "column": f"disp-{n}", "position_m": p}
                         for n, p in monitors.items()],
            "structure": structure,
        }
        write_manifest(tmp / "manifest.yaml", HEADER.format(seed=spec.seed), manifest)
    return folder
