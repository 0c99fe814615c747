"""Assembly of the reduced modal basis (fit stage; MODEL.md §2-§4, §8).

:func:`build_modal_basis` turns ingest's nodal mode shapes and modes table, and
the :class:`pipeline.vehicle.Vehicle`, into ``fit/modal_basis.nc``, in named steps:

1. the tables as arrays (:mod:`.shapes`, :mod:`.selection`);
2. the local regression along the hull axis, with the supported spans and the
   slope jumps at the concentrated masses (:mod:`.axis_fit`);
3. the propeller mounts and monitor points, checked to lie on the mesh (:mod:`.points`);
4. the vehicle's mass model on the mesh (:mod:`.mass`);
5. the classification of every exported mode from its shape (:mod:`.classify`);
6. the selected coordinates and their nodal fields (:mod:`.selection`, :mod:`.shapes`);
7. the shapes at the points and along the axis (:mod:`.points`);
8. generalised matrices, gravity and buoyancy factors, trim (:mod:`.matrices`);
9. the checks of the participation factors and of the vehicle's mass properties
   against the nodal model (:mod:`.consistency`), the hull's added mass
   (:mod:`.added_mass`) and the mass sources side by side (:mod:`.mass_sources`);
10. the allocation matrix B0 and its rank analysis (:mod:`.wrench`);
11. the dataset (:mod:`.dataset`).

Frames and units: body frame (x forward, y starboard, z down, origin at the
centre of volume), SI. Mode shapes are mass-normalised, kg^-1/2 (metres of
displacement per unit modal coordinate, the coordinate in kg^1/2 m). The hull
axis is the body x axis (y = z = 0). See ``docs/modal_basis.md``.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from ...errors import InputError
from ...options import ModalBasisOptions
from ...realisability import check_mounts
from ...vehicle import Vehicle
from .added_mass import lamb_added_mass
from .axis_fit import AxisFit, supported_spans
from .classify import classify_modes, label_agreement
from .consistency import check_normalisation, check_participation, check_rigid_mass
from .dataset import MassReport, basis_dataset
from .mass import (
    MassModel,
    attach_station,
    nodal_gram,
    resolve_mass_model,
    rigid_fields,
    vehicle_mass_model,
)
from .mass_sources import comparison, coupled_modes, system_eigenvalues
from .matrices import gravity_buoyancy, modal_matrices
from .points import check_points, point_shapes, station_shapes, vehicle_points
from .selection import GAMMA_COLUMNS, modes_table, select_coordinates
from .shapes import NodalShapes, coordinate_fields, nodal_shapes
from .volume import check_volume
from .warning import ModalBasisWarning
from .wrench import allocation_rank

SHAPES_SOURCE = "mode_shapes table"
MODES_SOURCE = "modes table"


def _hull_axis_fit(ns: NodalShapes, vehicle: Vehicle, window_nodes: int
                   ) -> tuple[AxisFit, list[tuple[float, float]]]:
    """The axis fit of the mesh and its supported spans (edges placed from the shapes).

    Slope jumps are allowed at the attachment stations of the concentrated masses.
    """
    hinges = [attach_station(c) for c in vehicle_mass_model(vehicle).concentrated_masses]
    spans = supported_spans(ns.xyz, ns.u)
    fit = AxisFit(ns.xyz, hinges, window_nodes, spans)
    fit.locate_span_edges(ns.u)
    return fit, spans


def _mass_model(vehicle: Vehicle, fit: AxisFit, ns: NodalShapes, n_slices: int) -> MassModel:
    """The mass model on the mesh; warns when nodes get no envelope area."""
    mm = resolve_mass_model(vehicle, fit, ns.xyz, n_slices)
    if mm.n_inside:
        warnings.warn(f"{mm.n_inside} nodes are not on the convex hull of the mesh and get no "
                      "envelope area: the envelope mass is approximate (non-convex surface)",
                      ModalBasisWarning, stacklevel=3)
    return mm


def build_modal_basis(shapes: pd.DataFrame, modes: pd.DataFrame, vehicle: Vehicle,
                      options: ModalBasisOptions | None = None) -> xr.Dataset:
    """Reduced modal basis, modal matrices and allocation matrices (MODEL.md §2-§4).

    Parameters
    ----------
    shapes : DataFrame
        Ingest's ``mode_shapes`` table: node, mode, x, y, z (m), ux, uy, uz
        (kg^-1/2), body frame (x forward, y starboard, z down), mass-normalised.
    modes : DataFrame
        Ingest's ``modes`` table: mode, label, kind, order, direction,
        frequency_hz, omega_rad_s, gamma_x..gamma_rz (participation factors,
        kg^0.5 and kg^0.5 m about the body origin).
    vehicle : Vehicle
        The vehicle (``ingest/vehicle.json``): ``propellers``, ``monitors``,
        ``mass_model``, ``mass_kg``, ``volume_m3`` (reported only),
        ``atmosphere.gravity_m_s2``; error messages name the manifest line of the
        quantity concerned (:meth:`pipeline.vehicle.Vehicle.where`).
    options : ModalBasisOptions, optional
        Defaults to the paper's basis with axis shapes.

    Returns
    -------
    xarray.Dataset
        See :func:`pipeline.fit.modal.dataset.basis_dataset` and ``docs/modal_basis.md``.

    Raises
    ------
    InputError
        Bad tables, a requested mode that does not exist, a point outside the
        mesh, a missing mass model; participation factors that disagree with their
        nodal recomputation, or mass properties (``vehicle.mass_properties_source:
        mass_model``) that disagree with the nodal model, beyond the options'
        tolerances (:mod:`.consistency`).
    """
    options = options or ModalBasisOptions()
    ns = nodal_shapes(shapes, SHAPES_SOURCE)
    t = modes_table(modes, ns, MODES_SOURCE)
    fit, spans = _hull_axis_fit(ns, vehicle, options.window_nodes)
    points = vehicle_points(vehicle)
    check_points(fit, points, vehicle)
    check_mounts(fit.radius_at, (fit.x_min, fit.x_max), vehicle)
    mm = _mass_model(vehicle, fit, ns, options.n_slices)
    volume = check_volume(vehicle, mm.volume)  # before any work a refusal would waste
    classes = classify_modes(fit, mm, ns, t["frequency_hz"].to_numpy(float))
    agree = label_agreement(t, ns, classes)
    try:
        coords = select_coordinates(options, t, ns, classes, MODES_SOURCE)
    except InputError as exc:
        raise _selection_error(exc, vehicle, options) from None
    fields = coordinate_fields(coords, ns)
    ps = point_shapes(fit, fields, points.positions, [c.component for c in coords])
    st = station_shapes(fit, fields, options.n_stations)
    families = [(classes[c.index].kind, classes[c.index].direction) for c in coords]
    mat = modal_matrices(fit, mm, ns, fields, coords, t, options.zeta)
    try:
        mass = mass_report(options, vehicle, fit, mm, ns, t, mat, families)
    except InputError as exc:
        # a manifest that does not say where the FE model carried the gas: the other
        # location, when every check agrees with it (noted), before a refusal
        mm2 = _other_gas(exc, vehicle, fit, ns, options)
        if mm2 is None:
            raise
        mm = mm2
        mat = modal_matrices(fit, mm, ns, fields, coords, t, options.zeta)
        mass = mass_report(options, vehicle, fit, mm, ns, t, mat, families)
    gb = gravity_buoyancy(fit, mm, fields, mat, vehicle)
    prop = points.propellers
    ar = allocation_rank(points.positions[prop],
                         ps.for_allocation(options.allocation_shapes)[prop],
                         np.abs(fields).max(axis=(1, 2)), [c.name for c in coords],
                         options.rank_rtol, options.zero_row_rtol)
    ds = basis_dataset(options, vehicle, ns, t, fit, spans, mm, classes, agree, coords,
                       points, ps, st, mat, gb, ar, mass)
    ds.attrs.update(volume.attrs())
    return ds


def _selection_error(exc: InputError, vehicle: Vehicle, options: ModalBasisOptions
                     ) -> InputError:
    """A basis selection the exported modes cannot give, naming the inputs to fix: the
    manifest's ``structure.modes`` (which modes are exported, and their kind, order and
    direction) and the configuration's ``fit.modal_basis``, not ingest's modes table
    (issue 26)."""
    if exc.path != MODES_SOURCE:
        return exc
    man, line = vehicle.where("structure.modes")
    hint = ((exc.hint + "; ") if exc.hint else "") + (
        f"export the mode (with its kind, order and direction), or choose another basis in "
        f"config.yaml: fit.modal_basis (selection {options.selection!r}: paper, modes, "
        "auto; orders, directions), for one dataset under dataset_overrides.<dataset>")
    return InputError(exc.message, man, line, "structure.modes", hint=hint)


def _other_gas(exc: InputError, vehicle: Vehicle, fit: AxisFit, ns: NodalShapes,
               options: ModalBasisOptions) -> MassModel | None:
    """The mass model with the gas at the other location, when the manifest does not state
    ``structure.mass_model.gas_location`` and that location reconciles the checks the
    default failed (the refusal says so: :func:`_gas_note`); None otherwise. Warned and
    recorded in the basis (``gas_location_source``)."""
    if vehicle.mass_model is None or vehicle.mass_model.gas_location is not None:
        return None
    if "they agree" not in exc.message:
        return None
    mm = resolve_mass_model(vehicle, fit, ns.xyz, options.n_slices, gas_location="envelope")
    mm = dataclasses.replace(mm, gas_source="inferred: the default volume failed the mass "
                                            "checks, the envelope passes them")
    warnings.warn("structure.mass_model.gas_location is not given and the FE model's gas "
                  "reconciles only as non-structural mass on the envelope: taken so (set "
                  f"gas_location: envelope to say it; the volume gave: {exc.message[:300]})",
                  ModalBasisWarning, stacklevel=3)
    return mm


GAS_WHERE = {"volume": "in the volume (section masses moving with the hull axis)",
             "envelope": "as non-structural mass on the envelope"}


def _gas_note(exc: InputError, vehicle: Vehicle, fit: AxisFit, mm: MassModel,
              ns: NodalShapes, options: ModalBasisOptions, checks) -> InputError:
    """The refusal of a mass check with what the other gas location would give: the FE
    model may have carried the gas (and the internal structure) in the volume or as
    non-structural mass on the envelope, and a mismatch of the torsion factors or of the
    roll inertia is what the wrong assumption looks like (issue 26). The checks are run
    again with the other one; the message says whether it reconciles the numbers."""
    cur = mm.gas_location
    other = "envelope" if cur == "volume" else "volume"
    alt = resolve_mass_model(vehicle, fit, ns.xyz, options.n_slices, gas_location=other)
    rig = rigid_fields(ns.xyz)
    ne = ns.u.shape[0]
    g = nodal_gram(fit, alt, np.concatenate([ns.u, rig]))
    man, line = vehicle.where("structure.mass_model")
    where = f"{Path(man or '').name} line {line}"
    try:
        part, rigid = checks(g[:ne, ne:], g[ne:, ne:], np.diag(g[:ne, :ne]).copy())
    except InputError as again:
        first = again.message.split("; ")[0]
        note = (f"; the other gas location does not reconcile them either (with "
                f"structure.mass_model.gas_location: {other}, {GAS_WHERE[other]}: "
                f"{first[:300]})")
    else:
        note = (f"; with structure.mass_model.gas_location: {other} (the FE model's gas and "
                f"internal structure {GAS_WHERE[other]}) instead of {cur} ({where}) they "
                f"agree: participation factors to {part.max_error:.2g} of the rigid-body "
                f"norm, mode shapes' normalisation to "
                f"{float(np.abs(np.diag(g[:ne, :ne]) - 1).max()):.2g}, mass properties to "
                f"{rigid.max_error:.2g} of sqrt(M_ii M_jj)")
    hint = exc.hint
    if "gas_location" not in (hint or ""):
        hint = ((hint + "; ") if hint else "") + (
            f"structure.mass_model.gas_location ({cur} now) says where the FE model carried "
            "the gas: volume or envelope")
    return InputError(exc.message + note, exc.path, exc.line, exc.column, hint=hint)


def mass_report(options: ModalBasisOptions, vehicle: Vehicle, fit: AxisFit, mm: MassModel,
                ns: NodalShapes, t: pd.DataFrame, mat, families: list[tuple[str, str]]
                ) -> MassReport:
    """The checks against the nodal model (InputError beyond the tolerances), the Lamb
    added mass, the side-by-side table, the M_sys eigenvalues of every mass source and the
    coupled free-free modes of the fe one (``families``: each coordinate's kind and
    direction)."""
    gamma = t[list(GAMMA_COLUMNS)].to_numpy(float)

    def checks(gamma_nodal, rigid_nodal, mass_exported):
        check_normalisation(mass_exported, ns.modes, ns.u, options.normalisation_rtol, vehicle)
        part = check_participation(gamma, gamma_nodal, rigid_nodal, mass_exported, ns.modes,
                                   fit.extent, options.participation_rtol, options.origin_rtol,
                                   vehicle)
        return part, check_rigid_mass(vehicle, rigid_nodal, options.rigid_mass_rtol)

    try:
        part, rigid = checks(mat.gamma_nodal, mat.rigid_nodal, mat.mass_exported)
    except InputError as exc:
        raise _gas_note(exc, vehicle, fit, mm, ns, options, checks) from None
    lamb = lamb_added_mass(fit, mm, vehicle.atmosphere.density_kg_m3)
    table = comparison(vehicle, mat.rigid_nodal, lamb.matrix)
    eig, scaled = system_eigenvalues(vehicle, (mat.rigid_nodal, mat.mre_nodal, mat.m_nodal),
                                     (vehicle.rigid_mass_matrix(), mat.mre, mat.m_ee),
                                     lamb.matrix)
    hz, fam = coupled_modes(mat.rigid_nodal, mat.mre_nodal, mat.m_nodal, mat.K_fe, families)
    return MassReport(participation=part, rigid=rigid, lamb=lamb, table=table, eig=eig,
                      scaled_min=scaled, coupled_hz=hz, coupled_family=fam)
