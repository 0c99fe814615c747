"""Nodal mode shapes as arrays, and the nodal fields of the basis's coordinates.

Ingest writes the mode shapes as one long table (``ingest/mode_shapes.parquet``:
node, mode, x, y, z, ux, uy, uz; body frame, SI, mass-normalised, kg^-1/2).
:func:`nodal_shapes` checks that every mode is given on one common mesh and turns
the table into :class:`NodalShapes`; :func:`coordinate_fields` gives the nodal
field of each selected coordinate (MODEL.md §2: a coordinate of the paper's y/z
split keeps only its direction's component of the shape, a full-shape coordinate
all three). See ``docs/modal_basis.md`` §1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ...errors import InputError

AXES = ("x", "y", "z")
SHAPE_COLUMNS = ("node", "mode", "x", "y", "z", "ux", "uy", "uz")


@dataclass(frozen=True)
class Coordinate:
    """One generalised coordinate of the reduced basis.

    Attributes
    ----------
    name : str
        Coordinate name (q1y, m04, ...).
    source_mode : int
        Mechanical mode number.
    component : {"x", "y", "z", "xyz"}
        Shape components kept (one for the paper's split, all for full shapes).
    index : int
        Position of the source mode in `NodalShapes.modes`.
    """

    name: str
    source_mode: int
    component: str
    index: int


@dataclass(frozen=True)
class NodalShapes:
    """Mode shapes on one mesh, as arrays.

    Attributes
    ----------
    node : (n,) int
        Node numbers, increasing.
    xyz : (n, 3) float
        Node positions, body frame, m.
    modes : (m,) int
        Mechanical mode numbers, increasing.
    u : (m, n, 3) float
        Nodal displacement per unit modal coordinate, body frame, kg^-1/2.
    """

    node: np.ndarray
    xyz: np.ndarray
    modes: np.ndarray
    u: np.ndarray


def nodal_shapes(shapes: pd.DataFrame, source: str = "mode_shapes table") -> NodalShapes:
    """Arrays of ingest's long ``mode_shapes`` table, checked for one common mesh.

    Parameters
    ----------
    shapes : DataFrame
        Columns node, mode, x, y, z, ux, uy, uz (body frame, SI, kg^-1/2).
    source : str
        Name of the table for error messages.

    Returns
    -------
    NodalShapes

    Raises
    ------
    InputError
        Missing columns, non-finite values, or modes given on different node sets.
    """
    missing = [c for c in SHAPE_COLUMNS if c not in shapes.columns]
    if missing:
        raise InputError(f"missing column(s) {missing}; expected {list(SHAPE_COLUMNS)}", source)
    if len(shapes) == 0:
        raise InputError("no rows; expected the nodal shapes of at least one mode", source)
    df = shapes.sort_values(["mode", "node"], kind="stable")
    vals = df[list(SHAPE_COLUMNS[2:])].to_numpy(dtype=float)
    if not np.isfinite(vals).all():
        bad = df.iloc[int(np.flatnonzero(~np.isfinite(vals).all(1))[0])]
        raise InputError(f"non-finite value at node {int(bad['node'])}, mode {int(bad['mode'])};"
                         " expected finite coordinates and displacements", source)
    modes = np.unique(df["mode"].to_numpy())
    counts = df.groupby("mode").size().to_numpy()
    if np.any(counts != counts[0]):
        raise InputError(f"modes have different node counts ({dict(zip(modes, counts))}); "
                         "expected every mode on the same mesh", source)
    n = int(counts[0])
    node = df["node"].to_numpy().reshape(len(modes), n)
    if not (node == node[0]).all() or len(np.unique(node[0])) != n:
        raise InputError("the node numbers differ between modes or repeat within one; "
                         "expected every mode on the same set of unique nodes", source)
    xyz = vals[:, :3].reshape(len(modes), n, 3)
    scale = float(np.max(np.ptp(xyz[0], axis=0))) or 1.0
    if np.max(np.abs(xyz - xyz[0])) > 1e-6 * scale:
        raise InputError("node coordinates differ between modes; expected one mesh", source)
    u = vals[:, 3:].reshape(len(modes), n, 3)
    return NodalShapes(node=node[0].astype(np.int64), xyz=xyz[0].copy(),
                       modes=modes.astype(np.int64), u=u)



def coordinate_fields(coords: list[Coordinate], ns: NodalShapes) -> np.ndarray:
    """(q, n, 3) nodal fields of the coordinates (split ones keep one component)."""
    out = np.zeros((len(coords), ns.u.shape[1], 3))
    for j, c in enumerate(coords):
        if c.component == "xyz":
            out[j] = ns.u[c.index]
        else:
            k = AXES.index(c.component)
            out[j, :, k] = ns.u[c.index, :, k]
    return out
