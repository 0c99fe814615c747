"""Figures of the fit artifacts: cross-validation quality of the aerodynamic interpolants.

Drawn by the figures stage from ``fit/aero_fit_quality.parquet`` and
``fit/aero_fit_points.parquet`` (:func:`pipeline.fit.cross_validation.cross_validate`).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..io import atomic_path
from . import matplotlib as _mpl  # noqa: F401  (selects the Agg backend)

COEFS = ["cx", "cy", "cz", "cl", "cm", "cn"]
STATS = ("RMS", "max")


def aero_fit_errors(quality: pd.DataFrame, pointwise: pd.DataFrame) -> pd.DataFrame:
    """The bars of :func:`aero_fit_quality`: per method and statistic (RMS, max), the
    cross-validation error of each coefficient in % of its range.

    Grid methods over the left-out alpha and beta slices (the slices every method
    could leave out), rbf over its left-out conditions.

    Returns
    -------
    DataFrame
        Columns method, stat, cx..cn; methods in the order of ``quality``.
    """
    rng = quality.drop_duplicates("coefficient").set_index("coefficient")["range"]
    common = pointwise[pointwise["left_out"].isin(["alpha", "beta", "condition"])]
    rows = []
    for m in dict.fromkeys(quality["method"]):
        e = common.loc[common["method"] == m, COEFS].abs()
        for stat in STATS:
            v = np.sqrt((e**2).mean()) if stat == "RMS" else e.max()
            rows.append({"method": m, "stat": stat,
                         **dict(zip(COEFS, 100 * v / rng[COEFS].to_numpy()))})
    return pd.DataFrame(rows, columns=["method", "stat", *COEFS])


def aero_fit_quality(quality: pd.DataFrame, pointwise: pd.DataFrame, chosen: str,
                     target: Path) -> Path:
    """RMS and max cross-validation error per coefficient and method, in % of range.

    Grid methods are compared on the slices every method could leave out
    (alpha and beta; cubic and pchip cannot drop a slice of a 4-value V axis);
    the rbf bars are its leave-one-condition-out errors (:func:`aero_fit_errors`).
    ``chosen`` (the table's ``method``, the one the simulation uses) is outlined.
    """
    bars = aero_fit_errors(quality, pointwise)
    methods = list(dict.fromkeys(bars["method"]))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    w = 0.8 / len(methods)
    x = np.arange(len(COEFS))
    for stat, ax in zip(STATS, axes):
        for i, m in enumerate(methods):
            v = bars.loc[(bars["method"] == m) & (bars["stat"] == stat), COEFS].to_numpy()[0]
            ax.bar(x + (i - (len(methods) - 1) / 2) * w, v, w,
                   label=m + (" (used by the simulation)" if m == chosen else ""),
                   edgecolor="k" if m == chosen else "none", linewidth=1.5)
        ax.set_xticks(x, COEFS)
        ax.set_xlabel("coefficient")
        ax.set_ylabel(f"{stat} cross-validation error [% of coefficient range]")
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend()
    fig.suptitle("Aerodynamic table: leave-one-out error (grid methods: interior alpha/beta "
                 "slices left out; rbf: one condition left out)")
    with atomic_path(target) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return target
