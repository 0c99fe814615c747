"""Classification of the modes from their shapes (MODEL.md §2, §6).

The manifest labels each exported mode (kind, direction, order), but labels can
be wrong, and the general basis of MODEL.md §2 picks bending modes from the
shapes themselves. :func:`classify_modes` splits each nodal shape, station by
station, into the rigid-section motions of the local hull-axis fit (axial,
lateral and vertical bending, torsion) and the residual (breathing, local), and
names the mode after the part with the most area-weighted energy
(:func:`energy_split`); :func:`label_agreement` compares the result with the
labels and warns where they differ. See ``docs/modal_basis.md`` §1.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .axis_fit import AxisFit
from .mass import MassModel
from .shapes import NodalShapes
from .warning import ModalBasisWarning

ENERGY_PARTS = ("axial", "bending_y", "bending_z", "torsion", "residual")
MAX_HARMONIC = 8


@dataclass(frozen=True)
class ModeClass:
    """Classification of one mode from its nodal shape.

    Attributes
    ----------
    kind : str
        bending | torsion | axial | breathing.
    direction : str
        y | z (bending), x (torsion, axial), none (breathing).
    order : int
        Rank by frequency within (kind, direction) for beam modes; the dominant
        circumferential harmonic for breathing modes.
    harmonic : int
        Dominant circumferential harmonic of the non-rigid residual.
    shares : (5,) float
        Area-weighted energy shares of `ENERGY_PARTS`.
    """

    kind: str
    direction: str
    order: int
    harmonic: int
    shares: np.ndarray


def energy_split(fit: AxisFit, mm: MassModel, u: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted energies of the parts of each field, and the residual's harmonics.

    Returns
    -------
    energy : (m, 5) float
        axial, bending_y, bending_z, torsion, residual (m^2 kg^-1 m^2).
    harmonics : (m, MAX_HARMONIC + 1) float
        Power of the radial residual per circumferential harmonic n = 0..MAX.
    """
    xyz = fit.xyz
    area = mm.envelope_mass / max(float(mm.envelope_mass.max()), 1e-300)
    if not np.any(area > 0):
        area = np.ones(fit.n)
    edges = fit.x_min + np.arange(len(mm.slice_x) + 1) * mm.slice_dx
    sl = np.clip(np.searchsorted(edges, xyz[:, 0], side="right") - 1, 0, len(mm.slice_x) - 1)
    m = u.shape[0]
    energy = np.zeros((m, len(ENERGY_PARTS)))
    power = np.zeros((m, MAX_HARMONIC + 1))
    theta = np.arctan2(xyz[:, 2], xyz[:, 1])
    r = fit.radius
    harm = np.arange(MAX_HARMONIC + 1)
    for s in np.unique(sl):
        nodes = np.flatnonzero(sl == s)
        win = fit.window(float(mm.slice_x[s]))
        coef = np.einsum("pk,fkc->fpc", win.solve, u[:, win.idx, :])
        rows = win.rows(xyz[nodes])
        nt = win.n_trans
        trans = np.einsum("kp,fpc->fkc", rows[:, :nt], coef[:, :nt])
        ec, zc = win.eta_cols, win.zeta_cols
        ux_y = rows[:, ec] @ coef[:, ec, 0].T  # (k, f)
        ux_z = rows[:, zc] @ coef[:, zc, 0].T
        # torsion: antisymmetric part of the (y, z) gradient, theta(x) from the paired columns
        tcoef = 0.5 * (coef[:, ec, 2] - coef[:, zc, 1])  # (f, g)
        shape_x = np.column_stack([np.ones(len(nodes)), rows[:, 1], rows[:, 3:nt]])
        th = shape_x @ tcoef.T  # (k, f)
        uy_t, uz_t = -th * rows[:, [zc[0]]], th * rows[:, [ec[0]]]
        rigid = trans.copy()
        rigid[:, :, 0] += (ux_y + ux_z).T
        rigid[:, :, 1] += uy_t.T
        rigid[:, :, 2] += uz_t.T
        res = u[:, nodes, :] - rigid
        a = area[nodes]
        energy[:, 0] += (a * trans[:, :, 0] ** 2).sum(1)
        energy[:, 1] += (a * (trans[:, :, 1] ** 2 + ux_y.T**2)).sum(1)
        energy[:, 2] += (a * (trans[:, :, 2] ** 2 + ux_z.T**2)).sum(1)
        energy[:, 3] += (a * (uy_t.T**2 + uz_t.T**2)).sum(1)
        energy[:, 4] += (a * (res**2).sum(2)).sum(1)
        ok = r[nodes] > 1e-9 * fit.extent
        if ok.any():
            nn = nodes[ok]
            ur = (res[:, ok, 1] * xyz[nn, 1] + res[:, ok, 2] * xyz[nn, 2]) / r[nn]
            ph = np.exp(1j * np.outer(theta[nn], harm))  # (k, H)
            power += np.abs((a[ok] * ur) @ ph) ** 2
    return energy, power


def classify_modes(fit: AxisFit, mm: MassModel, ns: NodalShapes,
                   freq_hz: np.ndarray) -> list[ModeClass]:
    """Classify every mode from its shape (not from the manifest's labels).

    The displacement is split, station by station, into the rigid-section
    motion of the local fit (axial translation; lateral translation with the
    section's rotation about z; vertical translation with the rotation about y;
    torsion) and the residual no rigid section motion explains (breathing,
    local). The kind is the part with the largest area-weighted energy.
    Bending, torsion and axial orders rank the modes by frequency within
    (kind, direction); a breathing mode's order is the dominant circumferential
    harmonic of its radial residual (the manifest's convention).

    Parameters
    ----------
    fit : AxisFit
    mm : MassModel
    ns : NodalShapes
    freq_hz : (m,) float
        Frequencies in the order of ``ns.modes``, Hz.

    Returns
    -------
    list of ModeClass
        In the order of ``ns.modes``.
    """
    energy, power = energy_split(fit, mm, ns.u)
    shares = energy / np.maximum(energy.sum(1, keepdims=True), 1e-300)
    kinds = {0: ("axial", "x"), 1: ("bending", "y"), 2: ("bending", "z"),
             3: ("torsion", "x"), 4: ("breathing", "none")}
    raw = [kinds[int(np.argmax(s))] for s in shares]
    harmonic = np.argmax(power, axis=1)
    out = []
    for j, (kind, direction) in enumerate(raw):
        if kind == "breathing":
            order = int(harmonic[j])
        else:
            same = [i for i, kd in enumerate(raw) if kd == (kind, direction)]
            same.sort(key=lambda i: (freq_hz[i], ns.modes[i]))
            order = same.index(j) + 1
        out.append(ModeClass(kind=kind, direction=direction, order=order,
                             harmonic=int(harmonic[j]), shares=shares[j]))
    return out


def label_agreement(t: pd.DataFrame, ns: NodalShapes, classes: list[ModeClass]) -> list[bool]:
    """Whether each mode's classification equals its label (kind, direction, order).

    Warns (:class:`ModalBasisWarning`) for every labelled mode (kind other than
    ``other``) whose shape classifies differently: the label is reported, not trusted.

    Parameters
    ----------
    t : DataFrame
        The modes table indexed by mode (:func:`pipeline.fit.modal.selection.modes_table`).
    ns : NodalShapes
    classes : list of ModeClass
        In the order of ``ns.modes``.

    Returns
    -------
    list of bool
        In the order of ``ns.modes``.
    """
    agree = []
    for m, c in zip(ns.modes, classes):
        r = t.loc[m]
        same = (r["kind"], r["direction"], int(r["order"])) == (c.kind, c.direction, c.order)
        agree.append(same)
        if not same and r["kind"] != "other":
            warnings.warn(f"mode {int(m)} ({r['label']!r}: {r['kind']} {r['direction']} order "
                          f"{int(r['order'])} in the manifest) classifies from its shape as "
                          f"{c.kind} {c.direction} order {c.order}", ModalBasisWarning,
                          stacklevel=3)
    return agree
