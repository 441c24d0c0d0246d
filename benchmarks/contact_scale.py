"""Engine-scale blade/casing contact (issue 18): one problem family whose number of contact DOFs
grows — the shipped bladed_disc_casing (shaft, bearings, disc with one blade missing, flexible
casing ring on four stiff and many soft mounts, blade_casing_contact, unbalance) generated with
B blades in a casing of C nodes (12/16, 24/32, 48/64, 96/128) — at H = 5 and H = 10. Not a test:
it prints.

Per model and H, at 150 rad/s, from the linear response (Newton, then the Newton homotopy when
it fails, as ``HarmonicBalance.solve``):
  the path of the Newton step (``dense``: LU of the condensed Jacobian; ``sparse``: the
  bordered uncondensed form of solvers/hbm_sparse.py, chosen by ``sparse_pays``), unknowns,
  nnz of the dense condensed Jacobian or of the bordered sparse matrix, time of one residual +
  Jacobian, of one linear solve (sparse: split + assembly + SuperLU + solve), of the point
  (Newton + homotopy: iterations, homotopy steps "contact +
  arclength"), wall clock and CPU time of this process, of the stability
  check (``hill_stability(method='auto')``: the Craig–Bampton monodromy route for these
  models), its method and critical multiplier.
Then the branch time over 140 → 160 rad/s with stability at every point (the CLI's
``windmill continue bladed_disc_casing --from 140 --to 160``) for the shipped model.
``--old`` adds the previous code in the same run on the smallest sizes: the homotopy with the RMS
arclength scale and Hill on the Craig–Bampton basis (30 modes, adaptive H = 3/5/6) — the path
``hill_stability(method='craig_bampton')`` keeps callable.
``--dense 24 48`` (default) also runs those blade counts with today's dense step and today's
reduced monodromy (the code of the session's start: ``dense_step``, ``_old_monodromy``),
interleaved with the new path in the same process (best of two each; the two points and their
critical multipliers are compared first). ``--stability-today 24 48 96`` (default) runs the
stability check of those points also with today's whole-period route (the Jacobians of the
whole period in one linearization: the route before the streamed one), interleaved, 3 repeats
each: CPU / wall min and median, the critical multipliers compared, and the exponents with
either. ``--stability-dense 24 48 96`` (default) the same against the dense streamed
samples (``dense_stream``: the route before the compact one, COMPACT_STREAM off).
``--stability-expm 24 48 96`` (default) does the same against the expm step
propagator (``expm_steps``: scipy's expm on every contact step, the reference; the default
'auto' takes the scaled Padé (3,3) from 256 states on). ``--verify`` compares Hill
(Craig–Bampton, the same modes) with the reduced monodromy on three points of the shipped
model's branch (critical multipliers).

    python benchmarks/contact_scale.py                 # family at H = 5 and 10, the branch
    python benchmarks/contact_scale.py --sizes 12 24   # a subset (blade counts)
    python benchmarks/contact_scale.py --old --verify  # with the old-code baseline / Hill check

The cost exponents per point (HBM solve; solve + stability; the stability check alone) are
fitted on log(CPU time) against log(n_contact DOFs) over the sizes run among 24, 48, 96 blades
and printed, with the exponent of the check's arithmetic floor: the contact steps K_c of the
reduced monodromy (counted through its step propagators) times 2 N³ flops, the one dense
N × N × N product that multiplies each step's map into the N-state monodromy. Each point is
the minimum of ``--repeat`` runs, after an uncounted warm-up on 12 blades (kernels compiled,
caches filled: the first point of a process pays for them). Timings: wall clock and CPU time
of this process (BLAS on one thread: the CPU time is the steadier figure on a shared machine;
the load is printed).
"""
from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SIZES = {12: 16, 24: 32, 48: 64, 96: 128}


def bladed_model_text(blades: int, casing_nodes: int) -> str:
    """bladed_disc_casing.yaml with ``blades`` blade slots (blade 7 missing) and a casing of
    ``casing_nodes`` nodes (stiff mounts at the four quarter nodes, soft ones elsewhere)."""
    src = (ROOT / "models" / "bladed_disc_casing.yaml").read_text()
    head, rest = src.split("  # casing ring, node circle", 1)
    r = 0.2505
    a = 2 * np.pi * np.arange(casing_nodes) / casing_nodes
    ids = list(range(1001, 1001 + casing_nodes))
    nodes = "".join(f"  - {{id: {i}, x: 0.5, y: {r * math.cos(t):.12f}, "
                    f"z: {r * math.sin(t):.12f}}}\n" for i, t in zip(ids, a))
    body = rest.split("elements:", 1)[1]
    shaft = body.split("  - type: timoshenko_beam\n    name: casing_ring", 1)[0]
    q = casing_nodes // 4
    mounts = "".join(
        f"  - {{type: bearing, nodes: [{i}], k: {'5.0e6' if k % q == 0 else '1.0e4'}, "
        f"c: {'500.0' if k % q == 0 else '5.0'}}}\n" for k, i in enumerate(ids))
    idl = ", ".join(map(str, ids))
    text = (head + nodes + "\nelements:" + shaft +
            "  - type: timoshenko_beam\n    name: casing_ring\n"
            f"    chain: [{idl}, {ids[0]}]\n    material: steel\n    width: 0.020\n"
            "    height: 0.008\n    orientation: [1.0, 0.0, 0.0]\n" + mounts +
            "  - type: blade_casing_contact\n    name: blade_rub\n    spool: rotor\n"
            f"    disc_node: 6\n    blades: {blades}\n    missing: [7]\n"
            "    hub_radius: 0.150\n    blade_length: 0.100\n"
            f"    casing: [{idl}]\n    interpolation: linear\n    law: linear\n"
            "    k_c: 1.0e7\n    k_blade: 5.0e7\n    mu: 0.15\n\n"
            "constraints:\n  - {nodes: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11], dofs: [ux, rx]}\n"
            f"  - {{nodes: [{idl}], dofs: [ux, ry, rz]}}\n\n"
            "excitation:\n  unbalance:\n    - {node: 6, spool: rotor, me: 0.04, phase: 105 deg}"
            "\n\noutputs:\n  disc: {node: 6}\n" f"  casing_top: {{node: {ids[0]}}}\n")
    return text


def formulation(blades=None, casing_nodes=None, H=5, speed=150.0):
    import windmill_fe as wf
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.solvers.hbm import HarmonicBalance
    model = (wf.load_model("bladed_disc_casing") if blades is None
             else wf.load_model(text=bladed_model_text(blades, casing_nodes)))
    return HarmonicBalance(NonlinearProblem(wf.assemble(model), speed=speed), harmonics=H)


def best(fn, repeat=3):
    out = None
    t = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        t = min(t, time.perf_counter() - t0)
    return t, out


def _old_aft_jacobian(self, Ju, Jv, w):
    """The previous AFT Jacobian assembly: FFT + Toeplitz/Hankel gather per Jacobian."""
    nl, nb = self.n_nl, self.n_blocks
    E = self._harmonic_operator(Ju)
    if np.any(Jv):
        E = E + (w * self._dfactor) * self._harmonic_operator(Jv)[:, :, :, self._dpartner]
    return E.transpose(2, 0, 3, 1).reshape(nb * nl, nb * nl)


class old_code:
    """The previous code in the same run: no contact homotopy and no cap on the first Newton
    (HOMOTOPY_MANY_UNKNOWNS never reached: the arclength Newton homotopy with the RMS scale),
    the FFT/gather AFT Jacobian; the caller takes Hill on the Craig–Bampton basis."""

    def __enter__(self):
        import windmill_fe.solvers.hbm as hbm
        import windmill_fe.solvers.hbm_homotopy as starts
        self.modules = hbm, starts
        self.saved = (starts.HOMOTOPY_MANY_UNKNOWNS, hbm.HarmonicBalance._aft_jacobian)
        starts.HOMOTOPY_MANY_UNKNOWNS = 1 << 60
        hbm.HarmonicBalance._aft_jacobian = _old_aft_jacobian
        return self

    def __exit__(self, *exc):
        hbm, starts = self.modules
        starts.HOMOTOPY_MANY_UNKNOWNS, hbm.HarmonicBalance._aft_jacobian = self.saved


def _old_monodromy(lin, n_modes, steps_total, substeps, contact_steps=None,
                   propagator="expm"):
    """The reduced monodromy of the session's start: every step exponential stored,
    the (nl, nl, N) Jacobians copied (sample N appended, Simpson sums over strided
    slices), the product by pairwise reduction."""
    import scipy.linalg as sla
    from windmill_fe.solvers.stability_reduced import CHUNK_ENTRIES, _first_order_system
    A0, Mi, r, nl = _first_order_system(lin, n_modes)
    N = 2 * r
    h = 2 * np.pi / float(lin["omega"]) / steps_total
    q = 2 * int(substeps)                                    # samples per step
    Ju, Jv = lin["Ju"], lin["Jv"]                           # (nl, nl, q steps)
    ns = Ju.shape[-1]
    Ju = np.concatenate([Ju, Ju[..., :1]], axis=-1)         # sample q steps = sample 0
    Jv = np.concatenate([Jv, Jv[..., :1]], axis=-1)
    # ∫ A over each step by composite Simpson on its q + 1 samples (weights in units of h)
    wS = np.ones(q + 1)
    wS[1:-1:2], wS[2:-1:2] = 4.0, 2.0
    wS /= 3.0 * q
    Iu = sum(wS[k] * Ju[..., k:k + ns:q] for k in range(q + 1))   # (nl, nl, steps) ∫J/h
    Iv = sum(wS[k] * Jv[..., k:k + ns:q] for k in range(q + 1))
    Ju0, Jv0 = Ju[..., 0:ns + 1:q], Jv[..., 0:ns + 1:q]       # step ends (steps + 1)
    act = (np.abs(Iu).reshape(-1, steps_total).max(axis=0) > 0) | \
          (np.abs(Iv).reshape(-1, steps_total).max(axis=0) > 0) | \
          (np.abs(Ju0[..., :-1]).reshape(-1, steps_total).max(axis=0) > 0) | \
          (np.abs(Ju0[..., 1:]).reshape(-1, steps_total).max(axis=0) > 0)
    Mnl = Mi[:, :nl]
    E0 = sla.expm(h * A0)
    E = np.broadcast_to(E0, (steps_total, N, N)).copy()
    idx = np.nonzero(act)[0]
    chunk = max(1, CHUNK_ENTRIES // (4 * N * N))

    def A_of(Jq, Jd):                                       # A0 + the contact part (b, N, N)
        A = np.broadcast_to(A0, (Jq.shape[-1], N, N)).copy()
        A[:, r:, :nl] += np.einsum("ra,abj->jrb", Mnl, Jq, optimize=True)
        A[:, r:, r:r + nl] += np.einsum("ra,abj->jrb", Mnl, Jd, optimize=True)
        return A
    for first in range(0, idx.size, chunk):
        i = idx[first:first + chunk]
        Aa, Ab = A_of(Ju0[..., i], Jv0[..., i]), A_of(Ju0[..., i + 1], Jv0[..., i + 1])
        Om = h * A_of(Iu[..., i], Iv[..., i]) + (h * h / 12) * (Ab @ Aa - Aa @ Ab)
        E[i] = sla.expm(Om)
    P = E
    eye = np.eye(N)[None]
    while P.shape[0] > 1:                                   # E_{n−1} ⋯ E_1 E_0
        if P.shape[0] % 2:
            P = np.concatenate([P, eye])
        P = P[1::2] @ P[0::2]
    return P[0], r - nl


class dense_step:
    """Today's code before the sparse step (the session's start): the dense LU of the
    condensed Jacobian everywhere (hbm_sparse.sparse_pays never true), and the reduced
    monodromy of the session's start (``_old_monodromy``, the full time-invariance scan)."""

    def __enter__(self):
        import windmill_fe.solvers.hbm_sparse as hs
        import windmill_fe.solvers.stability_reduced as sr
        from windmill_fe.solvers.exponents import is_time_invariant
        self.hs, self.saved = hs, hs.SPARSE_MIN_NL
        self.sr = sr
        self.saved_sr = (sr._monodromy, sr._time_invariant, sr._samples_by_part)
        hs.SPARSE_MIN_NL = 1 << 60
        sr._monodromy, sr._time_invariant = _old_monodromy, is_time_invariant
        sr._samples_by_part = lambda formulation: False          # the whole period at once
        return self

    def __exit__(self, *exc):
        self.hs.SPARSE_MIN_NL = self.saved
        self.sr._monodromy, self.sr._time_invariant, self.sr._samples_by_part = self.saved_sr


def _branch_start_time_invariant(lin) -> bool:
    """stability_reduced._time_invariant before the streamed route: the per-sample peak from
    a |J| copy of the whole period (1.1 GB at 96 blades)."""
    from windmill_fe.solvers.exponents import is_time_invariant
    from windmill_fe.solvers.stability_reduced import _time_first
    Ju = lin["Ju"]
    if Ju.size == 0:
        return True
    peak = np.abs(_time_first(Ju).reshape(Ju.shape[-1], -1)).max(axis=1)
    two = [int(np.argmin(peak)), int(np.argmax(peak))]
    if not is_time_invariant(dict(lin, Ju=Ju[..., two], Jv=lin["Jv"][..., two])):
        return False
    return is_time_invariant(lin)


class whole_period:
    """Today's stability route before issue 18's streamed one (the stability-at-scale change):
    the element Jacobians of the whole period in one linearization (two (N, n_nl, n_nl)
    arrays), the time-invariance peak from a |J| copy; the same reduced monodromy."""

    def __enter__(self):
        import windmill_fe.solvers.stability_reduced as sr
        self.sr, self.saved = sr, (sr._samples_by_part, sr._time_invariant)
        sr._samples_by_part = lambda formulation: False
        sr._time_invariant = _branch_start_time_invariant
        return self

    def __exit__(self, *exc):
        self.sr._samples_by_part, self.sr._time_invariant = self.saved


class expm_steps:
    """Today's step propagator before the Padé one: scipy's expm on every contact step
    (propagator='auto' never takes 'pade'); everything else as now."""

    def __enter__(self):
        import windmill_fe.solvers.stability_reduced as sr
        self.sr, self.saved = sr, sr.PADE_MIN_STATES
        sr.PADE_MIN_STATES = 1 << 60
        return self

    def __exit__(self, *exc):
        self.sr.PADE_MIN_STATES = self.saved


class dense_stream:
    """The streamed stability route before the compact one: the element Jacobians of each part
    as dense (N, n_nl, n_nl) samples (``COMPACT_STREAM`` off); everything else as now."""

    def __enter__(self):
        import windmill_fe.solvers.stability_reduced as sr
        self.sr, self.saved = sr, sr.COMPACT_STREAM
        sr.COMPACT_STREAM = False
        return self

    def __exit__(self, *exc):
        self.sr.COMPACT_STREAM = self.saved


def stability_same_run(hb, y, speed=150.0, repeats=3, reference=None):
    """hill_stability(method='auto') of one point, the streamed route against today's
    whole-period route (``reference``: a context, default ``whole_period``; ``expm_steps``:
    the expm step propagator), interleaved ``repeats`` times in this process (BLAS on one
    thread for both): CPU and wall min / median of each, the critical multipliers (4 largest
    |μ|) compared and the verdicts."""
    reference = whole_period if reference is None else reference
    from windmill_fe.solvers.stability import hill_stability
    from windmill_fe.solvers.stability_reduced import critical_multipliers
    out = {"new": [], "today": []}
    res = {}
    for _ in range(repeats):
        for name in ("new", "today"):
            ctx = reference() if name == "today" else None
            if ctx:
                ctx.__enter__()
            try:
                t0, c0 = time.perf_counter(), time.process_time()
                res[name] = hill_stability(hb, y, speed, method="auto")
                out[name].append((time.process_time() - c0, time.perf_counter() - t0))
            finally:
                if ctx:
                    ctx.__exit__()
    a, b = critical_multipliers(res["new"], 4), critical_multipliers(res["today"], 4)
    row = {k: (min(c for c, _ in v), float(np.median([c for c, _ in v])),
               min(w for _, w in v), float(np.median([w for _, w in v])))
           for k, v in out.items()}
    row["rel"] = float(np.abs(a - b).max() / np.abs(b).max())
    row["stable"] = (res["new"].stable, res["today"].stable)
    row["mu"] = float(np.abs(a[0]))
    return row


def print_same_run(st, new, ref):
    """One line of a stability_same_run row: ``new`` vs ``ref`` (labels)."""
    print(f"    stability, same run (CPU min / median, wall min / median [s]): {new} "
          f"{st['new'][0]:.2f} / {st['new'][1]:.2f}, {st['new'][2]:.2f} / {st['new'][3]:.2f}; "
          f"{ref} {st['today'][0]:.2f} / {st['today'][1]:.2f}, {st['today'][2]:.2f} / "
          f"{st['today'][3]:.2f}; |mu|max {st['mu']:.6f}, critical multipliers equal to "
          f"{st['rel']:.1e} (relative), stable {st['stable']}, load {os.getloadavg()[0]:.1f}",
          flush=True)


class counted_contact_steps:
    """Counts the contact steps whose step map (``stability_reduced.PROPAGATORS``) the
    reduced monodromy evaluates, and its states N: each such step is multiplied into the dense
    N × N monodromy by one N × N × N product (2 N³ flops), the arithmetic floor of any route
    that forms the monodromy (printed with the exponents)."""

    def __enter__(self):
        from windmill_fe.solvers import stability_reduced as sr
        self.saved, self.work = dict(sr.PROPAGATORS), {"steps": 0, "states": 0}

        def counting(step_map):
            def counted(Om):
                self.work["steps"] += Om.shape[0]
                self.work["states"] = Om.shape[-1]
                return step_map(Om)
            return counted
        sr.PROPAGATORS.update({k: counting(f) for k, f in self.saved.items()})
        return self.work

    def __exit__(self, *exc):
        from windmill_fe.solvers import stability_reduced as sr
        sr.PROPAGATORS.update(self.saved)


def point(hb, speed=150.0, old=False, dense=False, stability=True):
    """Figures of one HBM point (module doc); ``dense``: today's dense step (dense_step)."""
    from windmill_fe.solvers import arclength
    from windmill_fe.solvers.hbm_sparse import sparse_pays
    from windmill_fe.solvers.stability import hill_stability
    from windmill_fe.solvers.stability_reduced import critical_multipliers
    row = dict(unknowns=hb.n_unknowns, n_nl=hb.n_nl)
    ctx = old_code() if old else dense_step() if dense else None
    if ctx:
        ctx.__enter__()
    try:
        y0 = hb.initial_guess(speed)
        row["path"] = "sparse" if sparse_pays(hb) else "dense"
        if row["path"] == "sparse":   # evaluation; then assembly + SuperLU + solve, fresh
            t_rj, (R, J) = best(lambda: hb.newton_evaluate(y0, speed))
            fresh = [None]

            def solve():
                fresh[0] = J.contact_weighted(1.0)
                return fresh[0].solve(R)
            row["t_solve"] = best(solve)[0]
            row["nnz"] = int(fresh[0].nnz)
        else:
            t_rj, (R, J) = best(lambda: hb.residual_and_jacobian(y0, speed))
            row["nnz"] = int(np.count_nonzero(J))
            row["t_solve"] = best(lambda: np.linalg.solve(J, R))[0]
    finally:
        if ctx:
            ctx.__exit__()
    row["t_rj"] = t_rj
    steps = [0]
    orig = arclength.Tracer.correct

    def counted(self, *a):
        steps[0] += 1
        return orig(self, *a)
    arclength.Tracer.correct = counted
    try:
        if ctx:
            ctx.__enter__()
        hb.homotopy_steps = hb.homotopy_factorizations = 0
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            y, it, _ = hb.newton(speed)
        finally:
            if ctx:
                ctx.__exit__()
        row["t_point"] = time.perf_counter() - t0
        row["c_point"] = time.process_time() - c0
    finally:
        arclength.Tracer.correct = orig
    row["iterations"] = it
    row["homotopy_steps"] = f"{hb.homotopy_steps}+{steps[0]}"
    row["factorizations"] = hb.homotopy_factorizations
    row["y"] = y
    if not stability:
        row.update(t_stab=0.0, c_stab=0.0, method="-", mu_crit=float("nan"), stable="-")
        return row
    if ctx:   # today's reduced monodromy with today's dense step
        ctx.__enter__()
    try:
        with counted_contact_steps() as work:
            t0, c0 = time.perf_counter(), time.process_time()
            hr = hill_stability(hb, y, speed, method="craig_bampton" if old else "auto")
            row["t_stab"] = time.perf_counter() - t0
            row["c_stab"] = time.process_time() - c0
    finally:
        if ctx:
            ctx.__exit__()
    row["contact_steps"], row["states"] = work["steps"], work["states"]
    row["mu"] = critical_multipliers(hr, 2)
    row["method"] = hr.method + (f"/{hr.n_modes}" if hr.n_modes else "")
    row["mu_crit"] = float(np.abs(critical_multipliers(hr, 1)).max())
    row["stable"] = hr.stable
    row["y"] = y
    return row


HEAD = ("blades", "casing", "H", "path", "unknowns", "J nnz", "R+J [s]", "solve [s]", "Newton it",
        "hom. steps", "hom. LUs", "point [s]", "(CPU)", "stab [s]", "(CPU)", "method/modes",
        "|mu|max", "stable")
W = (6, 6, 7, 6, 8, 9, 8, 9, 9, 10, 8, 9, 7, 8, 7, 20, 9, 6)


def show(cells):
    print("  ".join(str(c).rjust(w) for c, w in zip(cells, W)), flush=True)


def fmt(row, blades, casing, H):
    return (blades, casing, H, row["path"], row["unknowns"], row["nnz"], f"{row['t_rj']:.3f}",
            f"{row['t_solve']:.4f}", row["iterations"], row["homotopy_steps"],
            row.get("factorizations", "-"),
            f"{row['t_point']:.2f}", f"{row['c_point']:.2f}", f"{row['t_stab']:.2f}",
            f"{row['c_stab']:.2f}", row["method"],
            f"{row['mu_crit']:.6f}", row["stable"])


def branch():
    """windmill continue bladed_disc_casing --from 140 --to 160 (with stability), timed."""
    from windmill_fe.solvers.continuation import continue_branch
    hb = formulation()
    t0, c0 = time.perf_counter(), time.process_time()
    br = continue_branch(hb, 140.0, 160.0, stability=True, progress=False)
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    print(f"\nbranch bladed_disc_casing 140 -> 160 rad/s, H = 5, stability at every point: "
          f"{dt:.1f} s ({dc:.1f} s CPU), {br.n_points} points, status {br.status!r}, "
          f"{int(np.sum(~br.stable))} unstable", flush=True)
    return br


def verify():
    """Hill (Craig–Bampton, same modes, H = 6) vs reduced monodromy on three branch points."""
    from windmill_fe.solvers.stability import hill_stability
    from windmill_fe.solvers.stability_reduced import (critical_multipliers,
                                                       reduced_monodromy_stability)
    br = branch()
    hb = formulation()
    print("\nHill (Craig-Bampton) vs reduced monodromy, critical multipliers:")
    for i in np.linspace(0, br.n_points - 1, 3).astype(int):
        y, lam = br.states[i], float(br.parameters[i])
        for steps in (256, 1024):
            mo = reduced_monodromy_stability(hb, y, lam, steps=steps)
            hi = hill_stability(hb, y, lam, method="craig_bampton", n_modes=mo.n_modes)
            a, b = critical_multipliers(mo, 2), critical_multipliers(hi, 2)
            print(f"  speed {lam:8.3f}  steps {steps:5d}  modes {mo.n_modes}  monodromy "
                  f"{np.abs(a[0]):.6f} ({mo.stable})  Hill H={hi.H} {np.abs(b[0]):.6f} "
                  f"({hi.stable})  |diff| {np.abs(a[0] - b[0]):.2e}", flush=True)


def _pinned_cpu(fn):
    """(result, CPU s, wall s) of fn()."""
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c0, time.perf_counter() - t0


def homotopy_reuse(blades, H, speed=150.0, repeat=2):
    """The contact homotopy with the chord Newton that reuses factorizations
    (solvers/hbm_homotopy.py) against plain Newton (``reuse=False``, the previous code's
    iteration), interleaved, best CPU of ``repeat``: steps, factorizations, CPU / wall; both
    ends polished by Newton to 1e-14 and compared with each other."""
    hb = formulation(blades, SIZES.get(blades), H) if blades != 24 else formulation(H=H)
    hb.initial_guess(speed)
    best = {}
    for _ in range(repeat):
        for reuse in (False, True):
            y, c, w = _pinned_cpu(lambda: hb.contact_homotopy(speed, reuse=reuse))
            if reuse not in best or c < best[reuse][1]:
                best[reuse] = (y, c, w, hb.homotopy_steps, hb.homotopy_factorizations)
    ref, _, _ = hb.newton(speed, y0=best[False][0], tol=1e-14)
    for reuse in (False, True):
        y, c, w, st, fa = best[reuse]
        pol, _, _ = hb.newton(speed, y0=y, tol=1e-14)
        print(f"  {blades:3d} blades H = {H:2d} ({hb.n_unknowns:5d} unknowns, "
              f"{'sparse' if sparse_path(hb) else 'dense '}) {'chord' if reuse else 'plain'}: "
              f"{st:2d} steps, {fa:3d} factorizations, {c:6.2f} s CPU ({w:6.2f} wall); "
              f"end - polished root {np.abs(y - ref).max() / np.abs(ref).max():.1e}, "
              f"polished ends {np.abs(pol - ref).max() / np.abs(ref).max():.1e}", flush=True)


def sparse_path(hb):
    from windmill_fe.solvers.hbm_sparse import sparse_pays
    return sparse_pays(hb)


def branch_corrector(blades, H, points=5, repeat=2):
    """A short branch from 140 rad/s (``points`` points, no stability) with the sparse bordered
    corrector (solvers/hbm_sparse_branch.py) and with the dense one (the formulation's
    ``arclength_operator`` switched off), interleaved, best CPU of ``repeat``; the same
    speeds and states compared."""
    import warnings
    from windmill_fe.solvers.continuation import continue_branch
    out = {}
    for _ in range(repeat):
        for sparse in (False, True):
            hb = formulation(blades, SIZES.get(blades), H) if blades != 24 else \
                formulation(H=H)
            y0, _, _ = hb.newton(140.0)
            if not sparse:
                hb.arclength_operator = lambda *a: None
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                br, c, w = _pinned_cpu(lambda: continue_branch(
                    hb, 140.0, 160.0, y0=y0, max_points=points, stability=False,
                    progress=False))
            if sparse not in out or c < out[sparse][1]:
                out[sparse] = (br, c, w)
    (bd, cd, wd), (bs, cs, ws) = out[False], out[True]
    same = (len(bd.parameters) == len(bs.parameters)
            and f"speeds {np.abs(bd.parameters - bs.parameters).max():.1e}, states "
                f"{np.abs(bd.states - bs.states).max() / np.abs(bd.states).max():.1e}")
    print(f"  {blades:3d} blades H = {H:2d}, {len(bs.parameters)} points: corrector dense "
          f"{cd:6.2f} s CPU ({wd:6.2f} wall), sparse {cs:6.2f} s CPU ({ws:6.2f} wall), "
          f"{bs.n_evaluations} / {bd.n_evaluations} evaluations; same points: {same}",
          flush=True)


def compact_jacobians(blades, H, speed=150.0, repeat=2):
    """One evaluation (R + the lazy sparse J; + split, assembly, SuperLU, solve) and one
    point from the linear response with the element's compact Jacobians and without
    (``BladeCasingContact.evaluate_compact`` switched off: the dense (N, n, n) arrays),
    interleaved, best CPU of ``repeat``."""
    from windmill_fe_elements.blade_casing import BladeCasingContact as El
    hb = formulation(blades, SIZES.get(blades), H) if blades != 24 else formulation(H=H)
    own = El.evaluate_compact
    best = {}
    try:
        for _ in range(repeat):
            for on in (False, True):
                El.evaluate_compact = own if on else None
                y0 = hb.initial_guess(speed)
                ce = cs = np.inf
                for _ in range(3):   # (min of 3: single calls of ~20-60 ms under load)
                    (R, J), c, _ = _pinned_cpu(lambda: hb.newton_evaluate(y0, speed))
                    ce = min(ce, c)
                    cs = min(cs, _pinned_cpu(lambda: J.solve(R))[1])
                (y, _, _), cp, wp = _pinned_cpu(lambda: hb.newton(speed))
                if on not in best or cp < best[on][2]:
                    best[on] = (ce, cs, cp, wp, y)
    finally:
        El.evaluate_compact = own
    for on in (False, True):
        ce, cs, cp, wp, _ = best[on]
        print(f"  {blades:3d} blades H = {H:2d} {'compact' if on else 'dense  '}: evaluation "
              f"{1e3 * ce:6.1f} ms, split + assembly + SuperLU + solve {1e3 * cs:6.1f} ms, "
              f"point {cp:6.2f} s CPU ({wp:6.2f} wall)", flush=True)
    a, b = best[True][4], best[False][4]
    print(f"    same point: {np.abs(a - b).max() / np.abs(b).max():.1e}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    ap.add_argument("--harmonics", type=int, nargs="*", default=[5, 10])
    ap.add_argument("--old", action="store_true", help="the previous code on the smallest sizes")
    ap.add_argument("--verify", action="store_true", help="Hill vs monodromy on the branch")
    ap.add_argument("--no-branch", action="store_true")
    ap.add_argument("--dense", type=int, nargs="*", default=[24, 48],
                    help="blade counts also run with today's dense step, interleaved in the "
                         "same run (the same point checked identical first)")
    ap.add_argument("--no-stability", action="store_true")
    ap.add_argument("--homotopy", type=int, nargs="*", default=[24, 48, 96],
                    help="blade counts: chord vs plain Newton in the contact homotopy (H = 5)")
    ap.add_argument("--corrector", type=int, nargs="*", default=[48, 96],
                    help="blade counts: a 5-point branch, sparse vs dense corrector (H = 5)")
    ap.add_argument("--compact", type=int, nargs="*", default=[96],
                    help="blade counts: compact vs dense sample Jacobians (H = 5)")
    ap.add_argument("--only-extras", action="store_true",
                    help="only the homotopy / corrector / compact sections")
    ap.add_argument("--stability-today", type=int, nargs="*", default=[24, 48, 96],
                    help="blade counts whose stability check is also run with today's "
                         "whole-period route, interleaved (3 repeats each, same point)")
    ap.add_argument("--stability-expm", type=int, nargs="*", default=[24, 48, 96],
                    help="blade counts whose stability check is also run with the expm step "
                         "propagator (the reference route), interleaved (3 repeats each, same "
                         "point)")
    ap.add_argument("--stability-dense", type=int, nargs="*", default=[24, 48, 96],
                    help="blade counts whose stability check is also run with the dense "
                         "streamed samples (the route before the compact one), interleaved "
                         "(3 repeats each, same point)")
    ap.add_argument("--repeat", type=int, default=2,
                    help="runs of each point (its minimum CPU time is the one fitted) [2]")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    print(f"load average {os.getloadavg()[0]:.1f} (2 cores shared)")
    if not args.only_extras:   # compiled kernels, imports and caches before anything is timed
        t = time.process_time()
        point(formulation(12, SIZES[12], 5), stability=not args.no_stability)
        print(f"warm-up (12 blades, not counted): {time.process_time() - t:.2f} s CPU")
    if args.homotopy:
        print("contact homotopy, chord Newton (factorizations reused) vs plain Newton:")
        for B in args.homotopy:
            homotopy_reuse(B, 5)
    if args.corrector:
        print("branch corrector, sparse bordered solve vs dense:")
        for B in args.corrector:
            branch_corrector(B, 5)
    if args.compact:
        print("compact vs dense per-sample contact Jacobians:")
        for B in args.compact:
            compact_jacobians(B, 5)
    if args.only_extras:
        return
    show(HEAD)
    times, expm_times, dense_times, floors = {}, {}, {}, {}
    for H in args.harmonics:
        for B in args.sizes:
            C = SIZES[B]
            runs = [False] + ([True] if B in args.dense else [])
            rows = {}
            for rep in range(max(args.repeat, 2 if len(runs) > 1 else 1)):  # new, today, new…
                for dense in runs:
                    row = point(formulation(B, C, H), dense=dense,
                                stability=not args.no_stability)
                    old = rows.get(dense)
                    if old is None or row["c_point"] < old["c_point"]:
                        rows[dense] = row
            for dense, row in rows.items():
                show(fmt(row, B, C, f"{H}{' today' if dense else ''}"))
            if len(rows) > 1:
                a, b = rows[False]["y"], rows[True]["y"]
                print(f"    same point: max |y_new - y_today| / max |y| = "
                      f"{np.abs(a - b).max() / np.abs(b).max():.1e}", flush=True)
                if "mu" in rows[False] and "mu" in rows[True]:
                    print(f"    same critical multipliers: max |mu_new - mu_today| = "
                          f"{np.abs(rows[False]['mu'] - rows[True]['mu']).max():.1e}",
                          flush=True)
            times[(H, B)] = (rows[False]["n_nl"], rows[False]["c_point"],
                             rows[False]["c_point"] + rows[False]["c_stab"])
            if rows[False].get("contact_steps"):
                floors[(H, B)] = (rows[False]["contact_steps"], rows[False]["states"],
                                  rows[False]["c_stab"])
            for chosen, reference, labels, store in (   # each interleaved 3 times
                    (args.stability_today, whole_period, ("streamed", "today (whole period)"),
                     None),
                    (args.stability_expm, expm_steps, ("auto propagator", "expm steps"),
                     expm_times),
                    (args.stability_dense, dense_stream, ("compact stream", "dense stream"),
                     dense_times)):
                if B not in chosen or args.no_stability:
                    continue
                st = stability_same_run(formulation(B, C, H), rows[False]["y"],
                                        reference=reference)
                print_same_run(st, *labels)
                pair = (rows[False]["c_point"] + st["new"][0],
                        rows[False]["c_point"] + st["today"][0])
                if store is None:
                    times[(H, B)] += pair
                else:
                    store[(H, B)] = pair
            if args.old and B == min(args.sizes) and H == 5:
                show(fmt(point(formulation(B, C, H), old=True), B, C, f"{H} old"))
    for H in args.harmonics:
        pts = [times[(H, B)] for B in (24, 48, 96) if (H, B) in times]
        if len(pts) >= 2:
            n = np.log([p[0] for p in pts])
            e1 = np.polyfit(n, np.log([p[1] for p in pts]), 1)[0]
            e2 = np.polyfit(n, np.log([p[2] for p in pts]), 1)[0]
            print(f"H = {H}: CPU cost per point ~ n_contact^{e1:.2f} (HBM solve), "
                  f"^{e2:.2f} (solve + stability) over blades "
                  f"{[B for B in (24, 48, 96) if (H, B) in times]}")
            if all(len(p) == 5 for p in pts):   # stability min of the same-run repeats
                e3 = np.polyfit(n, np.log([p[3] for p in pts]), 1)[0]
                e4 = np.polyfit(n, np.log([p[4] for p in pts]), 1)[0]
                print(f"        with the same-run stability minima: ^{e3:.2f} (streamed), "
                      f"^{e4:.2f} (today's whole-period route)")
        sizes = [B for B in (24, 48, 96) if (H, B) in floors and (H, B) in times]
        if len(sizes) >= 2:   # 2 N^3 flops per contact step: Phi <- E_k Phi
            n = np.log([times[(H, B)][0] for B in sizes])
            flops = [2.0 * floors[(H, B)][0] * floors[(H, B)][1] ** 3 for B in sizes]
            e = np.polyfit(n, np.log(flops), 1)[0]
            e_stab = np.polyfit(n, np.log([floors[(H, B)][2] for B in sizes]), 1)[0]
            cells = ", ".join(f"{B} blades: {floors[(H, B)][0]} steps x N = {floors[(H, B)][1]}"
                              f" -> {f / 1e9:.2f} GFlop" for B, f in zip(sizes, flops))
            print(f"        stability check alone ^{e_stab:.2f}; its arithmetic floor (one "
                  f"N x N x N product per contact step into the dense monodromy) ^{e:.2f}: "
                  f"{cells}")
        for same_run, labels in ((expm_times, ("auto propagator", "expm steps")),
                                 (dense_times, ("compact stream", "dense stream"))):
            sizes = [B for B in (24, 48, 96) if (H, B) in same_run and (H, B) in times]
            if len(sizes) >= 2:
                n = np.log([times[(H, B)][0] for B in sizes])
                e = [np.polyfit(n, np.log([same_run[(H, B)][k] for B in sizes]), 1)[0]
                     for k in (0, 1)]
                print(f"        point + stability (same-run minima): ^{e[0]:.2f} "
                      f"({labels[0]}), ^{e[1]:.2f} ({labels[1]}) over blades {sizes}")
    if args.old:
        hb = formulation()
        show(fmt(point(hb), "model", 32, 5))
        show(fmt(point(formulation(), old=True), "model", 32, "5 old"))
    if args.verify:
        verify()
    elif not args.no_branch:
        branch()


if __name__ == "__main__":
    main()
