"""The main job as a Python function (windmill_fe.jobs.run_job, issue 16): the same result as
``windmill run --json`` prints, the same summary as it writes, numbers against closed forms."""
import json
import math
import re

import numpy as np
import pytest

from windmill_fe.cli.common import strict_json
from windmill_fe.cli.main import main
from windmill_fe.jobs import RunResult, run_job


def _volatile(doc):
    """The JSON without what differs between two runs: wall times and the output folder."""
    return {k: v for k, v in doc.items() if k not in ("elapsed_s", "output")}


def _untimed(text):
    """Summary lines without their wall times ('(1.2 s)', '; 3.4 s)')."""
    return re.sub(r"\d+\.\d s\)", "T s)", text)


def test_run_job_equals_windmill_run_json(tmp_path, capsys):
    res = run_job("jeffcott_4dof", tmp_path / "py")
    assert isinstance(res, RunResult)
    assert main(["run", "jeffcott_4dof", "-o", str(tmp_path / "cli"), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    # strict JSON (NaN -> null) is what the CLI prints; the rest must be equal value for value
    assert _volatile(printed) == _volatile(json.loads(json.dumps(strict_json(res.to_dict()))))
    assert printed["output"] == str(tmp_path / "cli") and res.out_dir == tmp_path / "py"
    # the files written are the same, and so is the summary (but for its wall times)
    assert printed["files"] == res.files and "contact.gif" in res.files
    assert (_untimed((tmp_path / "cli" / "summary.txt").read_text())
            == _untimed((tmp_path / "py" / "summary.txt").read_text())
            == _untimed("\n".join(res.lines) + "\n"))


def test_run_job_numbers_against_closed_forms():
    """jeffcott_4dof: the rotor (ω_r = 1 rad/s, ζ_r = 0.05) and the stator are linearly
    uncoupled (the contact enters only the nonlinear solvers), so the standstill modes hold the
    rotor's damped frequency √(1 − ζ²)/2π Hz, and the unbalance response of the rotor over the
    201 speeds of the run is the single-DOF |r| = ε Ω² / √((1 − Ω²)² + (2ζΩ)²)."""
    res = run_job("jeffcott_4dof")             # no folder: the analyses only, nothing written
    assert res.out_dir is None and res.files == [] and res.renders == [] and res.contact is None
    wd = math.sqrt(1 - 0.05 ** 2) / (2 * math.pi)
    # rel 1e-12: a 2-DOF eigenproblem, round-off only
    assert min(abs(f - wd) / wd for f in res.natural_frequencies_hz) < 1e-12
    W = np.linspace(0.0, 3.0, 201)
    r = W ** 2 / np.sqrt((1 - W ** 2) ** 2 + (2 * 0.05 * W) ** 2)
    k = int(np.argmax(r))
    peak = res.unbalance_peaks["rotor"]
    # rel 1e-9: the same closed form evaluated by a linear solve per speed (round-off only)
    assert peak["peak_m"] == pytest.approx(r[k], rel=1e-9)
    assert peak["speed_rad_s"] == W[k] and peak["speed_rpm"] == pytest.approx(W[k] * 30 / np.pi)
    assert res.settings["speeds_rad_s"] == {"start": 0.0, "stop": 3.0, "n": 41}


def test_run_job_refuses_overrides_of_a_model_object():
    from windmill_fe.io import load_model
    with pytest.raises(ValueError, match="overrides"):
        run_job(load_model("jeffcott_4dof"), overrides=["elements[1].k=4.0"])


def test_policy_shooting_reduction_and_parameter_checks():
    """windmill_fe.solvers.policy (out of the CLI): shooting on the physical DOFs up to 40 DOFs
    (jeffcott_4dof: 4), a Craig–Bampton basis when asked (boundary = the 4 contact DOFs plus
    the modes left), and the element-parameter checks the CLI words as its messages."""
    from windmill_fe.cli.common import load_system
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.solvers import policy
    problem = NonlinearProblem(load_system("jeffcott_4dof")[1])
    assert problem.n == 4 and policy.SHOOTING_REDUCE_ABOVE_DOFS == 40
    assert policy.shooting_problem(problem) is problem
    assert policy.shooting_modes(problem) == 0 and policy.shooting_modes(problem, 3) == 3
    reduced = policy.shooting_problem(problem, 3)          # at most n - n_contact = 0 modes
    assert type(reduced).__name__ == "ReducedProblem" and reduced.n == len(problem.nl_index)
    rub = policy.element_parameter(problem, "rub", "mu")
    assert policy.parameter_value_problem(rub, "mu", 0.2) is None
    assert policy.parameter_value_problem(rub, "mu", -0.1) == (
        "rub.mu must be >= 0 (the branch would leave the element's range)")
    assert "must be > 0" in policy.parameter_value_problem(rub, "clearance", 0.0)
    with pytest.raises(ValueError, match="no nonlinear element named 'ring'"):
        policy.element_parameter(problem, "ring", "mu")
    with pytest.raises(ValueError, match="is a .* parameter, not a real number"):
        policy.continuable_field(rub, "law")
