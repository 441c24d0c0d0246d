"""Contact laws: analytic derivatives, safeguard (seed 4.7), regularization limit, friction."""
import numpy as np
import pytest

from windmill_fe_elements.contact_laws import (LAWS, HuntCrossley, Linear, SmoothLinear, coulomb,
                                               friction_direction, normal_law, sigmoid, softplus)

RNG = np.random.default_rng(20260107)


def fd4(fun, x, h):
    """4th-order central difference of an elementwise function."""
    return (fun(x - 2 * h) - 8 * fun(x - h) + 8 * fun(x + h) - fun(x + 2 * h)) / (12 * h)


def laws():
    return [normal_law("linear", k=20.0, c=0.7),
            normal_law("hunt_crossley", k=3.0e3, c=0.4),
            normal_law("smooth_linear", k=20.0, c=0.7, eps=1e-3),
            normal_law("linear", k=20.0),
            normal_law("smooth_linear", k=20.0, eps=1e-2)]


def random_states(n=4000, near=1e-6):
    """(δ, δ̇): a box around contact, plus a third within ``near`` of first contact."""
    d = RNG.uniform(-0.05, 0.1, n)
    d[: n // 3] = RNG.uniform(-near, near, n // 3)
    dd = RNG.normal(0.0, 2.0, n)
    return d, dd


@pytest.mark.parametrize("law", laws(), ids=lambda l: l.describe())
def test_derivatives_vs_finite_differences(law):
    d, dd = random_states()
    f, fd_, fv = law.evaluate(d, dd)
    fraw = law.raw(d, dd)[0]
    # FD step: well inside the smooth region of every state (distance to δ = 0 and to the
    # safeguard switch f_raw = 0); smooth_linear is smooth across δ = 0 on its scale ε
    scale = getattr(law, "eps", None)
    dist = np.abs(d) if scale is None else np.full_like(d, scale)
    h = np.minimum(1e-4, 0.02 * dist)
    slope = np.abs(law.raw(d, dd)[1]) + 1e-300
    h = np.minimum(h, 0.02 * np.abs(fraw) / slope) if law.c else h
    h = np.maximum(h, 1e-12)
    num_d = fd4(lambda x: law.evaluate(x, dd)[0], d, h)
    hv = np.minimum(1e-4, 0.02 * np.abs(fraw) / (np.abs(law.raw(d, dd)[2]) + 1e-300))
    hv = np.maximum(hv, 1e-12)
    num_v = fd4(lambda x: law.evaluate(d, x)[0], dd, hv)
    # away from the kinks for the non-smooth pieces (the safeguard switch, and δ = 0 for linear)
    fk = law.elastic(d)[0]
    size = np.abs(fk) + law.c * np.abs(law.gate(d)[0] * dd)
    ok = np.abs(fraw) > 1e-6 * size
    if not law.smooth:
        ok &= np.abs(d) > 1e-9
    ok |= (d < -1e-9) & (not isinstance(law, SmoothLinear))
    assert ok.mean() > 0.95
    sc = np.maximum(np.abs(fd_), 1e-8 * law.k)
    assert np.max(np.abs(num_d - fd_)[ok] / sc[ok]) < 1e-6
    if law.c:
        scv = np.maximum(np.abs(fv), 1e-8 * law.c * np.max(law.gate(d)[0]))
        assert np.max(np.abs(num_v - fv)[ok] / scv[ok]) < 1e-6
    else:  # no damping: f does not depend on δ̇ (FD only shows roundoff of f / h)
        assert np.all(fv == 0) and np.max(np.abs(num_v)) < 1e-9 * np.max(f)
    # states within 1e-6 of first contact were tested
    assert np.sum(ok & (np.abs(d) <= 1e-6)) > 1000


@pytest.mark.parametrize("name", sorted(LAWS))
def test_safeguard_never_attracts(name):
    law = normal_law(name, k=50.0, c=5.0, **({"eps": 1e-3} if name == "smooth_linear" else {}))
    d = RNG.uniform(-0.1, 0.1, 20000)
    dd = RNG.normal(0.0, 10.0, 20000)  # strongly separating states included
    f, fd_, fv = law.evaluate(d, dd)
    assert np.all(f >= 0.0)
    clipped = law.raw(d, dd)[0] <= 0
    assert clipped.any()  # the safeguard is exercised
    assert np.all(fd_[clipped] == 0) and np.all(fv[clipped] == 0)  # consistently in the Jacobian
    raw = type(law)(**{**law.__dict__, "safeguard": False})
    assert np.any(raw.evaluate(d, dd)[0] < 0)  # the raw law 2.2 / 2.3 does attract


def test_hunt_crossley_is_seed_4_7():
    """For a separating contact f = k δ^{3/2} (1 − min(3/2 c |δ̇|, 1)) (seed 4.7)."""
    law = HuntCrossley(k=1e10, c=0.01)
    d = RNG.uniform(0, 1e-4, 1000)
    dd = -RNG.uniform(0, 300.0, 1000)
    seed = law.k * d ** 1.5 * (1 - np.minimum(1.5 * law.c * np.abs(dd), 1.0))
    np.testing.assert_allclose(law(d, dd), seed, rtol=1e-13, atol=1e-300)
    assert np.isclose(law.restitution(50.0), 0.5)


def test_linear_is_seed_2_2():
    law = Linear(k=20.0, c=0.3, safeguard=False)
    d = np.array([-1.0, 0.0, 0.5, 0.5])
    dd = np.array([4.0, 1.0, 2.0, -50.0])
    np.testing.assert_allclose(law(d, dd), [0.0, 0.0, 10.6, -5.0])


def test_smooth_law_converges_to_linear_with_rate_one():
    k = 20.0
    lin = Linear(k=k)
    d = np.linspace(-0.2, 0.2, 40001)  # contains δ = 0
    eps = np.logspace(-1, -6, 11)
    err = np.array([np.max(np.abs(SmoothLinear(k=k, eps=e)(d) - lin(d))) for e in eps])
    # the sup error is attained at δ = 0 and equals the stated bound k ε ln 2
    np.testing.assert_allclose(err, k * eps * np.log(2), rtol=1e-12)
    rate = np.polyfit(np.log(eps), np.log(err), 1)[0]
    assert abs(rate - 1.0) < 1e-6
    # pointwise bound and exponential decay a few ε away from first contact
    for e in eps:
        law = SmoothLinear(k=k, eps=e)
        assert np.all(np.abs(law(d) - lin(d)) <= law.error_bound(d) + 1e-14 * k)  # + roundoff
    law = SmoothLinear(k=k, eps=1e-3)
    assert abs(law(0.03) - lin(0.03)) < k * 1e-3 * np.exp(-29)
    assert law(-0.03) < k * 1e-3 * np.exp(-29)  # f -> 0 far from contact
    assert np.all(law(-np.logspace(-2, 3, 50)) >= 0)
    # L1 error of the damping gate shrinks like ε as well (the linear law jumps at δ = 0)
    g_err = [np.trapezoid(np.abs(SmoothLinear(k=k, c=1.0, eps=e).gate(d)[0] - (d > 0)), d)
             for e in (1e-2, 1e-3)]
    assert 9.5 < g_err[0] / g_err[1] < 10.5


def test_smooth_law_is_monotone_convex_and_overflow_free():
    law = SmoothLinear(k=5.0, eps=1e-4)
    d = np.linspace(-10, 10, 10001)
    f, fd_, _ = law.evaluate(d, 0.0)
    assert np.all(np.isfinite(f)) and np.all(np.diff(f) >= 0) and np.all(np.diff(fd_) >= 0)
    assert np.all((fd_ >= 0) & (fd_ <= law.k))
    assert np.isclose(softplus(1000.0), 1000.0) and softplus(-1000.0) == 0.0
    assert sigmoid(-1000.0) == 0.0 and sigmoid(1000.0) == 1.0


def test_tangential_damping_uses_the_normal_gate():
    law = HuntCrossley(k=1e4, c=0.02)
    d = RNG.uniform(-0.01, 0.02, 500)
    v = RNG.normal(size=500)
    ft, ftd, ftv = law.tangential(d, v, 0.05)
    np.testing.assert_allclose(ft, 1.5 * 1e4 * np.maximum(d, 0) ** 1.5 * 0.05 * v, rtol=1e-13)
    np.testing.assert_allclose(ftd, fd4(lambda x: law.tangential(x, v, 0.05)[0], d,
                                        np.maximum(1e-3 * np.abs(d), 1e-12)),
                               rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(ftv, law.tangential(d, 1.0, 0.05)[0])


def test_coulomb_opposes_sliding_and_dissipates():
    fn = RNG.uniform(0, 10, 5000)
    v = RNG.normal(size=5000)
    for v_reg in (0.0, 0.05):
        ft, dfn, dv = coulomb(fn, v, 0.3, v_reg)
        assert np.all(ft * v <= 0)  # power of friction on the sliding body never positive
        assert np.all(np.abs(ft) <= 0.3 * fn + 1e-15)
        np.testing.assert_allclose(dfn * fn, ft)
        if v_reg:
            h = 1e-3 * v_reg
            np.testing.assert_allclose(dv, fd4(lambda x: coulomb(fn, x, 0.3, v_reg)[0], v, h),
                                       rtol=1e-6, atol=1e-9)
            s = friction_direction(v, v_reg)[0]
            assert np.all(np.abs(s - np.sign(v)) <= 2 * np.exp(-2 * np.abs(v) / v_reg) + 1e-15)
        else:
            np.testing.assert_allclose(ft, -0.3 * fn * np.sign(v))
            assert np.all(dv == 0)


def test_factory_errors():
    with pytest.raises(ValueError, match="unknown contact law"):
        normal_law("hertz", k=1.0)
    with pytest.raises(ValueError, match="eps"):
        normal_law("linear", k=1.0, eps=1e-3)
    with pytest.raises(ValueError, match="k must be > 0"):
        normal_law("linear", k=0.0)
    with pytest.raises(ValueError, match="c must be >= 0"):
        normal_law("hunt_crossley", k=1.0, c=-1.0)
    with pytest.raises(ValueError, match="eps must be > 0"):
        normal_law("smooth_linear", k=1.0, eps=0.0)
    assert isinstance(normal_law("smooth_linear", k=1.0), SmoothLinear)
