"""The vehicle: what every stage after ingest knows about the airship, in SI.

Ingest reads the manifest's ``vehicle``, ``atmosphere``, ``aero.reference``,
``monitors`` and ``structure.mass_model`` once, converts them to SI (angles in
rad), checks them and writes ``ingest/vehicle.json`` with its provenance. Every
later stage (fit, sim, figures, recordings, compare) takes the typed
:class:`Vehicle` loaded from that artifact (:func:`load_vehicle`), never the raw
manifest: the one place a vehicle quantity is parsed is :func:`vehicle_from_manifest`.

Frames: positions are in the body frame (x forward, y starboard, z down, origin
at the centre of volume), the frame every manifest position is written in
(docs/dataset_format.md). Inertia about the body origin; products of inertia
enter the inertia matrix with a minus sign (MODEL.md §3).
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .core.codes import N_RIGID
from .errors import InputError, quote_list

VEHICLE_FILE = "vehicle.json"
"""The ingest artifact's file name."""


@dataclass(frozen=True)
class ThrustLimits:
    """What one propeller can give (paper Table 1): thrust magnitude f in
    [f_min_N, f_max_N], vectoring angle mu (in the mount's x-z plane, from the body x
    axis towards +z) in [mu_min_rad, mu_max_rad]. The same limits for every propeller.
    """

    f_min_N: float
    f_max_N: float
    mu_min_rad: float = -math.pi
    mu_max_rad: float = math.pi
    mu_rate_max_rad_s: float | None = None
    """the vectoring angle's largest rate (rad/s); None: instantaneous (the paper)"""
    thrust_time_constant_s: float | None = None
    """the thrust magnitude's first-order lag (s); None: instantaneous (the paper)"""

    @property
    def full_circle(self) -> bool:
        """Whether every vectoring angle is allowed (the paper's +-180 deg)."""
        return self.mu_max_rad - self.mu_min_rad >= 2 * math.pi - 1e-12


@dataclass(frozen=True)
class Propeller:
    """A vectored propeller: its name and mount position (m, body frame)."""

    name: str
    position_m: tuple[float, float, float]


@dataclass(frozen=True)
class PointMass:
    """A concentrated mass of the structural mass model (gondola, propellers, fins):
    mass (kg), position (m, body frame) and the hull station it hangs from (m)."""

    name: str
    mass_kg: float
    position_m: tuple[float, float, float]
    attach_x_m: float | None = None


GAS_LOCATIONS = ("volume", "envelope")
"""How the FE model carried the gas and the internal structure
(``structure.mass_model.gas_location``): as section masses in the volume, or as
non-structural mass spread uniformly over the envelope."""


@dataclass(frozen=True)
class MassModel:
    """The structural mass distribution the modal basis is checked against
    (``structure.mass_model``): envelope areal density (kg/m^2), lifting gas and
    internal structure per m^3 of hull volume (kg/m^3), concentrated masses, and where
    the FE model put the gas and the internal structure (``gas_location``, one of
    :data:`GAS_LOCATIONS`; None when the manifest does not say: the fit takes the one
    its consistency checks agree with, the volume when both do)."""

    envelope_areal_density_kg_m2: float = 0.0
    gas_density_kg_m3: float = 0.0
    internal_structure_density_kg_m3: float = 0.0
    concentrated_masses: tuple[PointMass, ...] = ()
    gas_location: str | None = None


@dataclass(frozen=True)
class Monitor:
    """An FSI monitor point: name and position (m, body frame)."""

    name: str
    position_m: tuple[float, float, float]


@dataclass(frozen=True)
class Atmosphere:
    """The operating point's air (density, kg/m^3) and gravity (m/s^2)."""

    density_kg_m3: float
    gravity_m_s2: float
    altitude_m: float | None = None
    temperature_K: float | None = None


@dataclass(frozen=True)
class AeroReference:
    """Reference quantities of the aerodynamic coefficients: area (m^2), length (m), and
    the moment centre of the Fluent reports (m, body frame). Ingest moves the moment
    coefficients from that centre to the body origin, so every table after ingest is
    about the origin: ``moment_center_m`` records where the raw files' moments were,
    it must not be applied again."""

    area_m2: float
    length_m: float
    moment_center_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Vehicle:
    """The airship, SI, body frame (module docstring)."""

    name: str
    length_m: float
    max_diameter_m: float
    volume_m3: float
    mass_kg: float
    cg_m: tuple[float, float, float]
    inertia_kg_m2: tuple[tuple[float, float, float], ...]
    """3 x 3 inertia matrix about the body origin (products with their minus sign)."""
    added_mass: tuple[tuple[float, ...], ...]
    """6 x 6 added-mass matrix M_A (kg, kg m, kg m^2), symmetric."""
    propellers: tuple[Propeller, ...]
    thrust_limits: ThrustLimits
    atmosphere: Atmosphere
    aero_reference: AeroReference
    monitors: tuple[Monitor, ...] = ()
    mass_model: MassModel | None = None
    mass_properties_source: str = "mass_model"
    """Where ``mass_kg``, ``cg_m`` and ``inertia_kg_m2`` come from (manifest
    ``vehicle.mass_properties_source``): ``mass_model``, the structure of ``mass_model``
    (the fit refuses them when they disagree with its nodal recomputation), or
    ``independent`` (a published table such as the paper's Table 1: compared and reported
    only)."""
    buoyancy_source: str = "volume"
    """How the buoyancy is set (manifest ``vehicle.buoyancy_source``): ``volume``, the
    displaced air rho g volume_m3 at the operating point (a real vehicle is rarely exactly
    neutral: the difference is its heaviness); ``weight``, equal to the weight (a vehicle
    statically trimmed by assumption, MODEL.md §1)."""
    envelope: dict = field(default_factory=dict)
    """Envelope material (free-form SI numbers: youngs_modulus_Pa, ...), for reports."""
    description: str = ""
    source: dict = field(default_factory=dict)
    """Where each quantity came from: ``{"path": the manifest, "lines": {dotted key:
    line}, "participation": {...}}``, so a later stage's message can still name the
    manifest line (:meth:`where`) and the raw participation file with its convention
    (:meth:`participation_source`)."""

    def where(self, key: str) -> tuple[str | None, int | None]:
        """(manifest path, line) of a dotted manifest key (``vehicle.propellers[2]``), or of
        its nearest parent that has a line."""
        lines = self.source.get("lines", {})
        while key and key not in lines:
            cut = max(key.rfind("."), key.rfind("["))
            key = key[:cut] if cut > 0 else ""
        return self.source.get("path"), lines.get(key)

    def mode_source(self, mode: int) -> dict:
        """Where ingest read a mode's shape: ``key`` (its manifest entry,
        ``structure.modes[i]``) and ``files`` ({direction: manifest-relative export});
        empty files for a vehicle of an older artifact or a ``.rst`` result."""
        d = (self.source.get("modes") or {}).get(str(int(mode))) or {}
        return {"key": d.get("key", "structure.modes"), "files": dict(d.get("files") or {})}

    def participation_source(self) -> dict:
        """How ingest read the participation factors: ``file`` (the raw file, or None),
        ``key`` (its manifest entry), ``about`` (``structure.participation_about``),
        ``origin_m`` and ``rotation`` (``structure.to_body``)."""
        d = {"file": None, "key": "structure.participation_file", "about": "model_origin",
             "origin_m": [0.0, 0.0, 0.0], "rotation": np.eye(3).tolist()}
        d.update(self.source.get("participation", {}))
        return d

    @property
    def n_propellers(self) -> int:
        return len(self.propellers)

    @property
    def propeller_names(self) -> list[str]:
        return [p.name for p in self.propellers]

    def propeller_positions(self) -> np.ndarray:
        """(n_propellers, 3) mount positions, m, body frame."""
        return np.array([p.position_m for p in self.propellers], float).reshape(-1, 3)

    def inertia_matrix(self) -> np.ndarray:
        return np.array(self.inertia_kg_m2, float)

    def added_mass_matrix(self) -> np.ndarray:
        return np.array(self.added_mass, float)

    def rigid_mass_matrix(self) -> np.ndarray:
        """M_RB (6 x 6) about the body origin with the CG offset (MODEL.md §3):
        [[m I, -m S(r_G)], [m S(r_G), I_0]], S(a) b = a x b."""
        m = self.mass_kg
        S = skew(np.asarray(self.cg_m, float))
        M = np.zeros((N_RIGID, N_RIGID))
        M[:3, :3] = m * np.eye(3)
        M[:3, 3:] = -m * S
        M[3:, :3] = m * S
        M[3:, 3:] = self.inertia_matrix()
        return M

    @property
    def weight_N(self) -> float:
        return self.mass_kg * self.atmosphere.gravity_m_s2

    @property
    def displaced_air_N(self) -> float:
        """rho g volume_m3 at the operating point (N)."""
        atm = self.atmosphere
        return atm.density_kg_m3 * atm.gravity_m_s2 * self.volume_m3

    def buoyancy_N(self, weight_N: float | None = None) -> float:
        """The buoyancy (N) by ``buoyancy_source``; weight_N: the weight it equals for
        ``weight`` (default: mass_kg g; the plant passes its own mass source's)."""
        if self.buoyancy_source == "weight":
            return self.weight_N if weight_N is None else float(weight_N)
        return self.displaced_air_N

    def heaviness_N(self, weight_N: float | None = None) -> float:
        """Weight minus buoyancy (N): positive heavy, negative light."""
        w = self.weight_N if weight_N is None else float(weight_N)
        return w - self.buoyancy_N(w)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Vehicle:
        d = dict(d)
        d["cg_m"] = tuple(d["cg_m"])
        d["inertia_kg_m2"] = tuple(tuple(r) for r in d["inertia_kg_m2"])
        d["added_mass"] = tuple(tuple(r) for r in d["added_mass"])
        d["propellers"] = tuple(Propeller(p["name"], tuple(p["position_m"]))
                                for p in d["propellers"])
        d["thrust_limits"] = ThrustLimits(**d["thrust_limits"])
        d["atmosphere"] = Atmosphere(**d["atmosphere"])
        ar = dict(d["aero_reference"])
        ar["moment_center_m"] = tuple(ar.get("moment_center_m", (0.0, 0.0, 0.0)))
        d["aero_reference"] = AeroReference(**ar)
        d["monitors"] = tuple(Monitor(m["name"], tuple(m["position_m"]))
                              for m in d.get("monitors", ()))
        mm = d.get("mass_model")
        if mm is not None:
            mm = dict(mm)
            mm["concentrated_masses"] = tuple(
                PointMass(c["name"], c["mass_kg"], tuple(c["position_m"]), c.get("attach_x_m"))
                for c in mm.get("concentrated_masses", ()))
            d["mass_model"] = MassModel(**mm)
        return cls(**d)


def skew(a: np.ndarray) -> np.ndarray:
    """S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _inertia(d: dict) -> tuple[tuple[float, float, float], ...]:
    ixx, iyy, izz = d["Ixx"], d["Iyy"], d["Izz"]
    ixy, ixz, iyz = d.get("Ixy", 0.0), d.get("Ixz", 0.0), d.get("Iyz", 0.0)
    return ((ixx, -ixy, -ixz), (-ixy, iyy, -iyz), (-ixz, -iyz, izz))


def _added_mass(am: dict) -> tuple[tuple[float, ...], ...]:
    """M_A (6 x 6), symmetric: the diagonal and the m26 (v-r), m35 (w-q) couplings."""
    M = np.diag([float(am[f"m{i}{i}"]) for i in range(1, N_RIGID + 1)])
    M[1, 5] = M[5, 1] = am.get("m26", 0.0)
    M[2, 4] = M[4, 2] = am.get("m35", 0.0)
    return tuple(tuple(float(x) for x in r) for r in M)


def _vec(v) -> tuple[float, float, float]:
    return tuple(float(x) for x in v)


def vehicle_from_manifest(manifest) -> Vehicle:
    """The :class:`Vehicle` of a loaded, validated manifest (pipeline.manifest), in SI.

    Raises InputError naming the manifest and key for what a schema cannot check:
    two propellers with one name, an inverted thrust or vectoring range, and a vehicle
    that cannot exist (:func:`pipeline.realisability.check_vehicle`: inertia no mass
    distribution has, a CG outside the vehicle, two propellers in one place).
    """
    data = manifest.data
    veh = data["vehicle"]
    path = manifest.path
    names = [p["name"] for p in veh["propellers"]]
    counts = Counter(names)  # names.count(n) per name: 8 s for 30,000 propellers
    dup = sorted(n for n, c in counts.items() if c > 1)
    if dup:
        raise InputError(f"propeller name(s) {quote_list(dup)} appear more than once; each "
                         "propeller needs its own name", path,
                         manifest.line(("vehicle", "propellers")), "vehicle.propellers")
    lim = veh["thrust_limits"]
    if lim["f_min_N"] > lim["f_max_N"]:
        raise InputError(f"f_min_N {lim['f_min_N']} exceeds f_max_N {lim['f_max_N']}", path,
                         manifest.line(("vehicle", "thrust_limits")),
                         "vehicle.thrust_limits")
    if lim["mu_min_deg"] >= lim["mu_max_deg"]:
        raise InputError(f"mu_min_deg {lim['mu_min_deg']} is not below mu_max_deg "
                         f"{lim['mu_max_deg']}", path,
                         manifest.line(("vehicle", "thrust_limits")), "vehicle.thrust_limits")
    atm = data["atmosphere"]
    ref = data["aero"]["reference"]
    mm = (data.get("structure") or {}).get("mass_model")
    mass_model = None
    if mm is not None:
        mass_model = MassModel(
            envelope_areal_density_kg_m2=float(mm.get("envelope_areal_density_kg_m2", 0.0)),
            gas_density_kg_m3=float(mm.get("gas_density_kg_m3", 0.0)),
            internal_structure_density_kg_m3=float(
                mm.get("internal_structure_density_kg_m3", 0.0)),
            gas_location=None if mm.get("gas_location") is None else str(mm["gas_location"]),
            concentrated_masses=tuple(
                PointMass(c["name"], float(c["mass_kg"]), _vec(c["position_m"]),
                          None if c.get("attach_x_m") is None else float(c["attach_x_m"]))
                for c in mm.get("concentrated_masses", []) or []))
    vehicle = Vehicle(
        name=str(data.get("name", manifest.name)),
        length_m=float(veh["length_m"]), max_diameter_m=float(veh["max_diameter_m"]),
        volume_m3=float(veh["volume_m3"]), mass_kg=float(veh["mass_kg"]),
        cg_m=_vec(veh["cg_m"]), inertia_kg_m2=_inertia(veh["inertia_kg_m2"]),
        added_mass=_added_mass(veh["added_mass"]),
        propellers=tuple(Propeller(p["name"], _vec(p["position_m"])) for p in veh["propellers"]),
        thrust_limits=ThrustLimits(
            float(lim["f_min_N"]), float(lim["f_max_N"]), math.radians(lim["mu_min_deg"]),
            math.radians(lim["mu_max_deg"]),
            None if lim.get("mu_rate_max_deg_s") is None
            else math.radians(lim["mu_rate_max_deg_s"]),
            None if lim.get("thrust_time_constant_s") is None
            else float(lim["thrust_time_constant_s"])),
        atmosphere=Atmosphere(float(atm["density_kg_m3"]), float(atm["gravity_m_s2"]),
                              None if atm.get("altitude_m") is None
                              else float(atm["altitude_m"]),
                              None if atm.get("temperature_K") is None
                              else float(atm["temperature_K"])),
        aero_reference=AeroReference(float(ref["area_m2"]), float(ref["length_m"]),
                                     _vec(ref.get("moment_center_m", (0.0, 0.0, 0.0)))),
        monitors=tuple(Monitor(m["name"], _vec(m["position_m"]))
                       for m in data.get("monitors", []) or []),
        mass_model=mass_model,
        mass_properties_source=str(veh.get("mass_properties_source", "mass_model")),
        buoyancy_source=str(veh.get("buoyancy_source", "volume")),
        envelope={k: float(v) for k, v in (veh.get("envelope") or {}).items()},
        description=str(data.get("description", "")),
        source={"path": str(path), "lines": _vehicle_lines(manifest),
                "participation": _participation_source(manifest),
                "modes": _mode_sources(manifest)},
    )
    from .realisability import check_vehicle

    check_vehicle(vehicle)  # inertia, CG, propellers: a vehicle that can exist
    return vehicle


def _mode_sources(manifest) -> dict:
    """{mode number: {key, files}} of the manifest's structure.modes (what a later stage's
    message names for a mode's shape)."""
    st = manifest.data.get("structure") or {}
    return {str(int(e["mode"])): {"key": f"structure.modes[{i}]",
                                  "files": {d: str(f) for d, f in (e.get("files") or {}).items()}}
            for i, e in enumerate(st.get("modes") or [])}


def _participation_source(manifest) -> dict:
    st = manifest.data.get("structure") or {}
    tb = st.get("to_body") or {}
    rel = st.get("participation_file")
    return {"file": None if rel is None else str(Path(manifest.path).parent / rel),
            "key": "structure.participation_file",
            "about": str(st.get("participation_about", "model_origin")),
            "origin_m": [float(x) for x in tb.get("origin_m", (0.0, 0.0, 0.0))],
            "rotation": [[float(x) for x in r] for r in tb.get("rotation", np.eye(3))]}


VEHICLE_KEYS = ("vehicle", "atmosphere", "aero.reference", "monitors", "structure.mass_model")
"""The manifest sections the vehicle is made of."""
MESSAGE_KEYS = ("structure.participation_file", "structure.participation_about",
                "structure.to_body", "structure.units", "structure.modes",
                "structure.frequencies_file", "structure.rst_file")
"""Manifest keys a later stage's message may name (the fit's check of the participation
factors), whose lines the vehicle records too."""


EXACT_KEYS = ("aero", "aero.conditions", "aero.time_step_s", "aero.coefficients")
"""Manifest keys whose own line (not their entries') the vehicle records: a later stage's
message about the conditions as a whole names them (10,000 conditions would otherwise put
70,000 lines into vehicle.json)."""


def _vehicle_lines(manifest) -> dict[str, int]:
    from .manifest import _dotted

    out = {}
    for key, line in manifest.lines.items():
        d = _dotted(key)
        if d.startswith(VEHICLE_KEYS + MESSAGE_KEYS) or d in EXACT_KEYS:
            out[d] = line
    return dict(sorted(out.items()))


def write_vehicle(vehicle: Vehicle, target: str | Path, meta: dict[str, Any]) -> Path:
    """Write ``vehicle.json`` atomically: ``{"vehicle": ..., "statics": ...,
    "pipeline_provenance": ...}``; ``statics`` reports (never read back) the weight, the
    displaced air, the buoyancy and the heaviness (N) of the manifest's mass."""
    from .io import write_json

    return write_json({"vehicle": vehicle.to_dict(), "statics": statics(vehicle)}, target,
                      meta)


def statics(vehicle: Vehicle) -> dict[str, Any]:
    """The weight, displaced air, buoyancy and heaviness (N) of the manifest's mass, and
    where the buoyancy came from."""
    return {"weight_N": vehicle.weight_N, "displaced_air_N": vehicle.displaced_air_N,
            "buoyancy_N": vehicle.buoyancy_N(), "heaviness_N": vehicle.heaviness_N(),
            "buoyancy_source": vehicle.buoyancy_source}


def load_vehicle(path: str | Path) -> Vehicle:
    """The :class:`Vehicle` of an ingest artifact (``ingest/vehicle.json``, or the folder
    that holds it)."""
    path = Path(path)
    if path.is_dir():
        path = path / VEHICLE_FILE
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError("input artifact not found", path,
                         hint="run ingest first (it writes ingest/vehicle.json)") from None
    except ValueError as exc:
        raise InputError(f"not valid JSON ({exc})", path,
                         hint="rerun ingest to write it again") from None
    try:
        return Vehicle.from_dict(doc["vehicle"])
    except (KeyError, TypeError) as exc:
        raise InputError(f"not a vehicle artifact of this pipeline version (missing {exc})",
                         path, hint="rerun ingest to write it again") from None
