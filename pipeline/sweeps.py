"""Sweeps: many simulation cases declared in configuration, run in chunks, gathered.

A sweep (config.yaml ``sweeps.<name>``, docs/sweeps.md) names its base
case(s) among ``cases``, overrides applied to all of them, and the
parameters that vary, each a dotted path into the case options
(``wind.amplitude_m_s``, ``wind.azimuth_deg``, ``wind.length_m``,
``wind.sigma_m_s``, ``wind.seed``, ``heaviness_N``, ``zeta``,
``thrust_model``, ``lqr.position_m``, ...) or a gain scale (``KP_scale``,
``KD_scale``, ``gain_scale``: factors on the case's K_P / K_D, the preset's
when the case gives none; PD controllers only).

- ``sampling: grid``: the cartesian product of the parameters' value lists,
  in the order they are declared (the last varies fastest);
- ``sampling: random``: ``samples`` points drawn with ``numpy.random.default_rng(seed)``,
  parameter by parameter in declared order: a list is sampled uniformly
  (choice), ``{uniform: [lo, hi]}`` uniformly on [lo, hi),
  ``{integers: [lo, hi]}`` uniformly among lo..hi.

Every parameter point runs every base case (``bases: [ttc, sec_lqr]``): the
paired comparison (ratio of each base's metric to the first base's at the
same point) needs no matching afterwards. The case table (``expand``) is
deterministic; its rows, point-major, are cut into chunks of ``chunk_size``
consecutive rows, each chunk one job (``run_chunk``, the batched simulator,
pipeline.sim.batch); ``gather`` checks that the chunks hold every case exactly
once and writes ``sweeps/<sweep>/metrics.parquet`` (one row per case, the
varied parameters as columns) and ``sweeps/<sweep>/summary.png``.
"""

from __future__ import annotations

import copy
import difflib
import itertools
import json
import logging
import math
from pathlib import Path

import numpy as np
import pandas as pd

from .config import deep_merge
from .errors import ConfigError
from .io import atomic_path, machine_record, provenance, write_parquet
from .options import SweepOptions

log = logging.getLogger(__name__)
SCALES = ("KP_scale", "KD_scale", "gain_scale")
ID_COLUMNS = ("case", "point", "base")
RESOLVED_KEYS = ("name", "cases")
"""What :func:`resolve` adds to a sweep's options: its name and its base cases."""


def resolve(cfg: dict, name: str) -> dict:
    """The sweep ``name`` of a dataset's configuration, resolved: every option
    (:class:`pipeline.options.SweepOptions`, the omitted ones at their defaults), its name
    and its base cases embedded (what a chunk job needs, as JSON in the rule's params: a
    change reruns the sweep)."""
    sweeps = cfg.get("sweeps", {})
    if name not in sweeps:
        raise ConfigError(f"no sweep {name!r}; sweeps: {sorted(sweeps)}", "config.yaml",
                          column="sweeps")
    opts = SweepOptions.from_dict(copy.deepcopy(sweeps[name]), where=f"sweeps.{name}")
    cases = cfg.get("cases", {})
    bases = list(opts.bases)
    missing = [b for b in bases if b not in cases]
    if not bases or missing:
        raise ConfigError(f"sweep {name}: bases {bases} must name cases of config.yaml "
                          f"(missing: {missing}; cases: {sorted(cases)})", "config.yaml",
                          column=f"sweeps.{name}.bases")
    spec = opts.to_dict()
    _check_summary(spec.get("summary") or {}, bases, list(spec.get("parameters", {})), name)
    spec["name"] = name
    spec["cases"] = {b: copy.deepcopy(cases[b]) for b in bases}
    check_sweep(spec)  # at planning: every parameter a case option, every value valid
    return spec


def sweep_options(spec: dict) -> SweepOptions:
    """The options of a resolved sweep (or of a ``sweeps.<name>`` entry)."""
    return SweepOptions.from_dict({k: v for k, v in spec.items() if k not in RESOLVED_KEYS},
                                  where=f"sweeps.{spec.get('name', '?')}")


def _check_summary(s: dict, bases: list[str], params: list[str], name: str) -> None:
    """The summary's x, hue and panels name the sweep's parameters and bases."""
    key = f"sweeps.{name}.summary"
    for k in ("x", "hue"):
        if s.get(k) is not None and s[k] not in params:
            raise ConfigError(f"sweep {name}: summary {k} {s[k]!r} is not one of its "
                              f"parameters {params}", "config.yaml", column=f"{key}.{k}")
    for i, panel in enumerate(s.get("panels") or []):
        named = ([panel["base"]] if "base" in panel else []) + list(panel.get("ratio", []))
        bad = [b for b in named if b not in bases]
        if bad:
            raise ConfigError(f"sweep {name}: summary panel {i} names {bad}, not among the "
                              f"sweep's bases {bases}", "config.yaml",
                              column=f"{key}.panels[{i}]")


def enabled_sweeps(cfg: dict, dataset: str) -> list[str]:
    """Sweeps that run for ``dataset`` by default (enabled, dataset listed or none listed)."""
    out = []
    for name, s in sorted(cfg.get("sweeps", {}).items()):
        o = SweepOptions.from_dict(s, where=f"sweeps.{name}")
        if o.enabled and (o.datasets is None or dataset in o.datasets):
            out.append(name)
    return out


def _points(spec: dict) -> tuple[list[str], list[tuple]]:
    o = sweep_options(spec)
    params = o.parameters
    names = list(params)
    where = f"sweeps.{spec['name']}.parameters"
    if o.sampling == "grid":
        for k, v in params.items():
            if not isinstance(v, list) or not v:
                raise ConfigError(f"{where}.{k}: a grid needs a non-empty list of values",
                                  "config.yaml", column=f"{where}.{k}")
        return names, list(itertools.product(*params.values()))
    n = int(o.samples or 0)
    if n < 1:
        raise ConfigError(f"sweeps.{spec['name']}: random sampling needs samples >= 1",
                          "config.yaml", column=f"sweeps.{spec['name']}.samples")
    rng = np.random.default_rng(int(o.seed))
    cols = []
    for k, v in params.items():
        if isinstance(v, list) and v:
            cols.append([v[i] for i in rng.integers(0, len(v), n)])
        elif isinstance(v, dict) and "uniform" in v:
            lo, hi = v["uniform"]
            cols.append([float(a) for a in rng.uniform(lo, hi, n)])
        elif isinstance(v, dict) and "integers" in v:
            lo, hi = v["integers"]
            if lo > hi:
                raise ConfigError(f"{where}.{k}.integers: [{lo}, {hi}] is a reversed range",
                                  "config.yaml", column=f"{where}.{k}.integers")
            cols.append([int(a) for a in rng.integers(lo, hi + 1, n)])
        else:
            raise ConfigError(f"{where}.{k}: expected a list, {{uniform: [lo, hi]}} or "
                              f"{{integers: [lo, hi]}}, got {v!r}", "config.yaml",
                              column=f"{where}.{k}")
    return names, list(zip(*cols)) if cols else [()] * n


def _set(d: dict, path: str, value) -> None:
    keys = path.split(".")
    for k in keys[:-1]:
        d = d.setdefault(k, {})
        if not isinstance(d, dict):
            raise ConfigError(f"sweep parameter {path}: {k} is not a mapping", "config.yaml",
                              column="sweeps.parameters")
    d[keys[-1]] = value


def _scaled(case: dict, scales: dict) -> dict:
    from .options import GAINS, Controller

    ctrl = case.get("controller", "sec")
    if ctrl not in ("ttc", "sec", "sec_pitch"):
        raise ConfigError(f"gain scales apply to the PD controllers (ttc, sec, sec_pitch), not "
                          f"{ctrl!r}", "config.yaml", column="sweeps.parameters")
    kp, kd = GAINS[Controller(ctrl)]
    kp = case.get("KP", kp)
    kd = case.get("KD", kd)
    g = float(scales.get("gain_scale", 1.0))
    case["KP"] = [g * float(scales.get("KP_scale", 1.0)) * v for v in kp]
    case["KD"] = [g * float(scales.get("KD_scale", 1.0)) * v for v in kd]
    return case


def _py(v):
    return v.item() if isinstance(v, np.generic) else v


def expand(spec: dict) -> pd.DataFrame:
    """The sweep's cases: case, point, base, one column per parameter, chunk, options (JSON)."""
    names, points = _points(spec)
    o = sweep_options(spec)
    over = o.overrides
    size = int(o.chunk_size)
    rows = []
    for p, values in enumerate(points):
        for base in o.bases:
            case = deep_merge(spec["cases"][base], over)
            scales = {}
            for k, v in zip(names, values):
                if k in SCALES:
                    scales[k] = v
                else:
                    _set(case, k, _py(v))
            if scales:
                case = _scaled(case, scales)
            i = len(rows)
            rows.append({"case": f"p{p:05d}_{base}", "point": p, "base": base,
                         **{k: _py(v) for k, v in zip(names, values)}, "chunk": i // size,
                         "options": json.dumps(case, sort_keys=True)})
    return pd.DataFrame(rows, columns=[*ID_COLUMNS, *names, "chunk", "options"])


def n_chunks(spec: dict) -> int:
    """The number of jobs a resolved sweep runs in: its cases over ``chunk_size``."""
    n = len(expand(spec))
    return max(1, math.ceil(n / int(sweep_options(spec).chunk_size)))


def run_chunk(ingest_dir: str | Path, fit_dir: str | Path, spec: dict, chunk: int,
              out: str | Path, threads: int | None = None) -> Path:
    """Simulate one chunk of a sweep (batched) and write its metrics table."""
    from .options import CaseOptions
    from .sim.batch import run_batch
    from .sim.stage import input_files, load_inputs

    cases = expand(spec)
    rows = cases[cases.chunk == chunk]
    if rows.empty and chunk != 0:
        raise ConfigError(f"sweep {spec['name']} has no chunk {chunk} (chunks 0.."
                          f"{int(cases.chunk.max())})", "config.yaml",
                          column=f"sweeps.{spec['name']}")
    vehicle, table, basis = load_inputs(ingest_dir, fit_dir)
    opts = [CaseOptions.from_dict(json.loads(o), where=f"sweeps.{spec['name']} case {c}")
            for c, o in zip(rows.case, rows.options)]
    df = run_batch(vehicle, table, basis, opts, list(rows.case), threads=threads)
    log.info("sweep %s chunk %d: %d cases, setup %.2f s, compiled run %.2f s", spec["name"],
             chunk, len(rows), df.attrs["setup_s"], df.attrs["run_s"])
    keep = [c for c in rows.columns if c not in ("case",)]
    df = pd.concat([rows[keep].reset_index(drop=True), df], axis=1)
    df.insert(0, "case", df.pop("case"))
    from .provenance import input_record

    up = json.loads(table.attrs.get("pipeline_provenance", "{}"))
    meta = provenance("sweep-chunk", **input_record(
        input_files(ingest_dir, fit_dir), Path(out).parent),
        sweep=spec["name"], chunk=chunk, options=spec,
        dataset=up.get("dataset", vehicle.name), dataset_sha256=up.get("dataset_sha256"),
        machine=machine_record())
    return write_parquet(df, out, meta)


def gather(chunks: list[str | Path], spec: dict, out_dir: str | Path) -> list[Path]:
    """Concatenate the chunk tables, check coverage, write metrics.parquet and summary.png."""
    out_dir = Path(out_dir)
    parts = [pd.read_parquet(p) for p in chunks]
    df = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
    want = expand(spec)
    got = list(df["case"]) if len(df) else []
    dup = sorted({c for c in got if got.count(c) > 1})
    missing = sorted(set(want.case) - set(got))
    extra = sorted(set(got) - set(want.case))
    if dup or missing or extra:
        from .errors import PipelineError

        raise PipelineError(f"sweep {spec['name']}: the chunks do not hold every case exactly "
                            f"once (duplicated {dup[:5]}, missing {missing[:5]}, unexpected "
                            f"{extra[:5]}); rerun the chunks")
    df = df.set_index("case").loc[list(want.case)].reset_index()
    from .io import read_parquet_meta
    from .provenance import input_record

    up = read_parquet_meta(chunks[0]) if chunks else {}
    meta = provenance("sweep", **input_record({Path(p).name: p for p in chunks}, out_dir),
                      sweep=spec["name"], options=spec, n_cases=len(df),
                      parameters=list(sweep_options(spec).parameters),
                      dataset=up.get("dataset"), dataset_sha256=up.get("dataset_sha256"))
    m = write_parquet(df, out_dir / "metrics.parquet", meta)
    f = summary_figure(df, spec, out_dir / "summary.png")
    return [m, f]


def summary_figure(df: pd.DataFrame, spec: dict, path: str | Path) -> Path:
    """RMS tracking error per base and the mount-displacement ratio of each base to the
    first against one parameter (median over the other parameters, 10-90 % band)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    o = sweep_options(spec)
    if o.summary.panels:
        return study_figure(df, spec, path)
    params = list(o.parameters)
    x = o.summary.x if o.summary.x is not None else (params[0] if params else None)
    bases = o.bases
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    title = f"sweep {spec['name']}: {len(df)} cases"
    if x is None or x not in df or not pd.api.types.is_numeric_dtype(df[x]):
        for ax in axes:
            ax.text(0.5, 0.5, "no numeric parameter to plot against", ha="center",
                    transform=ax.transAxes)
    else:
        xlab = f"{x} ({_unit(x)})"
        random = o.sampling == "random"
        ref = df[df.base == bases[0]].set_index("point")
        for i, b in enumerate(bases):
            g = df[df.base == b]
            col = f"C{i}"
            _band(axes[0], g[x], g["rms_position_error_m"], b, random, col)
            done = g.groupby(x)["completed"].mean() if not random else None
            if done is not None:
                axes[2].plot(done.index, 100 * done.values, "o-", label=b, color=col)
            if b != bases[0]:
                gi = g.set_index("point")
                r = gi["rms_disp_mean_m"] / ref["rms_disp_mean_m"].reindex(gi.index)
                _band(axes[1], gi[x], r, f"{b} / {bases[0]}", random, col)
        axes[0].set(xlabel=xlab, ylabel="RMS position error (m)", yscale="log",
                    title="tracking error" + (" (per case)" if random else
                                              " (median, 10-90 % band)"))
        axes[1].set(xlabel=xlab, ylabel="RMS mount displacement ratio (1)",
                    title=f"mount displacement relative to {bases[0]}")
        axes[1].axhline(1.0, color="0.5", lw=0.8)
        if random:
            for i, b in enumerate(bases):
                g = df[df.base == b]
                axes[2].plot(g[x], g["simulated_s"], ".", label=b, alpha=0.6, color=f"C{i}")
            axes[2].set(xlabel=xlab, ylabel="simulated time before stop (s)",
                        title="completion")
        else:
            axes[2].set(xlabel=xlab, ylabel="cases completed (%)", ylim=(-5, 105),
                        title="completion (no divergence)")
        for ax in axes:
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8)
            ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return Path(path)


def study_figure(df: pd.DataFrame, spec: dict, path: str | Path) -> Path:
    """A parameter study (``summary: {x, hue, panels}``): one panel per entry of
    ``panels``, each a metric of one base (``{metric, base}``), the ratio of a metric of
    two bases at the same point (``{metric, ratio: [num, den]}``), or a metric of every
    base (``{metric}``); against ``x``, one line per value of ``hue`` (the median over
    any other parameter). Log y where the values are positive and span a decade;
    failed cases (not completed) are left out and counted in the panel's title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = spec["summary"]
    params = list(spec.get("parameters", {}))
    x = s.get("x") if s.get("x") is not None else (params[0] if params else None)
    hue = s.get("hue")
    panels = s["panels"]
    ncol = min(3, len(panels))
    nrow = math.ceil(len(panels) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(5.2 * ncol, 4.0 * nrow), squeeze=False)
    hues = sorted(df[hue].dropna().unique()) if hue in df else [None]
    cmap = plt.get_cmap("viridis")
    for ax, panel in zip(axes.flat, panels):
        metric = panel["metric"]
        series, failed = _panel_series(df, panel, x, hue)
        styles = ("-", "--", ":", "-.")
        for j, (base, per_hue) in enumerate(series.items()):
            for i, h in enumerate(hues):
                y = per_hue.get(h)
                if y is None or y.empty:
                    continue
                lab = (f"{hue} = {h:g}" if h is not None else "") + (
                    f" ({base})" if len(series) > 1 else "")
                ax.plot(y.index, y.values, "o", ls=styles[j % 4], label=lab.strip(),
                        color=cmap(i / max(len(hues) - 1, 1)))
        vals = np.concatenate([v.values for d in series.values() for v in d.values()] or
                              [np.zeros(0)])
        vals = vals[np.isfinite(vals)]
        if vals.size and vals.min() > 0 and vals.max() > 10 * vals.min():
            ax.set_yscale("log")
        what = (f"{panel['ratio'][0]} / {panel['ratio'][1]}" if "ratio" in panel
                else panel.get("base", "every base"))
        ylab = f"{metric} ({_unit(metric)})" if "ratio" not in panel else f"{metric} ratio (1)"
        if "ratio" in panel:
            ax.axhline(1.0, color="0.5", lw=0.8)
        ax.set(xlabel=f"{x} ({_unit(x)})", ylabel=ylab,
               title=f"{what}" + (f" ({failed} failed cases left out)" if failed else ""))
        ax.grid(alpha=0.3, which="both")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.suptitle(f"sweep {spec['name']}: {len(df)} cases" +
                 (f"; {s['title']}" if s.get("title") else ""))
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return Path(path)


def _panel_series(df: pd.DataFrame, panel: dict, x: str, hue: str | None
                  ) -> tuple[dict[str, dict], int]:
    """{base: {hue value: median of the panel's quantity per x}} and the number of failed
    cases left out."""
    named = ([panel["base"]] if panel.get("base") else []) + list(panel.get("ratio", []))
    if named:
        df = df[df.base.isin(named)]
    ok = df[df["completed"].astype(bool)] if "completed" in df else df
    failed = len(df) - len(ok)
    metric = panel["metric"]
    if metric not in df:
        raise ConfigError(f"summary panel metric {metric!r} is not a column of the sweep's "
                          f"metrics (e.g. {[c for c in df.columns if c.endswith('_m')][:6]}; "
                          "docs/sweeps.md lists them)", "config.yaml", column="summary.panels")
    if "ratio" in panel:
        num, den = panel["ratio"]
        a = ok[ok.base == num].set_index("point")
        b = ok[ok.base == den].set_index("point")
        common = a.index.intersection(b.index)
        d = a.loc[common, [c for c in (x, hue) if c]].copy()
        d["y"] = a.loc[common, metric] / b.loc[common, metric].where(
            b.loc[common, metric] != 0)
        frames = {f"{num} / {den}": d}
    else:
        bases = [panel["base"]] if panel.get("base") else list(dict.fromkeys(ok.base))
        frames = {}
        for base in bases:
            g = ok[ok.base == base]
            frames[base] = g[[c for c in (x, hue) if c]].assign(y=g[metric].values)
    out = {}
    for base, d in frames.items():
        if hue and hue in d:
            out[base] = {h: g.groupby(x)["y"].median().sort_index()
                         for h, g in d.groupby(hue)}
        else:
            out[base] = {None: d.groupby(x)["y"].median().sort_index()}
    return out, failed


def _band(ax, x, y, label, scatter: bool, color: str) -> None:
    d = pd.DataFrame({"x": np.asarray(x, float), "y": np.asarray(y, float)}).dropna()
    if d.empty:
        return
    if scatter:
        ax.plot(d.x, d.y, ".", alpha=0.6, label=label, color=color)
        return
    g = d.groupby("x")["y"]
    med, lo, hi = g.median(), g.quantile(0.1), g.quantile(0.9)
    ax.plot(med.index, med.values, "o-", label=label, color=color)
    ax.fill_between(med.index, lo.values, hi.values, alpha=0.2, color=color)


def _unit(path: str) -> str:
    last = path.split(".")[-1]
    for suf, u in (("_N_m", "N m"), ("_m_s", "m/s"), ("_deg", "deg"), ("_rad", "rad"),
                   ("_m", "m"), ("_N", "N"), ("_s", "s")):
        if last.endswith(suf):
            return u
    return "1"


# --- checked at planning (pipeline.plan) -------------------------------------------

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
    (:func:`resolve`'s output) that cannot run (module docstring)."""
    from .options import CaseOptions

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
