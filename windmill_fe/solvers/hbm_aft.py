"""The harmonic (Toeplitz + Hankel) operator of a time-varying matrix for the AFT Jacobian of
:class:`~windmill_fe.solvers.hbm.HarmonicBalance` with few contact DOFs (issue 17 item 3).

For real samples J(θ_j), j = 0..N−1, the DFT coefficients Ĵ_l = (1/N) Σ_j J(θ_j) e^{−ilθ_j}
satisfy Ĵ_{N−l} = conj(Ĵ_l), so the N//2 + 1 coefficients of one real FFT (``rfft``, half the
work of the complex FFT) carry all of them. The harmonic operator (seed 3.11, the exact AFT
product Γ J Γ⁻¹) takes Re(Ĵ_{k−j} ± Ĵ_{k+j}) and Im(Ĵ_{k−j} ± Ĵ_{k+j}) (indices mod N, the k = 0
row halved; :meth:`HarmonicBalance._harmonic_operator`'s doc): here each entry is one signed
gather from the interleaved (re, im) float view of the rfft — index 2l' (+1 for Im) with
l' = min(l, N − l) and the sign of Im flipped where l > N/2 (the 1/N folded into the signs:
exact for N a power of 2) — located once at set-up, with no concatenation per call. The same numbers as the complex FFT + gather to round-off
(tests/test_hbm_aft.py: 1e-15 relative).

:class:`AftEvaluation` is the AFT part of the formulation itself (forces, ∂F/∂Y by a GEMM or
the gather above, ∂F/∂Ω), mixed into HarmonicBalance.
"""
from __future__ import annotations

import numpy as np

__all__ = ["RfftGather", "RfftSynthesis", "AftEvaluation", "GEMM_MIN_NL", "GEMM_MAX_W_VALUES"]

#: the AFT Jacobian by one GEMM (HarmonicBalance._aft_jacobian) from this many contact DOFs on,
#: while its operator W holds at most this many values (32 MB); the FFT + gather otherwise
GEMM_MIN_NL = 8
GEMM_MAX_W_VALUES = 4_000_000


class RfftGather:
    """The signed gathers of the harmonic operator from the rfft of N real samples, for real
    blocks of harmonics ``bk`` (n_b,) with sine flags ``bsin`` (n_b,) (HarmonicBalance order)."""

    def __init__(self, bk, bsin, n_time: int):
        N = int(n_time)
        ka = np.asarray(bk, np.int64)
        so, si = np.asarray(bsin, bool)[:, None], np.asarray(bsin, bool)[None, :]
        case = so.astype(int) * 2 + si.astype(int)                 # 0 cc, 1 cs, 2 sc, 3 ss
        imag = (case == 1) | (case == 2)                           # cs Im(d − s), sc −Im(d + s)
        half = np.where(ka == 0, 0.5, 1.0)[:, None]                # the k = 0 row halved
        sgn_d = np.where(case == 2, -1.0, 1.0) * half              # cc Re(d + s), ss Re(d − s)
        sgn_s = np.where(case == 0, 1.0, -1.0) * half
        self.n_time = N
        self.index_d, self.sign_d = self._located((ka[:, None] - ka[None, :]) % N, imag, sgn_d)
        self.index_s, self.sign_s = self._located((ka[:, None] + ka[None, :]) % N, imag, sgn_s)

    def _located(self, l, imag, sign):
        """Index into the (re, im) view of the rfft of coefficient l (mod N) and its sign."""
        N = self.n_time
        fold = l > N // 2                                          # Ĵ_l = conj(Ĵ_{N−l})
        index = 2 * np.where(fold, N - l, l) + imag
        return index, sign * np.where(imag & fold, -1.0, 1.0) / N   # Ĵ = rfft / N folded in

    def operator(self, J) -> np.ndarray:
        """The real harmonic operator (n_nl, n_nl, n_b, n_b) of samples J (n_nl, n_nl, N)."""
        if J.shape[0] == 1 and J.shape[1] == 1:                   # one contact DOF: a 1-D
            r = np.fft.rfft(J.reshape(-1)).view(float)            # rfft (half the call's
            out = r.take(self.index_d)                            # cost of an axis=-1 one)
            out *= self.sign_d                                    # and flat takes, in place
            s = r.take(self.index_s)
            s *= self.sign_s
            out += s
            return out[None, None]
        R = np.fft.rfft(J, axis=-1).view(float)                   # (n_nl, n_nl, 2(N//2 + 1))
        return np.take(R, self.index_d, axis=-1) * self.sign_d + \
            np.take(R, self.index_s, axis=-1) * self.sign_s


class RfftSynthesis:
    """The AFT's synthesis and analysis on the grid θ_j = 2πj/N by real FFTs, for real blocks
    of harmonics ``bk`` (n_b,) with sine flags ``bsin`` (HarmonicBalance order: q = a₀ +
    Σ a_k cos kθ + b_k sin kθ): the same numbers as the products with the N × n_b matrices
    Γ⁻¹ (cos kθ_j | sin kθ_j), its θ-derivative and Γ (HarmonicBalance's ``_Gi``, ``_Gd``,
    ``_Gf``) to round-off, without streaming those matrices (2 × 1024 × 43 doubles, 1 MB per
    evaluation on the NLvib case: memory-bound, and the first to suffer on a loaded machine).

    With X_k = a_k − i b_k: q(θ_j) = Re Σ X_k e^{ikθ_j} is the ``irfft`` of the spectrum
    c_k = (N/2) X_k (c₀ = N a₀), dq/dθ that of i k c_k; and the coefficients of samples f are
    a₀ = Re f̂₀ / N, a_k = 2 Re f̂_k / N, b_k = −2 Im f̂_k / N with f̂ = rfft(f) (k < N/2,
    which n_time ≥ 2 k_max + 1 guarantees)."""

    def __init__(self, bk, bsin, n_time: int):
        N = int(n_time)
        bk, bsin = np.asarray(bk, np.int64), np.asarray(bsin, bool)
        self.n_time, self.n_freq = N, N // 2 + 1
        # into the interleaved (re, im) float view of one DOF's spectrum: a_k → Re c_k,
        # b_k → Im c_k (sign −); for dq/dθ: a_k → Im(ik c_k) = k Re c_k, b_k → Re(ik c_k)
        self.index_q = 2 * bk + bsin
        self.scale_q = np.where(bk == 0, float(N), np.where(bsin, -0.5 * N, 0.5 * N))
        self.index_dq = 2 * bk + ~bsin
        self.scale_dq = 0.5 * N * bk.astype(float)
        self.scale_f = np.where(bk == 0, 1.0 / N, np.where(bsin, -2.0 / N, 2.0 / N))

    def samples(self, Y) -> tuple[np.ndarray, np.ndarray]:
        """(q, dq/dθ), (n_nl, N) each, on the grid, of coefficient blocks Y (n_b, n_nl)."""
        nl = Y.shape[1]
        S = np.zeros((2 * nl, 2 * self.n_freq))
        S[:nl, self.index_q] = (Y * self.scale_q[:, None]).T
        S[nl:, self.index_dq] = (Y * self.scale_dq[:, None]).T
        qdq = np.fft.irfft(S.view(complex), self.n_time, axis=1)
        return qdq[:nl], qdq[nl:]

    def coefficients(self, f) -> np.ndarray:
        """Real coefficient blocks (n_b, m) of samples f (m, N)."""
        R = np.ascontiguousarray(np.fft.rfft(f, axis=1)).view(float)  # (f may be F-ordered)
        return (R[:, self.index_q] * self.scale_f).T


class AftEvaluation:
    """The alternating frequency/time (AFT) part of
    :class:`~windmill_fe.solvers.hbm.HarmonicBalance` (seed 3.14): the nonlinear forces of the
    harmonics of the contact DOFs by synthesis, element evaluation and analysis, with ∂F/∂Y and
    ∂F/∂Ω. A mixin: it reads the formulation's AFT set-up (``_rfft_synthesis``,
    ``_rfft_gather``, ``_Gf`` / ``_Gi`` / ``_Gd``, ``_dfactor`` / ``_dpartner``, ``problem``,
    ``n_time``, ``n_blocks``, ``n_nl``, ``nu``) and writes ``_last_jac`` and the GEMM weights."""

    def _nl_time(self, Ynl, speed):
        """q_nl, v_nl (n_nl, N) and φ (N,) for physical nonlinear-DOF blocks (n_b, n_nl)."""
        q, dq = self._rfft_synthesis.samples(Ynl)    # (the AFT's synthesis: the same samples)
        return q, (speed / self.nu) * dq, self._phi

    def _aft(self, Ynl, speed, jacobian: bool, dspeed: bool = False, sparse: bool = False):
        N = self.n_time
        q, dq = self._rfft_synthesis.samples(Ynl)                # (n_nl, N) each
        v, phi = (speed / self.nu) * dq, self._phi
        explicit = dspeed and getattr(self.problem, "explicitly_speed_dependent", True)
        if explicit:
            # the explicit speed dependence by a central difference at frozen q, v, φ: the
            # samples at Ω ± h ride along in the same (vectorized) element call, 3N samples
            h = 1e-6 * max(1.0, abs(speed))
            sp3 = np.repeat(np.array([speed, speed + h, speed - h]), N)
            f3, Ju, Jv = self.problem.evaluate_nl(np.concatenate((q, q, q), 1), np.concatenate(
                (v, v, v), 1), np.concatenate((phi, phi, phi)), jacobian=True, speed=sp3,
                compact=sparse and jacobian)
            f, fp, fm = f3[:, :N], f3[:, N:2 * N], f3[:, 2 * N:]
            Ju, Jv = Ju[..., :N], Jv[..., :N]
        else:
            f, Ju, Jv = self.problem.evaluate_nl(q, v, phi, jacobian=jacobian or dspeed,
                                                 speed=speed, compact=sparse and jacobian)
        F = self._rfft_synthesis.coefficients(f)                 # (n_b, n_nl)
        E = None
        jv = Jv is not None and Jv.any()
        if jacobian:   # sparse: the samples only (hbm_sparse assembles E)
            E = None if sparse else self._aft_jacobian(Ju, Jv, speed / self.nu, jv)
            self._last_jac = (None, speed, Ynl.copy(), Ju, Jv)   # for linearization()
        dF = None
        if dspeed and not (jv or explicit):   # f depends on Ω neither through v nor itself
            dF = np.zeros_like(F)
        elif dspeed:
            # velocity dependence: v = (Ω/ν) dq/dθ  ->  ∂v/∂Ω = v/Ω = (1/ν) dq/dθ
            g = Jv.matvec(dq / self.nu) if hasattr(Jv, "matvec") else np.einsum(
                "ijt,jt->it", Jv, dq / self.nu)
            if explicit:
                g = g + (fp - fm) / (2 * h)
            dF = self._rfft_synthesis.coefficients(g)
        return F, E, dF

    def _harmonic_operator(self, J):
        """Real harmonic operator of a time-varying matrix J(θ_j) (n_nl, n_nl, N): the exact
        AFT product Γ J Γ⁻¹ as (n_nl, n_nl, n_b, n_b), assembled from the DFT coefficients
        Ĵ_l = (1/N) Σ_j J(θ_j) e^{−ilθ_j} (one real FFT, then a signed gather:
        O(n_nl² (N log N + n_b²)); :class:`~windmill_fe.solvers.hbm_aft.RfftGather`).

        With J = Σ_l Ĵ_l e^{ilθ}: J cos jθ has cos-kθ coefficient Re(Ĵ_{k−j} + Ĵ_{k+j}) and
        sin-kθ coefficient −Im(Ĵ_{k−j} + Ĵ_{k+j}); J sin jθ has Im(Ĵ_{k−j} − Ĵ_{k+j}) and
        Re(Ĵ_{k−j} − Ĵ_{k+j}); the k = 0 row takes half of these (indices mod N: the same
        aliasing as the matrix form Σ_j Γ_aj J(θ_j) Γ⁻¹_jb, to round-off)."""
        return self._rfft_gather.operator(J)

    def _aft_jacobian(self, Ju, Jv, w, jv=None):
        """∂F/∂Y as a dense (n_b n_nl, n_b n_nl) matrix, ordered (block, DOF):
        T(∂f/∂q) + ω T(∂f/∂v) ∇ with ∇ the θ-derivative on the input coefficients — the
        matrix form Σ_j Γ_aj [∂f/∂q(θ_j) Γ⁻¹_jb + ω ∂f/∂v(θ_j) Γ'⁻¹_jb] as one GEMM per
        Jacobian: W_q (n_b², N) with W_q[(a, b), j] = Γ_aj Γ⁻¹_jb times the samples (N, n_nl²)
        (W_v alike with Γ'⁻¹), then one transpose to (block, DOF) order. The same numbers as the
        FFT + gather of :meth:`_harmonic_operator` to round-off (tests/test_hbm.py), 7× faster
        on bladed_disc_casing (14 ms against 102 ms: the gather is memory-bound). The GEMM costs
        n_b² N n_nl² flops and holds W (n_b² N values); the FFT + gather
        n_nl² (N log N + n_b²). So the GEMM is taken only for many contact DOFs
        (n_nl ≥ :data:`GEMM_MIN_NL`) with W below :data:`GEMM_MAX_W_VALUES` (32 MB): with few
        contact DOFs, or many harmonics (case D with 400 half orders: W would be 19.6 GiB), the
        FFT + gather is both cheaper and bounded in memory."""
        nl, nb, N = self.n_nl, self.n_blocks, self.n_time
        if nl < GEMM_MIN_NL or nb * nb * N > GEMM_MAX_W_VALUES:
            E = self._harmonic_operator(Ju)
            if np.any(Jv) if jv is None else jv:
                Tv = self._harmonic_operator(Jv)
                E = E + (w * self._dfactor) * Tv[:, :, :, self._dpartner]
            return E.transpose(2, 0, 3, 1).reshape(nb * nl, nb * nl)
        W_q, W_v = self.aft_weights()
        E = W_q @ Ju.reshape(nl * nl, N).T
        if np.any(Jv):
            E += w * (W_v @ Jv.reshape(nl * nl, N).T)
        return E.reshape(nb, nb, nl, nl).transpose(0, 2, 1, 3).reshape(nb * nl, nb * nl)

    def aft_weights(self):
        """(W_q, W_v) (n_b², N): W_q[(a, b), j] = Γ_aj Γ⁻¹_jb, W_v with Γ'⁻¹ (built once)."""
        if self._W_q is None:   # (W_v set first: another thread may test W_q meanwhile)
            shape = (self.n_blocks ** 2, self.n_time)
            self._W_v = np.einsum("at,tb->abt", self._Gf, self._Gd).reshape(shape)
            self._W_q = np.einsum("at,tb->abt", self._Gf, self._Gi).reshape(shape)
        return self._W_q, self._W_v
