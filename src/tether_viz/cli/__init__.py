"""The ``tether-viz`` command line: parse, load, run, print. No physics here (commands: ``cli.commands``;
the options: ``cli.parser``)."""

import os
import sys
import warnings

from tether_viz.cli.commands import RecorderPathError, cmd_run, recorder_process
from tether_viz.cli.parser import build_parser
from tether_viz.cli.terminal import inert_output
from tether_viz.record import live


def main(argv=None) -> int:
    with inert_output():  # what it echoes (paths, keys, names) cannot drive the terminal
        return _main(argv)


def _main(argv) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    error = live.options_error(args) if args.func is cmd_run else ""
    if error:
        print(f"tether-viz run: error: {error}", file=sys.stderr)
        return 2
    args.recorders = recorder_process(args) if args.func is cmd_run else None
    try:
        return _call(args)
    finally:
        if args.recorders:
            args.recorders.close()  # the run did not go ahead: the recorder process ends (simulate closed it)


def _call(args) -> int:
    """The command's exit code, with its errors printed."""
    from tether_viz.record.process import RecorderError  # after parsing: `--help` needs none of the package
    from tether_viz.scenario.case import ScenarioError

    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            return args.func(args)
    except RecorderPathError as err:
        print(f"tether-viz: error: {err}", file=sys.stderr)
        return 2
    except RecorderError as err:
        print(f"tether-viz: error: writing a recording failed:\n{err}", file=sys.stderr)
        return 1
    except ScenarioError as err:
        print(f"tether-viz: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tether-viz: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout went away (`| head`): say nothing more (Python's docs, signal)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as err:  # a file the command could not write (a full disk); the writers name it
        if not err.filename:
            raise
        print(f"tether-viz: could not write {err.filename}: {err.strerror}", file=sys.stderr)
        return 1


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """Warnings meant for the user (a damaged log's rows dropped) as one line; others as Python shows them."""
    from tether_viz.studies.tables import DamagedLogWarning

    if issubclass(category, DamagedLogWarning):
        print(f"tether-viz: warning: {message}", file=sys.stderr)
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))
