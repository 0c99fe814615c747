"""The whole configuration checked when the workflow is planned (issue 26, class 5).

``snakemake -n`` builds the DAG from ``config.yaml``; a case or a sweep that cannot run
must stop it there, naming the key, not fail in its job after ingest and fit (or raise
a Python error from deep inside the planning). :func:`validate_plan` checks, for every
configured dataset with its ``dataset_overrides`` merged in:

- ``run_cases`` names cases of ``cases``;
- every case as its job will read it (:meth:`pipeline.options.CaseOptions.from_dict`:
  the schema's physical ranges, the model-free consistency checks);
- the region of attraction (``roa``, :func:`pipeline.roa.roa_cases`): its box's ranges
  not reversed, at least one start, the cases it names among ``cases``;
- every sweep that runs on the dataset (:func:`pipeline.sweeps.check_sweep`): each parameter
  is a case option (a dotted path into the case's options) or a gain scale, each value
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

from .config import dataset_config
from .errors import ConfigError


def validate_plan(cfg: dict) -> None:
    """ConfigError naming the key of the first case or sweep of ``cfg`` that cannot run
    (module docstring)."""
    from .options import CaseOptions, SweepOptions
    from .roa import roa_cases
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
        roa_cases(dc, ds)  # checks the roa section and the cases it names
        for name, s in sorted((dc.get("sweeps") or {}).items()):
            o = SweepOptions.from_dict(s, where=f"sweeps.{name}")
            if o.enabled and (o.datasets is None or ds in o.datasets):
                resolve(dc, name)  # checks the sweep (check_sweep)
