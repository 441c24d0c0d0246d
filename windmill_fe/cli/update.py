"""``windmill update MODEL --frf FILE --params PARAMS.yaml -o OUT`` (issue 7, 14.9).

Reads the measured FRFs (UFF 58, CSV, npz, npy) or a LabVIEW ``.lvm`` impact record (force and
response channels → H1 by :func:`~windmill_fe.updating.estimation.estimate_frf`), places every
measured signal on the model DOF the ``measurement:`` section of PARAMS.yaml gives (node,
signed DOF, record channel), extracts the modes in [fmin, fmax] (pLSCF, stabilisation
diagram), pairs them with the model's (weak poles left out, a pairing confidence per mode,
refusal with exit 3 when a pair is ambiguous or weak), updates the parameters of PARAMS.yaml
against them and writes into
OUT: ``report.md`` (parameter and paired-mode tables, FRAC), ``mac.png``, ``frf_overlay.png``,
``auto_mac.png``, ``stabilization.png``, ``updated_model.yaml`` (loads again) and
``update_result.npz``. The job itself: :func:`windmill_fe.updating.job.run_update`.
"""
from __future__ import annotations

import sys

def cmd_update(args) -> None:
    """The updating job (windmill_fe.updating.job.run_update) with the command's options;
    exit 3 when the pairing is refused or the update did not converge (the report written)."""
    from windmill_fe.updating.job import run_update
    job = run_update(args.model, args.frf, args.params, args.output, objective=args.objective,
                     pairing=args.pairing, dofs=args.dofs, fmin=args.fmin, fmax=args.fmax,
                     modes=args.modes, max_order=args.max_order,
                     regularization=args.regularization, min_strength=args.min_strength,
                     min_confidence=args.min_confidence, overrides=args.set)
    print("\n".join(job.summary_lines()))
    if not job.success:
        print(f"windmill update: {job.result.message}", file=sys.stderr)
        sys.exit(3)


def add_commands(subparsers) -> None:
    """Add the ``update`` sub-command."""
    sp = subparsers.add_parser("update", help="update model parameters against measured FRFs "
                               "(modal extraction, MAC, report, updated YAML model)")
    sp.add_argument("model", help="YAML model file, or the name of a shipped model")
    sp.add_argument("--frf", required=True, help="measured FRFs (.uff/.unv, .csv, .npz, .npy) "
                    "or a LabVIEW impact record (.lvm: force + responses, H1 estimate)")
    sp.add_argument("--params", required=True, help="PARAMS.yaml: the updating parameters and "
                    "(optional; required for .lvm) the 'measurement:' map of the measured "
                    "signals to model node, signed DOF and record channel")
    sp.add_argument("--pairing", default="auto", choices=("auto", "order"),
                    help="measured ↔ model modes: 'auto' MAC and frequency (frequency alone "
                    "with one measured DOF), 'order' k-th with k-th of the block; weak poles "
                    "are left out and an ambiguous or weak final pair is refused (exit 3)")
    sp.add_argument("-o", "--output", default="update_out", help="output folder")
    sp.add_argument("--objective", default="frequencies+shapes",
                    choices=("frequencies", "frequencies+shapes", "frf"))
    sp.add_argument("--dofs", nargs="+", help="DOF names of the decoupled block the modes are "
                    "computed on (default: the bending plane of the FRF's DOFs)")
    sp.add_argument("--min-strength", type=float, default=0.01, help="measured modes whose "
                    "resonance peak is below this fraction of the strongest one's are not "
                    "paired (weak or spurious poles; default 0.01, 0 keeps all)")
    sp.add_argument("--min-confidence", type=float, default=0.5, help="refuse the update "
                    "(exit 3) when a final pair's confidence is below this (default 0.5)")
    sp.add_argument("--fmin", type=float, help="lowest frequency used [Hz]")
    sp.add_argument("--fmax", type=float, help="highest frequency used [Hz]")
    sp.add_argument("--modes", type=int, help="number of modes to extract (default: all "
                    "stable)")
    sp.add_argument("--max-order", type=int, default=40, help="highest pLSCF model order")
    sp.add_argument("--regularization", type=float, help="Tikhonov weight on the scaled "
                    "parameter change")
    sp.add_argument("--set", action="append", metavar="PATH=VALUE",
                    help="override a YAML value by its path, e.g. materials.steel.E=200e9")
    sp.set_defaults(func=cmd_update)
