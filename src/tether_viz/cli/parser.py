"""The ``tether-viz`` argument parser: every command, its options and its help."""

import argparse

from tether_viz import __version__
from tether_viz.cli.commands import (
    cmd_check,
    cmd_design,
    cmd_disperse,
    cmd_export,
    cmd_keys,
    cmd_run,
    cmd_study,
    cmd_view,
)
from tether_viz.record import live


CAMERA_MODES = (
    "follow (the capsule at the centre), local_vertical (LVLH: local vertical up, flight direction to "
    "the right) or earth (the whole Earth)"
)

SALVAGE_HELP = "read the part of a truncated or damaged recording before the damage (stderr says what was dropped)"


def _scene_arguments(command: argparse.ArgumentParser, camera: str, default: str, where: str) -> None:
    """--camera and --tether-scale, shared by ``view`` and ``export``."""
    command.add_argument(
        "--camera",
        choices=["follow", "local_vertical", "earth"],
        default="follow",
        help=f"{camera}: {CAMERA_MODES} {default}",
    )
    command.add_argument(
        "--tether-scale",
        type=float,
        default=1.0,
        metavar="S",
        help="draw the tether (and station offset) S times longer, so that it shows at the scale of "
        f"the Earth; labelled in the {where} (default 1: true length)",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tether-viz",
        description="Simulate a capsule re-entering with a momentum-exchange tether as a hypersonic parachute: "
        "swing release from a station, N-link tethered reentry (rigid links, or an elastic line in 3-D "
        "on any orbit), the tether's heating and breaking, heat-shield conduction, US 1976 or NRLMSIS.",
        epilog="Scenario files are TOML; see scenarios/ and the README's scenario reference. "
        "Run 'tether-viz COMMAND --help' for each command's options.",
    )
    parser.add_argument("--version", action="version", version=f"tether-viz {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    run = sub.add_parser(
        "run",
        help="simulate one scenario and print its summary",
        description="Simulate one scenario (swing, release, reentry to the end altitude) and print "
        "the summary. With no SCENARIO, runs the paper's 20 km / 1 mm case.",
    )
    run.add_argument(
        "scenario", nargs="?", metavar="SCENARIO", help="scenario TOML file (default: the paper's 20 km / 1 mm case)"
    )
    run.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    run.add_argument("--rrd", metavar="PATH", help="write the Rerun recording here (default: recordings/NAME.rrd)")
    run.add_argument("--mcap", metavar="PATH", help="write the MCAP recording here (default: recordings/NAME.mcap)")
    run.add_argument("--no-rrd", action="store_true", help="do not write a Rerun recording")
    run.add_argument("--no-mcap", action="store_true", help="do not write an MCAP recording")
    run.add_argument(
        "--ensemble",
        type=int,
        metavar="K",
        help="run K members whose release radii differ by 0..K-1 "
        "ulps (overrides [run] ensemble): the summary gives their spread, --json their mean, std, min, max",
    )
    run.add_argument("--workers", type=int, default=None, help="parallel processes of an ensemble (default: all cores)")
    live.add_arguments(run)
    run.set_defaults(func=cmd_run)

    check = sub.add_parser(
        "check",
        help="check expectations on the values logged in a recording",
        description="Evaluate expectations on a recording (.mcap or .rrd), e.g. "
        "--expect 'max(capsule.surface_temperature_K) < 2300' or "
        "--expect '1e6 < summary.peak_heat_flux_W_m2 < 2e6'. Names: summary.KEY, "
        "capsule.FIELD (/capsule/state), station.FIELD (/station/state); reduce a "
        "series with max, min, final, first or mean. Exit 0 when all hold, 1 when "
        "some fail, 2 for an unreadable or incomplete recording or a bad expectation.",
    )
    check.add_argument("recording", metavar="RECORDING", help=".mcap or .rrd file written by tether-viz run")
    check.add_argument("--expect", action="append", metavar="EXPR", help="an expectation (repeatable)")
    check.add_argument(
        "--file",
        action="append",
        metavar="EXPECTATIONS.toml",
        help="a TOML file of [[expect]] tables with expr (and note) (repeatable)",
    )
    check.add_argument("--salvage", action="store_true", help=SALVAGE_HELP)
    check.add_argument(
        "--allow-incomplete", action="store_true", help="check a recording whose run never finished (no summary)"
    )
    check.add_argument("-q", "--quiet", action="store_true", help="print only the verdict when all hold")
    check.set_defaults(func=cmd_check)

    study = sub.add_parser(
        "study",
        help="sweep scenario keys; each case and its untethered twin; CSV + figures",
        description="Run a parameter study: every combination of the swept values, each with its "
        "untethered twin (same swing, links = 0), in parallel. Each finished case is "
        "appended to DIR/cases.jsonl; --resume runs only the missing ones. Writes table.csv and "
        "PNG figures like the paper's Figs. 5-10 into --out. Exit 1 if a case failed "
        "(it is in the table with its reason).",
    )
    study.add_argument("study", metavar="STUDY", help="study TOML file (e.g. scenarios/studies/paper.toml)")
    study.add_argument("--out", metavar="DIR", help="output folder (default: recordings/studies/NAME)")
    study.add_argument("--workers", type=int, default=None, help="parallel processes (default: all cores)")
    study.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run on this Dask distributed cluster instead of local processes (needs tether_viz[dask])",
    )
    study.add_argument(
        "--resume",
        action="store_true",
        help="complete an interrupted study in --out: run only the cases not yet in cases.jsonl",
    )
    study.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    study.set_defaults(func=cmd_study)

    disperse = sub.add_parser(
        "disperse",
        help="Monte Carlo dispersion over uncertain scenario keys; table, statistics, sensitivity, figures",
        description="Run a dispersion: every sample of the dispersion file's distributions "
        "(reproducible from its seed), each with its untethered twin if the file "
        "asks (twins = true), on local processes or a Dask cluster. Each finished "
        "sample is appended to DIR/samples.csv; --resume runs only the missing "
        "ones. Writes table.csv (inputs and outputs per sample, in sample order), "
        "statistics.csv, sensitivity.csv and PNG figures. Exit 1 if a sample "
        "failed (it is in the table with its reason).",
    )
    disperse.add_argument(
        "dispersion", metavar="DISPERSION", help="dispersion TOML file (e.g. scenarios/dispersions/paper_20km_1mm.toml)"
    )
    disperse.add_argument("--out", metavar="DIR", help="output folder (default: recordings/dispersions/NAME)")
    disperse.add_argument("--workers", type=int, default=None, help="parallel processes (default: all cores)")
    disperse.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run on this Dask distributed cluster instead of local processes (needs tether_viz[dask])",
    )
    disperse.add_argument(
        "--resume",
        action="store_true",
        help="complete an interrupted dispersion in --out: run only the samples not yet in samples.csv",
    )
    disperse.add_argument("--parquet", action="store_true", help="also write table.parquet (needs pyarrow)")
    disperse.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    disperse.set_defaults(func=cmd_disperse)

    design = sub.add_parser(
        "design",
        help="multi-objective design search (Optuna): tether mass against benefit; trials, front, scenarios",
        description="Search tether designs: the design file names a base scenario, variables (choices or "
        "ranges of scenario keys), objectives (e.g. tether_mass_kg, peak_heat_flux_decrease_pct against the "
        "untethered twin), constraints (e.g. attached_at_peak_heating = true) and a budget of trials. "
        "Writes trials.csv (every trial), pareto.csv (the feasible non-dominated designs), front.png and "
        "front/*.toml (scenarios that `tether-viz run` reproduces) into --out. The trials are kept in "
        "DIR/study.journal as they finish: --resume completes an interrupted search without repeating one.",
    )
    design.add_argument("design", metavar="DESIGN", help="design TOML file (e.g. scenarios/designs/paper_capsule.toml)")
    design.add_argument("--out", metavar="DIR", help="output folder (default: recordings/designs/NAME)")
    design.add_argument("--resume", action="store_true", help="complete an interrupted search in --out")
    where = design.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, default=None, help="trials run at once, in local processes (default: all cores)"
    )
    where.add_argument(
        "--dask",
        metavar="tcp://HOST:PORT",
        help="run the trials on this Dask distributed cluster (needs tether_viz[dask])",
    )
    design.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    design.set_defaults(func=cmd_design)

    keys = sub.add_parser(
        "keys",
        help="list every scenario key with its default, unit and allowed values "
        "(--summary: every summary key with its meaning)",
        description="Print the scenario reference: every TOML key, its default and what is "
        "allowed, and the fibres' properties, as Markdown tables. With --summary, the "
        "summary's keys instead (what `run --json`, the recordings and studies give): "
        "each key's group, how `run` prints it and what it means.",
    )
    keys.add_argument("--summary", action="store_true", help="the summary keys and their meanings")
    keys.set_defaults(func=cmd_keys)

    view = sub.add_parser(
        "view",
        help="3-D viewer in the browser: scrub the swing, release and reentry",
        description="Open a viser server (http://127.0.0.1:8080/ by default) showing a run in 3-D: "
        "Earth at true scale rotating with time, station, capsule, tether, trails, the "
        "atmosphere's 120 km shell; a time slider, play/pause, speed, jumps to the "
        "events, the current state, plots and the heat-shield temperature profile. "
        "RECORDING|SCENARIO is a recording (.mcap or .rrd, replayed without "
        "re-running) or a scenario (.toml, simulated first). Ctrl+C stops the server.",
    )
    view.add_argument("input", metavar="RECORDING|SCENARIO", help=".mcap/.rrd recording or .toml scenario")
    view.add_argument("--host", default="127.0.0.1", help="address to listen on (default: 127.0.0.1, loopback only)")
    view.add_argument(
        "--port", type=int, default=8080, help="port (default: 8080; 0 picks a free one; a port in use is an error)"
    )
    view.add_argument(
        "--allow-remote",
        action="store_true",
        help="allow a --host that is not loopback (exposes the viewer to the network)",
    )
    _scene_arguments(view, "initial camera mode", "(default: follow; switch in the GUI)", "viewer")
    view.add_argument("--salvage", action="store_true", help=SALVAGE_HELP)
    view.add_argument("-q", "--quiet", action="store_true", help="no progress bar when simulating a scenario")
    view.set_defaults(func=cmd_view)

    export = sub.add_parser(
        "export",
        help="write a self-contained offline HTML replay of a run, or CZML for Cesium",
        description="Write one HTML file (viser's client with the scene recording embedded) that "
        "replays the run in a browser from disk: no Python, no server, no network. "
        "It has a playback bar (play/pause, scrub, speed) and a label at the capsule "
        "with time, phase, altitude, speed, heat flux and surface temperature. "
        "RECORDING|SCENARIO is a recording (.mcap/.rrd) or a scenario (.toml, "
        "simulated first).",
    )
    export.add_argument("input", metavar="RECORDING|SCENARIO", help=".mcap/.rrd recording or .toml scenario")
    export.add_argument("--html", metavar="OUT.html", help="the offline HTML file to write")
    export.add_argument("--viser", metavar="OUT.viser", help="also write the raw viser scene recording")
    export.add_argument(
        "--czml",
        metavar="OUT.czml",
        help="write the run as CZML for Cesium globes (capsule, station and "
        "tether over time, Earth-fixed, coloured by temperature)",
    )
    _scene_arguments(export, "camera mode of the replay", "(default: follow)", "replay")
    export.add_argument("--salvage", action="store_true", help=SALVAGE_HELP)
    export.add_argument(
        "--duration",
        type=float,
        default=60.0,
        metavar="SECONDS",
        help="playback length of the whole run at 1x (default: 60 s)",
    )
    export.add_argument("-q", "--quiet", action="store_true", help="no progress bar when simulating a scenario")
    export.set_defaults(func=cmd_export)
    return parser
