"""The fit stage: steady coefficients, aerodynamic table, fit quality (paper §2.3).

Both entry points read only ingest's artifacts: the tables and the vehicle
(``ingest/vehicle.json``, :class:`pipeline.vehicle.Vehicle`), never the dataset's
manifest. ``run_aero`` writes

- ``fit/steady_coefficients.parquet``: steady value, estimator, period,
  averaging window, convergence flag and residual per condition and coefficient;
- ``fit/aero_table.nc``: the table over (V, alpha, beta), mirrored sideslip
  filled from symmetry (configurable), the reference quantities of the
  vehicle, the interpolation method and out-of-envelope policy the simulation
  will use in its attributes;
- ``fit/aero_fit_quality.parquet``: cross-validation errors per method and
  coefficient; ``fit/aero_fit_points.parquet``: the signed error at every
  left-out point (the figures stage draws ``figures/aero_fit_quality.png`` from
  these two).

The modal basis is ``run_modal`` (``fit/modal_basis.nc``, :mod:`pipeline.fit.modal`).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from ..io import provenance, read_parquet_meta, write_netcdf, write_parquet
from ..options import AeroOptions, SteadyOptions
from ..provenance import input_record, require
from ..vehicle import VEHICLE_FILE, load_vehicle
from .aero_table import AeroInterpolant, FastAero, build_table, with_tabulation
from .cross_validation import cross_validate
from .steady import MIN_SAMPLES, steady_table

log = logging.getLogger(__name__)

INGEST_HINT = "run the ingest stage first"


def _raw_file(rel: str, ingest_dir: Path, record: dict, dataset_dir: Path | None) -> Path:
    """A raw file of the dataset, for a message: ``dataset_dir / rel`` when the dataset
    folder is given, else where ingest read it (its provenance record), else ``rel``."""
    if dataset_dir is not None:
        return Path(dataset_dir) / rel
    where = (record.get("input_paths") or {}).get(rel)
    return Path(os.path.normpath(ingest_dir / where)) if where else Path(rel)


def aero_table(hist: pd.DataFrame, conds: pd.DataFrame, vehicle, steady: SteadyOptions,
               aero: AeroOptions, raw=Path) -> tuple[pd.DataFrame, pd.DataFrame, object]:
    """Steady values and the aerodynamic table of ingest's histories, in memory (what
    :func:`run_aero` writes, without the cross-validation).

    Parameters
    ----------
    hist, conds : DataFrame
        Ingest's ``coefficient_histories`` and ``conditions`` (indexed by condition).
    vehicle : Vehicle
        Its aerodynamic reference, and the manifest lines a message names.
    steady, aero : SteadyOptions, AeroOptions
    raw : callable
        Manifest-relative file name -> the raw file a message names.

    Returns
    -------
    steady table, its non-converged rows, the table (xarray.Dataset)
    """
    short = conds[conds["n_rows"] < MIN_SAMPLES]
    if len(short):
        r = short.iloc[0]
        raise InputError(f"condition {short.index[0]!r}: {int(r['n_rows'])} report rows (steps "
                         f"{int(r['first_step'])} to {int(r['last_step'])}) are too short to "
                         f"average over a period; at least {MIN_SAMPLES} are needed",
                         raw(r["file"]),
                         hint="run the FSI longer or remove the condition from the manifest")
    st = steady_table(hist, method=steady.method, tolerance=steady.tolerance,
                      min_periods=steady.min_periods)
    st["file"] = st["condition"].map(conds["file"])
    bad = st[~st["converged"]]
    if len(bad):
        listing = "; ".join(f"{r.condition} ({r.file}) {r.coefficient}: {r.why} (residual "
                            f"{r.residual:.3g}, decay rate {r.decay_rate_s:.3g} 1/s)"
                            for r in bad.head(5).itertuples())
        if steady.non_converged == "stop":
            r = bad.iloc[0]
            raise InputError(f"{len(bad)} history(ies) not converged: {listing}",
                             raw(r["file"]), column=r["coefficient"],
                             hint="run the FSI longer, or set fit.steady.non_converged: "
                                  "exclude")
        log.warning("%d non-converged histories excluded: %s", len(bad), listing)
    used = st[~st["condition"].isin(bad["condition"])]
    if used.empty:
        man, line = vehicle.where("aero.conditions")
        r = bad.iloc[0]
        raise InputError(f"no converged condition left to build a table from: every condition "
                         f"has a non-converged history ({listing})", man, line,
                         "aero.conditions", hint="run the FSI runs longer (the first: "
                         f"{raw(r['file'])})")
    if used["value"].isna().any():
        r = used[used["value"].isna()].iloc[0]
        raise InputError(f"steady value of {r.coefficient} is NaN", raw(r["file"]))
    table = build_table(used, symmetry=aero.symmetry, reference=vehicle.aero_reference)
    table.attrs.update({"method": aero.method, "out_of_envelope": aero.out_of_envelope,
                        "excluded_conditions": ",".join(sorted(set(bad["condition"])))})
    try:
        interp = AeroInterpolant(table, method=aero.method,
                                 out_of_envelope=aero.out_of_envelope)
    except InputError as exc:
        raise conditions_error(exc, vehicle, aero) from None
    fast = FastAero.from_interpolant(interp)
    table.attrs["fast_path_tabulation_error"] = fast.tabulation_error
    return st, bad, with_tabulation(table, fast)


TABLE_ARTIFACT = "fit/aero_table.nc"
"""What the table's own checks name; the fit stage names the input to fix instead."""


def conditions_error(exc: InputError, vehicle, aero: AeroOptions) -> InputError:
    """A refusal of the table's interpolant (too few conditions for the method, not a
    full grid) naming what to fix: the manifest's ``aero.conditions`` (add runs) and the
    configuration's ``fit.aero.method`` (one the conditions support), not the table the
    stage could not build (issue 26)."""
    if exc.path != TABLE_ARTIFACT:
        return exc
    man, line = vehicle.where("aero.conditions")
    hint = ((exc.hint + "; ") if exc.hint else "") + (
        "or choose a method these conditions support: fit.aero.method in config.yaml, for "
        "this dataset alone dataset_overrides.<dataset>.fit.aero.method (linear needs a full "
        "grid of 2 levels per axis, cubic and pchip 4, rbf 10 scattered conditions)")
    return InputError(f"{exc.message} (fit.aero.method = {aero.method!r}; the conditions are "
                      "aero.conditions)", man, line, "aero.conditions", hint=hint)


def run_aero(ingest_dir: str | Path, out_dir: str | Path, steady: SteadyOptions,
             aero: AeroOptions, *, dataset_dir: str | Path | None = None) -> dict[str, Path]:
    """Steady coefficients, the aerodynamic table and its cross-validation.

    Parameters
    ----------
    ingest_dir : path
        ``data/processed/<dataset>/ingest/`` (histories, conditions, vehicle.json).
    out_dir : path
        ``data/processed/<dataset>/fit/``.
    steady, aero : SteadyOptions, AeroOptions
    dataset_dir : path, optional
        ``data/raw/<dataset>/``, only to name the raw Fluent report in a message;
        without it the message names the file where ingest read it.

    Returns
    -------
    dict
        ``steady``, ``table``, ``quality``, ``points``: the artifacts written.
    """
    ingest_dir, out_dir = Path(ingest_dir), Path(out_dir)
    hist_path = ingest_dir / "coefficient_histories.parquet"
    cond_path = ingest_dir / "conditions.parquet"
    veh_path = ingest_dir / VEHICLE_FILE
    require([hist_path, cond_path, veh_path], INGEST_HINT)
    vehicle = load_vehicle(veh_path)
    hist = pd.read_parquet(hist_path)
    conds = pd.read_parquet(cond_path).set_index("condition")
    up = read_parquet_meta(hist_path)

    def raw(rel: str) -> Path:
        return _raw_file(rel, ingest_dir, up, None if dataset_dir is None else Path(dataset_dir))

    st, bad, table = aero_table(hist, conds, vehicle, steady, aero, raw)
    try:
        quality, points = cross_validate(table, tuple(aero.cv_methods))
    except InputError as exc:
        raise conditions_error(exc, vehicle, aero) from None
    meta = provenance("fit", **input_record({p.name: p for p in (hist_path, cond_path,
                                                                  veh_path)}, out_dir),
                      dataset=up.get("dataset", vehicle.name),
                      dataset_sha256=up.get("dataset_sha256"),
                      options={"steady": steady.__dict__, "aero": aero.__dict__})
    out = {
        "steady": write_parquet(st, out_dir / "steady_coefficients.parquet", meta),
        "table": write_netcdf(table, out_dir / "aero_table.nc", meta),
        "quality": write_parquet(quality, out_dir / "aero_fit_quality.parquet", meta),
        "points": write_parquet(points, out_dir / "aero_fit_points.parquet", meta),
    }
    log.info("steady: %d values (%s), %d not converged; table %s, %d from symmetry",
             len(st), st["estimator"].value_counts().to_dict(), len(bad), dict(table.sizes),
             table.attrs["n_symmetry"])
    return out


def run_modal(ingest_dir: str | Path, out_dir: str | Path, options) -> Path:
    """The reduced modal basis and allocation matrices, ``fit/modal_basis.nc``.

    Reads ``ingest/mode_shapes.parquet``, ``ingest/modes.parquet`` and
    ``ingest/vehicle.json``; ``options`` is a :class:`pipeline.options.ModalBasisOptions`.
    """
    from .modal import build_modal_basis

    ingest_dir, out_dir = Path(ingest_dir), Path(out_dir)
    paths = [ingest_dir / "mode_shapes.parquet", ingest_dir / "modes.parquet",
             ingest_dir / VEHICLE_FILE]
    require(paths, INGEST_HINT)
    vehicle = load_vehicle(paths[2])
    shapes, modes = (pd.read_parquet(p) for p in paths[:2])
    ds = build_modal_basis(shapes, modes, vehicle, options)
    up = read_parquet_meta(paths[0])
    meta = provenance("fit", **input_record({p.name: p for p in paths}, out_dir),
                      dataset=up.get("dataset", vehicle.name),
                      dataset_sha256=up.get("dataset_sha256"),
                      options={"modal_basis": {k: list(v) if isinstance(v, tuple) else v
                                               for k, v in options.__dict__.items()}})
    out = write_netcdf(ds, out_dir / "modal_basis.nc", meta)
    log.info("modal basis: %d coordinates %s; rank(B0) = %s; uncontrollable: %s",
             ds.sizes["mode"], list(map(str, ds["mode"].values)), ds.attrs.get("B_rank"),
             ds.attrs.get("uncontrollable_channels"))
    log_mass_report(ds)
    return out


def log_mass_report(ds) -> None:
    """The mass checks and the mass sources side by side, into the stage's log: every
    inconsistency found, with its numbers (docs/modal_basis.md §4a-§4b)."""
    log.info("participation factors (%s) against the nodal recomputation: %s",
             ds.attrs["participation_about"], ds.attrs["participation_check"])
    bad = [b for b in ds.attrs["mass_inconsistencies"].split("; ") if b]
    src = ds.attrs["mass_properties_source"]
    for b in bad:
        log.warning("mass properties of the manifest (%s) against the nodal model: %s", src, b)
    log.info("mass properties against the nodal model: %d inconsistent beyond %g, largest "
             "%.3g", len(bad), ds.attrs["rigid_mass_rtol"], ds.attrs["rigid_mass_max_error"])
    log.info("added mass: %s", ds.attrs["added_mass_lamb_source"])
    tab = ds["mass_comparison"]
    units = ds["mass_entry_units"].values
    for e, u in zip(tab["mass_entry"].values, units):
        row = "  ".join(f"{c} {float(tab.sel(mass_entry=e, mass_column=c)):.6g}"
                        for c in tab["mass_column"].values
                        if np.isfinite(float(tab.sel(mass_entry=e, mass_column=c))))
        log.info("  %-5s (%s): %s", e, u, row)
    log.info("M_sys positive definite (smallest eigenvalue): %s",
             ds.attrs["M_sys_positive_definite"])
