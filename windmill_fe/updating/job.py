"""The updating job of ``windmill update`` as a Python function (issue 16): :func:`run_update`.

    from windmill_fe.updating.job import run_update
    job = run_update("rig_setup_A", "impact.uff", "params.yaml", "update_out")
    job.result.values, job.files, job.success

The sequence: the inputs checked (:func:`check_update_inputs`: files, output folder, numbers —
before any computation), the model and the parameter file read, the measured FRF read and
placed on the model DOFs of the ``measurement:`` map (:func:`measured_frf`; a LabVIEW ``.lvm``
impact record → H1 estimate), the modes in [fmin, fmax] extracted (pLSCF), paired and the
parameters updated (:func:`windmill_fe.updating.update.update`), the model FRFs before / after
and the MAC computed and the report written into the output folder
(:func:`windmill_fe.updating.report.write_report`).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from windmill_fe.errors import ModelError, Problem

__all__ = ["run_update", "UpdateJob", "check_update_inputs", "measured_frf", "PLANES"]

#: the bending plane (pair of model DOF names) of a measured DOF
PLANES = {"uy": ("uy", "rz"), "uz": ("uz", "ry"), "ry": ("uz", "ry"), "rz": ("uy", "rz")}


@dataclass
class UpdateJob:
    """What ``windmill update`` prints and writes: the model, the UpdateResult ``result``, the
    modal ``estimate`` of the measured FRF, the band [fmin, fmax] [Hz] and the report ``files``
    ({kind: path})."""

    model: Any
    result: Any
    estimate: Any
    fmin: float
    fmax: float
    files: dict

    @property
    def success(self) -> bool:
        return bool(self.result.success)

    @property
    def status(self) -> str:
        """'converged', 'pairing REFUSED' or 'NOT converged'."""
        res = self.result
        return ("converged" if res.success else "pairing REFUSED" if not res.pairing_ok
                else "NOT converged")

    def summary_lines(self) -> list[str]:
        """The lines ``windmill update`` prints."""
        res = self.result
        return [f"model {self.model.name}: {len(res.names)} parameters, {len(res.f_measured)} "
                f"measured modes in {self.fmin:g}-{self.fmax:g} Hz, objective {res.objective}: "
                f"{self.status}", res.table(),
                "written: " + ", ".join(str(p) for p in self.files.values())]


def check_update_inputs(frf, params, out_dir, *, fmin=None, fmax=None, regularization=None,
                        min_strength=0.01, min_confidence=0.5, modes=None,
                        max_order=40) -> None:
    """Every file and number of an update checked before any computation (one ModelError
    listing every problem): FRF and PARAMS files exist and are readable files, the output
    folder is (or can be created as) a writable folder, the numbers are finite and in range."""
    problems = []
    for opt, name in (("--frf", frf), ("--params", params)):
        p = Path(name)
        if not p.exists():
            problems.append(Problem(f"{opt}: file not found", file=str(name)))
        elif not p.is_file():
            problems.append(Problem(f"{opt}: not a file (a folder?)", file=str(name)))
        elif not os.access(p, os.R_OK):
            problems.append(Problem(f"{opt}: file not readable (permissions)", file=str(name)))
    out = Path(out_dir)
    if out.exists():
        if not out.is_dir():
            problems.append(Problem("-o: exists and is not a folder", file=str(out_dir)))
        elif not os.access(out, os.W_OK | os.X_OK):
            problems.append(Problem("-o: folder not writable", file=str(out_dir)))
    else:
        parent = out.absolute().parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            problems.append(Problem(f"-o: cannot create the folder: {parent} is a file",
                                    file=str(out_dir)))
        elif not os.access(parent, os.W_OK | os.X_OK):
            problems.append(Problem(f"-o: cannot create the folder: {parent} is not "
                                    "writable", file=str(out_dir)))
    for opt, v, lo in (("--fmin", fmin, 0.0), ("--fmax", fmax, 0.0),
                       ("--regularization", regularization, 0.0)):
        if v is not None and not (math.isfinite(v) and v >= lo):
            problems.append(Problem(f"{opt}: expected a finite number ≥ {lo:g}, found {v!r}"))
    if fmin is not None and fmax is not None and not fmin < fmax:
        problems.append(Problem(f"--fmin {fmin:g} must be below --fmax {fmax:g}"))
    for opt, v in (("--min-strength", min_strength), ("--min-confidence", min_confidence)):
        if not (math.isfinite(v) and 0.0 <= v <= 1.0):
            problems.append(Problem(f"{opt}: expected a number in [0, 1], found {v!r}"))
    for opt, v in (("--modes", modes), ("--max-order", max_order)):
        if v is not None and v < 1:
            problems.append(Problem(f"{opt}: expected an integer ≥ 1, found {v}"))
    if problems:
        raise ModelError(problems)


def measured_frf(frf, params, mmap):
    """The measured FRF of the file ``frf``, on the model DOFs of the measurement map ``mmap``
    (read from the parameter file ``params``; None: the file's own labels)."""
    from windmill_fe.updating.extraction import frf_from_lvm
    from windmill_fe.updating.measured import read_frf, relabel

    path = Path(frf)
    try:
        if path.suffix.lower() == ".lvm":
            if mmap is None:
                raise ModelError(Problem(
                    "a time record (.lvm) needs a 'measurement:' section in the parameter file "
                    "naming the force and response channels and their model DOFs, e.g. "
                    "measurement: {input: {node: 1, dof: uz, channel: force}, outputs: "
                    "[{node: 1, dof: uz, channel: acceleration}]}", file=str(params)))
            return frf_from_lvm(path, mmap.input, mmap.outputs, hits=mmap.hits,
                                force_window=mmap.force_window,
                                exponential_tau=mmap.exponential_tau)
        measured = read_frf(path)
        return measured if mmap is None else relabel(measured, mmap.outputs, [mmap.input])
    except ModelError:
        raise
    except ValueError as exc:
        raise ModelError(Problem(f"cannot use the FRF file: {exc}", file=str(frf))) from None


def run_update(model, frf, params, out_dir, *, objective="frequencies+shapes", pairing="auto",
               dofs=None, fmin=None, fmax=None, modes=None, max_order=40, regularization=None,
               min_strength=0.01, min_confidence=0.5, overrides=None) -> UpdateJob:
    """Update the parameters of the file ``params`` of ``model`` (a Model, or a model file /
    shipped name loaded with ``overrides``) against the measured FRF file ``frf`` and write the
    report into ``out_dir`` (see the module docstring; the options are those of ``windmill
    update``). Bad input is a ModelError (nothing computed); a refused pairing or an update that
    did not converge is returned (``success`` False, the report written)."""
    from windmill_fe.results import FRF
    from windmill_fe.updating.correlation import mac
    from windmill_fe.updating.extraction import extract_modes
    from windmill_fe.updating.parameters import read_measurement, read_parameters
    from windmill_fe.updating.report import write_report
    from windmill_fe.updating.update import modal_frf, update

    check_update_inputs(frf, params, out_dir, fmin=fmin, fmax=fmax,
                        regularization=regularization, min_strength=min_strength,
                        min_confidence=min_confidence, modes=modes, max_order=max_order)
    if isinstance(model, (str, Path)):
        from windmill_fe.io import load_model
        model = load_model(model, overrides=overrides or None)
    elif overrides:
        raise ValueError("overrides apply to a model given by name or file, not to a Model")
    parameters = read_parameters(params)
    mmap = read_measurement(params)
    measured = measured_frf(frf, params, mmap)
    f = np.asarray(measured.frequencies)
    fmin = fmin if fmin is not None else float(f[f > 0].min())
    fmax = fmax if fmax is not None else float(f.max())
    names = {d for _, d in measured.outputs} | {d for _, d in measured.inputs}
    if dofs:
        dofs = tuple(dofs)
    else:
        planes = {PLANES.get(d) for d in names}
        if len(planes) != 1 or None in planes:
            raise ModelError(Problem(f"the FRF's DOFs ({', '.join(sorted(names))}) do not "
                                     "lie in one bending plane: give --dofs", file=str(frf)))
        dofs = planes.pop()
    try:
        estimate = extract_modes(measured, fmin=fmin, fmax=fmax, n_modes=modes,
                                 max_order=max_order)
    except ValueError as exc:
        raise ModelError(Problem(f"modal extraction failed: {exc}", file=str(frf))) from None
    try:
        res = update(model, estimate, parameters, objective=objective, frf=measured,
                     dofs=dofs, fmin=fmin, fmax=fmax, pairing=pairing,
                     regularization=regularization, min_strength=min_strength,
                     min_confidence=min_confidence)
    except ValueError as exc:
        if isinstance(exc, ModelError):
            raise
        raise ModelError(Problem(str(exc), file=str(params))) from None
    lines_f = f[(f >= fmin) & (f <= fmax) & (f > 0)]
    z = res.modal_damping
    frfs = {}
    for label, m in (("model before", res.modes_before), ("model after", res.modes)):
        H = modal_frf(m, measured.inputs, measured.outputs, lines_f, z, measured.kind)
        frfs[label] = FRF(lines_f, H, measured.kind, list(measured.inputs),
                          list(measured.outputs), "modal")
    band = measured.band(fmin, fmax) if hasattr(measured, "band") else measured
    rows = res.modes.rows(estimate.outputs)
    n_show = min(len(res.modes.lam) - res.modes.n_rigid, len(res.f_measured) + 3)
    paired = np.isin(estimate.frequency_hz, res.f_measured)   # weak poles left out
    M = mac(np.asarray(estimate.shapes)[:, paired],
            res.modes.Phi[rows][:, res.modes.flexible[:n_show]])
    files = write_report(res, out_dir, measured_frf=band, model_frfs=frfs,
                         estimate=estimate, mac_after=M,
                         f_model=res.modes.frequency_hz[:n_show],
                         title=f"Updating {model.name} against {frf}")
    return UpdateJob(model, res, estimate, fmin, fmax, files)
