"""The whole configuration checked when the workflow is planned (issue 26, class 5).

``snakemake -n`` builds the DAG from ``config.yaml``; a case or a sweep that cannot run
must stop it there, naming the key, not fail in its job after ingest and fit (or raise
a Python error from deep inside the planning). :func:`validate_plan` checks, for every
configured dataset with its ``dataset_overrides`` merged in:

- ``run_cases`` names cases of ``cases``;
- every case as its job will read it (:meth:`pipeline.options.CaseOptions.from_dict`:
  the schema's physical ranges, the model-free consistency checks);
- every sweep that runs on the dataset (:func:`check_sweep`): each parameter is a case
  option (a dotted path into the case's options) or a gain scale, each value
  specification is what its sampling takes (a grid's list; a random draw's list,
  ``{uniform: [lo, hi]}`` with lo < hi, ``{integers: [lo, hi]}`` with lo <= hi), and
  every value (a grid's, a random range's ends) applied to every base case gives a
  valid case.

``workflow/rules/common.smk`` calls it after the non-finite check; the sweep rules and
``python -m pipeline sweep-chunk`` check their sweep the same way
(:func:`pipeline.sweeps.resolve`).
"""

from __future__ import annotations

import copy
import difflib

from .config import dataset_config
from .errors import ConfigError


def _case_paths() -> set[str]:
    """Every dotted case-option path a sweep may set: the case schema's properties, their
    nested objects' (lqr, guidance, actuators) and the wind's keys."""
    from .options import WIND_KEYS, case_schema

    props = case_schema()["properties"]
    out = set()
    for k, v in props.items():
        out.add(k)
        for sub in (v.get("properties") or {}):
            out.add(f"{k}.{sub}")
    out |= {f"wind.{k}" for keys in WIND_KEYS.values() for k in keys}
    return out


def _values(spec, sampling: str, where: str) -> list:
    """The values of one parameter a sweep can take that bound its range: a list's items,
    a uniform or integer range's two ends (refused when reversed)."""
    if isinstance(spec, list):
        if not spec:
            raise ConfigError(f"{where}: an empty list of values; expected at least one",
                              "config.yaml", column=where)
        return list(spec)
    if sampling == "grid":
        raise ConfigError(f"{where}: {spec!r}; a grid sweep takes a list of values",
                          "config.yaml", column=where,
                          hint="write the values as a list, or use sampling: random")
    if isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in ("uniform", "integers"):
        kind, rng = next(iter(spec.items()))
        if not (isinstance(rng, list) and len(rng) == 2
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in rng)):
            raise ConfigError(f"{where}.{kind}: {rng!r}; expected [lo, hi], two numbers",
                              "config.yaml", column=f"{where}.{kind}")
        lo, hi = rng
        if kind == "integers" and not all(float(v).is_integer() for v in rng):
            raise ConfigError(f"{where}.integers: {rng!r}; expected two integers",
                              "config.yaml", column=f"{where}.integers")
        if lo > hi or (kind == "uniform" and lo == hi):
            raise ConfigError(f"{where}.{kind}: [{lo}, {hi}] is a reversed (or empty) range; "
                              f"expected lo {'<' if kind == 'uniform' else '<='} hi",
                              "config.yaml", column=f"{where}.{kind}",
                              hint=f"write [{hi}, {lo}]" if lo > hi else None)
        return [lo, hi]
    raise ConfigError(f"{where}: {spec!r}; expected a list, {{uniform: [lo, hi]}} or "
                      "{integers: [lo, hi]}", "config.yaml", column=where)


def check_sweep(spec: dict) -> None:
    """ConfigError naming the key of the first parameter of a resolved sweep
    (:func:`pipeline.sweeps.resolve`'s output) that cannot run (module docstring)."""
    from .options import CaseOptions
    from .sweeps import SCALES, _scaled, _set

    name = spec["name"]
    where = f"sweeps.{name}.parameters"
    known = _case_paths()
    sampling = spec.get("sampling", "grid")
    params = spec.get("parameters") or {}
    bounds = {}
    for key, vals in params.items():
        if key not in SCALES and key not in known:
            near = difflib.get_close_matches(key, sorted(known | set(SCALES)), n=3)
            raise ConfigError(f"{where}.{key}: {key!r} is not a case option; expected a dotted "
                              "path of the case's options (docs/sweeps.md) or one of "
                              f"{list(SCALES)}", "config.yaml", column=f"{where}.{key}",
                              hint=f"did you mean {' or '.join(map(repr, near))}?" if near
                              else "see workflow/schemas/config.schema.yaml (cases)")
        bounds[key] = _values(vals, sampling, f"{where}.{key}")
    over = spec.get("overrides") or {}
    for base, case in (spec.get("cases") or {}).items():
        from .config import deep_merge

        start = deep_merge(case, over)
        try:
            CaseOptions.from_dict(copy.deepcopy(start), where=f"sweeps.{name}.overrides")
        except ConfigError as exc:
            raise ConfigError(f"sweep {name}, base {base!r} with the overrides: {exc.message}",
                              "config.yaml", column=f"sweeps.{name}.overrides",
                              hint=exc.hint) from None
        for key, vals in bounds.items():
            for v in vals:
                c = copy.deepcopy(start)
                if key in SCALES:
                    c = _scaled(c, {key: v})
                else:
                    _set(c, key, v)
                try:
                    CaseOptions.from_dict(c, where="case")
                except ConfigError as exc:
                    what = exc.message.split(": ", 1)[-1]  # the case's own key is this one
                    raise ConfigError(f"{where}.{key} = {v!r} (base {base!r}): {what}",
                                      "config.yaml", column=f"{where}.{key}",
                                      hint=exc.hint) from None


def validate_plan(cfg: dict) -> None:
    """ConfigError naming the key of the first case or sweep of ``cfg`` that cannot run
    (module docstring)."""
    from .options import CaseOptions, SweepOptions
    from .sweeps import resolve

    for ds in cfg.get("datasets") or []:
        dc = dataset_config(cfg, ds)
        cases = dc.get("cases") or {}
        run = dc.get("run_cases")
        if run is not None:
            unknown = sorted(set(run) - set(cases))
            if unknown:
                raise ConfigError(f"run_cases of dataset {ds!r} names unknown case(s) "
                                  f"{unknown}; cases: {sorted(cases)}", "config.yaml",
                                  column=f"dataset_overrides.{ds}.run_cases")
        for name in (run if run is not None else cases):
            CaseOptions.from_dict(copy.deepcopy(cases[name]), where=f"cases.{name}")
        for name, s in sorted((dc.get("sweeps") or {}).items()):
            o = SweepOptions.from_dict(s, where=f"sweeps.{name}")
            if o.enabled and (o.datasets is None or ds in o.datasets):
                resolve(dc, name)  # checks the sweep (check_sweep)
