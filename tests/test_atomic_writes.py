"""Nothing half-written (issue 15 item 5): every file is written to a temporary file in the
target folder and renamed when complete; ``windmill run`` writes ``manifest.json`` last and
invalidates an old folder first. The kill tests SIGKILL real processes at random moments
(seeded) and check that every file left behind loads and that no report names the wrong
model."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from windmill_fe import load_model
from windmill_fe.cli.main import main
from windmill_fe.io.atomic import atomic_path, is_partial, save_figure, write_json, write_text
from windmill_fe.io.runfolder import read_manifest
from windmill_fe.model import model_hash
from windmill_fe.results import Modes, load_result

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg",
       "PYTHONPATH": str(ROOT)}


def _modes(n=3, fill=1.0):
    return Modes(speed=fill, eigenvalues=np.full(2, -0.1 + 10j), shapes=np.full((n, 2), fill),
                 dofs=[(i, "uy") for i in range(n)], whirl=["forward", "backward"],
                 whirl_index=np.array([1.0, -1.0]))


def _partials(folder):
    return [p for p in Path(folder).iterdir() if is_partial(p)]


# ----------------------------------------------------------------------------- the helper

@pytest.mark.parametrize("exc", [RuntimeError, KeyboardInterrupt])
def test_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, exc):
    target = tmp_path / "a.txt"
    target.write_text("old")
    with pytest.raises(exc):
        with atomic_path(target) as tmp:
            assert tmp.parent == tmp_path and tmp.suffix == ".txt" and is_partial(tmp)
            tmp.write_text("half")
            raise exc("stop")
    assert target.read_text() == "old" and not _partials(tmp_path)
    write_text(target, "new")
    assert target.read_text() == "new" and not _partials(tmp_path)
    # the permissions of a plain open(), not mkstemp's 0600
    mask = os.umask(0)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask
    write_json(tmp_path / "x.json", {"a": [1, 2]})
    assert json.loads((tmp_path / "x.json").read_text()) == {"a": [1, 2]}


def test_save_figure_keeps_format_by_suffix(tmp_path):
    from matplotlib.figure import Figure
    fig = Figure()
    fig.subplots().plot([0, 1])
    p = save_figure(fig, tmp_path / "f.png", dpi=30)
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert save_figure(fig, tmp_path / "f.pdf").read_bytes()[:5] == b"%PDF-"
    assert not _partials(tmp_path)


def test_interrupted_save_keeps_the_previous_result(tmp_path, monkeypatch):
    """A save that dies in the middle of np.savez (here: KeyboardInterrupt after half the
    archive) leaves the previous complete file; the old code truncated it first."""
    path = _modes(fill=1.0).save(tmp_path / "r.npz")
    real = np.savez

    def dying_savez(fh, **arrays):
        real(fh, **arrays)
        fh.truncate(fh.tell() // 2)
        raise KeyboardInterrupt
    monkeypatch.setattr(np, "savez", dying_savez)
    with pytest.raises(KeyboardInterrupt):
        _modes(fill=2.0).save(path)
    monkeypatch.setattr(np, "savez", real)
    assert load_result(path) == _modes(fill=1.0)
    assert not _partials(tmp_path)


# ----------------------------------------------------------------------------- SIGKILL

def _kill_after(cmd, delay, cwd):
    proc = subprocess.Popen(cmd, cwd=cwd, env=ENV, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        proc.wait(timeout=delay)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    return proc.returncode


def test_sigkill_during_repeated_saves_never_leaves_a_broken_file(tmp_path):
    """A process saving two different 32 MB results over one path in a loop is SIGKILLed at
    5 random moments: the file left always loads and is one of the two complete results
    (the old code, open(path, "wb") + savez, left a truncated archive at each of 4 kills)."""
    script = textwrap.dedent(f"""
        import sys, numpy as np
        from windmill_fe.results import Modes
        n = 2_000_000
        r = [Modes(speed=float(k), eigenvalues=np.full(2, -0.1 + 10j),
                   shapes=np.full((n, 2), float(k)), dofs=[(0, "uy")],
                   whirl=["forward", "backward"], whirl_index=np.array([1.0, -1.0]))
             for k in (1, 2)]
        r[0].save(sys.argv[1])
        print("ready", flush=True)
        k = 0
        while True:
            k ^= 1
            r[k].save(sys.argv[1])
    """)
    path = tmp_path / "r.npz"
    rng = np.random.default_rng(5)
    proc = None
    for delay in rng.uniform(0.05, 0.6, 5):
        proc = subprocess.Popen([sys.executable, "-c", script, str(path)], env=ENV,
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        assert proc.stdout.readline().strip() == "ready"  # the loop of saves has started
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        r = load_result(path)
        assert r.speed in (1.0, 2.0) and float(r.shapes[-1, 1]) == r.speed
    # what a killed writer leaves is a hidden temporary file, never the target
    assert all(is_partial(p) for p in tmp_path.iterdir() if p != path)


def test_sigkill_of_continue_o_never_leaves_a_broken_branch(tmp_path):
    out = tmp_path / "branch.npz"
    base = [sys.executable, "-m", "windmill_fe.cli", "continue", "jeffcott_4dof", "--from",
            "0.5"]
    t0 = time.perf_counter()
    assert _kill_after(base + ["--to", "0.8", "-o", str(out)], 120, tmp_path) == 0
    full = time.perf_counter() - t0
    old = load_result(out)
    assert old.parameters[-1] == pytest.approx(0.8)
    rng = np.random.default_rng(15)
    for delay in rng.uniform(0.3, 1.5, 4) * full:
        _kill_after(base + ["--to", "1.5", "-o", str(out)], delay, tmp_path)
        br = load_result(out)  # never a truncated file
        assert br.parameters[-1] in (pytest.approx(0.8), pytest.approx(1.5))


def _check_run_folder(folder, new_model):
    """The invariants of a run folder after a kill: every result file loads; the manifest (if
    any) says which model; a complete manifest lists exactly the files there with their
    hashes; the summary never names another model than the manifest."""
    import hashlib
    folder = Path(folder)
    man = read_manifest(folder)
    for p in folder.glob("*.npz"):
        if not is_partial(p):
            load_result(p)
    summary = folder / "summary.txt"
    if man is None:
        assert not summary.exists()
        return None
    assert man["status"] in ("running", "complete")
    if man["status"] == "running":
        assert man["model"]["name"] == new_model.name
        assert man["model"]["hash"] == model_hash(new_model)
    if summary.exists():
        assert f"model {man['model']['name']} " in summary.read_text()
    if man["status"] == "complete":
        names = {f["name"] for f in man["files"]}
        assert "summary.txt" in names
        for f in man["files"]:
            data = (folder / f["name"]).read_bytes()
            assert hashlib.sha256(data).hexdigest() == f["sha256"]
        for p in folder.glob("*.npz"):
            assert load_result(p).model_hash == man["model"]["hash"]
    return man


@pytest.mark.slow
def test_sigkill_of_run_over_another_models_folder(tmp_path):
    """``windmill run jeffcott_4dof -o DIR`` over a complete run of rig_shaft_free_free,
    SIGKILLed at 5 random moments: the folder never holds a broken file, a summary naming
    the wrong model or a manifest claiming completeness it lacks."""
    out = tmp_path / "out"
    assert main(["run", "rig_shaft_free_free", "-o", str(out)]) == 0
    old_model, new_model = load_model("rig_shaft_free_free"), load_model("jeffcott_4dof")
    man = _check_run_folder(out, old_model)
    assert man["status"] == "complete" and man["model"]["name"] == "rig_shaft_free_free"
    cmd = [sys.executable, "-m", "windmill_fe.cli", "run", "jeffcott_4dof", "-o", str(out)]
    assert _kill_after(cmd, 300, tmp_path) == 0   # warm-up: a cold numba cache compiles here
    t0 = time.perf_counter()
    assert _kill_after(cmd, 300, tmp_path) == 0
    full = time.perf_counter() - t0   # a warm run: the kills below land inside the next ones
    man = _check_run_folder(out, new_model)
    assert man["status"] == "complete" and man["model"]["hash"] == model_hash(new_model)
    # back to the other model's output, then kill runs of the new one part-way
    assert main(["run", "rig_shaft_free_free", "-o", str(out)]) == 0
    rng = np.random.default_rng(7)
    seen = set()
    for delay in np.sort(rng.uniform(0.15, 0.95, 5)) * full:
        _kill_after(cmd, delay, tmp_path)
        man = _check_run_folder(out, new_model)
        seen.add(None if man is None else (man["model"]["name"], man["status"]))
    assert ("jeffcott_4dof", "running") in seen  # some kills did land mid-run


def test_run_manifest_complete_and_interrupted(tmp_path, monkeypatch):
    out = tmp_path / "out"
    (out).mkdir()
    (out / "mine.txt").write_text("a user's file")
    assert main(["run", "rig_shaft_free_free", "-o", str(out)]) == 0
    model = load_model("rig_shaft_free_free")
    man = _check_run_folder(out, model)
    assert man["status"] == "complete" and man["model"]["hash"] == model_hash(model)
    assert man["settings"]["modes"] == 6 and man["package_version"]
    assert {"summary.txt", "modes_0.npz", "campbell.npz", "campbell.png"} <= \
        {f["name"] for f in man["files"]}
    assert (out / "mine.txt").read_text() == "a user's file"  # not ours: left alone
    # an interrupt during the run (Ctrl-C / SIGTERM -> KeyboardInterrupt) marks it
    import windmill_fe.linear as linear

    def interrupted(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(linear, "campbell", interrupted)
    with pytest.raises(KeyboardInterrupt):
        from windmill_fe.cli.main import build_parser, cmd_run
        cmd_run(build_parser().parse_args(["run", "jeffcott_4dof", "-o", str(out)]))
    man = read_manifest(out)
    assert man["status"] == "interrupted" and man["model"]["name"] == "jeffcott_4dof"
    assert [f["name"] for f in man["files"]] == ["modes_0.npz"]
    assert not (out / "summary.txt").exists() and not (out / "campbell.npz").exists()
    assert load_result(out / "modes_0.npz").model_hash == model_hash(load_model("jeffcott_4dof"))


def test_run_into_an_unwritable_place_is_bad_input_before_computing(tmp_path, capsys,
                                                                     monkeypatch):
    import windmill_fe.linear as linear

    def never(*a, **k):
        raise AssertionError("an analysis ran before the output folder was checked")
    monkeypatch.setattr(linear, "modal", never)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["run", "rig_shaft_free_free", "-o", str(blocker / "out")]) == 2
    err = capsys.readouterr().err
    # the command-line check (cli_args.check_output_dir) names the option, the folder and why
    assert "-o/--output" in err and str(blocker / "out") in err and "is a file" in err
    assert blocker.read_text() == "x"
