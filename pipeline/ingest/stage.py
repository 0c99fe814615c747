"""The ingest stage: a dataset folder -> tidy SI Parquet tables.

Outputs (``data/processed/<dataset>/ingest/``):

- ``conditions.parquet``: one row per FSI flight condition (id, V, alpha, beta,
  source file, its hash, rows kept, restarts, the report's title and how its
  header was decoded: ``utf-8``, ``cp1252`` or ``latin-1``).
- ``coefficient_histories.parquet``: long table (condition, V, alpha, beta,
  step, time, coefficient, value); each column's ``scale`` applied, and the
  moment coefficients transferred from ``aero.reference.moment_center_m`` (the
  point Fluent took them about, body frame) to the body origin.
- ``monitor_histories.parquet``: long table (condition, V, alpha, beta, step,
  time, point, displacement).
- ``mode_shapes.parquet``: (node, mode, x, y, z, ux, uy, uz), body frame, SI;
  shapes mass-normalised in kg (units kg^-1/2).
- ``modes.parquet``: (mode, label, kind, order, direction, frequency_hz,
  omega_rad_s, gamma_x, gamma_y, gamma_z, gamma_rx, gamma_ry, gamma_rz).
- ``vehicle.json``: the vehicle (mass, inertia, added mass, propellers, thrust
  and vectoring limits, atmosphere, aerodynamic reference, monitors, mass model)
  in SI, the one source every later stage reads (pipeline.vehicle).

Angles in rad, speeds in m/s, time in s, lengths in m. Every table records the
source units, the hashes of the raw files and the dataset hash in its Parquet
schema metadata. All inputs are parsed and checked before anything is written,
so bad input leaves no artifact. Beyond the parsers' checks: each report row's
time step agrees with ``aero.time_step_s`` when the manifest gives it, no
manifest column is a report's step or time column, every mode-shape export
is the component its ``files`` key says (by the header's axis and the file
name's ``_x``/``_y``/``_z``), two components share one export file only when it
is zero at every node, and no mode's exports are all another mode's (one
content in two exports is otherwise a note: an axisymmetric hull's degenerate
pair). The modal files are checked against each other and the manifest
(:mod:`.modal_checks`), and the campaign's angles for radians (:mod:`.campaign`).
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError, quote
from ..io import file_sha256, provenance, tree_sha256, write_parquet
from ..manifest import Manifest, _dotted, load_manifest
from ..safety import read_regular
from ..vehicle import VEHICLE_FILE, Vehicle, vehicle_from_manifest, write_vehicle
from .campaign import check_angle_units
from .fluent import ReportFile, parse_report
from .mechanical import (
    PARTICIPATION_COLUMNS,
    parse_deformation,
    parse_frequencies,
    parse_participation,
)
from .modal_checks import check_elastic, check_mesh_frame, check_tables_agree

log = logging.getLogger(__name__)

TABLES = ("conditions", "coefficient_histories", "monitor_histories", "mode_shapes", "modes")
"""The Parquet tables of the stage (beside them, ``vehicle.json``)."""
COEFFICIENTS = ("cx", "cy", "cz", "cl", "cm", "cn")
LENGTH = {"m": 1.0, "mm": 1e-3, "cm": 1e-2}
MASS = {"kg": 1.0, "t": 1e3, "g": 1e-3}


PARTS = ("vehicle", "aero", "structure")
"""The parts of a dataset ingest can read on their own (one workflow job each)."""
PART_TABLES = {"vehicle": (), "aero": ("conditions", "coefficient_histories",
                                       "monitor_histories"),
               "structure": ("mode_shapes", "modes")}
"""The Parquet tables of each part (``vehicle`` writes ``vehicle.json``)."""
MANIFEST_KEY = "manifest.yaml"


@dataclass(frozen=True)
class IngestResult:
    """The ingest tables in memory (before they are written); the tables of a part that
    was not read are None."""

    conditions: pd.DataFrame | None
    coefficient_histories: pd.DataFrame | None
    monitor_histories: pd.DataFrame | None
    mode_shapes: pd.DataFrame | None
    modes: pd.DataFrame | None
    vehicle: Vehicle
    hashes: dict
    """SHA-256 of the raw files read, by manifest-relative name."""
    units: dict
    parts: tuple[str, ...] = PARTS
    dataset_sha256: str = ""
    """Hash of every file the manifest references (``tree_sha256``)."""

    @property
    def aero_files(self) -> set[str]:
        """The raw files (manifest-relative names) of the aerodynamic part."""
        if self.conditions is None:
            return set()
        return set(self.conditions["file"]) | (set(self.conditions["monitor_file"]) - {""})

    def tables(self) -> dict[str, pd.DataFrame]:
        return {t: getattr(self, t) for t in TABLES if getattr(self, t) is not None}


DT_RTOL = 1e-3
"""Relative tolerance of a report row's time step against ``aero.time_step_s``."""
TIME_RTOL = 2e-6
"""Slack relative to the flow time itself: Fluent may hold the flow time in single
precision (``20.24100076293945`` for 20.241) and older monitor files print 6 digits."""
GRID_RTOL = 1e-5
"""Slack relative to the flow time when a time-only file (the older monitor format,
``%.5e``: 6 significant digits) is put on the time-step grid."""


def _steps_and_times(rep: ReportFile, dt: float | None, path: Path,
                     dt_where: str = "aero.time_step_s") -> tuple[np.ndarray, ...]:
    """Step numbers and flow times (s) of a report's kept rows.

    A missing column is derived from the other with ``aero.time_step_s``. When both
    are there and the manifest gives the time step, each row's time step must agree
    with it (to ``DT_RTOL``); a time-only file must lie on the time-step grid, one row
    per step. ``dt_where`` names the manifest entry for the messages.
    """
    steps, times = rep.steps, rep.times
    if steps is None and times is None:
        raise InputError("neither a step column ('Time Step'/'Iteration') nor a time column "
                         "('flow-time'); expected at least one", path, 3 if not rep.legacy else 2)
    tcol = rep.time_column
    if steps is None:
        if dt is None:
            raise InputError("no step column and no aero.time_step_s in the manifest to derive "
                             "steps from the flow time", path, 2)
        rel = times - times[0]
        k = np.round(rel / dt)
        off = np.abs(rel - k * dt) > 0.01 * dt + GRID_RTOL * np.abs(times)
        if off.any():
            i = int(np.flatnonzero(off)[0])
            raise InputError(f"{tcol} {times[i]:.9g} is {rel[i] / dt:.3f} time steps after the "
                             f"first row's {times[0]:.9g}; expected whole time steps of "
                             f"{dt_where}", path, int(rep.lines[i]), tcol,
                             hint="correct aero.time_step_s, or export the step column too")
        same = np.flatnonzero(np.diff(k) <= 0)
        if same.size:
            i = int(same[0]) + 1
            raise InputError(f"{tcol} {times[i]:.9g} and {times[i - 1]:.9g} (line "
                             f"{rep.lines[i - 1]}) fall on one time step of {dt_where}; "
                             "expected one row per time step", path, int(rep.lines[i]), tcol,
                             hint="correct aero.time_step_s: the file's time step is smaller")
        steps = np.round(times[0] / dt) + k
    if times is None:
        if dt is None:
            raise InputError("no flow-time column and no aero.time_step_s in the manifest",
                             path, 3)
        times = steps * dt
    if steps.size < 2:
        raise InputError(f"only {steps.size} data row(s); a history needs at least 2", path)
    big = np.flatnonzero(~(np.abs(steps) <= 2.0**53) | (steps != np.round(steps)))
    if big.size:  # not a whole step number an int64 holds exactly
        k = int(big[0])
        raise InputError(f"step {steps[k]:g} is not a whole step number (below 2^53)", path,
                         int(rep.lines[k]), rep.step_column or rep.time_column)
    if rep.steps is not None and rep.times is not None and dt is not None:
        ds, dtime = np.diff(steps), np.diff(times)
        rtol = GRID_RTOL if rep.legacy else TIME_RTOL  # the older format prints 6 digits
        slack = DT_RTOL * ds * dt + rtol * np.maximum(np.abs(times[1:]), np.abs(times[:-1]))
        bad = np.flatnonzero(np.abs(dtime - ds * dt) > slack)
        if bad.size:
            i = int(bad[0]) + 1
            raise InputError(f"{tcol} advances by {dtime[i - 1]:.9g} s from step "
                             f"{steps[i - 1]:g} (line {rep.lines[i - 1]}) to step {steps[i]:g}, "
                             f"{ds[i - 1] * dt:.9g} s at {dt_where} (within "
                             f"{DT_RTOL:.1%}); expected the manifest's time step", path,
                             int(rep.lines[i]), tcol,
                             hint="correct aero.time_step_s, or leave it out if the run used "
                                  "adaptive time stepping")
    return steps.astype(np.int64), times


def _same_run(rep: ReportFile, steps: np.ndarray, times: np.ndarray, mrep: ReportFile,
              msteps: np.ndarray, mtimes: np.ndarray) -> None:
    """A condition's monitor file comes from the run of its report file: at the steps
    both hold, the flow times agree (to half a time step)."""
    common, ia, ib = np.intersect1d(steps, msteps, return_indices=True)
    if common.size == 0 or steps.size < 2:
        return
    step_dt = float(np.median(np.diff(times) / np.diff(steps)))
    rtol = GRID_RTOL if rep.legacy or mrep.legacy else TIME_RTOL
    off = np.abs(mtimes[ib] - times[ia]) > 0.5 * step_dt + rtol * np.abs(times[ia])
    if off.any():
        k = int(np.flatnonzero(off)[0])
        raise InputError(f"step {common[k]} is at {mrep.time_column or 'flow-time'} "
                         f"{mtimes[ib[k]]:.9g} here but at {times[ia[k]]:.9g} in "
                         f"{rep.path.name} (line {rep.lines[ia[k]]}); expected the monitor "
                         "file of the same run as the condition's report file", mrep.path,
                         int(mrep.lines[ib[k]]), mrep.time_column or mrep.step_column,
                         hint="a monitor file from another run (or condition)? correct the "
                              "manifest's monitor_file")


def _not_the_clock(rep: ReportFile, wanted: list[tuple[tuple, str]], m: Manifest) -> None:
    """Refuse a manifest column that is the report's step or time column (a coefficient
    mapped to ``flow-time`` would pass every other check)."""
    clock = {rep.step_column, rep.time_column} - {None}
    for key, col in wanted:
        if col in clock:
            raise InputError(f"{_dotted(key)} = {quote(col)} is the step or time column of "
                             f"{rep.path.name}; expected a report definition's column", m.path,
                             m.line(key), _dotted(key),
                             hint=f"columns there: {rep.columns}")


def _long_table(parts: list[dict], cat_cols: dict[str, list[str]]) -> pd.DataFrame:
    """Concatenate per-condition column arrays into one long table (categoricals by code).

    The parts are emptied as their columns are joined, and the table takes the joined
    arrays without a copy: the long table (8 columns, a row per step and coefficient)
    is held about once, not three times (issue 19: memory bounded by the input).
    """
    cols = {}
    for key in list(parts[0]):
        cols[key] = np.concatenate([p.pop(key) for p in parts])
    return pd.DataFrame({k: (pd.Categorical.from_codes(v, categories=cat_cols[k])
                             if k in cat_cols else v) for k, v in cols.items()}, copy=False)


def read_histories(m: Manifest) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame, dict]:
    """Parse every condition's coefficient and monitor file."""
    check_angle_units(m)
    aero = m.data["aero"]
    dt = aero.get("time_step_s")
    coefs = aero["coefficients"]
    monitors = m.data.get("monitors", [])
    cond_ids = [c["id"] for c in aero["conditions"]]
    point_names = [p["name"] for p in monitors]
    cond_rows, hist, mon = [], [], []
    hashes: dict[str, str] = {}
    ref = aero["reference"]
    moment_center = np.asarray(ref.get("moment_center_m", (0.0, 0.0, 0.0)), float)[:, None]
    l_ref = float(ref["length_m"])
    dt_where = ("aero.time_step_s" if dt is None else
                f"aero.time_step_s = {dt:g} s ({m.path.name} line "
                f"{m.line(('aero', 'time_step_s'))})")
    for i, c in enumerate(aero["conditions"]):
        path = m.resolve(c["file"], ("aero", "conditions", i, "file"))
        rep = parse_report(path)
        steps, times = _steps_and_times(rep, dt, path, dt_where)
        _not_the_clock(rep, [(("aero", "coefficients", n, "column"), coefs[n]["column"])
                             for n in COEFFICIENTS], m)
        alpha, beta = np.deg2rad(c["alpha_deg"]), np.deg2rad(c["beta_deg"])
        hashes[c["file"]] = file_sha256(path)
        n = steps.size
        k = len(COEFFICIENTS)
        vals = [rep.column(coefs[name]["column"]) * float(coefs[name].get("scale", 1.0))
                for name in COEFFICIENTS]
        if moment_center.any():  # moments about the body origin: C_M,o = C_M,c + c x C_F / l
            vals[3:] = list(np.asarray(vals[3:]) + np.cross(moment_center, np.asarray(
                vals[:3]), axis=0) / l_ref)
        hist.append({"condition": np.full(n * k, i, dtype=np.int32),
                     "V": np.full(n * k, float(c["V_m_s"])), "alpha": np.full(n * k, alpha),
                     "beta": np.full(n * k, beta), "step": np.tile(steps, k),
                     "time": np.tile(times, k),
                     "coefficient": np.repeat(np.arange(k, dtype=np.int32), n),
                     "value": np.concatenate(vals)})
        row = {"condition": c["id"], "V": float(c["V_m_s"]), "alpha": alpha, "beta": beta,
               "alpha_deg": float(c["alpha_deg"]), "beta_deg": float(c["beta_deg"]),
               "file": c["file"], "sha256": hashes[c["file"]], "n_rows": n,
               "first_step": int(steps[0]), "last_step": int(steps[-1]),
               "restarts": len(rep.restarts), "legacy_format": rep.legacy,
               "monitor_file": c.get("monitor_file", ""), "title": rep.title,
               "header_encoding": rep.header_encoding}
        cond_rows.append(row)
        if "monitor_file" in c:
            mpath = m.resolve(c["monitor_file"], ("aero", "conditions", i, "monitor_file"))
            mrep = parse_report(mpath)
            msteps, mtimes = _steps_and_times(mrep, dt, mpath, dt_where)
            _not_the_clock(mrep, [(("monitors", j, "column"), p["column"])
                                  for j, p in enumerate(monitors)], m)
            _same_run(rep, steps, times, mrep, msteps, mtimes)
            hashes[c["monitor_file"]] = file_sha256(mpath)
            if not monitors:
                raise InputError("condition has a monitor_file but the manifest lists no "
                                 "monitors", m.path, m.line(("aero", "conditions", i)),
                                 "monitors")
            n, k = msteps.size, len(monitors)
            mon.append({"condition": np.full(n * k, i, dtype=np.int32),
                        "V": np.full(n * k, float(c["V_m_s"])), "alpha": np.full(n * k, alpha),
                        "beta": np.full(n * k, beta), "step": np.tile(msteps, k),
                        "time": np.tile(mtimes, k),
                        "point": np.repeat(np.arange(k, dtype=np.int32), n),
                        "displacement": np.concatenate([mrep.column(
                            p["column"], hint="fix the column name in the manifest's monitors")
                                                        for p in monitors])})
    cond = pd.DataFrame(cond_rows)
    hist_df = _long_table(hist, {"condition": cond_ids, "coefficient": list(COEFFICIENTS)})
    if mon:
        mon_df = _long_table(mon, {"condition": cond_ids, "point": point_names})
    else:
        mon_df = pd.DataFrame({
            "condition": pd.Categorical([], categories=cond_ids), "V": [], "alpha": [],
            "beta": [], "step": np.array([], dtype=np.int64), "time": [],
            "point": pd.Categorical([], categories=point_names), "displacement": []})
    return cond, hist_df, mon_df, hashes


def _to_body(m: Manifest) -> tuple[np.ndarray, np.ndarray]:
    tb = m.data["structure"].get("to_body", {})
    R = np.asarray(tb.get("rotation", np.eye(3)), dtype=float)
    o = np.asarray(tb.get("origin_m", np.zeros(3)), dtype=float)
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise InputError("structure.to_body.rotation is not a proper rotation matrix "
                         "(orthonormal, det +1)", m.path, m.line(("structure", "to_body")),
                         "structure.to_body.rotation")
    return R, o


PARTICIPATION_ABOUT = ("model_origin", "body_origin")
"""Where the rotational participation factors of ``structure.participation_file`` may be
taken about (``structure.participation_about``): the model's origin (MAPDL's, the default)
or already the body origin."""


def participation_about(m: Manifest) -> str:
    """``structure.participation_about`` of the manifest (default ``model_origin``)."""
    return str(m.data["structure"].get("participation_about", PARTICIPATION_ABOUT[0]))


def read_modes(m: Manifest) -> tuple[pd.DataFrame, pd.DataFrame, dict, dict]:
    """Parse the modal results (text exports or ``.rst``) into SI body-frame tables."""
    st = m.data["structure"]
    units = st.get("units", {})
    Ls, Ms = LENGTH[units.get("length", "m")], MASS[units.get("mass", "kg")]
    R, origin = _to_body(m)
    about = participation_about(m)
    hashes: dict[str, str] = {}
    src_units: dict[str, object] = {"solver": {"length": units.get("length", "m"),
                                               "mass": units.get("mass", "kg")}}
    if "rst_file" in st:
        from .mapdl import read_rst
        path = m.resolve(st["rst_file"], ("structure", "rst_file"))
        rst = read_rst(path)
        hashes[st["rst_file"]] = file_sha256(path)
        entries = st.get("modes") or [{"mode": k + 1} for k in range(rst.frequency_hz.size)]
        node, xyz = rst.node, rst.xyz * Ls
        shapes, freq_of = [], {}
        for i, e in enumerate(entries):
            k = e["mode"] - 1
            if k >= rst.frequency_hz.size:
                raise InputError(f"mode {e['mode']} requested but {path.name} holds "
                                 f"{rst.frequency_hz.size} modes", m.path,
                                 m.line(("structure", "modes", i)), "structure.modes")
            shapes.append(rst.shapes[k] / np.sqrt(Ms))
            freq_of[e["mode"]] = float(rst.frequency_hz[k])
        shapes = np.asarray(shapes)
        src_units["rst"] = "solver units"
        check_elastic(entries if st.get("modes") else [], freq_of, m, path)
        frame_source, frame_unit = path, None
    else:
        entries = st["modes"]
        node = xyz = None
        ref_file = None
        shape_list = []
        seen: dict[str, tuple[tuple, str]] = {}  # content hash -> (manifest key, file)
        by_path: dict[Path, tuple[tuple, str]] = {}  # resolved file -> (manifest key, file)
        hashes_of: list[dict[str, str]] = []  # per mode: direction -> content hash
        notes: list[str] = []
        for i, e in enumerate(entries):
            comp = {}
            mode_hashes: dict[str, str] = {}
            if not np.allclose(R, np.eye(3)) and set(e["files"]) != {"x", "y", "z"}:
                raise InputError(f"mode {e['mode']}: with a rotated structure.to_body all three "
                                 "directions x, y, z must be exported", m.path,
                                 m.line(("structure", "modes", i, "files")))
            for d, rel in e["files"].items():
                key = ("structure", "modes", i, "files", d)
                path = m.resolve(rel, key)
                _file_name_axis(rel, d, key, m)
                ex = parse_deformation(path, d, _dotted(key))
                hashes[rel] = h = file_sha256(path)
                src_units[rel] = ex.source_units
                if ex.header_encoding != "utf-8":
                    src_units.setdefault("header_encodings", {})[rel] = ex.header_encoding
                nonzero = bool(np.any(ex.value != 0))
                same = by_path.get(path)
                if same is not None and nonzero:
                    # one file for two components: the same entry written twice (a slip);
                    # only harmless when the deformation is zero at every node
                    k0, rel0 = same
                    raise InputError(f"{_dotted(key)} = {quote(rel)} is the same file as "
                                     f"{_dotted(k0)} = {quote(rel0)} (line {m.line(k0)}, SHA-256 "
                                     f"{h[:12]}...): two mode-shape components would be one "
                                     "export; expected an export per mode and direction",
                                     m.path, m.line(key), _dotted(key),
                                     hint="correct the copy-paste slip in one of the two "
                                          "entries; one file serves several components only "
                                          "when the deformation is zero at every node")
                by_path.setdefault(path, (key, rel))
                if h in seen and nonzero:
                    # two exports with one content: an axisymmetric hull's degenerate pair
                    # (mode 1's z is mode 2's y: Mechanical's header names no axis) is right
                    # data; a note, not a refusal (issue 26)
                    k0, rel0 = seen[h]
                    notes.append(f"{_dotted(key)} = {quote(rel)} has the content of "
                                 f"{_dotted(k0)} = {quote(rel0)} (SHA-256 {h[:12]}...)")
                seen.setdefault(h, (key, rel))
                mode_hashes[d] = h
                if node is None:
                    order = np.argsort(ex.node, kind="stable")
                    node, xyz, ref_file = ex.node[order], ex.xyz[order], path
                    scale = np.max(np.ptp(xyz, axis=0)) or 1.0
                    frame_source = path
                    frame_unit = next((u for k, u in (ex.source_units or {}).items()
                                       if str(k).lower().startswith("x loc")), None)
                else:
                    order = _align(ex.node, node, path, ref_file)
                    if not np.allclose(ex.xyz[order], xyz, rtol=0, atol=1e-4 * scale):
                        bad = int(np.flatnonzero(~np.isclose(ex.xyz[order], xyz, rtol=0,
                                                             atol=1e-4 * scale).all(1))[0])
                        raise InputError(f"node {node[bad]} is at {ex.xyz[order][bad]} here but "
                                         f"at {xyz[bad]} in {ref_file.name}; the exports must "
                                         "come from one mesh", path,
                                         line=_node_line(path, int(node[bad])),
                                         column="Node Number")
                # ex.value is value * L(header); phi_SI = value * L(header) / L(solver) / sqrt(M)
                comp[d] = ex.value[order] / Ls / np.sqrt(Ms)
            _whole_mode_copy(mode_hashes, hashes_of, i, e, m)
            hashes_of.append(mode_hashes)
            arr = np.zeros((node.size, 3))
            for j, d in enumerate("xyz"):
                if d in comp:
                    arr[:, j] = comp[d]
            shape_list.append(arr)
        shapes = np.asarray(shape_list)
        freq_path = m.resolve(st["frequencies_file"], ("structure", "frequencies_file"))
        fdf = parse_frequencies(freq_path)
        hashes[st["frequencies_file"]] = file_sha256(freq_path)
        freq_of = dict(zip(fdf["mode"], fdf["frequency_hz"]))
        for i, e in enumerate(entries):
            if e["mode"] not in freq_of:
                raise InputError(f"mode {e['mode']} is not in {freq_path.name} (modes there: "
                                 f"{sorted(freq_of)})", m.path, m.line(("structure", "modes", i)),
                                 "structure.modes")
        check_elastic(entries, freq_of, m, freq_path, dict(zip(fdf["mode"], fdf["line"])))
    if "rst_file" not in st and notes:
        src_units["shared_exports"] = notes
        log.warning("%d mode-shape export(s) with another export's content (accepted: a "
                    "degenerate pair of an axisymmetric hull gives them): %s", len(notes),
                    "; ".join(notes[:5]))
    xyz_body = xyz @ R.T + origin
    check_mesh_frame(xyz_body, m, frame_source, frame_unit)
    shapes_body = shapes @ R.T
    gam = {c: np.full(len(entries), np.nan) for c in PARTICIPATION_COLUMNS}
    if "participation_file" in st:
        ppath = m.resolve(st["participation_file"], ("structure", "participation_file"))
        praw = parse_participation(ppath)
        if "frequencies_file" in st and m.resolve(st["frequencies_file"]) != ppath:
            check_tables_agree(fdf, praw, freq_path, ppath)
        pdf = praw.set_index("mode")
        hashes[st["participation_file"]] = file_sha256(ppath)
        for i, e in enumerate(entries):
            if e["mode"] not in pdf.index:
                raise InputError(f"mode {e['mode']} is not in {ppath.name}", m.path,
                                 m.line(("structure", "modes", i)), "structure.modes")
            row = pdf.loc[e["mode"]]
            # Gamma_t = sum m phi, Gamma_r = sum m x cross phi, in model axes; MAPDL takes
            # Gamma_r about the model's origin. In the body frame (x_b = R x + o,
            # phi_b = R phi): Gamma_t,b = R Gamma_t, Gamma_r,b = R Gamma_r + o cross
            # (R Gamma_t); factors already about the body origin are only rotated
            t = R @ np.array([row["X"], row["Y"], row["Z"]]) * np.sqrt(Ms)
            r = R @ np.array([row["ROTX"], row["ROTY"], row["ROTZ"]]) * np.sqrt(Ms) * Ls
            if about == "model_origin":
                r = r + np.cross(origin, t)
            for c, v in zip(PARTICIPATION_COLUMNS, [*t, *r]):
                gam[c][i] = v
    n, k = node.size, len(entries)
    shapes_df = pd.DataFrame({
        "node": np.tile(node, k), "mode": np.repeat([e["mode"] for e in entries], n),
        "x": np.tile(xyz_body[:, 0], k), "y": np.tile(xyz_body[:, 1], k),
        "z": np.tile(xyz_body[:, 2], k),
        "ux": shapes_body[:, :, 0].ravel(), "uy": shapes_body[:, :, 1].ravel(),
        "uz": shapes_body[:, :, 2].ravel()})
    modes_df = pd.DataFrame({
        "mode": [e["mode"] for e in entries],
        "label": [e.get("label", f"mode {e['mode']}") for e in entries],
        "kind": [e.get("kind", "other") for e in entries],
        "order": [int(e.get("order", 0)) for e in entries],
        "direction": [e.get("direction", "none") for e in entries],
        "frequency_hz": [freq_of[e["mode"]] for e in entries]})
    modes_df["omega_rad_s"] = 2 * np.pi * modes_df["frequency_hz"]
    for c, name in zip(PARTICIPATION_COLUMNS, ("gamma_x", "gamma_y", "gamma_z", "gamma_rx",
                                               "gamma_ry", "gamma_rz")):
        modes_df[name] = gam[c]
    return shapes_df, modes_df, hashes, src_units


def _whole_mode_copy(mode_hashes: dict[str, str], earlier: list[dict[str, str]], i: int,
                     e: dict, m: Manifest) -> None:
    """Refuse a mode whose every export has the content of another mode's, direction by
    direction: one mode's files given for another (or one mode exported twice under two
    numbers), the one sharing that is evidence of a copy mistake (issue 26). Sharing
    between single exports is accepted (see the note in :func:`read_modes`)."""
    for k, other in enumerate(earlier):
        if other and other == mode_hashes:
            key, first = ("structure", "modes", i, "files"), ("structure", "modes", k, "files")
            raise InputError(
                f"{_dotted(key)}: every export of mode {e['mode']} ({', '.join(sorted(other))}) "
                f"has the content of mode {m.data['structure']['modes'][k]['mode']}'s "
                f"(line {m.line(first)}, {_dotted(first)}): one mode's exports would be "
                "another's; expected each mode's own exports", m.path, m.line(key),
                _dotted(key), hint="correct the copy-paste slip (the files of another mode, "
                                   "or one mode exported under two numbers)")


_NAME_AXIS = re.compile(r"(?:^|[_\-\s.])(?:u|d)?([xyz])$", re.IGNORECASE)


def _file_name_axis(rel: str, d: str, key: tuple, m: Manifest) -> None:
    """Refuse ``files.y: mode_01_x.txt``: a file whose name ends in another axis (``_x``,
    ``-ux``, ``_dz``) than the manifest key it is given under (a copy-paste slip)."""
    hit = _NAME_AXIS.search(Path(rel.replace("\\", "/")).stem)
    if hit and hit.group(1).lower() != d:
        raise InputError(f"{_dotted(key)} = {quote(rel)}: the file is named as the "
                         f"{hit.group(1).upper()} component but given as {d.upper()}; expected "
                         f"the {d.upper()} export under files.{d}", m.path, m.line(key),
                         _dotted(key), hint=f"correct the entry; if the file does hold the "
                                            f"{d.upper()} component, rename it")


def _align(nodes: np.ndarray, ref: np.ndarray, path: Path, ref_path: Path) -> np.ndarray:
    """Index that reorders ``nodes`` onto ``ref``; InputError if the node sets differ."""
    order = np.argsort(nodes, kind="stable")
    s = nodes[order]
    if s.size != ref.size or not np.array_equal(s, ref):
        extra = np.setdiff1d(nodes, ref)
        missing = np.setdiff1d(ref, nodes)
        raise InputError(f"node set differs from {ref_path.name}: {nodes.size} nodes here vs "
                         f"{ref.size}; {missing.size} missing (e.g. {missing[:3].tolist()}), "
                         f"{extra.size} extra (e.g. {extra[:3].tolist()})", path,
                         line=_node_line(path, int(extra[0])) if extra.size else None,
                         column="Node Number",
                         hint="export every mode and direction on the same mesh")
    return order


def _node_line(path: Path, node: int) -> int | None:
    """1-based line of the row of ``node`` in a Mechanical export (for messages); the file
    is read as every export is (a regular file within its size limit), and searched as
    bytes, not split into lines."""
    raw = read_regular(path, "Mechanical text export", "export_bytes")
    start = raw.find(b"\n") + 1  # not the header
    hit = re.compile(rb"(?m)^[ ]*" + str(node).encode() + rb"[ ]*(?:[\t,]|\r?$)").search(raw,
                                                                                        start)
    return None if hit is None else raw.count(b"\n", 0, hit.start()) + 1


def dataset_hashes(m: Manifest) -> dict[str, str]:
    """SHA-256 of every file the manifest references, keyed by its manifest-relative name
    (and ``manifest.yaml``): what ``dataset_sha256`` hashes, whichever part is ingested."""
    return {MANIFEST_KEY: file_sha256(m.path),
            **{k: file_sha256(p) for k, p in m.referenced().items()}}


def ingest(raw_dir: str | Path, parts: tuple[str, ...] | list[str] = PARTS) -> IngestResult:
    """Parse and check a dataset folder (the ``parts`` asked for); nothing is written.

    Parameters
    ----------
    raw_dir : path
        ``data/raw/<dataset>/`` with its ``manifest.yaml``.
    parts : subset of ("vehicle", "aero", "structure")
        ``vehicle``: the manifest's vehicle (``vehicle.json``); ``aero``: the Fluent
        reports and monitor files (conditions, coefficient and monitor histories);
        ``structure``: the Mechanical exports (mode shapes, modes). The workflow runs
        them as three jobs, so that a changed Fluent file reruns only what depends on
        the aerodynamics (issue 16 §5). The manifest is read and validated by each.
    """
    parts = tuple(parts)
    unknown = sorted(set(parts) - set(PARTS))
    if unknown or not parts:
        raise ValueError(f"ingest parts {unknown or '(none)'}; expected some of {PARTS}")
    m = load_manifest(raw_dir)
    vehicle = vehicle_from_manifest(m)
    cond = hist = mon = shapes = modes = None
    hashes = {MANIFEST_KEY: file_sha256(m.path)}
    src_units: dict = {}
    if "aero" in parts:
        cond, hist, mon, h1 = read_histories(m)
        hashes.update(h1)
    if "structure" in parts:
        shapes, modes, h2, src_units = read_modes(m)
        hashes.update(h2)
    units = {"V": "m/s", "alpha": "rad", "beta": "rad", "time": "s", "value": "1",
             "displacement": "m", "x": "m", "y": "m", "z": "m", "ux": "kg^-1/2 (m per unit "
             "modal coordinate of a kg-mass-normalised mode)", "frequency_hz": "Hz",
             "omega_rad_s": "rad/s", "gamma_x": "kg^0.5", "gamma_rx": "kg^0.5 m",
             "source": src_units}
    if "structure" in parts:
        units["participation_about"] = participation_about(m)
    everything = hashes if set(parts) == set(PARTS) else dataset_hashes(m)
    return IngestResult(cond, hist, mon, shapes, modes, vehicle, hashes, units, parts,
                        tree_sha256(everything))


def write_ingest(result: IngestResult, out_dir: str | Path, dataset: str,
                 raw_dir: str | Path | None = None) -> dict[str, Path]:
    """Write the ingested parts atomically under ``out_dir`` (the stage folder).

    Each artifact's record lists, as ``inputs``, the raw files its part read (the
    manifest and the Fluent files for the aerodynamic tables, the manifest and the
    Mechanical files for the structural ones, the manifest for ``vehicle.json``), and
    as ``dataset_sha256`` the hash of every file the manifest references. With
    ``raw_dir`` (the dataset folder) the record also holds where each raw file is,
    relative to ``out_dir`` (``python -m pipeline provenance``).
    """
    from ..provenance import input_record

    out_dir = Path(out_dir)

    def meta(part: str) -> dict:
        keys = [MANIFEST_KEY] + [k for k in result.hashes
                                 if k != MANIFEST_KEY and _part_of(k, result) == part]
        hashes = {k: result.hashes[k] for k in keys}
        where = ({"inputs": hashes} if raw_dir is None else
                 input_record({k: Path(raw_dir) / k.replace("\\", "/") for k in hashes},
                              out_dir, hashes))
        return provenance("ingest", **where, dataset=dataset,
                          dataset_sha256=result.dataset_sha256, options={}, part=part,
                          units=result.units)

    out: dict[str, Path] = {}
    for part in result.parts:
        if part == "vehicle":
            out["vehicle"] = write_vehicle(result.vehicle, out_dir / VEHICLE_FILE,
                                           meta("vehicle"))
            continue
        pm = meta(part)
        for name in PART_TABLES[part]:
            out[name] = write_parquet(getattr(result, name), out_dir / f"{name}.parquet", pm)
    return out


def _part_of(key: str, result: IngestResult) -> str:
    """The part a raw file (by manifest-relative name) was read for."""
    return "aero" if key in result.aero_files else "structure"


def run(raw_dir: str | Path, out_dir: str | Path,
        parts: tuple[str, ...] | list[str] = PARTS) -> dict[str, Path]:
    """Ingest ``parts`` of the dataset in ``raw_dir`` into ``out_dir`` (the stage entry
    point; the workflow's ingest_vehicle, ingest_aero and ingest_structure jobs)."""
    res = ingest(raw_dir, parts)
    return write_ingest(res, out_dir, Path(raw_dir).name, raw_dir)
