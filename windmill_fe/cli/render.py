"""``windmill render|animate|export``: off-screen 3D rendering and ParaView export (issue 6).

    windmill render MODEL --mode K -o FILE.png [--speed S] [--set PATH=VALUE] [--size WxH]
    windmill animate RESULT.npz -o FILE.gif|FILE.mp4 [--model MODEL] [--mode K] [--frames N]
    windmill export RESULT.npz|MODEL -o FILE.vtu|FILE.xdmf [--model MODEL]

Mode numbers are 1-based on the command line. Result files (``Result.save``) do not carry their
model: ``animate`` and ``export`` of a result need ``--model``; a result that records another
model's hash than ``--model`` (with its ``--set`` overrides) is refused unless ``--force``.
Output files are checked (folder exists and is writable, suffix) before anything is computed.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from windmill_fe.cli.common import (UsageError, check_output_file, check_same_model, float_in,
                                    inconsistent_result, int_in, load_system, parse_speed,
                                    read_result, speed_arg)
from windmill_fe.errors import ModelError, Problem
from windmill_fe.jobs import run_outputs  # noqa: F401 - the renders of `windmill run`, kept here


def _size(text: str) -> tuple[int, int]:
    import argparse
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a window size: {text!r} (expected WxH, e.g. "
                                         "640x480)") from None
    if w < 16 or h < 16:
        raise argparse.ArgumentTypeError(f"window size {text!r} is smaller than 16x16")
    if w > MAX_PIXELS or h > MAX_PIXELS:
        raise argparse.ArgumentTypeError(f"window size {text!r} is larger than "
                                         f"{MAX_PIXELS}x{MAX_PIXELS}")
    return w, h


#: largest window side [pixels] of a render or animation
MAX_PIXELS = 8192


def add_commands(subparsers) -> None:
    """Add the ``render``, ``animate`` and ``export`` sub-commands."""
    sp = subparsers.add_parser("render", help="off-screen 3D render of a mode shape (PNG)")
    sp.add_argument("model", help="YAML model file, or the name of a shipped model")
    sp.add_argument("--set", action="append", metavar="PATH=VALUE",
                    help="override a YAML value by its path, e.g. elements[2].k=1e7")
    sp.add_argument("--mode", type=int_in(1, 10_000), default=1, help="mode number (1-based)")
    sp.add_argument("--speed", type=speed_arg, default="0",
                    help="speed of the modal analysis (rad/s, '3000rpm', '50Hz'; default 0)")
    sp.add_argument("-o", "--output", required=True, help="PNG file")
    sp.add_argument("--size", type=_size, default=(800, 600), help="WxH pixels (800x600)")
    sp.add_argument("--scale", type=float_in(0.0, 1e6, lo_open=True),
                    help="displacement scale [m per unit shape]")
    sp.add_argument("--view", default="iso", choices=("iso", "side", "top", "axial",
                                                       "axial_oblique"))
    sp.set_defaults(func=cmd_render)

    sp = subparsers.add_parser("animate", help="animate a result file (modes: one period; "
                               "time history / periodic solution: the contact) to GIF or MP4")
    sp.add_argument("result", help="result file written by Result.save (.npz)")
    sp.add_argument("-o", "--output", required=True, action="append",
                    help="GIF or MP4 file (repeatable: both from one set of frames)")
    sp.add_argument("--model", help="the model the result was computed on (required: result "
                    "files do not carry their model)")
    sp.add_argument("--set", action="append", metavar="PATH=VALUE",
                    help="override a YAML value of --model")
    sp.add_argument("--mode", type=int_in(1, 10_000), default=1,
                    help="mode number (Modes results)")
    sp.add_argument("--frames", type=int_in(1, 10_000), default=None,
                    help="number of frames (default: 24 for a mode, 48 for a response)")
    sp.add_argument("--fps", type=float_in(0.0, 240.0, lo_open=True), default=12.0,
                    help="frames per second (12)")
    sp.add_argument("--size", type=_size, default=(480, 480), help="WxH pixels (480x480)")
    sp.add_argument("--magnification", type=float_in(0.0, 1e9, lo_open=True),
                    help="factor on displacements and clearances (responses; default: auto)")
    sp.add_argument("--scale", type=float_in(0.0, 1e6, lo_open=True),
                    help="displacement scale of a mode shape")
    sp.add_argument("--force", action="store_true",
                    help="use --model even if the result records another model's hash")
    sp.add_argument("--view", default=None, choices=("iso", "side", "top", "axial",
                                                       "axial_oblique"))
    sp.set_defaults(func=cmd_animate)

    sp = subparsers.add_parser("export", help="export a model, mode shapes or a response time "
                               "series to VTU / XDMF (ParaView)")
    sp.add_argument("source", help="result file (.npz) or YAML model / shipped model name")
    sp.add_argument("-o", "--output", required=True, help=".vtu or .xdmf file")
    sp.add_argument("--model", help="the model of a result file")
    sp.add_argument("--set", action="append", metavar="PATH=VALUE",
                    help="override a YAML value of the model")
    sp.add_argument("--force", action="store_true",
                    help="use --model even if the result records another model's hash")
    sp.set_defaults(func=cmd_export)


# ----------------------------------------------------------------------------- helpers

def _load_result(path):
    return read_result(path)


def _need_model(args, result):
    path = args.result if hasattr(args, "result") else args.source
    if not args.model:
        raise ModelError([Problem(
            f"{type(result).__name__} results do not carry their model: give the model it was "
            f"computed on with --model MODEL", file=str(path))])
    model, system = load_system(args.model, args.set)
    check_same_model(result, model, path, getattr(args, "force", False))
    return model, system


def _suffix_check(path, allowed, what):
    ext = Path(path).suffix.lower()
    if ext not in allowed:
        raise ModelError([Problem(f"{what} must end in {' or '.join(allowed)}; found "
                                  f"{ext or 'no extension'}", file=str(path))])
    check_output_file(path, f"{what} (-o)")


# ----------------------------------------------------------------------------- commands

def cmd_render(args):
    from windmill_fe.linear import modal
    from windmill_fe.viz.render import render_mode
    _suffix_check(args.output, (".png",), "the render output")
    model, system = load_system(args.model, args.set)
    speed = parse_speed(args.speed)
    modes = modal(system, speed=speed, n_modes=max(args.mode, 6))
    if args.mode > modes.n_modes:
        raise ModelError([model.problem("elements", f"--mode {args.mode}: the model has only "
                                        f"{modes.n_modes} modes")])
    render_mode(modes, args.mode - 1, model=model, system=system, scale=args.scale,
                window_size=args.size, view=args.view, filename=args.output)
    k = args.mode - 1
    print(f"mode {args.mode}: {modes.frequency_hz[k]:.5g} Hz, {modes.whirl[k]} whirl at "
          f"{speed:.4g} rad/s -> {args.output}")


def _forged_contents_are_bad_input(cmd):
    """A TypeError / IndexError while animating or exporting a loaded result means its arrays do
    not fit its type (a forged or corrupted file): a UsageError naming the file (exit 2)."""
    import functools

    @functools.wraps(cmd)
    def run(args):
        try:
            return cmd(args)
        except (TypeError, IndexError) as exc:
            src = getattr(args, "result", None) or getattr(args, "source", None)
            if src is None or Path(str(src)).suffix.lower() != ".npz":
                raise
            raise UsageError(inconsistent_result(src, exc)) from None
    return run


@_forged_contents_are_bad_input
def cmd_animate(args):
    from windmill_fe.results import Modes
    from windmill_fe.viz.render import animate_contact, animate_mode
    for o in args.output:
        _suffix_check(o, (".gif", ".mp4"), "the animation output")
    result = _load_result(args.result)
    model, system = _need_model(args, result)
    if isinstance(result, Modes):
        if args.mode > result.n_modes:
            raise ModelError([Problem(f"--mode {args.mode}: the result holds "
                                      f"{result.n_modes} modes", file=str(args.result))])
        paths = animate_mode(result, args.mode - 1, model=model, system=system,
                             filename=args.output, n_frames=args.frames or 24, fps=args.fps,
                             scale=args.scale, window_size=args.size, view=args.view or "iso")
    elif hasattr(result, "q") and hasattr(result, "t"):
        _check_rows(result, system, args.result)
        paths = animate_contact(result, model=model, system=system, filename=args.output,
                                magnification=args.magnification,
                                n_frames=args.frames or min(48, len(result.t)), fps=args.fps,
                                window_size=args.size, view=args.view or "axial_oblique")
    else:
        raise ModelError([Problem(f"cannot animate a {type(result).__name__} result (expected "
                                  "Modes, TimeHistory or PeriodicSolution)",
                                  file=str(args.result))])
    print("written: " + ", ".join(str(p) for p in paths))


def _check_rows(result, system, path):
    """The result's DOFs must exist in the given model's system."""
    labels = getattr(result, "dof_labels", None)
    known = set(system.dofs)
    if labels is not None:
        missing = [tuple(x) for x in labels if tuple(x) not in known]
        if missing:
            raise ModelError([Problem(f"the result's DOFs do not belong to this --model "
                                      f"({len(missing)} unknown, e.g. node {missing[0][0]} "
                                      f"{missing[0][1]})", file=str(path))])
    elif np.asarray(result.q).shape[0] != system.n:
        raise ModelError([Problem(f"the result has {np.asarray(result.q).shape[0]} DOF rows, "
                                  f"the --model's system {system.n}", file=str(path))])


@_forged_contents_are_bad_input
def cmd_export(args):
    from windmill_fe.results import Modes
    from windmill_fe.viz.export import export_model, export_modes, export_response
    check_output_file(args.output, "-o/--output")
    src = Path(args.source)
    if src.suffix.lower() == ".npz":
        result = _load_result(src)
        args.result = src
        model, system = _need_model(args, result)
        if isinstance(result, Modes):
            _suffix_check(args.output, (".vtu", ".xdmf"), "the export output")
            path = export_modes(result, model, args.output)
            what = f"{result.n_modes} mode shapes"
        elif hasattr(result, "q") and hasattr(result, "t"):
            _suffix_check(args.output, (".xdmf",), "a response time series export")
            _check_rows(result, system, src)
            path = export_response(result, model, args.output, system=system)
            what = f"time series of {len(result.t)} samples"
        else:
            raise ModelError([Problem(f"cannot export a {type(result).__name__} result "
                                      "(expected Modes, TimeHistory or PeriodicSolution)",
                                      file=str(src))])
    else:
        _suffix_check(args.output, (".vtu", ".xdmf"), "the export output")
        model, _ = load_system(args.source, args.set)
        path = export_model(model, args.output)
        what = f"model {model.name} ({len(model.nodes)} nodes)"
    print(f"{what} -> {path}")
