"""Fourier (trigonometric) interpolation on a ring of FE nodes — the operator shared by
``flexible_ring_contact`` and ``blade_casing_contact`` (seed section 2.3, Fig. 2.2).

A ring is a set of n FE nodes on a circle in a plane x = const. A scalar field on the ring (a
radial or tangential displacement, the node radii, …) known at the node angles α_j is
represented by its real trigonometric interpolant

    f(β) = a_0 + Σ_{m=1}^{M} (a_m cos mβ + b_m sin mβ),      M = ⌊n/2⌋,

with coefficients q = A f (A: n_q × n, n_q = 2M + 1). For equally spaced nodes A *is* the DFT
(a_m = (w_m/n) Σ_j f_j cos mα_j, b_m = (w_m/n) Σ_j f_j sin mα_j with w_0 = 1, w_m = 2 below
Nyquist and w_{n/2} = 1 at the Nyquist harmonic of an even n), i.e. the interpolant is the
periodic sinc (Dirichlet kernel) ``P_kj = D_n(θ_k − α_j)``; for unequally spaced nodes A is the
inverse of the square trigonometric Vandermonde matrix (the same interpolant space). Either way
the interpolation is exact — to round-off — for any field made of harmonics below the Nyquist
limit m < n/2 of the node count, and interpolates the nodal values exactly.

Evaluation at points θ_k: ``f(θ_k) = S(θ_k) q`` with the synthesis rows
S = [1, cos θ, sin θ, …, cos Mθ, sin Mθ], so the explicit real interpolation matrix is
``P = S(θ) A`` (N × n), built once (:meth:`FourierRing.matrix`).

Rotation. A field attached to a ring turned by φ (material angle β = θ − φ) is f(θ − φ) =
S(θ) R(φ) q, where R(φ) rotates each harmonic pair (a_m, b_m) by mφ (:meth:`rotate`). So a
rotating ring is interpolated at fixed spatial points by a per-sample rotation of its n_q Fourier
coefficients — the "FFT phase shift" — never by rebuilding P(φ) per sample. ∂/∂φ R(φ) q =
−R(φ) D q with D the derivative operator (:meth:`derivative`).

Weighted Gram matrices. The consistent Jacobian of point forces mapped back by Pᵀ needs
Sᵀ diag(w) S per sample. On a uniform grid θ_k = θ_0 + 2πk/N its entries are Fourier
coefficients of w at the sums and differences of the harmonic orders,
Σ_k w_k b_p(θ_k) b_q(θ_k) = ½ Re(β_p β_q W_{m_p+m_q} + β_p β̄_q W_{m_p−m_q}) with
W_j = Σ_k w_k e^{ijθ_k} from one real FFT of w (:func:`uniform_gram`): O(N log N) per sample
instead of O(N n_q²).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FourierRing", "RingGeometry", "ring_geometry", "uniform_gram", "UniformGram",
           "polar_basis"]

_TWO_PI = 2.0 * np.pi


def polar_basis(theta):
    """(e_r, e_t) at angles θ: arrays (2, *θ.shape) each, e_r = (cos, sin), e_t = (−sin, cos)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([c, s]), np.stack([-s, c])


# --------------------------------------------------------------------------- geometry

@dataclass(frozen=True)
class RingGeometry:
    """A ring of FE nodes: plane x, centre (y, z), node angles α (rad, about the centre, in the
    given node order), node radii, and whether the nodes are equally spaced."""

    x: float
    centre: np.ndarray      # (2,)
    angles: np.ndarray      # (n,)
    radii: np.ndarray       # (n,)
    uniform: bool
    problems: tuple = ()    # (message, ...) found while building it

    @property
    def n(self) -> int:
        return len(self.angles)

    @property
    def mean_radius(self) -> float:
        return float(np.mean(self.radii))


def _fit_circle(yz):
    """Least-squares circle (Kåsa fit): centre (2,) of points (n, 2)."""
    A = np.column_stack([2 * yz, np.ones(len(yz))])
    b = (yz ** 2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    return sol[:2]


def ring_geometry(xyz, *, rtol: float = 1e-6) -> RingGeometry:
    """Ring geometry from node coordinates (n, 3) in angular order (either sense).

    The centre is the mean of the nodes when they are equally spaced on a circle (exact then),
    else a least-squares circle fit. Problems (non-planar ring, repeated or out-of-order
    angles) are returned in ``problems`` rather than raised, for the element's ``check``."""
    xyz = np.asarray(xyz, float)
    n = len(xyz)
    problems = []
    if n < 3:
        return RingGeometry(float(xyz[0, 0]) if n else 0.0, np.zeros(2), np.zeros(n),
                            np.zeros(n), False, (f"a ring needs at least 3 nodes, found {n}",))
    yz = xyz[:, 1:]
    span = float(np.ptp(yz, axis=0).max())
    x = float(xyz[:, 0].mean())
    if np.ptp(xyz[:, 0]) > rtol * max(span, 1e-300):
        problems.append(f"ring nodes are not in one plane x = const (x spans "
                        f"{np.ptp(xyz[:, 0]):.3g} m)")
    c = yz.mean(axis=0)
    ang = np.arctan2(yz[:, 1] - c[1], yz[:, 0] - c[0])
    rad = np.hypot(yz[:, 0] - c[0], yz[:, 1] - c[1])
    uniform = _is_uniform(ang, rtol)
    if not uniform:
        c = _fit_circle(yz)
        ang = np.arctan2(yz[:, 1] - c[1], yz[:, 0] - c[0])
        rad = np.hypot(yz[:, 0] - c[0], yz[:, 1] - c[1])
        uniform = _is_uniform(ang, rtol)
    if np.any(rad <= rtol * max(span, 1e-300)):
        problems.append("a ring node lies at the ring centre")
    d = np.diff(np.unwrap(np.concatenate([ang, ang[:1]])))
    # consecutive steps must all turn the same way and close once around the circle
    if not (np.all(d > 0) or np.all(d < 0)) or abs(abs(d.sum()) - _TWO_PI) > 1e-6:
        problems.append("ring nodes are not in angular order around their centre (or an angle "
                        "repeats)")
    return RingGeometry(x, c, ang, rad, uniform, tuple(problems))


def _is_uniform(ang, rtol):
    n = len(ang)
    d = np.angle(np.exp(1j * (np.roll(ang, -1) - ang)))  # wrapped steps
    return bool(np.all(np.abs(np.abs(d) - _TWO_PI / n) < max(rtol, 1e-9) * _TWO_PI)
                and (np.all(d > 0) or np.all(d < 0)))


# --------------------------------------------------------------------------- operator

class FourierRing:
    """Real trigonometric interpolation on n nodes at angles ``alpha`` (rad).

    Coefficient layout (n_q = 2⌊n/2⌋ + 1): [a_0, a_1, b_1, …, a_M, b_M]; ``orders`` holds m
    and ``kinds`` 0 (cos) / 1 (sin) per coefficient. For even n the Nyquist harmonic keeps both
    a_M and b_M so that rotated fields stay representable; the analysis only ever produces the
    combination cos(M(β − α_0)) that the nodes can see.
    """

    def __init__(self, alpha, uniform: bool | None = None):
        alpha = np.asarray(alpha, float).ravel()
        n = alpha.size
        if n < 1:
            raise ValueError("a Fourier ring needs at least one node")
        self.alpha = alpha
        self.n = n
        M = n // 2
        self.M = M
        self.orders = np.concatenate([[0], np.repeat(np.arange(1, M + 1), 2)]).astype(int)
        self.kinds = np.concatenate([[0], np.tile([0, 1], M)]).astype(int)
        self.n_q = 2 * M + 1
        self._ia = np.arange(1, 2 * M + 1, 2)  # a_m indices, m = 1..M
        self._ib = self._ia + 1                # b_m indices
        self._m = np.arange(1, M + 1, dtype=float)
        if uniform is None:
            uniform = _is_uniform(alpha, 1e-9) if n > 2 else True
        self.uniform = bool(uniform)
        self.A = self._analysis_dft() if self.uniform else self._analysis_solve()

    # --- analysis ---------------------------------------------------------------------
    def _analysis_dft(self):
        """A from the DFT of the node values (equally spaced nodes)."""
        n, M = self.n, self.M
        # DFT of the identity: F[m, j] = e^{-i m alpha_j} (phase of node j included)
        F = np.exp(-1j * np.outer(np.arange(M + 1), self.alpha))
        w = np.full(M + 1, 2.0)
        w[0] = 1.0
        if n % 2 == 0 and M > 0:
            w[M] = 1.0
        C = (w[:, None] / n) * F   # c_m; field = Σ Re(c_m e^{imβ}) ⇒ a = Re c, b = −Im c
        A = np.empty((self.n_q, n))
        A[0] = C[0].real
        A[self._ia] = C[1:].real
        A[self._ib] = -C[1:].imag
        return A

    def _analysis_solve(self):
        """A = inverse trigonometric Vandermonde (unequally spaced nodes)."""
        n, M = self.n, self.M
        B = self.basis(self.alpha)  # (n, n_q)
        if n % 2 == 0 and M > 0:
            a0 = self.alpha[0]
            # keep one Nyquist function, cos(M(β − α0)) = cos Mα0 cos Mβ + sin Mα0 sin Mβ
            comb = np.array([np.cos(M * a0), np.sin(M * a0)])
            Bs = np.column_stack([B[:, :-2], B[:, -2:] @ comb])
            Ai = np.linalg.solve(Bs, np.eye(n))
            A = np.empty((self.n_q, n))
            A[:-2] = Ai[:-1]
            A[-2:] = comb[:, None] * Ai[-1][None, :]
            return A
        return np.linalg.solve(B, np.eye(n))

    def coefficients(self, f):
        """Fourier coefficients q = A f of nodal values f (n, ...) -> (n_q, ...)."""
        return np.tensordot(self.A, np.asarray(f, float), axes=(1, 0))

    # --- synthesis ----------------------------------------------------------------------
    def basis(self, theta, deriv: int = 0):
        """Synthesis rows S(θ) (or their θ-derivatives): shape θ.shape + (n_q,)."""
        theta = np.asarray(theta, float)
        out = np.empty(theta.shape + (self.n_q,))
        mt = theta[..., None] * self._m
        c, s = np.cos(mt), np.sin(mt)
        m = self._m
        if deriv == 0:
            out[..., 0] = 1.0
            out[..., self._ia], out[..., self._ib] = c, s
        elif deriv == 1:
            out[..., 0] = 0.0
            out[..., self._ia], out[..., self._ib] = -m * s, m * c
        elif deriv == 2:
            out[..., 0] = 0.0
            out[..., self._ia], out[..., self._ib] = -m * m * c, -m * m * s
        else:
            raise ValueError("deriv must be 0, 1 or 2")
        return out

    def bases(self, theta, n_deriv: int = 2):
        """[S(θ), S'(θ), …] up to derivative ``n_deriv``: one complex exponential per angle,
        the harmonics e^{imθ} by repeated products (error ~ m ε)."""
        theta = np.asarray(theta, float)
        if self.M:
            z = np.cumprod(np.broadcast_to(np.exp(1j * theta)[..., None],
                                           theta.shape + (self.M,)), axis=-1)
            c, s = z.real, z.imag
        else:
            c = s = np.zeros(theta.shape + (0,))
        m = self._m
        out = []
        for k in range(n_deriv + 1):
            b = np.zeros(theta.shape + (self.n_q,))
            if k == 0:
                b[..., 0] = 1.0
                b[..., self._ia], b[..., self._ib] = c, s
            elif k == 1:
                b[..., self._ia], b[..., self._ib] = -m * s, m * c
            else:
                b[..., self._ia], b[..., self._ib] = -m * m * c, -m * m * s
            out.append(b)
        return out

    def matrix(self, theta, phi=None, deriv: int = 0):
        """Explicit real interpolation matrix P = S(θ − φ) A: (len θ, n), or (n_t, len θ, n)
        for an array of ring rotations φ (n_t,) — a reference; elements use :meth:`rotate`."""
        theta = np.asarray(theta, float)
        if phi is None:
            return self.basis(theta, deriv) @ self.A
        phi = np.atleast_1d(np.asarray(phi, float))
        return self.basis(theta[None, :] - phi[:, None], deriv) @ self.A

    def interpolate(self, f, theta, phi=None):
        """Values at θ of the field with nodal values f (n,) or (n, n_t) (φ: (n_t,) rotations
        of the ring): (len θ,) or (len θ, n_t)."""
        q = self.coefficients(f)
        if phi is not None:
            q = self.rotate(q, phi)
        return np.tensordot(self.basis(theta), q, axes=(-1, 0))

    def interpolate_fft(self, f, n_points: int, theta0: float = 0.0, phi=None):
        """The same interpolation on the uniform grid θ_k = θ0 + 2πk/N by an inverse real FFT
        of the (rotated) coefficients — O(N log N) per sample; f (n,) or (n, n_t)."""
        q = self.coefficients(f)
        if phi is not None:
            q = self.rotate(q, phi)
        if 2 * self.M >= n_points:
            raise ValueError(f"{n_points} points cannot resolve harmonic {self.M}")
        N = int(n_points)
        X = np.zeros((N // 2 + 1,) + q.shape[1:], complex)
        m = np.arange(1, self.M + 1).reshape((-1,) + (1,) * (q.ndim - 1))
        ph = np.exp(1j * m * theta0)
        X[0] = N * q[0]
        # a cos mθ + b sin mθ = Re((a − i b) e^{imθ}); irfft weights bins 1..N/2-1 by 2/N
        X[1:self.M + 1] = 0.5 * N * (q[self._ia] - 1j * q[self._ib]) * ph
        return np.fft.irfft(X, n=N, axis=0)

    # --- rotation and derivative ----------------------------------------------------------
    def rotate(self, q, phi, axis: int = 0):
        """R(φ) q: the coefficients of f(θ − φ). ``q`` has the n_q coefficients on ``axis``
        and broadcasts against φ on its last axis (time last): q (n_q, ..., n_t), φ (n_t,)."""
        q = np.moveaxis(np.asarray(q, float), axis, 0)
        phi = np.asarray(phi, float)
        if q.ndim == 1 and phi.ndim >= 1:
            q = q[:, None]
        mp = self._m.reshape((-1,) + (1,) * (q.ndim - 1)) * phi
        c, s = np.cos(mp), np.sin(mp)
        a, b = q[self._ia], q[self._ib]
        out = np.empty(np.broadcast_shapes(q.shape, (1,) + c.shape[1:]))
        out[0] = q[0]
        out[self._ia] = c * a - s * b
        out[self._ib] = s * a + c * b
        return np.moveaxis(out, 0, axis)

    def derivative(self, q, axis: int = 0):
        """D q: the coefficients of df/dβ."""
        q = np.moveaxis(np.asarray(q, float), axis, 0)
        m = self._m.reshape((-1,) + (1,) * (q.ndim - 1))
        out = np.zeros_like(q)
        out[self._ia] = m * q[self._ib]
        out[self._ib] = -m * q[self._ia]
        return np.moveaxis(out, 0, axis)

    def rotation_matrices(self, phi):
        """R(φ) as dense matrices (n_t, n_q, n_q) — for tests and references."""
        phi = np.atleast_1d(np.asarray(phi, float))
        return np.moveaxis(self.rotate(np.eye(self.n_q)[:, :, None], phi), -1, 0)


# --------------------------------------------------------------------------- Gram by FFT

def _gram_index(orders_x, kinds_x, orders_y, kinds_y):
    bx = np.where(kinds_x == 0, 1.0 + 0j, -1j)   # b_p(θ) = Re(β_p e^{i m_p θ})
    by = np.where(kinds_y == 0, 1.0 + 0j, -1j)
    jp = orders_x[:, None] + orders_y[None, :]
    jm = orders_x[:, None] - orders_y[None, :]
    cp = 0.5 * bx[:, None] * by[None, :]
    cm = 0.5 * bx[:, None] * np.conj(by)[None, :]
    return jp, jm, cp, cm


def uniform_gram(w, theta0: float, ring_x: FourierRing, ring_y: FourierRing | None = None,
                 index=None):
    """Σ_k w_k S_x(θ_k)ᵀ S_y(θ_k) on the uniform grid θ_k = θ0 + 2πk/N, by one real FFT.

    ``w``: (n_t, N) weights (time first); returns (n_t, n_qx, n_qy). Exact (to round-off) as
    long as m_x,max + m_y,max ≤ N/2."""
    ring_y = ring_x if ring_y is None else ring_y
    w = np.asarray(w, float)
    N = w.shape[-1]
    J = ring_x.M + ring_y.M
    if 2 * J > N:
        raise ValueError(f"a grid of {N} points cannot resolve harmonic sums up to {J}")
    if index is None:
        index = _gram_index(ring_x.orders, ring_x.kinds, ring_y.orders, ring_y.kinds)
    jp, jm, cp, cm = index
    R = np.fft.rfft(w, axis=-1)[..., :J + 1]                      # Σ w e^{−2πijk/N}
    W = np.exp(1j * np.arange(J + 1) * theta0) * np.conj(R)        # W_j = Σ w e^{ijθ_k}, j ≥ 0
    Wp = W[..., jp]                                                # (n_t, n_qx, n_qy)
    Wm = W[..., np.abs(jm)]
    Wm = np.where(jm < 0, np.conj(Wm), Wm)
    return (cp * Wp).real + (cm * Wm).real


class UniformGram:
    """The linear map w ↦ Σ_k w_k S_x(θ_k)ᵀ S_y(θ_k) of :func:`uniform_gram` for one grid
    θ_k = θ0 + 2πk/N, precomputed: one real FFT of the weights, then one matrix product with a
    constant (2(J+1), n_qx n_qy) matrix G from the FFT's real and imaginary parts to the Gram
    entries (no complex gathers per sample). ``gram(w)`` takes weights (..., N), any leading
    shape (e.g. several weight sets stacked), and returns (..., n_qx, n_qy)."""

    def __init__(self, theta0: float, n_points: int, ring_x: FourierRing,
                 ring_y: FourierRing | None = None):
        ring_y = ring_x if ring_y is None else ring_y
        N = int(n_points)
        J = ring_x.M + ring_y.M
        if 2 * J > N:
            raise ValueError(f"a grid of {N} points cannot resolve harmonic sums up to {J}")
        jp, jm, cp, cm = _gram_index(ring_x.orders, ring_x.kinds, ring_y.orders, ring_y.kinds)
        P = np.exp(1j * np.arange(J + 1) * theta0)          # W_j = P_j conj(R_j), j >= 0
        shape = jp.shape
        G = np.zeros((2 * (J + 1), shape[0] * shape[1]))
        col = np.arange(jp.size)
        # Re(c conj(R)) = Re c Re R + Im c Im R;  Re(c R) = Re c Re R − Im c Im R
        c1 = (cp * P[jp]).ravel()
        np.add.at(G, (jp.ravel(), col), c1.real)
        np.add.at(G, (J + 1 + jp.ravel(), col), c1.imag)
        am = np.abs(jm).ravel()
        neg = (jm < 0).ravel()
        c2 = np.where(neg, cm.ravel() * np.conj(P[am]), cm.ravel() * P[am])
        np.add.at(G, (am, col), c2.real)
        np.add.at(G, (J + 1 + am, col), np.where(neg, -c2.imag, c2.imag))
        self.G, self.J, self.N, self.shape = G, J, N, shape

    def __call__(self, w):
        w = np.asarray(w, float)
        if w.shape[-1] != self.N:
            raise ValueError(f"expected weights on {self.N} points, found {w.shape[-1]}")
        R = np.fft.rfft(w, axis=-1)[..., :self.J + 1]
        X = np.concatenate([R.real, R.imag], axis=-1)
        lead = X.shape[:-1]
        return (X.reshape(-1, X.shape[-1]) @ self.G).reshape(lead + self.shape)
