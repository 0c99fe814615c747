"""Aerodynamic tables over (V, alpha, beta) and the interpolant the simulation uses.

- :func:`build_table` turns the steady coefficients of the FSI conditions into
  an xarray Dataset over (V, alpha, beta), optionally filling mirrored sideslip
  from the hull's lateral symmetry (cy, cl, cn odd in beta; cx, cz, cm even;
  MODEL.md §6).
- :class:`AeroInterpolant` evaluates the six coefficients anywhere: on a grid
  with ``linear``, ``cubic`` or ``pchip`` (scipy's RegularGridInterpolator), on
  scattered conditions with ``rbf`` (scipy's RBFInterpolator, thin-plate
  spline on normalised axes). Outside the envelope it clamps to the table edge
  (as JSBSim's tables do) and counts the clamped look-ups, or raises.
- :class:`FastAero` is the simulation's evaluation path: the chosen interpolant
  tabulated once on a rectilinear grid (the FSI grid itself for ``linear``, a
  refined grid otherwise) and evaluated by a compiled (numba) trilinear
  look-up of all six coefficients at once.

Angles are in rad, speed in m/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import xarray as xr
from scipy.interpolate import RBFInterpolator, RegularGridInterpolator

from ..core.table import trilinear6
from ..errors import InputError
from ..vehicle import AeroReference

COEFFICIENTS = ("cx", "cy", "cz", "cl", "cm", "cn")
ODD_IN_BETA = {"cy", "cl", "cn"}
LONG_NAMES = {
    "cx": "body-axis axial force coefficient (x forward)",
    "cy": "body-axis side force coefficient (y starboard)",
    "cz": "body-axis normal force coefficient (z down)",
    "cl": "rolling moment coefficient about body x",
    "cm": "pitching moment coefficient about body y",
    "cn": "yawing moment coefficient about body z",
}
GRID_METHODS = ("linear", "cubic", "pchip")
METHODS = (*GRID_METHODS, "rbf")
RBF_MIN_POINTS = 10
"""Conditions the rbf interpolant needs (thin-plate spline in 3-D, with its polynomial)."""
MIN_POINTS = {"linear": 2, "cubic": 4, "pchip": 4}


def build_table(steady: pd.DataFrame, symmetry: bool = True,
                reference: AeroReference | None = None) -> xr.Dataset:
    """Aerodynamic table from the steady coefficients.

    Parameters
    ----------
    steady : DataFrame
        ``fit/steady_coefficients`` rows (condition, V, alpha, beta, coefficient,
        value), only the converged conditions that are to be used.
    symmetry : bool
        Fill the mirrored sideslip -beta of every beta != 0 condition.
    reference : AeroReference, optional
        The vehicle's reference area, length and moment centre (``Vehicle.aero_reference``)
        for the attributes.

    Returns
    -------
    Dataset
        Variables cx..cn over (V, alpha, beta) (NaN where no condition is
        known), ``source`` (0 FSI, 1 symmetry, -1 missing), attributes
        ``n_fsi``, ``n_symmetry``, ``n_missing``.
    """
    wide = steady.pivot_table(index=["V", "alpha", "beta"], columns="coefficient",
                              values="value", aggfunc="first").reset_index()
    missing = [c for c in COEFFICIENTS if c not in wide]
    if missing:
        raise InputError(f"steady coefficients lack {missing}", "fit/steady_coefficients")
    wide["source"] = 0
    if symmetry:
        mir = wide[wide["beta"] != 0].copy()
        mir["beta"] = -mir["beta"]
        for c in ODD_IN_BETA:
            mir[c] = -mir[c]
        mir["source"] = 1
        key = set(map(tuple, wide[["V", "alpha", "beta"]].round(12).to_numpy()))
        mir = mir[[tuple(r) not in key for r in mir[["V", "alpha", "beta"]].round(12)
                   .to_numpy()]]
        wide = pd.concat([wide, mir], ignore_index=True)
    ds = wide.set_index(["V", "alpha", "beta"]).to_xarray()
    ds["source"] = ds["source"].fillna(-1).astype(np.int8)
    for c in COEFFICIENTS:
        ds[c].attrs = {"units": "1", "long_name": LONG_NAMES[c]}
    ds["source"].attrs = {"long_name": "origin of each table point",
                          "flag_values": np.array([-1, 0, 1], dtype=np.int8),
                          "flag_meanings": "missing fsi symmetry"}
    ds["V"].attrs = {"units": "m s-1", "long_name": "airspeed",
                     "standard_name": "platform_speed_wrt_air"}
    ds["alpha"].attrs = {"units": "rad", "long_name": "angle of attack, atan2(w, u)"}
    ds["beta"].attrs = {"units": "rad", "long_name": "sideslip angle, asin(v / V)"}
    src = ds["source"].values
    ds.attrs.update({"n_fsi": int((src == 0).sum()), "n_symmetry": int((src == 1).sum()),
                     "n_missing": int((src == -1).sum()),
                     "symmetry_filled": int(bool(symmetry)),
                     "conventions": "body axes x forward, y starboard, z down; moments "
                                    "about the body origin (ingest moved them there from "
                                    "the reports' moment centre)"})
    if reference is not None:
        ds.attrs.update({"reference_area_m2": float(reference.area_m2),
                         "reference_length_m": float(reference.length_m),
                         "moment_reference_point_m": np.zeros(3),
                         "reports_moment_center_m": np.asarray(reference.moment_center_m,
                                                               float)})
    return ds


def _points(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Known table points (V, alpha, beta) and their six coefficients."""
    df = ds[list(COEFFICIENTS)].to_dataframe().dropna().reset_index()
    return df[["V", "alpha", "beta"]].to_numpy(float), df[list(COEFFICIENTS)].to_numpy(float)


@dataclass
class AeroInterpolant:
    """The six coefficients as functions of (V, alpha, beta).

    Parameters
    ----------
    table : Dataset
        From :func:`build_table`.
    method : {"linear", "cubic", "pchip", "rbf"}
    out_of_envelope : {"clamp", "raise"}
    """

    table: xr.Dataset
    method: str = "linear"
    out_of_envelope: str = "clamp"
    clamped: int = field(default=0, init=False)
    calls: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InputError(f"unknown interpolation method {self.method!r}; expected one of "
                             f"{METHODS}", "config.yaml", column="fit.aero.method")
        if self.out_of_envelope not in ("clamp", "raise"):
            raise InputError(f"unknown out-of-envelope policy {self.out_of_envelope!r}; "
                             "expected clamp or raise", "config.yaml",
                             column="fit.aero.out_of_envelope")
        t = self.table
        self.axes = tuple(np.asarray(t[a].values, float) for a in ("V", "alpha", "beta"))
        self.lo = np.array([a.min() for a in self.axes])
        self.hi = np.array([a.max() for a in self.axes])
        if self.method in GRID_METHODS:
            if t.attrs.get("n_missing", 0):
                raise InputError(
                    f"the conditions do not form a full (V, alpha, beta) grid: "
                    f"{t.attrs['n_missing']} of {int(t['source'].size)} grid points are "
                    f"missing; grid method {self.method!r} needs a full grid",
                    "fit/aero_table.nc",
                    hint="use method: rbf for scattered conditions" if
                    int((t["source"].values >= 0).sum()) >= RBF_MIN_POINTS else
                    f"only {int((t['source'].values >= 0).sum())} conditions: add conditions "
                    f"to complete the grid (rbf needs at least {RBF_MIN_POINTS})")
            need = MIN_POINTS[self.method]
            for name, ax in zip(("V", "alpha", "beta"), self.axes):
                if ax.size < need:
                    raise InputError(f"{ax.size} distinct {name} value(s); method "
                                     f"{self.method!r} needs at least {need}",
                                     "fit/aero_table.nc", column=name,
                                     hint="use linear, or add conditions")
            vals = np.stack([t[c].values for c in COEFFICIENTS], axis=-1)
            self._rgi = RegularGridInterpolator(self.axes, vals, method=self.method,
                                                bounds_error=False, fill_value=None)
        else:
            pts, vals = _points(t)
            if len(pts) < RBF_MIN_POINTS:
                raise InputError(f"{len(pts)} conditions; the rbf method needs at least "
                                 f"{RBF_MIN_POINTS}",
                                 "fit/aero_table.nc")
            self._span = np.where(self.hi > self.lo, self.hi - self.lo, 1.0)
            self._rbf = RBFInterpolator((pts - self.lo) / self._span, vals,
                                        kernel="thin_plate_spline", degree=1)

    def _clamp(self, x: np.ndarray) -> np.ndarray:
        out = (x < self.lo) | (x > self.hi)
        if out.any():
            if self.out_of_envelope == "raise":
                row = x[out.any(axis=1)][0]
                raise ValueError(f"(V, alpha, beta) = {row.tolist()} is outside the table "
                                 f"envelope {self.lo.tolist()} .. {self.hi.tolist()}")
            self.clamped += int(out.any(axis=1).sum())
        return np.clip(x, self.lo, self.hi)

    def __call__(self, V, alpha, beta) -> np.ndarray:
        """Coefficients (..., 6) in the order cx, cy, cz, cl, cm, cn."""
        x = np.stack(np.broadcast_arrays(np.asarray(V, float), np.asarray(alpha, float),
                                         np.asarray(beta, float)), axis=-1)
        shape = x.shape[:-1]
        x = x.reshape(-1, 3)
        self.calls += x.shape[0]
        x = self._clamp(x)
        if self.method in GRID_METHODS:
            out = self._rgi(x)
        else:
            out = self._rbf((x - self.lo) / self._span)
        return out.reshape(*shape, 6)


TABULATION = ("V_tab", "alpha_tab", "beta_tab")
"""The dimensions of the tabulated interpolant in ``fit/aero_table.nc``."""


def with_tabulation(table: xr.Dataset, fast: FastAero) -> xr.Dataset:
    """The table with the simulation's look-up grid added: ``tabulated`` (V_tab, alpha_tab,
    beta_tab, coefficient), the chosen interpolant sampled on the refined grid that the
    compiled loop interpolates trilinearly (pipeline.core.table), so that a simulation
    reads it instead of building the interpolant again (and needs no fit code)."""
    out = table.copy()
    out = out.assign_coords({
        "V_tab": ("V_tab", fast.V, {"units": "m s-1", "long_name": "airspeed of the "
                                    "simulation's look-up grid",
                                    "standard_name": "platform_speed_wrt_air"}),
        "alpha_tab": ("alpha_tab", fast.alpha, {"units": "rad", "long_name": "angle of attack "
                                                "of the simulation's look-up grid"}),
        "beta_tab": ("beta_tab", fast.beta, {"units": "rad", "long_name": "sideslip of the "
                                             "simulation's look-up grid"}),
        "coefficient": ("coefficient", list(COEFFICIENTS)),
    })
    out["tabulated"] = ((*TABULATION, "coefficient"), fast.values, {
        "units": "1", "long_name": f"the {table.attrs.get('method', '')} interpolant "
        "tabulated for the simulation's trilinear look-up",
        "tabulation_error": fast.tabulation_error})
    return out


@dataclass
class FastAero:
    """Compiled evaluation of a tabulated :class:`AeroInterpolant`.

    For ``linear`` the FSI grid itself is used (exact); for the other methods
    the interpolant is sampled on a grid refined ``refine`` times per axis
    and the tabulation error (max over 500 random points of the error over
    each coefficient's range) is recorded in ``tabulation_error``: 3e-4 with
    the default refinement on the reference table.
    """

    V: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    values: np.ndarray
    tabulation_error: float = 0.0

    @classmethod
    def from_interpolant(cls, interp: AeroInterpolant, refine: int = 8,
                         seed: int = 0) -> FastAero:
        if interp.method == "linear":
            axes = interp.axes
        else:
            axes = tuple(np.unique(np.concatenate([np.linspace(a[0], a[-1],
                                                               (a.size - 1) * refine + 1), a]))
                         for a in interp.axes)
        mesh = np.meshgrid(*axes, indexing="ij")
        vals = np.ascontiguousarray(interp(*mesh))
        fast = cls(*[np.ascontiguousarray(a) for a in axes], vals)
        rng = np.random.default_rng(seed)
        pts = rng.uniform(interp.lo, interp.hi, size=(500, 3))
        calls, clamped = interp.calls, interp.clamped
        exact = interp(pts[:, 0], pts[:, 1], pts[:, 2])
        interp.calls, interp.clamped = calls, clamped
        approx = np.array([fast(*p) for p in pts])
        span = np.ptp(vals.reshape(-1, 6), axis=0)
        fast.tabulation_error = float(np.max(np.abs(approx - exact) / np.where(span > 0, span,
                                                                               1.0)))
        return fast

    def __call__(self, V: float, alpha: float, beta: float) -> np.ndarray:
        out = np.empty(6)
        trilinear6(self.V, self.alpha, self.beta, self.values, V, alpha, beta, out)
        return out
