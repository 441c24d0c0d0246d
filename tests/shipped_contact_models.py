"""Test helpers: the shipped models with their ring contact ``rub`` changed through the element
(params + refresh), as the solver tests use them."""
from __future__ import annotations

import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem

#: models/jeffcott_4dof.yaml's contact (seed Table 4.1)
TABLE_4_1_RUB = dict(rotor_node=1, stator_node=2, clearance=2.0, law="linear", k_c=20.0, mu=0.1)


def set_rub(model, **params):
    """Change the shipped contact ``rub`` of ``model`` through the element (params + refresh)."""
    rub = next(e for e in model.elements if e.name == "rub")
    rub.params.update(params)
    rub.refresh()
    return rub


def set_stator_mass(model, mass):
    """Replace the ``stator`` suspension by one with the given mass (γ_m m_r)."""
    for i, e in enumerate(model.elements):
        if e.name == "stator":
            model.elements[i] = type(e)({**e.params, "mass": mass}, name="stator")


def jeffcott_problem(gamma_m=None, speed=1.0, unbalance=True, **rub):
    """models/jeffcott_4dof.yaml as a NonlinearProblem at ``speed``: optional stator mass
    ratio γ_m, unbalance on/off, contact params over Table 4.1's."""
    model = wf.load_model("jeffcott_4dof")
    if gamma_m is not None:
        set_stator_mass(model, gamma_m)
    set_rub(model, **{**TABLE_4_1_RUB, **rub})
    if not unbalance:
        model.unbalances = []
    return NonlinearProblem(wf.assemble(model), speed=speed)
