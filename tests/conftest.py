"""Shared fixtures: a tiny hand-made dataset in the real export formats.

The tiny dataset is written here, independently of the reference generator, so
that the parsers are tested against the formats, not against the generator's
own output.
"""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

REAL_EXPORTS = Path(__file__).resolve().parents[1] / ".." / "shared" / "real-exports"
REPO = Path(__file__).resolve().parents[1]

COEFS = ("cx", "cy", "cz", "cl", "cm", "cn")


def mech_num(v: float) -> str:
    """A number as Mechanical writes it: 5 significant digits, 3-digit exponent."""
    if v == 0:
        return "0.e+000"
    m, e = f"{v:.4e}".split("e")
    m = m.rstrip("0")
    if m.endswith("."):
        m += ""
    return f"{m}e{int(e):+04d}"


def write_fluent(path: Path, cols: list[str], rows: list[list[float]], title: str = "t",
                 step_name: str = "Time Step", newline: str = "\n", sep: str = " ") -> None:
    head = [f'"{title}"', f'"{step_name}" "{cols[0]} etc.."',
            "(" + " ".join(f'"{c}"' for c in [step_name, *cols, "flow-time"]) + ")"]
    body = [sep.join([str(int(r[0]))] + [repr(float(x)) for x in r[1:]]) for r in rows]
    path.write_text(newline.join(head + body) + newline)


def history(value: float, steps: int = 121, dt: float = 0.02) -> list[float]:
    return [value + 0.1 * math.exp(-k * dt / 0.4) * math.cos(2 * math.pi * k * dt / 0.5)
            for k in range(steps)]


def make_tiny(root: Path, n_modes: int = 2) -> Path:
    """Write a valid tiny dataset: 3 conditions, a 12-node mesh, n_modes modes."""
    (root / "fluent").mkdir(parents=True)
    (root / "monitors").mkdir()
    (root / "mechanical").mkdir()
    conds = []
    for i, (V, a, b) in enumerate([(5.0, 0.0, 0.0), (10.0, 5.0, 0.0), (10.0, 0.0, 10.0)]):
        cid = f"c{i}"
        hs = [history(0.01 * (j + 1) * (1 + i)) for j in range(6)]
        rows = [[k, *[h[k] for h in hs], k * 0.02] for k in range(121)]
        write_fluent(root / "fluent" / f"{cid}.out", list(COEFS), rows, title=f"{cid}-rfile")
        mrows = [[k, 0.01 * (1 - math.exp(-k / 10)), 0.02, 0.005, k * 0.02] for k in range(121)]
        write_fluent(root / "monitors" / f"{cid}.out", ["disp-nose", "disp-tail", "disp-maxdiam"],
                     mrows, title=f"{cid}-disp-rfile")
        conds.append({"id": cid, "V_m_s": V, "alpha_deg": a, "beta_deg": b,
                      "file": f"fluent/{cid}.out", "monitor_file": f"monitors/{cid}.out"})
    nodes = np.array([101, 102, 105, 110, 111, 200, 201, 202, 300, 301, 302, 999])
    x = np.linspace(-20, 20, nodes.size)
    y = 3.0 * np.cos(np.arange(nodes.size))
    z = 3.0 * np.sin(np.arange(nodes.size))
    modes = []
    for j in range(1, n_modes + 1):
        files = {}
        for d, amp in zip("xyz", (0.0, 0.01 * j, 0.02 * j)):
            vals = amp * np.sin(j * np.pi * (x + 20) / 40)
            lines = ["Node Number\tX Location (m)\tY Location (m)\tZ Location (m)\t"
                     "Directional Deformation (m)"]
            lines += ["\t".join([str(n), mech_num(a), mech_num(b), mech_num(c), mech_num(v)])
                      for n, a, b, c, v in zip(nodes, x, y, z, vals)]
            f = f"mechanical/mode_{j:02d}_{d}.txt"
            (root / f).write_bytes(("\r\n".join(lines) + "\r\n").encode())
            files[d] = f
        modes.append({"mode": j, "label": f"bending {j} z", "kind": "bending", "order": j,
                      "direction": "z", "files": files})
    freq = ["Mode\tFrequency [Hz]"] + [f"{j}\t{1.5 * j:.4f}" for j in range(1, n_modes + 2)]
    (root / "mechanical" / "frequencies.txt").write_bytes(("\r\n".join(freq) + "\r\n").encode())
    part = ["Mode\tFrequency [Hz]\tX\tY\tZ\tROTX\tROTY\tROTZ"] + [
        f"{j}\t{1.5 * j:.4f}\t0\t0.1\t{2.0 / j}\t0\t{-30.0 / j}\t0.5"
        for j in range(1, n_modes + 2)]
    (root / "mechanical" / "participation.txt").write_bytes(("\r\n".join(part) + "\r\n").encode())
    manifest = {
        "schema_version": 1, "name": root.name, "description": "tiny test dataset",
        "vehicle": {
            "length_m": 50.0, "max_diameter_m": 10.0, "volume_m3": 5219.0, "mass_kg": 2682.0,
            "cg_m": [0.0, 0.0, 1.898],
            "inertia_kg_m2": {"Ixx": 1.07e5, "Iyy": 2.82e5, "Izz": 2.11e5, "Ixz": 70.0,
                              "Ixy": 0.0, "Iyz": 0.0},
            "added_mass": {"m11": 510.0, "m22": 5070.0, "m33": 5070.0, "m44": 6.88e4,
                           "m55": 5.85e5, "m66": 5.85e5, "m26": 1.29e4, "m35": -1.29e4},
            "propellers": [{"name": "T1", "position_m": [17.0, 8.0, 0.0]}],
            "thrust_limits": {"f_min_N": 0.0, "f_max_N": 500.0, "mu_min_deg": -180.0,
                              "mu_max_deg": 180.0}},
        "atmosphere": {"altitude_m": 20000.0, "temperature_K": 216.65, "density_kg_m3": 0.08891,
                       "gravity_m_s2": 9.80665},
        "aero": {"reference": {"area_m2": 300.9, "length_m": 17.35,
                               "moment_center_m": [0.0, 0.0, 0.0]},
                 "coefficients": {c: {"column": c, "scale": 1.0} for c in COEFS},
                 "time_step_s": 0.02, "conditions": conds},
        "monitors": [{"name": "nose", "column": "disp-nose", "position_m": [25.0, 0, 0]},
                     {"name": "tail", "column": "disp-tail", "position_m": [-25.0, 0, 0]},
                     {"name": "max_diameter", "column": "disp-maxdiam",
                      "position_m": [0.0, 0, -5.0]}],
        "structure": {"frequencies_file": "mechanical/frequencies.txt",
                      "participation_file": "mechanical/participation.txt",
                      "units": {"length": "m", "mass": "kg"}, "modes": modes},
    }
    (root / "manifest.yaml").write_text(yaml.safe_dump(manifest, sort_keys=False))
    return root


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    return make_tiny(tmp_path / "tiny")


@pytest.fixture
def real_exports() -> Path:
    if not REAL_EXPORTS.is_dir():
        pytest.skip("../shared/real-exports not present")
    return REAL_EXPORTS.resolve()


def copy_dataset(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


@pytest.fixture(scope="session")
def reference_processed(tmp_path_factory) -> Path:
    """Ingest and fit artifacts of the shipped reference dataset, built once per session
    (about 6 s) in the session's temp folder: ``<root>/ingest``, ``<root>/fit``.

    Tests that need fitted artifacts use this instead of data/processed/, which a fresh
    clone does not have.
    """
    from pipeline.fit.stage import run_aero, run_modal
    from pipeline.ingest.stage import run as run_ingest
    from pipeline.options import AeroOptions, ModalBasisOptions, SteadyOptions

    ref = REPO / "data" / "raw" / "reference"
    root = tmp_path_factory.getbasetemp() / "reference_processed"
    if not (root / "fit" / "modal_basis.nc").is_file():
        run_ingest(ref, root / "ingest")
        run_aero(root / "ingest", root / "fit", SteadyOptions(), AeroOptions(), dataset_dir=ref)
        run_modal(root / "ingest", root / "fit", ModalBasisOptions())
    return root


def _process(name: str, root: Path) -> Path:
    """ingest + fit of the shipped dataset ``name`` into ``root`` with the options
    config.yaml gives it (its dataset_overrides merged in)."""
    from pipeline.config import dataset_config, load_config
    from pipeline.fit.stage import run_aero, run_modal
    from pipeline.ingest.stage import run as run_ingest
    from pipeline.options import aero_options, modal_basis_options, steady_options

    raw = REPO / "data" / "raw" / name
    fit = dataset_config(load_config(REPO / "config.yaml"), name).get("fit", {})
    if not (root / "fit" / "modal_basis.nc").is_file():
        run_ingest(raw, root / "ingest")
        run_aero(root / "ingest", root / "fit", steady_options(fit.get("steady")),
                 aero_options(fit.get("aero")), dataset_dir=raw)
        run_modal(root / "ingest", root / "fit", modal_basis_options(fit.get("modal_basis")))
    return root


@pytest.fixture(scope="session")
def skyship_b_processed(tmp_path_factory) -> Path:
    """Ingest and fit artifacts of the shipped ``skyship_b`` dataset (config.yaml's options
    for it), built once per session: ``<root>/ingest``, ``<root>/fit``."""
    return _process("skyship_b", tmp_path_factory.getbasetemp() / "skyship_b_processed")


def _load(root: Path, name: str):
    import xarray as xr

    from pipeline.vehicle import load_vehicle

    with xr.open_dataset(root / "fit" / "aero_table.nc") as t, \
            xr.open_dataset(root / "fit" / "modal_basis.nc") as b:
        return load_vehicle(root / "ingest"), t.load(), b.load()


@pytest.fixture(scope="session")
def reference_data(reference_processed):
    """(Vehicle, aero table, modal basis) of the shipped reference dataset."""
    return _load(reference_processed, "reference")


@pytest.fixture(scope="session")
def skyship_b_data(skyship_b_processed):
    """(Vehicle, aero table, modal basis) of the shipped skyship_b dataset."""
    return _load(skyship_b_processed, "skyship_b")


NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
"""A number wherever it stands: between blanks, in a YAML flow list (``[2.06, 0.5]``), in
a quoted string. The text between numbers is compared exactly."""

DATASET_RTOL = 2e-4
"""Relative tolerance of a regenerated dataset's numbers (docs/testing.md, tolerance
policy): a last-digit flip of the 5 significant digits Mechanical prints."""
DATASET_ATOL = 1e-9
"""Absolute tolerance as a fraction of the largest number on the same line: the
generator's values differ between an Intel Xeon and an AMD EPYC by at most 7.5e-12 of
it (measured on both shipped datasets: Fluent histories 3.1e-12, Mechanical exports
7.5e-12, monitors 1.3e-12, manifests 8.6e-16), so 1e-9 is 130 times what another CPU
gives; per line, so that a manifest's small numbers are not judged against its inertia."""


def _numbers(text: str) -> tuple[np.ndarray, np.ndarray]:
    """The numbers of a text and, for each, the largest magnitude on its line."""
    vals: list[float] = []
    scales: list[float] = []
    for line in text.splitlines():
        v = [float(t) for t in NUMBER.findall(line)]
        vals += v
        scales += [max(map(abs, v))] * len(v) if v else []
    return np.array(vals), np.array(scales)


def assert_same_file(a: Path, b: Path) -> None:
    """Same text except numbers, which agree within DATASET_RTOL and DATASET_ATOL (the
    tolerance policy of docs/testing.md: printed precision and the measured difference
    between CPUs); line endings and the text between the numbers must be identical."""
    ta, tb = a.read_bytes().decode(), b.read_bytes().decode()
    assert ("\r\n" in ta) == ("\r\n" in tb), f"{a.name}: line endings differ"
    assert NUMBER.sub("#", ta) == NUMBER.sub("#", tb), f"{a.name}: non-numeric text differs"
    na, scale = _numbers(ta)
    nb, _ = _numbers(tb)
    assert na.size == nb.size, f"{a.name}: {na.size} vs {nb.size} numbers"
    bad = np.abs(nb - na) > DATASET_RTOL * np.abs(na) + DATASET_ATOL * scale
    if bad.any():
        i = int(np.argmax(bad))
        raise AssertionError(f"{a.name}: {int(bad.sum())} numbers differ beyond the tolerance "
                             f"(docs/testing.md), the first {na[i]!r} against {nb[i]!r}")


def assert_same_dataset(committed: Path, new: Path) -> None:
    """A regenerated dataset folder holds the committed one's files, each the same
    (:func:`assert_same_file`)."""
    files_ref = sorted(p.relative_to(committed) for p in committed.rglob("*") if p.is_file())
    files_new = sorted(p.relative_to(new) for p in new.rglob("*") if p.is_file())
    assert files_ref == files_new
    for rel in files_ref:
        assert_same_file(committed / rel, new / rel)


NUMERIC_MODULES = {
    "test_analysis", "test_behaviour_kept", "test_oracles", "test_reference_dataset",
    "test_linalg", "test_loop", "test_python_rhs", "test_lqr", "test_aero_table",
    "test_fit_steady", "test_allocation", "test_limits", "test_modal_basis",
}
"""Modules whose every test compares floats with stored or independently computed numbers:
marked ``numeric``, so tests/test_other_cpu.py runs them again under the second rounding
configuration (docs/testing.md). Single tests elsewhere carry the mark themselves."""


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.module.__name__.rsplit(".", 1)[-1] in NUMERIC_MODULES:
            item.add_marker(pytest.mark.numeric)
