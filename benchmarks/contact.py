"""Contact-element benchmark: µs per sample (per contact point) of the vectorized force/Jacobian
against a straightforward per-sample Python loop, in the same run (not a test).

Two loops per element: (b) the straightforward per-sample Python loop — scalar code per sample
and per contact point (``force_reference``, the seed's formulas literally), the baseline of the
issue's ≥ 50x target at 1024 samples; (a) our own element called once per sample — for the
many-point elements already vectorized over the contact points, so its ratio measures only what
batching the samples adds (bounded by the per-call overhead share: for the 1024-point flexible
ring the per-sample work itself dominates).

    python benchmarks/contact.py            # every bench_* section
    python benchmarks/contact.py --quick    # fewer repeats
    python benchmarks/contact.py ring       # only the sections whose name contains 'ring'
    python benchmarks/contact.py --cpu      # CPU time of this process instead of wall clock

Timings: wall clock (time.perf_counter) by default; ``--cpu`` uses the process's CPU time
(time.process_time), steadier on a shared machine (every section is single-threaded: BLAS is
limited to one thread where it matters), so that both sides of a ratio see the same load.

Each element has one ``bench_<name>(args)`` function; ``__main__`` calls every ``bench_*``
function defined in this module (add a section by adding a function).

Best of several runs, each run long enough (≥ 20 ms) to be above timer noise; inputs are built
before timing.
"""
from __future__ import annotations

import argparse
import platform
import sys
import time

import numpy as np

from windmill_fe.problem.nonlinear import SpoolState

BATCHES = (1, 4, 16, 64, 256, 1024, 4096)
CLOCK = time.perf_counter   # --cpu: time.process_time


def best_time(fn, repeat: int = 5, min_time: float = 0.02) -> float:
    """Best wall time [s] of one call of ``fn`` (calls batched so a run lasts ≥ min_time)."""
    fn()  # warm up
    n = 1
    while True:
        t0 = CLOCK()
        for _ in range(n):
            fn()
        dt = CLOCK() - t0
        if dt >= min_time or n >= 1 << 20:
            break
        n *= 2
    best = dt / n
    for _ in range(repeat - 1):
        t0 = CLOCK()
        for _ in range(n):
            fn()
        best = min(best, (CLOCK() - t0) / n)
    return best


def _row(cells, widths):
    return "  ".join(str(c).rjust(w) for c, w in zip(cells, widths))


# ------------------------------------------------------------------------------ ring_contact

def bench_ring(args) -> dict:
    """ring_contact (1 contact point): rotor vs suspended stator, linear law with normal and
    tangential damping, friction from the surface slip velocity, rotor and stator offsets.

    Columns: vectorized force and force + analytic Jacobians (∂f/∂u, ∂f/∂v); two per-sample
    Python loops: (a) the straightforward loop calling the element once per sample (force, and
    force + Jacobians), (b) a hand-written scalar loop in complex arithmetic
    (``RingContact.force_reference``, force only — the stricter baseline). Ratios are
    loop / vectorized for the same output."""
    from windmill_fe_elements.ring_contact import RingContact

    el = RingContact(dict(rotor_node=1, stator_node=2, clearance=2.0, law="linear", k_c=20.0,
                          c_c=0.05, c_t=0.02, mu=0.1, rotor_radius=10.0, rotor_offset=0.1,
                          stator_offset=0.05), name="bench", spool="shaft")
    rng = np.random.default_rng(0)
    print("\n== ring_contact: µs per sample (1 contact point per sample) ==")
    widths = (6, 10, 10, 11, 11, 11, 9, 9, 9)
    print(_row(("n_t", "vec f", "vec f+J", "loop(a) f", "loop(a) f+J", "loop(b) f",
                "(a) f", "(a) f+J", "(b) f"), widths))
    out = {}
    repeat = 3 if args.quick else 7
    for nt in BATCHES:
        psi = rng.uniform(0, 2 * np.pi, nt)
        rs = rng.normal(size=nt) + 1j * rng.normal(size=nt)
        rr = rs + (2.0 + rng.uniform(-0.3, 0.5, nt)) * np.exp(1j * psi)  # ~60 % in contact
        u = np.stack([rr.real, rr.imag, rs.real, rs.imag])
        v = rng.normal(size=(4, nt))
        ph = SpoolState.make(rng.uniform(0, 2 * np.pi, nt), 1.0, {"shaft": 1.0})
        t_f = best_time(lambda: el.evaluate(u, v, ph, jacobian=False), repeat)
        t_fj = best_time(lambda: el.evaluate(u, v, ph, jacobian=True), repeat)
        t_ref = best_time(lambda: el.force_reference(u, v, ph), max(2, repeat // 2))
        singles = [(u[:, j:j + 1], v[:, j:j + 1],
                    SpoolState.make(ph.reference_phase[j], 1.0, {"shaft": 1.0}))
                   for j in range(nt)]

        def loop_f():
            for uj, vj, pj in singles:
                el.evaluate(uj, vj, pj, jacobian=False)

        def loop_fj():
            for uj, vj, pj in singles:
                el.evaluate(uj, vj, pj, jacobian=True)
        t_lf = best_time(loop_f, max(2, repeat // 2))
        t_lfj = best_time(loop_fj, max(2, repeat // 2))
        us = 1e6 / nt
        out[nt] = dict(vec_force=t_f * us, vec_fj=t_fj * us, loop_force=t_lf * us,
                       loop_fj=t_lfj * us, scalar_force=t_ref * us, ratio_force=t_lf / t_f,
                       ratio_fj=t_lfj / t_fj, ratio_scalar=t_ref / t_f)
        print(_row((nt, f"{t_f * us:.3f}", f"{t_fj * us:.3f}", f"{t_lf * us:.1f}",
                    f"{t_lfj * us:.1f}", f"{t_ref * us:.2f}", f"{t_lf / t_f:.0f}x",
                    f"{t_lfj / t_fj:.0f}x", f"{t_ref / t_f:.1f}x"), widths))
    # the forces agree (the benchmark compares like with like)
    f = el.force(u, v, ph)
    assert np.allclose(f, el.force_reference(u, v, ph), rtol=1e-12, atol=1e-12)
    _verdict(out[1024], "hand-written scalar force loop")
    return out


def _verdict(r, scalar_name):
    """The 50x target at 1024 samples is read against loop (b), the straightforward per-sample
    Python loop (scalar per contact point); loop (a) — our own point-vectorized element called
    once per sample — is printed beside it."""
    verdict = "meets" if r["ratio_scalar"] >= 50 else "MISSES"
    print(f"at 1024 samples: {r['ratio_scalar']:.0f}x faster than the {scalar_name} (b) — "
          f"{verdict} the 50x target; vs the element called once per sample (a): "
          f"{r['ratio_force']:.0f}x (force), {r['ratio_fj']:.0f}x (force + Jacobians)")


# ------------------------------------------------------------------------------ flexible rings

def _blas_one_thread():
    """Single-threaded BLAS for both sides of a comparison (stable numbers on a shared
    machine); a no-op context when threadpoolctl is not installed."""
    try:
        from threadpoolctl import threadpool_limits
        return threadpool_limits(limits=1, user_api="blas")
    except Exception:  # pragma: no cover
        import contextlib
        return contextlib.nullcontext()


def _loop_times(el, u, v, ph, spools, repeat, n_max):
    """Per-sample loop (a): the element called once per sample, timed on the first
    min(n_t, n_max) samples (its cost per sample does not depend on n_t). Returns s/sample."""
    m = min(u.shape[1], n_max)
    singles = [(u[:, j:j + 1], v[:, j:j + 1],
                SpoolState({s: ph[s][j:j + 1] for s in spools},
                           {s: ph.speed[s][j:j + 1] for s in spools}))
               for j in range(m)]

    def loop_f():
        for uj, vj, pj in singles:
            el.evaluate(uj, vj, pj, jacobian=False)

    def loop_fj():
        for uj, vj, pj in singles:
            el.evaluate(uj, vj, pj, jacobian=True)
    return (best_time(loop_f, repeat) / m, best_time(loop_fj, repeat) / m)


def _contact_table(title, el, make_state, n_points, spools, args, ref_samples):
    repeat = 2 if args.quick else 5
    print(f"\n== {title}: µs per sample per contact point ({n_points} points) ==")
    print("   loops (a): the element called once per sample, timed on ≤ 64 samples; "
          f"(b): force_reference (explicit interpolation + scalar pair loop), timed on "
          f"{ref_samples} samples; BLAS single-threaded on both sides")
    widths = (6, 9, 9, 10, 11, 10, 8, 8, 8)
    print(_row(("n_t", "vec f", "vec f+J", "loop(a) f", "loop(a) f+J", "loop(b) f",
                "(a) f", "(a) f+J", "(b) f"), widths))
    out = {}
    ub, vb, phb = make_state(ref_samples)
    t_ref = best_time(lambda: el.force_reference(ub, vb, phb), 1, 0.0) / ref_samples
    for nt in BATCHES:
        u, v, ph = make_state(nt)
        t_f = best_time(lambda: el.evaluate(u, v, ph, jacobian=False), repeat) / nt
        t_fj = best_time(lambda: el.evaluate(u, v, ph, jacobian=True), repeat) / nt
        t_lf, t_lfj = _loop_times(el, u, v, ph, spools, max(2, repeat // 2), 64)
        k = 1e6 / n_points
        out[nt] = dict(vec_force=t_f * k, vec_fj=t_fj * k, loop_force=t_lf * k,
                       loop_fj=t_lfj * k, scalar_force=t_ref * k, ratio_force=t_lf / t_f,
                       ratio_fj=t_lfj / t_fj, ratio_scalar=t_ref / t_f)
        print(_row((nt, f"{t_f * k:.4f}", f"{t_fj * k:.4f}", f"{t_lf * k:.3f}",
                    f"{t_lfj * k:.3f}", f"{t_ref * k:.2f}", f"{t_lf / t_f:.0f}x",
                    f"{t_lfj / t_fj:.0f}x", f"{t_ref / t_f:.0f}x"), widths))
    f = el.force(ub, vb, phb)
    fr = el.force_reference(ub, vb, phb)
    assert np.allclose(f, fr, rtol=0, atol=1e-10 * np.abs(f).max())
    _verdict(out[1024], "scalar reference loop over samples and points")
    return out


def _bench_rings(cls, shift=0.0):
    """Two 16-node rings (r = 50 and 50.2 mm, the outer turned by 0.1 rad and its centre moved
    by ``shift`` [m] along y), 1024 points, linear law with damping, friction; bound."""
    xyz = {}
    for j in range(16):
        a = 2 * np.pi * j / 16
        xyz[1 + j] = (0.0, 0.05 * np.cos(a), 0.05 * np.sin(a))
        xyz[101 + j] = (0.0, shift + 0.0502 * np.cos(a + 0.1), 0.0502 * np.sin(a + 0.1))
    el = cls(dict(inner=list(range(1, 17)), outer=list(range(101, 117)), points=1024,
                  law="linear", k_c=1e9, c_c=2e3, mu=0.1), name="bench", spool="lp")
    assert el.bind(xyz) == []
    return el


def bench_flexible_ring(args) -> dict:
    """flexible_ring_contact with 1024 contact points: two coaxial 16-node rings, the inner
    one spinning, linear law with normal damping, Coulomb friction (surface slip velocity)."""
    from windmill_fe_elements.flexible_ring import FlexibleRingContact

    el = _bench_rings(FlexibleRingContact)
    rng = np.random.default_rng(0)

    def make_state(nt):
        u = rng.normal(size=(64, nt)) * 1.2e-4            # ~ half the pairs in contact
        v = rng.normal(size=(64, nt)) * 0.05
        ph = SpoolState({"lp": rng.uniform(0, 2 * np.pi, nt)}, {"lp": np.full(nt, 100.0)})
        return u, v, ph
    with _blas_one_thread():
        return _contact_table("flexible_ring_contact (16 + 16 nodes)", el, make_state, 1024,
                              ("lp",), args, 2)


def _bench_blades(cls, interp):
    """24 blade slots (one missing) on a disc in a 32-node casing ring of radius 0.2 m (tips
    0.5 mm inside), ``interp`` interpolation, linear law with damping, friction; bound."""
    xyz = {1: (0.5, 0.0, 0.0)}
    for j in range(32):
        a = 2 * np.pi * j / 32
        xyz[10 + j] = (0.5, 0.2 * np.cos(a), 0.2 * np.sin(a))
    el = cls(dict(disc_node=1, blades=24, missing=[7], blade_length=0.1995,
                  casing=list(range(10, 42)), interpolation=interp, law="linear", k_c=1e6,
                  c_c=30.0, mu=0.15), name="bench", spool="rotor")
    assert el.bind(xyz) == []
    return el


def bench_blade_casing(args) -> dict:
    """blade_casing_contact: 24 blade slots (one missing: 23 contact points) on a disc in a
    32-node casing ring, linear shape functions, linear law with damping, friction."""
    from windmill_fe_elements.blade_casing import BladeCasingContact

    out = {}
    for interp in ("linear", "fourier"):
        el = _bench_blades(BladeCasingContact, interp)
        rng = np.random.default_rng(1)

        def make_state(nt):
            u = rng.normal(size=(66, nt)) * 4.5e-4
            v = rng.normal(size=(66, nt)) * 0.05
            ph = SpoolState({"rotor": rng.uniform(0, 2 * np.pi, nt)},
                            {"rotor": np.full(nt, 100.0)})
            return u, v, ph
        with _blas_one_thread():
            out[interp] = _contact_table(f"blade_casing_contact (23 blades, 32-node casing, "
                                         f"{interp} interpolation)", el, make_state, 23,
                                         ("rotor",), args, 16)
    return out


# ------------------------------------------------------------------------------ compiled kernels

def _kernel_loop():
    """A numba loop calling an element kernel on every sample (as the compiled time integrators
    do, no Python call per sample); compiled on first use (not cached: it takes the kernel
    dispatcher as an argument)."""
    import numba

    @numba.njit
    def loop(kern, U, V, phi, om, fp, ip, f, Ju, Jv, jac):
        for j in range(U.shape[1]):
            kern(U[:, j], V[:, j], phi[j], om[j], fp, ip, f, Ju, Jv, jac)
    return loop


def _kernel_cases():
    """(label, element, spool ratios, state maker) of every shipped contact kernel; the new ones
    (issue 17 item 1): non-coaxial flexible rings and the Fourier-interpolated casing."""
    from windmill_fe_elements.blade_casing import BladeCasingContact
    from windmill_fe_elements.flexible_ring import FlexibleRingContact
    from windmill_fe_elements.ring_contact import RingContact

    cases = []
    el = RingContact(dict(rotor_node=1, stator_node=2, clearance=2.0, law="linear", k_c=20.0,
                          c_c=0.05, c_t=0.02, mu=0.1, rotor_radius=10.0, rotor_offset=0.1,
                          stator_offset=0.05), name="bench", spool="shaft")

    def ring_state(rng, nt):
        psi = rng.uniform(0, 2 * np.pi, nt)
        rs = rng.normal(size=nt) + 1j * rng.normal(size=nt)
        rr = rs + (2.0 + rng.uniform(-0.3, 0.5, nt)) * np.exp(1j * psi)
        return np.stack([rr.real, rr.imag, rs.real, rs.imag]), rng.normal(size=(4, nt))
    cases.append(("ring_contact (every feature on)", el, {"shaft": 1.0}, ring_state, 1.0))
    for shift, label in ((0.0, "coaxial"), (1e-4, "NON-coaxial (outer centre 0.1 mm off)")):
        el = _bench_rings(FlexibleRingContact, shift)
        assert el.coaxial == (shift == 0.0)

        def rings_state(rng, nt):
            return rng.normal(size=(64, nt)) * 1.2e-4, rng.normal(size=(64, nt)) * 0.05
        cases.append((f"flexible_ring_contact 16 + 16 nodes, 1024 points, {label}", el,
                      {"lp": 1.0}, rings_state, 100.0))
    for interp in ("linear", "fourier"):
        el = _bench_blades(BladeCasingContact, interp)

        def blade_state(rng, nt):
            return rng.normal(size=(66, nt)) * 4.5e-4, rng.normal(size=(66, nt)) * 0.05
        cases.append((f"blade_casing_contact 23 blades, 32-node casing, {interp}"
                      + (" (NEW)" if interp == "fourier" else ""), el, {"rotor": 1.0},
                      blade_state, 100.0))
    return cases


def bench_kernels(args) -> dict:
    """The elements' compiled per-sample kernels (windmill_fe.element.kernels) against their
    vectorized ``evaluate``: µs per sample of force + Jacobians (and force only) — the kernel
    called from a numba loop over 64 samples (how the compiled time integrators call it), and
    ``evaluate`` called with one sample (what a Python step loop pays per step) and with the
    64 samples at once. Same states for both; the kernel's answers are checked against
    ``evaluate``'s first (largest difference relative to 1 + max |entry|). Interleaved
    repeats, BLAS single-threaded, CPU time and wall clock, min / median."""
    from windmill_fe.element.kernels import compile_kernel, have_numba

    if not have_numba():
        print("\n== compiled kernels: numba is not installed, skipped ==")
        return {}
    loop = _kernel_loop()
    rounds = 3 if args.quick else 7
    nt = 64
    out = {}
    print("\n== compiled element kernels: µs per sample, kernel (numba loop over 64 samples) "
          "vs evaluate (1 sample per call, and 64 at once); min / median of "
          f"{rounds} interleaved rounds, CPU time | wall ==")
    for label, el, ratios, make_state, speed in _kernel_cases():
        rng = np.random.default_rng(7)
        u, v = make_state(rng, nt)
        phi, om = rng.uniform(0, 2 * np.pi, nt), np.full(nt, speed)
        ph = SpoolState.make(phi, om, ratios)
        ek = el.compiled_kernel(ratios.__getitem__)
        fn = compile_kernel(ek.function)
        n = u.shape[0]
        f, Ju, Jv = np.zeros(n), np.zeros((n, n)), np.zeros((n, n))
        U, V = np.asfortranarray(u), np.asfortranarray(v)
        # same answers first
        fe, Jue, Jve = el.evaluate(u, v, ph, jacobian=True)
        err = 0.0
        for j in range(nt):
            fk, Juk, Jvk = ek(u[:, j], v[:, j], phi[j], om[j])
            for a, b in ((fk, fe[:, j]), (Juk, Jue[..., j]), (Jvk, Jve[..., j])):
                err = max(err, np.abs(a - b).max() / (1.0 + np.abs(b).max()))
        singles = [(u[:, j:j + 1], v[:, j:j + 1], SpoolState.make(phi[j], om[j], ratios))
                   for j in range(nt)]

        def kern(jac):
            return lambda: loop(fn, U, V, phi, om, ek.fp, ek.ip, f, Ju, Jv, jac)

        def ev_one(jac):
            def run():
                for uj, vj, pj in singles:
                    el.evaluate(uj, vj, pj, jacobian=jac)
            return run

        def ev_all(jac):
            return lambda: el.evaluate(u, v, ph, jacobian=jac)
        runs = {"kernel f+J": kern(True), "evaluate(1) f+J": ev_one(True),
                "evaluate(64) f+J": ev_all(True), "kernel f": kern(False),
                "evaluate(1) f": ev_one(False), "evaluate(64) f": ev_all(False)}
        cpu = {k: [] for k in runs}
        wall = {k: [] for k in runs}
        with _blas_one_thread():
            for fn_ in runs.values():
                fn_()                                   # warm-up (compiles the loop)
            for _ in range(rounds):
                for key, fn_ in runs.items():
                    reps = 1
                    while True:                         # a run of ≥ 20 ms CPU
                        c0, w0 = time.process_time(), time.perf_counter()
                        for _ in range(reps):
                            fn_()
                        dc, dw = time.process_time() - c0, time.perf_counter() - w0
                        if dc >= 0.02 or reps >= 1 << 16:
                            break
                        reps *= 2
                    cpu[key].append(dc / reps / nt * 1e6)
                    wall[key].append(dw / reps / nt * 1e6)
        res = {k: dict(cpu_min=min(cpu[k]), cpu_median=float(np.median(cpu[k])),
                       wall_min=min(wall[k]), wall_median=float(np.median(wall[k])))
               for k in runs}
        res["max_difference"] = err
        out[label] = res
        print(f"\n{label}: kernel vs evaluate, largest difference {err:.1e} of (1 + max|entry|)")
        for kind in ("f+J", "f"):
            k0 = res[f"kernel {kind}"]
            cells = [f"kernel {k0['cpu_min']:9.2f} / {k0['cpu_median']:9.2f} | "
                     f"{k0['wall_min']:9.2f} / {k0['wall_median']:9.2f}"]
            for other in ("evaluate(1)", "evaluate(64)"):
                r = res[f"{other} {kind}"]
                cells.append(f"{other} {r['cpu_min']:9.2f} / {r['cpu_median']:9.2f} "
                             f"({r['cpu_min'] / k0['cpu_min']:.1f}× / "
                             f"{r['cpu_median'] / k0['cpu_median']:.1f}×)")
            print(f"  {kind:4s} " + "   ".join(cells))
    return out


# ------------------------------------------------------------------------------ main

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("only", nargs="*", help="run only sections whose name contains these")
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--cpu", action="store_true",
                    help="time with the process's CPU time (steadier on a shared machine)")
    args = ap.parse_args(argv)
    global CLOCK
    CLOCK = time.process_time if args.cpu else time.perf_counter
    print(f"python {platform.python_version()}, numpy {np.__version__}, "
          f"{platform.machine()} {platform.system()}, clock: "
          f"{'CPU time (process_time)' if args.cpu else 'wall (perf_counter)'}")
    mod = sys.modules[__name__]
    benches = [(name, fn) for name, fn in vars(mod).items()
               if name.startswith("bench_") and callable(fn)]
    for name, fn in benches:
        if args.only and not any(s in name for s in args.only):
            continue
        fn(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
