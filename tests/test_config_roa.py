"""The region of attraction's configuration (config.yaml ``roa``, pipeline/options.py
RoaOptions, pipeline/roa.py): which cases get it, and a bad section refused naming its
key, by the options, by the schema and at planning (the workflow's start)."""

from __future__ import annotations

import copy

import pytest

from pipeline.config import dataset_config, load_config
from pipeline.errors import ConfigError
from pipeline.options import RoaBox, RoaOptions
from pipeline.roa import roa_cases, roa_options

from conftest import REPO


def _cfg() -> dict:
    return load_config(REPO / "config.yaml")


def test_every_closed_loop_case_a_dataset_runs_gets_it_by_default():
    cfg = _cfg()
    assert list(roa_cases(dataset_config(cfg, "skyship_b"), "skyship_b")) == [
        "sec", "sec_lqr", "sec_mpc", "sec_mpc_rest", "sec_robust", "sec_robust_rest", "ttc"]
    ref = roa_cases(dataset_config(cfg, "reference"), "reference")
    closed = sorted(n for n, c in cfg["cases"].items() if c["controller"] != "open_loop")
    assert list(ref) == closed and "open_loop_low" not in ref
    named = copy.deepcopy(cfg)
    named["roa"] = {"cases": ["open_loop_low", "sec_constrained"]}
    assert list(roa_cases(dataset_config(named, "skyship_b"), "skyship_b")) == [
        "open_loop_low"]  # sec_constrained is not run on skyship_b
    named["roa"] = {"enabled": False}
    assert roa_cases(dataset_config(named, "reference"), "reference") == {}


@pytest.mark.parametrize("section,key", [
    ({"box": {"heading_deg": [5.0, -5.0]}}, "roa.box.heading_deg"),
    ({"box": {"vertical_m": [1.0]}}, "roa.box.vertical_m"),
    ({"n_starts": 0}, "roa.n_starts"),
    ({"n_starts_by_case": {"sec": 0}}, "roa.n_starts_by_case.sec"),
    ({"duration_s_by_case": {"sec": 0.0}}, "roa.duration_s_by_case.sec"),
    ({"duration_s_by_case": {"sec": -5.0}}, "roa.duration_s_by_case.sec"),
    ({"last_s": 50.0}, "roa.last_s"),
    ({"threshold_m": 0.0}, "roa.threshold_m"),
    ({"box": {"yaw_deg": [0, 1]}}, None),
])
def test_a_bad_roa_section_is_refused_naming_its_key(section, key):
    with pytest.raises(ConfigError) as e:
        roa_options(section)
    if key is not None:
        assert e.value.column == key and key in str(e.value)
    else:
        assert "yaw_deg" in str(e.value) and "heading_deg" in str(e.value)


@pytest.mark.parametrize("section,key", [
    ({"box": {"lateral_m": [2.0, -2.0]}}, "roa.box.lateral_m"),
    ({"n_starts": 0}, "roa.n_starts"),
    ({"cases": ["no_such_case"]}, "roa.cases"),
    ({"n_starts_by_case": {"sec_lqx": 64}}, "roa.n_starts_by_case"),
    ({"duration_s_by_case": {"sec_lqx": 500.0}}, "roa.duration_s_by_case"),
])
def test_the_workflow_refuses_a_bad_roa_section_at_planning(section, key):
    from pipeline.config import validate_config
    from pipeline.plan import validate_plan

    cfg = _cfg()
    cfg["roa"] = section
    with pytest.raises(ConfigError) as e:
        validate_config(cfg)  # the schema (as Snakemake's validate), then the plan
        validate_plan(cfg)
    assert e.value.column == key, str(e.value)


def test_the_shipped_roa_section_is_valid_and_states_the_issues_box():
    cfg = _cfg()
    o = roa_options(cfg["roa"])
    assert o.box == RoaBox() and o.duration_s == 300.0 and o.threshold_m == 1.0
    assert o.starts_of("sec_lqr") == 64
    assert RoaOptions().n_starts == 64
    # the issue's goals: the robust law's 64 starts of 300 s on the track, 32 of 500 s from
    # rest; every other case the stage's own duration
    assert o.starts_of("sec_robust") == 64 and o.duration_of("sec_robust") == 300.0
    assert o.starts_of("sec_robust_rest") == 32 and o.duration_of("sec_robust_rest") == 500.0
    assert o.duration_of("sec_lqr") == 300.0
