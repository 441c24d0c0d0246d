"""The measured FRF type: :class:`MeasuredFRF` (H[f, out, in] with coherence, coordinates,
file directions and estimation metadata, as :class:`windmill_fe.results.FRF`), the
:class:`MeasurementError` every measured-data fault raises, and :func:`relabel` (file channels
placed on model DOFs).

Conventions. ``outputs`` / ``inputs`` are (node, DOF) labels exactly like an FE
:class:`~windmill_fe.results.FRF` (DOF ``"ux" … "rz"`` in the global axes), so a measured and
a computed FRF can be compared entry by entry. A file's direction sign (UFF ``-3`` = −Z) is
folded into H on reading, so H is always per positive DOF; ``directions`` keeps what the file
said for each output (``"+uz"``, ``"-uz"`` …) and :func:`write_uff` writes it back.

Every fault in a file raises :class:`MeasurementError` (a ValueError) naming the file and the
fault: what was expected and what was found.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np

from windmill_fe.results import FRF, FRF_KIND_POWER, dofs_from_json

class MeasurementError(ValueError):
    """A measured-data file or signal is faulty: ``file`` (may be "") and ``fault``."""

    def __init__(self, file, fault: str):
        self.file, self.fault = str(file) if file else "", fault
        super().__init__(f"{self.file}: {fault}" if self.file else fault)


# ============================================================================ MeasuredFRF

@dataclass(eq=False)
class MeasuredFRF(FRF):
    """Measured FRFs H[f, out, in] at ``frequencies`` [Hz] (see :class:`FRF`), plus

    ``coherence`` (same shape as H, real in [0, 1], or None); ``coordinates`` (n_out, 3) [m]
    of the response points or None; ``directions`` the file's signed direction of each output
    (``"+uz"`` …, or None: all positive); ``source`` the file it came from; ``estimator``
    ("H1", "H2", "" if unknown); ``n_averages`` the number of averaged records; and
    ``window_tau`` [s] the time constant of an exponential window w(t) = exp(−(t − t0)/τ) applied
    to force and response (0: none). That window moves every pole by exactly −1/τ along the
    real axis, H_w(ω) = H(ω − i/τ), so :func:`~windmill_fe.updating.extraction.extract_modes`
    adds 1/τ back to Re λ.
    """

    coherence: np.ndarray | None = None
    coordinates: np.ndarray | None = None
    directions: list | None = None
    source: str = ""
    estimator: str = ""
    n_averages: int = 1
    window_tau: float = 0.0

    _arrays: ClassVar = ("frequencies", "H", "coherence", "coordinates")
    _decode: ClassVar = {"inputs": dofs_from_json, "outputs": dofs_from_json}

    def __post_init__(self):
        self.frequencies = np.asarray(self.frequencies, dtype=float)
        self.H = np.asarray(self.H)
        if self.H.ndim != 3 or self.H.shape[0] != self.frequencies.shape[0]:
            raise MeasurementError(self.source, f"H must have shape (n_freq, n_out, n_in) with "
                                   f"n_freq = {self.frequencies.shape[0]}; found {self.H.shape}")
        self.inputs, self.outputs = dofs_from_json(self.inputs), dofs_from_json(self.outputs)
        if self.H.shape[1:] != (len(self.outputs), len(self.inputs)):
            raise MeasurementError(self.source, f"H has {self.H.shape[1]} outputs × "
                                   f"{self.H.shape[2]} inputs but {len(self.outputs)} output "
                                   f"and {len(self.inputs)} input labels were given")
        if self.kind not in FRF_KIND_POWER:
            raise MeasurementError(self.source, f"unknown FRF kind {self.kind!r}; expected one "
                                   f"of {', '.join(FRF_KIND_POWER)}")
        if self.coherence is not None:
            self.coherence = np.asarray(self.coherence, dtype=float)
            if self.coherence.shape != self.H.shape:
                raise MeasurementError(self.source, f"coherence shape {self.coherence.shape} "
                                       f"differs from H shape {self.H.shape}")
        if self.coordinates is not None:
            self.coordinates = np.asarray(self.coordinates, dtype=float)
            if self.coordinates.shape != (len(self.outputs), 3):
                raise MeasurementError(self.source, f"coordinates must be (n_out, 3) = "
                                       f"({len(self.outputs)}, 3); found "
                                       f"{self.coordinates.shape}")
        if self.directions is not None:
            self.directions = [str(d) for d in self.directions]
            if len(self.directions) != len(self.outputs):
                raise MeasurementError(self.source, f"{len(self.directions)} directions for "
                                       f"{len(self.outputs)} outputs")
        check_finite(self.frequencies, self.H, self.source)

    @classmethod
    def from_frf(cls, frf: FRF, **kw) -> "MeasuredFRF":
        """A MeasuredFRF holding the values of any :class:`FRF` (e.g. ``linear.frf``)."""
        base = dict(frequencies=np.array(frf.frequencies, float), H=np.array(frf.H),
                    kind=frf.kind, inputs=list(frf.inputs), outputs=list(frf.outputs),
                    method=kw.pop("method", getattr(frf, "method", "measured")),
                    speed=float(getattr(frf, "speed", 0.0)))
        for name in ("coherence", "coordinates", "directions", "source", "estimator",
                     "n_averages", "window_tau"):
            if hasattr(frf, name):
                base[name] = getattr(frf, name)
        base.update(kw)
        return cls(**base)

    def _with(self, **kw) -> "MeasuredFRF":
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d.update(kw)
        return type(self)(**d)

    def to(self, kind: str) -> "MeasuredFRF":
        """The same measurement as another kind (factor (iω)^p per step, see :meth:`FRF.to`);
        coherence, coordinates and metadata are kept (coherence does not depend on kind)."""
        base = FRF.to(self, kind)
        return self._with(H=base.H, kind=kind, frequencies=self.frequencies.copy())

    def band(self, fmin: float | None = None, fmax: float | None = None) -> "MeasuredFRF":
        """The lines with fmin ≤ f ≤ fmax [Hz]."""
        f = self.frequencies
        keep = np.ones(f.shape, bool)
        if fmin is not None:
            keep &= f >= fmin
        if fmax is not None:
            keep &= f <= fmax
        if keep.sum() < 2:
            raise MeasurementError(self.source, f"band [{fmin}, {fmax}] Hz holds fewer than "
                                   f"2 of the lines ({f[0]:.6g} … {f[-1]:.6g} Hz)")
        coh = None if self.coherence is None else self.coherence[keep]
        return self._with(frequencies=f[keep], H=self.H[keep], coherence=coh)


def relabel(frf: FRF, outputs, inputs) -> "MeasuredFRF":
    """``frf`` with its k-th output (input) placed on the model DOF of ``outputs[k]``
    (``inputs[k]``): objects with ``node``, ``dof``, ``sign`` (a
    :class:`~windmill_fe.updating.parameters.MeasuredChannel`), the signs folded into H
    (H_model = s_out s_in H_file), ``directions`` the positive model DOFs. The counts must
    match the file's (MeasurementError naming both)."""
    m = frf if isinstance(frf, MeasuredFRF) else MeasuredFRF.from_frf(frf)
    outputs, inputs = list(outputs), list(inputs)
    if len(outputs) != len(m.outputs) or len(inputs) != len(m.inputs):
        raise MeasurementError(m.source, f"the measurement map gives {len(outputs)} output(s) "
                               f"and {len(inputs)} input(s); the file has {len(m.outputs)} "
                               f"output(s) ({_names(m.outputs)}) and {len(m.inputs)} input(s) "
                               f"({_names(m.inputs)})")
    so = np.array([float(c.sign) for c in outputs])
    si = np.array([float(c.sign) for c in inputs])
    H = np.asarray(m.H) * so[None, :, None] * si[None, None, :]
    return m._with(H=H, outputs=[(int(c.node), str(c.dof)) for c in outputs],
                   inputs=[(int(c.node), str(c.dof)) for c in inputs],
                   directions=[f"+{c.dof}" for c in outputs])


def _names(labels):
    return ", ".join(f"{n}:{d}" for n, d in labels)


def check_finite(freq, H, source, what=""):
    """NaN/inf in the frequency axis or H → MeasurementError naming the first bad entry."""
    if not np.all(np.isfinite(freq)):
        k = int(np.flatnonzero(~np.isfinite(freq))[0])
        raise MeasurementError(source, f"{what}frequency axis has a non-finite value at line "
                               f"{k} ({freq[k]})")
    bad = ~np.isfinite(H)
    if bad.any():
        k, o, i = (int(v) for v in np.argwhere(bad)[0])
        raise MeasurementError(source, f"{what}H has {int(bad.sum())} NaN/inf values; first "
                               f"at {freq[k]:.6g} Hz (line {k}), output {o}, input {i}")
    if freq.size > 1 and not np.all(np.diff(freq) > 0):
        k = int(np.flatnonzero(np.diff(freq) <= 0)[0])
        raise MeasurementError(source, f"{what}frequency axis is not strictly increasing at "
                               f"line {k + 1} ({freq[k]:.6g} → {freq[k + 1]:.6g} Hz)")


__all__ = ["MeasuredFRF", "MeasurementError", "relabel", "check_finite"]
