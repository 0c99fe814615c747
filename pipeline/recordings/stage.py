"""The recordings stage: one simulated case -> ``recordings/<case>.rrd``; the cases of
``recordings.comparison`` side by side -> ``recordings/comparison.rrd``."""

from __future__ import annotations

import logging
from pathlib import Path

from ..errors import InputError
from ..options import RecordingOptions
from ..vehicle import load_vehicle
from .comparison import comparison_cases, write_comparison
from .recording import RecordingSummary, write_recording

log = logging.getLogger(__name__)


def run_recording(ingest_dir: str | Path, fit_dir: str | Path, sim_nc: str | Path,
                  out: str | Path, options: dict | None = None) -> RecordingSummary:
    """Write the recording of one case (``options``: config.yaml ``recordings:``); the
    vehicle (mounts, thrust limits) from ``ingest/vehicle.json``."""
    opts = RecordingOptions.from_dict(options)
    return write_recording(sim_nc, Path(fit_dir) / "modal_basis.nc",
                           Path(ingest_dir) / "mode_shapes.parquet", load_vehicle(ingest_dir),
                           out, opts)


def dataset_case_names(cfg: dict) -> list[str]:
    """The cases a dataset runs (its merged configuration): those named in ``run_cases``,
    else every key of ``cases``."""
    run = cfg.get("run_cases")
    return sorted(cfg.get("cases", {}) if run is None else run)


def comparison_of(cfg: dict, dataset: str, source: str = "config.yaml") -> tuple[str, ...]:
    """The comparison recording's cases of a dataset (its merged configuration):
    ``recordings.comparison`` when the configuration sets it, each checked to be one of
    the cases the dataset runs (a ConfigError naming the missing ones); when it does not,
    the default cases (RecordingOptions.comparison) the dataset runs, none unless two
    of them do (a configuration without those cases gets no comparison, not an error)."""
    rec = cfg.get("recordings") or {}
    opts = RecordingOptions.from_dict(rec)
    have = dataset_case_names(cfg)
    if "comparison" in rec:
        return comparison_cases(opts.comparison, have, dataset, source)
    cases = tuple(c for c in opts.comparison if c in have)
    return cases if len(cases) >= 2 else ()


def run_comparison(ingest_dir: str | Path, fit_dir: str | Path, sims: list[str | Path],
                   out: str | Path, options: dict | None = None,
                   names: list[str] | None = None) -> dict:
    """Write the comparison recording of the simulated cases ``sims`` (in the order
    shown; their names: ``names``, else each file's stem)."""
    opts = RecordingOptions.from_dict(options)
    sims = [Path(s) for s in sims]
    names = list(names) if names is not None else [s.stem for s in sims]
    if len(names) != len(sims) or len(set(names)) != len(names):
        raise InputError(f"case names {names} for {len(sims)} simulation file(s); expected "
                         "one distinct name per file", str(out))
    return write_comparison(dict(zip(names, sims)), Path(fit_dir) / "modal_basis.nc",
                            Path(ingest_dir) / "mode_shapes.parquet", load_vehicle(ingest_dir),
                            out, opts)
