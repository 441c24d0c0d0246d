"""The dense Ω-polynomial path of small condensed HBM models (windmill_fe/solvers/hbm_small.py,
issue 17 item 3) against the general path (system/condensation.py, the code before it), and the
two small peer branches of benchmarks/peers.py equal point for point on both paths."""
import sys
from pathlib import Path

import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.continuation import continue_branch
from windmill_fe.solvers.hbm import HarmonicBalance

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import periodic as periodic_bench  # noqa: E402  (the peer models: NLvib case, Table 4.1)

from shipped_contact_models import jeffcott_problem  # noqa: E402

SMALL_ROTOR = """
name: small_rotor_rub
spools:
  shaft: {speed_ratio: 1.0}
materials:
  steel: {E: 211.0e9, rho: 7810.0, nu: 0.3}
nodes:
  - line: {first_id: 1, count: 5, start: [0, 0, 0], end: [0.4, 0, 0]}
  - {id: 10, x: 0.2}
elements:
  - {type: timoshenko_beam, chain: {first: 1, last: 5}, material: steel,
     outer_diameter: 20 mm, spool: shaft}
  - {type: disc, node: 3, mass: 2.0, Ip: 0.02, Id: 0.01, spool: shaft}
  - {type: bearing, nodes: [1], k: 1.0e6, c: 50.0}
  - {type: bearing, nodes: [5], k: 1.0e6, c: 50.0}
  - {type: stator_suspension, node: 10, directions: [uy, uz], ky: 2.0e6, kz: 2.0e6,
     cy: 80.0, cz: 80.0, mass: 1.0}
  - {type: ring_contact, name: rub, spool: shaft, rotor_node: 3, stator_node: 10,
     law: smooth_linear, k_c: 1.0e7, c_c: 0.0, mu: 0.1, clearance: 1.0e-4}
constraints:
  - {nodes: [1, 2, 3, 4, 5], dofs: [ux, rx]}
excitation:
  unbalance:
    - {node: 3, spool: shaft, me: 2.0e-5, phase: 0 deg}
outputs:
  disc: {node: 3}
"""


def small_rotor(tmp_path):
    """A 5-node gyroscopic shaft with a disc, two bearings, unbalance and a ring contact to a
    suspended stator: 20 lateral rotor DOFs + 2 stator DOFs, 4 nonlinear, 18 linear."""
    path = tmp_path / "small_rotor_rub.yaml"
    path.write_text(SMALL_ROTOR)
    return NonlinearProblem(wf.assemble(wf.load_model(str(path))), speed=300.0)


def general(hb):
    """The same formulation on the general (Condensation) path: the code before the fast one."""
    hb._small = None
    hb.thread_state().linear.clear()
    return hb


def test_small_path_data_equals_the_general_condensation(tmp_path):
    """Small rotor (22 DOFs, 18 linear, gyroscopic, unbalance ∝ Ω²) at 2 speeds, H = 4: the
    condensed operator L, the force F, Ẑ, F̂, the recovered linear DOFs and ∂R/∂Ω of the dense
    polynomial path equal the Condensation path's to 1e-12 relative (both backward stable
    dense solves of the same well-conditioned Z_ss; the polynomial form Z0 + ΩZ1 + Ω²Z2 and
    its sums differ from K − ω²M + iωD in rounding only)."""
    prob = small_rotor(tmp_path)
    hb = HarmonicBalance(prob, 4)
    assert hb._small is not None and hb._slave.size == 18 and prob.system.G
    ref = HarmonicBalance(prob, 4)
    general(ref)
    rng = np.random.default_rng(7)
    y = rng.standard_normal(hb.n_unknowns)
    for speed in (250.0, 420.0):
        d, r = hb._linear(speed), ref._linear(speed)
        assert "small" in d and "small" not in r
        for key in ("L", "F", "Zhat", "Fhat"):
            a, b = np.asarray(d[key]), np.asarray(r[key])
            assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max(), key
        Xm = rng.standard_normal((len(hb.harmonics), hb.n_nl)) * 1e-4 + 0j
        Xa, Xb = d["hc"].recover(Xm, d["Fc"]), r["hc"].recover(Xm, r["Fc"])
        assert np.abs(Xa - Xb).max() <= 1e-12 * np.abs(Xb).max()
        Ra, Ja, dRa = hb.evaluate(y, speed)
        Rb, Jb, dRb = ref.evaluate(y, speed)
        for a, b in ((Ra, Rb), (Ja, Jb), (dRa, dRb)):
            assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max()
        # the sparse matrices Hill's linearization reads, on demand
        for key in "MDKG":
            assert abs(d[key] - r[key]).max() <= 1e-12 * abs(r[key]).max()


def test_small_path_is_only_taken_where_it_applies():
    """Condensed small models take it; the full form, FE-sized models do not."""
    assert HarmonicBalance(jeffcott_problem(), 3)._small is not None
    assert HarmonicBalance(jeffcott_problem(), 3, condensed=False)._small is None
    rig = NonlinearProblem(wf.assemble(wf.load_model("rig_setup_A")), speed=100.0)
    assert HarmonicBalance(rig, 2)._small is None


def _points(br):
    return np.column_stack([br.parameters, br.states])


def test_nlvib_branch_equals_the_general_path_point_for_point():
    """benchmarks/peers.py's pyHarm case (NLvib 2-DOF unilateral spring, kinked law, H = 21,
    N = 1024, Ω 0.8 → 0.5): the same 159 points, folds and evaluations on both paths, every
    point (Ω and all 43 coefficients, units of the gap) within 1e-10 (measured 1e-15: the
    paths differ by rounding; 1e-10 is the issue's bound)."""
    prob, F = periodic_bench._peer_linear_force(0.0)
    runs = []
    for fast in (True, False):
        hb = HarmonicBalance(prob, harmonics=21, n_time=1024, harmonic_forces={1: F})
        if not fast:
            general(hb)
        runs.append(continue_branch(hb, 0.8, 0.5, progress=False, stability=False))
    a, b = runs
    assert a.n_points == b.n_points and a.n_evaluations == b.n_evaluations
    assert np.abs(_points(a) - _points(b)).max() <= 1e-10
    assert [e["kind"] for e in a.events] == [e["kind"] for e in b.events]
    assert np.allclose([e["parameter"] for e in a.events], [e["parameter"] for e in b.events],
                       rtol=0, atol=1e-10)


def test_table41_branch_with_hill_equals_the_general_path():
    """peers.py's hill case (Table 4.1, smooth_linear, H = 10, Ω 0.2 → 3, Hill at every point):
    the same points to 1e-10, identical stability verdicts and spectral radii to 1e-10."""
    runs = []
    for fast in (True, False):
        hb = HarmonicBalance(periodic_bench.jeffcott(), harmonics=10)
        if not fast:
            general(hb)
        runs.append(continue_branch(hb, 0.2, 3.0, progress=False, stability=True))
    a, b = runs
    assert a.n_points == b.n_points
    assert np.abs(_points(a) - _points(b)).max() <= 1e-10
    assert np.array_equal(a.stable, b.stable)
    assert np.abs(a.spectral_radius - b.spectral_radius).max() <= 1e-10


@pytest.mark.parametrize("speed", [0.0, 350.0])
def test_small_path_without_linear_dofs_and_at_rest(speed):
    """The 4-DOF model (every DOF nonlinear: nothing to condense) also at Ω = 0: the same
    operator and force as the general path to round-off."""
    hb = HarmonicBalance(jeffcott_problem(), 5)
    ref = general(HarmonicBalance(jeffcott_problem(), 5))
    d, r = hb._linear(speed / 350.0), ref._linear(speed / 350.0)
    assert np.abs(d["L"] - r["L"]).max() <= 1e-13 * np.abs(r["L"]).max()
    assert np.abs(d["F"] - r["F"]).max() <= 1e-13 * max(np.abs(r["F"]).max(), 1e-300)


# ============================================================================ compiled kernels

def _both_paths(monkeypatch, build):
    """``build()`` run on the NumPy path and on the compiled kernels
    (windmill_fe/solvers/hbm_small_compiled.py, forced on through USE_COMPILED)."""
    from windmill_fe.system.linalg import compiled
    out = []
    for flag in (False, True):
        monkeypatch.setattr(compiled, "USE_COMPILED", flag)
        out.append(build())
    return out


def test_compiled_speed_data_equals_the_numpy_path(tmp_path, monkeypatch):
    """Small rotor (18 linear DOFs: the kernel's pivoted elimination on 18 × 18 complex Z_ss,
    gyroscopic, unbalance ∝ Ω²) at 2 speeds, H = 4: L, F, Ẑ, F̂, Fc, the recovered linear DOFs
    and ∂R/∂Ω of the compiled kernels equal NumPy's (LAPACK's getrf/getrs) to 1e-12 relative
    (two backward-stable eliminations of the same well-conditioned matrices: they differ in
    rounding, ~1e-15 measured). The compiled path is really taken (no ``small`` NumPy call)."""
    from windmill_fe.solvers import hbm_small
    prob = small_rotor(tmp_path)
    hb = HarmonicBalance(prob, 4)
    rng = np.random.default_rng(3)
    y = rng.standard_normal(hb.n_unknowns)
    Y = hb._phys(y)
    calls = []
    monkeypatch.setattr(hb._small, "polynomial", lambda *a: calls.append(a) or
                        hbm_small.SmallDenseLinear.polynomial(hb._small, *a))
    for speed in (250.0, 420.0):
        def build():
            d = hb._small.data(hb, speed)
            return d, hb._small.dR_dspeed_real(d, Y, speed), d["hc"].recover(
                hb._to_complex(Y), d["Fc"])
        n0 = len(calls)
        (d0, r0, x0), (d1, r1, x1) = _both_paths(monkeypatch, build)
        assert len(calls) == n0 + 2     # only the NumPy path (data, ∂R/∂Ω) called polynomial
        for key in ("L", "F", "Zhat", "Fhat", "Fc"):
            assert np.abs(d1[key] - d0[key]).max() <= 1e-12 * np.abs(d0[key]).max(), key
        assert np.abs(r1 - r0).max() <= 1e-12 * np.abs(r0).max()
        assert np.abs(x1 - x0).max() <= 1e-12 * np.abs(x0).max()


def test_compiled_nlvib_branch_equals_the_numpy_path(monkeypatch):
    """peers.py's pyHarm case on both paths: the same points, evaluations and folds, every
    point within 1e-10 (the issue's bound; measured 1e-14: rounding only)."""
    prob, F = periodic_bench._peer_linear_force(0.0)

    def build():
        hb = HarmonicBalance(prob, harmonics=21, n_time=1024, harmonic_forces={1: F})
        return continue_branch(hb, 0.8, 0.5, progress=False, stability=False)
    a, b = _both_paths(monkeypatch, build)
    assert a.n_points == b.n_points and a.n_evaluations == b.n_evaluations
    assert np.abs(_points(a) - _points(b)).max() <= 1e-10
    assert [e["kind"] for e in a.folds] == [e["kind"] for e in b.folds] and len(a.folds) == 2
    assert np.allclose([e["parameter"] for e in a.folds], [e["parameter"] for e in b.folds],
                       rtol=0, atol=1e-10)


def test_compiled_speed_data_refuses_a_singular_slave_stiffness(monkeypatch):
    """The NLvib chain condensed onto DOF 1, made undamped with K22 = 1: the free DOF 2's
    Z_ss = 1 − (kΩ)² is exactly 0 for k = 1 at Ω = 1. The compiled kernel reports it as the
    NumPy path does: a ConvergenceError naming the speed, no data."""
    from windmill_fe.errors import ConvergenceError
    from windmill_fe.solvers.hbm_small import SmallDenseLinear
    prob, F = periodic_bench._peer_linear_force(0.0)
    hb = HarmonicBalance(prob, harmonics=1, n_time=16, harmonic_forces={1: F})
    for flag in (False, True):
        sm = SmallDenseLinear(hb)
        for Z in (sm.Z0, sm.Z1):
            Z[...] = 0.0
        sm.Z0[:, 0, 0] = sm.Z0[:, 1, 1] = 1.0    # [master, slave] order: K = diag(1, 1)
        sm.C = np.stack([np.concatenate([Z.reshape(Z.shape[0], -1), Fp, Fc], axis=1) for
                         Z, Fp, Fc in ((sm.Z0, sm.F0p, sm.F0), (sm.Z1, 0 * sm.F0, 0 * sm.F0),
                                       (sm.Z2, sm.F2p, sm.F2))]).reshape(3, -1)
        from windmill_fe.system.linalg import compiled
        monkeypatch.setattr(compiled, "USE_COMPILED", flag)
        with pytest.raises(ConvergenceError, match=r"^speed 1 rad/s: .*Z_ss is singular"):
            sm.data(hb, 1.0)
        sm.data(hb, 0.9)                          # (regular elsewhere)
