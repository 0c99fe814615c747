"""Ingest stage on the tiny dataset: tables, units, conversions, bad input, atomicity."""

from __future__ import annotations

import re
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
    """mm-t-s solver units: a mass-normalised shape converts by 1/sqrt(1000), not by 1e-3.
    The node locations are written in mm too (the header's unit: the same mesh)."""
    base = ingest(tiny)
    _edit_manifest(tiny, lambda m: m["structure"].__setitem__("units",
                                                               {"length": "mm", "mass": "t"}))
    for f in (tiny / "mechanical").glob("mode_*.txt"):
        f.write_bytes(f.read_bytes().replace(b"(m)", b"(mm)"))
        _rewrite_export(f, lambda n, xyz, v: (1e3 * xyz, v))
    conv = ingest(tiny)
    # header mm and solver mm: the numbers are shapes in t^-1/2 -> / sqrt(1000) in kg^-1/2
    np.testing.assert_allclose(conv.mode_shapes.uz, base.mode_shapes.uz / np.sqrt(1e3))
    np.testing.assert_allclose(conv.mode_shapes.x, base.mode_shapes.x, rtol=1e-4)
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
    # rotational factors about the body origin: R Gamma_r + o x (R Gamma_t), o = (1, 0, 0)
    np.testing.assert_allclose(rot.modes.gamma_ry, base.modes.gamma_ry + base.modes.gamma_z)
    np.testing.assert_allclose(rot.modes.gamma_rz, -base.modes.gamma_rz + base.modes.gamma_y)


def _rewrite_export(path, fn):
    """Apply ``fn(node, xyz, value) -> (xyz, value)`` to a tiny Mechanical export."""
    from conftest import mech_num

    ls = path.read_bytes().decode().split("\r\n")
    out = [ls[0]]
    for ln in ls[1:]:
        if ln:
            c = ln.split("\t")
            xyz, v = fn(int(c[0]), np.array([float(x) for x in c[1:4]]), float(c[4]))
            out.append("\t".join([c[0], *map(mech_num, xyz), mech_num(v)]))
    path.write_bytes(("\r\n".join(out) + "\r\n").encode())


def test_one_structure_in_two_model_frames_gives_one_body_frame(tiny):
    """The tiny structure exported from a model whose frame is the body frame turned by pi
    about y and moved by o, with MAPDL's participation factors about that model's origin
    (Gamma_r,model = R^T (Gamma_r - o x Gamma_t)): ingest with to_body = (R, o) gives the
    body-frame tables of the original, the rotational factors included."""
    base = ingest(tiny)
    R = np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
    o = np.array([2.0, 0.5, -1.0])
    comps = {}
    for f in sorted((tiny / "mechanical").glob("mode_*_?.txt")):
        j, d = int(f.stem.split("_")[1]), f.stem[-1]
        vals = {}
        _rewrite_export(f, lambda n, xyz, v, vals=vals: (xyz, vals.setdefault(n, v)))
        comps[(j, d)] = vals
    for j, d in comps:
        k = "xyz".index(d)

        def fn(n, xyz, v, j=j, k=k):
            u = np.array([comps[(j, a)][n] for a in "xyz"])
            return R.T @ (xyz - o), (R.T @ u)[k]  # model coordinates and components
        _rewrite_export(tiny / "mechanical" / f"mode_{j:02d}_{'xyz'[k]}.txt", fn)
    p = tiny / "mechanical" / "participation.txt"
    ls = p.read_bytes().decode().split("\r\n")
    rows = [ls[0]]
    for ln in ls[1:]:
        if ln:
            c = ln.split("\t")
            g = np.array([float(x) for x in c[2:]])
            gt, gr = R.T @ g[:3], R.T @ (g[3:] - np.cross(o, g[:3]))
            rows.append("\t".join(c[:2] + [repr(float(x)) for x in (*gt, *gr)]))
    p.write_bytes(("\r\n".join(rows) + "\r\n").encode())
    _edit_manifest(tiny, lambda m: m["structure"].__setitem__(
        "to_body", {"rotation": R.tolist(), "origin_m": o.tolist()}))
    got = ingest(tiny)
    cols = ["gamma_x", "gamma_y", "gamma_z", "gamma_rx", "gamma_ry", "gamma_rz"]
    np.testing.assert_allclose(got.modes[cols].to_numpy(), base.modes[cols].to_numpy(),
                               atol=1e-12)
    np.testing.assert_allclose(got.mode_shapes[["x", "y", "z"]].to_numpy(),
                               base.mode_shapes[["x", "y", "z"]].to_numpy(), atol=2e-4)
    np.testing.assert_allclose(got.mode_shapes[["ux", "uy", "uz"]].to_numpy(),
                               base.mode_shapes[["ux", "uy", "uz"]].to_numpy(), rtol=1e-4,
                               atol=1e-9)


def test_coefficient_column_mapping_and_scale(tiny):
    """Another team's column name and sign convention (cfz-up = -cz), by configuration."""
    base = ingest(tiny).coefficient_histories
    for f in (tiny / "fluent").glob("*.out"):
        f.write_text(f.read_text().replace('"cz"', '"cfz-up"'))
    _edit_manifest(tiny, lambda m: m["aero"]["coefficients"].__setitem__(
        "cz", {"column": "cfz-up", "scale": -1.0}))
    got = ingest(tiny).coefficient_histories
    np.testing.assert_allclose(got[got.coefficient == "cz"].value.to_numpy(),
                               -base[base.coefficient == "cz"].value.to_numpy())
    np.testing.assert_array_equal(got[got.coefficient == "cx"].value.to_numpy(),
                                  base[base.coefficient == "cx"].value.to_numpy())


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


# -- the time step (issue 16 §4) --------------------------------------------------------------

def _scale_times(path, factor):
    """Multiply the flow-time column (the last) of a report file."""
    ls = path.read_text().splitlines(keepends=True)
    out = []
    for ln in ls:
        if ln[:1].isdigit():
            c = ln.split()
            c[-1] = repr(float(c[-1]) * factor)
            ln = " ".join(c) + "\n"
        out.append(ln)
    path.write_text("".join(out))


def test_a_time_step_other_than_the_manifest_s_is_refused(tiny, tmp_path):
    """The file's rows are 0.01 s apart, the manifest says 0.02 s."""
    _scale_times(tiny / "fluent" / "c1.out", 0.5)
    with pytest.raises(InputError, match=r"advances by 0.01 s from step 0 \(line 4\) to step "
                                         r"1, 0.02 s at aero.time_step_s = 0.02 s") as e:
        run(tiny, tmp_path / "out")
    assert e.value.path.endswith("c1.out") and e.value.line == 5
    assert e.value.column == "flow-time"
    lines = (tiny / "manifest.yaml").read_text().splitlines()
    k = next(i for i, ln in enumerate(lines, 1) if "time_step_s" in ln)
    assert f"manifest.yaml line {k}" in str(e.value)
    # without aero.time_step_s (adaptive time stepping) the run is taken as it is: its
    # monitor file then has to be of the same run (the same times at the same steps)
    _edit_manifest(tiny, lambda m: m["aero"].pop("time_step_s"))
    with pytest.raises(InputError, match=r"step 1 is at flow-time 0.02 here but at 0.01 in "
                                         r"c1.out \(line 5\)") as e:
        ingest(tiny)
    assert e.value.path.endswith("monitors/c1.out") and e.value.line == 5
    _scale_times(tiny / "monitors" / "c1.out", 0.5)
    h = ingest(tiny).coefficient_histories
    t = h[(h.condition == "c1") & (h.coefficient == "cx")].time.to_numpy()
    np.testing.assert_allclose(np.diff(t), 0.01)


def _legacy(path, times, src):
    """Write the tiny monitor file ``src`` in the older two-line format (time only)."""
    rows = [ln.split() for ln in src.splitlines() if ln[:1].isdigit()]
    body = "".join(f"{t:.5e}\t" + "\t".join(f"{float(v):.5e}" for v in r[1:-1]) + "\n"
                   for r, t in zip(rows, times))
    path.write_text('"c0 deformation convergence"\n"Flow Time" "disp-nose" "disp-tail" '
                    '"disp-maxdiam"\n' + body)


def test_time_only_monitor_files_on_and_off_the_grid(tiny):
    base = ingest(tiny).monitor_histories
    src = (tiny / "monitors" / "c0.out").read_text()
    _legacy(tiny / "monitors" / "c0.out", 0.02 * np.arange(121), src)
    got = ingest(tiny).monitor_histories
    sel = (got.condition == "c0") & (got.point == "nose")
    np.testing.assert_array_equal(got[sel].step.to_numpy(), np.arange(121))
    np.testing.assert_allclose(got[sel].displacement.to_numpy(),
                               base[(base.condition == "c0") & (base.point == "nose")]
                               .displacement.to_numpy(), rtol=1e-5)
    _legacy(tiny / "monitors" / "c0.out", 0.01 * np.arange(121), src)  # two rows a step
    with pytest.raises(InputError, match=r"0\.500 time steps after the first row") as e:
        ingest(tiny)
    assert e.value.line == 4 and e.value.column == "Flow Time"


# -- what a manifest maps to what (issue 16 §2) -----------------------------------------------

def test_a_coefficient_mapped_to_the_time_column_is_refused(tiny):
    _edit_manifest(tiny, lambda m: m["aero"]["coefficients"].__setitem__(
        "cn", {"column": "flow-time"}))
    with pytest.raises(InputError, match=r"is the step or time column of c0\.out") as e:
        ingest(tiny)
    assert e.value.column == "aero.coefficients.cn.column"


def test_frequencies_and_participation_may_be_one_table(tiny):
    """The participation table has a frequency column: one file may serve as both."""
    base = ingest(tiny).modes
    _edit_manifest(tiny, lambda m: m["structure"].__setitem__(
        "frequencies_file", "mechanical/participation.txt"))
    got = ingest(tiny).modes
    pd.testing.assert_frame_equal(got, base)


def test_one_report_file_may_hold_a_condition_s_coefficients_and_monitors(tiny):
    """Fluent can write several report definitions into one file: file and monitor_file of
    one condition may then be that file (another condition's file may not)."""
    base = ingest(tiny)
    rep = (tiny / "fluent" / "c0.out").read_text().splitlines()
    mon = (tiny / "monitors" / "c0.out").read_text().splitlines()
    head = ('"c0-rfile"\n"Time Step" "cx etc.."\n("Time Step" "cx" "cy" "cz" "cl" "cm" "cn" '
            '"disp-nose" "disp-tail" "disp-maxdiam" "flow-time")\n')
    body = "".join(" ".join(a.split()[:-1] + b.split()[1:]) + "\n"
                   for a, b in zip(rep[3:], mon[3:]))
    (tiny / "fluent" / "c0.out").write_text(head + body)
    _edit_manifest(tiny, lambda m: m["aero"]["conditions"][0].__setitem__(
        "monitor_file", "fluent/c0.out"))
    got = ingest(tiny)
    for t in ("coefficient_histories", "monitor_histories"):
        pd.testing.assert_frame_equal(getattr(got, t), getattr(base, t))
    _edit_manifest(tiny, lambda m: m["aero"]["conditions"][1].__setitem__(
        "monitor_file", "fluent/c0.out"))
    with pytest.raises(InputError, match="two flight conditions \\('c0' and 'c1'\\)") as e:
        ingest(tiny)
    assert e.value.column == "aero.conditions[1].monitor_file"


def test_an_all_zero_export_may_stand_for_several_components(tiny):
    """A symmetric model gives exactly zero components; one zero export may serve them all
    (the reference dataset ships identical all-zero exports), a non-zero one may not."""
    base = ingest(tiny)
    z = (tiny / "mechanical" / "mode_01_x.txt").read_bytes()  # amplitude 0: all zero
    assert all(ln.split(b"\t")[-1].strip() == b"0.e+000" for ln in z.splitlines()[1:])
    (tiny / "mechanical" / "zero_x.txt").write_bytes(z)
    _edit_manifest(tiny, lambda m: m["structure"]["modes"][1]["files"].__setitem__(
        "x", "mechanical/zero_x.txt"))
    pd.testing.assert_frame_equal(ingest(tiny).mode_shapes, base.mode_shapes)
    _edit_manifest(tiny, lambda m: m["structure"]["modes"][1]["files"].__setitem__(
        "y", "mechanical/mode_01_y.txt"))
    with pytest.raises(InputError, match=re.escape(
            "structure.modes[1].files.y = 'mechanical/mode_01_y.txt' is the same file as "
            "structure.modes[0].files.y")) as e:
        ingest(tiny)
    assert e.value.path.endswith("manifest.yaml") and e.value.line is not None


def test_conditions_keep_the_report_title_and_its_encoding(tiny):
    p = tiny / "fluent" / "c1.out"
    p.write_bytes(p.read_bytes().replace(b'"c1-rfile"', "\"c1 \u03b1=5\u00b0\"".encode("cp1252",
                                                                                         "replace")))
    c = ingest(tiny).conditions.set_index("condition")
    assert c.loc["c1", "header_encoding"] == "cp1252"
    assert c.loc["c1", "title"] == "c1 ?=5\u00b0"  # cp1252 has no alpha: written as '?'
    assert c.loc["c0", "title"] == "c0-rfile" and c.loc["c0", "header_encoding"] == "utf-8"


def test_moments_about_another_point_are_moved_to_the_body_origin(tiny):
    """Fluent's moment coefficients about c = moment_center_m: C_M,c = C_M,o - c x C_F / l.
    Written that way, with the manifest naming c, ingest gives the moments about the body
    origin (the frame every later stage uses)."""
    base = ingest(tiny).coefficient_histories
    c, l_ref = np.array([-3.0, 0.5, 1.2]), 17.35
    for f in sorted((tiny / "fluent").glob("*.out")):
        ls = f.read_text().splitlines(keepends=True)
        cols = ls[2].strip("()\n").replace('"', "").split(" ")
        cols = ["Time Step", *[x for x in cols if x not in ("Time", "Step")]]
        out = ls[:3]
        for ln in ls[3:]:
            v = np.array([float(x) for x in ln.split()])
            force = v[[cols.index(k) for k in ("cx", "cy", "cz")]]
            mom = np.cross(c, force) / l_ref
            for k, name in enumerate(("cl", "cm", "cn")):
                v[cols.index(name)] -= mom[k]
            out.append(" ".join([str(int(v[0]))] + [repr(float(x)) for x in v[1:]]) + "\n")
        f.write_text("".join(out))
    _edit_manifest(tiny, lambda m: m["aero"]["reference"].__setitem__("moment_center_m",
                                                                     c.tolist()))
    got = ingest(tiny).coefficient_histories
    np.testing.assert_allclose(got.value.to_numpy(), base.value.to_numpy(), rtol=1e-12,
                               atol=1e-15)
    # not vacuous: the files' own moments are not the body-origin ones
    from pipeline.ingest.fluent import parse_report

    raw_cm = parse_report(tiny / "fluent" / "c0.out").column("cm")
    want = base[(base.condition == "c0") & (base.coefficient == "cm")].value.to_numpy()
    assert np.abs(raw_cm - want).min() > 1e-3


def test_six_digit_times_of_the_older_format_pass_the_time_step_check(tiny):
    """A run at t = 100 s with a 2.5 ms step: the older monitor format prints 6 digits
    (1.00003e+02), so its rows are 2 or 3 ms apart; the check allows for that rounding
    (2e-6 of t would not), and the monitor file still matches its report file (written at
    full precision)."""
    dt = 0.0025
    _edit_manifest(tiny, lambda m: m["aero"].__setitem__("time_step_s", dt))
    for f in (tiny / "fluent").glob("*.out"):
        ls = f.read_text().splitlines(keepends=True)
        out = ls[:3]
        for ln in ls[3:]:
            c = ln.split()
            c[-1] = repr(100.0 + int(c[0]) * dt)
            out.append(" ".join(c) + "\n")
        f.write_text("".join(out))
    for f in (tiny / "monitors").glob("*.out"):
        rows = [ln.split() for ln in f.read_text().splitlines() if ln[:1].isdigit()]
        f.write_text(f'"{f.stem} deformation convergence"\n"Time Step" "Flow Time" "disp-nose" '
                     '"disp-tail" "disp-maxdiam"\n' + "".join(
                         f"{r[0]}\t{100.0 + int(r[0]) * dt:.5e}\t"
                         + "\t".join(f"{float(v):.5e}" for v in r[1:-1]) + "\n" for r in rows))
    got = ingest(tiny)
    m = got.monitor_histories
    t = m[(m.condition == "c0") & (m.point == "nose")].time.to_numpy()
    assert t[0] == 100.0 and set(np.round(np.diff(t), 6)) == {0.002, 0.003}
