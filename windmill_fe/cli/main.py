"""The ``windmill`` command.

Sub-commands: ``run`` (the main job), ``modal``, ``campbell``, ``response``, ``check``, ``types``,
and the nonlinear ``continue`` and ``search`` (windmill_fe/cli/nonlinear.py).
Every sub-command that reads a model takes ``--set PATH=VALUE`` (repeatable; validated like the
file); analysis commands take ``--json`` for machine-readable output on stdout (stable keys).
Global options (before or after the sub-command): ``--quiet`` silences the progress reports
(windmill_fe.progress), ``--debug`` prints the traceback of a failure.
Arguments are checked before any computation (finite, in range, output locations writable, a
stated memory bound: windmill_fe/cli/common.py). Exit codes: 0 success, 2 bad input (model,
arguments, files), 3 solver failure (ConvergenceError, a branch that stopped before its end,
singular matrices), 130 interrupted (Ctrl-C / SIGTERM; ``continue`` writes the partial branch
first), 1 an unexpected internal error (one line; ``--debug`` for the traceback).
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import sys
import threading
from pathlib import Path

import numpy as np

from windmill_fe.cli.common import (MAX_SPEEDS, UsageError, check_output_dir, check_output_file, float_in,
                       int_in, speeds_arg)
from windmill_fe.errors import ConvergenceError, ModelError
from windmill_fe.io.atomic import save_figure
from windmill_fe.progress import reported

DEFAULT_MODEL = "rig_setup_A"

_SPEED_UNITS = {"rad/s": 1.0, "rpm": 2 * np.pi / 60, "hz": 2 * np.pi}


def parse_speed(text: str) -> float:
    """A speed from the command line: '120', '120 rad/s', '3000rpm', '50 Hz' -> rad/s."""
    s = str(text).strip().lower().replace(" ", "")
    for unit, factor in sorted(_SPEED_UNITS.items(), key=lambda kv: -len(kv[0])):
        if s.endswith(unit):
            value = float(s[: -len(unit)]) * factor
            break
    else:
        value = float(s)
    if not math.isfinite(value):
        raise ValueError(f"speed {text!r} is not finite")
    return value


def parse_speeds(items: list[str] | None) -> list[float] | None:
    """Speeds: a list of values, or 'start:stop:n' (n >= 2 evenly spaced, units allowed on
    both); a malformed item is a ValueError (not a silent fallback)."""
    if not items:
        return None
    out: list[float] = []
    for it in items:
        if ":" in it:
            a, b, n = it.split(":")
            if int(n) < 2:
                raise ValueError(f"{it!r}: start:stop:n needs n >= 2 (got {n})")
            out.extend(np.linspace(parse_speed(a), parse_speed(b), int(n)).tolist())
        else:
            out.append(parse_speed(it))
    if len(out) > MAX_SPEEDS:
        raise ValueError(f"{len(out)} speeds: more than {MAX_SPEEDS}")
    return out


#: argparse type of speeds (a value with units, or start:stop:n): windmill_fe.cli.common
_speed_arg = speeds_arg


# ----------------------------------------------------------------------------- helpers

def _load(args):
    from windmill_fe import io
    from windmill_fe.system.assembly import assemble
    model = io.load_model(args.model, overrides=args.set or None)
    return model, assemble(model)


def _arg_speeds(items, option):
    """parse_speeds of a command's speed options (each item already checked by argparse; the
    total count is checked here) — a UsageError naming the option."""
    try:
        return parse_speeds(items)
    except ValueError as exc:
        raise UsageError(f"{option}: {exc}") from None


def _default_speeds(model, n=41):
    if model.speed_range is not None:
        return np.linspace(model.speed_range[0], model.speed_range[1], n).tolist()
    top = model.reference_speed * 2 if model.reference_speed > 0 else 1000.0
    return np.linspace(0.0, top, n).tolist()


def _mode_rows(modes):
    return [{"frequency_hz": float(f), "damping_ratio": float(z), "log_dec": float(d),
             "whirl": str(w)}
            for f, z, d, w in zip(modes.frequency_hz, modes.damping_ratio, modes.log_dec,
                                  modes.whirl)]


def _critical_rows(camp):
    return [{k: (float(v) if isinstance(v, (float, np.floating)) else
                 int(v) if isinstance(v, (int, np.integer)) else v) for k, v in c.items()}
            for c in camp.critical_speeds]


def _strict_json(value):
    """``value`` with every non-finite float (a Campbell mode absent at a speed, an undefined
    ratio) as None, so that ``--json`` output is strict JSON (null, never NaN / Infinity)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict_json(v) for v in value]
    return value


def _emit(args, payload, text_lines):
    if args.json:
        json.dump(_strict_json(payload), sys.stdout, indent=1, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print("\n".join(text_lines))


# ----------------------------------------------------------------------------- commands

def cmd_modal(args):
    from windmill_fe.linear import modal
    from windmill_fe.progress import Progress
    model, system = _load(args)
    speeds = _arg_speeds(args.speed, "--speed") or [model.reference_speed]
    bar = Progress("modal", total=len(speeds), unit="speeds done")
    per_speed = []
    for s in speeds:
        per_speed.append(modal(system, speed=s, n_modes=args.modes))
        bar.advance()
    bar.close()
    payload = {"model": model.name, "speeds_rad_s": speeds,
               "modes": [_mode_rows(m) for m in per_speed]}
    lines = [f"model {model.name}: {system.n} DOFs"]
    for s, m in zip(speeds, per_speed):
        lines.append(f"\nspeed {s:.4g} rad/s ({s * 30 / np.pi:.1f} rpm)")
        lines.append("  mode  frequency [Hz]  damping ratio   log dec  whirl")
        for i, r in enumerate(_mode_rows(m), 1):
            lines.append(f"  {i:4d}  {r['frequency_hz']:14.5g}  {r['damping_ratio']:13.4g}  "
                         f"{r['log_dec']:8.4g}  {r['whirl']}")
    _emit(args, payload, lines)


def cmd_campbell(args):
    from windmill_fe.linear import campbell
    from windmill_fe.progress import Progress
    check_output_file(args.plot, "--plot", image=True)
    model, system = _load(args)
    speeds = _arg_speeds(args.speeds, "--speeds") or _default_speeds(model)
    with Progress(f"campbell ({len(speeds)} speeds)", heartbeat=True):
        camp = campbell(system, speeds, n_modes=args.modes, engine_orders=tuple(args.orders))
    payload = {"model": model.name, "speeds_rad_s": [float(s) for s in camp.speeds],
               "modes": [[{"frequency_hz": float(camp.frequencies[i, k]),
                           "damping_ratio": float(camp.damping_ratios[i, k]),
                           "log_dec": float(camp.log_decs[i, k]),
                           "whirl": str(camp.whirl[i][k])}
                          for k in range(camp.frequencies.shape[1])]
                         for i in range(len(camp.speeds))],
               "critical_speeds": _critical_rows(camp)}
    lines = [f"model {model.name}: Campbell over {len(camp.speeds)} speeds, "
             f"{camp.frequencies.shape[1]} modes", "critical speeds:"]
    for c in payload["critical_speeds"]:
        lines.append(f"  mode {c['mode'] + 1}  {c['engine_order']:g}x  {c['speed_rpm']:10.1f} rpm  "
                     f"({c['frequency_hz']:.4g} Hz, {c['whirl']})")
    if args.plot:
        save_figure(camp.plot(), args.plot, dpi=120)
        lines.append(f"plot written to {args.plot}")
    _emit(args, payload, lines)


def cmd_response(args):
    from windmill_fe.linear import unbalance_response
    from windmill_fe.progress import Progress
    check_output_file(args.plot, "--plot", image=True)
    model, system = _load(args)
    if not system.unbalances:
        raise UsageError(f"response: model {model.name} ({model.source}) has no unbalance, so "
                         "nothing excites a linear unbalance response (add an unbalance to the "
                         "model, e.g. with --set, or use `windmill modal` / `campbell`)")
    speeds = _arg_speeds(args.speeds, "--speeds") or _default_speeds(model)
    try:
        with Progress(f"response ({len(speeds)} speeds)", heartbeat=True):
            resp = unbalance_response(system, speeds, outputs=args.outputs or None)
    except ValueError as exc:  # the outputs (and speeds) are checked before any solve
        raise UsageError(f"response --outputs: {exc}") from None
    payload = {"model": model.name, "speeds_rad_s": [float(s) for s in resp.speeds],
               "outputs": {}}
    lines = [f"model {model.name}: unbalance response over {len(resp.speeds)} speeds"]
    for name in resp.output_names:
        amp = np.asarray(resp.amplitude(name))
        payload["outputs"][name] = {
            "amplitude_m": amp.tolist(),
            "phase_deg": np.degrees(np.asarray(resp.phase(name))).tolist()}
        k = int(np.argmax(amp))
        lines.append(f"  {name}: peak {amp[k]:.4g} m at {resp.speeds[k]:.4g} rad/s")
    if args.plot:
        save_figure(resp.plot(), args.plot, dpi=120)
        lines.append(f"plot written to {args.plot}")
    _emit(args, payload, lines)


def cmd_run(args):
    """The main job: model summary, natural frequencies, critical speeds, Campbell and
    unbalance plots (and result files) into the output folder. Every file is written
    atomically and ``manifest.json`` last (windmill_fe/io/runfolder.py): an old folder's
    manifest and outputs are removed first, an interrupted run is marked "interrupted"."""
    from windmill_fe.io.atomic import save_figure, write_text
    from windmill_fe.io.runfolder import RunFolder
    from windmill_fe.linear import campbell, modal, unbalance_response
    check_output_dir(args.output, "-o/--output")
    model, system = _load(args)
    out = Path(args.output)
    speeds = _default_speeds(model)
    settings = {"modes": args.modes, "overrides": list(args.set or []),
                "speeds_rad_s": {"start": speeds[0], "stop": speeds[-1], "n": len(speeds)},
                "engine_orders": [1.0, 0.5]}
    with RunFolder(out, model, settings):
        lines = [f"windmill_fe run: model {model.name} ({model.source})",
                 f"  {len(model.nodes)} nodes, {len(model.elements)} elements, {system.n} DOFs, "
                 f"spools: {', '.join(f'{s.name} (x{s.speed_ratio:g})' for s in model.spools.values()) or 'none'}"]
        modes0 = modal(system, speed=0.0, n_modes=args.modes)
        lines.append("  natural frequencies at standstill [Hz]: "
                     + ", ".join(f"{f:.4g}" for f in modes0.frequency_hz))
        modes0.save(out / "modes_0.npz", model=model)
        camp = campbell(system, speeds, n_modes=args.modes, engine_orders=(1.0, 0.5))
        camp.save(out / "campbell.npz", model=model)
        save_figure(camp.plot(), out / "campbell.png", dpi=120)
        lines.append("  critical speeds:")
        for c in _critical_rows(camp):
            lines.append(f"    mode {c['mode'] + 1}  {c['engine_order']:g}x  {c['speed_rpm']:.1f} rpm "
                         f"({c['speed_rad_s']:.4g} rad/s, {c['whirl']})")
        if system.unbalances:
            resp = unbalance_response(system, np.linspace(speeds[0], speeds[-1], 201))
            resp.save(out / "unbalance.npz", model=model)
            save_figure(resp.plot(), out / "unbalance.png", dpi=120)
            for name in resp.output_names:
                amp = np.asarray(resp.amplitude(name))
                k = int(np.argmax(amp))
                lines.append(f"  unbalance response {name}: peak {amp[k]:.4g} m at "
                             f"{resp.speeds[k] * 30 / np.pi:.1f} rpm" if amp[k] > 0 else
                             f"  unbalance response {name}: not excited (no linear coupling to the "
                             "unbalance)")
        from windmill_fe.cli.render import run_outputs  # mode-shape renders and a contact animation
        lines += run_outputs(model, system, modes0, out)
        write_text(out / "summary.txt", "\n".join(lines) + "\n")
    lines.append(f"  results in {out}/: summary.txt, campbell.png, unbalance.png, *.npz, "
                 "manifest.json")
    print("\n".join(lines))


def cmd_check(args):
    from windmill_fe.system.assembly import free_dof_problems
    model, system = _load(args)
    free = free_dof_problems(model, system)
    if free:
        raise ModelError(free)
    print(f"{model.source}: ok — {len(model.nodes)} nodes, {len(model.elements)} elements, "
          f"{system.n} DOFs")


def element_reference_markdown() -> str:
    """The element-type section of the YAML reference, generated from the registered schemas."""
    from windmill_fe import registry
    from windmill_fe.element import COMMON_FIELDS
    out = ["Common keys of every element: " + ", ".join(f"`{k}` ({f.doc})"
                                                         for k, f in COMMON_FIELDS.items()) + "."]
    for name in registry.installed():
        cls = registry.get(name)
        out += ["", f"**`{name}`** — {cls.summary}", "", "| key | kind | default | meaning |",
                "|---|---|---|---|"]
        for key, f in cls.fields.items():
            default = "required" if f.required else ("" if f.default is None else f"`{f.default}`")
            kind = f.kind + (f" ({f.unit})" if f.unit else "")
            out.append(f"| `{key}` | {kind} | {default} | {f.doc} |")
    return "\n".join(out) + "\n"


def cmd_types(args):
    from windmill_fe import registry
    from windmill_fe.element import COMMON_FIELDS
    if args.markdown:
        print(element_reference_markdown(), end="")
        return
    for name in registry.available():
        cls = registry.get(name)
        print(f"{name}: {cls.summary}")
        for key, f in cls.fields.items():
            req = "required" if f.required else f"default {f.default!r}" if f.default is not None \
                else "optional"
            print(f"    {key:18s} {f.kind:9s} {req:18s} {f.doc}")
    print("common keys: " + ", ".join(COMMON_FIELDS))


# ----------------------------------------------------------------------------- parser

#: argparse type of --modes of the linear commands
_N_MODES = int_in(1, 10_000, "a number of modes")


def _global_options(parser, default) -> None:
    """--quiet and --debug, accepted before and after the sub-command."""
    parser.add_argument("--quiet", action="store_true", default=default,
                        help="no progress reports on stderr (also WINDMILL_QUIET=1)")
    parser.add_argument("--debug", action="store_true", default=default,
                        help="print the traceback of a failure")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="windmill", description=__doc__.split("\n")[0],
        epilog="exit codes: 0 success, 2 bad input (model, arguments, files), 3 solver failure "
        "(incl. a branch that stopped early), 130 interrupted, 1 internal error")
    _global_options(p, False)
    sub = p.add_subparsers(dest="command", required=True)
    from windmill_fe.cli import nonlinear as cli_nonlinear
    from windmill_fe.cli import plot as cli_plot
    from windmill_fe.cli import render as cli_render
    from windmill_fe.cli import update as cli_update
    cli_nonlinear.add_commands(sub)  # continue, search (the nonlinear solvers)
    cli_plot.add_commands(sub)       # plot (result files → PNG)
    cli_render.add_commands(sub)     # render, animate, export (off-screen 3D, ParaView)
    cli_update.add_commands(sub)     # update (FE model updating against measured FRFs)
    from windmill_fe.cli import study as cli_study
    cli_study.add_commands(sub)      # study (parameter studies on Dask)
    from windmill_fe.cli import simulate as cli_simulate; cli_simulate.add_commands(sub)  # noqa: E702

    def model_cmd(name, help_, default=None):
        sp = sub.add_parser(name, help=help_)
        if default is None:
            sp.add_argument("model", help="YAML model file, or the name of a shipped model")
        else:
            sp.add_argument("model", nargs="?", default=default,
                            help=f"YAML model file or shipped model name (default: {default})")
        sp.add_argument("--set", action="append", metavar="PATH=VALUE",
                        help="override a YAML value by its path, e.g. elements[2].k=1e7")
        return sp

    sp = model_cmd("modal", "damped natural frequencies, damping and whirl at given speeds")
    sp.add_argument("--speed", action="append", type=_speed_arg,
                    help="speed (rad/s, or '3000rpm', '50Hz'; repeatable or start:stop:n)")
    sp.add_argument("--modes", type=_N_MODES, default=6, help="number of modes (default 6)")
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.set_defaults(func=cmd_modal)

    sp = model_cmd("campbell", "Campbell diagram with MAC tracking and critical speeds")
    sp.add_argument("--speeds", action="append", type=_speed_arg, help="start:stop:n or values")
    sp.add_argument("--modes", type=_N_MODES, default=6, help="number of modes (default 6)")
    sp.add_argument("--orders", type=float_in(0.0, 1000.0, lo_open=True, what="an order"),
                    nargs="+", default=[1.0],
                    help="engine orders for critical speeds (default 1)")
    sp.add_argument("--plot", help="write the Campbell plot to this file (its folder must "
                    "exist; the format from the suffix: .png, .pdf, .svg, ...)")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_campbell)

    sp = model_cmd("response", "linear unbalance response over speed")
    sp.add_argument("--speeds", action="append", type=_speed_arg)
    sp.add_argument("--outputs", nargs="+", help="named outputs (default: all)")
    sp.add_argument("--plot", help="write the response plot to this file")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_response)

    sp = model_cmd("run", "the main job: summary, frequencies, critical speeds, plots",
                   default=DEFAULT_MODEL)
    sp.add_argument("-o", "--output", default="windmill_out", help="output folder")
    sp.add_argument("--modes", type=_N_MODES, default=6, help="number of modes (default 6)")
    sp.set_defaults(func=reported("run", cmd_run))  # a heartbeat progress report

    sp = model_cmd("check", "validate a model and report every problem")
    sp.set_defaults(func=cmd_check)

    sp = sub.add_parser("types", help="list the registered element types and their keys")
    sp.add_argument("--markdown", action="store_true", help="as the README's reference tables")
    sp.set_defaults(func=cmd_types)
    for name in ("search",):  # heartbeat progress reports of commands defined elsewhere
        sp = sub.choices[name]
        sp.set_defaults(func=reported(name, sp.get_default("func")))
    for sp in sub.choices.values():
        _global_options(sp, argparse.SUPPRESS)
    return p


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


def main(argv=None) -> int:
    """Run the ``windmill`` command; returns the exit code (0 success, 2 bad input, 3 solver
    failure, 130 interrupted, 1 internal error). argparse refuses malformed arguments with
    SystemExit(2)."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    args = build_parser().parse_args(argv)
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


if __name__ == "__main__":
    sys.exit(main())
