"""``windmill run`` (the main job) and ``windmill check``.

    windmill run [MODEL] [-o DIR] [--modes N] [--set PATH=VALUE ...] [--job auto|rig|windmilling]
                 [--json]
    windmill check MODEL [--set PATH=VALUE ...]

``run`` checks the output folder, loads the model and runs its job: the windmilling job of an
engine (:func:`windmill_fe.jobs.run_windmilling`: a model with a windmilling ``analysis:`` key,
or with contacts on two spools or more; ``index.html`` and ``results/``) or the rig job
(:func:`windmill_fe.jobs.run_job`); it prints the job's summary (or, with ``--json``, its
``to_dict()``). A solver failure of the windmilling job exits 3 naming the stage, after the
finished stages are written. Without MODEL: ``engine_demo``. ``check`` validates a model and
reports every problem (exit 2).
"""
from __future__ import annotations

from windmill_fe.cli.common import check_output_dir, emit, load_system, model_command
from windmill_fe.cli.linear import N_MODES
from windmill_fe.errors import ConvergenceError, ModelError
from windmill_fe.progress import reported

__all__ = ["add_commands", "cmd_run", "cmd_check", "DEFAULT_MODEL", "JOBS"]

#: the model of ``windmill run`` without one (issue 19: the windmilling job of an engine)
DEFAULT_MODEL = "engine_demo"
#: ``--job`` choices
JOBS = ("auto", "rig", "windmilling")


def cmd_run(args):
    """The main job into the folder ``-o``."""
    from windmill_fe import io
    from windmill_fe.jobs import is_windmilling_model, run_job, run_windmilling
    check_output_dir(args.output, "-o/--output")
    job = getattr(args, "job", "auto")
    if job == "auto":
        job = "windmilling" if is_windmilling_model(
            io.load_model(args.model, overrides=args.set or None)) else "rig"
    if job == "rig":
        res = run_job(args.model, args.output, n_modes=args.modes, overrides=args.set)
        emit(args, res.to_dict(),
             res.lines + [f"  results in {res.out_dir}/: summary.txt, campbell.png, "
                          "unbalance.png, *.npz, manifest.json"])
        return
    res = run_windmilling(args.model, args.output, n_modes=args.modes, overrides=args.set)
    emit(args, res.to_dict(),
         res.lines + [f"  report: {res.out_dir}/index.html (results/, branch.csv, "
                      "critical_speeds.csv, manifest.json)"])
    if res.failed_stage is not None:
        raise ConvergenceError(f"{res.failure} (the finished stages are written in "
                               f"{res.out_dir})", f"windmill run: stage {res.failed_stage}")


def cmd_check(args):
    from windmill_fe.system.assembly import free_dof_problems
    model, system = load_system(args.model, args.set)
    free = free_dof_problems(model, system)
    if free:
        raise ModelError(free)
    print(f"{model.source}: ok — {len(model.nodes)} nodes, {len(model.elements)} elements, "
          f"{system.n} DOFs")


def add_commands(subparsers) -> None:
    """Add the ``run`` and ``check`` sub-commands."""
    sp = model_command(subparsers, "run", "the main job: the windmilling analysis of an engine "
                       "(index.html) or the rig job (summary, frequencies, critical speeds, "
                       "plots)", default=DEFAULT_MODEL)
    sp.add_argument("-o", "--output", default="windmill_out", help="output folder")
    sp.add_argument("--modes", type=N_MODES, default=6, help="number of modes (default 6)")
    sp.add_argument("--job", choices=JOBS, default="auto", help="auto (default): windmilling "
                    "for a model with a windmilling analysis: key or contacts on two spools, "
                    "else rig")
    sp.add_argument("--json", action="store_true", help="machine-readable output (the "
                    "result's to_dict())")
    sp.set_defaults(func=reported("run", cmd_run))  # a heartbeat progress report

    sp = model_command(subparsers, "check", "validate a model and report every problem")
    sp.set_defaults(func=cmd_check)
