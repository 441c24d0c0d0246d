"""Running a study: Dask execution, atomic per-case storage, resume, summary.

Layout of the output folder DIR::

    DIR/study.json        study name, source, hash of the study file, package version, status,
                          counts and the case list [{key, index, parameters, status}]
    DIR/cases/KEY.json    one record per finished case (done or failed), written atomically
                          (temporary file + os.replace) only when the case has finished
    DIR/summary.csv       one row per case: index, key, parameters, extracted values, status,
                          elapsed, message (lists joined with ';')
    DIR/.lock             held (flock) while a run uses DIR: two runs never share it

Execution: ``workers=0`` runs in this process (serially); otherwise each case is one task on a
``distributed.LocalCluster`` of ``workers`` processes with one thread each and one BLAS thread,
or on the cluster at ``scheduler`` (``tcp://host:port``). Dask's ``retries`` re-runs a task
whose worker died (the scheduler's ``allowed-failures``) or that raised; numerical failures are
records with status ``failed``, not exceptions. A re-run skips every case with a record.
"""
from __future__ import annotations

import csv
import io as _io
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from windmill_fe.errors import ConvergenceError, ModelError
from windmill_fe.io.yamlnodes import LocatedProblem
from windmill_fe.studies.analysis import run_case
from windmill_fe.studies.spec import Study, load_study

STUDY_FILE = "study.json"
SUMMARY_FILE = "summary.csv"
CASES_DIR = "cases"
# The worker's statistical profiler samples the task thread's Python stack every 10 ms: on
# these Python-heavy cases it cost 15-20 % of the worker's CPU time (4-DOF HBM grid, measured
# 2026-12-24 by benchmarks/study.py). A LocalCluster's workers inherit this setting; workers
# started by hand (``--scheduler``) take it from their environment:
# DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False.
WORKER_CONFIG = {"distributed.worker.profile.enabled": False}
BLAS_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "NUMBA_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


def _version() -> str:
    try:
        from importlib.metadata import version
        return version("windmill_fe")
    except Exception:  # not installed as a distribution (a source checkout)
        return "unknown"


# ----------------------------------------------------------------------------- storage

def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder, fsync'ed, then
    ``os.replace``: readers see the old file or the whole new one, never a part."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _json_default(v):
    import numpy as np
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    raise TypeError(f"not JSON serializable: {type(v).__name__}")


def _dumps(doc) -> str:
    return json.dumps(doc, indent=1, default=_json_default, allow_nan=True) + "\n"


def read_records(out_dir) -> dict[str, dict]:
    """The case records in DIR/cases (key -> record); unreadable files are ignored (they
    cannot exist: every file is written atomically)."""
    recs = {}
    folder = Path(out_dir) / CASES_DIR
    if not folder.is_dir():
        return recs
    for f in sorted(folder.glob("*.json")):
        try:
            rec = json.loads(f.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(rec, dict) and rec.get("key") == f.stem:
            recs[f.stem] = rec
    return recs


class _Lock:
    """An exclusive flock on DIR/.lock for the duration of a run."""

    def __init__(self, out_dir: Path):
        self.path = out_dir / ".lock"
        self.fh = None

    def __enter__(self):
        import fcntl
        self.fh = open(self.path, "a+")
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self.fh.close()
            raise ModelError(LocatedProblem("another windmill study run is using this folder",
                                            file=str(self.path.parent))) from None
        return self

    def __exit__(self, *exc):
        import fcntl
        fcntl.flock(self.fh, fcntl.LOCK_UN)
        self.fh.close()


# ----------------------------------------------------------------------------- result

@dataclass
class StudyResult:
    """The records of every case of a study (in case order), where they are, and counts."""

    study: Study
    out_dir: Path
    records: list[dict]
    ran: int = 0                  # cases run by this call (the others were on disk)
    status: str = "complete"      # complete | interrupted
    elapsed: float = 0.0
    counts: dict = field(default_factory=dict)

    @property
    def summary_path(self) -> Path:
        return self.out_dir / SUMMARY_FILE

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.records if r and r["status"] == "failed"]

    def values(self, name: str) -> list:
        """Extracted value ``name`` of every case (None where missing)."""
        return [(r or {}).get("values", {}).get(name) for r in self.records]

    def parameter(self, path: str) -> list:
        return [(r or {}).get("parameters", {}).get(path) for r in self.records]


def summary_rows(study: Study, records: list[dict]) -> tuple[list[str], list[dict]]:
    """(CSV header, rows) of the summary: parameters, extracted values, status, time."""
    value_names: list[str] = []
    for r in records:
        for k in (r or {}).get("values", {}):
            if k not in value_names:
                value_names.append(k)
    header = ["index", "key", *study.parameter_names, *value_names, "status", "elapsed_s",
              "message"]
    rows = []
    for i, r in enumerate(records):
        row = {"index": i, "key": study.key(i)}
        row.update({p: study.cases[i].get(p) for p in study.parameter_names})
        if r is None:
            row.update(status="pending", elapsed_s="", message="")
        else:
            for k in value_names:
                v = r["values"].get(k, "")
                row[k] = ";".join(map(str, v)) if isinstance(v, list) else v
            row.update(status=r["status"], elapsed_s=f"{r.get('elapsed', float('nan')):.3f}",
                       message=r.get("message", ""))
        rows.append(row)
    return header, rows


def write_summary(study: Study, records: list[dict], out_dir: Path) -> Path:
    header, rows = summary_rows(study, records)
    buf = _io.StringIO()
    w = csv.DictWriter(buf, fieldnames=header, lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    path = out_dir / SUMMARY_FILE
    write_atomic(path, buf.getvalue())
    return path


def _study_doc(study, records, status, counts) -> dict:
    return {"study": study.name, "source": study.source, "study_hash": study.hash,
            "model": study.model, "version": _version(), "status": status, "counts": counts,
            "parameters": study.parameter_names, "analysis": study.analysis,
            "extract": study.extract,
            "cases": [{"index": i, "key": study.key(i), "parameters": study.cases[i],
                       "status": "pending" if r is None else r["status"]}
                      for i, r in enumerate(records)]}


# ----------------------------------------------------------------------------- progress

class _Progress:
    """Cases done / running / failed with an ETA: tqdm on a terminal, else a plain log line
    on stderr at most every ``interval`` seconds (and at the end)."""

    def __init__(self, total, done0, enabled=None, interval=10.0):
        self.total, self.done, self.failed, self.running = total, done0, 0, 0
        self.t0, self.n0, self.last = time.monotonic(), done0, 0.0
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.interval = interval
        self.bar = None
        if self.enabled and sys.stderr.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=done0, unit="case", file=sys.stderr,
                            dynamic_ncols=True)

    def _eta(self) -> str:
        rate = (self.done - self.n0) / max(time.monotonic() - self.t0, 1e-9)
        if rate <= 0:
            return "?"
        s = (self.total - self.done) / rate
        return f"{int(s // 3600):d}:{int(s % 3600 // 60):02d}:{int(s % 60):02d}"

    def update(self, n_done=0, failed=0, running=None, force=False):
        self.done += n_done
        self.failed += failed
        if running is not None:
            self.running = running
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(n_done)
            self.bar.set_postfix(running=self.running, failed=self.failed, refresh=False)
            return
        now = time.monotonic()
        if force or now - self.last >= self.interval:
            self.last = now
            print(f"windmill study: {self.done}/{self.total} cases done, {self.running} "
                  f"running, {self.failed} failed, ETA {self._eta()}", file=sys.stderr,
                  flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            self.update(force=True)


# ----------------------------------------------------------------------------- execution

def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def _serial(specs):
    for i, spec in enumerate(specs):
        yield run_case(spec), int(i + 1 < len(specs))


def _dask(specs, workers, scheduler, retries):
    """Yield (record, running count) as the cases finish on a Dask cluster."""
    import logging

    import dask
    from distributed import Client, LocalCluster, as_completed
    cluster = None
    with dask.config.set({"distributed.scheduler.allowed-failures": int(retries),
                          "distributed.worker.daemon": False,
                          **WORKER_CONFIG}):
        if scheduler:
            try:
                client = Client(scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise ModelError(LocatedProblem(f"cannot connect to the Dask scheduler: {exc}",
                                                file=f"--scheduler {scheduler}")) from None
        else:
            cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1,
                                   processes=True, dashboard_address=":0",
                                   silence_logs=logging.ERROR, env=dict(BLAS_ENV))
            client = Client(cluster)
    try:
        nthreads = max(1, sum(client.nthreads().values()))
        futures = [client.submit(run_case, spec, key=f"windmill-case-{spec['key']}",
                                 retries=int(retries), pure=False) for spec in specs]
        by_key = {f.key: s for f, s in zip(futures, specs)}
        pending = len(futures)
        try:
            for fut in as_completed(futures):
                pending -= 1
                try:
                    rec = fut.result()
                except Exception as exc:  # KilledWorker after the retries, a lost task ...
                    spec = by_key[fut.key]
                    rec = {"key": spec["key"], "index": spec["index"],
                           "parameters": spec["parameters"], "status": "failed",
                           "message": f"task failed after {retries} retries: "
                                      f"{type(exc).__name__}: {exc}",
                           "values": {}, "elapsed": float("nan"), "cpu": float("nan"),
                           "host": "", "pid": 0}
                fut.release()
                yield rec, min(pending, nthreads)
        finally:
            for f in futures:
                if not f.done():
                    f.cancel()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_study(study, out_dir, *, workers: int | None = None, scheduler: str | None = None,
              retries: int = 2, force: bool = False, progress: bool | None = None,
              max_cases: int | None = None) -> StudyResult:
    """Run (or resume) a study into ``out_dir``.

    Parameters
    ----------
    study
        A :class:`Study` or a study file path (validated by :func:`load_study`).
    out_dir
        Output folder (created); a folder of a different study file is refused unless
        ``force`` (then every case whose key changed runs again; the others are kept).
    workers
        0: in this process, one case after the other; N >= 1: a LocalCluster of N processes
        (default: the machine's cores). Ignored with ``scheduler``.
    scheduler
        Address of a running Dask scheduler (``tcp://host:port``).
    retries
        Dask retries per case (a killed worker, an exception in the task).
    max_cases
        Run at most this many of the missing cases (the rest stays pending).

    Returns the :class:`StudyResult` (every case's record or None if still pending).
    """
    if not isinstance(study, Study):
        study = load_study(study)
    if workers is None:
        workers = _default_workers()
    if int(workers) < 0:
        raise ModelError(f"--workers must be >= 0, got {workers}")
    if int(retries) < 0:
        raise ModelError(f"--retries must be >= 0, got {retries}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ModelError(LocatedProblem("the output folder is a file", file=str(out)))
    out.mkdir(parents=True, exist_ok=True)
    (out / CASES_DIR).mkdir(exist_ok=True)
    t0 = time.perf_counter()
    with _Lock(out):
        sf = out / STUDY_FILE
        if sf.is_file() and not force:
            try:
                old = json.loads(sf.read_text())
            except ValueError:
                old = {}
            if old.get("study_hash") != study.hash:
                raise ModelError(LocatedProblem(
                    f"{out} holds the results of a different study file ({old.get('source')}, "
                    f"hash {str(old.get('study_hash'))[:12]}…; this one {study.hash[:12]}…): "
                    "use --force to reuse the folder or a new -o DIR", file=study.source))
        for tmp in (out / CASES_DIR).glob(".*.tmp"):  # left by a run killed mid-write
            tmp.unlink(missing_ok=True)
        have = read_records(out)
        keys = [study.key(i) for i in range(len(study.cases))]
        records = [have.get(k) for k in keys]
        todo = [i for i, r in enumerate(records) if r is None]
        if max_cases is not None:
            todo = todo[:int(max_cases)]
        counts = {"total": len(keys), "done": 0, "failed": 0, "pending": 0}

        def count():
            counts.update(done=sum(r is not None and r["status"] == "done" for r in records),
                          failed=sum(r is not None and r["status"] == "failed"
                                     for r in records),
                          pending=sum(r is None for r in records))
            return counts

        write_atomic(sf, _dumps(_study_doc(study, records, "running", count())))
        bar = _Progress(len(keys), len(keys) - len(todo) if max_cases is None
                        else len(keys) - counts["pending"], enabled=progress)
        specs = [study.case_spec(i) for i in todo]
        status, ran = "complete", 0
        stream = _serial(specs) if (int(workers) == 0 and not scheduler) else \
            _dask(specs, workers, scheduler, retries)
        try:
            for rec, running in stream:
                i = rec["index"]
                if records[i] is not None:   # never stored twice
                    continue
                write_atomic(out / CASES_DIR / f"{rec['key']}.json", _dumps(rec))
                records[i] = rec
                ran += 1
                bar.update(1, failed=int(rec["status"] == "failed"), running=running)
        except KeyboardInterrupt:
            status = "interrupted"
        finally:
            try:
                stream.close()   # stops the cluster / disconnects now, not at garbage collection
            except KeyboardInterrupt:
                status = "interrupted"
            bar.close()
            count()
            if counts["pending"] and status == "complete":
                status = "incomplete"
            write_summary(study, records, out)
            write_atomic(sf, _dumps(_study_doc(study, records, status, counts)))
    res = StudyResult(study, out, records, ran=ran, status=status,
                      elapsed=time.perf_counter() - t0, counts=dict(counts))
    if status == "interrupted":
        raise KeyboardInterrupt
    return res


def load_study_result(out_dir) -> tuple[dict, list[dict]]:
    """(study.json document, case records in case order — None for pending cases) of DIR."""
    out = Path(out_dir)
    sf = out / STUDY_FILE
    if not sf.is_file():
        raise ModelError(LocatedProblem(f"not a study folder (no {STUDY_FILE})", file=str(out)))
    doc = json.loads(sf.read_text())
    recs = read_records(out)
    return doc, [recs.get(c["key"]) for c in doc["cases"]]


__all__ = ["run_study", "StudyResult", "load_study_result", "read_records", "write_summary",
           "write_atomic", "summary_rows", "ConvergenceError"]
