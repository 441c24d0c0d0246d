"""Native integrators vs the Exudyn backend side by side, in one process (not a test; issue 21).

Cases (each from the linear steady state, at the model's speed):

* ``4dof``  the seed's 4-DOF rotor/stator in full annular rub (models/jeffcott_4dof.yaml,
            Table 4.1, Ω = 1.2), 50 revolutions;
* ``100``   rig_setup_A with its ring contact (gap 2 mm, k_c = 7.6e5 N/m, μ = 0.1), reduced by
            Craig–Bampton to 100 coordinates (96 fixed-interface modes + 4 boundary DOFs),
            3 revolutions;
* ``1000``  models/engine/two_spool_engine.yaml (5 794 DOFs) with one of its contacts, reduced by
            Craig–Bampton to 1 000 coordinates, ½ revolution.

Runs: native generalized-α ρ∞ = 0.8 and rk4 (the compiled step loops where they apply), native
SciPy Radau and DOP853 (through ``integrate``: analytic / compiled right-hand side), and each
Exudyn route — RK44, generalized-α with our analytic Jacobian (full and modified Newton), with
Exudyn's numerical Jacobian (no jacobianUserFunction), DOPRI5 — with the compiled-kernel force
route (and the vectorized-evaluate route on the 4-DOF case). Per run: wall time per simulated
revolution (min over ``--repeat`` interleaved rounds), its accuracy (largest error of the
stored output samples relative to their peak) against a tight reference (native rk4 / DOP853
at a much finer step / tolerance, its own error estimated by its distance to a coarser
reference), the force evaluations. Then the ratios native / Exudyn at equal accuracy (same
scheme and step: the errors agree) and native implicit / SciPy DOP853. BLAS threads pinned to
1 (threadpoolctl) for all; numba compilation is done before any timing.

    python benchmarks/backends.py                    # ~5-10 min on a quiet machine
    python benchmarks/backends.py --cases 4dof 100 --repeat 3
    python benchmarks/backends.py --cases 4dof --profile "native gen-α"
"""
from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time

import numpy as np

import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.time import integrate
from windmill_fe.system.reduction import craig_bampton


# ------------------------------------------------------------------ cases

def case_4dof():
    p = NonlinearProblem(wf.assemble(wf.load_model("jeffcott_4dof")), speed=1.2)
    return dict(title="4-DOF rub (Table 4.1), Ω = 1.2", problem=p, reduced=None, n_rev=50,
                steps=128, tight=dict(method="rk4", steps_per_rev=4096),
                coarse=dict(method="rk4", steps_per_rev=2048), routes=("kernel", "evaluate"))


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


def case_1000():
    s = wf.assemble(wf.load_model("models/engine/two_spool_engine.yaml"))
    full = NonlinearProblem(s)
    el = min(full.elements, key=lambda e: len(list(e.dofs())))
    p = NonlinearProblem(s, [el])
    cb = craig_bampton(s, 1000 - p.n_nl, p.nl_index)
    return dict(title=f"two_spool_engine ({s.n} DOFs), contact {el.name}, Craig–Bampton "
                f"{cb.n} coordinates", problem=p, reduced=cb, n_rev=0.5, steps=256,
                tight=dict(method="generalized_alpha", steps_per_rev=4096),
                coarse=dict(method="generalized_alpha", steps_per_rev=2048),
                routes=("kernel",), skip_explicit=True)


CASES = {"4dof": case_4dof, "100": case_100, "1000": case_1000}


# ------------------------------------------------------------------ runs

def runs_of(case):
    """{label: keywords of integrate} (method names starting 'exudyn-' go to the backend)."""
    st = case["steps"]
    runs = {"native gen-α": dict(method="generalized_alpha", steps_per_rev=st),
            "native rk4": dict(method="rk4", steps_per_rev=st),
            "native Radau": dict(method="Radau", rtol=1e-6, atol=1e-9),
            "native DOP853": dict(method="DOP853", rtol=1e-7, atol=1e-10)}
    for route in case["routes"]:
        r = dict(force_route=route)
        runs[f"Exudyn RK44 [{route}]"] = dict(method="exudyn-rk44", steps_per_rev=st, **r)
        runs[f"Exudyn gen-α +jac [{route}]"] = dict(method="exudyn-genalpha",
                                                    steps_per_rev=st, **r)
        runs[f"Exudyn gen-α +jac modified Newton [{route}]"] = dict(
            method="exudyn-genalpha", steps_per_rev=st,
            settings={"timeIntegration.newton.useModifiedNewton": True}, **r)
        runs[f"Exudyn gen-α no jac [{route}]"] = dict(method="exudyn-genalpha",
                                                      steps_per_rev=st, jacobian=False, **r)
        runs[f"Exudyn DOPRI5 [{route}]"] = dict(method="exudyn-dopri5", rtol=1e-7, atol=1e-10,
                                                **r)
    if case.get("skip_explicit"):   # stiff 1 000 modes: explicit steps would be ~µs
        runs = {k: v for k, v in runs.items()
                if not any(m in k for m in ("rk4", "RK44", "DOP853", "DOPRI5"))}
    return runs


def run(case, kw):
    p = case["problem"]
    common = dict(n_revolutions=case["n_rev"], x0="linear", dofs="outputs", progress=False,
                  reduced=case["reduced"])
    m = kw["method"]
    if m.startswith("exudyn-"):
        from windmill_fe.backends.exudyn import integrate_exudyn
        return integrate_exudyn(p, **common, **kw)
    return integrate(p, **common, **kw)


def error(th, ref):
    if th.q.shape != ref.q.shape or not th.success:
        return float("inf")
    return float(np.abs(th.q - ref.q).max() / np.abs(ref.q).max())


def bench(name, repeat, profile=None):
    t = time.perf_counter()
    case = CASES[name]()
    print(f"\n=== {case['title']} — {case['n_rev']:g} revolutions "
          f"(set-up {time.perf_counter() - t:.1f} s; load average {os.getloadavg()[0]:.1f})")
    ref = run(case, case["tight"])
    ref2 = run(case, case["coarse"])
    print(f"reference {case['tight']}: its distance to {case['coarse']} "
          f"{error(ref2, ref):.1e}")
    runs = runs_of(case)
    results, times = {}, {k: [] for k in runs}
    for label, kw in runs.items():   # first call: accuracy (and numba / Exudyn warm-up)
        try:
            results[label] = run(case, kw)
        except Exception as e:  # noqa: BLE001 - reported, the others still run
            results[label] = e
    for _ in range(repeat):
        for label, kw in runs.items():
            if isinstance(results[label], Exception):
                continue
            t = time.perf_counter()
            run(case, kw)
            times[label].append(time.perf_counter() - t)
    rows = {}
    w = max(len(k) for k in runs)
    print(f"  {'run':{w}s}  {'s / rev':>10s}  {'error':>9s}  {'evaluations':>11s}  "
          f"{'Jacobians':>9s}")
    for label in runs:
        th = results[label]
        if isinstance(th, Exception):
            print(f"  {label:{w}s}  failed: {type(th).__name__}: {str(th)[:100]}")
            continue
        per_rev = min(times[label]) / case["n_rev"]
        err = error(th, ref)
        rows[label] = (per_rev, err)
        print(f"  {label:{w}s}  {per_rev:10.4g}  {err:9.2e}  {th.nfev:11d}  {th.njev:9d}"
              + ("" if th.success else f"  ({th.message[:60]})"))
    print("  ratios (time native / time Exudyn; < 1: native faster) at equal accuracy:")
    pairs = [("native gen-α", "Exudyn gen-α +jac"), ("native rk4", "Exudyn RK44"),
             ("native DOP853", "Exudyn DOPRI5")]
    for nat, exu_prefix in pairs:
        if nat not in rows:
            continue
        for label in rows:
            if label.startswith(exu_prefix + " [") or label.startswith(exu_prefix + " modified"):
                (tn, en), (tx, ex) = rows[nat], rows[label]
                print(f"    {nat} / {label}: {tn / tx:.3g}  (errors {en:.1e} vs {ex:.1e})")
    exu_rows = {k: v for k, v in rows.items() if k.startswith("Exudyn")}
    if "native gen-α" in rows and exu_rows:
        tn, en = rows["native gen-α"]
        ok = {k: v for k, v in exu_rows.items() if v[1] <= 2 * en}
        if ok:
            best = min(ok, key=lambda k: ok[k][0])
            print(f"    native gen-α / Exudyn's best at its accuracy or better ({best}): "
                  f"{tn / ok[best][0]:.3g}  (target ≤ 3)")
    if "native gen-α" in rows and "native DOP853" in rows:
        print(f"    native DOP853 / native gen-α: {rows['native DOP853'][0] / rows['native gen-α'][0]:.3g}"
              f"  (errors {rows['native DOP853'][1]:.1e} vs {rows['native gen-α'][1]:.1e}; "
              "target ≥ 10)")
    if profile and profile in runs:
        print(f"\n  profile of {profile!r}:")
        pr = cProfile.Profile()
        pr.enable()
        run(case, runs[profile])
        pr.disable()
        pstats.Stats(pr).sort_stats("cumulative").print_stats(18)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--profile", help="cProfile one run by its label (e.g. 'native gen-α')")
    args = ap.parse_args(argv)
    from threadpoolctl import threadpool_limits
    threadpool_limits(limits=1)
    import exudyn
    print(f"Exudyn {exudyn.__version__}; BLAS threads pinned to 1")
    for name in args.cases:
        bench(name, args.repeat, args.profile)


if __name__ == "__main__":
    main()
