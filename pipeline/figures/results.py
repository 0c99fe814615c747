"""Figures of the FSI data and of the simulations (the analogues of paper Figs. 4-5, 10-19).

Every axis carries its unit; legends name the cases as the paper does (CMD for
the reference, TTC, SEC). Written atomically as PNG.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import xarray as xr

from ..io import atomic_path
from . import matplotlib as _mpl  # noqa: F401  (selects the Agg backend)

COEFS = ["cx", "cy", "cz", "cl", "cm", "cn"]
LABEL = {"ttc": "TTC", "sec": "SEC", "sec_pitch": "SEC + pitch control"}


def _save(fig, target: Path) -> Path:
    with atomic_path(target) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    return target


def fsi_convergence(hist: pd.DataFrame, steady: pd.DataFrame, condition: str,
                    target: Path) -> Path:
    """Paper Fig. 5: the six coefficient histories of one condition, steady value dashed."""
    h = hist[hist["condition"] == condition]
    s = steady[steady["condition"] == condition].set_index("coefficient")
    fig, axes = plt.subplots(2, 3, figsize=(12, 6), sharex=True, constrained_layout=True)
    for ax, c in zip(axes.ravel(), COEFS):
        g = h[h["coefficient"] == c]
        ax.plot(g["time"], g["value"], lw=1.2, label="FSI history")
        ax.axhline(s.loc[c, "value"], color="r", ls="--", lw=1,
                   label=f"steady ({s.loc[c, 'estimator']})")
        ax.axvspan(s.loc[c, "window_start_s"], s.loc[c, "window_end_s"], color="0.9",
                   label="last full period")
        ax.set_ylabel(f"{c} [-]")
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("flow time [s]")
    axes[0, 0].legend(fontsize=8)
    r = h.iloc[0]
    fig.suptitle(f"FSI convergence, {condition}: V = {r.V:g} m/s, alpha = "
                 f"{np.degrees(r.alpha):.0f} deg, beta = {np.degrees(r.beta):.0f} deg")
    return _save(fig, target)


def monitor_deformation(mon: pd.DataFrame, conditions: list[str], target: Path) -> Path:
    """Paper Fig. 4: deformation magnitude at the monitor points during the FSI runs."""
    points = list(dict.fromkeys(mon["point"].astype(str)))
    fig, axes = plt.subplots(1, len(points), figsize=(4.5 * len(points), 4),
                             constrained_layout=True, squeeze=False)
    for ax, p in zip(axes[0], points):
        for c in conditions:
            g = mon[(mon["condition"] == c) & (mon["point"] == p)]
            ax.plot(g["time"], 1e3 * g["displacement"], label=c)
        ax.set_title(p)
        ax.set_xlabel("flow time [s]")
        ax.set_ylabel("deformation d [mm]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Hull deformation at the monitor points during the FSI runs")
    return _save(fig, target)


def aero_table(table: xr.Dataset, target: Path) -> Path:
    """The fitted tables against alpha at beta = 0 and against beta at alpha = 0, per V,
    FSI samples as markers and symmetry-filled points as open markers."""
    fig, axes = plt.subplots(2, 6, figsize=(18, 6), constrained_layout=True)
    V = table["V"].values
    colors = plt.cm.viridis(np.linspace(0, 0.9, V.size))
    A, B = table["alpha"].values, table["beta"].values
    a_f = np.linspace(A.min(), A.max(), 81)
    b_f = np.linspace(B.min(), B.max(), 81)
    from ..fit.aero_table import AeroInterpolant

    interp = AeroInterpolant(table, method=table.attrs.get("method", "cubic"))
    for j, c in enumerate(COEFS):
        for k, v in enumerate(V):
            fa = interp(v, a_f, 0.0)[:, j]
            fb = interp(v, 0.0, b_f)[:, j]
            axes[0, j].plot(np.degrees(a_f), fa, color=colors[k], label=f"V = {v:g} m/s")
            axes[1, j].plot(np.degrees(b_f), fb, color=colors[k])
            sa = table[c].sel(V=v, beta=0.0)
            axes[0, j].plot(np.degrees(table["alpha"]), sa, "o", color=colors[k], ms=4)
            sb = table[c].sel(V=v, alpha=0.0)
            src = table["source"].sel(V=v, alpha=0.0).values
            axes[1, j].plot(np.degrees(table["beta"])[src == 0], sb.values[src == 0], "o",
                            color=colors[k], ms=4)
            axes[1, j].plot(np.degrees(table["beta"])[src == 1], sb.values[src == 1], "o",
                            mfc="none", color=colors[k], ms=4)
        axes[0, j].set_xlabel("alpha [deg] (beta = 0)")
        axes[1, j].set_xlabel("beta [deg] (alpha = 0)")
        for i in range(2):
            axes[i, j].set_ylabel(f"{c} [-]")
            axes[i, j].grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"Aerodynamic tables ({interp.method}); filled: FSI conditions, open: "
                 "mirrored by lateral symmetry")
    return _save(fig, target)


def mode_shapes(shapes: pd.DataFrame, modes: pd.DataFrame, basis: xr.Dataset,
                target: Path, scale: float = 0.0) -> Path:
    """The selected modes: the deformed hull outline (side and top views) per coordinate."""
    coords = list(map(str, basis["mode"].values))
    fig, axes = plt.subplots(len(coords), 2, figsize=(12, 2.6 * len(coords)),
                             constrained_layout=True, squeeze=False)
    for i, q in enumerate(coords):
        m = int(basis["source_mode"].sel(mode=q))
        comp = str(basis["component"].sel(mode=q).values)
        s = shapes[shapes["mode"] == m]
        x = s["x"].to_numpy()
        u = s[["ux", "uy", "uz"]].to_numpy().copy()
        if comp in ("y", "z"):
            keep = "xyz".index(comp)
            u[:, [k for k in range(3) if k != keep]] = 0.0
        amp = scale or 2.0 / max(np.abs(u).max(), 1e-12)  # 2 m at the largest
        st = basis["station_x"].values
        for ax, (k, name) in zip(axes[i], ((2, "side view, z down"), (1, "top view, y"))):
            other = s["z"] if k == 2 else s["y"]
            ax.scatter(x, other, s=1, color="0.75", label="undeformed")
            ax.scatter(x + amp * u[:, 0], other + amp * u[:, k], s=1,
                       c=np.linalg.norm(u, axis=1), cmap="jet", label="deformed")
            ax.plot(st, amp * basis["phi_station"].sel(mode=q).values[:, k], "k-", lw=1,
                    label="hull axis")
            ax.set_xlabel("body x [m]")
            ax.set_ylabel(("z" if k == 2 else "y") + " [m]")
            ax.set_title(f"{q}: mode {m}, {basis['frequency_hz'].sel(mode=q).item():.3f} Hz, "
                         f"{name}, x{amp:.0f} exaggeration")
            ax.set_aspect("equal")
            if k == 2:
                ax.invert_yaxis()
    axes[0, 0].legend(fontsize=7, markerscale=6)
    return _save(fig, target)


def _t(ds):
    return ds["time"].values


def tracking(cases: dict[str, xr.Dataset], target: Path) -> Path:
    """Paper Fig. 11-12: trajectory and position/attitude against the reference (CMD)."""
    fig = plt.figure(figsize=(14, 8), constrained_layout=True)
    gs = fig.add_gridspec(3, 3)
    ax0 = fig.add_subplot(gs[:, 0])
    first = next(iter(cases.values()))
    ref = first["X_ref"].values
    ax0.plot(ref[:, 1], ref[:, 0], "k--", label="CMD")
    for name, ds in cases.items():
        p = ds["position"].values
        ax0.plot(p[:, 1], p[:, 0], label=LABEL.get(name, name))
    ax0.set_xlabel("east y [m]")
    ax0.set_ylabel("north x [m]")
    ax0.set_title("trajectory")
    ax0.legend(fontsize=8)
    ax0.grid(alpha=0.3)
    chans = [("x", "m", 1), ("y", "m", 1), ("z", "m", 1), ("phi", "deg", 180 / np.pi),
             ("theta", "deg", 180 / np.pi), ("psi", "deg", 180 / np.pi)]
    for i, (c, u, f) in enumerate(chans):
        ax = fig.add_subplot(gs[i % 3, 1 + i // 3])
        ax.plot(_t(first), f * _angle(first["X_ref"].sel(channel=c).values, c), "k--",
                label="CMD")
        for name, ds in cases.items():
            ax.plot(_t(ds), f * _angle(ds["X"].sel(channel=c).values, c),
                    label=LABEL.get(name, name))
        ax.set_ylabel(f"{c} [{u}]")
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    fig.suptitle("Trajectory tracking")
    return _save(fig, target)


def _angle(v: np.ndarray, channel: str) -> np.ndarray:
    """The heading unwrapped (a turn through +-180 deg is not a jump); other channels as
    they are."""
    return np.unwrap(v) if channel == "psi" else v


def elastic(cases: dict[str, xr.Dataset], target: Path, title: str) -> Path:
    """Paper Figs. 10, 13-14: mount displacement and modal coordinates per case."""
    first = next(iter(cases.values()))
    modes = list(map(str, first["mode"].values))
    props = list(map(str, first["propeller"].values))
    fig, axes = plt.subplots(2, max(len(modes), 3), figsize=(16, 7), constrained_layout=True,
                             squeeze=False)
    for j, q in enumerate(modes):
        ax = axes[0, j]
        for name, ds in cases.items():
            ax.plot(_t(ds), ds["q"].sel(mode=q), label=LABEL.get(name, name))
        ax.set_title(q)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"{q} [m kg^1/2]")
        ax.grid(alpha=0.3)
    for j, p in enumerate(props[:3]):
        ax = axes[1, j]
        for name, ds in cases.items():
            d = np.linalg.norm(ds["mount_displacement"].sel(propeller=p).values, axis=1)
            ax.plot(_t(ds), 1e3 * d, label=LABEL.get(name, name))
        ax.set_title(f"mount {p} (and its mirror)")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("|d_i| [mm]")
        ax.grid(alpha=0.3)
    for j in range(3, axes.shape[1]):
        axes[1, j].axis("off")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, target)


def thrust(cases: dict[str, xr.Dataset], target: Path, f_max: float) -> Path:
    """Paper Figs. 15-16: propeller thrust and vectoring angle, commanded and applied."""
    props = list(map(str, next(iter(cases.values()))["propeller"].values))
    fig, axes = plt.subplots(2 * len(cases), len(props),
                             figsize=(3.4 * len(props), 3.2 * 2 * len(cases)),
                             constrained_layout=True, squeeze=False, sharex=True)
    for r, (name, ds) in enumerate(cases.items()):
        for j, p in enumerate(props):
            a = axes[2 * r, j]
            a.plot(_t(ds), ds["f_cmd"].sel(propeller=p).clip(max=3 * f_max), lw=0.8,
                   label="commanded (clipped at 3 f_max)")
            a.plot(_t(ds), ds["f"].sel(propeller=p), lw=0.8, label="applied")
            a.axhline(f_max, color="r", ls=":", label="limit")
            a.set_title(f"{LABEL.get(name, name)}: {p}")
            a.set_ylabel("f [N]")
            b = axes[2 * r + 1, j]
            b.plot(_t(ds), np.degrees(ds["mu_cmd"].sel(propeller=p)), lw=0.8, label="commanded")
            b.plot(_t(ds), np.degrees(ds["mu"].sel(propeller=p)), lw=0.8, label="applied")
            b.set_ylabel("mu [deg]")
            b.set_xlabel("time [s]")
        axes[2 * r, 0].legend(fontsize=7)
    fig.suptitle("Propeller thrust and vectoring angle with the saturation limit")
    return _save(fig, target)


def control_demand(cases: dict[str, xr.Dataset], target: Path) -> Path:
    """Paper Fig. 16: commanded (F_c) against applied wrench, per row."""
    rows = list(map(str, next(iter(cases.values()))["wrench"].values))
    fig, axes = plt.subplots(len(cases), len(rows), figsize=(2.6 * len(rows), 3 * len(cases)),
                             constrained_layout=True, squeeze=False, sharex=True)
    units = {"Fx": "N", "Fy": "N", "Fz": "N", "L": "N m", "M": "N m", "N": "N m"}
    for r, (name, ds) in enumerate(cases.items()):
        for j, w in enumerate(rows):
            ax = axes[r, j]
            ax.plot(_t(ds), ds["F_c"].sel(wrench=w), lw=0.7, label="commanded F_c")
            ax.plot(_t(ds), ds["applied_wrench"].sel(wrench=w), lw=0.7, label="applied")
            ax.set_title(f"{LABEL.get(name, name)}: {w}")
            ax.set_ylabel(f"[{units.get(w, 'N kg^-1/2')}]")
            ax.set_yscale("symlog", linthresh=10)
            ax.set_xlabel("time [s]")
        axes[r, 0].legend(fontsize=7)
    fig.suptitle("Commanded against applied control (symmetric log scale)")
    return _save(fig, target)


def observer(ds: xr.Dataset, target: Path, name: str) -> Path:
    """Paper Fig. 17: observer estimate against the theoretical fault and the servo-elastic
    correction, for the wrench rows."""
    rows = ["Fx", "Fy", "Fz", "L", "M", "N"]
    fig, axes = plt.subplots(2, 3, figsize=(14, 6), constrained_layout=True, sharex=True)
    for ax, w in zip(axes.ravel(), rows):
        ax.plot(_t(ds), ds["D"].sel(wrench=w), lw=0.8, label="estimate D")
        ax.plot(_t(ds), ds["fault_theory"].sel(wrench=w), "--", lw=0.8,
                label="theoretical fault")
        ax.plot(_t(ds), ds["servo_elastic_correction"].sel(wrench=w), ":", lw=0.8,
                label="servo-elastic correction")
        ax.set_title(w)
        ax.set_ylabel("[N]" if w.startswith("F") else "[N m]")
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"Disturbance observer, {LABEL.get(name, name)}")
    return _save(fig, target)


def open_loop(cases: dict[str, xr.Dataset], target: Path) -> Path:
    """Paper Fig. 10: open-loop flight and elastic states."""
    fig, axes = plt.subplots(2, 3, figsize=(14, 7), constrained_layout=True)
    for name, ds in cases.items():
        t = _t(ds)
        axes[0, 0].plot(ds["position"].sel(axis="y"), ds["position"].sel(axis="x"), label=name)
        axes[0, 1].plot(t, np.degrees(ds["X"].sel(channel="psi")), label=name)
        axes[0, 2].plot(t, np.degrees(ds["X"].sel(channel="theta")), label=name)
        for q in map(str, ds["mode"].values):
            ax = axes[1, 0] if q.endswith("y") else axes[1, 1]
            ax.plot(t, ds["q"].sel(mode=q), label=f"{name} {q}")
        axes[1, 2].plot(t, ds["velocity"].sel(axis="x"), label=name)
    labels = [("east y [m]", "north x [m]"), ("time [s]", "yaw psi [deg]"),
              ("time [s]", "pitch theta [deg]"), ("time [s]", "lateral q_y [m kg^1/2]"),
              ("time [s]", "vertical q_z [m kg^1/2]"), ("time [s]", "surge u [m/s]")]
    for ax, (xl, yl) in zip(axes.ravel(), labels):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Open loop: constant trim thrust, no feedback")
    return _save(fig, target)


def from_rest(cases: dict[str, xr.Dataset], target: Path) -> Path:
    """From rest at the origin: the track (CMD), the guidance command and each case's
    path (left, the first 400 m), and the distance to the track against time (right, log)."""
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(14, 6), constrained_layout=True)
    first = next(iter(cases.values()))
    ref = first["X_ref"].values
    ax0.plot(ref[:, 1], ref[:, 0], "k--", label="CMD (track)")
    for name, ds in cases.items():
        p = ds["position"].values
        (line,) = ax0.plot(p[:, 1], p[:, 0], label=LABEL.get(name, name))
        if "X_command" in ds:
            c = ds["X_command"].values
            ax0.plot(c[:, 1], c[:, 0], ":", color=line.get_color(),
                     label=f"{LABEL.get(name, name)}: guidance command")
        e = np.linalg.norm((ds["X_ref"] - ds["X"]).values[:, :3], axis=1)
        ax1.semilogy(_t(ds), np.maximum(e, 1e-4), color=line.get_color(),
                     label=f"{LABEL.get(name, name)} ({ds.attrs.get('status', '')})")
    ax0.set_xlim(-50, 350)
    ax0.set_ylim(-50, 450)
    ax0.set_aspect("equal")
    ax0.set_xlabel("east y [m]")
    ax0.set_ylabel("north x [m]")
    ax0.set_title("path from rest at the origin (first 400 m)")
    ax0.legend(fontsize=8)
    ax0.grid(alpha=0.3)
    ax1.axhline(1.0, color="grey", lw=0.8, ls="--", label="1 m")
    ax1.axvspan(float(_t(first)[-1]) - 100, float(_t(first)[-1]), color="grey", alpha=0.1,
                label="last 100 s")
    ax1.set_xlabel("time [s]")
    ax1.set_ylabel("distance to the track point [m]")
    ax1.set_title("position error against the track")
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3, which="both")
    fig.suptitle("From rest: the guided LQR against the unguided one and the paper's TTC")
    return _save(fig, target)
