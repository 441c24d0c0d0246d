"""Contract of every registered NONLINEAR element, parametrized over the registry × the
configurations it has (the linear elements' contract and the shared collection helpers are in
tests/test_elements_contract.py).

Every instance of the type in the shipped models (models/*.yaml, models/engine/*.yaml) with at
most NL_MAX_DOFS local DOFs, plus the type's own ``contract_examples()`` when it defines them (as
a linear element does: ``[(nodes, params, spool)]``). A registered nonlinear type with neither
fails ``test_every_registered_nonlinear_type_has_a_configuration``, naming it. Checked:
Jacobians against Richardson-extrapolated finite differences, batch against per-sample
evaluation, time-last shapes, ``velocity_dependent = False`` honoured.
"""
from __future__ import annotations

import re
from importlib.resources import files

import numpy as np
import pytest
from numpy.testing import assert_allclose

from windmill_fe import load_model, registry
from windmill_fe.element import AssemblyContext, is_nonlinear
from windmill_fe.element.motion import SpoolState, phase_slice
from test_elements_contract import _ctx, _type_names

# States in contact are found from the element itself, nothing element-specific: along a random
# direction d of its local DOFs, A₀ is the smallest amplitude of a log grid 1e-9 … 1e3 (model
# units) where |∂f/∂u(A d)| reaches half its largest value on the grid (contact engaged, for a
# kinked or a regularized law alike); the states are A = A₀·10^U(−½, ½) d (before and in
# contact), velocities L·Ω·N(0, 1) (L the median A₀, Ω drawn from the model's speed range,
# either sense), spool angles uniform.

#: local DOFs above which a shipped instance is left to the same type's smaller instances
#: (the engine models' contacts have 32-66 local DOFs since two_spool_engine puts a subset of
#: its ring nodes in contact; a larger instance is the same code, ~15 s per instance)
NL_MAX_DOFS = 128
#: states per instance and random directions of the directional-derivative checks per state
NL_SAMPLES, NL_DIRECTIONS = 30, 2
#: finite-difference steps relative to the state, h = step·|u| (resp. |v|): the round-off of
#: gaps that are differences of radii (~eps R / h) wants large steps, a regularized law
#: (smooth_linear's ε ~ 1e-5 m) small ones; measured on the shipped configurations, the best of
#: the three agrees to ≤ 3e-9 (one alone: up to 1.5e-6)
NL_STEPS = (1e-4, 1e-5, 1e-6)
#: |D(h) − D(2h)| above this fraction of |J| marks a stencil crossing a kink (contact onset,
#: Coulomb sign, linear casing interpolation): there the difference quotient is no reference.
#: Smooth stencils differ by O(h²) ~ 1e-10 plus round-off ~1e-9
NL_KINK = 1e-5
#: analytic vs Richardson-extrapolated central difference, relative to |J| (|w| = 1): measured
#: ≤ 3e-9 on every shipped configuration and variant; 1e-7 leaves a margin for other BLAS /
#: platforms' round-off, while a wrong or missing term is O(1) of its own size
NL_JAC_RTOL = 1e-7
#: batch vs per-sample evaluation and force/jacobian vs evaluate: the same arithmetic, only
#: sums over contact points / blades may be paired differently in blocks (round-off)
NL_BATCH_RTOL = 1e-12


def _nonlinear_type_names() -> list[str]:
    out = []
    for name in _type_names():
        try:
            if is_nonlinear(registry.get(name)):
                out.append(name)
        except Exception:  # reported by test_every_registered_type_has_contract_examples
            continue
    return out


def _shipped_model_files() -> list:
    root = files("windmill_fe.models")
    found = [p for p in root.iterdir() if p.name.endswith(".yaml")]
    found += [p for p in root.joinpath("engine").iterdir() if p.name.endswith(".yaml")]
    return sorted(found, key=lambda p: str(p))


_TYPE_RE = re.compile(r"\btype:\s*[\"']?([A-Za-z_]\w*)")


_MODELS: dict = {}


def _loaded(path):
    if path not in _MODELS:
        _MODELS[path] = load_model(path)
    return _MODELS[path]


def _nonlinear_configurations() -> dict[str, list]:
    """type name -> configurations [(label, source)]: source ('model', path) for a shipped
    model whose text names the type, ('examples', None) for the type's contract_examples()."""
    names = _nonlinear_type_names()
    out: dict[str, list] = {n: [] for n in names}
    for path in _shipped_model_files():
        used = set(_TYPE_RE.findall(path.read_text(encoding="utf-8"))) & set(names)
        if not used:
            continue
        rel = f"{path.parent.name}/{path.name}" if path.parent.name == "engine" else path.name
        small = {e.type_name for e in _loaded(str(path)).elements
                 if is_nonlinear(e) and len(tuple(e.dofs())) <= NL_MAX_DOFS}
        for n in sorted(used & small):
            out[n].append((rel, ("model", str(path))))
    for n in names:
        if _own_nonlinear_examples(registry.get(n)):
            out[n].append(("contract_examples", ("examples", None)))
    return out


def _own_nonlinear_examples(cls) -> list:
    try:
        return list(cls.contract_examples()) if hasattr(cls, "contract_examples") else []
    except NotImplementedError:
        return []


NL_CONFIGS = _nonlinear_configurations()
NL_CASES = [pytest.param(name, label, src, id=f"{name}-{label}")
            for name, configs in NL_CONFIGS.items() for label, src in configs]


class NonlinearCase:
    """One element ready to evaluate: the element (geometry bound by ``check``), its spools'
    speed ratios and the speed range [rad/s] the states are drawn from."""

    def __init__(self, el, ratios: dict, speed_range, where: str):
        self.el, self.ratios, self.where = el, ratios, where
        self.speed_range = speed_range
        self.n = len(tuple(el.dofs()))


def _variant(el, ctx, changes: dict, suffix: str):
    """The element with ``changes`` to its params, or None when they change nothing or do not
    make a valid configuration."""
    cls = type(el)
    changes = {k: v for k, v in changes.items() if el.params.get(k) != v}
    if not changes:
        return None
    params = {**el.params, **changes}
    if cls.cross_check(params):
        return None
    out = cls(params, name=f"{el.name}-{suffix}", spool=el.spool, group=el.group)
    return None if out.check(ctx) else out


def _variants(el, ctx, w_max) -> list:
    """Variants of a shipped instance that exercise what it leaves out: ``quiet`` — every
    non-negative float field whose default is 0 set to 0 (no friction, no contact damping, no
    offsets for the shipped contacts: velocity-independent); ``damped`` — for the penalty laws
    of ``contact_laws`` (linear, smooth_linear), normal and tangential damping c = 0.1 k_c / Ω
    (a damping force ~10 % of the stiffness force at whirl speed Ω: ∂f/∂v ≠ 0 is checked)."""
    fields = type(el).fields
    quiet = {k: 0.0 for k, f in fields.items()
             if f.kind == "float" and f.check == "nonnegative" and f.default == 0.0
             and el.params.get(k) is not None}
    out = [_variant(el, ctx, quiet, "quiet")]
    if {"c_c", "c_t", "k_c"} <= set(fields) and el.params.get("law") in ("linear",
                                                                          "smooth_linear"):
        c = 0.1 * float(el.params["k_c"]) / w_max
        out.append(_variant(el, ctx, {"c_c": c, "c_t": c}, "damped"))
    return [v for v in out if v is not None]


def _nonlinear_cases(name, src, variants: bool = False) -> list[NonlinearCase]:
    """The instances of configuration ``src`` (and with ``variants`` their _variants)."""
    kind, path = src
    cls = registry.get(name)
    out = []
    if kind == "model":
        model = _loaded(path)
        ratios = {s: sp.speed_ratio for s, sp in model.spools.items()}
        lo, hi = model.speed_range or (0.0, 2.0 * max(model.reference_speed, 1.0))
        ctx = AssemblyContext(model.coords, model.spool_ratio)
        for el in model.elements:
            if el.type_name != name or len(tuple(el.dofs())) > NL_MAX_DOFS:
                continue
            out += [NonlinearCase(e, ratios, (lo, hi), f"{path}: {e.name}")
                    for e in [el] + (_variants(el, ctx, hi) if variants else [])]
    else:
        for i, (nodes, params, spool) in enumerate(_own_nonlinear_examples(cls)):
            ctx = _ctx(nodes, 0.0)
            el = cls(params, name=f"{name}-{i}", spool=spool)
            assert el.check(ctx) == [], f"{name} contract example {i}: check fails"
            ratios = {spool: 1.0} if spool else {}
            out += [NonlinearCase(e, ratios, (0.0, 100.0), f"contract example {i}: {e.name}")
                    for e in [el] + (_variants(el, ctx, 100.0) if variants else [])]
    return out


def _spool_state(c: NonlinearCase, n, rng):
    lo, hi = c.speed_range
    omega = rng.uniform(max(lo, 0.05 * hi), hi, n) * rng.choice([1.0, 1.0, 1.0, -1.0], n)
    return SpoolState.make(rng.uniform(0.0, 2 * np.pi, n), omega, c.ratios), hi


def _contact_states(c: NonlinearCase, n, seed=0):
    """(u, v, phase, in_contact): n states around contact (see the section comment)."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(c.n, n))
    d /= np.linalg.norm(d, axis=0)
    ph, w_max = _spool_state(c, n, rng)
    zero = np.zeros((c.n, n))
    grid = 10.0 ** (np.arange(-36, 13) / 4)   # amplitudes 1e-9 .. 1e3 (model units)
    stiff = np.array([np.linalg.norm(c.el.evaluate(a * d, zero, ph)[1], axis=(0, 1))
                      for a in grid])       # (n_grid, n)
    engaged = stiff >= 0.5 * stiff.max(axis=0)
    reach = engaged.any(axis=0) & (stiff.max(axis=0) > 0)
    # (a one-sided contact on few DOFs is reached along about half of the directions)
    assert reach.mean() >= 0.2, f"{c.where}: no contact along {np.sum(~reach)} of {n} random " \
                                "directions up to amplitude 1e3"
    a0 = grid[np.argmax(engaged, axis=0)][reach]
    m = a0.size
    d, ph = d[:, reach], _take(ph, np.flatnonzero(reach))
    u = a0 * 10 ** rng.uniform(-0.5, 0.5, m) * d
    L = float(np.median(a0))
    v = L * w_max * rng.normal(size=u.shape)
    f = c.el.force(u, v, ph)
    contact = np.any(f != 0, axis=0)
    assert contact.mean() >= 0.4, f"{c.where}: only {contact.sum()} of {m} states in contact"
    return u, v, ph, contact


def _take(ph, idx):
    cut = lambda x: None if x is None else np.asarray(x)[idx]  # noqa: E731
    return SpoolState({k: cut(a) for k, a in ph.items()}, {k: cut(w) for k, w in ph.speed.items()},
                      cut(ph.reference_phase), cut(ph.reference_speed))


def _directional(el, u, v, ph, w, h, wrt):
    """Central difference of f along w (n_loc, n_t) with steps h (n_t,), in u or in v."""
    def f(s):
        return el.force(u + s * h * w, v, ph) if wrt == "u" else el.force(u, v + s * h * w, ph)
    return (f(1) - f(-1)) / (2 * h)


@pytest.mark.parametrize("name", _nonlinear_type_names())
def test_every_registered_nonlinear_type_has_a_configuration(name):
    cls = registry.get(name)
    assert NL_CONFIGS[name], (
        f"nonlinear element type {name!r} ({cls.__module__}.{cls.__name__}) has no contract "
        "configuration: no shipped model (models/*.yaml, models/engine/*.yaml) uses it and it "
        "defines no contract_examples() -> [(nodes, params, spool)]")
    cases = [c for _, src in NL_CONFIGS[name] for c in _nonlinear_cases(name, src)]
    assert cases, f"{name!r}: no shipped instance has at most {NL_MAX_DOFS} local DOFs"


@pytest.mark.parametrize("name,label,src", NL_CASES)
def test_nonlinear_jacobians_match_finite_differences(name, label, src):
    """∂f/∂u·w and ∂f/∂v·w against Richardson-extrapolated central differences along random
    directions w, at states before and in contact, with steps h = NL_STEPS·|u| (|v|): the best
    of the three must agree (round-off grows at the small steps, the truncation of a regularized
    law at the large ones; a wrong term disagrees at all). Stencils crossing a kink are detected
    by the difference quotients themselves (D(h) vs D(2h)) and left out — at most 10 %."""
    for c in _nonlinear_cases(name, src, variants=True):
        u, v, ph, contact = _contact_states(c, NL_SAMPLES)
        n_t = u.shape[1]
        f, Ju, Jv = c.el.evaluate(u, v, ph)
        rng = np.random.default_rng(1)
        for wrt, J, x in (("u", Ju, u), ("v", Jv, v)):
            if J is None:
                assert wrt == "v" and not c.el.velocity_dependent, \
                    f"{c.where}: ∂f/∂{wrt} is None"
                continue
            scale = np.maximum(np.linalg.norm(J, axis=(0, 1)), 1e-300)
            for _ in range(NL_DIRECTIONS):
                w = rng.normal(size=u.shape)
                w /= np.linalg.norm(w, axis=0)
                Jw = np.einsum("ijt,jt->it", J, w)
                err = np.full(n_t, np.inf)
                for step in NL_STEPS:
                    h = step * np.linalg.norm(x, axis=0)
                    d1 = _directional(c.el, u, v, ph, w, h, wrt)
                    d2 = _directional(c.el, u, v, ph, w, 2 * h, wrt)
                    smooth = np.linalg.norm(d1 - d2, axis=0) <= NL_KINK * np.maximum(
                        scale, np.linalg.norm(d1, axis=0))
                    e = np.linalg.norm(Jw - (4 * d1 - d2) / 3, axis=0) / scale
                    err = np.where(smooth, np.minimum(err, e), err)
                checked = np.isfinite(err)
                assert checked.mean() >= 0.9, f"{c.where}: ∂f/∂{wrt}: {np.sum(~checked)} of " \
                                              f"{n_t} states have a kink inside every stencil"
                bad = checked & ~(err <= NL_JAC_RTOL)
                assert not bad.any(), (
                    f"{c.where}: ∂f/∂{wrt} differs from finite differences by up to "
                    f"{err[checked].max():.2e} (relative) at {np.sum(bad)} of {n_t} states")


@pytest.mark.parametrize("name,label,src", NL_CASES)
def test_nonlinear_batch_equals_per_sample_and_time_last_shapes(name, label, src):
    """Shapes time-last — f (n_loc, n_t), ∂f/∂u and ∂f/∂v (n_loc, n_loc, n_t) — finite; one
    batch call equals a loop of one-sample calls; force() and jacobian() equal evaluate()."""
    for c in _nonlinear_cases(name, src):
        u, v, ph, _ = _contact_states(c, 16, seed=2)
        n_t = u.shape[1]
        f, Ju, Jv = c.el.evaluate(u, v, ph)
        assert f.shape == (c.n, n_t), f"{c.where}: force shape {f.shape}"
        assert Ju.shape == (c.n, c.n, n_t), f"{c.where}: ∂f/∂u shape {Ju.shape}"
        assert Jv is not None or not c.el.velocity_dependent, f"{c.where}: ∂f/∂v is None"
        mats = (f, Ju) + ((Jv,) if Jv is not None else ())
        if Jv is not None:
            assert Jv.shape == (c.n, c.n, n_t), f"{c.where}: ∂f/∂v shape {Jv.shape}"
        assert all(np.all(np.isfinite(a)) for a in mats), f"{c.where}: not finite"

        def close(a, b, what):
            if b is None:
                assert a is None or not np.any(a), what
                return
            assert_allclose(a, b, rtol=0, atol=NL_BATCH_RTOL * max(np.abs(b).max(), 1e-300),
                            err_msg=f"{c.where}: {what}")

        close(c.el.force(u, v, ph), f, "force() != evaluate()[0]")
        close(c.el.evaluate(u, v, ph, jacobian=False)[0], f, "evaluate(jacobian=False)")
        ju, jv = c.el.jacobian(u, v, ph)
        close(ju, Ju, "jacobian()[0] != evaluate()[1]")
        close(jv, Jv, "jacobian()[1] != evaluate()[2]")
        for t in range(n_t):  # the per-sample reference loop (16 samples)
            s = slice(t, t + 1)
            ft, jut, jvt = c.el.evaluate(u[:, s], v[:, s], phase_slice(ph, s))
            assert ft.shape == (c.n, 1) and jut.shape == (c.n, c.n, 1)
            close(ft, f[:, s], f"sample {t}: force of one sample != batch")
            close(jut, Ju[..., s], f"sample {t}: ∂f/∂u of one sample != batch")
            close(jvt, None if Jv is None else Jv[..., s],
                  f"sample {t}: ∂f/∂v of one sample != batch")


@pytest.mark.parametrize("name,label,src", NL_CASES)
def test_velocity_independence_is_honoured(name, label, src):
    """``velocity_dependent = False`` promises f(u, v, φ) = f(u, 0, φ) for every v (solvers
    then skip velocity iterations): checked, bit for bit, with ∂f/∂v zero or None, on each
    instance declaring it — the shipped ones and their variants without friction, damping
    and offsets (see _variants), at least one per configuration."""
    checked = 0
    for c in _nonlinear_cases(name, src, variants=True):
        if c.el.velocity_dependent:
            continue
        u, v, ph, _ = _contact_states(c, 40, seed=3)
        f0 = c.el.force(u, np.zeros_like(v), ph)
        for scale in (1.0, 1e3):
            np.testing.assert_array_equal(c.el.force(u, scale * v, ph), f0,
                                err_msg=f"{c.where}: velocity_dependent is False but f changes "
                                        "with v")
        _, _, Jv = c.el.evaluate(u, v, ph)
        assert Jv is None or not np.any(Jv), f"{c.where}: velocity_dependent is False but " \
                                             "∂f/∂v ≠ 0"
        checked += 1
    assert checked, f"{name} ({label}): no velocity-independent instance to check"
