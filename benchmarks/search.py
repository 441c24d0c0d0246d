"""Multi-start search (issue 14, item 6): solutions found and time, serial against a process pool.

    python benchmarks/search.py [--workers 2] [--method hbm|shooting]

For each case — Table 4.1 at Ω = 2.5 (beyond the fold 2.289771: the free orbit and the detached
in-contact pair), seed case A (γ_m = 0) at 1.5, Table 4.1 at 1.2 (the one rub state that
`continue` passes through) and the rig set-up A FE model at 110 rad/s — it prints the starts,
how many converged, the distinct solutions (amplitudes, stability) and the wall time of the
serial search and of the same search on a ProcessPoolExecutor (pool start-up included), with
the CPU time of the main process and of the workers (getrusage of the children) to show how much
of the wall time a loaded machine took away.
"""
from __future__ import annotations

import argparse
import resource
import time
from concurrent.futures import ProcessPoolExecutor

from windmill_fe import io
from windmill_fe.system.assembly import assemble
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.search import multi_start
from windmill_fe.solvers.shooting import Shooting

CASES = [("Table 4.1 at 2.5", "jeffcott_4dof", None, 2.5, 50),
         ("case A at 1.5", "jeffcott_4dof", ["elements[2].mass=0"], 1.5, 50),
         ("Table 4.1 at 1.2", "jeffcott_4dof", None, 1.2, 20),
         ("rig_setup_A at 110 rad/s", "rig_setup_A", None, 110.0, 10)]


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def formulation(name, overrides, speed, method):
    problem = NonlinearProblem(assemble(io.load_model(name, overrides=overrides)), speed=speed)
    if method == "hbm":
        return HarmonicBalance(problem, harmonics=5)
    return Shooting(problem, method="radau_iia", steps=128, segments=4)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--method", choices=("hbm", "shooting"), default="hbm")
    args = ap.parse_args()
    for label, name, over, speed, n in CASES:
        if args.method == "shooting" and name != "jeffcott_4dof":
            continue
        form = formulation(name, over, speed, args.method)
        t0, c0 = time.perf_counter(), time.process_time()
        ser = multi_start(form, speed, n, seed=0)
        t_ser, c_ser = time.perf_counter() - t0, time.process_time() - c0
        t0, c0, k0 = time.perf_counter(), time.process_time(), children_cpu()
        with ProcessPoolExecutor(args.workers) as ex:
            par = multi_start(form, speed, n, seed=0, executor=ex)
        t_par, c_par, k_par = (time.perf_counter() - t0, time.process_time() - c0,
                               children_cpu() - k0)
        same = par.counts == ser.counts and len(par) == len(ser)
        print(f"{label}: {ser.n_starts} starts, {ser.n_converged} converged, {len(ser)} "
              f"distinct")
        for s in ser:
            print(f"    " + ", ".join(f"|{k}| {v:.8g}" for k, v in s.amplitudes().items())
                  + f"  {'stable' if s.stable else 'unstable'}  ({s.method})")
        print(f"    serial {t_ser:.2f} s wall ({c_ser:.2f} s CPU); {args.workers} processes "
              f"{t_par:.2f} s wall (main {c_par:.2f} s + workers {k_par:.2f} s CPU); "
              f"same result: {same}")


if __name__ == "__main__":
    main()
