"""The nonlinear sub-commands of ``windmill``: ``continue`` and ``search``.

``windmill_fe.cli.main`` wires them in with :func:`add_commands`; ``python -m windmill_fe.cli.nonlinear``
runs them standalone (same arguments, same exit codes: 0 success, 2 bad model or arguments,
3 solver failure — for ``continue`` also a branch that stopped before its end, ``status``
'ds_min' / 'max_points' / 'failed', after writing the partial branch —, 130 interrupted: the
partial branch is written first, ``status`` 'interrupted').

    windmill continue MODEL --method hbm|shooting --param speed --from A --to B
                      [--harmonics H|auto[:HMIN:HMAX[:TOL]]] [--harmonics-tol TOL]
                      [--subharmonic NU|auto] [--set PATH=VALUE ...] [--json]
    windmill search MODEL --speed S --starts N [--workers P] [-o FILE.npz] [--json]

``continue`` traces the periodic-response branch by pseudo-arclength continuation
(:func:`windmill_fe.solvers.continuation.continue_branch`) with harmonic balance or shooting;
``--param`` is ``speed`` (values with units: '3000rpm', '50Hz', rad/s by default) or
``ELEMENT.KEY`` for a parameter of a nonlinear element (e.g. ``rub.mu``; the speed is then
``--speed`` or the model's reference speed). Shooting runs on a Craig–Bampton reduction of
models with more than SHOOTING_REDUCE_ABOVE_DOFS DOFs (``--modes``). ``--json`` prints
:meth:`Branch.to_dict` plus the model name and ``coordinates``: stable keys ``points``
[{parameter, amplitudes {output: max radial amplitude}, stable, residual_norm, …}] and
``events`` [{kind: fold | branch_point | stability_change, parameter, …}]. With
``--harmonics auto`` (HBM) H is chosen at every point
(:func:`windmill_fe.solvers.adaptive_harmonics.continue_adaptive`: per-point ``H`` and
``truncation_error`` in the JSON, ``H_range``); with ``--subharmonic auto`` the whole picture
from ν = 1 (:func:`windmill_fe.solvers.branch_switching.follow_picture`: the 2ν branches from
every period doubling, …): JSON ``branches[]`` {nu, H_range, points} and ``events[]`` {kind:
fold | period_doubling | neimark_sacker | branch_point, parameter, links}; see
docs/auto-harmonics.md. ``search`` runs
:func:`windmill_fe.solvers.search.multi_start` at one speed (the linear response, the seeds and
N random starts, each with the Newton homotopy of ``continue`` as its fallback; ``--workers P``
processes) and prints the distinct solutions (JSON: ``status``, ``message``, ``solutions``
[{amplitudes, stable, residual_norm, count, found_from, file}]); ``-o FILE.npz`` saves each as a
PeriodicSolution file FILE_i.npz; no converged start is exit 3.
"""
from __future__ import annotations

import argparse
import sys
import warnings

import numpy as np

from windmill_fe.cli.common import (MAX_SPEED, UsageError, check_hbm_size, check_output_file,
                                    check_shooting_size, emit, float_in, harmonics_arg, int_in,
                                    parse_speed, save_result, speed_arg, subharmonic_arg)
from windmill_fe.errors import ModelError
from windmill_fe.io.atomic import save_figure
from windmill_fe.progress import reported
from windmill_fe.solvers.policy import (SHOOTING_DEFAULT_MODES, SHOOTING_REDUCE_ABOVE_DOFS,
                                        continuable_field, element_parameter,
                                        parameter_value_problem, shooting_problem)

__all__ = ["add_commands", "cmd_continue", "cmd_search", "main"]


# ----------------------------------------------------------------------------- helpers

#: argparse type of one speed (finite, within ±MAX_SPEED; units allowed)
_speed_arg = speed_arg


def _value_arg(text):
    """argparse type of --from/--to: a finite number (speeds with units); its range is checked
    against the parameter in cmd_continue."""
    try:
        parse_speed(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(
            f"not a value: {text!r} ({exc}; speeds e.g. 120, '3000 rpm' or '50 Hz')") from None
    return text


#: statuses of a Branch that did not reach its end or left part of the range uncovered
#: (exit code 3; the same as Branch.INCOMPLETE, not imported here to keep start-up light);
#: 'interrupted' is exit 130
INCOMPLETE_STATUSES = ("ds_min", "max_points", "failed", "gap")


def _problem(args):
    from windmill_fe import io
    from windmill_fe.system.assembly import assemble
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.element import is_nonlinear
    model = io.load_model(args.model, overrides=args.set or None)
    if not any(is_nonlinear(e) for e in model.elements):
        raise UsageError(f"{args.command}: model {model.name} ({model.source}) has no nonlinear "
                         "(contact) element: its periodic response is linear (use `windmill "
                         "response`, `modal` or `campbell`)")
    system = assemble(model)
    speed = parse_speed(args.speed) if getattr(args, "speed", None) else model.reference_speed
    return model, NonlinearProblem(system, speed=speed)


def _parameter(args, problem):
    from windmill_fe.solvers.base import Parameter
    p = args.param
    if p == "speed":
        return Parameter.speed()
    if "." not in p:
        raise UsageError(f"--param must be 'speed' or ELEMENT.KEY, got {p!r}")
    name, key = p.split(".", 1)
    try:
        element_parameter(problem, name, key)
    except ValueError as exc:
        raise UsageError(f"--param {p}: {exc}") from None
    return Parameter.element(name, key)


def _value(args, text):
    return parse_speed(text) if args.param == "speed" else float(text)


def _check_range(args, problem, lam0, lam1):
    """--from/--to: different, and inside the parameter's range — |speed| <= MAX_SPEED, an
    element parameter within its schema's bound (positive / nonnegative) and its element's
    cross-checks at both ends (windmill_fe.solvers.policy) — before any solve (a parameter
    leaving its range used to fail mid-branch)."""
    if lam0 == lam1:
        raise UsageError(f"--from {args.start} --to {args.stop}: the start and target values "
                         "are equal (nothing to continue)")
    if args.param == "speed":
        for opt, v, txt in (("--from", lam0, args.start), ("--to", lam1, args.stop)):
            if abs(v) > MAX_SPEED:
                raise UsageError(f"{opt} {txt}: speed {v:.3g} rad/s is beyond {MAX_SPEED:g} "
                                 "rad/s")
            if args.method == "shooting" and not v > 0:
                raise UsageError(f"{opt} {txt}: shooting needs a positive speed (its period "
                                 "is 2πν/Ω)")
        return
    speed = float(problem.speed_law.omega(np.array([0.0]))[0])
    if args.method == "shooting" and not speed > 0:
        raise UsageError(f"--speed {args.speed or speed}: shooting needs a positive speed (its "
                         "period is 2πν/Ω)")
    name, key = args.param.split(".", 1)
    el = element_parameter(problem, name, key)
    try:
        continuable_field(el, key)
    except ValueError as exc:
        raise UsageError(f"--param {args.param}: {exc}") from None
    for opt, v, txt in (("--from", lam0, args.start), ("--to", lam1, args.stop)):
        why = parameter_value_problem(el, key, v)
        if why is not None:
            raise UsageError(f"--param {args.param} {opt} {txt}: {why}")


#: shooting: fewest radau_iia steps per revolution (--steps 0 was silently one step per arc)
MIN_STEPS = 8


def _coordinates(form) -> str:
    """'physical' or the reduced basis a formulation works in (e.g. 'Craig–Bampton (20 modes
    + 4 boundary DOFs)')."""
    reduced = getattr(form.problem, "reduced", None)
    return "physical" if reduced is None else reduced.describe()


def _formulation(args, problem, parameter, speed=None):
    """The HBM or shooting formulation the options ask for; an inconsistent choice (e.g. a
    harmonic set without the unbalance's k = ν) is a ModelError naming the options."""
    auto_h = _auto_harmonics(args)
    nu = 1 if args.subharmonic == "auto" else int(args.subharmonic)
    kw = {} if speed is None else {"speed": speed}
    if (auto_h is not None or args.subharmonic == "auto") and args.method != "hbm":
        raise UsageError("--harmonics auto / --subharmonic auto need --method hbm")
    if args.method == "hbm" and args.modes is not None:
        raise ModelError("--modes applies to --method shooting (HBM condenses the linear part "
                         "onto the contact DOFs exactly)")
    stability = not getattr(args, "no_stability", False)
    try:
        if args.method == "hbm":
            from windmill_fe.solvers.hbm import HarmonicBalance
            if auto_h is not None:
                H = auto_h["h_min"]
                check_hbm_size(problem.n, len(problem.nl_index), 2 * auto_h["h_max"], nu,
                               stability)   # (the error estimate solves with 2 H_max)
            else:
                H = 5 * nu if args.harmonics is None else int(args.harmonics)
                check_hbm_size(problem.n, len(problem.nl_index), H, nu, stability)
            return HarmonicBalance(problem, harmonics=H, nu=nu, parameter=parameter, **kw)
        from windmill_fe.solvers.shooting import Shooting
        problem = shooting_problem(problem, args.modes)
        check_shooting_size(2 * problem.n, int(args.segments), int(args.steps), nu)
        return Shooting(problem, nu=nu, parameter=parameter, method=args.integrator,
                        segments=int(args.segments), steps=int(args.steps),
                        warmup_periods=int(args.warmup), **kw)
    except ValueError as exc:
        opts = ("--harmonics/--subharmonic" if args.method == "hbm" else
                "--subharmonic/--integrator/--segments/--steps/--warmup")
        raise ModelError(f"{opts}: {exc}") from None


def _auto_harmonics(args):
    """The adaptive-H options of ``--harmonics auto[:HMIN:HMAX[:TOL]]`` and
    ``--harmonics-tol`` (defaults: H within [3ν, 41ν], tolerance 1e-3 on the relative orbit
    error), or None for a fixed H."""
    from windmill_fe.solvers.adaptive_harmonics import AUTO_H_MAX, AUTO_H_MIN, AUTO_TOL
    spec = args.harmonics
    tol_opt = getattr(args, "harmonics_tol", None)
    if not isinstance(spec, dict):
        if tol_opt is not None:
            raise UsageError("--harmonics-tol applies to --harmonics auto")
        return None
    nu = 1 if args.subharmonic == "auto" else int(args.subharmonic)
    if spec["tol"] is not None and tol_opt is not None:
        raise UsageError("give the tolerance once: --harmonics auto:HMIN:HMAX:TOL or "
                         "--harmonics-tol")
    return {"h_min": spec["h_min"] or AUTO_H_MIN * nu, "h_max": spec["h_max"] or AUTO_H_MAX * nu,
            "tol": spec["tol"] or tol_opt or AUTO_TOL}


def _amp_text(amps):
    return ", ".join(f"{k} {v:.5g}" for k, v in amps.items())


# ----------------------------------------------------------------------------- commands

def cmd_continue(args):
    from windmill_fe.solvers.continuation import ContinuationWarning
    from windmill_fe.solvers.coverage import cover_range
    check_output_file(args.output, "-o/--output")
    check_output_file(args.plot, "--plot", image=True)
    model, problem = _problem(args)
    par = _parameter(args, problem)
    lam0, lam1 = _value(args, args.start), _value(args, args.stop)
    _check_range(args, problem, lam0, lam1)
    fixed_speed = None if par.kind == "speed" else problem.speed_law.omega(np.array([0.0]))[0]
    form = _formulation(args, problem, par, None if fixed_speed is None else float(fixed_speed))
    kw = {}
    if args.max_points is not None:
        kw["max_points"] = int(args.max_points)
    if args.ds is not None:
        kw["ds"] = float(args.ds)
    if args.ds_max is not None:
        kw["ds_max"] = float(args.ds_max)
    auto_h = _auto_harmonics(args)
    if args.subharmonic == "auto":
        return _continue_picture(args, model, problem, form, lam0, lam1, auto_h, kw)
    with warnings.catch_warnings():  # the CLI reports why a branch ended itself (below)
        warnings.simplefilter("ignore", ContinuationWarning)
        if auto_h is not None:
            from windmill_fe.solvers.adaptive_harmonics import continue_adaptive
            br = continue_adaptive(form, lam0, lam1, stability=not args.no_stability,
                                   **auto_h, **kw)
        else:
            br = cover_range(form, lam0, lam1, stability=not args.no_stability, **kw)
    status = br.status
    if args.output:
        save_result(br, args.output, model)  # with the model's hash (animate/export check it)
    payload = {"model": model.name, "coordinates": _coordinates(form), **br.to_dict()}
    lines = [f"model {model.name}: {br.method} branch in {br.parameter_name} from {lam0:.6g} "
             f"to {lam1:.6g}: {br.n_points} points, status {br.status} ({br.message})",
             f"  {br.n_evaluations} residual/Jacobian evaluations in {br.elapsed:.2f} s"]
    if payload["coordinates"] != "physical":
        lines.append(f"  shooting on a {payload['coordinates']} basis of the "
                     f"{problem.n}-DOF model (--modes)")
    for e in br.events:
        amps = e.get("amplitudes")
        lines.append(f"  {e['kind']:17s} at {br.parameter_name} = {e['parameter']:.8g}"
                     + (f"  ({_amp_text(amps)})" if amps else "")
                     + (f"  {e['detail']}" if e.get("detail") and e["kind"] != "fold" else ""))
    if br.n_points:
        for i in (0, br.n_points - 1):
            d = payload["points"][i]
            st = {True: "stable", False: "unstable", None: "stability not computed"}[d["stable"]]
            lines.append(f"  point {i}: {br.parameter_name} = {d['parameter']:.6g}: "
                         f"{_amp_text(d['amplitudes'])}, {st}, |R| = {d['residual_norm']:.1e}")
    _plot_and_emit(args, br, payload, lines, "branch")
    kept = f" (the partial branch is in {args.output})" if args.output else ""
    if status == "interrupted":
        print(f"windmill: interrupted: {getattr(br, 'message', '')}{kept}", file=sys.stderr)
        return 130
    if status in INCOMPLETE_STATUSES:
        print(f"windmill: the branch did not reach its end (status {status}): "
              f"{getattr(br, 'message', '')}{kept}", file=sys.stderr)
        return 3
    return 0


def _plot_and_emit(args, result, payload, lines, noun):
    """--plot (the result's plot of --plot-output, default its first output), the saved-file
    line, then the text or JSON report."""
    if args.plot:
        out = args.plot_output or (result.output_names[0] if result.output_names else None)
        save_figure(result.plot(out), args.plot, dpi=120)
        lines.append(f"plot written to {args.plot}")
    if args.output:
        lines.append(f"{noun} saved to {args.output}")
    emit(args, payload, lines)


def _continue_picture(args, model, problem, form, lam0, lam1, auto_h, kw):
    """``continue --subharmonic auto``: the picture (every branch and event) as JSON
    ``branches[]`` / ``events[]``; exit 3 when a branch did not reach its end."""
    from windmill_fe.solvers.branch_switching import follow_picture
    if args.no_stability:
        raise UsageError("--subharmonic auto finds the other branches from the stability "
                         "changes: drop --no-stability")
    pic = follow_picture(form, lam0, lam1, adaptive=auto_h, stability=True, **kw)
    if args.output:
        save_result(pic, args.output, model)
    payload = {"model": model.name, "coordinates": _coordinates(form), **pic.to_dict()}
    lines = [f"model {model.name}: {pic.n_branches} branch(es) in {pic.parameter_name} from "
             f"{lam0:.6g} to {lam1:.6g} in {pic.elapsed:.2f} s, status {pic.status}"]
    for b in payload["branches"]:
        p = b["points"]
        span = (f"{min(q['parameter'] for q in p):.6g} .. {max(q['parameter'] for q in p):.6g}"
                if p else "-")
        lines.append(f"  branch {b['index']}: ν = {b['nu']}, H {b['H_range']}, {len(p)} points "
                     f"over {span}, {b['status']} ({b['message']})")
    for e in payload["events"]:
        lines.append(f"  {e['kind']:16s} at {pic.parameter_name} = {e['parameter']:.8g}  "
                     f"branches {e.get('links')}" + (f"  {e['detail']}" if e.get("detail")
                                                    else ""))
        t = e.get("torus")
        if t:
            lines.append(f"    torus: {t['n_points']} tori over {pic.parameter_name} "
                         f"{t['parameter'][0]:.6g} .. {t['parameter'][1]:.6g}, rotation number "
                         f"ω₂/Ω {t['rotation_number'][0]:.6g} .. {t['rotation_number'][1]:.6g}, "
                         f"{t['status']}")
    _plot_and_emit(args, pic, payload, lines, "picture")
    if pic.status == "interrupted":
        return 130
    if pic.status != "complete":
        print(f"windmill: a branch of the picture did not reach its end (status "
              f"{pic.status}): {pic.message}", file=sys.stderr)
        return 3
    return 0


def cmd_search(args):
    """Multi-start search at one speed. Exit 3 (ConvergenceError, after the output) when no
    start converged; on Ctrl-C the solutions found so far are printed and saved, then the
    KeyboardInterrupt goes on (exit 130)."""
    from windmill_fe.errors import ConvergenceError
    from windmill_fe.solvers.base import Parameter
    from windmill_fe.solvers.search import multi_start
    if args.subharmonic == "auto" or isinstance(args.harmonics, dict):
        raise UsageError("search: --harmonics auto / --subharmonic auto apply to `continue` "
                         "only")
    model, problem = _problem(args)
    speed = parse_speed(args.speed)
    form = _formulation(args, problem, Parameter.speed())
    if int(args.workers) < 1:
        raise ModelError(f"--workers must be >= 1, got {args.workers}")
    if int(args.starts) < 0:
        raise ModelError(f"--starts must be >= 0, got {args.starts}")
    executor = None
    if int(args.workers) > 1:
        from concurrent.futures import ProcessPoolExecutor
        executor = ProcessPoolExecutor(int(args.workers))
    sols = None
    try:
        sols = multi_start(form, speed, int(args.starts), seed=args.seed,
                           spread=float(args.spread), executor=executor,
                           stability=not args.no_stability)
    finally:
        if executor is not None:
            if sols is None or sols.status == "interrupted":
                _stop_workers(executor)
            executor.shutdown(wait=True, cancel_futures=True)
    files = sols.save(args.output) if args.output and len(sols) else []
    payload = {"model": model.name, "method": args.method, "coordinates": _coordinates(form),
               **sols.to_dict()}
    for d, f in zip(payload["solutions"], files):
        d["file"] = str(f)
    lines = [f"model {model.name}: {len(sols)} distinct periodic solutions at {speed:.6g} rad/s "
             f"from {sols.n_starts} starts ({sols.n_failed} did not converge)"
             + (f" — {sols.message}" if sols.status != "complete" else "")]
    if payload["coordinates"] != "physical":
        lines.append(f"  shooting on a {payload['coordinates']} basis of the "
                     f"{problem.n}-DOF model (--modes)")
    for i, d in enumerate(payload["solutions"]):
        st = {True: "stable", False: "unstable", None: "?"}[d["stable"]]
        lines.append(f"  {i + 1}: {_amp_text(d['amplitudes'])}  {st}  "
                     f"(found {d['count']}x, first from {d['found_from']}, "
                     f"|R| = {d['residual_norm']:.1e})" + (f" -> {d['file']}" if "file" in d
                                                          else ""))
    emit(args, payload, lines)
    if sols.status == "interrupted":
        raise KeyboardInterrupt
    if not len(sols):
        why = "; ".join(sols.failures[:3]) + (" …" if len(sols.failures) > 3 else "")
        raise ConvergenceError(f"no periodic solution found: none of the {sols.n_starts} "
                               f"starts converged ({why})",
                               f"search on {model.name} at {speed:.6g} rad/s")


def _stop_workers(executor) -> None:
    """Terminate the worker processes of an interrupted search's ProcessPoolExecutor (a
    signal sent to this process only would leave them solving their chunks)."""
    for proc in list((getattr(executor, "_processes", None) or {}).values()):
        if proc.is_alive():
            proc.terminate()


# ----------------------------------------------------------------------------- parser

def _common(sp):
    sp.add_argument("model", help="YAML model file, or the name of a shipped model")
    sp.add_argument("--set", action="append", metavar="PATH=VALUE",
                    help="override a YAML value by its path, e.g. elements[3].mu=0.2")
    sp.add_argument("--method", choices=("hbm", "shooting"), default="hbm",
                    help="harmonic balance (default) or shooting")
    sp.add_argument("--harmonics", type=harmonics_arg, default=None,
                    metavar="H|auto[:HMIN:HMAX[:TOL]]",
                    help="HBM: harmonics k = 0..H of Ω/ν (default 5ν: up to 5 engine orders); "
                    "continue: 'auto' chooses H at every point within [HMIN, HMAX] (default "
                    "[3ν, 41ν]) for a relative orbit error below TOL (default 1e-3; "
                    "docs/auto-harmonics.md)")
    sp.add_argument("--subharmonic", type=subharmonic_arg, default=1, metavar="NU|auto",
                    help="sub-harmonic index ν: period 2πν/Ω (default 1); continue: 'auto' "
                    "starts at ν = 1 and follows the period doublings (2ν branches) and "
                    "sub-harmonic resonances (JSON branches[] and events[])")
    sp.add_argument("--integrator", default="radau_iia",
                    help="shooting: 'radau_iia' (fixed-step, default) or a SciPy method "
                    "(DOP853, Radau, BDF, ...)")
    sp.add_argument("--segments", type=int_in(1, 256), default=4,
                    help="shooting: arcs of multiple shooting (1: single shooting; default 4)")
    sp.add_argument("--steps", type=int_in(MIN_STEPS, 1_000_000), default=128,
                    help="shooting: radau_iia steps per revolution, ν times as many per "
                    f"period (default 128, at least {MIN_STEPS})")
    sp.add_argument("--modes", type=int_in(0, 100_000), default=None, metavar="N",
                    help="shooting: Craig-Bampton reduction onto the contact DOFs plus N "
                    f"fixed-interface modes (default {SHOOTING_DEFAULT_MODES} for models with "
                    f"more than {SHOOTING_REDUCE_ABOVE_DOFS} DOFs, else none; 0: the physical "
                    "DOFs)")
    sp.add_argument("--warmup", type=int_in(0, 1000), default=0, metavar="PERIODS",
                    help="shooting: march this many periods from the linear response before "
                    "the first Newton solve (default 0)")
    sp.add_argument("--json", action="store_true", help="machine-readable output")


def add_commands(subparsers) -> None:
    """Add the ``continue`` and ``search`` sub-commands to an argparse sub-parser set."""
    sp = subparsers.add_parser("continue", help="trace a periodic-response branch by "
                               "arclength continuation (folds, stability)",
                               epilog="exit codes: 0 the branch reached its end, 2 bad input, "
                               "3 solver failure or a branch that stopped early (JSON status "
                               "ds_min / max_points / failed; -o still written), 130 "
                               "interrupted (-o written, status interrupted)")
    _common(sp)
    sp.add_argument("--param", default="speed",
                    help="continuation parameter: 'speed' (default) or ELEMENT.KEY")
    sp.add_argument("--harmonics-tol", type=float_in(0.0, 1.0, lo_open=True), default=None,
                    metavar="TOL", help="with --harmonics auto: the tolerance on the relative "
                    "orbit error (default 1e-3)")
    sp.add_argument("--from", dest="start", required=True, type=_value_arg,
                    help="start value (speeds: rad/s, or '3000rpm', '50Hz')")
    sp.add_argument("--to", dest="stop", required=True, type=_value_arg,
                    help="target value (finite, different from --from)")
    sp.add_argument("--speed", type=_speed_arg,
                    help="fixed speed when --param is not the speed (default: the model's)")
    sp.add_argument("--max-points", type=int_in(1, 10_000_000),
                    help="largest number of branch points (reaching it: exit code 3)")
    sp.add_argument("--ds", type=float_in(0.0, lo_open=True), help="initial arclength step")
    sp.add_argument("--ds-max", type=float_in(0.0, lo_open=True),
                    help="largest arclength step")
    sp.add_argument("--no-stability", action="store_true",
                    help="skip the stability analysis (Hill / Floquet) of each point")
    sp.add_argument("--plot", help="write the branch plot to this file (.png, .pdf, .svg, ...)")
    sp.add_argument("--plot-output", help="output plotted (default: the first)")
    sp.add_argument("-o", "--output", help="save the Branch result (.npz; also the partial "
                    "branch of a continuation that stopped early or was interrupted)")
    sp.set_defaults(func=cmd_continue)

    sp = subparsers.add_parser("search", help="multi-start search for multiple periodic "
                               "solutions at one speed")
    _common(sp)
    sp.add_argument("--speed", required=True, type=_speed_arg, help="speed (rad/s, rpm, Hz)")
    sp.add_argument("--starts", type=int_in(1, 100_000), default=50, help="random starts (default 50)")
    sp.add_argument("--seed", type=int_in(0, 2 ** 32 - 1), default=0, help="random seed (default 0)")
    sp.add_argument("--spread", type=float_in(0.0, 1e6, lo_open=True), default=1.0,
                    help="size of the random perturbations (default 1)")
    sp.add_argument("--workers", type=int, default=1,
                    help="parallel worker processes (default 1: in turn)")
    sp.add_argument("--no-stability", action="store_true",
                    help="skip the stability analysis (Hill / Floquet) of each solution")
    sp.add_argument("-o", "--output", metavar="FILE.npz",
                    help="save each solution as a PeriodicSolution file FILE_1.npz, "
                    "FILE_2.npz, ... (for windmill plot / animate / export)")
    sp.set_defaults(func=reported("search", cmd_search))  # a heartbeat progress report


def main(argv=None) -> int:
    """Standalone entry point: ``continue`` and ``search`` (the arguments and exit codes of
    ``windmill continue|search``)."""
    from windmill_fe.cli.dispatch import standalone
    return standalone(add_commands, argv, __doc__.split("\n")[0])


if __name__ == "__main__":
    sys.exit(main())
