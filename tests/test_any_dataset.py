"""Any dataset, round two (issue 26): no false refusals, no silent physics.

The refusals, by class, each with its siblings, as a corpus (``CORPUS``: what is broken,
the stage that refuses it, the file and the key or line it must name); the same cases
give docs/errors.md its round-two table (``scripts/error_catalogue.py --write``). Every
case builds its variant in a temporary folder from the tiny hand-made dataset of
conftest.py or from one small drawn vehicle (``airship_datasets.vehicles``), and runs the
stage's own function; nothing may be written. Beside them, the data that must not be
refused (the false refusals of the issue) and unit tests of each check's numbers.

1. a vehicle that cannot exist: inertia no mass distribution has (not positive definite
   about the CG, a principal moment beyond the sum of the other two, larger than the
   vehicle's extent allows), a CG outside the vehicle, two propellers in one place, a
   propeller inside the envelope or far from it;
2. modal files that disagree: the frequency table against the participation table, a
   rigid-body mode, a mesh in another axis convention, unit, axis or origin than the
   manifest states, shapes not mass-normalised (named against their exports), the gas
   carried otherwise than the mass model says (the message says which assumption
   reconciles the numbers);
3. a coefficient history that has not converged: a drift, the start-up transient only;
4. a case outside its aerodynamic table: angles in radians, a speed outside the table;
5. case options and sweeps that cannot run, refused at planning;
6. operating-system errors: a message, not a traceback;
7. a refusal names the input to fix, not the output it could not build.
"""

from __future__ import annotations

import dataclasses
import errno
import math
import re
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from pipeline.errors import InputError, PipelineError

from conftest import REPO, make_tiny

# -- the bases -----------------------------------------------------------------------------

DRAWN_SEED = 8
"""A small drawn vehicle: 69 m, asymmetric in y, the gas carried on the envelope."""


def tiny(work: Path) -> Path:
    return make_tiny(work / "tiny")


def manifest(root: Path) -> dict:
    return yaml.safe_load((root / "manifest.yaml").read_text())


def write_manifest(root: Path, m: dict) -> None:
    (root / "manifest.yaml").write_text(yaml.safe_dump(m, sort_keys=False))


def edit(root: Path, fn: Callable[[dict], None]) -> Path:
    m = manifest(root)
    fn(m)
    write_manifest(root, m)
    return root


def line_of(root: Path, needle: str, after: str | None = None) -> int:
    """1-based line of the first manifest line containing ``needle`` (after ``after``)."""
    lines = (root / "manifest.yaml").read_text().splitlines()
    start = 0 if after is None else next(i for i, ln in enumerate(lines) if after in ln)
    return next(i for i, ln in enumerate(lines) if i >= start and needle in ln) + 1


def rewrite_exports(root: Path, fn: Callable[[list[str]], list[str]]) -> None:
    """Apply ``fn(cells) -> cells`` to every data row of every mode-shape export."""
    for p in sorted((root / "mechanical").glob("mode_*_*.txt")):
        ls = p.read_bytes().decode().split("\r\n")
        out = [ls[0]] + ["\t".join(fn(ln.split("\t"))) for ln in ls[1:] if ln]
        p.write_bytes(("\r\n".join(out) + "\r\n").encode())


def refused(fn: Callable[[], object]) -> PipelineError:
    """The PipelineError ``fn`` raises (AssertionError when it raises none)."""
    try:
        fn()
    except PipelineError as exc:
        return exc
    raise AssertionError("not refused")


def run_ingest(root: Path, out: Path, parts=("vehicle", "aero", "structure")):
    from pipeline.ingest.stage import run

    return run(root, out, parts)


_DRAWN: dict[str, object] = {}


def drawn(work: Path):
    """(root, IngestResult) of the small drawn vehicle, written once per process."""
    if "res" not in _DRAWN:
        from airship_datasets.vehicles import draw, write
        from pipeline.ingest.stage import ingest

        spec = draw(DRAWN_SEED, small=True)
        root = write(spec, work.parent / f"drawn_{DRAWN_SEED}" / spec.name)
        _DRAWN.update(root=root, res=ingest(root), spec=spec)
    return _DRAWN["root"], _DRAWN["res"]


def basis_of(res, vehicle=None, shapes=None):
    """The modal basis of the drawn vehicle (the unchanged one built once)."""
    from pipeline.fit.modal import build_modal_basis
    from pipeline.options import ModalBasisOptions

    if vehicle is None and shapes is None and "basis" in _DRAWN:
        return _DRAWN["basis"]
    b = build_modal_basis(res.mode_shapes if shapes is None else shapes, res.modes,
                          vehicle or res.vehicle, ModalBasisOptions())
    if vehicle is None and shapes is None:
        _DRAWN["basis"] = b
    return b


def table_of(root, res):
    """The drawn vehicle's linear aerodynamic table (built once)."""
    from pipeline.fit.stage import aero_table
    from pipeline.options import AeroOptions, SteadyOptions

    if "table" not in _DRAWN:
        _DRAWN["table"] = aero_table(res.coefficient_histories,
                                     res.conditions.set_index("condition"), res.vehicle,
                                     SteadyOptions(), AeroOptions(method="linear"),
                                     root.joinpath)[2]
    return _DRAWN["table"]


def fit_aero(root: Path, work: Path, method="linear", non_converged="stop"):
    """Ingest into ``work/ingest``, then the aerodynamic fit into ``work/out`` (which a
    refusal must leave empty)."""
    from pipeline.fit.stage import run_aero
    from pipeline.options import AeroOptions, SteadyOptions

    run_ingest(root, work / "ingest", ("vehicle", "aero"))
    return run_aero(work / "ingest", work / "out", SteadyOptions(non_converged=non_converged),
                    AeroOptions(method=method, cv_methods=(method,)), dataset_dir=root)


def plan(cfg_over: dict) -> None:
    """The planning check on the repository's config.yaml with ``cfg_over`` merged."""
    from pipeline.config import deep_merge, load_config, validate_config
    from pipeline.plan import validate_plan

    cfg = deep_merge(load_config(REPO / "config.yaml"), cfg_over)
    validate_config(cfg)
    validate_plan(cfg)


# -- the corpus ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """``run(work) -> (error, root, expected)``: builds the variant under ``work``, runs the
    stage, returns what it raised, the dataset folder (None for the configuration) and
    what the error must name: ``file`` (relative to the folder, or config.yaml),
    ``line``, ``column`` (key), ``match`` (regex of the message)."""

    id: str
    what: str
    stage: str
    klass: int
    run: Callable[[Path], tuple[PipelineError, Path | None, dict]]


def _vehicle_case(fn, column, match, key_needle=None):
    def run(work):
        root = edit(tiny(work), fn)
        err = refused(lambda: run_ingest(root, work / "out", ("vehicle",)))
        return err, root, {"file": "manifest.yaml", "column": column, "match": match,
                           "line": line_of(root, key_needle) if key_needle else None}
    return run


def _inertia(**kw):
    return lambda m: m["vehicle"]["inertia_kg_m2"].update(kw)


def _two_props(m):
    m["vehicle"]["propellers"].append({"name": "T2", "position_m": [17.0, 8.02, 0.0]})


def _mount(pos):
    def run(work):
        root, res = drawn(work)
        from pipeline.vehicle import Propeller

        v = res.vehicle
        props = (*v.propellers[:-1], Propeller(v.propellers[-1].name, tuple(pos(v))))
        err = refused(lambda: basis_of(res, dataclasses.replace(v, propellers=props)))
        k = len(props) - 1
        return err, root, {"file": "manifest.yaml", "column": f"vehicle.propellers[{k}]"
                           ".position_m", "match": "inside the envelope|no outrigger"}
    return run


def _inside(v):
    x = round(float(np.mean([p.position_m[0] for p in v.propellers])), 2)
    return (x, round(0.3 * v.max_diameter_m / 2, 2), 0.0)


def _far(v):
    x = round(float(np.mean([p.position_m[0] for p in v.propellers])), 2)
    return (x, round(3.5 * v.max_diameter_m, 2), 0.0)


def _modal_case(mutate, file, column, match, line=None):
    def run(work):
        root = tiny(work)
        extra = mutate(root) or {}
        err = refused(lambda: run_ingest(root, work / "out", ("structure",)))
        return err, root, {"file": file, "column": column, "match": match,
                           "line": extra.get("line", line)}
    return run


def _participation_frequency(root):
    p = root / "mechanical" / "participation.txt"
    ls = p.read_bytes().decode().split("\r\n")
    c = ls[2].split("\t")
    c[1] = "3.1"  # mode 2: 3.0 Hz in frequencies.txt
    ls[2] = "\t".join(c)
    p.write_bytes("\r\n".join(ls).encode())
    return {"line": 3}


def _rigid_mode(root):
    p = root / "mechanical" / "frequencies.txt"
    p.write_bytes(p.read_bytes().replace(b"1\t1.5000", b"1\t0.0001"))
    return {"line": line_of(root, "- mode: 1")}


def _axis_along_z(root):
    def swap(c):
        c[1], c[3] = c[3], c[1]
        return c
    rewrite_exports(root, swap)
    return {"line": line_of(root, "structure:")}


def _mesh_in_mm(root):
    rewrite_exports(root, lambda c: [c[0], *(repr(1e3 * float(v)) for v in c[1:4]), c[4]])


def _origin(o):
    def f(root):
        edit(root, lambda m: m["structure"].__setitem__(
            "to_body", {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "origin_m": o}))
        return {"line": line_of(root, "to_body:")}
    return f


def _normalisation(work):
    """Mode 1's shapes read in kg^-1/2 where the solution was in t (x sqrt(1000))."""
    root, res = drawn(work)
    sh = res.mode_shapes.copy()
    one = sh["mode"] == 1
    sh.loc[one, ["ux", "uy", "uz"]] *= math.sqrt(1e3)
    err = refused(lambda: basis_of(res, shapes=sh))
    return err, root, {"file": r"mechanical/mode_01_[xyz]\.txt", "column": None,
                       "match": r"mode 1: phi\^T M phi = (99\d|10\d\d)\.?\d* .*a factor 10\^3"}


def _gas_in_volume(work):
    """The FE model carried the gas on the envelope; the mass model says the volume."""
    root, res = drawn(work)
    v = res.vehicle
    wrong = dataclasses.replace(v, mass_model=dataclasses.replace(v.mass_model,
                                                                  gas_location="volume"))
    err = refused(lambda: basis_of(res, wrong))
    return err, root, {"file": r"mechanical/(mode_\d\d_[xyz]|participation)\.txt",
                       "column": None, "match": r"with structure\.mass_model\.gas_location: "
                       r"envelope .*instead of volume .*they agree"}


def _history(fn, n=None):
    """Apply ``fn(t, y) -> y`` to condition c1's cx history (and keep the first n rows)."""
    def run(work):
        root = tiny(work)
        p = root / "fluent" / "c1.out"
        ls = p.read_text().splitlines()
        head, rows = ls[:3], [r.split() for r in ls[3:]]
        rows = rows[:n] if n else rows
        t = np.array([float(r[-1]) for r in rows])
        y = fn(t, np.array([float(r[1]) for r in rows]))
        for r, v in zip(rows, y):
            r[1] = repr(float(v))
        p.write_text("\n".join(head + [" ".join(r) for r in rows]) + "\n")
        err = refused(lambda: fit_aero(root, work))
        return err, root, {"file": "fluent/c1.out", "column": "cx", "match": MATCH_3[n is None]}
    return run


MATCH_3 = {True: r"not converged: c1 \(fluent/c1\.out\) cx: drift 0\.\d+ of the range",
           False: r"not converged: c1 \(fluent/c1\.out\) cx: .*start-up transient only"}


def _radians(work):
    root = tiny(work)
    edit(root, lambda m: [c.update(alpha_deg=round(math.radians(c["alpha_deg"]), 4),
                                   beta_deg=round(math.radians(c["beta_deg"]), 4))
                          for c in m["aero"]["conditions"]])
    err = refused(lambda: run_ingest(root, work / "out", ("aero",)))
    return err, root, {"file": "manifest.yaml", "column": "aero.conditions[2].beta_deg",
                       "line": line_of(root, "beta_deg: 0.1745"),
                       "match": r"0\.1745 -> 9\.998 deg"}


def _speed(work):
    from pipeline.options import CaseOptions
    from pipeline.sim.simulate import simulate

    root, res = drawn(work)
    table = table_of(root, res)
    case = CaseOptions.from_dict({"controller": "ttc", "reference_speed_m_s": 25.0,
                                  "duration_s": 1.0})
    err = refused(lambda: simulate(res.vehicle, table, basis_of(res), case, name="fast"))
    return err, None, {"file": "config.yaml", "column": "cases.fast.reference_speed_m_s",
                       "match": r"commanded speed 25 m/s outside the aerodynamic table's "
                                r"speeds 2 to 9 m/s"}


def _plan(over, column, match):
    def run(work):
        return refused(lambda: plan(over)), None, {"file": "config.yaml", "column": column,
                                                   "match": match}
    return run


def _sweep(params, **kw):
    return {"sweeps": {"bad": {"bases": ["ttc"], "parameters": params, "datasets":
                               ["reference"], "overrides": {"wind": {"type": "gust"}}, **kw}}}


def _rbf_too_few(work):
    root = tiny(work)
    err = refused(lambda: fit_aero(root, work, method="rbf"))
    return err, root, {"file": "manifest.yaml", "column": "aero.conditions",
                       "line": line_of(root, "conditions:"),
                       "match": r"\d conditions; the rbf method needs at least 10"}


def _not_a_grid(work):
    root = tiny(work)
    err = refused(lambda: fit_aero(root, work, method="linear"))
    return err, root, {"file": "manifest.yaml", "column": "aero.conditions",
                       "line": line_of(root, "conditions:"),
                       "match": r"do not form a full \(V, alpha, beta\) grid"}


def _no_bending_pair(work):
    root, res = drawn(work)
    modes = res.modes.copy()
    modes.loc[modes["direction"] == "y", "kind"] = "other"  # the lateral modes unlabelled
    from pipeline.fit.modal import build_modal_basis
    from pipeline.options import ModalBasisOptions

    err = refused(lambda: build_modal_basis(res.mode_shapes, modes, res.vehicle,
                                            ModalBasisOptions()))
    return err, root, {"file": "manifest.yaml", "column": "structure.modes",
                       "match": r"no bending mode of order 1 in direction y \(manifest\)"}


CORPUS = [
    # 1. a vehicle that cannot exist
    Case("vehicle-inertia-triangle", "Izz 5e5 kg m2, beyond Ixx + Iyy about the CG", "ingest",
         1, _vehicle_case(_inertia(Izz=5e5), "vehicle.inertia_kg_m2",
                          "break the triangle inequality", "inertia_kg_m2")),
    Case("vehicle-inertia-not-positive", "Ixz 3e5 kg m2 (the tensor is not positive definite)",
         "ingest", 1, _vehicle_case(_inertia(Ixz=3e5), "vehicle.inertia_kg_m2",
                                    "not positive definite", "inertia_kg_m2")),
    Case("vehicle-inertia-about-cg", "Ixx 5000 kg m2 about the origin: less than m z_G^2, so "
         "negative about the CG", "ingest", 1,
         _vehicle_case(_inertia(Ixx=5000.0), "vehicle.inertia_kg_m2",
                       r"-?\d.* kg m\^2 about the CG .*not positive definite", "inertia_kg_m2")),
    Case("vehicle-inertia-g-m2", "the inertia in g m2 (1000 times too large)", "ingest", 1,
         _vehicle_case(_inertia(Ixx=1.07e8, Iyy=2.82e8, Izz=2.11e8), "vehicle.inertia_kg_m2",
                       "the farthest any part of the vehicle reaches", "inertia_kg_m2")),
    Case("vehicle-cg-outside", "cg_m z = 40 m under a 10 m hull", "ingest", 1,
         _vehicle_case(lambda m: m["vehicle"].__setitem__("cg_m", [0.0, 0.0, 40.0]),
                       "vehicle.cg_m", "outside everything the vehicle is made of", "cg_m")),
    Case("vehicle-two-propellers-one-place", "a second propeller 2 cm from the first", "ingest",
         1, _vehicle_case(_two_props, "vehicle.propellers[1].position_m",
                          "two propellers in one place", "name: T2")),
    Case("mount-inside-envelope", "a propeller 0.3 radius off the axis (in the gas)",
         "fit-modal", 1, _mount(_inside)),
    Case("mount-far-from-hull", "a propeller 3.5 diameters out", "fit-modal", 1, _mount(_far)),
    # 2. modal files that disagree
    Case("modal-frequency-tables-disagree", "mode 2 at 3.1 Hz in the participation table, 3.0 "
         "in the frequency table", "ingest", 2,
         _modal_case(_participation_frequency, "mechanical/participation.txt",
                     "Frequency [Hz]", r"mode 2: 3\.1 Hz here but 3 Hz in frequencies\.txt")),
    Case("modal-rigid-body-mode", "mode 1 at 1e-4 Hz (a rigid-body mode) in structure.modes",
         "ingest", 2, _modal_case(_rigid_mode, "manifest.yaml", "structure.modes",
                                  "a rigid-body mode")),
    Case("modal-axis-convention", "the model's hull axis along z, to_body the identity (was a "
         "LinAlgError traceback in the fit)", "ingest", 2,
         _modal_case(_axis_along_z, "manifest.yaml", "structure.to_body.rotation",
                     "longest along body z")),
    Case("modal-mesh-unit", "node locations in mm under a '(m)' header", "ingest", 2,
         _modal_case(_mesh_in_mm, "mechanical/mode_01_x.txt", "X Location",
                     r"40000 m long in x, 800 times vehicle\.length_m", 1)),
    Case("modal-axis-offset", "to_body.origin_m z = 5 m: the hull axis 5 m below the origin",
         "ingest", 2, _modal_case(_origin([0.0, 0.0, 5.0]), "manifest.yaml",
                                  "structure.to_body.origin_m", "hull axis passes at")),
    Case("modal-centre-of-volume", "to_body.origin_m x = 25 m: the origin off the centre of "
         "volume", "ingest", 2,
         _modal_case(_origin([25.0, 0.0, 0.0]), "manifest.yaml", "structure.to_body.origin_m",
                     r"centre of volume .* at x = 2\d\.?\d* m")),
    Case("modal-not-mass-normalised", "mode 1's shapes x sqrt(1000) (a tonne read as a kg): "
         "named against its exports, not the participation table", "fit-modal", 2,
         _normalisation),
    Case("modal-gas-location", "the FE model carried the gas on the envelope, the mass model "
         "says the volume: the message names the assumption that reconciles", "fit-modal", 2,
         _gas_in_volume),
    # 3. a history that has not converged
    Case("fit-drift", "cx of c1 drifts by 10 % of its range over the record", "fit", 3,
         _history(lambda t, y: y + 0.1 * 0.02 * t / t[-1])),
    Case("fit-start-up-only", "c1's history cut to 0.38 s of a 0.5 s oscillation", "fit", 3,
         _history(lambda t, y: y, n=20)),
    # 4. outside the aerodynamic table
    Case("aero-angles-in-radians", "alpha_deg and beta_deg written in radians", "ingest", 4,
         _radians),
    Case("sim-speed-outside-table", "a case commanded at 25 m/s, the table up to 9 m/s",
         "sim", 4, _speed),
    # 5. planning
    Case("plan-sweep-unknown-parameter", "a sweep over wind.amplitud_m_s (misspelt)", "plan",
         5, _plan(_sweep({"wind.amplitud_m_s": [1.0]}), "sweeps.bad.parameters."
                  "wind.amplitud_m_s", r"not a case option.*did you mean 'wind\.amplitude")),
    Case("plan-sweep-reversed-uniform", "uniform: [3.0, 0.5]", "plan", 5,
         _plan(_sweep({"wind.amplitude_m_s": {"uniform": [3.0, 0.5]}}, sampling="random",
                      samples=4), "sweeps.bad.parameters.wind.amplitude_m_s.uniform",
               r"\[3\.0, 0\.5\] is a reversed")),
    Case("plan-sweep-reversed-integers", "integers: [9, 2] (was a numpy traceback at "
         "planning)", "plan", 5,
         _plan(_sweep({"wind.azimuth_deg": {"integers": [9, 2]}}, sampling="random",
                      samples=4), "sweeps.bad.parameters.wind.azimuth_deg.integers",
               r"\[9, 2\] is a reversed")),
    Case("plan-sweep-value-out-of-range", "a gust elevation of 120 deg", "plan", 5,
         _plan(_sweep({"wind.elevation_deg": [0.0, 120.0]}),
               "sweeps.bad.parameters.wind.elevation_deg", "120.0 is greater than the maximum")),
    Case("plan-case-angle-in-degrees", "initial_rotation_rad: [0, 0, 30]", "plan", 5,
         _plan({"cases": {"ttc": {"initial_rotation_rad": [0.0, 0.0, 30.0]}}},
               "cases.ttc", "30.0 is greater than the maximum of 3.14")),
    Case("plan-case-shorter-than-a-sample", "duration_s 0.001 with Ts_s 0.01", "plan", 5,
         _plan({"cases": {"ttc": {"duration_s": 0.001}}}, "cases.ttc.duration_s",
               "shorter than one controller sample")),
    Case("plan-case-initial-speed-ignored", "initial_speed_m_s on a ttc case (open loop only)",
         "plan", 5, _plan({"cases": {"ttc": {"initial_speed_m_s": 8.0}}},
                          "cases.ttc.initial_speed_m_s", "applies to the open loop only")),
    # 7. the input to fix
    Case("fit-rbf-too-few", "3 conditions with method rbf (named fit/aero_table.nc before)",
         "fit", 7, _rbf_too_few),
    Case("fit-not-a-grid", "3 scattered conditions with method linear", "fit", 7, _not_a_grid),
    Case("fit-modal-no-bending-pair", "no lateral mode labelled bending (named the ingest "
         "modes table before)", "fit-modal", 7, _no_bending_pair),
]
BY_ID = {c.id: c for c in CORPUS}
assert len(BY_ID) == len(CORPUS)


@pytest.mark.parametrize("case", CORPUS, ids=[c.id for c in CORPUS])
def test_refusal_names_the_input_and_writes_nothing(case, tmp_path):
    err, root, exp = case.run(tmp_path)
    msg = str(err)
    assert isinstance(err, InputError), msg
    if root is None:
        assert err.path == exp["file"], msg
    else:
        rel = Path(err.path).resolve().relative_to(root.resolve()).as_posix()
        assert re.fullmatch(exp["file"], rel), msg
    if exp.get("column") is not None:
        assert err.column is not None and str(err.column).startswith(exp["column"]), msg
    if exp.get("line") is not None:
        assert err.line == exp["line"], msg
    assert re.search(exp["match"], msg), msg
    assert len(msg) <= 4000 and "\n" not in msg
    out = tmp_path / "out"
    assert not out.exists() or not any(p.is_file() for p in out.rglob("*")), list(out.rglob("*"))


def test_docs_list_every_case():
    doc = (REPO / "docs" / "errors.md").read_text()
    missing = [c.id for c in CORPUS if f"| `{c.id}` |" not in doc]
    assert not missing, f"rerun scripts/error_catalogue.py --write; missing {missing}"


# -- what must not be refused --------------------------------------------------------------

def test_exports_with_one_content_across_modes_are_a_note(tmp_path, caplog):
    """An axisymmetric hull's degenerate pair: mode 2's y export has mode 1's z content
    (Mechanical's header names no axis), and mode 2's x that of its own z. Right data:
    ingested, the sharing recorded; only a whole mode's copy is refused (the corpus of
    tests/test_bad_input_corpus.py, manifest-mode-copied-file)."""
    from pipeline.ingest.stage import ingest

    root = tiny(tmp_path)
    mech = root / "mechanical"
    (mech / "mode_02_y.txt").write_bytes((mech / "mode_01_z.txt").read_bytes())
    (mech / "mode_02_x.txt").write_bytes((mech / "mode_02_z.txt").read_bytes())
    res = ingest(root)
    notes = res.units["source"]["shared_exports"]
    assert any("modes[1].files.y" in n and "modes[0].files.z" in n for n in notes), notes
    assert any("modes[1].files.x" in n and "modes[1].files.z" in n for n in notes), notes
    two = res.mode_shapes[res.mode_shapes["mode"] == 2]
    one = res.mode_shapes[res.mode_shapes["mode"] == 1]
    np.testing.assert_array_equal(two["uy"].to_numpy(), one["uz"].to_numpy())
    assert "mode-shape export(s) with another export's content" in caplog.text


def test_gas_on_the_envelope_is_a_mass_model(tmp_path):
    """The FE model's gas as non-structural mass on the envelope: its torsion factors are
    reproduced with gas_location: envelope (to the discretisation of the 270-node mesh),
    and put in the volume they are not (measured on this vehicle: mode shapes'
    normalisation 0.45 in torsion, refused above; see the corpus case)."""
    _, res = drawn(tmp_path)
    assert res.vehicle.mass_model.gas_location == "envelope"
    b = basis_of(res)
    assert b.attrs["gas_location"] == "envelope"
    # tolerance: participation_rtol (0.2); measured 0.02-0.03 on drawn 270-node vehicles
    assert b.attrs["participation_max_error"] < 0.05, b.attrs["participation_check"]


def test_an_unstated_gas_location_is_the_one_the_checks_agree_with(tmp_path):
    """The held-out vehicle of issue 26: its FE model carries the gas on the envelope and
    its manifest, written before gas_location existed, says nothing. The default (the
    volume) fails the mass checks, the envelope passes them all: the fit takes it, warns
    and records why; stated as volume it is refused (the corpus case modal-gas-location)."""
    from pipeline.fit.modal import ModalBasisWarning

    _, res = drawn(tmp_path)
    v = res.vehicle
    unstated = dataclasses.replace(v, mass_model=dataclasses.replace(v.mass_model,
                                                                     gas_location=None))
    with pytest.warns(ModalBasisWarning, match="reconciles only as non-structural mass"):
        b = basis_of(res, unstated)
    assert b.attrs["gas_location"] == "envelope"
    assert b.attrs["gas_location_source"].startswith("inferred")
    assert b.attrs["participation_max_error"] < 0.05


def test_factors_that_agree_pass_whatever_point_they_suggest():
    """The point the rotational factors are about is estimated from o x Gamma_t; where every
    factor agrees within the tolerance, an estimate beyond origin_rtol (0.9 m and 4.2 m on a
    drawn 143 m vehicle whose factors agreed to 0.012) is no evidence: accepted. Factors
    about a point 0.45 L away are still refused, naming it."""
    from pipeline.fit.modal.consistency import check_participation

    rng = np.random.default_rng(1)
    gt = rng.normal(0, 40, (5, 3))
    nodal = np.hstack([gt, rng.normal(0, 500, (5, 3))])
    rigid = np.diag([3000.0] * 3 + [6e5, 9e6, 9e6])
    veh = _tiny_vehicle()
    # factors about a point o: Gamma_r,o = Gamma_r - o x Gamma_t
    o_small = np.array([1.5, 0.0, 0.0])  # 0.03 L: beyond origin_rtol (0.01 L)
    f = nodal.copy()
    f[:, 3:] -= np.cross(o_small, f[:, :3])
    chk = check_participation(f, nodal, rigid, np.ones(5), np.arange(1, 6), 50.0, 0.2, 0.01,
                              veh)
    assert chk.max_error < 0.2 and np.linalg.norm(chk.origin_m - o_small) < 1e-6
    o_far = np.array([22.5, 0.0, 0.0])
    f = nodal.copy()
    f[:, 3:] -= np.cross(o_far, f[:, :3])
    with pytest.raises(InputError, match=r"about the point \(22\.5, "):
        check_participation(f, nodal, rigid, np.ones(5), np.arange(1, 6), 50.0, 0.2, 0.01, veh)


def test_a_tip_station_rounded_by_the_export_is_on_the_hull():
    """A monitor at the tail tip written from the CAD (x = -20.8225 m) lies 5e-4 m outside
    the exported tip node (-2.0822e+001: 5 significant digits): accepted (STATION_RTOL, 1e-4
    of the length); 0.01 of the length outside is refused."""
    from types import SimpleNamespace

    from pipeline.fit.modal.axis_fit import check_station

    fit = SimpleNamespace(x_min=-20.822, x_max=19.456, extent=40.278)
    veh = _tiny_vehicle()
    check_station(fit, -20.8225, "point 'tail'", veh, "monitors[1]")
    with pytest.raises(InputError, match="outside the mesh's x-range"):
        check_station(fit, -20.822 - 0.01 * 40.278, "point 'tail'", veh, "monitors[1]")


def test_a_noisy_settled_history_converges_and_a_drift_does_not():
    """Convergence is the history's: settled noise of 1.2 % of the range (drawn vehicles,
    a campaign narrower than the generator's envelope, were excluded for their fit's RMS
    before) converges on the paper's average; the same history with a drift of 5 % of the
    range over the record does not, and the drift found is the one added."""
    from pipeline.fit.steady import steady_table

    t = np.arange(241) * 0.05
    rng = np.random.default_rng(4)
    hist = {}
    for i, v in enumerate((0.0, 0.05, 0.1)):
        hist[f"c{i}"] = (v + 0.02 * np.exp(-t / 1.5) * np.cos(2 * np.pi * t)
                         + 0.0012 * rng.standard_normal(t.size))
    hist["drift"] = hist["c1"] + 0.05 * 0.1 * t / t[-1]
    rows = [pd.DataFrame({"condition": cond, "V": 5.0, "alpha": 0.1 * i, "beta": 0.0,
                          "step": np.arange(t.size), "time": t, "coefficient": "cx",
                          "value": y}) for i, (cond, y) in enumerate(hist.items())]
    df = steady_table(pd.concat(rows, ignore_index=True)).set_index("condition")
    assert df.loc[["c0", "c1", "c2"], "converged"].all(), df[["why"]]
    assert (df.loc[["c0", "c1", "c2"], "estimator"] == "last_period").all()
    assert not df.loc["drift", "converged"] and "drift" in df.loc["drift", "why"]
    # the truth: 0.0025 over the second half; within three of its standard errors
    assert abs(df.loc["drift", "drift"] - 0.0025) < 3 * df.loc["drift", "drift_se"]


def _tiny_vehicle():
    from pipeline.manifest import load_manifest
    from pipeline.vehicle import vehicle_from_manifest

    if "tiny_vehicle" not in _DRAWN:
        import tempfile

        d = Path(tempfile.mkdtemp())
        _DRAWN["tiny_vehicle"] = vehicle_from_manifest(load_manifest(make_tiny(d / "t")))
        shutil.rmtree(d, ignore_errors=True)
    return _DRAWN["tiny_vehicle"]


# -- unit tests of the checks' numbers -----------------------------------------------------

def test_realisability_of_the_shipped_vehicles_and_its_limits():
    """Table 1 (the reference's) passes: about the CG its principal moments are 97,300,
    211,000 and 272,300 kg m2, the triangle holds with 36,000 to spare. Moving Izz to
    just above Ixx + Iyy about the CG (the limit) is refused, just below is not."""
    from pipeline.realisability import check_vehicle, inertia_about_cg

    v = _tiny_vehicle()
    JG = inertia_about_cg(v.mass_kg, np.asarray(v.cg_m), v.inertia_matrix())
    lam = np.linalg.eigvalsh(JG)
    np.testing.assert_allclose(lam, [97_338.6, 211_000.0, 272_338.6], rtol=1e-4)
    check_vehicle(v)
    limit = JG[0, 0] + JG[1, 1]  # Izz about the CG = about the origin (r_G along z)
    for izz, ok in ((0.999 * limit, True), (1.001 * limit, False)):
        J = v.inertia_matrix().copy()
        J[2, 2] = izz
        w = dataclasses.replace(v, inertia_kg_m2=tuple(map(tuple, J)))
        if ok:
            check_vehicle(w)
        else:
            with pytest.raises(InputError, match="triangle inequality"):
                check_vehicle(w)


def test_os_errors_are_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    """Class 6: a folder where a file is expected, a file where a folder is, a full disk
    (simulated: the write raises ENOSPC): one line naming the file, exit 2, no traceback,
    no temporary file left."""
    from pipeline.__main__ import main

    root = tiny(tmp_path)
    out = tmp_path / "out1"
    (out / "vehicle.json").mkdir(parents=True)
    rc = main(["ingest", "--dataset-dir", str(root), "--out-dir", str(out), "--part",
               "vehicle"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err, err
    assert f"{out / 'vehicle.json'} (writing it from" in err and "EISDIR" in err, err
    assert [p.name for p in out.iterdir()] == ["vehicle.json"]
    (tmp_path / "afile").write_text("")
    rc = main(["ingest", "--dataset-dir", str(root), "--out-dir",
               str(tmp_path / "afile" / "x"), "--part", "vehicle"])
    err = capsys.readouterr().err
    assert rc == 2 and "ENOTDIR" in err and "a file stands where a folder" in err, err

    def full(self, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(self))

    monkeypatch.setattr(Path, "write_text", full)
    out = tmp_path / "out3"
    rc = main(["ingest", "--dataset-dir", str(root), "--out-dir", str(out), "--part",
               "vehicle"])
    err = capsys.readouterr().err
    assert rc == 2 and "No space left on device (operating-system error ENOSPC)" in err, err
    assert "free space" in err and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


def test_a_case_flagged_outside_its_table_reports_the_fraction(tmp_path):
    """Class 4: outside_table: flag runs the case and every artifact says so: the sim
    Dataset's per-sample flags and fractions, the metrics row. Commanded at 12 m/s on a
    table to 9 m/s, every sample is outside in V (fraction 1, flagged, the reason)."""
    from pipeline.metrics import case_metrics
    from pipeline.options import CaseOptions
    from pipeline.sim.simulate import simulate

    root, res = drawn(tmp_path)
    table = table_of(root, res)
    b = basis_of(res)
    inside = simulate(res.vehicle, table, b, CaseOptions.from_dict(
        {"controller": "ttc", "duration_s": 1.0}), name="inside").to_xarray()
    assert inside.attrs["outside_table_fraction"] == 0.0
    assert inside.attrs["outside_table_flagged"] == 0
    ds = simulate(res.vehicle, table, b, CaseOptions.from_dict(
        {"controller": "ttc", "duration_s": 1.0, "reference_speed_m_s": 12.0,
         "outside_table": "flag"}), name="fast").to_xarray()
    assert ds.attrs["status"] == "ok"
    assert ds.attrs["outside_table_fraction_V"] == 1.0 and ds.attrs["outside_table_flagged"]
    assert ds["outside_table"].sel(table_axis="V").values.all()
    assert "commanded speed 12 m/s" in ds.attrs["outside_table_reason"]
    row = case_metrics(ds)
    assert row["outside_table_fraction"] == 1.0 and row["outside_table_flagged"]
    assert ds.attrs["table_V_range_m_s"] == [2.0, 9.0]
