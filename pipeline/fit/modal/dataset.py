"""The layout of ``fit/modal_basis.nc``: dimensions, variables, units, attributes.

:func:`basis_dataset` assembles what the steps of
:func:`pipeline.fit.modal.build.build_modal_basis` computed into one
:class:`xarray.Dataset`, every variable with ``units`` and ``long_name``
(MODEL.md §2-§4: the coordinates, shapes at the mounts, monitors and stations,
the generalised matrices, the gravity and buoyancy factors, the allocation
matrices and their rank, the classification of every exported mode). The
simulation, the figures, the recordings and the comparison read this file; its
format is documented in ``docs/modal_basis.md`` §7.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import xarray as xr

from ...options import ModalBasisOptions
from ...vehicle import Vehicle
from .added_mass import LambAddedMass
from .axis_fit import POINT_METHOD, AxisFit
from .classify import ENERGY_PARTS, ModeClass
from .consistency import ParticipationCheck, RigidMassCheck
from .mass import MassModel
from .mass_sources import CASES, COLUMNS, ENTRIES
from .matrices import DOFS, GravityBuoyancy, ModalMatrices
from .points import Points, PointShapes, StationShapes
from .shapes import AXES, Coordinate, NodalShapes
from .wrench import WRENCH, AllocationRank


@dataclass(frozen=True)
class MassReport:
    """The mass part of the basis beyond M_ee and M_re (:func:`.build.mass_report`)."""

    participation: ParticipationCheck
    rigid: RigidMassCheck
    lamb: LambAddedMass
    table: np.ndarray
    eig: np.ndarray
    scaled_min: np.ndarray
    coupled_hz: np.ndarray
    coupled_family: list[tuple[str, str]]


PQA = ("point", "axis", "mode")
SQA = ("station", "axis", "mode")
MM2 = ("mode", "mode_b")
Q_UNITS = "1"
"""A mass-normalised shape (metres per unit modal coordinate): kg^-1/2, stored as the
dimensionless shape of unit generalised mass 1 kg (the same numbers; UDUNITS has no
fractional powers, docs/modal_basis.md, §7a)."""
MRE_UNITS = "kg (x, y, z); kg m (rx, ry, rz)"
"""``component_units`` of the (dof, mode) couplings: kg^1/2 and kg^1/2 m per the
mass-normalised shape, kg and kg m per the shape of generalised mass 1 kg."""
RB_UNITS = ("kg (x, y, z rows and columns); kg m (translation-rotation blocks); "
            "kg m2 (rx, ry, rz rows and columns)")
"""``component_units`` of a 6 x 6 rigid-body mass matrix about the body origin."""


def _var(data: np.ndarray, dims: tuple[str, ...], units: str, long_name: str,
         **attrs: object) -> xr.Variable:
    return xr.Variable(dims, data, attrs={"units": units, "long_name": long_name, **attrs})


def _mixed(data: np.ndarray, dims: tuple[str, ...], component_units: str, long_name: str,
           **attrs: object) -> xr.Variable:
    """A variable whose entries have different units: no ``units`` (no one unit is right),
    ``component_units`` "UNIT (entries); UNIT (entries)", each UNIT a UDUNITS string."""
    return xr.Variable(dims, data, attrs={"component_units": component_units,
                                          "long_name": long_name, **attrs})


def _unitless(data: np.ndarray, dims: tuple[str, ...], note: str, long_name: str,
              **attrs: object) -> xr.Variable:
    """A variable with no unit of its own (the singular values of a matrix of mixed rows):
    no ``units``, ``units_note`` says why."""
    return xr.Variable(dims, data, attrs={"units_note": note, "long_name": long_name,
                                          **attrs})


def _coordinate_variables(coords: list[Coordinate], t: pd.DataFrame, mat: ModalMatrices,
                          zeta: float) -> dict[str, xr.Variable]:
    comp, omega, nq = [c.component for c in coords], mat.omega, len(coords)
    return {
        "source_mode": _var(np.array([c.source_mode for c in coords], np.int64), ("mode",),
                            "1", "Mechanical mode number of the coordinate"),
        "component": _var(np.array(comp, dtype=str), ("mode",), "1",
                          "shape components kept (y/z: paper's split, xyz: full shape)"),
        "label": _var(np.array([str(t.loc[c.source_mode, "label"]) for c in coords]),
                      ("mode",), "1", "manifest label of the source mode"),
        "frequency_hz": _var(omega / (2 * np.pi), ("mode",), "Hz", "natural frequency"),
        "omega_rad_s": _var(omega, ("mode",), "rad/s", "natural circular frequency"),
        "zeta": _var(np.full(nq, zeta), ("mode",), "1", "structural damping ratio"),
    }


def _point_variables(points: Points, ps: PointShapes, alloc: np.ndarray,
                     allocation_shapes: str) -> dict[str, xr.Variable]:
    kinds, pos = points.kinds, points.positions
    phi, phi_e, slope, slope_e, jump = ps.phi, ps.phi_err, ps.slope, ps.slope_err, ps.jump
    rot, rot_e, phi_arm, arm_e = ps.rotation, ps.rotation_err, ps.phi_arm, ps.phi_arm_err
    phi_sec = ps.phi_section
    return {
        "point_kind": _var(np.array(kinds, dtype=str), ("point",), "1",
                           "propeller (mount) or monitor point"),
        "point_position": _var(pos, ("point", "axis"), "m", "point position, body frame"),
        "phi_axis": _var(phi, PQA, Q_UNITS, "hull-axis displacement at the point's x per unit "
                         "modal coordinate (Phi_bar)"),
        "phi_axis_err": _var(phi_e, PQA, Q_UNITS, "error estimate of phi_axis"),
        "slope_axis": _var(slope, PQA, "m-1", "d/dx of the hull-axis displacement at "
                           "the point's x (mean of both sides at a slope jump)"),
        "slope_axis_err": _var(slope_e, PQA, "m-1", "error estimate of slope_axis"),
        "slope_jump": _var(jump, PQA, "m-1", "jump of the axis slope at the point "
                           "(fore minus aft; non-zero at a concentrated mass)"),
        "section_rotation": _var(rot, PQA, "rad", "rotation of the hull section at the "
                                 "point's x fitted from the nodes [theta_x, theta_y, theta_z]"),
        "section_rotation_err": _var(rot_e, PQA, "rad",
                                     "error estimate of section_rotation"),
        "phi_arm": _var(phi_arm, PQA, Q_UNITS, "rigid-outrigger displacement of the point: axis "
                        "translation + (torsion, -slope_z, slope_y) x (point - axis point)"),
        "phi_arm_err": _var(arm_e, PQA, Q_UNITS, "error estimate of phi_arm"),
        "phi_section": _var(phi_sec, PQA, Q_UNITS, "rigid-section displacement of the point: "
                            "axis translation + section_rotation x (point - axis point)"),
        "phi_alloc": _var(alloc, PQA, Q_UNITS, "shapes used for the modal rows of B0 "
                          f"(allocation_shapes = {allocation_shapes})"),
    }


def _station_variables(st: StationShapes) -> dict[str, xr.Variable]:
    st_x, st_area, st_phi, st_slope = st.x, st.area, st.phi, st.slope
    return {
        "station_x": _var(st_x, ("station",), "m", "hull-axis station, body x"),
        "section_area": _var(st_area, ("station",), "m2",
                             "hull cross-section area pi r^2 from the node radii"),
        "phi_station": _var(st_phi, SQA, Q_UNITS, "hull-axis displacement at the station"),
        "slope_station": _var(st_slope, SQA, "m-1", "d/dx of the hull-axis displacement"),
    }


def _matrix_variables(mat: ModalMatrices, gb: GravityBuoyancy, phi: np.ndarray
                      ) -> dict[str, xr.Variable]:
    m_ee, m_used, m_nodal, K, C = mat.m_ee, mat.m_used, mat.m_nodal, mat.K, mat.C
    mre, mre_src, mre_nodal, rigid_nodal = mat.mre, mat.mre_src, mat.mre_nodal, mat.rigid_nodal
    grav, buoy, q_trim = gb.gravity_factor, gb.buoyancy_factor, gb.q_trim
    return {
        "generalized_mass": _var(m_ee, MM2, "kg", "generalised mass M_ee used by the model",
                                 source=m_used),
        "generalized_mass_nodal": _var(m_nodal, MM2, "kg", "Phi^T M Phi recomputed from the "
                                       "nodal shapes and the manifest's mass model"),
        "stiffness": _var(K, MM2, "kg s-2", "generalised stiffness K = omega^2 M_ee"),
        "damping": _var(C, MM2, "kg s-1", "generalised damping C = 2 zeta omega M_ee"),
        "M_re": _mixed(mre, ("dof", "mode"), MRE_UNITS,
                     "rigid-elastic inertial coupling (participation factors about the body "
                     "origin)", source=mre_src),
        "M_re_nodal": _mixed(mre_nodal, ("dof", "mode"), MRE_UNITS,
                           "rigid-elastic coupling recomputed from the nodal shapes and the "
                           "mass model (cross-check)"),
        "rigid_mass_nodal": _mixed(rigid_nodal, ("dof", "dof_b"), RB_UNITS,
                                 "rigid-body mass matrix of the nodal mass model about the "
                                 "body origin (cross-check)"),
        "gravity_factor": _var(grav, ("axis", "mode"), "kg",
                               "mass-weighted shape sum: Q_G = g_body . gravity_factor"),
        "buoyancy_factor": _var(buoy, ("axis", "mode"), Q_UNITS,
                                "volume-weighted mean axis shape (1/Vol) int A phi_axis dx: "
                                "Q_B = -B e_body . buoyancy_factor"),
        "q_trim": _var(q_trim, ("mode",), "m", "steady elastic offset of a trimmed level "
                       "vehicle (B = m g): (g gravity_z - m g buoyancy_z) / K_jj"),
        "trim_offset": _var(np.einsum("pcq,q->pc", phi, q_trim), ("point", "axis"), "m",
                            "hull-axis displacement at the points under q_trim"),
    }




def _mass_variables(mat: ModalMatrices, mass: MassReport) -> dict[str, xr.Variable]:
    pc, rc = mass.participation, mass.rigid
    ed = ("exported_mode", "dof")
    return {
        "M_RB_fe": _mixed(mat.rigid_nodal, ("dof", "dof_b"), RB_UNITS,
                        "rigid-body mass matrix about the body origin of the nodal FE mass "
                        "model (envelope, gas, internal structure, concentrated masses): "
                        "mass_model = fe"),
        "M_re_fe": _mixed(mat.mre_nodal, ("dof", "mode"), MRE_UNITS,
                        "rigid-elastic coupling R^T M Phi of the nodal FE mass model: "
                        "mass_model = fe"),
        "M_ee_fe": _var(mat.m_nodal, MM2, "kg", "generalised mass Phi^T M Phi of the nodal "
                        "FE mass model: mass_model = fe"),
        "stiffness_fe": _var(mat.K_fe, MM2, "kg s-2", "generalised stiffness omega^2 "
                             "diag(M_ee_fe): mass_model = fe"),
        "damping_fe": _var(mat.C_fe, MM2, "kg s-1", "generalised damping 2 zeta omega "
                           "diag(M_ee_fe): mass_model = fe"),
        "added_mass_lamb": _mixed(mass.lamb.matrix, ("dof", "dof_b"), RB_UNITS,
                                "added mass of the hull at the flight density, Lamb's "
                                "k-factors of the prolate spheroid of its length and volume: "
                                "added_mass = lamb", source=mass.lamb.describe()),
        "rigid_mass_manifest": _mixed(rc.manifest, ("dof", "dof_b"), RB_UNITS,
                                    "rigid-body mass matrix of the manifest's mass, CG and "
                                    "inertia (mass_model = table1)"),
        "rigid_mass_error": _var(rc.error, ("dof", "dof_b"), "1",
                                 "(rigid_mass_manifest - M_RB_fe) / sqrt(M_ii M_jj)"),
        "participation_table": _mixed(pc.file, ed, MRE_UNITS,
                                    "participation factors of every exported mode about the "
                                    "body origin (modes table)"),
        "participation_nodal": _mixed(pc.nodal, ed, MRE_UNITS,
                                    "participation factors recomputed from the full nodal "
                                    "shapes and the nodal mass model"),
        "participation_error": _var(pc.error, ed, "1", "|participation_table - "
                                    "participation_nodal| / sqrt(M_RB_fe[k, k])"),
        "exported_generalized_mass_nodal": _var(mat.mass_exported, ("exported_mode",), "kg",
                                                "phi^T M_nodal phi of each exported mode's "
                                                "full shape (1: reproduced exactly)"),
        "mass_comparison": _mixed(mass.table, ("mass_entry", "mass_column"),
                                  "; ".join(f"{u} ({n})" for n, u in ENTRIES),
                                  "mass properties about the body origin and added mass of "
                                  "each source: the manifest (Table 1), the nodal FE model, "
                                  "Lamb (NaN: not given by that source)"),
        "mass_entry_units": _var(np.array([u for _, u in ENTRIES]), ("mass_entry",), "1",
                                 "units of each row of mass_comparison"),
        "M_sys_eigenvalues": _unitless(mass.eig, ("mass_case", "sys_dof"), "mixed "
                                       "(M_sys has entries in kg, kg m, kg m2)",
                                       "eigenvalues of M_sys = [[M_RB + M_A, M_re], [M_re^T, "
                                       "M_ee]] for each mass source + added mass, ascending"),
        "coupled_frequency_hz": _var(mass.coupled_hz, ("coupled_mode",), "Hz",
                                     "free-free frequencies of the reduced vehicle in vacuo "
                                     "(fe mass source, no added mass): K_sys = diag(0, "
                                     "stiffness_fe), rigid-body modes removed"),
        "coupled_family": _var(np.array([f"{k} {d}" for k, d in mass.coupled_family]),
                               ("coupled_mode",), "1", "family of each coupled mode from "
                               "its kinetic energy (kind, direction)"),
        "M_sys_scaled_min_eigenvalue": _var(mass.scaled_min, ("mass_case",), "1",
                                            "smallest eigenvalue of D^-1/2 M_sys D^-1/2, "
                                            "D = diag(M_sys) (unit-free margin)"),
    }


def _mass_attrs(options: ModalBasisOptions, vehicle: Vehicle, mass: MassReport) -> dict:
    pc, rc, lamb = mass.participation, mass.rigid, mass.lamb
    pd_ = [f"{c}: {'yes' if e[0] > 0 else 'no'} ({e[0]:.4g})"
           for c, e in zip(CASES, mass.eig)]
    return {
        "participation_about": vehicle.participation_source()["about"],
        "participation_check": pc.summary(),
        "participation_max_error": pc.max_error,
        "participation_rtol": options.participation_rtol,
        "participation_origin_m": ",".join(f"{v:.6g}" for v in pc.origin_m),
        "participation_origin_tol_m": pc.origin_tol_m,
        "mass_properties_source": vehicle.mass_properties_source,
        "rigid_mass_rtol": options.rigid_mass_rtol,
        "rigid_mass_max_error": rc.max_error,
        "mass_inconsistencies": "; ".join(rc.inconsistent),
        "added_mass_lamb_source": lamb.describe(),
        "lamb_k1": lamb.k1, "lamb_k2": lamb.k2, "lamb_k_prime": lamb.k_prime,
        "lamb_fineness": lamb.fineness,
        "M_sys_positive_definite": "; ".join(pd_),
    }


def _allocation_variables(ar: AllocationRank) -> dict[str, xr.Variable]:
    P, B0, s, null = ar.P, ar.B0, ar.singular_values, ar.left_null
    row_norm, scale, unc = ar.row_norm, ar.row_scale, ar.uncontrollable
    return {
        "P": _mixed(P, ("wrench", "thrust"), "1 (Fx, Fy, Fz); m (L, M, N)",
                  "body wrench [Fx Fy Fz L M N] of T_xz"),
        "B0": _mixed(B0, ("row", "thrust"), "1 (Fx, Fy, Fz); m (L, M, N); 1 (modal rows)",
                   "undeformed allocation matrix [P; modal rows]"),
        "B_singular_values": _unitless(s, ("sv",), "mixed (rows of B0)", "singular values of B0"),
        "B_left_null": _var(null, ("row", "null_dir"), "1",
                            "orthonormal basis of the directions of [wrench; Q] no T_xz reaches"),
        "row_norm": _unitless(row_norm, ("row",), "mixed (rows of B0)", "norm of each row of B0"),
        "row_scale": _unitless(scale, ("row",), "mixed (rows of B0)",
                          "scale the row norm is compared with for `uncontrollable`"),
        "uncontrollable": _var(unc.astype(np.int8), ("row",), "1",
                               "1: row of B0 identically zero (no control authority)"),
    }


def _classification_variables(t: pd.DataFrame, classes: list[ModeClass], agree: list[bool]
                              ) -> dict[str, xr.Variable]:
    freq = t["frequency_hz"].to_numpy(float)
    return {
        "exported_label": _var(np.array([str(x) for x in t["label"]]), ("exported_mode",), "1",
                               "manifest label"),
        "exported_frequency_hz": _var(freq, ("exported_mode",), "Hz", "natural frequency"),
        "manifest_kind": _var(np.array([str(x) for x in t["kind"]]), ("exported_mode",), "1",
                              "kind given by the manifest"),
        "manifest_direction": _var(np.array([str(x) for x in t["direction"]]),
                                   ("exported_mode",), "1", "direction given by the manifest"),
        "manifest_order": _var(t["order"].to_numpy(np.int64), ("exported_mode",), "1",
                               "order given by the manifest"),
        "class_kind": _var(np.array([c.kind for c in classes]), ("exported_mode",), "1",
                           "kind classified from the shape"),
        "class_direction": _var(np.array([c.direction for c in classes]), ("exported_mode",),
                                "1", "direction classified from the shape"),
        "class_order": _var(np.array([c.order for c in classes], np.int64), ("exported_mode",),
                            "1", "order from the shape (rank by frequency; harmonic for "
                            "breathing)"),
        "class_harmonic": _var(np.array([c.harmonic for c in classes], np.int64),
                               ("exported_mode",), "1",
                               "dominant circumferential harmonic of the non-rigid residual"),
        "class_share": _var(np.array([c.shares for c in classes]), ("exported_mode",
                            "energy_part"), "1", "area-weighted energy share of each part"),
        "class_agrees": _var(np.array(agree, np.int8), ("exported_mode",), "1",
                             "1: classification equals the manifest's kind, direction, order"),
    }


def basis_dataset(options: ModalBasisOptions, vehicle: Vehicle, ns: NodalShapes,
                  t: pd.DataFrame, fit: AxisFit, spans: list[tuple[float, float]],
                  mm: MassModel, classes: list[ModeClass], agree: list[bool],
                  coords: list[Coordinate], points: Points, ps: PointShapes,
                  st: StationShapes, mat: ModalMatrices, gb: GravityBuoyancy,
                  ar: AllocationRank, mass: MassReport) -> xr.Dataset:
    """The dataset ``fit/modal_basis.nc`` of the computed parts (see the module docstring).

    Dimensions ``mode``/``mode_b`` (coordinates), ``point`` (propellers then
    monitors), ``axis`` (x, y, z), ``station``, ``dof`` / ``dof_b`` (x, y, z, rx,
    ry, rz), ``wrench`` (Fx..N), ``row`` (wrench then coordinates), ``thrust``
    (T1x..Tpx, T1z..Tpz), ``sv``, ``null_dir``, ``exported_mode``, ``energy_part``.
    """
    cnames = [c.name for c in coords]
    pnames = [points.names[i] for i in points.propellers]
    thrust = [f"{n}x" for n in pnames] + [f"{n}z" for n in pnames]
    coords_xr = {
        "mode": ("mode", cnames), "mode_b": ("mode_b", cnames), "point": ("point", points.names),
        "axis": ("axis", list(AXES)), "station": ("station", np.arange(options.n_stations)),
        "dof": ("dof", list(DOFS)), "dof_b": ("dof_b", list(DOFS)),
        "wrench": ("wrench", list(WRENCH)), "row": ("row", list(ar.rows)),
        "thrust": ("thrust", thrust), "sv": ("sv", np.arange(len(ar.singular_values))),
        "null_dir": ("null_dir", np.arange(ar.left_null.shape[1])),
        "exported_mode": ("exported_mode", ns.modes.astype(np.int64)),
        "energy_part": ("energy_part", list(ENERGY_PARTS)),
        "mass_entry": ("mass_entry", [n for n, _ in ENTRIES]),
        "mass_column": ("mass_column", list(COLUMNS)),
        "mass_case": ("mass_case", list(CASES)),
        "sys_dof": ("sys_dof", np.arange(mass.eig.shape[1])),
        "coupled_mode": ("coupled_mode", np.arange(len(mass.coupled_hz))),
    }
    alloc = ps.for_allocation(options.allocation_shapes)
    v = {**_coordinate_variables(coords, t, mat, options.zeta),
         **_point_variables(points, ps, alloc, options.allocation_shapes),
         **_station_variables(st), **_matrix_variables(mat, gb, ps.phi),
         **_allocation_variables(ar), **_classification_variables(t, classes, agree),
         **_mass_variables(mat, mass)}
    disagree = [int(m) for m, a in zip(ns.modes, agree) if not a]
    areal = vehicle.mass_model.envelope_areal_density_kg_m2 if vehicle.mass_model else 0.0
    attrs = {
        "title": "reduced modal basis and allocation matrices (MODEL.md §2-§4)",
        "selection": options.selection,
        "allocation_shapes": options.allocation_shapes,
        "coordinate_names": ",".join(cnames),
        "B_rank": ar.rank,
        "B_rank_rtol": options.rank_rtol,
        "B_rank_row_scaled": ar.rank_row_scaled,
        "uncontrollable_channels": ",".join(ar.uncontrollable_rows),
        "uncontrollable_rtol": options.zero_row_rtol,
        "mount_points": ",".join(pnames),
        "point_method": POINT_METHOD,
        "window_nodes": options.window_nodes,
        "generalized_mass_used": mat.m_used,
        "M_re_source": mat.mre_src,
        "P_cross_product_max_abs_diff": ar.P_check,
        "n_nodes": int(ns.node.size),
        "mesh_x_range_m": f"{fit.x_min:.6g},{fit.x_max:.6g}",
        "hull_volume_mesh_m3": gb.volume,
        "vehicle_volume_m3": float(vehicle.volume_m3),
        "envelope_area_mesh_m2": float(mm.envelope_area.sum() if mm.envelope_area is not None
                                       else mm.envelope_mass.sum() / max(float(areal), 1e-300)),
        "gas_location": mm.gas_location,
        "gas_location_source": mm.gas_source,
        "nodal_mass_kg": float(mat.rigid_nodal[0, 0]),
        "nodes_off_convex_hull": mm.n_inside,
        "supported_spans_m": ";".join(f"{a:.6g},{b:.6g}" for a, b in spans),
        "support_edges_m": ";".join(f"{a:.6g},{b:.6g}" for a, b in fit.span_edges),
        "hinge_stations_m": ",".join(f"{x:.6g}" for x in fit.hinges),
        "classification_disagreements": ",".join(map(str, disagree)),
        "trim": "level, B = m g, g_body = e_body = [0, 0, 1] (g, m from the manifest)",
        "zeta": options.zeta,
        "manifest": str(vehicle.source.get("path", "")),
        **_mass_attrs(options, vehicle, mass),
    }
    return xr.Dataset(v, coords=coords_xr, attrs=attrs)
