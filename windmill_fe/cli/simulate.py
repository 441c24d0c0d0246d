"""``windmill simulate MODEL --speed S --revolutions N [--method M] [--json]``: time marching of
a model's nonlinear problem with any registered method — native (``Radau``, ``LSODA``,
``DOP853``, ``generalized_alpha``, ``rk4``, ...) or a plugin integrator such as Exudyn's
(``exudyn-rk44``, ``exudyn-dopri5``, ``exudyn-genalpha``; ``pip install -e ".[exudyn]"``).

At constant speed S, or a run-up / run-down from S to ``--to S2`` over the N revolutions
(Ω² = S² + 2 Ω̇ (φ − φ0): constant Ω̇ = (S2² − S²) / (4π N)), from the linear steady state at S.
``--modes N`` integrates in N modal coordinates. Prints per output the amplitude of the last
revolution (text) or, with ``--json``: ``model``, ``method``, ``success``, ``message``,
``envelope`` {output: {speed_rad_s: [...], amplitude: [...]}} (one entry per complete
revolution: its mean speed and max radial amplitude), ``final_state`` {t, dofs [[node, dof]],
q, v}, ``statistics`` {nfev, njev, nlu, n_steps, wall_time_s}. ``-o FILE.npz`` saves the
TimeHistory. Exit codes: 0 success, 2 bad input (model, arguments, a method that does not
apply, a backend not installed), 3 solver failure (the partial history is still written with
``-o``), 130 interrupted.
"""
from __future__ import annotations

import math

from windmill_fe.cli.common import (UsageError, check_output_file, emit, float_in, int_in,
                                    parse_speed, save_result, speed_arg)

__all__ = ["add_commands", "cmd_simulate"]


def _method_names():
    from windmill_fe.solvers import methods
    from windmill_fe.solvers.time import FIXED_STEP_METHODS, IVP_METHODS
    return list(IVP_METHODS + FIXED_STEP_METHODS), methods.integrator_names()


def cmd_simulate(args):
    from windmill_fe import io
    from windmill_fe.element import is_nonlinear
    from windmill_fe.problem.nonlinear import NonlinearProblem, SpeedLaw
    from windmill_fe.system.assembly import assemble

    native, plugins = _method_names()
    if args.method not in native + plugins:
        raise UsageError(f"--method {args.method}: unknown; native: {', '.join(native)}; "
                         f"plugins: {', '.join(plugins) or 'none installed'}")
    out = check_output_file(args.output, "-o", (".npz",)) if args.output else None
    model = io.load_model(args.model, overrides=args.set or None)
    if not any(is_nonlinear(e) for e in model.elements):
        raise UsageError(f"simulate: model {model.name} has no nonlinear element (use `windmill "
                         "response` for its linear unbalance response)")
    speed, n_rev = parse_speed(args.speed), float(args.revolutions)
    to = None if args.to is None else parse_speed(args.to)
    if speed == 0:
        raise UsageError("--speed: the shaft must turn (revolutions count shaft turns)")
    if to is None:
        law = SpeedLaw.constant(speed)
    else:
        if to == 0 or math.copysign(1, to) != math.copysign(1, speed):
            raise UsageError("--to: a run-up / run-down keeps the sense of rotation (nonzero, "
                             "same sign as --speed)")
        law = SpeedLaw.ramp(speed, (to ** 2 - speed ** 2) / (4 * math.pi * n_rev *
                                                                 math.copysign(1, speed)))
    problem = NonlinearProblem(assemble(model), speed=law)
    kw = dict(n_revolutions=n_rev, speed_law=law, dofs="outputs", store_velocity=True,
              samples_per_rev=args.samples_per_rev, reduced=args.modes)
    for key in ("rtol", "atol", "steps_per_rev"):
        if getattr(args, key) is not None:
            kw[key] = getattr(args, key)
    try:
        from windmill_fe.solvers.time import integrate  # native, or a plugin's by its name
        th = integrate(problem, None, "linear", method=args.method, **kw)
    except (ValueError, ImportError, TypeError) as exc:   # refused before any step: bad input
        raise UsageError(f"simulate --method {args.method}: {exc}") from None
    if out is not None:
        save_result(th, out, model)
    env = {name: {"speed_rad_s": th.env_speed.tolist(),
                  "amplitude": th.env_amplitude[i].tolist()}
           for i, name in enumerate(th.env_names)}
    final = {"t": float(th.t[-1]) if th.t.size else None,
             "dofs": [list(d) for d in th.dof_labels],
             "q": th.q[:, -1].tolist() if th.t.size else [],
             "v": th.v[:, -1].tolist() if th.t.size and th.v is not None else []}
    stats = {"nfev": th.nfev, "njev": th.njev, "nlu": th.nlu, "n_steps": th.n_steps,
             "wall_time_s": th.wall_time}
    payload = {"model": model.name, "method": th.method, "reduction": th.reduction,
               "success": th.success, "message": th.message, "envelope": env,
               "final_state": final, "statistics": stats}
    lines = [f"model {model.name}: {th.method}, {th.reduction} coordinates, "
             f"{n_rev:g} revolutions from {speed:.6g} rad/s"
             + (f" to {to:.6g} rad/s" if to is not None else ""),
             f"{'ok' if th.success else 'FAILED'}: {th.message}",
             f"evaluations {th.nfev}, Jacobians {th.njev}, steps {th.n_steps}, "
             f"{th.wall_time:.3g} s"]
    for name in th.env_names:
        a = th.envelope(name)[1]
        if a.size:
            lines.append(f"  {name}: amplitude of the last revolution {a[-1]:.6g}")
    emit(args, payload, lines)
    return 0 if th.success else 3


def add_commands(subparsers) -> None:
    """Add the ``simulate`` sub-command to an argparse sub-parser set."""
    sp = subparsers.add_parser(
        "simulate", help="time marching (native or plugin integrators such as Exudyn)",
        epilog="exit codes: 0 success, 2 bad input, 3 solver failure, 130 interrupted")
    sp.add_argument("model", help="YAML model file, or the name of a shipped model")
    sp.add_argument("--set", action="append", metavar="PATH=VALUE",
                    help="override a YAML value by its path, e.g. elements[3].mu=0.2")
    sp.add_argument("--speed", required=True, type=speed_arg,
                    help="(start) speed: rad/s, or '3000rpm', '50Hz'")
    sp.add_argument("--to", type=speed_arg, default=None,
                    help="end speed of a run-up / run-down over the revolutions (constant Ω̇)")
    sp.add_argument("--revolutions", required=True, type=float_in(0.0, 1e7, lo_open=True),
                    help="shaft revolutions to simulate")
    sp.add_argument("--method", default="LSODA",
                    help="Radau, BDF, LSODA (default), RK45, RK23, DOP853, newmark, "
                    "generalized_alpha, rk4, or a plugin's (exudyn-rk44, exudyn-dopri5, "
                    "exudyn-genalpha)")
    sp.add_argument("--modes", type=int_in(1, 100_000), default=None, metavar="N",
                    help="integrate in N modal coordinates (default: physical)")
    sp.add_argument("--steps-per-rev", type=int_in(4, 10_000_000), default=None,
                    help="fixed-step methods: steps per revolution (default 128)")
    sp.add_argument("--samples-per-rev", type=int_in(2, 1_000_000), default=64,
                    help="output samples per revolution (default 64)")
    sp.add_argument("--rtol", type=float_in(0.0, 1.0, lo_open=True), default=None)
    sp.add_argument("--atol", type=float_in(0.0, lo_open=True), default=None)
    sp.add_argument("-o", "--output", metavar="FILE.npz", help="save the TimeHistory")
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.set_defaults(func=cmd_simulate)
