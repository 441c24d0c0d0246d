"""Exudyn's symbolic user functions as the force route of the Exudyn backend (issue 21,
windmill_fe.backends.exudyn_symbolic): the same force as the Python callback, the same history
as the native integrators, and a clear refusal where the expression language does not fit."""
from __future__ import annotations

import numpy as np
import pytest

from windmill_fe.backends import exudyn as xb
from windmill_fe.backends import exudyn_symbolic as xs
from windmill_fe.problem.nonlinear import SpeedLaw
from windmill_fe.solvers.integration_common import initial_state, integration_form
from windmill_fe.solvers.time import integrate
from windmill_fe.system.reduction import craig_bampton

from shipped_contact_models import jeffcott_problem
from test_exudyn import rig

SPEED = 1.2   # Table 4.1, in the full-annular-rub range


@pytest.mark.parametrize("method", ["exudyn-rk44", "exudyn-genalpha"])
def test_4dof_rub_symbolic_equals_python_callback_and_native(method):
    """Table 4.1 at Ω = 1.2 (full annular rub, γ_m = 0.5), 20 revolutions at 512 steps/rev:
    the symbolic force gives the Python callback's history to round-off (1e-10 of the peak:
    the same formulas summed in another order; measured 4e-14 after 50 revolutions) and the
    native scheme's (rk4 for RK44, generalized-α for Exudyn's) orbit amplitude within 1e-4
    (acceptance)."""
    p = jeffcott_problem(0.5, speed=SPEED)
    kw = dict(n_revolutions=20, x0="linear", progress=False, steps_per_rev=512)
    sym = xb.integrate_exudyn(p, method=method, user_functions="symbolic", **kw)
    py = xb.integrate_exudyn(p, method=method, user_functions="python", **kw)
    native = integrate(p, method="rk4" if method == "exudyn-rk44" else "generalized_alpha",
                       **kw)
    assert sym.success and sym.amplitude("rotor") > 2.1        # in contact (gap h = 2)
    assert sym.nfev == 0 and py.nfev > 0                       # no Python force call
    assert np.abs(sym.q - py.q).max() < 1e-10 * np.abs(py.q).max()
    assert abs(sym.amplitude("rotor") / native.amplitude("rotor") - 1) < 1e-4


def test_run_up_symbolic_equals_python_callback():
    """A ramp 1.2 → 1.5 (Ω̇ = 0.002, so φ = Ω0 t + ½Ω̇t² and the unbalance's Ω̇ term in the
    recorded expression) of the light-stator 4-DOF model: the symbolic route gives the Python
    callback's history within 1e-10 of the peak (round-off)."""
    p = jeffcott_problem(0.05, speed=1.2)
    law = SpeedLaw.ramp(1.2, 0.002)
    kw = dict(speed_law=law, method="exudyn-rk44", steps_per_rev=256, dofs="outputs",
              progress=False)
    sym = xb.integrate_exudyn(p, (0.0, 150.0), "linear", user_functions="symbolic", **kw)
    py = xb.integrate_exudyn(p, (0.0, 150.0), "linear", user_functions="python", **kw)
    assert sym.success and sym.omega[-1] > 1.45
    assert np.abs(sym.q - py.q).max() < 1e-10 * np.abs(py.q).max()


def test_craig_bampton_rig_is_refused_before_exudyn_can_abort():
    """rig_setup_A by Craig–Bampton (8 modes + 4 boundary DOFs = 12 coordinates): Exudyn
    1.13.6's symbolic.Vector of 8 or more entries aborts the process when freed, so the route
    refuses it (ValueError naming the limit) before any symbolic vector exists — the process
    survives, and the Python route runs the same model."""
    p = rig()
    cb = craig_bampton(p.system, 8, p.nl_index)
    kw = dict(x0="linear", dofs="outputs", reduced=cb, progress=False,
              method="exudyn-rk44", steps_per_rev=64, n_revolutions=0.25)
    with pytest.raises(ValueError, match=f"12 coordinates.*more than {xs.MAX_COORDINATES}"):
        xb.integrate_exudyn(p, user_functions="symbolic", **kw)
    assert xb.integrate_exudyn(p, user_functions="python", **kw).success


def test_symbolic_route_refuses_what_it_cannot_express():
    """A modal truncation (Φ_nl dense), a ring offset and an unknown route name: ValueError
    saying which part does not fit and what to use, before anything runs."""
    p = jeffcott_problem(0.5, speed=SPEED)
    kw = dict(n_revolutions=1, progress=False, user_functions="symbolic")
    with pytest.raises(ValueError, match="selection.*user_functions='python'"):
        xb.integrate_exudyn(p, reduced=3, **kw)
    (rub,) = p.elements
    rub.params.update(rotor_offset=0.1)
    rub.refresh()
    with pytest.raises(ValueError, match="rotor_offset"):
        xb.integrate_exudyn(p, **kw)
    with pytest.raises(ValueError, match="user_functions must be one of"):
        xb.integrate_exudyn(jeffcott_problem(0.5, speed=SPEED), n_revolutions=1,
                            progress=False, user_functions="numba")


def test_a_wrong_recorded_force_is_never_used(monkeypatch):
    """The recorded expression is checked against the Python force before use: a normal law
    recorded with the wrong stiffness (doubled) raises RuntimeError instead of integrating."""
    real = xs._normal_force
    monkeypatch.setattr(xs, "_normal_force",
                        lambda esym, R, law, k, *a: real(esym, R, law, 2.0 * k, *a))
    p = jeffcott_problem(0.5, speed=SPEED)
    form = integration_form(p)
    q0, v0 = initial_state(form, "linear", 0.0)
    with pytest.raises(RuntimeError, match="differs from the Python one"):
        xb.build_exudyn(form, 0.0, q0, v0, user_functions="symbolic")
