"""Multi-start search that finds what continuation finds (issue 14, item 6) and singular problems
reported as located input errors or solver failures naming the stage (item 8).

References: the algebraic forward-whirl equilibria of the 4-DOF system (seed 2.21–2.24,
:func:`windmill_fe.solvers.equilibria.forward_whirl`: closed-form roots of a quadratic, polished
by Newton on the complex equations) — an independent computation from the harmonic balance.
On a circular orbit the kinked linear law of the shipped model is smooth (constant penetration),
so the one-harmonic HBM solution is the algebraic one to rounding: amplitudes are compared to
1e-8 (the HBM Newton tolerance is 1e-10 on the scaled residual, the equilibria are exact to
~1e-15).
"""
import json
import pickle
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from windmill_fe import io
from windmill_fe.system.assembly import assemble
from windmill_fe.cli.main import main
from windmill_fe.errors import ConvergenceError
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.results import Result
from windmill_fe.solvers import search
from windmill_fe.solvers.base import PeriodicSolution
from windmill_fe.solvers.equilibria import JeffcottParameters, forward_whirl
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.newton import damped_newton, first_converged
from windmill_fe.solvers.search import multi_start

#: the amplitude agreement HBM vs algebraic equilibria (module doc)
AMP_TOL = 1e-8
#: a massless, stiffness-free stator (elements[2] of jeffcott_4dof is its suspension)
FREE_STATOR = ["elements[2].mass=0", "elements[2].ky=0", "elements[2].kz=0"]


def shipped_hbm(speed, overrides=None, harmonics=5):
    model = io.load_model("jeffcott_4dof", overrides=overrides)
    problem = NonlinearProblem(assemble(model), speed=speed)
    return HarmonicBalance(problem, harmonics=harmonics)


def circular_amplitudes(sols):
    """(|r_r|, |r_s|) of every solution whose orbits are circles (synchronous forward whirl)."""
    out = []
    for s in sols:
        if all(np.ptp(s.radial(k)) <= 1e-9 * max(1.0, s.amplitude(k)) for k in s.outputs):
            out.append((s.amplitude("rotor"), s.amplitude("stator")))
    return out


def assert_same_states(found, reference):
    """``found`` holds exactly the states of ``reference`` (each within AMP_TOL)."""
    ref = sorted((abs(r.rotor), abs(r.stator)) for r in reference)
    got = sorted(found)
    assert len(got) == len(ref), (got, ref)
    for (a, b), (c, d) in zip(got, ref):
        assert a == pytest.approx(c, abs=AMP_TOL) and b == pytest.approx(d, abs=AMP_TOL)


# ----------------------------------------------------------------------------- item 6

@pytest.mark.parametrize("seeded", [True, False])
def test_table_4_1_at_2_5_finds_the_three_forward_whirl_states(seeded):
    """Beyond the fold at Ω = 2.289771 Table 4.1 has the free orbit and a detached pair of
    in-contact states; the search finds all three — with the seeds, and from random physical
    orbits alone (each through its own homotopy)."""
    speed = 2.5
    ref = forward_whirl(JeffcottParameters.table_4_1(), speed)
    assert len(ref) == 3 and sum(r.in_contact for r in ref) == 2
    hb = shipped_hbm(speed)
    sols = multi_start(hb, speed, 20, seed=0, seeded=seeded, stability=False)
    assert sols.status == "complete"
    assert_same_states(circular_amplitudes(sols), ref)
    for y in sols.states:
        assert np.linalg.norm(hb.residual(y, speed)) <= hb.default_tol


@pytest.mark.parametrize("n_random", [0, 20])
def test_case_a_at_1_5_finds_its_three_solutions_with_stability(n_random):
    """Case A (γ_m = 0: massless stator) at Ω = 1.5: out of contact, and the stable upper and
    unstable middle rub states of the overhang (their stability: the upper branch of a fold
    pair is stable, the middle one unstable, the free orbit stable). The seeded starts alone
    (no random start) find all three."""
    speed = 1.5
    ref = forward_whirl(JeffcottParameters.table_4_1(gamma_m=0.0), speed)
    assert len(ref) == 3
    hb = shipped_hbm(speed, ["elements[2].mass=0"])
    sols = multi_start(hb, speed, n_random, seed=0)
    assert_same_states(circular_amplitudes(sols), ref)
    by_amp = sorted(sols, key=lambda s: s.amplitude("rotor"))
    assert [s.stable for s in by_amp] == [True, False, True]


def test_cli_search_at_1_2_finds_the_rub_state_of_continuation(capsys):
    """The issue's command: 0 converged before; the one state at Ω = 1.2 (|r_r| = 4.5067,
    the point `continue` passes through), stable."""
    rc = main(["search", "jeffcott_4dof", "--speed", "1.2", "--starts", "20", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["status"] == "complete" and out["n_converged"] >= 1
    (ref,) = forward_whirl(JeffcottParameters.table_4_1(), 1.2)
    assert len(out["solutions"]) == 1
    sol = out["solutions"][0]
    assert sol["amplitudes"]["rotor"] == pytest.approx(abs(ref.rotor), abs=AMP_TOL)
    assert sol["amplitudes"]["stator"] == pytest.approx(abs(ref.stator), abs=AMP_TOL)
    assert sol["stable"] is True


def test_cli_search_exits_3_when_no_start_converges(capsys, monkeypatch):
    def never(*a, **k):
        raise ConvergenceError("no convergence (test)", "speed = 1.2")
    monkeypatch.setattr(search, "solve_point", never)
    rc = main(["search", "jeffcott_4dof", "--speed", "1.2", "--starts", "3", "--json"])
    cap = capsys.readouterr()
    assert rc == 3
    out = json.loads(cap.out)
    assert out["n_converged"] == 0 and out["n_starts"] > 3   # random + seeded starts
    assert "no periodic solution found" in cap.err
    assert f"none of the {out['n_starts']} starts" in cap.err


def test_cli_search_saves_periodic_solutions_for_plot(tmp_path, capsys):
    out = tmp_path / "sols.npz"
    rc = main(["search", "jeffcott_4dof", "--speed", "2.5", "--starts", "4", "--json",
               "--no-stability", "-o", str(out)])
    payload = json.loads(capsys.readouterr().out)
    assert rc == 0 and len(payload["solutions"]) == 3
    hb = shipped_hbm(2.5)
    for d in payload["solutions"]:
        sol = Result.load(d["file"])
        assert isinstance(sol, PeriodicSolution)
        assert sol.amplitude("rotor") == pytest.approx(d["amplitudes"]["rotor"], rel=1e-12)
        # the file is a solution: its harmonics solve the HBM equations
        assert np.linalg.norm(hb.residual(hb.pack(sol.harmonics), 2.5)) <= hb.default_tol
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sols_1.npz", "sols_2.npz",
                                                          "sols_3.npz"]
    rc = main(["plot", payload["solutions"][0]["file"], "-o", str(tmp_path / "orbit.png")])
    assert rc == 0 and (tmp_path / "orbit.png").stat().st_size > 0


def test_shipped_models_and_formulations_pickle():
    """ProcessPoolExecutor needs plain pickle: the YAML locator and the speed laws used to be
    closures ("Can't pickle local object _locator_function.<locals>.locate")."""
    hb = shipped_hbm(1.2)
    y = hb.initial_guess(1.2)
    copy = pickle.loads(pickle.dumps(hb))
    np.testing.assert_array_equal(copy.residual(y, 1.2), hb.residual(y, 1.2))
    model = pickle.loads(pickle.dumps(io.load_model("rig_setup_A")))
    assert model.locate("nodes[1]")[1] is not None


def test_process_pool_gives_the_serial_result():
    hb = shipped_hbm(2.5)
    serial = multi_start(hb, 2.5, 8, seed=3, stability=False)
    with ProcessPoolExecutor(2) as ex:
        par = multi_start(hb, 2.5, 8, seed=3, stability=True, executor=ex)
        # the formulation itself travels by plain pickle (no cloudpickle wrapper)
        one = ex.submit(search.solve_start, hb, 2.5, serial.states[0]).result()
    assert one["residual_norm"] <= hb.default_tol and one["route"] == "newton"
    assert par.counts == serial.counts and par.n_failed == serial.n_failed
    for a, b in zip(par.states, serial.states):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)   # same Newton path, other process
    assert all(s.stable is not None for s in par)


def test_interrupt_returns_the_solutions_found_so_far(monkeypatch, capsys):
    real = search.solve_start
    calls = []

    def stop_at_sixth(*a, **k):
        calls.append(1)
        if len(calls) == 6:
            raise KeyboardInterrupt
        return real(*a, **k)
    monkeypatch.setattr(search, "solve_start", stop_at_sixth)
    hb = shipped_hbm(2.5)
    sols = multi_start(hb, 2.5, 10, seed=0, stability=False)
    assert sols.status == "interrupted" and sols.n_starts == 5
    assert "after 5 of" in sols.message and sum(sols.counts) + sols.n_failed == 5
    calls.clear()
    with pytest.raises(KeyboardInterrupt):   # the CLI turns it into exit 130
        search_cli = ["search", "jeffcott_4dof", "--speed", "2.5", "--starts", "10", "--json"]
        from windmill_fe.cli.main import build_parser
        args = build_parser().parse_args(search_cli)
        args.func(args)
    assert json.loads(capsys.readouterr().out)["status"] == "interrupted"


def test_start_guesses_are_physical_orbits():
    """Seeds: the linear response, the three equilibria (exact solutions: residual at the
    Newton tolerance), the clearance-scaled linear orbits; random orbits circular at the
    nonlinear DOFs with amplitudes within RANDOM_RANGE of the scale."""
    speed = 2.5
    hb = shipped_hbm(speed)
    named = search.start_guesses(hb, speed, 30, rng=1)
    names = [n for n, _ in named]
    assert names[0] == "the linear response"
    eq = [y for n, y in named if n.startswith("the forward-whirl equilibrium")]
    assert len(eq) == 3
    for y in eq:
        assert np.linalg.norm(hb.residual(y, speed)) <= 1e-6   # the algebraic roots, packed
    assert sum(n.startswith("the linear orbit scaled") for n in names) == len(
        search.GAP_FACTORS)
    rnd = [y for n, y in named if n.startswith("random start")]
    assert len(rnd) == 30
    h = 2.0
    amps = []
    for y in rnd:
        X = hb.harmonics_of(y, speed)[:, 1]       # the synchronous harmonic on the 4 DOFs
        for iy in (0, 2):
            r = abs(X[iy])
            assert abs(X[iy + 1]) == pytest.approx(r, rel=1e-12)   # circular
            amps.append(r)
    s = max(h, 1.1891287353862354)   # the clearance vs the linear orbit's amplitude
    assert min(amps) >= s / search.RANDOM_RANGE * (1 - 1e-12)
    assert max(amps) <= s * search.RANDOM_RANGE * (1 + 1e-12)


# ----------------------------------------------------------------------------- item 8

def test_check_reports_a_dof_with_neither_mass_nor_stiffness(capsys):
    args = ["check", "jeffcott_4dof"] + sum((["--set", s] for s in FREE_STATOR), [])
    rc = main(args)
    err = capsys.readouterr().err
    assert rc == 2
    # located: the file and line of the node entry, its YAML path, the node and its DOFs
    assert "jeffcott_4dof.yaml:41:" in err and "nodes[1]" in err
    assert "node 2: DOF uy, uz with neither mass nor stiffness" in err
    assert main(["check", "jeffcott_4dof"]) == 0


def test_continue_on_a_singular_model_is_a_solver_failure_naming_the_stage(capsys):
    args = ["continue", "jeffcott_4dof", "--from", "1", "--to", "1.5"] + sum(
        (["--set", s] for s in FREE_STATOR), [])
    rc = main(args)
    err = capsys.readouterr().err
    assert rc == 3
    assert "singular matrix in the linear response" in err


def test_singular_jacobian_evaluation_is_a_convergence_error_naming_the_stage():
    """An evaluation whose inner solve fails (a LinAlgError inside the residual/Jacobian) from
    the third call on: ConvergenceError with the iteration and the place."""
    calls = []

    def evaluate(y):
        calls.append(1)
        if len(calls) >= 3:
            np.linalg.solve(np.zeros((2, 2)), np.ones(2))   # raises LinAlgError
        return np.array([y[0] ** 2 - 2.0, y[1] - 1.0]), np.diag([2 * y[0], 1.0])

    with pytest.raises(ConvergenceError) as info:
        damped_newton(evaluate, lambda y: evaluate(y)[0], [5.0, 0.0], tol=1e-12,
                      where="speed = 1.2")
    msg = str(info.value)
    assert msg.startswith("speed = 1.2") and "singular matrix in the residual/Jacobian" in msg
    assert "iteration" in msg


def test_a_start_that_cannot_be_built_is_named_in_the_failure():
    def build():
        np.linalg.solve(np.zeros((3, 3)), np.ones(3))

    with pytest.raises(ConvergenceError) as info:
        first_converged([("the linear response", build, 10, False)],
                        lambda y0, budget: y0, "speed = 2")
    assert "no start from the linear response" in str(info.value)
    assert "singular matrix in building the start" in str(info.value)


def test_shooting_starts_are_the_same_orbits_sampled_at_the_arc_starts():
    """Shooting gets the seeds as arc start states: the equilibria are periodic orbits of the
    shooting map up to its integration error (Radau IIA, 64 steps: 2e-9 out of contact, 1e-7
    in contact on these circular orbits, whose penetration is constant so the kinked law is
    smooth along them; the bound 1e-6 relative leaves a factor 30)."""
    from windmill_fe.solvers.shooting import Shooting
    speed = 2.5
    hb = shipped_hbm(speed)
    sh = Shooting(hb.problem, method="radau_iia", steps=64, segments=2)
    named = search.start_guesses(sh, speed, 3, rng=0)
    eq = [y for n, y in named if n.startswith("the forward-whirl equilibrium")]
    assert len(eq) == 3 and all(y.shape == (sh.n_unknowns,) for _, y in named)
    for y in eq:
        assert np.linalg.norm(sh.residual(y, speed)) < 1e-6 * max(1.0, np.abs(y).max())


def test_shooting_at_a_non_positive_speed_is_a_solver_failure():
    """A continuation corrector that strays to Ω ≤ 0 (a singular branch) gets a
    ConvergenceError (it cuts its step) — still a ValueError for a caller's bad speed."""
    from windmill_fe.solvers.shooting import Shooting
    hb = shipped_hbm(1.0)
    sh = Shooting(hb.problem, method="radau_iia", steps=32)
    y = sh.initial_guess(1.0)
    for exc in (ConvergenceError, ValueError):
        with pytest.raises(exc, match="positive speed"):
            sh.residual(y, -4.3)
