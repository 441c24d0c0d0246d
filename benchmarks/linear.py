"""Linear-analysis benchmark: prints a table of measured times and ratios (not a test).

    python benchmarks/linear.py                  # everything (~5 min: ROSS's 500-element modal
                                                 #   alone takes 15-40 s)
    python benchmarks/linear.py --skip-ross-500  # no ROSS run on the 500-element rotor
    python benchmarks/linear.py --skip-ross      # ours only
    python benchmarks/linear.py --quick          # 1k and 10k DOF only, 1 repeat
    python benchmarks/linear.py --blas-threads 1 # limit OpenBLAS threads (shared machines)
    python benchmarks/linear.py --large-only     # part 4 only (~2 min with the old baselines)
    python benchmarks/linear.py --crossover-only # part 5 only (~1 min)

Parts, all in one process:

1. scaling: YAML load, assembly and a 10-mode modal analysis of ~1k, 10k and 100k-DOF
   lateral models (ux, rx held; 4 DOFs per node), two families generated as YAML:
   a. "rotor": the Campbell rotor of part 2 (1.5 m, Ø50 mm, two discs, two bearings) meshed
      with 250, 2 500 and 25 000 elements — a well-separated spectrum;
   b. "line shaft": 12 and 125 identical 1 m spans of 20 elements (Ø50 mm), a damped
      bearing at every span end — a clustered spectrum (n_spans nearly equal modes per band),
      the hard case for a Krylov eigen-solver (1 250 spans = 100k DOFs only with
      ``--line-shaft-100k``: its 10-mode solve takes minutes, 2 500 modes in 98–105 Hz);
2. Campbell diagram, 20 speeds 0…1000 rad/s, 6 modes, of a 50-element rotor (1.5 m × Ø50 mm,
   two discs, anisotropic cross-coupled damped bearings) in ours and in ROSS, same rotor, same
   process, and the ratio; the lowest frequencies of both at the top speed are printed as a
   check that the two runs compute the same thing;
3. the same rotor meshed with 500 elements: our Campbell, and ROSS's time for ONE modal at one
   speed (one Campbell step; ROSS's 20-speed Campbell of this rotor took ~6 min in earlier
   runs, so it is estimated as 20 × one step and marked as such). That modal runs in a forked
   child process (warm ROSS inherited) and is stopped after ``--ross-timeout`` (180 s).

4. large models (``--large-only`` runs only this part, ``--no-old`` skips its baselines):
   ``modal(10, sparse=True)`` of the engine-like model of benchmarks/render.py (two spools
   and a casing, 6 DOFs per node, ~10k DOFs, imported from there) and of the Campbell rotor
   with 1 200 elements, isotropic bearings and ``modal_damping`` (4 804 DOFs, C_modal dense
   over them), plus that model's union-pattern merge and LU alone. Each is also run with the
   code as it was before 2026-12-13 (old functions monkeypatched back in this process) and
   the ratio printed, with the largest difference of the eigenvalues as a check.
5. the dense/sparse crossover (``--crossover-only`` runs only this part): modal (1, 6, 10, 20,
   40 modes) and Campbell (6 modes) of the Campbell rotor at 44 … 204 DOFs with each solver
   forced, CPU time, the largest size where dense wins printed beside the default switch
   (windmill_fe.linear.eigensolver: modal 25 √n_modes DOFs, Campbell 40 DOFs, set from this).

Timings: wall clock (time.perf_counter), best of ``--repeat`` runs for ours (default 3; a run
over 5 s is not repeated), best of 2 for ROSS's 50-element runs, one run for ROSS's
500-element modal. ROSS caches ``run_modal`` per rotor instance (``methodtools.lru_cache``),
so every timed ROSS run gets a freshly built rotor (construction not timed). Both codes are warmed up first (ROSS's first
modal compiles numba kernels, ~5-9 s; our first calls import SciPy's sparse solvers), so no
one-off start-up cost is counted. The load average is printed before and after: on a shared
machine, other processes inflate dense-LAPACK times (ROSS) the most.
"""
from __future__ import annotations

import argparse
import contextlib
import os
import platform
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from windmill_fe import assemble, load_model
from windmill_fe import linear
from windmill_fe.system.linalg import one_blas_thread

# ROSS's steel (ross.materials.steel): E, G_s given; Poisson = E / (2 G_s) - 1
STEEL = {"E": 2.11e11, "G": 8.12e10, "rho": 7810.0}
STEEL["nu"] = STEEL["E"] / (2 * STEEL["G"]) - 1

CAMPBELL_SPEEDS = np.linspace(0.0, 1000.0, 20)  # rad/s
CAMPBELL_MODES = 6

# the Campbell rotor: 1.5 m × Ø50 mm; discs at 0.45 m and 1.05 m; bearings at both ends
ROTOR_LENGTH = 1.5
ROTOR_OD = 0.05
DISCS = [(0.45, 15.0, 0.12, 0.07), (1.05, 25.0, 0.25, 0.14)]  # x [m], m [kg], Ip, Id [kg m²]
# ROSS names (its x, y = our y, z): kxx -> kyy, kyy -> kzz, kxy -> kyz, kyx -> kzy
BEARING = {"kxx": 1.5e7, "kyy": 1.0e7, "kxy": 5e5, "kyx": -5e5,
           "cxx": 3000.0, "cyy": 2500.0, "cxy": 100.0, "cyx": -80.0}
_OURS = {"xx": "yy", "yy": "zz", "xy": "yz", "yx": "zy"}


def _material_yaml():
    return ("materials:\n  steel: {E: %r, G: %r, nu: %r, rho: %r}\n"
            % (STEEL["E"], STEEL["G"], STEEL["nu"], STEEL["rho"]))


def _constraint_yaml(n_nodes):
    return ("constraints:\n  - {nodes: [" + ", ".join(str(i) for i in range(n_nodes))
            + "], dofs: [ux, rx]}\n")


def line_shaft_yaml(n_spans, el_per_span=20, span=1.0):
    """Multi-span line shaft: n_spans × el_per_span elements, bearing at every span end."""
    n_el = n_spans * el_per_span
    n_nodes = n_el + 1
    bearing_nodes = list(range(0, n_nodes, el_per_span))
    s = [f"name: line_shaft_{n_spans}\n", "spools:\n  rotor: {speed_ratio: 1.0}\n",
         _material_yaml(),
         "nodes:\n  - line: {first_id: 0, count: %d, start: [0, 0, 0], end: [%r, 0, 0]}\n"
         % (n_nodes, n_spans * span),
         "elements:\n",
         "  - {type: timoshenko_beam, chain: {first: 0, last: %d}, material: steel, "
         "outer_diameter: 0.05, spool: rotor}\n" % (n_nodes - 1)]
    s += ["  - {type: bearing, nodes: [%d], k: 1.0e7, c: 500.0}\n" % n for n in bearing_nodes]
    s.append(_constraint_yaml(n_nodes))
    return "".join(s)


def campbell_rotor_nodes(n_el):
    x = np.linspace(0.0, ROTOR_LENGTH, n_el + 1)
    disc_nodes = [int(round(xd / ROTOR_LENGTH * n_el)) for xd, *_ in DISCS]
    for (xd, *_), n in zip(DISCS, disc_nodes):
        assert abs(x[n] - xd) < 1e-12, "disc positions must fall on nodes"
    return x, disc_nodes


def campbell_rotor_yaml(n_el):
    """The Campbell rotor (1.5 m × Ø50 mm, two discs, two bearings) with ``n_el`` elements."""
    x, disc_nodes = campbell_rotor_nodes(n_el)
    s = [f"name: campbell_rotor_{n_el}\n", "spools:\n  rotor: {speed_ratio: 1.0}\n",
         _material_yaml(),
         "nodes:\n  - line: {first_id: 0, count: %d, start: [0, 0, 0], end: [%r, 0, 0]}\n"
         % (n_el + 1, ROTOR_LENGTH),
         "elements:\n",
         "  - {type: timoshenko_beam, chain: {first: 0, last: %d}, material: steel, "
         "outer_diameter: %r, spool: rotor}\n" % (n_el, ROTOR_OD)]
    for n, (_, m, ip, id_) in zip(disc_nodes, DISCS):
        s.append("  - {type: disc, node: %d, mass: %r, Ip: %r, Id: %r, spool: rotor}\n"
                 % (n, m, ip, id_))
    coefs = ", ".join(f"{k[0]}{_OURS[k[1:]]}: {v!r}" for k, v in BEARING.items())
    for n in (0, n_el):
        s.append("  - {type: bearing, nodes: [%d], %s}\n" % (n, coefs))
    s.append(_constraint_yaml(n_el + 1))
    return "".join(s)


def campbell_rotor_ross(rs, n_el):
    x, disc_nodes = campbell_rotor_nodes(n_el)
    L = ROTOR_LENGTH / n_el
    shaft = [rs.ShaftElement(L, idl=0.0, odl=ROTOR_OD, material=rs.materials.steel,
                             shear_effects=True, rotary_inertia=True, gyroscopic=True)
             for _ in range(n_el)]
    discs = [rs.DiskElement(n, m=m, Ip=ip, Id=id_) for n, (_, m, ip, id_) in
             zip(disc_nodes, DISCS)]
    bearings = [rs.BearingElement(n, **BEARING) for n in (0, n_el)]
    return rs.Rotor(shaft, discs, bearings)


# ------------------------------------------------------------------------- timing helpers

def best_of(fn, repeat, single_above=5.0):
    """(best wall time of ``repeat`` runs, last result); a run longer than ``single_above``
    seconds is not repeated."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        if best > single_above:
            break
    return best, out


def load_yaml_text(text, tmp, name):
    path = Path(tmp) / f"{name}.yaml"
    path.write_text(text)
    return path


@contextlib.contextmanager
def quiet_fd():
    """Silence C-level stdout/stderr (CoolProp's REFPROP banner on `import ross`)."""
    sys.stdout.flush(), sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1), os.dup2(null, 2)
        yield
    finally:
        sys.stdout.flush(), sys.stderr.flush()
        os.dup2(saved[0], 1), os.dup2(saved[1], 2)
        os.close(null), os.close(saved[0]), os.close(saved[1])


def import_ross():
    t0 = time.perf_counter()
    try:
        with quiet_fd(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import ross as rs
    except Exception as exc:
        print(f"ROSS not importable ({type(exc).__name__}: {exc}); ROSS columns skipped")
        return None, 0.0
    return rs, time.perf_counter() - t0


def fmt_t(t):
    if t is None:
        return "—"
    return f"{t * 1e3:.1f} ms" if t < 1 else f"{t:.2f} s"


def load_avg():
    try:
        return "load average %.2f %.2f %.2f" % os.getloadavg()
    except OSError:
        return "load average n/a"


def campbell_frequencies_hz(camp):
    """(n_speeds, n_modes) damped frequencies [Hz] of our Campbell result."""
    for attr in ("frequency_hz", "frequencies_hz", "frequency"):
        if hasattr(camp, attr):
            return np.asarray(getattr(camp, attr))
    raise AttributeError("Campbell result without frequencies")


def _ross_500_child(conn):
    rotor = campbell_rotor_ross(_ROSS, 500)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        rotor.run_modal(CAMPBELL_SPEEDS[-1], num_modes=2 * (CAMPBELL_MODES + 2))
        conn.send((time.perf_counter() - t0, rotor.ndof))
    conn.close()


_ROSS = None


def ross_modal_500(rs, timeout):
    """Time one ROSS modal of the 500-element rotor in a forked child (which inherits the
    warm, numba-compiled ROSS of this process), stopping it after ``timeout`` seconds.
    Returns (seconds or None, ndof)."""
    import multiprocessing as mp

    global _ROSS
    _ROSS = rs
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_ross_500_child, args=(child,), daemon=True)
    proc.start()
    child.close()
    out = (None, None)
    if parent.poll(timeout):
        out = parent.recv()
    proc.join(5.0)
    if proc.is_alive():
        proc.terminate()  # our own child, by its handle
        proc.join()
    return out


# ------------------------------------------------------------------------- 4. large models

def modal_damped_rotor_yaml(n_el, zeta=0.01, modes=4):
    """The Campbell rotor with isotropic bearings (k = 1e7 N/m, c = 2000 N s/m) and
    ``modal_damping`` ζ on its lowest ``modes`` clusters: C_modal is dense over the DOFs.
    (Isotropic: the cross-coupled bearings make K non-symmetric, and assembly's subspace
    iteration for the undamped modes then stalls at a residual ~1e-8 above 2 000 DOFs.)"""
    text = campbell_rotor_yaml(n_el)
    lines = [ln.split("],")[0] + "], k: 1.0e7, c: 2000.0}" if "type: bearing" in ln else ln
             for ln in text.splitlines()]
    return ("\n".join(lines) + "\n"
            + f"modal_damping:\n  default: {zeta!r}\n  modes: {modes}\n")


def _old_pattern_init(self, mats, n):
    """The union-pattern merge before 2026-12-13 (np.unique of coordinate keys), kept here
    as the baseline of part 4."""
    import scipy.sparse as sp
    self.n = n
    keys, parts = [], {}
    for name, A in mats.items():
        A = sp.coo_matrix(A)
        A.sum_duplicates()
        k = A.col.astype(np.int64) * n + A.row
        parts[name] = (k, A.data)
        keys.append(k)
    union = np.unique(np.concatenate(keys)) if keys else np.zeros(0, np.int64)
    union = np.union1d(union, np.arange(n, dtype=np.int64) * (n + 1))
    self.indices = (union % n).astype(np.int32)
    cols = union // n
    self.indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=n))]).astype(
        np.int32)
    self.data = {}
    for name, (k, v) in parts.items():
        d = np.zeros(len(union), dtype=v.dtype if v.size else float)
        d[np.searchsorted(union, k)] = v
        self.data[name] = d


def _old_subsystem_init(self, system, idx):
    """linear.SubSystem before 2026-12-13: ``system.dofs`` (a property building the whole
    list) evaluated once per kept DOF."""
    self.parent, self.idx = system, np.asarray(idx)
    self.n = len(idx)
    self.dofs = [system.dofs[i] for i in idx]
    self.speed_dependent = system.speed_dependent
    self.model = None


@contextlib.contextmanager
def old_paths(pattern=False, dense_lu=False, subsystem=False):
    """Run the code as it was before 2026-12-13 (monkeypatched, restored on exit)."""
    from windmill_fe.system import linalg as eigensolvers
    saved = (eigensolvers.Pattern.__init__, eigensolvers.lu.DENSE_LU_MIN_DOFS,
             linear.SubSystem.__init__)
    try:
        if pattern:
            eigensolvers.Pattern.__init__ = _old_pattern_init
        if dense_lu:
            eigensolvers.lu.DENSE_LU_MIN_DOFS = 10 ** 12  # never: SuperLU everywhere
        if subsystem:
            linear.SubSystem.__init__ = _old_subsystem_init
        yield
    finally:
        (eigensolvers.Pattern.__init__, eigensolvers.lu.DENSE_LU_MIN_DOFS,
         linear.SubSystem.__init__) = saved


def large_models(tmp, repeat, run_old):
    """Part 4: the engine-like 10k-DOF model and a 4 804-DOF rotor with modal damping."""
    from windmill_fe.system import linalg as eigensolvers
    sys.path.insert(0, str(Path(__file__).parent))
    from render import engine_like_yaml

    print("\n4. Large models, modal(10, sparse=True) at 0 rad/s, new code vs the code before "
          "2026-12-13 (monkeypatched back) in this process")
    eng = assemble(load_model(load_yaml_text(engine_like_yaml(), tmp, "engine")))
    t_new, m_new = best_of(lambda: linear.modal(eng, 0.0, 10, sparse=True), repeat)
    line = (f"   engine-like (benchmarks/render.py), {eng.n} DOFs, 6 DOF/node, "
            f"{len(linear.EigenSolver(eng, sparse=True).components())} uncoupled parts: "
            f"{fmt_t(t_new)}")
    if run_old:
        with old_paths(subsystem=True):
            t_old, m_old = best_of(lambda: linear.modal(eng, 0.0, 10, sparse=True), 1)
        same = np.max(np.abs(m_new.eigenvalues / m_old.eigenvalues - 1))
        line += f"; old {fmt_t(t_old)}; ratio {t_old / t_new:.0f}× (max rel. diff λ {same:.1e})"
    print(line)
    f = np.asarray(m_new.frequency_hz)
    print(f"      modes {f[0]:.2f} … {f[-1]:.2f} Hz (the old code's time: _SubSystem building "
          "the whole DOF list once per DOF, O(n²), not the eigen-solver)")

    text = modal_damped_rotor_yaml(1200)
    model = load_model(load_yaml_text(text, tmp, "modal_damped"))
    t_asm, md = best_of(lambda: assemble(model), 1)
    M, C, K, G = md.matrices_at(0.0)
    print(f"   rotor with modal damping: {md.n} DOFs, nnz(C) = {C.nnz} "
          f"({C.nnz / md.n ** 2:.0%} of n²); assembly {fmt_t(t_asm)}")
    mats = {"M": M, "C": C, "K": K, "G": G}
    t_pat, pat = best_of(lambda: eigensolvers.Pattern(mats, md.n), repeat)
    row = f"      union pattern merge: {fmt_t(t_pat)}"
    if run_old:
        with old_paths(pattern=True):
            t_pat_old, pat_old = best_of(lambda: eigensolvers.Pattern(mats, md.n), 1)
        ok = all(np.array_equal(pat.data[k], pat_old.data[k]) for k in mats) and \
            np.array_equal(pat.indices, pat_old.indices)
        row += (f"; old (np.unique) {fmt_t(t_pat_old)}; ratio {t_pat_old / t_pat:.0f}×"
                f" ({'identical' if ok else 'DIFFERENT'} pattern and values)")
    print(row)
    sigma = -1.0
    data = pat.data["K"] + sigma * pat.data["C"] + sigma ** 2 * pat.data["M"]
    with eigensolvers.one_blas_thread():
        t_lu, lu = best_of(lambda: eigensolvers.factor_general(pat, data, "bench"), repeat)
        b = np.ones(md.n)
        t_sol, _ = best_of(lambda: [lu.solve(b) for _ in range(10)], repeat)
        row = (f"      LU of K + σD + σ²M: dense LAPACK {fmt_t(t_lu)}, solve "
               f"{fmt_t(t_sol / 10)}")
        if run_old:
            t_slu, slu = best_of(lambda: _superlu(pat.csc(data)), 1)
            t_ssol, _ = best_of(lambda: [slu.solve(b) for _ in range(10)], 1)
            row += (f"; SuperLU {fmt_t(t_slu)}, solve {fmt_t(t_ssol / 10)}; ratios "
                    f"{t_slu / t_lu:.1f}×, {t_ssol / t_sol:.1f}×")
    print(row)
    t_md, mm = best_of(lambda: linear.modal(md, 0.0, 10, sparse=True), 1)
    row = f"      modal(10): {fmt_t(t_md)}"
    if run_old:
        with old_paths(pattern=True, dense_lu=True):
            t_md_old, mm_old = best_of(lambda: linear.modal(md, 0.0, 10, sparse=True), 1)
        diff = np.max(np.abs(mm.eigenvalues - mm_old.eigenvalues) / np.abs(mm_old.eigenvalues))
        row += (f"; old {fmt_t(t_md_old)}; ratio {t_md_old / t_md:.1f}× (max rel. diff λ "
                f"{diff:.1e})")
    print(row)
    z = -mm.eigenvalues.real / np.abs(mm.eigenvalues)
    print(f"      check: ζ of the 4 damped pairs {np.array2string(z[:8:2], precision=6)} "
          "(bearing damping adds to the modal 0.01)")


def _superlu(A):
    """SuperLU with the options of eigensolvers.splu_factor (the old path for mostly full A)."""
    import scipy.sparse.linalg as spla
    return spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1,
                     options={"SymmetricMode": True})


# ------------------------------------------------------------------------- main

CROSSOVER_ELEMENTS = (10, 20, 30, 40, 50)  # the Campbell rotor: 44, 84, 124, 164, 204 DOFs
CROSSOVER_MODES = (1, 6, 10, 20, 40)


def cpu_best(fn, repeat):
    """Smallest CPU time (time.process_time) of ``repeat`` calls: the load of a shared machine
    inflates it less than the wall clock."""
    best = np.inf
    for _ in range(repeat):
        t = time.process_time()
        fn()
        best = min(best, time.process_time() - t)
    return best


def crossover(tmp, repeat):
    """The dense/sparse crossover of modal (per number of modes) and Campbell (6 modes): both
    solvers forced on the Campbell rotor at 44 … 204 DOFs, CPU time, one BLAS thread (as the
    solvers run), printed beside the defaults of windmill_fe.linear.eigensolver."""
    from windmill_fe.linear import eigensolver
    systems = [assemble(load_model(load_yaml_text(campbell_rotor_yaml(n), tmp, f"x{n}")))
               for n in CROSSOVER_ELEMENTS]
    from windmill_fe.system.linalg import compiled
    saved, compiled.USE_COMPILED = compiled.USE_COMPILED, True  # the defaults' measurement
    print(f"\n5. Dense/sparse crossover (CPU time, best of {repeat}, compiled kernels on; "
          "defaults: modal dense up to "
          f"{eigensolver.MODAL_DENSE_DOFS_PER_SQRT_MODE:g} √n_modes DOFs, Campbell up to "
          f"{eigensolver.CAMPBELL_DENSE_MAX_DOFS} DOFs)")
    print(f"   {'analysis':<22}" + "".join(f"{f'{s.n} DOFs':>17}" for s in systems)
          + "   crossover")

    def row(label, dense, sparse, default_max):
        td = [cpu_best(lambda: dense(s), repeat) for s in systems]
        ts = [cpu_best(lambda: sparse(s), repeat) for s in systems]
        cells = "".join(f"{fmt_t(a) + ' / ' + fmt_t(b):>17}" for a, b in zip(td, ts))
        dense_wins = [s.n for s, a, b in zip(systems, td, ts) if a <= b]
        print(f"   {label:<22}{cells}   dense wins up to {max(dense_wins, default=0)} DOFs "
              f"(default {default_max})")

    with one_blas_thread():
        for m in CROSSOVER_MODES:
            row(f"modal, {m} modes", lambda s: linear.modal(s, 1000.0, m, sparse=False),
                lambda s: linear.modal(s, 1000.0, m, sparse=True), eigensolver.modal_dense_max(m))
        row(f"Campbell, {CAMPBELL_MODES} modes",
            lambda s: linear.campbell(s, CAMPBELL_SPEEDS, CAMPBELL_MODES, (1.0,), sparse=False),
            lambda s: linear.campbell(s, CAMPBELL_SPEEDS, CAMPBELL_MODES, (1.0,), sparse=True),
            eigensolver.CAMPBELL_DENSE_MAX_DOFS)
    compiled.USE_COMPILED = saved
    print("   (cells: dense / sparse)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--skip-ross", action="store_true", help="ours only")
    ap.add_argument("--skip-ross-500", action="store_true",
                    help="no ROSS modal on the 500-element rotor")
    ap.add_argument("--quick", action="store_true", help="1k and 10k DOF only, 1 repeat")
    ap.add_argument("--repeat", type=int, default=3, help="repeats of our timings (best of)")
    ap.add_argument("--ross-timeout", type=float, default=180.0,
                    help="stop ROSS's 500-element modal after this many seconds [180]")
    ap.add_argument("--line-shaft-100k", action="store_true",
                    help="also the 100k-DOF line shaft (clustered spectrum: minutes)")
    ap.add_argument("--large-only", action="store_true",
                    help="only part 4 (10k-DOF engine-like model, 4 804-DOF modal damping)")
    ap.add_argument("--no-old", action="store_true",
                    help="part 4 without the old-code baselines (they take ~2 min)")
    ap.add_argument("--crossover-only", action="store_true",
                    help="only part 5 (the dense/sparse crossover of modal and Campbell)")
    ap.add_argument("--blas-threads", type=int, default=None,
                    help="limit BLAS/OpenMP threads (threadpoolctl) for both codes")
    args = ap.parse_args(argv)
    repeat = 1 if args.quick else args.repeat
    if args.blas_threads:
        from threadpoolctl import threadpool_limits
        threadpool_limits(args.blas_threads)

    print(f"windmill_fe linear benchmark — {time.strftime('%Y-%m-%d %H:%M')} — "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, NumPy {np.__version__}, "
          f"BLAS threads {args.blas_threads or 'default'}; {load_avg()}")

    if args.crossover_only:
        with tempfile.TemporaryDirectory() as tmp:
            crossover(tmp, max(repeat, 3))
        print(f"({load_avg()})")
        return 0

    if args.large_only:
        with tempfile.TemporaryDirectory() as tmp:
            sys0 = assemble(load_model(load_yaml_text(line_shaft_yaml(2), tmp, "warm")))
            linear.modal(sys0, 0.0, 10)  # warm-up
            large_models(tmp, repeat, not args.no_old)
        print(f"({load_avg()})")
        return 0

    rs, t_import = (None, 0.0) if args.skip_ross else import_ross()
    # ROSS's results module divides 0/0 for modes without lateral, axial or torsional content
    warnings.filterwarnings("ignore", category=RuntimeWarning, module=r"ross(\.|$)")
    if rs is not None:
        print(f"ROSS {rs.__version__} imported in {t_import:.1f} s")

    with tempfile.TemporaryDirectory() as tmp:
        # warm-up (imports of sparse solvers, first-call overheads) on a tiny model
        sys0 = assemble(load_model(load_yaml_text(line_shaft_yaml(2), tmp, "warm")))
        linear.modal(sys0, 0.0, 10)
        linear.campbell(sys0, [0.0, 100.0], 4, (1.0,))

        # ---- 1. scaling ------------------------------------------------------------------
        targets = (1_000, 10_000) if args.quick else (1_000, 10_000, 100_000)
        print("\n1. Scaling (lateral models, 4 DOF/node; load = YAML → Model, assemble = "
              "Model → sparse system, modal = 10 lowest modes at 0 rad/s)")
        print(f"   {'model':<11} {'DOFs':>7} {'nnz(K)':>8} {'load YAML':>10} {'assemble':>10} "
              f"{'modal(10)':>10}  modes [Hz]")
        t_asm_100k = None
        for family in ("rotor", "line shaft"):
            for target in targets:
                if family == "line shaft" and target == 100_000 and not args.line_shaft_100k:
                    print(f"   {family:<11} {'100k':>7}  skipped (clustered spectrum, minutes; "
                          "--line-shaft-100k)")
                    continue
                if family == "rotor":
                    text = campbell_rotor_yaml(int(round(target / 4 / 10)) * 10)
                else:
                    text = line_shaft_yaml(max(1, int(round(target / 4 / 20))))
                path = load_yaml_text(text, tmp, f"scale_{target}")
                t_load, model = best_of(lambda: load_model(path), repeat)
                t_asm, system = best_of(lambda: assemble(model), repeat)
                t_mod, modes = best_of(lambda: linear.modal(system, 0.0, 10), repeat)
                f = np.asarray(modes.frequency_hz)
                print(f"   {family:<11} {system.n:>7} {system.K.nnz:>8} {fmt_t(t_load):>10} "
                      f"{fmt_t(t_asm):>10} {fmt_t(t_mod):>10}  {f[0]:.2f} … {f[-1]:.2f}")
                if target == 100_000:
                    t_asm_100k = max(t_asm, t_asm_100k or 0.0)
        if t_asm_100k is not None:
            ok = "meets" if t_asm_100k < 5.0 else "MISSES"
            print(f"   100k-DOF assembly ≤ {fmt_t(t_asm_100k)}: {ok} the < 5 s target")

        # ---- 2. 50-element Campbell ------------------------------------------------------
        print(f"\n2. Campbell, 50-element rotor, {len(CAMPBELL_SPEEDS)} speeds "
              f"0…{CAMPBELL_SPEEDS[-1]:g} rad/s, {CAMPBELL_MODES} modes")
        sys50 = assemble(load_model(load_yaml_text(campbell_rotor_yaml(50), tmp, "r50")))
        t_m50, _ = best_of(lambda: linear.modal(sys50, CAMPBELL_SPEEDS[-1], CAMPBELL_MODES),
                           repeat)
        t_c50, camp50 = best_of(lambda: linear.campbell(sys50, CAMPBELL_SPEEDS, CAMPBELL_MODES,
                                                        (1.0,)), repeat)
        t_m50s, _ = best_of(lambda: linear.modal(sys50, CAMPBELL_SPEEDS[-1], CAMPBELL_MODES,
                                                 sparse=True), repeat)
        t_c50r, _ = best_of(lambda: linear.campbell(sys50, CAMPBELL_SPEEDS, CAMPBELL_MODES,
                                                    (1.0,), refine=0), repeat)
        print(f"   ours: {sys50.n} DOFs, modal {fmt_t(t_m50)} (default solver; sparse=True: "
              f"{fmt_t(t_m50s)}), Campbell {fmt_t(t_c50)} with critical speeds refined "
              f"({fmt_t(t_c50r)} with refine=0, as ROSS: no critical speeds)")
        t_rc50 = t_rm50 = None
        if rs is not None:
            with quiet_fd():  # warm-up: numba compilation, first-call imports
                rs.rotor_assembly.rotor_example().run_modal(0.0)
                campbell_rotor_ross(rs, 10).run_campbell(CAMPBELL_SPEEDS[:3], frequencies=4)
            # run_modal is cached per rotor instance: a fresh rotor for every timed run
            t_rm50 = t_rc50 = np.inf
            for _ in range(2):
                r50 = campbell_rotor_ross(rs, 50)
                t0 = time.perf_counter()
                r50.run_modal(CAMPBELL_SPEEDS[-1], num_modes=2 * (CAMPBELL_MODES + 2))
                t_rm50 = min(t_rm50, time.perf_counter() - t0)
                r50 = campbell_rotor_ross(rs, 50)
                t0 = time.perf_counter()
                rc = r50.run_campbell(CAMPBELL_SPEEDS, frequencies=CAMPBELL_MODES)
                t_rc50 = min(t_rc50, time.perf_counter() - t0)
            print(f"   ROSS: {r50.ndof} DOFs, modal {fmt_t(t_rm50)}, Campbell {fmt_t(t_rc50)}")
            print(f"   ratio ROSS/ours: modal {t_rm50 / t_m50:.0f}×, Campbell "
                  f"{t_rc50 / t_c50:.0f}× (issue 17 target ≥ 50×; interleaved side by side: "
                  "benchmarks/peers.py)")
            # check: the same modes (lowest four at the top speed, sorted)
            f_ours = np.sort(campbell_frequencies_hz(camp50)[-1])[:4]
            f_ross = np.sort(np.asarray(rc.wd)[-1])[:4] / (2 * np.pi)
            print(f"   check @ {CAMPBELL_SPEEDS[-1]:g} rad/s: ours "
                  f"{np.array2string(f_ours, precision=3)} Hz, ROSS "
                  f"{np.array2string(f_ross, precision=3)} Hz, max rel. diff "
                  f"{np.max(np.abs(f_ours / f_ross - 1)):.1e}")

        # ---- 3. 500-element rotor --------------------------------------------------------
        print(f"\n3. The same rotor with 500 elements")
        sys500 = assemble(load_model(load_yaml_text(campbell_rotor_yaml(500), tmp, "r500")))
        t_m500, _ = best_of(lambda: linear.modal(sys500, CAMPBELL_SPEEDS[-1], CAMPBELL_MODES),
                            repeat)
        t_c500, camp500 = best_of(lambda: linear.campbell(sys500, CAMPBELL_SPEEDS,
                                                          CAMPBELL_MODES, (1.0,)), repeat)
        ok = "meets" if t_c500 < 2.0 else "MISSES"
        print(f"   ours: {sys500.n} DOFs, modal {fmt_t(t_m500)}, Campbell {fmt_t(t_c500)} "
              f"({ok} the < 2 s target)")
        f50 = np.sort(campbell_frequencies_hz(camp50)[-1])[:4]
        f500 = np.sort(campbell_frequencies_hz(camp500)[-1])[:4]
        print(f"   mesh check @ {CAMPBELL_SPEEDS[-1]:g} rad/s: 50 el "
              f"{np.array2string(f50, precision=3)} Hz, 500 el "
              f"{np.array2string(f500, precision=3)} Hz")
        t_rm500 = None
        if rs is not None and not args.skip_ross_500:
            t_rm500, ndof = ross_modal_500(rs, args.ross_timeout)
            if t_rm500 is None:
                print(f"   ROSS: one modal of the 500-element rotor did not finish in "
                      f"{args.ross_timeout:g} s: stopped, skipped")
            else:
                print(f"   ROSS: {ndof} DOFs, one modal (one Campbell step) "
                      f"{fmt_t(t_rm500)}; ratio to our modal {t_rm500 / t_m500:.0f}×; ROSS "
                      f"Campbell estimated 20 × {fmt_t(t_rm500)} = {fmt_t(20 * t_rm500)}, "
                      f"{20 * t_rm500 / t_c500:.0f}× our Campbell")
        elif rs is not None:
            print("   ROSS: skipped (--skip-ross-500)")

        large_models(tmp, repeat, not args.no_old)
        crossover(tmp, max(repeat, 3))

    print(f"\nSummary ({load_avg()})")
    print(f"   {'case':<28} {'ours':>10} {'ROSS':>10} {'ratio':>8}")
    print(f"   {'Campbell 50 el (20 speeds)':<28} {fmt_t(t_c50):>10} {fmt_t(t_rc50):>10} "
          f"{(f'{t_rc50 / t_c50:.0f}×' if t_rc50 else '—'):>8}")
    print(f"   {'modal 50 el (1 speed)':<28} {fmt_t(t_m50):>10} {fmt_t(t_rm50):>10} "
          f"{(f'{t_rm50 / t_m50:.0f}×' if t_rm50 else '—'):>8}")
    print(f"   {'modal 500 el (1 speed)':<28} {fmt_t(t_m500):>10} {fmt_t(t_rm500):>10} "
          f"{(f'{t_rm500 / t_m500:.0f}×' if t_rm500 else '—'):>8}")
    print(f"   {'Campbell 500 el (20 speeds)':<28} {fmt_t(t_c500):>10} "
          f"{(fmt_t(20 * t_rm500) + '*' if t_rm500 else '—'):>10} "
          f"{(f'{20 * t_rm500 / t_c500:.0f}×*' if t_rm500 else '—'):>8}")
    if t_rm500:
        print("   * estimated as 20 × one ROSS modal")
    return 0


if __name__ == "__main__":
    sys.exit(main())
