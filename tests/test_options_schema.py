"""The configuration schema and the option dataclasses agree (issue 15 §3).

Every key the schema (workflow/schemas/config.schema.yaml) lists for a block of
config.yaml is a field of that block's dataclass in pipeline/options.py, and every field
is a key, the documented exceptions aside; the enumerations offer the same values; and
the schema declares no default anywhere: the defaults live in the dataclasses only, so
Snakemake's validation (which fills a schema's defaults in) and the command line (which
does not) resolve the same options.
"""

from __future__ import annotations

import copy
import dataclasses
import enum
import inspect
import re
import types
import typing

import pytest
import yaml

from pipeline import options as opt
from pipeline.config import load_config, schema

from conftest import REPO

BLOCKS: dict[str, type] = {
    "fit.steady": opt.SteadyOptions,
    "fit.aero": opt.AeroOptions,
    "fit.modal_basis": opt.ModalBasisOptions,
    "cases.*": opt.CaseOptions,
    "cases.*.wind": opt.WindOptions,
    "cases.*.lqr": opt.LQRWeights,
    "cases.*.mpc": opt.MPCOptions,
    "cases.*.guidance": opt.GuidanceOptions,
    "cases.*.actuators": opt.ActuatorOptions,
    "cases.*.truth": opt.TruthOptions,
    "cases.*.structural_filter": opt.FilterOptions,
    "cases.*.aeroelastic": opt.AeroelasticOptions,
    "recordings": opt.RecordingOptions,
    "sim_output": opt.SimOutputOptions,
    "sweeps.*": opt.SweepOptions,
    "sweeps.*.summary": opt.SweepSummaryOptions,
    "claims": opt.ClaimsOptions,
    "analysis": opt.AnalysisOptions,
    "roa": opt.RoaOptions,
    "roa.box": opt.RoaBox,
}
"""Each block of config.yaml (dotted; ``*`` is any case or sweep name) and its dataclass."""

TOP_LEVEL_NOT_OPTIONS = {"datasets", "run_cases", "dataset_overrides"}
"""Top-level keys that are no stage's options: the datasets to process, the cases to run
(workflow/rules/common.smk) and the per-dataset merge (pipeline.config.dataset_config)."""

CHECKED_BY_FROM_DICT: dict[str, set[str]] = {}
"""Fields the schema does not list because the dataclass's from_dict checks them: none (a
wind's keys, which depend on its type, are listed with their physical ranges since issue
26; WindOptions.from_dict checks which keys a type takes, pipeline.options.WIND_KEYS)."""

NOT_OPTIONS_TYPES = {opt.ResolvedCase, opt.PlantOptions}
"""Dataclasses of pipeline.options that no block of config.yaml becomes (derived: a resolved
case, and the plant options it holds)."""


def schema_block(s: dict, path: str) -> dict:
    node = s
    for key in path.split("."):
        node = node["additionalProperties"] if key == "*" else node["properties"][key]
    return node


def exceptions(path: str, cls: type) -> set[str]:
    return set(opt.PYTHON_ONLY.get(cls, ())) | CHECKED_BY_FROM_DICT.get(path, set())


def mismatch(s: dict, path: str, cls: type) -> tuple[set[str], set[str]]:
    """(keys the schema lists that are no field, fields the schema does not list beyond the
    documented exceptions, or exceptions that are not missing from it)."""
    keys = set(schema_block(s, path).get("properties", {}))
    names = set(opt.option_fields(cls))
    return keys - names, (names - keys) ^ exceptions(path, cls)


def defaults_in(node, where=()) -> list[tuple]:
    """Where a schema node declares ``default`` (property names are not nodes)."""
    hits = []
    if isinstance(node, dict):
        if "default" in node:
            hits.append(where)
        for k, v in node.items():
            if k in ("properties", "patternProperties", "$defs"):
                for name, sub in v.items():
                    hits += defaults_in(sub, (*where, name))
            else:
                hits += defaults_in(v, (*where, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            hits += defaults_in(v, (*where, i))
    return hits


def descriptions(node, where=()):
    if isinstance(node, dict):
        if isinstance(node.get("description"), str):
            yield where, node["description"]
        for k, v in node.items():
            if k in ("properties", "patternProperties", "$defs"):
                for name, sub in v.items():
                    yield from descriptions(sub, (*where, name))
            elif k != "description":
                yield from descriptions(v, (*where, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from descriptions(v, (*where, i))


def enum_of(hint) -> type[enum.Enum] | None:
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        return hint
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        found = [a for a in typing.get_args(hint) if isinstance(a, type)
                 and issubclass(a, enum.Enum)]
        return found[0] if found else None
    return None


@pytest.fixture(scope="module")
def s() -> dict:
    return schema()


@pytest.mark.parametrize("path", sorted(BLOCKS))
def test_schema_keys_are_the_dataclass_fields(s, path):
    cls = BLOCKS[path]
    only_schema, only_fields = mismatch(s, path, cls)
    assert not only_schema, (f"{path}: the schema lists {sorted(only_schema)}, which "
                             f"{cls.__name__} does not have")
    assert not only_fields, (f"{path}: {cls.__name__} and the schema differ in "
                             f"{sorted(only_fields)} (a field without a schema entry, or a "
                             "stale exception in PYTHON_ONLY / CHECKED_BY_FROM_DICT)")
    block = schema_block(s, path)
    if path not in CHECKED_BY_FROM_DICT:
        assert block.get("additionalProperties") is False, f"{path} accepts unknown keys"


def test_every_option_dataclass_is_a_block_and_every_block_a_dataclass(s):
    declared = {c for _, c in inspect.getmembers(opt, dataclasses.is_dataclass)
                if isinstance(c, type) and c.__module__ == opt.__name__}
    assert declared - NOT_OPTIONS_TYPES == set(BLOCKS.values()) | {opt.PathOptions}
    top = set(s["properties"])
    assert set(opt.option_fields(opt.PathOptions)) <= top
    roots = {p.split(".")[0] for p in BLOCKS}
    assert top == set(opt.option_fields(opt.PathOptions)) | roots | TOP_LEVEL_NOT_OPTIONS
    assert set(s["properties"]["fit"]["properties"]) == {
        p.split(".")[1] for p in BLOCKS if p.startswith("fit.")}
    for path, cls in BLOCKS.items():  # nested blocks are dataclass fields of their parent
        parent, _, name = path.rpartition(".")
        if parent in BLOCKS:
            f = {f.name: f for f in dataclasses.fields(BLOCKS[parent])}[name]
            assert typing.get_type_hints(BLOCKS[parent])[f.name] is cls, path


@pytest.mark.parametrize("path", sorted(BLOCKS))
def test_fields_without_a_default_are_required(s, path):
    cls = BLOCKS[path]
    required = set(schema_block(s, path).get("required", []))
    needed = {f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING
              and f.default_factory is dataclasses.MISSING}
    assert needed <= required, path
    assert required <= set(opt.option_fields(cls)), path


@pytest.mark.parametrize("path", sorted(BLOCKS))
def test_enumerations_agree(s, path):
    cls = BLOCKS[path]
    props = schema_block(s, path).get("properties", {})
    hints = typing.get_type_hints(cls)
    for name, hint in hints.items():
        e = enum_of(hint)
        if e is not None and name in props:
            assert props[name].get("enum") == [m.value for m in e], f"{path}.{name}"
    if cls is opt.ModalBasisOptions:
        assert props["selection"]["enum"] == list(opt.SELECTIONS)
        assert props["allocation_shapes"]["enum"] == list(opt.ALLOCATION_SHAPES)


def test_the_schema_declares_no_default(s):
    assert defaults_in(s) == []
    raw = yaml.safe_load((REPO / "workflow/schemas/config.schema.yaml").read_text())
    assert defaults_in(raw) == []


DEFAULT_WORD = re.compile(r"\bdefaults?\b(?!_rng| run)")


def test_descriptions_point_at_the_dataclasses_for_defaults(s):
    """A description that speaks of a default sends the reader to pipeline/options.py
    instead of stating a value a second time."""
    bad = [(where, text) for where, text in descriptions(s)
           if DEFAULT_WORD.search(text) and "default: see pipeline/options.py" not in text]
    assert bad == []


def test_the_defaults_config_yaml_shows_are_the_dataclasses():
    """config.yaml writes the fit and recordings blocks and the folders out "defaults
    shown": they must be the defaults."""
    cfg = load_config(REPO / "config.yaml")
    assert opt.steady_options(cfg["fit"]["steady"]) == opt.SteadyOptions()
    assert opt.aero_options(cfg["fit"]["aero"]) == opt.AeroOptions()
    assert opt.modal_basis_options(cfg["fit"]["modal_basis"]) == opt.ModalBasisOptions()
    assert opt.RecordingOptions.from_dict(cfg["recordings"]) == opt.RecordingOptions()
    assert opt.PathOptions.from_config(cfg) == opt.PathOptions()


def test_snakemake_validation_fills_nothing_in():
    """The workflow's validation leaves a configuration as written: every omitted option
    takes its dataclass default, in the workflow as on the command line."""
    from snakemake.utils import validate

    cfg = {"datasets": ["reference"], "fit": {"steady": {}}, "recordings": {},
           "cases": {"c": {"controller": "ttc"}},
           "sweeps": {"s": {"bases": ["c"], "parameters": {"zeta": [0.01]}}}, "claims": {}}
    seen = copy.deepcopy(cfg)
    validate(seen, str(REPO / "workflow/schemas/config.schema.yaml"))
    assert seen == cfg
    validate(full := load_config(REPO / "config.yaml"),
             str(REPO / "workflow/schemas/config.schema.yaml"))
    assert full == load_config(REPO / "config.yaml")


def test_the_checks_catch_a_drift(s):
    """The comparisons above fail on a field added to a dataclass but not to the schema, a
    key added to the schema but not to the dataclass, and a default in the schema."""
    grown = dataclasses.make_dataclass("Grown", [("new_knob", float, 1.0)],
                                       bases=(opt.SteadyOptions,), frozen=True)
    assert mismatch(s, "fit.steady", grown) == (set(), {"new_knob"})
    more = copy.deepcopy(s)
    schema_block(more, "fit.steady")["properties"]["new_key"] = {"type": "number"}
    assert mismatch(more, "fit.steady", opt.SteadyOptions) == ({"new_key"}, set())
    schema_block(more, "sweeps.*")["properties"]["chunk_size"]["default"] = 50
    assert defaults_in(more) == [("sweeps", "additionalProperties", "chunk_size")]
    assert DEFAULT_WORD.search("cases per job (default 50)")
