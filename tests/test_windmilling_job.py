"""The windmilling job of ``windmill run`` (issue 19 items 2-3, windmill_fe/jobs/windmilling.py):
the ``analysis:`` section (located errors, ``--set``), the engine models by bare name, the job
on engine_demo end to end (index.html, results/, CSVs, manifest) and the HBM orbit against
time marching at stable speeds."""
from __future__ import annotations

import csv
import json
import math
from html.parser import HTMLParser
from pathlib import Path

import pytest

from windmill_fe.errors import ModelError
from windmill_fe.io import load_model, shipped_models

RPM = 30.0 / math.pi
ROOT = Path(__file__).resolve().parent.parent

BASE = "nodes: [{id: 1, x: 0}]\nelements: []\n"


def _bad(tmp_path, section: str) -> str:
    f = tmp_path / "m.yaml"
    f.write_text(BASE + "analysis:\n" + section)
    with pytest.raises(ModelError) as exc:
        load_model(f)
    return str(exc.value)


@pytest.mark.parametrize("section, where, says", [
    ("  skip: [renders, hbn]\n", "m.yaml:4:19", "unknown stage 'hbn' (did you mean 'hbm'?)"),
    ("  windmill_speeds: [-900 rpm, 1100 rpm]\n", "m.yaml:4:21", "expected a number >= 0"),
    ("  windmill_speeds: [1100 rpm, 900 rpm]\n", "m.yaml:4:20", "increasing range"),
    ("  subharmonic: 0\n", "m.yaml:4:16", "expected a positive integer"),
    ("  windmill_speeds: [900 rmp, 1100 rpm]\n", "m.yaml:4:21",
     "unknown unit marker 'rmp' in '900 rmp' (did you mean 'rpm'?)"),
    ("  harmonix: 3\n", "m.yaml:4:3", "unknown key 'harmonix' (did you mean 'harmonics'?)"),
    ("  stability: floquet\n", "m.yaml:4:14", "stability"),
])
def test_bad_analysis_sections_are_located_model_errors(tmp_path, section, where, says):
    msg = _bad(tmp_path, section)
    assert where in msg and says in msg, msg


def test_analysis_section_is_si_and_set_reaches_it(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text(BASE + "analysis:\n  windmill_speeds: [900 rpm, 1100 rpm]\n  harmonics: 2\n")
    m = load_model(f, overrides=["analysis.subharmonic=2", "analysis.skip=[renders]"])
    assert m.analysis["windmill_speeds"] == pytest.approx([900 / RPM, 1100 / RPM], rel=1e-15)
    assert m.analysis["harmonics"] == 2 and m.analysis["subharmonic"] == 2
    assert m.analysis["skip"] == ["renders"]
    # --set creates the section on a model without one (as the CLI's --set on engine_demo)
    g = tmp_path / "n.yaml"
    g.write_text(BASE)
    m = load_model(g, overrides=["analysis.windmill_speeds=[10 Hz, 20 Hz]"])
    assert m.analysis["windmill_speeds"] == pytest.approx([20 * math.pi, 40 * math.pi])


def test_engine_models_load_by_bare_name():
    assert {"engine_demo", "two_spool_engine"} <= set(shipped_models())
    m = load_model("engine_demo")
    assert m.name == "engine_demo" and Path(m.source) == ROOT / "models/engine/engine_demo.yaml"


def test_which_job_a_model_gets():
    from windmill_fe.jobs import is_windmilling_model
    assert is_windmilling_model(load_model("engine_demo"))          # contacts on 2 spools
    assert not is_windmilling_model(load_model("rig_setup_A"))      # the rig job stays
    assert not is_windmilling_model(load_model("jeffcott_4dof"))
    assert is_windmilling_model(load_model("jeffcott_4dof", overrides=[
        "analysis.harmonics=3"]))                                   # asked for explicitly


class _Refs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href"):
            if a.get(key):
                self.refs.append(a[key])


@pytest.mark.slow   # the whole default job: ~80 s on 2 shared cores
def test_windmill_run_default_engine_demo(tmp_path, capsys):
    from windmill_fe.cli.main import main
    from windmill_fe.results import load_result
    out = tmp_path / "run"
    assert main(["run", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "windmilling job" in printed and "engine_demo" in printed
    # index.html parses and every image / link it references exists (no network resource)
    p = _Refs()
    p.feed((out / "index.html").read_text(encoding="utf-8"))
    p.close()
    assert p.refs and not [r for r in p.refs if "://" in r]
    assert [r for r in p.refs if not (out / r).is_file()] == []
    for name in ("campbell.png", "branch.png", "contact.png", "contact.gif", "mode_1.png"):
        assert name in p.refs, name
    # every result file loads back
    files = sorted((out / "results").glob("*.npz"))
    assert len(files) >= 7
    kinds = {type(load_result(f)).__name__ for f in files}
    assert {"Modes", "Campbell", "Branch", "PeriodicSolution", "TimeHistory"} <= kinds
    # the branch CSV: every point's residual below its tolerance (never an unconverged point)
    rows = list(csv.DictReader((out / "branch.csv").open()))
    assert len(rows) >= 5
    assert all(float(r["residual"]) <= float(r["tol"]) for r in rows)
    assert float(rows[0]["speed_rpm"]) == pytest.approx(900.0) and \
        float(rows[-1]["speed_rpm"]) == pytest.approx(1100.0)
    crit = list(csv.DictReader((out / "critical_speeds.csv").open()))
    assert {r["spool"] for r in crit} == {"lp", "hp"}
    assert {1.0, 0.5} <= {float(r["spool_engine_order"]) for r in crit}
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "complete" and man["model"]["hash"]
    assert set(man["settings"]["stage_times_s"]) >= {"modal", "campbell", "reduction", "hbm",
                                                    "time_marching", "renders"}
    names = {f["name"] for f in man["files"]}
    assert {"index.html", "branch.csv", "results/branch.npz"} <= names
    assert {f"results/{f.name}" for f in files} <= names


def test_failed_stage_exits_3_and_keeps_what_finished(tmp_path, capsys):
    """A continuation that cannot finish (max_points 2 over the range: status 'max_points')
    is a solver failure of stage hbm: exit 3 naming it, the linear stages still written."""
    from windmill_fe.cli.main import main
    out = tmp_path / "run"
    code = main(["run", "engine_demo", "-o", str(out), "--set", "analysis.max_points=2",
                 "--set", "analysis.skip=[campbell, unbalance, time_marching, renders]",
                 "--set", "analysis.stability=none"])
    err = capsys.readouterr().err
    assert code == 3 and "stage hbm" in err and "Traceback" not in err
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "failed" and "hbm" in man["message"]
    assert (out / "index.html").is_file() and (out / "results" / "modes_0.npz").is_file()
    assert "FAILED at stage hbm" in (out / "index.html").read_text()


@pytest.mark.slow   # continuation with stability + three time marches: ~2-7 min
def test_hbm_orbit_agrees_with_time_marching_at_two_stable_speeds():
    """Below the fan's rub the branch is stable up to a Neimark-Sacker bifurcation near
    207 rpm (measured over 180-260 rpm). At 160 and 180 rpm, marched from the HBM orbit for
    12 revolutions, the full model's orbit over the last revolution matches the HBM orbit at
    the 132 contact DOFs to 1e-3 of its amplitude. (There every contact is open or in the
    regularized zone of its law, f_n < 1e-5 N; where contact C closes, at 150 rpm, the two
    differ by 5.0e-3 with k = 0..3 and 2.6e-3 with k = 0..5, steady over 24 revolutions: the
    HBM truncation of the contact, measured in the session of issue 19.)"""
    from windmill_fe.jobs import run_windmilling
    res = run_windmilling("engine_demo", None, overrides=[
        "analysis.windmill_speeds=[150 rpm, 190 rpm]",
        "analysis.skip=[campbell, unbalance, renders]",
        "analysis.march_speeds=[160 rpm, 180 rpm]"], log=lambda m: None)
    assert res.complete, res.failure
    assert all(r["residual"] <= r["tol"] for r in res.branch_rows)
    checks = [m for m in res.marching if m["why"] == "analysis.march_speeds"]
    assert len(checks) == 2
    for m in checks:
        assert m["stable"] is True and m["success"]
        # 1e-3: the acceptance of issue 19 (generalized-α at 256 steps/rev: phase error 5e-5)
        assert m["agreement"] < 1e-3, m
