"""Shared fixtures: a tiny hand-made dataset in the real export formats.

The tiny dataset is written here, independently of the reference generator, so
that the parsers are tested against the formats, not against the generator's
own output.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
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


def missing_real_export(what: str) -> None:
    """A real export sample is absent: skipped on a developer's clone, a failure on CI
    (the environment variable ``CI`` set), where a silent skip would hide that the
    parsers were never run against real files."""
    if os.environ.get("CI"):
        pytest.fail(f"{what} is missing on CI (CI is set): the real-export tests need it")
    pytest.skip(f"{what} not present")


def real_exports_dir(path: Path = REAL_EXPORTS) -> Path:
    """The real export samples' folder (../shared/real-exports), resolved; absent:
    :func:`missing_real_export`."""
    if not path.is_dir():
        missing_real_export(f"{path} (../shared/real-exports)")
    return path.resolve()


@pytest.fixture
def real_exports() -> Path:
    return real_exports_dir()


def copy_dataset(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def build_reference(root: Path) -> Path:
    """Ingest and fit artifacts of the shipped reference dataset (default options) in
    ``root``: ``<root>/ingest``, ``<root>/fit`` (about 6 s; nothing when they exist)."""
    from pipeline.fit.stage import run_aero, run_modal
    from pipeline.ingest.stage import run as run_ingest
    from pipeline.options import AeroOptions, ModalBasisOptions, SteadyOptions

    ref = REPO / "data" / "raw" / "reference"
    if not (root / "fit" / "modal_basis.nc").is_file():
        run_ingest(ref, root / "ingest")
        run_aero(root / "ingest", root / "fit", SteadyOptions(), AeroOptions(), dataset_dir=ref)
        run_modal(root / "ingest", root / "fit", ModalBasisOptions())
    return root


@pytest.fixture(scope="session")
def reference_processed(request, tmp_path_factory) -> Path:
    """Ingest and fit artifacts of the shipped reference dataset, ``<root>/ingest`` and
    ``<root>/fit``: the copy prepared once before the workers started (read-only, shared
    by every worker; :func:`pytest_sessionstart`), else built once per session (about
    6 s) in the session's temp folder.

    Tests that need fitted artifacts use this instead of data/processed/, which a fresh
    clone does not have.
    """
    shared = prepared_dir(request.config)
    if shared is not None:
        return shared / "reference"
    return build_reference(tmp_path_factory.getbasetemp() / "reference_processed")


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
def skyship_b_processed(request, tmp_path_factory) -> Path:
    """Ingest and fit artifacts of the shipped ``skyship_b`` dataset (config.yaml's options
    for it), built once per session: ``<root>/ingest``, ``<root>/fit``."""
    shared = prepared_dir(request.config)
    if shared is not None:
        return shared / "skyship_b"
    return _process("skyship_b", tmp_path_factory.getbasetemp() / "skyship_b_processed")


@pytest.fixture(scope="session")
def lowalt_a_processed(request, tmp_path_factory) -> Path:
    """Ingest and fit artifacts of the shipped ``lowalt_a`` dataset (config.yaml's options
    for it), built once per session (or prepared by tests/warm_numba.py)."""
    shared = prepared_dir(request.config)
    if shared is not None and (shared / "lowalt_a" / "fit" / "modal_basis.nc").is_file():
        return shared / "lowalt_a"
    return _process("lowalt_a", tmp_path_factory.getbasetemp() / "lowalt_a_processed")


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


@pytest.fixture(scope="session")
def lowalt_a_data(lowalt_a_processed):
    """(Vehicle, aero table, modal basis) of the shipped lowalt_a dataset."""
    return _load(lowalt_a_processed, "lowalt_a")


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


SECONDS = {
    "workflow": 240, "test_other_cpu": 110, "test_figures": 49, "test_untrusted_input": 34,
    "test_free_free": 29, "test_every_case": 27, "test_propeller_count": 26,
    "test_reference_structure": 23, "test_bad_input_corpus": 22, "test_workflow": 20,
    "test_ensembles": 19, "test_recordings": 15, "test_viewer": 14, "test_reference_dataset": 14,
    "test_behaviour_kept": 14, "test_fit_stage": 12, "test_second_dataset": 12,
}
"""About how long each xdist group runs (s, measured; a module is its own group unless it
names one): the longest go first, so that neither worker idles at the end. The others
follow in collection order."""


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """The ``numeric`` mark on NUMERIC_MODULES; every module its own xdist group (the
    module's fixtures are built once, as with --dist loadfile) unless its tests name one
    (``workflow``: the tests of the shared README run, tests/workflow_run.py); the groups
    ordered longest first (SECONDS). Before xdist reads the groups (tryfirst)."""
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1]
        if module in NUMERIC_MODULES:
            item.add_marker(pytest.mark.numeric)
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(module))

    def group(item):
        return item.get_closest_marker("xdist_group").args[0]

    order = {g: i for i, g in enumerate(dict.fromkeys(group(it) for it in items))}
    items.sort(key=lambda it: (-SECONDS.get(group(it), 0), order[group(it)]))


# ---------------------------------------------------------------------------------------------
# Prepared once, before the workers start: the fitted datasets and the compiled loop
# ---------------------------------------------------------------------------------------------

PREPARED_ENV = "AIRSHIP_TEST_PREPARED"
"""A folder tests/warm_numba.py prepared: the fixtures read the datasets from it (set by
tests/test_other_cpu.py for its subprocess, the folder prepared under that configuration)."""
PREPARE_GUARD_S = 900.0
"""Hard wall-clock guard of each preparation (SIGKILL of its process group)."""
WARM_SCRIPT = Path(__file__).resolve().parent / "warm_numba.py"
_PREPARED = pytest.StashKey[str]()
_OTHER = pytest.StashKey[tuple]()


def prepared_dir(config) -> Path | None:
    """The folder prepared before the workers started (tests/warm_numba.py), if any."""
    wi = getattr(config, "workerinput", None)
    p = (wi or {}).get("airship_prepared") or config.stash.get(_PREPARED, None) \
        or os.environ.get(PREPARED_ENV)
    return Path(p) if p and (Path(p) / "done.json").is_file() else None


def _selected(config, path: str, marks: set[str]) -> bool:
    """Whether the command line's paths and -m expression take in the tests of ``path``
    (marked ``marks``); -k is not evaluated (taken as selecting it)."""
    from _pytest.mark.expression import Expression

    target = (REPO / path).resolve()
    args = [a.split("::")[0] for a in config.args] or ["tests"]
    inside = any(target == (Path(config.invocation_params.dir) / a).resolve() or
                 (Path(config.invocation_params.dir) / a).resolve() in target.parents
                 for a in args)
    expr = config.option.markexpr
    return inside and (not expr or Expression.compile(expr).evaluate(lambda m: m in marks))


def _start(out: Path, env: dict | None, log: Path) -> subprocess.Popen:
    """tests/warm_numba.py into ``out`` in its own process group; ``<out>.rc`` holds its
    exit status once it ends (whoever waits on it)."""
    cmd = f'"{sys.executable}" "{WARM_SCRIPT}" "{out}" > "{log}" 2>&1; echo $? > "{out}.rc"'
    return subprocess.Popen(["sh", "-c", cmd], cwd=REPO, env=env, start_new_session=True)


def pytest_sessionstart(session):
    """On the controller of a run with workers (xdist; not on a worker, not under the
    second rounding configuration's subprocess): prepare the fitted datasets and compile
    the loop once, before the workers start, instead of in every worker (each compiled the
    same kernels, about a minute of one core each). Under the second configuration
    (tests/other_cpu.py) the same runs at the same time on the other core, for
    tests/test_other_cpu.py, which waits for it (other_cpu_prepared)."""
    config = session.config
    if hasattr(config, "workerinput") or os.environ.get("AIRSHIP_OTHER_CPU") \
            or not getattr(config.option, "numprocesses", None) or config.option.collectonly:
        return
    import other_cpu

    root = Path(tempfile.mkdtemp(prefix="prepared-", dir=config._tmp_path_factory.getbasetemp()))
    t0 = time.monotonic()
    other = None
    if _selected(config, "tests/test_other_cpu.py", {"slow"}):
        other = (root / "other-cpu", _start(root / "other-cpu", other_cpu.environment(),
                                            root / "other-cpu.log"))
        config.stash[_OTHER] = other
    main = _start(root / "main", None, root / "main.log")
    try:
        main.wait(timeout=PREPARE_GUARD_S)
    except subprocess.TimeoutExpired:  # the guard: the workers compile for themselves
        os.killpg(main.pid, signal.SIGKILL)
        main.wait()
    except BaseException:  # the run interrupted meanwhile (Ctrl-C): stop both
        os.killpg(main.pid, signal.SIGKILL)
        main.wait()
        if other is not None:
            os.killpg(other[1].pid, signal.SIGKILL)
            other[1].wait()
        raise
    log = (root / "main.log").read_text() if (root / "main.log").is_file() else ""
    rep = config.pluginmanager.get_plugin("terminalreporter")
    if (root / "main" / "done.json").is_file():
        config.stash[_PREPARED] = str(root / "main")
        line = [ln for ln in log.splitlines() if ln.startswith("prepared:")]
        msg = f"prepared before the workers, {time.monotonic() - t0:.0f} s: " + (
            line[-1][len("prepared: "):] if line else "")
    else:  # each worker builds and compiles what it needs, as without this
        msg = f"preparing the datasets and the compiled loop failed:\n{log[-3000:]}"
    if rep is not None:
        rep.write_line(msg)


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node):
    """Hand the prepared folders to each worker (xdist)."""
    p = node.config.stash.get(_PREPARED, None)
    if p:
        node.workerinput["airship_prepared"] = p
    other = node.config.stash.get(_OTHER, None)
    if other:
        node.workerinput["airship_other_prepared"] = str(other[0])


def pytest_unconfigure(config):
    other = config.stash.get(_OTHER, None)
    if other and other[1].poll() is None:
        os.killpg(other[1].pid, signal.SIGKILL)
        other[1].wait()


@pytest.fixture(scope="session")
def other_cpu_prepared(request) -> Path | None:
    """The folder prepared under the second rounding configuration (its fitted datasets;
    its numba cache filled), once the preparation started before the workers has ended
    (waited for, at most PREPARE_GUARD_S); None when there is none or it failed."""
    wi = getattr(request.config, "workerinput", None) or {}
    p = wi.get("airship_other_prepared")
    if p is None:
        other = request.config.stash.get(_OTHER, None)
        p = str(other[0]) if other else None
    if p is None:
        return None
    out = Path(p)
    rc = out.with_name(out.name + ".rc")
    deadline = time.monotonic() + PREPARE_GUARD_S
    while not rc.is_file() and time.monotonic() < deadline:
        time.sleep(0.2)
    return out if (out / "done.json").is_file() else None


@pytest.fixture(scope="session")
def workflow_run(tmp_path_factory):
    """The README's run command, run once per session on a copy of the repository,
    SIGKILLed in the middle of a case and resumed (tests/workflow_run.py). The tests that
    use it are in the xdist group ``workflow``: one worker runs them in turn."""
    from workflow_run import run_workflow

    return run_workflow(tmp_path_factory.mktemp("workflow_run"))
