"""Modal extraction from measured FRFs: poly-reference LSCF poles over model orders, automatic
stable-pole selection, LSFD residues and mode shapes.

Poles (pLSCF, "PolyMAX"). In the band [fmin, fmax] each output row o of H (n_out × n_in) is
modelled by a right matrix fraction in z = exp(iω Δt), Δt = 1/(2 fmax):

    H_o(ω) ≈ B_o(z) A(z)^{-1},   B_o(z) = Σ_{r=0}^{p} z^r β_{o,r} (1 × n_in),
    A(z) = Σ_{r=0}^{p} z^r α_r (n_in × n_in),   α_p = I,

with real coefficients. The linearised error B_o − H_o A is minimised in least squares; the
β_o are eliminated in closed form through the reduced normal equations
M = Σ_o (T_o − S_oᵀ R⁻¹ S_o), where R, S_o, T_o are Toeplitz in the coefficient index, built
from the lag sums Σ_k z_k^d, Σ_k z_k^d H_k and Σ_k z_k^d conj(H_k) H_kᵀ (one vectorized pass
over lines and outputs; each model order is a leading block of these). The poles z_r are the
eigenvalues of the block companion matrix of the α_rᵀ, λ_r = ln(z_r)/Δt [rad/s], and the
companion eigenvectors give the participation factors. Each output's FRF is scaled to unit
RMS first so that every output weighs alike.

Stabilisation. A pole of order p is stable in frequency (damping) when one of order p − 1 lies
within ``tol_frequency`` (``tol_damping``) relative distance, and in vector when, with several
inputs, the participation vectors also have MAC ≥ ``tol_mac``. The fully stable poles are
grouped by frequency (a new group where neighbours differ by more than ``cluster_tol``,
relative); a group that appears in at least ``min_count`` orders is a physical mode (the
``n_modes`` most persistent ones if given), represented by the median of its poles.

Residues (LSFD). With the poles fixed, every FRF is fitted by (receptance form, times
(iω)^q for the FRF's kind, q = 0, 1, 2)

    H(ω) = Σ_r [R_r/(iω − λ_r) + conj(R_r)/(iω − conj λ_r)] + LR/(iω)² + UR

in real least squares (real and imaginary parts stacked), all FRF pairs in one solve;
LR and UR are real lower/upper residuals. The mode shape of mode r is the leading left
singular vector of its residue matrix R_r (n_out × n_in) — for one input simply R_r — scaled
so its largest entry is 1 (real).

A :class:`~windmill_fe.updating.measured.MeasuredFRF` estimated with an exponential window of
time constant τ has every pole shifted by −1/τ; the extraction adds 1/τ back to Re λ.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from windmill_fe.results import (FRF, FRF_KIND_POWER, EigenvalueMixin, Result, damping_ratio,
                                 dofs_from_json, frequency_hz, new_figure)
from windmill_fe.updating.measured_frf import MeasuredFRF, MeasurementError

#: stabilisation status codes of a pole
NEW, STABLE_F, STABLE_FD, STABLE = 0, 1, 2, 3
_STATUS = {NEW: "new", STABLE_F: "stable frequency", STABLE_FD: "stable frequency + damping",
           STABLE: "stable (frequency, damping, vector)"}


# ============================================================================ pLSCF poles

def _band(frf, fmin, fmax):
    f = np.asarray(frf.frequencies, float)
    src = getattr(frf, "source", "")
    if not (fmax > fmin >= 0):
        raise MeasurementError(src, f"need 0 ≤ fmin < fmax; found fmin = {fmin}, fmax = {fmax}")
    keep = (f >= fmin) & (f <= fmax)
    if keep.sum() < 8:
        raise MeasurementError(src, f"band {fmin:.6g}…{fmax:.6g} Hz holds {int(keep.sum())} "
                               f"lines of the FRF ({f[0]:.6g}…{f[-1]:.6g} Hz); need ≥ 8")
    H = np.asarray(frf.H)[keep]
    if not np.all(np.isfinite(H)):
        raise MeasurementError(src, "FRF has NaN/inf values in the band")
    return f[keep], H


def lscf_poles(frf: FRF, fmin: float, fmax: float, max_order: int = 60):
    """pLSCF poles for model orders p = 1 … ``max_order`` (module notes).

    Returns (orders, poles, participation, dt): lists, one entry per order, of the complex
    poles λ [rad/s] with Im λ > 0 (all roots, unfiltered), their participation vectors
    (n_poles, n_in), and the sampling time Δt = 1/(2 fmax) [s] of the z-domain model.
    """
    f, H = _band(frf, fmin, fmax)
    n_f, n_o, m = H.shape
    P = int(max_order)
    if P < 1:
        raise ValueError(f"max_order must be ≥ 1; found {max_order}")
    if (P + 1) * m > 2 * n_f * n_o:
        raise MeasurementError(getattr(frf, "source", ""), f"max_order {P} needs more "
                               f"lines than the {n_f} of the band")
    rms = np.sqrt(np.mean(np.abs(H) ** 2, axis=(0, 2)))               # per output
    Hn = H / np.where(rms > 0, rms, 1.0)[None, :, None]
    dt = 1.0 / (2.0 * fmax)
    z = np.exp(1j * 2 * np.pi * f * dt)                                # (n_f,)
    lags = np.arange(-P, P + 1)
    Zd = z[:, None] ** lags[None, :]                                   # (n_f, 2P+1)
    r_lag = Zd.sum(axis=0).real                                        # (2P+1,)
    c_lag = np.einsum("kd,koi->doi", Zd, Hn)                           # (2P+1, n_o, m)
    t_lag = np.einsum("kd,koi,koj->dij", Zd, np.conj(Hn), Hn)          # (2P+1, m, m)
    rs = np.arange(P + 1)
    D = rs[None, :] - rs[:, None] + P                                  # lag index of (r, s)
    R_full = r_lag[D]                                                  # (P+1, P+1)
    S_full = -c_lag.real[D]                                            # (P+1, P+1, n_o, m)
    S_full = np.moveaxis(S_full, 2, 0)                                 # (n_o, r, s, i)
    T_full = t_lag.real[D]                                             # (r, s, i, j)
    T_full = T_full.transpose(0, 2, 1, 3)                              # (r, i, s, j)
    orders, poles, parts = [], [], []
    for p in range(1, P + 1):   # model orders (each a small dense problem), not samples
        q = p + 1
        Rp = R_full[:q, :q]
        Sp = S_full[:, :q, :q, :].reshape(n_o, q, q * m)               # (n_o, r, (s,i))
        Tp = T_full[:q, :, :q, :].reshape(q * m, q * m)
        X = np.linalg.solve(Rp, np.moveaxis(Sp, 0, 1).reshape(q, n_o * q * m))
        X = X.reshape(q, n_o, q * m)
        Mp = Tp - np.einsum("roa,rob->ab", np.moveaxis(Sp, 0, 1), X)
        pm = p * m
        try:
            alpha = np.linalg.solve(Mp[:pm, :pm], -Mp[:pm, pm:])       # (p m, m)
        except np.linalg.LinAlgError:
            alpha = np.linalg.lstsq(Mp[:pm, :pm], -Mp[:pm, pm:], rcond=None)[0]
        # block companion of the α_rᵀ (left null vectors of A(z): participation factors)
        B = alpha.reshape(p, m, m).transpose(0, 2, 1)                  # B_r = α_rᵀ
        C = np.zeros((pm, pm))
        if p > 1:
            C[:-m, m:] = np.eye(pm - m)
        C[-m:, :] = -np.concatenate(list(B), axis=1)
        zr, V = np.linalg.eig(C)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.log(zr.astype(complex)) / dt
        up = lam.imag > 0
        orders.append(p)
        poles.append(lam[up])
        parts.append(V[:m, up].T)
    return orders, poles, parts, dt


# ============================================================================ stabilisation

@dataclass(eq=False)
class StabilizationDiagram:
    """Poles over model order: ``order``, ``eigenvalues`` λ [rad/s], ``status`` (0 new,
    1 stable frequency, 2 + damping, 3 + vector: fully stable), ``cluster`` (index of the
    selected mode the pole belongs to, −1 none), the FRF ``frequencies`` [Hz] with a mode
    ``indicator`` (Σ|H| over pairs, normalised), ``selected`` λ of the chosen modes, band
    ``fmin``/``fmax`` [Hz]."""

    order: np.ndarray
    eigenvalues: np.ndarray
    status: np.ndarray
    cluster: np.ndarray
    frequencies: np.ndarray
    indicator: np.ndarray
    selected: np.ndarray
    fmin: float
    fmax: float

    @property
    def frequency_hz(self) -> np.ndarray:
        return frequency_hz(self.eigenvalues)

    @property
    def damping_ratio(self) -> np.ndarray:
        return damping_ratio(self.eigenvalues)

    def plot(self, ax=None, **kw):
        """Stabilisation diagram: model order against pole frequency [Hz] (markers by
        status), the selected modes as vertical lines, the mode indicator (log, right axis).
        Returns the matplotlib Figure."""
        fig, (ax,) = new_figure(ax, figsize=(8.0, 5.0))
        f = self.frequency_hz
        styles = {NEW: dict(marker=".", color="0.6", label="new"),
                  STABLE_F: dict(marker="x", color="tab:orange", label="stable f"),
                  STABLE_FD: dict(marker="d", mfc="none", color="tab:blue", label="stable f, ζ"),
                  STABLE: dict(marker="o", mfc="none", color="tab:green", label="stable")}
        for code, st in styles.items():
            sel = self.status == code
            if sel.any():
                ax.plot(f[sel], self.order[sel], ls="none", ms=4, **st, **kw)
        clu = self.cluster >= 0
        if clu.any():
            ax.plot(f[clu], self.order[clu], ls="none", marker="o", color="tab:red", ms=3,
                    label="selected mode")
        for lam in np.atleast_1d(self.selected):
            ax.axvline(lam.imag / (2 * np.pi), color="tab:red", lw=0.6, alpha=0.6)
        ax.set_xlim(self.fmin, self.fmax)
        ax.set_xlabel("Frequency [Hz]")
        ax.set_ylabel("model order")
        ax.set_title(f"Stabilisation diagram ({len(np.atleast_1d(self.selected))} modes)")
        ax.legend(fontsize="small", loc="upper left")
        ax2 = ax.twinx()
        ind = np.asarray(self.indicator, float)
        ax2.semilogy(self.frequencies, np.where(ind > 0, ind, np.nan), color="0.3", lw=0.8)
        ax2.set_ylabel("mode indicator Σ|H| (normalised)")
        return fig


def _stability(orders, poles, parts, tol_f, tol_d, tol_mac, zeta_max, fmin, fmax):
    """Flatten the poles of all orders into (order, λ, status) with status from comparing
    each physical pole (fmin ≤ f ≤ fmax, 0 < ζ < zeta_max) with those of the previous order."""
    o_all, l_all, s_all = [], [], []
    prev_l, prev_v = np.zeros(0, complex), np.zeros((0, 1), complex)
    for p, lam, V in zip(orders, poles, parts):   # model orders
        fr, z = frequency_hz(lam), damping_ratio(lam)
        phys = (fr >= fmin) & (fr <= fmax) & (z > 0) & (z < zeta_max)
        lam, V = lam[phys], V[phys]
        fr, z = fr[phys], z[phys]
        status = np.zeros(lam.size, int)
        if prev_l.size and lam.size:
            pf, pz = frequency_hz(prev_l), damping_ratio(prev_l)
            df = np.abs(fr[:, None] - pf[None, :]) / fr[:, None]
            dz = np.abs(z[:, None] - pz[None, :]) / z[:, None]
            num = np.abs(V @ np.conj(prev_v).T) ** 2
            den = (np.sum(np.abs(V) ** 2, 1)[:, None] * np.sum(np.abs(prev_v) ** 2, 1)[None, :])
            macv = num / np.where(den > 0, den, 1.0)
            ok_f = df < tol_f
            ok_fd = ok_f & (dz < tol_d)
            ok = ok_fd & (macv >= tol_mac)
            status = np.where(ok.any(1), STABLE, np.where(ok_fd.any(1), STABLE_FD,
                                                          np.where(ok_f.any(1), STABLE_F, NEW)))
        o_all.append(np.full(lam.size, p))
        l_all.append(lam)
        s_all.append(status)
        prev_l, prev_v = lam, V
    return np.concatenate(o_all), np.concatenate(l_all), np.concatenate(s_all)


def _clusters(order, lam, status, cluster_tol, min_count, n_modes):
    """Group the fully stable poles by frequency; return (selected λ per mode, cluster id of
    every pole, count per selected mode)."""
    cluster = np.full(lam.size, -1)
    cand = np.flatnonzero(status == STABLE)
    if cand.size == 0:
        return np.zeros(0, complex), cluster, np.zeros(0, int)
    fr = frequency_hz(lam[cand])
    o = np.argsort(fr)
    cand, fr = cand[o], fr[o]
    new = np.r_[True, np.diff(fr) / fr[1:] > cluster_tol]
    gid = np.cumsum(new) - 1
    n_g = gid[-1] + 1
    # persistence: the number of distinct orders in each group
    pairs = np.unique(np.column_stack([gid, order[cand]]), axis=0)
    count = np.bincount(pairs[:, 0], minlength=n_g)
    groups = np.flatnonzero(count >= min_count)
    if n_modes is not None:
        groups = groups[np.argsort(-count[groups], kind="stable")[:n_modes]]
    reps = []
    for g in groups:   # a few modes
        members = cand[gid == g]
        ml = lam[members]
        # drop outliers beyond 3 median absolute deviations in frequency or damping
        med_f, med_z = np.median(ml.imag), np.median(ml.real)
        mad_f = np.median(np.abs(ml.imag - med_f)) + 1e-12 * abs(med_f)
        mad_z = np.median(np.abs(ml.real - med_z)) + 1e-12 * abs(med_z)
        keep = (np.abs(ml.imag - med_f) <= 5 * mad_f) & (np.abs(ml.real - med_z) <= 5 * mad_z)
        cluster[members[keep]] = g
        reps.append(np.median(ml[keep].real) + 1j * np.median(ml[keep].imag))
    reps = np.array(reps, complex)
    o = np.argsort(reps.imag)
    reps, groups = reps[o], groups[o]
    remap = np.full(n_g + 1, -1)
    remap[groups] = np.arange(groups.size)
    cluster = np.where(cluster >= 0, remap[np.where(cluster >= 0, cluster, n_g)], -1)
    return reps, cluster, count[groups]


# ============================================================================ LSFD

def lsfd(frf: FRF, poles, fmin: float, fmax: float, *, residuals: bool = True):
    """Residues R (n_modes, n_out, n_in) [receptance units × rad/s], lower and upper residuals
    (n_out, n_in) and the fitted band, for fixed poles λ (module notes)."""
    f, H = _band(frf, fmin, fmax)
    n_f, n_o, m = H.shape
    lam = np.asarray(poles, complex)
    q = FRF_KIND_POWER[frf.kind]
    iw = 1j * 2 * np.pi * f
    g = iw ** q
    Pp = g[:, None] / (iw[:, None] - lam[None, :])                    # (n_f, n)
    Pm = g[:, None] / (iw[:, None] - np.conj(lam)[None, :])
    cols = [Pp + Pm, 1j * (Pp - Pm)]
    if residuals:
        cols += [(iw ** (q - 2))[:, None], g[:, None]]
    A = np.concatenate(cols, axis=1)                                   # complex (n_f, n_col)
    scale = np.linalg.norm(A, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    A = A / scale
    Ar = np.concatenate([A.real, A.imag], axis=0)
    rhs = H.reshape(n_f, n_o * m)
    br = np.concatenate([rhs.real, rhs.imag], axis=0)
    x = np.linalg.lstsq(Ar, br, rcond=None)[0] / scale[:, None]       # (n_col, n_o m)
    n = lam.size
    R = (x[:n] + 1j * x[n:2 * n]).reshape(n, n_o, m)
    if residuals:
        LR, UR = x[2 * n].reshape(n_o, m), x[2 * n + 1].reshape(n_o, m)
    else:
        LR = UR = np.zeros((n_o, m))
    return R, LR, UR


def _shapes(R):
    """(shapes (n_out, n_modes) complex, largest entry 1; participation (n_modes, n_in))."""
    n, n_o, m = R.shape
    U, s, Vh = np.linalg.svd(R)                                        # batched over modes
    psi = U[:, :, 0] * s[:, None, 0]                                   # (n, n_o)
    L = Vh[:, 0, :]                                                    # (n, m)
    big = np.argmax(np.abs(psi), axis=1)
    ref = psi[np.arange(n), big]
    ref = np.where(ref != 0, ref, 1.0)
    return (psi / ref[:, None]).T, L * ref[:, None]


# ============================================================================ ModalEstimate

@dataclass(eq=False)
class ModalEstimate(EigenvalueMixin, Result):
    """Modes identified from measured FRFs.

    ``eigenvalues`` λ_r [rad/s] (Im λ > 0, ascending), ``shapes`` (n_out, n_modes) complex,
    largest entry 1 (real); ``residues`` (n_modes, n_out, n_in): receptance
    H = Σ R_r/(iω − λ_r) + conj(R_r)/(iω − conj λ_r) + LR/(iω)² + UR; ``participation``
    (n_modes, n_in); ``lower_residuals``/``upper_residuals`` (n_out, n_in) in receptance
    units × (rad/s)² and receptance units; ``outputs``/``inputs`` labels, ``coordinates`` of
    the outputs [m] (or None); the band ``fmin``/``fmax`` [Hz]; ``kind`` of the fitted FRF;
    ``source``; ``window_tau`` [s] the exponential window corrected for. The ``stab_*``
    arrays hold the stabilisation diagram (:attr:`stabilization`).
    """

    eigenvalues: np.ndarray
    shapes: np.ndarray
    residues: np.ndarray
    participation: np.ndarray
    lower_residuals: np.ndarray
    upper_residuals: np.ndarray
    outputs: list
    inputs: list
    fmin: float
    fmax: float
    kind: str = "receptance"
    source: str = ""
    window_tau: float = 0.0
    coordinates: np.ndarray | None = None
    stab_order: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    stab_eigenvalues: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    stab_status: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    stab_cluster: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    stab_frequencies: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stab_indicator: np.ndarray = field(default_factory=lambda: np.zeros(0))

    _arrays: ClassVar = ("eigenvalues", "shapes", "residues", "participation",
                         "lower_residuals", "upper_residuals", "coordinates", "stab_order",
                         "stab_eigenvalues", "stab_status", "stab_cluster", "stab_frequencies",
                         "stab_indicator")
    _decode: ClassVar = {"inputs": dofs_from_json, "outputs": dofs_from_json}


    @property
    def real_shapes(self) -> np.ndarray:
        """Real parts of the normalised shapes (n_out, n_modes): the real normal modes when
        damping is proportional (then the imaginary parts vanish)."""
        return np.real(self.shapes)

    def modal_constants(self) -> np.ndarray:
        """A_r = 2i ω_d R_r (n_modes, n_out, n_in): for real modes φ mass-normalised and
        proportional damping, A_r = φ_r,out φ_r,in [1/kg]."""
        wd = self.eigenvalues.imag
        return 2j * wd[:, None, None] * self.residues

    def mass_normalised_shapes(self, driving_point=None) -> np.ndarray:
        """Real mass-normalised shapes φ (n_out, n_modes) [1/√kg] from the driving point
        (the output label equal to an input label, or ``driving_point`` = (output, input)
        indices): φ_dp = √A_dp, φ_o = A_o,dp / φ_dp (real parts of the modal constants)."""
        if driving_point is None:
            common = [(o, self.inputs.index(lab)) for o, lab in enumerate(self.outputs)
                      if lab in self.inputs]
            if not common:
                raise ValueError("no driving point: no output label equals an input label "
                                 f"(outputs {self.outputs}, inputs {self.inputs}); pass "
                                 "driving_point=(output index, input index)")
            driving_point = common[0]
        o, i = driving_point
        A = self.modal_constants().real[:, :, i]                      # (n_modes, n_out)
        adp = A[:, o]
        if np.any(adp <= 0):
            k = int(np.flatnonzero(adp <= 0)[0])
            raise ValueError(f"mode {k + 1}: driving-point modal constant {adp[k]:.4g} ≤ 0; "
                             "the driving point is not a collocated, same-direction pair")
        return (A / np.sqrt(adp)[:, None]).T

    def synthesize(self, frequencies_hz, kind: str | None = None) -> MeasuredFRF:
        """The FRF of the identified model (residues + residuals) at ``frequencies_hz`` [Hz]
        (> 0 when there is a lower residual)."""
        f = np.asarray(frequencies_hz, float)
        iw = 1j * 2 * np.pi * f
        lam = self.eigenvalues
        Hr = (np.einsum("fr,roi->foi", 1 / (iw[:, None] - lam[None, :]), self.residues)
              + np.einsum("fr,roi->foi", 1 / (iw[:, None] - np.conj(lam)[None, :]),
                          np.conj(self.residues)))
        with np.errstate(divide="ignore", invalid="ignore"):
            Hr = Hr + self.lower_residuals[None] / (iw ** 2)[:, None, None] + self.upper_residuals[None]
        out = MeasuredFRF(frequencies=f, H=Hr, kind="receptance", inputs=list(self.inputs),
                          outputs=list(self.outputs), method="modal fit", source=self.source)
        kind = self.kind if kind is None else kind
        return out if kind == "receptance" else out.to(kind)

    @property
    def stabilization(self) -> StabilizationDiagram:
        """The stabilisation diagram of the extraction."""
        return StabilizationDiagram(order=self.stab_order, eigenvalues=self.stab_eigenvalues,
                                    status=self.stab_status, cluster=self.stab_cluster,
                                    frequencies=self.stab_frequencies,
                                    indicator=self.stab_indicator, selected=self.eigenvalues,
                                    fmin=self.fmin, fmax=self.fmax)

    def strength(self) -> np.ndarray:
        """Relative strength of each mode (n_modes,) in (0, 1]: the height of its resonance
        peak in the fitted FRFs, |R_r| |λ_r|^q / |Re λ_r| (q of the FRF kind, Re λ as
        measured, i.e. with the window's shift), summed over the FRF pairs each scaled by its
        strongest mode, over the strongest mode's. A weak pole (e.g. a mode of another plane
        seen by a slightly tilted sensor, or a spurious pole) has a strength of a few 1e-3;
        :func:`~windmill_fe.updating.update.update` leaves such modes unpaired."""
        shift = 1.0 / self.window_tau if self.window_tau > 0 else 0.0
        R = np.asarray(self.residues)
        if R.size == 0:
            return np.ones(len(self.eigenvalues))
        peak = _peak_contribution(R, np.asarray(self.eigenvalues), shift, self.kind,
                                  np.ones(R.shape[1:]))
        peak = peak / np.maximum(peak.max(axis=0, keepdims=True), 1e-300)
        s = peak.sum(axis=(1, 2))
        return s / s.max()

    def to_dict(self) -> dict:
        """JSON-ready ``{"frequency_hz": [...], "damping_ratio": [...]}`` per mode."""
        return {"frequency_hz": [float(v) for v in self.frequency_hz],
                "damping_ratio": [float(v) for v in self.damping_ratio]}

    def plot(self, ax=None, **kw):
        """The stabilisation diagram (see :meth:`StabilizationDiagram.plot`)."""
        return self.stabilization.plot(ax=ax, **kw)


def _peak_contribution(R, lam, shift, kind, scale):
    """|R_r| |λ_r|^q / |Re λ_r − shift| per mode and FRF pair (n_modes, n_out, n_in): the
    height of mode r's resonance peak in the FRF of ``kind`` (q = 0, 1, 2), as measured (the
    window's −1/τ shift included), divided by ``scale`` (n_out, n_in) of each pair."""
    q = FRF_KIND_POWER[kind]
    return (np.abs(R) * (np.abs(lam) ** q / np.abs(lam.real - shift))[:, None, None]
            / np.where(scale > 0, scale, 1.0)[None])


def extract_modes(frf: FRF, *, fmin: float, fmax: float, n_modes: int | None = None,
                  max_order: int = 60, tol_frequency: float = 0.01, tol_damping: float = 0.05,
                  tol_mac: float = 0.98, zeta_max: float = 0.2, cluster_tol: float = 0.005,
                  min_count: int | None = None, residuals: bool = True) -> ModalEstimate:
    """Identify the modes of ``frf`` in [fmin, fmax] Hz: pLSCF poles over orders
    1 … ``max_order``, automatic stable-pole selection, LSFD residues (module notes).

    A mode is a cluster of stable poles found in at least ``min_count`` orders (default 30 %
    of ``max_order``, at least 3); with ``n_modes`` the n of them that contribute most to the
    FRFs are kept (peak |R_r| |λ_r|^q / |Re λ_r| of each pair over the pair's RMS, summed). Stability
    tolerances are relative; ``zeta_max`` bounds the damping ratio of a physical pole. Works
    for one FRF, SIMO and MIMO. Raises MeasurementError when no stable mode is found.
    """
    if min_count is None:
        min_count = max(3, int(round(0.3 * max_order)))
    orders, poles, parts, _ = lscf_poles(frf, fmin, fmax, max_order)
    tau = float(getattr(frf, "window_tau", 0.0) or 0.0)
    if tau > 0:   # exponential window: poles moved by exactly −1/τ
        poles = [p + 1.0 / tau for p in poles]
    order, lam, status = _stability(orders, poles, parts, tol_frequency, tol_damping, tol_mac,
                                    zeta_max, fmin, fmax)
    sel, cluster, _ = _clusters(order, lam, status, cluster_tol, min_count, None)
    src = getattr(frf, "source", "")
    shift = 1.0 / tau if tau > 0 else 0.0
    if n_modes is not None and sel.size > n_modes:
        # the n most significant persistent modes: largest peak contribution to the FRFs
        R, _, _ = lsfd(frf, sel - shift, fmin, fmax, residuals=residuals)
        _, Hb = _band(frf, fmin, fmax)
        rms = np.sqrt(np.mean(np.abs(Hb) ** 2, axis=0))                # (n_o, n_in)
        score = _peak_contribution(R, sel, shift, frf.kind, rms).sum(axis=(1, 2))
        keep = np.sort(np.argsort(-score, kind="stable")[:n_modes])
        remap = np.full(sel.size, -1)
        remap[keep] = np.arange(keep.size)
        cluster = np.where(cluster >= 0, remap[np.maximum(cluster, 0)], -1)
        sel = sel[keep]
    if sel.size == 0:
        raise MeasurementError(src, f"no stable mode in {fmin:.6g}…{fmax:.6g} Hz up to model "
                               f"order {max_order} (need a pole stable in ≥ {min_count} orders)")
    if n_modes is not None and sel.size < n_modes:
        raise MeasurementError(src, f"asked for {n_modes} modes in {fmin:.6g}…{fmax:.6g} Hz, "
                               f"found only {sel.size} stable ones at "
                               f"{', '.join(f'{v:.6g}' for v in frequency_hz(sel))} Hz")
    # LSFD on the FRF as measured (windowed), with the windowed poles
    R, LR, UR = lsfd(frf, sel - shift, fmin, fmax, residuals=residuals)
    shapes, L = _shapes(R)
    f_all = np.asarray(frf.frequencies, float)
    ind = np.sum(np.abs(np.asarray(frf.H)), axis=(1, 2))
    ind = ind / (ind.max() if ind.size and ind.max() > 0 else 1.0)
    return ModalEstimate(eigenvalues=sel, shapes=shapes, residues=R, participation=L,
                         lower_residuals=LR, upper_residuals=UR, outputs=list(frf.outputs),
                         inputs=list(frf.inputs), fmin=float(fmin), fmax=float(fmax),
                         kind=frf.kind, source=str(src), window_tau=tau,
                         coordinates=getattr(frf, "coordinates", None), stab_order=order,
                         stab_eigenvalues=lam, stab_status=status, stab_cluster=cluster,
                         stab_frequencies=f_all, stab_indicator=ind)


# ============================================================================ peaks, pipeline

def peak_frequencies(frf: FRF, approx_hz, *, rel_window: float = 0.1, pair=(0, 0)) -> np.ndarray:
    """Frequencies [Hz] of the maxima of |H| of one (output, input) ``pair`` within
    ±``rel_window`` of each ``approx_hz``, refined by a parabola through the largest line and
    its two neighbours: f = f_k + Δf (a − c) / (2 (a − 2b + c)) with a, b, c = |H| at k−1,
    k, k+1 (uniform spacing assumed)."""
    f = np.asarray(frf.frequencies, float)
    h = np.abs(np.asarray(frf.H)[:, pair[0], pair[1]])
    out = []
    for f0 in np.atleast_1d(approx_hz):   # a few modes
        win = np.flatnonzero((f >= f0 * (1 - rel_window)) & (f <= f0 * (1 + rel_window)))
        if win.size < 3:
            raise MeasurementError(getattr(frf, "source", ""), f"fewer than 3 lines within "
                                   f"±{rel_window:.0%} of {f0:.6g} Hz")
        k = int(win[np.argmax(h[win])])
        if k in (win[0], win[-1]) or k == 0 or k == f.size - 1:
            raise MeasurementError(getattr(frf, "source", ""), f"the largest |H| within "
                                   f"±{rel_window:.0%} of {f0:.6g} Hz is at the window's edge "
                                   f"({f[k]:.6g} Hz): no peak there")
        a, b, c = h[k - 1], h[k], h[k + 1]
        out.append(f[k] + (f[k + 1] - f[k]) * (a - c) / (2 * (a - 2 * b + c)))
    return np.array(out)


def frf_from_impact_lvm(path, *, force_channel: str = "force",
                        response_channel: str = "acceleration", hits=None,
                        force_window: bool = True, exponential_tau: float | None = None,
                        label=(1, "uz"), response_label=None) -> MeasuredFRF:
    """H1 accelerance [m/s²/N] of a LabVIEW impact record: force and response channels (names
    matched as in :meth:`TimeRecord.channel_name`) converted to SI, impacts checked (double
    hit, overload → MeasurementError naming the file), force window on by default."""
    from windmill_fe.updating.parameters import MeasuredChannel

    out = response_label or label
    return frf_from_lvm(path, MeasuredChannel(int(label[0]), str(label[1]), 1.0, force_channel),
                        [MeasuredChannel(int(out[0]), str(out[1]), 1.0, response_channel)],
                        hits=hits, force_window=force_window, exponential_tau=exponential_tau)


def frf_from_lvm(path, input, outputs, *, hits=None, force_window: bool = True,
                 exponential_tau: float | None = None) -> MeasuredFRF:
    """H1 FRFs of a LabVIEW impact record (:func:`~.measured.read_lvm`) with the library's
    estimator (:func:`~.estimation.estimate_frf`): ``input`` and ``outputs`` are
    :class:`~.parameters.MeasuredChannel` (record channel, model node, DOF and sign; e.g. a
    PARAMS.yaml ``measurement:`` section), signals in SI, signs folded into H. The FRF kind
    follows the response unit (all responses must share it)."""
    from windmill_fe.updating.estimation import estimate_frf
    from windmill_fe.updating.time_records import read_lvm

    rec = read_lvm(path)
    names = [c.channel for c in (input, *outputs)]
    if any(n is None for n in names):
        raise MeasurementError(path, "time data need the record's channel of the input and of "
                               "every output (measurement: ... channel: <name>)")
    kinds = {c.channel: rec.response_kind(c.channel) for c in outputs}
    if len(set(kinds.values())) > 1:
        raise MeasurementError(path, "responses of different kinds in one record: "
                               + ", ".join(f"{k!r} {v}" for k, v in kinds.items()))
    force = rec.si(input.channel) * float(input.sign)
    resp = np.array([rec.si(c.channel) * float(c.sign) for c in outputs])
    return estimate_frf(force, resp, rec.dt, estimator="H1", hits=hits,
                        force_window=force_window, exponential_tau=exponential_tau,
                        response_kind=kinds[outputs[0].channel],
                        input_label=(int(input.node), str(input.dof)),
                        output_labels=[(int(c.node), str(c.dof)) for c in outputs],
                        source=str(path))


def modes_from_impact_lvm(path, *, fmin: float = 300.0, fmax: float = 10000.0,
                          n_modes: int | None = 5, max_order: int = 60, **kw) -> ModalEstimate:
    """Modes of a LabVIEW impact record: :func:`frf_from_impact_lvm` (``kw`` go there), then
    :func:`extract_modes` in [fmin, fmax] Hz."""
    frf = frf_from_impact_lvm(path, **kw)
    return extract_modes(frf, fmin=fmin, fmax=fmax, n_modes=n_modes, max_order=max_order)


__all__ = ["ModalEstimate", "StabilizationDiagram", "extract_modes", "lscf_poles", "lsfd",
           "peak_frequencies", "frf_from_impact_lvm", "frf_from_lvm", "modes_from_impact_lvm"]
