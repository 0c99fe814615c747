"""Figures of the linear analysis (issue 18 §4): Campbell-type diagrams, margins against
speed, singular-value responses, the allocation's conditioning along the runs. Every axis
carries its unit."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ..figures import matplotlib as _mpl  # noqa: F401  (selects the Agg backend)
from ..figures.results import _save
from .model import CONTROLLER_LABELS, RIGID_LABELS

FIGURES = ("analysis_campbell.png", "analysis_margins.png", "analysis_sigma.png",
           "analysis_allocation.png")
"""The figures of the rule ``analysis_report`` (captions: workflow/report/figures/)."""

_RIGID_COLORS = dict(zip(RIGID_LABELS, ["#1f77b4", "#17becf", "#2ca02c", "#9467bd",
                                        "#8c564b", "#e377c2"]))
_CTRL_COLORS = dict(zip(CONTROLLER_LABELS, ["#7f7f7f", "#bcbd22", "#000000"]))
_MODE_COLORS = ["#d62728", "#ff7f0e", "#ffbb78", "#ff9896", "#c49c94", "#f7b6d2"]


def _colors(labels: list[str]) -> dict:
    out = {**_RIGID_COLORS, **_CTRL_COLORS}
    modes = [lb for lb in labels if lb not in out]
    for i, m in enumerate(modes):
        out[m] = _MODE_COLORS[i % len(_MODE_COLORS)]
    return out


def _shown(analysis: dict[str, xr.Dataset], key_cases) -> list[str]:
    shown = [c for c in key_cases if c in analysis]
    return shown or sorted(analysis)[:4]


def campbell(analysis: dict[str, xr.Dataset], key_cases, target: Path) -> Path:
    """Frequency, damping ratio and growth rate of every closed-loop eigenvalue against the
    speed, coloured by the state it moves most, one column per key case."""
    cases = _shown(analysis, key_cases)
    fig, axes = plt.subplots(3, len(cases), figsize=(4.2 * len(cases), 10), squeeze=False,
                             constrained_layout=True, sharex=True)
    seen: dict[str, object] = {}
    for j, name in enumerate(cases):
        a = analysis[name]
        labels = list(map(str, a["label"].values))
        col = _colors(labels)
        V = a["speed"].values
        fr, zeta, g = (a["eigen_frequency"].values, a["damping_ratio"].values,
                       a["growth_rate"].values)
        lab = a["eigen_label"].values.astype(str)
        nyq = 0.5 / float(a.attrs["Ts_s"])
        neutral = float(a.attrs["neutral_growth_1_s"])
        VV = np.broadcast_to(V[:, None], g.shape)
        keep = np.isfinite(g) & (g >= -50)  # deadbeat or sampling-fast states left out
        osc = keep & (fr > 1e-3) & (fr < 0.45 * nyq)
        for lb in np.unique(lab[keep]):
            for unstable in (False, True):
                m = keep & (lab == lb) & ((g > neutral) == unstable)
                if not m.any():
                    continue
                kw = dict(color=col.get(lb, "#333333"), s=22, linewidths=1.2, zorder=3,
                          edgecolors="red" if unstable else "none")
                mo, mr = m & osc, m & ~osc
                if mo.any():
                    h = axes[0, j].scatter(VV[mo], fr[mo], **kw)
                    axes[1, j].scatter(VV[mo], zeta[mo], **kw)
                    axes[2, j].scatter(VV[mo], g[mo], marker="o", **kw)
                    seen.setdefault(lb, h)
                if mr.any():
                    h = axes[2, j].scatter(VV[mr], g[mr], marker="X" if unstable else "x",
                                           **{**kw, "edgecolors": "red" if unstable else None})
                    seen.setdefault(lb, h)
        for fm, mname in zip(a["coupled_frequency_hz"].values,
                             a["coupled_mode_label"].values.astype(str)):
            axes[0, j].axhline(fm, color="0.6", lw=0.7, ls=":")
            axes[0, j].text(V.max(), fm, f" {mname}", fontsize=7, va="bottom", color="0.4")
        axes[0, j].set_yscale("log")
        axes[0, j].set_title(f"{name}\n(first unstable: " + (
            f"{a.attrs['crossing_speed_m_s']:.3g} m/s)" if np.isfinite(
                a.attrs["crossing_speed_m_s"]) else "none)"), fontsize=10)
        axes[1, j].axhline(0, color="k", lw=0.6)
        axes[1, j].set_ylim(-1.05, 1.05)
        axes[2, j].axhline(0, color="k", lw=0.6)
        axes[2, j].set_yscale("symlog", linthresh=1e-3)
        axes[2, j].set_xlabel("airspeed (m/s)")
    axes[0, 0].set_ylabel("eigen frequency (Hz)")
    axes[1, 0].set_ylabel("damping ratio (1)")
    axes[2, 0].set_ylabel("growth rate Re(s) (1/s)")
    fig.legend(list(seen.values()), list(seen.keys()), loc="outside right upper",
               title="moves most", fontsize=8)
    fig.suptitle("Closed-loop eigenvalues against airspeed (o oscillatory, x real; red edge: "
                 "unstable; dotted: the plant's free-free elastic frequencies)", fontsize=11)
    return _save(fig, target)


def _distinct(analysis: dict[str, xr.Dataset]) -> list[str]:
    return [n for n in sorted(analysis) if "shared_with" not in analysis[n].attrs]


def margins(analysis: dict[str, xr.Dataset], key_cases, target: Path) -> Path:
    """The smallest loop-at-a-time disk, gain and phase margins and the MIMO disk margin at
    the plant input against the speed (speeds where the closed loop is unstable have none)."""
    cases = _distinct(analysis)
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), constrained_layout=True, sharex=True)
    panels = [("min_disk_margin", "loop-at-a-time disk margin alpha (1)", axes[0, 0]),
              ("mimo_disk_margin", "MIMO disk margin alpha (1)", axes[0, 1]),
              ("min_gain_margin_upper_db", "loop-at-a-time gain margin (dB)", axes[1, 0]),
              ("min_phase_margin_deg", "loop-at-a-time phase margin (deg)", axes[1, 1])]
    cmap = plt.get_cmap("tab10")
    never = []
    drawn = 0
    for name in cases:
        a = analysis[name]
        V = a["speed"].values
        if not np.isfinite(a["min_disk_margin"].values.astype(float)).any():
            never.append(name)
            continue
        bold = name in key_cases
        color = cmap(drawn % 10)
        ls = "-" if drawn < 10 else "--"
        drawn += 1
        for var, _, ax in panels:
            y = a[var].values.astype(float)
            top = np.isinf(y)
            y = np.where(top, np.nan, y)
            ax.plot(V, y, "o", ls=ls, color=color, lw=2.2 if bold else 1.2,
                    ms=5 if bold else 3, label=name if var == "min_disk_margin" else None)
            if top.any():  # an infinite gain margin: a triangle at the top
                ax.plot(V[top], np.full(top.sum(), 0.98), "^", color=color, ms=6,
                        transform=ax.get_xaxis_transform(), clip_on=False)
    for _, lab, ax in panels:
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3, which="both")
    for ax in axes[1]:
        ax.set_xlabel("airspeed (m/s)")
    for ax in axes[0]:
        if ax.has_data():
            ax.set_yscale("log")
    if never:
        axes[0, 0].text(0.02, 0.02, "no stable speed (no margins):\n" + "\n".join(
            ", ".join(never[i:i + 3]) for i in range(0, len(never), 3)), fontsize=7,
            transform=axes[0, 0].transAxes, va="bottom",
            bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "0.7"})
    if drawn:
        fig.legend(loc="outside right upper", fontsize=8, title="case (stable speeds)")
    fig.suptitle("Stability margins at the plant input against airspeed\n(the smallest over the "
                 "thrust channels; triangles at the top: an infinite gain margin)", fontsize=11)
    return _save(fig, target)


def sigma(analysis: dict[str, xr.Dataset], key_cases, target: Path) -> Path:
    """At each key case's own speed: sigma_max of gust -> mount displacement and of a thrust
    disturbance -> modal coordinates (closed loop; the open plant dotted), and of the input
    sensitivity, with the plant's free-free elastic frequencies marked."""
    cases = _shown(analysis, key_cases)
    fig, axes = plt.subplots(1, 3, figsize=(16, 5), constrained_layout=True)
    cmap = plt.get_cmap("tab10")
    for i, name in enumerate(cases):
        a = analysis[name]
        k = int(np.argmin(np.abs(a["speed"].values - float(a.attrs["case_speed_m_s"]))))
        f = a["frequency"].values
        st = str(a["stability"].values[k])
        ls = "-" if st != "unstable" else "--"
        lab = f"{name} ({st}, {a['speed'].values[k]:g} m/s)"
        axes[0].loglog(f, a["sigma_gust_mount"].values[k, :, 0], ls, color=cmap(i), label=lab)
        axes[1].loglog(f, a["sigma_thrust_modal"].values[k, :, 0], ls, color=cmap(i), label=lab)
        if i == 0:
            axes[1].loglog(f, a["sigma_thrust_modal_plant"].values[k, :, 0], ":", color="k",
                           lw=1.2, label="open plant (no control)")
        axes[2].loglog(f, a["sensitivity_sv_max"].values[k], ls, color=cmap(i), label=lab)
    a = analysis[cases[0]]
    for ax in axes:
        for fm, mname in zip(a["coupled_frequency_hz"].values,
                             a["coupled_mode_label"].values.astype(str)):
            ax.axvline(fm, color="0.6", lw=0.7, ls=":")
            ax.text(fm, 1.0, mname, transform=ax.get_xaxis_transform(), fontsize=7,
                    rotation=90, va="top", ha="right", color="0.4")
        ax.set_xlabel("frequency (Hz)")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("sigma_max: gust -> mount displacement (m per m/s)")
    axes[1].set_ylabel("sigma_max: thrust -> modal coordinates (m kg^1/2 per N)")
    axes[2].set_ylabel("sigma_max of the input sensitivity S (1)")
    axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=7)
    fig.suptitle("Singular-value frequency responses of the closed loop at each case's speed "
                 "(dashed: an unstable loop's transfer function, not a steady response)",
                 fontsize=11)
    return _save(fig, target)


def allocation(runs: dict[str, dict], analysis: dict[str, xr.Dataset], key_cases,
               target: Path) -> Path:
    """The singular values of the B each controller allocates with along its run and the
    gain of its pseudo-inverse, beside the loop's sensitivity peak against speed."""
    fig, axes = plt.subplots(1, 3, figsize=(16, 5), constrained_layout=True)
    cmap = plt.get_cmap("tab10")
    shown = _shown(analysis, key_cases)
    color = {n: cmap(k) for k, n in enumerate(shown)}
    for i, (name, r) in enumerate(runs.items()):
        t, sv = r["t"], r["sv"]
        kept = sv > r["tol"][:, None]  # what the pseudo-inverse inverts
        for j in range(sv.shape[1]):
            if not kept[:, j].any():
                continue
            axes[0].semilogy(t, np.where(kept[:, j], sv[:, j], np.nan), color=color.get(name),
                             lw=1.6 - 0.6 * i / max(len(runs), 1), ls=["-", "--", ":"][i % 3],
                             label=f"{name} ({r['kind']})" if j == 0 else None)
        axes[1].semilogy(t, r["gain"], color=color.get(name), label=name)
    axes[0].set_xlabel("time (s)")
    axes[0].set_ylabel("singular values of B (mixed: N, N m, modal force per N)")
    axes[0].set_title("the allocation matrix along the run (singular values the "
                      "pseudo-inverse inverts)", fontsize=10)
    axes[0].legend(fontsize=7)
    axes[1].set_xlabel("time (s)")
    axes[1].set_ylabel("pseudo-inverse gain |B^+| (N per unit demand)")
    axes[1].set_title("what the pseudo-inverse multiplies the demand by", fontsize=10)
    axes[1].legend(fontsize=7)
    for name in shown:
        a = analysis[name]
        peak = np.nanmax(a["sensitivity_sv_max"].values, axis=1)
        ok = a["stability"].values.astype(str) != "unstable"
        V = a["speed"].values
        axes[2].semilogy(V, np.where(ok, peak, np.nan), "o-", color=color[name], label=name)
        axes[2].semilogy(V, np.where(~ok, peak, np.nan), "x--", color=color[name])
    axes[2].set_xlabel("airspeed (m/s)")
    axes[2].set_ylabel("max over frequency of sigma_max(S) (1)")
    axes[2].set_title("input sensitivity peak (x: unstable loop)", fontsize=10)
    axes[2].legend(fontsize=7)
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    fig.suptitle("Allocation conditioning beside the loop's sensitivity", fontsize=11)
    return _save(fig, target)


def allocation_along_run(sim: xr.Dataset, mounts, deformed: bool, rows: int,
                         step_s: float = 1.0) -> dict:
    """Singular values of the controller's B at the run's modal coordinates every step_s
    (its own model of the mounts; undeformed when it allocates with B0), and |B^+|."""
    from ..core.geometry import allocation_matrix

    t = sim["time"].values
    q = sim["q"].values
    k = max(int(round(step_s / float(t[1] - t[0]))), 1) if t.size > 1 else 1
    idx = np.arange(0, t.size, k)
    svs, gains, tols = [], [], []
    for i in idx:
        B = allocation_matrix(mounts, np.ascontiguousarray(q[i]), 1 if deformed else 0)[:rows]
        s = np.linalg.svd(B, compute_uv=False)
        tol = max(B.shape) * np.finfo(float).eps * s[0]
        svs.append(s)
        tols.append(tol)
        gains.append(1.0 / s[s > tol][-1] if np.any(s > tol) else math.nan)
    return {"t": t[idx], "sv": np.array(svs), "gain": np.array(gains), "tol": np.array(tols),
            "kind": "deformed B" if deformed else "undeformed B0"}
