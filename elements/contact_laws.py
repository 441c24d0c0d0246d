"""Contact laws shared by every contact element: normal laws f_n(δ, δ̇) ≥ 0 with analytic
derivatives, Coulomb friction and tangential contact damping.

Everything is elementwise and vectorized (any array shape, broadcasting); nothing here knows
about geometry. ``δ`` is the *signed* gap function (penetration depth, > 0 in contact, < 0 the
remaining clearance), ``δ̇`` its rate.

Normal laws (seed eqs 2.2–2.4, 4.1–4.7)
-----------------------------------------
Every law is written with the same three ingredients so the element code never branches on the
law:

* the (regularized) penetration ``p(δ)`` — δ₊ = max(δ, 0) for the non-smooth laws,
  ε·softplus(δ/ε) for the smooth one;
* the elastic force ``f_k(δ)`` — k p (``linear``, ``smooth_linear``) or k p^{3/2}
  (``hunt_crossley``);
* the damping gate ``g(δ)`` that multiplies every contact damping coefficient, normal *and*
  tangential (seed 4.3/4.4 use the same gate for c_n and c_t): H(δ) for ``linear``,
  σ(δ/ε) = p'(δ) for ``smooth_linear`` and (3/2) k p^{3/2} for ``hunt_crossley``.

The normal force is then ``f_n = S(f_k(δ) + c g(δ) δ̇)`` where S is the safeguard of eq. 4.7:
S(x) = max(x, 0) (``safeguard=True``, the default) — the damping force of a separating contact
(δ̇ < 0) may cancel the elastic force but never exceed it, so the law never attracts. For
Hunt–Crossley this is exactly seed 4.7, f = k δ^{3/2} (1 − min(3/2 c |δ̇|, 1)); for the linear
law it removes the negative force of seed Fig. 2.3(a). The Jacobian is consistent: zero where
the safeguard is active. ``safeguard=False`` gives the raw law (2.2 as written).

``linear`` (2.2)            f_n = k δ + c δ̇ for δ > 0, else 0.  [k] = N/m, [c] = N s/m.
                            C⁰ at δ = 0 (a kink; a jump when c δ̇ ≠ 0).
``hunt_crossley`` (2.3)     f_n = k δ^{3/2} (1 + 3/2 c δ̇) for δ > 0, else 0.
                            [k] = N/m^{3/2}, [c] = s/m; restitution ε = 1 − c δ̇₀ (2.4).
                            C¹ in δ (f, f' → 0 at δ = 0), not C².
``smooth_linear``           f_n = k ε sp(δ/ε) + c σ(δ/ε) δ̇ with sp(x) = ln(1 + eˣ) (softplus),
                            σ(x) = 1/(1 + e⁻ˣ) = sp'(x); ε [m] is the regularization length.
                            C^∞ in (δ, δ̇) (with c = 0 the safeguard never acts: f > 0 always;
                            with c > 0 only the set f_raw = 0 of a strongly damped separation
                            is C⁰). Convex elastic potential, tangent stiffness k σ ∈ (0, k).
                            Error bound against ``linear`` with the same k, c:
                              |f_k,ε − k δ₊| = k ε ln(1 + e^{−|δ|/ε}) ≤ k ε min(ln 2, e^{−|δ|/ε}),
                            i.e. O(ε) uniformly (worst at δ = 0) and exponentially small a few ε
                            away from first contact; the damping term differs by
                            c |δ̇| σ(−|δ|/ε) ≤ c |δ̇| e^{−|δ|/ε} (pointwise → 0 for δ ≠ 0; the
                            linear law itself jumps at δ = 0 when c ≠ 0). Far from contact
                            (δ ≪ −ε) f → 0 like k ε e^{δ/ε}.

Friction (2.10) and tangential contact damping (4.4, 4.6)
---------------------------------------------------------
:func:`coulomb` gives the friction force on a body sliding with relative velocity v_t against the
other body: f_t = −μ f_n s(v_t), opposing the slip. ``s`` is sign(v) (``v_reg = 0``, stick is not
modelled — seed 2.11 argues it is unlikely) or the regularized direction tanh(v/v_reg) for
solvers that need a smooth friction law at low slip velocity (|s − sign| ≤ 2 e^{−2|v|/v_reg}).
Any odd non-decreasing s makes the friction power −μ f_n s(v) v ≤ 0.
:meth:`NormalLaw.tangential` gives the tangential damping force c_t g(δ) v (same gate as the
normal damping, seed 4.4).

Schema helpers (shared by the contact elements)
-----------------------------------------------
:func:`contact_law_fields` (the YAML keys of the law: ``law``, ``k_c``, ``c_c``, ``c_t``,
``epsilon``, ``safeguard``, ``mu``, ``slip_regularization``), :func:`with_defaults` (defaults,
required keys, ranges and cross-checks of any element's ``params``, for its constructor and
``refresh()``), :func:`law_cross_check` and :func:`build_law` (the law of those keys).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from windmill_fe.element import Field

__all__ = ["NormalLaw", "Linear", "HuntCrossley", "SmoothLinear", "normal_law", "LAWS",
           "friction_direction", "coulomb", "softplus", "sigmoid", "contact_law_fields",
           "with_defaults", "law_cross_check", "build_law", "law_tangential"]


# --------------------------------------------------------------------------- helpers

def softplus(x):
    """ln(1 + eˣ), overflow-free."""
    return np.logaddexp(0.0, x)


def sigmoid(x):
    """1 / (1 + e⁻ˣ), overflow-free."""
    x = np.asarray(x, float)
    e = np.exp(-np.abs(x))
    return np.where(x >= 0, 1.0 / (1.0 + e), e / (1.0 + e))


# --------------------------------------------------------------------------- normal laws

@dataclass(frozen=True)
class NormalLaw:
    """Base of the normal laws. ``k`` contact stiffness, ``c`` normal contact damping (units
    depend on the law, see the module doc), ``safeguard``: clip f_n at 0 (seed 4.7)."""

    k: float
    c: float = 0.0
    safeguard: bool = True

    name: ClassVar[str] = ""
    smooth: ClassVar[bool] = False  # C¹ or better in δ (FD-checkable everywhere)

    def __post_init__(self):
        if not (np.isfinite(self.k) and self.k > 0):
            raise ValueError(f"{self.name}: contact stiffness k must be > 0, got {self.k!r}")
        if not (np.isfinite(self.c) and self.c >= 0):
            raise ValueError(f"{self.name}: contact damping c must be >= 0, got {self.c!r}")

    # --- ingredients (override) ------------------------------------------------------
    def penetration(self, delta, derivative: bool = True):
        """(p, dp/dδ): the (regularized) penetration δ₊ (``derivative=False``: (p, None))."""
        d = np.asarray(delta, float)
        return np.maximum(d, 0.0), ((d > 0).astype(float) if derivative else None)

    def elastic(self, delta):
        """(f_k, df_k/dδ)."""
        raise NotImplementedError

    def gate(self, delta, derivative: bool = True):
        """(g, dg/dδ): the factor multiplying every damping coefficient (``derivative=False``:
        (g, None))."""
        raise NotImplementedError

    # --- the law ------------------------------------------------------------------------
    def raw(self, delta, delta_dot):
        """(f_raw, ∂/∂δ, ∂/∂δ̇) before the safeguard."""
        fk, dfk = self.elastic(delta)
        if self.c == 0.0:
            z = np.zeros_like(fk)
            return fk, dfk, z + np.zeros_like(np.asarray(delta_dot, float))
        g, dg = self.gate(delta)
        dd = np.asarray(delta_dot, float)
        return fk + self.c * g * dd, dfk + self.c * dg * dd, self.c * g + 0.0 * dd

    def evaluate(self, delta, delta_dot):
        """(f_n, ∂f_n/∂δ, ∂f_n/∂δ̇) with the safeguard applied consistently."""
        f, fd, fv = self.raw(delta, delta_dot)
        f, fd, fv = np.broadcast_arrays(f, fd, fv)
        if self.safeguard:
            on = f > 0
            f, fd, fv = np.where(on, f, 0.0), np.where(on, fd, 0.0), np.where(on, fv, 0.0)
        return f, fd, fv

    def value(self, delta, delta_dot):
        """f_n only (safeguard applied), without the derivatives."""
        fk = self.elastic(delta)[0]
        if self.c:
            fk = fk + self.c * self.gate(delta, False)[0] * np.asarray(delta_dot, float)
        else:
            fk = fk + np.zeros_like(np.asarray(delta_dot, float))
        return np.maximum(fk, 0.0) if self.safeguard else fk

    def __call__(self, delta, delta_dot=0.0):
        return self.value(delta, delta_dot)

    def tangential(self, delta, v, c_t: float, derivatives: bool = True):
        """Tangential contact damping (seed 4.4): f = c_t g(δ) v with (f, ∂f/∂δ, ∂f/∂v)
        (``derivatives=False``: f alone)."""
        g, dg = self.gate(delta, derivatives)
        v = np.asarray(v, float)
        if not derivatives:
            return c_t * g * v
        return c_t * g * v, c_t * dg * v, c_t * g + 0.0 * v

    def describe(self) -> str:
        return f"{self.name}(k={self.k:g}, c={self.c:g})"


@dataclass(frozen=True)
class Linear(NormalLaw):
    """Seed 2.2: f_n = k δ + c δ̇ for δ > 0, else 0 (non-smooth at first contact)."""

    name: ClassVar[str] = "linear"
    smooth: ClassVar[bool] = False

    def elastic(self, delta):
        p, dp = self.penetration(delta)
        return self.k * p, self.k * dp

    def gate(self, delta, derivative: bool = True):
        """H(δ); with ``derivative=False`` as the boolean mask δ > 0 (it only multiplies)."""
        d = np.asarray(delta, float)
        if not derivative:
            return d > 0, None
        return (d > 0).astype(float), np.zeros_like(d)

    def value(self, delta, delta_dot):
        d = np.asarray(delta, float)
        f = self.k * d
        if self.c:
            f = f + self.c * np.asarray(delta_dot, float)
        else:
            f = f + np.zeros_like(np.asarray(delta_dot, float))
        if self.safeguard:
            f = np.maximum(f, 0.0)   # f ≥ 0, then 0 out of contact (δ ≤ 0)
        return f * (d > 0)

    def evaluate(self, delta, delta_dot):
        """(f_n, ∂f_n/∂δ, ∂f_n/∂δ̇) as the base class computes them, in fewer array passes
        (the same arithmetic: f = k δ + c δ̇ where δ > 0; zero where the safeguard acts)."""
        d = np.asarray(delta, float)
        f = self.k * d
        if self.c:
            f += self.c * np.asarray(delta_dot, float)
        else:
            f = f + np.zeros_like(np.asarray(delta_dot, float))
        on = np.broadcast_to(d > 0, f.shape)
        if self.safeguard:
            on = on & (f > 0)
        f = np.where(on, f, 0.0)
        return f, np.where(on, self.k, 0.0), np.where(on, float(self.c), 0.0)


@dataclass(frozen=True)
class HuntCrossley(NormalLaw):
    """Seed 2.3: f_n = k δ^{3/2} (1 + 3/2 c δ̇) for δ > 0, else 0; [k] = N/m^{3/2}, [c] = s/m."""

    name: ClassVar[str] = "hunt_crossley"
    smooth: ClassVar[bool] = True  # C¹ (f' = 3/2 k δ^{1/2} → 0)

    def elastic(self, delta):
        p, _ = self.penetration(delta, False)
        s = np.sqrt(p)
        return self.k * p * s, 1.5 * self.k * s

    def gate(self, delta, derivative: bool = True):
        p, _ = self.penetration(delta, False)
        s = np.sqrt(p)
        return 1.5 * self.k * p * s, (2.25 * self.k * s if derivative else None)

    def restitution(self, delta_dot_impact):
        """Coefficient of restitution ε = 1 − c δ̇₀ (seed 2.4)."""
        return 1.0 - self.c * np.asarray(delta_dot_impact, float)


@dataclass(frozen=True)
class SmoothLinear(NormalLaw):
    """Softplus-regularized linear law: f_n = k ε sp(δ/ε) + c σ(δ/ε) δ̇ (C^∞, → ``linear`` as
    ε → 0 with |f_k − k δ₊| ≤ k ε ln 2). ``eps`` [m] is the regularization length."""

    eps: float = 1e-3
    name: ClassVar[str] = "smooth_linear"
    smooth: ClassVar[bool] = True

    def __post_init__(self):
        super().__post_init__()
        if not (np.isfinite(self.eps) and self.eps > 0):
            raise ValueError(f"smooth_linear: eps must be > 0, got {self.eps!r}")

    def penetration(self, delta, derivative: bool = True):
        x = np.asarray(delta, float) / self.eps
        return self.eps * softplus(x), (sigmoid(x) if derivative else None)

    def elastic(self, delta):
        p, dp = self.penetration(delta)
        return self.k * p, self.k * dp

    def gate(self, delta, derivative: bool = True):
        x = np.asarray(delta, float) / self.eps
        s = sigmoid(x)
        return s, (s * (1.0 - s) / self.eps if derivative else None)

    def error_bound(self, delta=0.0):
        """Upper bound of |f_k,ε(δ) − k δ₊| (elastic part)."""
        x = np.abs(np.asarray(delta, float)) / self.eps
        return self.k * self.eps * np.minimum(np.log(2.0), np.exp(-x))

    def describe(self) -> str:
        return f"{self.name}(k={self.k:g}, c={self.c:g}, eps={self.eps:g})"


LAWS: dict[str, type[NormalLaw]] = {cls.name: cls for cls in (Linear, HuntCrossley, SmoothLinear)}


def normal_law(name: str, **params) -> NormalLaw:
    """Build a normal law by name: ``normal_law('linear', k=20.0, c=0.0)``,
    ``normal_law('hunt_crossley', k=1e10, c=0.01)``, ``normal_law('smooth_linear', k=20, eps=1e-3)``.
    Parameters: k, c (default 0), safeguard (default True), eps (smooth_linear only)."""
    try:
        cls = LAWS[name]
    except KeyError:
        raise ValueError(f"unknown contact law {name!r}; available: {', '.join(LAWS)}") from None
    eps = params.pop("eps", None)
    if eps is not None:
        if cls is not SmoothLinear:
            raise ValueError(f"contact law {name!r} takes no eps (only smooth_linear does)")
        params["eps"] = eps
    return cls(**params)


# --------------------------------------------------------------------------- friction

def friction_direction(v, v_reg: float = 0.0, derivative: bool = True):
    """(s, ds/dv): sign(v) for ``v_reg = 0`` (derivative 0 away from v = 0, s(0) = 0), else
    the regularized direction tanh(v / v_reg); ``derivative=False``: (s, None)."""
    v = np.asarray(v, float)
    if not v_reg:
        s = np.sign(v)
        return s, (np.zeros_like(v) if derivative else None)
    s = np.tanh(v / v_reg)
    return s, ((1.0 - s * s) / v_reg if derivative else None)


def coulomb(f_n, v, mu: float, v_reg: float = 0.0):
    """Coulomb friction on a body sliding at relative tangential velocity ``v`` (seed 2.10):
    f_t = −μ f_n s(v). Returns (f_t, ∂f_t/∂f_n, ∂f_t/∂v)."""
    s, ds = friction_direction(v, v_reg)
    f_n = np.asarray(f_n, float)
    return -mu * f_n * s, -mu * s, -mu * f_n * ds


# --------------------------------------------------------------------------- schema helpers

def contact_law_fields(length_unit_doc: str = "") -> dict[str, Field]:
    """The contact-law keys shared by the contact elements (same names and meaning as
    ``ring_contact``'s); ``length_unit_doc`` is appended to the units of k_c and c_c."""
    return {
        "law": Field("choice", default="linear", choices=tuple(LAWS),
                     doc="normal contact law: linear (2.2), hunt_crossley (2.3), smooth_linear "
                     "(softplus-regularized linear, for Newton-based solvers)"),
        "k_c": Field("float", required=True, check="positive",
                     doc="contact stiffness [N/m] (linear, smooth_linear) or [N/m^1.5] "
                     f"(hunt_crossley){length_unit_doc}"),
        "c_c": Field("float", default=0.0, check="nonnegative",
                     doc="normal contact damping: [N s/m] (linear, smooth_linear) or [s/m] "
                     f"(hunt_crossley){length_unit_doc}"),
        "c_t": Field("float", default=0.0, check="nonnegative",
                     doc="tangential contact damping (seed 4.4) on the slip velocity, same "
                     "units as c_c"),
        "epsilon": Field("float", unit="length", check="positive",
                         doc="regularization length of smooth_linear [m] (default 1e-3 of the "
                         "mean clearance)"),
        "safeguard": Field("bool", default=True,
                           doc="clip the normal force at zero: no attracting force (seed 4.7)"),
        "mu": Field("float", default=0.0, check="nonnegative", doc="Coulomb friction coefficient"),
        "slip_regularization": Field("float", default=0.0, check="nonnegative",
                                     doc="slip velocity [m/s] of the regularized friction "
                                     "direction tanh(v/v_reg); 0: sign(v)"),
    }


def _range_problem(field: Field, value) -> str | None:
    """What is wrong with a real ``value`` for a 'positive' / 'nonnegative' float field."""
    if field.kind != "float" or field.check is None or isinstance(value, bool):
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        return f"expected a real number, found {value!r}"
    if not math.isfinite(x):
        return f"expected a finite real number, found {value!r}"
    if field.check == "positive" and not x > 0:
        return f"must be > 0, found {value!r}"
    if field.check == "nonnegative" and not x >= 0:
        return f"must be >= 0, found {value!r}"
    return None


def with_defaults(cls, params: dict[str, Any]) -> dict[str, Any]:
    """``params`` of element class ``cls`` with its schema defaults filled in (None values
    dropped); required keys, the ranges of 'positive' / 'nonnegative' reals and
    ``cls.cross_check`` enforced (ValueError naming the element type and the keys)."""
    defaults = {k: f.default for k, f in cls.fields.items() if f.default is not None}
    params = {**defaults, **{k: v for k, v in params.items() if v is not None}}
    missing = [k for k, f in cls.fields.items() if f.required and k not in params]
    if missing:
        raise ValueError(f"{cls.type_name}: missing {', '.join(missing)}")
    problems = [(k, m) for k, f in cls.fields.items() if k in params
                for m in [_range_problem(f, params[k])] if m is not None]
    problems += cls.cross_check(params)
    if problems:
        raise ValueError(f"{cls.type_name}: " + "; ".join(f"{k}: {m}" for k, m in problems))
    return params


def law_cross_check(p) -> list[tuple[str, str]]:
    """Problems between the law keys: ``epsilon`` belongs to ``smooth_linear`` only."""
    out = []
    if p.get("epsilon") is not None and p.get("law", "linear") != "smooth_linear":
        out.append(("epsilon", "epsilon is the regularization length of law smooth_linear "
                    f"only (law is {p.get('law', 'linear')})"))
    return out


def build_law(p, clearance_scale: float, k_scale: float = 1.0) -> NormalLaw:
    """The normal law of the keys of :func:`contact_law_fields`: stiffness k_c · ``k_scale``
    (e.g. a blade stiffness in series), smooth_linear's ε defaulting to 1e-3 ``clearance_scale``
    [m]."""
    kw = dict(k=float(p["k_c"]) * k_scale, c=float(p["c_c"]), safeguard=bool(p["safeguard"]))
    if p["law"] == "smooth_linear":
        kw["eps"] = float(p.get("epsilon") or 1e-3 * clearance_scale)
    return normal_law(p["law"], **kw)


def law_tangential(law, delta, v, c_t):
    """Tangential damping −c_t g(δ) v on the sliding body (seed 4.4): (F, ∂F/∂δ, ∂F/∂v)."""
    if not c_t:
        z = np.zeros(np.broadcast_shapes(np.shape(delta), np.shape(v)))
        return z, z, z
    f, fd, fv = law.tangential(delta, v, c_t)
    return -f, -fd, -fv


# --------------------------------------------------------------------------- scalar kernels
# One-sample versions of the laws above for the compiled element kernels
# (windmill_fe.element.kernels): the same arithmetic in the same order, so that a kernel reproduces
# ``evaluate`` to round-off. ``kind`` is LAW_CODES[law.name].

from windmill_fe.element.kernels import jitted  # noqa: E402

LAW_CODES = {"linear": 0, "hunt_crossley": 1, "smooth_linear": 2}


def law_kernel_parameters(law: NormalLaw) -> tuple[list[float], list[int]]:
    """([k, c, eps], [kind, safeguard]) of a normal law for the scalar kernels."""
    return ([float(law.k), float(law.c), float(getattr(law, "eps", 0.0))],
            [LAW_CODES[law.name], int(bool(law.safeguard))])


@jitted
def _softplus_scalar(x):
    """ln(1 + eˣ) as numpy's logaddexp(0, x)."""
    if x == 0.0:
        return math.log(2.0)
    if -x > 0.0:
        return math.log1p(math.exp(x))
    return x + math.log1p(math.exp(-x))


@jitted
def _sigmoid_scalar(x):
    e = math.exp(-abs(x))
    return 1.0 / (1.0 + e) if x >= 0 else e / (1.0 + e)


@jitted
def penetration_scalar(kind, eps, delta):
    """(p, dp/dδ) of :meth:`NormalLaw.penetration` for one sample."""
    if kind == 2:
        x = delta / eps
        return eps * _softplus_scalar(x), _sigmoid_scalar(x)
    return max(delta, 0.0), (1.0 if delta > 0 else 0.0)


@jitted
def gate_scalar(kind, k, eps, delta):
    """(g, dg/dδ) of :meth:`NormalLaw.gate` for one sample."""
    if kind == 0:
        return (1.0 if delta > 0 else 0.0), 0.0
    if kind == 1:
        p = max(delta, 0.0)
        s = math.sqrt(p)
        return 1.5 * k * p * s, 2.25 * k * s
    s = _sigmoid_scalar(delta / eps)
    return s, s * (1.0 - s) / eps


@jitted
def normal_law_scalar(kind, k, c, eps, safeguard, delta, ddot):
    """(f_n, ∂f_n/∂δ, ∂f_n/∂δ̇) of :meth:`NormalLaw.evaluate` (and its ``value``) for one
    sample (``kind`` from LAW_CODES, ``safeguard`` 0/1)."""
    if kind == 0:   # Linear.evaluate
        f = k * delta
        if c:
            f += c * ddot
        else:
            f = f + 0.0
        on = delta > 0
        if safeguard:
            on = on and f > 0
        if on:
            return f, k, c
        return 0.0, 0.0, 0.0
    if kind == 1:   # HuntCrossley: elastic k p^{3/2}
        p = max(delta, 0.0)
        s = math.sqrt(p)
        fk, dfk = k * p * s, 1.5 * k * s
    else:           # SmoothLinear: k ε sp(δ/ε)
        p, dp = penetration_scalar(kind, eps, delta)
        fk, dfk = k * p, k * dp
    if c == 0.0:
        f, fd, fv = fk, dfk, 0.0
    else:
        g, dg = gate_scalar(kind, k, eps, delta)
        f, fd, fv = fk + c * g * ddot, dfk + c * dg * ddot, c * g + 0.0 * ddot
    if safeguard and not f > 0:
        return 0.0, 0.0, 0.0
    return f, fd, fv


@jitted
def friction_direction_scalar(v, v_reg):
    """(s, ds/dv) of :func:`friction_direction` for one sample."""
    if not v_reg:
        return (1.0 if v > 0 else (-1.0 if v < 0 else (0.0 if v == 0 else v))), 0.0
    s = math.tanh(v / v_reg)
    return s, (1.0 - s * s) / v_reg
