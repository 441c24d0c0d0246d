"""Parameter studies on Dask (issue 20): throughput and per-case overhead.

    python benchmarks/study.py [--grid N] [--workers 1 2]

The study is the 4-DOF friction x gap grid (examples/studies/friction_gap_4dof.yaml: HBM
continuation over 0.5-2.0 rad/s, 3 harmonics) widened to N x N cases (default 6: 36 cases, 18 a
worker). It is run
  * as a plain loop of run_case in this process (the reference: no Dask, no storage),
  * by run_study in-process (workers=0: storage, hashing, summary),
  * by run_study on a LocalCluster of 1 and of 2 worker processes (cluster start-up included
    and also reported without it),
each into a fresh folder, and prints the wall time, the throughput in cases/min, the speed-up
of 2 workers over 1, the CPU time per case inside the workers and Dask's overhead per case
against the plain loop. The CPU time of this
process and of its children (getrusage) shows how much of the wall time a loaded machine took.
"""
from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from windmill_fe.studies import load_study, run_case, run_study  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TEMPLATE = """\
name: bench_grid
model: jeffcott_4dof
parameters:
  grid:
    elements[3].mu: {mu}
    elements[3].clearance: {h}
analysis:
  continuation: {{method: hbm, harmonics: 3, from: 0.5, to: 2.0}}
extract: [max_amplitude, contact_range, folds, first_unstable_speed]
"""


def cpu() -> tuple[float, float]:
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime, c.ru_utime + c.ru_stime


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--grid", type=int, default=6, help="N: an N x N grid (default 6)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    n = args.grid
    mu = np.round(np.linspace(0.05, 0.2, n), 6).tolist()
    h = np.round(np.linspace(1.5, 2.5, n), 6).tolist()
    tmp = Path(tempfile.mkdtemp(prefix="windmill_bench_study_"))
    study_file = tmp / "grid.yaml"
    study_file.write_text(TEMPLATE.format(mu=mu, h=h))
    study = load_study(study_file)
    cases = len(study.cases)
    print(f"study: {cases} cases (friction x gap on jeffcott_4dof, HBM continuation); "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")

    c0 = cpu()
    t0 = time.perf_counter()
    loop = [run_case(study.case_spec(i)) for i in range(cases)]
    t_loop = time.perf_counter() - t0
    c1 = cpu()
    print(f"  plain loop          {t_loop:7.1f} s  {60 * cases / t_loop:6.1f} cases/min  "
          f"(CPU {c1[0] - c0[0]:.1f} s)")
    t0 = time.perf_counter()
    run_study(study, tmp / "inproc", workers=0, progress=False)
    t_in = time.perf_counter() - t0
    c2 = cpu()
    cpu_loop = c1[0] - c0[0]
    print(f"  run_study workers=0 {t_in:7.1f} s  {60 * cases / t_in:6.1f} cases/min  "
          f"(CPU {c2[0] - c1[0]:.1f} s: storage, hashing, summary "
          f"{(c2[0] - c1[0] - cpu_loop) / cases * 1e3:+.0f} ms CPU/case)")
    rates = {}
    for w in args.workers:
        from distributed import Client, LocalCluster
        c0 = cpu()
        t0 = time.perf_counter()
        # cluster start-up measured separately (a fresh cluster, closed again)
        with LocalCluster(n_workers=w, threads_per_worker=1, processes=True,
                          dashboard_address=":0") as cl, Client(cl):
            t_start = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = run_study(study, tmp / f"dask{w}", workers=w, progress=False)
        t_w = time.perf_counter() - t0
        c1 = cpu()
        assert res.counts["done"] == cases, res.counts
        same = all(a["values"] == b["values"] or np.allclose(
            [v for v in a["values"].values() if isinstance(v, float)],
            [v for v in b["values"].values() if isinstance(v, float)], rtol=1e-12,
            equal_nan=True) for a, b in zip(res.records, loop))
        rates[w] = (cases / max(t_w - t_start, 1e-9), cases / t_w)
        worker_cpu = sum(r["cpu"] for r in res.records) / cases
        print(f"  LocalCluster {w} wkr  {t_w:7.1f} s  {60 * cases / t_w:6.1f} cases/min "
              f"incl. start-up ({t_start:.1f} s), {60 * rates[w][0]:6.1f} without; "
              f"children CPU {c1[1] - c0[1]:.1f} s; numbers equal to the loop: {same}")
        print(f"    CPU per case in the worker {worker_cpu * 1e3:.0f} ms "
              f"(plain loop {cpu_loop / cases * 1e3:.0f} ms)")
        if w == 1:
            over = (t_w - t_start - t_loop) / cases
            cpu_over = (c1[0] - c0[0] + c1[1] - c0[1] - cpu_loop) / cases
            print(f"    Dask overhead per case vs the plain loop (1 worker, start-up "
                  f"excluded): wall {over * 1e3:+.0f} ms ({100 * over / (t_loop / cases):+.0f} "
                  f"%), CPU (client + workers, incl. their start) {cpu_over * 1e3:+.0f} ms "
                  f"({100 * cpu_over / (cpu_loop / cases):+.0f} %)")
    if 1 in rates and 2 in rates:
        print(f"  speed-up 2 workers / 1: {rates[2][0] / rates[1][0]:.2f}x without start-up, "
              f"{rates[2][1] / rates[1][1]:.2f}x with (target >= 1.7x on 2 idle cores)")
    print(f"  (folders in {tmp})")


if __name__ == "__main__":
    main()
