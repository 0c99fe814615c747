"""Typed stage options, built from the validated configuration.

The package never reads Snakemake's ``config``: a rule turns the relevant part
of it into JSON (``stage_options``), the CLI parses it back into these frozen
dataclasses, and the stage functions take them as arguments. Per-dataset
overrides (``dataset_overrides.<name>``) are merged over the defaults.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from .errors import ConfigError


@dataclass(frozen=True)
class SteadyOptions:
    """fit.steady: how steady values are taken from the FSI histories."""

    method: str = "auto"
    tolerance: float = 0.01
    min_periods: float = 2.5
    non_converged: str = "exclude"


@dataclass(frozen=True)
class AeroOptions:
    """fit.aero: the aerodynamic table and its interpolant."""

    method: str = "cubic"
    symmetry: bool = True
    out_of_envelope: str = "clamp"
    cv_methods: tuple[str, ...] = ("linear", "cubic", "pchip", "rbf")


def _from_dict(cls, d: dict | None):
    d = dict(d or {})
    names = {f.name for f in fields(cls)}
    unknown = set(d) - names
    if unknown:
        raise ConfigError(f"unknown option(s) {sorted(unknown)} for {cls.__name__}; expected "
                          f"{sorted(names)}", "config.yaml")
    for f in fields(cls):
        if f.name in d and isinstance(d[f.name], list):
            d[f.name] = tuple(d[f.name])
    return cls(**d)


def steady_options(d: dict | None) -> SteadyOptions:
    return _from_dict(SteadyOptions, d)


def aero_options(d: dict | None) -> AeroOptions:
    return _from_dict(AeroOptions, d)


def modal_basis_options(d: dict | None):
    """fit.modal_basis as a ModalBasisOptions (pipeline.fit.modal.options)."""
    from .fit.modal.options import ModalBasisOptions

    return _from_dict(ModalBasisOptions, d)


def schema() -> dict:
    root = Path(__file__).resolve().parents[1] / "workflow" / "schemas" / "config.schema.yaml"
    if root.is_file():
        return yaml.safe_load(root.read_text())
    return yaml.safe_load(resources.files("pipeline.schemas").joinpath(
        "config.schema.yaml").read_text())


def deep_merge(base: dict, over: dict) -> dict:
    """``over`` merged into a copy of ``base`` (mappings recursively, the rest replaced)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load_config(path: str | Path = "config.yaml") -> dict:
    """Load and validate a configuration file (the same schema the workflow uses)."""
    path = Path(path)
    try:
        cfg = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError("configuration file not found", path) from None
    validate_config(cfg, path)
    return cfg


def validate_config(cfg: Any, path: str | Path = "config.yaml") -> None:
    v = jsonschema.Draft202012Validator(schema())
    errs = sorted(v.iter_errors(cfg), key=lambda e: list(map(str, e.absolute_path)))
    if errs:
        e = errs[0]
        key = ".".join(map(str, e.absolute_path)) or "(top level)"
        raise ConfigError(f"{key}: {e.message}", path, column=key)


def dataset_config(cfg: dict, dataset: str) -> dict:
    """The configuration as it applies to one dataset (its overrides merged in)."""
    over = cfg.get("dataset_overrides", {}).get(dataset, {})
    merged = deep_merge({k: v for k, v in cfg.items() if k != "dataset_overrides"}, over)
    return merged


def stage_options(cfg: dict, dataset: str, section: str) -> str:
    """JSON of one section of the dataset's configuration (for a rule's params)."""
    return json.dumps(dataset_config(cfg, dataset).get(section, {}), sort_keys=True)
