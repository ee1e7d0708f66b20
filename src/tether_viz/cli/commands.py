"""The commands of ``tether-viz``: each loads, runs or reads, and prints; its exit code. No physics here."""

import gc
import json
import sys
from pathlib import Path


def _scenario(path: str | None):
    """The scenario file's validated Scenario, or the built-in default."""
    from tether_viz.scenario.case import default_scenario, load_scenario

    if path is None:
        return default_scenario()
    return load_scenario(path)


RECORDERS = {"rrd": "tether_viz.record.rrd:RerunRecorder", "mcap": "tether_viz.record.mcap_log:McapRecorder"}
"""The recorder class of each recording kind (--rrd, --mcap); each also streams its kind live (Rerun viewers,
a Foxglove WebSocket server)."""


def _files(args) -> list:
    """The recordings asked for by --no-rrd/--no-mcap (default: both)."""
    return [kind for kind in RECORDERS if not getattr(args, f"no_{kind}")]


def _live(args, kind: str) -> bool:
    """Whether the recording kind is streamed live (--rerun-spawn/--rerun-connect, --foxglove-port)."""
    if kind == "rrd":
        return bool(args.rerun_spawn or args.rerun_connect)
    return args.foxglove_port is not None


def _kinds(args) -> list:
    """The recorders that run: those of the files asked for and of the live streams."""
    return [kind for kind in RECORDERS if kind in _files(args) or _live(args, kind)]


def _recorder_args(args, paths: dict) -> list:
    """The keyword arguments of each recorder of ``_kinds``: its file's path (None: none) and its live streams."""
    streams = {
        "rrd": {"connect": tuple(args.rerun_connect or ()), "spawn": args.rerun_spawn},
        "mcap": {"foxglove": (args.foxglove_host, args.foxglove_port) if _live(args, "mcap") else None},
    }
    return [{"path": paths.get(kind), **streams[kind]} for kind in _kinds(args)]


def recorder_process(args):
    """The recorder process of ``run`` (``record.process``), forked now, before this process imports numpy and
    the simulator, so that it imports the recorders meanwhile and the run is not held up by writing them; None
    if no recording is asked for."""
    if not _kinds(args):
        return None
    from tether_viz.record.process import RecorderProcess

    return RecorderProcess.early(*(RECORDERS[kind] for kind in _kinds(args)))


def _recording_paths(args, scenario) -> dict:
    """The paths given by --rrd/--mcap (default: under recordings/, named after the scenario) of each kind
    written, created empty if they are not there."""
    from tether_viz.scenario.text import file_stem

    stem = file_stem(scenario.name)
    paths = {kind: Path(getattr(args, kind) or f"recordings/{stem}.{kind}") for kind in _files(args)}
    for path in paths.values():
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(path, "ab"):
                pass
        except OSError as err:
            raise RecorderPathError(f"cannot write the recording {path}: {err.strerror}") from None
    return paths


class RecorderPathError(Exception):
    """A recording path that cannot be written."""


def cmd_check(args) -> int:
    """Evaluate expectations on a recording: 0 all hold, 1 some fail (table), 2 unreadable/bad input."""
    from tether_viz.record import expectations as checks, readback as recording

    exprs = [(e, "") for e in args.expect or []]
    try:
        for f in args.file or []:
            exprs.extend(checks.load_expectations(f))
    except checks.ExpectationError as err:
        print(f"tether-viz check: error: {err}", file=sys.stderr)
        return 2
    if not exprs:
        print("tether-viz check: error: give at least one --expect EXPR or --file EXPECTATIONS.toml", file=sys.stderr)
        return 2
    try:
        rec = recording.load_recording(args.recording, salvage=args.salvage)
    except recording.RecordingError as err:
        print(f"tether-viz check: error: {err}", file=sys.stderr)
        return 2
    if rec.damage:
        print(f"tether-viz check: warning: {rec.damage}", file=sys.stderr)
    if not rec.complete and not args.allow_incomplete:
        print(
            f"tether-viz check: error: {args.recording}: the recording is incomplete (the run never wrote its "
            f"summary: killed or crashed after {len(rec.result.series['t'])} samples); pass --allow-incomplete "
            "to check what it holds",
            file=sys.stderr,
        )
        return 2
    ev = checks.Evaluator(checks.recording_data(rec))
    outcomes = []
    try:
        for expr, note in exprs:
            outcomes.append(ev.evaluate(expr, note))
    except checks.ExpectationError as err:
        print(f"tether-viz check: error: {err}", file=sys.stderr)
        return 2
    failed = [o for o in outcomes if not o.ok]
    if failed:
        print(checks.table(failed))
        print(f"{len(failed)} of {len(outcomes)} expectations failed on {args.recording}")
        return 1
    if not args.quiet:
        print(checks.table(outcomes))
    print(f"all {len(outcomes)} expectations hold on {args.recording}")
    return 0


def cmd_run(args) -> int:
    scenario = _scenario(args.scenario)
    if args.ensemble is not None:
        scenario = scenario.with_values({"run.ensemble": args.ensemble})
    written = _recording_paths(args, scenario)
    sinks = [args.recorders] if args.recorders else []
    if args.recorders:
        args.recorders.make(*_recorder_args(args, written))
    from tether_viz.studies.ensemble import run_ensemble
    from tether_viz.run.report import summary_table, tether_verdict

    gc.freeze()  # what the imports made lives to the end: the collector need not walk it again
    result = run_ensemble(scenario, sinks, progress=not args.quiet, workers=args.workers)  # member 0 here, the rest
    for path in written.values():
        print(f"tether-viz: wrote {path}", file=sys.stderr)
    if args.json:
        ensemble = {"ensemble": result.ensemble} if result.ensemble is not None else {}
        print(json.dumps({**result.summary.to_json(), **ensemble}, indent=2))
    else:
        print(summary_table(result.summary, result.ensemble))
    verdict = tether_verdict(result.summary)
    if verdict:
        print(f"tether-viz: {verdict}", file=sys.stderr if args.json else sys.stdout)
    if result.stop_reason == "interrupted":
        return 130
    return 3 if result.stop_reason == "integrator failure" else 0


def cmd_study(args) -> int:
    from tether_viz.studies.folder_lock import FolderBusy
    from tether_viz.studies.executor import ExecutorError, SchedulerLost
    from tether_viz.run.report import number_text
    from tether_viz.scenario.text import file_stem
    from tether_viz.studies.sweep import CASE_LOG, StudyError, load_study, run_study
    from tether_viz.studies.tables import whole_lines

    study = load_study(args.study)
    out = Path(args.out or Path("recordings") / "studies" / file_stem(study.name))
    where = f"the Dask cluster at {args.scheduler}" if args.scheduler else f"{args.workers or 'all'} cores"
    print(f"tether-viz: {len(study.cases)} cases and their untethered twins on {where} -> {out}", file=sys.stderr)
    try:
        rows = run_study(
            study, out, workers=args.workers, progress=not args.quiet, scheduler=args.scheduler, resume=args.resume
        )
    except (KeyboardInterrupt, OSError, SchedulerLost) as err:
        if isinstance(err, OSError) and not err.filename:
            raise
        kept = f"{len(whole_lines(out / CASE_LOG))} of {len(study.cases)} cases are in {out / CASE_LOG}"
        return _stopped("study", err, kept)
    except (StudyError, ExecutorError, FolderBusy) as err:
        print(f"tether-viz study: error: {err}", file=sys.stderr)
        return 2
    cols = [
        k
        for k in rows[0]
        if k
        in (
            *study.sweep,
            "status",
            "heat_flux_decrease_pct",
            "surface_temperature_decrease_pct",
            "beta_equiv_kg_m2",
            "equivalent_mass_decrease_pct",
            "equivalent_diameter_increase_pct",
            "min_tether_safety_factor",
        )
    ]
    print("  ".join(c.replace("tether.", "") for c in cols))
    for row in rows:  # an ensemble's case: mean ± standard deviation over its members
        print(
            "  ".join(
                number_text(row[c]) + (f" ± {number_text(row[c + '_std'])}" if row.get(c + "_std") is not None else "")
                for c in cols
            )
        )
    print(f"tether-viz: wrote {out / 'table.csv'} and figures", file=sys.stderr)
    return 0 if all(r["status"] == "ok" for r in rows) else 1


def cmd_disperse(args) -> int:
    from tether_viz.studies.folder_lock import FolderBusy
    from tether_viz.studies.dispersion import DispersionError, load_dispersion, run_dispersion
    from tether_viz.studies.executor import ExecutorError, SchedulerLost
    from tether_viz.run.report import number_text
    from tether_viz.scenario.text import file_stem
    from tether_viz.studies.tables import TableError, read_log

    try:
        disp = load_dispersion(args.dispersion)
        out = Path(args.out or Path("recordings") / "dispersions" / file_stem(disp.name))
        where = f"the Dask cluster at {args.scheduler}" if args.scheduler else f"{args.workers or 'all'} cores"
        twins = " and their untethered twins" if disp.twins else ""
        print(f"tether-viz: {disp.samples} samples{twins} (seed {disp.seed}) on {where} -> {out}", file=sys.stderr)
        try:
            run = run_dispersion(
                disp,
                out,
                workers=args.workers,
                scheduler=args.scheduler,
                progress=not args.quiet,
                resume=args.resume,
                parquet=args.parquet,
            )
        except (KeyboardInterrupt, OSError, SchedulerLost) as err:
            if isinstance(err, OSError) and not err.filename:
                raise
            kept = f"{len(read_log(out / 'samples.csv'))} of {disp.samples} samples are in {out / 'samples.csv'}"
            return _stopped("disperse", err, kept)
    except (DispersionError, TableError, ExecutorError, FolderBusy) as err:
        print(f"tether-viz disperse: error: {err}", file=sys.stderr)
        return 2
    if args.resume:
        print(f"tether-viz: ran {run.ran} samples; {disp.samples - run.ran} were already done", file=sys.stderr)
    ok = sum(r["status"] == "ok" for r in run.rows)
    print(f"{ok} of {len(run.rows)} samples ok")
    failed = [r for r in run.rows if r["status"] != "ok"]
    if failed:
        print(f"first failure: sample {failed[0]['sample']}: {failed[0]['status']}")
    print(f"{'output':<40} {'n':>4} {'mean':>12} {'95% CI of the mean':>27} {'std':>11} {'p05':>11} {'p95':>11}")
    for s in run.statistics:
        if s["n"]:
            ci = f"[{number_text(s['mean_ci_low'])}, {number_text(s['mean_ci_high'])}]"
            print(
                f"{s['output']:<40} {s['n']:>4} {number_text(s['mean']):>12} {ci:>27} "
                f"{number_text(s['std']):>11} {number_text(s['p05']):>11} {number_text(s['p95']):>11}"
            )
    top = [d for d in run.sensitivity if d["rank"] == 1 and d["spearman_rho"] == d["spearman_rho"]]
    for d in top:
        print(f"most influential on {d['output']}: {d['input']} (Spearman ρ = {d['spearman_rho']:+.2f})")
    print(f"tether-viz: wrote {out / 'table.csv'}, statistics.csv, sensitivity.csv and figures", file=sys.stderr)
    return 0 if ok == len(run.rows) else 1


def cmd_design(args) -> int:
    from tether_viz.studies.folder_lock import FolderBusy
    from tether_viz.scenario.text import file_stem
    from tether_viz.studies.design import DesignError, load_design, run_design
    from tether_viz.studies.executor import ExecutorError, SchedulerLost

    try:
        design = load_design(args.design)
        out = Path(args.out or Path("recordings") / "designs" / file_stem(design.name))
        where = f"the Dask cluster at {args.dask}" if args.dask else f"{args.workers or 'all'} cores"
        print(
            f"tether-viz: design search {design.name}: {design.trials} trials ({design.sampler}, seed {design.seed}) "
            f"on {where} -> {out}",
            file=sys.stderr,
        )
        try:
            run = run_design(
                design, out, workers=args.workers, scheduler=args.dask, progress=not args.quiet, resume=args.resume
            )
        except (KeyboardInterrupt, OSError, SchedulerLost) as err:
            if isinstance(err, OSError) and not err.filename:
                raise
            return _stopped("design", err, f"the finished trials are in {out / 'study.journal'}", "the budget")
    except (DesignError, ExecutorError, FolderBusy) as err:
        print(f"tether-viz design: error: {err}", file=sys.stderr)
        return 2
    ok = [r for r in run.rows if r["status"] == "ok"]
    print(f"{len(ok)} of {len(run.rows)} trials ok ({run.ran} run now); {len(run.front)} on the front")
    names = [v.key for v in design.variables] + [m for m, _ in design.objectives]
    print(" | ".join(["trial", *names]))
    for r in run.front:
        print(" | ".join([str(r["trial"]), *(_cell(r.get(k)) for k in names)]))
    print(f"tether-viz: wrote {out / 'trials.csv'}, pareto.csv, front.png and front/*.toml", file=sys.stderr)
    return 0


def _stopped(command: str, err: BaseException, kept: str, rest: str = "the rest") -> int:
    """Report a study, dispersion or design search stopped partway (Ctrl+C, a file it could not write, a lost Dask
    scheduler), what it ``kept`` and how to complete ``rest``; its exit code: 130 interrupted, else 1."""
    if isinstance(err, KeyboardInterrupt):
        what, how = "tether-viz: interrupted", "run again with --resume"
    elif isinstance(err, OSError):
        what, how = (
            f"tether-viz: could not write {err.filename}: {err.strerror}",
            "free some space and run again with --resume",
        )
    else:
        what, how = f"tether-viz {command}: error: {err}", "run again with --resume (here, or on another cluster)"
    print(f"{what}; {kept}; {how} to complete {rest}", file=sys.stderr)
    return 130 if isinstance(err, KeyboardInterrupt) else 1


def _cell(value) -> str:
    """A table cell: numbers to 4 significant digits."""
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _view_result(path: str, quiet: bool, salvage: bool = False):
    """The Result to show: a recording loaded as is (``salvage``: the part before any damage, what was dropped
    said on stderr), or a scenario (.toml) simulated first (with progress)."""
    p = Path(path)
    if p.suffix.lower() == ".toml":
        from tether_viz.scenario.case import load_scenario
        from tether_viz.run.simulation import simulate

        from tether_viz.run.progress import ProgressBar

        return simulate(load_scenario(p), sinks=[ProgressBar(enabled=not quiet)])
    if not p.exists():
        raise _ViewInputError(f"{path}: no such file")
    if p.is_dir() or p.suffix.lower() not in (".mcap", ".rrd"):
        raise _ViewInputError(f"{path}: expected a recording (.mcap or .rrd) or a scenario (.toml)")
    try:
        from tether_viz.record.readback import load_recording
    except ImportError as err:
        raise _ViewInputError(
            f"cannot read recordings: tether_viz.record.readback.load is not available ({err})"
        ) from None
    from tether_viz.record.readback import RecordingError

    try:
        rec = load_recording(p, salvage=salvage)
    except RecordingError as err:
        raise _ViewInputError(str(err)) from None
    except (OSError, ValueError, KeyError) as err:
        raise _ViewInputError(f"{path}: cannot read the recording: {err}") from None
    if rec.damage:
        print(f"tether-viz: warning: {rec.damage}", file=sys.stderr)
    if not len(rec.result.t):
        raise _ViewInputError(f"{path}: the recording holds no samples to show")
    return rec.result


class _ViewInputError(Exception):
    """A recording or scenario the viewer cannot show."""


def cmd_view(args) -> int:
    from tether_viz.view.scene import FramesError, build_frames
    from tether_viz.view.viser_app import LOOPBACK, ViewerError, serve

    if args.host not in LOOPBACK and not args.allow_remote:
        print(
            f"tether-viz view: error: refusing to listen on {args.host} (not loopback); pass --allow-remote to "
            "expose the viewer on the network",
            file=sys.stderr,
        )
        return 2
    try:
        frames = build_frames(_view_result(args.input, args.quiet, args.salvage))
        app = serve(
            frames,
            host=args.host,
            port=args.port,
            mode=args.camera,
            scale=args.tether_scale,
            allow_remote=args.allow_remote,
        )
    except (_ViewInputError, FramesError, ViewerError) as err:
        print(f"tether-viz view: error: {err}", file=sys.stderr)
        return 2
    host = f"[{args.host}]" if ":" in args.host else args.host
    print(f"tether-viz: viewer at http://{host}:{app.server.get_port()}/  (Ctrl+C to stop)", flush=True)
    from tether_viz.view.viser_app import wait_forever

    wait_forever(app)  # Ctrl+C or SIGTERM stops the server
    return 0


def cmd_export(args) -> int:
    from tether_viz.view.export import export_html
    from tether_viz.view.scene import FramesError, build_frames
    from tether_viz.view.viser_app import ViewerError

    if not args.html and not args.viser and not args.czml:
        print(
            "tether-viz export: error: give --html OUT.html, --viser OUT.viser and/or --czml OUT.czml", file=sys.stderr
        )
        return 2
    try:
        result = _view_result(args.input, args.quiet, args.salvage)
        if args.czml:
            from tether_viz.view.czml import write_czml

            write_czml(result, args.czml)
        if args.html:
            export_html(
                build_frames(result),
                args.html,
                viser_path=args.viser,
                mode=args.camera,
                scale=args.tether_scale,
                duration_s=args.duration,
            )
        elif args.viser:
            from tether_viz.view.export import record, write_viser

            write_viser(
                record(build_frames(result), mode=args.camera, scale=args.tether_scale, duration_s=args.duration),
                args.viser,
            )
    except (_ViewInputError, FramesError, ViewerError) as err:
        print(f"tether-viz export: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a full disk: exit 1, from _call as for every command; a folder not writable: bad input
        from tether_viz.record.process import NO_ROOM

        if err.errno in NO_ROOM and err.filename:
            raise
        print(f"tether-viz export: error: cannot write {err.filename or 'the output'}: {err.strerror}", file=sys.stderr)
        return 2
    for out in (args.html, args.viser, args.czml):
        if out:
            print(f"tether-viz: wrote {out}", file=sys.stderr)
    return 0


def cmd_keys(args) -> int:
    if args.summary:
        from tether_viz.run.summary import keys_table

        print(keys_table())
        return 0
    from tether_viz.scenario.keys import materials_table, reference_table

    print(reference_table())
    print()
    print(materials_table())
    return 0
