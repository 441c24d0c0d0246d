"""How a parsed ``windmill`` command runs: the global options ``--quiet`` / ``--debug``, SIGINT /
SIGTERM as KeyboardInterrupt, and the exit-code contract (0 success, 2 bad input, 3 solver
failure, 130 interrupted, 1 internal error: one line, ``--debug`` for the traceback).

:func:`execute` is what ``windmill`` (windmill_fe/cli/main.py) and the standalone entry points
of the sub-command modules (:func:`standalone`) run; no sub-command module imports the main
parser.
"""
from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading

import numpy as np

from windmill_fe.errors import ConvergenceError, ModelError

__all__ = ["global_options", "finish_parser", "execute", "standalone", "EPILOG"]

#: the exit codes, as the parsers' epilog
EPILOG = ("exit codes: 0 success, 2 bad input (model, arguments, files), 3 solver failure "
          "(incl. a branch that stopped early), 130 interrupted, 1 internal error")


def global_options(parser, default) -> None:
    """--quiet and --debug, accepted before and after the sub-command (``default``
    argparse.SUPPRESS on the sub-command parsers)."""
    parser.add_argument("--quiet", action="store_true", default=default,
                        help="no progress reports on stderr (also WINDMILL_QUIET=1)")
    parser.add_argument("--debug", action="store_true", default=default,
                        help="print the traceback of a failure")


def finish_parser(subparsers) -> None:
    """The global options on every sub-command parser."""
    for sp in subparsers.choices.values():
        global_options(sp, argparse.SUPPRESS)


def standalone(add_commands, argv=None, description=None) -> int:
    """Run the sub-commands ``add_commands`` adds as a command of their own (same arguments,
    global options and exit codes as under ``windmill``)."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    p = argparse.ArgumentParser(prog="windmill", description=description, epilog=EPILOG)
    global_options(p, False)
    sub = p.add_subparsers(dest="command", required=True)
    add_commands(sub)
    finish_parser(sub)
    return execute(p.parse_args(argv))


@contextlib.contextmanager
def _interrupts():
    """SIGINT and SIGTERM raise KeyboardInterrupt while a command runs (the main thread only;
    the previous handlers are restored)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)
    old = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            old[sig] = signal.signal(sig, handler)
        except (ValueError, OSError):  # pragma: no cover - not settable here
            pass
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def _fail(code: int, message: str, debug: bool) -> int:
    if debug:
        import traceback
        traceback.print_exc()
    print(f"windmill: {message}", file=sys.stderr)
    return code


def _singular(exc) -> bool:
    return isinstance(exc, np.linalg.LinAlgError) or (
        isinstance(exc, RuntimeError) and "singular" in str(exc).lower())


def execute(args) -> int:
    """Run the parsed command ``args.func(args)``; returns the exit code (0 success, 2 bad
    input, 3 solver failure, 130 interrupted, 1 internal error)."""
    debug = bool(getattr(args, "debug", False))
    from windmill_fe import progress
    was_quiet = progress.is_quiet()
    progress.set_quiet(bool(getattr(args, "quiet", False)) or was_quiet)
    try:
        with _interrupts():
            try:
                return int(args.func(args) or 0)
            except KeyboardInterrupt as exc:
                why = f" ({exc})" if str(exc) else ""
                return _fail(130, f"interrupted{why}", debug)
            except ModelError as exc:
                return _fail(2, str(exc), debug)
            except ConvergenceError as exc:
                return _fail(3, f"solver failed: {exc}", debug)
            except MemoryError:
                return _fail(3, f"{args.command}: out of memory (use a smaller problem: fewer "
                             "harmonics, modes, segments or speeds)", debug)
            except Exception as exc:  # noqa: BLE001 - the last-resort handler
                if _singular(exc):
                    return _fail(3, f"solver failed in {args.command}: singular matrix "
                                 f"({exc})", debug)
                if isinstance(exc, OSError) and exc.filename is not None:
                    return _fail(2, f"{exc.filename}: {exc.strerror or exc}", debug)
                return _fail(1, f"internal error in {args.command}: {type(exc).__name__}: "
                             f"{exc} (run with --debug for the traceback)", debug)
    finally:
        progress.set_quiet(was_quiet)


