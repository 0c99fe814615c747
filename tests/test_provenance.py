"""Provenance: every artifact records dataset hash, options, version, code and input hashes;
``python -m pipeline provenance`` follows the chain to the raw files and flags stale inputs.

The run is ingest, fit-aero, fit-modal and one simulation case on a cut-down copy
of the reference dataset (12 conditions forming a full grid: the tiny dataset of
conftest has neither a grid nor a mass model, so it cannot be fitted). The
simulation's numerics are replaced by a stub (the compiled loop takes a minute to
compile on a fresh machine); the sim stage's writer, which is what is tested, runs
unchanged.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
import xarray as xr
import yaml

import pipeline
from pipeline.errors import InputError
from pipeline.fit.stage import run_aero, run_modal
from pipeline.ingest.stage import run as run_ingest
from pipeline.options import AeroOptions, SteadyOptions, modal_basis_options
from pipeline.provenance import REQUIRED, chain, read_record, report

from conftest import REPO

REF = REPO / "data" / "raw" / "reference"
KEEP = {"V_m_s": (5.0, 10.0), "alpha_deg": (-5.0, 0.0, 5.0), "beta_deg": (0.0, 10.0)}


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pipeline", *args], capture_output=True,
                          text=True, timeout=120, cwd=REPO)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("prov")
    raw = root / "data" / "raw" / "small"
    shutil.copytree(REF, raw)
    man = yaml.safe_load((raw / "manifest.yaml").read_text())
    man["name"] = "small"
    man["aero"]["conditions"] = [c for c in man["aero"]["conditions"]
                                 if all(c[k] in v for k, v in KEEP.items())]
    assert len(man["aero"]["conditions"]) == 12
    (raw / "manifest.yaml").write_text(yaml.safe_dump(man, sort_keys=False))
    proc = root / "data" / "processed" / "small"
    run_ingest(raw, proc / "ingest")
    run_aero(proc / "ingest", proc / "fit", SteadyOptions(tolerance=0.02),
             AeroOptions(method="linear", cv_methods=("linear",)), dataset_dir=raw)
    run_modal(proc / "ingest", proc / "fit", modal_basis_options(None))

    import pipeline.sim.stage as sim_stage

    def fake_simulate(vehicle, table, basis, opts, name, **kw):
        t = np.arange(0.0, opts.duration_s + 1e-9, opts.Ts_s)
        ds = xr.Dataset({"x": ("time", np.zeros_like(t))}, coords={"time": t},
                        attrs={"status": "ok", "wall_time_s": 0.0})
        return SimpleNamespace(to_xarray=lambda: ds)  # the part of a SimulationResult used

    mp = pytest.MonkeyPatch()
    mp.setattr(sim_stage, "simulate", fake_simulate)
    # (the fake run has no histories to summarise: its metrics are not what is tested here)
    mp.setattr(sim_stage, "stored_metrics", lambda ds: ds)
    try:
        sim_stage.run_case(proc / "ingest", proc / "fit", "sec",
                           {"controller": "sec", "duration_s": 0.5}, proc / "sim" / "sec.nc")
    finally:
        mp.undo()
    return root


def _artifacts(root: Path) -> list[Path]:
    proc = root / "data" / "processed" / "small"
    return sorted([*proc.rglob("*.parquet"), *proc.rglob("*.nc"), *proc.rglob("*.json")])


def _raw_referenced(raw: Path) -> dict[str, str]:
    """Every file the manifest references (independently of the package), with its hash."""
    man = yaml.safe_load((raw / "manifest.yaml").read_text())
    rel = ["manifest.yaml"]
    for c in man["aero"]["conditions"]:
        rel += [c["file"], c["monitor_file"]]
    st = man["structure"]
    rel += [st["frequencies_file"], st["participation_file"]]
    rel += [f for m in st["modes"] for f in m["files"].values()]
    return {r: _sha(raw / r) for r in rel}


def test_every_artifact_records_the_four_items_and_the_code(run_dir):
    raw = run_dir / "data" / "raw" / "small"
    files = _raw_referenced(raw)
    tree = hashlib.sha256()
    for name in sorted(files):
        tree.update(f"{name}\0{files[name]}\n".encode())
    arts = _artifacts(run_dir)
    names = {p.name for p in arts}
    assert {"conditions.parquet", "coefficient_histories.parquet", "mode_shapes.parquet",
            "steady_coefficients.parquet", "aero_table.nc", "aero_fit_quality.parquet",
            "aero_fit_points.parquet", "modal_basis.nc", "sec.nc"} <= names
    for p in arts:
        rec = read_record(p)
        assert set(REQUIRED) <= set(rec), (p, sorted(rec))
        assert rec["dataset_sha256"] == tree.hexdigest(), p
        assert rec["dataset"] == "small"
        assert rec["package_version"] == pipeline.__version__
        assert rec["source_hash"] == pipeline.SOURCE_HASH
        assert isinstance(rec["options"], dict)
        # each input hash is the hash of the file the record points to
        for key, sha in rec["inputs"].items():
            assert _sha(p.parent / rec["input_paths"][key]) == sha, (p, key)
    # each ingest part records the raw files it read (issue 16 §5: one job per part), and
    # together they read exactly the referenced files
    ing = {n: read_record(run_dir / f"data/processed/small/ingest/{n}")
           for n in ("vehicle.json", "conditions.parquet", "monitor_histories.parquet",
                     "coefficient_histories.parquet", "mode_shapes.parquet", "modes.parquet")}
    man = yaml.safe_load((raw / "manifest.yaml").read_text())
    aero = {"manifest.yaml"} | {c[k] for c in man["aero"]["conditions"]
                                for k in ("file", "monitor_file")}
    assert ing["vehicle.json"]["inputs"] == {"manifest.yaml": files["manifest.yaml"]}
    for n in ("conditions.parquet", "monitor_histories.parquet",
              "coefficient_histories.parquet"):
        assert ing[n]["inputs"] == {k: files[k] for k in aero}, n
        assert ing[n]["part"] == "aero"
    for n in ("mode_shapes.parquet", "modes.parquet"):
        assert ing[n]["inputs"] == {k: v for k, v in files.items()
                                    if k not in aero or k == "manifest.yaml"}, n
        assert ing[n]["part"] == "structure"
    assert {k: v for r in ing.values() for k, v in r["inputs"].items()} == files
    fit = read_record(run_dir / "data/processed/small/fit/aero_table.nc")
    assert fit["options"]["aero"]["method"] == "linear"
    assert fit["options"]["steady"]["tolerance"] == 0.02
    assert set(fit["inputs"]) == {"coefficient_histories.parquet", "conditions.parquet",
                                  "vehicle.json"}
    basis = read_record(run_dir / "data/processed/small/fit/modal_basis.nc")
    assert set(basis["inputs"]) == {"mode_shapes.parquet", "modes.parquet", "vehicle.json"}
    sim = read_record(run_dir / "data/processed/small/sim/sec.nc")
    assert sim["options"] == {"controller": "sec", "duration_s": 0.5} and sim["case"] == "sec"
    assert set(sim["inputs"]) == {"aero_table.nc", "modal_basis.nc", "vehicle.json"}


def _leaves(node: dict, out: dict) -> dict:
    for it in node.get("inputs", []):
        if "artifact" in it:
            _leaves(it["artifact"], out)
        else:
            out[Path(it["path"]).resolve()] = it
    return out


def test_chain_reaches_the_raw_files(run_dir):
    raw = run_dir / "data" / "raw" / "small"
    sim = run_dir / "data/processed/small/sim/sec.nc"
    leaves = _leaves(chain(sim), {})
    want = {(raw / r).resolve() for r in _raw_referenced(raw)}
    assert want <= set(leaves)  # through sim -> fit -> ingest to every raw file
    assert all(it["status"] == "ok" for it in leaves.values())
    r = _cli("provenance", str(sim))
    assert r.returncode == 0, r.stderr
    fl = next(iter(sorted(r2 for r2 in _raw_referenced(raw) if r2.startswith("fluent/"))))
    line = next(ln for ln in r.stdout.splitlines() if ln.rstrip().endswith(_sha(raw / fl)))
    assert fl in line and "STALE" not in r.stdout
    # indentation grows along the chain: sim, then fit, then ingest records
    assert r.stdout.index("stage sim") < r.stdout.index("stage fit") < r.stdout.index(
        "stage ingest")
    assert "all inputs match" in r.stdout
    text, n = report(sim, as_json=True)  # what --json prints
    js = json.loads(text)
    assert js["record"]["stage"] == "sim" and js["stale"] == n == 0
    assert js["inputs"][0]["artifact"]["record"]["stage"] == "fit"


def test_modified_raw_file_is_reported_stale(run_dir, tmp_path):
    # work on a copy of the run, so the other tests keep the clean one
    root = tmp_path / "copy"
    shutil.copytree(run_dir, root)
    raw = root / "data" / "raw" / "small"
    man = yaml.safe_load((raw / "manifest.yaml").read_text())
    victim = raw / man["aero"]["conditions"][3]["file"]
    victim.write_bytes(victim.read_bytes() + b"\n")
    art = root / "data/processed/small/fit/steady_coefficients.parquet"
    tree = chain(art)
    stale = [it for it in _leaves(tree, {}).values() if it["status"] != "ok"]
    assert [Path(it["path"]).resolve() for it in stale] == [victim.resolve()]
    assert stale[0]["current_sha256"] == _sha(victim) != stale[0]["recorded_sha256"]
    assert tree["stale"] >= 1
    r = _cli("provenance", str(art))
    assert r.returncode == 0, r.stderr
    flagged = [ln for ln in r.stdout.splitlines() if "STALE:" in ln and "<- file" in ln]
    assert len(flagged) == 1 and victim.name in flagged[0]
    assert "1 input(s) STALE or MISSING" in r.stdout  # one file, though two tables list it
    victim.unlink()
    text, n = report(art)
    assert n == 1 and any("MISSING" in ln and victim.name in ln for ln in text.splitlines())


def test_not_an_artifact_or_missing_exits_2(tmp_path):
    plain = tmp_path / "plain.parquet"
    pq.write_table(__import__("pyarrow").table({"a": [1, 2]}), plain)
    text = tmp_path / "notes.txt"
    text.write_text("hello\n")
    nc = tmp_path / "plain.nc"
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(nc, engine="h5netcdf")
    for p, msg in ((tmp_path / "nope.parquet", "file not found"),
                   (plain, "not an artifact of this pipeline"),
                   (text, "not an artifact of this pipeline"),
                   (nc, "not an artifact of this pipeline")):
        with pytest.raises(InputError, match=msg):
            read_record(p)
    # a damaged artifact (truncated Parquet) is an input error too, not a traceback
    bad = tmp_path / "cut.parquet"
    bad.write_bytes(plain.read_bytes()[:20])
    with pytest.raises(InputError, match="unreadable Parquet"):
        read_record(bad)
    r = _cli("provenance", str(plain))
    assert r.returncode == 2 and "plain.parquet" in r.stderr and "not an artifact" in r.stderr
    assert "Traceback" not in r.stderr


def test_ingest_tables_round_trip_unchanged_by_the_record(run_dir):
    """The record is metadata only: the table reads back as a plain DataFrame."""
    p = run_dir / "data/processed/small/ingest/conditions.parquet"
    df = pd.read_parquet(p)
    assert len(df) == 12 and set(df["V"]) == {5.0, 10.0}


def test_missing_input_artifacts_are_input_errors(tmp_path):
    """A stage pointed at a folder without its input artifacts says which one is missing."""
    from pipeline.sim.stage import run_case

    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputError, match=r"input artifact not found.*run the ingest") as e:
        run_aero(empty, tmp_path / "fit", SteadyOptions(), AeroOptions(), dataset_dir=REF)
    assert e.value.path == str(empty / "coefficient_histories.parquet")
    with pytest.raises(InputError, match="run the ingest") as e:
        run_modal(empty, tmp_path / "fit", modal_basis_options(None))
    assert e.value.path == str(empty / "mode_shapes.parquet")
    with pytest.raises(InputError, match="run ingest first") as e:
        run_case(empty, empty, "sec", {"controller": "sec"}, tmp_path / "sim" / "sec.nc")
    assert e.value.path == str(empty / "vehicle.json")
    (empty / "vehicle.json").write_text("{}")
    with pytest.raises(InputError, match="run fit-aero and fit-modal") as e:
        run_case(empty, empty, "sec", {"controller": "sec"}, tmp_path / "sim" / "sec.nc")
    assert e.value.path == str(empty / "aero_table.nc")
    assert not (tmp_path / "fit").exists() and not (tmp_path / "sim").exists()
