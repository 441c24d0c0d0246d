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
``update_result.npz``.
"""
from __future__ import annotations

import sys

import numpy as np

_PLANES = {"uy": ("uy", "rz"), "uz": ("uz", "ry"), "ry": ("uz", "ry"), "rz": ("uy", "rz")}


def _check_arguments(args) -> None:
    """Every file and number of the command checked before any computation (exit 2):
    FRF and PARAMS files exist and are readable files, the output folder is (or can be
    created as) a writable folder, the numbers are finite and in range."""
    import math
    import os
    from pathlib import Path

    from windmill_fe.errors import ModelError, Problem

    problems = []
    for opt, name in (("--frf", args.frf), ("--params", args.params)):
        p = Path(name)
        if not p.exists():
            problems.append(Problem(f"{opt}: file not found", file=name))
        elif not p.is_file():
            problems.append(Problem(f"{opt}: not a file (a folder?)", file=name))
        elif not os.access(p, os.R_OK):
            problems.append(Problem(f"{opt}: file not readable (permissions)", file=name))
    out = Path(args.output)
    if out.exists():
        if not out.is_dir():
            problems.append(Problem("-o: exists and is not a folder", file=args.output))
        elif not os.access(out, os.W_OK | os.X_OK):
            problems.append(Problem("-o: folder not writable", file=args.output))
    else:
        parent = out.absolute().parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            problems.append(Problem(f"-o: cannot create the folder: {parent} is a file",
                                    file=args.output))
        elif not os.access(parent, os.W_OK | os.X_OK):
            problems.append(Problem(f"-o: cannot create the folder: {parent} is not "
                                    "writable", file=args.output))
    for opt, v, lo in (("--fmin", args.fmin, 0.0), ("--fmax", args.fmax, 0.0),
                       ("--regularization", args.regularization, 0.0)):
        if v is not None and not (math.isfinite(v) and v >= lo):
            problems.append(Problem(f"{opt}: expected a finite number ≥ {lo:g}, found {v!r}"))
    if args.fmin is not None and args.fmax is not None and not args.fmin < args.fmax:
        problems.append(Problem(f"--fmin {args.fmin:g} must be below --fmax {args.fmax:g}"))
    for opt, v in (("--min-strength", args.min_strength),
                   ("--min-confidence", args.min_confidence)):
        if not (math.isfinite(v) and 0.0 <= v <= 1.0):
            problems.append(Problem(f"{opt}: expected a number in [0, 1], found {v!r}"))
    for opt, v in (("--modes", args.modes), ("--max-order", args.max_order)):
        if v is not None and v < 1:
            problems.append(Problem(f"{opt}: expected an integer ≥ 1, found {v}"))
    if problems:
        raise ModelError(problems)


def _measured_frf(args, mmap):
    """The measured FRF of ``--frf``, on the model DOFs of the measurement map."""
    from pathlib import Path

    from windmill_fe.errors import ModelError, Problem
    from windmill_fe.updating.extraction import frf_from_lvm
    from windmill_fe.updating.measured import read_frf, relabel

    path = Path(args.frf)
    try:
        if path.suffix.lower() == ".lvm":
            if mmap is None:
                raise ModelError(Problem(
                    "a time record (.lvm) needs a 'measurement:' section in the parameter file "
                    "naming the force and response channels and their model DOFs, e.g. "
                    "measurement: {input: {node: 1, dof: uz, channel: force}, outputs: "
                    "[{node: 1, dof: uz, channel: acceleration}]}", file=args.params))
            return frf_from_lvm(path, mmap.input, mmap.outputs, hits=mmap.hits,
                                force_window=mmap.force_window,
                                exponential_tau=mmap.exponential_tau)
        measured = read_frf(path)
        return measured if mmap is None else relabel(measured, mmap.outputs, [mmap.input])
    except ModelError:
        raise
    except ValueError as exc:
        raise ModelError(Problem(f"cannot use the FRF file: {exc}", file=args.frf)) from None


def cmd_update(args) -> None:
    from windmill_fe.errors import ModelError, Problem
    from windmill_fe.io import load_model
    from windmill_fe.results import FRF
    from windmill_fe.updating.correlation import mac
    from windmill_fe.updating.parameters import read_measurement, read_parameters
    from windmill_fe.updating.report import write_report
    from windmill_fe.updating.update import modal_frf, update

    _check_arguments(args)
    model = load_model(args.model, overrides=args.set or None)
    params = read_parameters(args.params)
    mmap = read_measurement(args.params)
    measured = _measured_frf(args, mmap)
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
        from windmill_fe.updating.extraction import extract_modes
        estimate = extract_modes(measured, fmin=fmin, fmax=fmax, n_modes=args.modes,
                                 max_order=args.max_order)
    except ValueError as exc:
        raise ModelError(Problem(f"modal extraction failed: {exc}", file=args.frf)) from None
    try:
        res = update(model, estimate, params, objective=args.objective, frf=measured,
                     dofs=dofs, fmin=fmin, fmax=fmax, pairing=args.pairing,
                     regularization=args.regularization, min_strength=args.min_strength,
                     min_confidence=args.min_confidence)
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
    paired = np.isin(estimate.frequency_hz, res.f_measured)   # weak poles left out
    M = mac(np.asarray(estimate.shapes)[:, paired],
            res.modes.Phi[rows][:, res.modes.flexible[:n_show]])
    files = write_report(res, args.output, measured_frf=band, model_frfs=frfs,
                         estimate=estimate, mac_after=M,
                         f_model=res.modes.frequency_hz[:n_show],
                         title=f"Updating {model.name} against {args.frf}")
    status = ("converged" if res.success else "pairing REFUSED" if not res.pairing_ok
              else "NOT converged")
    print(f"model {model.name}: {len(res.names)} parameters, {len(res.f_measured)} measured "
          f"modes in {fmin:g}-{fmax:g} Hz, objective {res.objective}: {status}")
    print(res.table())
    print("written: " + ", ".join(str(p) for p in files.values()))
    if not res.success:
        print(f"windmill update: {res.message}", file=sys.stderr)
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
