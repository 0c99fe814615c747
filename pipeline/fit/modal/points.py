"""Mode shapes at the propeller mounts, the monitor points and stations on the hull axis.

MODEL.md §3-§4 need the shapes at the mounts: the axis displacement Phi_bar_i
(the paper's, §2.4), the bending slopes (the mount rotation eps_i of the
``paper`` thrust model, both slopes for ``full``) and, for mounts off the axis,
the displacement of a rigid outrigger (from the slopes) or of the rigid hull
section (from the fitted section rotation). :func:`vehicle_points` lists the
propellers then the monitors (paper Fig. 4) of the :class:`pipeline.vehicle.Vehicle`,
:func:`point_shapes` evaluates them with error estimates
(:meth:`pipeline.fit.modal.axis_fit.AxisFit.evaluate_with_error`),
:func:`station_shapes` samples the axis uniformly from tail to nose (figures,
recordings, the buoyancy check). See ``docs/modal_basis.md`` §2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ...vehicle import Vehicle
from .axis_fit import AxisFit, check_station, cross_error, rotation_errors, rotations


@dataclass(frozen=True)
class Points:
    """The points the basis evaluates its shapes at: propellers first, then monitors.

    Attributes
    ----------
    names : list of str
    kinds : list of str
        ``propeller`` or ``monitor``.
    positions : (k, 3) float
        Body frame, m.
    keys : list of str
        Dotted manifest key of each point (``vehicle.propellers[0]``, ``monitors[1]``),
        for :meth:`pipeline.vehicle.Vehicle.where`.
    """

    names: list[str]
    kinds: list[str]
    positions: np.ndarray
    keys: list[str]

    @property
    def propellers(self) -> list[int]:
        """Indices of the propeller mounts."""
        return [i for i, k in enumerate(self.kinds) if k == "propeller"]


def vehicle_points(vehicle: Vehicle) -> Points:
    """The propeller mounts and monitor points of the vehicle.

    Raises
    ------
    InputError
        No propeller, or a name used twice among propellers and monitors (naming the
        manifest's ``vehicle`` line).
    """
    names, kinds, pos, keys = [], [], [], []
    for i, p in enumerate(vehicle.propellers):
        names.append(str(p.name))
        kinds.append("propeller")
        pos.append(p.position_m)
        keys.append(f"vehicle.propellers[{i}]")
    for i, p in enumerate(vehicle.monitors):
        names.append(str(p.name))
        kinds.append("monitor")
        pos.append(p.position_m)
        keys.append(f"monitors[{i}]")
    path, line = vehicle.where("vehicle")
    if not any(k == "propeller" for k in kinds):
        raise InputError("vehicle.propellers is empty; the allocation needs the mounts",
                         path, line, "vehicle.propellers")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"point name(s) {dup} used twice among propellers and monitors; "
                         "expected unique names", path, line)
    return Points(names, kinds, np.asarray(pos, dtype=float).reshape(-1, 3), keys)


def check_points(fit: AxisFit, points: Points, vehicle: Vehicle) -> None:
    """InputError naming the manifest line of the first point outside the mesh's x-range."""
    for nm, p, key in zip(points.names, points.positions, points.keys):
        check_station(fit, float(p[0]), f"point {nm!r}", vehicle, key)


@dataclass(frozen=True)
class PointShapes:
    """Shapes of the coordinates at the points, each (k, 3, q): point, axis, coordinate.

    Attributes
    ----------
    phi, phi_err : kg^-1/2
        Hull-axis displacement at the point's x (Phi_bar) and its error estimate.
    slope, slope_err : m^-1 kg^-1/2
        d/dx of the axis displacement (mean of both sides at a slope jump), its error.
    jump : m^-1 kg^-1/2
        Slope jump at the point (fore minus aft).
    rotation, rotation_err : rad kg^-1/2
        Section rotation [theta_x, theta_y, theta_z] fitted from the nodes, its error.
    phi_arm, phi_arm_err : kg^-1/2
        Rigid outrigger: axis translation + (torsion, -slope_z, slope_y) x arm; its error.
    phi_section : kg^-1/2
        Rigid section: axis translation + rotation x arm.
    """

    phi: np.ndarray
    phi_err: np.ndarray
    slope: np.ndarray
    slope_err: np.ndarray
    jump: np.ndarray
    rotation: np.ndarray
    rotation_err: np.ndarray
    phi_arm: np.ndarray
    phi_arm_err: np.ndarray
    phi_section: np.ndarray

    def for_allocation(self, allocation_shapes: str) -> np.ndarray:
        """The shapes ``ModalBasisOptions.allocation_shapes`` names (axis, arm, section)."""
        return {"axis": self.phi, "arm": self.phi_arm,
                "section": self.phi_section}[allocation_shapes]


def point_shapes(fit: AxisFit, fields: np.ndarray, positions: np.ndarray,
                 components: list[str]) -> PointShapes:
    """Shapes of the coordinates at the points.

    Parameters
    ----------
    fit : AxisFit
    fields : (q, n, 3) float
        Nodal fields of the coordinates, kg^-1/2.
    positions : (k, 3) float
        Points, body frame, m; the arm is the offset from the axis point (x, 0, 0).
    components : list of str
        Shape components each coordinate keeps (torsion only from those present).
    """
    nq = fields.shape[0]
    phi = np.zeros((len(positions), 3, nq))
    slope = np.zeros_like(phi)
    rot = np.zeros_like(phi)
    phi_e, slope_e, rot_e = np.zeros_like(phi), np.zeros_like(phi), np.zeros_like(phi)
    arm_e = np.zeros_like(phi)
    phi_arm, phi_sec, jump = np.zeros_like(phi), np.zeros_like(phi), np.zeros_like(phi)
    for i, p in enumerate(positions):
        v, e = fit.evaluate_with_error(float(p[0]), fields)  # (q, 5, 3)
        phi[i], slope[i], jump[i] = v[:, 0].T, v[:, 1].T, v[:, 4].T
        phi_e[i], slope_e[i] = e[:, 0].T, e[:, 1].T
        arm = np.array([0.0, p[1], p[2]])
        for j in range(nq):
            th_sec = rotations(v[j, 2], v[j, 3], components[j])
            th_sec_e = rotation_errors(e[j, 2], e[j, 3], components[j])
            th_arm = np.array([th_sec[0], -v[j, 1, 2], v[j, 1, 1]])
            th_arm_e = np.array([th_sec_e[0], e[j, 1, 2], e[j, 1, 1]])
            rot[i, :, j], rot_e[i, :, j] = th_sec, th_sec_e
            phi_arm[i, :, j] = v[j, 0] + np.cross(th_arm, arm)
            phi_sec[i, :, j] = v[j, 0] + np.cross(th_sec, arm)
            arm_e[i, :, j] = np.hypot(e[j, 0], cross_error(th_arm_e, arm))
    return PointShapes(phi=phi, phi_err=phi_e, slope=slope, slope_err=slope_e, jump=jump,
                       rotation=rot, rotation_err=rot_e, phi_arm=phi_arm, phi_arm_err=arm_e,
                       phi_section=phi_sec)


@dataclass(frozen=True)
class StationShapes:
    """Shapes along the hull axis at uniform stations from the tail to the nose node.

    Attributes
    ----------
    x : (s,) float
        Stations, body x, m.
    phi : (s, 3, q) float
        Axis displacement, kg^-1/2.
    slope : (s, 3, q) float
        Its d/dx, m^-1 kg^-1/2.
    area : (s,) float
        Cross-section area pi r^2 from the node radii, m^2.
    """

    x: np.ndarray
    phi: np.ndarray
    slope: np.ndarray
    area: np.ndarray


def station_shapes(fit: AxisFit, fields: np.ndarray, n_stations: int) -> StationShapes:
    """Axis displacement, slope and section area at ``n_stations`` uniform stations."""
    st_x = np.linspace(fit.x_min, fit.x_max, n_stations)
    st_v = np.stack([fit.evaluate(float(x), fields)[0] for x in st_x])  # (s, q, 4, 3)
    st_phi = np.transpose(st_v[:, :, 0, :], (0, 2, 1))
    st_slope = np.transpose(st_v[:, :, 1, :], (0, 2, 1))
    st_area = np.pi * np.array([fit.radius_at(float(x)) for x in st_x]) ** 2
    return StationShapes(x=st_x, phi=st_phi, slope=st_slope, area=st_area)
