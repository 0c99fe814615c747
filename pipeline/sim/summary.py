"""A run's own summary: the scalar metrics of one simulated case, from its Dataset.

Computed where the run is written (the sim stage stores them, computed in double
precision, in the file's ``case_metrics`` attribute before its histories are stored in
the precision ``sim_output`` asks) and read by the metrics stage
(pipeline.metrics.run_metrics), so that every metric is the same whatever the storage
precision of the histories.
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from .run_metrics import FIXED, M_RMS_POS, M_WRENCH, WRENCH_NAMES

STORED = "case_metrics"
"""The Dataset attribute holding the metrics as JSON (the sim stage writes it)."""

STEADY_S = 50.0


LOOP_METRICS = FIXED[M_RMS_POS:M_WRENCH]
"""The run-wide metrics the compiled loop accumulates (pipeline.sim.run_metrics): the
single case reads them from its Dataset's ``loop_metrics``, the batch computes the same."""
WRENCH_METRICS = WRENCH_NAMES
"""The loop's wrench metrics after its transient (pipeline.sim.run_metrics.TRANSIENT_S)."""


def case_metrics(ds: xr.Dataset) -> dict:
    """Scalar metrics of one simulated case: the loop's (``loop_metrics``, defined once in
    pipeline.sim.run_metrics), and what needs the histories (steady means over the last
    50 s, the thrust impulse, the observer's error against the theoretical fault, the
    correlations of yaw and pitch with the modes).

    A Dataset the sim stage wrote carries them in its ``case_metrics`` attribute, computed
    in double precision before its histories were stored in single
    (:func:`stored_metrics`): they are returned as stored, so that the metrics do not
    depend on the storage precision."""
    if STORED in ds.attrs:
        return json.loads(ds.attrs[STORED])
    t = ds["time"].values
    e = (ds["X_ref"] - ds["X"]).values
    e[:, 5] = (e[:, 5] + np.pi) % (2 * np.pi) - np.pi
    late = t >= t[-1] - STEADY_S
    theta = ds["X"].sel(channel="theta").values
    d = np.linalg.norm(ds["mount_displacement"].values, axis=2)  # (time, prop)
    f = ds["f"].values
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    loop = ({str(k): float(v) for k, v in zip(ds["metric"].values, ds["loop_metrics"].values)}
            if "loop_metrics" in ds else {})
    row = {
        "case": ds.attrs["case"], "controller": ds.attrs["controller"],
        "status": ds.attrs["status"], "completed": bool(ds.attrs["completed"]),
        "simulated_s": float(t[-1]),
        "stopped_at_s": float(ds.attrs.get("stopped_at_s", np.nan)),
        "stop_reason": str(ds.attrs.get("stop_reason", "ok")),
        # where it flew against its aerodynamic table (pipeline.sim.table_range)
        "outside_table_fraction": float(ds.attrs.get("outside_table_fraction", np.nan)),
        "outside_table_flagged": bool(ds.attrs.get("outside_table_flagged", 0)),
        "outside_table_reason": str(ds.attrs.get("outside_table_reason", "")),
        "feedforward": ds.attrs["feedforward"],
        "allocation": ds.attrs["allocation"], "initial": ds.attrs["initial"],
        **{k: loop.get(k, np.nan) for k in LOOP_METRICS},
        "steady_pitch_rad": float(theta[late].mean()),
        "pitch_std_last50s_rad": float(theta[late].std()),
        "thrust_impulse_N_s": float(f.sum(axis=1).sum() * dt),
        "rhs_evaluations": int(ds.attrs["rhs_evaluations"]),
        "wall_time_s": float(ds.attrs["wall_time_s"]),
        "integrator": ds.attrs["integrator"],
    }
    for i, p in enumerate(map(str, ds["propeller"].values)):
        row[f"rms_disp_{p}_m"] = loop.get(f"rms_disp_{p}_m", np.nan)
        row[f"max_disp_{p}_m"] = loop.get(f"max_disp_{p}_m", np.nan)
        row[f"steady_disp_{p}_m"] = float(d[late, i].mean())
    for m in map(str, ds["mode"].values):
        qm = ds["q"].sel(mode=m).values
        row[f"rms_{m}"] = loop.get(f"rms_{m}", np.nan)
        row[f"max_abs_{m}"] = loop.get(f"max_abs_{m}", np.nan)
        row[f"steady_{m}"] = float(qm[late].mean())
        row[f"std_last50s_{m}"] = float(qm[late].std())
    # the thrust's wrenches after the transient (the loop's: applied, the theoretical
    # fault, the observer's error against it); the observer's error is NaN without one
    for k in WRENCH_METRICS:
        row[k] = loop.get(k, np.nan)
    if not ds.attrs.get("observer"):
        for k in WRENCH_METRICS:
            if k.startswith("observer_"):
                row[k] = float("nan")
    scale = row["applied_rms_force_N"] + row["applied_rms_moment_N_m"] / 10.0
    row["observer_rms_error_rel"] = float(
        (row["observer_rms_error_force_N"] + row["observer_rms_error_moment_N_m"] / 10.0)
        / max(scale, 1e-9))
    psi_e = e[:, 5]
    for m in map(str, ds["mode"].values):
        qm = ds["q"].sel(mode=m).values
        for name, sig in (("yaw", psi_e), ("pitch", theta)):
            c = np.corrcoef(sig, qm)[0, 1] if qm.std() > 0 and sig.std() > 0 else np.nan
            row[f"corr_{name}_{m}"] = float(c)
    return row


def stored_metrics(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` with its metrics (:func:`case_metrics`, from its histories as they are now)
    in the ``case_metrics`` attribute as JSON, for the sim stage to write before it
    stores the histories in a lower precision."""
    ds = ds.copy()
    ds.attrs.pop(STORED, None)
    ds.attrs[STORED] = json.dumps(case_metrics(ds), default=float)
    return ds
