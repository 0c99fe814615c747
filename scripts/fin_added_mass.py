"""The shipped datasets' two volumes and their fins' added mass against the hull's (issue 28).

    python scripts/fin_added_mass.py [--processed data/processed] [--json out.json]

For each shipped dataset (reference, skyship_b, lowalt_a): the manifest's
``vehicle.volume_m3`` and the generator hull's volume 2/3 pi r^2 (a_nose + a_tail), their
ratio; the fins' added mass (pipeline.fit.modal.fin_added_mass, strip and slender-body
theory) on the generator's fin planforms (the manifest carries the fins only as
concentrated masses), against the hull's Lamb added mass of the same closed-form hull
(pipeline.fit.modal.added_mass.lamb_k_factors). With ``--processed``, the mesh's volume
and Lamb matrix are read from ``<processed>/<name>/fit/modal_basis.nc`` instead, and the
fins' share of the whole pitch and yaw inertia (FE nodal M_RB + Lamb) is added.
docs/modal_basis.md §5 shows the table this prints.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from airship_datasets import second, third  # noqa: E402
from airship_datasets.aero import default_fins  # noqa: E402
from airship_datasets.hull import Hull  # noqa: E402
from airship_datasets.vehicles import _fins  # noqa: E402
from pipeline.fit.modal.added_mass import lamb_k_factors  # noqa: E402
from pipeline.fit.modal.fin_added_mass import (  # noqa: E402
    FinPlanform,
    fractions,
    slender_added_mass,
    strip_added_mass,
)


def generator_geometry(name: str) -> tuple[Hull, list[FinPlanform]]:
    """The generator's hull and fin planforms of a shipped dataset."""
    if name == "reference":
        return Hull(), [FinPlanform.of(f) for f in default_fins()]
    if name == "skyship_b":
        return second.HULL, [FinPlanform.of(f) for f in second.fins()]
    if name == "lowalt_a":
        hull = third.spec().hull
        return hull, [FinPlanform.of(f) for f in _fins(hull)]
    raise ValueError(f"unknown shipped dataset {name!r}")


def closed_form_lamb(hull: Hull, rho: float, n: int = 20000) -> np.ndarray:
    """Lamb's added mass (docs/modal_basis.md §5) of the generator's two half-ellipsoids,
    about their centre of volume (x = 0), by quadrature of the section areas."""
    x = np.linspace(hull.x_tail_m, hull.x_nose_m, n + 1)
    xm, dx = 0.5 * (x[1:] + x[:-1]), np.diff(x)
    a = hull.section_area(xm)
    vol = float((a * dx).sum())
    fineness = hull.length_m / math.sqrt(6.0 * vol / (math.pi * hull.length_m))
    k1, k2, kp = lamb_k_factors(fineness)
    i_f = rho * float((a * dx * (xm**2 + a / (4.0 * math.pi))).sum())
    return np.diag([k1 * rho * vol, k2 * rho * vol, k2 * rho * vol, 0.0, kp * i_f, kp * i_f])


def dataset_row(name: str, processed: Path | None) -> dict:
    man = yaml.safe_load((REPO / "data" / "raw" / name / "manifest.yaml").read_text())
    veh, rho = man["vehicle"], float(man["atmosphere"]["density_kg_m3"])
    hull, fins = generator_geometry(name)
    row = {"dataset": name, "buoyancy_source": veh.get("buoyancy_source", "volume"),
           "volume_manifest_m3": float(veh["volume_m3"]),
           "volume_hull_closed_form_m3": float(hull.volume_m3), "density_kg_m3": rho}
    lamb, rigid = closed_form_lamb(hull, rho), None
    basis = None if processed is None else processed / name / "fit" / "modal_basis.nc"
    if basis is not None and basis.is_file():
        import xarray as xr

        with xr.open_dataset(basis) as ds:
            lamb = ds["added_mass_lamb"].values.copy()
            rigid = ds["rigid_mass_nodal"].values.copy()
            row["volume_mesh_m3"] = float(ds.attrs["hull_volume_mesh_m3"])
    ref = row.get("volume_mesh_m3", row["volume_hull_closed_form_m3"])
    row["volume_ratio_manifest_over_hull"] = row["volume_manifest_m3"] / ref

    def radius(x: float) -> float:
        return float(hull.radius(x))

    for method, fn in (("strip", strip_added_mass), ("slender", slender_added_mass)):
        M = fn(fins, rho, radius)
        row[f"fins_{method}"] = {k: round(v, 5) for k, v in fractions(M, lamb).items()}
        row[f"fins_{method}"].update({"m33_kg": float(M[2, 2]), "m55_kg_m2": float(M[4, 4])})
        if rigid is not None:
            tot = rigid + lamb
            row[f"fins_{method}"]["of_total_pitch_inertia"] = float(M[4, 4] / tot[4, 4])
            row[f"fins_{method}"]["of_total_yaw_inertia"] = float(M[5, 5] / tot[5, 5])
            row[f"fins_{method}"]["of_total_heave_mass"] = float(M[2, 2] / tot[2, 2])
    row["hull_lamb"] = {"m22_kg": float(lamb[1, 1]), "m55_kg_m2": float(lamb[4, 4])}
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--processed", type=Path, default=None,
                    help="folder of processed datasets (<name>/fit/modal_basis.nc)")
    ap.add_argument("--json", type=Path, default=None, help="write the rows here")
    args = ap.parse_args(argv)
    rows = [dataset_row(n, args.processed) for n in ("reference", "skyship_b", "lowalt_a")]
    for r in rows:
        print(f"{r['dataset']}: buoyancy {r['buoyancy_source']}, Vol manifest "
              f"{r['volume_manifest_m3']:.6g} m3, hull {r['volume_hull_closed_form_m3']:.6g} "
              f"m3 (mesh {r.get('volume_mesh_m3', float('nan')):.6g}), ratio "
              f"{r['volume_ratio_manifest_over_hull']:.4f}")
        for m in ("strip", "slender"):
            print(f"  fins {m:7s}: " + ", ".join(f"{k} {v:.4g}" for k, v in
                                                  r[f"fins_{m}"].items()))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
