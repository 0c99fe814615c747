"""Write the documented example of a user's own dataset, ``docs/example_dataset/``.

    .venv/bin/python scripts/make_example_dataset.py          # rewrites docs/example_dataset

The example is what a user of another airship would put into ``data/raw/<name>/``:
a 30 m x 7.5 m airship ("skylark") at 1000 m, 18 Fluent FSI runs on a grid of 3
speeds, 3 angles of attack and 2 sideslips (a linear table: the whole workflow runs on
it, the configured cases' 5 to 15 m/s inside), a Mechanical modal analysis exported mode
by mode, written the way a Windows workstation with
Mechanical set to millimetres writes them. The physics is the reference
generator's (``airship_datasets``: hull, Timoshenko beam with membrane
breathing, semi-empirical aerodynamics), with this vehicle's inputs; the files
differ from the shipped datasets where users' exports differ:

- Fluent: report columns ``cfx cfy cfz cmx cmy cmz`` (mapped in the manifest),
  CRLF line endings, one title with a Windows-1252 degree sign;
- Mechanical: headers in millimetres (``X Location (mm)``, ``Directional
  Deformation (mm)``) while the solver worked in m, kg (``structure.units``);
  the frequency table as Mechanical's Tabular Data copy (leading index column,
  ``1.`` mode numbers, trailing tab).

The steady coefficients each run converges to (the generator's truth) are
written into the README's table: ``tests/test_example_dataset.py`` checks that
the pipeline recovers them. Deterministic; the files are small (about 0.3 MB).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import yaml

from airship_datasets.aero import (
    COEFFICIENTS,
    AeroParams,
    Fin,
    _model,
    coefficient_history,
    condition_id,
    envelope_scale,
    lamb_k_factors,
    monitor_history,
)
from airship_datasets.generate import _plain
from airship_datasets.hull import Hull
from airship_datasets.structure import (
    StructureParameters,
    build_model,
    format_frequency,
    format_mechanical,
    rigid_body_field,
)

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "docs" / "example_dataset"
SEED = 20260611
N_NODES = 180
DT = 0.02
N_STEPS = 120
HULL = Hull(nose_semi_axis_m=12.0, tail_semi_axis_m=18.0, radius_m=3.75)
SCALE = HULL.length_m / Hull().length_m  # 0.6: the reference's tail, scaled
ATMOSPHERE = {"altitude_m": 1000.0, "temperature_K": 281.65, "density_kg_m3": 1.1117,
              "gravity_m_s2": 9.80665}
PROPELLERS = ((10.0, 4.8, 0.0), (-2.0, 5.2, 0.0), (-9.0, 4.6, 0.0),
              (10.0, -4.8, 0.0), (-2.0, -5.2, 0.0), (-9.0, -4.6, 0.0))
V_LEVELS = (4.0, 9.0, 16.0)
ALPHA_LEVELS = (-6.0, 0.0, 6.0)
BETA_LEVELS = (0.0, 8.0)
CONDITIONS = tuple((v, a, b) for v in V_LEVELS for a in ALPHA_LEVELS for b in BETA_LEVELS)
"""The grid of FSI runs: the configured cases fly at 5 to 15 m/s, inside its speeds."""
WINDOWS_TITLE = (9.0, 6.0, 0.0)
"""The run exported on the Windows workstation (a title in the code page)."""
COLUMNS = {"cx": "cfx", "cy": "cfy", "cz": "cfz", "cl": "cmx", "cm": "cmy", "cn": "cmz"}
MONITORS = ("disp-nose", "disp-tail", "disp-top")
N_SHAPES = 6  # modes exported as shapes (the tables list every computed mode)


def fins() -> tuple[Fin, ...]:
    x_le = HULL.x_tail_m + SCALE * (-16.5 - Hull().x_tail_m)
    kw = {"root_chord_m": 6.0 * SCALE, "x_root_le_m": x_le}
    return tuple(
        Fin(name, d, tip_chord_m=tc * SCALE, span_m=s * SCALE, tip_le_offset_m=o * SCALE, **kw)
        for name, d, tc, s, o in (("upper", (0.0, 0.0, -1.0), 3.0, 4.0, 2.0),
                                  ("starboard", (0.0, 1.0, 0.0), 3.0, 4.0, 2.0),
                                  ("lower", (0.0, 0.0, 1.0), 3.75, 3.0, 1.5),
                                  ("port", (0.0, -1.0, 0.0), 3.0, 4.0, 2.0)))


def structure_params() -> StructureParameters:
    f = fins()[0]
    x_centroid = (f.x_root_le_m - f.tip_le_offset_m * f.mac_span_position_m / f.span_m
                  - 0.5 * f.mac_m)
    return StructureParameters(
        areal_density_kg_m2=0.2, pressure_differential_pa=300.0,
        air_density_kg_m3=ATMOSPHERE["density_kg_m3"], temperature_k=ATMOSPHERE["temperature_K"],
        total_mass_kg=ATMOSPHERE["density_kg_m3"] * HULL.volume_m3, cg_m=(0.0, 0.0, 1.5),
        propeller_positions_m=PROPELLERS, propulsion_unit_mass_kg=25.0, fin_mass_kg=10.0,
        fin_x_from_tail_m=x_centroid - HULL.x_tail_m, fin_offset_m=f.mac_span_position_m,
        gondola_z_m=HULL.radius_m + 1.0, gondola_support_half_length_m=1.5,
        gondola_support_half_width_m=0.75, beam_element_length_m=0.3)


def _crlf(path: Path, lines: list[str], encoding: str = "ascii") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode(encoding))


def _fmt(x: float) -> str:
    s = repr(float(x))
    return s[:-2] if s.endswith(".0") else s


def write_report(path: Path, title: str, names: list[str], data: np.ndarray,
                 encoding: str = "ascii") -> None:
    """A Fluent report file as Fluent on Windows writes it (CRLF)."""
    head = [f'"{title}"', f'"Time Step" "{names[0]} etc.."',
            "(" + " ".join(f'"{c}"' for c in ("Time Step", *names, "flow-time")) + ")"]
    rows = [" ".join([str(i), *map(_fmt, row), _fmt(round(i * DT, 12))])
            for i, row in enumerate(data)]
    _crlf(path, head + rows, encoding)


def write_mechanical(model, out: Path) -> list[int]:
    """Mode shapes in mm (display unit), frequency table as a Tabular Data copy,
    participation factors in the solver's units (m, kg)."""
    order = np.argsort(model.node_numbers, kind="stable")
    nums = model.node_numbers[order]
    xyz = model.mesh.xyz[order] * 1e3
    xyz = np.where(np.abs(xyz) < 1e-9 * np.abs(xyz).max(), 0.0, xyz)
    coords = [format_mechanical(xyz[:, k]) for k in range(3)]
    head = ("Node Number\tX Location (mm)\tY Location (mm)\tZ Location (mm)\t"
            "Directional Deformation (mm)")
    shapes = list(range(min(N_SHAPES, model.n_modes)))
    for i in shapes:
        for k, d in enumerate("xyz"):
            vals = format_mechanical(model.shapes[i, order, k] * 1e3)
            _crlf(out / "mechanical" / f"mode_{i + 1:02d}_{d}.txt",
                  [head] + ["\t".join(r) for r in zip(map(str, nums), *coords, vals)])
    _crlf(out / "mechanical" / "frequencies.txt",
          ["\tMode\tFrequency [Hz]\t"] + [f"{i + 1}\t{i + 1}.\t{format_frequency(f)}\t"
                                          for i, f in enumerate(model.freqs_hz)])
    part = format_mechanical(model.participation)
    _crlf(out / "mechanical" / "participation.txt",
          ["Mode\tFrequency [Hz]\tX\tY\tZ\tROTX\tROTY\tROTZ"]
          + ["\t".join([str(i + 1), format_frequency(f), *part[6 * i: 6 * i + 6]])
             for i, f in enumerate(model.freqs_hz)])
    return shapes


def vehicle(model) -> dict:
    r = rigid_body_field(model.x_beam)
    m_rb = r.T @ model.m_beam @ r
    i0 = m_rb[3:, 3:]
    rho = ATMOSPHERE["density_kg_m3"]
    k1, k2, kp = lamb_k_factors(HULL.length_m / (2.0 * HULL.radius_m))
    x = np.linspace(HULL.x_tail_m, HULL.x_nose_m, 4001)
    a = HULL.section_area(x)
    vol, vxx = np.trapezoid(a, x), np.trapezoid(a * x**2, x)
    p = model.params
    return {
        "length_m": HULL.length_m, "max_diameter_m": 2.0 * HULL.radius_m,
        "volume_m3": round(HULL.volume_m3, 3), "mass_kg": round(float(m_rb[0, 0]), 3),
        "cg_m": [float(c) for c in p.cg_m],
        "inertia_kg_m2": {"Ixx": round(float(i0[0, 0]), 1), "Iyy": round(float(i0[1, 1]), 1),
                          "Izz": round(float(i0[2, 2]), 1),
                          "Ixz": round(float(-i0[0, 2]), 1) + 0.0, "Ixy": 0.0, "Iyz": 0.0},
        "added_mass": {"m11": round(k1 * rho * vol, 1), "m22": round(k2 * rho * vol, 1),
                       "m33": round(k2 * rho * vol, 1), "m44": 0.0,
                       "m55": round(kp * rho * vxx, 1), "m66": round(kp * rho * vxx, 1)},
        "propellers": [{"name": f"T{i + 1}", "position_m": list(q)}
                       for i, q in enumerate(PROPELLERS)],
        "thrust_limits": {"f_min_N": 0.0, "f_max_N": 150.0, "mu_min_deg": -180.0,
                          "mu_max_deg": 180.0},
        "envelope": {"youngs_modulus_Pa": p.youngs_modulus_pa, "poisson_ratio": p.poisson_ratio,
                     "areal_density_kg_m2": p.areal_density_kg_m2,
                     "pressure_differential_Pa": p.pressure_differential_pa},
    }


def generate(out: Path = OUT) -> dict[str, dict[str, float]]:
    """Write the example into ``out``; return each condition's steady coefficients."""
    model = build_model(n_nodes=N_NODES, seed=SEED, params=structure_params(), hull=HULL)
    shapes = write_mechanical(model, out)
    monitor_points = {"disp-nose": (HULL.x_nose_m, 0.0, 0.0),
                      "disp-tail": (HULL.x_tail_m, 0.0, 0.0),
                      "disp-top": (HULL.x_max_diameter_m, 0.0, -HULL.radius_m)}
    params = AeroParams(hull=HULL, volume_m3=HULL.volume_m3,
                        density_kg_m3=ATMOSPHERE["density_kg_m3"],
                        temperature_kelvin=ATMOSPHERE["temperature_K"], fins=fins(),
                        potential_cutoff_x_m=fins()[0].x_root_le_m)
    aero = _model(model.static_deflection, params, monitor_points)
    arr = np.asarray(CONDITIONS, float)
    state = aero.solve(arr[:, 0], arr[:, 1], arr[:, 2])
    speeds = sorted({v for v, _, _ in CONDITIONS})
    zero = aero.solve(np.asarray(speeds), np.zeros(len(speeds)), np.zeros(len(speeds)))
    scale = envelope_scale(aero.params)
    f1 = min(f for f, m in zip(model.freqs_hz, model.modes)
             if m.kind == "bending" and m.direction == "z")
    conds, truth = [], {}
    for i, (v, a, b) in enumerate(CONDITIONS):
        cid = condition_id(v, a, b)
        rng = np.random.default_rng(np.random.SeedSequence([SEED, *cid.encode("ascii")]))
        steady = {c: float(state.coefficients[c][i]) for c in COEFFICIENTS}
        base = {c: float(zero.coefficients[c][speeds.index(v)]) for c in COEFFICIENTS}
        hist = coefficient_history(steady, scale, v, rng, base, n_steps=N_STEPS, dt=DT,
                                   first_mode_hz=float(f1))
        title = f"skylark-{cid}-rfile"
        enc = "ascii"
        if (v, a, b) == WINDOWS_TITLE:  # exported on Windows: a degree sign in cp1252
            title, enc = f"skylark {cid} \u2013 alpha {a:g}\u00b0", "cp1252"
        write_report(out / "fluent" / f"{cid}.out", title, [COLUMNS[c] for c in COEFFICIENTS],
                     np.stack([hist[c] for c in COEFFICIENTS], axis=1), enc)
        mags = monitor_history(state.monitor_displacement_m[i], v, rng, n_steps=N_STEPS, dt=DT,
                               first_mode_hz=float(f1))
        names = list(aero.monitor_names)
        write_report(out / "monitors" / f"{cid}.out", f"skylark-{cid}-disp-rfile",
                     list(MONITORS), np.stack([mags[:, names.index(c)] for c in MONITORS], 1))
        conds.append({"id": cid, "V_m_s": v, "alpha_deg": a, "beta_deg": b,
                      "file": f"fluent/{cid}.out", "monitor_file": f"monitors/{cid}.out"})
        truth[cid] = steady
    manifest = _manifest(model, shapes, conds, params)
    (out / "manifest.yaml").write_text(_render(manifest))
    return truth


def _manifest(model, shapes, conds, params) -> dict:
    b = model.budget
    return {
        "schema_version": 1,
        "name": "skylark",
        "description": "Example of a user's own dataset (docs/example_dataset/README.md): a "
                       "30 m x 7.5 m airship at 1000 m, 18 FSI runs on a grid, six exported "
                       "modes.",
        "frame": "body: x forward, y starboard, z down; origin at the centre of volume",
        "vehicle": vehicle(model),
        "atmosphere": ATMOSPHERE,
        "aero": {
            "reference": {"area_m2": round(params.s_ref_m2, 4),
                          "length_m": round(params.l_ref_m, 4), "moment_center_m": [0.0, 0.0,
                                                                                    0.0]},
            "coefficients": {c: {"column": COLUMNS[c], "scale": 1.0} for c in COEFFICIENTS},
            "time_step_s": DT,
            "conditions": conds,
        },
        "monitors": [{"name": n, "column": c, "position_m": [float(x) for x in p]}
                     for n, c, p in (("nose", "disp-nose", (HULL.x_nose_m, 0, 0)),
                                     ("tail", "disp-tail", (HULL.x_tail_m, 0, 0)),
                                     ("top", "disp-top", (HULL.x_max_diameter_m, 0,
                                                          -HULL.radius_m)))],
        "structure": {
            "to_body": {"rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                        "origin_m": [0.0, 0.0, 0.0]},
            "frequencies_file": "mechanical/frequencies.txt",
            "participation_file": "mechanical/participation.txt",
            "units": {"length": "m", "mass": "kg"},
            "mass_model": {
                "envelope_areal_density_kg_m2": float(model.params.areal_density_kg_m2),
                "gas_density_kg_m3": round(float(model.params.gas_density_kg_m3), 6),
                "internal_structure_density_kg_m3": round(float(
                    b.internal_structure_density_kg_m3), 6),
                "concentrated_masses": [
                    {"name": m.name, "mass_kg": round(float(m.mass_kg), 3),
                     "position_m": [round(float(v), 4) + 0.0 for v in m.position_m],
                     "attach_x_m": round(float(m.position_m[0]), 4) + 0.0}
                    for m in b.masses],
            },
            "modes": [{"mode": i + 1, "label": model.modes[i].label,
                       "kind": model.modes[i].kind, "order": int(model.modes[i].order),
                       "direction": model.modes[i].direction,
                       "files": {d: f"mechanical/mode_{i + 1:02d}_{d}.txt" for d in "xyz"}}
                      for i in shapes],
        },
    }


HEADER = """\
# The manifest of a user's own FSI dataset (docs/dataset_format.md): copy this folder to
# data/raw/<your_name>/, replace the exports with yours and edit the entries below.
# Every position is in the body frame (x forward, y starboard, z down, origin at the
# centre of volume); every unit is in the key's name. Written by
# scripts/make_example_dataset.py (docs/example_dataset/README.md).
"""

COMMENTS = {
    "vehicle:": "# rigid-body data about the body origin (mass, CG, inertia, added mass)",
    "atmosphere:": "# the operating point: density and gravity are required",
    "aero:": "# Fluent: one report file per flight condition (V, alpha, beta)",
    "  coefficients:": "  # canonical coefficient -> the report file's column (and a sign)",
    "  conditions:": "  # monitor_file: the deformation report of the same run (optional)",
    "monitors:": "# points whose deformation magnitude the monitor files report",
    "structure:": "# Mechanical modal analysis: tables of every mode, shapes of some",
    "  to_body:": "  # model coordinates -> body frame (identity: the model is in the body frame)",
    "  units:": "  # the SOLVER's unit system (the export headers say mm: display units)",
    "  mass_model:": "  # the mass distribution of the FE model (fit stage)",
    "  modes:": "  # the exported shapes: one Directional Deformation export per direction",
}


def _render(manifest: dict) -> str:
    text = yaml.safe_dump(_plain(manifest), sort_keys=False, width=100, default_flow_style=None)
    out = []
    for ln in text.splitlines():
        key = ln.split(":")[0] + ":" if ":" in ln else None
        if key in COMMENTS:
            out.append(COMMENTS[key])
        out.append(ln)
    return HEADER + "\n".join(out) + "\n"


def truth_table(truth: dict[str, dict[str, float]]) -> str:
    head = "| condition | " + " | ".join(COEFFICIENTS) + " |"
    rows = [head, "|---" * (len(COEFFICIENTS) + 1) + "|"]
    for cid, st in truth.items():
        rows.append(f"| `{cid}` | " + " | ".join(f"{st[c]:.5f}" for c in COEFFICIENTS) + " |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out-dir", type=Path, default=OUT)
    a = ap.parse_args(argv)
    for sub in ("fluent", "monitors", "mechanical"):
        for f in (a.out_dir / sub).glob("*"):
            f.unlink()
    truth = generate(a.out_dir)
    print(truth_table(truth))
    size = sum(f.stat().st_size for f in a.out_dir.rglob("*") if f.is_file())
    print(f"{a.out_dir}: {size / 1e6:.2f} MB", flush=True)
    assert math.isfinite(size)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
