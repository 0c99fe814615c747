"""Ingest stage on the tiny dataset: tables, units, conversions, bad input, atomicity."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import yaml

from pipeline.errors import InputError
from pipeline.ingest.stage import TABLES, ingest, run
from pipeline.io import read_parquet_meta


def _edit_manifest(root, fn):
    p = root / "manifest.yaml"
    m = yaml.safe_load(p.read_text())
    fn(m)
    p.write_text(yaml.safe_dump(m, sort_keys=False))


def test_tables_and_metadata(tiny, tmp_path):
    out = tmp_path / "out"
    paths = run(tiny, out)
    assert set(paths) == {*TABLES, "vehicle"}
    h = pd.read_parquet(paths["coefficient_histories"])
    assert list(h.columns) == ["condition", "V", "alpha", "beta", "step", "time",
                               "coefficient", "value"]
    assert len(h) == 3 * 6 * 121
    c1 = h[(h.condition == "c1") & (h.coefficient == "cx")]
    np.testing.assert_allclose(c1.alpha.iloc[0], np.deg2rad(5.0))  # SI: rad
    s = pd.read_parquet(paths["mode_shapes"])
    assert list(s.columns) == ["node", "mode", "x", "y", "z", "ux", "uy", "uz"]
    assert s.node.is_monotonic_increasing or s.groupby("mode").node.apply(
        lambda n: n.is_monotonic_increasing).all()
    meta = read_parquet_meta(paths["modes"])
    assert meta["stage"] == "ingest" and "manifest.yaml" in meta["inputs"]
    assert len(meta["dataset_sha256"]) == 64
    assert meta["units"]["alpha"] == "rad"


def test_solver_units_conversion(tiny, tmp_path):
    """mm-t-s solver units: a mass-normalised shape converts by 1/sqrt(1000), not by 1e-3."""
    base = ingest(tiny)
    _edit_manifest(tiny, lambda m: m["structure"].__setitem__("units",
                                                               {"length": "mm", "mass": "t"}))
    for f in (tiny / "mechanical").glob("mode_*.txt"):
        f.write_bytes(f.read_bytes().replace(b"(m)", b"(mm)"))
    conv = ingest(tiny)
    # header mm and solver mm: the numbers are shapes in t^-1/2 -> / sqrt(1000) in kg^-1/2
    np.testing.assert_allclose(conv.mode_shapes.uz, base.mode_shapes.uz / np.sqrt(1e3))
    np.testing.assert_allclose(conv.mode_shapes.x, base.mode_shapes.x * 1e-3)
    np.testing.assert_allclose(conv.modes.gamma_z, base.modes.gamma_z * np.sqrt(1e3))
    np.testing.assert_allclose(conv.modes.gamma_ry, base.modes.gamma_ry * np.sqrt(1e3) * 1e-3)


def test_frame_rotation(tiny):
    base = ingest(tiny)
    # model x aft, z up -> body x forward, z down: a rotation of pi about y
    R = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]
    _edit_manifest(tiny, lambda m: m["structure"].__setitem__(
        "to_body", {"rotation": R, "origin_m": [1.0, 0.0, 0.0]}))
    rot = ingest(tiny)
    np.testing.assert_allclose(rot.mode_shapes.x, 1.0 - base.mode_shapes.x)
    np.testing.assert_allclose(rot.mode_shapes.uz, -base.mode_shapes.uz)
    np.testing.assert_allclose(rot.modes.gamma_z, -base.modes.gamma_z)
    np.testing.assert_allclose(rot.modes.gamma_ry, base.modes.gamma_ry)


def test_coefficient_column_mapping_and_scale(tiny):
    base = ingest(tiny).coefficient_histories
    _edit_manifest(tiny, lambda m: m["aero"]["coefficients"].__setitem__(
        "cz", {"column": "cx", "scale": -1.0}))
    got = ingest(tiny).coefficient_histories
    np.testing.assert_allclose(got[got.coefficient == "cz"].value.to_numpy(),
                               -base[base.coefficient == "cx"].value.to_numpy())


def _drop_line(path, k):
    lines = path.read_bytes().splitlines(keepends=True)
    del lines[k]
    path.write_bytes(b"".join(lines))


BAD = {
    "missing_file": (lambda r: (r / "fluent" / "c1.out").unlink(), "file not found"),
    "truncated": (lambda r: (r / "fluent" / "c1.out").write_bytes(
        (r / "fluent" / "c1.out").read_bytes()[:-30]), "truncated|fields"),
    "non_numeric": (lambda r: (r / "fluent" / "c2.out").write_text(
        (r / "fluent" / "c2.out").read_text().replace("\n10 ", "\n1O ", 1)), "non-numeric"),
    "missing_column": (lambda r: (r / "fluent" / "c0.out").write_text(
        (r / "fluent" / "c0.out").read_text().replace('"cm"', '"cmx"')), "no column 'cm'"),
    "nan": (lambda r: (r / "monitors" / "c0.out").write_text(
        (r / "monitors" / "c0.out").read_text().replace(" 0.02 ", " nan ", 1)), "not finite"),
    "duplicate_node": (lambda r: (r / "mechanical" / "mode_01_y.txt").write_bytes(
        (r / "mechanical" / "mode_01_y.txt").read_bytes().replace(b"\r\n102\t", b"\r\n101\t")),
        "appears twice"),
    "node_sets_differ": (lambda r: _drop_line(r / "mechanical" / "mode_02_z.txt", 3),
                         "node set differs"),
    "condition_twice": (lambda r: _edit_manifest(r, lambda m: m["aero"]["conditions"].append(
        dict(m["aero"]["conditions"][0], id="c9"))), "listed twice"),
    "condition_id_twice": (lambda r: _edit_manifest(r, lambda m: m["aero"]["conditions"].append(
        dict(m["aero"]["conditions"][0], V_m_s=20.0))), "listed twice"),
    "unknown_unit": (lambda r: (r / "mechanical" / "mode_01_x.txt").write_bytes(
        (r / "mechanical" / "mode_01_x.txt").read_bytes().replace(b"X Location (m)",
                                                                    b"X Location (yd)")),
        "unknown or missing length unit"),
    "manifest_absent_file": (lambda r: _edit_manifest(r, lambda m: m["structure"].__setitem__(
        "participation_file", "mechanical/nope.txt")), "file not found"),
    "manifest_escape": (lambda r: _edit_manifest(r, lambda m: m["aero"]["conditions"][0]
                                                 .__setitem__("file", "../x.out")),
                        "stay inside"),
    "manifest_absolute": (lambda r: _edit_manifest(r, lambda m: m["aero"]["conditions"][0]
                                                   .__setitem__("file", "/etc/passwd")),
                          "stay inside"),
    "manifest_unknown_key": (lambda r: _edit_manifest(r, lambda m: m["vehicle"].__setitem__(
        "mass_kgg", 1.0)), "unknown key"),
    "manifest_negative_mass": (lambda r: _edit_manifest(r, lambda m: m["vehicle"].__setitem__(
        "mass_kg", -1.0)), "mass_kg"),
    "mode_not_in_frequencies": (lambda r: (r / "mechanical" / "frequencies.txt").write_bytes(
        b"Mode\tFrequency [Hz]\r\n1\t1.5\r\n"), "mode 2 is not in frequencies.txt"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_named_and_no_artifact(tiny, tmp_path, case):
    mutate, match = BAD[case]
    mutate(tiny)
    out = tmp_path / "processed" / "ingest"
    with pytest.raises(InputError, match=match) as e:
        run(tiny, out)
    assert e.value.path is not None
    assert not out.exists() or not any(out.iterdir())


def test_cli_exit_code_message_and_no_partial_artifact(tiny, tmp_path):
    out = tmp_path / "processed" / "ingest"
    ok = subprocess.run([sys.executable, "-m", "pipeline", "ingest", "--dataset-dir", str(tiny),
                         "--out-dir", str(out)], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    (tiny / "fluent" / "c2.out").write_text("garbage\n")
    bad = subprocess.run([sys.executable, "-m", "pipeline", "ingest", "--dataset-dir", str(tiny),
                          "--out-dir", str(out)], capture_output=True, text=True)
    assert bad.returncode == 2
    assert "c2.out" in bad.stderr and "line 1" in bad.stderr
    assert "Traceback" not in bad.stderr
    # the previous good artifacts are untouched, no temporary files left behind
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_manifest_error_names_line(tiny):
    text = (tiny / "manifest.yaml").read_text().replace("volume_m3: 5219.0",
                                                        "volume_m3: -3.0")
    (tiny / "manifest.yaml").write_text(text)
    lineno = next(i for i, ln in enumerate(text.splitlines(), 1) if "volume_m3" in ln)
    with pytest.raises(InputError, match="volume_m3") as e:
        ingest(tiny)
    assert e.value.line == lineno


def test_the_vehicle_is_written_once_in_si(tiny, tmp_path):
    """ingest/vehicle.json: the manifest's vehicle in SI (angles in rad, inertia as the
    matrix with the products' minus sign, added mass 6 x 6), loaded back equal, with a
    provenance record the provenance command follows, and the manifest lines kept for
    later stages' messages."""
    import math

    from pipeline.provenance import read_record
    from pipeline.vehicle import load_vehicle

    def lim(m):
        m["vehicle"]["thrust_limits"].update({"mu_min_deg": -90.0, "mu_max_deg": 45.0})
        m["vehicle"]["inertia_kg_m2"]["Ixz"] = 70.0

    _edit_manifest(tiny, lim)
    paths = run(tiny, tmp_path / "out")
    v = load_vehicle(paths["vehicle"])
    assert v.n_propellers == 1 and v.propeller_names == ["T1"]
    assert v.thrust_limits.mu_min_rad == pytest.approx(-math.pi / 2)
    assert v.thrust_limits.mu_max_rad == pytest.approx(math.pi / 4)
    assert not v.thrust_limits.full_circle
    assert v.inertia_matrix()[0, 2] == -70.0 and v.inertia_matrix()[2, 0] == -70.0
    M = v.rigid_mass_matrix()
    np.testing.assert_allclose(M, M.T)
    np.testing.assert_allclose(M[0, 4], v.mass_kg * v.cg_m[2])  # -m S(r_G): x-pitch coupling
    assert v.added_mass_matrix()[1, 5] == v.added_mass_matrix()[5, 1]
    rec = read_record(paths["vehicle"])
    assert rec["stage"] == "ingest" and "manifest.yaml" in rec["inputs"]
    path, line = v.where("vehicle.propellers[0].position_m")
    assert path.endswith("manifest.yaml") and isinstance(line, int)
    text = (tiny / "manifest.yaml").read_text().splitlines()[line - 1]
    assert "position_m" in text


def test_two_propellers_with_one_name_are_refused(tiny, tmp_path):
    def dup(m):
        p = m["vehicle"]["propellers"]
        p.append({"name": p[0]["name"], "position_m": [1.0, -8.0, 0.0]})

    _edit_manifest(tiny, dup)
    with pytest.raises(InputError, match="more than once") as e:
        run(tiny, tmp_path / "out")
    assert e.value.column == "vehicle.propellers"
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())
