"""The configuration: loading, validation against the schema, per-dataset merging.

The package never reads Snakemake's ``config``: a rule turns the relevant part
of it into JSON (``stage_options``), the CLI parses it back into the frozen
dataclasses of :mod:`pipeline.options` (every stage's option types and their
defaults), and the stage functions take them as arguments. Per-dataset overrides
(``dataset_overrides.<name>``) are merged over the top-level sections.
"""

from __future__ import annotations

import copy
import functools
import json
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from .errors import ConfigError, InputError


@functools.lru_cache(maxsize=1)
def _schema() -> dict:
    root = Path(__file__).resolve().parents[1] / "workflow" / "schemas" / "config.schema.yaml"
    if root.is_file():
        return yaml.safe_load(root.read_text())
    return yaml.safe_load(resources.files("pipeline.schemas").joinpath(
        "config.schema.yaml").read_text())


def schema() -> dict:
    """The configuration's JSON schema (parsed once; a copy each call)."""
    return copy.deepcopy(_schema())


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


def check_finite(cfg: Any, sources: str | Path | list | tuple = "config.yaml") -> None:
    """Refuse a NaN or infinite number anywhere in a configuration.

    YAML reads ``.nan``, ``.inf``, ``-.inf`` and ``1.0e+400`` as numbers, and a JSON
    schema's ranges let NaN through (every comparison with NaN is false), so neither
    ``validate_config`` nor ``snakemake.utils.validate`` would stop them. A string
    value that ``float()`` reads as NaN or infinite (``"nan"``) is refused too: a
    sweep's value lists are untyped, and ``float("nan")`` is NaN.

    Parameters
    ----------
    cfg : object
        The loaded configuration (Snakemake's ``config``, or ``load_config``'s).
    sources : path or list of paths
        The YAML file(s) it was read from, the last one winning (Snakemake's
        ``workflow.configfiles``): the message names the one that holds the value,
        and its line.

    Raises
    ------
    ConfigError
        Naming the file, the line and the key.
    """
    from .manifest import (
        NON_FINITE_HINT,
        _dotted,
        load_yaml_with_lines,
        non_finite,
        non_finite_message,
    )

    hit = non_finite(cfg, strings=True)
    if hit is None:
        return
    key, value, what = hit
    files = [sources] if isinstance(sources, (str, Path)) else list(sources)
    where, line, token = (files[-1] if files else "config.yaml"), None, None
    for f in reversed(files):  # the last file that sets the key is the one that counts
        scalars: dict = {}
        try:
            doc, lines = load_yaml_with_lines(Path(f), scalars)
        except (InputError, OSError):
            continue
        if non_finite(_get(doc, key), strings=True) is not None:
            where, line, token = f, lines.get(key), scalars.get(key)
            break
    raise ConfigError(non_finite_message(key, value, what, token), where, line, _dotted(key),
                      hint=NON_FINITE_HINT)


def _get(doc: Any, key: tuple) -> Any:
    for k in key:
        try:
            doc = doc[k]
        except (KeyError, IndexError, TypeError):
            return None
    return doc


def validate_config(cfg: Any, path: str | Path = "config.yaml") -> None:
    """ConfigError naming the first key of ``cfg`` that is not finite or breaks the JSON
    schema (workflow/schemas/config.schema.yaml); ``path`` is the file it came from."""
    check_finite(cfg, path)
    v = jsonschema.Draft202012Validator(schema())
    errs = sorted(v.iter_errors(cfg), key=lambda e: list(map(str, e.absolute_path)))
    if errs:
        e = errs[0]
        key = ".".join(map(str, e.absolute_path)) or "(top level)"
        raise ConfigError(f"{key}: {e.message}", path, column=key)


def dataset_config(cfg: dict, dataset: str) -> dict:
    """The configuration as it applies to one dataset (its overrides merged in).

    ``case_defaults`` (a case's options, under ``dataset_overrides.<dataset>``) are merged
    under every case of the dataset: a case's own option wins (e.g. a dataset whose
    cases all fly flagged outside its table, ``{outside_table: flag}``)."""
    over = cfg.get("dataset_overrides", {}).get(dataset, {})
    merged = deep_merge({k: v for k, v in cfg.items() if k != "dataset_overrides"}, over)
    defaults = merged.pop("case_defaults", None)
    if defaults:
        merged["cases"] = {k: deep_merge(defaults, v)
                           for k, v in (merged.get("cases") or {}).items()}
    return merged


def stage_options(cfg: dict, dataset: str, section: str) -> str:
    """JSON of one section of the dataset's configuration (for a rule's params)."""
    return json.dumps(dataset_config(cfg, dataset).get(section, {}), sort_keys=True)
