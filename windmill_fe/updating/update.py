"""Sensitivity-based FE model updating against measured modes or FRFs.

``update(model, measured, params, objective=...)`` minimises ½‖r(p)‖² with
``scipy.optimize.least_squares`` (trust-region reflective, bounds, parameters scaled by their
``scale``: x = p / scale):

* ``"frequencies"``: r_k = w_k (f_k(p) − f̃_k) / f̃_k over the paired modes (MAC + frequency
  assignment, re-paired at every evaluation);
* ``"frequencies+shapes"``: plus w_s (s_k φ̂_k(p) − ψ̂_k) with φ̂ = φ_o/‖φ_o‖ the model shape at
  the measured DOFs, ψ̂ the (real-normalised) measured shape, s_k = sign(φ̂_kᵀψ̂_k);
  dφ̂ = (I − φ̂φ̂ᵀ) dφ_o / ‖φ_o‖;
* ``"frf"``: r = w (H(p, ω) − H̃(ω)) / |H̃(ω)| (real and imaginary parts) on the lines in
  [fmin, fmax], H by modal synthesis of all block modes with modal damping ζ_k taken from the
  measured modes (rigid-body modes: −φφᵀ/ω²); Jacobian by forward differences.

The modal objectives use the analytic Jacobian of :mod:`.sensitivities`. Tikhonov
regularisation adds √α (x − x₀). The parameter covariance is σ² (JᵀJ)⁻¹ (J in parameter units,
without the regularisation rows), σ the given noise level of one residual or the estimate
√(2 cost / (m − n)).

Modal damping (``write_damping``): "modal" (default) writes the measured damping ratios into
the updated model's ``modal_damping:`` (docs/model-format.md), one entry per paired mode keyed
by the updated model's paired frequency, plus ``default:`` their mean over the other flexible
mode clusters up to the highest paired one (as the FRF objective treats unpaired modes); the
beams' Rayleigh ``alpha``/``beta`` are set to 0 so that the paired modes of the written model
have exactly the measured ratios (other dampers, e.g. bearings, still add theirs). "rayleigh":
the previous behaviour, ζ(ω) = α/(2ω) + βω/2 fitted by non-negative least squares and written
to the beams' ``alpha``/``beta`` (the fit is in ``UpdateResult.rayleigh`` either way). Both
replace a ``modal_damping:`` the model already had. False: the damping of the model is left as
it is. The model's own ``modal_damping`` plays no part in the updating itself (M and K only).
"""
from __future__ import annotations

import copy
import dataclasses
import io as _io
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, Sequence

import numpy as np
from scipy.optimize import least_squares, nnls

from windmill_fe.io.overrides import parse_override
from windmill_fe.model import Model
from windmill_fe.progress import Progress
from windmill_fe.results import FRF, FRF_KIND_POWER, Result
from windmill_fe.updating.correlation import normalised_shapes, pair_modes, pairing_confidence
from windmill_fe.updating.parameters import ParameterSet
from windmill_fe.system.linalg import one_blas_thread
from windmill_fe.updating.sensitivities import BlockModes, ModalModel, frequency_sensitivity

OBJECTIVES = ("frequencies", "frequencies+shapes", "frf")


# ============================================================================ measured data

@dataclass
class ModalData:
    """Measured modes: ``frequency_hz`` (n,), ``damping_ratio`` (n,) or None, ``shapes``
    (n_dof, n) real or complex or None, ``dofs`` the (node, dof) of the shape rows."""

    frequency_hz: np.ndarray
    damping_ratio: np.ndarray | None = None
    shapes: np.ndarray | None = None
    dofs: list | None = None
    #: relative strength of each mode in (0, 1] (its resonance peak over the strongest one's,
    #: :meth:`~windmill_fe.updating.extraction.ModalEstimate.strength`), or None: unknown
    strength: np.ndarray | None = None

    def subset(self, keep) -> "ModalData":
        """The modes where the boolean mask ``keep`` is true."""
        keep = np.asarray(keep, bool)
        pick = lambda a: None if a is None else np.asarray(a)[keep]  # noqa: E731
        return ModalData(self.frequency_hz[keep], pick(self.damping_ratio),
                         None if self.shapes is None else self.shapes[:, keep], self.dofs,
                         pick(self.strength))

    def __post_init__(self):
        self.frequency_hz = np.asarray(self.frequency_hz, float).ravel()
        if self.frequency_hz.size == 0 or np.any(~(self.frequency_hz > 0)):
            raise ValueError(f"measured frequencies must be positive, found {self.frequency_hz}")
        n = self.frequency_hz.size
        if self.damping_ratio is not None:
            self.damping_ratio = np.asarray(self.damping_ratio, float).ravel()
            if self.damping_ratio.size != n:
                raise ValueError(f"{n} measured frequencies but {self.damping_ratio.size} "
                                 "damping ratios")
        if self.shapes is not None:
            self.shapes = np.asarray(self.shapes)
            if self.shapes.ndim != 2 or self.shapes.shape[1] != n:
                raise ValueError(f"measured shapes must be (n_dof, {n}), found "
                                 f"{self.shapes.shape}")
            if self.dofs is None or len(self.dofs) != self.shapes.shape[0]:
                raise ValueError("measured shapes need dofs: one (node, dof) label per row")
            self.dofs = [(int(a), str(b)) for a, b in self.dofs]
        if self.strength is not None:
            self.strength = np.asarray(self.strength, float).ravel()
            if self.strength.size != n:
                raise ValueError(f"{n} measured frequencies but {self.strength.size} "
                                 "strengths")


def as_modal_data(obj, dofs=None) -> ModalData:
    """ModalData from itself, or from any object with ``frequency_hz``, ``damping_ratio`` and
    ``shapes`` (e.g. :class:`windmill_fe.updating.extraction.ModalEstimate`), shape rows
    labelled by ``dofs`` (default: the object's ``dofs`` or ``outputs``)."""
    if isinstance(obj, ModalData):
        return obj
    if not hasattr(obj, "frequency_hz"):
        raise ValueError(f"measured modes: expected ModalData or an object with frequency_hz, "
                         f"found {type(obj).__name__}")
    shapes = getattr(obj, "shapes", None)
    labels = dofs or getattr(obj, "dofs", None) or getattr(obj, "outputs", None)
    if shapes is not None and labels is None:
        shapes = None
    strength = getattr(obj, "strength", None)
    strength = strength() if callable(strength) else strength
    return ModalData(np.asarray(obj.frequency_hz), getattr(obj, "damping_ratio", None),
                     shapes, labels, strength)


def peak_pick_modes(frf: FRF, fmin: float | None = None, fmax: float | None = None,
                    n_modes: int | None = None, prominence: float = 1.0) -> ModalData:
    """Modes by peak picking (a simple stand-in for a modal extraction): peaks of the summed
    |H| (prominence in ln|H|) in [fmin, fmax], refined by a parabola through ln|H| at the
    three lines around each; damping ζ = (f₂ − f₁)/(2 f_r) from the half-power points (linear
    interpolation); shapes from the quadrature response Im(H_receptance) of the first input at
    the peak line (rows labelled by the FRF's outputs)."""
    from scipy.signal import find_peaks
    f = np.asarray(frf.frequencies, float)
    lo = fmin if fmin is not None else f[f > 0].min()
    hi = fmax if fmax is not None else f.max()
    band = np.flatnonzero((f >= lo) & (f <= hi) & (f > 0))
    if band.size < 5:
        raise ValueError(f"peak picking needs at least 5 FRF lines in [{lo:g}, {hi:g}] Hz")
    rec = frf.to("receptance") if frf.kind != "receptance" else frf
    S = np.sum(np.abs(np.asarray(frf.H)[band]), axis=(1, 2))
    lnS = np.log(np.maximum(S, 1e-300))
    pk, props = find_peaks(lnS, prominence=prominence)
    pk = pk[(pk > 0) & (pk < band.size - 1)]
    if n_modes is not None:
        pk = np.sort(pk[np.argsort(-lnS[pk])[:n_modes]])
    if pk.size == 0:
        raise ValueError(f"no resonance peak found in [{lo:g}, {hi:g}] Hz")
    fb = f[band]
    a, b, c = lnS[pk - 1], lnS[pk], lnS[pk + 1]
    den = a - 2 * b + c
    delta = np.where(den != 0, 0.5 * (a - c) / np.where(den != 0, den, 1.0), 0.0)
    df = np.gradient(fb)[pk]
    fr = fb[pk] + delta * df
    peak = b - 0.25 * (a - c) * delta
    half = peak - 0.5 * np.log(2.0)
    zeta = np.full(pk.size, np.nan)
    for j, k in enumerate(pk):  # per peak: a few lines each side (not a hot path)
        left = k
        while left > 0 and lnS[left] > half[j]:
            left -= 1
        right = k
        while right < band.size - 1 and lnS[right] > half[j]:
            right += 1
        if lnS[left] <= half[j] and lnS[right] <= half[j]:
            f1 = np.interp(half[j], [lnS[left], lnS[left + 1]], [fb[left], fb[left + 1]])
            f2 = np.interp(half[j], [lnS[right], lnS[right - 1]], [fb[right], fb[right - 1]])
            zeta[j] = (f2 - f1) / (2 * fr[j])
    shapes = np.imag(np.asarray(rec.H)[band][pk][:, :, 0]).T
    return ModalData(fr, zeta, shapes, list(frf.outputs))


# ============================================================================ model FRF

def modal_frf(modes: BlockModes, inputs: Sequence, outputs: Sequence, frequencies_hz,
              damping, kind: str = "receptance") -> np.ndarray:
    """H[f, out, in] by modal synthesis of every block mode:
    Σ_k φ_ok φ_ik / (λ_k − ω² + 2iζ_k √λ_k ω) (rigid modes: −φφᵀ/ω²); ``damping`` is ζ per
    flexible mode (or a scalar). ``kind`` as :class:`~windmill_fe.results.FRF`."""
    w = 2 * np.pi * np.asarray(frequencies_hz, float)
    if np.any(w <= 0):
        raise ValueError("modal FRF synthesis needs frequencies > 0 Hz (free-free rigid modes)")
    ri, ro = modes.rows(inputs), modes.rows(outputs)
    zeta = np.zeros(len(modes.lam))
    zeta[modes.n_rigid:] = damping
    wk = np.sqrt(modes.lam)
    den = modes.lam[None, :] - w[:, None] ** 2 + 2j * zeta[None, :] * wk[None, :] * w[:, None]
    H = np.einsum("ok,ik,fk->foi", modes.Phi[ro], modes.Phi[ri], 1.0 / den)
    return H * ((1j * w) ** FRF_KIND_POWER[kind])[:, None, None]


# ============================================================================ result

@dataclass(eq=False)
class UpdateResult(Result):
    """Outcome of :func:`update`. Frequencies [Hz] of the measured modes and of their paired
    model modes before and after updating; MAC of the pairs (NaN without measured shapes);
    parameter values with their standard deviations from the covariance σ²(JᵀJ)⁻¹; the
    updated model as YAML text (:meth:`write_model`)."""

    names: list
    kinds: list
    initial: np.ndarray
    values: np.ndarray
    std: np.ndarray
    covariance: np.ndarray
    objective: str
    success: bool
    message: str
    nfev: int
    cost: float
    sigma: float
    f_measured: np.ndarray
    f_before: np.ndarray
    f_after: np.ndarray
    mac_before: np.ndarray
    mac_after: np.ndarray
    damping_measured: np.ndarray
    rayleigh: list
    model_yaml: str = ""
    dofs: list = field(default_factory=list)
    #: how the measured damping went into ``model_yaml``: "modal", "rayleigh" or ""
    damping_written: str = ""
    #: confidence in [0, 1] of each final pair (correlation.pairing_confidence), None: old file
    confidence: np.ndarray | None = None
    #: measured modes left out before pairing: one message each (frequency, reason)
    excluded: list = field(default_factory=list)
    #: False when a final pair is ambiguous or weak (then ``success`` is False too)
    pairing_ok: bool = True

    _arrays: ClassVar = ("initial", "values", "std", "covariance", "f_measured", "f_before",
                         "f_after", "mac_before", "mac_after", "damping_measured",
                         "confidence")

    @property
    def error_before(self) -> np.ndarray:
        return (self.f_before - self.f_measured) / self.f_measured

    @property
    def error_after(self) -> np.ndarray:
        return (self.f_after - self.f_measured) / self.f_measured

    def parameter(self, name: str) -> float:
        if name not in self.names:
            raise ValueError(f"no parameter {name!r}; parameters: {', '.join(self.names)}")
        return float(self.values[self.names.index(name)])

    def table(self) -> str:
        """Markdown tables: parameters, then paired modes before/after."""
        lines = ["| parameter | kind | initial | updated | std | change |",
                 "|---|---|---|---|---|---|"]
        for n, k, a, b, s in zip(self.names, self.kinds, self.initial, self.values, self.std):
            lines.append(f"| {n} | {k} | {a:.6g} | {b:.6g} | {s:.3g} | "
                         f"{100 * (b / a - 1):+.2f} % |")
        lines += ["", "| mode | measured [Hz] | before [Hz] | error | MAC | after [Hz] | error "
                      "| MAC | damping ratio | pairing confidence |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        num = lambda v, fmt: "–" if not np.isfinite(v) else format(v, fmt)  # noqa: E731
        conf = (np.asarray(self.confidence, float) if self.confidence is not None
                else np.full(len(self.f_measured), np.nan))
        for k in range(len(self.f_measured)):
            z = self.damping_measured[k] if self.damping_measured.size else np.nan
            c = conf[k] if k < conf.size else np.nan
            lines.append(f"| {k + 1} | {self.f_measured[k]:.5g} | {self.f_before[k]:.5g} | "
                         f"{100 * self.error_before[k]:+.2f} % | {num(self.mac_before[k], '.3f')} "
                         f"| {self.f_after[k]:.5g} | {100 * self.error_after[k]:+.2f} % | "
                         f"{num(self.mac_after[k], '.3f')} | {num(z, '.4g')} | "
                         f"{num(c, '.2f')} |")
        if self.excluded:
            lines += ["", "Measured modes not paired:"] + [f"- {e}" for e in self.excluded]
        return "\n".join(lines)

    def write_model(self, path) -> Path:
        """Write the updated model (YAML) to ``path``; it loads with ``load_model``."""
        if not self.model_yaml:
            raise ValueError("this result has no model YAML (the model was built in Python)")
        from windmill_fe.io.atomic import write_text
        return write_text(Path(path), self.model_yaml)


# ============================================================================ update

def _rayleigh(f_hz, zeta) -> list:
    """[α, β] ≥ 0 of ζ(ω) = α/(2ω) + βω/2 fitted to measured damping (least squares)."""
    w = 2 * np.pi * np.asarray(f_hz)
    A = np.column_stack([0.5 / w, 0.5 * w])
    s = np.array([w.min() * 2, 2 / w.max()])  # column scaling for a well-posed NNLS
    coef, _ = nnls(A * s, np.asarray(zeta))
    return [float(coef[0] * s[0]), float(coef[1] * s[1])]


def _beam_entries(model: Model, raw: dict):
    """The raw YAML entries of the elements with Rayleigh ``alpha``/``beta`` keys (beams)."""
    seen = set()
    for el in model.elements:
        fields = getattr(type(el), "fields", {})
        yp = getattr(el, "yaml_path", None)
        if yp and "alpha" in fields and "beta" in fields:
            i = parse_override(yp + "=0")[0][1]
            if i not in seen:
                seen.add(i)
                yield raw["elements"][i]


def _modal_damping_yaml(model: Model, raw: dict, f_paired, zeta) -> tuple[dict, list]:
    """``modal_damping:`` of the updated model: the measured ζ of each paired mode keyed by its
    model frequency [Hz] (9 digits), ``default`` their mean over the other flexible clusters
    up to the highest paired one; and the header lines. ``raw`` is the written-back tree."""
    from windmill_fe.system.assembly import MODAL_CLUSTER_RTOL, assemble
    from windmill_fe.io.loader import load_model
    zeta, f_paired = np.asarray(zeta, float), np.asarray(f_paired, float)
    ok = np.isfinite(f_paired) & (zeta >= 0) & (zeta < 1)  # NaN / unphysical: not written
    f, z = f_paired[ok], zeta[ok]
    o = np.argsort(f)
    f, z = f[o], z[o]
    # measured modes paired with copies of one repeated frequency (y and z of an isotropic
    # rotor, dofs=None) share one entry: the mean of their ratios
    group = np.cumsum(np.r_[True, np.diff(f) > MODAL_CLUSTER_RTOL * f[1:]]) - 1 if f.size \
        else np.zeros(0, int)
    n_groups = int(group.max(initial=-1)) + 1
    ratios = [{"frequency": f"{f[group == g].mean():.9g} Hz",
               "ratio": float(z[group == g].mean())} for g in range(n_groups)]
    md = {"ratios": ratios}
    header = ["measured modal damping written to modal_damping (the beams' Rayleigh alpha, "
              "beta set to 0):"]
    header += [f"  {r['frequency']}: zeta = {r['ratio']:.5g}" for r in ratios]
    header += [f"  not written (not a damping ratio in [0, 1)): {fk:.6g} Hz, zeta = {zk:.5g}"
               for fk, zk in zip(f_paired[~ok], zeta[~ok])]
    if not ratios:
        return md, header
    # the cluster index of the highest paired mode in the full model (all DOFs, speed 0)
    probe = copy.deepcopy(raw)
    probe["modal_damping"] = md
    table = assemble(load_model(model.source, text=_dump_yaml(probe, []))).modal_damping
    paired = {int(np.argmin(np.abs(table.frequency_hz - float(r["frequency"][:-3]))))
              for r in ratios}
    top = max(paired) + 1
    if top > len(paired):  # some clusters below the top are not paired
        md["default"] = float(np.mean([r["ratio"] for r in ratios]))
        md["modes"] = top
        header.append(f"  the other flexible modes of the lowest {top} clusters: zeta = "
                      f"{md['default']:.5g} (the mean)")
    return md, header


def _dump_yaml(raw: dict, header: Sequence[str]) -> str:
    import yaml
    buf = _io.StringIO()
    for h in header:
        buf.write(f"# {h}\n")
    yaml.safe_dump(raw, buf, sort_keys=False, default_flow_style=None, width=100)
    return buf.getvalue()


class _Objective:
    """Residuals and Jacobian in scaled variables x = p / scale, cached per x."""

    def __init__(self, mm: ModalModel, data: ModalData | None, frf: FRF | None, objective,
                 weights, reg, x0, n_candidates, fmin, fmax, damping, pairing="auto",
                 progress: Progress | None = None):
        self.mm, self.data, self.frf, self.objective = mm, data, frf, objective
        self.progress = progress  # reports each new evaluation (windmill_fe.progress)
        self.n_eval = 0
        self.pset = mm.pset
        self.scale = self.pset.scale
        self.reg, self.x0 = reg, x0
        self.n_cand = n_candidates
        w = dict(weights or {})
        unknown = set(w) - {"frequencies", "shapes", "frf"}
        if unknown:
            raise ValueError(f"unknown weights {sorted(unknown)}; expected frequencies, shapes, "
                             "frf (scalars, or per-mode arrays for frequencies/shapes)")
        self.w_f = np.broadcast_to(np.asarray(w.get("frequencies", 1.0), float),
                                   (len(data.frequency_hz),)) if data is not None else None
        self.w_s = float(w.get("shapes", 1.0))
        self.w_h = float(w.get("frf", 1.0))
        self.damping = damping
        if pairing not in ("auto", "order"):
            raise ValueError(f"pairing must be 'auto' (MAC, or frequency with < 2 measured "
                             f"DOFs) or 'order' (k-th with k-th), found {pairing!r}")
        self.order = pairing == "order"
        if data is not None and objective == "frequencies+shapes":
            if data.shapes is None:
                raise ValueError("objective 'frequencies+shapes' needs measured shapes")
            self.rows = None  # set on first solve (needs the block)
            self.psi = normalised_shapes(data.shapes)
        if frf is not None:
            f = np.asarray(frf.frequencies, float)
            lo = fmin if fmin is not None else (f[f > 0].min() if np.any(f > 0) else 0)
            hi = fmax if fmax is not None else f.max()
            self.lines = np.flatnonzero((f >= lo) & (f <= hi) & (f > 0))
            if self.lines.size == 0:
                raise ValueError(f"no FRF line in [{lo:g}, {hi:g}] Hz")
            self.H_meas = np.asarray(frf.H)[self.lines]
            self.f_lines = f[self.lines]
            mag = np.abs(self.H_meas)
            self.norm = np.where(mag > 0, mag, np.inf)
        self._x = None

    # ---------------------------------------------------------------- evaluation
    def evaluate(self, x, need_jac=True):
        """(r, J or None) at scaled x; the eigen-solution of the last x is reused, so that the
        Jacobian after a residual at the same point costs the sensitivities only."""
        if self._x is None or not np.array_equal(x, self._x):
            values = x * self.scale
            self._x, self._J = x.copy(), None
            self._state = (values,) + self.mm.solve(values)[1:]
            self._r = None
        values, system, modes = self._state
        if self._r is not None and (self._J is not None or not need_jac
                                    or self.objective == "frf"):
            return self._r, self._J
        if self.objective == "frf":
            r, J = self._frf_residual(modes), None
        else:
            r, J = self._modal(values, system, modes, need_jac)
        if self.reg:
            r = np.concatenate([r, np.sqrt(self.reg) * (x - self.x0)])
            if J is not None:
                J = np.vstack([J, np.sqrt(self.reg) * np.eye(len(x))])
        first = self._r is None
        self._r, self._J = r, J
        if first:
            self.n_eval += 1
            bar = self.progress
            if bar is not None and bar.on:
                vals = " ".join(f"{n}={v:.6g}" for n, v in zip(self.pset.names, values))
                bar.set(self.n_eval, f"cost {0.5 * float(r @ r):.6g}  {vals}")
        return r, J

    def pairing(self, modes: BlockModes):
        fa = modes.frequency_hz[:self.n_cand]
        flex = modes.flexible[:self.n_cand]
        Sa = Sm = None
        if self.data.shapes is not None:
            rows = modes.rows(self.data.dofs)
            Sa, Sm = modes.Phi[rows][:, flex], self.data.shapes
        return pair_modes(self.data.frequency_hz, fa, Sm, Sa, order=self.order), flex

    def confidence(self, modes: BlockModes, pr) -> np.ndarray:
        """:func:`~.correlation.pairing_confidence` of the pairing ``pr`` on ``modes``."""
        fa = modes.frequency_hz[:self.n_cand]
        Sa = Sm = None
        if self.data.shapes is not None:
            flex = modes.flexible[:self.n_cand]
            Sa, Sm = modes.Phi[modes.rows(self.data.dofs)][:, flex], self.data.shapes
        return pairing_confidence(self.data.frequency_hz, fa, pr.model_index, Sm, Sa)

    def _modal(self, values, system, modes, need_jac):
        pr, flex = self.pairing(modes)
        sel = flex[pr.model_index]
        fm = self.data.frequency_hz
        fa = pr.frequency_model
        r = [self.w_f * (fa - fm) / fm]
        J = None
        shapes = self.objective == "frequencies+shapes"
        if need_jac:
            dlam, dPhi = self.mm.sensitivities(values, system, modes, sel, vectors=shapes)
            df = frequency_sensitivity(modes.lam[sel], dlam)  # (n_sel, n_p), Hz per unit p
            J = [(self.w_f / fm)[:, None] * df * self.scale[None, :]]
        if shapes:
            rows = modes.rows(self.data.dofs)
            phi = modes.Phi[rows][:, sel]
            nrm = np.linalg.norm(phi, axis=0)
            ph = phi / nrm
            s = np.sign(np.sum(ph * self.psi, axis=0))
            s[s == 0] = 1.0
            r.append((self.w_s * (s * ph - self.psi)).ravel(order="F"))
            if need_jac:
                dpo = dPhi[rows]  # (n_o, n_sel, n_p)
                proj = dpo - ph[:, :, None] * np.einsum("ok,okp->kp", ph, dpo)[None]
                dph = proj / nrm[None, :, None] * s[None, :, None]
                Js = self.w_s * dph * self.scale[None, None, :]
                J.append(np.transpose(Js, (1, 0, 2)).reshape(-1, len(values)))
        return np.concatenate(r), (np.vstack(J) if J is not None else None)

    def modal_damping(self, modes: BlockModes) -> np.ndarray:
        """ζ per flexible block mode: the measured ζ of the paired mode, else their mean."""
        n_flex = len(modes.lam) - modes.n_rigid
        if self.data is None or self.data.damping_ratio is None:
            if self.damping is None:
                raise ValueError("the FRF objective needs modal damping: measured modes with "
                                 "damping ratios, or damping=<ζ>")
            return np.broadcast_to(np.asarray(self.damping, float), (n_flex,)).copy()
        z = np.full(n_flex, float(np.mean(self.data.damping_ratio)))
        pr = pair_modes(self.data.frequency_hz, modes.frequency_hz, order=self.order)
        z[pr.model_index] = self.data.damping_ratio
        return z

    def _frf_residual(self, modes):
        z = self.modal_damping(modes)
        H = modal_frf(modes, self.frf.inputs, self.frf.outputs, self.f_lines, z, self.frf.kind)
        d = (H - self.H_meas) / self.norm
        return self.w_h * np.concatenate([d.real.ravel(), d.imag.ravel()])

    def residual(self, x):
        return self.evaluate(x, need_jac=False)[0]

    def jacobian(self, x):
        return self.evaluate(x, need_jac=True)[1]


def _solve(obj: _Objective, objective, x0, lb, ub, max_nfev):
    if objective == "frf":  # forward differences of the modal synthesis
        return least_squares(obj.residual, x0, bounds=(lb, ub), method="trf", x_scale=1.0,
                             max_nfev=max_nfev, diff_step=1e-7)
    return least_squares(obj.residual, x0, jac=obj.jacobian, bounds=(lb, ub), method="trf",
                         x_scale=1.0, max_nfev=max_nfev, xtol=1e-12, ftol=1e-12, gtol=1e-12)


def _paired(obj: _Objective, modes):
    pr, flex = obj.pairing(modes)
    return pr.frequency_model, pr.mac


def update(model: Model, measured, params, *, objective: str = "frequencies",
           weights: dict | None = None, regularization: float | None = None,
           dofs: Sequence[str] | None = ("uy", "rz"), frf: FRF | None = None,
           fmin: float | None = None, fmax: float | None = None, damping=None,
           start=None, noise_sigma: float | None = None, n_candidates: int | None = None,
           max_nfev: int = 200, rigid_tol: float = 1e-5, pairing: str = "auto",
           write_damping: bool | str = "modal", progress: bool | None = None,
           min_strength: float = 0.01, min_confidence: float = 0.5,
           min_mac: float = 0.6) -> UpdateResult:
    """Update ``params`` of ``model`` so that it matches ``measured``.

    Parameters
    ----------
    model
        The model to update (a :class:`Model` loaded from YAML for write-back).
    measured
        Measured modes (:class:`ModalData` or an extraction result), or an FRF (``H[f, out,
        in]``, labels (node, dof)) for ``objective="frf"``.
    params
        :class:`UpdateParameter` list or a bound :class:`ParameterSet`.
    objective
        "frequencies", "frequencies+shapes" or "frf" (see the module docstring).
    weights
        ``{"frequencies": w or per-mode array, "shapes": w, "frf": w}``.
    regularization
        Tikhonov weight α on ‖x − x₀‖² (x scaled parameters, x₀ the start).
    dofs
        DOF names of the decoupled block the modes are computed on (default one bending
        plane, ``("uy", "rz")``); None for every DOF.
    frf
        The measured FRF when ``measured`` holds modes (FRF objective, report overlays).
    start
        Start values (default: the parameters' ``initial``).
    noise_sigma
        Standard deviation of one residual due to noise, for the covariance (default: estimated
        from the final residual).
    pairing
        "auto": MAC assignment (frequency only, order-preserving, with fewer than two measured
        DOFs); "order": the k-th measured with the k-th model mode of the block.
    write_damping
        How measured damping ratios go into the updated model YAML: "modal" (True, default:
        ``modal_damping:`` entries at the paired frequencies), "rayleigh" (the beams' alpha,
        beta) or False (see the module docstring).
    progress
        Report the evaluations (cost and parameter values) with :mod:`windmill_fe.progress`:
        None (default) on unless silenced (``--quiet``, ``WINDMILL_QUIET``), False off, True
        on even then.
    min_strength
        Measured modes with a known relative strength (``ModalData.strength``, e.g. from an
        extraction) below this are left unpaired before the update (weak or spurious poles;
        listed in ``UpdateResult.excluded``); 0 keeps all.
    min_confidence, min_mac
        The final pairing is refused (``success`` and ``pairing_ok`` False, the reason in
        ``message``) when a pair's confidence (:func:`~.correlation.pairing_confidence`) is
        below ``min_confidence`` or its MAC (≥ 2 measured DOFs) below ``min_mac``.
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"unknown objective {objective!r}; expected one of "
                         f"{', '.join(OBJECTIVES)}")
    if model.modal_damping is not None:
        # updating uses M and K only (damping comes from the measurements): skip the model's
        # modal damping, whose assembly needs a full eigen-solution per evaluation and whose
        # frequency entries need not match the trial models' modes
        model = dataclasses.replace(model, modal_damping=None)
    pset = params if isinstance(params, ParameterSet) else ParameterSet(list(params), model)
    if pset.model is not model:
        pset = ParameterSet(pset.params, model)
    data = None
    if isinstance(measured, FRF):
        frf = measured if frf is None else frf
    elif measured is not None:
        data = as_modal_data(measured)
    excluded = []
    if data is not None and data.strength is not None and min_strength > 0:
        weak = data.strength < min_strength
        excluded = [f"{f:.6g} Hz: strength {v:.2g} of the strongest mode < {min_strength:g} "
                    "(a weak or spurious pole: not paired)"
                    for f, v in zip(data.frequency_hz[weak], data.strength[weak])]
        if weak.all():
            raise ValueError(f"every measured mode is weaker than min_strength = "
                             f"{min_strength:g}: {'; '.join(excluded)}")
        if weak.any():
            data = data.subset(~weak)
            wf_ = (weights or {}).get("frequencies")
            if wf_ is not None and np.ndim(wf_) > 0:
                weights = {**weights, "frequencies": np.asarray(wf_, float)[~weak]}
    if objective != "frf" and data is None:
        raise ValueError(f"objective {objective!r} needs measured modes (frequency_hz, ...); "
                         "got an FRF: extract modes first or use objective='frf'")
    if objective == "frf" and frf is None:
        raise ValueError("objective 'frf' needs a measured FRF (measured=FRF or frf=FRF)")
    mm = ModalModel(pset, dofs, rigid_tol)
    n_meas = len(data.frequency_hz) if data is not None else 0
    n_cand = n_candidates or (n_meas + max(4, n_meas))
    x0 = (pset.initial if start is None else pset.check_values(start)) / pset.scale
    lb, ub = pset.lower / pset.scale, pset.upper / pset.scale
    if np.any(x0 < lb) or np.any(x0 > ub):
        raise ValueError("start values outside the parameter bounds")
    obj = _Objective(mm, data, frf, objective, weights, regularization or 0.0, x0, n_cand,
                     fmin, fmax, damping, pairing)
    _, sys0, modes0 = mm.solve(x0 * pset.scale)
    with Progress("update", unit="evaluation", enabled=progress) as bar, one_blas_thread():
        obj.progress = bar
        sol = _solve(obj, objective, x0, lb, ub, max_nfev)
        Jx = sol.jac if objective == "frf" else obj.jacobian(sol.x)
    values = sol.x * pset.scale
    n_reg = len(x0) if regularization else 0
    r = obj.residual(sol.x)
    r_data = r[:len(r) - n_reg] if n_reg else r
    Jd = np.asarray(Jx)[:len(r) - n_reg] if n_reg else np.asarray(Jx)
    m_, n_ = len(r_data), len(values)
    if noise_sigma is not None:
        sigma = float(noise_sigma)
    else:
        sigma = float(np.sqrt(np.sum(r_data ** 2) / (m_ - n_))) if m_ > n_ else np.nan
    Jp = Jd / pset.scale[None, :]
    try:
        cov = sigma ** 2 * np.linalg.inv(Jp.T @ Jp)
    except np.linalg.LinAlgError:
        cov = np.full((n_, n_), np.inf)
    std = np.sqrt(np.abs(np.diag(cov)))

    model1, sys1, modes1 = mm.solve(values)
    confidence, refused = None, []
    if data is not None:
        fb, mb = _paired(obj, modes0)
        fa, ma = _paired(obj, modes1)
        fm = data.frequency_hz
        zeta = data.damping_ratio if data.damping_ratio is not None else np.zeros(0)
        pr1, _ = obj.pairing(modes1)
        confidence = obj.confidence(modes1, pr1)
        f_all = modes1.frequency_hz[:obj.n_cand]
        for j in range(fm.size):   # a handful of modes
            k = int(pr1.model_index[j])
            near = ", ".join(f"{f_all[i]:.6g}" for i in (k - 1, k + 1) if 0 <= i < f_all.size)
            if confidence[j] < min_confidence:
                refused.append(f"measured mode {j + 1} ({fm[j]:.6g} Hz) ↔ model mode "
                               f"{fa[j]:.6g} Hz: confidence {confidence[j]:.2f} < "
                               f"{min_confidence:g} (model neighbours {near} Hz)")
            elif np.isfinite(ma[j]) and ma[j] < min_mac:
                refused.append(f"measured mode {j + 1} ({fm[j]:.6g} Hz) ↔ model mode "
                               f"{fa[j]:.6g} Hz: MAC {ma[j]:.2f} < {min_mac:g}")
    else:
        fm = fb = fa = mb = ma = zeta = np.zeros(0)
    message = str(sol.message)
    if refused:
        message = ("pairing refused (ambiguous or weak): " + "; ".join(refused)
                   + f" [optimiser: {message}]")
    rayleigh: list = []
    yaml_text = ""
    written = ""
    mode = "modal" if write_damping is True else (write_damping or "")
    if mode not in ("", "modal", "rayleigh"):
        raise ValueError(f"write_damping must be 'modal', 'rayleigh' or False, found "
                         f"{write_damping!r}")
    ok = np.isfinite(zeta)
    if ok.sum() >= 1:
        rayleigh = _rayleigh(np.asarray(fm)[ok], np.asarray(zeta)[ok])
    if model.raw is not None:
        raw = pset.write_back(values)
        header = [f"updated by windmill_fe.updating.update ({objective}) from "
                  f"{model.source or model.name}"]
        header += [f"  {n} = {v:.9g} (std {s:.3g}, initial {a:.9g})"
                   for n, v, s, a in zip(pset.names, values, std, pset.initial)]
        if mode == "modal" and np.any((zeta >= 0) & (zeta < 1)):
            for entry in _beam_entries(model, raw):
                entry["alpha"], entry["beta"] = 0.0, 0.0
            raw.pop("modal_damping", None)
            raw["modal_damping"], lines = _modal_damping_yaml(model, raw, fa, zeta)
            header += lines
            written = "modal"
        elif mode == "rayleigh" and rayleigh:
            raw.pop("modal_damping", None)  # replaced by the Rayleigh fit
            header.append("measured modal damping (Rayleigh fit written to the beams' alpha, "
                          "beta):")
            header += [f"  mode {k + 1}: {f:.6g} Hz, zeta = {z:.5g}"
                       for k, (f, z) in enumerate(zip(fm, zeta))]
            header.append(f"  alpha = {rayleigh[0]:.6g} 1/s, beta = {rayleigh[1]:.6g} s")
            for entry in _beam_entries(model, raw):
                entry["alpha"], entry["beta"] = rayleigh
            written = "rayleigh"
        yaml_text = _dump_yaml(raw, header)
    res = UpdateResult(names=pset.names, kinds=[p.kind for p in pset.params],
                       initial=pset.initial, values=values, std=std, covariance=cov,
                       objective=objective, success=bool(sol.success) and not refused,
                       message=message,
                       nfev=int(sol.nfev), cost=float(sol.cost), sigma=sigma,
                       f_measured=np.asarray(fm, float), f_before=np.asarray(fb, float),
                       f_after=np.asarray(fa, float), mac_before=np.asarray(mb, float),
                       mac_after=np.asarray(ma, float), damping_measured=np.asarray(zeta, float),
                       rayleigh=rayleigh, model_yaml=yaml_text,
                       dofs=list(dofs) if dofs is not None else [], damping_written=written,
                       confidence=confidence, excluded=excluded, pairing_ok=not refused)
    res.model = model1  # the updated model object (not saved)
    res.modes = modes1
    res.modes_before = modes0
    res.modal_damping = obj.modal_damping(modes1) if (data is not None and data.damping_ratio
                                                       is not None) or damping is not None \
        else None
    return res


__all__ = ["update", "UpdateResult", "ModalData", "as_modal_data", "modal_frf",
           "peak_pick_modes", "OBJECTIVES"]
