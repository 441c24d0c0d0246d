"""Exudyn's symbolic user functions (``exudyn.symbolic``) for the force of the Exudyn backend
(issue 21): ``integrate_exudyn(..., user_functions="symbolic")``.

The force user function f_user(t, q, q') of :mod:`windmill_fe.backends.exudyn` (seed 3.1)

    f_user = Φᵀ(f_u(φ, Ω, Ω̇) + f_0) + Φ_nlᵀ f_nl(Φ_nl q, Φ_nl q')

is recorded once as an Exudyn expression tree (sin, cos, sqrt, max, IfThenElse of the
coordinates ``q[i]``, ``q_t[i]`` and the time ``t``), which Exudyn then evaluates in C++ with
no Python call per step. What the expression language can hold, and therefore what this route
takes (else ValueError saying which part does not fit; use ``user_functions="python"``):

* at most 7 coordinates: in Exudyn 1.13.6 a ``symbolic.Vector`` of 8 or more entries corrupts
  the heap when it is freed (``free(): invalid pointer``, the process aborts — checked for 8,
  9, 10, 11, 12, 16, 32, 100 entries, with and without a name or recording; 1–7 are fine), and
  q, q_t and the returned force are such vectors — so the reduced rig and engine models cannot
  take this route at all;
* the speed law constant or a ramp (φ = φ0 + Ω0 t + ½Ω̇t² in closed form), without a
  gyroscopic term when the speed varies;
* Φ_nl a selection of coordinates (physical coordinates, Craig–Bampton boundary DOFs);
* every nonlinear element a rigid-ring rub (``ring_contact``, seed 2.1–2.10: penalty normal
  law ``linear`` 2.2, ``hunt_crossley`` 2.3 or ``smooth_linear``, the safeguard 4.7, Coulomb
  friction μ f_n with the direction s = sign(Ω_r − Ω_s) of R ≫ h) without ring offsets,
  ``rotor_radius`` or tangential damping c_t (a per-element rule here, not in the element: the
  element protocol has no symbolic form).

Two limits of Exudyn 1.13.6 met on the way: ``advancedUtilities.CreateSymbolicUserFunction``
records a ``StdVector`` argument as an empty vector, so any ``q[i]`` raises
``InternalError: VectorExpressionBase::operator[] index out of range`` — the function is
therefore recorded here with ``q``, ``q_t`` of the model's size and handed to
``symbolic.UserFunction.SetUserFunctionFromDict``; and the ``jacobianUserFunction`` of
ObjectGenericODE2 returns a matrix (``py::object``), which the symbolic recording does not
cover — generalized-α keeps our Python Jacobian beside the symbolic force. The recorded force
is checked against the Python one at a few states before it is used.
"""
from __future__ import annotations

import numpy as np

__all__ = ["symbolic_force", "SUPPORTED_ELEMENT", "MAX_COORDINATES"]

#: the largest symbolic.Vector Exudyn 1.13.6 frees without corrupting the heap
MAX_COORDINATES = 7

SUPPORTED_ELEMENT = "ring_contact"
_LAWS = ("linear", "hunt_crossley", "smooth_linear")


def _unsupported(el):
    """Why the ring contact ``el`` has no symbolic form here (a str), or None."""
    p = el.params
    if getattr(el, "type_name", None) != SUPPORTED_ELEMENT:
        return (f"element {el.name!r} ({getattr(el, 'type_name', type(el).__name__)}) has no "
                f"symbolic form (only {SUPPORTED_ELEMENT})")
    if p["law"] not in _LAWS:
        return f"ring contact {el.name!r}: law {p['law']!r} has no symbolic form"
    for key in ("rotor_offset", "stator_offset", "c_t"):
        if float(p.get(key) or 0.0) != 0.0:
            return f"ring contact {el.name!r}: {key} ≠ 0 has no symbolic form here"
    if p.get("rotor_radius") is not None:
        return (f"ring contact {el.name!r}: rotor_radius (slip-velocity friction direction) "
                "has no symbolic form here")
    return None


def _check_applies(forcing):
    """The reasons the symbolic route does not apply (empty list: it applies)."""
    why = []
    if forcing.n > MAX_COORDINATES:
        why.append(f"{forcing.n} coordinates: Exudyn 1.13.6's symbolic.Vector of more than "
                   f"{MAX_COORDINATES} entries aborts the process when freed ('free(): invalid "
                   "pointer')")
    if forcing.G is not None:
        why.append("a gyroscopic term at a varying speed")
    if forcing.ramp is None:
        why.append("the speed law is neither constant nor a ramp")
    if forcing.n_nl and forcing.select is None:
        why.append("the nonlinear DOFs are not a selection of the integrated coordinates "
                   "(modal truncation): Φ_nl q would be a dense sum per DOF")
    for el in forcing.form.problem.elements:
        reason = _unsupported(el)
        if reason:
            why.append(reason)
    return why


def _normal_force(esym, R, law, k, c, eps, safeguard, delta, ddot):
    """f_n of the normal law (elements/contact_laws.normal_law_scalar) as an expression."""
    zero = R(0.0)
    if law == "linear":
        f = k * delta + c * ddot
        on = esym.max(f, zero) if safeguard else f
        return esym.IfThenElse(delta > zero, on, zero)
    if law == "hunt_crossley":
        pen = esym.max(delta, zero)
        fk = k * pen * esym.sqrt(pen)
        f = fk + c * (1.5 * k) * pen * esym.sqrt(pen) * ddot
    else:   # smooth_linear: k ε softplus(δ/ε) + c sigmoid(δ/ε) δ̇
        x = delta / eps
        softplus = esym.max(x, zero) + esym.log(R(1.0) + esym.exp(-esym.abs(x)))
        f = (k * eps) * softplus
        if c:
            f = f + c * ddot / (R(1.0) + esym.exp(-x))
    return esym.max(f, zero) if safeguard else f


def symbolic_force(exu, mbs, forcing):
    """(user function, keep-alive objects) of f_user as an Exudyn symbolic user function for the
    ObjectGenericODE2 ``forceUserFunction``; ValueError when it does not apply (the reasons)."""
    why = _check_applies(forcing)
    if why:
        raise ValueError("user_functions='symbolic' does not apply: " + "; ".join(why)
                         + " (use user_functions='python')")
    esym = exu.symbolic
    R = esym.Real
    n = forcing.n
    form = forcing.form
    w0, acc, p0 = forcing.ramp
    stored = esym.GetRecording()
    esym.SetRecording(True)
    try:
        t = R("t", 0.0)
        item = R("itemNumber", 0)
        q = esym.Vector("q", [0.0] * n)
        q_t = esym.Vector("q_t", [0.0] * n)
        phi = p0 + w0 * t + (0.5 * acc) * t * t
        om = w0 + acc * t
        f = [R(float(x)) for x in forcing.f0]
        for j, r in enumerate(forcing.ratios):   # Σ_r Re ζ_r a_r + Im ζ_r b_r (see _Forcing)
            c, s = esym.cos(r * phi), esym.sin(r * phi)
            w2, wd = (r * r) * om * om, r * acc
            z = (w2 * c + wd * s, w2 * s - wd * c)
            for col, zc in zip((2 * j, 2 * j + 1), z):
                a = forcing.AB[:, col]
                for i in np.flatnonzero(a):
                    f[i] = f[i] + float(a[i]) * zc
        if forcing.n_nl:
            from windmill_fe.solvers.marching import compiled_kernels
            ratio = form.problem.system.spool_ratio
            kern = compiled_kernels(form)
            if kern is None:
                raise ValueError("user_functions='symbolic' needs the element positions of the "
                                 "compiled kernels (numba): use user_functions='python'")
            sel = forcing.select
            for e, el in enumerate(form.problem.elements):
                pos = kern.pos[kern.poff[e]:kern.poff[e + 1]]
                _ring_contact(esym, R, el, ratio, sel, pos, om, q, q_t, f)
        fun, keep = _recorded(exu, mbs, t, item, q, q_t, f)
    finally:
        esym.SetRecording(stored)
    _verify(fun, mbs, forcing)
    return fun, keep


def _ring_contact(esym, R, el, ratio, sel, pos, om, q, q_t, f):
    """Add the ring contact's forces (seed 2.5–2.10) to the expressions ``f``."""
    p = el.params
    law = el.law
    k, c = float(law.k), float(law.c)
    eps = float(getattr(law, "eps", 0.0) or 0.0)
    h, mu = float(el.h), float(el.mu)
    coord = [int(sel[i]) for i in pos]          # coordinate of each local DOF
    ay = q[coord[0]]
    az = q[coord[1]]
    vy, vz = q_t[coord[0]], q_t[coord[1]]
    grounded = len(coord) == 2
    if not grounded:
        ay, az = ay - q[coord[2]], az - q[coord[3]]
        vy, vz = vy - q_t[coord[2]], vz - q_t[coord[3]]
    d = esym.sqrt(ay * ay + az * az)
    inv_d = R(1.0) / esym.max(d, R(1e-300))
    delta = d - h
    ddot = (ay * vy + az * vz) * inv_d           # δ̇_n = Re(ȧ e^{−iψ})
    fn = _normal_force(esym, R, p["law"], k, c, eps, bool(law.safeguard), delta, ddot)
    r_rot = 1.0 if el.spool is None else float(ratio[el.spool])
    ss = p.get("stator_spool")
    r_sta = float(ratio[ss]) if ss is not None else 0.0
    s = esym.sign((r_rot - r_sta) * om)          # friction direction, R ≫ h
    g = fn * inv_d                               # f_n / |a|
    fy = g * (ay - mu * s * az)                  # F_s = f_n e^{iψ}(1 + iμs), on the stator
    fz = g * (az + mu * s * ay)
    f[coord[0]] = f[coord[0]] - fy
    f[coord[1]] = f[coord[1]] - fz
    if not grounded:
        if not p["friction_on_stator"]:
            fy, fz = g * ay, g * az
        f[coord[2]] = f[coord[2]] + fy
        f[coord[3]] = f[coord[3]] + fz


def _recorded(exu, mbs, t, item, q, q_t, f):
    esym = exu.symbolic
    ret = esym.Vector([x if isinstance(x, esym.Real) else esym.Real(float(x)) for x in f])
    spec = {"functionName": "windmill_force", "argList": [mbs, t, item, q, q_t],
            "argTypeList": ["MainSystem", "Real", "Index", "StdVector", "StdVector"],
            "returnValue": ret, "returnType": "StdVector"}
    fun = esym.UserFunction()
    fun.SetUserFunctionFromDict(mbs, spec, "forceUserFunction", None, "ObjectGenericODE2")
    return fun, (t, item, q, q_t, ret, spec)   # the tree must outlive the function


def _verify(fun, mbs, forcing):
    """The recorded force equals the Python one (``forcing.force``) at a few states around the
    clearance (relative 1e-10 of the force scale: the same formulas, summed in another order), else
    RuntimeError — a wrong symbolic form is never used."""
    rng = np.random.default_rng(21)
    n = forcing.n
    calls = forcing.nfev
    for t in (0.0, 0.37, 1.91):
        for scale in (0.0, 1.0, 3.0):
            qv = rng.standard_normal(n) * scale
            vv = rng.standard_normal(n) * scale
            ref = np.asarray(forcing.force(mbs, t, 0, list(qv), list(vv)))
            got = np.asarray(fun.Evaluate(mbs, t, 0, list(qv), list(vv)), float)
            tol = 1e-10 * (np.abs(ref).max() + 1.0)
            if got.shape != ref.shape or np.abs(got - ref).max() > tol:
                raise RuntimeError("Exudyn symbolic user function: the recorded force differs "
                                   f"from the Python one by {np.abs(got - ref).max():.3e} at "
                                   f"t = {t}: use user_functions='python'")
    forcing.nfev = calls
