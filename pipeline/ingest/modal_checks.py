"""Checks that a modal analysis's files agree with each other and with the manifest.

Each export is parsed on its own (:mod:`.mechanical`); these checks compare them
(issue 26, class 2), each refusal naming the file and line or the manifest key to fix:

- the frequency table against the participation table's own frequency column (two
  tables of one analysis print the same frequencies, to their 5 significant digits);
- no rigid-body mode (0 Hz, as a free-free analysis lists six) among the manifest's
  modes: a rigid-body motion is the vehicle's own six degrees of freedom, not an
  elastic coordinate (its stiffness omega^2 is zero);
- the mesh in the body frame the manifest states: its longest extent along body x and
  about the hull's length (``vehicle.length_m``), its cross-section about the hull's
  diameter, the hull axis through the body origin, the centre of volume at it. A model
  whose axis runs along another axis than ``structure.to_body`` says, or an export whose
  lengths are in another unit than its header, is refused here instead of failing later
  in the axis fit (a singular least-squares problem).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError

FREQ_RTOL = 2e-4
"""Two printings of one frequency with 5 significant digits differ by at most half a unit
in the last digit each: 1e-4 of the value; twice that is accepted."""
RIGID_BODY_HZ = 0.01
"""A mode below this frequency is a rigid-body mode (MAPDL prints them as 1e-4 Hz or
less); the lowest elastic mode of an airship is tenths of a hertz (the shipped vehicles:
0.4 to 1.3 Hz)."""
LENGTH_RATIO = (0.8, 1.25)
"""The mesh's x-extent over ``vehicle.length_m`` (a mesh with fins or a gondola reaches
a little beyond the hull, a clipped tip a little short of it)."""
AXIS_OFFSET = 0.1
"""The hull axis may pass this fraction of the diameter from the body origin (y, z)."""
VOLUME_OFFSET = 0.05
"""The centre of volume of the mesh's convex hull may lie this fraction of the length
from the body origin in x (the body frame's origin is the centre of volume)."""


def check_tables_agree(freq: pd.DataFrame, part: pd.DataFrame, freq_path: Path,
                       part_path: Path) -> None:
    """The participation table's frequencies (when it has them) are the frequency table's.

    Raises
    ------
    InputError
        Naming the participation table's line and frequency column, with the frequency
        table's line and value.
    """
    if "frequency_hz" not in part or part["frequency_hz"].isna().all():
        return
    f = freq.set_index("mode")
    col = part.attrs.get("frequency_column", "Frequency [Hz]")
    for r in part.itertuples():
        if r.mode not in f.index or not np.isfinite(r.frequency_hz):
            continue
        a, b = float(f.loc[r.mode, "frequency_hz"]), float(r.frequency_hz)
        if abs(a - b) > FREQ_RTOL * max(abs(a), abs(b)) + 1e-9:
            raise InputError(
                f"mode {r.mode}: {b:.6g} Hz here but {a:.6g} Hz in {freq_path.name} (line "
                f"{int(f.loc[r.mode, 'line'])}); expected one modal analysis's frequencies in "
                f"both tables (to their printed digits, {FREQ_RTOL:g})", part_path,
                int(r.line), col, hint="the two tables come from different analyses (or one "
                                       "was edited): export both from the same solution")


def check_elastic(entries: list[dict], freq_of: dict[int, float], m, source: Path,
                  lines: dict[int, int] | None = None) -> None:
    """No manifest mode is a rigid-body mode.

    Parameters
    ----------
    entries : list of dict
        The manifest's ``structure.modes`` entries (or the ``.rst`` modes read).
    freq_of : dict
        Mode number -> frequency (Hz).
    m : Manifest
    source : Path
        The frequency table (or the result file), named in the message.
    lines : dict, optional
        Mode number -> line of the frequency table.
    """
    for i, e in enumerate(entries):
        f = freq_of.get(e["mode"])
        if f is None or f >= RIGID_BODY_HZ:
            continue
        at = f" (line {lines[e['mode']]})" if lines and e["mode"] in lines else ""
        key = ("structure", "modes", i)
        raise InputError(
            f"structure.modes[{i}]: mode {e['mode']} is at {f:.3g} Hz in {source.name}{at}, a "
            f"rigid-body mode (below {RIGID_BODY_HZ:g} Hz): its motion is one of the vehicle's "
            "own six degrees of freedom, not an elastic coordinate (zero stiffness); expected "
            "the elastic modes only", m.path, m.line(key) if "mode" in e else None,
            "structure.modes", hint="a free-free analysis lists six rigid-body modes first: "
                                    "leave them out of structure.modes")


def _centre_of_volume(xyz: np.ndarray) -> np.ndarray | None:
    """Centroid of the volume of the node cloud's convex hull (m), or None."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(xyz)
    except (QhullError, ValueError):
        return None
    c0 = xyz[hull.vertices].mean(axis=0)
    p = xyz[hull.simplices]  # (t, 3, 3) triangles; tetrahedra with c0
    vol = np.abs(np.einsum("ti,ti->t", p[:, 0] - c0, np.cross(p[:, 1] - c0, p[:, 2] - c0))) / 6
    if vol.sum() <= 0:
        return None
    cent = (p.sum(axis=1) + c0) / 4.0
    return (vol[:, None] * cent).sum(axis=0) / vol.sum()


def check_mesh_frame(xyz: np.ndarray, m, export: Path, length_unit: str | None) -> None:
    """The mesh (body frame, after ``structure.to_body``) lies as the manifest's hull does.

    Parameters
    ----------
    xyz : (n, 3) float
        Node positions in the body frame, m.
    m : Manifest
        ``vehicle.length_m``, ``max_diameter_m``, ``structure.to_body`` (its line).
    export : Path
        The first mode-shape export read (named for a unit problem).
    length_unit : str or None
        The unit its header states.
    """
    veh = m.data["vehicle"]
    L, D = float(veh["length_m"]), float(veh["max_diameter_m"])
    ext = np.ptp(xyz, axis=0)
    key = ("structure", "to_body")
    tb = m.line(key) or m.line(("structure",))
    if int(np.argmax(ext)) != 0:
        ax = "xyz"[int(np.argmax(ext))]
        raise InputError(
            f"the mode exports' mesh is longest along body {ax} ({ext.max():.4g} m; x "
            f"{ext[0]:.4g}, y {ext[1]:.4g}, z {ext[2]:.4g} m after structure.to_body), but the "
            "hull's length "
            f"(vehicle.length_m = {L:g} m) lies along body x (forward); expected the model's "
            "axes mapped onto the body frame", m.path, tb, "structure.to_body.rotation",
            hint="the Mechanical model uses another axis convention: give structure.to_body."
                 "rotation (model -> body, rows the body axes in model coordinates)")
    ratio = ext[0] / L
    if not LENGTH_RATIO[0] <= ratio <= LENGTH_RATIO[1]:
        unit = f"'({length_unit})'" if length_unit else "its unit"
        raise InputError(
            f"the mesh is {ext[0]:.6g} m long in x, {ratio:.4g} times vehicle.length_m = {L:g} m "
            f"(manifest line {m.line(('vehicle', 'length_m'))}); expected the hull's length "
            f"(within {LENGTH_RATIO[0]:g} to {LENGTH_RATIO[1]:g} of it)", export, 1,
            "X Location", hint=f"the header states {unit}: check that the node locations are "
                               "in that unit, and vehicle.length_m")
    mid = np.median(xyz[:, 1:], axis=0)
    if np.abs(mid).max() > AXIS_OFFSET * D:
        raise InputError(
            f"the mesh's hull axis passes at y = {mid[0]:.4g} m, z = {mid[1]:.4g} m (the "
            f"median of the nodes) from the body origin, beyond {AXIS_OFFSET:g} x the diameter "
            f"({D:g} m); expected the body frame's x axis on the hull's axis", m.path, tb,
            "structure.to_body.origin_m",
            hint="structure.to_body.origin_m is the body coordinates of the model's origin")
    c = _centre_of_volume(xyz)
    if c is not None and abs(c[0]) > VOLUME_OFFSET * L:
        o = np.asarray((m.data["structure"].get("to_body") or {}).get("origin_m", (0, 0, 0)),
                       float)
        fix = o - np.array([c[0], 0.0, 0.0])
        raise InputError(
            f"the centre of volume of the mode exports' mesh is at x = {c[0]:.4g} m in the "
            f"body frame, {abs(c[0]) / L:.3g} of the hull's length from the body origin "
            f"(tolerance {VOLUME_OFFSET:g}); expected the body origin at the centre of volume "
            "(docs/dataset_format.md, Frames)", m.path, tb, "structure.to_body.origin_m",
            hint=f"structure.to_body.origin_m = {[round(float(v), 4) for v in fix]} puts it "
                 "there (the body coordinates of the model's origin), or check the positions' "
                 "frame")
