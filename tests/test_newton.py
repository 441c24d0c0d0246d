"""The damped Newton corrector (windmill_fe.solvers.newton) that HBM, shooting, continuation's
start point and the multi-start search share: its convergence test, its reuse of the full
step's Jacobian, and its located failures (it never returns an unconverged point)."""
import numpy as np
import pytest

from windmill_fe.errors import ConvergenceError
from windmill_fe.solvers.newton import damped_newton, first_converged


class Counted:
    """R(y) = [y0² − 2, y0 y1 − 3]: root (√2, 3/√2); counts the calls of each kind."""

    def __init__(self):
        self.n_eval = self.n_res = 0

    def residual(self, y):
        self.n_res += 1
        return np.array([y[0] ** 2 - 2.0, y[0] * y[1] - 3.0])

    def evaluate(self, y):
        self.n_eval += 1
        return (np.array([y[0] ** 2 - 2.0, y[0] * y[1] - 3.0]),
                np.array([[2 * y[0], 0.0], [y[1], y[0]]]))


def test_converges_quadratically_reusing_the_full_steps_jacobian():
    """From (1, 1) every full step is accepted: one evaluate() per iteration plus the start,
    no residual-only trial; the root to round-off (tolerance 1e-13 on ‖R‖₂, whose floor
    here is ~4e-16)."""
    p = Counted()
    y, it, r = damped_newton(p.evaluate, p.residual, [1.0, 1.0], tol=1e-13)
    np.testing.assert_allclose(y, [np.sqrt(2), 3 / np.sqrt(2)], rtol=1e-14)
    assert r <= 1e-13 and 4 <= it <= 7
    assert p.n_eval == it + 1 and p.n_res == 0


def test_backtracks_and_reports_an_unreachable_root_with_its_norm_and_place():
    """R(y) = y² + 1 has no real root: ‖R‖ cannot fall below 1 (Newton wanders, the line
    search finds ever smaller descents), and the error names the place, the norm (‖R‖∞ with
    the ∞-norm) and the likely cause, after at most max_iter iterations."""
    for norm, name in ((2, "‖R‖₂"), (np.inf, "‖R‖∞")):
        with pytest.raises(ConvergenceError) as exc:
            damped_newton(lambda y: (y ** 2 + 1, np.diag(2 * y)), lambda y: y ** 2 + 1,
                          [0.3], tol=1e-10, norm=norm, where="speed = 1.5", hint="no root")
        assert exc.value.where == "speed = 1.5"
        assert name in exc.value.why and "no root" in exc.value.why


def test_round_off_floor_accepts_only_within_a_hundred_tolerances():
    """The round-off acceptance (HBM: the residual's rounding level at y) takes a point with
    ‖R‖ ≤ 100 tol at that floor, and not one above 100 tol."""
    def ev(y):
        return np.array([y[0] - 1.0 + 5e-9]), np.eye(1)
    y, it, r = damped_newton(ev, lambda y: ev(y)[0], [1.0], tol=1e-10, norm=np.inf,
                             roundoff_floor=lambda y: 1e-8, max_iter=0)
    assert it == 0 and r == pytest.approx(5e-9)
    with pytest.raises(ConvergenceError):
        damped_newton(ev, lambda y: ev(y)[0], [1.0], tol=1e-11, norm=np.inf,
                      roundoff_floor=lambda y: 1e-8, max_iter=0)


def test_first_converged_tries_the_starts_in_turn_and_names_every_failure():
    """Starts in order: one that cannot be built (ConvergenceError) is skipped, one whose
    Newton fails (budget 1 from far away) is recorded, the next converging start's root is
    returned — √2 to 1e-12. When all fail, the error names each start and its reason; an
    unexpected error while building a start that is not best-effort propagates."""
    c = Counted()

    def run(y0, budget):
        return damped_newton(c.evaluate, c.residual, y0, tol=1e-12, max_iter=budget)

    def cannot():
        raise ConvergenceError("no homotopy path", "test")

    y, _, _ = first_converged([("a", cannot, 40, False), ("b", lambda: [50.0, 1.0], 1, False),
                               ("c", lambda: [1.0, 1.0], 40, False)], run, "here")
    assert abs(y[0] - np.sqrt(2)) < 1e-12
    with pytest.raises(ConvergenceError) as exc:
        first_converged([("a", cannot, 40, False), ("b", lambda: [50.0, 1.0], 1, False)], run,
                        "here")
    assert exc.value.where == "here"
    assert "no start from a (no homotopy path)" in exc.value.why
    assert "from b: Newton did not converge in 1 iterations" in exc.value.why
    with pytest.raises(KeyError):
        first_converged([("a", lambda: {}["x"], 40, False)], run, "here")
    with pytest.raises(ConvergenceError, match="no start from a"):
        first_converged([("a", lambda: {}["x"], 40, True)], run, "here")
