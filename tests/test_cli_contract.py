"""The command-line contract (issue 15 items 2-4, 7; issue 14 item 7): every bad invocation or
file gives exit code 2 (bad input) or 3 (solver failure) with a message naming the place, never
a traceback, fast; interrupts give 130 and keep the partial work; a branch that stops early is
exit 3 with its partial result written.

The corpus (>= 150 cases) runs IN-PROCESS through ``windmill_fe.cli.main.main`` (one test), a handful
through the real ``windmill`` executable."""
import math
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from windmill_fe.cli import common as cli_args
from windmill_fe.cli.main import main

#: each case must be answered within this (issue 15: "within 30 s each")
CASE_SECONDS = 30.0

# models shipped without an unbalance (a linear unbalance response has nothing to excite)
NO_UNBALANCE = ("impact_bar", "rig_shaft_collets_masses", "rig_shaft_collets_reference",
                "rig_shaft_free_free", "two_rings", "rig_shaft_collets_thick",
                "rig_shaft_collets_masses_E")
# shipped models without a nonlinear element (continue has nothing to continue)
LINEAR_MODELS = ("impact_bar", "rig_shaft_free_free", "rig_shaft_collets_reference")


def run_inprocess(argv, capsys):
    """(exit code, stdout, stderr, seconds) of ``windmill argv`` run in this process."""
    t0 = time.perf_counter()
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse refusals
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err, time.perf_counter() - t0


# ----------------------------------------------------------------------------- fixtures

@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A folder with a regular file, a sub-folder, a valid Modes result and bad result files."""
    from windmill_fe import io
    from windmill_fe.system.assembly import assemble
    from windmill_fe.linear import modal
    d = tmp_path_factory.mktemp("cli_contract")
    (d / "afile").write_text("not a folder\n")
    (d / "adir").mkdir()
    good = d / "modes.npz"
    modal(assemble(io.load_model("jeffcott_4dof")), 0.0, 4).save(good)
    raw = good.read_bytes()
    bad = {}
    bad["empty"] = b""
    bad["text"] = b"hello, I am not an archive\n"
    bad["random"] = np.random.default_rng(0).bytes(4096)
    bad["truncated_half"] = raw[: len(raw) // 2]
    bad["truncated_tail"] = raw[:-40]
    bad["zip_header_only"] = raw[:30]
    for name, data in bad.items():
        (d / f"{name}.npz").write_bytes(data)
    np.savez(d / "foreign.npz", x=np.arange(3))            # an npz, not a result
    np.savez(d / "objects.npz", a=np.array([{"k": 1}], dtype=object))  # pickled objects
    with zipfile.ZipFile(d / "zip_text.npz", "w") as z:    # a zip whose member is not .npy
        z.writestr("__meta__.npy", "not an npy member")
    # forged: a valid archive whose metadata names an unknown result type / is not JSON
    with np.load(good) as f:
        arrays = {k: f[k] for k in f.files}
    meta = bytes(arrays["__meta__"]).decode()
    arrays_forged = dict(arrays, __meta__=np.frombuffer(
        meta.replace('"type": "Modes"', '"type": "Evil"').encode(), np.uint8))
    np.savez(d / "forged_type.npz", **arrays_forged)
    np.savez(d / "forged_json.npz", **dict(arrays, __meta__=np.frombuffer(b"{not json",
                                                                          np.uint8)))
    np.savez(d / "forged_fields.npz", **dict(arrays, __meta__=np.frombuffer(
        meta.replace('"fields"', '"fieldz"').encode(), np.uint8)))
    np.savez(d / "forged_arrays.npz", **{k: (v if k == "__meta__" else np.array(["x"]))
                                          for k, v in arrays.items()})
    # a header that asks for ~93 GiB in a file of a few hundred bytes
    hdr = ("{'descr': '<f8', 'fortran_order': False, 'shape': (100000, 125000), }"
           .ljust(117) + "\n").encode()
    with zipfile.ZipFile(d / "bomb_header.npz", "w") as z:
        z.writestr("a_eigenvalues.npy", b"\x93NUMPY\x01\x00" + len(hdr).to_bytes(2, "little")
                   + hdr + b"\0" * 64)
        z.writestr("__meta__.npy", (d / "modes.npz").read_bytes()[:0] or b"")
    return d


def _corpus(d: Path):
    """(argv, exit code, text the message must contain) for every bad invocation."""
    F = str(d / "afile")
    D = str(d / "adir")
    M = str(d / "modes.npz")
    C = []

    def add(code, must, *argv):
        C.append((list(argv), code, must))

    # ---------------------------------------------------------------- A. malformed arguments
    for v in ("nan", "inf", "-inf", "1e300", "abc", "3000rpx", "1e7"):
        add(2, "--speed", "modal", "jeffcott_4dof", "--speed", v)
    for v in ("0", "-3", "abc", "1.5", "100000"):
        add(2, "--modes", "modal", "jeffcott_4dof", "--modes", v)
        add(2, "--modes", "campbell", "jeffcott_4dof", "--modes", v)
    for v in ("0", "-1"):
        add(2, "--modes", "run", "jeffcott_4dof", "--modes", v, "-o", str(d / "runout"))
    for v in ("0:1:0", "0:1:1", "0:1:-5", "0:1", "0:1:2:3", "1:1:5", "0:nan:5", "0:inf:5",
              "a:b:3", "0:1:2.5", "0:1:1000000", "nan", "0:1e300:3"):
        add(2, "--speeds", "campbell", "jeffcott_4dof", "--speeds", v)
    add(2, "more than", "campbell", "jeffcott_4dof", "--speeds", "0:1:60000", "--speeds",
        "1:2:60000")
    for v in ("0:1:0", "nan", "inf:1:3"):
        add(2, "--speeds", "response", "jeffcott_4dof", "--speeds", v)
    for v in ("0", "-1", "nan", "inf", "x"):
        add(2, "--orders", "campbell", "jeffcott_4dof", "--orders", v)
    cont = ["continue", "jeffcott_4dof"]
    for v in ("nan", "inf", "-inf", "abc", "1e400"):
        add(2, "--from", *cont, "--from", v, "--to", "1")
        add(2, "--to", *cont, "--from", "0.5", "--to", v)
    for opt, vals in (("--ds", ("nan", "0", "-1", "inf", "x")),
                      ("--ds-max", ("0", "nan", "-2")),
                      ("--max-points", ("0", "-1", "2.5")),
                      ("--harmonics", ("-1", "abc", "1000000000")),
                      ("--subharmonic", ("0", "-1", "1001")),
                      ("--segments", ("0", "-2")),
                      ("--steps", ("0", "3", "-128")),
                      ("--warmup", ("-1",)),
                      ("--modes", ("-1",)),
                      ("--method", ("foo",))):
        for v in vals:
            add(2, opt, *cont, "--from", "0.5", "--to", "1", opt, v)
    for opt, v in (("--starts", "0"), ("--starts", "-5"), ("--spread", "nan"),
                   ("--spread", "0"), ("--seed", "-1"), ("--speed", "inf"),
                   ("--harmonics", "100000")):
        add(2, opt, "search", "jeffcott_4dof", "--speed", "1.2", opt, v)
    add(2, "no nonlinear", "search", "impact_bar", "--speed", "1")
    add(2, "--from", *cont, "--to", "1")                      # --from missing
    add(2, "invalid choice", "frobnicate")                    # unknown command
    add(2, "required", )                                      # no command at all
    add(2, "unrecognized", "modal", "jeffcott_4dof", "--frequency", "3")
    for opt, v in (("--dpi", "0"), ("--dpi", "nan"), ("--dpi", "1e9"), ("--grid", "0"),
                   ("--grid", "nan"), ("--kind", "foo")):
        add(2, opt, "plot", M, "-o", str(d / "p.png"), opt, v)
    rnd = ["render", "jeffcott_4dof", "-o", str(d / "r.png")]
    for opt, v in (("--mode", "0"), ("--mode", "-2"), ("--size", "0x0"), ("--size", "10x10"),
                   ("--size", "axb"), ("--size", "100000x100000"), ("--speed", "nan"),
                   ("--speed", "0:1:3"), ("--scale", "nan"), ("--scale", "0"),
                   ("--view", "diagonal")):
        add(2, opt, *rnd, opt, v)
    ani = ["animate", M, "-o", str(d / "a.gif"), "--model", "jeffcott_4dof"]
    for opt, v in (("--fps", "0"), ("--fps", "nan"), ("--frames", "0"), ("--frames", "1e9"),
                   ("--magnification", "-1"), ("--mode", "0")):
        add(2, opt, *ani, opt, v)

    # ---------------------------------------------------------------- B. output locations
    missing = str(d / "no_such_folder")
    outs = [
        ("--plot", ["campbell", "jeffcott_4dof", "--plot"], ".png"),
        ("--plot", ["response", "jeffcott_4dof", "--plot"], ".png"),
        ("-o/--output", ["continue", "jeffcott_4dof", "--from", "0.5", "--to", "0.6", "-o"],
         ".npz"),
        ("--plot", ["continue", "jeffcott_4dof", "--from", "0.5", "--to", "0.6", "--plot"],
         ".png"),
        ("-o", ["render", "jeffcott_4dof", "-o"], ".png"),
        ("-o/--out", ["plot", M, "-o"], ".png"),
        ("-o", ["animate", M, "--model", "jeffcott_4dof", "-o"], ".gif"),
        ("-o/--output", ["export", M, "--model", "jeffcott_4dof", "-o"], ".vtu"),
        ("-o/--output", ["export", "jeffcott_4dof", "-o"], ".vtu"),
    ]
    for opt, argv, ext in outs:
        add(2, "does not exist", *argv, f"{missing}/out{ext}")
        add(2, "is not a folder", *argv, f"{F}/out{ext}")
        add(2, "not writable", *argv, f"/sys/windmill_out{ext}")
        add(2, D, *argv, D)
    for argv in (["campbell", "jeffcott_4dof", "--plot"], ["response", "jeffcott_4dof",
                                                           "--plot"],
                 ["plot", M, "-o"], ["continue", "jeffcott_4dof", "--from", "0.5", "--to",
                                     "0.6", "--plot"]):
        add(2, "unsupported file type", *argv, str(d / "out.xyz"))
    add(2, "is not a folder", "run", "jeffcott_4dof", "-o", F)
    add(2, "is a file", "run", "jeffcott_4dof", "-o", f"{F}/sub/dir")
    add(2, "not writable", "run", "jeffcott_4dof", "-o", "/sys/windmill_run_out")
    add(2, "must end in", "render", "jeffcott_4dof", "-o", str(d / "r.jpg"))
    add(2, "must end in", "animate", M, "--model", "jeffcott_4dof", "-o", str(d / "a.avi"))

    # ---------------------------------------------------------------- C. semantic refusals
    for m in NO_UNBALANCE:
        add(2, "has no unbalance", "response", m)
    add(2, "--outputs", "response", "rig_setup_A", "--outputs", "nope")
    for m in LINEAR_MODELS:
        add(2, "no nonlinear", "continue", m, "--from", "1", "--to", "2")
    add(2, "are equal", *cont, "--from", "1", "--to", "1")
    add(2, "are equal", *cont, "--from", "60rpm", "--to", str(2 * math.pi / 60 * 60))
    add(2, "beyond", *cont, "--from", "0.5", "--to", "1e300")
    add(2, "beyond", *cont, "--from", "0.5", "--to", "1e7")
    add(2, "rub.mu must be >= 0", *cont, "--param", "rub.mu", "--from", "0.1", "--to", "-0.5")
    add(2, "rub.k_c must be > 0", *cont, "--param", "rub.k_c", "--from", "20", "--to", "0")
    add(2, "rub.clearance must be > 0", *cont, "--param", "rub.clearance", "--from", "2",
        "--to", "-1")
    add(2, "not a real number", *cont, "--param", "rub.law", "--from", "0", "--to", "1")
    add(2, "no nonlinear element named", *cont, "--param", "nope.mu", "--from", "0",
        "--to", "1")
    add(2, "has no parameter", *cont, "--param", "rub.nope", "--from", "0", "--to", "1")
    add(2, "--param must be", *cont, "--param", "mu", "--from", "0", "--to", "1")
    add(2, "GiB", *cont, "--from", "0.5", "--to", "1", "--harmonics", "100000")
    add(2, "GiB", *cont, "--from", "0.5", "--to", "1", "--subharmonic", "1000")
    add(2, "GiB", *cont, "--from", "0.5", "--to", "1", "--harmonics", "3000")
    add(2, "positive speed", *cont, "--from", "0", "--to", "0.5", "--method", "shooting")
    add(2, "positive speed", *cont, "--from", "0.5", "--to", "-1", "--method", "shooting")
    add(2, "positive speed", *cont, "--param", "rub.mu", "--from", "0.1", "--to", "0.2",
        "--speed", "0", "--method", "shooting")
    add(2, "--segments", *cont, "--from", "0.5", "--to", "1", "--method", "shooting",
        "--segments", "1000")
    add(2, "--warmup", *cont, "--from", "0.5", "--to", "1", "--method", "shooting",
        "--warmup", "100000")
    add(2, "--scale", "render", "jeffcott_4dof", "-o", str(d / "r.png"), "--scale", "1e300")
    add(2, "does not apply", "plot", M, "--kind", "modes", "--length-unit", "mm", "-o",
        str(d / "p.png"))
    add(2, "steps per period", *cont, "--from", "0.5", "--to", "1", "--method", "shooting",
        "--subharmonic", "1000")
    add(2, "steps per period", *cont, "--from", "0.5", "--to", "1", "--method", "shooting",
        "--steps", "100000")
    add(2, "--modes applies to --method shooting", *cont, "--from", "0.5", "--to", "1",
        "--modes", "3")
    add(2, "--subharmonic", *cont, "--from", "0.5", "--to", "1", "--harmonics", "0")
    add(2, "--integrator", *cont, "--from", "0.5", "--to", "1", "--method", "shooting",
        "--integrator", "Euler")
    add(2, "no_such_model", "modal", "no_such_model")
    add(2, "no_such_model", "continue", "no_such_model", "--from", "0", "--to", "1")
    add(2, "--set", "modal", "jeffcott_4dof", "--set", "elements[99].k=1")
    add(2, "--set", "continue", "jeffcott_4dof", "--from", "0.5", "--to", "1",
        "--set", "elements[3].k_c=-5")
    add(2, "--set", "campbell", "jeffcott_4dof", "--set", "nodes[0].x")

    # ---------------------------------------------------------------- D. bad result files
    bad_files = ["empty", "text", "random", "truncated_half", "truncated_tail",
                 "zip_header_only", "foreign", "objects", "zip_text", "forged_type",
                 "forged_json", "forged_fields", "forged_arrays", "bomb_header"]
    for name in bad_files:
        p = str(d / f"{name}.npz")
        add(2, p, "plot", p, "-o", str(d / "p.png"))
        add(2, p, "animate", p, "--model", "jeffcott_4dof", "-o", str(d / "a.gif"))
        add(2, p, "export", p, "--model", "jeffcott_4dof", "-o", str(d / "e.vtu"))
    for cmd in (["plot", str(d / "nothing.npz"), "-o", str(d / "p.png")],
                ["animate", str(d / "nothing.npz"), "--model", "jeffcott_4dof", "-o",
                 str(d / "a.gif")],
                ["plot", D, "-o", str(d / "p.png")]):
        add(2, "nothing.npz" if "nothing" in cmd[1] else D, *cmd)
    add(2, "--model", "animate", M, "-o", str(d / "a.gif"))
    add(2, "--model", "export", M, "-o", str(d / "e.vtu"))
    add(2, "does not fit", "plot", M, "--kind", "orbit", "-o", str(d / "p.png"))
    add(2, "the result holds", "animate", M, "--model", "jeffcott_4dof", "--mode", "50",
        "-o", str(d / "a.gif"))

    # ---------------------------------------------------------------- E. solver failures
    add(3, "max_points", *cont, "--from", "0.5", "--to", "2.5", "--max-points", "2",
        "--no-stability")
    return C


def test_corpus_in_process(files, capsys):
    """>= 150 bad invocations/files: exit 2 (3 for a solver failure), the message names the
    place, no traceback, each within CASE_SECONDS, nothing written where the output was
    refused."""
    corpus = _corpus(files)
    assert len(corpus) >= 150, len(corpus)
    failures = []
    slowest = 0.0
    for argv, code, must in corpus:
        got, out, err, secs = run_inprocess(argv, capsys)
        slowest = max(slowest, secs)
        msg = err.strip().splitlines()[-1] if err.strip() else ""
        problems = []
        if got != code:
            problems.append(f"exit {got} (expected {code})")
        if "Traceback" in err or "Traceback" in out:
            problems.append("traceback")
        if must and must.lower() not in err.lower():
            problems.append(f"message lacks {must!r}")
        if secs > CASE_SECONDS:
            problems.append(f"took {secs:.1f} s")
        if problems:
            failures.append(f"windmill {' '.join(argv)}: {', '.join(problems)}: {msg[:300]}")
    # nothing was written into the refused locations
    assert not (files / "no_such_folder").exists()
    assert not (files / "runout").exists()
    assert not failures, f"{len(failures)} of {len(corpus)} cases:\n" + "\n".join(failures)


# ----------------------------------------------------------------------------- units

def test_speed_parsing_refuses_non_finite_and_empty_ranges():
    from windmill_fe.cli.main import parse_speed, parse_speeds
    for bad in ("nan", "inf", "-inf rpm", "infHz"):
        with pytest.raises(ValueError):
            parse_speed(bad)
    # 'A:B:0' used to return [] and the command fell back to its default speeds silently
    with pytest.raises(ValueError):
        parse_speeds(["0:10:0"])
    assert parse_speeds(["0:10:3"]) == [0.0, 5.0, 10.0]


def test_campbell_speeds_n0_is_refused_not_defaulted(capsys):
    code, out, err, _ = run_inprocess(["campbell", "jeffcott_4dof", "--speeds", "0:1:0",
                                       "--json"], capsys)
    assert code == 2 and out == "" and "--speeds" in err


def test_hbm_memory_bound_is_stated():
    # --harmonics 100000 on the 4 contact DOFs of the Jeffcott rotor: n_u = 4 (2H+1) = 800004
    # unknowns, the dense Jacobian alone 8 n_u^2 = 5.1e12 bytes (the audit's "1.5 TiB" and more)
    with pytest.raises(cli_args.UsageError, match="GiB"):
        cli_args.check_hbm_size(4, 4, 100_000, 1, stability=False)
    # the default H = 5 is ~ kilobytes
    cli_args.check_hbm_size(4, 4, 5, 1, stability=True)


def test_model_hash_check_refuses_another_model_unless_forced():
    from windmill_fe import io
    a = io.load_model("jeffcott_4dof")
    b = io.load_model("jeffcott_4dof", overrides=["elements[1].k=4.0"])
    result = SimpleNamespace(model_hash=cli_args.model_hash_of(a))
    cli_args.check_same_model(result, a, "r.npz")             # same model: passes
    with pytest.raises(cli_args.UsageError, match="another model"):
        cli_args.check_same_model(result, b, "r.npz")
    cli_args.check_same_model(result, b, "r.npz", force=True)  # --force overrides
    cli_args.check_same_model(SimpleNamespace(), b, "r.npz")   # old files carry no hash


def test_progress_plain_log_line_when_not_a_tty(monkeypatch):
    import io as _io

    from windmill_fe import progress
    monkeypatch.setenv(progress.INTERVAL_ENV, "0.01")
    monkeypatch.delenv(progress.QUIET_ENV, raising=False)
    buf = _io.StringIO()  # not a terminal
    bar = progress.Progress("continuation", total=2.0, start=1.0, unit="speed", stream=buf)
    time.sleep(0.02)
    bar.set(1.5, "points 7")
    bar.close()
    lines = buf.getvalue().splitlines()
    assert lines and lines[0].startswith("windmill: continuation 50%  speed = 1.5  points 7")
    # a long single call (Campbell, one shooting point) still reports: the heartbeat
    buf3 = _io.StringIO()
    with progress.Progress("campbell (41 speeds)", heartbeat=True, stream=buf3):
        time.sleep(0.3)  # 0.3 s at a 0.01 s interval (the beat waits the interval): >= 2 lines
    assert len(buf3.getvalue().splitlines()) >= 2
    assert buf3.getvalue().startswith("windmill: campbell (41 speeds) (")
    # silenced by --quiet / WINDMILL_QUIET
    monkeypatch.setenv(progress.QUIET_ENV, "1")
    buf2 = _io.StringIO()
    bar = progress.Progress("x", total=1.0, stream=buf2)
    time.sleep(0.02)
    bar.set(0.5)
    bar.close()
    assert buf2.getvalue() == ""


def test_branch_that_stops_early_is_exit_3_and_written(tmp_path, capsys):
    """issue 14 item 7: a branch that does not reach its end exits 3, the partial branch is
    written and its JSON status says why."""
    import json

    from windmill_fe.results import load_result
    out = tmp_path / "b.npz"
    code, stdout, err, _ = run_inprocess(
        ["continue", "jeffcott_4dof", "--from", "0.5", "--to", "2.5", "--max-points", "3",
         "--no-stability", "--json", "-o", str(out)], capsys)
    assert code == 3, err
    doc = json.loads(stdout)
    assert doc["status"] == "max_points" and len(doc["points"]) == 3
    br = load_result(out)
    assert br.n_points == 3 and br.status == "max_points"
    assert "did not reach its end" in err and str(out) in err


def test_hang_cases_fail_fast_with_exit_2(capsys):
    """issue 15 item 3: --to inf and --ds nan used to loop forever at 100 % CPU."""
    for extra in (["--from", "0.5", "--to", "inf"], ["--from", "0.5", "--to", "1",
                                                     "--ds", "nan"]):
        code, _, err, secs = run_inprocess(["continue", "jeffcott_4dof", *extra], capsys)
        assert code == 2 and secs < 5, (extra, code, err)  # refused by argparse, no solve
        assert "Traceback" not in err


@pytest.mark.slow
def test_stiff_shooting_fails_fast_with_exit_3(capsys):
    """issue 15 item 3: k_c = 1e6 shooting produced nothing in 400 s (Radau step halving to
    depth 6 at every step). Now each failing trajectory is bounded (MAX_SPLITS_PER_STEP): the
    branch stops at the grazing speed (0.8206 = where |r_r| reaches the gap 2) with ds_min —
    a solver failure, exit 3, named in the message."""
    code, _, err, secs = run_inprocess(
        ["continue", "jeffcott_4dof", "--set", "elements[3].k_c=1e6", "--method", "shooting",
         "--from", "0.8", "--to", "1.6", "--no-stability"], capsys)
    assert code == 3, err
    assert "ds_min" in err and "speed = 0.82" in err
    assert secs < 240  # was > 400 s (audit); 15-100 s here on the loaded, shared 2-core machine


# ----------------------------------------------------------------------------- subprocesses

def _windmill():
    exe = Path(sys.executable).with_name("windmill")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "windmill_fe.cli"]


@pytest.mark.parametrize("argv,code", [
    (["modal", "jeffcott_4dof", "--speed", "nan"], 2),
    (["continue", "jeffcott_4dof", "--from", "0.5", "--to", "inf"], 2),
    (["response", "rig_shaft_free_free"], 2),
    (["campbell", "jeffcott_4dof", "--plot", "/nonexistent_dir/x.png"], 2),
    (["continue", "jeffcott_4dof", "--from", "0.5", "--to", "2.5", "--max-points", "2",
      "--no-stability"], 3),
])
def test_real_executable_exit_codes(argv, code, tmp_path):
    p = subprocess.run(_windmill() + argv, capture_output=True, text=True, timeout=120,
                       cwd=tmp_path, env={**os.environ, "WINDMILL_QUIET": "1"})
    assert p.returncode == code, p.stderr
    assert "Traceback" not in p.stderr and p.stderr.strip().splitlines()[-1].startswith(
        ("windmill", "usage"))


def _start_long_continuation(tmp_path, out):
    env = {**os.environ, "WINDMILL_PROGRESS_INTERVAL": "0.2", "OMP_NUM_THREADS": "1",
           "OPENBLAS_NUM_THREADS": "1"}
    env.pop("WINDMILL_QUIET", None)
    # shooting over a long range: tens of seconds, progress lines every 0.2 s
    return subprocess.Popen(_windmill() + ["continue", "jeffcott_4dof", "--method", "shooting",
                                           "--from", "0.3", "--to", "3.0", "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path, env=env)


def _wait_for_progress(proc, points=3, timeout=120.0):
    """Read the continuation's progress log lines until one reports >= ``points`` points."""
    import re
    t0 = time.time()
    while time.time() - t0 < timeout:
        line = proc.stderr.readline()
        m = re.search(r"continuation .*points (\d+)", line)
        if m and int(m.group(1)) >= points:
            return line
        if proc.poll() is not None:
            break
    raise AssertionError("no progress line from the continuation")


def test_sigterm_mid_continuation_exits_130_without_traceback(tmp_path):
    """SIGTERM becomes KeyboardInterrupt: exit 130 and one line, no traceback (progress lines
    appear without a terminal)."""
    proc = _start_long_continuation(tmp_path, tmp_path / "b.npz")
    _wait_for_progress(proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err


def test_sigint_mid_continuation_exits_130_with_a_loadable_partial_branch(tmp_path):
    from windmill_fe.results import load_result
    out = tmp_path / "b.npz"
    proc = _start_long_continuation(tmp_path, out)
    _wait_for_progress(proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    br = load_result(out)
    assert br.status == "interrupted" and br.n_points >= 3
    assert 0.3 <= br.parameters[-1] < 3.0


#: (method, compiled, revolutions, steps per revolution) of the interrupted marches: the Python
#: fixed-step loop, SciPy's adaptive solvers (stepped as solve_ivp steps them:
#: test_time.py::test_adaptive_march_takes_solve_ivps_steps), the compiled loops (numba,
#: interrupted between chunks of marching.CHUNK steps: three chunks here)
_MARCHES = [("newmark", False, 2, None), ("DOP853", None, 4, None), ("Radau", None, 4, None),
            ("LSODA", None, 4, None), ("newmark", True, 96, 64), ("rk4", True, 96, 64)]


@pytest.mark.parametrize("method, compiled, n_rev, spr", _MARCHES,
                         ids=[f"{m[0]}-{m[1]}" for m in _MARCHES])
def test_time_marching_keeps_its_samples_on_interrupt(monkeypatch, method, compiled, n_rev, spr):
    """An interrupt (Ctrl-C / SIGTERM under the CLI) mid-way through a march returns the samples
    so far, flagged: success False, message 'interrupted …', identical to the first samples of
    the uninterrupted run (the same steps and arithmetic: exact equality); with
    raise_on_failure the interrupt propagates."""
    from windmill_fe import io
    from windmill_fe.system.assembly import assemble
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.solvers import marching
    from windmill_fe.solvers import time as tm
    assert spr is None or n_rev * spr == 3 * marching.CHUNK
    prob = NonlinearProblem(assemble(io.load_model("jeffcott_4dof")), speed=1.2)
    kw = dict(n_revolutions=n_rev, x0="linear", method=method, progress=False,
              samples_per_rev=8 if spr else 32, compiled=compiled)
    if spr:
        kw["steps_per_rev"] = spr
    full = tm.integrate(prob, **kw)
    assert full.success
    t_stop = 0.5 * full.t[-1]

    def interrupt(self, t):
        if t > t_stop:
            raise KeyboardInterrupt
    monkeypatch.setattr(tm.Progress, "update", interrupt)
    part = tm.integrate(prob, **kw)
    assert not part.success and part.message.startswith("interrupted at t = ")
    n = len(part.t)
    assert 0 < n < len(full.t)
    assert np.array_equal(part.q, full.q[:, :n]) and np.array_equal(part.t, full.t[:n])
    with pytest.raises(KeyboardInterrupt):
        tm.integrate(prob, raise_on_failure=True, **kw)


def test_export_of_a_result_on_another_model_is_refused_unless_forced(tmp_path, capsys):
    """issue 15 item 4: a result exported / animated with another model of the same DOF names
    was accepted silently."""
    from windmill_fe import io
    from windmill_fe.system.assembly import assemble
    from windmill_fe.linear import modal
    res = tmp_path / "modes.npz"
    model = io.load_model("jeffcott_4dof")
    modal(assemble(model), 0.0, 4).save(res, model=model)  # records model_hash(model)
    other = ["--model", "jeffcott_4dof", "--set", "elements[1].k=4.0"]
    code, _, err, _ = run_inprocess(["export", str(res), "-o", str(tmp_path / "m.vtu"),
                                     *other], capsys)
    assert code == 2 and "another model" in err and not (tmp_path / "m.vtu").exists()
    code, _, err, _ = run_inprocess(["export", str(res), "-o", str(tmp_path / "m.vtu"),
                                     *other, "--force"], capsys)
    assert code == 0, err
    code, _, err, _ = run_inprocess(["export", str(res), "-o", str(tmp_path / "n.vtu"),
                                     "--model", "jeffcott_4dof"], capsys)
    assert code == 0, err


def test_debug_prints_the_traceback_and_the_last_resort_handler_is_one_line(monkeypatch,
                                                                            capsys):
    """Without --debug a failure is one 'windmill: ...' line; with it the traceback too. An
    unexpected exception (a bug) is exit 1 with one line naming it and --debug."""
    import windmill_fe.cli.run as cli
    bad = ["modal", "jeffcott_4dof", "--set", "elements[99].k=1"]
    code, _, err, _ = run_inprocess(bad, capsys)
    assert code == 2 and "Traceback" not in err
    code, _, err, _ = run_inprocess(bad + ["--debug"], capsys)
    assert code == 2 and "Traceback" in err and "ModelError" in err
    code, _, err, _ = run_inprocess(["--debug", *bad], capsys)  # before the sub-command too
    assert code == 2 and "Traceback" in err

    def broken(args):
        raise TypeError("an unforeseen bug")
    monkeypatch.setattr(cli, "cmd_check", broken)
    code, _, err, _ = run_inprocess(["check", "jeffcott_4dof"], capsys)
    assert code == 1 and "Traceback" not in err
    assert err.strip() == ("windmill: internal error in check: TypeError: an unforeseen bug "
                           "(run with --debug for the traceback)")
