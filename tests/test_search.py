"""Multi-start search (seed 4.7.4, Figs. 4.41–4.42): at Ω = 7 (h = 3, γ_m = 0.1) random starts find
the out-of-contact solution and the second, "inverted" in-contact branch (the light stator whirls
like a hula-hoop around the rotor, |r_s| > |r_r|), which continuation then follows.

Damping convention. The inverted branch of Fig. 4.42 exists for Ω ≳ 6 when the stator damping
ratio ζ_s = 0.07 refers to the stator's own mass, c_s = 2 ζ_s √(k_s m_s) = 0.0626; with the
shipped model's hybrid convention c_s = 2 ζ_s k_s / ω_s = 0.198 (the one that also allows
γ_m = 0) no in-contact synchronous solution exists at Ω = 7 for γ_m = 0.1 (the algebraic
equilibria of seed 2.21–2.24 have no root; long time integrations from many starts all end out of
contact), so the search there finds the out-of-contact solution only. Both facts are tested; the
Fig. 4.41 overhang is nearly the same under either convention.
"""
import math
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest
from scipy.optimize import brentq

from windmill_fe.solvers.continuation import continue_branch
from windmill_fe.solvers.equilibria import JeffcottParameters, forward_whirl
from windmill_fe.solvers.search import Solutions, multi_start, solve_start
from windmill_fe.solvers.shooting import Shooting

from test_shooting import ZETA_S, jeffcott_problem

from windmill_fe.solvers import hbm  # noqa: E402
HarmonicBalance = hbm.HarmonicBalance

SPEED = 7.0
OWN = JeffcottParameters.table_4_1(h=3.0, gamma_m=0.1, zeta_s=ZETA_S * math.sqrt(0.1))


def fig442(speed=SPEED, **kw):
    return jeffcott_problem(0.1, 3.0, law="smooth_linear", zeta_s_own_mass=True, speed=speed, **kw)


@pytest.fixture(scope="module")
def found():
    hb = HarmonicBalance(fig442(), harmonics=[1])
    return hb, multi_start(hb, SPEED, 60, seed=1, spread=1.0)


def test_algebraic_equilibria_at_7_three_solutions_with_own_mass_damping():
    sols = forward_whirl(OWN, SPEED)
    inc = [s for s in sols if s.in_contact]
    assert len(sols) == 3 and len(inc) == 2
    # hybrid damping convention: no in-contact solution at all
    hyb = JeffcottParameters.table_4_1(h=3.0, gamma_m=0.1)
    assert not any(s.in_contact for s in forward_whirl(hyb, SPEED))


def _circular(s):
    return all(np.ptp(s.radial(k)) <= 1e-9 * max(1.0, s.amplitude(k)) for k in s.outputs)


def test_multi_start_finds_out_of_contact_and_inverted_in_contact_solutions(found):
    hb, sols = found
    assert isinstance(sols, Solutions) and len(sols) >= 2
    assert sum(sols.counts) == sols.n_converged and sols.n_failed == len(sols.failures)
    ref = {(abs(s.rotor), abs(s.stator)) for s in forward_whirl(OWN, SPEED)}
    circ = [s for s in sols if _circular(s)]
    amps = [(s.amplitude("rotor"), s.amplitude("stator")) for s in circ]
    # every circular (synchronous forward-whirl) solution is one of the algebraic equilibria
    for a in amps:
        assert min(max(abs(a[0] - r[0]), abs(a[1] - r[1])) for r in ref) < 1e-8, a
    out = [a for a in amps if a[1] < 1e-12]
    inverted = [a for a in amps if a[1] > a[0] and a[1] > 3.0]
    assert len(out) == 1 and out[0][0] == pytest.approx(1.0207247985, rel=1e-9)
    assert len(inverted) == 1
    assert inverted[0][0] == pytest.approx(0.9417089, rel=1e-6)
    assert inverted[0][1] == pytest.approx(3.7833831, rel=1e-6)
    for s, y in zip(sols, sols.states):
        assert s.stable is not None and s.residual_norm < 1e-8
        assert np.linalg.norm(hb.residual(y, SPEED)) < 1e-8
    # (the one-harmonic balance on (uy, uz) also admits elliptical orbits — forward and
    # backward 1× components — which the rotation/time-shift symmetry of the concentric
    # rotor turns into continuous families; they are returned but not checked here)


def test_found_solutions_confirmed_by_shooting_with_floquet(found):
    """Every distinct circular HBM solution is a shooting solution, and Hill and Floquet
    agree on its stability."""
    hb, sols = found
    sh = Shooting(fig442(), method="radau_iia", steps=128, segments=4)
    circ = [s for s in sols if _circular(s)]
    assert len(circ) >= 2
    for s in circ:
        fl = sh.solve(SPEED, sh.state_from_solution(s))
        assert fl.amplitude("rotor") == pytest.approx(s.amplitude("rotor"), rel=1e-7)
        assert fl.amplitude("stator") == pytest.approx(s.amplitude("stator"), rel=1e-7,
                                                       abs=1e-10)
        assert fl.stable == s.stable, (s.amplitudes(), np.abs(fl.multipliers).max())


def _fold_speed():
    """Lowest speed of the inverted branch (where the two in-contact roots merge)."""
    def n_contact(w):
        return sum(s.in_contact for s in forward_whirl(OWN, w))
    return brentq(lambda w: n_contact(w) - 1.0, 5.5, 6.5, xtol=1e-12)


def test_continuation_follows_the_inverted_branch_through_its_fold(found):
    hb, sols = found
    i = max(range(len(sols)), key=lambda k: sols[k].amplitude("stator"))
    br = continue_branch(hb, SPEED, 5.0, sols.states[i], progress=False, stability=False)
    # down to the fold near Ω ≈ 6, back up on the second in-contact root, out through Ω = 7
    assert br.stop_reason == "bounds" and br.parameters[-1] == pytest.approx(SPEED)
    folds = br.folds
    assert len(folds) == 1
    # the fold where the two roots merge (a quadratic's double root: locate by bisection
    # on the number of roots, then compare loosely)
    assert folds[0]["parameter"] == pytest.approx(_fold_speed(), abs=1e-6)
    # in contact all along (ring-centre distance above the clearance)
    for y, lam in zip(br.states, br.parameters):
        s = hb.solution(y, lam, stability=False)
        dist = np.hypot(s.q[0] - s.q[2], s.q[1] - s.q[3])
        assert dist.min() > 3.0
    end = hb.solution(br.states[-1], br.parameters[-1], stability=False)
    other = [s for s in forward_whirl(OWN, SPEED) if s.in_contact and abs(s.stator) < 3]
    assert end.amplitude("stator") == pytest.approx(abs(other[0].stator), rel=1e-8)
    assert np.all(br.residual_norms <= 1e-8)


def test_hybrid_damping_convention_finds_only_the_out_of_contact_solution():
    hb = HarmonicBalance(jeffcott_problem(0.1, 3.0, law="smooth_linear", speed=SPEED),
                         harmonics=[1])
    sols = multi_start(hb, SPEED, 30, seed=2, stability=False)
    assert len(sols) == 1 and sols[0].amplitude("stator") < 1e-12


def test_thread_executor_gives_the_serial_result(found):
    hb, _ = found
    serial = multi_start(hb, SPEED, 12, seed=5, stability=False)
    with ThreadPoolExecutor(2) as ex:
        par = multi_start(hb, SPEED, 12, seed=5, stability=False, executor=ex)
    assert par.counts == serial.counts and par.n_failed == serial.n_failed
    for a, b in zip(par.states, serial.states):
        np.testing.assert_array_equal(a, b)


def test_process_executor_runs_picklable_tasks():
    speed = 0.5  # out of contact: every start converges at once
    prob = jeffcott_problem(0.5, 2.0, speed=speed)
    sh = Shooting(prob, method="radau_iia", steps=64, segments=4)
    y0 = sh.initial_guess(speed)
    with ProcessPoolExecutor(2) as ex:
        sols = multi_start(sh, speed, 0, executor=ex, stability=True,
                           guesses=[y0 * 1.01, y0 * 0.99 + 0.01])
        r = ex.submit(solve_start, sh, speed, y0).result()
    assert "y" in r and r["residual_norm"] < 1e-10
    assert len(sols) == 1 and sols.counts == [3] and sols[0].stable
