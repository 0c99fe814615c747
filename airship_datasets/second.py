"""Generate the second shipped dataset, ``data/raw/skyship_b/`` (docs/second_dataset.md).

A different vehicle, exported the way a different team would export it. It
reuses the reference generator's physics (hull.py, structure.py, aero.py) with
other inputs; nothing here is tuned to make a pipeline result come out:

- Vehicle: an 80 m x 16 m hull (nose 32 m, tail 48 m, radius 8 m, fineness 5),
  neutrally buoyant at 20 km (mass = rho_air x geometric volume, the helium
  included), six propulsion units of 35 kg at other stations, a scaled
  cruciform tail. Inertia from the FE mass model, added mass from Lamb's
  k-factors by strip theory: one consistent vehicle, unlike the paper's
  Table 1 (MODEL.md section 1).
- Conditions: 40 scattered FSI runs drawn (seeded) from other speed and angle
  levels, not a full grid, so the fit stage needs the ``rbf`` interpolant.
- Mesh: about 700 surface nodes numbered in blocks per ring (non-contiguous).
- Fluent files: forces and moments under other column names (``cfz-up`` is
  positive up: manifest scale -1), extra report columns (wind-axis drag and
  lift, mass imbalance), flow-time second; a coupling step of 0.05 s with 160
  steps; some runs restarted from a saved step after a crash (the rewritten
  steps replace the first attempt's rows); some monitor files in the older
  two-line format (no step column, tab separated).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from . import __version__
from .aero import (
    COEFFICIENTS,
    AeroParams,
    Fin,
    condition_id,
    generate_fluent,
    lamb_k_factors,
    write_report_file,
)
from .generate import ATMOSPHERE, staged_folder, write_manifest
from .hull import Hull
from .structure import (
    StructureParameters,
    build_model,
    default_shape_modes,
    manifest_fragment,
    rigid_body_field,
    write_mechanical,
)

NAME = "skyship_b"
SEED = 20261213
N_NODES = 700
TIME_STEP_S = 0.05
N_STEPS = 160

HULL = Hull(nose_semi_axis_m=32.0, tail_semi_axis_m=48.0, radius_m=8.0)
SCALE = HULL.length_m / Hull().length_m  # 1.6: the tail is the reference's, scaled
PROPELLERS = ((34.0, 8.0, 0.0), (12.0, 11.0, 0.0), (-16.0, 10.0, 0.0),
              (34.0, -8.0, 0.0), (12.0, -11.0, 0.0), (-16.0, -10.0, 0.0))
F_MAX_N = 400.0

# speed and angle levels of the scattered design (a full grid would be 4 x 7 x 4 = 112 runs)
V_LEVELS = (6.0, 9.0, 12.0, 16.0)
ALPHA_LEVELS = (-15.0, -8.0, -4.0, 0.0, 4.0, 8.0, 15.0)
BETA_LEVELS = (0.0, 8.0, 16.0, 25.0)
N_SCATTERED = 36

# Fluent column names of this export, and the manifest's mapping to the canonical names
COLUMNS = {"cx": ("cfx", 1.0), "cy": ("cfy", 1.0), "cz": ("cfz-up", -1.0),
           "cl": ("cmx", 1.0), "cm": ("cmy", 1.0), "cn": ("cmz", 1.0)}
EXTRA_COLUMNS = ("cd-wind", "cl-wind", "mass-imbalance")


def fins() -> tuple[Fin, ...]:
    """The reference cruciform tail scaled by the hull length ratio (ventral fin clipped)."""
    x_le = HULL.x_tail_m + SCALE * (-16.5 - Hull().x_tail_m)
    kw = {"root_chord_m": 6.0 * SCALE, "x_root_le_m": x_le}
    return (
        Fin("upper", (0.0, 0.0, -1.0), tip_chord_m=3.0 * SCALE, span_m=4.0 * SCALE,
            tip_le_offset_m=2.0 * SCALE, **kw),
        Fin("starboard", (0.0, 1.0, 0.0), tip_chord_m=3.0 * SCALE, span_m=4.0 * SCALE,
            tip_le_offset_m=2.0 * SCALE, **kw),
        Fin("lower", (0.0, 0.0, 1.0), tip_chord_m=3.75 * SCALE, span_m=3.0 * SCALE,
            tip_le_offset_m=1.5 * SCALE, **kw),
        Fin("port", (0.0, -1.0, 0.0), tip_chord_m=3.0 * SCALE, span_m=4.0 * SCALE,
            tip_le_offset_m=2.0 * SCALE, **kw),
    )


def aero_params() -> AeroParams:
    """Aerodynamic model inputs: this hull, its geometric volume, the scaled tail."""
    f = fins()
    return AeroParams(hull=HULL, volume_m3=HULL.volume_m3, fins=f,
                      potential_cutoff_x_m=f[0].x_root_le_m)


def structure_params() -> StructureParameters:
    """Structure inputs: neutral buoyancy at 20 km, fin masses at the fins' centroids."""
    f = fins()[0]
    x_centroid = (f.x_root_le_m - f.tip_le_offset_m * f.mac_span_position_m / f.span_m
                  - 0.5 * f.mac_m)
    return StructureParameters(
        total_mass_kg=ATMOSPHERE["density_kg_m3"] * HULL.volume_m3,
        cg_m=(0.0, 0.0, 1.8),
        propeller_positions_m=PROPELLERS,
        propulsion_unit_mass_kg=35.0,
        fin_mass_kg=18.0,
        fin_x_from_tail_m=x_centroid - HULL.x_tail_m,
        fin_offset_m=f.mac_span_position_m,
        gondola_z_m=HULL.radius_m + 1.5,
        gondola_support_half_length_m=3.0,
        gondola_support_half_width_m=1.5,
        beam_element_length_m=0.4,
    )


def scattered_conditions(seed: int = SEED) -> list[tuple[float, float, float]]:
    """(V, alpha, beta) of the FSI runs: zero incidence at every speed plus a seeded draw."""
    full = [(v, a, b) for v in V_LEVELS for a in ALPHA_LEVELS for b in BETA_LEVELS]
    base = [(v, 0.0, 0.0) for v in V_LEVELS]
    rest = [c for c in full if c not in base]
    rng = np.random.default_rng(seed)
    pick = sorted(rng.choice(len(rest), size=N_SCATTERED, replace=False).tolist())
    return base + [rest[i] for i in pick]


def block_node_numbers(mesh) -> np.ndarray:
    """Node numbers in blocks of 1000 per ring, odd numbers only: 1 and 3 for the tips,
    100001, 100003, ... for ring 1, 101001, ... for ring 2 (non-contiguous)."""
    out = np.empty(mesh.n_nodes, dtype=np.int64)
    last = int(mesh.ring.max())
    for k in range(last + 1):
        idx = np.flatnonzero(mesh.ring == k)
        if k in (0, last):
            out[idx] = 1 if k == 0 else 3
        else:
            out[idx] = 100001 + 1000 * (k - 1) + 2 * np.arange(idx.size)
    return out


def rigid_inertia(model) -> dict[str, float]:
    """Inertia about the body origin from the FE mass model: I = R^T M R (rotation block)."""
    r = rigid_body_field(model.x_beam)
    m_rb = r.T @ model.m_beam @ r
    i0 = m_rb[3:, 3:]
    return {"Ixx": float(i0[0, 0]), "Iyy": float(i0[1, 1]), "Izz": float(i0[2, 2]),
            "Ixz": float(-i0[0, 2]), "Ixy": float(-i0[0, 1]), "Iyz": float(-i0[1, 2]),
            "mass_kg": float(m_rb[0, 0])}


def added_mass(rho: float) -> dict[str, float]:
    """Added mass by strip theory with Lamb's k-factors of the equivalent spheroid.

    m11 = k1 rho Vol; m22 = m33 = k2 rho int(A dx); m55 = m66 = k' rho int(A x^2 dx);
    m26 = -m35 = k2 rho int(A x dx) (zero: the origin is the centre of volume);
    m44 = 0 (a body of revolution; the fins' roll added mass is left out).
    """
    k1, k2, kp = lamb_k_factors(HULL.length_m / (2.0 * HULL.radius_m))
    x = np.linspace(HULL.x_tail_m, HULL.x_nose_m, 4001)
    a = HULL.section_area(x)
    vol, vx, vxx = (np.trapezoid(a * x**p, x) for p in (0, 1, 2))
    return {"m11": k1 * rho * vol, "m22": k2 * rho * vol, "m33": k2 * rho * vol, "m44": 0.0,
            "m55": kp * rho * vxx, "m66": kp * rho * vxx, "m26": k2 * rho * vx,
            "m35": -k2 * rho * vx}


def _restart_plan(cid: str, seed: int) -> tuple[int, int] | None:
    """(saved step, crash step) for the runs that crashed and were restarted, else None."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1, *cid.encode("ascii")]))
    if rng.random() >= 0.25:
        return None
    save = int(rng.integers(4, 12)) * 10
    return save, save + int(rng.integers(6, 25))


def _legacy_monitor(cid: str, seed: int) -> bool:
    rng = np.random.default_rng(np.random.SeedSequence([seed, 2, *cid.encode("ascii")]))
    return bool(rng.random() < 0.3)


def _fmt(x: float) -> str:
    return repr(float(x))


def make_writer(seed: int, conditions: dict[str, tuple[float, float, float]]):
    """The writer `generate_fluent` calls for each file: this team's export layout."""

    def write(kind, path, title, columns, data, dt):
        cid = path.stem
        path.parent.mkdir(parents=True, exist_ok=True)
        if kind == "monitor":
            if not _legacy_monitor(cid, seed):
                write_report_file(path, title, columns, data, dt)
                return
            n = len(data[columns[0]])
            lines = [f'"{cid} deformation convergence"',
                     '"Flow Time" ' + " ".join(f'"{c}"' for c in columns)]
            lines += ["\t".join([f"{i * dt:.5e}"] + [f"{data[c][i]:.5e}" for c in columns])
                      for i in range(n)]
            path.write_text("\n".join(lines) + "\n")
            return
        _, alpha, beta = conditions[cid]
        a, b = np.deg2rad(alpha), np.deg2rad(beta)
        cx, cy, cz = (np.asarray(data[c]) for c in ("cx", "cy", "cz"))
        # wind axes: drag along -V, lift along -z of the stability axes
        cd = -(cx * np.cos(a) * np.cos(b) + cy * np.sin(b) + cz * np.sin(a) * np.cos(b))
        cl_w = cx * np.sin(a) - cz * np.cos(a)
        rng = np.random.default_rng(np.random.SeedSequence([seed, 3, *cid.encode("ascii")]))
        n = cx.size
        imbalance = 1e-5 * np.exp(-np.arange(n) / 30.0) * (1 + 0.1 * rng.standard_normal(n))
        cols = {COLUMNS[c][0]: np.asarray(data[c]) * COLUMNS[c][1] for c in COEFFICIENTS}
        cols.update({"cd-wind": cd, "cl-wind": cl_w, "mass-imbalance": imbalance})
        names = ["flow-time", *cols]
        steps = np.arange(n)

        def row(i, vals):
            return " ".join([str(i), _fmt(round(i * dt, 12)), *map(_fmt, vals)])

        body = [row(i, [cols[c][i] for c in cols]) for i in steps]
        plan = _restart_plan(cid, seed)
        if plan is not None:
            save, crash = plan
            # the first attempt's rows after the saved step differ from the rerun's
            # (another solver-noise realisation): the parser must keep the rerun's
            scale = {c: float(np.ptp(v)) for c, v in cols.items()}
            first = [row(i, [cols[c][i] + 2e-3 * scale[c] * rng.standard_normal()
                             for c in cols]) for i in range(save + 1, crash + 1)]
            body = body[: save + 1] + first + body[save + 1:]
        head = [f'"{title}"', f'"Time Step" "{names[1]} etc.."',
                "(" + " ".join(f'"{c}"' for c in ("Time Step", *names)) + ")"]
        with open(path, "w", encoding="ascii", newline="\n") as fh:
            fh.write("\n".join(head + body) + "\n")

    return write


def vehicle(model) -> dict:
    inertia = rigid_inertia(model)
    mass = inertia.pop("mass_kg")
    p = model.params
    return {
        "length_m": HULL.length_m,
        "max_diameter_m": 2.0 * HULL.radius_m,
        "volume_m3": round(HULL.volume_m3, 3),
        "mass_kg": round(mass, 3),
        "cg_m": [float(c) for c in p.cg_m],
        "inertia_kg_m2": {k: round(v, 1) + 0.0 for k, v in inertia.items()},
        "buoyancy_source": "volume",  # neutral by construction: rho Vol is its mass
        "added_mass": {k: round(float(v), 1) + 0.0 for k, v in
                       added_mass(ATMOSPHERE["density_kg_m3"]).items()},
        "propellers": [{"name": f"T{i + 1}", "position_m": list(q)}
                       for i, q in enumerate(PROPELLERS)],
        "thrust_limits": {"f_min_N": 0.0, "f_max_N": F_MAX_N, "mu_min_deg": -180.0,
                          "mu_max_deg": 180.0},
        "envelope": {"youngs_modulus_Pa": p.youngs_modulus_pa, "poisson_ratio": p.poisson_ratio,
                     "areal_density_kg_m2": p.areal_density_kg_m2,
                     "pressure_differential_Pa": p.pressure_differential_pa},
    }


HEADER = """\
# FSI dataset manifest (docs/dataset_format.md). Generated by
# `python -m airship_datasets skyship_b`; do not edit by hand: regenerate.
# A second, self-consistent vehicle with another team's export layout
# (docs/second_dataset.md).
"""


def generate(out_dir: Path, n_nodes: int = N_NODES, seed: int = SEED,
             name: str = NAME) -> Path:
    """Write the second dataset into ``out_dir`` (replaced atomically)."""
    out_dir = Path(out_dir)
    with staged_folder(out_dir) as tmp:
        model = build_model(n_nodes=n_nodes, seed=seed, params=structure_params(), hull=HULL)
        model = dataclasses.replace(model, node_numbers=block_node_numbers(model.mesh))
        shape_modes = default_shape_modes(model)
        write_mechanical(model, tmp, shape_modes)
        struct = manifest_fragment(model, shape_modes)
        monitors = {m["column"]: tuple(m["position_m"]) for m in struct["monitors"]}
        f1 = min(f for f, m in zip(model.freqs_hz, model.modes)
                 if m.kind == "bending" and m.direction == "z")
        conds = scattered_conditions(seed)
        by_id = {condition_id(*c): c for c in conds}
        aero = generate_fluent(tmp, static_deflection=model.static_deflection,
                               monitor_points=monitors, seed=seed, first_mode_hz=float(f1),
                               conditions=conds, params=aero_params(), dt=TIME_STEP_S,
                               n_steps=N_STEPS, writer=make_writer(seed, by_id))["aero"]
        aero["coefficients"] = {c: {"column": col, "scale": s}
                                for c, (col, s) in COLUMNS.items()}
        manifest = {
            "schema_version": 1,
            "name": name,
            "description": (
                "Second dataset: an 80 m x 16 m airship neutrally buoyant at 20 km, six "
                "35 kg propulsion units, scattered FSI conditions, another team's export "
                "layout (renamed and extra columns, restarts, older monitor files). "
                "See docs/second_dataset.md."),
            "generator": {"program": "airship_datasets.second", "version": __version__,
                          "seed": seed, "n_nodes_target": n_nodes,
                          "hull": {"nose_semi_axis_m": HULL.nose_semi_axis_m,
                                   "tail_semi_axis_m": HULL.tail_semi_axis_m,
                                   "radius_m": HULL.radius_m,
                                   "geometric_volume_m3": round(HULL.volume_m3, 3)}},
            "frame": "body: x forward, y starboard, z down; origin at the centre of volume",
            "vehicle": vehicle(model),
            "atmosphere": ATMOSPHERE,
            "aero": aero,
            "monitors": struct["monitors"],
            "structure": struct["structure"],
        }
        write_manifest(tmp / "manifest.yaml", HEADER, manifest)
    return out_dir


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m airship_datasets.second",
                                description="(re)generate data/raw/skyship_b")
    p.add_argument("--out-dir", type=Path, default=Path("data/raw") / NAME)
    p.add_argument("--nodes", type=int, default=N_NODES)
    p.add_argument("--seed", type=int, default=SEED)
    args = p.parse_args(argv)
    generate(args.out_dir, n_nodes=args.nodes, seed=args.seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
