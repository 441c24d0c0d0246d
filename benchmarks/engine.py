"""Stage times of the windmilling job on the engine models (issue 19 item 4; not a test).

    python benchmarks/engine.py                       # engine_demo and two_spool_engine
    python benchmarks/engine.py engine_demo           # one model
    python benchmarks/engine.py two_spool_engine --harmonics 1 --points 3 --no-stability
    python benchmarks/engine.py two_spool_engine --march-revs 1   # the figures of the docs

Per model: DOFs, contact DOFs and HBM unknowns; wall times of load, assembly, modal (12 modes at
standstill), Campbell (20 speeds, engine orders 1 and ½ of each spool), the reduction (the
condensation of the harmonic balance onto the contact DOFs: the first residual and Jacobian at
the windmill speed, factorizations included), the first HBM point (k = 0, 1 from the linear
response, then k = 0..H from it), the continuation over the windmill range (per point, with
or without stability) and generalized-α time marching of the full model (per revolution, 256
steps a revolution, numba compilation excluded by a first short run). Targets (issue 19, on
two_spool_engine): assembly < 5 s, Campbell of 20 speeds < 10 s, HBM continuation over the
windmill range < 10 min (``hbm_total``: first point + continuation with Hill stability at every
point, the job's formulation). BLAS is limited to one thread (the machine is shared); every
stage prints its wall and its CPU time (``*_cpu_s``, time.process_time).
"""
from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

RPM = 30.0 / np.pi


def _timed(row: dict, key: str, fn):
    """fn(); its wall time in row[key + "_s"] and its CPU time (time.process_time: the figure
    that depends least on the other jobs of the shared machine) in row[key + "_cpu_s"]."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    row[key + "_s"] = time.perf_counter() - t0
    row[key + "_cpu_s"] = time.process_time() - c0
    return out


def bench(name: str, harmonics: int, points: int, stability: bool, march_revs: int) -> dict:
    from windmill_fe import io, linear
    from windmill_fe.jobs.windmilling import STABILITY_OPTIONS, spool_engine_orders
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.solvers.continuation import continue_branch
    from windmill_fe.solvers.hbm import HarmonicBalance
    from windmill_fe.solvers.time import integrate
    from windmill_fe.system.assembly import assemble
    row: dict = {"model": name}
    model = _timed(row, "load", lambda: io.load_model(name))
    system = _timed(row, "assembly", lambda: assemble(model))
    row["dofs"] = int(system.n)
    w = float(model.reference_speed)
    _timed(row, "modal", lambda: linear.modal(system, speed=0.0, n_modes=12))
    lo, hi = model.speed_range if model.speed_range is not None else (0.0, 1.5 * w)
    eo = tuple(spool_engine_orders(model))
    _timed(row, "campbell_20", lambda: linear.campbell(
        system, np.linspace(lo, hi, 20).tolist(), n_modes=6, engine_orders=eo))
    lam0, lam1 = 0.9 * w, 1.1 * w
    problem = NonlinearProblem(system, speed=lam0)
    # as the job (windmilling._formulation): Hill on a Craig-Bampton basis, the linear
    # response as the length scale
    hb = HarmonicBalance(problem, harmonics, hill=STABILITY_OPTIONS["hill"], scaling="response")
    row["contact_dofs"], row["unknowns"] = int(hb.n_nl), int(hb.n_unknowns)
    y_lin = hb.initial_guess(lam0)
    _timed(row, "reduction", lambda: hb.residual_and_jacobian(y_lin, lam0))

    def first():
        h1 = HarmonicBalance(problem, 1, scaling="response")
        p1 = h1.solve(lam0, stability=False)
        if harmonics == 1:
            return p1
        X = np.zeros((system.n, hb.harmonics.size), complex)
        X[:, :2] = p1.harmonics
        return hb.solve(lam0, hb.pack(X), stability=False)
    sol = _timed(row, "first_point", first)
    row["first_point_residual"] = float(sol.residual_norm)
    span = lam1 - lam0
    br = _timed(row, "continuation", lambda: continue_branch(
        hb, lam0, lam1, hb.pack(sol.harmonics), ds=span / points, ds_max=2 * span / points,
        stability=stability, refine_events=False, progress=False))
    t_br = row["continuation_s"]
    row.update(branch_points=int(br.n_points), branch_status=br.status,
               continuation_per_point_s=t_br / max(br.n_points, 1), stability=stability,
               branch_max_residual=float(np.max(br.residual_norms)),
               branch_stable_points=int(np.sum(br.stable)) if br.stability_known else -1,
               branch_max_spectral_radius=float(np.nanmax(br.spectral_radius))
               if br.stability_known else float("nan"),
               branch_tol=float(hb.default_tol),
               hbm_total_s=row["first_point_s"] + t_br,
               hbm_total_cpu_s=row["first_point_cpu_s"] + row["continuation_cpu_s"])
    q0, v0 = sol.state_at(np.array([0.0]))
    x0 = np.concatenate([q0[:, 0], v0[:, 0]])
    march = NonlinearProblem(system, speed=lam0)
    integrate(march, n_revolutions=0.05, x0=x0, method="generalized_alpha", steps_per_rev=256,
              progress=False)                                 # compile / warm up
    _timed(row, "march", lambda: integrate(march, n_revolutions=march_revs, x0=x0,
                                           method="generalized_alpha", steps_per_rev=256,
                                           progress=False))
    row["march_per_rev_s"] = row.pop("march_s") / march_revs
    row["march_per_rev_cpu_s"] = row.pop("march_cpu_s") / march_revs
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="*", default=["engine_demo", "two_spool_engine"])
    ap.add_argument("--harmonics", type=int, default=3, help="HBM harmonics H (default 3)")
    ap.add_argument("--points", type=int, default=8, help="branch points aimed at (8)")
    ap.add_argument("--no-stability", action="store_true", help="branch without stability")
    ap.add_argument("--march-revs", type=int, default=2, help="revolutions marched (2)")
    args = ap.parse_args(argv)
    for name in args.models:
        row = bench(name, args.harmonics, args.points, not args.no_stability, args.march_revs)
        print(f"== {name}: {row['dofs']} DOFs, {row['contact_dofs']} contact DOFs, "
              f"{row['unknowns']} HBM unknowns (H = {args.harmonics})")
        for k, v in row.items():
            if k not in ("model", "dofs", "contact_dofs", "unknowns"):
                print(f"   {k:28s} {v:.4g}" if isinstance(v, float) else f"   {k:28s} {v}")
        print(flush=True)


if __name__ == "__main__":
    main()
