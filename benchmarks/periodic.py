"""Periodic-response benchmarks: branches traced by continuation, timed (printed, not tested).

    python benchmarks/periodic.py            # every bench_* section
    python benchmarks/periodic.py --quick    # smaller variants where a section has one
    python benchmarks/periodic.py branch     # only the sections whose name contains 'branch'

Every section is a function ``bench_<name>(args)``; ``__main__`` calls every ``bench_*`` function
defined in this module, in order (add a section by adding a function). Timings are wall clock
(time.perf_counter) of one run, inputs built before timing.

Sections here:

* ``bench_branch_4dof_hbm`` / ``bench_branch_4dof_shooting``: the seed's 4-DOF rotor/stator
  (Table 4.1, smooth_linear contact law) over Ω ∈ [0.2, 3] — the full branch with stability at
  every point by HBM (H = 10, Hill) and by shooting (fixed-step Radau IIA, Floquet); folds and
  points printed. Target (issue 4): the branch with stability < 1 s.
* ``bench_branch_seed_cases``: case A (γ_m = 0, h = 2) and the Fig. 4.41 case (h = 3,
  γ_m = 0.1): folds by HBM and by shooting side by side.
* ``bench_branch_peer_2dof``: the NLvib / pyHarm peer case (2-DOF chain, unilateral spring,
  HBM H = 21, Ω from 0.8 down to 0.5); the side-by-side comparison with pyHarm is
  benchmarks/peers.py (no ratio here: nothing is divided by a figure from another run).
* ``bench_hbm_peer``: the same peer case with the cosine force as the HBM's linear harmonic
  excitation (condensed onto the one nonlinear DOF), regularized and kinked gap laws.
* ``bench_hbm_condensation``: condensed vs full-DOF HBM on the rig FE model at 166 and 1606
  DOFs (target: condensation ≥ 10× faster at ≥ 1000 DOFs).
* ``bench_subharmonic_stability``: Hill vs the monodromy route on sub-harmonic (ν = 8, 16,
  32) formulations of one orbit.
* ``bench_auto_picture`` / ``bench_auto_picture_rig`` (issue 22): the whole ``--subharmonic
  auto`` picture on case D and on rig_setup_A against the fixed-set runs by hand; adaptive H
  against H = 41 on the peer case.
"""
from __future__ import annotations

import argparse
import platform
import sys
import time
import warnings

import numpy as np

from windmill_fe.system.assembly import assemble
from windmill_fe.system.linalg import one_blas_thread
from windmill_fe.element import NonlinearElement
from windmill_fe.io import load_model
from windmill_fe.model import Model, Node, Output, Spool
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.continuation import continue_branch
from windmill_fe.solvers.shooting import Shooting
from windmill_fe_elements.contact_laws import SmoothLinear
from windmill_fe_elements.ring_contact import RingContact
from windmill_fe_elements.suspension import StatorSuspension

# Historical note only, never divided by: NLvib in GNU Octave 7.3 traced the peer case once
# (issue 4, another day, another load; Octave is not installed by the project). pyHarm is
# measured side by side with ours, in the same run, by benchmarks/peers.py.
NLVIB_OCTAVE_HISTORICAL = {"points": 127, "wall_s": 29.7, "cpu_s": 11.3, "reached": 0.58}


def _hbm():
    from windmill_fe.solvers.hbm import HarmonicBalance
    return HarmonicBalance


def jeffcott(gamma_m=0.5, h=2.0, law="smooth_linear", speed=0.2):
    """The shipped 4-DOF model with its ring contact of Table 4.1 (γ_c = 20, μ = 0.1), gap and
    law changed through the element."""
    model = load_model("jeffcott_4dof", [f"elements[2].mass={gamma_m}"])
    _set_rub(model, rotor_node=1, stator_node=2, clearance=h, law=law, k_c=20.0, mu=0.1)
    return NonlinearProblem(assemble(model), speed=speed)


def _set_rub(model, **params):
    """Change the shipped contact ``rub`` of ``model`` through the element (params + refresh)."""
    (rub,) = [e for e in model.elements if e.name == "rub"]
    rub.params.update(params)
    rub.refresh()
    return rub


def _summary(name, br, t):
    folds = ", ".join(f"{f['parameter']:.6f}" for f in br.folds) or "none"
    st = ""
    if br.stability_known:
        st = f", {int((~br.stable).sum())} unstable"
    print(f"  {name:34s} {t:8.2f} s  {br.n_points:4d} points ({1e3 * t / max(br.n_points, 1):6.1f}"
          f" ms/point){st}; folds at {folds}; {br.n_evaluations} evaluations; {br.status}")


def bench_branch_4dof_hbm(args):
    """Table 4.1 (γ_m = 0.5, h = 2): HBM H = 10 with Hill stability at every point (target
    < 1 s). Baselines in the same process: the branch without stability, and with the Hill
    basis H = 10 given explicitly (no convergence check: the previous default). Best of 3,
    wall and CPU."""
    HB = _hbm()
    print("4-DOF rotor/stator, Table 4.1, Ω ∈ [0.2, 3], HBM H = 10 (best of 3, 1 BLAS thread)")
    prob = jeffcott()
    variants = [("HBM H=10 (no stability)", False, None),
                ("HBM H=10 + Hill (default: checked H=3/5)", True, None),
                ("HBM H=10 + Hill (full basis H=10)", True, {"harmonics": 10})]
    if args.quick:
        variants = variants[:2]
    best = {}
    with one_blas_thread():
        for rep in range(1 if args.quick else 3):
            for name, stab, hill in variants:
                hb = HB(prob, harmonics=10, hill=hill)
                t0, c0 = time.perf_counter(), time.process_time()
                br = continue_branch(hb, 0.2, 3.0, progress=False, stability=stab)
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                if name not in best or wall < best[name][0]:
                    best[name] = (wall, cpu, br)
    for name, (wall, cpu, br) in best.items():
        _summary(name, br, wall)
        print(f"  {'':34s} {cpu:8.2f} s CPU")
    if len(best) == 3:
        w = [v[0] for v in best.values()]
        print(f"  Hill share: {w[1] - w[0]:.2f} s (checked) vs {w[2] - w[0]:.2f} s (full basis): "
              f"{(w[2] - w[0]) / max(w[1] - w[0], 1e-9):.1f}x; whole branch {w[2] / w[1]:.2f}x")


def bench_branch_4dof_shooting(args):
    """Table 4.1: shooting (Radau IIA, 128 steps/period) with Floquet at every point."""
    print("4-DOF rotor/stator, Table 4.1, Ω ∈ [0.2, 3], shooting + Floquet")
    prob = jeffcott()
    variants = ((8,), (4,)) if not args.quick else ((8,),)
    for (m,) in variants:
        sh = Shooting(prob, method="radau_iia", steps=128, segments=m)
        t = time.perf_counter()
        br = continue_branch(sh, 0.2, 3.0, progress=False)
        _summary(f"shooting, {m} arcs + Floquet", br, time.perf_counter() - t)


def bench_branch_seed_cases(args):
    """Case A and Fig. 4.41: fold speeds by HBM (H = 1: exact for the circular rub orbit) and by
    shooting."""
    HB = _hbm()
    print("seed cases: folds by HBM (H = 1) and shooting (Floquet)")
    for name, gm, h in (("case A (γ_m = 0, h = 2)", 0.0, 2.0),
                        ("Fig. 4.41 (γ_m = 0.1, h = 3)", 0.1, 3.0)):
        prob = jeffcott(gm, h)
        t = time.perf_counter()
        br = continue_branch(HB(prob, harmonics=[1]), 0.2, 3.0, progress=False, stability=False)
        _summary(f"{name}: HBM", br, time.perf_counter() - t)
        if args.quick:
            continue
        t = time.perf_counter()
        br = continue_branch(Shooting(prob, method="radau_iia", segments=8), 0.2, 3.0,
                             progress=False)
        _summary(f"{name}: shooting", br, time.perf_counter() - t)


# ------------------------------------------------------------------ peer case elements

class _OneDof(NonlinearElement):
    """A benchmark element on the uy DOF of one node (``self.node``)."""

    @property
    def nodes(self):
        return (self.node,)

    def dofs(self):
        return ((self.node, "uy"),)

    #: the benchmark springs read no spin speed (no explicit ∂f/∂Ω)
    explicitly_speed_dependent = False


class _UnilateralSpring(_OneDof):
    """f = −k p(u − g) on one DOF against ground, p the softplus-regularized penetration
    (smooth_linear law, ε = 1e-3 g)."""

    type_name = "bench_unilateral_spring"

    def __init__(self, node, k, gap, eps):
        super().__init__({"node": node}, name="unilateral")
        self.node, self.law, self.gap = node, SmoothLinear(k=k, eps=eps), gap

    def evaluate(self, u, v, phase, jacobian=True):
        f, fd, _ = self.law.evaluate(u - self.gap, 0.0 * v)
        if not jacobian:
            return -f, None, None
        return -f, -fd[None], np.zeros((1, 1, u.shape[1]))


class _CosineForce(_OneDof):
    """External force F cos φ on one DOF (φ the reference angle: F cos Ωt at constant speed)."""

    type_name = "bench_cosine_force"

    def __init__(self, node, amplitude):
        super().__init__({"node": node}, name="force")
        self.node, self.F = node, amplitude

    def evaluate(self, u, v, phase, jacobian=True):
        phi = phase.angle(None)
        f = self.F * np.cos(phi)[None, :] + 0.0 * u
        if not jacobian:
            return f, None, None
        z = np.zeros((1, 1, u.shape[1]))
        return f, z, z.copy()


def peer_problem(eps=1e-3):
    """ground–m1–m2–ground, m = [1, 1], springs [0, 1, 1] (K = [[1, −1], [−1, 2]]), D = 0.03 K,
    0.1 cos Ωt on DOF 2, unilateral spring k = 100, gap 1, on DOF 1 against ground."""
    nodes = {1: Node(1, (0.0, 0.0, 0.0)), 2: Node(2, (1.0, 0.0, 0.0))}
    els = [StatorSuspension({"node": 1, "directions": ["uy"], "ky": 0.0, "cy": 0.0,
                             "mass": 1.0}, name="m1"),
           StatorSuspension({"node": 1, "to_node": 2, "directions": ["uy"], "ky": 1.0,
                             "cy": 0.03}, name="k12"),
           StatorSuspension({"node": 2, "directions": ["uy"], "ky": 1.0, "cy": 0.03,
                             "mass": 1.0}, name="m2")]
    model = Model(name="peer_2dof", nodes=nodes, elements=els,
                  spools={"shaft": Spool("shaft", 1.0)}, reference_speed=0.8,
                  outputs={"q1": Output("q1", 1, ("uy",)), "q2": Output("q2", 2, ("uy",))})
    nl = [_UnilateralSpring(1, 100.0, 1.0, eps), _CosineForce(2, 0.1)]
    return NonlinearProblem(assemble(model), elements=nl, speed=0.8)


def _historical_note():
    h = NLVIB_OCTAVE_HISTORICAL
    print(f"  (historical note, not a ratio: NLvib in Octave once took {h['wall_s']} s wall, "
          f"{h['points']} points, stopping at Ω ≈ {h['reached']}, on another day; pyHarm side "
          "by side: benchmarks/peers.py pyharm)")


def bench_branch_peer_2dof(args):
    """The NLvib / pyHarm peer case: HBM H = 21 over Ω from 0.8 down to 0.5, with the cosine
    force as a second nonlinear element (both DOFs in the AFT: 86 unknowns, nothing to
    condense) and the softplus gap law ε = 1e-3. NLvib and pyHarm give the force as a harmonic
    excitation vector: that identical formulation is ``bench_hbm_peer``."""
    HB = _hbm()
    print("peer case: 2-DOF chain with a unilateral spring, HBM H = 21, Ω 0.8 -> 0.5 "
          "(cosine force as a nonlinear element: both DOFs in the AFT, 86 unknowns)")
    prob = peer_problem()
    variants = [(1024, None), (1024, 0.1)]
    if args.quick:
        variants = variants[:1]
    for n_time, ds_max in variants:
        hb = HB(prob, harmonics=21, n_time=n_time)
        t0, c0 = time.perf_counter(), time.process_time()
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            br = continue_branch(hb, 0.8, 0.5, progress=False, stability=False,
                                 **({} if ds_max is None else {"ds_max": ds_max}))
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        amp = br.amplitude("q1")
        step = "default steps" if ds_max is None else f"ds_max = {ds_max}"
        print(f"  windmill_fe (N = {n_time:4d}, {step:13s}): {br.n_points:4d} points, "
              f"{wall:6.2f} s wall ({cpu:.2f} s CPU), reached Ω = {br.parameters[-1]:.4f} "
              f"({br.status}); max |q1| = {amp.max():.4f}; max ‖R‖ = "
              f"{br.residual_norms.max():.1e}; {len(br.folds)} folds, "
              f"{len(br.minor_events)} ripple events; {len(w)} warnings")
    _historical_note()


def bench_time_sweep(args):
    """Time-marching run-up and run-down over the branch's range (Ω ∈ [0.2, 3], Ω̇ = ±0.001,
    Table 4.1's rate; ~713 revolutions each), the seed's 4-DOF model with smooth_linear
    contact: γ_m = 0.5 (Table 4.1) and case A (γ_m = 0, massless stator). Default
    ``time.sweep`` settings (LSODA, rtol 1e-4, atol 1e-6, 64 samples/rev); generalized-α at 64
    steps/rev for comparison. Prints wall and CPU time, revolutions, and the jump speeds
    detected in the envelopes (compare with the continuation's folds above). Then the rig FE
    model (set-up A, 166 DOFs, disc/stator ring contact) run up 12 → 22 Hz at 2 Hz/s with 16
    modes (modal-reduced) and in physical coordinates (generalized-α, 128 steps/rev)."""
    from windmill_fe.solvers.time import sweep

    print("time-marching sweeps, Ω 0.2 <-> 3 at |Ω̇| = 0.001 (4-DOF, smooth_linear contact)")

    def run(label, prob, a, b, **kw):
        t0, c0 = time.perf_counter(), time.process_time()
        th = sweep(prob, a, b, 0.001, progress=False, **kw)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        jumps = ", ".join(f"{j:.4f}" for j in th.jump_speeds("rotor")) or "none"
        print(f"  {label:44s} {wall:7.2f} s wall ({cpu:6.2f} s CPU), {th.env_speed.size:4d} rev, "
              f"{th.nfev:7d} f-evals; jumps at Ω = {jumps}; max rotor amplitude "
              f"{th.env_amplitude[th.env_names.index('rotor')].max():.4f}")
        return wall

    cases = [("Table 4.1 (γ_m = 0.5)", 0.5), ("case A (γ_m = 0)", 0.0)]
    if args.quick:
        cases = cases[:1]
    total = 0.0
    for name, gm in cases:
        prob = jeffcott(gamma_m=gm)
        total += run(f"{name}: run-up, LSODA", prob, 0.2, 3.0)
        total += run(f"{name}: run-down, LSODA", prob, 3.0, 0.2)
        if not args.quick and gm == 0.5:
            run(f"{name}: run-up, generalized-α 64/rev", prob, 0.2, 3.0,
                method="generalized_alpha", steps_per_rev=64)
    print(f"  sweeps covering the branch range (LSODA, up + down): {total:.2f} s wall")
    if args.quick:
        return
    from windmill_fe.problem.nonlinear import SpeedLaw
    from windmill_fe.solvers.time import integrate
    s = assemble(load_model("rig_setup_A"))
    rub = RingContact(dict(rotor_node=19, stator_node=101, clearance=2e-3, law="smooth_linear",
                           k_c=7.6e5, mu=0.1), name="rub", spool="shaft")
    prob = NonlinearProblem(s, [rub], speed=2 * np.pi * 12)
    w0, acc = 2 * np.pi * 12, 2 * np.pi * 2.0
    law = SpeedLaw.ramp(w0, acc)
    print("rig set-up A (166 DOFs), run-up 12 -> 22 Hz at 2 Hz/s, generalized-α 128 steps/rev")
    for label, red in (("16 modes", 16), ("physical (166 DOFs)", None)):
        t0 = time.perf_counter()
        th = integrate(prob, (0.0, 5.0), "linear", speed_law=law, method="generalized_alpha",
                       reduced=red, dofs="outputs", progress=False)
        wall = time.perf_counter() - t0
        print(f"  {label:20s} {wall:7.2f} s wall, {th.n_steps} steps, {th.env_speed.size} rev, "
              f"max disc amplitude {1e3 * th.env_amplitude[0].max():.3f} mm")


# ------------------------------------------------------------------ HBM sections (hbm.py owner)

def _peer_linear_force(eps):
    """The peer case with the cosine force as a linear harmonic excitation
    (``HarmonicBalance(harmonic_forces=…)``): only DOF 1 is nonlinear, so the condensed HBM has
    43 unknowns for H = 21. ``eps`` > 0: softplus-regularized gap law (ε = eps·gap), 0: the
    kinked law max(q − g, 0) of NLvib/pyHarm."""

    class Unilateral(_OneDof):
        type_name = "bench_unilateral_spring_kinked"

        def __init__(self):
            super().__init__({"node": 1}, name="unilateral")
            self.node = 1

        def clearance(self):
            return 1.0     # the gap: also the HBM's length scale

        def evaluate(self, u, v, phase, jacobian=True):
            x = u[0] - 1.0
            if eps:
                z = x / eps
                p, dp = eps * np.logaddexp(0.0, z), 0.5 * (1.0 + np.tanh(0.5 * z))
            else:
                p, dp = np.maximum(x, 0.0), (x > 0).astype(float)
            f = (-100.0 * p)[None]
            if not jacobian:
                return f, None, None
            return f, (-100.0 * dp)[None, None], np.zeros((1, 1, u.shape[1]))

    base = peer_problem()
    prob = NonlinearProblem(base.system, elements=[Unilateral()], speed=0.8)
    F = np.zeros(prob.n, complex)
    F[prob.system.index(2, "uy")] = 0.1
    return prob, F


def bench_hbm_peer(args):
    """The NLvib / pyHarm peer case as they pose it — the cosine force as a harmonic
    excitation (here condensed onto the one nonlinear DOF, the default: 43 unknowns), H = 21,
    N = 1024 (as NLvib), continuation Ω 0.8 -> 0.5 by ``continue_branch`` with its default
    steps, no stability (as the peers): regularized gap law ε = 1e-2 and 1e-3 of the gap, and
    the kinked law max(q − g, 0) of NLvib and pyHarm (identical work)."""
    HB = _hbm()
    print("peer case (HBM, linear cosine force, condensed, H = 21, N = 1024), Ω 0.8 -> 0.5")
    variants = [1e-2, 1e-3, 0.0] if not args.quick else [1e-2]
    for eps in variants:
        prob, F = _peer_linear_force(eps)
        hb = HB(prob, harmonics=21, n_time=1024, harmonic_forces={1: F})
        t0, c0 = time.perf_counter(), time.process_time()
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            br = continue_branch(hb, 0.8, 0.5, progress=False, stability=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        law = f"softplus ε = {eps:g}" if eps else "kinked max(q-g, 0)"
        print(f"  {law:22s}: {br.n_points:4d} points, {wall:6.2f} s wall ({cpu:.2f} s CPU), "
              f"reached Ω = {br.parameters[-1]:.4f} ({br.status}); max |q1| = "
              f"{br.amplitude('q1').max():.4f}; max ‖R‖ = {br.residual_norms.max():.1e}; "
              f"{len(br.folds)} folds; {len(w)} warnings")
    _historical_note()


def _rig_refined(count=401):
    """rig_setup_A with the shaft meshed by ``count`` nodes (401: 2.5 mm elements, 1606 DOFs),
    a ring contact disc–stator (gap 2 mm, stator offset 0.2 mm, smooth_linear)."""
    import re
    from importlib import resources
    text = resources.files("windmill_fe.models").joinpath("rig_setup_A.yaml").read_text()
    dx = 1.0 / (count - 1)
    node = lambda x: int(round(x / dx)) + 1  # noqa: E731
    s = text.replace("count: 41", f"count: {count}")
    s = s.replace("{id: 101, x: 0.45}", "{id: 100001, x: 0.45}")
    s = s.replace("node: 101", "node: 100001").replace("last: 41", f"last: {count}")
    s = s.replace("node: 19", f"node: {node(0.45)}").replace("nodes: [19]",
                                                            f"nodes: [{node(0.45)}]")
    s = s.replace("nodes: [6]", f"nodes: [{node(0.125)}]").replace(
        "nodes: [32]", f"nodes: [{node(0.775)}]")
    s = re.sub(r"nodes: \[1, 2, 3,[^\]]*\]", f"nodes: [{', '.join(map(str, range(1, count + 1)))}]",
               s, flags=re.S)
    model = load_model(text=s)
    _set_rub(model, rotor_node=node(0.45), stator_node=100001, clearance=2e-3,
             law="smooth_linear", k_c=7.5e5, mu=0.1, epsilon=2e-5, stator_offset=2e-4)
    return NonlinearProblem(assemble(model), speed=2 * np.pi * 16)


def bench_hbm_condensation(args):
    """Exact harmonic condensation vs full-DOF HBM on the rig FE model (set-up A + disc/stator
    rub): 166 DOFs (shipped mesh), 1606 and 3206 DOFs (shaft refined to 2.5 and 1.25 mm),
    H = 8, the same 15 Newton solves 15.5…17.25 Hz (natural continuation through the onset of
    rub), BLAS limited to one thread for both (see one_blas_thread), each timed twice (best
    kept); wall and CPU time and the largest difference between the two solutions. Then the
    full form's own resolution at the last speed: the full Newton step from the condensed
    solution (its residual is at the full form's rounding floor, so the two differ within
    that). Target (issue 4): condensation ≥ 10× faster than full HBM at ≥ 1000 DOFs."""
    HB = _hbm()
    print("rig FE model + ring contact, HBM H = 8, 15 speeds 15.5 -> 17.25 Hz: condensed vs full"
          " (1 BLAS thread, best of 2)")
    sizes = [41, 401, 801] if not args.quick else [41]
    speeds = 2 * np.pi * np.arange(15.5, 17.26, 0.125)
    for count in sizes:
        prob = _rig_refined(count)
        times, sols = {}, {}
        with one_blas_thread():
            for rep in range(2):
                for cond in (True, False):
                    hb = HB(prob, harmonics=8, condensed=cond)
                    y, out = None, []
                    t0, c0 = time.perf_counter(), time.process_time()
                    for w in speeds:
                        sol = hb.solve(w, y, stability=False, tol=1e-12)
                        y = hb.pack(sol.harmonics)
                        out.append(sol)
                    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                    if cond not in times or wall < times[cond][0]:
                        times[cond], sols[cond] = (wall, cpu, hb.n_unknowns), out
            for cond in (True, False):
                wall, cpu, n_unk = times[cond]
                out = sols[cond]
                print(f"  {prob.n:5d} DOFs, {'condensed' if cond else 'full     '} "
                      f"({n_unk:6d} unknowns): {wall:7.2f} s wall, {cpu:7.2f} s CPU "
                      f"({1e3 * wall / len(out):7.1f} ms/speed, "
                      f"{sum(s.iterations for s in out)} Newton iterations)")
            diff = max(np.abs(a.harmonics - b.harmonics).max() / np.abs(b.harmonics).max()
                       for a, b in zip(sols[True], sols[False]))
            full = HB(prob, harmonics=8, condensed=False)
            yc = full.pack(sols[True][-1].harmonics)
            R, J = full.residual_and_jacobian(yc, speeds[-1])
            import scipy.sparse.linalg as spla
            step = np.abs(spla.splu(J.tocsc()).solve(-R)).max() / np.abs(yc).max()
            floor = full.roundoff_floor(yc, speeds[-1])
        print(f"      speed-up {times[False][0] / times[True][0]:5.1f}x wall, "
              f"{times[False][1] / times[True][1]:5.1f}x CPU; max relative difference "
              f"{diff:.1e}; max rotor amplitude {1e3 * sols[True][-1].amplitude('rotor'):.3f} mm")
        print(f"      full form at the condensed solution: ‖R‖∞ = {np.abs(R).max():.1e} (its "
              f"rounding floor {floor:.1e}), Newton step {step:.1e} relative")


def bench_run_up_delay(args):
    """Case A (Table 4.1, γ_m = 0, smooth_linear): the run-up's jump lags the continuation's
    fold Ω_f by the slow-passage delay of a saddle-node, ΔΩ ∝ Ω̇^{2/3}. Fold from HBM (H = 3)
    continuation; sweeps 1.5 → 1.7 from the stable rub branch at Ω̇ = 1e-3 (Table 4.1) and
    its ½, ¼, ⅛; delay of the jump (TimeHistory.jump_speeds: steepest drop of the envelope),
    its ratio per halving (2^{-2/3} = 0.63 for the 2/3 law) and the normal form's prediction
    2.338 (κ²/4)^{-1/3} Ω̇^{2/3} (κ from Hill's critical exponent −κ √(Ω_f − Ω))."""
    from windmill_fe.solvers.stability import hill_stability
    from windmill_fe.solvers.time import sweep
    HB = _hbm()
    print("case A run-up past the fold (slow-passage delay), HBM fold vs LSODA sweeps")
    prob = jeffcott(gamma_m=0.0)
    hb = HB(prob, harmonics=3)
    br = continue_branch(hb, 0.2, 3.0, progress=False, stability=False)
    wf = max(f["parameter"] for f in br.folds)
    near = [i for i in range(br.n_points) if abs(br.parameters[i] - 1.5) < 0.05]
    i = max(near, key=lambda i: br.amplitude("rotor")[i])
    y, _, _ = hb.newton(1.5, br.states[i])
    x0 = np.concatenate(hb.solution(y, 1.5, False).state_at(0.0))
    yk = y
    for d in (1e-2, 1e-3, 1e-4, 5e-5):
        yk, _, _ = hb.newton(wf - d, yk, tol=1e-12)
    kappa = abs(hill_stability(hb, yk, wf - 5e-5).max_real) / np.sqrt(5e-5)
    print(f"  fold Ω_f = {wf:.5f} (HBM H = 3); critical exponent −κ √(Ω_f − Ω), κ = {kappa:.4f}")
    rates = [1e-3, 5e-4, 2.5e-4, 1.25e-4] if not args.quick else [1e-3]
    prev = None
    for rate in rates:
        t0 = time.perf_counter()
        th = sweep(prob, 1.5, 1.7, rate, x0=x0, progress=False)
        jumps = th.jump_speeds("rotor")
        wall = time.perf_counter() - t0
        if jumps.size != 1:
            print(f"  Ω̇ = {rate:.3g}: {jumps.size} jumps ({jumps}), {wall:.1f} s")
            continue
        d = jumps[0] - wf
        pred = 2.338 * (kappa ** 2 / 4) ** (-1 / 3) * rate ** (2 / 3)
        ratio = f", ratio to the previous {d / prev:.3f}" if prev else ""
        print(f"  Ω̇ = {rate:9.3g}: jump at {jumps[0]:.4f}, delay {d:.4f} ({100 * d / wf:+.2f} % "
              f"of Ω_f){ratio}; normal form {pred:.4f} (measured/predicted {d / pred:.2f}); "
              f"{wall:.1f} s")
        prev = d



def bench_subharmonic_stability(args):
    """Stability of the Table 4.1 rub orbit at Ω = 1 posed as a 2πν/Ω-periodic HBM solution
    (harmonics 0..5ν of Ω/ν): Hill's method in its default basis (6ν harmonics, checked
    3ν/5ν) against the monodromy route the default takes from ν = 8 on (4th-order Magnus, 256
    steps per revolution). Both in one process, 1 BLAS thread; the largest real part of the
    exponents printed beside the T-periodic (ν = 1) Hill value they must equal."""
    from windmill_fe.solvers.stability import hill_stability, monodromy_stability
    HB = _hbm()
    prob = jeffcott()
    ref = hill_stability(*_solved(HB(prob, harmonics=5), 1.0), 1.0)
    print(f"sub-harmonic formulations of the Table 4.1 rub orbit at Ω = 1 (ν = 1 Hill: "
          f"max Re λ = {ref.max_real:.9f})")
    for nu in ((8,) if args.quick else (8, 16, 32)):
        hb, y = _solved(HB(prob, harmonics=5 * nu, nu=nu), 1.0)
        with one_blas_thread():
            t = time.perf_counter()
            hill = hill_stability(hb, y, 1.0, method="full")
            t_hill = time.perf_counter() - t
            t = time.perf_counter()
            mono = monodromy_stability(hb, y, 1.0)
            t_mono = time.perf_counter() - t
        print(f"  ν = {nu:2d}: Hill (H = {hill.H}) {t_hill:6.2f} s, max Re λ = "
              f"{hill.max_real:.9f}; monodromy {t_mono:5.2f} s, max Re λ = "
              f"{mono.max_real:.9f}; {t_hill / t_mono:5.1f}x")


def _solved(hb, speed):
    """(formulation, converged unknowns) at ``speed``."""
    y, _, _ = hb.newton(speed)
    return hb, y

# ------------------------------------------------------------------ auto picture (issue 22)

def _timed(fn):
    """(result, CPU s, wall s) of one call."""
    c, w = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c, time.perf_counter() - w


def _min_median(xs):
    return f"min {np.min(xs):.2f} / median {np.median(xs):.2f}"


def bench_auto_picture(args):
    """Issue 22: the whole picture by ``follow_picture`` (ν = 1, H = 10, --subharmonic auto)
    on the seed's case D (stator offset 1, γ_m = 0) over Ω 2.4 -> 2.9, against the fixed-set
    runs a user would do by hand (ν = 1, H = 10 and ν = 2, H = 20 from the linear response —
    which, started off the ½-EO orbit, follows the ν = 1 orbit embedded in the ν = 2 set);
    and adaptive H (tol 1e-3) against H = 41 on the NLvib peer case (softplus ε = 1e-2).
    Interleaved repeats, one BLAS thread for all; CPU and wall, min / median."""
    sys.path.insert(0, "tests")
    from shipped_contact_models import jeffcott_problem
    from windmill_fe.solvers.adaptive_harmonics import continue_adaptive, hbm_variant
    from windmill_fe.solvers.branch_switching import follow_picture, new_harmonics_blocks
    from windmill_fe.solvers.hbm import HarmonicBalance
    prob = jeffcott_problem(gamma_m=0.0, speed=2.5, stator_offset=1.0)
    reps = 1 if args.quick else 3
    t_pic, t_hand = {"cpu": [], "wall": []}, {"cpu": [], "wall": []}
    with one_blas_thread(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(reps):
            pic, c, w = _timed(lambda: follow_picture(HarmonicBalance(prob, 10), 2.4, 2.9))
            t_pic["cpu"].append(c)
            t_pic["wall"].append(w)

            def by_hand():
                b1 = continue_branch(HarmonicBalance(prob, 10), 2.4, 2.9, progress=False)
                h2 = HarmonicBalance(prob, 20, nu=2)
                b2 = continue_branch(h2, 2.4, 2.9, progress=False)
                return b1, b2, h2
            (b1, b2, h2), c, w = _timed(by_hand)
            t_hand["cpu"].append(c)
            t_hand["wall"].append(w)
    odd = np.abs(b2.states[:, new_harmonics_blocks(h2, 2)]).max()
    print(f"case D picture: {pic.n_branches} branches (ν = {[b['nu'] for b in pic.branches]}), "
          f"{len(pic.events)} events; CPU {_min_median(t_pic['cpu'])} s, wall "
          f"{_min_median(t_pic['wall'])} s")
    print(f"case D by hand (ν = 1 H = 10, ν = 2 H = 20): CPU {_min_median(t_hand['cpu'])} s, "
          f"wall {_min_median(t_hand['wall'])} s; the ν = 2 run's largest ½-EO unknown "
          f"{odd:.1e} (0: it never left the ν = 1 orbit)")
    prob_p, F = _peer_linear_force(1e-2)
    hb = HarmonicBalance(prob_p, 5, n_time=256, harmonic_forces={1: F})
    ta, tf = {"cpu": [], "wall": []}, {"cpu": [], "wall": []}
    with one_blas_thread(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(reps):
            ad, c, w = _timed(lambda: continue_adaptive(hb, 0.8, 0.5, tol=1e-3,
                                                        stability=False))
            ta["cpu"].append(c)
            ta["wall"].append(w)
            fx, c, w = _timed(lambda: continue_branch(hbm_variant(hb, 41), 0.8, 0.5,
                                                      stability=False, progress=False))
            tf["cpu"].append(c)
            tf["wall"].append(w)
    H = ad.harmonics_per_point
    print(f"peer case adaptive H (tol 1e-3): {ad.n_points} points, H {H.min()}..{H.max()}, "
          f"mean unknowns {np.mean(2 * H + 1):.1f} vs 83 (ratio {np.mean(2 * H + 1) / 83:.2f}); "
          f"CPU {_min_median(ta['cpu'])} s, wall {_min_median(ta['wall'])} s")
    print(f"peer case fixed H = 41: {fx.n_points} points; CPU {_min_median(tf['cpu'])} s, "
          f"wall {_min_median(tf['wall'])} s")


def bench_auto_picture_rig(args):
    """Issue 22 on the rig (rig_setup_A, HBM H = 5, 12 -> 25 Hz): the --subharmonic auto
    picture against the one fixed-set run (ν = 1, H = 5) — the picture adds the event analysis
    (here folds and a Neimark–Sacker point, no period doubling: one branch). Interleaved, one
    BLAS thread; CPU and wall, min / median (one repeat with --quick)."""
    import windmill_fe as wf
    from windmill_fe.solvers.branch_switching import follow_picture
    from windmill_fe.solvers.hbm import HarmonicBalance
    model = wf.load_model("rig_setup_A")
    prob = NonlinearProblem(wf.assemble(model), speed=model.reference_speed)
    a, b = 2 * np.pi * 12.0, 2 * np.pi * 25.0
    tp, tf = {"cpu": [], "wall": []}, {"cpu": [], "wall": []}
    with one_blas_thread(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(1 if args.quick else 2):
            pic, c, w = _timed(lambda: follow_picture(HarmonicBalance(prob, 5), a, b))
            tp["cpu"].append(c)
            tp["wall"].append(w)
            br, c, w = _timed(lambda: continue_branch(HarmonicBalance(prob, 5), a, b,
                                                      progress=False))
            tf["cpu"].append(c)
            tf["wall"].append(w)
    kinds = [e["kind"] for e in pic.events]
    print(f"rig_setup_A picture: {pic.n_branches} branch(es), events {kinds}; CPU "
          f"{_min_median(tp['cpu'])} s, wall {_min_median(tp['wall'])} s")
    print(f"rig_setup_A fixed ν = 1, H = 5: {br.n_points} points; CPU {_min_median(tf['cpu'])} "
          f"s, wall {_min_median(tf['wall'])} s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("only", nargs="*", help="run only sections whose name contains these")
    ap.add_argument("--quick", action="store_true", help="smaller variants")
    args = ap.parse_args(argv)
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}")
    benches = [(n, f) for n, f in globals().items() if n.startswith("bench_") and callable(f)]
    for name, fn in benches:
        if args.only and not any(s in name for s in args.only):
            continue
        t = time.perf_counter()
        fn(args)
        print(f"[{name}: {time.perf_counter() - t:.1f} s]\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
