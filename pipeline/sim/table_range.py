"""Where a case flies against its aerodynamic table's range (issue 26, class 4).

The compiled loop looks the coefficients up in the fitted table and clamps every
(V, alpha, beta) outside it to its edge (``fit/aero_table.nc``: ``out_of_envelope:
clamp``): a run far outside its table is an extrapolation by constant coefficients,
and its status alone would say ``ok``. Here, in Python and outside the compiled code:

- :func:`check_speeds`, at the case's setup: the speed it is commanded to fly (the
  track's, or the open loop's trim speed) must lie in the table's speed range, and
  the speed it starts at must not lie above it (a start from rest lies below: the
  dynamic pressure is then small and the loads with it); otherwise the case is refused
  naming the option (``outside_table: refuse``, the default) or runs flagged
  (``outside_table: flag``);
- :func:`table_range_variables`, from the recorded history (airspeed, alpha, beta at
  every sample): which samples lay outside the table on which axis, the fractions, and
  the flag of a case beyond ``max_outside_fraction`` of its samples, into the sim
  artifact (variables and attributes), whence the metrics and the report.

The batch path (sweeps, ensembles) keeps no history: its cases are checked at setup
only (the fractions need one accumulator in the compiled loop).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..errors import ConfigError

AXES = ("V", "alpha", "beta")
UNITS = {"V": "m/s", "alpha": "rad", "beta": "rad"}
RTOL = 1e-9
"""A value this close to the table's edge (relative to the axis's span) is inside."""


def ranges(table: xr.Dataset) -> dict[str, tuple[float, float]]:
    """(lowest, highest) of each axis of the table: V (m/s), alpha and beta (rad)."""
    return {a: (float(table[a].values.min()), float(table[a].values.max())) for a in AXES}


class OutsideTableError(ConfigError):
    """A case whose commanded or initial speed lies outside its aerodynamic table."""


def check_speeds(table: xr.Dataset, speed_m_s: float, initial_m_s: float, rc, name: str
                 = "case") -> str:
    """Refuse a case flying outside its table's speeds (``case.outside_table: refuse``).

    Parameters
    ----------
    table : xarray.Dataset
        ``fit/aero_table.nc``.
    speed_m_s : float
        The commanded speed: the track's (``reference_velocity_m_s``, or
        ``reference_speed_m_s``), the open loop's trim speed (``initial_speed_m_s``).
    initial_m_s : float
        The speed at t = 0 (the commanded one on the track, 0 from rest).
    rc : pipeline.options.ResolvedCase
        The case (its ``outside_table`` policy; ``given``, the options, names the key).
    name : str
        The case's name (``cases.<name>`` in the message).

    Returns
    -------
    str
        Empty, or the reason (for ``outside_table: flag``).

    Raises
    ------
    OutsideTableError
        Naming the option that sets the speed.
    """
    lo, hi = ranges(table)["V"]
    tol = RTOL * max(hi - lo, 1.0)
    given = rc.given
    if given.get("initial_speed_m_s") is not None and str(rc.controller) == "open_loop":
        key = "initial_speed_m_s"
    elif given.get("reference_speed_m_s") is not None:
        key = "reference_speed_m_s"
    else:
        key = "reference_velocity_m_s"
    why = ""
    if not lo - tol <= speed_m_s <= hi + tol:
        why = f"commanded speed {speed_m_s:.4g} m/s"
    elif initial_m_s > hi + tol:
        why = f"initial speed {initial_m_s:.4g} m/s"
    if not why:
        return ""
    reason = (f"{why} outside the aerodynamic table's speeds {lo:g} to {hi:g} m/s (the "
              "fitted table clamps it: the run would fly on the edge's coefficients)")
    if str(rc.outside_table) == "flag":
        return reason
    raise OutsideTableError(f"cases.{name}.{key}: {reason}; expected a speed the FSI runs cover",
                       "config.yaml", column=f"cases.{name}.{key}",
                       hint="fly the case inside the table (for one dataset: "
                            "dataset_overrides.<dataset>.cases), add FSI runs at that speed, "
                            "or set outside_table: flag to run it flagged")


def table_range(V: np.ndarray, alpha: np.ndarray, beta: np.ndarray, table: xr.Dataset,
                max_fraction: float, setup_reason: str = "") -> tuple[dict, dict]:
    """Where a run flew against the table (module docstring), from its recorded airspeed
    V (m/s), alpha and beta (rad) at every sample: (variables, attributes) of its Dataset.

    Variable ``outside_table`` (time, table_axis) int8, 1 where the sample's V, alpha or
    beta lay outside the table's range (clamped look-up). Attributes:
    ``outside_table_fraction`` (samples outside on any axis), ``outside_table_fraction_V``
    ... ``_beta``, ``outside_table_max_fraction`` (the case's limit, ``max_fraction``),
    ``outside_table_flagged`` (1 beyond it, or when the setup flagged the speed),
    ``outside_table_reason``, and the table's ranges ``table_V_range_m_s``,
    ``table_alpha_range_rad``, ``table_beta_range_rad``.
    """
    rg = ranges(table)
    vals = {"V": np.asarray(V), "alpha": np.asarray(alpha), "beta": np.asarray(beta)}
    out = np.zeros((vals["V"].size, len(AXES)), dtype=np.int8)
    for k, a in enumerate(AXES):
        lo, hi = rg[a]
        tol = RTOL * max(hi - lo, 1.0)
        v = vals[a]
        out[:, k] = ((v < lo - tol) | (v > hi + tol)).astype(np.int8)
    n = max(out.shape[0], 1)
    frac = {a: float(out[:, k].sum() / n) for k, a in enumerate(AXES)}
    anyf = float(out.any(axis=1).sum() / n)
    limit = float(max_fraction)
    reasons = [setup_reason] if setup_reason else []
    if anyf > limit:
        worst = max(frac, key=frac.get)
        reasons.append(f"{100 * anyf:.3g} % of the samples outside the aerodynamic table "
                       f"(beyond {100 * limit:g} %; most on {worst}: {100 * frac[worst]:.3g} %)")
    variables = {"outside_table": (("time", "table_axis"), out, {
        "units": "1", "long_name": "1: the sample's V, alpha or beta outside the aerodynamic "
        "table's range (the look-up clamped to its edge)"}),
        "table_axis": (("table_axis",), list(AXES), {"long_name": "axis of the table"})}
    attrs = {
        "outside_table_fraction": anyf,
        **{f"outside_table_fraction_{a}": frac[a] for a in AXES},
        "outside_table_max_fraction": limit,
        "outside_table_flagged": int(bool(reasons)),
        "outside_table_reason": "; ".join(reasons),
        "table_V_range_m_s": list(rg["V"]), "table_alpha_range_rad": list(rg["alpha"]),
        "table_beta_range_rad": list(rg["beta"]),
    }
    return variables, attrs
