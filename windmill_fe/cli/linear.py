"""The linear sub-commands of ``windmill``: ``modal``, ``campbell``, ``response`` (the
linear unbalance response) and ``types`` (the registered element types; ``--markdown``: the
README's reference tables, :func:`element_reference_markdown`).

    windmill modal MODEL [--speed S ...] [--modes N] [--set PATH=VALUE ...] [--json]
    windmill campbell MODEL [--speeds A:B:N] [--modes N] [--orders EO ...] [--plot FILE] [--json]
    windmill response MODEL [--speeds A:B:N] [--outputs NAME ...] [--plot FILE] [--json]
    windmill types [--markdown]

Speeds take units ('3000rpm', '50Hz'; rad/s by default); the default speeds are those of
``windmill run`` (:func:`windmill_fe.jobs.default_speeds`).
"""
from __future__ import annotations

import numpy as np

from windmill_fe.cli.common import (UsageError, arg_speeds, check_output_file, emit, float_in,
                                    int_in, load_system, model_command, speeds_arg)
from windmill_fe.io.atomic import save_figure
from windmill_fe.jobs import critical_speed_rows, default_speeds

__all__ = ["add_commands", "add_types_command", "cmd_modal", "cmd_campbell", "cmd_response", "cmd_types",
           "element_reference_markdown", "N_MODES"]

#: argparse type of --modes of the linear commands (and of ``run``)
N_MODES = int_in(1, 10_000, "a number of modes")


def _mode_rows(modes):
    return [{"frequency_hz": float(f), "damping_ratio": float(z), "log_dec": float(d),
             "whirl": str(w)}
            for f, z, d, w in zip(modes.frequency_hz, modes.damping_ratio, modes.log_dec,
                                  modes.whirl)]


# ----------------------------------------------------------------------------- commands

def cmd_modal(args):
    from windmill_fe.linear import modal
    from windmill_fe.progress import Progress
    model, system = load_system(args.model, args.set)
    speeds = arg_speeds(args.speed, "--speed") or [model.reference_speed]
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
    emit(args, payload, lines)


def cmd_campbell(args):
    from windmill_fe.linear import campbell
    from windmill_fe.progress import Progress
    check_output_file(args.plot, "--plot", image=True)
    model, system = load_system(args.model, args.set)
    speeds = arg_speeds(args.speeds, "--speeds") or default_speeds(model)
    with Progress(f"campbell ({len(speeds)} speeds)", heartbeat=True):
        camp = campbell(system, speeds, n_modes=args.modes, engine_orders=tuple(args.orders))
    payload = {"model": model.name, "speeds_rad_s": [float(s) for s in camp.speeds],
               "modes": [[{"frequency_hz": float(camp.frequencies[i, k]),
                           "damping_ratio": float(camp.damping_ratios[i, k]),
                           "log_dec": float(camp.log_decs[i, k]),
                           "whirl": str(camp.whirl[i][k])}
                          for k in range(camp.frequencies.shape[1])]
                         for i in range(len(camp.speeds))],
               "critical_speeds": critical_speed_rows(camp)}
    lines = [f"model {model.name}: Campbell over {len(camp.speeds)} speeds, "
             f"{camp.frequencies.shape[1]} modes", "critical speeds:"]
    for c in payload["critical_speeds"]:
        lines.append(f"  mode {c['mode'] + 1}  {c['engine_order']:g}x  {c['speed_rpm']:10.1f} rpm  "
                     f"({c['frequency_hz']:.4g} Hz, {c['whirl']})")
    if args.plot:
        save_figure(camp.plot(), args.plot, dpi=120)
        lines.append(f"plot written to {args.plot}")
    emit(args, payload, lines)


def cmd_response(args):
    from windmill_fe.linear import unbalance_response
    from windmill_fe.progress import Progress
    check_output_file(args.plot, "--plot", image=True)
    model, system = load_system(args.model, args.set)
    if not system.unbalances:
        raise UsageError(f"response: model {model.name} ({model.source}) has no unbalance, so "
                         "nothing excites a linear unbalance response (add an unbalance to the "
                         "model, e.g. with --set, or use `windmill modal` / `campbell`)")
    speeds = arg_speeds(args.speeds, "--speeds") or default_speeds(model)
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
    emit(args, payload, lines)


#: the package of the element types windmill_fe ships (the README documents these)
BUILTIN_ELEMENTS_PACKAGE = "windmill_fe_elements"


def element_reference_markdown(builtin_only: bool = False) -> str:
    """The element-type section of the YAML reference, generated from the registered schemas:
    every installed type, or with ``builtin_only`` those of the package's own
    :data:`BUILTIN_ELEMENTS_PACKAGE` (the README's tables; plugins document themselves)."""
    from windmill_fe import registry
    from windmill_fe.element import COMMON_FIELDS
    out = ["Common keys of every element: " + ", ".join(f"`{k}` ({f.doc})"
                                                         for k, f in COMMON_FIELDS.items()) + "."]
    for name in registry.installed():
        cls = registry.get(name)
        if builtin_only and cls.__module__.split(".")[0] != BUILTIN_ELEMENTS_PACKAGE:
            continue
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
        print(element_reference_markdown(builtin_only=args.builtin), end="")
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

def add_commands(subparsers) -> None:
    """Add the ``modal``, ``campbell`` and ``response`` sub-commands."""
    sp = model_command(subparsers, "modal", "damped natural frequencies, damping and whirl at "
                       "given speeds")
    sp.add_argument("--speed", action="append", type=speeds_arg,
                    help="speed (rad/s, or '3000rpm', '50Hz'; repeatable or start:stop:n)")
    sp.add_argument("--modes", type=N_MODES, default=6, help="number of modes (default 6)")
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.set_defaults(func=cmd_modal)

    sp = model_command(subparsers, "campbell", "Campbell diagram with MAC tracking and critical "
                       "speeds")
    sp.add_argument("--speeds", action="append", type=speeds_arg, help="start:stop:n or values")
    sp.add_argument("--modes", type=N_MODES, default=6, help="number of modes (default 6)")
    sp.add_argument("--orders", type=float_in(0.0, 1000.0, lo_open=True, what="an order"),
                    nargs="+", default=[1.0],
                    help="engine orders for critical speeds (default 1)")
    sp.add_argument("--plot", help="write the Campbell plot to this file (its folder must "
                    "exist; the format from the suffix: .png, .pdf, .svg, ...)")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_campbell)

    sp = model_command(subparsers, "response", "linear unbalance response over speed")
    sp.add_argument("--speeds", action="append", type=speeds_arg)
    sp.add_argument("--outputs", nargs="+", help="named outputs (default: all)")
    sp.add_argument("--plot", help="write the response plot to this file")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_response)


def add_types_command(subparsers) -> None:
    """Add the ``types`` sub-command."""
    sp = subparsers.add_parser("types", help="list the registered element types and their keys")
    sp.add_argument("--markdown", action="store_true", help="as the README's reference tables")
    sp.add_argument("--builtin", action="store_true",
                    help="only the element types windmill_fe ships (not those of plugins)")
    sp.set_defaults(func=cmd_types)
