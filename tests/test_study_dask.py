"""windmill study on Dask (issue 20 acceptance): the 3 x 3 friction x gap grid on jeffcott_4dof
with HBM continuation gives the same numbers (1e-12) in-process, on a LocalCluster of 2 workers
and through --scheduler on a separately started `dask scheduler` + 2 `dask worker` processes;
a worker killed (SIGKILL by PID) in the middle of a case costs a retry, not the study.
"""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from windmill_fe.studies import read_records, run_study

from test_study import ENV, TWELVE, _wait_for, same_values

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "examples" / "studies" / "friction_gap_4dof.yaml"


@pytest.fixture(scope="module")
def serial_grid(tmp_path_factory):
    d = tmp_path_factory.mktemp("grid")
    res = run_study(GRID, d / "serial", workers=0, progress=False)
    assert res.counts == {"total": 9, "done": 9, "failed": 0, "pending": 0}
    return res


def _compare(res, ref):
    assert res.counts == ref.counts
    for a, b in zip(res.records, ref.records):
        assert a["key"] == b["key"]
        assert same_values(a["values"], b["values"]), a["parameters"]


@pytest.mark.slow
def test_local_cluster_two_workers_same_numbers(serial_grid, tmp_path):
    res = run_study(GRID, tmp_path / "local", workers=2, progress=False)
    _compare(res, serial_grid)
    assert len({r["pid"] for r in res.records} - {os.getpid()}) == 2  # ran on both workers
    # each record carries the case's CPU time in its worker (> 0: the HBM branch is real work)
    assert all(0 < r["cpu"] < 60 for r in res.records)


def test_local_cluster_workers_inherit_the_study_worker_config():
    """The workers of the study's LocalCluster run without Dask's statistical profiler (it
    cost 15-20 % of their CPU on the 4-DOF grid): the setting must reach the worker processes."""
    import dask
    from distributed import Client, LocalCluster

    from windmill_fe.studies.runner import WORKER_CONFIG
    assert WORKER_CONFIG == {"distributed.worker.profile.enabled": False}
    with dask.config.set(WORKER_CONFIG), \
            LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                         dashboard_address=":0") as cluster, Client(cluster) as client:
        seen = client.run(dask.config.get, "distributed.worker.profile.enabled")
    assert list(seen.values()) == [False]


@pytest.mark.slow
def test_external_scheduler_same_numbers(serial_grid, tmp_path):
    sched_file = tmp_path / "scheduler.json"
    procs = []
    try:
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
             "--port", "0", "--no-dashboard", "--scheduler-file", str(sched_file)],
            env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        assert _wait_for(sched_file.exists, 60)
        time.sleep(0.5)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for _ in range(2):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads",
                 "1", "--nworkers", "1", "--no-dashboard"],
                env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client
        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=90)
        r = subprocess.run([sys.executable, "-m", "windmill_fe.cli", "study", str(GRID), "-o",
                            str(tmp_path / "remote"), "--scheduler", address, "--quiet",
                            "--json"], env=ENV, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout)["counts"]["done"] == 9
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
    recs = read_records(tmp_path / "remote")
    for ref in serial_grid.records:
        assert same_values(recs[ref["key"]]["values"], ref["values"])
    assert len({recs[k]["pid"] for k in recs}) == 2


@pytest.mark.slow
def test_worker_killed_mid_case_is_retried(tmp_path):
    import psutil
    study = tmp_path / "twelve.yaml"
    study.write_text(TWELVE)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "windmill_fe.cli", "study", str(study),
                             "-o", str(out), "--workers", "2", "--retries", "3", "--quiet",
                             "--json"], env=ENV, stdout=subprocess.PIPE, text=True)
    cases = out / "cases"

    def workers():
        try:
            kids = psutil.Process(proc.pid).children(recursive=True)
        except psutil.NoSuchProcess:
            return []
        return [k for k in kids if "spawn_main" in " ".join(k.cmdline())]

    try:
        # first case stored: both workers are up and busy with the next cases
        assert _wait_for(lambda: cases.is_dir() and len(list(cases.glob("*.json"))) >= 1
                         and len(workers()) == 2, 240)
        victim = workers()[0]
        n_at_kill = len(list(cases.glob("*.json")))
        os.kill(victim.pid, signal.SIGKILL)
        stdout, _ = proc.communicate(timeout=400)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0
    doc = json.loads(stdout)
    assert doc["counts"] == {"total": 12, "done": 12, "failed": 0, "pending": 0}
    assert n_at_kill < 12
    recs = read_records(out)
    assert len(recs) == 12 and len(list(cases.glob("*"))) == 12
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert len(rows) == 12 and all(r["status"] == "done" for r in rows)
    # the restarted worker (a new PID) finished cases after the kill
    assert len({r["pid"] for r in recs.values()} - {victim.pid}) >= 2
