"""The nonlinear sub-commands of ``windmill``: ``continue`` and ``search``.

``windmill_fe.cli`` wires them in with :func:`add_commands`; ``python -m windmill_fe.cli_nonlinear``
runs them standalone (same arguments, same exit codes: 0 success, 2 bad model or arguments,
3 solver failure).

    windmill continue MODEL --method hbm|shooting --param speed --from A --to B
                      [--harmonics H] [--subharmonic NU] [--set PATH=VALUE ...] [--json]
    windmill search MODEL --speed S --starts N [--workers P] [-o FILE.npz] [--json]

``continue`` traces the periodic-response branch by pseudo-arclength continuation
(:func:`windmill_fe.solvers.continuation.continue_branch`) with harmonic balance or shooting;
``--param`` is ``speed`` (values with units: '3000rpm', '50Hz', rad/s by default) or
``ELEMENT.KEY`` for a parameter of a nonlinear element (e.g. ``rub.mu``; the speed is then
``--speed`` or the model's reference speed). Shooting runs on a Craig–Bampton reduction of
models with more than SHOOTING_REDUCE_ABOVE_DOFS DOFs (``--modes``). ``--json`` prints
:meth:`Branch.to_dict` plus the model name and ``coordinates``: stable keys ``points``
[{parameter, amplitudes {output: max radial amplitude}, stable, residual_norm, …}] and
``events`` [{kind: fold | branch_point | stability_change, parameter, …}]. ``search`` runs
:func:`windmill_fe.solvers.search.multi_start` at one speed (the linear response, the seeds and
N random starts, each with the Newton homotopy of ``continue`` as its fallback; ``--workers P``
processes) and prints the distinct solutions (JSON: ``status``, ``message``, ``solutions``
[{amplitudes, stable, residual_norm, count, found_from, file}]); ``-o FILE.npz`` saves each as a
PeriodicSolution file FILE_i.npz; no converged start is exit 3.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from .cli import _emit  # one output path (--json or text) for every sub-command
from .errors import ModelError

__all__ = ["add_commands", "cmd_continue", "cmd_search", "main"]


# ----------------------------------------------------------------------------- helpers

def _speed(text):
    from .cli import parse_speed
    return parse_speed(text)


def _speed_arg(text):
    try:
        _speed(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"not a speed: {text!r} (expected e.g. 120, '3000 rpm' or '50 Hz')") from None
    return text


def _problem(args):
    from . import io
    from .assembly import assemble
    from .problem import NonlinearProblem
    model = io.load_model(args.model, overrides=args.set or None)
    system = assemble(model)
    speed = _speed(args.speed) if getattr(args, "speed", None) else model.reference_speed
    return model, NonlinearProblem(system, speed=speed)


def _parameter(args, problem):
    from .solvers.base import Parameter
    p = args.param
    if p == "speed":
        return Parameter.speed()
    if "." not in p:
        raise ModelError(f"--param must be 'speed' or ELEMENT.KEY, got {p!r}")
    name, key = p.split(".", 1)
    names = [getattr(e, "name", "") for e in problem.elements]
    if name not in names:
        raise ModelError(f"--param {p}: no nonlinear element named {name!r} "
                         f"(nonlinear elements: {', '.join(names) or 'none'})")
    el = problem.elements[names.index(name)]
    if key not in getattr(el, "params", {}):
        raise ModelError(f"--param {p}: element {name!r} has no parameter {key!r} "
                         f"(has: {', '.join(sorted(el.params))})")
    return Parameter.element(name, key)


def _value(args, text):
    return _speed(text) if args.param == "speed" else float(text)


#: shooting: models with more DOFs than this are reduced by default (Craig–Bampton) ...
SHOOTING_REDUCE_ABOVE_DOFS = 40
#: ... onto their contact DOFs plus this many fixed-interface modes
SHOOTING_DEFAULT_MODES = 20


def _shooting_problem(args, problem):
    """The problem shooting integrates: the physical one, or (``--modes N``, by default
    SHOOTING_DEFAULT_MODES above SHOOTING_REDUCE_ABOVE_DOFS DOFs) its Craig–Bampton reduction
    with the contact DOFs as boundary DOFs — an FE model's stiff high modes would otherwise
    make every fixed Radau IIA step a dense solve of 3 × the state."""
    modes = args.modes
    if modes is None:
        modes = SHOOTING_DEFAULT_MODES if problem.n > SHOOTING_REDUCE_ABOVE_DOFS else 0
    if modes < 0:
        raise ModelError(f"--modes must be >= 0, got {modes}")
    if modes == 0:
        return problem
    from .reduction import ReducedProblem, craig_bampton
    modes = min(int(modes), problem.n - len(problem.nl_index))
    return ReducedProblem(problem, craig_bampton(problem.system, modes, problem.nl_index))


def _coordinates(form) -> str:
    """'physical' or the reduced basis a formulation works in (e.g. 'Craig–Bampton (20 modes
    + 4 boundary DOFs)')."""
    reduced = getattr(form.problem, "reduced", None)
    return "physical" if reduced is None else reduced.describe()


def _formulation(args, problem, parameter, speed=None):
    """The HBM or shooting formulation the options ask for; an inconsistent choice (e.g. a
    harmonic set without the unbalance's k = ν) is a ModelError naming the options."""
    nu = int(args.subharmonic)
    kw = {} if speed is None else {"speed": speed}
    if args.method == "hbm" and args.modes is not None:
        raise ModelError("--modes applies to --method shooting (HBM condenses the linear part "
                         "onto the contact DOFs exactly)")
    try:
        if args.method == "hbm":
            from .solvers.hbm import HarmonicBalance
            H = 5 * nu if args.harmonics is None else int(args.harmonics)
            return HarmonicBalance(problem, harmonics=H, nu=nu, parameter=parameter, **kw)
        from .solvers.shooting import Shooting
        problem = _shooting_problem(args, problem)
        return Shooting(problem, nu=nu, parameter=parameter, method=args.integrator,
                        segments=int(args.segments), steps=int(args.steps),
                        warmup_periods=int(args.warmup), **kw)
    except ValueError as exc:
        opts = ("--harmonics/--subharmonic" if args.method == "hbm" else
                "--subharmonic/--integrator/--segments/--steps/--warmup")
        raise ModelError(f"{opts}: {exc}") from None


def _amp_text(amps):
    return ", ".join(f"{k} {v:.5g}" for k, v in amps.items())


# ----------------------------------------------------------------------------- commands

def cmd_continue(args):
    from .solvers.coverage import cover_range
    model, problem = _problem(args)
    par = _parameter(args, problem)
    fixed_speed = None if par.kind == "speed" else problem.speed_law.omega(np.array([0.0]))[0]
    form = _formulation(args, problem, par, None if fixed_speed is None else float(fixed_speed))
    lam0, lam1 = _value(args, args.start), _value(args, args.stop)
    kw = {}
    if args.max_points:
        kw["max_points"] = int(args.max_points)
    if args.ds:
        kw["ds"] = float(args.ds)
    if args.ds_max:
        kw["ds_max"] = float(args.ds_max)
    br = cover_range(form, lam0, lam1, stability=not args.no_stability,
                     progress=None if not args.json else False, **kw)
    if args.output:
        br.save(args.output)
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
    if args.plot:
        out = args.plot_output or (br.output_names[0] if br.output_names else None)
        br.plot(out).savefig(args.plot, dpi=120)
        lines.append(f"plot written to {args.plot}")
    if args.output:
        lines.append(f"branch saved to {args.output}")
    _emit(args, payload, lines)


def cmd_search(args):
    """Multi-start search at one speed. Exit 3 (ConvergenceError, after the output) when no
    start converged; on Ctrl-C the solutions found so far are printed and saved, then the
    KeyboardInterrupt goes on (exit 130)."""
    from .errors import ConvergenceError
    from .solvers.base import Parameter
    from .solvers.search import multi_start
    model, problem = _problem(args)
    speed = _speed(args.speed)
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
    _emit(args, payload, lines)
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
    sp.add_argument("--harmonics", type=int, default=None,
                    help="HBM: harmonics k = 0..H of Ω/ν (default 5ν: up to 5 engine orders)")
    sp.add_argument("--subharmonic", type=int, default=1, metavar="NU",
                    help="sub-harmonic index ν: period 2πν/Ω (default 1)")
    sp.add_argument("--integrator", default="radau_iia",
                    help="shooting: 'radau_iia' (fixed-step, default) or a SciPy method "
                    "(DOP853, Radau, BDF, ...)")
    sp.add_argument("--segments", type=int, default=4,
                    help="shooting: arcs of multiple shooting (1: single shooting; default 4)")
    sp.add_argument("--steps", type=int, default=128,
                    help="shooting: radau_iia steps per revolution, ν times as many per "
                    "period (default 128)")
    sp.add_argument("--modes", type=int, default=None, metavar="N",
                    help="shooting: Craig-Bampton reduction onto the contact DOFs plus N "
                    f"fixed-interface modes (default {SHOOTING_DEFAULT_MODES} for models with "
                    f"more than {SHOOTING_REDUCE_ABOVE_DOFS} DOFs, else none; 0: the physical "
                    "DOFs)")
    sp.add_argument("--warmup", type=int, default=0, metavar="PERIODS",
                    help="shooting: march this many periods from the linear response before "
                    "the first Newton solve (default 0)")
    sp.add_argument("--json", action="store_true", help="machine-readable output")


def add_commands(subparsers) -> None:
    """Add the ``continue`` and ``search`` sub-commands to an argparse sub-parser set."""
    sp = subparsers.add_parser("continue", help="trace a periodic-response branch by "
                               "arclength continuation (folds, stability)")
    _common(sp)
    sp.add_argument("--param", default="speed",
                    help="continuation parameter: 'speed' (default) or ELEMENT.KEY")
    sp.add_argument("--from", dest="start", required=True, type=_speed_arg,
                    help="start value (speeds: rad/s, or '3000rpm', '50Hz')")
    sp.add_argument("--to", dest="stop", required=True, type=_speed_arg, help="target value")
    sp.add_argument("--speed", type=_speed_arg,
                    help="fixed speed when --param is not the speed (default: the model's)")
    sp.add_argument("--max-points", type=int, help="largest number of branch points")
    sp.add_argument("--ds", type=float, help="initial arclength step")
    sp.add_argument("--ds-max", type=float, help="largest arclength step")
    sp.add_argument("--no-stability", action="store_true",
                    help="skip the stability analysis (Hill / Floquet) of each point")
    sp.add_argument("--plot", help="write the branch plot to this file")
    sp.add_argument("--plot-output", help="output plotted (default: the first)")
    sp.add_argument("-o", "--output", help="save the Branch result (.npz)")
    sp.set_defaults(func=cmd_continue)

    sp = subparsers.add_parser("search", help="multi-start search for multiple periodic "
                               "solutions at one speed")
    _common(sp)
    sp.add_argument("--speed", required=True, type=_speed_arg, help="speed (rad/s, rpm, Hz)")
    sp.add_argument("--starts", type=int, default=50, help="random starts (default 50)")
    sp.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    sp.add_argument("--spread", type=float, default=1.0,
                    help="size of the random perturbations (default 1)")
    sp.add_argument("--workers", type=int, default=1,
                    help="parallel worker processes (default 1: in turn)")
    sp.add_argument("--no-stability", action="store_true",
                    help="skip the stability analysis (Hill / Floquet) of each solution")
    sp.add_argument("-o", "--output", metavar="FILE.npz",
                    help="save each solution as a PeriodicSolution file FILE_1.npz, "
                    "FILE_2.npz, ... (for windmill plot / animate / export)")
    sp.set_defaults(func=cmd_search)


def main(argv=None) -> int:
    """Standalone entry point: the ``windmill`` command (which includes continue|search)."""
    from .cli import main as windmill_main
    return windmill_main(argv)


if __name__ == "__main__":
    sys.exit(main())
