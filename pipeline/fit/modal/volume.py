"""One volume: the manifest's ``vehicle.volume_m3`` against the hull on the mesh (issue 28).

Two volumes reach the model. The manifest's ``vehicle.volume_m3`` sets the buoyancy
rho g Vol when ``vehicle.buoyancy_source`` is ``volume`` (:meth:`pipeline.vehicle.
Vehicle.buoyancy_N`), and is the quantity the aerodynamic coefficients were made
dimensionless with (S_ref = Vol^(2/3), l_ref = Vol^(1/3): the manifest's
``aero.reference`` carries them). The hull on the structural mesh has its own
enclosed volume, the slices' sum of pi r(x)^2 dx from the axis fit's section radii
(:attr:`pipeline.fit.modal.mass.MassModel.volume`): it distributes the buoyancy along
the hull (Q_B) and sizes Lamb's added mass (:mod:`.added_mass`).

:func:`check_volume` compares them by role:

- ``buoyancy_source: volume``: the manifest volume is the buoyancy, so it must be the
  hull's. A relative difference beyond :data:`VOLUME_RTOL` is refused (InputError naming
  the manifest, its line and ``vehicle.volume_m3``, both numbers and what to do).
- ``buoyancy_source: weight``: the buoyancy is the weight; the manifest volume only
  scales the coefficients (a convention that must be the one the coefficients were made
  with, not the hull's volume). The difference is reported (the basis's attributes and a
  warning in the fit's log), not refused. The paper's Table 1 (the reference) gives
  5219 m^3 for a 50 m x 10 m hull that holds 2618 m^3 (MODEL.md §1).

:data:`VOLUME_RTOL` (2 %): the slice volume's discretisation error, measured on the
generator's two half-ellipsoids against V = 2/3 pi r^2 (a_nose + a_tail) by refining the
surface mesh (tests/test_volume_check.py), is -1.24 % at 10 rings of 8 nodes (82 nodes,
coarser than any shipped dataset), -0.42 % at 20 x 8, +0.09 % at 40 x 12 and below
0.01 % from 80 x 20; the shipped meshes give +0.003 % (reference, 2000 nodes), +0.025 %
(skyship_b, 700) and +0.031 % (lowalt_a). 2 % is the coarsest mesh's error with a margin
of 0.8 % for a real export (a faceted FE envelope, the gas volume at full inflation
against the envelope's outer surface). A 2 % volume error is a heaviness of 2 % of the
weight on a neutrally buoyant vehicle: the trim carries it with thrust, which a user
should know, but it is not a different vehicle.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from ...errors import InputError
from ...vehicle import Vehicle

log = logging.getLogger(__name__)

VOLUME_RTOL = 0.02
"""Relative difference |Vol_manifest / Vol_mesh - 1| refused where the manifest volume
sets the buoyancy (module docstring: the mesh's measured discretisation error plus a
margin)."""

VOLUME_KEY = "vehicle.volume_m3"

ROLE_BUOYANCY = "buoyancy and coefficient reference"
ROLE_REFERENCE = "coefficient reference only (buoyancy from the weight)"


@dataclass(frozen=True)
class VolumeCheck:
    """The two volumes, their ratio and what was decided.

    Attributes
    ----------
    manifest_m3 : float
        ``vehicle.volume_m3``.
    mesh_m3 : float
        The hull's enclosed volume on the mesh (slices of the axis fit).
    rtol : float
        The tolerance on |ratio - 1|.
    buoyancy_source : str
        ``volume`` or ``weight`` (the manifest's ``vehicle.buoyancy_source``).
    area_over_vol23 : float
        ``aero.reference.area_m2`` / volume_m3^(2/3): 1 when the coefficients' reference
        area is the manifest volume's (the paper's convention).
    """

    manifest_m3: float
    mesh_m3: float
    rtol: float
    buoyancy_source: str
    area_over_vol23: float

    @property
    def ratio(self) -> float:
        """Vol_manifest / Vol_mesh."""
        return self.manifest_m3 / self.mesh_m3

    @property
    def within(self) -> bool:
        return abs(self.ratio - 1.0) <= self.rtol

    @property
    def role(self) -> str:
        return ROLE_REFERENCE if self.buoyancy_source == "weight" else ROLE_BUOYANCY

    def summary(self) -> str:
        state = "within" if self.within else "beyond"
        return (f"{VOLUME_KEY} {self.manifest_m3:.6g} m3 against the mesh's hull "
                f"{self.mesh_m3:.6g} m3: ratio {self.ratio:.4f}, {state} {self.rtol:g}; "
                f"the manifest volume is the {self.role}; S_ref / Vol^(2/3) = "
                f"{self.area_over_vol23:.4f}")

    def attrs(self) -> dict:
        """The basis's attributes (``fit/modal_basis.nc``)."""
        return {"volume_manifest_over_mesh": self.ratio, "volume_rtol": self.rtol,
                "volume_role": self.role, "volume_check": self.summary(),
                "aero_area_over_volume_two_thirds": self.area_over_vol23}


def check_volume(vehicle: Vehicle, mesh_volume_m3: float, rtol: float = VOLUME_RTOL
                 ) -> VolumeCheck:
    """Compare ``vehicle.volume_m3`` with the hull's ``mesh_volume_m3`` (module docstring).

    Raises
    ------
    InputError
        ``buoyancy_source: volume`` and |Vol_manifest / Vol_mesh - 1| > ``rtol``: the
        buoyancy would not be the hull's.
    """
    mesh = float(mesh_volume_m3)
    if not (math.isfinite(mesh) and mesh > 0.0):
        raise InputError(f"the hull on the mesh encloses {mesh!r} m3; expected a closed hull "
                         "surface around the body x axis", "ingest/mode_shapes.parquet",
                         hint="check the mesh's node coordinates and structure.to_body")
    ref = vehicle.aero_reference
    vc = VolumeCheck(manifest_m3=float(vehicle.volume_m3), mesh_m3=mesh, rtol=float(rtol),
                     buoyancy_source=vehicle.buoyancy_source,
                     area_over_vol23=float(ref.area_m2) / float(vehicle.volume_m3) ** (2 / 3))
    if vc.within:
        return vc
    path, line = vehicle.where(VOLUME_KEY)
    if vc.buoyancy_source != "weight":
        raise InputError(
            f"{VOLUME_KEY} is {vc.manifest_m3:.6g} m3 but the hull on the structural mesh "
            f"encloses {vc.mesh_m3:.6g} m3 (ratio {vc.ratio:.4f}, more than {rtol:.0%} off); "
            "with vehicle.buoyancy_source: volume the manifest volume is the buoyancy "
            "rho g Vol, so it must be the hull's", path, line, VOLUME_KEY,
            hint="give the hull's volume in vehicle.volume_m3 (and the coefficients' "
                 "reference in aero.reference), or set vehicle.buoyancy_source: weight if "
                 "the vehicle is trimmed by assumption and the volume is only the "
                 "coefficients' reference")
    log.warning("%s (%s line %s): the buoyancy is the weight, so the difference only says "
                "the coefficients are referred to another volume than the hull's",
                vc.summary(), path, line)
    return vc
