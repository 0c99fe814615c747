"""The structural mass model on the mesh: nodal masses, section masses, point masses.

MODEL.md §8 asks for one mass model behind M_RB, M_re and M_ee. The vehicle's
``structure.mass_model`` (:class:`pipeline.vehicle.MassModel`: envelope areal
density, gas and internal-structure density, concentrated masses) is resolved
here on the exported mesh (:func:`resolve_mass_model`): envelope masses by the
nodes' tributary areas (:func:`envelope_node_areas`), gas and internal structure
as section masses in slices along the hull axis, concentrated masses rigid with
the hull section they hang from. :func:`nodal_gram` gives a^T M b for nodal
fields, the recomputation of the generalised mass and of the participation
factors (with :func:`rigid_fields`); :func:`mass_carriers` the motion of the
section and point masses (the buoyancy integral of MODEL.md §3 uses it too).
See ``docs/modal_basis.md`` §3-§5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ...core.codes import N_RIGID
from ...errors import InputError
from ...vehicle import MassModel as VehicleMassModel
from ...vehicle import PointMass, Vehicle
from .axis_fit import AxisFit, check_station, rotations

MASS_MODEL_KEY = "structure.mass_model"
"""The manifest key the vehicle's mass model came from (for messages)."""


def envelope_node_areas(xyz: np.ndarray, source: str = "mode_shapes table"
                        ) -> tuple[np.ndarray, int]:
    """Tributary envelope area of each node from the convex hull's triangulation.

    One third of each adjacent triangle of ``scipy.spatial.ConvexHull(xyz)``
    (correct for a convex hull surface such as the airship envelope).

    Parameters
    ----------
    xyz : (n, 3) float
        Node positions, m.
    source : str
        Name for error messages.

    Returns
    -------
    areas : (n,) float
        m^2.
    n_inside : int
        Nodes that are not vertices of the convex hull (they get no area: the
        surface is not convex there).
    """
    try:
        hull = ConvexHull(xyz)
    except (QhullError, ValueError) as exc:
        raise InputError(f"cannot triangulate the node cloud for the envelope areas ({exc}); "
                         "expected the nodes of a closed hull surface", source) from exc
    tri = hull.simplices
    p = xyz[tri]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    out = np.zeros(xyz.shape[0])
    np.add.at(out, tri.ravel(), np.repeat(area / 3.0, 3))
    return out, int(xyz.shape[0] - len(np.unique(tri)))


@dataclass(frozen=True)
class MassModel:
    """The vehicle's mass model (:class:`pipeline.vehicle.MassModel`), resolved on the mesh.

    Attributes
    ----------
    envelope_mass : (n,) float
        Nodal envelope masses, kg.
    slice_x : (s,) float
        Slice centres, m.
    slice_dx : float
        Slice width, m.
    slice_area : (s,) float
        Section areas at the slice centres, m^2.
    section_density : float
        Gas plus internal-structure density, kg/m^3.
    conc_names : tuple of str
    conc_mass : (c,) float
        kg.
    conc_position : (c, 3) float
        m.
    conc_attach_x : (c,) float
        Station the mass is rigidly attached to, m.
    n_inside : int
        Nodes off the convex hull (no envelope area).
    envelope_area : (n,) float
        Tributary envelope area of each node, m^2.
    gas_location : str
        ``volume``: the gas and internal structure are the section masses; ``envelope``:
        they are in ``envelope_mass`` (non-structural mass by area) and
        ``section_density`` is 0.
    """

    envelope_mass: np.ndarray
    slice_x: np.ndarray
    slice_dx: float
    slice_area: np.ndarray
    section_density: float
    conc_names: tuple[str, ...]
    conc_mass: np.ndarray
    conc_position: np.ndarray
    conc_attach_x: np.ndarray
    n_inside: int
    envelope_area: np.ndarray | None = None
    gas_location: str = "volume"
    gas_source: str = "manifest"
    """``manifest`` (structure.mass_model.gas_location, or its default volume), or why the
    fit took the other location (pipeline.fit.modal.build)"""

    @property
    def volume(self) -> float:
        """Hull volume from the section areas, m^3."""
        return float(self.slice_area.sum() * self.slice_dx)


def vehicle_mass_model(vehicle: Vehicle) -> VehicleMassModel:
    """The vehicle's mass model; InputError naming the manifest when it has none.

    A mass model with no mass in it (no densities, no concentrated masses: an
    empty ``structure.mass_model:`` in the manifest) counts as missing.
    """
    mm = vehicle.mass_model
    if mm is None or mm == VehicleMassModel():
        path, line = vehicle.where(MASS_MODEL_KEY)
        raise InputError("structure.mass_model is missing; the modal basis needs the envelope "
                         "areal density, gas (and internal structure) density and concentrated "
                         "masses", path, line, MASS_MODEL_KEY)
    return mm


def attach_station(mass: PointMass) -> float:
    """Hull station a concentrated mass is rigidly attached to, m (default: its own x)."""
    return float(mass.position_m[0] if mass.attach_x_m is None else mass.attach_x_m)


def resolve_mass_model(vehicle: Vehicle, fit: AxisFit, xyz: np.ndarray,
                       n_slices: int, gas_location: str | None = None) -> MassModel:
    """The vehicle's mass model on the mesh of ``fit``.

    The gas and the internal structure (their densities times the hull volume of the
    slices) are section masses moving with the local axis translation when the FE
    model carried them in the volume (``gas_location: volume``), or non-structural
    mass spread over the envelope by the nodes' tributary areas (``envelope``: the
    shell's mass per area of an FE model, which gives them the envelope's rotary
    inertia and its share in the torsion modes). The total is the same either way.

    Parameters
    ----------
    vehicle : Vehicle
        ``vehicle.mass_model`` is used.
    fit : AxisFit
        The hull-axis fit of the mesh (section radii, x-range).
    xyz : (n, 3) float
        Node positions, m.
    n_slices : int
        Slices in x for the section masses.
    gas_location : str, optional
        Overrides the mass model's ``gas_location`` (the consistency checks try the
        other one to say which would reconcile the numbers).

    Raises
    ------
    InputError
        No mass model; a concentrated mass attached off the mesh (naming its manifest line).
    """
    spec = vehicle_mass_model(vehicle)
    areas, n_inside = envelope_node_areas(xyz)
    env = float(spec.envelope_areal_density_kg_m2) * areas
    dx = fit.extent / n_slices
    xs = fit.x_min + (np.arange(n_slices) + 0.5) * dx
    r = np.array([fit.radius_at(x) for x in xs])
    rho = float(spec.gas_density_kg_m3) + float(spec.internal_structure_density_kg_m3)
    where = gas_location or spec.gas_location or "volume"
    area_sec = np.pi * r**2
    if where == "envelope" and areas.sum() > 0:
        env = env + rho * float(area_sec.sum() * dx) * areas / float(areas.sum())
        rho = 0.0
    names, mass, pos, att = [], [], [], []
    for i, c in enumerate(spec.concentrated_masses):
        p = np.asarray(c.position_m, dtype=float)
        xa = attach_station(c)
        check_station(fit, xa, f"concentrated mass {c.name!r} (attach_x_m)", vehicle,
                      f"{MASS_MODEL_KEY}.concentrated_masses[{i}]")
        names.append(str(c.name))
        mass.append(float(c.mass_kg))
        pos.append(p)
        att.append(xa)
    return MassModel(envelope_mass=env, slice_x=xs, slice_dx=float(dx), slice_area=area_sec,
                     section_density=rho, conc_names=tuple(names), conc_mass=np.asarray(mass),
                     conc_position=np.asarray(pos).reshape(-1, 3),
                     conc_attach_x=np.asarray(att), n_inside=n_inside, envelope_area=areas,
                     gas_location=where)


def mass_carriers(fit: AxisFit, mm: MassModel, fields: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Motion of the section masses and the concentrated masses for nodal fields.

    Returns
    -------
    sec : (f, s, 3) float
        Axis translation at the slice centres (the section masses move with it).
    conc : (f, c, 3) float
        Displacement of each concentrated mass: U + theta x (p - (x_a, 0, 0)) at
        its attachment station, theta the fitted section rotation.
    """
    sec = np.stack([fit.evaluate(x, fields)[0][:, 0, :] for x in mm.slice_x], axis=1)
    conc = np.zeros((fields.shape[0], len(mm.conc_mass), 3))
    for i, (xa, p) in enumerate(zip(mm.conc_attach_x, mm.conc_position)):
        v, _ = fit.evaluate(xa, fields)
        th = rotations(v[:, 2], v[:, 3], "xyz")
        arm = np.array([p[0] - xa, p[1], p[2]])
        conc[:, i] = v[:, 0] + np.cross(th, arm)
    return sec, conc


def nodal_gram(fit: AxisFit, mm: MassModel, fields: np.ndarray) -> np.ndarray:
    """a^T M_nodal b for every pair of nodal fields (the lumped mass model).

    Envelope: nodal masses by tributary area. Section masses (gas plus internal
    structure, density times section area times slice width) moving with the
    local axis translation (no rotary inertia, no breathing). Concentrated
    masses rigid with the section at their attachment station.

    Parameters
    ----------
    fit : AxisFit
    mm : MassModel
    fields : (f, n, 3) float
        Nodal fields, body frame.

    Returns
    -------
    (f, f) float
        kg times the fields' units squared.
    """
    sec, conc = mass_carriers(fit, mm, fields)
    g = np.einsum("n,fnc,gnc->fg", mm.envelope_mass, fields, fields)
    ws = mm.section_density * mm.slice_area * mm.slice_dx
    g += np.einsum("s,fsc,gsc->fg", ws, sec, sec)
    g += np.einsum("c,fcd,gcd->fg", mm.conc_mass, conc, conc)
    return g


def rigid_fields(xyz: np.ndarray) -> np.ndarray:
    """(6, n, 3) unit rigid motions about the body origin (X, Y, Z, ROTX, ROTY, ROTZ)."""
    out = np.zeros((N_RIGID, xyz.shape[0], 3))
    for k in range(3):
        out[k, :, k] = 1.0
        e = np.zeros(3)
        e[k] = 1.0
        out[3 + k] = np.cross(e, xyz)
    return out
