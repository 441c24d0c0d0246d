"""``windmill plot RESULT.npz --kind … -o OUT.png``: plots of saved result files.

    windmill plot RESULT.npz [--kind KIND] -o OUT.png [--output NAME ...] [--model MODEL
                  [--set PATH=VALUE ...]] [--body NAME] [--grid EO] [--speed-unit U]
                  [--length-unit U] [--dpi N]

The result is read with :func:`windmill_fe.results.load_result` (any type ``.save`` wrote) and
drawn by :func:`windmill_fe.viz.plots.plot`. ``--kind``: envelope | campbell | orbit | spectrum
| waterfall | compass | depth | frf | modes | response | time | multipliers | poincare | auto
(default: the natural plot of the result type). ``compass`` (force phasors of a PeriodicSolution, seed
Figs 4.11–4.16) and ``depth`` (contact penetration) need the model the result was computed
with (``--model``). A kind that does not fit the result type, an unknown output or a missing
model is a usage error (exit code 2, message on stderr naming what fits).
"""
from __future__ import annotations

from pathlib import Path

from windmill_fe.cli.common import (UsageError, check_output_file, check_same_model, float_in,
                                    inconsistent_result, load_system, read_result)
from windmill_fe.errors import ModelError
from windmill_fe.io.atomic import save_figure

__all__ = ["add_commands", "cmd_plot", "cmd_plot_study", "KINDS", "PlotUsageError"]

KINDS = ("auto", "envelope", "campbell", "orbit", "spectrum", "waterfall", "compass", "depth",
         "frf", "modes", "response", "time", "multipliers", "poincare", "study")


class PlotUsageError(UsageError):
    """A plot request that does not fit the result (exit code 2 like a bad model), its message
    without the "invalid model" heading."""

    def __init__(self, message: str):
        super().__init__(f"plot: {message}")


def _problem(args, result=None):
    from windmill_fe.problem.nonlinear import NonlinearProblem
    model, system = load_system(args.model, args.set)
    if result is not None:
        check_same_model(result, model, args.result, getattr(args, "force", False))
    return NonlinearProblem(system)


def cmd_plot(args):
    from windmill_fe.viz import plots
    check_output_file(args.out, "-o/--out", image=True)
    path = Path(args.result)
    if args.kind == "study" or path.is_dir():  # a study folder (windmill study)
        return cmd_plot_study(args)
    try:
        result = read_result(path)
    except UsageError as exc:
        raise PlotUsageError(str(exc)) from None
    kw = {}
    kind = args.kind
    try:
        fits = plots.kinds_for(result)
    except ValueError as exc:
        raise PlotUsageError(f"{path}: {exc}") from None
    if kind != "auto" and kind not in fits:
        raise PlotUsageError(f"{path}: plot kind {kind!r} does not fit a {type(result).__name__} "
                         f"result (fits: {', '.join(fits)})")
    problem = None
    if kind in ("compass", "depth"):
        if not args.model:
            raise PlotUsageError(f"--kind {kind} needs the model the result was computed with "
                             f"(--model MODEL)")
        problem = _problem(args, result)
        if kind == "compass" and args.body:
            kw["body"] = args.body
    if args.speed_unit:
        kw["speed_unit"] = args.speed_unit
    if args.length_unit:
        kw["length_unit"] = args.length_unit
    if args.grid is not None:
        if kind != "spectrum":
            raise PlotUsageError("--grid applies to --kind spectrum only")
        kw["grid"] = float(args.grid)
    output = None
    if args.output_name:
        output = args.output_name[0] if len(args.output_name) == 1 else list(args.output_name)
    try:
        fig = plots.plot(result, kind, output=output, problem=problem, **kw)
    except (TypeError, AttributeError) as exc:
        if "unexpected keyword" in str(exc):  # e.g. --length-unit for a Campbell diagram
            raise PlotUsageError(f"{path}: an option does not apply to this plot ({exc})") from None
        raise PlotUsageError(inconsistent_result(path, exc)) from None
    except IndexError as exc:
        raise PlotUsageError(inconsistent_result(path, exc)) from None
    except (ValueError, KeyError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        raise PlotUsageError(f"{path}: {msg}") from None
    out = Path(args.out)
    save_figure(fig, out, dpi=args.dpi)
    print(f"{kind if kind != 'auto' else fits[0] + ' (auto)'} plot of the "
          f"{type(result).__name__} {path} written to {out}")


def cmd_plot_study(args) -> None:
    """``windmill plot DIR --kind study [--output VALUE [X [Y]]] -o OUT.png``: the table of the
    study folder (windmill_fe.studies.table) drawn by windmill_fe.viz.plots_study."""
    from windmill_fe.studies.table import study_table
    from windmill_fe.viz.plots_study import plot_study
    path = Path(args.result)
    value = args.output_name[0] if args.output_name else None
    xy = list(args.output_name[1:3]) if args.output_name and len(args.output_name) > 1 else []
    try:
        fig = plot_study(study_table(path), value, x=xy[0] if xy else None,
                         y=xy[1] if len(xy) > 1 else None)
    except ModelError as exc:
        raise PlotUsageError(f"{path}: not a study folder ({exc.problems[0].message})") from None
    except ValueError as exc:
        raise PlotUsageError(f"{path}: {exc}") from None
    out = Path(args.out)
    if out.parent and not out.parent.exists():
        raise PlotUsageError(f"{out}: the folder {out.parent} does not exist")
    save_figure(fig, out, dpi=args.dpi)
    print(f"study plot of {path} written to {out}")


def add_commands(subparsers) -> None:
    """Add the ``plot`` sub-command."""
    sp = subparsers.add_parser("plot", help="plot a saved result file (.npz) to an image")
    sp.add_argument("result", help="result file written by .save / --output (.npz)")
    sp.add_argument("--kind", default="auto", choices=KINDS,
                    help="plot kind (default: auto, the natural plot of the result type)")
    sp.add_argument("-o", "--out", required=True, help="image file to write (.png, .pdf, .svg)")
    sp.add_argument("--output", dest="output_name", action="append", metavar="NAME",
                    help="named output to plot (repeatable; default all)")
    sp.add_argument("--model", help="model of the result (needed by compass and depth)")
    sp.add_argument("--set", action="append", metavar="PATH=VALUE",
                    help="override a YAML value of --model, e.g. elements[3].mu=0.2")
    sp.add_argument("--body", help="compass: forces of one body (default: the sums view)")
    sp.add_argument("--grid", type=float_in(0.0, 1000.0, lo_open=True), help="spectrum: grid spacing in engine orders "
                    "(default 1; 0.5 for a ½ EO grid)")
    sp.add_argument("--speed-unit", choices=("rad/s", "rpm", "Hz"), help="speed axis unit")
    sp.add_argument("--length-unit", choices=("m", "mm", "um"), help="displacement unit")
    sp.add_argument("--dpi", type=float_in(10.0, 1200.0), default=120.0,
                    help="image resolution (default 120; 10-1200)")
    sp.add_argument("--force", action="store_true",
                    help="use --model even if the result records another model's hash")
    sp.set_defaults(func=cmd_plot)


def main(argv=None) -> int:  # pragma: no cover - thin wrapper
    """Standalone entry point: ``windmill plot`` with the arguments ``argv``."""
    from windmill_fe.cli.dispatch import standalone
    return standalone(add_commands, ["plot", *(argv or [])], __doc__.split("\n")[0])


if __name__ == "__main__":  # pragma: no cover
    import sys
    sys.exit(main(sys.argv[1:]))
