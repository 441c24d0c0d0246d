"""Native integrators vs the Exudyn backend side by side, in one process (not a test; issue 21).

Cases (each from the linear steady state, at the model's speed):

* ``4dof``  the seed's 4-DOF rotor/stator in full annular rub (models/jeffcott_4dof.yaml,
            Table 4.1, Ω = 1.2), 50 revolutions;
* ``100``   rig_setup_A with its ring contact (gap 2 mm, k_c = 7.6e5 N/m, μ = 0.1), reduced by
            Craig–Bampton to 100 coordinates (96 fixed-interface modes + 4 boundary DOFs),
            3 revolutions;
* ``1000``  models/engine/two_spool_engine.yaml (5 794 DOFs) with its smallest contact,
            ``contact_B`` (LP tube inside the HP tube: 32 DOFs, 1 024 points, smooth law,
            μ = 0.1), reduced by Craig–Bampton to 1 000 coordinates (968 fixed-interface
            modes + 32 boundary DOFs), 1/4 revolution from the linear steady state at
            1 000 rpm. Set up as a light rub an engineer would accept (the model as shipped
            starts deeply penetrated — linear LP-HP orbit 19.8 mm against a 3 mm gap: an
            impact at k_c = 1e10 that excites unresolvable stiff modes):
            - contact stiffness ``ENGINE_KC`` = 1e8 N/m per metre of circumference (a
              ring / casing value; 4.8e4 N/m per contact point);
            - clearance ``ENGINE_GAP_FRACTION`` = 0.96 of the linear LP-HP orbit radius at B
              (18.98 mm): the linear start touches over ~±16° with 5.4e3 N (Σ|f|), against
              the 2.9e4 N unbalance — a light rub, not an impact;
            - Rayleigh stiffness damping ``ENGINE_BETA`` = 2e-6 s on every beam beside the
              model's α = 2 /s: ζ = βω/2 = 1e-4 at 100 rad/s, 1 % at 1e4 rad/s, 10–19 % for
              the stiffest Craig–Bampton modes (1e5 to ω_max = 1.89e5 rad/s) — so the modes
              no production step resolves are physically damped, and a step study converges.
            Window: 1/4 revolution, because the explicit methods are held by the stability
            limit of ω_max (rk4: h ω_max < 2.8, ≥ 4 100 steps/rev; DOP853 ~2.6e4 evaluations
            per revolution at any tolerance) at ~2.5 ms a 1 000-coordinate evaluation, so that
            the whole run stays near 20 min; the reference alone is 2^14 + 2^15 + 2^16 rk4
            steps. Reference: rk4 at 2^16 steps/rev (ω_max h = 0.17), its order observed from
            2^14, 2^15, 2^16 (measured 4.1: in rk4's asymptotic range) and hence their
            Richardson extrapolation, its error estimated from the sequence (≈ 7e-12). Each
            run gets a wall budget ``ENGINE_BUDGET`` (240 s) in a forked child: over it, the
            run is interrupted and reported "> budget, did not finish" with the fraction of
            the span it did (measured 16:49 UTC 2026-12-24: every run finished; SciPy Radau,
            the slowest, in 56 s CPU — its Jacobian of the first-order form is dense 2 000 ×
            2 000 in any basis, the spools' gyroscopic matrix and Φ_nl being dense in modal
            and Craig–Bampton coordinates, so it factorises dense real and complex 2 000 ×
            2 000 matrices at every step-size change). Figures: benchmarks/README.md.

Runs: native generalized-α ρ∞ = 0.8 and rk4 (the compiled step loops where they apply), native
SciPy Radau and DOP853 (through ``integrate``: analytic / compiled right-hand side), and each
Exudyn route — RK44, generalized-α with our analytic Jacobian (full and modified Newton), with
Exudyn's numerical Jacobian (no jacobianUserFunction), DOPRI5 — with the compiled-kernel force
route (and, on the 4-DOF case, the vectorized-evaluate route and Exudyn's symbolic user
function, ``user_functions="symbolic"``). Per run: CPU and wall time per
simulated revolution (min / median over ``--repeat`` interleaved rounds; ``--repeat 0``: the
accuracy run itself, after a warm-up on 1/64 of the span), its accuracy (largest error of the
stored output samples relative to their peak) against a tight reference (native rk4 / DOP853
at a much finer step / tolerance, its own error estimated by its distance to a coarser
reference), the force evaluations. Then the ratios native / Exudyn at equal accuracy (same
scheme and step: the errors agree) and native implicit / SciPy DOP853. BLAS threads pinned to
1 (threadpoolctl) for all; numba compilation is done before any timing.

    python benchmarks/backends.py                    # every case (the 1000 one: use --repeat 0)
    python benchmarks/backends.py --cases 4dof 100 --repeat 3
    python benchmarks/backends.py --cases 4dof --profile "Exudyn RK44 [kernel] 128/rev"
    python benchmarks/backends.py --cases 1000 --repeat 0       # ~20 min on a quiet machine
    python benchmarks/backends.py --cases 1000 --repeat 0 --window 0.01 --budget 30  # smoke
"""
from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import sys
import time
from types import SimpleNamespace

import numpy as np

import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.integration_common import integration_form, linear_initial_state
from windmill_fe.solvers.time import integrate
from windmill_fe.system.reduction import craig_bampton

#: the 1 000-coordinate case's set-up (module docstring): Rayleigh beta of the beams [s],
#: contact B's stiffness [N/m per metre of circumference], its clearance as a fraction of the
#: linear LP-HP orbit radius there, and the wall-time budget of one run [s]
ENGINE_BETA = 2e-6
ENGINE_KC = 1e8
ENGINE_GAP_FRACTION = 0.96
ENGINE_BUDGET = 240.0


# ------------------------------------------------------------------ cases

def case_4dof():
    p = NonlinearProblem(wf.assemble(wf.load_model("jeffcott_4dof")), speed=1.2)
    return dict(title="4-DOF rub (Table 4.1), Ω = 1.2", problem=p, reduced=None, n_rev=50,
                steps=128, tight=dict(method="DOP853", rtol=1e-13, atol=1e-15),
                coarse=dict(method="DOP853", rtol=1e-12, atol=1e-14),
                routes=("kernel", "evaluate", "symbolic"))


def case_100():
    s = wf.assemble(wf.load_model("rig_setup_A"))
    (c,) = [e for e in s.model.elements if e.name == "rub"]
    c.params.update(rotor_node=19, stator_node=101, clearance=2e-3, law="smooth_linear",
                    k_c=7.6e5, mu=0.1)
    c.refresh()
    p = NonlinearProblem(s, [c], speed=s.model.reference_speed)
    cb = craig_bampton(s, 100 - p.n_nl, p.nl_index)
    return dict(title=f"rig_setup_A, Craig–Bampton {cb.n} coordinates, one ring contact",
                problem=p, reduced=cb, n_rev=3, steps=256,
                tight=dict(method="DOP853", rtol=1e-11, atol=1e-14),
                coarse=dict(method="DOP853", rtol=1e-10, atol=1e-13), routes=("kernel",))


def case_1000(n_rev=0.25):
    """two_spool_engine with contact B set up as a light rub: see the module docstring."""
    model = wf.load_model("models/engine/two_spool_engine.yaml")
    for e in model.elements:
        if e.type_name == "timoshenko_beam":
            # Rayleigh stiffness damping beside the model's alpha = 2 /s: zeta = beta omega / 2
            # = 1 % at 1e4 rad/s, 10-19 % for the stiffest Craig–Bampton modes (1e5-1.9e5)
            e.params["beta"] = ENGINE_BETA
        if e.name == "contact_B":
            # a ring-type contact stiffness (per metre of circumference) instead of 1e10
            e.params["k_c"] = ENGINE_KC
    s = wf.assemble(model)
    (el,) = [e for e in NonlinearProblem(s).elements if e.name == "contact_B"]
    p = NonlinearProblem(s, [el])
    cb = craig_bampton(s, 1000 - p.n_nl, p.nl_index)
    # the clearance: a fraction of the linear steady state's largest LP-HP relative radius at
    # contact B, so that the linear start touches lightly (see the module docstring)
    form = integration_form(p, cb)
    period = 2 * np.pi / s.model.reference_speed
    (lp_y, lp_z), (hp_y, hp_z) = s.outputs["lp_at_B"], s.outputs["hp_at_B"]
    rel = 0.0
    for t0 in np.linspace(0.0, period, 17)[:-1]:
        qp = cb.expand(linear_initial_state(form, t0)[0])
        rel = max(rel, float(np.hypot(qp[lp_y] - qp[hp_y], qp[lp_z] - qp[hp_z])))
    gap0 = float(np.min(el.clearance()))
    el.params["offset"] = float(el.params["offset"]) + gap0 - ENGINE_GAP_FRACTION * rel
    el.refresh()
    p = NonlinearProblem(s, [el])
    return dict(title=f"two_spool_engine ({s.n} DOFs), contact {el.name} ({len(list(el.dofs()))} "
                f"DOFs, k_c {ENGINE_KC:g} N/m², clearance {1e3 * np.min(el.clearance()):.2f} mm "
                f"= {ENGINE_GAP_FRACTION:g} x the linear LP-HP orbit {1e3 * rel:.2f} mm), "
                f"Craig–Bampton {cb.n} coordinates", problem=p, reduced=cb, n_rev=n_rev,
                steps=256, samples=256,
                tight=dict(method="rk4", steps_per_rev=2 ** 16),
                coarse=dict(method="rk4", steps_per_rev=2 ** 15),
                coarser=dict(method="rk4", steps_per_rev=2 ** 14),
                explicit_steps=[8192, 16384], tols=[1e-5, 1e-7],
                exudyn_explicit_steps=[8192], exudyn_tols=[1e-5],
                routes=("kernel",), ladder=3, radau=1, budget=ENGINE_BUDGET)


CASES = {"4dof": case_4dof, "100": case_100, "1000": case_1000}


# ------------------------------------------------------------------ runs

def runs_of(case):
    """{label: (family, keywords of integrate)}; a family is one scheme at several steps /
    tolerances (its time-vs-error curve), method names 'exudyn-…' go to the backend. A route
    'kernel' / 'evaluate' is the Python callback's force route, 'symbolic' Exudyn's symbolic
    user function."""
    st = case["steps"]
    ladder = [st, 4 * st, 16 * st][:case.get("ladder", 3)]
    explicit = case.get("explicit_steps", ladder)
    tols = case.get("tols", [1e-5, 1e-7, 1e-9])
    runs = {}
    for k in ladder:
        runs[f"native gen-α {k}/rev"] = ("native gen-α", dict(method="generalized_alpha",
                                                              steps_per_rev=k))
    for k in explicit:
        runs[f"native rk4 {k}/rev"] = ("native rk4", dict(method="rk4", steps_per_rev=k))
    for tol in tols[:case.get("radau", 2)]:
        runs[f"native Radau rtol {tol:g}"] = ("native Radau", dict(method="Radau", rtol=tol,
                                                                  atol=tol * 1e-3))
    for tol in tols:
        runs[f"native DOP853 rtol {tol:g}"] = ("native DOP853", dict(method="DOP853", rtol=tol,
                                                                    atol=tol * 1e-3))
    for i, route in enumerate(case["routes"]):
        r = dict(user_functions="symbolic") if route == "symbolic" else dict(force_route=route)
        first = i == 0 or route == "symbolic"   # the full ladders
        for k in (case.get("exudyn_explicit_steps", explicit) if first else explicit[:1]):
            runs[f"Exudyn RK44 [{route}] {k}/rev"] = (f"Exudyn RK44 [{route}]", dict(
                method="exudyn-rk44", steps_per_rev=k, **r))
        for k in (ladder if first else ladder[:1]):
            runs[f"Exudyn gen-α +jac [{route}] {k}/rev"] = (f"Exudyn gen-α +jac [{route}]", dict(
                method="exudyn-genalpha", steps_per_rev=k, **r))
        if not case.get("skip_full_newton") and first:
            runs[f"Exudyn gen-α +jac full Newton [{route}] {st}/rev"] = (
                f"Exudyn gen-α +jac full Newton [{route}]", dict(
                    method="exudyn-genalpha", steps_per_rev=st,
                    settings={"timeIntegration.newton.useModifiedNewton": False}, **r))
        if not case.get("skip_numerical_jacobian") and first:
            runs[f"Exudyn gen-α no jac [{route}] {st}/rev"] = (
                f"Exudyn gen-α no jac [{route}]", dict(method="exudyn-genalpha",
                                                       steps_per_rev=st, jacobian=False, **r))
        for tol in (case.get("exudyn_tols", tols) if first else tols[:1]):
            runs[f"Exudyn DOPRI5 [{route}] rtol {tol:g}"] = (f"Exudyn DOPRI5 [{route}]", dict(
                method="exudyn-dopri5", rtol=tol, atol=tol * 1e-3, **r))
    return runs


def time_at(curve, err):
    """Time of a family at accuracy ``err``: log-log interpolation between its (error, time)
    points that bracket ``err``, else the fastest of its runs at least that accurate, within
    1 % (the same scheme at the same step differs by round-off; None if none is)."""
    pts = sorted((e, t) for e, t in curve if np.isfinite(e) and e > 0)
    good = [t for e, t in pts if e <= err * 1.01]
    if not good:
        return None
    e, t = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    if e[0] <= np.log(err) <= e[-1] and len(pts) > 1:
        return float(min(np.exp(np.interp(np.log(err), e, t)), min(good)))
    return float(min(good))


def run(case, kw, n_rev=None):
    p = case["problem"]
    common = dict(n_revolutions=case["n_rev"] if n_rev is None else n_rev, x0="linear",
                  dofs="outputs", progress=False, reduced=case["reduced"],
                  samples_per_rev=case.get("samples", 64))
    m = kw["method"]
    if m.startswith("exudyn-"):
        from windmill_fe.backends.exudyn import integrate_exudyn
        return integrate_exudyn(p, **common, **kw)
    return integrate(p, **common, **kw)


def timed(case, kw):
    """(result, CPU seconds, wall seconds) of one run."""
    c, w = time.process_time(), time.perf_counter()
    th = run(case, kw)
    return th, time.process_time() - c, time.perf_counter() - w


class OverBudget(Exception):
    """A run stopped at its wall-time budget (did not finish)."""


def timed_with_budget(case, kw, budget, warm_up=True):
    """:func:`timed` in a forked child process with ``budget`` seconds of wall time for the
    timed run: at the budget the child interrupts it (SIGALRM -> KeyboardInterrupt, which the
    integrators answer with the samples so far) and reports how far it got; a child that does
    not answer within a grace of 60 s more is killed. Over budget: :class:`OverBudget` with
    the fraction of the span done and the CPU time used. With ``warm_up`` the child first runs
    1/64 of the span (numba cache, Exudyn set-up) untimed. The child returns the output
    samples and counters (not the whole TimeHistory) through a pipe."""
    import multiprocessing as mp
    import resource
    import signal

    ctx = mp.get_context("fork")   # the case (its Craig–Bampton basis) is inherited, not rebuilt
    recv, send = ctx.Pipe(duplex=False)
    span = case["n_rev"] * 2 * np.pi / case["problem"].speed_law.omega(np.array([0.0]))[0]

    def child():
        fired = []

        def stop(*_):
            fired.append(True)
            raise KeyboardInterrupt("budget")

        try:
            if warm_up:
                try:
                    run(case, kw, n_rev=case["n_rev"] / 64)
                except Exception:  # noqa: BLE001 - the timed run reports it
                    pass
            signal.signal(signal.SIGALRM, stop)
            signal.setitimer(signal.ITIMER_REAL, budget)
            c, w = time.process_time(), time.perf_counter()
            try:
                th = run(case, kw)
                c, w = time.process_time() - c, time.perf_counter() - w
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            if fired or not th.success and th.message.startswith("interrupted"):
                reached = float(th.t[-1]) if len(th.t) else 0.0
                send.send(("over", (reached / span, c, th.nfev, th.njev)))
            else:
                send.send(("ok", (SimpleNamespace(q=th.q, success=th.success, nfev=th.nfev,
                                                  njev=th.njev, message=th.message), c, w)))
        except BaseException as e:  # noqa: BLE001 - reported by the parent
            send.send(("over", (None,)) if fired else
                      ("error", f"{type(e).__name__}: {e}"))

    used0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = ctx.Process(target=child, daemon=True)
    proc.start()
    send.close()
    limit = budget + (case["n_rev"] / 64 > 0) * budget + 60.0   # warm-up, run, grace
    got = recv.recv() if recv.poll(limit) else None
    if got is None:
        proc.kill()   # this benchmark's own child, by its process id
    proc.join()
    used1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (used1.ru_utime + used1.ru_stime) - (used0.ru_utime + used0.ru_stime)
    if got is None or got[0] == "over":
        done = "" if got is None or got[1][0] is None else \
            ", interrupted before its first stored sample" if got[1][0] == 0 else \
            f", {100 * got[1][0]:.2g} % of the span done ({got[1][2]} evaluations, " \
            f"{got[1][3]} Jacobians)"
        raise OverBudget(f"> {budget:g} s wall budget, did not finish{done} ({cpu:.0f} s CPU "
                         f"used by the child, warm-up included)")
    if got[0] == "error":
        raise RuntimeError(got[1])
    return got[1]


def error(th, ref):
    if th.q.shape != ref.q.shape or not th.success:
        return float("inf")
    return float(np.abs(th.q - ref.q).max() / np.abs(ref.q).max())


def reference(case, done):
    """The tight reference of the case (a TimeHistory; with ``coarser``: the order of the rk4
    sequence observed from the three runs and the reference's error estimated from it, the
    Richardson extrapolation where the order is 4); the runs go into ``done`` (kw repr ->
    (result, cpu, wall)) for reuse."""
    for key in ("tight", "coarse", "coarser"):
        if key in case:
            done[repr(case[key])] = timed(case, case[key])
    ref, ref2 = done[repr(case["tight"])][0], done[repr(case["coarse"])][0]
    d = error(ref2, ref)
    print(f"reference {case['tight']}: its distance to {case['coarse']} {d:.1e}")
    if "coarser" not in case:
        return ref
    d2 = error(done[repr(case["coarser"])][0], ref2)
    order = float(np.log2(d2 / d))
    print(f"  distance {case['coarser']} to {case['coarse']} {d2:.1e}: observed order "
          f"{order:.2f} (rk4: 4); the reference's error ≈ {d / (2 ** order - 1):.1e}")
    if abs(order - 4.0) > 0.5:   # not in rk4's asymptotic range: no extrapolation
        return ref
    # Richardson: R = q_h + (q_h − q_2h)/15, valid as the observed order is rk4's 4
    print("  the reference is their Richardson extrapolation")
    return SimpleNamespace(q=ref.q + (ref.q - ref2.q) / 15.0, success=True)


def bench(name, repeat, profile=None, only=None, window=None, budget=None):
    t = time.perf_counter()
    case = CASES[name]() if window is None else CASES[name](n_rev=window)
    if budget is not None:
        case["budget"] = budget
    print(f"\n=== {case['title']} — {case['n_rev']:g} revolutions "
          f"(set-up {time.perf_counter() - t:.1f} s; load average {os.getloadavg()[0]:.1f})")
    done: dict = {}
    ref = reference(case, done)
    runs = runs_of(case)
    if only:   # a subset of the runs by label
        runs = {k: v for k, v in runs.items() if any(o in k for o in only)}
    results, cpu, wall = {}, {k: [] for k in runs}, {k: [] for k in runs}
    for label, (_, kw) in runs.items():   # first call: accuracy (and numba / Exudyn warm-up)
        t = time.perf_counter()
        if repeat == 0 and repr(kw) not in done and not case.get("budget"):
            # warm up on a short span, then time this (with a budget: in the child)
            try:
                run(case, kw, n_rev=case["n_rev"] / 64)
            except Exception:  # noqa: BLE001 - the timed run reports it
                pass
        try:
            if repr(kw) in done:
                th, c, w = done[repr(kw)]
            elif case.get("budget"):
                th, c, w = timed_with_budget(case, kw, case["budget"], warm_up=repeat == 0)
            else:
                th, c, w = timed(case, kw)
            results[label] = th
            if repeat == 0:
                cpu[label].append(c)
                wall[label].append(w)
        except Exception as e:  # noqa: BLE001 - reported, the others still run
            results[label] = e
        th = results[label]
        got = (str(th) if isinstance(th, OverBudget) else "failed" if isinstance(th, Exception)
               else f"error {error(th, ref):.2e}")
        print(f"  (first run of {label}: {time.perf_counter() - t:.1f} s wall, {got})",
              file=sys.stderr, flush=True)
    for _ in range(repeat):   # interleaved rounds
        for label, (_, kw) in runs.items():
            if isinstance(results[label], Exception):
                continue
            _, c, w = (timed_with_budget(case, kw, case["budget"], warm_up=False)
                       if case.get("budget") else timed(case, kw))
            cpu[label].append(c)
            wall[label].append(w)
    curves: dict = {}
    w = max(len(k) for k in runs)
    print(f"  {'run':{w}s}  {'CPU s/rev min / med':>21s}  {'wall s/rev min / med':>21s}  "
          f"{'error':>9s}  {'evaluations':>11s}  {'Jacobians':>9s}")
    for label, (family, _) in runs.items():
        th = results[label]
        if isinstance(th, OverBudget):
            print(f"  {label:{w}s}  {th}")
            continue
        if isinstance(th, Exception):
            print(f"  {label:{w}s}  failed: {type(th).__name__}: {str(th)[:100]}")
            continue
        per_rev = min(cpu[label]) / case["n_rev"]
        med = float(np.median(cpu[label])) / case["n_rev"]
        wmin, wmed = (min(wall[label]) / case["n_rev"],
                      float(np.median(wall[label])) / case["n_rev"])
        err = error(th, ref)
        curves.setdefault(family, []).append((err, per_rev))
        print(f"  {label:{w}s}  {per_rev:10.4g} / {med:<8.4g}  {wmin:10.4g} / {wmed:<8.4g}  "
              f"{err:9.2e}  {th.nfev:11d}  {th.njev:9d}"
              + ("" if th.success else f"  ({th.message[:60]})"))
    print("  equal accuracy: CPU time per revolution (min) of each family at the errors the native "
          "fixed-step methods reach (log-log interpolation; ratio native / other, < 1: native "
          "faster)")
    for nat in ("native gen-α", "native rk4"):
        for err, tn in sorted(curves.get(nat, [])):
            if not np.isfinite(err):
                continue
            cells = []
            for fam, curve in curves.items():
                if fam == nat:
                    continue
                tx = time_at(curve, err)
                if tx is not None:   # only the families that reached this accuracy
                    cells.append(f"{fam}: {tn / tx:.3g}")
            print(f"    {nat} at error {err:.1e} ({tn:.3g} s/rev) / " + "; ".join(cells or ["—"]))
    exu_fams = [f for f in curves if f.startswith("Exudyn")]
    for nat in ("native gen-α",):
        for err, tn in sorted(curves.get(nat, [])):
            best = [(time_at(curves[f], err), f) for f in exu_fams]
            best = [b for b in best if b[0] is not None]
            if best:
                tx, f = min(best)
                print(f"    {nat} at {err:.1e} / Exudyn's best there ({f}): {tn / tx:.3g} "
                      "(target: ≤ 3)")
            td = time_at(curves.get("native DOP853", []), err)
            if td is not None:
                print(f"    native DOP853 / {nat} at {err:.1e}: {td / tn:.3g} (target: ≥ 10)")
    if profile and profile in runs:
        print(f"\n  profile of {profile!r}:")
        pr = cProfile.Profile()
        pr.enable()
        run(case, runs[profile][1])
        pr.disable()
        pstats.Stats(pr).sort_stats("cumulative").print_stats(18)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    ap.add_argument("--repeat", type=int, default=2,
                    help="interleaved timed rounds after the accuracy run (0: time the accuracy "
                         "run itself, after a warm-up on 1/64 of the span)")
    ap.add_argument("--profile", help="cProfile one run by its label (e.g. 'native gen-α')")
    ap.add_argument("--only", nargs="+", help="only the runs whose label contains one of these")
    ap.add_argument("--window", type=float,
                    help="revolutions of the 1000 case (default 0.25; smoke tests: 0.01)")
    ap.add_argument("--budget", type=float,
                    help="wall-time budget of one run [s] (a forked child per run; the 1000 "
                         f"case: {ENGINE_BUDGET:g})")
    args = ap.parse_args(argv)
    sys.stdout.reconfigure(line_buffering=True)   # progress visible when redirected
    from threadpoolctl import threadpool_limits
    threadpool_limits(limits=1)
    import exudyn
    print(f"Exudyn {exudyn.__version__}; BLAS threads pinned to 1")
    for name in args.cases:
        bench(name, args.repeat, args.profile, args.only,
              args.window if name == "1000" else None, args.budget)


if __name__ == "__main__":
    main()
