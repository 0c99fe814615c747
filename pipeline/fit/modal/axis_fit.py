"""Local regression of nodal fields along the hull axis (MODEL.md §3, §4).

The simulation needs the mode shapes on the hull axis (the paper's Phi_bar at
the propeller mounts, §2.4 and MODEL.md §3-§4), their slopes (the paper's mount
rotation eps_i) and the rotation of the hull section at a station. An ANSYS
export gives them only at the surface nodes, with no mesh structure that can be
relied on, so :class:`AxisFit` fits each field by weighted least squares over
the nodes nearest in x to the station (:data:`POINT_METHOD`), with slope jumps at
the concentrated masses and windows that never cross the edge of a span held by
a support (:func:`supported_spans`). :func:`rotations`, :func:`rotation_errors`
and :func:`cross_error` turn the fitted cross-section gradients into section
rotations and their errors; :func:`check_station` rejects a station off the mesh,
naming the manifest line of the vehicle quantity that put it there.
See ``docs/modal_basis.md`` §2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ...vehicle import Vehicle

POINT_METHOD = (
    "local weighted least squares over the surface nodes near the station x0 (no mesh "
    "structure assumed): each displacement component is fitted as a + b dx + c dx^2 "
    "+ sum_k h_k |x - x_k| + (d + f dx + sum_k p_k |x - x_k|) y + (e + g dx + sum_k r_k "
    "|x - x_k|) z, dx = x - x0, x_k the concentrated-mass stations well inside the window "
    "(slope jumps); window = the nearest `window_nodes` nodes in |dx| (ties included), grown "
    "to >= 4 distinct x levels (+1 per hinge) and >= 2 levels on each side of a hinge; "
    "biweight weights (1 - (dx / 1.5 h)^2)^2; windows never cross the edge of a supported "
    "span (sections at rest in the modes; edge placed where the free side's fits vanish). "
    "Axis value = fit at (x0, 0, 0); slope = d/dx there (mean of both sides at a hinge, the "
    "jump stored separately); section rotation theta_x = (duz/dy - duy/dz)/2, "
    "theta_y = dux/dz, theta_z = -dux/dy. Error = sqrt(se^2 + (v - v_2)^2 + e_1^2): se from "
    "the residuals, v_2 the fit with twice the nodes, e_1 the largest deviation of the two "
    "one-sided fits (aft-only and fore-only nodes)."
)


@dataclass(frozen=True)
class AxisWindow:
    """One local least-squares fit about the axis point (x0, 0, 0).

    Attributes
    ----------
    x0 : float
        Station, m.
    idx : (k,) int
        Nodes in the window.
    half_width : float
        h, the largest |x - x0| in the window, m.
    rho : float
        RMS node radius in the window (the y, z scaling), m.
    hinges : tuple of float
        Slope-jump stations in the model, m.
    design : (k, p) float
        Columns [1, xi, xi^2, H_1..H_m, eta, xi eta, eta H_1..eta H_m, zeta, xi zeta,
        zeta H_1..zeta H_m], xi = (x - x0)/h, eta = y/rho, zeta = z/rho,
        H_k = |x - x_k|/h (slope jump at hinge k).
    solve : (p, k) float
        Weighted least-squares solution operator (coefficients = solve @ values).
    at_axis : (5, p) float
        Functionals at (x0, 0, 0): value, d/dx (1/m; the mean of both sides at
        a hinge), d/dy, d/dz (1/m), and the slope jump at x0 (fore minus aft, 1/m).
    """

    x0: float
    idx: np.ndarray
    half_width: float
    rho: float
    hinges: tuple[float, ...]
    design: np.ndarray
    solve: np.ndarray
    at_axis: np.ndarray

    @property
    def n_trans(self) -> int:
        """Number of columns that do not depend on y, z (they come first)."""
        return 3 + len(self.hinges)

    @property
    def eta_cols(self) -> np.ndarray:
        """Indices of the columns proportional to y."""
        return self.n_trans + np.arange(2 + len(self.hinges))

    @property
    def zeta_cols(self) -> np.ndarray:
        """Indices of the columns proportional to z (paired with `eta_cols`)."""
        return self.n_trans + 2 + len(self.hinges) + np.arange(2 + len(self.hinges))

    def rows(self, xyz: np.ndarray) -> np.ndarray:
        """(k, p) design rows of arbitrary points in this window's normalisation."""
        xi = (xyz[:, 0] - self.x0) / self.half_width
        eta, zeta = xyz[:, 1] / self.rho, xyz[:, 2] / self.rho
        hin = [np.abs(xyz[:, 0] - xk) / self.half_width for xk in self.hinges]
        cols = [np.ones_like(xi), xi, xi**2, *hin]
        cols += [eta, xi * eta, *(eta * hk for hk in hin)]
        cols += [zeta, xi * zeta, *(zeta * hk for hk in hin)]
        return np.column_stack(cols)


def supported_spans(xyz: np.ndarray, u: np.ndarray, min_nodes: int = 12,
                    rtol: float = 1e-12) -> list[tuple[float, float]]:
    """x-intervals of the hull held fixed by a support (whole sections at rest).

    A support that fixes whole sections (the reference's clamped gondola span)
    puts a slope jump at each end of the span, which no polynomial fit across
    it can represent, so the fits treat the ends as walls. A station (all nodes
    at one x) is supported when all its nodes are at rest in every mode that
    holds at least two whole interior stations at rest (modes without, such as
    the reference's breathing modes, which ignore the clamp between its end
    stations, do not vote). Isolated fixed nodes (point supports) make no span.

    Parameters
    ----------
    xyz : (n, 3) float
        Node positions, m.
    u : (m, n, 3) float
        Nodal shapes of all modes.
    min_nodes : int
        Fewest consecutive supported nodes (in x order) that make a span.
    rtol : float
        A node is at rest in a mode when its largest displacement component is
        below rtol times the mode's largest nodal displacement.

    Returns
    -------
    list of (x_first, x_last)
        First and last supported node x of each span, m, increasing.
    """
    if u.size == 0:
        return []
    amp = np.abs(u).max(axis=2)  # (m, n)
    rest = amp <= rtol * np.maximum(amp.max(axis=1, keepdims=True), 1e-300)
    order = np.argsort(xyz[:, 0], kind="stable")
    xs = xyz[order, 0]
    tol = 1e-9 * max(float(np.ptp(xs)), 1e-12)
    lev = np.concatenate([[0], np.cumsum(np.diff(xs) > tol)])
    lev_rest = np.ones((u.shape[0], lev[-1] + 1), dtype=bool)
    for j in range(u.shape[0]):
        np.logical_and.at(lev_rest[j], lev, rest[j, order])
    voters = lev_rest[:, 1:-1].sum(axis=1) >= 2
    if not voters.any():
        return []
    fx = lev_rest[voters].all(axis=0)[lev]
    spans = []
    i = 0
    while i < len(xs):
        if not fx[i]:
            i += 1
            continue
        j = i
        while j + 1 < len(xs) and fx[j + 1]:
            j += 1
        if j - i + 1 >= min_nodes and xs[j] > xs[i] and 0 < i and j < len(xs) - 1:
            spans.append((float(xs[i]), float(xs[j])))
        i = j + 1
    return spans


class AxisFit:
    """Local weighted least-squares evaluation of nodal fields on the hull axis.

    Works on any surface mesh (no rings or node order assumed): the window is
    chosen by distance in x only. See `POINT_METHOD` for the model. Windows do
    not cross the ends of a supported span (`supported_spans`): a station
    inside a span uses the span's nodes, a station outside it the free nodes
    on its side.

    Parameters
    ----------
    xyz : (n, 3) float
        Node positions, body frame, m.
    hinges : sequence of float
        Stations (m) where the shapes may have a slope jump (concentrated masses).
    window_nodes : int
        Nodes in the window before the level rules.
    spans : sequence of (float, float)
        Supported spans [x_first, x_last], m.
    """

    def __init__(self, xyz: np.ndarray, hinges: tuple[float, ...] | list[float] = (),
                 window_nodes: int = 84, spans: list[tuple[float, float]] | tuple = ()
                 ) -> None:
        self.xyz = np.asarray(xyz, dtype=float)
        self.n = self.xyz.shape[0]
        x = self.xyz[:, 0]
        self.x_min, self.x_max = float(x.min()), float(x.max())
        self.extent = max(self.x_max - self.x_min, 1e-12)
        self.level_tol = 1e-6 * self.extent
        self.hinges = np.unique(np.asarray(hinges, dtype=float))
        self.window_nodes = int(min(window_nodes, self.n))
        self.radius = np.hypot(self.xyz[:, 1], self.xyz[:, 2])
        self.spans = [tuple(map(float, s)) for s in spans]
        # zones: the supported spans (closed) and the free intervals between them (open)
        tol = self.level_tol
        self._zones: list[tuple[float, float, np.ndarray]] = []
        edges = [-np.inf]
        for a, b in self.spans:
            edges += [a, b]
        edges.append(np.inf)
        for k in range(len(edges) - 1):
            lo, hi = edges[k], edges[k + 1]
            if k % 2 == 0:  # free zone between spans
                sel = np.flatnonzero((x > lo + tol) & (x < hi - tol))
            else:  # supported span
                sel = np.flatnonzero((x >= lo - tol) & (x <= hi + tol))
            sel = sel[np.argsort(x[sel], kind="stable")]
            self._zones.append((lo, hi, sel))
        #: effective support edges (where the free shapes reach zero), default the fixed nodes
        self.span_edges: list[tuple[float, float]] = list(self.spans)
        self._cache: dict[tuple[float, float, int], AxisWindow | None] = {}

    def _levels(self, x: np.ndarray) -> np.ndarray:
        return np.unique(np.round(x / self.level_tol))

    def _zone(self, x0: float) -> np.ndarray:
        """Nodes (sorted by x) a window about x0 may use."""
        tol = self.level_tol
        for k, (lo, hi) in enumerate(self.span_edges):
            if lo - tol <= x0 <= hi + tol:
                return self._zones[2 * k + 1][2]
        for k, (lo, hi, sel) in enumerate(self._zones):
            if k % 2 == 0 and lo < x0 < hi:
                return sel
        return np.arange(self.n)

    def locate_span_edges(self, u: np.ndarray, n_candidates: int = 41) -> None:
        """Place each support edge where the free side's fitted shapes vanish.

        Between the last free node and the first fixed node the support's edge
        is unknown; the axis displacement is continuous there, so the edge is
        taken where the one-sided (free-zone) fits of the modes that are at
        rest in the span are closest to zero (least squares over the modes,
        each normalised by its largest nodal displacement, on a grid of
        candidate stations in the gap). Stations between the edge and the span
        then evaluate to the span's (zero) motion.

        Parameters
        ----------
        u : (m, n, 3) float
            Nodal shapes of all modes.
        n_candidates : int
            Candidate stations per gap.
        """
        tol = self.level_tol
        x = self.xyz[:, 0]
        edges = []
        for k, (a, b) in enumerate(self.spans):
            span_nodes = self._zones[2 * k + 1][2]
            amp = np.abs(u).max(axis=(1, 2))
            voters = np.abs(u[:, span_nodes, :]).max(axis=(1, 2)) <= 1e-12 * np.maximum(amp,
                                                                                      1e-300)
            if not voters.any():
                edges.append((a, b))
                continue
            f = u[voters] / amp[voters][:, None, None]
            aft, fore = self._zones[2 * k][2], self._zones[2 * k + 2][2]
            new = [a, b]
            for side, nodes in ((0, aft), (1, fore)):
                if nodes.size == 0:
                    continue
                g = float(x[nodes].max()) if side == 0 else float(x[nodes].min())
                lim = a - 2 * tol if side == 0 else b + 2 * tol
                cand = np.linspace(g, lim, n_candidates)
                cost = [float((self.evaluate(float(c), f)[0][:, 0, :] ** 2).sum()) for c in cand]
                new[side] = float(cand[int(np.argmin(cost))])
            edges.append((new[0], new[1]))
        self.span_edges = edges
        self._cache.clear()

    def window(self, x0: float, grow: float = 1.0, side: int = 0) -> AxisWindow | None:
        """The fit window about x0.

        Parameters
        ----------
        x0 : float
            Station, m.
        grow : float
            Factor on the node count.
        side : {0, -1, 1}
            0 both sides; -1 only nodes aft of x0 (x <= x0); +1 only nodes forward.

        Returns
        -------
        AxisWindow or None
            None when a one-sided window cannot be formed (no nodes on that side).
        """
        key = (float(x0), float(grow), int(side))
        if key in self._cache:
            return self._cache[key]
        zone = self._zone(x0)
        xz = self.xyz[zone, 0]
        if side < 0:
            zone = zone[xz <= x0 + self.level_tol]
        elif side > 0:
            zone = zone[xz >= x0 - self.level_tol]
        if len(zone) < 12 or len(self._levels(self.xyz[zone, 0])) < 4:
            if side != 0:
                self._cache[key] = None
                return None
            zone = np.arange(self.n)[np.argsort(self.xyz[:, 0], kind="stable")]
        xs = self.xyz[zone, 0]
        n = len(zone)
        k = int(min(n, math.ceil(self.window_nodes * grow)))
        i0 = int(np.searchsorted(xs, x0))
        span = 4 * k
        while True:
            lo, hi = max(0, i0 - span), min(n, i0 + span)
            cand = zone[lo:hi]
            d = np.abs(self.xyz[cand, 0] - x0)
            ds = np.sort(d)
            h = ds[min(k, len(ds)) - 1]
            ok, hs = self._check(cand, d, h, x0, side)
            j = int(np.searchsorted(ds, h * (1 + 1e-12) + 1e-15, side="right"))
            while not ok and j < len(ds):
                h = ds[j]
                ok, hs = self._check(cand, d, h, x0, side)
                j = int(np.searchsorted(ds, h * (1 + 1e-12) + 1e-15, side="right"))
            if ok or (lo == 0 and hi == n):
                break
            span *= 2
        idx = cand[d <= h * (1 + 1e-12) + 1e-15]
        h = max(float(h), 1e-9 * self.extent)
        win = self._build(x0, idx, h, tuple(hs))
        self._cache[key] = win
        return win

    def _check(self, cand: np.ndarray, d: np.ndarray, h: float, x0: float,
               side: int) -> tuple[bool, list[float]]:
        inside = d <= h * (1 + 1e-12) + 1e-15
        x = self.xyz[cand[inside], 0]
        tol = self.level_tol
        hs = [float(xk) for xk in self.hinges if abs(xk - x0) <= 0.6 * h + 1e-12
              and x.min() + tol < xk < x.max() - tol and (side == 0 or abs(xk - x0) > tol)]
        ok = len(self._levels(x)) >= 4 + len(hs) and inside.sum() >= 12 + len(hs)
        for xk in hs:
            left = self._levels(x[x < xk - tol])
            right = self._levels(x[x > xk + tol])
            ok = ok and len(left) >= 2 and len(right) >= 2
        return ok, hs

    def _build(self, x0: float, idx: np.ndarray, h: float, hinges: tuple[float, ...]
               ) -> AxisWindow:
        p = self.xyz[idx]
        rho = float(np.sqrt(np.mean(self.radius[idx] ** 2)))
        rho = max(rho, 1e-9 * self.extent)
        proto = AxisWindow(x0=float(x0), idx=idx, half_width=h, rho=rho, hinges=hinges,
                           design=np.empty((0, 0)), solve=np.empty((0, 0)),
                           at_axis=np.empty((0, 0)))
        A = proto.rows(p)
        w = (1.0 - (np.abs(p[:, 0] - x0) / (1.5 * h)) ** 2) ** 2
        sw = np.sqrt(w)
        solve = np.linalg.pinv(A * sw[:, None], rcond=1e-10) * sw[None, :]
        at = np.zeros((5, A.shape[1]))
        at[0, 0] = 1.0
        at[1, 1] = 1.0 / h
        ec, zc = proto.eta_cols, proto.zeta_cols
        at[2, ec[0]] = at[3, zc[0]] = 1.0 / rho
        for j, xk in enumerate(hinges):
            at[0, 3 + j] = abs(x0 - xk) / h
            at[2, ec[2 + j]] = at[3, zc[2 + j]] = abs(x0 - xk) / h / rho
            if abs(x0 - xk) <= self.level_tol:
                at[4, 3 + j] = 2.0 / h  # slope jump (fore minus aft) of |x - x0|
            else:
                at[1, 3 + j] = np.sign(x0 - xk) / h
        return AxisWindow(x0=float(x0), idx=idx, half_width=h, rho=rho, hinges=hinges,
                          design=A, solve=solve, at_axis=at)

    def evaluate(self, x0: float, fields: np.ndarray, grow: float = 1.0, side: int = 0
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Axis functionals of nodal fields at x0 and their standard errors.

        Parameters
        ----------
        x0 : float
            Station, m.
        fields : (f, n, c) float
            Nodal fields (c components each).
        grow : float
            Window size factor.
        side : {0, -1, 1}
            Two-sided or one-sided window (see `window`).

        Returns
        -------
        values, se : (f, 5, c) float
            Value, d/dx (mean of both sides at a hinge), d/dy, d/dz at
            (x0, 0, 0) and the slope jump (fore minus aft) at x0 of each
            component, with standard errors from the fit residuals. NaN if a
            one-sided window cannot be formed.
        """
        win = self.window(x0, grow, side)
        if win is None:
            nan = np.full((fields.shape[0], 5, fields.shape[2]), np.nan)
            return nan, nan
        fw = fields[:, win.idx, :]
        coef = np.einsum("pk,fkc->fpc", win.solve, fw)
        res = fw - np.einsum("kp,fpc->fkc", win.design, coef)
        dof = max(len(win.idx) - win.design.shape[1], 1)
        s2 = (res**2).sum(axis=1) / dof  # (f, c)
        g2 = ((win.at_axis @ win.solve) ** 2).sum(axis=1)  # (5,)
        vals = np.einsum("qp,fpc->fqc", win.at_axis, coef)
        se = np.sqrt(s2[:, None, :] * g2[None, :, None])
        return vals, se

    def evaluate_with_error(self, x0: float, fields: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray]:
        """`evaluate` with an error estimate.

        error = sqrt(se^2 + (v - v_2)^2 + e_1^2): se the standard error, v_2 the
        fit with twice the nodes, e_1 the largest deviation of the two one-sided
        fits (aft-only, fore-only nodes) from v; for the slope at a hinge the
        mean of the two one-sided slopes is compared (they differ by the jump).

        Returns
        -------
        values, error : (f, 5, c) float
        """
        v1, se1 = self.evaluate(x0, fields)
        v2, _ = self.evaluate(x0, fields, grow=2.0)
        va, _ = self.evaluate(x0, fields, side=-1)
        vf, _ = self.evaluate(x0, fields, side=1)
        one = np.zeros_like(v1)
        at_hinge = bool(np.any(np.abs(self.hinges - x0) <= self.level_tol))
        for vs in (va, vf):
            if np.isfinite(vs).all():
                one = np.maximum(one, np.abs(vs - v1))
        if at_hinge and np.isfinite(va).all() and np.isfinite(vf).all():
            one[:, 1] = np.abs(0.5 * (va[:, 1] + vf[:, 1]) - v1[:, 1])
        one[:, 4] = 0.0
        err = np.sqrt(se1**2 + (v1 - v2) ** 2 + one**2)
        return v1, err

    def radius_at(self, x0: float) -> float:
        """Section radius at x0 from the same local fit of the node radii, m (>= 0)."""
        win = self.window(x0)
        return max(0.0, float(win.at_axis[0] @ win.solve @ self.radius[win.idx]))


def rotations(dudy: np.ndarray, dudz: np.ndarray, component: str) -> np.ndarray:
    """Section rotation [theta_x, theta_y, theta_z] from the cross-section gradients.

    Rigid section: u = U + theta x (0, y, z), so u_x = theta_y z - theta_z y,
    u_y = -theta_x z, u_z = theta_x y.

    Parameters
    ----------
    dudy, dudz : (..., 3) float
        d/dy and d/dz of [u_x, u_y, u_z] at the axis (1/m per unit q).
    component : {"xyz", "x", "y", "z"}
        Components the field keeps (torsion only from those present).

    Returns
    -------
    (..., 3) float
        Rotation, rad per unit modal coordinate.
    """
    out = np.zeros(np.broadcast(dudy, dudz).shape)
    from_uz, from_uy = dudy[..., 2], -dudz[..., 1]  # two estimates of theta_x
    if component == "y":
        out[..., 0] = from_uy
    elif component == "z":
        out[..., 0] = from_uz
    elif component == "xyz":
        out[..., 0] = 0.5 * (from_uz + from_uy)
    out[..., 1] = dudz[..., 0]
    out[..., 2] = -dudy[..., 0]
    return out


def rotation_errors(err_dy: np.ndarray, err_dz: np.ndarray, component: str) -> np.ndarray:
    """Error of `rotations` from the errors of the gradients (independent errors).

    Parameters
    ----------
    err_dy, err_dz : (..., 3) float
        Errors of d/dy and d/dz of [u_x, u_y, u_z].
    component : {"xyz", "x", "y", "z"}

    Returns
    -------
    (..., 3) float
        rad per unit modal coordinate.
    """
    out = np.zeros(np.broadcast(err_dy, err_dz).shape)
    if component == "y":
        out[..., 0] = err_dz[..., 1]
    elif component == "z":
        out[..., 0] = err_dy[..., 2]
    elif component == "xyz":
        out[..., 0] = 0.5 * np.hypot(err_dy[..., 2], err_dz[..., 1])
    out[..., 1] = err_dz[..., 0]
    out[..., 2] = err_dy[..., 0]
    return out


def cross_error(err_theta: np.ndarray, arm: np.ndarray) -> np.ndarray:
    """Error of theta x arm for independent errors of the components of theta.

    Parameters
    ----------
    err_theta : (3,) float
    arm : (3,) float

    Returns
    -------
    (3,) float
    """
    e, a = np.abs(err_theta), np.abs(arm)
    return np.array([np.hypot(e[1] * a[2], e[2] * a[1]), np.hypot(e[2] * a[0], e[0] * a[2]),
                     np.hypot(e[0] * a[1], e[1] * a[0])])


STATION_RTOL = 1e-4
"""A station may lie outside the mesh's x-range by this fraction of the hull length: the
export prints 5 significant digits, so a tip written exactly (``x = -20.8225``) lies
outside its printed node (``-2.0822e+001``) by up to 5e-5 of the coordinate."""


def check_station(fit: AxisFit, x: float, what: str, vehicle: Vehicle, key: str) -> None:
    """Raise InputError when station x (m) is outside the mesh's x-range.

    Parameters
    ----------
    fit : AxisFit
    x : float
        Station, m.
    what : str
        What stands there, for the message (``point 'T1'``).
    vehicle : Vehicle
        Where the station came from.
    key : str
        Dotted manifest key of that quantity (``vehicle.propellers[0]``); the message
        names the manifest and line :meth:`pipeline.vehicle.Vehicle.where` gives for it.
    """
    # a station at a tip, written from the CAD, may lie outside the exported mesh by the
    # rounding of Mechanical's 5 significant digits (5e-5 of the coordinate): accepted
    tol = STATION_RTOL * fit.extent
    if not (fit.x_min - tol <= x <= fit.x_max + tol):
        path, line = vehicle.where(key)
        raise InputError(f"{what} is at x = {x:g} m, outside the mesh's x-range "
                         f"[{fit.x_min:g}, {fit.x_max:g}] m; expected a station on the hull",
                         path, line, key)
