"""Cross-checks of the modal data against the nodal mass model (MODEL.md §8; issue 16 §2).

Two checks at fit-modal, each with a stated tolerance (``ModalBasisOptions``), so that a
wrong convention is refused here with numbers and not found later as an indefinite mass
matrix in the simulation:

1. **Participation factors** (:func:`check_participation`). The modes table's factors
   (ingest moved them to the body origin, ``structure.participation_about``) against
   their nodal recomputation Gamma_jk = phi_j^T M_nodal r_k, for every exported mode's
   full shape. Compared entry by entry as a fraction of the rigid-body norm,
   e_jk = |Gamma_jk - Gamma_nodal,jk| / sqrt(M_RB,nodal,kk) (the difference of two
   mass-weighted cosines between the mode and the rigid motion k; dimensionless, <= 1
   for any mass-normalised mode), tolerance ``participation_rtol``. And the point the
   rotational factors are about: the least-squares o with
   Gamma_r,file - Gamma_r,nodal = Gamma_t x o, from the modes the nodal model
   reproduces well (nodal generalised mass within ``MASS_NORMALISATION_OK`` of 1),
   tolerance ``origin_rtol`` times the hull length. A factor about the wrong point
   shifts the rotational factors by exactly o x Gamma_t, so o names the point.
2. **Rigid-body mass** (:func:`check_rigid_mass`). The manifest's mass, CG and inertia
   (``vehicle``; the rigid-body matrix of MODEL.md §3) against the rigid-body matrix of
   the nodal model (envelope, gas, internal structure and concentrated masses), entry
   by entry relative to sqrt(M_ii M_jj) of the nodal matrix, tolerance
   ``rigid_mass_rtol``. Refused beyond it when the manifest says its mass properties
   describe that structure (``vehicle.mass_properties_source: mass_model``, the
   default); reported only when they are ``independent`` (the paper's Table 1 on the
   reference dataset).

Every difference is kept (the dataset's variables and attributes, the stage's log),
whether or not it stops the run. See ``docs/modal_basis.md`` §4a.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...vehicle import Vehicle, skew

DOF_LABELS = ("X", "Y", "Z", "ROTX", "ROTY", "ROTZ")
"""The participation file's column of each rigid-body direction."""
MASS_NORMALISATION_OK = 0.01
"""A mode whose nodal generalised mass phi^T M_nodal phi is within this of 1 is reproduced
well enough by the nodal model to estimate the participation factors' origin."""

RIGID_ENTRIES = {
    "mass": ((0, 0),), "m x_G": ((1, 5), (2, 4)), "m y_G": ((2, 3), (0, 5)),
    "m z_G": ((0, 4), (1, 3)), "Ixx": ((3, 3),), "Iyy": ((4, 4),), "Izz": ((5, 5),),
    "Ixy": ((3, 4),), "Ixz": ((3, 5),), "Iyz": ((4, 5),),
}
"""The entries of the 6 x 6 rigid-body matrix each mass property appears in (MODEL.md §3:
[[m I, -m S(r_G)], [m S(r_G), I_0]], products of inertia with a minus sign)."""


@dataclass(frozen=True)
class ParticipationCheck:
    """The participation factors against their nodal recomputation.

    Attributes
    ----------
    file, nodal : (m, 6) float
        Factors of every exported mode (modes table; nodal recomputation), kg^1/2 and
        kg^1/2 m, body origin.
    error : (m, 6) float
        |file - nodal| / sqrt(M_RB,nodal,kk), dimensionless (NaN where the file has none).
    max_error : float
    worst : tuple of (mode number, dof label)
    origin_m : (3,) float
        Body-frame point the file's rotational factors are about, estimated (m); NaN
        when no mode determines it.
    origin_modes : int
        Modes used for the estimate.
    rtol, origin_tol_m : float
        The tolerances (``participation_rtol``; ``origin_rtol`` x hull length, m).
    available : bool
        False when there were no participation factors (nothing to check).
    """

    file: np.ndarray
    nodal: np.ndarray
    error: np.ndarray
    max_error: float
    worst: tuple[int, str]
    origin_m: np.ndarray
    origin_modes: int
    rtol: float
    origin_tol_m: float
    available: bool

    def summary(self) -> str:
        if not self.available:
            return "no participation factors (nothing to check)"
        o = ", ".join(f"{v:.4g}" for v in self.origin_m)
        return (f"max |Gamma - Gamma_nodal| / sqrt(M_kk) = {self.max_error:.3g} (mode "
                f"{self.worst[0]} {self.worst[1]}; tolerance {self.rtol:g}); rotational "
                f"factors about ({o}) m from {self.origin_modes} modes (tolerance "
                f"{self.origin_tol_m:.3g} m)")


def _origin_estimate(file: np.ndarray, nodal: np.ndarray, use: np.ndarray) -> np.ndarray:
    """Least-squares o with Gamma_r,file - Gamma_r,nodal = Gamma_t x o over the modes
    ``use`` (Gamma_t from the file); directions no mode determines are NaN."""
    rows = [skew(g) for g in file[use, :3]]  # Gamma_t x o = S(Gamma_t) o
    if not rows:
        return np.full(3, np.nan)
    A = np.concatenate(rows)
    b = (file[use, 3:] - nodal[use, 3:]).ravel()
    if not np.any(A):
        return np.full(3, np.nan)
    o, *_ = np.linalg.lstsq(A, b, rcond=None)
    # a direction the translational factors do not reach (e.g. o_y for lateral modes only)
    _, s, vt = np.linalg.svd(A, full_matrices=False)
    weak = vt[s < 1e-6 * s.max()]
    for v in weak:
        o[np.argmax(np.abs(v))] = np.nan
    return o


def check_participation(file: np.ndarray, nodal: np.ndarray, rigid_nodal: np.ndarray,
                        mass_nodal: np.ndarray, modes: np.ndarray, length_m: float,
                        rtol: float, origin_rtol: float, vehicle: Vehicle
                        ) -> ParticipationCheck:
    """Check the participation factors; InputError beyond the tolerances.

    Parameters
    ----------
    file : (m, 6) float
        The modes table's factors of the exported modes (NaN when there are none).
    nodal : (m, 6) float
        phi_j^T M_nodal r_k of the full shapes.
    rigid_nodal : (6, 6) float
        Rigid-body mass matrix of the nodal model (its diagonal scales the check).
    mass_nodal : (m,) float
        phi_j^T M_nodal phi_j (1 for a mode the nodal model reproduces exactly).
    modes : (m,) int
        Mechanical mode numbers.
    length_m : float
        Hull length (m): ``origin_rtol`` is a fraction of it.
    rtol, origin_rtol : float
    vehicle : Vehicle
        Names the participation file, its convention and the manifest lines.

    Raises
    ------
    InputError
        Naming the participation file, the mode and column, both numbers and the
        manifest keys to check.
    """
    origin_tol = origin_rtol * length_m
    if not np.isfinite(file).any():
        nan = np.full_like(nodal, np.nan)
        return ParticipationCheck(file, nodal, nan, float("nan"), (0, ""), np.full(3, np.nan),
                                  0, rtol, origin_tol, False)
    scale = np.sqrt(np.maximum(np.diag(rigid_nodal), 1e-300))
    err = np.abs(file - nodal) / scale
    j, k = np.unravel_index(int(np.nanargmax(err)), err.shape)
    good = np.abs(mass_nodal - 1.0) <= MASS_NORMALISATION_OK
    use = good if good.any() else np.ones_like(good)
    use &= np.isfinite(file).all(axis=1)
    origin = _origin_estimate(file, nodal, use)
    chk = ParticipationCheck(file, nodal, err, float(err[j, k]), (int(modes[j]), DOF_LABELS[k]),
                             origin, int(use.sum()), rtol, origin_tol, True)
    src = vehicle.participation_source()
    path = src["file"] or vehicle.source.get("path")
    man, about_line = vehicle.where("structure.participation_about")
    _, origin_line = vehicle.where("structure.to_body.origin_m")
    _, file_line = vehicle.where("structure.participation_file")
    about = src["about"]
    keys = (f"structure.participation_about = {about} ({Path(man or '').name} line "
            f"{about_line or file_line}; {'unset: ' if about_line is None else ''}"
            f"model_origin moves the factors by structure.to_body.origin_m = "
            f"{src['origin_m']}, line {origin_line}; body_origin takes them as they are)")
    o_norm = float(np.sqrt(np.nansum(origin**2)))
    generic = (f"check structure.units (mass and length of the solution), "
               f"structure.to_body.rotation, that {src['key']} belongs to these exports, "
               f"structure.mass_model, and {keys}")

    def mismatch(jj: int, kk: int, e: float, extra: str = "") -> InputError:
        return InputError(
            f"mode {int(modes[jj])} {DOF_LABELS[kk]}: participation factor {file[jj, kk]:.6g} "
            f"after ingest, {nodal[jj, kk]:.6g} recomputed from the mode shapes and "
            f"structure.mass_model: the difference is {e:.3g} of the rigid-body norm "
            f"sqrt(M_kk) = {scale[kk]:.6g} (tolerance {rtol:g}){extra}; expected the factors "
            "of these mode shapes", path, column=DOF_LABELS[kk], hint=generic)

    # translations first: they do not depend on the point, so a mismatch there is a unit,
    # axis or file problem and the origin estimate below would be meaningless
    jt, kt = np.unravel_index(int(np.nanargmax(err[:, :3])), err[:, :3].shape)
    if err[jt, kt] > rtol:
        raise mismatch(jt, kt, float(err[jt, kt]))
    if chk.max_error <= rtol:
        # every factor agrees: the point estimate (in the summary) is the nodal model's
        # discretisation seen through o x Gamma_t, ill-conditioned where Gamma_t is small
        # (0.9 m and 4.2 m on a drawn 143 m vehicle whose factors agree to 0.012)
        return chk
    if o_norm > origin_tol:
        fixed = file.copy()
        fixed[:, 3:] += np.cross(np.nan_to_num(origin), file[:, :3])  # about the body origin
        left = np.abs(fixed - nodal) / scale
        jr, kr = np.unravel_index(int(np.nanargmax(err[:, 3:])), err[:, 3:].shape)
        kr += 3
        o = ", ".join("?" if not np.isfinite(v) else f"{v:.4g}" for v in origin)
        if np.nanmax(left[use]) > rtol:  # a point does not explain it
            raise mismatch(jr, kr, float(err[jr, kr]), f"; no single point explains the "
                           f"rotational factors (the best, ({o}) m, leaves "
                           f"{np.nanmax(left[use]):.3g})")
        raise InputError(
            f"the rotational participation factors are about the point ({o}) m of the "
            f"body frame, not about the body origin (|o| = {o_norm:.4g} m > {origin_tol:.3g} "
            f"m = {origin_rtol:g} x the hull length): mode {int(modes[jr])} "
            f"{DOF_LABELS[kr]} is {file[jr, kr]:.6g} after ingest, {nodal[jr, kr]:.6g} "
            f"recomputed from the mode shapes and structure.mass_model (Gamma_r - o x "
            f"Gamma_t fits every mode to {np.nanmax(left[use]):.2g} of the rigid-body norm); "
            f"expected factors about the origin of structure.to_body", path,
            column=DOF_LABELS[kr], hint=f"check {keys}")
    raise mismatch(j, k, chk.max_error)


def check_normalisation(mass_exported: np.ndarray, modes: np.ndarray, shapes: np.ndarray,
                        rtol: float, vehicle: Vehicle) -> None:
    """Each exported mode's phi^T M_nodal phi against 1 (MAPDL's mass normalisation);
    InputError naming the mode's exports beyond ``rtol``.

    A shape scaled otherwise (normalised to a unit maximum, or read in another unit
    system than ``structure.units``: a tonne read as a kilogram gives 1000, a
    millimetre-tonne solution read as metres and kilograms 1e-3 or 1e3) shows here first,
    before its participation factors disagree: the message names the mode's exports
    (the input that holds the scale), not the participation table.

    Parameters
    ----------
    mass_exported : (m,) float
        phi_j^T M_nodal phi_j of every exported mode (kg^-1 x kg = 1).
    modes : (m,) int
        Mechanical mode numbers.
    shapes : (m, n, 3) float
        The exported shapes (the message names the export of the largest component).
    rtol : float
        Largest |phi^T M phi - 1| accepted (``normalisation_rtol``).
    vehicle : Vehicle
        Its ``source`` names the mode exports and the manifest lines.

    Raises
    ------
    InputError
    """
    dev = np.abs(np.asarray(mass_exported, float) - 1.0)
    if not dev.size or not np.nanmax(dev) > rtol:
        return
    j = int(np.nanargmax(dev))
    m = float(mass_exported[j])
    mode = int(modes[j])
    src = vehicle.mode_source(mode)
    man, line = vehicle.where(src["key"])
    files = src["files"]
    energy = (np.asarray(shapes[j], float) ** 2).sum(axis=0)
    big = [d for d in np.array(list("xyz"))[np.argsort(-energy)] if d in files]
    path = (Path(man).parent / files[big[0]]) if man and big else man
    listing = ", ".join(f"{d}: {files[d]}" for d in sorted(files))
    ratio = ""
    if m > 0:
        k = math.log10(m)
        if abs(k) >= 0.9 and abs(k - round(k)) < 0.05:
            ratio = (f" (a factor 10^{round(k)}: the scale of a unit slip, e.g. t read as kg "
                     "gives 10^3)")
    raise InputError(
        f"mode {mode}: phi^T M phi = {m:.6g} from these exports and structure.mass_model, "
        f"expected 1 (mass-normalised shapes, as MAPDL writes them; tolerance "
        f"{rtol:g}){ratio}; the exports of mode {mode} are {src['key']}.files ({listing}; "
        f"{Path(man or '').name} line {line})", path,
        hint="check structure.units (the unit system the modal analysis was solved in), "
             "that the exports are the mass-normalised mode shapes (not normalised to a "
             "unit maximum), and structure.mass_model")


@dataclass(frozen=True)
class RigidMassCheck:
    """The manifest's mass properties against the nodal model's rigid-body matrix.

    Attributes
    ----------
    manifest, nodal : (6, 6) float
        Rigid-body mass matrices about the body origin (kg, kg m, kg m^2).
    error : (6, 6) float
        (manifest - nodal) / sqrt(M_ii M_jj) of the nodal matrix, dimensionless.
    rows : list of (name, manifest value, nodal value, units, normalised difference)
        One per mass property (mass, m x_G, ..., Iyz).
    inconsistent : list of str
        The rows beyond the tolerance, as text.
    rtol : float
    source : str
        ``vehicle.mass_properties_source``.
    """

    manifest: np.ndarray
    nodal: np.ndarray
    error: np.ndarray
    rows: list[tuple[str, float, float, str, float]]
    inconsistent: list[str]
    rtol: float
    source: str

    @property
    def max_error(self) -> float:
        return float(np.abs(self.error).max())


UNITS = {"mass": "kg", "m x_G": "kg m", "m y_G": "kg m", "m z_G": "kg m"}


def _property(M: np.ndarray, name: str) -> float:
    """A mass property from the rigid-body matrix (the first entry it appears in, with the
    sign that gives the property: m x_G = M[1, 5], Ixz = -M[3, 5], ...)."""
    i, j = RIGID_ENTRIES[name][0]
    sign = -1.0 if name in ("Ixy", "Ixz", "Iyz") else 1.0
    return float(sign * M[i, j])


def check_rigid_mass(vehicle: Vehicle, nodal: np.ndarray, rtol: float) -> RigidMassCheck:
    """Compare the manifest's M_RB with the nodal model's; InputError beyond ``rtol`` when
    ``vehicle.mass_properties_source`` is ``mass_model``.

    Raises
    ------
    InputError
        Naming the manifest line of the first inconsistent property, every inconsistent
        property with both numbers, and what to check.
    """
    man = vehicle.rigid_mass_matrix()
    d = np.sqrt(np.maximum(np.diag(nodal), 1e-300))
    err = (man - nodal) / np.outer(d, d)
    rows, bad, keys = [], [], []
    for name, entries in RIGID_ENTRIES.items():
        e = max((err[i, j] for i, j in entries), key=abs)
        a, b = _property(man, name), _property(nodal, name)
        units = UNITS.get(name, "kg m2")
        rows.append((name, a, b, units, float(e)))
        if abs(e) > rtol:
            bad.append(f"{name}: manifest {a:.6g}, nodal model {b:.6g} {units} "
                       f"({e:+.3g} of sqrt(M_ii M_jj))")
            keys.append("vehicle.mass_kg" if name == "mass" else
                        "vehicle.cg_m" if name.startswith("m ") else "vehicle.inertia_kg_m2")
    chk = RigidMassCheck(man, nodal, err, rows, bad, rtol, vehicle.mass_properties_source)
    if bad and vehicle.mass_properties_source == "mass_model":
        path, line = vehicle.where(keys[0])
        raise InputError(
            f"the vehicle's mass properties disagree with the rigid-body mass of "
            f"structure.mass_model on the mesh beyond {rtol:g} (relative to sqrt(M_ii M_jj), "
            f"about the body origin): {'; '.join(bad)}", path, line, keys[0],
            hint="check vehicle.mass_kg, cg_m and inertia_kg_m2 (about the body origin, "
                 "products with their sign) and structure.mass_model; if the vehicle's mass "
                 "properties come from another source than the FE model (a published "
                 "table), set vehicle.mass_properties_source: independent")
    return chk


def rigid_parts(M: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(m, r_G, I_0) of a 6 x 6 rigid-body matrix about the body origin."""
    m = float(M[0, 0])
    S = M[3:, :3] / m  # m S(r_G)
    r = np.array([S[2, 1], S[0, 2], S[1, 0]])
    return m, r, M[3:, 3:].copy()


__all__ = ["DOF_LABELS", "ParticipationCheck", "RigidMassCheck", "check_normalisation",
           "check_participation", "check_rigid_mass", "rigid_parts"]
