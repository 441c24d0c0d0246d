"""``windmill run`` (the main job, :func:`windmill_fe.jobs.run_job`) and ``windmill check``.

    windmill run [MODEL] [-o DIR] [--modes N] [--set PATH=VALUE ...] [--json]
    windmill check MODEL [--set PATH=VALUE ...]

``run`` checks the output folder, calls :func:`~windmill_fe.jobs.run_job` and prints its
summary (or, with ``--json``, :meth:`~windmill_fe.jobs.RunResult.to_dict`); ``check`` validates a
model and reports every problem (exit 2).
"""
from __future__ import annotations

from windmill_fe.cli.common import check_output_dir, emit, load_system, model_command
from windmill_fe.cli.linear import N_MODES
from windmill_fe.errors import ModelError
from windmill_fe.progress import reported

__all__ = ["add_commands", "cmd_run", "cmd_check", "DEFAULT_MODEL"]

#: the model of ``windmill run`` without one
DEFAULT_MODEL = "rig_setup_A"


def cmd_run(args):
    """The main job into the folder ``-o`` (windmill_fe.jobs.run_job)."""
    from windmill_fe.jobs import run_job
    check_output_dir(args.output, "-o/--output")
    res = run_job(args.model, args.output, n_modes=args.modes, overrides=args.set)
    emit(args, res.to_dict(),
         res.lines + [f"  results in {res.out_dir}/: summary.txt, campbell.png, unbalance.png, "
                      "*.npz, manifest.json"])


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
    sp = model_command(subparsers, "run", "the main job: summary, frequencies, critical speeds, "
                       "plots", default=DEFAULT_MODEL)
    sp.add_argument("-o", "--output", default="windmill_out", help="output folder")
    sp.add_argument("--modes", type=N_MODES, default=6, help="number of modes (default 6)")
    sp.add_argument("--json", action="store_true", help="machine-readable output (the "
                    "RunResult of windmill_fe.jobs.run_job)")
    sp.set_defaults(func=reported("run", cmd_run))  # a heartbeat progress report

    sp = model_command(subparsers, "check", "validate a model and report every problem")
    sp.set_defaults(func=cmd_check)
