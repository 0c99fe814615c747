"""Generate the third shipped dataset, ``data/raw/lowalt_a/`` (docs/lowalt_a_dataset.md).

A low-altitude vehicle of the paper's class: a 45 m x 11 m hull neutrally buoyant at
1 km (ISA), six vectored propellers, flying 5-30 m/s, where the dynamic pressure
reaches 500 Pa (the stratospheric datasets see at most 11 Pa). It reuses the drawn
vehicles' writer (:mod:`.vehicles`: the reference physics of hull.py, structure.py and
aero.py at any ISA altitude) with a fixed, documented :class:`~.vehicles.VehicleSpec`
instead of a draw. Every number is an input below or follows from one; nothing is tuned
to make a pipeline result come out:

- the envelope's overpressure from the top speed's dynamic pressure (the nose's
  stagnation pressure is q: below it the nose dimples), with a margin;
- its laminate's areal density from the hoop stress the reference's laminate carries
  (dp R / t of 90 g/m^2 at 500 Pa on a 5 m radius), kept the same at this pressure and
  radius: the film is as thick as the pressure needs;
- thrust, propulsion-unit and fin masses by the drawn vehicles' sizing rule
  (:func:`.vehicles._sized`: each propeller 3 x its share of the zero-lift drag at the
  top speed, 0.1 kg per newton, fins 1 % of the mass);
- the FSI transient at this density, its q_D the structure's own static divergence
  pressure (:meth:`.aero.AeroelasticModel.divergence_q_pa`; the reference's 120 Pa
  constant is exceeded by q above 14.7 m/s here).

Export layout of a third team: Mechanical's solution in (mm, t), deformation exports in
mm, participation factors about the model's origin at the nose, the frequency table as
Mechanical's Tabular Data copy, CRLF line ends; Fluent columns under the canonical names.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from . import __version__
from .generate import staged_folder, write_manifest
from .hull import Hull
from .vehicles import (
    G0,
    VehicleSpec,
    _bending_modes,
    _mass_model,
    _sized,
    _vehicle,
    _write_fluent,
    _write_mechanical,
    build,
    isa,
    spec_dict,
)

NAME = "lowalt_a"
SEED = 20261228

ALTITUDE_M = 1000.0
"""ISA altitude the vehicle floats at (neutral buoyancy), m."""
V_MAX_M_S = 30.0
"""Top speed, m/s: the FSI conditions span 5 to 30 m/s."""
V_LEVELS = (3.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0)
"""FSI speeds, m/s: 5 to 30 in steps of 5, and 3 m/s below the slowest flown speed (the
cases track 5 m/s and dip below it: the table covers them without extrapolating)."""
ALPHA_LEVELS = (-20.0, -10.0, 0.0, 10.0, 20.0)
"""deg: the reference's extent (its cases reach 19 deg at 5 m/s)"""
BETA_LEVELS = (0.0, 10.0, 20.0)
PRESSURE_MARGIN = 1.25
"""Envelope overpressure over the top speed's dynamic pressure: a head-on gust of 3.5 m/s
at 30 m/s raises q by (33.5 / 30)^2 = 1.25."""

# the reference's laminate (generate.VEHICLE envelope, Hull() radius): its hoop stress
REF_AREAL_DENSITY_KG_M2 = 0.09
REF_PRESSURE_PA = 500.0
REF_RADIUS_M = 5.0
LAMINATE_DENSITY_KG_M3 = 1400.0
"""structure.StructureParameters' laminate density (its thickness = areal density / it)."""

HULL = Hull(nose_semi_axis_m=18.0, tail_semi_axis_m=27.0, radius_m=5.5)
PROPELLERS = ((12.0, 7.0, 0.0), (-4.0, 8.5, 0.0), (-16.0, 7.0, 0.0),
              (12.0, -7.0, 0.0), (-4.0, -8.5, 0.0), (-16.0, -7.0, 0.0))


def q_max_pa() -> float:
    """Dynamic pressure at the top speed and the altitude's ISA density, Pa."""
    return 0.5 * isa(ALTITUDE_M)[2] * V_MAX_M_S**2


def pressure_differential_pa() -> float:
    """Envelope overpressure: PRESSURE_MARGIN x the top speed's q, to a whole pascal up."""
    return float(math.ceil(PRESSURE_MARGIN * q_max_pa()))


def allowable_hoop_stress_pa() -> float:
    """The hoop stress dp R / t the reference's laminate carries (t = areal / density)."""
    t = REF_AREAL_DENSITY_KG_M2 / LAMINATE_DENSITY_KG_M3
    return REF_PRESSURE_PA * REF_RADIUS_M / t


def areal_density_kg_m2() -> float:
    """The laminate at the same hoop stress for this pressure and radius, kg/m^2 (to 0.1 g)."""
    t = pressure_differential_pa() * HULL.radius_m / allowable_hoop_stress_pa()
    return round(LAMINATE_DENSITY_KG_M3 * t, 4)


def spec() -> VehicleSpec:
    """The vehicle (every input; thrust and masses sized by :func:`.vehicles._sized`)."""
    base = VehicleSpec(
        seed=SEED, name=NAME, nose_semi_axis_m=HULL.nose_semi_axis_m,
        tail_semi_axis_m=HULL.tail_semi_axis_m, radius_m=HULL.radius_m,
        altitude_m=ALTITUDE_M, heaviness_fraction=0.0,
        cg_depth_m=round(0.1 * 2.0 * HULL.radius_m, 3),  # 10 % of the diameter
        propellers=PROPELLERS, symmetric=True, f_max_N=0.0, unit_mass_kg=0.0, fin_mass_kg=0.0,
        gondola_depth_m=HULL.radius_m + 1.0,  # centroid 1 m below the envelope
        areal_density_kg_m2=areal_density_kg_m2(), youngs_modulus_Pa=3.1e9,
        pressure_differential_Pa=pressure_differential_pa(), gas_location="volume",
        participation_about="model_origin", model_origin_m=(HULL.x_nose_m, 0.0, 0.0),
        solver_units=("mm", "t"), export_length="mm", frequency_table="tabular",
        own_columns=False, crlf=True, moment_center_m=(0.0, 0.0, 0.0),
        v_levels=V_LEVELS, alpha_levels=ALPHA_LEVELS, beta_levels=BETA_LEVELS,
        time_step_s=0.02, record_periods=4.0, n_around=16, n_extra_modes=2)
    return _sized(base, rng=None)


HEADER = """\
# FSI dataset manifest (docs/dataset_format.md). Generated by
# `python -m airship_datasets lowalt_a`; do not edit by hand: regenerate.
# A low-altitude vehicle (1 km ISA, 5-30 m/s, q up to 500 Pa) with a third team's
# export layout (docs/lowalt_a_dataset.md).
"""


def generate(out_dir: Path, s: VehicleSpec | None = None) -> Path:
    """Write the third dataset into ``out_dir`` (replaced atomically when complete);
    ``s``: another spec (default :func:`spec`)."""
    s = spec() if s is None else s
    out_dir = Path(out_dir)
    with staged_folder(out_dir) as tmp:
        model = build(s)
        shapes = _bending_modes(model, s.n_extra_modes)
        structure = _write_mechanical(s, model, tmp, shapes)
        structure["mass_model"] = _mass_model(s, model)
        aero, monitors, transient = _write_fluent(s, model, tmp, own_transient=True)
        hull = s.hull
        manifest = {
            "schema_version": 1,
            "name": s.name,
            "description": (
                f"Third dataset: a {hull.length_m:g} m x {2 * hull.radius_m:g} m airship "
                f"neutrally buoyant at {s.altitude_m:g} m (ISA), six propellers of "
                f"{s.f_max_N:g} N, FSI conditions 5-30 m/s (q up to {q_max_pa():.0f} Pa), "
                f"envelope at {s.pressure_differential_Pa:g} Pa. "
                "See docs/lowalt_a_dataset.md."),
            "generator": {"program": "airship_datasets.third", "version": __version__,
                          "fit_method": s.fit_method, "spec": spec_dict(s),
                          "transient": {k: round(v, 6) for k, v in transient.items()},
                          "gravity_m_s2": G0},
            "frame": "body: x forward, y starboard, z down; origin at the centre of volume",
            "vehicle": _vehicle(s, model),
            "atmosphere": s.atmosphere,
            "aero": aero,
            "monitors": [{"name": n, "column": f"disp-{n}", "position_m": p}
                         for n, p in monitors.items()],
            "structure": structure,
        }
        write_manifest(tmp / "manifest.yaml", HEADER, manifest)
    return out_dir


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m airship_datasets.third",
                                description=f"(re)generate data/raw/{NAME}")
    p.add_argument("--out-dir", type=Path, default=Path("data/raw") / NAME)
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    generate(args.out_dir)
    print(f"{NAME} written to {args.out_dir} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
