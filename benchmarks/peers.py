"""Peer benchmarks side by side (not a test): each peer case run by ours and by the peer code
IN THE SAME PROCESS, the same model checked identical first, then timed.

    python benchmarks/peers.py                  # every case, ~1-2 min on 2 cores
    python benchmarks/peers.py rotor pyharm     # only the cases whose name contains these
    python benchmarks/peers.py --repeat 7

Cases (issue 17, item 4; ``pip install -e '.[bench]'`` installs the peers):

``rotor``   the 50-element rotor of benchmarks/linear.py (1.5 m × Ø50 mm, two discs, two
            anisotropic cross-coupled damped bearings; ours 204 lateral DOFs, ROSS 306 DOFs)
            and its ROSS 2.3.0 twin: one modal at 1000 rad/s (6 modes; ours default solver,
            sparse at this size, and ``sparse=True``, ROSS ``run_modal`` default ARPACK) and a Campbell diagram of
            20 speeds 0…1000 rad/s × 6 modes (ours with critical speeds refined, ROSS none;
            and ours ``refine=0``, no refinement: the like-for-like work, the headline ratio).
            Check: the 6 lowest damped frequencies at 1000 rad/s (ROSS ``sparse=False``, its
            dense reference, for the modal; its Campbell for the Campbell) at every speed.
            ROSS caches ``run_modal`` per rotor instance: every timed ROSS run gets a fresh
            rotor, built outside the timed region. Wall and CPU time of the same runs; ours
            also without the compiled kernels (what a process without numba runs: ROSS
            imports numba, which turns them on, windmill_fe.system.linalg.compiled), and
            the Campbell ``refine=0`` without its Newton warm path (windmill_fe/linear/warm.py;
            every warm speed by Krylov–Schur, as before it), side by side.
            Targets: Campbell ≥ 50×, modal ≥ 5× ROSS.
``pyharm``  the NLvib 2-DOF unilateral case (ground–m1–m2–ground, K = [[1, −1], [−1, 2]],
            D = 0.03 K, 0.1 cos Ωt on DOF 2, spring k = 100 beyond the gap 1 on DOF 1, the
            kinked law max(q − g, 0) in both codes), H = 21, N = 1024, Ω 0.8 → 0.5: ours
            ``continue_branch`` (condensed HBM, default steps, no stability) against pyHarm
            1.2.2 (PyPI ``pyharm-os``; ``frf`` study, its ``scipyroot`` solver, ds0 = ds_max =
            0.05), model building included on both sides; ours with the compiled small-HBM
            kernels (numba, imported by pyHarm) and without them (a process without numba).
            Check: every accepted pyHarm point
            re-solved by our Newton at its Ω from its own coefficients; the median and max
            distance of the harmonic coefficients (both DOFs, units of the gap) printed.
            Target ≥ 5×.
``exudyn``  the 4-DOF rub (Table 4.1), 200 revolutions, generalized-α ρ∞ 0.8 at 64 steps/rev
            and RK44 / rk4 at 128/rev, ours compiled vs Exudyn 1.13.6 (the runs of
            benchmarks/time_marching.py, imported from there); check: final states.
``hill``    the 4-DOF Table 4.1 branch (smooth_linear law) Ω 0.2 → 3, HBM H = 10, Hill at
            every point: in-process work, and the same as a command (``windmill continue``
            in a fresh process) with the process start-up alone (``import windmill_fe.cli.main``)
            measured beside it. Target: < 0.3 s of work.

Timing: wall clock (the ``pyharm`` and ``hill`` cases also CPU time: this process's plus its
children's user + system time, steadier on a loaded machine); BLAS/OpenMP threads pinned to 1
(threadpoolctl) for every code; each
case's runs interleaved (A B A B …, ``--repeat`` rounds) after a warm-up run of each (ROSS's
numba compilation, pyHarm's first call, our numba cache load); min and median printed, every
ratio computed from the measurements of this run only. The load average is printed before and
after each case: on a shared machine absolute times are inflated, interleaving keeps the
ratios comparable.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import linear as linear_bench  # noqa: E402  (benchmarks/linear.py: the rotor and its ROSS twin)
import periodic as periodic_bench  # noqa: E402  (benchmarks/periodic.py: the peer models)
import time_marching as tm_bench  # noqa: E402  (benchmarks/time_marching.py: the Exudyn runs)

from windmill_fe import assemble, load_model  # noqa: E402
from windmill_fe import linear  # noqa: E402
from windmill_fe.solvers.continuation import continue_branch  # noqa: E402
from windmill_fe.solvers.hbm import HarmonicBalance  # noqa: E402

SPEEDS = linear_bench.CAMPBELL_SPEEDS      # 20 speeds 0…1000 rad/s
N_MODES = linear_bench.CAMPBELL_MODES      # 6
PEER_H, PEER_N = 21, 1024                  # the NLvib case's harmonics and AFT samples
PEER_RANGE = (0.8, 0.5)                    # Ω from 0.8 down to 0.5 [rad/s]


# ------------------------------------------------------------------ harness

def interleaved(runs: dict, repeat: int, cpu: dict | None = None) -> dict:
    """{name: [wall times]}, one run of each per round (A B A B …). A run is a callable, or a
    pair (setup, fn): ``setup()`` untimed, its result passed to the timed ``fn``. ``cpu``: a
    dict filled with {name: [CPU times]} of the same runs (this process's plus its finished
    children's user + system time: steadier than wall on a loaded machine)."""
    times = {k: [] for k in runs}
    if cpu is not None:
        cpu.update({k: [] for k in runs})
    for _ in range(repeat):
        for name, run in runs.items():
            setup, fn = run if isinstance(run, tuple) else (None, run)
            arg = setup() if setup else None
            c = _cpu_now()
            t = time.perf_counter()
            fn(arg) if setup else fn()
            times[name].append(time.perf_counter() - t)
            if cpu is not None:
                cpu[name].append(_cpu_now() - c)
    return times


def _cpu_now() -> float:
    """CPU time [s] of this process and of its waited-for children (user + system)."""
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + ch.ru_utime + ch.ru_stime


def ratios(times: dict, ours: str, peer: str, target: float | None = None,
           what: str = "wall") -> tuple:
    """Print peer/ours by the min and by the median (this run's measurements, ``what``: the
    clock they were taken with) → (min, median)."""
    lo = min(times[peer]) / min(times[ours])
    med = statistics.median(times[peer]) / statistics.median(times[ours])
    verdict = ""
    if target is not None:
        verdict = f"  target ≥ {target:g}×: {'met' if lo >= target else 'NOT met'} (by the min)"
    print(f"  {peer} / {ours} ({what}): {lo:.3g}× (min), {med:.3g}× (median){verdict}")
    return lo, med


def load() -> str:
    return linear_bench.load_avg()


# ------------------------------------------------------------------ (1) rotor vs ROSS

def rotor_models(rs, n_el: int, tmp: str):
    """(our assembled system, a function building a fresh ROSS rotor) of the linear.py rotor."""
    path = linear_bench.load_yaml_text(linear_bench.campbell_rotor_yaml(n_el), tmp, f"r{n_el}")
    return assemble(load_model(path)), (lambda: linear_bench.campbell_rotor_ross(rs, n_el))


def _nearest_rel(f_ours, f_ross):
    """Per our frequency, the relative distance to the nearest ROSS frequency, and the ROSS
    frequencies nobody matched (ROSS's torsional / axial modes: it carries those DOFs)."""
    d = np.abs(f_ours[:, None] / f_ross[None, :] - 1)
    used = np.argmin(d, axis=1)
    return d.min(axis=1), np.delete(f_ross, used)


def rotor_check(rs, system, ross_rotor, speed: float = float(SPEEDS[-1])) -> dict:
    """Same model? Our N_MODES lowest damped frequencies [Hz] against the nearest of ROSS's
    N_MODES + 2 lowest (ROSS also has torsional and axial modes) at ``speed`` (ROSS dense
    ``sparse=False``, its reference), and the same for the Campbell at every speed."""
    m_ours = linear.modal(system, speed, N_MODES)
    with linear_bench.quiet_fd():
        m_ross = ross_rotor().run_modal(speed, num_modes=2 * (N_MODES + 4), sparse=False)
    f_ours = np.sort(np.asarray(m_ours.frequency_hz))[:N_MODES]
    f_ross = np.sort(np.asarray(m_ross.wd))[:N_MODES + 2] / (2 * np.pi)
    d_modal, extra = _nearest_rel(f_ours, f_ross)
    camp = linear.campbell(system, SPEEDS, N_MODES, (1.0,), refine=0)   # the timed one
    with linear_bench.quiet_fd():
        rc = ross_rotor().run_campbell(SPEEDS, frequencies=N_MODES + 2)
        # ROSS's dense solution at every speed: its reference, free of ARPACK's random start
        rd = [np.sort(np.asarray(ross_rotor().run_modal(w, num_modes=2 * (N_MODES + 4),
                                                         sparse=False).wd))[:N_MODES + 2]
              for w in SPEEDS]
    c_ours = np.sort(linear_bench.campbell_frequencies_hz(camp), axis=1)[:, :N_MODES]
    c_ross = np.sort(np.asarray(rc.wd), axis=1) / (2 * np.pi)
    d_camp = max(_nearest_rel(a, b)[0].max() for a, b in zip(c_ours, c_ross))
    d_dense = max(_nearest_rel(a, b / (2 * np.pi))[0].max() for a, b in zip(c_ours, rd))
    return dict(f_ours=f_ours, f_ross=f_ross, extra=extra, modal_diff=float(d_modal.max()),
                campbell_diff=float(d_camp), campbell_dense_diff=float(d_dense))


def without_kernels(fn):
    """``fn`` run with the compiled kernels of the linear analyses off (USE_COMPILED = False:
    the path of a process that has not imported numba; ROSS imports it here)."""
    from windmill_fe.system.linalg import compiled

    def run():
        saved, compiled.USE_COMPILED = compiled.USE_COMPILED, False
        try:
            return fn()
        finally:
            compiled.USE_COMPILED = saved
    return run


def krylov_warm_only(fn):
    """``fn`` run with the Newton warm path of the Campbell off (windmill_fe/linear/warm.py:
    every warm speed by Krylov–Schur, the path before it), to measure it side by side."""
    from windmill_fe.linear import warm

    def run():
        saved = warm.NewtonWarmStart.solve
        warm.NewtonWarmStart.solve = lambda self, solver, speed, *a: None
        try:
            return fn()
        finally:
            warm.NewtonWarmStart.solve = saved
    return run


def warm_ross(rs):
    """ROSS's first run_modal / run_campbell compile numba kernels (~9 s): not counted."""
    with linear_bench.quiet_fd():
        rs.rotor_assembly.rotor_example().run_modal(0.0)
        linear_bench.campbell_rotor_ross(rs, 10).run_campbell(SPEEDS[:3], frequencies=4)


def case_rotor(args):
    rs, t_imp = linear_bench.import_ross()
    if rs is None:
        print("  ROSS not installed (pip install -e '.[bench]'): case skipped")
        return
    warnings.filterwarnings("ignore", category=RuntimeWarning, module=r"ross(\.|$)")
    print(f"(1) 50-element rotor vs ROSS {rs.__version__} (imported in {t_imp:.1f} s); {load()}")
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        warm_ross(rs)
        print(f"  ROSS warm-up (numba compilation) {time.perf_counter() - t:.1f} s — not counted")
        system, ross_rotor = rotor_models(rs, 50, tmp)
        ck = rotor_check(rs, system, ross_rotor)
        print(f"  same model: ours {system.n} DOFs, ROSS {ross_rotor().ndof} DOFs (+ axial, "
              f"torsion); {N_MODES} lowest damped frequencies at {SPEEDS[-1]:g} rad/s [Hz]:")
        print(f"    ours {np.array2string(ck['f_ours'], precision=6)}")
        print(f"    ROSS {np.array2string(ck['f_ross'], precision=6)} (sparse=False; not "
              f"lateral, no match in ours: {np.array2string(ck['extra'], precision=3)})")
        print(f"    max relative difference: modal {ck['modal_diff']:.1e}, Campbell (all "
              f"{len(SPEEDS)} speeds × {N_MODES} modes) {ck['campbell_dense_diff']:.1e} "
              f"against ROSS's dense run_modal at every speed, {ck['campbell_diff']:.1e} "
              f"against its run_campbell (ARPACK, random start)")

        def ross_modal(r):
            r.run_modal(SPEEDS[-1], num_modes=2 * (N_MODES + 2))

        def ross_campbell(r):
            r.run_campbell(SPEEDS, frequencies=N_MODES)

        runs = {"ours modal": lambda: linear.modal(system, SPEEDS[-1], N_MODES),
                "ours modal sparse=True": lambda: linear.modal(system, SPEEDS[-1], N_MODES,
                                                               sparse=True),
                "ROSS modal": (ross_rotor, ross_modal),
                "ours Campbell": lambda: linear.campbell(system, SPEEDS, N_MODES, (1.0,)),
                # the like-for-like work: ROSS's run_campbell computes no critical speeds
                "ours Campbell refine=0": lambda: linear.campbell(system, SPEEDS, N_MODES,
                                                                  (1.0,), refine=0),
                "ROSS Campbell": (ross_rotor, ross_campbell),
                # the same without the Newton warm path (every warm speed by Krylov–Schur)
                "ours Campbell refine=0, Krylov warm": krylov_warm_only(
                    lambda: linear.campbell(system, SPEEDS, N_MODES, (1.0,), refine=0)),
                # what a fresh process without numba gets (windmill_fe.system.linalg.compiled)
                "ours modal, no kernels": without_kernels(
                    lambda: linear.modal(system, SPEEDS[-1], N_MODES)),
                "ours Campbell, no kernels": without_kernels(
                    lambda: linear.campbell(system, SPEEDS, N_MODES, (1.0,)))}
        for name, run in runs.items():  # warm-up of each path
            interleaved({name: run}, 1)
        cpu = {}
        with linear_bench.quiet_fd():
            times = interleaved(runs, args.repeat, cpu)
    print("  wall clock:")
    _print_times(times)
    out = {"modal": ratios(times, "ours modal", "ROSS modal", 5),
           "modal sparse": ratios(times, "ours modal sparse=True", "ROSS modal", 5),
           "campbell": ratios(times, "ours Campbell", "ROSS Campbell", 50),
           "campbell refine=0": ratios(times, "ours Campbell refine=0", "ROSS Campbell", 50),
           "campbell refine=0 Krylov warm": ratios(times, "ours Campbell refine=0, Krylov warm",
                                                   "ROSS Campbell", 50),
           "newton vs krylov warm": ratios(times, "ours Campbell refine=0",
                                           "ours Campbell refine=0, Krylov warm"),
           "modal no kernels": ratios(times, "ours modal, no kernels", "ROSS modal", 5),
           "campbell no kernels": ratios(times, "ours Campbell, no kernels", "ROSS Campbell",
                                         50)}
    print("  CPU time (time.process_time, the same runs: less sensitive to the load):")
    _print_times(cpu)
    out.update({"modal cpu": ratios(cpu, "ours modal", "ROSS modal", 5, what="CPU"),
                "campbell cpu": ratios(cpu, "ours Campbell", "ROSS Campbell", 50, what="CPU"),
                "campbell refine=0 cpu": ratios(cpu, "ours Campbell refine=0", "ROSS Campbell",
                                                50, what="CPU"),
                "campbell refine=0 Krylov warm cpu": ratios(
                    cpu, "ours Campbell refine=0, Krylov warm", "ROSS Campbell", 50, what="CPU"),
                "newton vs krylov warm cpu": ratios(cpu, "ours Campbell refine=0",
                                                    "ours Campbell refine=0, Krylov warm",
                                                    what="CPU"),
                "campbell no kernels cpu": ratios(cpu, "ours Campbell, no kernels",
                                                  "ROSS Campbell", 50, what="CPU")})
    print(f"  ({load()})")
    return out


# ------------------------------------------------------------------ (2) NLvib case vs pyHarm

def ours_peer_branch(H: int = PEER_H, N: int = PEER_N):
    """Our branch of the NLvib case (kinked law, cosine force as harmonic excitation,
    condensed onto DOF 1): (formulation, Branch)."""
    prob, F = periodic_bench._peer_linear_force(0.0)
    hb = HarmonicBalance(prob, harmonics=H, n_time=N, harmonic_forces={1: F})
    return hb, continue_branch(hb, *PEER_RANGE, progress=False, stability=False)


def pyharm_input(H: int = PEER_H, N: int = PEER_N, ds: float = 0.05) -> dict:
    """pyHarm's input dictionary of the same case (node 0 = our DOF 1, node 1 = our DOF 2)."""
    K = np.array([[1.0, -1.0], [-1.0, 2.0]])
    return {
        "export": {"status": False},
        "system": {"type": "Base", "nh": H, "nti": N},
        "substructures": {"chain": {"type": "substructure", "ndofs": 1,
                                    "matrix": {"M": np.eye(2), "K": K, "C": 0.03 * K}}},
        "connectors": {
            "force": {"type": "CosinusForcing", "amp": 0.1, "connect": {"chain": [1]},
                      "dirs": [0]},
            "gap": {"type": "PenaltyUnilateralGap", "k": 100.0, "g": 1.0,
                    "connect": {"chain": [0]}, "dirs": [0]}},
        "analysis": {"frf": {"study": "frf", "solver": "scipyroot",
                             "puls_inf": min(PEER_RANGE), "puls_sup": max(PEER_RANGE),
                             "sign_ds": -1, "ds0": ds, "ds_max": ds, "verbose": False}},
    }


def pyharm_branch(H: int = PEER_H, N: int = PEER_N):
    """pyHarm's branch: the accepted points as (Ω (n,), real coefficients (n, 2H+1, 2))
    with q(t) = a0 + Σ a_k cos kΩt + b_k sin kΩt, rows [a0, a1, b1, a2, b2, …]."""
    import logging
    from pyHarm.Maestro import Maestro
    logging.disable(logging.WARNING)   # its fold warnings: printed per step otherwise
    try:
        m = Maestro(pyharm_input(H, N))
        m.operate()
    finally:
        logging.disable(logging.NOTSET)
    sols = [s for s in m.nls["frf"].SolList if s.flag_accepted]
    edf = m.system.expl_dofs
    om = np.array([s.x[-1] for s in sols])
    x = np.array([s.x[:-1] for s in sols])              # (n, len(edf)) in edf order
    coef = np.zeros((len(sols), 2 * H + 1, 2))
    row = np.where(edf["harm"].to_numpy() == 0, 0,
                   2 * edf["harm"].to_numpy() - (edf["cs"].to_numpy() == "c"))
    coef[:, row, edf["node_num"].to_numpy()] = x
    return om, coef


def pyharm_work() -> dict:
    """pyHarm's work on the case, counted in one untimed run: calls of its system's
    ``Residual`` and ``Jacobian`` (pyHarm.Systems.System), for the side-by-side count of
    evaluations (ours: ``Branch.n_evaluations``, each a residual + Jacobian)."""
    from pyHarm.Systems.System import System
    counts = {"Residual": 0, "Jacobian": 0}
    saved = {k: getattr(System, k) for k in counts}

    def counting(name):
        def call(self, *a, **kw):
            counts[name] += 1
            return saved[name](self, *a, **kw)
        return call
    try:
        for k in counts:
            setattr(System, k, counting(k))
        om, _ = pyharm_branch()
    finally:
        for k, f in saved.items():
            setattr(System, k, f)
    return dict(counts, points=len(om))


def peer_curve_check(hb, om, coef) -> dict:
    """Re-solve every pyHarm point by our Newton at its Ω from its own coefficients: the
    distance |X_ours − X_pyHarm|∞ over both DOFs' harmonics (units of the gap, 1) and our
    residual at pyHarm's point."""
    H = (coef.shape[1] - 1) // 2
    dist, res0, failed = [], [], 0
    for w, c in zip(om, coef):
        X = np.zeros((2, H + 1), complex)                 # X_k = a_k − i b_k, X_0 = a_0
        X[:, 0] = c[0]
        X[:, 1:] = (c[1::2] - 1j * c[2::2]).T
        y0 = hb.pack(X)
        res0.append(hb.residual_norm(y0, w))
        try:
            y, _, _ = hb.newton(w, y0)
        except Exception:   # a point our Newton cannot settle at fixed Ω (at a fold): counted
            failed += 1
            continue
        dist.append(np.max(np.abs(hb.harmonics_of(y, w) - X)))
    dist = np.array(dist)
    return dict(n=len(om), failed=failed, median=float(np.median(dist)),
                max=float(dist.max()), residual_median=float(np.median(res0)))


def case_pyharm(args):
    try:
        import pyHarm
        version = getattr(pyHarm, "__version__", "?")
    except ImportError:
        print("(2) pyHarm not installed (pip install -e '.[bench]' → pyharm-os): case skipped")
        return
    print(f"(2) NLvib 2-DOF unilateral case, H = {PEER_H}, N = {PEER_N}, Ω "
          f"{PEER_RANGE[0]} → {PEER_RANGE[1]}: ours vs pyHarm {version}; {load()}")
    hb, br = ours_peer_branch()
    om, coef = pyharm_branch()
    ck = peer_curve_check(hb, om, coef)
    print(f"  ours: {br.n_points} points, Ω {br.parameters[0]:.4f} → {br.parameters[-1]:.4f} "
          f"({br.status}), max |q1| {br.amplitude('q1').max():.6f}; pyHarm: {len(om)} accepted "
          f"points, Ω {om[0]:.4f} → {om[-1]:.4f}")
    work = pyharm_work()
    folds = ", ".join(f"{e['parameter']:.7f} ({e['located']}"
                      f"{', grazing' if e.get('grazing') else ''})" for e in br.folds)
    print(f"  work: ours {br.n_evaluations} residual + Jacobian evaluations for {br.n_points} "
          f"points, folds at Ω = {folds}, {len(br.minor_events)} minor sign flips of dλ/ds; "
          f"pyHarm {work['Residual']} residual and {work['Jacobian']} Jacobian calls for "
          f"{work['points']} accepted points")
    print(f"  same curve: {ck['n']} pyHarm points re-solved by our Newton at their Ω "
          f"({ck['failed']} not settled): distance of the harmonic coefficients median "
          f"{ck['median']:.1e}, max {ck['max']:.1e} (gap = 1); our residual at pyHarm's "
          f"points median {ck['residual_median']:.1e}")
    # pyHarm imported numba: our small-HBM kernels (solvers/hbm_small_compiled.py) are on from
    # here (system.linalg.compiled.use_compiled); their cache load is paid in this warm-up run
    ours_peer_branch()
    runs = {"ours HBM branch": lambda: ours_peer_branch(),
            "ours HBM branch, no kernels": without_kernels(ours_peer_branch),
            "pyHarm scipyroot ds 0.05": lambda: pyharm_branch()}
    cpu = {}
    times = interleaved(runs, args.repeat, cpu)
    print("  wall:")
    _print_times(times)
    print("  CPU:")
    _print_times(cpu)
    out = ratios(times, "ours HBM branch", "pyHarm scipyroot ds 0.05", 5)
    ratios(cpu, "ours HBM branch", "pyHarm scipyroot ds 0.05", 5, what="CPU")
    ratios(times, "ours HBM branch, no kernels", "pyHarm scipyroot ds 0.05", 5)
    ratios(cpu, "ours HBM branch, no kernels", "pyHarm scipyroot ds 0.05", 5, what="CPU")
    print(f"  ({load()})")
    return out


# ------------------------------------------------------------------ (3) time marching vs Exudyn

def case_exudyn(args):
    try:
        import exudyn
    except ImportError:
        print("(3) Exudyn not installed (pip install -e '.[bench]'): case skipped")
        return
    print(f"(3) 4-DOF rub (Table 4.1), Ω = {tm_bench.SPEED}, {tm_bench.N_REV} revolutions: ours "
          f"compiled vs Exudyn {exudyn.__version__} (runs of benchmarks/time_marching.py); "
          f"{load()}")
    prob = tm_bench.problem()
    m = tm_bench.Model(prob)
    ga = dict(rho_inf=0.8, steps_per_rev=64)
    runs = {"ours gen-α 64/rev": lambda: tm_bench.run_ours(prob, "generalized_alpha", True,
                                                            **ga),
            "Exudyn gen-α 64/rev": lambda: tm_bench.run_exudyn(m, "genalpha", 64, True),
            "ours rk4 128/rev": lambda: tm_bench.run_ours(prob, "rk4", True, steps_per_rev=128),
            "Exudyn RK44 128/rev": lambda: tm_bench.run_exudyn(m, "rk44", 128)}
    with linear_bench.quiet_fd():   # Exudyn's per-run warnings about its Python callbacks
        x = {name: run()[0] for name, run in runs.items()}   # also the warm-up (numba cache)
    print(f"  same model: final states |x_ours − x_Exudyn|∞ gen-α "
          f"{np.abs(x['ours gen-α 64/rev'] - x['Exudyn gen-α 64/rev']).max():.1e}, RK 128/rev "
          f"{np.abs(x['ours rk4 128/rev'] - x['Exudyn RK44 128/rev']).max():.1e} "
          f"(|x| ≈ {np.abs(x['ours rk4 128/rev']).max():.2f})")
    with linear_bench.quiet_fd():
        times = interleaved(runs, args.repeat)
    _print_times(times)
    out = {"genalpha": ratios(times, "ours gen-α 64/rev", "Exudyn gen-α 64/rev"),
           "rk": ratios(times, "ours rk4 128/rev", "Exudyn RK44 128/rev")}
    print("  (a ratio < 1: ours slower; issue 17's target: ours within 3× of Exudyn, i.e. "
          "ratio ≥ 1/3)")
    print(f"  ({load()})")
    return out


# ------------------------------------------------------------------ (4) 4-DOF branch with Hill

HILL_CMD = ["continue", "jeffcott_4dof", "--set", "elements[3].law=smooth_linear",
            "--harmonics", "10", "--from", "0.2", "--to", "3", "--json"]


def hill_branch():
    """Table 4.1 (γ_m = 0.5, h = 2, smooth_linear), HBM H = 10, Hill at every point."""
    hb = HarmonicBalance(periodic_bench.jeffcott(), harmonics=10)
    return continue_branch(hb, 0.2, 3.0, progress=False, stability=True)


def _windmill():
    exe = Path(sys.executable).with_name("windmill")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "windmill_fe.cli"]


def case_hill(args):
    print(f"(4) 4-DOF Table 4.1 branch Ω 0.2 → 3, HBM H = 10, Hill at every point; {load()}")
    br = hill_branch()
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "branch.npz")
        cmd = _windmill() + HILL_CMD + ["-o", out]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        pts = json.loads(proc.stdout)["points"] if proc.returncode == 0 else []
        amp_cmd = max((p["amplitudes"]["rotor"] for p in pts), default=float("nan"))
        print(f"  same branch: in process {br.n_points} points, {len(br.folds)} folds, "
              f"{int((~br.stable).sum())} unstable ({br.status}), max rotor amplitude "
              f"{br.amplitude('rotor').max():.10f}; as a command (exit {proc.returncode}): "
              f"{len(pts)} points, max rotor amplitude {amp_cmd:.10f}")
        startup = [sys.executable, "-c", "import windmill_fe.cli.main, windmill_fe.solvers.hbm"]
        runs = {"work (in process)": hill_branch,
                "command: windmill continue": lambda: subprocess.run(cmd, capture_output=True),
                "start-up: python -c 'import windmill_fe.cli.main'":
                    lambda: subprocess.run(startup, capture_output=True)}
        cpu = {}
        times = interleaved(runs, args.repeat, cpu)
    for clock, tt in (("wall", times), ("CPU", cpu)):
        print(f"  {clock}:")
        _print_times(tt)
        w = min(tt["work (in process)"])
        print(f"  work {w:.3f} s {clock} (min; median "
              f"{statistics.median(tt['work (in process)']):.3f} s): target < 0.3 s "
              f"{'met' if w < 0.3 else 'NOT met'}; as a command "
              f"{min(tt['command: windmill continue']):.3f} s of which start-up ≈ "
              f"{min(tt[next(k for k in tt if k.startswith('start-up'))]):.3f} s (min)")
    print(f"  ({load()})")
    return min(cpu["work (in process)"])


# ------------------------------------------------------------------ main

def _print_times(times: dict):
    w = max(len(k) for k in times)
    for k, ts in times.items():
        print(f"  {k:{w}s}  min {min(ts):9.4f} s   median {statistics.median(ts):9.4f} s  "
              f"({len(ts)} runs)")


CASES = {"rotor": case_rotor, "pyharm": case_pyharm, "exudyn": case_exudyn, "hill": case_hill}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("only", nargs="*", help=f"only these cases ({', '.join(CASES)})")
    ap.add_argument("--repeat", type=int, default=5, help="interleaved rounds per case [5]")
    args = ap.parse_args(argv)
    from threadpoolctl import threadpool_limits
    threadpool_limits(limits=1)
    print(f"windmill_fe peer benchmarks — {time.strftime('%Y-%m-%d %H:%M %Z')} — "
          f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"NumPy {np.__version__}, BLAS threads 1 (both sides); {load()}")
    for name, fn in CASES.items():
        if args.only and not any(s in name for s in args.only):
            continue
        t = time.perf_counter()
        print()
        fn(args)
        print(f"[{name}: {time.perf_counter() - t:.1f} s]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
