"""Checks that a manifest's vehicle can exist: its mass properties and its mounts.

A mass, CG and inertia tensor are the zeroth, first and second moments of one mass
distribution; not every triple is. For a distribution of mass m with centre of gravity
r_G, the inertia about the CG, J_G = J_O - m (|r_G|^2 E - r_G r_G^T) (the parallel-axis
theorem, J_O the manifest's tensor about the body origin), is

- symmetric positive definite (its principal moments are integrals of squared
  distances), and
- satisfies the triangle inequalities of its principal moments, J_1 + J_2 >= J_3 for
  every ordering: the matrix of second moments Sigma = tr(J)/2 E - J = integral of
  rho rho^T dm is positive semi-definite.

Both are necessary and, with m > 0, sufficient for the tensor to be a rigid body's
(Traversaro, Brossette, Escande & Nori, "Identification of fully physical consistent
inertial parameters using optimization on manifolds", IROS 2016, section III; Wensing,
Kim & Slotine, "Linear matrix inequalities for physically consistent inertial parameter
identification: a statistical perspective on the mass distribution", IEEE Robotics and
Automation Letters 3(1), 2018, eq. 7). A distribution inside the vehicle also has its
CG in the vehicle's convex hull and tr(Sigma) = integral |rho|^2 dm <= m d_max^2, d_max
the farthest the vehicle reaches from its CG: a tensor a thousand times too large (g m^2,
kg cm^2 read as kg m^2) fails that.

:func:`check_vehicle` runs them on the vehicle ingest builds from the manifest, with two
mounts in one place; :func:`check_mounts` (fit-modal, which knows the hull's sections from
the mesh) checks that every propeller stands where a structure can hold it.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError

MIN_PROPELLER_SPACING = 0.01
"""Two propellers closer than this fraction of the hull length are one place (a propeller
is far wider: the reference's 50 m hull would need them 0.5 m apart)."""
INSIDE_RTOL = 0.02
"""A mount whose distance from the hull axis is below (1 - this) times the section's
radius is inside the envelope (in the gas): no structure holds a propeller there."""
MAX_OUTRIGGER = 1.0
"""A mount farther from the envelope than this many hull diameters is on no outrigger an
airship carries (the shipped vehicles' reach 0.3 to 0.9 of a radius)."""


def inertia_about_cg(mass_kg: float, cg_m: np.ndarray, inertia_origin: np.ndarray
                     ) -> np.ndarray:
    """J_G = J_O - m (|r|^2 E - r r^T), kg m^2 (the parallel-axis theorem; the tensors with
    their products of inertia negative, MODEL.md §3)."""
    r = np.asarray(cg_m, float)
    return np.asarray(inertia_origin, float) - mass_kg * (float(r @ r) * np.eye(3)
                                                          - np.outer(r, r))


def _where(vehicle, key: str) -> tuple[str | None, int | None]:
    return vehicle.where(key)


def _reach(vehicle) -> tuple[np.ndarray, np.ndarray]:
    """The box the vehicle's mass can occupy (m, body frame): the hull (length L about its
    centre of volume, the body origin, radius D/2: x in [-L, L] bounds any hull whose
    centre of volume lies in it) and every point the manifest places (propellers,
    concentrated masses, monitors)."""
    L, R = float(vehicle.length_m), 0.5 * float(vehicle.max_diameter_m)
    pts = [np.array([-L, -R, -R]), np.array([L, R, R])]
    pts += [np.asarray(p.position_m, float) for p in vehicle.propellers]
    mm = vehicle.mass_model
    if mm is not None:
        pts += [np.asarray(c.position_m, float) for c in mm.concentrated_masses]
    pts += [np.asarray(m.position_m, float) for m in vehicle.monitors]
    a = np.array(pts)
    return a.min(axis=0), a.max(axis=0)


def check_vehicle(vehicle) -> None:
    """InputError naming the manifest key and line when the vehicle cannot exist: inertia
    no mass distribution has (not positive definite about the CG, or a principal moment
    beyond the sum of the other two), larger than the vehicle's extent allows, a CG
    outside everything the vehicle is made of, or two propellers in one place.

    Parameters
    ----------
    vehicle : pipeline.vehicle.Vehicle
        As ingest builds it (SI; inertia about the body origin).
    """
    m = float(vehicle.mass_kg)
    r = np.asarray(vehicle.cg_m, float)
    lo, hi = _reach(vehicle)
    tol = 1e-6 * float(vehicle.length_m)
    out = (r < lo - tol) | (r > hi + tol)
    if out.any():
        path, line = _where(vehicle, "vehicle.cg_m")
        k = int(np.flatnonzero(out)[0])
        raise InputError(
            f"vehicle.cg_m = {[float(v) for v in r]} m: {'xyz'[k]} = {r[k]:g} m is outside "
            f"everything the vehicle is made of ({'xyz'[k]} from {lo[k]:g} to {hi[k]:g} m: the "
            "hull of vehicle.length_m and max_diameter_m about its centre of volume, the "
            "propellers, concentrated masses and monitors); expected the centre of gravity "
            "of a mass distribution inside the vehicle", path, line, "vehicle.cg_m",
            hint="check the sign and the frame (body frame: z down, origin at the centre "
                 "of volume) and the unit (m)")
    J = np.asarray(vehicle.inertia_matrix(), float)
    JG = inertia_about_cg(m, r, J)
    path, line = _where(vehicle, "vehicle.inertia_kg_m2")
    key = "vehicle.inertia_kg_m2"
    lam = np.linalg.eigvalsh(0.5 * (JG + JG.T))
    scale = max(float(np.abs(lam).max()), 1e-300)
    about = (f"about the CG (J_G = J_O - m (|r_G|^2 E - r_G r_G^T) with vehicle.mass_kg = "
             f"{m:g} and cg_m = {[float(v) for v in r]})")
    if lam.min() <= 1e-9 * scale:
        raise InputError(
            f"the inertia has principal moments {np.array2string(lam, precision=4)} kg m^2 "
            f"{about}: not positive definite, which no mass distribution is (its moments are "
            "integrals of squared distances); expected a positive definite tensor", path, line,
            key, hint="check that inertia_kg_m2 is about the body origin (not the CG), the "
                      "products of inertia (their sign convention: Ixz = integral x z dm), "
                      "and vehicle.cg_m")
    s = 0.5 * lam.sum() - lam  # the principal second moments: (J_j + J_k - J_i) / 2
    if s.min() < -1e-9 * scale:
        i = int(np.argmin(s))
        raise InputError(
            f"the principal moments of inertia {np.array2string(lam, precision=4)} kg m^2 "
            f"{about} break the triangle inequality: {lam[i]:.6g} exceeds the sum of the "
            f"other two, {lam.sum() - lam[i]:.6g}, which no mass distribution allows (J_1 + "
            "J_2 >= J_3: the second moments are non-negative); expected the inertia of a "
            "rigid body", path, line, key,
            hint="check each moment's unit (kg m^2) and axis (Ixx about the body x axis, "
                 "forward), and that the tensor is about the body origin")
    corners = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1])
                        for c in (lo[2], hi[2])])
    d_max = float(np.linalg.norm(corners - r, axis=1).max())
    if s.sum() > m * d_max**2 * (1.0 + 1e-9):
        raise InputError(
            f"the inertia about the CG {np.array2string(lam, precision=4)} kg m^2 needs a "
            f"mean squared distance of the mass from the CG of {s.sum() / m:.6g} m^2, beyond "
            f"{d_max**2:.6g} m^2, the farthest any part of the vehicle reaches ({d_max:.4g} m: "
            f"the hull of length {vehicle.length_m:g} m and the points the manifest places); "
            "expected the inertia of a distribution inside the vehicle", path, line, key,
            hint="check the unit: kg m^2 (a value in g m^2 or kg cm^2 is 1000 or 10000 times "
                 "too large)")
    _check_spacing(vehicle)


def _check_spacing(vehicle) -> None:
    p = vehicle.propeller_positions()
    if len(p) < 2:
        return
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    d[np.tril_indices(len(p))] = np.inf
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    lim = MIN_PROPELLER_SPACING * float(vehicle.length_m)
    if d[i, j] < lim:
        path, line_j = _where(vehicle, f"vehicle.propellers[{j}]")
        _, line_i = _where(vehicle, f"vehicle.propellers[{i}]")
        a, b = vehicle.propellers[i], vehicle.propellers[j]
        raise InputError(
            f"vehicle.propellers[{j}] ({b.name!r}) at {list(b.position_m)} m is "
            f"{d[i, j]:.3g} m from vehicle.propellers[{i}] ({a.name!r}, line {line_i}) at "
            f"{list(a.position_m)} m: two propellers in one place (closer than "
            f"{MIN_PROPELLER_SPACING:g} x the hull length, {lim:.3g} m); expected each at its "
            "own mount", path, line_j, f"vehicle.propellers[{j}].position_m",
            hint="correct the copy-paste slip (a port mount has y < 0, a starboard one y > 0)")


def check_mounts(radius_at, x_range: tuple[float, float], vehicle) -> None:
    """InputError when a propeller stands where no structure holds it: inside the envelope
    (nearer the hull axis than the section's radius at its station), or farther from the
    envelope than :data:`MAX_OUTRIGGER` hull diameters.

    Parameters
    ----------
    radius_at : callable
        x (m) -> the hull section's radius there (m), from the exported mesh.
    x_range : (float, float)
        The mesh's x-range, m (a station outside is refused elsewhere).
    vehicle : pipeline.vehicle.Vehicle
    """
    D = float(vehicle.max_diameter_m)
    for i, prop in enumerate(vehicle.propellers):
        p = np.asarray(prop.position_m, float)
        x = float(np.clip(p[0], *x_range))
        r = float(radius_at(x))
        d = float(np.hypot(p[1], p[2]))
        key = f"vehicle.propellers[{i}]"
        path, line = _where(vehicle, key)
        if d < (1.0 - INSIDE_RTOL) * r:
            raise InputError(
                f"{key} ({prop.name!r}) at {list(prop.position_m)} m is {d:.4g} m from the hull "
                f"axis, inside the envelope (its section at x = {p[0]:g} m has a radius of "
                f"{r:.4g} m in the exported mesh): a propeller in the gas, where no structure "
                "holds it; expected a mount on the envelope or on an outrigger outside it",
                path, line, f"{key}.position_m",
                hint="check y and z (body frame: y starboard, z down, m) and the station x")
        if d - r > MAX_OUTRIGGER * D:
            raise InputError(
                f"{key} ({prop.name!r}) at {list(prop.position_m)} m is {d - r:.4g} m outside "
                f"the envelope (section radius {r:.4g} m at x = {p[0]:g} m), more than "
                f"{MAX_OUTRIGGER:g} x the hull's diameter ({D:g} m): no outrigger an airship "
                "carries reaches that far; expected a mount near the hull", path, line,
                f"{key}.position_m", hint="check the unit (m) and the frame of the position")
