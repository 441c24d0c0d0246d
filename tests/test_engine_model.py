"""The shipped two-spool engine models built from Gmsh meshes (models/engine/, issue 19).

- both models load and assemble from their mesh files: every beam is a line cell of the mesh
  (read here with meshio directly), the DOF counts are in the stated ranges;
- the committed generator script regenerates the same meshes (same DOFs, same matrices, lowest
  frequencies to 1e-10) and the same YAML text;
- Campbell families: the HP pair's gyroscopic split follows the HP speed ratio alone, the fan
  (LP) pair's split follows the LP speed;
- ``cells: {cell_set: ...}`` (Gmsh physical groups) selects cells, bad names are located errors;
- on ``engine_demo`` at the windmill speed one condensed HBM point with contacts A-D all in
  contact converges (~1 s);
- two_spool_engine's contact nodes (a subset of the ring nodes) are converged: twice as many
  give the same response.
"""
from __future__ import annotations

import importlib.util
import math
import shutil
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from windmill_fe.system.assembly import dof_keys, assemble
from windmill_fe.errors import ModelError
from windmill_fe.io import load_model
from windmill_fe.linear import modal

ENGINE = Path(__file__).resolve().parent.parent / "models" / "engine"
MODELS = ("two_spool_engine", "engine_demo")
DOF_RANGE = {"two_spool_engine": (5000, 20000), "engine_demo": (300, 1500)}   # issue 19
WINDMILL = 1000 * 2 * math.pi / 60          # rad/s: the LP windmill speed, 1000 rpm


def _script():
    spec = importlib.util.spec_from_file_location("make_engine_meshes",
                                                  ENGINE / "make_engine_meshes.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod            # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def _lowest_hz(system, n=12):
    """Lowest undamped natural frequencies [Hz] at speed 0 (K φ = ω² M φ, shift-invert)."""
    w2 = spla.eigsh(sp.csc_matrix(system.K), k=n, M=sp.csc_matrix(system.M), sigma=-1.0,
                    which="LM", return_eigenvectors=False)
    return np.sqrt(np.abs(np.sort(w2))) / (2 * math.pi)


@pytest.mark.parametrize("name", MODELS)
def test_engine_model_loads_and_assembles_from_its_mesh(name):
    model = load_model(ENGINE / f"{name}.yaml")
    system = assemble(model)
    lo, hi = DOF_RANGE[name]
    assert lo <= system.n <= hi, system.n
    mesh = meshio.read(ENGINE / f"{name}.msh")
    n_lines = sum(len(b.data) for b in mesh.cells if b.type == "line")
    beams = [e for e in model.elements if e.type_name == "timoshenko_beam"]
    # every beam is one line cell of the mesh and every line cell is one beam
    assert len(beams) == n_lines
    cells = {tuple(sorted(int(i) + 1 for i in row)) for b in mesh.cells if b.type == "line"
             for row in b.data}
    assert {tuple(sorted(e.nodes)) for e in beams} == cells
    # mesh point k is node k + 1 at the point's coordinates (exactly: same parse)
    pts = np.asarray(mesh.points)
    assert all(np.array_equal(model.nodes[k + 1].xyz, pts[k]) for k in range(len(pts)))
    # the four contacts A-D and both spools with their gyroscopic parts
    kinds = sorted(e.type_name for e in model.elements if e.name.startswith("contact_"))
    assert kinds == ["blade_casing_contact", "blade_casing_contact", "flexible_ring_contact",
                     "flexible_ring_contact"]
    assert set(system.spool_ratio) == {"lp", "hp"}
    f = _lowest_hz(system)
    assert f[0] > 0.5          # no rigid-body or unsupported mode: the pylon mode is ~1.6 Hz


@pytest.mark.parametrize("name", MODELS)
def test_regenerating_the_mesh_gives_the_same_model(name, tmp_path):
    gen = _script()
    variant = {v.name: v for v in (gen.FULL, gen.DEMO)}[name]
    shutil.copy(ENGINE / f"{name}.yaml", tmp_path / f"{name}.yaml")
    gen.generate(tmp_path, (variant,), meshes_only=True)
    a = assemble(load_model(ENGINE / f"{name}.yaml"))
    b = assemble(load_model(tmp_path / f"{name}.yaml"))
    assert np.array_equal(a.dof_map.keys, b.dof_map.keys)
    for X, Y in ((a.M, b.M), (a.K, b.K), (a.C, b.C)):
        assert abs(sp.csr_matrix(X) - sp.csr_matrix(Y)).max() == 0.0
    fa, fb = _lowest_hz(a), _lowest_hz(b)
    # 1e-10: identical matrices, so only the eigen-solver's round-off separates the two
    assert np.allclose(fa, fb, rtol=1e-10, atol=0)
    # and the script writes exactly the committed YAML (the model is in sync with its script)
    out = tmp_path / "yaml"
    gen.generate(out, (variant,))
    assert (out / f"{name}.yaml").read_text() == (ENGINE / f"{name}.yaml").read_text()


def _pairs(model, modes):
    """(f_backward, f_forward, HP share, LP share) of each backward mode and the forward mode
    nearest in frequency; shares = min over the two modes of Σ|φ|² on the lateral translations
    of the spool's shaft and disc nodes / Σ|φ|² on all lateral translations."""
    spool_nodes = {s: {n for e in model.elements if e.spool == s and e.type_name in
                       ("timoshenko_beam", "disc") for n in e.nodes} for s in ("hp", "lp")}
    lateral = np.array([d in ("uy", "uz") for _, d in modes.dofs])
    share = {}
    energy = np.abs(modes.shapes) ** 2
    for s, nodes in spool_nodes.items():
        on = lateral & np.array([n in nodes for n, _ in modes.dofs])
        share[s] = energy[on].sum(0) / energy[lateral].sum(0)
    f = modes.frequency_hz
    fwd = [k for k, w in enumerate(modes.whirl) if w == "forward"]
    out = []
    for b, w in enumerate(modes.whirl):
        if w != "backward":
            continue
        k = min(fwd, key=lambda j: abs(f[j] - f[b]))
        out.append((f[b], f[k], min(share["hp"][b], share["hp"][k]),
                    min(share["lp"][b], share["lp"][k])))
    return out


def _split(name, ratio, speed, family):
    """Gyroscopic split f_F − f_B [Hz] of the HP bending pair (both modes ≥ 30 % on the HP
    spool, 80-100 Hz; exactly one) or of the fan pair (lowest pair ≥ 50 % on the LP spool)
    at ``speed``."""
    model = load_model(ENGINE / f"{name}.yaml", overrides=[f"spools.hp.speed_ratio={ratio}"])
    modes = modal(assemble(model), speed, 24, sparse=True)
    pairs = _pairs(model, modes)
    if family == "hp":
        found = [p for p in pairs if p[2] >= 0.3 and 80 < 0.5 * (p[0] + p[1]) < 100]
        assert len(found) == 1, pairs
    else:
        found = sorted(p for p in pairs if p[3] >= 0.5)
    fb, ff = found[0][:2]
    return ff - fb, 0.5 * (ff + fb)


def test_campbell_hp_family_follows_the_hp_speed_ratio_alone():
    s0, f0 = _split("engine_demo", 0.0, WINDMILL, "hp")
    s2, f2 = _split("engine_demo", 2.0, WINDMILL, "hp")
    s4, f4 = _split("engine_demo", 4.0, WINDMILL, "hp")
    # ~90 Hz HP bending pair: the split comes from the HP spin (the LP spin adds ~0.2 Hz)
    assert s2 > 3.0
    assert abs(s0) < 0.05 * s2
    # gyroscopic split linear in the HP speed (first order in Ω_hp G / (ω M)); 3 %: the
    # second-order shape change at split/f ~ 0.1
    assert (s4 - s0) / (s2 - s0) == pytest.approx(2.0, rel=0.03)


def test_campbell_lp_family_follows_the_lp_speed():
    # HP spool at rest (ratio 0): the fan pair's split is the LP spin's alone. The fan is
    # strongly gyroscopic (Ip Ω / (Id ω) ~ 4 at 1000 rpm), so linearity is checked where the
    # split is first order in Ω: 50 and 100 rpm
    s1, f1 = _split("engine_demo", 0.0, 0.05 * WINDMILL, "lp")
    s2, _ = _split("engine_demo", 0.0, 0.10 * WINDMILL, "lp")
    sw, _ = _split("engine_demo", 0.0, WINDMILL, "lp")
    assert 5 < f1 < 10 and s1 > 0.0
    assert s2 / s1 == pytest.approx(2.0, rel=0.03)   # 3 %: second order in split/f ~ 0.01
    # the HP pair at the same speeds does not split (its spool is at rest)
    h1, _ = _split("engine_demo", 0.0, 0.10 * WINDMILL, "hp")
    assert abs(h1) < 0.1 * s2


# ------------------------------------------------------------------- cells: cell_set

def _two_group_mesh(tmp_path):
    """Gmsh mesh of a 1 m line in two physical groups 'thick' (x < 0.5) and 'thin'."""
    import gmsh
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        geo = gmsh.model.geo
        p = [geo.addPoint(x, 0.0, 0.0) for x in (0.0, 0.5, 1.0)]
        lines = [geo.addLine(p[0], p[1]), geo.addLine(p[1], p[2])]
        for ln in lines:
            geo.mesh.setTransfiniteCurve(ln, 2)
        geo.synchronize()
        gmsh.model.addPhysicalGroup(1, [lines[0]], name="thick")
        gmsh.model.addPhysicalGroup(1, [lines[1]], name="thin")
        gmsh.model.mesh.generate(1)
        gmsh.write(str(tmp_path / "two.msh"))
    finally:
        gmsh.finalize()


def _two_group_yaml(cell_set_thick="thick"):
    return f"""
materials: {{steel: {{E: 2.0e11, rho: 8000.0, nu: 0.3}}}}
nodes:
  - mesh: {{file: two.msh, first_id: 1}}
elements:
  - {{type: timoshenko_beam, name: thick, cells: {{file: two.msh, cell_type: line,
      cell_set: {cell_set_thick}}}, material: steel, outer_diameter: 0.10}}
  - {{type: timoshenko_beam, name: thin, cells: {{file: two.msh, cell_type: line,
      cell_set: thin}}, material: steel, outer_diameter: 0.05}}
constraints:
  - {{node: 1, dofs: all}}
"""


def test_cells_cell_set_selects_the_physical_group(tmp_path):
    _two_group_mesh(tmp_path)
    (tmp_path / "m.yaml").write_text(_two_group_yaml())
    model = load_model(tmp_path / "m.yaml")
    by = {e.name: e for e in model.elements}
    assert sorted(by) == ["thick_0", "thin_0"]
    x = {n: model.nodes[n].xyz[0] for n in model.nodes}
    assert sorted(x[n] for n in by["thick_0"].nodes) == [0.0, 0.5]
    assert sorted(x[n] for n in by["thin_0"].nodes) == [0.5, 1.0]
    assert by["thick_0"].params["outer_diameter"] == 0.10


def test_cells_unknown_cell_set_is_a_located_error(tmp_path):
    _two_group_mesh(tmp_path)
    (tmp_path / "m.yaml").write_text(_two_group_yaml("thik"))
    with pytest.raises(ModelError) as exc:
        load_model(tmp_path / "m.yaml")
    msg = str(exc.value)
    assert "m.yaml:7" in msg and "cell_set" in msg and "'thik'" in msg and "thick" in msg


# ------------------------------------------------------------- one HBM point, A-D active

def _contact_state(problem, system, sol):
    """{name: (max penetration δ [m], max normal force f_n [N])} over the period of each
    contact element, from the HBM orbit (the elements' own kinematics)."""
    q, v = sol.state_at(sol.t)
    phase = problem.phases(sol.speed * sol.t, speed=sol.speed)
    out = {}
    for el in problem.elements:
        g = system.dof_map.lookup(dof_keys(list(el.dofs())))
        u = np.where(g[:, None] >= 0, q[np.maximum(g, 0)], 0.0)
        w = np.where(g[:, None] >= 0, v[np.maximum(g, 0)], 0.0)
        st = el.kinematics(u, w, phase)
        out[el.name] = (float(st["delta"].max()), float(st["f_n"].max()))
    return out


def test_engine_demo_hbm_point_with_contacts_a_to_d_active_converges():
    """At 1000 rpm with the lost blade's unbalance (27 kg m) all four contacts overlap; the
    k = 0..3 EO point is started from the k = 0, 1 point (harmonic refinement: the
    homotopy from the linear response, 13 mm deep into contact A, does not reach it)."""
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.solvers.hbm import HarmonicBalance
    system = assemble(load_model(ENGINE / "engine_demo.yaml"))
    problem = NonlinearProblem(system, speed=WINDMILL)
    h1 = HarmonicBalance(problem, 1)
    s1 = h1.solve(WINDMILL, stability=False)
    hb = HarmonicBalance(problem, 3)          # k = 0..3 EO on the 132 contact DOFs
    X = np.zeros((system.n, 4), complex)
    X[:, :2] = s1.harmonics
    sol = hb.solve(WINDMILL, hb.pack(X), stability=False)
    # solve() raises unless ‖R‖∞ (scaled) < tol = 1e-10: check the returned figure anyway
    assert hb.tol == 1e-10 and sol.residual_norm < 1e-10
    state = _contact_state(problem, system, sol)
    assert sorted(state) == ["contact_A", "contact_B", "contact_C", "contact_D"]
    # active: the surfaces overlap (δ > 0) and carry a normal force somewhere in the period;
    # measured: δ = 13.1, 0.11, 0.036, 7.3 mm and f_n = 257, 2.2, 0.7, 72 kN for A, B, C, D
    assert all(delta > 0 for delta, _ in state.values()), state
    assert all(f_n > 100.0 for _, f_n in state.values()), state


def test_two_spool_engine_contact_nodes_are_converged(tmp_path):
    """two_spool_engine puts every 8th / 4th / 8th ring node in contact at A / D / B, C (32 / 32
    / 8 nodes, 196 contact DOFs: a model choice, docs/engine-model.md). The same model with
    twice as many contact nodes everywhere (64 / 64 / 16, written by the script on the same
    mesh: 388 contact DOFs) gives the same k = 0, 1 response at 900 rpm: fan amplitude to
    1e-3, contact A's largest normal force to 5e-3 (measured here: 1.2e-4 and 6.6e-4; at
    k = 0..3 against 644 contact DOFs: 2e-4 and 5e-4)."""
    from dataclasses import replace
    from windmill_fe.jobs.windmilling import contact_state
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.solvers.hbm import HarmonicBalance
    gen = _script()
    assert (gen.FULL.contact_fan_case, gen.FULL.contact_lpt_case,
            gen.FULL.contact_shaft_ring) == (32, 32, 8)
    fine = replace(gen.FULL, contact_fan_case=64, contact_lpt_case=64, contact_shaft_ring=16)
    shutil.copy(ENGINE / "two_spool_engine.msh", tmp_path / "two_spool_engine.msh")
    (tmp_path / "fine.yaml").write_text(gen.model_yaml(fine, tmp_path / "two_spool_engine.msh"))
    lam = 900 * 2 * math.pi / 60
    out = {}
    for name, path in (("shipped", ENGINE / "two_spool_engine.yaml"),
                       ("fine", tmp_path / "fine.yaml")):
        system = assemble(load_model(path))
        problem = NonlinearProblem(system, speed=lam)
        hb = HarmonicBalance(problem, 1, scaling="response")
        sol = hb.solve(lam, stability=False)
        fan = [system.dof_map.index(2, d) for d in ("uy", "uz")]     # the fan disc node
        out[name] = (hb.n_nl, float(np.linalg.norm(sol.harmonics[fan, 1])),
                     contact_state(problem, sol)["contact_A"]["f_n_max_N"])
    assert out["shipped"][0] == 196 and out["fine"][0] == 388
    (_, a0, f0), (_, a1, f1) = out["shipped"], out["fine"]
    assert abs(a0 - a1) <= 1e-3 * a1 and abs(f0 - f1) <= 5e-3 * f1, out
    with pytest.raises(ValueError, match="do not divide"):
        gen.contact_nodes(list(range(256)), 30, "contact A")
