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
"""
from __future__ import annotations

import numpy as np

__all__ = ["RfftGather", "RfftSynthesis"]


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
