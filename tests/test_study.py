"""windmill study (issue 20): study files, case generation, in-process runs, storage, resume.

The references are independent of the study machinery: case values are compared with direct
calls of the library (continue_branch on the model loaded with the same --set overrides), case
counts with the grid sizes, sample sets with scipy.stats.qmc itself.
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

import numpy as np
import pytest

from windmill_fe.errors import ModelError
from windmill_fe.studies import load_study, read_records, run_study

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "studies"
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg"}

#: 12 cheap HBM cases (a short speed range, 3 harmonics) for the crash / resume tests
TWELVE = """\
name: twelve
model: jeffcott_4dof
parameters:
  grid:
    elements[3].mu: [0.05, 0.1, 0.15, 0.2]
    elements[3].clearance: [1.5, 2.0, 2.5]
analysis:
  continuation: {method: hbm, harmonics: 3, from: 0.7, to: 1.0, max_points: 60}
extract: [max_amplitude, contact_range, folds, first_unstable_speed]
"""


def same_values(a: dict, b: dict) -> bool:
    """Equal to 1e-12 (relative) — the issue's 'identical numbers' — NaN equal to NaN."""
    if set(a) != set(b):
        return False
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, str) or isinstance(y, str):
            if x != y:
                return False
        elif not np.allclose(np.asarray(x, float), np.asarray(y, float), rtol=1e-12,
                             atol=0.0, equal_nan=True):
            return False
    return True


def _write(tmp_path, text, name="study.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


# ----------------------------------------------------------------------------- validation

BAD = """\
name: bad
model: jeffcott_4dof
parameters:
  grid:
    elements[3].mu: [0.1, 0.2]
  zipp: {}
analysis:
  continuation: {method: hbx, from: 0.5}
extract: [folds, whirl]
"""


def test_bad_study_file_located_errors_nothing_run(tmp_path):
    p = _write(tmp_path, BAD)
    out = tmp_path / "out"
    with pytest.raises(ModelError) as ei:
        run_study(p, out, workers=0)
    text = str(ei.value)
    # every problem, each at its line:column
    assert f"{p}:6:3: parameters.zipp: unknown key 'zipp'" in text
    assert "did you mean 'zip'" in text
    assert f"{p}:8:26: analysis.continuation.method" in text
    assert "analysis.continuation needs 'to'" in text
    assert f"{p}:9:18: extract[1]: 'whirl' needs one of the analyses" in text
    assert not out.exists()  # nothing run, nothing written


def test_bad_case_value_located_at_the_parameter(tmp_path):
    p = _write(tmp_path, TWELVE.replace("elements[3].clearance: [1.5, 2.0, 2.5]",
                                        "elements[9].clearance: [1.5, 2.0, 2.5]"))
    with pytest.raises(ModelError) as ei:
        load_study(p)
    assert f"{p}:6:5: parameters.grid.elements[9].clearance: case 0" in str(ei.value)
    assert "index 9 out of range (4 elements)" in str(ei.value)


def test_bad_study_file_cli_exit_2(tmp_path):
    p = _write(tmp_path, BAD)
    r = subprocess.run([sys.executable, "-m", "windmill_fe.cli", "study", str(p), "-o",
                        str(tmp_path / "o"), "--workers", "0"], capture_output=True, text=True,
                       env=ENV, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "parameters.zipp" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- cases

def test_case_generation_grid_zip_list_and_qmc(tmp_path):
    from scipy.stats import qmc
    text = """\
model: jeffcott_4dof
parameters:
  grid:
    elements[3].mu: [0.1, 0.2]
    elements[3].k_c: {from: 10, to: 1000, n: 3, log: true}
  zip:
    elements[1].k: [1.0, 1.1]
    elements[1].c: [0.1, 0.2]
  sample:
    method: lhs
    n: 5
    seed: 7
    ranges:
      elements[3].clearance: [1.0, 3.0]
analysis:
  modal: {}
"""
    st = load_study(_write(tmp_path, text))
    assert len(st.cases) == 2 * 3 * 2 * 5       # the product of the blocks
    assert st.parameter_names == ["elements[3].mu", "elements[3].k_c", "elements[1].k",
                                  "elements[1].c", "elements[3].clearance"]
    kc = sorted({c["elements[3].k_c"] for c in st.cases})
    assert np.allclose(kc, [10.0, 100.0, 1000.0], rtol=1e-14)   # log range
    assert {(c["elements[1].k"], c["elements[1].c"]) for c in st.cases} == {(1.0, 0.1),
                                                                           (1.1, 0.2)}
    lhs = 1.0 + 2.0 * qmc.LatinHypercube(d=1, seed=7).random(5)[:, 0]  # scipy's own samples
    got = [c["elements[3].clearance"] for c in st.cases[:5]]
    assert np.array_equal(got, lhs)
    assert len({st.key(i) for i in range(len(st.cases))}) == len(st.cases)  # distinct files


# ----------------------------------------------------------------------------- running

@pytest.fixture(scope="module")
def twelve_reference(tmp_path_factory):
    """The 12-case study run uninterrupted, in this process."""
    d = tmp_path_factory.mktemp("twelve")
    p = d / "twelve.yaml"
    p.write_text(TWELVE)
    res = run_study(p, d / "ref", workers=0, progress=False)
    return p, res


def test_serial_run_matches_direct_library_calls(twelve_reference):
    from windmill_fe import io
    from windmill_fe.system.assembly import assemble
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.solvers.base import Parameter
    from windmill_fe.solvers.continuation import continue_branch
    from windmill_fe.solvers.hbm import HarmonicBalance
    p, res = twelve_reference
    assert res.counts == {"total": 12, "done": 12, "failed": 0, "pending": 0}
    i = 5
    rec = res.records[i]
    sets = [f"{k}={v}" for k, v in rec["parameters"].items()]
    problem = NonlinearProblem(assemble(io.load_model("jeffcott_4dof", overrides=sets)))
    br = continue_branch(HarmonicBalance(problem, harmonics=3, parameter=Parameter.speed()),
                         0.7, 1.0, max_points=60, progress=False)
    assert rec["values"]["max_amplitude.rotor"] == float(br.amplitudes[:, 0].max())
    assert rec["values"]["branch_points"] == br.n_points
    # CSV: one row per case, in case order, values as stored
    rows = list(csv.DictReader(open(res.summary_path)))
    assert len(rows) == 12
    assert float(rows[i]["max_amplitude.rotor"]) == rec["values"]["max_amplitude.rotor"]
    assert rows[i]["status"] == "done"
    doc = json.loads((res.out_dir / "study.json").read_text())
    assert doc["status"] == "complete" and len(doc["cases"]) == 12
    assert doc["study_hash"] == res.study.hash


def test_rerun_skips_done_cases_and_changed_study_refused(twelve_reference, tmp_path):
    p, res = twelve_reference
    again = run_study(p, res.out_dir, workers=0, progress=False)
    assert again.ran == 0 and again.counts["done"] == 12
    changed = _write(tmp_path, TWELVE.replace("max_points: 60", "max_points: 61"))
    with pytest.raises(ModelError, match="different study file.*--force"):
        run_study(changed, res.out_dir, workers=0, progress=False)
    # --force with a file whose cases did not change (only the name): nothing runs again
    renamed = _write(tmp_path, TWELVE.replace("name: twelve", "name: twelve_renamed"), "r.yaml")
    forced = run_study(renamed, res.out_dir, workers=0, progress=False, force=True)
    assert forced.ran == 0 and forced.counts["done"] == 12
    assert json.loads((res.out_dir / "study.json").read_text())["study"] == "twelve_renamed"
    run_study(p, res.out_dir, workers=0, progress=False, force=True)  # back to the original


def test_numerical_failure_recorded_study_goes_on(tmp_path):
    # max_points: 3 cannot reach the end of the range: the branch stops (status max_points)
    text = TWELVE.replace("max_points: 60", "max_points: 3").replace(
        "[0.05, 0.1, 0.15, 0.2]", "[0.1]").replace("[1.5, 2.0, 2.5]", "[2.0]")
    res = run_study(_write(tmp_path, text), tmp_path / "o", workers=0, progress=False)
    assert res.counts["failed"] == 1
    assert "max_points" in res.records[0]["message"]
    r = subprocess.run([sys.executable, "-m", "windmill_fe.cli", "study",
                        str(tmp_path / "study.yaml"), "-o", str(tmp_path / "o"),
                        "--workers", "0", "--quiet"], capture_output=True, text=True, env=ENV,
                       timeout=120)
    assert r.returncode == 3, r.stderr          # failed cases: exit 3, nothing re-run
    assert "1 of 1 cases failed" in r.stderr


def _cli(study, out, *extra):
    return [sys.executable, "-m", "windmill_fe.cli", "study", str(study), "-o", str(out),
            "--quiet", *extra]


def _wait_for(pred, timeout):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.05)
    return False


def test_crash_and_resume_every_case_once(twelve_reference, tmp_path):
    p, ref = twelve_reference
    out = tmp_path / "crash"
    proc = subprocess.Popen(_cli(p, out, "--workers", "0"), env=ENV)
    cases = out / "cases"
    try:
        assert _wait_for(lambda: cases.is_dir() and len(list(cases.glob("*.json"))) >= 3, 240)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    n_before = len(list(cases.glob("*.json")))
    assert 3 <= n_before < 12, n_before
    r = subprocess.run(_cli(p, out, "--workers", "0", "--json"), env=ENV, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["ran"] == 12 - n_before       # nothing ran twice
    files = list(cases.glob("*"))
    assert len(files) == 12 and all(f.suffix == ".json" for f in files)
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert len(rows) == 12 and len({r["key"] for r in rows}) == 12
    got = read_records(out)
    for rec in ref.records:
        assert same_values(got[rec["key"]]["values"], rec["values"]), rec["parameters"]


KILL_IN_WRITE = """\
import os, sys, time
real = os.replace
def blocking_replace(src, dst):
    done = [f for f in os.listdir(os.path.dirname(dst)) if f.endswith(".json")]
    if "cases" in str(dst) and len(done) >= 3:
        open(sys.argv[3], "w").close()      # tell the test we are inside the write
        time.sleep(600)
    return real(src, dst)
os.replace = blocking_replace
from windmill_fe.studies import run_study
run_study(sys.argv[1], sys.argv[2], workers=0, progress=False)
"""


def test_kill_during_a_case_write_leaves_no_partial_file(twelve_reference, tmp_path):
    p, ref = twelve_reference
    out, flag = tmp_path / "w", tmp_path / "in_write"
    script = _write(tmp_path, KILL_IN_WRITE, "kill_in_write.py")
    proc = subprocess.Popen([sys.executable, str(script), str(p), str(out), str(flag)],
                            env=ENV)
    try:
        assert _wait_for(flag.exists, 240)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    cases = out / "cases"
    tmp_files = list(cases.glob(".*.tmp"))
    assert len(tmp_files) == 1                  # the interrupted write ...
    for f in cases.glob("*.json"):              # ... never shows as a case file
        json.loads(f.read_text())
    n = len(list(cases.glob("*.json")))
    assert n == 3, n
    res = run_study(p, out, workers=0, progress=False)
    assert res.ran == 12 - n and not list(cases.glob(".*.tmp"))
    assert len(list(cases.glob("*.json"))) == 12
    for rec in ref.records:
        assert same_values(read_records(out)[rec["key"]]["values"], rec["values"])


def test_study_plot_category_and_heat_map(twelve_reference, tmp_path):
    from windmill_fe.studies.table import plot_study, study_table
    p, ref = twelve_reference
    names, values, params = study_table(ref.out_dir)
    assert names == ["elements[3].mu", "elements[3].clearance"]
    assert values["max_amplitude.rotor"] == ref.values("max_amplitude.rotor")
    fig = plot_study(ref.out_dir, "max_amplitude.rotor")
    mesh = fig.axes[0].collections[0]
    Z = np.asarray(mesh.get_array()).reshape(3, 4)   # rows: clearance, columns: mu
    assert Z[0, 0] == ref.records[0]["values"]["max_amplitude.rotor"]  # mu 0.05, h 1.5
    assert Z[2, 3] == ref.records[11]["values"]["max_amplitude.rotor"]  # mu 0.2, h 2.5
    r = subprocess.run([sys.executable, "-m", "windmill_fe.cli", "plot", str(ref.out_dir),
                        "--kind", "study", "--output", "branch_status", "-o",
                        str(tmp_path / "s.png")], env=ENV, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "s.png").stat().st_size > 1000


def test_shipped_examples_validate():
    for f in sorted(EXAMPLES.glob("*.yaml")):
        if f.name.endswith("_model.yaml"):
            continue
        st = load_study(f)
        assert st.cases, f


# ----------------------------------------------------------------------------- extraction

def test_nonsynchronous_content_closed_form():
    from windmill_fe.studies.analysis import nonsynchronous_content
    phi = np.linspace(0.0, 10 * np.pi, 2000, endpoint=False)   # 5 revolutions
    sync = (2.0 + 1j) * np.exp(1j * phi) + 0.4 * np.exp(-2j * phi) + 0.1
    # 0.3 e^{-0.4 i φ} completes 2 cycles: orthogonal to every e^{ikφ} on this record, so the
    # content is exactly 0.3 / |2 + i| (to rounding)
    r = sync + 0.3 * np.exp(-0.4j * phi)
    assert abs(nonsynchronous_content(phi, r, phi) - 0.3 / abs(2 + 1j)) < 1e-12
    assert nonsynchronous_content(phi, sync, phi) < 1e-13


def test_time_case_without_contact_is_the_linear_forward_whirl(tmp_path):
    text = """\
model: jeffcott_4dof
parameters:
  list:
    - elements[3].clearance: 100.0
analysis:
  time: {speed: 0.5, revolutions: 6, method: LSODA, rtol: 1.0e-6, atol: 1.0e-9, tail: 0.5}
"""
    res = run_study(_write(tmp_path, text), tmp_path / "o", workers=0, progress=False)
    v = res.records[0]["values"]
    # closed form of the rotor's unbalance response (k = m = 1, c = 0.1, m e = 1, eq 2.12):
    # |Ω² / (k − Ω² + i c Ω)| — the 'linear' initial state has no transient; rtol 1e-6 of the
    # integrator and 32 samples per revolution of the max bound the error by 1e-3
    omega = 0.5
    ref = omega ** 2 / abs(1 - omega ** 2 + 0.1j * omega)
    assert abs(v["max_amplitude.rotor"] - ref) < 1e-3 * ref
    assert v["whirl"] == "forward" and v["regime"] == "stable forward whirl"
    # the dominant frequency is the 1x forward line, within one FFT bin of 3 revolutions
    assert abs(v["whirl_frequency"] - omega) < omega / 3
    assert v["subharmonic"] < 1e-3      # a synchronous orbit: nothing non-synchronous


def test_ctrl_c_keeps_finished_cases_and_marks_the_study_interrupted(twelve_reference,
                                                                     tmp_path):
    p, ref = twelve_reference
    out = tmp_path / "int"
    proc = subprocess.Popen(_cli(p, out, "--workers", "0"), env=ENV,
                            stderr=subprocess.DEVNULL)
    try:
        assert _wait_for(lambda: len(list((out / "cases").glob("*.json"))) >= 2, 240)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=120)
    assert proc.returncode in (130, -signal.SIGINT)
    doc = json.loads((out / "study.json").read_text())
    n = len(list((out / "cases").glob("*.json")))
    assert doc["status"] == "interrupted" and 2 <= n < 12
    assert doc["counts"]["pending"] == 12 - n
    assert len(list(csv.DictReader(open(out / "summary.csv")))) == 12   # pending rows too
