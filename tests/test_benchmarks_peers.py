"""benchmarks/peers.py cannot rot: its "same model" checks, on the smallest sizes, agree with
the peer codes (ROSS, pyHarm, Exudyn) and its command line for the Hill branch runs. No
timing is asserted (speed is measured by the script itself, never in tests).

ROSS, pyHarm (``pyharm-os``) and Exudyn are in the test extra (and the ``[bench]`` one): each
is imported plainly, so a missing peer fails its check instead of skipping it.
"""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def peers():
    """benchmarks/peers.py as a module (it puts benchmarks/ on sys.path for its siblings)."""
    spec = importlib.util.spec_from_file_location("bench_peers", REPO / "benchmarks" / "peers.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_rotor_same_model_as_ross(peers, tmp_path):
    """10-element rotor: our 6 lowest damped frequencies at 1000 rad/s and the Campbell at all
    20 speeds against ROSS 2.3.0 (dense reference). Both codes discretize the same Timoshenko
    rotor: measured 1e-10–2e-9 at 50 elements; 1e-7 leaves room for ARPACK/Krylov round-off
    in the Campbell while any modelling difference (a disc, a bearing term, shear) is ≥ 1e-4."""
    rs, _ = peers.linear_bench.import_ross()
    assert rs is not None, "ROSS (test extra) must be importable"
    system, ross_rotor = peers.rotor_models(rs, 10, str(tmp_path))
    ck = peers.rotor_check(rs, system, ross_rotor)
    assert ck["modal_diff"] < 1e-7
    assert ck["campbell_diff"] < 1e-7
    # against ROSS's dense solution at every speed (no ARPACK start): the 1e-9
    assert ck["campbell_dense_diff"] < 1e-9, ck["campbell_dense_diff"]
    # ROSS's extra (torsional / axial) modes are the only unmatched ones
    assert ck["extra"].size == 2


@pytest.mark.slow  # 1-3 min on the shared machine (were skipped without the peers)
def test_pyharm_same_curve(peers):
    """The benchmark's own size (H = 21, N = 1024: pyHarm at H = 5 wanders back and forth past
    its false fold detections for minutes): every accepted pyHarm point re-solved by our
    Newton at its Ω. The two
    codes solve the same discrete HBM equations (kinked law, same AFT grid), so the
    re-solved coefficients differ only by the Newton tolerances (measured at H = 21: median
    1.8e-13, max 5.1e-9): median ≤ 1e-8 (issue 17's acceptance), max ≤ 1e-6 (points next to
    the sharp fold, where the fixed-Ω Newton is ill-conditioned)."""
    import pyHarm  # noqa: F401  (test extra: pyharm-os)
    hb, br = peers.ours_peer_branch()
    om, coef = peers.pyharm_branch()
    assert br.status == "complete" and len(om) > 20
    ck = peers.peer_curve_check(hb, om, coef)
    assert ck["failed"] == 0
    assert ck["median"] <= 1e-8
    assert ck["max"] <= 1e-6


@pytest.mark.slow  # 1-3 min on the shared machine (were skipped without the peers)
def test_exudyn_same_final_state(peers, monkeypatch):
    """10 revolutions of the 4-DOF rub: ours rk4 128/rev vs Exudyn RK44 128/rev are the same
    classical Runge–Kutta on the same model (round-off only: 8.7e-11 after 200 revolutions),
    ours generalized-α vs Exudyn's (the same ρ∞ = 0.8 at 64/rev; their algorithmic variants
    differ at 3e-8 after 200 revolutions); a modelling difference (friction sign, unbalance
    phase) shows at ≥ 1e-3."""
    import exudyn  # noqa: F401  (test extra)
    tm = peers.tm_bench
    monkeypatch.setattr(tm, "N_REV", 10)
    prob = tm.problem()
    m = tm.Model(prob)
    x_rk = tm.run_ours(prob, "rk4", True, steps_per_rev=128)[0]
    e_rk = tm.run_exudyn(m, "rk44", 128)[0]
    assert np.abs(x_rk - e_rk).max() < 1e-9
    x_ga = tm.run_ours(prob, "generalized_alpha", True, rho_inf=0.8, steps_per_rev=64)[0]
    e_ga = tm.run_exudyn(m, "genalpha", 64, True)[0]
    assert np.abs(x_ga - e_ga).max() < 1e-5


def test_hill_command_is_the_in_process_branch(peers, tmp_path):
    """The ``windmill continue`` command timed by the script traces the same branch as its
    in-process run: same number of points, same largest rotor amplitude (1e-10: the same
    code on the same input, only JSON printing between them)."""
    br = peers.hill_branch()
    out = tmp_path / "b.npz"
    proc = subprocess.run(peers._windmill() + peers.HILL_CMD + ["-o", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    pts = json.loads(proc.stdout)["points"]
    assert len(pts) == br.n_points
    amp = max(p["amplitudes"]["rotor"] for p in pts)
    assert abs(amp - br.amplitude("rotor").max()) < 1e-10
    assert out.exists()
