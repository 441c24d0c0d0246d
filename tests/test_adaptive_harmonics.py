"""Adaptive truncation H along a branch (issue 22.1, :mod:`windmill_fe.solvers.adaptive_harmonics`)
and the CLI options ``--harmonics auto[:HMIN:HMAX[:TOL]]`` / ``--harmonics-tol``.

Reference: the same branch at a fixed H = 41 (the issue's "fixed high-H run"), traced densely.
Each adaptive point is compared with the reference *curve* in the (λ, amplitude) plane, in
relative units (|Δλ|/λ, |Δa|/a; the distance to the nearest segment of the reference
polyline): at a fold or a grazing corner the two truncations' curves are shifted along λ, so
the amplitude at the same λ is not what is compared there (it can jump to another sheet).
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from windmill_fe.results.periodic import Branch
from windmill_fe.solvers.adaptive_harmonics import continue_adaptive, hbm_variant, transfer
from windmill_fe.solvers.continuation import continue_branch
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.newton import solve_point

from shipped_contact_models import jeffcott_problem
from test_branch_status import REPO


def curve_distance(lam, amp, ref_lam, ref_amp):
    """Relative distance of each point (lam, amp) to the polyline (ref_lam, ref_amp); an
    amplitude relative to itself, or to 1e-2 of the branch's largest where it is smaller
    (the stator at rest off contact)."""
    out = []
    floor = 1e-2 * float(np.abs(ref_amp).max())
    for l, a in zip(lam, amp):
        P = np.c_[(ref_lam - l) / abs(l), (ref_amp - a) / max(abs(a), floor)]
        A, B = P[:-1], P[1:]
        d = B - A
        t = np.clip(-(A * d).sum(1) / np.maximum((d * d).sum(1), 1e-300), 0.0, 1.0)
        out.append(float(np.min(np.hypot(*(A + t[:, None] * d).T))))
    return np.array(out)


def _compare(adaptive, reference, tol):
    errs = [curve_distance(adaptive.parameters, adaptive.amplitudes[:, j],
                           reference.parameters, reference.amplitudes[:, j])
            for j in range(len(adaptive.output_names))]
    return np.max(errs, axis=0)


def test_table_4_1_branch_agrees_with_h41_with_a_fraction_of_the_unknowns(tmp_path):
    """Table 4.1 (jeffcott_4dof, Ω 0.5 -> 3): its orbits are circular (a synchronous full
    annular rub of an isotropic rotor: one harmonic), so the estimate keeps H at H_min = 3
    (measured: every point within ~1e-9 of H = 41, mean H 3.07 against 41: 4 × 7.1 = 28
    against 4 × 83 unknowns); the branch round-trips through its file with H per point."""
    prob = jeffcott_problem(speed=0.5)
    tol = 1e-3
    base = HarmonicBalance(prob, 5)
    br = continue_adaptive(base, 0.5, 3.0, tol=tol, stability=False)
    assert br.complete
    H = br.harmonics_per_point
    # H = 41 at every point (Newton from the point's own orbit: the circular orbits of this
    # branch are the same at any H, no sheet to jump to)
    h41 = HarmonicBalance(prob, 41)
    for i in range(br.n_points):
        lam = br.parameters[i]
        y41, _ = solve_point(h41, lam, transfer(br.state_of(i), lam,
                                                 hbm_variant(base, int(H[i])), h41))
        a41 = h41.solution(y41, lam, stability=False).amplitudes()
        for j, name in enumerate(br.output_names):
            assert abs(br.amplitudes[i, j] - a41[name]) <= tol * max(a41[name], 1e-2)
    assert H.shape == (br.n_points,) and H.min() >= 3
    ratio = np.mean(2 * H + 1) / 83                  # unknowns per point against H = 41
    assert ratio < 0.2
    assert np.all(br.truncation_error <= tol / 2)
    back = Branch.load(br.save(tmp_path / "a.npz"))
    assert back == br and np.array_equal(back.harmonics_per_point, H)
    doc = json.loads(br.to_json())
    assert [p["H"] for p in doc["points"]] == H.tolist() and doc["H_range"] == [H.min(), H.max()]
    # one point's unknowns, unpadded, solve its own H's balance
    i = int(np.argmax(H))
    f = hbm_variant(HarmonicBalance(prob, 5), int(H[i]))
    assert np.linalg.norm(f.residual(br.state_of(i), br.parameters[i])) <= f.default_tol


def _peer():
    import sys
    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        from periodic import _peer_linear_force
    finally:
        sys.path.remove(str(REPO / "benchmarks"))
    return _peer_linear_force(1e-2)


@pytest.mark.slow
def test_nlvib_peer_case_agrees_with_h41_to_the_tolerance():
    """The NLvib / pyHarm peer case (2-DOF chain, unilateral spring k = 100, gap 1, softplus
    law ε = 1e-2; Ω 0.8 -> 0.5), tol 1e-3: every point within 1e-3 of the H = 41 curve
    (measured 3.6e-4 at the worst point), H from 3 off contact to 41 at the deepest contact,
    on average ~0.7 of H = 41's unknowns (measured 0.68; the estimate's 2H step costs ~3× the
    fixed run's time on this 1-contact-DOF case: benchmarks/periodic.py ``auto``)."""
    prob, F = _peer()
    tol = 1e-3
    hb = HarmonicBalance(prob, harmonics=5, n_time=256, harmonic_forces={1: F})
    br = continue_adaptive(hb, 0.8, 0.5, tol=tol, stability=False)
    ref = continue_branch(hbm_variant(hb, 41), 0.8, 0.5, stability=False, progress=False,
                          ds_max=0.01)
    assert br.complete and ref.complete
    err = _compare(br, ref, tol)
    assert np.all(err <= tol), (err.max(), br.parameters[np.argmax(err)])
    H = br.harmonics_per_point
    assert H.min() == 3 and H.max() > 20
    assert np.mean(2 * H + 1) / 83 < 0.8
    # every kept point converged at its own H
    for i in range(0, br.n_points, 17):
        f = hbm_variant(hb, int(H[i]))
        assert np.linalg.norm(f.residual(br.state_of(i), br.parameters[i])) <= f.default_tol


def test_transfer_between_harmonic_sets_is_exact_where_both_have_the_harmonic():
    """transfer() moves each harmonic kΩ/ν to k' = k ν'/ν: H = 5 -> 9 -> 5 is the identity,
    ν = 1 -> 2 puts harmonic k at 2k and leaves the odd ones zero."""
    prob = jeffcott_problem(speed=1.2)
    h5 = HarmonicBalance(prob, 5)
    y = h5.newton(1.2)[0]
    h9 = hbm_variant(h5, 9)
    assert np.allclose(transfer(transfer(y, 1.2, h5, h9), 1.2, h9, h5), y, atol=1e-14)
    h2 = hbm_variant(h5, 10, nu=2)
    X1, X2 = h5.harmonics_of(y, 1.2), h2.harmonics_of(transfer(y, 1.2, h5, h2), 1.2)
    assert np.allclose(X2[:, 0::2], X1, atol=1e-12) and np.abs(X2[:, 1::2]).max() < 1e-12


# ------------------------------------------------------------------ CLI

def _cli(argv, capsys):
    from windmill_fe.cli.main import main
    try:
        rc = main(argv)
    except SystemExit as exc:          # argparse refuses a bad value
        rc = exc.code
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_cli_harmonics_auto_gives_h_per_point_and_keeps_the_old_keys(capsys):
    rc, out, _ = _cli(["continue", "jeffcott_4dof", "--from", "0.5", "--to", "1.5",
                       "--harmonics", "auto:3:21:1e-3", "--no-stability", "--json"], capsys)
    doc = json.loads(out)
    assert rc == 0 and doc["status"] == "complete"
    assert {"points", "events", "parameter_name", "nu", "H_range"} <= set(doc)
    assert all({"parameter", "amplitudes", "stable", "residual_norm", "H"} <= set(p)
               for p in doc["points"])
    assert all(3 <= p["H"] <= 21 for p in doc["points"])


@pytest.mark.parametrize("argv, why", [
    (["--harmonics", "auto:9:3"], "HMIN"),
    (["--harmonics", "auto:3:9:2"], "TOL"),
    (["--harmonics", "auto:x"], "harmonic spec"),
    (["--harmonics", "5", "--harmonics-tol", "1e-3"], "applies to --harmonics auto"),
    (["--harmonics", "auto:3:9:1e-3", "--harmonics-tol", "1e-3"], "once"),
    (["--subharmonic", "auto", "--method", "shooting"], "need --method hbm"),
    (["--subharmonic", "auto", "--no-stability"], "drop --no-stability"),
])
def test_cli_refuses_bad_auto_options_with_exit_2(argv, why, capsys):
    """Each refusal names what is wrong (the old parser refused 'auto' as "not an integer",
    without these reasons)."""
    rc, _, err = _cli(["continue", "jeffcott_4dof", "--from", "0.5", "--to", "1.5", *argv],
                      capsys)
    assert rc == 2 and why in err


def test_cli_search_refuses_auto(capsys):
    rc, _, err = _cli(["search", "jeffcott_4dof", "--speed", "1.2", "--harmonics", "auto"],
                      capsys)
    assert rc == 2 and "continue" in err
