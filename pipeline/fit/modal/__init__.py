"""Reduced modal basis of the flexible hull (fit stage; MODEL.md §2-§4, §8).

Turns ingest's nodal mode shapes, modes table and the
:class:`pipeline.vehicle.Vehicle` into ``fit/modal_basis.nc``: the selected
coordinates, their shapes at the mounts, monitors and hull stations, the
generalised matrices, the gravity and buoyancy factors, the allocation matrices
and their rank, as :class:`pipeline.options.ModalBasisOptions` chooses. One subject
per module:

- :mod:`.warning`: :class:`ModalBasisWarning`;
- :mod:`.shapes`: the nodal shape table as arrays, coordinate fields;
- :mod:`.axis_fit`: local regression of nodal fields along the hull axis;
- :mod:`.mass`: the mass model on the mesh, the nodal Gram matrix;
- :mod:`.classify`: mode classification from the shapes;
- :mod:`.selection`: the modes table, which coordinates the basis keeps;
- :mod:`.points`: shapes at the mounts, monitors and stations;
- :mod:`.matrices`: M_ee, K, C, M_re, gravity and buoyancy factors, trim;
- :mod:`.wrench`: P, B0 and its rank, zero rows and unreachable directions;
- :mod:`.dataset`: the layout of ``fit/modal_basis.nc``;
- :mod:`.build`: :func:`build_modal_basis`, the steps in order.

See ``docs/modal_basis.md``.
"""

from .build import build_modal_basis
from .warning import ModalBasisWarning

__all__ = ["ModalBasisWarning", "build_modal_basis"]
