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
    from windmill_fe.jobs.windmilling import MARCH_STEPS_PER_REV, WindmillingSettings
    assert WindmillingSettings.from_model(m).march_steps_per_rev == MARCH_STEPS_PER_REV == 256
    m = load_model(f, overrides=["analysis.march_steps_per_rev=512"])
    assert WindmillingSettings.from_model(m).march_steps_per_rev == 512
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


#: engine_demo speeds where the HBM branch is stable AND contact C (LP/HP inter-shaft, gap
#: 0.5 mm) is closed (measured, k = 0..9: 104 N at 135 rpm, 414 N at 150 rpm; below ~130 rpm
#: every contact is open, above ~207 rpm the branch loses stability, Neimark-Sacker)
LOADED_STABLE_RPM = (135.0, 150.0)


@pytest.mark.slow   # two HBM points with stability + two time marches of 6 revolutions
@pytest.mark.parametrize("rpm", LOADED_STABLE_RPM)
def test_hbm_orbit_agrees_with_time_marching_where_contact_c_is_loaded(rpm):
    """Issue 19 acceptance: at a stable speed with contact C closed, the full model marched
    (generalized-α, 512 steps a revolution) from the HBM orbit (k = 0..9, the job's
    formulation) stays within 1e-3 of the orbit's amplitude at the 132 contact DOFs, period by
    period, and has settled. The job's defaults (k = 0..3, 256 steps) give 5.0e-3 at 150 rpm:
    the HBM truncation (k = 0..3 / 5 / 9 / 15: 4.2e-3 / 1.4e-3 / 2.8e-4 / 1.7e-4 from the
    k = 0..21 orbit) plus the march's time step (256 / 512 / 1024 steps: 1.2e-3 / 3.9e-4 /
    1.8e-4 from it), docs/windmilling-job.md."""
    import numpy as np
    from windmill_fe.jobs.windmilling import STABILITY_OPTIONS, contact_state, march_orbit
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.solvers.hbm import HarmonicBalance
    from windmill_fe.system.assembly import assemble
    lam = rpm / RPM
    problem = NonlinearProblem(assemble(load_model("engine_demo")), speed=lam)
    p1 = HarmonicBalance(problem, 1, scaling="response").solve(lam, stability=False)
    hb = HarmonicBalance(problem, 9, scaling="response", hill=STABILITY_OPTIONS["hill"])
    X = np.zeros((problem.system.n, hb.harmonics.size), complex)
    X[:, :2] = p1.harmonics
    sol = hb.solve(lam, hb.pack(X), stability=True)
    assert sol.residual_norm <= hb.tol and sol.stable
    assert contact_state(problem, sol)["contact_C"]["f_n_max_N"] > 50.0    # C is loaded
    rec = march_orbit(hb, sol, 6, steps_per_rev=512, stable=sol.stable)
    assert rec["success"], rec
    per = np.array(rec["agreement_per_period"])
    assert per.size == 6 and rec["agreement"] == per[-1]
    # 1e-3: the acceptance; every period, transients included (the march starts on the orbit)
    assert per.max() < 1e-3, per
    # settled: the deviation changes by < 1e-4 over the last period; if that growth went on
    # and decayed at the model's slowest transient rate (the wing/pylon mode, ζ = 3 % at
    # 2.5 Hz: ζω = 0.47 s⁻¹, a factor 0.81-0.83 a period at 135-150 rpm, sum r/(1 - r) < 5),
    # the limit would still be below 1e-3
    growth = max(per[-1] - per[-2], 0.0)
    assert growth < 1e-4 and per[-1] + 5.0 * growth < 1e-3, per
