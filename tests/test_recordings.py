"""Rerun recordings, read back with Rerun's own reader (issue 6 §1).

The recording of a short real SEC case (ingest, fit and sim of the reference
dataset in a temporary folder) is read with :class:`rerun.chunk.RrdReader`; the
entity paths, row counts and time range are checked against the simulation
artifact, and the geometry by physics: the undeformed hull is the surface nodes,
the deformation is linear in the modal coordinates and the exaggeration, the
pose puts the body x axis along the reference heading, the arrows are as long
as the thrust and point along the vectoring angle.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
import xarray as xr
from scipy.spatial.transform import Rotation

from pipeline.config import load_config
from pipeline.errors import ConfigError, InputError
from pipeline.fit.stage import run_aero, run_modal
from pipeline.ingest.stage import run as run_ingest
from pipeline.io import write_netcdf
from pipeline.manifest import load_manifest
from pipeline.options import (
    AeroOptions,
    CaseOptions,
    ModalBasisOptions,
    RecordingOptions,
    SteadyOptions,
)
from pipeline.recordings import write_recording
from pipeline.sim.simulate import simulate
from pipeline.vehicle import Propeller, load_vehicle

from conftest import REPO

REF = REPO / "data" / "raw" / "reference"
DURATION_S = 30.0


@pytest.fixture(scope="session")
def recording(tmp_path_factory):
    """Ingest, fit and a 30 s SEC case of the reference dataset, and its recording.

    Built once per session (test_viewer.py imports this fixture; the second
    module finds the artifacts already under the session's base temp folder).
    """
    root = tmp_path_factory.getbasetemp() / "recordings_fixture"
    sim_nc = root / "sim" / "sec.nc"
    if not sim_nc.exists():
        run_ingest(REF, root / "ingest")
        run_modal(root / "ingest", root / "fit", ModalBasisOptions())
        run_aero(root / "ingest", root / "fit", SteadyOptions(),
                 AeroOptions(cv_methods=("linear",)), dataset_dir=REF)
        with xr.open_dataset(root / "fit" / "aero_table.nc") as t, \
                xr.open_dataset(root / "fit" / "modal_basis.nc") as b:
            table, basis = t.load(), b.load()
        ds = simulate(load_vehicle(root / "ingest"), table, basis,
                      CaseOptions.from_dict({"controller": "sec", "duration_s": DURATION_S,
                                             # the paper's plant: the arrows drop y
                                             "thrust_model": "paper", "mount_shapes": "axis"}),
                      name="sec").to_xarray()
        write_netcdf(ds, sim_nc, {"stage": "test"})
    # the full-rate, unrounded file: every sample, values as computed (the defaults' smaller
    # file is checked against it in test_default_file_is_the_full_one_within_its_precision)
    opts = RecordingOptions(max_vertices=300, series_rate_hz=None, quantize=False)
    out = root / "recordings" / "sec.rrd"
    summary = write_recording(sim_nc, root / "fit" / "modal_basis.nc",
                              root / "ingest" / "mode_shapes.parquet", root / "ingest", out,
                              opts)
    with xr.open_dataset(sim_nc) as s, xr.open_dataset(root / "fit" / "modal_basis.nc") as b:
        sim, basis = s.load(), b.load()
    return {"root": root, "sim_nc": sim_nc, "summary": summary, "sim": sim, "basis": basis,
            "options": opts, "chunks": read_chunks(out)}


def read_chunks(path: Path) -> dict[str, list]:
    """Entity path -> its chunks, read with Rerun's own reader."""
    from rerun.chunk import RrdReader

    out: dict[str, list] = {}
    for c in RrdReader(path).stream().to_chunks():
        out.setdefault(c.entity_path, []).append(c)
    return out


def timed(chunks: dict, entity: str) -> pa.Table:
    """The timed rows of one entity, all its chunks, sorted by sim_time."""
    tabs = [pa.Table.from_batches([c.to_record_batch()]) for c in chunks[entity]
            if not c.is_static]
    assert tabs, f"{entity}: no timed data"
    t = pa.concat_tables(tabs, promote_options="default")
    return t.sort_by("sim_time")


def static(chunks: dict, entity: str, column: str):
    for c in chunks[entity]:
        rb = c.to_record_batch()
        if c.is_static and column in rb.schema.names:
            return rb.column(column)[0].as_py()
    raise AssertionError(f"{entity}: no static {column}")


def seconds(col) -> np.ndarray:
    return col.cast(pa.int64()).to_numpy() / 1e9


def vec3(col, row: int) -> np.ndarray:
    return np.asarray(col[row].as_py(), float).reshape(-1, 3)


def vals(col, row: int) -> np.ndarray:
    return np.asarray(col[row].as_py(), float)


def test_entities_rows_and_time_range_match_the_simulation(recording):
    ch, sim, s = recording["chunks"], recording["sim"], recording["summary"]
    n = sim.sizes["time"]
    t_sim = sim["time"].values
    expected = {
        "/world", "/world/body", "/world/body/hull", "/world/body/hull_undeformed",
        "/world/body/elastic_axis_undeformed",
        "/world/body/thrust", "/world/body/outriggers", "/world/trajectory",
        "/world/reference_trajectory", "/info",
        "/timeseries/position", "/timeseries/attitude", "/timeseries/modal",
        "/timeseries/thrust/f/applied", "/timeseries/thrust/f/limit_min",
        "/timeseries/thrust/f/limit_max", "/timeseries/thrust/mu/applied",
        "/timeseries/thrust/mu/limit_min", "/timeseries/thrust/mu/limit_max",
        "/timeseries/observer/force", "/timeseries/observer/moment",
        "/timeseries/observer/modal", "/timeseries/mount_displacement/x",
        "/timeseries/mount_displacement/y", "/timeseries/mount_displacement/z"}
    assert expected <= set(ch), sorted(expected - set(ch))
    # every full-rate entity has one row per simulation sample, on sim_time, same range
    for e in ("/world/body", "/timeseries/position", "/timeseries/modal",
              "/timeseries/thrust/f/applied", "/timeseries/observer/force",
              "/timeseries/mount_displacement/z"):
        tab = timed(ch, e)
        assert tab.num_rows == n, e
        np.testing.assert_allclose(seconds(tab["sim_time"]), t_sim, atol=1e-9, err_msg=e)
    # the 3-D scene at 10 Hz: every 10th sample of the 100 Hz run, first and last included
    for e in ("/world/body/hull", "/world/body/thrust"):
        tm = seconds(timed(ch, e)["sim_time"])
        assert tm[0] == pytest.approx(t_sim[0]) and tm[-1] == pytest.approx(t_sim[-1])
        assert len(tm) == s.n_mesh_frames == int(round(DURATION_S * 10)) + 1
        np.testing.assert_allclose(np.diff(tm), 0.1, atol=1e-9)
    # the values are the simulation's, in its units (q as is, angles in degrees)
    modal = timed(ch, "/timeseries/modal")["Scalars:scalars"]
    q = np.array([vals(modal, i) for i in range(0, n, 500)])
    np.testing.assert_allclose(q, sim["q"].values[::500], rtol=1e-12)
    att = timed(ch, "/timeseries/attitude")["Scalars:scalars"]
    k = n - 1
    np.testing.assert_allclose(vals(att, k)[0::2],
                               np.degrees(sim["X"].values[k, 3:6]), rtol=1e-9)
    lim = timed(ch, "/timeseries/thrust/f/limit_max")["Scalars:scalars"]
    assert [vals(lim, i)[0] for i in range(2)] == [500.0, 500.0]
    # the exaggeration is stated in the file
    assert float(static(ch, "/world/body/hull", "exaggeration")[0]) == 20.0
    from rerun.chunk import RrdReader

    (entry,) = RrdReader(s.path).recordings()
    assert entry.recording_id == "reference/sec"
    info = json.loads(str(static(ch, "/__properties/pipeline", "info")[0]))
    assert info["exaggeration"] == 20.0 and info["mesh_vertices"] == s.n_vertices == 300


def _nodal(shapes: pd.DataFrame, nodes: np.ndarray, basis: xr.Dataset):
    """Positions and coordinate shapes at the given nodes, straight from the table."""
    xyz = shapes[shapes["mode"] == shapes["mode"].min()].set_index("node").loc[nodes,
                                                                               ["x", "y", "z"]]
    phi = []
    for m, comp in zip(basis["source_mode"].values, basis["component"].values):
        u = shapes[shapes["mode"] == int(m)].set_index("node").loc[nodes, ["ux", "uy", "uz"]]
        u = u.to_numpy().copy()
        keep = ["xyz".index(c) for c in str(comp)]
        mask = np.zeros(3, bool)
        mask[keep] = True
        u[:, ~mask] = 0.0
        phi.append(u)
    return xyz.to_numpy(), np.array(phi)


def test_mesh_is_the_surface_deformed_by_the_modes(recording):
    ch, sim, basis = recording["chunks"], recording["sim"], recording["basis"]
    ex = recording["options"].exaggeration
    shapes = pd.read_parquet(recording["root"] / "ingest" / "mode_shapes.parquet")
    nodes = np.asarray(static(ch, "/world/body/hull", "node_id"))
    assert len(nodes) == 300 and len(set(nodes)) == 300
    xyz, phi = _nodal(shapes, nodes, basis)
    tri = np.asarray(static(ch, "/world/body/hull", "Mesh3D:triangle_indices")).reshape(-1, 3)
    # a closed surface: every edge shared by exactly two triangles; Euler: V - E + F = 2
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    _, cnt = np.unique(e, axis=0, return_counts=True)
    assert (cnt == 2).all()
    assert len(np.unique(tri)) - len(cnt) + len(tri) == 2
    # outward: the enclosed volume by the divergence theorem is positive and close to the
    # full mesh's (coarser polyhedron inside the convex hull of all nodes)
    a, b, c = xyz[tri[:, 0]], xyz[tri[:, 1]], xyz[tri[:, 2]]
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
    assert 0.9 * float(basis.attrs["hull_volume_mesh_m3"]) < vol <= float(
        basis.attrs["hull_volume_mesh_m3"]) * 1.001
    hull = timed(ch, "/world/body/hull")
    t_mesh = seconds(hull["sim_time"])
    # on-track start: undeformed, so the first frame is exactly the surface nodes
    assert np.all(sim["q"].values[0] == 0.0)
    np.testing.assert_allclose(vec3(hull["Mesh3D:vertex_positions"], 0), xyz, atol=1e-5)
    # later: nodes + exaggeration x sum_j q_j phi_j (body axes), linear in q
    qs = sim["q"].interp(time=t_mesh).values
    late = [len(t_mesh) // 2, len(t_mesh) - 1]
    for k in late:
        want = xyz + ex * np.einsum("j,jna->na", qs[k], phi)
        np.testing.assert_allclose(vec3(hull["Mesh3D:vertex_positions"], k), want, atol=2e-5)
    assert np.abs(qs[late[-1]]).max() > 0.01  # the check above saw a real deformation
    # colours by true |u|, blue (small) to red (large): in the frame of the largest
    # displacement the most displaced vertex is red, the least displaced one blue
    u = np.linalg.norm(np.einsum("kj,jna->kna", qs, phi), axis=2)
    k = int(np.argmax(u.max(axis=1)))
    col = np.asarray(hull["Mesh3D:vertex_colors"][k].as_py(), dtype=np.uint64)
    rgb = np.stack([(col >> 24) & 0xFF, (col >> 16) & 0xFF, (col >> 8) & 0xFF], 1).astype(int)
    hi, lo = rgb[np.argmax(u[k])], rgb[np.argmin(u[k])]
    assert hi[0] > 1.5 * max(hi[1], hi[2]), hi
    assert lo[2] > lo[0], lo


def test_pose_puts_the_body_on_the_reference_heading(recording):
    ch, sim = recording["chunks"], recording["sim"]
    body = timed(ch, "/world/body")
    quat = vals(body["Transform3D:quaternion"], 0).ravel()  # Rerun: x y z w
    p0 = vals(body["Transform3D:translation"], 0).ravel()
    # MODEL.md §4: on the reference at t = 0: position (5, 7, 0), heading atan2(4, 3)
    np.testing.assert_allclose(p0, [5.0, 7.0, 0.0], atol=1e-9)
    x_world = Rotation.from_quat(quat).apply([1.0, 0.0, 0.0])  # scalar-last, as Rerun
    np.testing.assert_allclose(x_world, [0.6, 0.8, 0.0], atol=1e-9)
    z_world = Rotation.from_quat(quat).apply([0.0, 0.0, 1.0])
    np.testing.assert_allclose(z_world, [0.0, 0.0, 1.0], atol=1e-9)  # body z down = NED down
    # later samples: the logged pose is the simulation's, quaternion reordered
    k = sim.sizes["time"] - 1
    wxyz = sim["quaternion"].values[k]
    np.testing.assert_allclose(vals(body["Transform3D:quaternion"], k).ravel(),
                               [wxyz[1], wxyz[2], wxyz[3], wxyz[0]], atol=1e-6)
    np.testing.assert_allclose(vals(body["Transform3D:translation"], k).ravel(),
                               sim["position"].values[k], rtol=1e-6, atol=1e-4)


def test_thrust_arrows_scale_with_f_and_point_along_mu(recording):
    ch, sim = recording["chunks"], recording["sim"]
    opts = recording["options"]
    m = load_manifest(REF)
    r = np.array([p["position_m"] for p in m.data["vehicle"]["propellers"]])
    ar = timed(ch, "/world/body/thrust")
    tm = seconds(ar["sim_time"])
    idx = np.searchsorted(sim["time"].values, tm - 1e-9)
    f, mu = sim["f"].values[idx], sim["mu"].values[idx]
    d = sim["mount_displacement"].values[idx]
    checked = 0
    for k in range(0, len(tm), 7):
        v = vec3(ar["Arrows3D:vectors"], k)
        o = vec3(ar["Arrows3D:origins"], k)
        # length = f x scale (the mount slope changes it by 1 - cos(eps) < 1e-5 here)
        np.testing.assert_allclose(np.linalg.norm(v, axis=1), opts.arrow_m_per_N * f[k],
                                   rtol=1e-4, atol=1e-5)
        on = f[k] > 1.0
        np.testing.assert_allclose(np.arctan2(v[on, 2], v[on, 0]), mu[k][on], atol=1e-3)
        assert np.all(np.abs(v[:, 1]) < 1e-9)  # the paper's thrust model drops the y component
        # at the deformed mounts, with the stated exaggeration
        np.testing.assert_allclose(o, r + opts.exaggeration * d[k], atol=1e-4)
        checked += int(on.sum())
    assert checked > 20


def test_exaggeration_scales_only_the_drawing(recording, tmp_path):
    root, s = recording["root"], recording["summary"]
    out = tmp_path / "x5.rrd"
    write_recording(recording["sim_nc"], root / "fit" / "modal_basis.nc",
                    root / "ingest" / "mode_shapes.parquet", root / "ingest", out,
                    RecordingOptions(max_vertices=300, exaggeration=5.0, series_rate_hz=None,
                                     quantize=False))
    ch5 = read_chunks(out)
    h20, h5 = timed(recording["chunks"], "/world/body/hull"), timed(ch5, "/world/body/hull")
    k = h20.num_rows - 1
    v0 = vec3(h20["Mesh3D:vertex_positions"], 0)
    np.testing.assert_allclose(vec3(h5["Mesh3D:vertex_positions"], k) - v0,
                               (vec3(h20["Mesh3D:vertex_positions"], k) - v0) * 5.0 / 20.0,
                               atol=2e-5)
    # the true-scale time series do not change
    a = timed(recording["chunks"], "/timeseries/mount_displacement/z")["Scalars:scalars"]
    b = timed(ch5, "/timeseries/mount_displacement/z")["Scalars:scalars"]
    assert a[k * 10].as_py() == b[k * 10].as_py()
    assert s.exaggeration == 20.0


def test_mounts_limits_and_name_come_from_the_vehicle(recording, tmp_path):
    """write_recording takes the typed Vehicle: another name, moved mounts and other thrust
    limits change the recording accordingly."""
    root = recording["root"]
    v = load_vehicle(root / "ingest")
    shift = np.array([0.0, 0.0, 0.5])
    other = dataclasses.replace(
        v, name="other",
        propellers=tuple(Propeller(p.name, tuple(np.add(p.position_m, shift)))
                         for p in v.propellers),
        thrust_limits=dataclasses.replace(v.thrust_limits, f_max_N=350.0,
                                          mu_min_rad=-math.pi / 2))
    out = tmp_path / "other.rrd"
    write_recording(recording["sim_nc"], root / "fit" / "modal_basis.nc",
                    root / "ingest" / "mode_shapes.parquet", other, out,
                    RecordingOptions(max_vertices=50, mesh_rate_hz=1.0))
    ch = read_chunks(out)
    from rerun.chunk import RrdReader

    (entry,) = RrdReader(out).recordings()
    assert entry.recording_id == "other/sec"
    info = json.loads(str(static(ch, "/__properties/pipeline", "info")[0]))
    assert info["dataset"] == "other"
    lim = timed(ch, "/timeseries/thrust/f/limit_max")["Scalars:scalars"]
    assert [vals(lim, i)[0] for i in range(2)] == [350.0, 350.0]
    lim = timed(ch, "/timeseries/thrust/mu/limit_min")["Scalars:scalars"]
    assert [vals(lim, i)[0] for i in range(2)] == [-90.0, -90.0]
    # thrust arrows start at the (moved) mounts plus the drawn deformation
    ar = timed(ch, "/world/body/thrust")
    sim = recording["sim"]
    k = ar.num_rows - 1
    idx = np.searchsorted(sim["time"].values, seconds(ar["sim_time"])[k] - 1e-9)
    d = sim["mount_displacement"].values[idx]
    want = v.propeller_positions() + shift + RecordingOptions().exaggeration * d
    np.testing.assert_allclose(vec3(ar["Arrows3D:origins"], k), want, atol=1e-4)


def test_bad_inputs_fail_clearly_and_write_nothing(recording, tmp_path):
    root = recording["root"]
    bad = tmp_path / "bad.nc"
    recording["sim"].drop_vars("q").to_netcdf(bad, engine="h5netcdf")
    out = tmp_path / "out" / "bad.rrd"
    with pytest.raises(InputError, match=r"bad\.nc.*missing variable\(s\) \['q'\]"):
        write_recording(bad, root / "fit" / "modal_basis.nc",
                        root / "ingest" / "mode_shapes.parquet", root / "ingest", out)
    other = recording["sim"].assign_coords(mode=["a", "b", "c", "d"])
    other.to_netcdf(bad2 := tmp_path / "other.nc", engine="h5netcdf")
    with pytest.raises(InputError, match=r"modal coordinates \['a', 'b', 'c', 'd'\]"):
        write_recording(bad2, root / "fit" / "modal_basis.nc",
                        root / "ingest" / "mode_shapes.parquet", root / "ingest", out)
    assert not out.exists() and not any((tmp_path / "out").glob("*"))
    with pytest.raises(ConfigError, match="exaggeration"):
        RecordingOptions(exaggeration=0.0)
    with pytest.raises(ConfigError, match="unknown recordings option"):
        RecordingOptions.from_dict({"exageration": 3})


def test_cli_and_config(recording, tmp_path):
    from pipeline.__main__ import main

    root = recording["root"]
    out = tmp_path / "cli.rrd"
    args = ["recordings", "--ingest-dir", str(root / "ingest"),
            "--fit-dir", str(root / "fit"), "--sim", str(recording["sim_nc"]),
            "--options", json.dumps({"max_vertices": 50, "mesh_rate_hz": 1.0}),
            "--out", str(out)]
    assert main(args) == 0
    hull = timed(read_chunks(out), "/world/body/hull")
    assert hull.num_rows == int(DURATION_S) + 1
    assert len(vec3(hull["Mesh3D:vertex_positions"], 0)) == 50
    args[args.index("--sim") + 1] = str(tmp_path / "missing.nc")
    assert main(args) == 2 and not (tmp_path / "missing.rrd").exists()
    # config.yaml's recordings section is valid and gives the defaults
    cfg = load_config(REPO / "config.yaml")
    assert RecordingOptions.from_dict(cfg["recordings"]) == RecordingOptions()
    assert math.isclose(RecordingOptions().mesh_rate_hz, 10.0)


# --------------------------------------------------------------------------------------------
# the default (smaller) file, and the comparison recording (issue 27)

PLANT = {"duration_s": DURATION_S, "thrust_model": "paper", "mount_shapes": "axis"}
COMPARED = {"ttc": {"controller": "ttc", **PLANT},
            "sec_lqr": {"controller": "lqr", "allocation": "constrained",
                        "feedforward": "keep_restoring", **PLANT}}


def test_minmax_decimate_keeps_every_extreme_in_order():
    from pipeline.recordings.recording import minmax_decimate

    dt = 0.01
    t = np.arange(3001) * dt
    # a 2.8 Hz modal oscillation under 50 Hz switching of a saturating thrust
    y = np.column_stack([np.sin(2 * np.pi * 2.8 * t), np.where(np.arange(t.size) % 2, 500.0, 0)])
    td, yd = minmax_decimate(t, y, 10)
    assert len(td) == 2 * 300 + 1  # two rows per 0.1 s bin, one for the last lone sample
    # each bin: its first sample's time and its middle one's; the min and the max of each
    # series in it, in the order they occurred
    for b in (0, 7, 151, 299):
        seg = y[10 * b: 10 * b + 10]
        assert td[2 * b] == t[10 * b] and td[2 * b + 1] == t[10 * b + 5]
        for j in range(2):
            lo, hi = seg[:, j].min(), seg[:, j].max()
            order = (lo, hi) if np.argmin(seg[:, j]) <= np.argmax(seg[:, j]) else (hi, lo)
            assert tuple(yd[2 * b: 2 * b + 2, j]) == order
    # what a min-max plot draws at any coarser zoom (5 bins per pixel column) is unchanged
    for j in range(2):
        full = y[:3000, j].reshape(-1, 50)
        dec = yd[:600, j].reshape(-1, 10)
        np.testing.assert_array_equal(dec.min(1), full.min(1))
        np.testing.assert_array_equal(dec.max(1), full.max(1))
    # the switching stays a 0-500 N band, the oscillation keeps its sign changes
    assert set(np.unique(yd[:, 1])) == {0.0, 500.0}
    assert np.sum(np.diff(np.sign(yd[:, 0])) != 0) >= 2 * 2.8 * 30 - 2
    # too narrow a bin changes nothing
    assert minmax_decimate(t, y, 2)[1] is y or np.array_equal(minmax_decimate(t, y, 2)[1], y)


def test_default_file_is_the_full_one_within_its_precision(recording, tmp_path):
    from pipeline.recordings.recording import SERIES_BITS, VERTEX_GRID_PER_LENGTH

    root, sim, full = recording["root"], recording["sim"], recording["chunks"]
    out = tmp_path / "default.rrd"
    s = write_recording(recording["sim_nc"], root / "fit" / "modal_basis.nc",
                        root / "ingest" / "mode_shapes.parquet", root / "ingest", out,
                        RecordingOptions())  # config.yaml's defaults: 300 vertices
    ch = read_chunks(out)
    n = sim.sizes["time"]
    # series: two rows per 0.1 s bin (10 samples), each bin's min and max in order, rounded
    # to at most 2^-16 of the series' largest magnitude
    modal = timed(ch, "/timeseries/modal")
    assert modal.num_rows == 2 * ((n - 1) // 10) + 1
    q = np.array([vals(modal["Scalars:scalars"], i) for i in range(modal.num_rows)])
    qs = sim["q"].values
    tol = np.abs(qs).max(axis=0) * 2.0 ** -SERIES_BITS
    for b in range(0, (n - 1) // 10):
        seg = qs[10 * b: 10 * b + 10]
        first = np.where(seg.argmin(0) <= seg.argmax(0), seg.min(0), seg.max(0))
        second = np.where(seg.argmin(0) <= seg.argmax(0), seg.max(0), seg.min(0))
        assert np.all(np.abs(q[2 * b] - first) <= tol), b
        assert np.all(np.abs(q[2 * b + 1] - second) <= tol), b
    # the pose with the 3-D scene, at 10 Hz, the simulation's
    body = timed(ch, "/world/body")
    assert body.num_rows == s.n_mesh_frames == int(DURATION_S * 10) + 1
    k = body.num_rows - 1
    np.testing.assert_allclose(vals(body["Transform3D:translation"], k).ravel(),
                               sim["position"].values[-1], rtol=1e-6, atol=1e-4)
    # hull vertices: the full file's, on a power-of-two grid of at most length / 2048
    h, hf = timed(ch, "/world/body/hull"), timed(full, "/world/body/hull")
    v0 = vec3(hf["Mesh3D:vertex_positions"], 0)
    grid = 2.0 ** np.floor(np.log2(np.ptp(v0[:, 0]) / VERTEX_GRID_PER_LENGTH))
    assert grid <= np.ptp(v0[:, 0]) / 2048
    for k in (0, h.num_rows // 2, h.num_rows - 1):
        a, b = vec3(h["Mesh3D:vertex_positions"], k), vec3(hf["Mesh3D:vertex_positions"], k)
        assert np.abs(a - b).max() <= grid / 2 + 1e-5
        np.testing.assert_array_equal(a / grid, np.round(a / grid))
    # the same colours (true |u|, unrounded)
    assert h["Mesh3D:vertex_colors"][k].as_py() == hf["Mesh3D:vertex_colors"][k].as_py()
    # and a much smaller file
    assert s.size_bytes * 3 < recording["summary"].size_bytes, (s.size_bytes,
                                                                recording["summary"].size_bytes)


@pytest.fixture(scope="session")
def compared(recording):
    """TTC and the LQR case beside the fixture's SEC (30 s each, the same plant), and their
    comparison recording with the default options."""
    from pipeline.recordings import write_comparison

    root = recording["root"]
    with xr.open_dataset(root / "fit" / "aero_table.nc") as t:
        table = t.load()
    for name, case in COMPARED.items():
        nc = root / "sim" / f"{name}.nc"
        if not nc.exists():
            ds = simulate(load_vehicle(root / "ingest"), table, recording["basis"],
                          CaseOptions.from_dict(case), name=name).to_xarray()
            write_netcdf(ds, nc, {"stage": "test"})
    names = ["ttc", "sec", "sec_lqr"]
    out = root / "recordings" / "comparison.rrd"
    res = write_comparison({n: root / "sim" / f"{n}.nc" for n in names},
                           root / "fit" / "modal_basis.nc",
                           root / "ingest" / "mode_shapes.parquet", root / "ingest", out,
                           RecordingOptions())
    return {"names": names, "result": res, "chunks": read_chunks(out), "path": out}


def test_comparison_puts_the_cases_side_by_side_on_one_timeline(recording, compared, tmp_path):
    from rerun.chunk import RrdReader

    root, ch, names = recording["root"], compared["chunks"], compared["names"]
    (entry,) = RrdReader(compared["path"]).recordings()
    assert entry.recording_id == "reference/comparison"
    sims = {n: xr.open_dataset(root / "sim" / f"{n}.nc").load() for n in names}
    scales = []
    for n in names:
        # each case under its own prefix, the whole run on the one sim_time timeline
        hull = timed(ch, f"/{n}/world/body/hull")
        tm = seconds(hull["sim_time"])
        assert len(tm) == int(DURATION_S * 10) + 1 and tm[-1] == pytest.approx(DURATION_S)
        # the case's own motion: its pose at the end is its simulation's
        body = timed(ch, f"/{n}/world/body")
        np.testing.assert_allclose(vals(body["Transform3D:translation"], body.num_rows - 1)
                                   .ravel(), sims[n]["position"].values[-1], rtol=1e-6,
                                   atol=1e-4)
        own = write_recording(root / "sim" / f"{n}.nc", root / "fit" / "modal_basis.nc",
                              root / "ingest" / "mode_shapes.parquet", root / "ingest",
                              tmp_path / f"{n}.rrd", RecordingOptions())
        scales.append(own.color_max_m)
        # overlaid series: one entity per quantity and case, named by the case; the
        # position error's largest value is the simulation's |p - p_ref|
        pe = timed(ch, f"/timeseries/position_error/{n}")
        e = np.linalg.norm(sims[n]["X"].values[:, :3] - sims[n]["X_ref"].values[:, :3], axis=1)
        got = np.array([vals(pe["Scalars:scalars"], i)[0] for i in range(pe.num_rows)])
        assert got.max() == pytest.approx(e.max(), rel=2.0 ** -15)
        assert static(ch, f"/timeseries/position_error/{n}", "SeriesLines:names") == [n]
        for key in ("pitch", "modal/q1y", "thrust_total", "mount_displacement"):
            assert f"/timeseries/{key}/{n}" in ch, key
    # the controllers differ: their position errors are not the same series
    assert len({round(float(timed(ch, f"/timeseries/position_error/{n}")
                            ["Scalars:scalars"][-1].as_py()[0]), 6) for n in names}) == 3
    # one colour scale for the three hull views: the largest of the cases' own
    for n in names:
        assert float(static(ch, f"/{n}/world/body/hull", "color_max_m")[0]) == \
            pytest.approx(max(scales), rel=1e-12)


def test_comparison_cases_are_checked_against_the_dataset(recording, compared, tmp_path):
    from pipeline.__main__ import main
    from pipeline.config import dataset_config
    from pipeline.recordings.stage import comparison_of

    cfg = dataset_config(load_config(REPO / "config.yaml"), "skyship_b")
    assert comparison_of(cfg, "skyship_b") == ("ttc", "sec", "sec_lqr", "sec_robust", "sec_mpc")
    bad = {**cfg, "recordings": {"comparison": ["ttc", "sec_pitch", "sec"]}}
    with pytest.raises(ConfigError, match=r"skyship_b.*\['sec_pitch'\].*does not run"):
        comparison_of(bad, "skyship_b")
    with pytest.raises(ConfigError, match="comparison"):
        RecordingOptions(comparison="ttc")
    # not set: the default cases the dataset runs, none unless two do (no error)
    unset = {**cfg, "recordings": {}}
    assert comparison_of({**unset, "run_cases": ["sec", "sec_lqr", "open_loop_low"]},
                         "skyship_b") == ("sec", "sec_lqr")
    assert comparison_of({**unset, "run_cases": ["sec", "open_loop_low"]}, "skyship_b") == ()
    root = recording["root"]
    out = tmp_path / "cmp" / "comparison.rrd"
    args = ["recordings-comparison", "--ingest-dir", str(root / "ingest"),
            "--fit-dir", str(root / "fit"), "--sim-dir", str(root / "sim"),
            "--case", "ttc", "--case", "sec", "--options", json.dumps({"max_vertices": 50}),
            "--out", str(out)]
    assert main(args) == 0 and out.is_file()
    assert {"/ttc/world/body/hull", "/sec/world/body/hull"} <= set(read_chunks(out))
    out.unlink()
    assert main(args[:-4] + ["--case", "missing_case", *args[-4:]]) == 2  # no sim file
    assert not out.exists() and not any(out.parent.glob("*"))
