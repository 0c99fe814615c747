"""Which coordinates the reduced basis keeps (MODEL.md §2).

:func:`modes_table` checks ingest's modes table (``ingest/modes.parquet``:
labels from the manifest, frequencies, participation factors) against the
exported shapes; :func:`select_coordinates` picks the coordinates the options
ask for: the paper's y/z split of the 1st and 2nd bending modes (``q1y, q2y,
q1z, q2z``, each keeping one component of its mode's shape), listed modes with
full 3-D shapes (``m01``...), or bending modes found by the shape classification
(:mod:`pipeline.fit.modal.classify`). See ``docs/modal_basis.md`` §1.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from ...errors import InputError
from ...options import ModalBasisOptions
from .classify import ModeClass
from .shapes import Coordinate, NodalShapes
from .warning import ModalBasisWarning

GAMMA_COLUMNS = ("gamma_x", "gamma_y", "gamma_z", "gamma_rx", "gamma_ry", "gamma_rz")
MODE_COLUMNS = ("mode", "label", "kind", "order", "direction", "frequency_hz", "omega_rad_s")


def modes_table(modes: pd.DataFrame, ns: NodalShapes, source: str) -> pd.DataFrame:
    """Ingest's modes table indexed by mode, in the order of ``ns.modes``.

    Participation columns that are absent become NaN (M_re then falls back to the
    nodal recomputation).

    Raises
    ------
    InputError
        Missing columns, a mode listed twice, a mode with shapes but no row, an
        omega_rad_s that is not finite and positive.
    """
    missing = [c for c in MODE_COLUMNS if c not in modes.columns]
    if missing:
        raise InputError(f"missing column(s) {missing}; expected {list(MODE_COLUMNS)} and "
                         f"{list(GAMMA_COLUMNS)}", source)
    t = modes.set_index("mode")
    if not t.index.is_unique:
        raise InputError("a mode number appears twice; expected one row per mode", source)
    absent = [int(m) for m in ns.modes if m not in t.index]
    if absent:
        raise InputError(f"modes {absent} have shapes but no row in the modes table (rows: "
                         f"{sorted(int(m) for m in t.index)})", source)
    t = t.loc[ns.modes].copy()
    for c in GAMMA_COLUMNS:
        if c not in t.columns:
            t[c] = np.nan
    if not (np.isfinite(t["omega_rad_s"].to_numpy(float)).all()
            and (t["omega_rad_s"].to_numpy(float) > 0).all()):
        raise InputError("omega_rad_s must be finite and positive for every mode", source)
    return t


def _describe(t: pd.DataFrame, classes: list[ModeClass]) -> str:
    man = [f"{int(m)} ({r['kind']} {r['direction']} order {int(r['order'])})"
           for m, r in t.iterrows() if r["kind"] == "bending"]
    cls = [f"{int(m)} (bending {c.direction} order {c.order})"
           for m, c in zip(t.index, classes) if c.kind == "bending"]
    return (f"bending modes in the manifest: {', '.join(man) or 'none'}; "
            f"classified from the shapes: {', '.join(cls) or 'none'}")


def select_coordinates(options: ModalBasisOptions, t: pd.DataFrame, ns: NodalShapes,
                       classes: list[ModeClass], source: str) -> list[Coordinate]:
    """The coordinates of the basis (see `ModalBasisOptions.selection`).

    Raises
    ------
    InputError
        A requested mode or (order, direction) that the data do not hold.
    """
    pos = {int(m): i for i, m in enumerate(ns.modes)}
    coords: list[Coordinate] = []
    if options.selection == "modes":
        for m in options.modes:
            if int(m) not in pos:
                raise InputError(f"mode {m} is not among the modes with exported shapes "
                                 f"{sorted(pos)}", source, hint="check `modes` of the options")
            coords.append(Coordinate(f"m{int(m):02d}", int(m), "xyz", pos[int(m)]))
        return coords
    labelled = bool((t["kind"] == "bending").any())
    if options.selection == "paper" and not labelled:
        warnings.warn("the manifest labels no mode as bending; the paper basis uses the "
                      "classification from the shapes", ModalBasisWarning, stacklevel=3)
    for d in options.directions:
        for o in options.orders:
            if options.selection == "paper" and labelled:
                hit = [int(m) for m, r in t.iterrows()
                       if r["kind"] == "bending" and r["direction"] == d and int(r["order"]) == o]
                how = "manifest"
            else:
                hit = [int(m) for m, c in zip(t.index, classes)
                       if c.kind == "bending" and c.direction == d and c.order == o]
                how = "classification"
            if not hit:
                raise InputError(f"no bending mode of order {o} in direction {d} ({how}); "
                                 f"{_describe(t, classes)}", source)
            if len(hit) > 1:
                warnings.warn(f"{len(hit)} modes {hit} are bending order {o} {d} ({how}); "
                              f"using the lowest-frequency one", ModalBasisWarning, stacklevel=3)
                hit.sort(key=lambda m: float(t.loc[m, "frequency_hz"]))
            m = hit[0]
            c = classes[pos[m]]
            if how == "manifest" and (c.kind, c.direction) != ("bending", d):
                warnings.warn(f"mode {m} is labelled bending {d} order {o} in the manifest but "
                              f"its shape classifies as {c.kind} {c.direction}",
                              ModalBasisWarning, stacklevel=3)
            comp = d if options.selection == "paper" else "xyz"
            coords.append(Coordinate(f"q{o}{d}", m, comp, pos[m]))
    return coords
