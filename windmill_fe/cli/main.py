"""The ``windmill`` command.

This module: the parser, the global options, the exit codes and the dispatch.
Sub-commands: ``run`` (the main job, windmill_fe/cli/run.py → windmill_fe.jobs.run_job),
``check``, the linear ``modal``, ``campbell``, ``response``, ``types`` (windmill_fe/cli/linear.py),
the nonlinear ``continue`` and ``search`` (windmill_fe/cli/nonlinear.py), ``plot``, ``render``,
``animate``, ``export``, ``update`` and ``study`` (their modules in windmill_fe/cli/).
Every sub-command that reads a model takes ``--set PATH=VALUE`` (repeatable; validated like the
file); analysis commands take ``--json`` for machine-readable output on stdout (stable keys).
Global options (before or after the sub-command): ``--quiet`` silences the progress reports
(windmill_fe.progress), ``--debug`` prints the traceback of a failure.
Arguments are checked before any computation (finite, in range, output locations writable, a
stated memory bound: windmill_fe/cli/common.py). Exit codes: 0 success, 2 bad input (model,
arguments, files), 3 solver failure (ConvergenceError, a branch that stopped before its end,
singular matrices), 130 interrupted (Ctrl-C / SIGTERM; ``continue`` writes the partial branch
first), 1 an unexpected internal error (one line; ``--debug`` for the traceback).

The sub-command modules never import this one (they share windmill_fe/cli/common.py).
"""
from __future__ import annotations

import argparse
import os
import sys

from windmill_fe.cli import linear as cli_linear
from windmill_fe.cli import nonlinear as cli_nonlinear
from windmill_fe.cli import plot as cli_plot
from windmill_fe.cli import render as cli_render
from windmill_fe.cli import run as cli_run
from windmill_fe.cli import simulate as cli_simulate
from windmill_fe.cli import study as cli_study
from windmill_fe.cli import update as cli_update
# public names of this module before the sub-commands had their own (kept importable from here)
from windmill_fe.cli.common import parse_speed, parse_speeds  # noqa: F401
from windmill_fe.cli.dispatch import EPILOG, execute, finish_parser, global_options
from windmill_fe.cli.linear import (cmd_campbell, cmd_modal, cmd_response,  # noqa: F401
                                    cmd_types, element_reference_markdown)
from windmill_fe.cli.run import DEFAULT_MODEL, cmd_check, cmd_run  # noqa: F401

__all__ = ["main", "build_parser", "parse_speed", "parse_speeds", "element_reference_markdown",
           "DEFAULT_MODEL"]


# ----------------------------------------------------------------------------- parser

def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="windmill", description=__doc__.split("\n")[0], epilog=EPILOG)
    global_options(p, False)
    sub = p.add_subparsers(dest="command", required=True)
    cli_nonlinear.add_commands(sub)  # continue, search (the nonlinear solvers)
    cli_plot.add_commands(sub)       # plot (result files → PNG)
    cli_render.add_commands(sub)     # render, animate, export (off-screen 3D, ParaView)
    cli_update.add_commands(sub)     # update (FE model updating against measured FRFs)
    cli_study.add_commands(sub)      # study (parameter studies on Dask)
    cli_linear.add_commands(sub)     # modal, campbell, response
    cli_run.add_commands(sub)        # run (the main job), check
    cli_linear.add_types_command(sub)  # types (the registered element types)
    cli_simulate.add_commands(sub)   # simulate (time marching, native or a plugin backend)
    finish_parser(sub)               # --quiet, --debug after the sub-command too
    return p


def main(argv=None) -> int:
    """Run the ``windmill`` command; returns the exit code (0 success, 2 bad input, 3 solver
    failure, 130 interrupted, 1 internal error; windmill_fe/cli/dispatch.py). argparse refuses
    malformed arguments with SystemExit(2)."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    return execute(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
