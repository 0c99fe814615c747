"""Modal results straight from a MAPDL binary result file (``.rst``).

Optional: needs the ``mapdl`` extra (``ansys-mapdl-reader``, about 830 MB with
vtk). Reads node numbers and coordinates, the modal frequencies and the
mass-normalised nodal displacements of every mode. The ``.rst`` holds no
participation factors in a form the reader exposes; give them in the
manifest's ``participation_file`` if the rigid-elastic coupling is needed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class RstModes:
    """Modes read from a ``.rst`` file, in the file's unit system.

    Attributes
    ----------
    node : (n,) int64
    xyz : (n, 3) float
        Node coordinates, solver length unit.
    frequency_hz : (m,) float
    shapes : (m, n, 3) float
        Nodal displacement of each mode (mass-normalised), solver units.
    """

    node: np.ndarray
    xyz: np.ndarray
    frequency_hz: np.ndarray
    shapes: np.ndarray


def read_rst(path: str | Path) -> RstModes:
    """Read the modes of a MAPDL modal analysis result file.

    Raises
    ------
    InputError
        The extra is not installed, the file is not a readable result file, or
        it holds no modal result sets.
    """
    path = Path(path)
    try:
        from ansys.mapdl import reader as pymapdl_reader
    except ImportError:
        raise InputError("reading .rst files needs the optional 'mapdl' extra", path,
                         hint="pip install -e '.[mapdl]' (ansys-mapdl-reader)") from None
    from ..safety import check_regular

    check_regular(path, "MAPDL result file", "rst_bytes")  # the reader opens it itself
    try:
        res = pymapdl_reader.read_binary(str(path))
    except Exception as exc:  # the reader raises assorted types on foreign files
        raise InputError(f"not a readable MAPDL result file ({type(exc).__name__}: {exc})",
                         path) from None
    nsets = int(getattr(res, "nsets", 0))
    if nsets == 0:
        raise InputError("the result file holds no result sets", path)
    freqs = np.asarray(res.time_values, dtype=float)[:nsets]
    nnum = np.asarray(res.mesh.nnum, dtype=np.int64)
    nodes = np.asarray(res.mesh.nodes, dtype=float)[:, :3]
    shapes = np.zeros((nsets, nnum.size, 3))
    pos = {int(n): i for i, n in enumerate(nnum)}
    for k in range(nsets):
        ids, disp = res.nodal_displacement(k)
        idx = np.fromiter((pos[int(i)] for i in ids), dtype=np.int64, count=len(ids))
        shapes[k, idx, :] = np.asarray(disp, dtype=float)[:, :3]
    if not np.isfinite(shapes).all() or not np.isfinite(freqs).all():
        raise InputError("non-finite values in the modal result", path)
    return RstModes(node=nnum, xyz=nodes, frequency_hz=freqs, shapes=shapes)
