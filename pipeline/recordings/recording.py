"""One Rerun recording (``.rrd``) of one simulated case (issue 6 §1).

:func:`write_recording` turns a simulation artifact (``sim/<case>.nc``), the
modal basis (``fit/modal_basis.nc``), ingest's nodal mode shapes
(``ingest/mode_shapes.parquet``) and the vehicle (``ingest/vehicle.json``) into a file that
``rerun <file>`` opens in a ready layout. What is in it (entity paths, units,
exaggeration, colours) is documented in ``docs/recordings.md``.

Frames: ``/world`` is the inertial frame of the simulation, x north, y east,
z down (Rerun view coordinates FRD); ``/world/body`` carries the body pose
(translation = inertial position, rotation = the attitude quaternion, body to
inertial), and everything under it is in body axes (x forward, y starboard,
z down, origin at the centre of volume).

The hull mesh is a decimated copy of the dataset's surface mesh: at most
``max_vertices`` surface nodes, picked by farthest-point sampling (so they
cover the surface evenly), triangulated once with their convex hull
(:class:`scipy.spatial.ConvexHull`). A convex hull bridges every concave
feature (fins, gondola, a waisted hull); on a body of revolution it is the
surface itself. The shapes are sampled at the chosen nodes exactly (no
interpolation). Vertex positions are ``x_node + exaggeration * Phi(node) q(t)``
at ``mesh_rate_hz``; vertex colours show the true (not exaggerated)
displacement magnitude on a fixed scale for the whole run.

Bulk data go through ``send_columns`` (one call per entity), never one log call
per step; the recording uses its own :class:`rerun.RecordingStream` (not the
global one) with the wall-clock log time disabled.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import rerun as rr
import rerun.blueprint as rrb
import xarray as xr
from scipy.spatial import ConvexHull, QhullError

from .. import __version__
from ..errors import InputError
from ..io import atomic_path, file_sha256
from ..options import RecordingOptions
from ..vehicle import Vehicle, load_vehicle

log = logging.getLogger(__name__)

TIMELINE = "sim_time"
APPLICATION_ID = "airship_servoelastic"
AXES = ("x", "y", "z")
POSITION_NAMES = ("north", "east", "down")
ATTITUDE_NAMES = ("roll", "pitch", "yaw")
SIM_VARIABLES = ("position", "quaternion", "q", "X", "X_ref", "f", "mu", "saturated",
                 "D", "fault_theory", "mount_displacement")
FORCE_ROWS = ("Fx", "Fy", "Fz")
MOMENT_ROWS = ("L", "M", "N")

# size (docs/recordings.md, "Size"): with ``quantize`` the drawn vertex positions are rounded
# to a power-of-two grid of at most the hull length / 2048, the time series to a
# power-of-two step of at most 2^-16 of each series' largest magnitude
VERTEX_GRID_PER_LENGTH = 2048
SERIES_BITS = 16

# colours (RGBA)
C_ACTUAL = (31, 119, 180, 255)
C_REFERENCE = (150, 150, 150, 255)
C_LIMIT = (214, 39, 40, 255)
C_THRUST = (255, 140, 0, 255)
C_THRUST_SAT = (214, 39, 40, 255)
C_TRAJ = (31, 119, 180, 255)
C_REF_TRAJ = (255, 255, 255, 255)
C_AXIS0 = (120, 120, 120, 255)
C_D = (44, 160, 44, 255)
C_FAULT = (148, 103, 189, 255)
C_PROP = [(31, 119, 180, 255), (255, 127, 14, 255), (44, 160, 44, 255),
          (214, 39, 40, 255), (148, 103, 189, 255), (140, 86, 75, 255)]
C_XYZ = [(214, 39, 40, 255), (44, 160, 44, 255), (31, 119, 180, 255)]


@dataclass
class RecordingSummary:
    """What was written (for logs, tests and the benchmark)."""

    path: Path
    n_samples: int
    n_mesh_frames: int
    n_vertices: int
    n_triangles: int
    n_surface_nodes: int
    t_start: float
    t_end: float
    exaggeration: float
    mesh_rate_hz: float
    color_max_m: float
    write_time_s: float
    size_bytes: int
    nodes: np.ndarray = field(repr=False)


# --------------------------------------------------------------------------------------------
# geometry


def farthest_point_sample(xyz: np.ndarray, k: int) -> np.ndarray:
    """Indices of ``k`` points of ``xyz`` spread evenly (greedy farthest-point sampling).

    Deterministic: starts at the point of smallest x (ties: smallest index), so
    the nose/tail extremes are always kept. Returns all points when k >= n.
    """
    n = xyz.shape[0]
    if k >= n:
        return np.arange(n)
    idx = np.empty(k, dtype=np.int64)
    idx[0] = int(np.argmin(xyz[:, 0]))
    d2 = np.sum((xyz - xyz[idx[0]]) ** 2, axis=1)
    for i in range(1, k):
        j = int(np.argmax(d2))
        idx[i] = j
        np.minimum(d2, np.sum((xyz - xyz[j]) ** 2, axis=1), out=d2)
    return np.sort(idx)


def hull_triangles(xyz: np.ndarray, source: str) -> np.ndarray:
    """(t, 3) outward-oriented triangles of the convex hull of ``xyz``.

    Points strictly inside the hull belong to no triangle (they stay unused
    vertices); the caller reports how many.
    """
    try:
        h = ConvexHull(xyz)
    except QhullError as exc:
        raise InputError(f"cannot triangulate the surface nodes ({exc.args[0].splitlines()[0]});"
                         " expected a 3-D surface mesh, not a line or a plane", source) from exc
    tri = h.simplices.astype(np.int64)
    # orient each facet outward: qhull's facet normals point out of the hull
    a, b, c = xyz[tri[:, 0]], xyz[tri[:, 1]], xyz[tri[:, 2]]
    n = np.cross(b - a, c - a)
    flip = np.einsum("ij,ij->i", n, h.equations[:, :3]) < 0
    tri[flip] = tri[flip][:, [0, 2, 1]]
    return tri


def rainbow(v: np.ndarray) -> np.ndarray:
    """RGBA uint8 colours of values in [0, 1]: blue (0) to red (1), as ANSYS contours
    (matplotlib's turbo between 0.1 and 0.95)."""
    from matplotlib import colormaps

    lut = (colormaps["turbo"](np.linspace(0.1, 0.95, 256)) * 255).round().astype(np.uint8)
    i = np.clip((np.nan_to_num(v) * 255).round().astype(np.int64), 0, 255)
    return lut[i]


def vertex_normals(xyz: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(n, 3) unit normals: area-weighted mean of the adjacent (outward) face normals."""
    fn = np.cross(xyz[tri[:, 1]] - xyz[tri[:, 0]], xyz[tri[:, 2]] - xyz[tri[:, 0]])
    vn = np.zeros_like(xyz)
    for k in range(3):
        np.add.at(vn, tri[:, k], fn)
    norm = np.linalg.norm(vn, axis=1, keepdims=True)
    return vn / np.where(norm > 0, norm, 1.0)


def rotvec_matrices(theta: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices of rotation vectors theta (..., 3) (Rodrigues)."""
    a = np.linalg.norm(theta, axis=-1)[..., None, None]
    K = np.zeros(theta.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -theta[..., 2], theta[..., 1]
    K[..., 1, 0], K[..., 1, 2] = theta[..., 2], -theta[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -theta[..., 1], theta[..., 0]
    safe = np.where(a > 1e-12, a, 1.0)
    s = np.where(a > 1e-12, np.sin(a) / safe, 1.0)
    c = np.where(a > 1e-12, (1 - np.cos(a)) / safe**2, 0.5)
    return np.eye(3) + s * K + c * (K @ K)


def thrust_vectors(f: np.ndarray, mu: np.ndarray, slopes: np.ndarray, model: str) -> np.ndarray:
    """(n, p, 3) body-frame thrust force of each propeller as the plant applies it, N.

    T_i = [f cos mu, 0, f sin mu] in the mount's vectoring plane (MODEL.md §3);
    ``paper``: x scaled by cos(eps_i), y dropped (eps_i = lateral slope);
    ``full``: rotated by the mount rotation [0, -slope_z, slope_y].
    """
    tx, tz = f * np.cos(mu), f * np.sin(mu)
    if model == "paper":
        return np.stack([np.cos(slopes[..., 1]) * tx, np.zeros_like(tx), tz], axis=-1)
    if model == "full":
        R = rotvec_matrices(np.stack([np.zeros_like(tx), -slopes[..., 2], slopes[..., 1]],
                                     axis=-1))
        return R[..., :, 0] * tx[..., None] + R[..., :, 2] * tz[..., None]
    raise InputError(f"thrust_model = {model!r}; expected paper or full")


def minmax_decimate(t: np.ndarray, y: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Min-max decimation of the time series ``y`` (n, k) sampled at ``t`` (n).

    The samples are cut into bins of ``width`` consecutive samples (the last one may be
    shorter); each bin gives two rows, at its first sample's time and at its middle
    sample's: per series, its smallest and its largest value in the bin, in the order
    they occurred. So every extreme of every series is in the output exactly, and an
    oscillation slower than the bins is traced in its own order; what the viewer's min-max
    plot draws at any zoom coarser than a bin is unchanged. ``width`` < 3 returns the
    input (two rows per bin would not be fewer). NaN (a series' gap) propagates.
    """
    y = np.asarray(y, float)
    squeeze = y.ndim == 1
    y = y.reshape(len(t), -1)
    n, k = y.shape
    if width < 3 or n <= width:
        return t, (y[:, 0] if squeeze else y)
    nb = -(-n // width)
    pad = nb * width - n
    yp = np.concatenate([y, np.repeat(y[-1:], pad, axis=0)]) if pad else y
    yb = yp.reshape(nb, width, k)
    imin, imax = np.argmin(yb, axis=1), np.argmax(yb, axis=1)  # (nb, k), first NaN wins
    vmin = np.take_along_axis(yb, imin[:, None, :], axis=1)[:, 0]
    vmax = np.take_along_axis(yb, imax[:, None, :], axis=1)[:, 0]
    first = np.where(imin <= imax, vmin, vmax)
    second = np.where(imin <= imax, vmax, vmin)
    start = np.arange(nb) * width
    mid = np.minimum(start + width // 2, n - 1)
    tt = np.column_stack([t[start], t[mid]]).reshape(-1)
    yy = np.stack([first, second], axis=1).reshape(-1, k)
    if mid[-1] == start[-1]:  # a one-sample last bin: one row
        tt, yy = tt[:-1], yy[:-1]
    return tt, (yy[:, 0] if squeeze else yy)


def quantize_series(y: np.ndarray, bits: int) -> np.ndarray:
    """Each column of ``y`` rounded to a power-of-two step of at most 2^-bits of its largest
    finite magnitude (trailing mantissa bits zero: the file compresses them away)."""
    y = np.asarray(y, float)
    big = np.nanmax(np.where(np.isfinite(y), np.abs(y), np.nan), axis=0, initial=0.0) \
        if y.size else np.zeros(y.shape[1:])
    big = np.where(np.isfinite(big) & (big > 0), big, 1.0)
    step = np.exp2(np.floor(np.log2(big)) - bits)
    return np.round(y / step) * step


# --------------------------------------------------------------------------------------------
# inputs


def _need(ds: xr.Dataset, names, source: Path) -> None:
    missing = [n for n in names if n not in ds.variables]
    if missing:
        raise InputError(f"missing variable(s) {missing}; expected a simulation artifact "
                         "written by the sim stage", source)


def coordinate_shapes(basis: xr.Dataset, shapes: pd.DataFrame, source: str
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nodes, positions and per-coordinate nodal fields of the basis's coordinates.

    Returns node (n,), xyz (n, 3) m, phi (nq, n, 3) kg^-1/2: coordinate j is the
    nodal shape of Mechanical mode ``source_mode[j]``, keeping the components in
    ``component[j]`` (y/z for the paper's split, xyz for full shapes).
    """
    from ..fit.modal.shapes import nodal_shapes

    ns = nodal_shapes(shapes, source)
    src = [int(v) for v in basis["source_mode"].values]
    comp = [str(c) for c in basis["component"].values]
    phi = np.zeros((len(src), ns.xyz.shape[0], 3))
    modes = list(map(int, ns.modes))
    for j, (m, c) in enumerate(zip(src, comp)):
        if m not in modes:
            raise InputError(f"mode {m} (coordinate {basis['mode'].values[j]}) is not in the "
                             f"nodal shapes (modes {modes}); expected the mode shapes the "
                             "basis was fitted from", source)
        keep = [AXES.index(a) for a in c] if c != "xyz" else [0, 1, 2]
        phi[j][:, keep] = ns.u[modes.index(m)][:, keep]
    return ns.node, ns.xyz, phi


def _mount_indices(basis: xr.Dataset, names: list[str], source: Path) -> list[int]:
    pts = [str(p) for p in basis["point"].values]
    missing = [n for n in names if n not in pts]
    if missing:
        raise InputError(f"propeller mount(s) {missing} not among the basis's points {pts}",
                         source)
    return [pts.index(n) for n in names]


# --------------------------------------------------------------------------------------------
# the recording


def write_recording(sim_nc: str | Path, basis_nc: str | Path,
                    mode_shapes_parquet: str | Path, vehicle: Vehicle | str | Path,
                    out_rrd: str | Path, options: RecordingOptions | None = None
                    ) -> RecordingSummary:
    """Write the Rerun recording of one simulated case.

    Parameters
    ----------
    sim_nc : path
        ``sim/<case>.nc`` (sim stage).
    basis_nc : path
        ``fit/modal_basis.nc`` (which modes the sim's q are, shapes at the mounts).
    mode_shapes_parquet : path
        ``ingest/mode_shapes.parquet`` (surface nodes and nodal shapes).
    vehicle : Vehicle, or ``ingest/vehicle.json`` or the folder that holds it
        The vehicle (name, propeller mounts, thrust limits).
    out_rrd : path
        Target ``.rrd``, written atomically.
    options : RecordingOptions, optional

    Returns
    -------
    RecordingSummary
    """
    t0 = time.perf_counter()
    opts = options or RecordingOptions()
    c = load_case(sim_nc, basis_nc, mode_shapes_parquet, vehicle, opts)
    out_rrd = Path(out_rrd)
    rid = f"{c.vehicle.name}/{c.case}"
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=rid, send_properties=False)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    info = c.info(opts)
    with atomic_path(out_rrd) as tmp:
        rec.save(tmp, default_blueprint=blueprint(float(c.t[0]), float(c.t[-1]), c.v0))
        rec.send_property("pipeline", rr.AnyValues(info=json.dumps(info, sort_keys=True,
                                                                   default=str)))
        _log_static(rec, info, opts, c)
        _log_scene(rec, c, opts, c.cmax)
        _log_series(rec, c, opts)
        rec.flush()
        rec.disconnect()
    size = out_rrd.stat().st_size
    wt = time.perf_counter() - t0
    log.info("wrote %s: %d samples, %d mesh frames of %d vertices (%d triangles, %d unused), "
             "exaggeration %g, %.1f MB in %.2f s", out_rrd, c.n, len(c.km), c.v0.shape[0],
             c.tri.shape[0], c.unused, opts.exaggeration, size / 1e6, wt)
    return RecordingSummary(path=out_rrd, n_samples=c.n, n_mesh_frames=len(c.km),
                            n_vertices=int(c.v0.shape[0]), n_triangles=int(c.tri.shape[0]),
                            n_surface_nodes=int(c.xyz.shape[0]), t_start=float(c.t[0]),
                            t_end=float(c.t[-1]), exaggeration=opts.exaggeration,
                            mesh_rate_hz=c.mesh_rate_hz, color_max_m=c.cmax,
                            write_time_s=wt, size_bytes=size, nodes=c.node[c.sel])


@dataclass
class CaseData:
    """One simulated case, ready to log: its arrays (the finite prefix), the decimated hull
    and the 3-D scene's frames (:func:`load_case`)."""

    case: str
    vehicle: Vehicle
    sim: xr.Dataset
    basis: xr.Dataset
    inputs: tuple[Path, ...]
    n: int
    t: np.ndarray
    dt: float
    pos: np.ndarray
    quat: np.ndarray
    q: np.ndarray
    X: np.ndarray
    Xr: np.ndarray
    f: np.ndarray
    mu: np.ndarray
    sat: np.ndarray
    D: np.ndarray
    Ft: np.ndarray
    rows: list
    dm: np.ndarray
    model: str
    modes: list
    pnames: list
    lim: dict
    node: np.ndarray
    xyz: np.ndarray
    sel: np.ndarray
    v0: np.ndarray
    tri: np.ndarray
    unused: int
    stride: int
    km: np.ndarray
    u: np.ndarray
    umag: np.ndarray
    cmax: float
    st_x: np.ndarray
    F: np.ndarray
    origins: np.ndarray
    arms: np.ndarray

    @property
    def mesh_rate_hz(self) -> float:
        return 1.0 / (self.stride * self.dt)

    @property
    def vertex_quantum_m(self) -> float:
        """The grid the drawn vertex positions are rounded to (``quantize``): the largest
        power of two m not above the hull's length / 2048 (1/64 m on the 50 m hull)."""
        length = float(np.ptp(self.v0[:, 0])) or 1.0
        return float(2.0 ** math.floor(math.log2(length / VERTEX_GRID_PER_LENGTH)))

    def info(self, opts: RecordingOptions, cmax: float | None = None) -> dict:
        return {"case": self.case, "dataset": self.vehicle.name,
                "controller": self.sim.attrs.get("controller"),
                "status": self.sim.attrs.get("status"), "thrust_model": self.model,
                "exaggeration": opts.exaggeration, "mesh_rate_hz": self.mesh_rate_hz,
                "series_rate_hz": opts.series_rate_hz, "quantize": opts.quantize,
                "vertex_quantum_m": self.vertex_quantum_m if opts.quantize else 0.0,
                "mesh_vertices": int(self.v0.shape[0]), "mesh_triangles": int(self.tri.shape[0]),
                "surface_nodes": int(self.xyz.shape[0]),
                "color_max_m": self.cmax if cmax is None else cmax,
                "arrow_m_per_N": opts.arrow_m_per_N, "package_version": __version__,
                "options": asdict(opts),
                "inputs": {p.name: file_sha256(p) for p in self.inputs}}


def load_case(sim_nc: str | Path | xr.Dataset, basis_nc: str | Path,
              mode_shapes_parquet: str | Path, vehicle: Vehicle | str | Path,
              opts: RecordingOptions, *, basis: xr.Dataset | None = None,
              shapes: pd.DataFrame | None = None) -> CaseData:
    """Read and check one case's artifacts and compute what a recording of it shows.

    ``sim_nc`` may be the simulation's Dataset itself (the live view: a segment of a run
    in progress); ``basis`` and ``shapes``, when given, are the already read
    ``basis_nc`` and ``mode_shapes_parquet`` (named in messages)."""
    live = isinstance(sim_nc, xr.Dataset)
    basis_nc, shapes_pq = Path(basis_nc), Path(mode_shapes_parquet)
    if not isinstance(vehicle, Vehicle):
        vehicle = load_vehicle(vehicle)
    files = (basis_nc, shapes_pq) if live else (Path(sim_nc), basis_nc, shapes_pq)
    for p in files:
        if not p.is_file():
            raise InputError("file not found", p)
    if live:
        sim = sim_nc
        sim_nc = Path(f"<{sim.attrs.get('case', 'case')} in progress>")
    else:
        sim_nc = Path(sim_nc)
        with xr.open_dataset(sim_nc) as s:
            sim = s.load()
    if basis is None:
        with xr.open_dataset(basis_nc) as b:
            basis = b.load()
    _need(sim, SIM_VARIABLES, sim_nc)
    if shapes is None:
        shapes = pd.read_parquet(shapes_pq)

    # ---- simulation arrays (trimmed to the finite prefix: a diverged run stops there)
    t = sim["time"].values.astype(float)
    pos = sim["position"].transpose("time", "axis").values.astype(float)
    quat = sim["quaternion"].transpose("time", "quat").values.astype(float)  # w x y z
    q = sim["q"].transpose("time", "mode").values.astype(float)
    ok = np.isfinite(pos).all(1) & np.isfinite(quat).all(1) & np.isfinite(q).all(1)
    n = int(np.argmin(ok)) if not ok.all() else len(t)
    if n < 2:
        raise InputError("fewer than two finite samples; nothing to record", sim_nc)
    if n < len(t):
        log.warning("%s: non-finite state from t = %.3f s; recording the first %d samples",
                    sim_nc, t[n], n)
    sl = slice(0, n)
    t, pos, quat, q = t[sl], pos[sl], quat[sl], q[sl]
    dt = float(np.median(np.diff(t)))
    sim_modes = [str(m) for m in sim["mode"].values]
    basis_modes = [str(m) for m in basis["mode"].values]
    if sim_modes != basis_modes:
        raise InputError(f"the simulation's modal coordinates {sim_modes} differ from the "
                         f"basis's {basis_modes}; expected the basis the case was run with",
                         sim_nc)
    pnames = vehicle.propeller_names
    r_m = vehicle.propeller_positions()
    tl = vehicle.thrust_limits
    lim = {"f_min_N": tl.f_min_N, "f_max_N": tl.f_max_N,
           "mu_min_deg": math.degrees(tl.mu_min_rad), "mu_max_deg": math.degrees(tl.mu_max_rad)}
    X = sim["X"].transpose("time", "channel").values[sl].astype(float)
    Xr = sim["X_ref"].transpose("time", "channel").values[sl].astype(float)
    f = sim["f"].transpose("time", "propeller").values[sl].astype(float)
    mu = sim["mu"].transpose("time", "propeller").values[sl].astype(float)
    sat = sim["saturated"].transpose("time", "propeller").values[sl] > 0.5
    D = sim["D"].transpose("time", "wrench").values[sl].astype(float)
    Ft = sim["fault_theory"].transpose("time", "wrench").values[sl].astype(float)
    rows = [str(w) for w in sim["wrench"].values]
    dm = sim["mount_displacement"].transpose("time", "propeller", "axis").values[sl]
    model = str(sim.attrs.get("thrust_model", "paper"))
    case = str(sim.attrs.get("case", sim_nc.stem))

    # ---- hull mesh: decimated surface nodes, triangulated once
    node, xyz, phi = coordinate_shapes(basis, shapes, str(shapes_pq))
    sel = farthest_point_sample(xyz, int(opts.max_vertices))
    v0, phi_v = xyz[sel], phi[:, sel, :]
    tri = hull_triangles(v0, str(shapes_pq))
    unused = v0.shape[0] - len(np.unique(tri))

    stride = max(1, int(round(1.0 / (opts.mesh_rate_hz * dt))))
    km = np.arange(0, n, stride)
    if km[-1] != n - 1:
        km = np.append(km, n - 1)  # the last state is always shown
    u = (q[km] @ phi_v.reshape(phi_v.shape[0], -1)).reshape(len(km), -1, 3)  # true, m
    umag = np.linalg.norm(u, axis=2)
    # colour scale: the 95th percentile over the frames of each frame's largest |u| (one
    # outlier frame does not wash out the rest; larger values show in the top colour)
    cmax = float(np.percentile(umag.max(axis=1), 95)) if umag.size else 0.0
    cmax = cmax if cmax > 0 else max(float(umag.max()) if umag.size else 0.0, 1e-12)

    # elastic axis (stations) and mount kinematics from the basis
    st_x = basis["station_x"].values.astype(float)
    imount = _mount_indices(basis, pnames, basis_nc)
    slope_m = basis["slope_axis"].transpose("point", "axis", "mode").values[imount]
    slopes = np.einsum("paj,kj->kpa", slope_m, q[km])
    F = thrust_vectors(f[km], mu[km], slopes, model)
    origins = r_m[None] + opts.exaggeration * dm[km]
    # outriggers (static): from the hull axis at each mount's x to the undeformed mount.
    # Per-frame strips made `rerun rrd verify` take about 4 s per 300 s file (nested
    # line-strip lists verify slowly: the pipeline's 18 recordings took over a minute);
    # the thrust arrows already start at the deformed mounts.
    root = np.zeros_like(r_m)
    root[:, 0] = r_m[:, 0]
    arms = np.stack([root, r_m], axis=1).astype(np.float32)  # (p, 2, 3)
    return CaseData(case, vehicle, sim, basis, files, n, t, dt, pos,
                    quat, q, X, Xr, f, mu, sat, D, Ft, rows, dm, model, basis_modes, pnames,
                    lim, node, xyz, sel, v0, tri, unused, stride, km, u, umag, cmax, st_x, F,
                    origins, arms)


def _pose_rows(c: CaseData, opts: RecordingOptions) -> np.ndarray:
    """The samples the body pose is logged at: every one (full rate) or the 3-D scene's."""
    return np.arange(c.n) if opts.series_rate_hz is None else c.km


def _log_scene(rec, c: CaseData, opts: RecordingOptions, cmax: float, prefix: str = "",
               ) -> None:
    """The timed 3-D scene: body pose, hull mesh (coloured on the scale ``cmax``), thrust."""
    kp = _pose_rows(c, opts)
    rec.send_columns(f"{prefix}world/body", [rr.TimeColumn(TIMELINE, duration=c.t[kp])],
                     rr.Transform3D.columns(translation=c.pos[kp],
                                            quaternion=c.quat[kp][:, [1, 2, 3, 0]]))
    TM = [rr.TimeColumn(TIMELINE, duration=c.t[c.km])]
    verts = c.v0[None] + opts.exaggeration * c.u
    if opts.quantize:  # on a power-of-two grid: the file compresses the zero mantissa bits
        verts = np.round(verts / c.vertex_quantum_m) * c.vertex_quantum_m
    verts = verts.astype(np.float32)
    colors = rainbow(c.umag / cmax)
    rec.send_columns(f"{prefix}world/body/hull", TM, rr.Mesh3D.columns(
        vertex_positions=verts.reshape(-1, 3), vertex_colors=colors.reshape(-1, 4)
    ).partition([c.v0.shape[0]] * len(c.km)))
    # the deformed elastic axis is not sent per frame: a 101-point strip per 10 Hz frame
    # made `rerun rrd verify` take 25 s per file (nested lists verify slowly) for a line
    # the opaque hull hides; its straight, undeformed axis stays as a static reference
    rec.send_columns(f"{prefix}world/body/thrust", TM, rr.Arrows3D.columns(
        vectors=(c.F * opts.arrow_m_per_N).reshape(-1, 3).astype(np.float32),
        origins=c.origins.reshape(-1, 3).astype(np.float32),
        colors=np.where(c.sat[c.km].reshape(-1, 1), np.array(C_THRUST_SAT, np.uint8),
                        np.array(C_THRUST, np.uint8)),
    ).partition([len(c.pnames)] * len(c.km)))


def _series_style(rec, path: str, names, colors, width: float = 1.5) -> None:
    # min-max aggregation: when many samples share a pixel column the plot shows their
    # envelope (the viewer's default averages them, hiding modal oscillations and
    # saturation switching)
    rec.log(path, rr.SeriesLines(names=list(names), colors=list(colors),
                                 widths=[width] * len(names),
                                 aggregation_policy=rr.components.AggregationPolicy.MinMax),
            static=True)


def _log_static(rec, info, opts, c: CaseData, prefix: str = "",
                traj_color=C_TRAJ) -> None:
    v0, tri, nodes, st_x, pnames, t = c.v0, c.tri, c.node[c.sel], c.st_x, c.pnames, c.t
    dt, pos, Xr, arms = c.dt, c.pos, c.Xr, c.arms
    rec.log(f"{prefix}world", rr.ViewCoordinates.FRD, static=True)  # x north, y east, z down
    # x fwd, y starboard, z down
    rec.log(f"{prefix}world/body", rr.ViewCoordinates.FRD, static=True)
    # body axes triad (x forward red, y starboard green, z down blue), a quarter hull long
    rec.log(f"{prefix}world/body", rr.TransformAxes3D(0.25 * float(np.ptp(v0[:, 0]))), static=True)
    # topology and styles only as static: a static copy of a timed component (positions,
    # strips, vectors) would hide every timed update of it
    # static normals of the undeformed mesh: shading only (the deformation is small)
    rec.log(f"{prefix}world/body/hull", rr.Mesh3D.from_fields(
        triangle_indices=tri, vertex_normals=vertex_normals(v0, tri).astype(np.float32)),
        static=True)
    rec.log(f"{prefix}world/body/hull", rr.AnyValues(node_id=nodes.astype(np.int64),
                                            exaggeration=float(opts.exaggeration),
                                            color_max_m=float(info["color_max_m"])),
            static=True)
    edges = np.unique(np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]),
                              axis=1), axis=0)
    rec.log(f"{prefix}world/body/hull_undeformed", rr.LineStrips3D(
        v0[edges].astype(np.float32), colors=[(200, 200, 200, 90)], radii=[0.03]), static=True)
    rec.log(f"{prefix}world/body/elastic_axis_undeformed",
            rr.LineStrips3D([np.column_stack([st_x, 0 * st_x, 0 * st_x])], colors=[C_AXIS0],
                            radii=[0.08]), static=True)
    rec.log(f"{prefix}world/body/outriggers", rr.LineStrips3D(
        list(arms), colors=[(170, 170, 170, 255)], radii=[0.12]), static=True)
    rec.log(f"{prefix}world/body/thrust", rr.Arrows3D.from_fields(labels=pnames, radii=[0.25],
                                                         show_labels=False), static=True)
    step = max(1, int(round(1.0 / (opts.trajectory_rate_hz * dt))))
    idx = np.unique(np.append(np.arange(0, len(t), step), len(t) - 1))
    rec.log(f"{prefix}world/reference_trajectory",
            rr.LineStrips3D([Xr[idx, :3]], colors=[C_REF_TRAJ], radii=[0.6],
                            labels=["reference"]), static=True)
    rec.log(f"{prefix}world/trajectory", rr.LineStrips3D(
        [pos[idx]], colors=[traj_color], radii=[0.6],
        labels=["flown" if not prefix else f"flown: {c.case}"]), static=True)
    rec.log(f"{prefix}info", rr.TextDocument(
        _info_markdown(info, c.sim, c.basis, c.lim, t, c.modes),
        media_type=rr.MediaType.MARKDOWN), static=True)


def _info_markdown(info, sim, basis, lim, t, modes) -> str:
    fr = basis["frequency_hz"].values
    mode_rows = "\n".join(f"| {m} | {int(s)} | {c!s} | {float(h):.3g} |" for m, s, c, h in
                          zip(modes, basis["source_mode"].values, basis["component"].values, fr))
    return f"""# {info['dataset']} / {info['case']}

Deformation drawn **x {info['exaggeration']:g}**; colour = true |u|, blue 0 to red
{1000 * info['color_max_m']:.3g} mm. Controller **{info['controller']}**, status:
{info['status']}, thrust model {info['thrust_model']}, {t[0]:g} to {t[-1]:g} s
(timeline `{TIMELINE}`).

**3-D view** (inertial x north, y east, z down; body x forward, y starboard, z down):
hull mesh of {info['mesh_vertices']} of the {info['surface_nodes']} surface nodes
({info['mesh_triangles']} triangles, convex hull) at {info['mesh_rate_hz']:.3g} Hz,
grey wireframe = undeformed. Grey line: the undeformed elastic axis
axis. Arrows: applied thrust at the deformed mounts, {info['arrow_m_per_N']:g} m per N
(orange; red = at a limit). Blue line: flown path; white: reference.

**Limits**: f in [{lim['f_min_N']:g}, {lim['f_max_N']:g}] N, mu in
[{lim['mu_min_deg']:g}, {lim['mu_max_deg']:g}] deg.

| coordinate | Mechanical mode | shape components | f (Hz) |
|---|---|---|---|
{mode_rows}

Time series: position (m) and attitude (deg) vs reference, modal coordinates
(m kg^1/2), thrust f (N) and mu (deg) with limits, observer estimate D vs the
theoretical fault (N, N m, N kg^-1/2), mount displacement (m, true scale).
"""


def _series_width(c: CaseData, opts: RecordingOptions) -> int:
    """Samples per min-max bin of the time series (1: every sample)."""
    if opts.series_rate_hz is None:
        return 1
    return max(1, int(round(1.0 / (opts.series_rate_hz * c.dt))))


def _send_series(rec, c: CaseData, opts: RecordingOptions, path: str, data) -> None:
    """One entity's series on sim_time: every sample, or min-max decimated."""
    tt, yy = minmax_decimate(c.t, np.asarray(data, float).reshape(c.n, -1),
                             _series_width(c, opts))
    if opts.quantize:
        yy = quantize_series(yy, SERIES_BITS)
    rec.send_columns(path, [rr.TimeColumn(TIMELINE, duration=tt)],
                     rr.Scalars.columns(scalars=yy))


def _log_series(rec, c: CaseData, opts: RecordingOptions) -> None:
    """Time series, few entities with several series each (fewer rows: smaller file)."""
    t, X, Xr, q, f, mu, D, Ft, rows = c.t, c.X, c.Xr, c.q, c.f, c.mu, c.D, c.Ft, c.rows
    dm, pnames, modes, lim = c.dm, c.pnames, c.modes, c.lim

    def send(path, names, colors, data, width=1.5):
        _series_style(rec, path, names, colors, width)
        _send_series(rec, c, opts, path, data)

    pair_c = [C for k in range(3) for C in (C_XYZ[k], C_REFERENCE)]
    send("timeseries/position",
         [f"{n}{s}" for n in POSITION_NAMES for s in ("", " reference")], pair_c,
         np.column_stack([v for k in range(3) for v in (X[:, k], Xr[:, k])]))
    send("timeseries/attitude",
         [f"{n}{s} (deg)" for n in ATTITUDE_NAMES for s in ("", " reference")], pair_c,
         np.degrees(np.column_stack([v for k in range(3) for v in (X[:, 3 + k], Xr[:, 3 + k])])))
    send("timeseries/modal", list(modes), [C_PROP[j % len(C_PROP)] for j in range(len(modes))],
         q.reshape(len(t), -1))
    ends = [rr.TimeColumn(TIMELINE, duration=[t[0], t[-1]])]
    pc = [C_PROP[i % len(C_PROP)] for i in range(len(pnames))]
    for key, data, lo, hi, unit in (
            ("f", f, lim["f_min_N"], lim["f_max_N"], "N"),
            ("mu", np.degrees(mu), lim["mu_min_deg"], lim["mu_max_deg"], "deg")):
        send(f"timeseries/thrust/{key}/applied", [f"{key} {p} ({unit})" for p in pnames], pc,
             data)
        for side, v in (("min", lo), ("max", hi)):
            path = f"timeseries/thrust/{key}/limit_{side}"
            _series_style(rec, path, [f"{key} {side} limit"], [C_LIMIT], width=2.5)
            rec.send_columns(path, ends, rr.Scalars.columns(scalars=[float(v), float(v)]))
    groups: dict[str, list[int]] = {"force": [], "moment": [], "modal": []}
    for k, r in enumerate(rows):
        groups["force" if r in FORCE_ROWS else "moment" if r in MOMENT_ROWS else "modal"].append(k)
    for g, ks in groups.items():
        if not ks:
            continue
        names = [f"{s} {rows[k]}" for k in ks for s in ("D", "fault")]
        colors = [v for j in range(len(ks)) for v in (C_PROP[j % 6], _lighter(C_PROP[j % 6]))]
        send(f"timeseries/observer/{g}", names, colors,
             np.column_stack([v for k in ks for v in (D[:, k], Ft[:, k])]))
    for a, ax in enumerate(AXES):
        send(f"timeseries/mount_displacement/{ax}", [f"d{ax} {p} (m)" for p in pnames], pc,
             dm[:, :, a])


def _lighter(c):
    return tuple(int(v + (255 - v) * 0.55) for v in c[:3]) + (255,)


def hull_eye(hull_xyz: np.ndarray) -> rrb.EyeControls3D:
    """The hull view's camera, in body axes (x fwd, y starboard, z down): aft, to port and
    above, so the port-side mounts, the top of the hull and the vertical and lateral
    bending show."""
    length = float(np.ptp(hull_xyz[:, 0])) or 1.0
    return rrb.EyeControls3D(position=[-0.45 * length, -0.55 * length, -0.6 * length],
                             look_target=[0.0, 0.0, 0.0], eye_up=[0.0, 0.0, -1.0])


def blueprint(t0: float, t1: float, hull_xyz: np.ndarray) -> rrb.Blueprint:
    """Default layout: the hull in body axes, the trajectory and the info text on the left,
    a grid of grouped time-series views (whole run on the time axis) on the right."""
    eye = hull_eye(hull_xyz)
    close = rrb.Spatial3DView(origin="/world/body", name="Hull in body axes",
                              eye_controls=eye, background=(30, 30, 40))
    overview = rrb.Spatial3DView(origin="/world", name="Trajectory", background=(30, 30, 40))
    axis = rrb.TimeAxis(view_range=rr.TimeRange(
        start=rr.TimeRangeBoundary.absolute(seconds=t0),
        end=rr.TimeRangeBoundary.absolute(seconds=t1)))

    def ts(origin: str, name: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(origin=origin, name=name, axis_x=axis,
                                  plot_legend=rrb.Corner2D.RightTop)

    series = [
        ts("/timeseries/position", "Position vs reference (m)"),
        ts("/timeseries/attitude", "Attitude vs reference (deg)"),
        ts("/timeseries/modal", "Modal coordinates (m kg^1/2)"),
        ts("/timeseries/thrust/f", "Thrust f (N) and limits"),
        ts("/timeseries/thrust/mu", "Vectoring mu (deg) and limits"),
        ts("/timeseries/mount_displacement", "Mount displacement (m)"),
        ts("/timeseries/observer/force", "Observer D vs fault: forces (N)"),
        ts("/timeseries/observer/moment", "Observer D vs fault: moments (N m)"),
        ts("/timeseries/observer/modal", "Observer D vs fault: modal (N kg^-1/2)"),
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(close, overview, rrb.TextDocumentView(origin="/info", name="Info"),
                         row_shares=[3, 2, 1]),
            rrb.Grid(*series, grid_columns=3),
            column_shares=[2, 3]),
        rrb.TimePanel(state="collapsed"),
        collapse_panels=True,
    )
