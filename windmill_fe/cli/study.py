"""``windmill study``: run or resume a parameter study (windmill_fe.studies, docs/studies.md).

    windmill study STUDY.yaml [-o DIR] [--workers N] [--scheduler ADDRESS] [--retries K]
                   [--force] [--json] [--quiet]

Without ``--scheduler`` the cases run on a ``distributed.LocalCluster`` of N processes (default:
the machine's cores; ``--workers 0``: in this process, in turn); with ``--scheduler
tcp://host:port`` on that Dask cluster. One record per case in DIR/cases/, DIR/study.json,
DIR/summary.csv. Re-running skips finished cases; a folder of a different study file is
refused unless ``--force``. Exit codes: 0 every case done, 2 bad study file / arguments / a
folder of another study, 3 some cases failed (recorded with their message; the others are
complete), 130 interrupted (the finished cases are kept).
"""
from __future__ import annotations

from pathlib import Path

from windmill_fe.cli.common import emit
from windmill_fe.errors import ConvergenceError

__all__ = ["add_commands", "cmd_study"]


def cmd_study(args):
    from windmill_fe.studies import load_study, run_study
    study = load_study(args.study)
    out = Path(args.output or Path(args.study).with_suffix("").name + "_study")
    res = run_study(study, out, workers=args.workers, scheduler=args.scheduler,
                    retries=args.retries, force=args.force,
                    progress=False if (args.quiet or args.json) else None)
    c = res.counts
    payload = {"study": study.name, "output": str(out), "status": res.status, "counts": c,
               "ran": res.ran, "elapsed_s": res.elapsed, "summary": str(res.summary_path),
               "failed": [{"index": r["index"], "key": r["key"], "parameters": r["parameters"],
                           "message": r["message"]} for r in res.failed]}
    lines = [f"study {study.name}: {c['total']} cases ({res.ran} run now, "
             f"{c['total'] - res.ran - c['pending']} already done): {c['done']} done, "
             f"{c['failed']} failed, {c['pending']} pending; {res.elapsed:.1f} s",
             f"  summary: {res.summary_path}"]
    for r in res.failed[:10]:
        lines.append(f"  failed case {r['index']} ({', '.join(f'{k}={v}' for k, v in r['parameters'].items())}): "
                     f"{r['message']}")
    emit(args, payload, lines)
    if c["failed"]:
        raise ConvergenceError(f"{c['failed']} of {c['total']} cases failed (see {out}/"
                               "summary.csv)", f"study {study.name}")


def add_commands(subparsers) -> None:
    """Add the ``study`` sub-command."""
    sp = subparsers.add_parser("study", help="run or resume a parameter study (many cases on "
                               "Dask, resumable, summary.csv)")
    sp.add_argument("study", help="study file (YAML, docs/studies.md)")
    sp.add_argument("-o", "--output", help="output folder (default: <study name>_study)")
    sp.add_argument("--workers", type=int, default=None,
                    help="local worker processes (default: the cores; 0: in this process)")
    sp.add_argument("--scheduler", metavar="ADDRESS",
                    help="run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786")
    sp.add_argument("--retries", type=int, default=2,
                    help="re-runs of a case whose worker died (default 2)")
    sp.add_argument("--force", action="store_true",
                    help="reuse a folder of a changed study file (changed cases run again)")
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.set_defaults(func=cmd_study)
