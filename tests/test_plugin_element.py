"""A third-party contact element, installed through an entry point from the tiny package
tests/plugin_package (``pip install --no-deps -e tests/plugin_package``): the point-on-plane
unilateral spring ``point_plane_contact`` of ``windmill_fe_testplugin`` is loaded from YAML,
assembled, continued by HBM over a speed range with contact, checked against linear theory
and time marching, plotted with its clearance line and drawn and rendered off-screen — with no
file of windmill_fe/ naming it (it is written against docs/extending.md only)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe import registry
from windmill_fe.io import load_model
from windmill_fe.linear import unbalance_response
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.continuation import continue_branch
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.time import integrate
from windmill_fe.viz.geometry import build_scene

ROOT = Path(__file__).resolve().parent.parent
GAP = 0.2e-3     # [m] the stop's gap
K_STOP = 3.0e5   # [N/m] the stop's stiffness

#: a 0.6 m steel shaft (20 mm) on stiff bearings, a 5 kg disc at mid-span (first critical speed
#: 251 rad/s, damping ratio 2.5 %), unbalance 8e-5 kg m, and a plane stop 0.2 mm above the disc
ROTOR = f"""
name: plane_stop_rotor
spools: {{shaft: {{speed_ratio: 1.0}}}}
materials: {{steel: {{E: 211.0e9, rho: 7810.0, nu: 0.3}}}}
nodes:
  - line: {{first_id: 1, count: 5, start: [0, 0, 0], end: [0.6, 0, 0]}}
elements:
  - {{type: timoshenko_beam, chain: {{first: 1, last: 5}}, material: steel,
     outer_diameter: 20 mm, beta: 2.0e-4, spool: shaft}}
  - {{type: disc, node: 3, mass: 5.0, Ip: 0.02, Id: 0.01, spool: shaft}}
  - {{type: bearing, nodes: [1], k: 1.0e7, c: 200.0}}
  - {{type: bearing, nodes: [5], k: 1.0e7, c: 200.0}}
  - {{type: point_plane_contact, name: stop, node: 3, normal: [0, 0, 1], gap: {GAP * 1e3} mm,
     k: {K_STOP}, plate: 60 mm}}
constraints:
  - {{nodes: [1, 2, 3, 4, 5], dofs: [ux, rx]}}
excitation:
  unbalance:
    - {{node: 3, spool: shaft, me: 8.0e-5, phase: 0 deg}}
outputs:
  disc: {{node: 3}}
"""


@pytest.fixture(scope="module")
def rotor():
    model = load_model(text=ROTOR)
    system = wf.assemble(model)
    hb = HarmonicBalance(NonlinearProblem(system, speed=200.0), 3)
    branch = continue_branch(hb, 200.0, 256.0, progress=False, stability=True, ds_max=3.0)
    return model, system, hb, branch


def test_the_element_comes_from_the_plugin_entry_point_only():
    """Registered by the installed package's entry point; no file of windmill_fe/ names it."""
    cls = registry.get("point_plane_contact")
    assert cls.__module__ == "windmill_fe_testplugin.point_plane"
    assert "point_plane_contact" in registry.installed()
    named = [p for p in (ROOT / "windmill_fe").rglob("*.py")
             if "point_plane" in p.read_text(encoding="utf-8")]
    assert named == []


def test_hbm_branch_is_linear_off_contact_and_time_marching_on_it(rotor):
    """Below the gap the branch is the linear unbalance response (exact: the stop exerts no
    force); the peak, 1.7 gaps, is in contact and agrees with time marching from the HBM
    state. The branch's gap and the HBM length scale are the element's clearance hook."""
    model, system, hb, br = rotor
    assert br.status == "complete"
    assert br.gap == GAP and hb.length_scale == GAP
    A = br.amplitudes[:, br.output_names.index("disc")]
    free = A < 0.95 * GAP
    lin = unbalance_response(system, br.speeds[free]).amplitude("disc")
    # Newton stops at ‖R‖ ≤ tol (1e-8 in gap-scaled units): 1e-7 relative on the amplitude
    np.testing.assert_allclose(A[free], lin, rtol=1e-7)
    i = int(np.argmax(np.where(br.stable, A, 0.0)))
    assert A[i] > 1.5 * GAP               # the stop is hit hard somewhere on the branch
    sol = hb.solution(br.states[i], br.parameters[i], False)
    q0, v0 = sol.state_at(0.0)
    th = integrate(NonlinearProblem(system, speed=br.speeds[i]), n_revolutions=8,
                   x0=np.r_[q0, v0], method="LSODA", rtol=1e-8, atol=1e-12, progress=False)
    row = {int(g): k for k, g in enumerate(th.dof_index)}
    y, z = (th.q[row[system.index(3, d)]] for d in ("uy", "uz"))
    last = th.phi >= th.phi[-1] - 4 * np.pi        # the last two revolutions
    # H = 3 harmonics of a kinked contact law: 0.3 % measured against the marched orbit
    assert np.hypot(y[last], z[last]).max() == pytest.approx(A[i], rel=1e-2)


def test_branch_plot_draws_the_clearance_of_the_hook(rotor):
    """The envelope's gap line sits at the stop's gap, in the plot's length unit."""
    from windmill_fe.viz.plots import envelope
    *_, br = rotor
    fig = envelope(br, length_unit="mm")
    lines = [ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("gap h")]
    assert len(lines) == 1
    np.testing.assert_allclose(lines[0].get_ydata(), GAP * 1e3, rtol=1e-12)


def test_plate_is_drawn_at_the_magnified_gap_and_rendered(rotor, tmp_path):
    """The stop's plate glyph: 4 points in the plane z = R + M g above the disc node (R the
    drawn disc's radius sqrt(2 Ip / m), the gap drawn magnified); the render's contact point
    is the node, coloured by k ⟨n·u − g⟩₊."""
    from windmill_fe.viz.render import _View, _contact_points, animate_contact
    model, system, hb, br = rotor
    M = 7.0
    scene = build_scene(model, gap_magnification=M)
    plate = scene.parts["stator"].points0
    assert plate.shape == (4, 3)
    np.testing.assert_allclose(plate[:, 2], np.sqrt(2 * 0.02 / 5.0) + M * GAP, rtol=1e-12)
    np.testing.assert_allclose(np.ptp(plate[:, :2], axis=0), [0.06, 0.06], rtol=1e-12)
    i = int(np.argmax(br.amplitudes[:, 0]))
    sol = hb.solution(br.states[i], br.parameters[i], False)
    q = scene.full(list(system.dofs), sol.q)
    phi = sol.speed * (sol.t - sol.t[0])
    stop = [e for e in model.elements if e.name == "stop"]
    (kind, desc, _, f), = _contact_points(scene, model, system, stop, q, np.zeros_like(q),
                                          phi, np.full_like(phi, sol.speed))
    uz = sol.q[system.index(3, "uz")]
    assert kind == "nodes" and desc["nodes"] == [3]
    np.testing.assert_allclose(f[0], K_STOP * np.maximum(uz - GAP, 0.0), rtol=1e-12,
                               atol=1e-12 * K_STOP * GAP)
    assert f.max() > 0
    paths = animate_contact(sol, model=model, system=system, filename=tmp_path / "stop.gif",
                            n_frames=3, window_size=(96, 96))
    from PIL import Image
    with Image.open(paths[0]) as im:
        assert im.n_frames == 3
    # the plate is in the picture: the same camera without it sees less
    bare = load_model(text=ROTOR.split("  - {type: point_plane_contact")[0] +
                      ROTOR[ROTOR.index("constraints:"):])
    from windmill_fe.viz.geometry import model_extent
    images, box = [], model_extent(scene)     # one camera for both pictures
    for mdl in (model, bare):
        v = _View(build_scene(mdl, gap_magnification=M), (160, 160), "iso", bounds=box)
        try:
            images.append(v.image())
        finally:
            v.close()
    changed = np.any(images[0] != images[1], axis=-1)
    assert np.count_nonzero(changed) > 20, np.count_nonzero(np.any(images[1] < 250, axis=-1))
