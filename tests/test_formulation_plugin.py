"""A third-party periodic formulation (issue 16): ``OneHarmonicBalance`` of the test plugin
package (tests/plugin_package, installed with ``pip install -e tests/plugin_package``), written
against the docstrings of :class:`~windmill_fe.solvers.base.PeriodicFormulation` alone and
registered through the ``windmill_fe.formulations`` entry point, is found by name, continued by
``continue_branch`` with its own Floquet stability, and checked against closed forms: the
Duffing rotor's amplitude equation and folds, and the multipliers of its circular orbit from the
rotating frame."""
import math

import numpy as np
import pytest

from windmill_fe.solvers import methods
from windmill_fe.solvers.base import PeriodicFormulation
from windmill_fe.solvers.continuation import continue_branch

from test_continuation import C, K3, G, G_a, duffing_problem


def test_the_plugin_formulation_is_found_by_its_entry_point_name():
    cls = methods.formulation("one_harmonic")
    assert cls.__module__ == "windmill_fe_testplugin.one_harmonic"
    assert issubclass(cls, PeriodicFormulation)
    assert "one_harmonic" in methods.formulation_names()
    with pytest.raises(KeyError, match="one_harmonic"):   # the message lists it
        methods.formulation("no_such_method")


def rotating_frame_multipliers(w0, speed, m=1.0, k=1.0, c=C, k3=K3):
    """Floquet multipliers of the circular orbit r = w0 e^{iΩt} (r = uy + i uz) of the
    Duffing rotor m r̈ + c ṙ + k r + k₃|r|²r = f e^{iΩt}: in the rotating frame r = w e^{iΩt}
    the orbit is the equilibrium w0 and the variational equation of (δw, δw̄) has constant
    coefficients, m δẅ + (c ± 2imΩ) δẇ + (k − mΩ² ± icΩ + 2k₃|w0|²) δw + k₃ w0² δw̄ = 0 (and
    its conjugate); over T = 2π/Ω the frame turns by 2π, so μ = exp(λT) with λ the four roots
    of that quadratic eigenproblem."""
    C2 = np.diag([c + 2j * m * speed, c - 2j * m * speed])
    a2 = abs(w0) ** 2
    K2 = np.array([[k - m * speed ** 2 + 1j * c * speed + 2 * k3 * a2, k3 * w0 ** 2],
                   [k3 * np.conj(w0) ** 2, k - m * speed ** 2 - 1j * c * speed + 2 * k3 * a2]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K2 / m, -C2 / m]])
    return np.exp(np.linalg.eigvals(A) * 2 * math.pi / speed)


@pytest.fixture(scope="module")
def plugin_branch():
    prob, _ = duffing_problem()
    form = methods.formulation("one_harmonic")(prob)
    return prob, form, continue_branch(form, 0.5, 2.0, progress=False)


def test_a_third_party_formulation_continues_the_duffing_rotor_with_stability(plugin_branch):
    prob, form, br = plugin_branch
    M, Cm, K, _ = (A.toarray() for A in prob.system.matrices_at(1.0))
    # the closed forms below assume the model of duffing_problem: m = k = 1, c = C, 2 DOFs
    assert np.array_equal(M, np.eye(2)) and np.array_equal(K, np.eye(2))
    assert np.allclose(Cm, C * np.eye(2), rtol=0, atol=1e-15)
    assert br.status == "complete" and br.stop_reason == "completed"
    assert br.method == "one_harmonic" and br.stability_known
    # every point on the analytic amplitude curve G(a, Ω²) = 0 (the one-harmonic balance is
    # exact for the circular orbit), to the Newton tolerance 1e-9 of ‖R‖₂ [N]: G is the
    # squared balance over a², |G| ≈ 2 |Z| ‖R‖₂ / a with a ≥ 0.05 and |Z| ≲ 1, i.e. ≲ 4e-8
    # (measured 3.9e-8)
    a, w = br.amplitude("rotor"), br.parameters ** 2
    Kk = 1 + K3 * a * a
    assert np.max(np.abs(G(a, w)) / Kk ** 2) < 1e-7
    # both folds, located where ∂G/∂a = 0 on the curve (same bounds as test_continuation)
    upper, lower = br.folds
    for f in (upper, lower):
        af, wf = f["amplitudes"]["rotor"], f["parameter"] ** 2
        Kf = 1 + K3 * af * af
        assert abs(G(af, wf)) / Kf ** 2 < 1e-8
        assert abs(G_a(af, wf)) / (4 * Kf * K3 * af) < 1e-5
    # stability from the formulation's own Floquet analysis: the overhang between the folds
    # is unstable, both stability changes are the folds' multiplier +1 crossings
    i0, i1 = upper["index"], lower["index"]
    assert np.all(br.stable[:i0]) and np.all(br.stable[i1:]) and not np.any(br.stable[i0:i1])
    sc = br.events_of("stability_change")
    assert [e["parameter"] for e in sc] == pytest.approx([upper["parameter"],
                                                         lower["parameter"]], abs=1e-12)
    assert all(e["bifurcation"] == "real_plus_one" for e in sc)
    # the counters saw the driver's work
    assert form.counters["residuals"] >= br.n_points and form.counters["jacobians"] > 0


@pytest.mark.parametrize("index", [2, "unstable", -3])
def test_the_plugin_multipliers_are_the_rotating_frame_ones(plugin_branch, index):
    """Multipliers of a stable point below the resonance, of a point of the unstable
    overhang and of a stable point above it against the closed form: the plugin's fourth-
    order Magnus monodromy with 256 steps per period agrees to 1e-6 (its error ~ (hT)⁴ with
    h = T/256; measured ≤ 6.6e-8 over the 27 points of this branch)."""
    prob, form, br = plugin_branch
    if index == "unstable":
        index = int(np.flatnonzero(~br.stable)[0])
    y, speed = br.states[index], br.parameters[index]
    sol = form.solution(y, speed, stability=True)
    uy, uz = prob.system.outputs["rotor"]
    w0 = sol.harmonics[uy, 0]
    assert sol.harmonics[uz, 0] == pytest.approx(-1j * w0, abs=1e-9 * abs(w0))  # circular
    ref = rotating_frame_multipliers(w0, speed)
    got = np.asarray(sol.multipliers)
    assert got.size == 4
    for mu in ref:
        assert np.min(np.abs(got - mu)) < 1e-6
    assert sol.stable == bool(np.max(np.abs(ref)) < 1)
