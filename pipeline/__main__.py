"""Command line: ``python -m pipeline <stage> ...``.

Runs any stage outside Snakemake through the same functions the rules call.
Input problems end with a one-paragraph message naming the file and place, and
exit status 2; nothing is written in that case.
"""

from __future__ import annotations

import argparse
import errno
import logging
import sys
import time
from pathlib import Path

from .errors import PipelineError

log = logging.getLogger("pipeline")


def _cmd_ingest(a: argparse.Namespace) -> None:
    from .ingest.stage import run

    t0 = time.perf_counter()
    paths = run(a.dataset_dir, a.out_dir, a.part or ("vehicle", "aero", "structure"))
    for name, p in paths.items():
        log.info("wrote %s (%s)", p, name)
    log.info("ingest of %s done in %.2f s", a.dataset_dir, time.perf_counter() - t0)


def _dataset_name(a: argparse.Namespace) -> str:
    """The dataset a stage runs on (to pick config.yaml's options for it): its raw folder's
    name (--dataset-dir), else the name ingest recorded in its artifacts, else the name of
    the folder above --ingest-dir."""
    if getattr(a, "dataset_dir", None) is not None:
        return Path(a.dataset_dir).name
    from .io import read_parquet_meta

    cond = Path(a.ingest_dir) / "conditions.parquet"
    name = read_parquet_meta(cond).get("dataset") if cond.is_file() else None
    return name or Path(a.ingest_dir).resolve().parent.name


def _options(a: argparse.Namespace) -> dict:
    """Stage options: --options JSON (what the rules pass) or config.yaml's section."""

    from .config import dataset_config, load_config

    if a.options is not None:
        return _json_option(a.options, "--options")
    cfg = load_config(a.config)
    return dataset_config(cfg, _dataset_name(a)).get("fit", {})


def _cmd_fit_aero(a: argparse.Namespace) -> None:
    from .fit.stage import run_aero
    from .options import aero_options, steady_options

    opts = _options(a)
    out = run_aero(a.ingest_dir, a.out_dir, steady_options(opts.get("steady")),
                   aero_options(opts.get("aero")), dataset_dir=a.dataset_dir)
    for name, p in out.items():
        log.info("wrote %s (%s)", p, name)


def _cmd_fit_modal(a: argparse.Namespace) -> None:
    from .fit.stage import run_modal
    from .options import modal_basis_options

    opts = _options(a)
    p = run_modal(a.ingest_dir, a.out_dir, modal_basis_options(opts.get("modal_basis")))
    log.info("wrote %s", p)


def _json_option(text: str, flag: str):
    """A JSON command-line option, refused (exit 2) when it is not JSON or holds a NaN or
    an infinity (Python's json reads NaN and Infinity)."""
    import json

    from .config import check_finite
    from .errors import ConfigError

    try:
        value = json.loads(text)
    except ValueError as exc:
        raise ConfigError(f"{flag} is not valid JSON ({exc})", "command line",
                          column=flag) from None
    check_finite({flag: value}, [])
    return value


def _cmd_sim(a: argparse.Namespace) -> None:

    from .config import dataset_config, load_config
    from .sim.stage import run_case

    cfg = None  # the configuration file, read when --options does not give the case
    if a.options is not None:
        case = _json_option(a.options, "--options")
    else:
        cfg = load_config(a.config)
        dataset = a.dataset or a.ingest_dir.resolve().parent.name
        cases = dataset_config(cfg, dataset).get("cases", {})
        if a.case not in cases:
            from .errors import ConfigError

            raise ConfigError(f"no case {a.case!r}; cases: {sorted(cases)}", a.config,
                              column="cases")
        case = cases[a.case]
    if a.output_options is not None:
        output = _json_option(a.output_options, "--output-options")
    else:  # the file's sim_output, or the defaults beside --options
        output = cfg.get("sim_output", {}) if cfg is not None else {}
    live = None
    if a.connect is not None or a.serve_web:
        from .config import dataset_config, load_config
        from .errors import ConfigError

        if not (a.segment_s > 0 and a.segment_s < float("inf")):
            raise ConfigError(f"--segment-s {a.segment_s}; expected a number of seconds > 0",
                              "command line", column="--segment-s")

        if a.recordings is not None:
            ropts = _json_option(a.recordings, "--recordings")
        else:
            dataset = a.dataset or a.ingest_dir.resolve().parent.name
            ropts = dataset_config(load_config(a.config), dataset).get("recordings", {})
        live = _live_view(a, ropts)
    if live is None:
        run_case(a.ingest_dir, a.fit_dir, a.case, case, a.out, output=output)
        return
    sink, view = live
    try:
        run_case(a.ingest_dir, a.fit_dir, a.case, case, a.out, output=output, on_segment=view,
                 segment_s=a.segment_s)
    except BaseException:
        sink.close()
        raise
    sink.close(keep_serving=a.keep_serving)


def _live_view(a: argparse.Namespace, recordings: dict):
    """The live view of ``sim --connect/--serve-web``: (its LiveSink, its LiveView)."""
    from .options import RecordingOptions
    from .provenance import require
    from .recordings.live import LiveSink, LiveView
    from .vehicle import load_vehicle

    ropts = RecordingOptions.from_dict(recordings)
    shapes = a.ingest_dir / "mode_shapes.parquet"
    basis = a.fit_dir / "modal_basis.nc"
    require([shapes], "run ingest first (the live view draws the hull from it)")
    require([basis], "run fit-modal first")
    vehicle = load_vehicle(a.ingest_dir)
    sink = LiveSink(a.case, vehicle.name, a.connect, a.serve_web, a.web_port, a.grpc_port)
    try:
        view = LiveView(sink.rec, a.case, vehicle, basis, shapes, {}, ropts)
    except BaseException:
        sink.close()
        raise
    return sink, view


def _cmd_warm_cache(a: argparse.Namespace) -> None:
    import json

    from .io import atomic_path
    from .sim.stage import load_inputs
    from .warm import warm

    times = warm(*load_inputs(a.ingest_dir, a.fit_dir))
    a.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(a.out) as tmp:
        tmp.write_text(json.dumps({"compiled_paths_s": times}, indent=1) + "\n")


def _claims_options(a: argparse.Namespace) -> dict:
    """config.yaml's ``claims`` section: --options JSON (what the rules pass), or the
    configuration file's for the dataset."""
    from .config import dataset_config, load_config

    if a.options is not None:
        return _json_option(a.options, "--options")
    return dataset_config(load_config(a.config), _dataset_name(a)).get("claims", {})


def _cmd_metrics(a: argparse.Namespace) -> None:
    from .metrics import run_metrics

    for p in run_metrics(a.dataset_dir, a.fit_dir, a.sim, a.out_dir, ensembles=a.ensembles,
                         options=_claims_options(a), roa=a.roa):
        log.info("wrote %s", p)


def _cmd_ensembles(a: argparse.Namespace) -> None:
    from .config import dataset_config, load_config
    from .ensembles import run_stage

    if a.cases is not None:
        cases = _json_option(a.cases, "--cases")
    else:
        cases = dataset_config(load_config(a.config), _dataset_name(a)).get("cases", {})
    log.info("wrote %s", run_stage(a.ingest_dir, a.fit_dir, cases, _claims_options(a), a.out,
                                   threads=a.threads))


def _cmd_roa(a: argparse.Namespace) -> None:
    from .config import dataset_config, load_config
    from .roa import roa_cases, run_stage

    cfg = None
    if a.cases is None or a.options is None:
        cfg = dataset_config(load_config(a.config), a.dataset or _dataset_name(a))
    cases = _json_option(a.cases, "--cases") if a.cases is not None else roa_cases(
        cfg, a.dataset or _dataset_name(a))
    opts = _json_option(a.options, "--options") if a.options is not None else cfg.get(
        "roa", {})
    for p in run_stage(a.ingest_dir, a.fit_dir, cases, opts, a.out, a.figure,
                       threads=a.threads):
        log.info("wrote %s", p)


def _analysis_cases(a: argparse.Namespace) -> dict:
    """The cases to analyse: --cases JSON (what the rule passes), else config.yaml's for the
    dataset (its run_cases when it names them, as the sim stage chooses), narrowed to
    --case."""
    from .config import dataset_config, load_config
    from .errors import ConfigError

    if a.cases is not None:
        cases = _json_option(a.cases, "--cases")
    else:
        cfg = dataset_config(load_config(a.config), a.dataset or _dataset_name(a))
        allc = cfg.get("cases", {})
        run = cfg.get("run_cases")
        cases = {c: allc[c] for c in (run if run is not None else allc) if c in allc}
    if a.case:
        missing = sorted(set(a.case) - set(cases))
        if missing:
            raise ConfigError(f"no case(s) {missing}; cases: {sorted(cases)}", a.config,
                              column="cases")
        cases = {c: cases[c] for c in a.case}
    return cases


def _analysis_options(a: argparse.Namespace) -> dict:
    from .config import dataset_config, load_config

    if a.options is not None:
        return _json_option(a.options, "--options")
    return dataset_config(load_config(a.config), a.dataset or _dataset_name(a)).get(
        "analysis", {})


def _cmd_analysis(a: argparse.Namespace) -> None:
    from .analysis.stage import run_stage

    for p in run_stage(a.ingest_dir, a.fit_dir, _analysis_cases(a), _analysis_options(a),
                       a.out_dir):
        log.info("wrote %s", p)


def _cmd_rigid_modes(a: argparse.Namespace) -> None:
    from .analysis.stage import run_rigid_modes

    log.info("wrote %s", run_rigid_modes(a.ingest_dir, a.fit_dir, _analysis_cases(a),
                                         _analysis_options(a), a.out))


def _cmd_aeroelastic(a: argparse.Namespace) -> None:
    from .analysis.stage import run_aeroelastic

    log.info("wrote %s", run_aeroelastic(a.ingest_dir, a.fit_dir, _analysis_cases(a),
                                         _analysis_options(a), a.out))


def _cmd_analysis_report(a: argparse.Namespace) -> None:
    from .analysis.stage import run_report

    run_report(a.ingest_dir, a.fit_dir, a.analysis, a.sim_dir, a.metrics, _analysis_cases(a),
               _analysis_options(a), a.out, a.figures_dir, a.html)


def _cmd_figures(a: argparse.Namespace) -> None:
    from .figures.stage import run_figures

    for p in run_figures(a.ingest_dir, a.fit_dir, a.sim_dir, a.out_dir):
        log.info("wrote %s", p)


def _cmd_report_tables(a: argparse.Namespace) -> None:
    from .report import write_tables

    write_tables(a.dataset_dir, a.ingest_dir, a.metrics_dir, a.out_dir)


def _cmd_recordings(a: argparse.Namespace) -> None:

    from .config import dataset_config, load_config
    from .recordings.stage import run_recording

    if a.options is not None:
        opts = _json_option(a.options, "--options")
    else:
        opts = dataset_config(load_config(a.config), _dataset_name(a)).get("recordings", {})
    run_recording(a.ingest_dir, a.fit_dir, a.sim, a.out, opts)


def _cmd_recordings_comparison(a: argparse.Namespace) -> None:
    from .config import dataset_config, load_config
    from .errors import ConfigError
    from .recordings.stage import comparison_of, run_comparison

    cfg = None
    if a.options is not None:
        opts = _json_option(a.options, "--options")
    else:
        cfg = dataset_config(load_config(a.config), a.dataset or _dataset_name(a))
        opts = cfg.get("recordings", {})
    if a.sim:
        sims = list(a.sim)
    elif a.sim_dir is not None:
        if a.case:
            names = list(a.case)
        else:
            cfg = cfg or dataset_config(load_config(a.config), a.dataset or _dataset_name(a))
            names = list(comparison_of({**cfg, "recordings": opts}, a.dataset or
                                       _dataset_name(a), str(a.config)))
        sims = [a.sim_dir / f"{n}.nc" for n in names]
    else:
        raise ConfigError("give --sim FILE... or --sim-dir DIR", "command line",
                          column="--sim")
    run_comparison(a.ingest_dir, a.fit_dir, sims, a.out, opts)


def _cmd_compare(a: argparse.Namespace) -> None:
    from .compare import DatasetArtifacts, run_compare

    for q in run_compare([DatasetArtifacts(n, Path(r), Path(d)) for n, r, d in a.dataset],
                         a.out_dir):
        log.info("wrote %s", q)


def _cmd_answer(a: argparse.Namespace) -> None:
    from .answer import write_answer

    write_answer([(n, Path(d)) for n, d in a.dataset], a.out)


def _cmd_provenance(a: argparse.Namespace) -> None:
    from .provenance import report

    text, _ = report(a.artifact, as_json=a.json)
    print(text)


def _sweep_spec(a: argparse.Namespace) -> dict:

    from .config import dataset_config, load_config
    from .sweeps import resolve

    if a.spec is not None:
        return _json_option(a.spec, "--spec")
    return resolve(dataset_config(load_config(a.config), a.dataset), a.sweep)


def _cmd_sweep_chunk(a: argparse.Namespace) -> None:
    from .sweeps import run_chunk

    log.info("wrote %s", run_chunk(a.ingest_dir, a.fit_dir, _sweep_spec(a), a.chunk, a.out,
                                   threads=a.threads))


def _cmd_sweep_gather(a: argparse.Namespace) -> None:
    from .sweeps import gather

    for p in gather(a.chunks, _sweep_spec(a), a.out_dir):
        log.info("wrote %s", p)


def package_version() -> str:
    """The installed package's version (its metadata: what pip installed); the source's
    ``__version__`` with a note when the package runs from a folder it was not installed
    from (a conda environment of the workflow, a copy of the sources)."""
    from importlib.metadata import PackageNotFoundError, version

    from . import __version__

    try:
        return version("airship-servoelastic-pipeline")
    except PackageNotFoundError:
        return f"{__version__} (not installed: the source's __version__)"


def build_parser() -> argparse.ArgumentParser:
    """The command line: one subcommand per stage, each calling the stage's function with
    the arguments its Snakemake rule passes (``python -m pipeline <stage> --help``)."""
    p = argparse.ArgumentParser(prog="python -m pipeline", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"%(prog)s {package_version()}",
                   help="print the package's version (its installed metadata) and exit")
    p.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    p.add_argument("--log", type=Path, help="also write the log to this file (Snakemake's log:)")
    sub = p.add_subparsers(dest="stage", required=True, metavar="stage")

    s = sub.add_parser("ingest", help="parse a dataset's ANSYS exports into Parquet tables")
    s.add_argument("--dataset-dir", required=True, type=Path,
                   help="data/raw/<dataset>/ (holds manifest.yaml)")
    s.add_argument("--out-dir", required=True, type=Path,
                   help="data/processed/<dataset>/ingest/")
    s.add_argument("--part", action="append", choices=("vehicle", "aero", "structure"),
                   help="ingest only this part (repeatable; default all): vehicle "
                        "(vehicle.json), aero (the Fluent histories), structure (the "
                        "Mechanical modes)")
    s.set_defaults(func=_cmd_ingest)

    for name, func, hlp in (
            ("fit-aero", _cmd_fit_aero, "steady coefficients, aerodynamic table, fit quality"),
            ("fit-modal", _cmd_fit_modal, "reduced modal basis and allocation matrices")):
        s = sub.add_parser(name, help=hlp)
        s.add_argument("--ingest-dir", required=True, type=Path,
                       help="data/processed/<dataset>/ingest/ (tables and vehicle.json)")
        s.add_argument("--out-dir", required=True, type=Path,
                       help="data/processed/<dataset>/fit/")
        if name == "fit-aero":
            s.add_argument("--dataset-dir", type=Path,
                           help="data/raw/<dataset>/, only to name a raw Fluent report in a "
                                "message (default: where ingest read it)")
        s.add_argument("--options", help="the fit section of the configuration, as JSON")
        s.add_argument("--config", type=Path, default=Path("config.yaml"),
                       help="configuration file, when --options is not given")
        s.set_defaults(func=func)

    s = sub.add_parser("sim", help="simulate one case")
    s.add_argument("--ingest-dir", required=True, type=Path,
                   help="data/processed/<dataset>/ingest/ (vehicle.json)")
    s.add_argument("--fit-dir", required=True, type=Path, help="data/processed/<dataset>/fit/")
    s.add_argument("--dataset", help="dataset name for config.yaml's overrides, when --options "
                   "is not given (default: the ingest folder's parent's name)")
    s.add_argument("--case", required=True, help="case name (config.yaml cases)")
    s.add_argument("--options", help="the case's configuration, as JSON")
    s.add_argument("--config", type=Path, default=Path("config.yaml"),
                   help="configuration file, when --options is not given")
    s.add_argument("--out", required=True, type=Path, help="data/processed/<dataset>/sim/<case>.nc")
    s.add_argument("--output-options", help="how to store the run, as JSON (config.yaml "
                   "sim_output: precision single|double, complevel 0-9; default single, 4)")
    g = s.add_argument_group("live view (docs/recordings.md): stream the case to a Rerun "
                             "viewer while it runs; the artifact is the same")
    g.add_argument("--connect", nargs="?", const="", metavar="URL",
                   help="send to the viewer at URL (default rerun+http://127.0.0.1:9876/proxy, "
                        "where `rerun` listens)")
    g.add_argument("--serve-web", action="store_true",
                   help="start `rerun --serve-web` on 127.0.0.1 and stream to it: a web viewer "
                        "at http://127.0.0.1:9090 (open it in a browser, or forward ports "
                        "9090 and 9876); the server ends with the command")
    g.add_argument("--web-port", type=int, help="the web viewer's HTTP port (default 9090)")
    g.add_argument("--grpc-port", type=int, help="the gRPC port --serve-web serves on "
                   "(default 9876)")
    g.add_argument("--keep-serving", action="store_true",
                   help="with --serve-web: keep serving after the case is done (the NetCDF "
                        "written), until Ctrl-C or SIGTERM")
    g.add_argument("--segment-s", type=float, default=10.0,
                   help="simulated seconds per segment sent (default 10)")
    g.add_argument("--recordings", help="config.yaml's recordings section, as JSON (default: "
                   "the configuration file's for the dataset)")
    s.set_defaults(func=_cmd_sim)

    s = sub.add_parser("warm-cache", help="compile the simulation once (numba's cache) before "
                       "parallel jobs would each compile it")
    s.add_argument("--ingest-dir", required=True, type=Path,
                   help="data/processed/<dataset>/ingest/ (vehicle.json)")
    s.add_argument("--fit-dir", required=True, type=Path,
                   help="data/processed/<dataset>/fit/ (aero_table.nc, modal_basis.nc)")
    s.add_argument("--out", required=True, type=Path,
                   help="a marker (JSON: the time of each compiled path, s)")
    s.set_defaults(func=_cmd_warm_cache)

    s = sub.add_parser("metrics", help="metrics and the paper's claims over the cases")
    s.add_argument("--dataset-dir", required=True, type=Path,
                   help="data/raw/<dataset>/ (its name names the dataset in the tables)")
    s.add_argument("--fit-dir", required=True, type=Path,
                   help="data/processed/<dataset>/fit/ (modal_basis.nc)")
    s.add_argument("--sim", required=True, type=Path, nargs="+", help="sim/<case>.nc files")
    s.add_argument("--out-dir", required=True, type=Path, help="data/processed/<dataset>/metrics/")
    s.add_argument("--ensembles", type=Path,
                   help="metrics/ensembles.parquet (the chaos probe and the ensembles; without "
                        "it every claim is judged on its single run)")
    s.add_argument("--roa", type=Path,
                   help="metrics/roa.parquet (the region of attraction: each case's tracked "
                        "fraction added to metrics.parquet; without it those columns are "
                        "empty)")
    s.add_argument("--options", help="the claims section of the configuration, as JSON")
    s.add_argument("--config", type=Path, default=Path("config.yaml"),
                   help="configuration file, when --options is not given")
    s.set_defaults(func=_cmd_metrics)

    s = sub.add_parser("ensembles", help="chaos probe of the claim cases and ensembles of "
                       "perturbed starts of the chaotic ones (batched)")
    s.add_argument("--ingest-dir", required=True, type=Path,
                   help="data/processed/<dataset>/ingest/ (vehicle.json)")
    s.add_argument("--fit-dir", required=True, type=Path, help="data/processed/<dataset>/fit/")
    s.add_argument("--cases", help="the dataset's cases (config.yaml cases), as JSON; those "
                   "the claims name are run")
    s.add_argument("--options", help="the claims section of the configuration, as JSON")
    s.add_argument("--config", type=Path, default=Path("config.yaml"),
                   help="configuration file, when --cases or --options is not given")
    s.add_argument("--threads", type=int, help="batch threads (default: all cores)")
    s.add_argument("--out", required=True, type=Path,
                   help="data/processed/<dataset>/metrics/ensembles.parquet")
    s.set_defaults(func=_cmd_ensembles)

    s = sub.add_parser("roa", help="region of attraction: seeded starts over a box, each "
                       "run through the batch, tracked or not (metrics/roa.parquet, "
                       "figures/roa.png)")
    s.add_argument("--ingest-dir", required=True, type=Path,
                   help="data/processed/<dataset>/ingest/ (vehicle.json)")
    s.add_argument("--fit-dir", required=True, type=Path, help="data/processed/<dataset>/fit/")
    s.add_argument("--cases", help="the cases to evaluate (name -> config.yaml case), as JSON; "
                   "default: config.yaml's roa.cases for the dataset (pipeline.roa.roa_cases)")
    s.add_argument("--options", help="the roa section of the configuration, as JSON")
    s.add_argument("--dataset", help="dataset name for config.yaml's overrides (default: the "
                   "one ingest recorded)")
    s.add_argument("--config", type=Path, default=Path("config.yaml"),
                   help="configuration file, when --cases or --options is not given")
    s.add_argument("--threads", type=int, help="batch threads (default: all cores)")
    s.add_argument("--out", required=True, type=Path,
                   help="data/processed/<dataset>/metrics/roa.parquet")
    s.add_argument("--figure", required=True, type=Path,
                   help="data/processed/<dataset>/figures/roa.png")
    s.set_defaults(func=_cmd_roa)

    s = sub.add_parser("figures", help="PNG figures of the FSI data, the fit and the cases")
    s.add_argument("--ingest-dir", required=True, type=Path,
                   help="data/processed/<dataset>/ingest/ (tables and vehicle.json)")
    s.add_argument("--fit-dir", required=True, type=Path,
                   help="data/processed/<dataset>/fit/ (the table, its fit quality, the basis)")
    s.add_argument("--sim-dir", required=True, type=Path,
                   help="data/processed/<dataset>/sim/ (every <case>.nc in it)")
    s.add_argument("--out-dir", required=True, type=Path, help="data/processed/<dataset>/figures/")
    s.set_defaults(func=_cmd_figures)

    for name, func, hlp in (
            ("analysis", _cmd_analysis, "linear closed-loop analysis of every case over "
             "airspeed: analysis/<case>.nc"),
            ("analysis-report", _cmd_analysis_report, "linear predictions against the "
             "nonlinear runs (analysis/predictions.parquet, its HTML page) and the figures"),
            ("rigid-modes", _cmd_rigid_modes, "the bare airframe's six rigid-body modes, named "
             "as the literature does, against its approximations: analysis/rigid_modes.parquet"),
            ("aeroelastic", _cmd_aeroelastic, "divergence and flutter of the quasi-steady "
             "aeroelastic coupling, open loop and per controller: analysis/aeroelastic.parquet")):
        s = sub.add_parser(name, help=hlp)
        s.add_argument("--ingest-dir", required=True, type=Path,
                       help="data/processed/<dataset>/ingest/ (vehicle.json)")
        s.add_argument("--fit-dir", required=True, type=Path,
                       help="data/processed/<dataset>/fit/")
        s.add_argument("--cases", help="the cases to analyse (name -> config.yaml case), as "
                       "JSON; default: config.yaml's for the dataset (its run_cases)")
        s.add_argument("--case", action="append", help="only this case (repeatable)")
        s.add_argument("--options", help="config.yaml's analysis section, as JSON")
        s.add_argument("--dataset", help="dataset name for config.yaml's overrides (default: "
                       "the one ingest recorded)")
        s.add_argument("--config", type=Path, default=Path("config.yaml"),
                       help="configuration file, when --cases or --options is not given")
        if name == "analysis":
            s.add_argument("--out-dir", required=True, type=Path,
                           help="data/processed/<dataset>/analysis/")
        elif name == "rigid-modes":
            s.add_argument("--out", required=True, type=Path,
                           help="data/processed/<dataset>/analysis/rigid_modes.parquet")
        elif name == "aeroelastic":
            s.add_argument("--out", required=True, type=Path,
                           help="data/processed/<dataset>/analysis/aeroelastic.parquet")
        else:
            s.add_argument("--analysis", required=True, type=Path, nargs="+",
                           help="analysis/<case>.nc files")
            s.add_argument("--sim-dir", required=True, type=Path,
                           help="data/processed/<dataset>/sim/")
            s.add_argument("--metrics", required=True, type=Path, help="metrics/metrics.parquet")
            s.add_argument("--out", required=True, type=Path,
                           help="data/processed/<dataset>/analysis/predictions.parquet")
            s.add_argument("--figures-dir", required=True, type=Path,
                           help="data/processed/<dataset>/figures/")
            s.add_argument("--html", required=True, type=Path,
                           help="data/processed/<dataset>/report/predictions.html")
        s.set_defaults(func=func)

    s = sub.add_parser("report-tables", help="HTML tables for the Snakemake report")
    s.add_argument("--dataset-dir", required=True, type=Path,
                   help="data/raw/<dataset>/ (its manifest, shown in the provenance table)")
    s.add_argument("--ingest-dir", required=True, type=Path,
                   help="data/processed/<dataset>/ingest/ (vehicle.json, conditions.parquet)")
    s.add_argument("--metrics-dir", required=True, type=Path,
                   help="data/processed/<dataset>/metrics/ (metrics, claims, comparison)")
    s.add_argument("--out-dir", required=True, type=Path, help="data/processed/<dataset>/report/")
    s.set_defaults(func=_cmd_report_tables)

    s = sub.add_parser("recordings", help="Rerun recording (.rrd) of one simulated case")
    s.add_argument("--ingest-dir", required=True, type=Path,
                   help="data/processed/<dataset>/ingest/ (mode_shapes.parquet, vehicle.json)")
    s.add_argument("--fit-dir", required=True, type=Path,
                   help="data/processed/<dataset>/fit/ (modal_basis.nc)")
    s.add_argument("--sim", required=True, type=Path, help="data/processed/<dataset>/sim/<case>.nc")
    s.add_argument("--out", required=True, type=Path,
                   help="data/processed/<dataset>/recordings/<case>.rrd")
    s.add_argument("--options", help="the recordings section of the configuration, as JSON "
                   "(without it, config.yaml's for the dataset ingest recorded)")
    s.add_argument("--config", type=Path, default=Path("config.yaml"),
                   help="configuration file, when --options is not given")
    s.set_defaults(func=_cmd_recordings)

    s = sub.add_parser("recordings-comparison",
                       help="one Rerun recording (.rrd) of several cases side by side")
    s.add_argument("--ingest-dir", required=True, type=Path,
                   help="data/processed/<dataset>/ingest/ (mode_shapes.parquet, vehicle.json)")
    s.add_argument("--fit-dir", required=True, type=Path,
                   help="data/processed/<dataset>/fit/ (modal_basis.nc)")
    s.add_argument("--sim", type=Path, nargs="+",
                   help="sim/<case>.nc files, in the order shown (each named by its stem)")
    s.add_argument("--sim-dir", type=Path, help="data/processed/<dataset>/sim/, with --case "
                   "or config.yaml's recordings.comparison, when --sim is not given")
    s.add_argument("--case", action="append", help="a case of --sim-dir (repeatable; "
                   "default: config.yaml's recordings.comparison for the dataset)")
    s.add_argument("--dataset", help="dataset name for config.yaml's overrides (default: "
                   "the one ingest recorded)")
    s.add_argument("--out", required=True, type=Path,
                   help="data/processed/<dataset>/recordings/comparison.rrd")
    s.add_argument("--options", help="the recordings section of the configuration, as JSON "
                   "(without it, config.yaml's for the dataset)")
    s.add_argument("--config", type=Path, default=Path("config.yaml"),
                   help="configuration file, when --options or --case is not given")
    s.set_defaults(func=_cmd_recordings_comparison)

    s = sub.add_parser("compare", help="the datasets side by side (data/processed/compare/)")
    s.add_argument("--dataset", nargs=3, action="append", required=True,
                   metavar=("NAME", "RAW_DIR", "PROCESSED_DIR"),
                   help="one dataset: its name, raw folder and processed folder")
    s.add_argument("--out-dir", type=Path, required=True,
                   help="data/processed/compare/ (datasets.parquet, datasets.png)")
    s.set_defaults(func=_cmd_compare)

    s = sub.add_parser("answer", help="the report's first page: each controller against TTC, "
                       "per dataset (data/processed/answer.rst)")
    s.add_argument("--dataset", nargs=2, action="append", required=True,
                   metavar=("NAME", "PROCESSED_DIR"),
                   help="one dataset: its name and processed folder (metrics/, sweeps/)")
    s.add_argument("--out", type=Path, required=True, help="the reStructuredText file to write")
    s.set_defaults(func=_cmd_answer)

    s = sub.add_parser("provenance",
                       help="print an artifact's provenance chain back to the raw files")
    s.add_argument("artifact", type=Path, help="a .parquet or .nc file under data/processed/")
    s.add_argument("--json", action="store_true", help="print the chain as JSON")
    s.set_defaults(func=_cmd_provenance)

    for name, func, hlp in (
            ("sweep-chunk", _cmd_sweep_chunk, "simulate one chunk of a sweep (batched)"),
            ("sweep-gather", _cmd_sweep_gather, "gather a sweep's chunks: metrics, summary")):
        s = sub.add_parser(name, help=hlp)
        s.add_argument("--dataset", help="dataset name for config.yaml, when --spec is not given")
        s.add_argument("--sweep", help="sweep name (config.yaml sweeps), when --spec is not given")
        s.add_argument("--spec", help="the resolved sweep (pipeline.sweeps.resolve), as JSON")
        s.add_argument("--config", type=Path, default=Path("config.yaml"),
                       help="configuration file, when --spec is not given")
        if name == "sweep-chunk":
            s.add_argument("--ingest-dir", required=True, type=Path,
                           help="data/processed/<dataset>/ingest/ (vehicle.json)")
            s.add_argument("--fit-dir", required=True, type=Path,
                           help="data/processed/<dataset>/fit/ (aero_table.nc, modal_basis.nc)")
            s.add_argument("--chunk", required=True, type=int,
                           help="which chunk of the sweep's cases, from 0 "
                                "(pipeline.sweeps.n_chunks)")
            s.add_argument("--threads", type=int, help="numba threads (default: all cores)")
            s.add_argument("--out", required=True, type=Path,
                           help="data/processed/<dataset>/sweeps/<sweep>/chunks/<chunk>.parquet")
        else:
            s.add_argument("--chunks", required=True, type=Path, nargs="+",
                           help="every chunk's chunks/<chunk>.parquet (sweep-chunk's --out)")
            s.add_argument("--out-dir", required=True, type=Path,
                           help="data/processed/<dataset>/sweeps/<sweep>/")
        s.set_defaults(func=func)

    return p


OS_HINTS = {
    errno.EACCES: "check the permissions of the file or its folder",
    errno.EPERM: "check the permissions of the file or its folder",
    errno.ENOSPC: "free space on that file system, or write the outputs elsewhere",
    errno.EDQUOT: "the disk quota is exhausted: free space, or write the outputs elsewhere",
    errno.EROFS: "the file system is read-only: write the outputs elsewhere",
    errno.EISDIR: "a folder stands where a file is expected: rename or remove it",
    errno.ENOTDIR: "a file stands where a folder is expected: rename or remove it",
    errno.EEXIST: "a file stands where a folder is to be made: rename or remove it",
    errno.ENOENT: "the file or a folder above it does not exist",
    errno.EMFILE: "too many open files: raise the limit (ulimit -n)",
}
"""What to do about each operating-system error a stage may meet."""


def os_error(exc: OSError) -> str:
    """One line for an operating-system error (permission denied, disk full, a folder where
    a file is expected ...): the file, what the system said, its name, what to do."""
    name = errno.errorcode.get(exc.errno or 0, "")
    where = exc.filename if exc.filename is not None else "(no file named)"
    if exc.filename2 is not None:  # a rename: the target is what the user sees
        where = f"{exc.filename2} (writing it from {exc.filename})"
    text = f"{where}: {exc.strerror or exc} (operating-system error {name or exc.errno})"
    hint = OS_HINTS.get(exc.errno or 0)
    return text + (f"; {hint}" if hint else "")


def main(argv: list[str] | None = None) -> int:
    """Run one stage from the command line; the exit status: 0, 2 for a refused input (one
    line naming the file and what was expected), 1 for a failure."""
    args = build_parser().parse_args(argv)
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    fmt = "%(asctime)s %(levelname)s %(name)s: %(message)s"
    try:
        if args.log is not None:
            args.log.parent.mkdir(parents=True, exist_ok=True)
            handlers.append(logging.FileHandler(args.log, mode="w"))
        logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                            format=fmt, handlers=handlers, force=True)
        args.func(args)
    except PipelineError as exc:
        log.error("%s", exc)
        return 2
    except OSError as exc:  # not a bug: the message says which file and what to do
        logging.basicConfig(format=fmt, handlers=handlers[:1])
        log.error("%s", os_error(exc))
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
