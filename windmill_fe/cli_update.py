"""``windmill update MODEL --frf FILE --params PARAMS.yaml -o OUT`` (issue 7).

Reads the measured FRFs (UFF 58, CSV, npz, npy), extracts the modes in [fmin, fmax] (pLSCF,
stabilisation diagram), updates the parameters of PARAMS.yaml against them and writes into
OUT: ``report.md`` (parameter and paired-mode tables, FRAC), ``mac.png``, ``frf_overlay.png``,
``auto_mac.png``, ``stabilization.png``, ``updated_model.yaml`` (loads again) and
``update_result.npz``.
"""
from __future__ import annotations

import sys

import numpy as np

_PLANES = {"uy": ("uy", "rz"), "uz": ("uz", "ry"), "ry": ("uz", "ry"), "rz": ("uy", "rz")}


def cmd_update(args) -> None:
    from .errors import ModelError, Problem
    from .io import load_model
    from .results import FRF
    from .updating.correlation import mac
    from .updating.measured import read_frf
    from .updating.parameters import read_parameters
    from .updating.report import write_report
    from .updating.update import modal_frf, update

    model = load_model(args.model, overrides=args.set or None)
    params = read_parameters(args.params)
    try:
        measured = read_frf(args.frf)
    except ValueError as exc:
        raise ModelError(Problem(f"cannot use the FRF file: {exc}", file=args.frf)) from None
    f = np.asarray(measured.frequencies)
    fmin = args.fmin if args.fmin is not None else float(f[f > 0].min())
    fmax = args.fmax if args.fmax is not None else float(f.max())
    names = {d for _, d in measured.outputs} | {d for _, d in measured.inputs}
    if args.dofs:
        dofs = tuple(args.dofs)
    else:
        planes = {_PLANES.get(d) for d in names}
        if len(planes) != 1 or None in planes:
            raise ModelError(Problem(f"the FRF's DOFs ({', '.join(sorted(names))}) do not "
                                     "lie in one bending plane: give --dofs", file=args.frf))
        dofs = planes.pop()
    try:
        from .updating.extraction import extract_modes
        estimate = extract_modes(measured, fmin=fmin, fmax=fmax, n_modes=args.modes,
                                 max_order=args.max_order)
    except ValueError as exc:
        raise ModelError(Problem(f"modal extraction failed: {exc}", file=args.frf)) from None
    try:
        res = update(model, estimate, params, objective=args.objective, frf=measured,
                     dofs=dofs, fmin=fmin, fmax=fmax,
                     regularization=args.regularization)
    except ValueError as exc:
        if isinstance(exc, ModelError):
            raise
        raise ModelError(Problem(str(exc), file=args.params)) from None
    lines_f = f[(f >= fmin) & (f <= fmax) & (f > 0)]
    z = res.modal_damping
    frfs = {}
    for label, modes in (("model before", res.modes_before), ("model after", res.modes)):
        H = modal_frf(modes, measured.inputs, measured.outputs, lines_f, z, measured.kind)
        frfs[label] = FRF(lines_f, H, measured.kind, list(measured.inputs),
                          list(measured.outputs), "modal")
    band = measured.band(fmin, fmax) if hasattr(measured, "band") else measured
    rows = res.modes.rows(estimate.outputs)
    n_show = min(len(res.modes.lam) - res.modes.n_rigid, len(res.f_measured) + 3)
    M = mac(np.asarray(estimate.shapes), res.modes.Phi[rows][:, res.modes.flexible[:n_show]])
    files = write_report(res, args.output, measured_frf=band, model_frfs=frfs,
                         estimate=estimate, mac_after=M,
                         f_model=res.modes.frequency_hz[:n_show],
                         title=f"Updating {model.name} against {args.frf}")
    print(f"model {model.name}: {len(res.names)} parameters, {len(res.f_measured)} measured "
          f"modes in {fmin:g}-{fmax:g} Hz, objective {res.objective}: "
          f"{'converged' if res.success else 'NOT converged'}")
    print(res.table())
    print("written: " + ", ".join(str(p) for p in files.values()))
    if not res.success:
        sys.exit(3)


def add_commands(subparsers) -> None:
    """Add the ``update`` sub-command."""
    sp = subparsers.add_parser("update", help="update model parameters against measured FRFs "
                               "(modal extraction, MAC, report, updated YAML model)")
    sp.add_argument("model", help="YAML model file, or the name of a shipped model")
    sp.add_argument("--frf", required=True, help="measured FRFs (.uff/.unv, .csv, .npz, .npy)")
    sp.add_argument("--params", required=True, help="PARAMS.yaml: the updating parameters")
    sp.add_argument("-o", "--output", default="update_out", help="output folder")
    sp.add_argument("--objective", default="frequencies+shapes",
                    choices=("frequencies", "frequencies+shapes", "frf"))
    sp.add_argument("--dofs", nargs="+", help="DOF names of the decoupled block the modes are "
                    "computed on (default: the bending plane of the FRF's DOFs)")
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
